//! The CLI and the language server on the same project give the same
//! answers: the gate's diagnostics, the residual at a timestep, and the
//! repair with the reason each correction stays violated. One test drives
//! `srtr check`, `srtr residual` and `srtr repair` and `srtr lsp`.

#[path = "common/lsp.rs"]
mod lsp;
#[path = "../lsp/tests/support/mod.rs"]
mod support;

use std::collections::BTreeSet;
use std::process::{Command, Stdio};

use serde_json::{Value, json};
use support::{fig3_copy, full_capabilities, uri};

fn cli(args: &[&str]) -> Value {
    let output = Command::new(env!("CARGO_BIN_EXE_srtr"))
        .args(args)
        .output()
        .expect("srtr runs");
    serde_json::from_slice(&output.stdout).unwrap_or_else(|e| {
        panic!(
            "srtr {args:?}: not JSON ({e}): {}",
            String::from_utf8_lossy(&output.stderr)
        )
    })
}

#[tokio::test]
async fn the_cli_and_the_server_agree_on_one_project() {
    let (_dir, root) = fig3_copy();
    // A second correction that no values can satisfy (START always goes
    // on to GOTO), and a penalty so small that the first is not worth its
    // change: both stay violated, each for its own reason.
    let toml = std::fs::read_to_string(root.join("srtr.toml")).expect("reads");
    let toml = toml.replace("penalty = 1.0", "penalty = 1e-12")
        + "\n[[corrections]]\ntrace = \"run1\"\nt = 0\nexpect = \"END\"\n";
    std::fs::write(root.join("srtr.toml"), &toml).expect("writes");
    let path = root.to_str().expect("a UTF-8 path");

    let (_child, mut client) = lsp::start(Stdio::null());
    client.initialize(full_capabilities(), &root).await;
    let machine = client.open(&root.join("attacker.rsm"), "rsm").await;

    // The gate's diagnostics of the project file.
    let project = uri(&root.join("srtr.toml"));
    let served: BTreeSet<(String, String, u64)> = client
        .diagnostics(&project)
        .await
        .iter()
        .map(|d| {
            (
                d["code"].as_str().unwrap_or_default().to_owned(),
                // The server adds the notes below the message.
                d["message"]
                    .as_str()
                    .and_then(|m| m.lines().next())
                    .unwrap_or_default()
                    .to_owned(),
                d["range"]["start"]["line"].as_u64().unwrap_or_default() + 1,
            )
        })
        .collect();
    let checked: BTreeSet<(String, String, u64)> = cli(&["check", "--format", "json", path])
        .as_array()
        .expect("a list")
        .iter()
        .filter(|d| d["file"].as_str().is_some_and(|f| f.ends_with("srtr.toml")))
        .map(|d| {
            (
                d["code"].as_str().unwrap_or_default().to_owned(),
                d["message"].as_str().unwrap_or_default().to_owned(),
                d["line"].as_u64().unwrap_or_default(),
            )
        })
        .collect();
    assert_eq!(served.len(), 2, "{served:?}");
    assert_eq!(served, checked);

    // The residual at the first correction, the server's default selection.
    let residual = cli(&["residual", path, "--at", "5", "--format", "json"]);
    let shown = client
        .request(
            "workspace/executeCommand",
            json!({ "command": "srtr.showResidual", "arguments": [{ "uri": machine }] }),
        )
        .await;
    let text = residual["residual"].as_str().expect("a residual");
    assert!(!text.is_empty());
    assert!(
        shown["text"].as_str().expect("text").ends_with(text),
        "{shown}\n---\n{text}"
    );

    // The repair: nothing worth changing, and the same reason for each
    // correction.
    let repair = cli(&["repair", path, "--format", "json"]);
    assert_eq!(repair["status"], "unchanged");
    let reasons: Vec<String> = repair["corrections"]
        .as_array()
        .expect("corrections")
        .iter()
        .map(|c| {
            format!(
                "{} t={}: {}",
                c["trace"].as_str().expect("trace"),
                c["t"],
                c["reason"].as_str().expect("a reason")
            )
        })
        .collect();
    assert_eq!(reasons.len(), 2);
    assert!(
        reasons[1].contains("it can only return GOTO"),
        "{reasons:?}"
    );
    let actions = client
        .request(
            "textDocument/codeAction",
            json!({
                "textDocument": { "uri": machine },
                "range": { "start": { "line": 0, "character": 0 }, "end": { "line": 0, "character": 0 } },
                "context": { "diagnostics": [] },
            }),
        )
        .await;
    let action = actions
        .as_array()
        .expect("actions")
        .iter()
        .find(|a| a["kind"] == "refactor.rewrite.repair")
        .expect("a repair action")
        .clone();
    let action = if action.get("disabled").is_some() || action.get("edit").is_some() {
        action
    } else {
        client.request("codeAction/resolve", action).await
    };
    assert_eq!(
        action["disabled"]["reason"].as_str().expect("disabled"),
        format!(
            "changing nothing is the best repair (penalty 1e-12): {}",
            reasons.join("; ")
        )
    );

    client.shutdown().await;
}
