//! `srtr trace info|schema|convert`, and the same results from the JSON Lines
//! and MCAP forms of one trace.

use std::path::Path;
use std::process::Output;

mod common;

use common::{arg, root, srtr, stderr, stdout};

fn scratch(name: &str) -> std::path::PathBuf {
    common::fig3_copy(&format!("trace_cli_{name}"))
}

fn json(output: &Output) -> serde_json::Value {
    serde_json::from_slice(&output.stdout)
        .unwrap_or_else(|e| panic!("JSON on stdout ({e}): {}{}", stdout(output), stderr(output)))
}

#[test]
fn info_summarises_the_sample_trace() {
    let output = srtr(&["trace", "info", "samples/fig3/traces/run1.jsonl"]);
    assert_eq!(output.status.code(), Some(0), "{}", stderr(&output));
    let out = stdout(&output);
    assert!(out.contains("elements  9 (t = 0..=8)"), "{out}");
    assert!(out.contains("GOTO ×8, START ×1"), "{out}");
    assert!(out.contains("ballLoc: vec2"), "{out}");
    assert!(out.contains("duration  8.000 s"), "{out}");

    let output = srtr(&[
        "trace",
        "info",
        "samples/fig3/traces/run1.jsonl",
        "--format",
        "json",
    ]);
    let info = json(&output);
    assert_eq!(info["elements"], 9);
    assert_eq!(info["t_first"], 0);
    assert_eq!(info["t_last"], 8);
    assert_eq!(info["states"]["GOTO"], 8);
    assert_eq!(info["format"], "jsonl");
}

#[test]
fn schema_describes_the_machines_element() {
    let output = srtr(&["trace", "schema", "samples/fig3"]);
    assert_eq!(output.status.code(), Some(0), "{}", stderr(&output));
    let schema = json(&output);
    assert_eq!(schema["title"], "Attacker");
    assert_eq!(
        schema["properties"]["state"]["enum"],
        serde_json::json!(["START", "GOTO", "KICK", "END"])
    );
    assert_eq!(
        schema["properties"]["inputs"]["properties"]["time"]["type"],
        "number"
    );
    assert_eq!(
        schema["properties"]["inputs"]["properties"]["ballLoc"]["type"],
        "array"
    );
}

#[test]
fn convert_round_trips_and_refuses_to_overwrite() {
    let dir = scratch("round_trip");
    let jsonl = dir.join("traces/run1.jsonl");
    let mcap = dir.join("traces/run1.mcap");
    let back = dir.join("traces/back.jsonl");
    let output = srtr(&[
        "trace",
        "convert",
        arg(&jsonl),
        arg(&mcap),
        "--machine",
        arg(&dir),
    ]);
    assert_eq!(output.status.code(), Some(0), "{}", stderr(&output));
    let output = srtr(&["trace", "convert", arg(&mcap), arg(&back)]);
    assert_eq!(output.status.code(), Some(0), "{}", stderr(&output));
    // Compared as trace elements: `30` and `30.0` are the same number.
    let parse = |path: &Path| -> Vec<srtr_core::trace::TraceElement> {
        std::fs::read_to_string(path)
            .expect("read")
            .lines()
            .map(|l| serde_json::from_str(l).expect("JSON line"))
            .collect()
    };
    assert_eq!(parse(&jsonl), parse(&back));

    let output = srtr(&["trace", "info", arg(&mcap), "--format", "json"]);
    let info = json(&output);
    assert_eq!(info["elements"], 9);
    assert_eq!(info["format"], "mcap");

    // An existing output is kept unless --force.
    let output = srtr(&["trace", "convert", arg(&jsonl), arg(&back)]);
    assert_eq!(output.status.code(), Some(2));
    assert!(
        stderr(&output).contains("exists; pass --force"),
        "{}",
        stderr(&output)
    );
    let leftovers: Vec<_> = std::fs::read_dir(dir.join("traces"))
        .expect("list")
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().contains("srtr-tmp"))
        .collect();
    assert!(leftovers.is_empty());
}

#[test]
fn repair_and_residual_agree_on_jsonl_and_mcap() {
    let dir = scratch("same_results");
    let jsonl = dir.join("traces/run1.jsonl");
    let mcap = dir.join("traces/run1.mcap");
    let output = srtr(&["trace", "convert", arg(&jsonl), arg(&mcap)]);
    assert_eq!(output.status.code(), Some(0), "{}", stderr(&output));
    let run = |trace: &str| {
        let toml = std::fs::read_to_string(root().join("samples/fig3/srtr.toml")).expect("read");
        std::fs::write(
            dir.join("srtr.toml"),
            toml.replace("traces/run1.jsonl", trace),
        )
        .expect("write");
        let mut repair = json(&srtr(&["repair", arg(&dir), "--format", "json"]));
        repair["solve_ms"] = serde_json::Value::Null;
        let residual = json(&srtr(&[
            "residual",
            arg(&dir),
            "--at",
            "5",
            "--format",
            "json",
        ]));
        (repair, residual)
    };
    let from_jsonl = run("traces/run1.jsonl");
    let from_mcap = run("traces/run1.mcap");
    assert_eq!(from_jsonl, from_mcap);
    assert_eq!(from_mcap.0["changes"][0]["new"], 80.01);
}

#[test]
fn bad_traces_name_the_file() {
    let dir = scratch("bad");
    let bad = dir.join("traces/bad.mcap");
    std::fs::write(&bad, b"\x89MCAP0\r\nthis is not an mcap file").expect("write");
    let output = srtr(&["trace", "info", arg(&bad)]);
    assert_eq!(output.status.code(), Some(2));
    assert!(stderr(&output).contains("bad.mcap"), "{}", stderr(&output));
    let output = srtr(&["trace", "info", arg(&dir.join("attacker.rsm"))]);
    assert_eq!(output.status.code(), Some(2));
    assert!(
        stderr(&output).contains(
            "cannot tell the trace format: expected a file ending in `.jsonl`, `.ndjson` or `.mcap`"
        ),
        "{}",
        stderr(&output)
    );
}
