//! End-to-end tests of `srtr repair`, `srtr params` and `srtr residual` on
//! the paper's attacker (samples/fig3): what is reported, what is written,
//! and how bad project files, traces and arguments are reported.
//!
//! Tests that write files work on a copy of the sample in their own scratch
//! folder; the others only read `samples/fig3` and check that it is left
//! byte for byte as it was.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

use serde_json::{Value, json};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Runs the binary in the workspace root.
fn srtr(args: &[&str]) -> Output {
    srtr_in(&root(), args)
}

/// Runs the binary in `dir`.
fn srtr_in(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_srtr"))
        .args(args)
        .current_dir(dir)
        .env("NO_COLOR", "1")
        .output()
        .expect("the srtr binary runs")
}

fn stdout(output: &Output) -> String {
    String::from_utf8(output.stdout.clone()).expect("UTF-8 output")
}

fn stderr(output: &Output) -> String {
    String::from_utf8(output.stderr.clone()).expect("UTF-8 output")
}

/// Both streams, for assertion messages.
fn both(output: &Output) -> String {
    format!(
        "status {:?}\n--- stdout\n{}--- stderr\n{}",
        output.status.code(),
        stdout(output),
        stderr(output)
    )
}

fn json_of(output: &Output) -> Value {
    serde_json::from_slice(&output.stdout)
        .unwrap_or_else(|e| panic!("JSON on stdout ({e}):\n{}", both(output)))
}

fn arg(path: &Path) -> &str {
    path.to_str().expect("UTF-8 path")
}

/// A fresh folder under the target directory for one test's files.
fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("repair_cli_{name}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("create scratch folder");
    dir
}

fn fig3(file: &str) -> PathBuf {
    root().join("samples/fig3").join(file)
}

fn read(path: &Path) -> Vec<u8> {
    std::fs::read(path).unwrap_or_else(|e| panic!("read {}: {e}", path.display()))
}

fn write(path: &Path, contents: impl AsRef<[u8]>) {
    if let Some(parent) = path.parent() {
        std::fs::create_dir_all(parent).expect("mkdir");
    }
    std::fs::write(path, contents).unwrap_or_else(|e| panic!("write {}: {e}", path.display()));
}

/// The names in `dir`, sorted.
fn entries(dir: &Path) -> BTreeSet<String> {
    std::fs::read_dir(dir)
        .expect("list folder")
        .map(|e| {
            e.expect("folder entry")
                .file_name()
                .into_string()
                .expect("UTF-8 name")
        })
        .collect()
}

/// A copy of the fig3 project (machine, project file, trace) in a scratch
/// folder.
fn fig3_copy(name: &str) -> PathBuf {
    let dir = scratch(name);
    for file in ["attacker.rsm", "srtr.toml", "traces/run1.jsonl"] {
        write(&dir.join(file), read(&fig3(file)));
    }
    dir
}

/// The fig3 sample's files, to check that a command left them alone.
fn fig3_snapshot() -> Vec<(PathBuf, Vec<u8>)> {
    ["attacker.rsm", "srtr.toml", "traces/run1.jsonl"]
        .into_iter()
        .map(|f| (fig3(f), read(&fig3(f))))
        .collect()
}

fn assert_unchanged(snapshot: &[(PathBuf, Vec<u8>)]) {
    for (path, bytes) in snapshot {
        assert!(
            read(path) == *bytes,
            "{} changed although nothing should be written",
            path.display()
        );
    }
    let leftovers: Vec<String> = entries(&fig3(""))
        .into_iter()
        .filter(|n| n.contains("srtr-tmp"))
        .collect();
    assert!(leftovers.is_empty(), "temporary files left: {leftovers:?}");
}

fn assert_status(output: &Output, code: i32) {
    assert_eq!(output.status.code(), Some(code), "{}", both(output));
}

fn number(value: &Value, what: &str) -> f64 {
    value
        .as_f64()
        .unwrap_or_else(|| panic!("{what} is a number, found {value}"))
}

/// The one change of a fig3 repair: maxDist from 80 to a short decimal in
/// (80, 80.08] (SPEC §4); its new value.
fn the_max_dist_change(json: &Value) -> f64 {
    let changes = json["changes"].as_array().expect("changes is an array");
    assert_eq!(changes.len(), 1, "{json:#}");
    let change = &changes[0];
    assert_eq!(change["param"], "maxDist", "{json:#}");
    assert_eq!(number(&change["old"], "old"), 80.0);
    let new = number(&change["new"], "new");
    assert!(new > 80.0 && new <= 80.08, "maxDist → {new}");
    new
}

// ---------------------------------------------------------------------------
// 1. The human report.

#[test]
fn repair_fig3_reports_the_change_and_writes_nothing() {
    let before = fig3_snapshot();
    let output = srtr(&["repair", "samples/fig3"]);
    assert_status(&output, 0);
    let out = stdout(&output);
    assert!(
        out.starts_with("Repair of Attacker (samples/fig3/attacker.rsm) from 1 correction\n"),
        "{out}"
    );
    // The threshold solver proves its optimum.
    let header = out.lines().nth(1).unwrap_or_default();
    assert!(
        header.starts_with("  penalty 1, cost absolute, exact threshold solver, ")
            && header.ends_with(" ms, optimal"),
        "{out}"
    );
    assert!(
        out.lines()
            .any(|l| l.trim_start().starts_with("maxDist") && l.contains("80 → 80.01")),
        "{out}"
    );
    assert!(
        out.contains(
            "Not repairable: viewAng (viewAng → maxYLoc = maxDist * sin(viewAng); `sin` is transcendental)"
        ),
        "{out}"
    );
    assert!(out.contains("Unchanged: aimMargin, kickTimeout"), "{out}");
    assert!(
        out.contains("✓ run1 t=5: expect KICK, GOTO → KICK"),
        "{out}"
    );
    assert!(out.contains("status: repaired;"), "{out}");
    assert!(out.contains("nothing written: pass --write"), "{out}");
    assert!(!out.contains("wrote "), "{out}");
    assert_unchanged(&before);
}

