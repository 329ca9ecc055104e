//! Every list of the language's builtins and keywords outside core's own
//! tables is held to them: [`Builtin::ALL`] and [`check::KEYWORDS`]. A new
//! builtin or keyword fails here, once, with every file that lacks it (or
//! still has one that is gone) and the names missing from it or extra in it:
//!
//! - the grammar itself (`grammar/src/grammar.json`), whose keyword tokens are
//!   the language's keywords;
//! - the tree-sitter highlights (`grammar/queries/highlights.scm`) and the
//!   Neovim plugin's copy (`editors/neovim/queries/rsm/highlights.scm`);
//! - the VS Code extension's TextMate grammar
//!   (`vscode-extension/syntaxes/rsm.tmLanguage.json`) and the reference
//!   lexer its tests check it with (`vscode-extension/test/grammar/lexer.mjs`);
//! - completion (`srtr_core::ide::completion`, which the server's
//!   `textDocument/completion` only converts), asked at the places each word
//!   may be typed.
//!
//! The server's `workspace/executeCommand` commands are held the same way to
//! the ones each editor calls (VS Code's `src/lsp_ext.ts`, Neovim's
//! `lua/srtr/commands.lua`).
//!
//! It reads the files as text and does not run an editor: what each editor
//! makes of them is tested in `tests/neovim.rs` and
//! `vscode-extension/test/grammar/`.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

use srtr_core::builtins::Builtin;
use srtr_core::check::{self, KEYWORDS};
use srtr_core::ide::completion::{self, CompletionContext, ItemKind};

type Names = BTreeSet<String>;

fn builtins() -> Names {
    Builtin::ALL.iter().map(|b| b.name().to_owned()).collect()
}

fn keywords() -> Names {
    KEYWORDS.iter().map(|&k| k.to_owned()).collect()
}

fn read(path: &str) -> String {
    let full = Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(path);
    std::fs::read_to_string(&full).unwrap_or_else(|e| panic!("cannot read {path}: {e}"))
}

fn is_word(text: &str) -> bool {
    let mut chars = text.chars();
    chars
        .next()
        .is_some_and(|c| c.is_ascii_lowercase() || c == '_')
        && chars.all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_')
}

/// The mismatches found so far, one line per file and list.
#[derive(Default)]
struct Report(Vec<String>);

impl Report {
    fn compare(&mut self, file: &str, list: &str, found: &Names, expected: &Names) {
        self.compare_with(file, list, found, expected, "core");
    }

    /// As [`Report::compare`], against the lists of `owner`.
    fn compare_with(
        &mut self,
        file: &str,
        list: &str,
        found: &Names,
        expected: &Names,
        owner: &str,
    ) {
        let missing: Vec<&str> = expected.difference(found).map(String::as_str).collect();
        let extra: Vec<&str> = found.difference(expected).map(String::as_str).collect();
        if !missing.is_empty() || !extra.is_empty() {
            self.0.push(format!(
                "{file}: its {list} lack {missing:?} and have {extra:?} that {owner} does not"
            ));
        }
    }
}

/// The words of every `"…"` in `text` (the strings of a query or a script).
fn quoted_words(text: &str) -> Names {
    text.split('"')
        .skip(1)
        .step_by(2)
        .filter(|s| is_word(s))
        .map(str::to_owned)
        .collect()
}

/// Every STRING leaf of a grammar.json rule.
fn strings(rule: &serde_json::Value, out: &mut Vec<String>) {
    match rule {
        serde_json::Value::Object(map) => {
            if map.get("type").and_then(|t| t.as_str()) == Some("STRING")
                && let Some(value) = map.get("value").and_then(|v| v.as_str())
            {
                out.push(value.to_owned());
            }
            map.values().for_each(|v| strings(v, out));
        }
        serde_json::Value::Array(items) => items.iter().for_each(|v| strings(v, out)),
        _ => {}
    }
}

/// The grammar's keyword tokens, and the rules that are nothing but
/// keywords (`boolean` is `true` or `false`), by name, with their words: a
/// highlight query may colour those words through the rule's node.
fn grammar() -> (Names, BTreeMap<String, Names>) {
    let json: serde_json::Value =
        serde_json::from_str(&read("grammar/src/grammar.json")).expect("grammar.json is JSON");
    let rules = json["rules"].as_object().expect("grammar.json has rules");
    let mut all = Names::new();
    let mut keyword_rules = BTreeMap::new();
    for (name, rule) in rules {
        let mut leaves = Vec::new();
        strings(rule, &mut leaves);
        let words: Names = leaves.iter().filter(|s| is_word(s)).cloned().collect();
        if !leaves.is_empty() && words.len() == leaves.len() && !has_symbol(rule) {
            keyword_rules.insert(name.clone(), words.clone());
        }
        all.extend(words);
    }
    (all, keyword_rules)
}

