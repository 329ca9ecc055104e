//! MCAP files agree with an independent implementation, Python's `mcap`
//! package (installed by scripts/test): it reads what srtr writes, and srtr
//! reads what it writes following SPEC §5 — the same repair either way.

use std::process::Output;

mod common;

use common::{arg, run};

fn ok(output: &Output) -> String {
    let text = format!("{}{}", common::stdout(output), common::stderr(output));
    assert_eq!(output.status.code(), Some(0), "{text}");
    text
}

fn python(args: &[&str]) -> Output {
    common::python3().args(args).output().expect("python3 runs")
}

fn scratch(name: &str) -> std::path::PathBuf {
    common::fig3_copy(&format!("mcap_interop_{name}"))
}

const SCRIPT: &str = "tests/interop/mcap_interop.py";
const SRTR: &str = env!("CARGO_BIN_EXE_srtr");

#[test]
fn python_reads_what_srtr_writes() {
    let dir = scratch("python_reads");
    let mcap = dir.join("traces/run1.mcap");
    ok(&run(
        SRTR,
        &[
            "trace",
            "convert",
            arg(&dir.join("traces/run1.jsonl")),
            arg(&mcap),
            "--machine",
            arg(&dir),
        ],
    ));
    let out = ok(&python(&[SCRIPT, "read", arg(&mcap), "9"]));
    assert!(out.contains("ok: 9 messages"), "{out}");
}

#[test]
fn srtr_reads_what_python_writes() {
    let dir = scratch("srtr_reads");
    let mcap = dir.join("traces/python.mcap");
    ok(&python(&[
        SCRIPT,
        "write",
        arg(&dir.join("traces/run1.jsonl")),
        arg(&mcap),
        "/attacker/trace",
    ]));
    let info = ok(&run(
        SRTR,
        &["trace", "info", arg(&mcap), "--topic", "/attacker/trace"],
    ));
    assert!(info.contains("elements  9 (t = 0..=8)"), "{info}");
    // The same repair as from the JSONL form, through a project naming the topic.
    let toml = std::fs::read_to_string(dir.join("srtr.toml")).expect("read");
    std::fs::write(
        dir.join("srtr.toml"),
        toml.replace(
            "run1 = \"traces/run1.jsonl\"",
            "run1 = { path = \"traces/python.mcap\", topic = \"/attacker/trace\" }",
        ),
    )
    .expect("write");
    let report = ok(&run(SRTR, &["repair", arg(&dir), "--format", "json"]));
    let json: serde_json::Value = serde_json::from_str(report.trim_end()).expect("JSON");
    assert_eq!(json["changes"][0]["param"], "maxDist");
    assert_eq!(json["changes"][0]["new"], 80.01);
    assert_eq!(json["impact"][0]["examined"], 8);
}
