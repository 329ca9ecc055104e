//! Deployed parameters in the server (SPEC §6.1, §8): drift between the
//! machine and its ROS 2 parameters file shows as diagnostics on both
//! files, whether the YAML is open or not, with a quick fix on each side
//! for each direction; fixing one side clears both.

mod support;

use serde_json::{Value, json};
use support::{TestClient, apply_edits, copy_of, full_capabilities, uri};
use tokio::io::{DuplexStream, ReadHalf, WriteHalf};

type Client = TestClient<ReadHalf<DuplexStream>, WriteHalf<DuplexStream>>;

fn start() -> Client {
    let (client_end, server_end) = tokio::io::duplex(1 << 20);
    let (server_read, server_write) = tokio::io::split(server_end);
    tokio::spawn(srtr_lsp::serve(server_read, server_write));
    let (read, write) = tokio::io::split(client_end);
    TestClient::new(read, write)
}

/// The `param-drift` diagnostics of a publication.
fn drift(diagnostics: &[Value]) -> Vec<Value> {
    diagnostics
        .iter()
        .filter(|d| d["code"] == "param-drift")
        .cloned()
        .collect()
}

/// Waits for diagnostics of `uri` for which `holds`, skipping others.
async fn diagnostics_until(
    client: &mut Client,
    uri: &str,
    holds: impl Fn(&[Value]) -> bool,
) -> Vec<Value> {
    loop {
        let diagnostics = client.diagnostics(uri).await;
        if holds(&diagnostics) {
            return diagnostics;
        }
    }
}

async fn quick_fixes(client: &mut Client, uri: &str, diagnostic: &Value) -> Vec<Value> {
    let actions = client
        .request(
            "textDocument/codeAction",
            json!({
                "textDocument": { "uri": uri },
                "range": diagnostic["range"],
                "context": { "diagnostics": [diagnostic] },
            }),
        )
        .await;
    actions
        .as_array()
        .expect("actions")
        .iter()
        .filter(|a| a["kind"] == "quickfix")
        .cloned()
        .collect()
}

#[tokio::test]
async fn drift_shows_on_both_files_with_a_fix_for_each_side() {
    let (_dir, root) = copy_of("tests/fixtures/deploy");
    let yaml_path = root.join("config/attacker.yaml");
    let yaml_text = std::fs::read_to_string(&yaml_path)
        .expect("reads")
        .replace("max_dist: 80.0", "max_dist: 79.5");
    std::fs::write(&yaml_path, &yaml_text).expect("writes");
    let machine_text = std::fs::read_to_string(root.join("attacker.rsm")).expect("reads");

    let mut client = start();
    client.initialize(full_capabilities(), &root).await;
    let machine = client.open(&root.join("attacker.rsm"), "rsm").await;
    let yaml = uri(&yaml_path);

    // The parameters file is not open: its diagnostics come all the same.
    let on_yaml = drift(&client.diagnostics(&yaml).await);
    assert_eq!(
        on_yaml,
        [json!({
            "range": { "start": { "line": 7, "character": 21 }, "end": { "line": 7, "character": 25 } },
            "severity": 1,
            "code": "param-drift",
            "source": "srtr",
            "message": "deployed `kick.max_dist` is 79.5, but `maxDist` is 80 in attacker.rsm:18:19\nnote: `srtr repair --write` keeps both in step; take one side's value to end the drift",
            "relatedInformation": [{
                "location": { "uri": yaml, "range": { "start": { "line": 7, "character": 21 }, "end": { "line": 7, "character": 25 } } },
                "message": "the machine has 80",
            }],
        })]
    );
    let on_machine =
        drift(&diagnostics_until(&mut client, &machine, |d| !drift(d).is_empty()).await);
    assert_eq!(on_machine.len(), 1, "{on_machine:?}");
    assert_eq!(
        on_machine[0]["message"],
        "`maxDist` is 80, but the deployed `kick.max_dist` is 79.5 in config/attacker.yaml:8:22"
    );
    assert_eq!(
        on_machine[0]["range"],
        json!({ "start": { "line": 17, "character": 18 }, "end": { "line": 17, "character": 20 } })
    );

    // On the machine: both directions.
    let fixes = quick_fixes(&mut client, &machine, &on_machine[0]).await;
    let titles: Vec<&str> = fixes.iter().filter_map(|f| f["title"].as_str()).collect();
    assert_eq!(
        titles,
        [
            "Use the .rsm value (80.0) in attacker.yaml",
            "Use the deployed value (79.5) in attacker.rsm"
        ]
    );
    let to_yaml = fixes[0]["edit"]["changes"][&yaml]
        .as_array()
        .expect("an edit of the YAML");
    assert_eq!(
        apply_edits(&yaml_text, to_yaml),
        yaml_text.replace("max_dist: 79.5", "max_dist: 80.0")
    );
    let to_machine = fixes[1]["edit"]["changes"][&machine]
        .as_array()
        .expect("an edit of the machine");
    assert_eq!(
        apply_edits(&machine_text, to_machine),
        machine_text.replace("maxDist = 80 in", "maxDist = 79.5 in")
    );

    // The YAML opened: the same fixes on its side.
    client.open_text(&yaml_path, "yaml", &yaml_text).await;
    let on_yaml = drift(&diagnostics_until(&mut client, &yaml, |d| !drift(d).is_empty()).await);
    let fixes = quick_fixes(&mut client, &yaml, &on_yaml[0]).await;
    let titles: Vec<&str> = fixes.iter().filter_map(|f| f["title"].as_str()).collect();
    assert_eq!(
        titles,
        [
            "Use the .rsm value (80.0) in attacker.yaml",
            "Use the deployed value (79.5) in attacker.rsm"
        ]
    );
    let to_yaml = fixes[0]["edit"]["changes"][&yaml]
        .as_array()
        .expect("an edit of the YAML");
    let fixed = apply_edits(&yaml_text, to_yaml);

    // Taking the fix in the editor (unsaved) ends the drift on both files.
    client
        .notify(
            "textDocument/didChange",
            json!({
                "textDocument": { "uri": yaml, "version": 2 },
                "contentChanges": [{ "text": fixed }],
            }),
        )
        .await;
    let on_yaml = client.diagnostics_of(&yaml, 2).await;
    assert!(drift(&on_yaml).is_empty(), "{on_yaml:?}");
    diagnostics_until(&mut client, &machine, |d| drift(d).is_empty()).await;
    client.shutdown().await;
}