fn has_symbol(rule: &serde_json::Value) -> bool {
    match rule {
        serde_json::Value::Object(map) => {
            matches!(
                map.get("type").and_then(|t| t.as_str()),
                Some("SYMBOL" | "PATTERN")
            ) || map.values().any(has_symbol)
        }
        serde_json::Value::Array(items) => items.iter().any(has_symbol),
        _ => false,
    }
}

/// A highlights query: the builtins of its `#any-of? @function.builtin`, and
/// the keywords it colours, as `"word"` or through a keyword rule's node.
fn highlights(text: &str, keyword_rules: &BTreeMap<String, Names>) -> (Names, Names) {
    let code: String = text
        .lines()
        .map(|line| {
            if line.trim_start().starts_with(';') {
                ""
            } else {
                line
            }
        })
        .collect::<Vec<_>>()
        .join("\n");
    let marker = "#any-of? @function.builtin";
    let start = code
        .find(marker)
        .expect("the highlights name the builtins with `#any-of? @function.builtin`");
    let end = start + code[start..].find(')').expect("the predicate closes");
    let builtins = quoted_words(&code[start..end]);
    let rest = format!("{}{}", &code[..start], &code[end..]);
    let mut keywords = quoted_words(&rest);
    for (node, words) in keyword_rules {
        if rest.contains(&format!("({node})")) {
            keywords.extend(words.iter().cloned());
        }
    }
    (builtins, keywords)
}

/// The word alternatives of every group of `regex` made only of words:
/// `\b(if|else)\b` gives `if` and `else`.
fn regex_words(regex: &str) -> Names {
    let mut words = Names::new();
    for (open, _) in regex.match_indices('(') {
        let inner = &regex[open + 1..];
        let Some(close) = inner.find([')', '(']) else {
            continue;
        };
        if inner.as_bytes()[close] != b')' {
            continue;
        }
        let alternatives: Vec<&str> = inner[..close].split('|').collect();
        if alternatives.iter().all(|a| is_word(a)) {
            words.extend(alternatives.iter().map(|&a| a.to_owned()));
        }
    }
    words
}

/// The TextMate grammar: the words of the patterns that capture
/// `support.function.builtin`, and the words of every other pattern.
fn textmate(value: &serde_json::Value, builtins: &mut Names, keywords: &mut Names) {
    match value {
        serde_json::Value::Object(map) => {
            let is_builtin = map
                .get("captures")
                .is_some_and(|c| c.to_string().contains("support.function.builtin"));
            for key in ["match", "begin"] {
                if let Some(regex) = map.get(key).and_then(|r| r.as_str()) {
                    let words = regex_words(regex);
                    if is_builtin {
                        builtins.extend(words);
                    } else {
                        keywords.extend(words);
                    }
                }
            }
            map.values().for_each(|v| textmate(v, builtins, keywords));
        }
        serde_json::Value::Array(items) => {
            items.iter().for_each(|v| textmate(v, builtins, keywords))
        }
        _ => {}
    }
}

/// The strings of `export const NAME = new Set([…]);` in a script.
fn js_set(text: &str, name: &str) -> Names {
    let head = format!("export const {name} = new Set([");
    let start = text
        .find(&head)
        .unwrap_or_else(|| panic!("lexer.mjs has `{head}`"));
    let end = start + text[start..].find("]);").expect("the set closes");
    quoted_words(&text[start..end])
}

/// The keywords (and type names) and builtins that completion offers at
/// each place a word of the language may be typed (`$0` is the cursor).
fn completions() -> (Names, Names) {
    const PLACES: &[&str] = &[
        "$0",
        "machine M {\n    $0\n}\n",
        "machine M {\n    input x: $0\n}\n",
        "machine M {\n    param p: $0\n}\n",
        "machine M {\n    param p: num = $0\n}\n",
        "machine M {\n    param p: num = 1 $0\n}\n",
        "machine M {\n    states A;\n    start A;\n    transition {\n        $0\n    }\n}\n",
        "machine M {\n    states A;\n    start A;\n    transition {\n        if (true) {\n            return A;\n        }\n        $0\n    }\n}\n",
        "machine M {\n    states A;\n    start A;\n    transition {\n        return $0\n    }\n}\n",
        "machine M {\n    states A;\n    start A;\n    transition {\n        let y = $0\n    }\n}\n",
    ];
    let (mut keywords, mut builtins) = (Names::new(), Names::new());
    for place in PLACES {
        let offset = place.find("$0").expect("a cursor");
        let source = place.replace("$0", "");
        let analysis = check::analyze(&source);
        let cx = CompletionContext {
            source: &source,
            analysis: &analysis,
            repairability: None,
            moment: None,
        };
        for item in completion::complete(&cx, offset).items {
            match item.kind {
                ItemKind::Keyword | ItemKind::Type => {
                    keywords.insert(item.label);
                }
                ItemKind::Builtin => {
                    builtins.insert(item.label);
                }
                _ => {}
            }
        }
    }
    (keywords, builtins)
}

