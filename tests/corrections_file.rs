//! `corrections = "corrections.jsonl"` (SPEC §6): corrections from a file
//! of JSON Lines, checked by the gate and used by the repair like those of
//! `[[corrections]]`; every problem names the file's line.

mod common;

use common::{arg, srtr, stdout};
use std::path::{Path, PathBuf};

/// The fig3 sample with its corrections moved to `corrections.jsonl`
/// holding `lines`.
fn project(name: &str, lines: &str) -> PathBuf {
    let dir = common::fig3_copy(&format!("corrections_file_{name}"));
    let toml = std::fs::read_to_string(dir.join("srtr.toml")).expect("read");
    let head = toml.split("[[corrections]]").next().expect("head");
    let toml = head.replace(
        "machine = \"attacker.rsm\"",
        "machine = \"attacker.rsm\"\ncorrections = \"corrections.jsonl\"",
    );
    std::fs::write(dir.join("srtr.toml"), toml).expect("write");
    std::fs::write(dir.join("corrections.jsonl"), lines).expect("write");
    dir
}

fn output_of(args: &[&str]) -> (Option<i32>, String) {
    let output = srtr(args);
    let mut text = stdout(&output);
    text += &String::from_utf8_lossy(&output.stderr);
    (output.status.code(), text)
}

fn check(dir: &Path) -> (Option<i32>, String) {
    output_of(&["check", arg(dir)])
}

#[test]
fn the_gate_evaluates_the_files_corrections_and_names_their_lines() {
    let dir = project(
        "gate",
        "{\"trace\": \"run1\", \"t\": 4, \"expect\": \"GOTO\"}\n\n\
         {\"trace\": \"run1\", \"t\": 5, \"expect\": \"KICK\", \"note\": \"right in front\"}\n",
    );
    let (code, out) = check(&dir);
    assert_eq!(code, Some(1), "{out}");
    assert!(
        out.contains(
            "correction violated: at run1 t=5 (corrections.jsonl line 3) the machine returns `GOTO`, not `KICK`"
        ),
        "{out}"
    );
    assert!(out.contains("the correction says: right in front"), "{out}");
    assert!(out.contains("(2 corrections): 1 error"), "{out}");
}

#[test]
fn expect_not_from_the_file_is_checked_too() {
    let dir = project(
        "expect_not",
        "{\"trace\": \"run1\", \"t\": 5, \"expect_not\": \"GOTO\"}\n",
    );
    let (code, out) = check(&dir);
    assert_eq!(code, Some(1), "{out}");
    assert!(
        out.contains("at run1 t=5 (corrections.jsonl line 1) the machine returns `GOTO`, which the correction rules out (not GOTO)"),
        "{out}"
    );
    // Satisfied: no error.
    std::fs::write(
        dir.join("corrections.jsonl"),
        "{\"trace\": \"run1\", \"t\": 5, \"expect_not\": [\"KICK\"]}\n",
    )
    .expect("write");
    let (code, out) = check(&dir);
    assert_eq!(code, Some(0), "{out}");
    assert!(out.contains("(1 correction): no problems found"), "{out}");
}

#[test]
fn the_repair_uses_the_files_corrections_as_the_tables_ones() {
    let dir = project(
        "repair",
        "{\"trace\": \"run1\", \"t\": 5, \"expect\": \"KICK\"}\n",
    );
    let (code, out) = output_of(&["repair", arg(&dir)]);
    assert_eq!(code, Some(0), "{out}");
    assert!(out.contains("maxDist  80 → 80.01"), "{out}");
    let (code, out) = output_of(&["repair", "samples/fig3"]);
    assert_eq!(code, Some(0), "{out}");
    assert!(out.contains("maxDist  80 → 80.01"), "{out}");
}

#[test]
fn every_problem_of_a_line_names_it() {
    let cases = [
        (
            "{\"trace\": \"run1\", \"t\": 5}",
            "`corrections.jsonl` line 1: missing key `expect`",
        ),
        (
            "{\"trace\": \"run1\", \"t\": 5, \"expct\": \"KICK\"}",
            "line 1: unknown key `expct`",
        ),
        (
            "{\"trace\": \"run1\", \"t\": 5, \"expct\": \"KICK\"}",
            "did you mean `expect`?",
        ),
        (
            "{\"trace\": \"run2\", \"t\": 5, \"expect\": \"KICK\"}",
            "line 1: correction names trace `run2`, which `[traces]` does not define (defined: run1)",
        ),
        (
            "{\"trace\": \"run1\", \"t\": -5, \"expect\": \"KICK\"}",
            "line 1: `t` must be a non-negative integer, found `-5`",
        ),
        (
            "{\"trace\": \"run1\", \"t\": 5, \"expect\": \"KIK\"}",
            "line 1: `KIK` is not a state of `Attacker`",
        ),
        (
            "{\"trace\": \"run1\", \"t\": 99, \"expect\": \"KICK\"}",
            "line 1: trace `run1` has no t 99",
        ),
        (
            "[1, 2]",
            "line 1: expected an object with `trace`, `t` and `expect`, found an array",
        ),
        ("{\"trace\": \"run1\", ", "line 1: expected a JSON object"),
        (
            "{\"trace\": \"run1\", \"t\": 5, \"expect\": \"KICK\"}\n{\"trace\": \"run1\", \"t\": 5, \"expect\": \"GOTO\"}",
            "line 2: a second correction for trace `run1` at t 5; the first is on line 1",
        ),
    ];
    for (i, (lines, expected)) in cases.iter().enumerate() {
        let dir = project(&format!("bad{i}"), lines);
        let (code, out) = check(&dir);
        assert_eq!(code, Some(1), "{lines}: {out}");
        assert!(
            out.contains(expected),
            "{lines}: expected {expected:?} in\n{out}"
        );
        // Reported at the value that names the file.
        assert!(out.contains("srtr.toml:3:15"), "{lines}: {out}");
    }
}