// ---------------------------------------------------------------------------
// 2. The JSON report.

#[test]
fn repair_json_has_the_spec_shape() {
    let before = fig3_snapshot();
    let output = srtr(&["repair", "samples/fig3", "--format", "json"]);
    assert_status(&output, 0);
    let json = json_of(&output);
    assert_eq!(json["status"], "repaired", "{json:#}");
    let new = the_max_dist_change(&json);
    // The shortest decimal on the far side of the optimum.
    assert_eq!(new, 80.01, "{json:#}");

    let corrections = json["corrections"].as_array().expect("corrections");
    assert_eq!(corrections.len(), 1, "{json:#}");
    let c = &corrections[0];
    for key in ["trace", "t", "expect", "before", "after", "satisfied"] {
        assert!(c.get(key).is_some(), "corrections[0] has no `{key}`: {c}");
    }
    assert_eq!(c["trace"], "run1");
    assert_eq!(c["t"], 5);
    assert_eq!(c["expect"], "KICK");
    assert_eq!(c["before"], "GOTO");
    assert_eq!(c["after"], "KICK");
    assert_eq!(c["satisfied"], true);

    // With cost absolute the objective is the size of the change.
    let objective = number(&json["objective"], "objective");
    assert!(
        (objective - (new - 80.0)).abs() < 1e-9,
        "objective {objective} for a change of {}",
        new - 80.0
    );
    assert!(number(&json["solve_ms"], "solve_ms") >= 0.0);
    // The proven bound: the solver's optimum, just above 0 (a strict
    // margin), below the rounded objective.
    let bound = number(&json["lower_bound"], "lower_bound");
    assert!(
        bound > 0.0 && bound < 1e-6 && bound <= objective,
        "{json:#}"
    );
    assert_eq!(json["proven_optimal"], true);
    assert_eq!(json["written"], false);
    assert_unchanged(&before);
}

// ---------------------------------------------------------------------------
// 3. --write keeps every other byte.

/// The fig3 machine with CRLF line endings, more comments (line, block and
/// doc comments, several of which mention 80) and non-ASCII text; and the
/// exact text of maxDist's initializer line, which occurs once.
fn awkward_machine() -> (String, &'static str) {
    let original = String::from_utf8(read(&fig3("attacker.rsm"))).expect("UTF-8 sample");
    let line = "param maxDist = /* init: 80 */ 80 /* cm */ in [0, 500];";
    let replaced = [
        (
            "machine Attacker {",
            "// Größe: 80 × 80 cm²\nmachine Attacker { /* ünïcödé, 80 */",
        ),
        (
            "  param maxDist = 80 in [0, 500];",
            "  /// Reichweite in cm — größer als 50\n  /// (80 war zu wenig)\n  /* block\n     80 */ ",
        ),
        (
            "  param viewAng = pi / 6;",
            "  param viewAng = pi / 6; /* 80 */ // 80\n  /**/",
        ),
    ];
    let mut text = original;
    for (from, to) in replaced {
        assert_eq!(text.matches(from).count(), 1, "`{from}` occurs once");
        let to = if from.contains("maxDist") {
            format!("{to}{line}")
        } else {
            to.to_owned()
        };
        text = text.replacen(from, &to, 1);
    }
    (text.replace('\n', "\r\n"), line)
}

#[test]
fn write_changes_only_the_initializer() {
    let dir = fig3_copy("write_crlf");
    let machine = dir.join("attacker.rsm");
    let (text, line) = awkward_machine();
    write(&machine, &text);
    assert_eq!(text.matches(line).count(), 1);
    let expected = text.replacen(line, &line.replacen("*/ 80 /*", "*/ 80.01 /*", 1), 1);
    assert_ne!(expected, text);
    let names_before = entries(&dir);

    let output = srtr(&["repair", arg(&dir), "--write"]);
    assert_status(&output, 0);
    let out = stdout(&output);
    assert!(out.contains("status: repaired;"), "{out}");
    assert!(out.contains("wrote "), "{out}");
    assert!(out.contains("attacker.rsm"), "{out}");

    let written = String::from_utf8(read(&machine)).expect("still UTF-8");
    assert!(
        written == expected,
        "written file differs from the expected bytes:\n--- expected\n{expected:?}\n--- written\n{written:?}"
    );
    assert_eq!(entries(&dir), names_before, "no temporary files are left");

    // The written file is a machine on which the correction now holds.
    let again = srtr(&["repair", arg(&dir), "--format", "json"]);
    assert_status(&again, 0);
    let json = json_of(&again);
    assert_eq!(json["status"], "unchanged", "{json:#}");
    assert_eq!(json["changes"], json!([]));
    assert_eq!(json["corrections"][0]["before"], "KICK");
    assert_eq!(json["corrections"][0]["satisfied"], true);
}

#[test]
fn write_json_says_it_wrote() {
    let dir = fig3_copy("write_json");
    let output = srtr(&["repair", arg(&dir), "--write", "--format", "json"]);
    assert_status(&output, 0);
    let json = json_of(&output);
    assert_eq!(json["written"], true, "{json:#}");
    let new = the_max_dist_change(&json);
    let text = String::from_utf8(read(&dir.join("attacker.rsm"))).expect("UTF-8");
    assert!(
        text.contains(&format!("  param maxDist = {new} in [0, 500];")),
        "{text}"
    );
}

// ---------------------------------------------------------------------------
// 4. --diff.

