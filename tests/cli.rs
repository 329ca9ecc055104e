//! End-to-end tests of the built `srtr` binary: exit codes, output shapes,
//! and where errors are reported.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn srtr(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_srtr"))
        .args(args)
        .current_dir(root())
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

/// A fresh folder under the target directory for one test's files.
fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("create scratch folder");
    dir
}

#[test]
fn check_of_the_sample_machine_alone_is_clean() {
    // An .rsm path is that machine alone; its project's corrections are
    // checked when the folder or srtr.toml is given (tests/check_gate.rs).
    let output = srtr(&["check", "samples/fig3/attacker.rsm"]);
    assert_eq!(
        output.status.code(),
        Some(0),
        "{}{}",
        stdout(&output),
        stderr(&output)
    );
    assert!(
        stdout(&output).contains("checked 1 file: no problems found"),
        "{}",
        stdout(&output)
    );
}

#[test]
fn check_syntax_error_reports_file_line_column_and_expectation() {
    let output = srtr(&["check", "tests/fixtures/check/syntax_error.rsm"]);
    assert_eq!(output.status.code(), Some(1));
    let out = stdout(&output);
    assert!(
        out.contains("error[syntax-error]: expected an operator or `)`, found `{`"),
        "{out}"
    );
    assert!(
        out.contains("tests/fixtures/check/syntax_error.rsm:5:15"),
        "{out}"
    );
}

#[test]
fn check_json_has_the_spec_shape() {
    let output = srtr(&[
        "check",
        "--format",
        "json",
        "tests/fixtures/check/syntax_error.rsm",
    ]);
    assert_eq!(output.status.code(), Some(1));
    let json: serde_json::Value = serde_json::from_slice(&output.stdout).expect("JSON on stdout");
    assert_eq!(
        json,
        serde_json::json!([{
            "file": "tests/fixtures/check/syntax_error.rsm",
            "line": 5,
            "column": 15,
            "end_line": 5,
            "end_column": 16,
            "severity": "error",
            "code": "syntax-error",
            "message": "expected an operator or `)`, found `{`"
        }])
    );
}

#[test]
fn check_json_of_a_clean_file_has_only_its_info_note() {
    let output = srtr(&["check", "--format", "json", "samples/fig3/attacker.rsm"]);
    assert_eq!(output.status.code(), Some(0));
    let json: serde_json::Value = serde_json::from_slice(&output.stdout).expect("JSON on stdout");
    assert_eq!(
        json,
        serde_json::json!([{
            "file": "samples/fig3/attacker.rsm",
            "line": 19,
            "column": 9,
            "end_line": 19,
            "end_column": 16,
            "severity": "info",
            "code": "unrepairable-parameter",
            "message": "parameter `viewAng` cannot be repaired: it reaches `sin`, which the solver cannot reason about exactly"
        }])
    );
}

#[test]
fn warnings_alone_exit_zero() {
    let output = srtr(&["check", "tests/fixtures/check/warning_only.rsm"]);
    assert_eq!(output.status.code(), Some(0));
    let out = stdout(&output);
    assert!(
        out.contains("warning[unreachable-state]: state `C` is never entered"),
        "{out}"
    );
    assert!(out.contains("checked 1 file: 1 warning"), "{out}");
}

#[test]
fn folders_are_searched_recursively() {
    let dir = scratch("recursive");
    std::fs::create_dir_all(dir.join("a/b")).expect("mkdir");
    std::fs::create_dir_all(dir.join("target")).expect("mkdir");
    let good = std::fs::read_to_string(root().join("samples/fig3/attacker.rsm")).expect("sample");
    std::fs::write(dir.join("a/b/good.rsm"), &good).expect("write");
    std::fs::write(
        dir.join("a/bad.rsm"),
        "machine M { states A; transition { return Z; } }\n",
    )
    .expect("write");
    // Build output is never searched.
    std::fs::write(dir.join("target/ignored.rsm"), "not rsm at all").expect("write");
    std::fs::write(dir.join("notes.txt"), "not rsm").expect("write");
    let output = srtr(&[
        "check",
        "--format",
        "json",
        dir.to_str().expect("UTF-8 path"),
    ]);
    assert_eq!(output.status.code(), Some(1));
    let json: Vec<serde_json::Value> = serde_json::from_slice(&output.stdout).expect("JSON");
    let json: Vec<_> = json
        .into_iter()
        .filter(|d| d["severity"] != "info")
        .collect();
    assert_eq!(json.len(), 1, "{json:?}");
    assert!(
        json[0]["file"]
            .as_str()
            .expect("file")
            .ends_with("a/bad.rsm")
    );
    assert_eq!(json[0]["code"], "unknown-name");
}

