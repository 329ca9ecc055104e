//! The server (`srtr lsp`, the binary) on ROS 2 bags that srtr did not
//! write: `tests/interop/ros2_bags.py` writes them with `rosbags` and
//! computes the elements srtr must read by zero-order hold. For a late
//! topic with `initial`, a header stamp `as = "seconds"` and zstd
//! message compression in both storages, the server lists exactly the
//! expected elements (their `t`, state and time), selects a timestep by
//! time as the CLI resolves it, and hovers each input with the expected
//! value there.

mod common;
#[path = "common/lsp.rs"]
mod lsp;
#[path = "../lsp/tests/support/mod.rs"]
mod support;

use std::path::{Path, PathBuf};
use std::process::Stdio;

use serde_json::{Value, json};
use support::{full_capabilities, uri};

/// A recording of `ros2_bags.py write ARGS…` in a fresh folder.
fn write_bag(name: &str, args: &[&str]) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("ros2_server_{name}"));
    common::write_ros2_bag(&dir, args);
    dir
}

fn expected(dir: &Path) -> Vec<Value> {
    std::fs::read_to_string(dir.join("expected.jsonl"))
        .expect("read")
        .lines()
        .map(|line| serde_json::from_str(line).expect("JSON"))
        .collect()
}

/// The position of input `name`'s name in its declaration in `text`.
fn input_position(text: &str, name: &str) -> Value {
    let offset = text.find(&format!("input {name}:")).expect("declared") + "input ".len();
    let line = text[..offset].matches('\n').count();
    let column = text[..offset].rsplit('\n').next().unwrap_or("").len();
    json!({ "line": line, "character": column })
}

/// Whether `shown`, a value as the hover shows it (numbers to six
/// significant digits, a vec2 as `(x, y)`), is `value`.
fn shows(shown: &str, value: &Value) -> bool {
    let close = |text: &str, want: &Value| {
        let (Ok(got), Some(want)) = (text.trim().parse::<f64>(), want.as_f64()) else {
            return false;
        };
        (got - want).abs() <= 1e-5 * want.abs().max(1e-3)
    };
    match value {
        Value::Bool(b) => shown == b.to_string(),
        Value::Array(xy) => shown
            .strip_prefix('(')
            .and_then(|rest| rest.strip_suffix(')'))
            .and_then(|inner| inner.split_once(", "))
            .is_some_and(|(x, y)| close(x, &xy[0]) && close(y, &xy[1])),
        other => close(shown, other),
    }
}

/// Opens the bag's project in a server and checks what it lists, selects
/// and hovers against expected.jsonl.
async fn answers_as_expected(dir: &Path) {
    let wanted = expected(dir);
    assert!(wanted.len() > 10, "{wanted:?}");
    let cache = dir.join("cache");
    let (_child, mut client) = lsp::start_with(Stdio::null(), &[("XDG_CACHE_HOME", &cache)]);
    client.initialize(full_capabilities(), dir).await;
    let machine_path = dir.join("m.rsm");
    let text = std::fs::read_to_string(&machine_path).expect("read");
    let machine = client.open(&machine_path, "rsm").await;
    // The bag's corrections are there to be repaired; nothing else is wrong.
    let diagnostics = client.diagnostics(&uri(&dir.join("srtr.toml"))).await;
    assert!(
        diagnostics
            .iter()
            .all(|d| d["code"] == "violated-correction"),
        "{diagnostics:?}"
    );
    let listing = client
        .request(
            "workspace/executeCommand",
            json!({ "command": "srtr.listTimesteps", "arguments": [{ "uri": machine }] }),
        )
        .await;
    let steps = listing["traces"][0]["timesteps"]
        .as_array()
        .unwrap_or_else(|| panic!("timesteps: {listing}"));
    let listed: Vec<(u64, &str, f64)> = steps
        .iter()
        .map(|s| {
            (
                s["t"].as_u64().expect("t"),
                s["state"].as_str().expect("a state"),
                s["time"].as_f64().expect("a time"),
            )
        })
        .collect();
    let want: Vec<(u64, &str, f64)> = wanted
        .iter()
        .map(|e| {
            (
                e["t"].as_u64().expect("t"),
                e["state"].as_str().expect("a state"),
                e["stamp"].as_f64().expect("a stamp"),
            )
        })
        .collect();
    assert_eq!(listed, want);
    // A few elements, each selected by its time (a tick's own time names
    // that tick), then every input hovered there.
    for element in wanted.iter().step_by(wanted.len() / 4) {
        let t = element["t"].as_u64().expect("t");
        let status = client
            .request(
                "workspace/executeCommand",
                json!({ "command": "srtr.selectTimestep", "arguments": [{ "uri": machine, "trace": "run", "time": element["stamp"] }] }),
            )
            .await;
        assert_eq!(status["t"], t, "{status}");
        for (name, value) in element["inputs"].as_object().expect("inputs") {
            let hover = client
                .request(
                    "textDocument/hover",
                    json!({ "textDocument": { "uri": machine }, "position": input_position(&text, name) }),
                )
                .await;
            let markdown = hover["contents"]["value"].as_str().unwrap_or_default();
            let at = format!("At run t={t}: `");
            let shown = markdown
                .rfind(&at)
                .map(|i| markdown[i + at.len()..].trim_end_matches('`'));
            assert!(
                shown.is_some_and(|shown| shows(shown, value)),
                "{name} at t={t}, expected {value}: {hover}"
            );
        }
    }
}

#[tokio::test]
async fn a_late_topic_with_an_initial_value() {
    let dir = write_bag(
        "late_initial",
        &["--writer", "rosbags-mcap", "--variant", "late-initial"],
    );
    let first = &expected(&dir)[0];
    assert_eq!(
        (first["t"].as_u64(), &first["inputs"]["enabled"]),
        (Some(0), &json!(false))
    );
    answers_as_expected(&dir).await;
}

#[tokio::test]
async fn a_header_stamp_as_seconds() {
    let dir = write_bag(
        "stamp_seconds",
        &["--writer", "rosbags-mcap", "--variant", "stamp-seconds"],
    );
    answers_as_expected(&dir).await;
}

#[tokio::test]
async fn message_compressed_bags_of_both_storages() {
    for writer in ["rosbags-mcap", "rosbags-sqlite3"] {
        let dir = write_bag(
            &format!("message_{writer}"),
            &["--writer", writer, "--compression", "message"],
        );
        answers_as_expected(&dir).await;
    }
}

#[tokio::test]
async fn a_file_compressed_db3() {
    let dir = write_bag(
        "file_sqlite3",
        &["--writer", "rosbags-sqlite3", "--compression", "file"],
    );
    answers_as_expected(&dir).await;
    assert!(
        dir.join("cache/srtr/rosbag2").is_dir(),
        "decompressed into the server's cache"
    );
}
