//! The map stays true of the tree: every repository path that
//! docs/architecture.md, docs/engines.md and docs/performance.md name in
//! backticks exists, and so does every document they link to.
//!
//! A backticked path from the repository's root (`core/src/view/host.rs`,
//! `tests/hostile/`) must exist as written. A shorter one with a file
//! extension (`repair/boxes.rs`, `lua/srtr/init.lua`) is written relative to
//! its crate or package, and must exist under one of their source folders.
//! Anything else in backticks is code, not a path, and is left alone.

use std::path::{Path, PathBuf};

const DOCS: [&str; 3] = [
    "docs/architecture.md",
    "docs/engines.md",
    "docs/performance.md",
];

/// The folders and files at the repository's root a rooted path starts with.
const ROOTS: [&str; 14] = [
    "core/",
    "lsp/",
    "src/",
    "grammar/",
    "editors/",
    "vscode-extension/",
    "samples/",
    "tests/",
    "docs/",
    "scripts/",
    ".ci/",
    "fuzz/",
    "benches/",
    "Cargo.toml",
];

/// Where a relative path may be relative to.
const BASES: [&str; 10] = [
    "core/src",
    "core",
    "lsp/src",
    "lsp",
    "src",
    "grammar",
    "editors/neovim",
    "vscode-extension",
    "vscode-extension/src",
    "samples/sim/src",
];

const EXTENSIONS: [&str; 14] = [
    ".rs", ".ts", ".lua", ".scm", ".md", ".json", ".js", ".mjs", ".sh", ".txt", ".toml", ".vim",
    ".py", ".rsm",
];

fn repository() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// The spans between backticks, outside fenced code blocks.
fn backticked(text: &str) -> Vec<(usize, &str)> {
    let mut out = Vec::new();
    let mut fenced = false;
    for (number, line) in text.lines().enumerate() {
        if line.trim_start().starts_with("```") {
            fenced = !fenced;
            continue;
        }
        if fenced {
            continue;
        }
        let mut parts = line.split('`');
        parts.next();
        while let (Some(inside), Some(_)) = (parts.next(), parts.next()) {
            out.push((number + 1, inside));
        }
    }
    out
}

/// The documents linked as `](name.md)` or `](name.md#anchor)`.
fn links(text: &str) -> Vec<(usize, &str)> {
    let mut out = Vec::new();
    for (number, line) in text.lines().enumerate() {
        for piece in line.split("](").skip(1) {
            let Some(end) = piece.find(')') else { continue };
            let target = piece[..end].split('#').next().unwrap_or_default();
            if !target.is_empty() && !target.contains("://") {
                out.push((number + 1, target));
            }
        }
    }
    out
}

fn looks_like_path(s: &str) -> bool {
    !s.is_empty()
        && s.contains('/')
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '/' | '.' | '_' | '-'))
}

/// Why `path` is not in the tree, or `None` when it is (or is no path).
fn missing(root: &Path, path: &str) -> Option<String> {
    if !looks_like_path(path) {
        return None;
    }
    if ROOTS.iter().any(|r| path.starts_with(r)) {
        return (!root.join(path).exists()).then(|| "no such path".to_owned());
    }
    if !EXTENSIONS.iter().any(|e| path.ends_with(e)) {
        return None;
    }
    let found = BASES.iter().any(|base| root.join(base).join(path).exists());
    (!found).then(|| format!("not under any of {}", BASES.join(", ")))
}

#[test]
fn every_path_the_docs_name_exists() {
    let root = repository();
    let mut wrong = Vec::new();
    for doc in DOCS {
        let text = std::fs::read_to_string(root.join(doc)).expect("the doc is in the tree");
        for (line, span) in backticked(&text) {
            if let Some(why) = missing(&root, span) {
                wrong.push(format!("{doc}:{line}: `{span}`: {why}"));
            }
        }
        for (line, target) in links(&text) {
            let path = root.join("docs").join(target);
            if !path.exists() {
                wrong.push(format!("{doc}:{line}: link to {target}: no such file"));
            }
        }
    }
    assert!(
        wrong.is_empty(),
        "paths the docs name that do not exist:\n{}",
        wrong.join("\n")
    );
}

#[test]
fn the_architecture_doc_stays_a_map() {
    let text = std::fs::read_to_string(repository().join("docs/architecture.md"))
        .expect("the doc is in the tree");
    assert!(
        text.len() <= 45 * 1000,
        "docs/architecture.md is {} bytes; keep it at most 45 KB (move narrative to engines.md, \
         numbers to performance.md)",
        text.len()
    );
}

#[test]
fn a_missing_path_is_caught() {
    let root = repository();
    assert!(missing(&root, "core/src/no_such_module.rs").is_some());
    assert!(missing(&root, "repair/no_such_engine.rs").is_some());
    assert_eq!(missing(&root, "core/src/view/host.rs"), None);
    assert_eq!(missing(&root, "repair/boxes.rs"), None);
    assert_eq!(missing(&root, "srtr check [PATH...]"), None);
    assert_eq!(missing(&root, "a / b"), None);
}