#[test]
fn a_missing_file_a_fifo_and_a_line_without_end_are_refused() {
    let dir = project("missing", "");
    std::fs::remove_file(dir.join("corrections.jsonl")).expect("remove");
    let (code, out) = check(&dir);
    assert_eq!(code, Some(1), "{out}");
    assert!(
        out.contains("cannot read the corrections file `corrections.jsonl`"),
        "{out}"
    );

    let dir = project("fifo", "");
    std::fs::remove_file(dir.join("corrections.jsonl")).expect("remove");
    let status = std::process::Command::new("mkfifo")
        .arg(dir.join("corrections.jsonl"))
        .status()
        .expect("mkfifo");
    assert!(status.success());
    let (code, out) = check(&dir);
    assert_eq!(code, Some(1), "{out}");
    assert!(out.contains("cannot read the corrections file"), "{out}");

    let long = format!("{{\"note\": \"{}\"", "x".repeat(200 << 10));
    let dir = project("long", &long);
    let (code, out) = check(&dir);
    assert_eq!(code, Some(1), "{out}");
    assert!(
        out.contains("line 1: the line is longer than 64 KiB"),
        "{out}"
    );
    assert!(
        out.len() < 4096,
        "the line is not quoted whole: {} bytes",
        out.len()
    );
}

#[test]
fn a_file_outside_the_repository_is_not_read() {
    let dir = project("outside", "");
    let toml = std::fs::read_to_string(dir.join("srtr.toml")).expect("read");
    std::fs::write(
        dir.join("srtr.toml"),
        toml.replace("\"corrections.jsonl\"", "\"/etc/passwd\""),
    )
    .expect("write");
    let (code, out) = check(&dir);
    assert_eq!(code, Some(1), "{out}");
    assert!(!out.contains("root:"), "{out}");
    assert!(out.contains("srtr.toml:3:15"), "{out}");
}

/// 100,000 corrections (6 MiB, over the 4 MiB a `srtr.toml` may be, which
/// is why the file exists) over a trace of as many elements: the gate
/// reads and evaluates every one, and names a bad one by its line.
#[test]
fn a_hundred_thousand_corrections_load_from_the_file() {
    use std::fmt::Write;
    const N: usize = 100_000;
    let mut lines = String::new();
    let mut trace = String::new();
    for t in 0..N {
        // The robot 10..60 from the ball, facing it: the machine goes to it.
        let x = -(10.0 + (t % 50) as f64);
        let _ = writeln!(
            trace,
            "{{\"t\": {t}, \"state\": \"GOTO\", \"inputs\": {{\"ballLoc\": [30, 40], \"robotLoc\": [{x}, 0], \"robotAng\": 0, \"targetAng\": 0.05, \"time\": {t}}}, \"vars\": {{\"lastKick\": 2, \"timeInKick\": 0}}}}"
        );
        let _ = writeln!(
            lines,
            "{{\"trace\": \"run1\", \"t\": {t}, \"expect_not\": \"START\", \"note\": \"correction number {t} of many\"}}"
        );
    }
    assert!(lines.len() > 4 << 20, "{} bytes", lines.len());
    let dir = project("many", &lines);
    std::fs::write(dir.join("traces/run1.jsonl"), &trace).expect("write");
    let (code, out) = check(&dir);
    assert_eq!(code, Some(0), "{out}");
    assert!(out.contains(&format!("({N} corrections)")), "{out}");
    // One line broken near the end: named by its number.
    let broken = lines.replacen(
        "{\"trace\": \"run1\", \"t\": 99998,",
        "{\"trace\": \"run1\", \"t\": \"99998\",",
        1,
    );
    std::fs::write(dir.join("corrections.jsonl"), broken).expect("write");
    let (code, out) = check(&dir);
    assert_eq!(code, Some(1), "{out}");
    assert!(
        out.contains("`corrections.jsonl` line 99999: `t` must be a non-negative integer"),
        "{out}"
    );
}