#[test]
fn diff_prints_a_unified_diff_and_writes_nothing() {
    let before = fig3_snapshot();
    let output = srtr(&["repair", "samples/fig3", "--diff"]);
    assert_status(&output, 0);
    let out = stdout(&output);
    let lines: Vec<&str> = out.lines().collect();
    assert_eq!(
        lines.first(),
        Some(&"--- a/samples/fig3/attacker.rsm"),
        "{out}"
    );
    assert_eq!(
        lines.get(1),
        Some(&"+++ b/samples/fig3/attacker.rsm"),
        "{out}"
    );
    assert!(lines.get(2).is_some_and(|l| l.starts_with("@@ -")), "{out}");
    assert!(
        lines.contains(&"-  param maxDist = 80 in [0, 500];     // optional physical bounds"),
        "{out}"
    );
    assert!(
        lines.contains(&"+  param maxDist = 80.01 in [0, 500];     // optional physical bounds"),
        "{out}"
    );
    // Only the one line changes.
    let changed = lines[2..]
        .iter()
        .filter(|l| l.starts_with('-') || l.starts_with('+'))
        .count();
    assert_eq!(changed, 2, "{out}");
    assert!(
        lines[2..]
            .iter()
            .all(|l| l.starts_with("@@ ") || l.starts_with([' ', '-', '+']) || l.is_empty()),
        "only diff lines on stdout:\n{out}"
    );
    // The report goes to stderr.
    let err = stderr(&output);
    assert!(err.contains("status: repaired;"), "{err}");
    assert!(err.contains("80 → 80.01"), "{err}");
    assert!(!out.contains("status:"), "{out}");
    assert_unchanged(&before);
}

#[test]
fn write_and_diff_together_are_a_usage_error() {
    let dir = fig3_copy("write_and_diff");
    let before = read(&dir.join("attacker.rsm"));
    let output = srtr(&["repair", arg(&dir), "--write", "--diff"]);
    assert_status(&output, 2);
    let err = stderr(&output);
    assert!(err.contains("cannot be used with"), "{err}");
    assert!(stdout(&output).is_empty(), "{}", both(&output));
    assert_eq!(read(&dir.join("attacker.rsm")), before);
}

// ---------------------------------------------------------------------------
// 5. --correct.

#[test]
fn an_impossible_correction_names_the_states_it_can_return() {
    let before = fig3_snapshot();
    let output = srtr(&["repair", "samples/fig3", "--correct", "run1:5=END"]);
    assert_status(&output, 1);
    let out = stdout(&output);
    // It replaces the project's correction at the same timestep.
    assert!(out.contains("from 1 correction\n"), "{out}");
    assert!(
        out.contains("✗ run1 t=5 (--correct): expect END, still GOTO"),
        "{out}"
    );
    assert!(out.contains("impossible"), "{out}");
    assert!(out.contains("it can only return GOTO or KICK"), "{out}");
    assert!(out.contains("No parameter changes."), "{out}");
    assert!(out.contains("status: infeasible"), "{out}");

    let output = srtr(&[
        "repair",
        "samples/fig3",
        "--correct",
        "run1:5=END",
        "--format",
        "json",
    ]);
    assert_status(&output, 1);
    let json = json_of(&output);
    assert_eq!(json["status"], "infeasible", "{json:#}");
    assert_eq!(json["changes"], json!([]));
    let c = &json["corrections"][0];
    assert_eq!(json["corrections"].as_array().map(Vec::len), Some(1));
    assert_eq!(c["expect"], "END");
    assert_eq!(c["before"], "GOTO");
    assert_eq!(c["after"], "GOTO");
    assert_eq!(c["satisfied"], false);
    let reason = c["reason"].as_str().expect("a reason");
    assert!(reason.contains("GOTO or KICK"), "{reason}");
    assert_unchanged(&before);
}

#[test]
fn a_correction_that_already_holds_is_kept() {
    // At t=4 the robot rightly keeps going (time 4 is not after lastKick +
    // kickTimeout): the repair for t=5 leaves it so.
    let output = srtr(&[
        "repair",
        "samples/fig3",
        "--correct",
        "run1:4=GOTO",
        "--format",
        "json",
    ]);
    assert_status(&output, 0);
    let json = json_of(&output);
    assert_eq!(json["status"], "repaired", "{json:#}");
    the_max_dist_change(&json);
    let corrections = json["corrections"].as_array().expect("corrections");
    assert_eq!(corrections.len(), 2, "{json:#}");
    for c in corrections {
        assert_eq!(c["satisfied"], true, "{c}");
        assert_eq!(c["after"], c["expect"], "{c}");
    }
}

#[test]
fn a_correction_that_already_holds_is_not_broken_for_a_cheaper_one() {
    // t=6 looks exactly like t=5 a second later: no values make the robot
    // kick at t=5 and not at t=6. Keeping t=6 costs the penalty of t=5 (1);
    // satisfying t=5 costs as much plus the change, so nothing changes.
    let output = srtr(&[
        "repair",
        "samples/fig3",
        "--correct",
        "run1:6=GOTO",
        "--format",
        "json",
    ]);
    assert_status(&output, 1);
    let json = json_of(&output);
    assert_eq!(json["status"], "unchanged", "{json:#}");
    assert_eq!(json["changes"], json!([]));
    let corrections = json["corrections"].as_array().expect("corrections");
    assert_eq!(corrections.len(), 2, "{json:#}");
    assert_eq!(corrections[0]["t"], 5);
    assert_eq!(corrections[0]["satisfied"], false);
    let reason = corrections[0]["reason"].as_str().expect("a reason");
    assert!(
        reason.contains("conflicts with other corrections"),
        "{reason}"
    );
    assert_eq!(corrections[1]["t"], 6);
    assert_eq!(corrections[1]["before"], "GOTO");
    assert_eq!(corrections[1]["after"], "GOTO");
    assert_eq!(corrections[1]["satisfied"], true);
    assert_eq!(number(&json["objective"], "objective"), 1.0);
}

