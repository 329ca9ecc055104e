//! `srtr eval`: the machine run over a trace, from the built binary.

mod common;

use common::{srtr, stderr, stdout};

const RATIO: &str = "tests/fixtures/eval/ratio.rsm";
const RATIO_TRACE: &str = "tests/fixtures/eval/ratio.jsonl";

#[test]
fn fig3_runs_every_timestep_and_exits_0() {
    let output = srtr(&["eval", "samples/fig3"]);
    assert_eq!(output.status.code(), Some(0), "{}", stderr(&output));
    let out = stdout(&output);
    let lines: Vec<&str> = out.lines().collect();
    assert_eq!(lines.len(), 9, "{out}");
    assert_eq!(lines[0], "t=0 START -> GOTO");
    assert_eq!(lines[5], "t=5 GOTO -> GOTO");
}

#[test]
fn set_changes_a_parameter_for_the_run_only() {
    // The paper's repair: with maxDist above 80 the robot kicks at τ5.
    let output = srtr(&[
        "eval",
        "samples/fig3",
        "--trace",
        "run1",
        "--set",
        "maxDist=80.01",
        "--from",
        "5",
        "--to",
        "5",
        "--format",
        "json",
    ]);
    assert_eq!(output.status.code(), Some(0), "{}", stderr(&output));
    let json: serde_json::Value = serde_json::from_str(&stdout(&output)).expect("JSON");
    assert_eq!(
        json,
        serde_json::json!([{"t": 5, "state": "GOTO", "next": "KICK"}])
    );
}

#[test]
fn run_time_errors_are_reported_per_timestep_and_exit_1() {
    let output = srtr(&["eval", RATIO, "--trace", RATIO_TRACE, "--format", "json"]);
    assert_eq!(output.status.code(), Some(1), "{}", stderr(&output));
    let json: serde_json::Value = serde_json::from_str(&stdout(&output)).expect("JSON");
    assert_eq!(
        json,
        serde_json::json!([
            {"t": 0, "state": "LOW", "next": "LOW"},
            {"t": 1, "state": "LOW", "next": "HIGH"},
            {"t": 2, "state": "HIGH", "error": "division by zero at tests/fixtures/eval/ratio.rsm:11:13"},
            {"t": 4, "state": "HIGH", "error": "the trace element has no input `d` at tests/fixtures/eval/ratio.rsm:6:9"},
            {"t": 5, "state": "HIGH", "next": "LOW"},
        ])
    );
    let output = srtr(&["eval", RATIO, "--trace", RATIO_TRACE]);
    assert_eq!(output.status.code(), Some(1));
    assert_eq!(
        stdout(&output),
        "t=0 LOW -> LOW\nt=1 LOW -> HIGH\n\
         t=2 HIGH error: division by zero at tests/fixtures/eval/ratio.rsm:11:13\n\
         t=4 HIGH error: the trace element has no input `d` at tests/fixtures/eval/ratio.rsm:6:9\n\
         t=5 HIGH -> LOW\n"
    );
    assert_eq!(
        stderr(&output),
        "error: the machine failed at 2 of 5 timesteps\n"
    );
}

#[test]
fn mcap_traces_are_walked_too() {
    let output = srtr(&["eval", "samples/attacker", "--trace", "train0", "--to", "2"]);
    assert_eq!(output.status.code(), Some(0), "{}", stderr(&output));
    assert_eq!(stdout(&output).lines().count(), 3, "{}", stdout(&output));
}

#[test]
fn an_empty_range_is_an_empty_list() {
    let output = srtr(&["eval", "samples/fig3", "--from", "100", "--format", "json"]);
    assert_eq!(output.status.code(), Some(0), "{}", stderr(&output));
    assert_eq!(stdout(&output), "[]\n");
}

#[test]
fn usage_errors_exit_2_and_say_what_was_expected() {
    let output = srtr(&["eval", "samples/fig3", "--set", "nope=1"]);
    assert_eq!(output.status.code(), Some(2));
    assert_eq!(
        stderr(&output),
        "error: `--set nope=…`: machine Attacker has no parameter `nope` (it has `aimMargin`, `maxDist`, `viewAng`, `kickTimeout`)\n"
    );
    let output = srtr(&["eval", "samples/fig3", "--set", "maxDist=abc"]);
    assert_eq!(output.status.code(), Some(2));
    assert!(
        stderr(&output).contains("expected a finite number for `maxDist`, found `abc`"),
        "{}",
        stderr(&output)
    );
    let output = srtr(&["eval", "samples/fig3", "--from", "5", "--to", "2"]);
    assert_eq!(output.status.code(), Some(2));
    assert!(stderr(&output).contains("`--from 5` is after `--to 2`"));
    let output = srtr(&[
        "eval",
        RATIO,
        "--trace",
        "tests/fixtures/eval/missing.jsonl",
    ]);
    assert_eq!(output.status.code(), Some(2));
    assert!(
        stderr(&output).contains("tests/fixtures/eval/missing.jsonl"),
        "{}",
        stderr(&output)
    );
}

#[test]
fn a_malformed_trace_names_its_line_and_exits_2() {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("eval-malformed");
    std::fs::create_dir_all(&dir).expect("scratch folder");
    let trace = dir.join("bad.jsonl");
    std::fs::write(
        &trace,
        "{\"t\": 0, \"state\": \"LOW\", \"inputs\": {\"x\": 1, \"d\": 2}}\n{\"t\": 1, \"sta\n",
    )
    .expect("write the trace");
    let output = srtr(&["eval", RATIO, "--trace", trace.to_str().expect("UTF-8")]);
    assert_eq!(output.status.code(), Some(2));
    assert!(
        stderr(&output).contains("bad.jsonl:2: malformed JSON"),
        "{}",
        stderr(&output)
    );
}

#[test]
fn from_and_to_take_times_on_a_recording() {
    // samples/ros2 ticks once a second: 2.5 s is t = 2, 5 s is t = 5.
    let output = srtr(&["eval", "samples/ros2", "--from", "2.5s", "--to", "5s"]);
    assert_eq!(output.status.code(), Some(0), "{}", stderr(&output));
    let ts: Vec<String> = stdout(&output)
        .lines()
        .map(|l| l.split(' ').next().unwrap_or_default().to_owned())
        .collect();
    assert_eq!(ts, ["t=2", "t=3", "t=4", "t=5"]);
    let output = srtr(&["eval", "samples/ros2", "--from", "99s"]);
    assert_eq!(output.status.code(), Some(2), "{}", stdout(&output));
    assert!(
        stderr(&output).contains("--from 99s: trace `run1`"),
        "{}",
        stderr(&output)
    );
    // A trace of srtr's own has no times.
    let output = srtr(&["eval", "samples/fig3", "--to", "3s"]);
    assert_eq!(output.status.code(), Some(2), "{}", stdout(&output));
    assert!(
        stderr(&output).contains("name the timestep instead"),
        "{}",
        stderr(&output)
    );
}
