//! Generated code in the server (SPEC §9, issue 28): a file of `[codegen]`
//! that is not what `srtr codegen` writes shows `codegen-stale` on
//! `srtr.toml`, with a quick fix running `srtr.generateCode`; the command
//! writes the files through `workspace/applyEdit` (creating a missing one
//! when the client can); and the diagnostic goes when the file on disk
//! changes to what codegen writes.

mod support;

use std::path::Path;

use serde_json::{Value, json};
use support::{TestClient, apply_edits, fig3_copy, full_capabilities, uri};
use tokio::io::{DuplexStream, ReadHalf, WriteHalf};

type Client = TestClient<ReadHalf<DuplexStream>, WriteHalf<DuplexStream>>;

fn start() -> Client {
    let (client_end, server_end) = tokio::io::duplex(1 << 20);
    let (server_read, server_write) = tokio::io::split(server_end);
    tokio::spawn(srtr_lsp::serve(server_read, server_write));
    let (read, write) = tokio::io::split(client_end);
    TestClient::new(read, write)
}

fn stale(diagnostics: &[Value]) -> Vec<Value> {
    diagnostics
        .iter()
        .filter(|d| d["code"] == "codegen-stale")
        .cloned()
        .collect()
}

/// Waits for diagnostics of `uri` for which `holds`, skipping others.
async fn diagnostics_until(
    client: &mut Client,
    uri: &str,
    holds: impl Fn(&[Value]) -> bool,
) -> Vec<Value> {
    let wait = async {
        loop {
            let diagnostics = client.diagnostics(uri).await;
            if holds(&diagnostics) {
                return diagnostics;
            }
        }
    };
    tokio::time::timeout(std::time::Duration::from_secs(20), wait)
        .await
        .expect("the diagnostics come within 20 s")
}

/// The fig3 sample with `[codegen]` naming `attacker.hpp`, written as
/// `stale` when given.
fn project(root: &Path, stale: Option<&str>) {
    let toml = root.join("srtr.toml");
    let text = std::fs::read_to_string(&toml).expect("reads");
    std::fs::write(
        &toml,
        format!("{text}\n[codegen]\ncpp = \"attacker.hpp\"\n"),
    )
    .expect("writes");
    if let Some(stale) = stale {
        std::fs::write(root.join("attacker.hpp"), stale).expect("writes");
    }
}

/// What `srtr codegen` writes for the fig3 machine.
fn expected(root: &Path) -> String {
    let text = std::fs::read_to_string(root.join("attacker.rsm")).expect("reads");
    let analysis = srtr_core::analyze(&text);
    let machine = analysis.runnable().expect("fig3 checks clean");
    srtr_core::codegen::cpp(
        machine,
        &srtr_core::codegen::Source::of("attacker.rsm", &text, None),
    )
    .expect("generates")
}

