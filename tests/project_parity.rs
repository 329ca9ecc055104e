//! `srtr check` and `srtr lsp` on the same broken projects report the same
//! project diagnostics: every one on `srtr.toml` and on the parameters file
//! of `[deploy]`, compared by code, message and range. The server has the
//! machine open (its text as on disk) when there is one, the project file
//! otherwise. Both come from one function of core (`view::ProjectView::
//! project_diagnostics`); this holds them to it.

#[path = "common/lsp.rs"]
mod lsp;
#[path = "../lsp/tests/support/mod.rs"]
mod support;

use std::path::Path;
use std::process::{Command, Stdio};

use serde_json::Value;
use support::{copy_of, full_capabilities, uri};

/// A diagnostic as both sides can say it: code, message (without the
/// notes the server adds below it), and range (0-based lines and
/// columns; the fixtures are ASCII, so UTF-16 and characters agree).
type Said = (String, String, (u64, u64), (u64, u64));

fn cli(root: &Path) -> Vec<(String, Said)> {
    let output = Command::new(env!("CARGO_BIN_EXE_srtr"))
        .args(["check", "--format", "json"])
        .arg(root)
        .output()
        .expect("srtr runs");
    let all: Value = serde_json::from_slice(&output.stdout).unwrap_or_else(|e| {
        panic!(
            "not JSON ({e}): {}",
            String::from_utf8_lossy(&output.stderr)
        )
    });
    let number = |d: &Value, key: &str| d[key].as_u64().expect("a number") - 1;
    all.as_array()
        .expect("a list")
        .iter()
        .map(|d| {
            (
                d["file"].as_str().expect("a file").to_owned(),
                (
                    d["code"].as_str().expect("a code").to_owned(),
                    d["message"].as_str().expect("a message").to_owned(),
                    (number(d, "line"), number(d, "column")),
                    (number(d, "end_line"), number(d, "end_column")),
                ),
            )
        })
        .collect()
}

fn served(diagnostics: &[Value]) -> Vec<Said> {
    let position = |p: &Value| {
        (
            p["line"].as_u64().expect("a line"),
            p["character"].as_u64().expect("a character"),
        )
    };
    diagnostics
        .iter()
        .map(|d| {
            (
                d["code"].as_str().expect("a code").to_owned(),
                d["message"]
                    .as_str()
                    .and_then(|m| m.split("\nnote: ").next())
                    .expect("a message")
                    .to_owned(),
                position(&d["range"]["start"]),
                position(&d["range"]["end"]),
            )
        })
        .collect()
}

/// The CLI's and the server's diagnostics of `srtr.toml` (and of
/// `deployed`, relative to the project, if given) after `change` of a copy
/// of `sample`; asserts they are the same and that `expected` codes are
/// among the project's.
async fn parity(sample: &str, deployed: Option<&str>, change: impl Fn(&Path), expected: &[&str]) {
    let (_dir, root) = copy_of(sample);
    change(&root);
    let toml = root.join("srtr.toml");
    let checked = cli(&root);
    let of = |file: &Path| -> Vec<Said> {
        let name = file.file_name().expect("a name").to_string_lossy();
        checked
            .iter()
            .filter(|(f, _)| Path::new(f).ends_with(&*name))
            .map(|(_, d)| d.clone())
            .collect()
    };

    let (_child, mut client) = lsp::start(Stdio::null());
    client.initialize(full_capabilities(), &root).await;
    let machine = root.join("attacker.rsm");
    if machine.exists() {
        client.open(&machine, "rsm").await;
    } else {
        client.open(&toml, "toml").await;
    }
    let project = served(&client.diagnostics(&uri(&toml)).await);
    assert_eq!(project, of(&toml), "{sample}: srtr.toml");
    let codes: Vec<&str> = project.iter().map(|d| d.0.as_str()).collect();
    for code in expected {
        assert!(codes.contains(code), "{sample}: {code} not in {project:?}");
    }
    if let Some(deployed) = deployed {
        let file = root.join(deployed);
        let served = served(&client.diagnostics(&uri(&file)).await);
        assert_eq!(served, of(&file), "{sample}: {deployed}");
    }
    client.shutdown().await;
}