#[test]
fn bad_correction_arguments_are_usage_errors() {
    for (spec, message) in [
        (
            "run1:42=KICK",
            "has no element at t=42 (it has t = 0..=8; nearest: t=8)",
        ),
        ("run1:5=KIKC", "`KIKC` is not a state of `Attacker`"),
        (
            "run2:5=KICK",
            "--correct names trace `run2`, which is not loaded",
        ),
        ("run1:five=KICK", "is not a non-negative integer timestep"),
    ] {
        let output = srtr(&["repair", "samples/fig3", "--correct", spec]);
        assert_status(&output, 2);
        let err = stderr(&output);
        assert!(err.contains(message), "--correct {spec}:\n{err}");
        assert!(stdout(&output).is_empty(), "{}", both(&output));
    }
}

// ---------------------------------------------------------------------------
// 6. --penalty and --cost.

#[test]
fn a_penalty_below_the_cost_of_the_change_leaves_everything_unchanged() {
    // 1e-9: even the solver's optimum (a move by the strict-comparison
    // margin, about 1e-8) costs more than the correction is worth.
    let penalty = "1e-9";
    let output = srtr(&[
        "repair",
        "samples/fig3",
        "--penalty",
        penalty,
        "--format",
        "json",
    ]);
    assert_status(&output, 1);
    let json = json_of(&output);
    assert_eq!(json["status"], "unchanged", "--penalty {penalty}: {json:#}");
    assert_eq!(json["changes"], json!([]));
    let c = &json["corrections"][0];
    assert_eq!(c["satisfied"], false);
    assert_eq!(c["before"], "GOTO");
    assert_eq!(c["after"], "GOTO");
    let reason = c["reason"].as_str().expect("a reason");
    assert!(reason.contains("more than the penalty 1e-9"), "{reason}");
    // The objective of leaving the one correction violated: H.
    let objective = number(&json["objective"], "objective");
    let h: f64 = penalty.parse().expect("a number");
    assert!((objective - h).abs() <= h * 1e-9, "{objective} for H = {h}");

    let output = srtr(&["repair", "samples/fig3", "--penalty", penalty]);
    assert_status(&output, 1);
    let out = stdout(&output);
    assert!(out.contains(&format!("penalty {penalty},")), "{out}");
    assert!(out.contains("No parameter changes."), "{out}");
    assert!(out.contains("✗ run1 t=5: expect KICK, still GOTO"), "{out}");
    assert!(out.contains("status: unchanged"), "{out}");
    assert!(!out.contains("nothing written"), "{out}");
}

#[test]
fn a_small_penalty_takes_the_optimum_when_rounding_costs_too_much() {
    // 0.001: the rounded 80.01 would cost 0.01, more than the correction is
    // worth, but the optimum itself (just above 80) costs about 1e-8.
    let output = srtr(&[
        "repair",
        "samples/fig3",
        "--penalty",
        "0.001",
        "--format",
        "json",
    ]);
    assert_status(&output, 0);
    let json = json_of(&output);
    assert_eq!(json["status"], "repaired", "{json:#}");
    let new = number(&json["changes"][0]["new"], "new");
    assert!(new > 80.0 && new < 80.001, "{new}");
    assert_eq!(json["corrections"][0]["satisfied"], true);
    assert!(number(&json["objective"], "objective") < 0.001);
}

#[test]
fn the_project_penalty_applies_and_the_flag_overrides_it() {
    let dir = fig3_copy("project_penalty");
    let toml = String::from_utf8(read(&dir.join("srtr.toml"))).expect("UTF-8");
    let toml = toml.replacen("penalty = 1.0", "penalty = 1e-9", 1);
    assert!(toml.contains("penalty = 1e-9"));
    write(&dir.join("srtr.toml"), &toml);

    let output = srtr(&["repair", arg(&dir), "--format", "json"]);
    assert_status(&output, 1);
    assert_eq!(json_of(&output)["status"], "unchanged");

    let output = srtr(&["repair", arg(&dir), "--penalty", "1", "--format", "json"]);
    assert_status(&output, 0);
    let json = json_of(&output);
    assert_eq!(json["status"], "repaired");
    the_max_dist_change(&json);
}

#[test]
fn relative_and_range_costs_still_repair() {
    // maxDist = 80 in [0, 500]: weight 1/80 relative, 1/500 by range.
    for (cost, weight) in [("relative", 1.0 / 80.0), ("range", 1.0 / 500.0)] {
        let output = srtr(&["repair", "samples/fig3", "--cost", cost, "--format", "json"]);
        assert_status(&output, 0);
        let json = json_of(&output);
        assert_eq!(json["status"], "repaired", "--cost {cost}: {json:#}");
        let new = the_max_dist_change(&json);
        assert_eq!(json["corrections"][0]["satisfied"], true, "--cost {cost}");
        assert_eq!(json["corrections"][0]["after"], "KICK", "--cost {cost}");
        let objective = number(&json["objective"], "objective");
        let expected = weight * (new - 80.0);
        assert!(
            (objective - expected).abs() < 1e-9,
            "--cost {cost}: objective {objective}, expected {expected}"
        );

        let output = srtr(&["repair", "samples/fig3", "--cost", cost]);
        assert_status(&output, 0);
        let out = stdout(&output);
        assert!(out.contains(&format!("cost {cost},")), "{out}");
    }
}