#[test]
fn missing_path_is_an_io_error() {
    let output = srtr(&["check", "does/not/exist.rsm"]);
    assert_eq!(output.status.code(), Some(2));
    assert!(stderr(&output).contains("cannot read `does/not/exist.rsm`: no such file or folder"));
}

#[test]
fn non_utf8_file_is_an_io_error() {
    let dir = scratch("non_utf8");
    let path = dir.join("latin1.rsm");
    std::fs::write(&path, b"machine M { states \xe9; }").expect("write");
    let output = srtr(&["check", path.to_str().expect("UTF-8 path")]);
    assert_eq!(output.status.code(), Some(2));
    assert!(
        stderr(&output).contains("not UTF-8 text (invalid byte at offset 19)"),
        "{}",
        stderr(&output)
    );
}

#[test]
fn usage_errors_exit_two() {
    let output = srtr(&["check", "--format", "xml", "samples"]);
    assert_eq!(output.status.code(), Some(2));
    let output = srtr(&["frobnicate"]);
    assert_eq!(output.status.code(), Some(2));
}

#[test]
fn version_and_help_exit_zero() {
    let output = srtr(&["--version"]);
    assert_eq!(output.status.code(), Some(0));
    assert_eq!(
        stdout(&output).trim(),
        format!("srtr {}", env!("CARGO_PKG_VERSION"))
    );
    let output = srtr(&["check", "--help"]);
    assert_eq!(output.status.code(), Some(0));
    assert!(stdout(&output).contains("--format"));
}

/// `srtr graph` (SPEC §7): DOT by default, Mermaid and SVG on request; with
/// `--trace`, the steps of the trace counted and its correction marked ✗
/// (the sample's parameters violate it); an unknown trace is a usage error
/// naming the traces there are; a machine with errors is a finding.
#[test]
fn graph_prints_the_state_graph() {
    let dot = srtr(&["graph", "samples/fig3"]);
    assert_eq!(dot.status.code(), Some(0), "{}", stderr(&dot));
    let text = stdout(&dot);
    assert!(text.starts_with("digraph Attacker {\n"), "{text}");
    assert!(
        text.contains("  KICK -> END [label=\"timeInKick > kickTimeout\""),
        "{text}"
    );

    let traced = srtr(&[
        "graph",
        "samples/fig3",
        "--format",
        "mermaid",
        "--trace",
        "run1",
    ]);
    assert_eq!(traced.status.code(), Some(0), "{}", stderr(&traced));
    let text = stdout(&traced);
    assert!(text.starts_with("stateDiagram-v2\n"), "{text}");
    assert!(
        text.contains("    GOTO --> KICK : ✗ t=5  expect KICK\n"),
        "{text}"
    );
    assert!(text.contains("    START --> GOTO : ×1\n"), "{text}");

    let svg = srtr(&["graph", "samples/fig3", "--format", "svg"]);
    assert_eq!(svg.status.code(), Some(0), "{}", stderr(&svg));
    let text = stdout(&svg);
    for state in ["START", "GOTO", "KICK", "END"] {
        assert!(
            text.contains(&format!("data-state=\"{state}\"")),
            "{state}: {text}"
        );
    }

    let unknown = srtr(&["graph", "samples/fig3", "--trace", "run9"]);
    assert_eq!(unknown.status.code(), Some(2));
    assert_eq!(
        stderr(&unknown),
        "error: no trace `run9`: the project's traces are `run1`\n"
    );

    let dir = scratch("graph_broken");
    std::fs::write(
        dir.join("m.rsm"),
        "machine M { states A; transition { return B; } }\n",
    )
    .expect("write");
    let broken = srtr(&["graph", dir.join("m.rsm").to_str().expect("UTF-8")]);
    assert_eq!(broken.status.code(), Some(1), "{}", stderr(&broken));
    assert!(stderr(&broken).contains("unknown"), "{}", stderr(&broken));
}
