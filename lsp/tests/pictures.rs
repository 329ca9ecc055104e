//! The pictures the editors show (SPEC §8): `srtr.stateGraph` and
//! `srtr.timeline` return SVG, parsed here as XML, with what an editor
//! needs to make them clickable.

mod support;

use serde_json::{Value, json};
use support::{TestClient, fig3_copy, full_capabilities};
use tokio::io::{DuplexStream, ReadHalf, WriteHalf};

type Client = TestClient<ReadHalf<DuplexStream>, WriteHalf<DuplexStream>>;

fn start() -> Client {
    let (client_end, server_end) = tokio::io::duplex(1 << 20);
    let (server_read, server_write) = tokio::io::split(server_end);
    tokio::spawn(srtr_lsp::serve(server_read, server_write));
    let (read, write) = tokio::io::split(client_end);
    TestClient::new(read, write)
}

async fn command(client: &mut Client, command: &str, argument: Value) -> Value {
    client
        .request_raw(
            "workspace/executeCommand",
            json!({ "command": command, "arguments": [argument] }),
        )
        .await
}

/// The values of attribute `name` in `svg`, in document order.
fn attributes(svg: &str, name: &str) -> Vec<String> {
    let document = roxmltree::Document::parse(svg).expect("the SVG is well-formed XML");
    document
        .descendants()
        .filter_map(|n| n.attribute(name).map(str::to_owned))
        .collect()
}

#[tokio::test]
async fn the_state_graph_and_the_timeline_as_svg() {
    let (_dir, root) = fig3_copy();
    let mut client = start();
    client.initialize(full_capabilities(), &root).await;
    let machine = client.open(&root.join("attacker.rsm"), "rsm").await;
    client.diagnostics(&machine).await;
    // The project's diagnostics come once the project (and its traces) is
    // loaded; before, a graph with a trace has no project to read.
    client
        .diagnostics(&support::uri(&root.join("srtr.toml")))
        .await;

    let graph = command(&mut client, "srtr.stateGraph", json!({ "uri": machine })).await;
    let result = &graph["result"];
    let svg = result["svg"].as_str().expect("svg");
    assert_eq!(
        attributes(svg, "data-state"),
        ["START", "GOTO", "KICK", "END"]
    );
    // Where each state is declared: `states START, GOTO, KICK, END;` on
    // line 2 (0-based).
    assert_eq!(
        result["states"][1],
        json!({
            "name": "GOTO",
            "range": { "start": { "line": 2, "character": 16 }, "end": { "line": 2, "character": 20 } },
            "start": false,
            "final": false,
            "unreachable": false,
        })
    );

    let traced = command(
        &mut client,
        "srtr.stateGraph",
        json!({ "uri": machine, "trace": "run1" }),
    )
    .await;
    let svg = traced["result"]["svg"]
        .as_str()
        .unwrap_or_else(|| panic!("{traced}"));
    assert!(svg.contains("✗ t=5: expect KICK"), "{svg}");
    assert_eq!(attributes(svg, "data-t"), ["5"]);

    // Now: the correction is violated; no repair, nothing changes.
    let now = command(&mut client, "srtr.timeline", json!({ "uri": machine })).await;
    let result = &now["result"];
    assert_eq!(result["trace"], "run1");
    assert_eq!(result["elements"], 9);
    assert_eq!(result["changed"], json!([]));
    let svg = result["svg"].as_str().expect("svg");
    assert_eq!(
        attributes(svg, "data-t"),
        ["0", "1", "2", "3", "4", "5", "6", "7", "8"]
    );
    assert!(svg.contains(">✗</text>"), "{svg}");

    // With the repair: t=5 (the correction) and t=6..8 change.
    let repaired = command(
        &mut client,
        "srtr.timeline",
        json!({ "uri": machine, "repaired": true }),
    )
    .await;
    let result = &repaired["result"];
    assert_eq!(result["changed"], json!([5, 6, 7, 8]), "{repaired}");
    assert_eq!(result["status"], "repaired");
    assert!(result["svg"].as_str().expect("svg").contains(">✓</text>"));

    let unknown = command(
        &mut client,
        "srtr.timeline",
        json!({ "uri": machine, "trace": "run9" }),
    )
    .await;
    assert_eq!(
        unknown["error"]["message"],
        "no trace `run9`: the project's traces are `run1`"
    );
}

#[tokio::test]
async fn no_graph_of_a_machine_with_errors() {
    let (_dir, root) = fig3_copy();
    let mut client = start();
    client.initialize(full_capabilities(), &root).await;
    let path = root.join("broken.rsm");
    let machine = client
        .open_text(
            &path,
            "rsm",
            "machine M { states A; transition { return B; } }\n",
        )
        .await;
    client.diagnostics(&machine).await;
    let graph = command(&mut client, "srtr.stateGraph", json!({ "uri": machine })).await;
    assert_eq!(
        graph["error"]["message"],
        "the machine has errors; fix them to see its graph"
    );
}