#[test]
fn bad_penalty_and_cost_flags_are_usage_errors() {
    for (flags, message) in [
        (
            &["--penalty", "-1"][..],
            "expected a positive number, found `-1`",
        ),
        (
            &["--penalty=-1"][..],
            "expected a positive number, found `-1`",
        ),
        (
            &["--penalty", "0"][..],
            "expected a positive number, found `0`",
        ),
        (
            &["--penalty", "nan"][..],
            "expected a positive number, found `nan`",
        ),
        (
            &["--cost", "foo"][..],
            "expected `absolute`, `relative` or `range`, found `foo`",
        ),
        (&["--timeout-ms", "0"][..], "--timeout-ms"),
    ] {
        let mut args = vec!["repair", "samples/fig3"];
        args.extend_from_slice(flags);
        let output = srtr(&args);
        assert_status(&output, 2);
        let err = stderr(&output);
        assert!(err.contains(message), "{flags:?}:\n{err}");
        assert!(
            !err.contains("tip:"),
            "no misleading tip for {flags:?}:\n{err}"
        );
        assert!(stdout(&output).is_empty(), "{}", both(&output));
    }
}

// ---------------------------------------------------------------------------
// 7. Bad project files.

/// `repair` on a scratch project whose `srtr.toml` is `toml`, with the fig3
/// machine and trace; the output, and the file as the report names it.
fn with_project(name: &str, toml: &str) -> (Output, String) {
    let dir = scratch(name);
    write(&dir.join("attacker.rsm"), read(&fig3("attacker.rsm")));
    write(
        &dir.join("traces/run1.jsonl"),
        read(&fig3("traces/run1.jsonl")),
    );
    write(&dir.join("srtr.toml"), toml);
    let output = srtr(&["repair", arg(&dir)]);
    // The CLI shows paths below the working folder (the repository root)
    // relative to it, and others as they are.
    let file = dir.join("srtr.toml");
    let shown = file
        .strip_prefix(root())
        .unwrap_or(&file)
        .display()
        .to_string();
    (output, shown)
}

const HEAD: &str = "machine = \"attacker.rsm\"\n\n[traces]\nrun1 = \"traces/run1.jsonl\"\n";

fn correction(trace: &str, t: &str, expect: &str) -> String {
    format!("{HEAD}\n[[corrections]]\ntrace = \"{trace}\"\nt = {t}\nexpect = \"{expect}\"\n")
}

/// The error is on stderr, at `file:line:column`, with the message and the
/// offending text in the snippet; nothing on stdout.
fn assert_project_error(
    output: &Output,
    shown: &str,
    code: i32,
    at: &str,
    message: &str,
    snippet: &str,
) {
    assert_status(output, code);
    let err = stderr(output);
    assert!(
        err.contains(&format!("error: {message}")),
        "expected `{message}`:\n{err}"
    );
    assert!(
        err.contains(&format!("{shown}:{at}")),
        "expected `{shown}:{at}`:\n{err}"
    );
    assert!(
        err.contains(snippet),
        "expected the snippet `{snippet}`:\n{err}"
    );
    assert!(stdout(output).is_empty(), "{}", both(output));
}

#[test]
fn project_with_an_unknown_key() {
    let (output, shown) = with_project(
        "toml_unknown_key",
        &format!("{HEAD}\n[repair]\npenalti = 1\n"),
    );
    assert_project_error(
        &output,
        &shown,
        2,
        "7:1",
        "unknown key `penalti` in `[repair]`; expected one of `penalty`, `cost`, `timeout_ms`",
        "7 │ penalti = 1",
    );
}

#[test]
fn project_correction_naming_an_unknown_trace() {
    let (output, shown) = with_project("toml_unknown_trace", &correction("run2", "5", "KICK"));
    assert_project_error(
        &output,
        &shown,
        2,
        "7:9",
        "correction names trace `run2`, which `[traces]` does not define (defined: run1)",
        "7 │ trace = \"run2\"",
    );
}

#[test]
fn project_correction_at_a_missing_timestep() {
    let (output, shown) = with_project("toml_missing_t", &correction("run1", "42", "KICK"));
    // A broken project file is a usage error, however it is broken.
    assert_project_error(
        &output,
        &shown,
        2,
        "8:5",
        "trace `run1` has no t 42: it runs from t 0 to t 8; the nearest is t 8",
        "8 │ t = 42",
    );
}

#[test]
fn project_correction_expecting_an_unknown_state() {
    let (output, shown) = with_project("toml_unknown_state", &correction("run1", "5", "KIKC"));
    assert_project_error(
        &output,
        &shown,
        2,
        "9:10",
        "`KIKC` is not a state of `Attacker`; expected one of `START`, `GOTO`, `KICK`, `END`; did you mean `KICK`?",
        "9 │ expect = \"KIKC\"",
    );
}

#[test]
fn project_correction_errors_are_all_reported() {
    let toml = format!(
        "{}\n[[corrections]]\ntrace = \"run1\"\nt = 3\nexpect = \"KIKC\"\n",
        correction("run1", "42", "KICK")
    );
    let (output, shown) = with_project("toml_two_errors", &toml);
    assert_status(&output, 2);
    let err = stderr(&output);
    assert!(err.contains(&format!("{shown}:8:5")), "{err}");
    assert!(err.contains(&format!("{shown}:14:10")), "{err}");
}

#[test]
fn project_without_machine() {
    let (output, shown) = with_project(
        "toml_no_machine",
        "[traces]\nrun1 = \"traces/run1.jsonl\"\n",
    );
    assert_project_error(
        &output,
        &shown,
        2,
        "1:1",
        "missing key `machine`, the path of the `.rsm` file",
        "1 │ [traces]",
    );
}

#[test]
fn project_with_an_unknown_cost() {
    let (output, shown) = with_project(
        "toml_bad_cost",
        &format!("{HEAD}\n[repair]\ncost = \"foo\"\n"),
    );
    assert_project_error(
        &output,
        &shown,
        2,
        "7:8",
        "`cost` must be `absolute`, `relative` or `range`, found \"foo\"",
        "7 │ cost = \"foo\"",
    );
}

#[test]
fn project_naming_a_missing_trace_file() {
    let (output, _) = with_project(
        "toml_missing_trace_file",
        "machine = \"attacker.rsm\"\n[traces]\nrun1 = \"traces/nope.jsonl\"\n",
    );
    assert_status(&output, 2);
    let err = stderr(&output);
    assert!(err.contains("nope.jsonl"), "{err}");
}

