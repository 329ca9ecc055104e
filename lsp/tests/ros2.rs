//! The server on a ROS 2 recording (SPEC §5.1): `samples/ros2` is the run
//! of `samples/fig3` recorded by rosbags on six topics, so lenses, inlay
//! hints, hovers and the timestep list must say what they say on fig3's
//! own trace, read through the recording's indexes instead.

mod support;

use serde_json::{Value, json};
use support::{TestClient, copy_of, full_capabilities, uri};
use tokio::io::{DuplexStream, ReadHalf, WriteHalf};

type Client = TestClient<ReadHalf<DuplexStream>, WriteHalf<DuplexStream>>;

const FIG3: &str = include_str!("../../samples/fig3/attacker.rsm");

fn start() -> Client {
    let (client_end, server_end) = tokio::io::duplex(1 << 20);
    let (server_read, server_write) = tokio::io::split(server_end);
    tokio::spawn(srtr_lsp::serve(server_read, server_write));
    let (read, write) = tokio::io::split(client_end);
    TestClient::new(read, write)
}

fn position(text: &str, needle: &str) -> Value {
    let offset = text.find(needle).expect("the needle is there");
    let line = text[..offset].matches('\n').count();
    let column = text[..offset]
        .rsplit('\n')
        .next()
        .unwrap_or("")
        .encode_utf16()
        .count();
    json!({ "line": line, "character": column })
}

/// What the server says on the machine of the sample at `relative`: the
/// lens titles, the inlay hint labels, the hover over `return KICK`, and
/// the timestep list.
async fn answers(relative: &str) -> (Vec<Value>, Vec<Value>, Value, Value) {
    let (_dir, root) = copy_of(relative);
    let mut client = start();
    client.initialize(full_capabilities(), &root).await;
    let machine = client.open(&root.join("attacker.rsm"), "rsm").await;
    client.diagnostics(&uri(&root.join("srtr.toml"))).await;
    let lenses = client
        .request(
            "textDocument/codeLens",
            json!({ "textDocument": { "uri": machine } }),
        )
        .await;
    let hints = client
        .request(
            "textDocument/inlayHint",
            json!({ "textDocument": { "uri": machine }, "range": { "start": { "line": 0, "character": 0 }, "end": { "line": 99, "character": 0 } } }),
        )
        .await;
    let hover = client
        .request(
            "textDocument/hover",
            json!({ "textDocument": { "uri": machine }, "position": position(FIG3, "return KICK") }),
        )
        .await;
    let listing = client
        .request(
            "workspace/executeCommand",
            json!({ "command": "srtr.listTimesteps", "arguments": [{ "uri": machine }] }),
        )
        .await;
    let titles = lenses
        .as_array()
        .expect("lenses")
        .iter()
        .map(|l| l["command"]["title"].clone())
        .collect();
    let labels = hints
        .as_array()
        .expect("hints")
        .iter()
        .map(|h| h["label"].clone())
        .collect();
    (titles, labels, hover["contents"].clone(), listing)
}

#[tokio::test]
async fn a_recording_answers_as_its_trace_does() {
    let (titles, labels, hover, listing) = answers("samples/ros2").await;
    let (fig3_titles, fig3_labels, fig3_hover, fig3_listing) = answers("samples/fig3").await;
    assert_eq!(titles, fig3_titles);
    assert_eq!(titles[0], "run1 t=5: GOTO → GOTO, expected KICK ✗");
    assert_eq!(labels, fig3_labels);
    assert_eq!(hover, fig3_hover);
    // The same timesteps and states, each with its time on the recording.
    let steps = &listing["traces"][0]["timesteps"];
    let fig3_steps = &fig3_listing["traces"][0]["timesteps"];
    assert_eq!(steps.as_array().map(Vec::len), Some(9), "{listing}");
    for (step, fig3_step) in steps
        .as_array()
        .expect("steps")
        .iter()
        .zip(fig3_steps.as_array().expect("steps"))
    {
        assert_eq!(step["t"], fig3_step["t"]);
        assert_eq!(step["state"], fig3_step["state"]);
        assert_eq!(step["time"], json!(fig3_step["t"].as_f64().expect("a t")));
        assert!(fig3_step.get("time").is_none(), "{fig3_step}");
    }
    // The correction, given by time, resolves to t = 5.
    assert_eq!(listing["corrections"][0]["t"], 5);
    assert_eq!(listing["corrections"][0]["time"], 5.0);
}

#[tokio::test]
async fn the_repair_edits_the_machine_and_its_deployed_parameters_together() {
    let (_dir, root) = copy_of("samples/ros2");
    let mut client = start();
    client.initialize(full_capabilities(), &root).await;
    let machine = client.open(&root.join("attacker.rsm"), "rsm").await;
    client.diagnostics(&uri(&root.join("srtr.toml"))).await;
    client.forget();
    let result = client
        .request(
            "workspace/executeCommand",
            json!({ "command": "srtr.repair", "arguments": [{ "uri": machine }] }),
        )
        .await;
    assert_eq!(result["applied"], true, "{result}");
    let apply = client
        .server_requests
        .iter()
        .find(|r| r["method"] == "workspace/applyEdit")
        .expect("an applyEdit request");
    let changes = &apply["params"]["edit"]["changes"];
    let yaml_path = root.join("config/attacker.yaml");
    let yaml = std::fs::read_to_string(&yaml_path).expect("reads");
    let machine_text = std::fs::read_to_string(root.join("attacker.rsm")).expect("reads");
    let repaired_machine = support::apply_edits(
        &machine_text,
        changes[&machine].as_array().expect("machine edits"),
    );
    let repaired_yaml = support::apply_edits(
        &yaml,
        changes[&uri(&yaml_path)].as_array().expect("YAML edits"),
    );
    // The same new value in both, and nothing else changed in the YAML.
    let new_value = repaired_machine
        .lines()
        .find_map(|l| l.trim().strip_prefix("param maxDist = "))
        .and_then(|rest| rest.split_whitespace().next())
        .expect("maxDist");
    assert_ne!(new_value, "80", "{repaired_machine}");
    assert_eq!(
        repaired_yaml,
        yaml.replacen("max_dist: 80.0", &format!("max_dist: {new_value}"), 1),
        "{repaired_yaml}"
    );
}

#[tokio::test]
async fn a_timestep_is_selected_by_time_on_a_recording() {
    let (_dir, root) = copy_of("samples/ros2");
    let mut client = start();
    client.initialize(full_capabilities(), &root).await;
    let machine = client.open(&root.join("attacker.rsm"), "rsm").await;
    client.diagnostics(&uri(&root.join("srtr.toml"))).await;
    // samples/ros2 ticks once a second: 6.5 s is the tick at 6 s.
    let status = client
        .request(
            "workspace/executeCommand",
            json!({ "command": "srtr.selectTimestep", "arguments": [{ "uri": machine, "trace": "run1", "time": 6.5 }] }),
        )
        .await;
    assert_eq!(status["trace"], "run1", "{status}");
    assert_eq!(status["t"], 6, "{status}");
    let error = client
        .request_raw(
            "workspace/executeCommand",
            json!({ "command": "srtr.selectTimestep", "arguments": [{ "uri": machine, "trace": "run1", "time": 500.0 }] }),
        )
        .await;
    let message = error["error"]["message"].as_str().unwrap_or_default();
    assert!(
        message.contains("time 500 s is after the end of the recording (8.000 s)"),
        "{error}"
    );
}