/// The deploy fixture opened with `capabilities`, then its parameters file
/// changed on disk (`kick.timeout` 2.0 → 2.5), which the client tells the
/// server when `tell` (as a client that watches files does): the drift must
/// show on the YAML file and on the machine within 10 s.
async fn drift_after_a_change_on_disk(capabilities: Value, tell: bool) {
    let (_dir, root) = copy_of("tests/fixtures/deploy");
    let yaml_path = root.join("config/attacker.yaml");
    let mut client = start();
    client.initialize(capabilities, &root).await;
    let machine = client.open(&root.join("attacker.rsm"), "rsm").await;
    let yaml = uri(&yaml_path);
    let first = client.diagnostics(&yaml).await;
    assert!(first.is_empty(), "{first:?}");
    let text = std::fs::read_to_string(&yaml_path).expect("reads");
    std::fs::write(&yaml_path, text.replace("timeout: 2.0", "timeout: 2.5")).expect("writes");
    if tell {
        client
            .notify(
                "workspace/didChangeWatchedFiles",
                json!({ "changes": [{ "uri": yaml, "type": 2 }] }),
            )
            .await;
    }
    let seen = tokio::time::timeout(std::time::Duration::from_secs(10), async {
        let on_yaml = diagnostics_until(&mut client, &yaml, |d| !d.is_empty()).await;
        let on_machine = diagnostics_until(&mut client, &machine, |d| !drift(d).is_empty()).await;
        (on_yaml, on_machine)
    })
    .await;
    let (on_yaml, on_machine) = seen.expect("the server saw the change within 10 s");
    assert_eq!(
        on_yaml[0]["message"]
            .as_str()
            .and_then(|m| m.lines().next()),
        Some("deployed `kick.timeout` is 2.5, but `kickTimeout` is 2 in attacker.rsm:20:23")
    );
    assert_eq!(drift(&on_machine).len(), 1);
    client.shutdown().await;
}

#[tokio::test]
async fn a_parameters_file_changed_on_disk_is_read_again() {
    drift_after_a_change_on_disk(full_capabilities(), true).await;
}

/// A client that cannot watch files (Neovim 0.7; 0.11 on Linux) sends no
/// `didChangeWatchedFiles`: the server sees the parameters file change on
/// disk itself, as after a repair saved to a YAML file no srtr buffer shows.
#[tokio::test]
async fn a_parameters_file_changed_on_disk_is_seen_by_a_client_that_cannot_watch_files() {
    let mut capabilities = full_capabilities();
    capabilities["workspace"]
        .as_object_mut()
        .expect("workspace capabilities")
        .remove("didChangeWatchedFiles");
    drift_after_a_change_on_disk(capabilities, false).await;
}