// ---------------------------------------------------------------------------
// 8. Bad traces.

/// The fig3 trace with line `n` (1-based) changed by `edit`.
fn fig3_trace_with(n: usize, edit: impl Fn(&str) -> String) -> String {
    let text = String::from_utf8(read(&fig3("traces/run1.jsonl"))).expect("UTF-8");
    let lines: Vec<String> = text
        .lines()
        .enumerate()
        .map(|(i, l)| if i + 1 == n { edit(l) } else { l.to_owned() })
        .collect();
    assert_ne!(lines.join("\n") + "\n", text, "the edit changes line {n}");
    lines.join("\n") + "\n"
}

#[test]
fn malformed_json_in_a_project_trace_names_the_file_and_line() {
    let dir = fig3_copy("trace_malformed");
    let trace = fig3_trace_with(3, |l| l[..l.len() / 2].to_owned());
    write(&dir.join("traces/run1.jsonl"), trace);
    let output = srtr(&["repair", arg(&dir)]);
    assert_status(&output, 2);
    let err = stderr(&output);
    assert!(err.contains("traces/run1.jsonl:3:"), "{err}");
    assert!(err.contains("malformed JSON"), "{err}");
    assert!(stdout(&output).is_empty(), "{}", both(&output));
}

#[test]
fn timesteps_out_of_order_name_the_file_and_line() {
    let dir = scratch("trace_out_of_order");
    write(&dir.join("M.rsm"), read(&fig3("attacker.rsm")));
    let trace = fig3_trace_with(4, |l| l.replacen("\"t\": 3,", "\"t\": 1,", 1));
    write(&dir.join("T.jsonl"), trace);
    let output = srtr_in(
        &dir,
        &[
            "repair",
            "M.rsm",
            "--trace",
            "run1=T.jsonl",
            "--correct",
            "5=KICK",
        ],
    );
    assert_status(&output, 2);
    let err = stderr(&output);
    assert!(
        err.contains("T.jsonl:4: t 1 after t 2: timesteps must increase strictly (line 3)"),
        "{err}"
    );
    assert!(stdout(&output).is_empty(), "{}", both(&output));
}

#[test]
fn an_element_the_machine_cannot_run_on_is_a_finding() {
    let dir = fig3_copy("trace_missing_input");
    let trace = fig3_trace_with(6, |l| l.replacen(", \"time\": 5}", "}", 1));
    write(&dir.join("traces/run1.jsonl"), trace);
    let output = srtr(&["repair", arg(&dir)]);
    assert_status(&output, 1);
    let err = stderr(&output);
    assert!(
        err.contains("error: the trace element has no input `time` (trace `run1`, "),
        "{err}"
    );
    assert!(err.contains("traces/run1.jsonl, t=5)"), "{err}");
    // The snippet is the declaration of the input in the machine.
    assert!(err.contains("attacker.rsm:11:9"), "{err}");
    assert!(stdout(&output).is_empty(), "{}", both(&output));
}

// ---------------------------------------------------------------------------
// 9. params.

#[test]
fn params_json_lists_the_four_parameters_in_order() {
    let output = srtr(&["params", "samples/fig3", "--format", "json"]);
    assert_status(&output, 0);
    assert_eq!(
        json_of(&output),
        json!([
            {
                "name": "aimMargin",
                "value": std::f64::consts::PI / 50.0,
                "repairable": true,
                "reason": null
            },
            {"name": "maxDist", "value": 80.0, "repairable": true, "reason": null},
            {
                "name": "viewAng",
                "value": std::f64::consts::PI / 6.0,
                "repairable": false,
                "reason": "viewAng → maxYLoc = maxDist * sin(viewAng)"
            },
            {"name": "kickTimeout", "value": 2.0, "repairable": true, "reason": null}
        ])
    );
}

// ---------------------------------------------------------------------------
// 10. residual.

#[test]
fn residual_json_at_the_papers_tau_5() {
    let output = srtr(&["residual", "samples/fig3", "--at", "5", "--format", "json"]);
    assert_status(&output, 0);
    let json = json_of(&output);
    assert_eq!(json["t"], 5);
    assert_eq!(json["state"], "GOTO");
    assert_eq!(
        json["params"],
        json!(["aimMargin", "maxDist", "kickTimeout"])
    );
    let residual = json["residual"].as_str().expect("residual text");
    assert!(residual.contains("50 < maxDist"), "{residual}");
    assert!(residual.contains("5 > 2 + kickTimeout"), "{residual}");
    assert!(residual.contains("return KICK;"), "{residual}");
    assert!(residual.contains("return GOTO;"), "{residual}");
    assert!(!residual.contains("viewAng"), "{residual}");
}

#[test]
fn residual_at_a_missing_timestep_names_the_range() {
    let output = srtr(&["residual", "samples/fig3", "--at", "42"]);
    assert_status(&output, 2);
    let err = stderr(&output);
    assert!(err.contains("samples/fig3/traces/run1.jsonl"), "{err}");
    assert!(
        err.contains("trace `run1` has no element at t=42 (it has t = 0..=8; nearest: t=8)"),
        "{err}"
    );
    assert!(stdout(&output).is_empty(), "{}", both(&output));
}