fn edit(root: &Path, file: &str, from: &str, to: &str) {
    let path = root.join(file);
    let text = std::fs::read_to_string(&path).expect("reads");
    assert!(text.contains(from), "{file} has no {from:?}");
    std::fs::write(&path, text.replacen(from, to, 1)).expect("writes");
}

#[tokio::test]
async fn a_machine_with_a_syntax_error_leaves_the_corrections_unchecked() {
    parity(
        "samples/fig3",
        None,
        |root| edit(root, "attacker.rsm", "transition", "transition {"),
        &["unchecked-corrections"],
    )
    .await;
}

#[tokio::test]
async fn a_correction_naming_an_unknown_trace() {
    parity(
        "samples/fig3",
        None,
        |root| edit(root, "srtr.toml", "trace = \"run1\"", "trace = \"run2\""),
        &["invalid-project"],
    )
    .await;
}

#[tokio::test]
async fn a_trace_file_that_is_missing() {
    parity(
        "samples/fig3",
        None,
        |root| std::fs::remove_file(root.join("traces/run1.jsonl")).expect("removes"),
        &["invalid-project"],
    )
    .await;
}

#[tokio::test]
async fn a_correction_past_the_end_of_its_trace() {
    parity(
        "samples/fig3",
        None,
        |root| edit(root, "srtr.toml", "t = 5", "t = 500"),
        &["invalid-project"],
    )
    .await;
}

#[tokio::test]
async fn a_correction_expecting_no_state_of_the_machine() {
    parity(
        "samples/fig3",
        None,
        |root| edit(root, "srtr.toml", "expect = \"KICK\"", "expect = \"KIKC\""),
        &["invalid-project"],
    )
    .await;
}

#[tokio::test]
async fn a_violated_correction() {
    parity("samples/fig3", None, |_| {}, &["violated-correction"]).await;
}

#[tokio::test]
async fn a_project_file_with_errors() {
    parity(
        "samples/fig3",
        None,
        |root| {
            edit(
                root,
                "srtr.toml",
                "penalty = 1.0",
                "penalty = -1.0\nspeed = 2",
            )
        },
        &["invalid-project"],
    )
    .await;
}

#[tokio::test]
async fn a_machine_that_is_missing() {
    parity(
        "samples/fig3",
        None,
        |root| std::fs::remove_file(root.join("attacker.rsm")).expect("removes"),
        &["invalid-project"],
    )
    .await;
}

#[tokio::test]
async fn a_parameters_file_that_is_no_parameters_file() {
    parity(
        "tests/fixtures/deploy",
        Some("config/attacker.yaml"),
        |root| {
            std::fs::write(root.join("config/attacker.yaml"), "- just\n- a list\n").expect("writes")
        },
        &["invalid-project"],
    )
    .await;
}

#[tokio::test]
async fn a_parameters_file_with_a_string_and_a_drift() {
    parity(
        "tests/fixtures/deploy",
        Some("config/attacker.yaml"),
        |root| {
            edit(
                root,
                "config/attacker.yaml",
                "max_dist: 80.0",
                "max_dist: 79.5",
            );
            edit(
                root,
                "config/attacker.yaml",
                "timeout: 2.0",
                "timeout: \"2.0\"",
            );
        },
        &[],
    )
    .await;
}

#[tokio::test]
async fn a_deploy_section_naming_a_node_the_file_lacks() {
    parity(
        "tests/fixtures/deploy",
        Some("config/attacker.yaml"),
        |root| {
            edit(
                root,
                "srtr.toml",
                "node = \"attacker\"",
                "node = \"defender\"",
            )
        },
        &["invalid-project"],
    )
    .await;
}

#[tokio::test]
async fn a_machine_with_a_syntax_error_and_a_parameters_file() {
    parity(
        "tests/fixtures/deploy",
        Some("config/attacker.yaml"),
        |root| edit(root, "attacker.rsm", "transition", "transition {"),
        &["unchecked-corrections"],
    )
    .await;
}