#[tokio::test]
async fn a_stale_generated_file_is_fixed_by_the_command_and_seen_on_disk() {
    let (_dir, root) = fig3_copy();
    project(&root, Some("// an old port kept by hand\n"));
    let mut client = start();
    client.initialize(full_capabilities(), &root).await;
    client.open(&root.join("attacker.rsm"), "rsm").await;
    let toml = uri(&root.join("srtr.toml"));
    let on_toml = diagnostics_until(&mut client, &toml, |d| !stale(d).is_empty()).await;
    let diagnostic = stale(&on_toml).remove(0);
    assert_eq!(diagnostic["severity"], 1, "{diagnostic}");
    assert!(
        diagnostic["message"]
            .as_str()
            .is_some_and(|m| m.starts_with("`attacker.hpp` is not what `srtr codegen` writes")),
        "{diagnostic}"
    );

    // The quick fix on it runs the command with the project.
    let actions = client
        .request(
            "textDocument/codeAction",
            json!({
                "textDocument": { "uri": toml },
                "range": diagnostic["range"],
                "context": { "diagnostics": [diagnostic] },
            }),
        )
        .await;
    let fix = actions
        .as_array()
        .and_then(|a| a.iter().find(|a| a["kind"] == "quickfix"))
        .cloned()
        .expect("a quick fix");
    assert_eq!(fix["command"]["command"], "srtr.generateCode", "{fix}");
    let answer = client
        .request(
            "workspace/executeCommand",
            json!({
                "command": fix["command"]["command"],
                "arguments": fix["command"]["arguments"],
            }),
        )
        .await;
    assert_eq!(answer["applied"], true, "{answer}");
    assert_eq!(answer["summary"], "generated `attacker.hpp`", "{answer}");
    let apply = client.server_request("workspace/applyEdit").await;
    let hpp = uri(&root.join("attacker.hpp"));
    assert_eq!(answer["files"], json!([hpp]), "{answer}");
    let edits = apply["params"]["edit"]["changes"][&hpp]
        .as_array()
        .cloned()
        .expect("an edit of attacker.hpp");
    let generated = apply_edits("// an old port kept by hand\n", &edits);
    assert_eq!(generated, expected(&root));

    // The client writes it (the test stands in for the editor's save) and
    // tells the server: the diagnostic goes.
    std::fs::write(root.join("attacker.hpp"), &generated).expect("writes");
    client
        .notify(
            "workspace/didChangeWatchedFiles",
            json!({ "changes": [{ "uri": hpp, "type": 2 }] }),
        )
        .await;
    diagnostics_until(&mut client, &toml, |d| stale(d).is_empty()).await;

    // Current files: nothing to write.
    let again = client
        .request(
            "workspace/executeCommand",
            json!({ "command": "srtr.generateCode", "arguments": [{ "project": root.join("srtr.toml") }] }),
        )
        .await;
    assert_eq!(again["applied"], false, "{again}");
    assert_eq!(again["summary"], "every generated file is up to date");
    client.shutdown().await;
}

/// A file that does not exist is created with its content when the
/// client can create files through an edit, and named with the CLI
/// command that writes it when it cannot.
#[tokio::test]
async fn a_missing_generated_file_is_created_or_said() {
    let (_dir, root) = fig3_copy();
    project(&root, None);
    let mut capabilities = full_capabilities();
    capabilities["workspace"]["workspaceEdit"] =
        json!({ "documentChanges": true, "resourceOperations": ["create"] });
    let mut client = start();
    client.initialize(capabilities, &root).await;
    let machine = client.open(&root.join("attacker.rsm"), "rsm").await;
    let toml = uri(&root.join("srtr.toml"));
    let on_toml = diagnostics_until(&mut client, &toml, |d| !stale(d).is_empty()).await;
    assert!(
        stale(&on_toml)[0]["message"]
            .as_str()
            .is_some_and(|m| m.starts_with("`attacker.hpp` does not exist")),
        "{on_toml:?}"
    );
    let answer = client
        .request(
            "workspace/executeCommand",
            json!({ "command": "srtr.generateCode", "arguments": [{ "uri": machine }] }),
        )
        .await;
    assert_eq!(answer["applied"], true, "{answer}");
    let apply = client.server_request("workspace/applyEdit").await;
    let hpp = uri(&root.join("attacker.hpp"));
    let operations = apply["params"]["edit"]["documentChanges"]
        .as_array()
        .cloned()
        .expect("operations");
    assert_eq!(operations[0]["kind"], "create", "{operations:?}");
    assert_eq!(operations[0]["uri"], hpp);
    assert_eq!(operations[1]["textDocument"]["uri"], hpp);
    let edits = operations[1]["edits"].as_array().cloned().expect("edits");
    assert_eq!(apply_edits("", &edits), expected(&root));
    client.shutdown().await;

    // Without resource operations: an error that says what writes it.
    let mut client = start();
    client.initialize(full_capabilities(), &root).await;
    let machine = client.open(&root.join("attacker.rsm"), "rsm").await;
    diagnostics_until(&mut client, &toml, |d| !stale(d).is_empty()).await;
    let refused = client
        .request_raw(
            "workspace/executeCommand",
            json!({ "command": "srtr.generateCode", "arguments": [{ "uri": machine }] }),
        )
        .await;
    assert_eq!(
        refused["error"]["message"],
        "this editor cannot create files through an edit: `attacker.hpp` does not exist \
         (`srtr codegen attacker.rsm --lang cpp -o attacker.hpp` writes it)",
        "{refused}"
    );
    client.shutdown().await;
}