#[test]
fn every_editor_list_of_builtins_and_keywords_is_cores() {
    let (builtins, keywords) = (builtins(), keywords());
    let mut report = Report::default();

    let (grammar_words, keyword_rules) = grammar();
    report.compare(
        "grammar/src/grammar.json",
        "keyword tokens",
        &grammar_words,
        &keywords,
    );

    for file in [
        "grammar/queries/highlights.scm",
        "editors/neovim/queries/rsm/highlights.scm",
    ] {
        let (found_builtins, found_keywords) = highlights(&read(file), &keyword_rules);
        report.compare(file, "builtins", &found_builtins, &builtins);
        report.compare(file, "keywords", &found_keywords, &keywords);
    }

    let file = "vscode-extension/syntaxes/rsm.tmLanguage.json";
    let json: serde_json::Value = serde_json::from_str(&read(file)).expect("the grammar is JSON");
    let (mut found_builtins, mut found_keywords) = (Names::new(), Names::new());
    textmate(&json, &mut found_builtins, &mut found_keywords);
    report.compare(file, "builtins", &found_builtins, &builtins);
    report.compare(file, "keywords", &found_keywords, &keywords);

    let file = "vscode-extension/test/grammar/lexer.mjs";
    let lexer = read(file);
    let mut found_keywords = js_set(&lexer, "KEYWORDS");
    found_keywords.extend(js_set(&lexer, "TYPES"));
    // The words it classifies one by one: `word === "state"`.
    for compared in lexer.split("word === \"").skip(1) {
        let word = compared.split('"').next().unwrap_or_default();
        if is_word(word) {
            found_keywords.insert(word.to_owned());
        }
    }
    report.compare(file, "builtins", &js_set(&lexer, "BUILTINS"), &builtins);
    report.compare(file, "keywords", &found_keywords, &keywords);

    let (found_keywords, found_builtins) = completions();
    report.compare(
        "core/src/ide/completion.rs",
        "builtins",
        &found_builtins,
        &builtins,
    );
    report.compare(
        "core/src/ide/completion.rs",
        "keywords",
        &found_keywords,
        &keywords,
    );

    assert!(
        report.0.is_empty(),
        "lists of the language's words that differ from core's `Builtin::ALL` \
         and `check::KEYWORDS`:\n{}",
        report.0.join("\n")
    );
}

#[test]
fn the_parsers_of_this_test_find_what_they_should() {
    assert_eq!(
        regex_words(r"\b(if|else)\b(?:\s+(?:(state)\b|([A-Za-z_][A-Za-z0-9_]*)))?"),
        ["else", "if", "state"].map(String::from).into()
    );
    let rules = BTreeMap::from([("pi".to_owned(), Names::from(["pi".to_owned()]))]);
    let (builtins, keywords) = highlights(
        "; \"comment\"\n(pi) @constant\n[\"if\"] @keyword\n((x) (#any-of? @function.builtin \"abs\" \"min\"))\n",
        &rules,
    );
    assert_eq!(builtins, Names::from(["abs".to_owned(), "min".to_owned()]));
    assert_eq!(keywords, Names::from(["if".to_owned(), "pi".to_owned()]));
}

/// The names in `'…'` (or `"…"`) right after each `lead` in `text`.
fn after(text: &str, lead: &str, quote: char) -> Names {
    text.match_indices(lead)
        .filter_map(|(i, _)| {
            let rest = text[i + lead.len()..].strip_prefix(quote)?;
            Some(rest[..rest.find(quote)?].to_owned())
        })
        .collect()
}

/// The server's `workspace/executeCommand` commands (`lsp/src/capabilities.rs`,
/// `pub const NAME: &str = "srtr.…";`) are the ones each editor calls:
/// the VS Code extension names them in `src/lsp_ext.ts`
/// (`export const NAME = "srtr.…";`), the Neovim plugin passes them to
/// `M.execute` or as `command =` in `lua/srtr/commands.lua`. A new server
/// command (issue 28's `srtr.generateCode`) fails here until both editors
/// offer it; an editor calling a command the server dropped fails too.
#[test]
fn every_editor_calls_every_server_command() {
    let server = after(&read("lsp/src/capabilities.rs"), ": &str = ", '"');
    assert!(
        server.contains("srtr.repair") && server.contains("srtr.generateCode"),
        "{server:?}"
    );
    let lsp_ext = read("vscode-extension/src/lsp_ext.ts");
    let vscode: Names = after(&lsp_ext, " = ", '"')
        .into_iter()
        .filter(|c| c.starts_with("srtr."))
        .collect();
    let lua = read("editors/neovim/lua/srtr/commands.lua");
    let mut neovim = after(&lua, "M.execute(buf, ", '\'');
    neovim.extend(after(&lua, "command = ", '\''));
    let mut report = Report::default();
    let owner = "the server (lsp/src/capabilities.rs)";
    report.compare_with(
        "vscode-extension/src/lsp_ext.ts",
        "server commands",
        &vscode,
        &server,
        owner,
    );
    report.compare_with(
        "editors/neovim/lua/srtr/commands.lua",
        "server commands",
        &neovim,
        &server,
        owner,
    );
    assert!(report.0.is_empty(), "{}", report.0.join("\n"));
}