#[test]
fn residual_at_a_time_takes_the_last_tick_at_or_before_it() {
    // samples/ros2 ticks once a second: 5.0 s is t = 5, and 5.9 s too.
    for (at, t) in [("5.0s", 5), ("5.9s", 5), ("0s", 0), ("1s", 1)] {
        let output = srtr(&["residual", "samples/ros2", "--at", at, "--format", "json"]);
        assert_status(&output, 0);
        assert_eq!(json_of(&output)["t"], t, "--at {at}");
    }
    let output = srtr(&["residual", "samples/ros2", "--at", "500s"]);
    assert_status(&output, 2);
    let err = stderr(&output);
    assert!(
        err.contains("--at 500s: trace `run1`")
            && err.contains("is after the end of the recording (8.000 s)"),
        "{err}"
    );
    // A number alone is a timestep; with a point it asks for the unit
    // instead of "invalid digit found in string".
    let output = srtr(&["residual", "samples/ros2", "--at", "5.0"]);
    assert_status(&output, 2);
    let err = stderr(&output);
    assert!(err.contains("a time needs its unit, as in `5.0s`"), "{err}");
    assert!(!err.contains("invalid digit"), "{err}");
    // A trace of srtr's own has no times.
    let output = srtr(&["residual", "samples/fig3", "--at", "5s"]);
    assert_status(&output, 2);
    let err = stderr(&output);
    assert!(err.contains("samples/fig3/traces/run1.jsonl"), "{err}");
    assert!(err.contains("name the timestep instead"), "{err}");
}

#[test]
fn residual_with_an_explicit_trace_file() {
    // The same trace as the project's, but at t=5 the robot stands at
    // (-10, 0): 56.57 from the ball instead of 50.
    let dir = scratch("residual_explicit");
    let trace = fig3_trace_with(6, |l| {
        l.replacen("\"robotLoc\": [0, 0]", "\"robotLoc\": [-10, 0]", 1)
    });
    let file = dir.join("other.jsonl");
    write(&file, trace);

    let spec = format!("run1={}", arg(&file));
    let output = srtr(&[
        "residual",
        "samples/fig3",
        "--trace",
        &spec,
        "--at",
        "5",
        "--format",
        "json",
    ]);
    assert_status(&output, 0);
    let json = json_of(&output);
    assert_eq!(json["t"], 5);
    assert_eq!(json["state"], "GOTO");
    let residual = json["residual"].as_str().expect("residual text");
    assert!(residual.contains("56.568"), "{residual}");
    assert!(!residual.contains("50 < maxDist"), "{residual}");

    // Without a project: the file alone.
    write(&dir.join("M.rsm"), read(&fig3("attacker.rsm")));
    let output = srtr_in(
        &dir,
        &["residual", "M.rsm", "--trace", "other.jsonl", "--at", "5"],
    );
    assert_status(&output, 0);
    let out = stdout(&output);
    assert!(
        out.starts_with("// residual of Attacker at other t=5 (state GOTO)"),
        "{out}"
    );
    assert!(out.contains("56.568"), "{out}");
}

// ---------------------------------------------------------------------------
// 11. A machine without a project file.

fn bare_machine(name: &str) -> PathBuf {
    let dir = scratch(name);
    write(&dir.join("M.rsm"), read(&fig3("attacker.rsm")));
    write(&dir.join("T.jsonl"), read(&fig3("traces/run1.jsonl")));
    dir
}

#[test]
fn repair_without_a_project_file() {
    let dir = bare_machine("bare");
    let output = srtr_in(
        &dir,
        &[
            "repair",
            "M.rsm",
            "--trace",
            "run1=T.jsonl",
            "--correct",
            "5=KICK",
            "--format",
            "json",
        ],
    );
    assert_status(&output, 0);
    let json = json_of(&output);
    assert_eq!(json["status"], "repaired", "{json:#}");
    the_max_dist_change(&json);
    let c = &json["corrections"][0];
    assert_eq!(c["trace"], "run1");
    assert_eq!(c["t"], 5);
    assert_eq!(c["satisfied"], true);

    // The trace's name defaults to the file's stem.
    let output = srtr_in(
        &dir,
        &[
            "repair",
            "M.rsm",
            "--trace",
            "T.jsonl",
            "--correct",
            "T:5=KICK",
        ],
    );
    assert_status(&output, 0);
    let out = stdout(&output);
    assert!(
        out.contains("Repair of Attacker (M.rsm) from 1 correction"),
        "{out}"
    );
    assert!(
        out.contains("✓ T t=5 (--correct): expect KICK, GOTO → KICK"),
        "{out}"
    );
    assert_eq!(
        entries(&dir),
        BTreeSet::from(["M.rsm".into(), "T.jsonl".into()])
    );
}

#[test]
fn a_correction_without_a_trace_is_a_usage_error() {
    let dir = bare_machine("bare_no_trace");
    let output = srtr_in(&dir, &["repair", "M.rsm", "--correct", "5=KICK"]);
    assert_status(&output, 2);
    let err = stderr(&output);
    assert!(
        err.contains("no trace to use: pass one with `--trace [NAME=]FILE`"),
        "{err}"
    );
    assert!(stdout(&output).is_empty(), "{}", both(&output));
}

#[test]
fn a_correction_without_a_name_needs_a_single_trace() {
    let dir = bare_machine("bare_two_traces");
    let output = srtr_in(
        &dir,
        &[
            "repair",
            "M.rsm",
            "--trace",
            "a=T.jsonl",
            "--trace",
            "b=T.jsonl",
            "--correct",
            "5=KICK",
        ],
    );
    assert_status(&output, 2);
    let err = stderr(&output);
    assert!(err.contains("several traces (`a`, `b`)"), "{err}");
}

#[test]
fn no_corrections_at_all_is_a_usage_error() {
    let dir = bare_machine("bare_no_corrections");
    let output = srtr_in(&dir, &["repair", "M.rsm", "--trace", "run1=T.jsonl"]);
    assert_status(&output, 2);
    let err = stderr(&output);
    assert!(err.contains("no corrections"), "{err}");
    assert!(err.contains("--correct"), "{err}");
}

// ---------------------------------------------------------------------------
// Output to a reader that has gone away.

