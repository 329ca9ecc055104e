//! `srtr lsp`, the binary, over its stdin and stdout: the same protocol the
//! in-process tests drive, through a real process, ending with a clean exit.

#[path = "common/lsp.rs"]
mod lsp;
#[path = "../lsp/tests/support/mod.rs"]
mod support;

use std::process::Stdio;
use std::time::Duration;

use serde_json::json;
use support::{fig3_copy, full_capabilities};

#[tokio::test]
async fn the_binary_serves_fig3_and_exits_on_request() {
    let (_dir, root) = fig3_copy();
    let (mut child, mut client) = lsp::start(Stdio::piped());

    let result = client.initialize(full_capabilities(), &root).await;
    // `full_capabilities` registers no formatting: the server announces it.
    let support = srtr_lsp::capabilities::ClientSupport::default();
    let expected = serde_json::to_value(srtr_lsp::capabilities::server_capabilities(&support))
        .expect("serializes");
    assert_eq!(result["capabilities"], expected);
    assert_eq!(result["serverInfo"]["name"], "srtr");
    assert_eq!(result["serverInfo"]["version"], env!("CARGO_PKG_VERSION"));

    let machine = client.open(&root.join("attacker.rsm"), "rsm").await;
    let diagnostics = client.diagnostics_of(&machine, 1).await;
    assert_eq!(diagnostics[0]["code"], "unrepairable-parameter");
    let project = support::uri(&root.join("srtr.toml"));
    let diagnostics = client.diagnostics(&project).await;
    assert_eq!(diagnostics[0]["code"], "violated-correction");

    let text = std::fs::read_to_string(root.join("attacker.rsm")).expect("reads");
    let offset = text.find("return KICK").expect("there");
    let line = text[..offset].matches('\n').count();
    let character = offset - text[..offset].rfind('\n').map_or(0, |i| i + 1);
    let hover = client
        .request(
            "textDocument/hover",
            json!({ "textDocument": { "uri": machine }, "position": { "line": line, "character": character } }),
        )
        .await;
    let markdown = hover["contents"]["value"].as_str().expect("markdown");
    assert!(
        markdown.starts_with("**run1 t=5: GOTO → GOTO, expected KICK ✗**"),
        "{markdown}"
    );

    // A malformed request is an error response, and the server goes on.
    let response = client
        .request_raw(
            "textDocument/hover",
            json!({ "textDocument": { "uri": 42 } }),
        )
        .await;
    assert_eq!(response["error"]["code"], -32602);
    let symbols = client
        .request(
            "textDocument/documentSymbol",
            json!({ "textDocument": { "uri": machine } }),
        )
        .await;
    assert_eq!(symbols[0]["name"], "Attacker");

    client.shutdown().await;
    let status = tokio::time::timeout(Duration::from_secs(10), child.wait())
        .await
        .expect("the server exits after `exit`")
        .expect("waits");
    assert!(status.success(), "{status}");
}

#[tokio::test]
async fn closing_stdin_ends_the_server() {
    let (mut child, client) = lsp::start(Stdio::null());
    // Its input closes.
    drop(client);
    let status = tokio::time::timeout(Duration::from_secs(10), child.wait())
        .await
        .expect("the server exits when its input closes")
        .expect("waits");
    assert!(status.code().is_some(), "{status}");
}