#[test]
fn a_closed_stdout_is_not_an_error() {
    for format in ["json", "human"] {
        let mut child = Command::new(env!("CARGO_BIN_EXE_srtr"))
            .args(["repair", "samples/fig3", "--format", format])
            .current_dir(root())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("the srtr binary starts");
        // Closing the read end before the report is written makes the write
        // fail with a broken pipe (when the process is quicker than this
        // line, it writes into the pipe's buffer and the test proves less).
        drop(child.stdout.take());
        let output = child.wait_with_output().expect("srtr finishes");
        assert_eq!(
            output.status.code(),
            Some(0),
            "--format {format}: {}",
            both(&output)
        );
        let err = stderr(&output);
        assert!(!err.contains("Broken pipe"), "--format {format}: {err}");
    }
}

/// An element of the fig3 attacker with the ball straight ahead at `d`:
/// only `maxDist` decides between GOTO and KICK.
fn ahead(t: u64, d: f64) -> String {
    let bearing: f64 = 0.05235987755982988;
    format!(
        r#"{{"t": {t}, "state": "GOTO", "inputs": {{"ballLoc": [{}, {}], "robotLoc": [0, 0], "robotAng": 0, "targetAng": {bearing}, "time": 5}}, "vars": {{"lastKick": 2, "timeInKick": 0}}}}"#,
        d * bearing.cos(),
        d * bearing.sin()
    ) + "\n"
}

/// The fig3 copy with a run that went right (`good`, the ball at 84, 86,
/// 90 and 95) and a run to correct (`run2`: KICK at 85).
fn fig3_with_good_run(name: &str, repair: &str) -> PathBuf {
    let dir = fig3_copy(name);
    let good: String = [84.0, 86.0, 90.0, 95.0]
        .iter()
        .enumerate()
        .map(|(t, d)| ahead(t as u64, *d))
        .collect();
    write(&dir.join("traces/good.jsonl"), good);
    write(
        &dir.join("traces/run2.jsonl"),
        ahead(0, 85.0) + &ahead(1, 50.0),
    );
    write(
        &dir.join("srtr.toml"),
        format!(
            "machine = \"attacker.rsm\"\n[repair]\npenalty = 10\n{repair}\n\
             [traces]\ngood = \"traces/good.jsonl\"\nrun2 = \"traces/run2.jsonl\"\n\
             [[keep]]\ntrace = \"good\"\n\
             [[corrections]]\ntrace = \"run2\"\nt = 0\nexpect = \"KICK\"\n"
        ),
    );
    dir
}

#[test]
fn kept_timesteps_are_weighed_and_reported() {
    let dir = fig3_with_good_run("keep_report", "keep_weight = 0.2");
    let out = srtr_in(&dir, &["repair", "--format", "json"]);
    assert_status(&out, 0);
    let json = json_of(&out);
    // KICK at 85 needs maxDist above 85 (a change of 5, the correction is
    // worth 10); kept GOTOs at 86 and beyond hold, the kept GOTO at 84
    // cannot: it becomes a kick (costing 10 × 0.2), and the report says so.
    assert_eq!(json["changes"][0]["param"], json!("maxDist"), "{json:#}");
    let max_dist = number(&json["changes"][0]["new"], "new");
    assert!(max_dist > 85.0 && max_dist <= 86.0, "{max_dist}");
    assert_eq!(
        json["keep"],
        json!([{ "trace": "good", "kept": 4, "changed": [0] }])
    );
    assert_eq!(json["keep_weight"], json!(0.2));
    let margin = number(&json["corrections"][0]["margin"], "margin");
    assert!(margin > 0.0 && margin < 0.02, "{margin}");
    // The human report has the same, in words.
    let out = srtr_in(&dir, &["repair"]);
    let text = stdout(&out);
    assert!(
        text.contains("Kept timesteps whose outcome changes (each weighs 0.2 of a correction):")
            && text.contains("  good: 1 of 4 (t=0)"),
        "{}",
        both(&out)
    );
    assert!(
        text.contains("expect KICK, GOTO → KICK (margin "),
        "{}",
        both(&out)
    );
}

#[test]
fn keep_expect_not_and_placement_from_the_command_line() {
    let dir = fig3_with_good_run("keep_flags", "");
    // Without the project's keep (the flag adds one more, of run2's second
    // timestep), "not KICK" at t=1 of run2, where the machine kicks now.
    let out = srtr_in(
        &dir,
        &[
            "repair",
            "--format",
            "json",
            "--keep",
            "run2@1..1",
            "--correct",
            "run2:1!=KICK",
            "--placement",
            "center",
            "--keep-weight",
            "0.01",
        ],
    );
    let json = json_of(&out);
    let corrections = json["corrections"].as_array().expect("corrections");
    let not_kick = corrections
        .iter()
        .find(|c| c["t"] == json!(1))
        .expect("the --correct");
    assert_eq!(not_kick["expect_not"], json!(["KICK"]), "{}", both(&out));
    assert!(not_kick.get("expect").is_none());
    assert_eq!(not_kick["before"], json!("KICK"));
    // The correction replaces the keep at its own timestep: run2 keeps
    // nothing, good its four.
    let keeps = json["keep"].as_array().expect("keep");
    assert!(
        keeps.iter().all(|k| k["trace"] != json!("run2")),
        "{keeps:?}"
    );
    assert_eq!(json["keep_weight"], json!(0.01));
    // Bad specs are usage errors that say what was expected.
    for (flag, value, says) in [
        ("--keep", "good@9..3", "ends before it starts"),
        (
            "--keep",
            "nosuch",
            "--keep names trace `nosuch`, which is not loaded",
        ),
        ("--keep-weight", "-1", "positive finite number"),
        ("--placement", "middle", "expected `edge` or `center`"),
    ] {
        let out = srtr_in(&dir, &["repair", flag, value]);
        assert_status(&out, 2);
        assert!(
            stderr(&out).contains(says),
            "{flag} {value}: {}",
            both(&out)
        );
    }
}
