//! `srtr fmt` end to end: `--check` as a gate that writes nothing, rewriting
//! in place, and files that cannot be formatted.

mod common;

use std::path::{Path, PathBuf};

use common::{arg, shown, srtr, stderr, stdout};

const FIG3: &str = include_str!("../samples/fig3/attacker.rsm");

/// A fresh folder `fmt_cli_NAME` under the target's temporary folder.
fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("fmt_cli_{name}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("create scratch folder");
    dir
}

/// The fig3 attacker with its layout spoiled: tabs, no spaces around `=`,
/// and a statement on the line of another.
fn messy_fig3() -> String {
    FIG3.replace("  param viewAng = pi / 6;", "\tparam viewAng=pi/6;")
        .replace("      return GOTO;\n    }", "      return GOTO; }")
}

fn read(path: &Path) -> String {
    std::fs::read_to_string(path).expect("read")
}

#[test]
fn check_on_the_canonical_sample_exits_0_and_prints_nothing() {
    let output = srtr(&["fmt", "--check", "samples"]);
    assert_eq!(output.status.code(), Some(0), "{}", stderr(&output));
    assert_eq!(stdout(&output), "");
    assert_eq!(stderr(&output), "");
}

#[test]
fn check_on_a_messy_file_prints_a_diff_exits_1_and_writes_nothing() {
    let dir = scratch("check");
    let machine = dir.join("attacker.rsm");
    std::fs::write(&machine, messy_fig3()).expect("write");
    let output = srtr(&["fmt", "--check", arg(&dir)]);
    assert_eq!(output.status.code(), Some(1), "{}", stderr(&output));
    let diff = stdout(&output);
    let shown = shown(&machine);
    assert!(
        diff.starts_with(&format!("--- a/{shown}\n+++ b/{shown}\n@@ ")),
        "{diff}"
    );
    assert!(diff.contains("\n-\tparam viewAng=pi/6;\n"), "{diff}");
    assert!(diff.contains("\n+  param viewAng = pi / 6;\n"), "{diff}");
    assert!(diff.contains("\n-      return GOTO; } else if"), "{diff}");
    assert_eq!(stderr(&output), "");
    assert_eq!(read(&machine), messy_fig3(), "--check changed the file");
}

#[test]
fn without_check_the_file_is_rewritten_and_then_passes_the_check() {
    let dir = scratch("write");
    let messy = dir.join("attacker.rsm");
    let tidy = dir.join("nested/tidy.rsm");
    std::fs::create_dir_all(tidy.parent().expect("parent")).expect("create");
    std::fs::write(&messy, messy_fig3()).expect("write");
    std::fs::write(&tidy, FIG3).expect("write");

    let output = srtr(&["fmt", arg(&dir)]);
    assert_eq!(output.status.code(), Some(0), "{}", stderr(&output));
    assert_eq!(stdout(&output), "");
    // One line per rewritten file; the tidy one is not mentioned.
    assert_eq!(stderr(&output), format!("formatted {}\n", shown(&messy)));
    assert_eq!(read(&messy), FIG3);
    assert_eq!(read(&tidy), FIG3);

    let output = srtr(&["fmt", "--check", arg(&dir)]);
    assert_eq!(output.status.code(), Some(0), "{}", stdout(&output));
    assert_eq!(stdout(&output), "");
}

#[test]
fn crlf_files_stay_crlf() {
    let dir = scratch("crlf");
    let machine = dir.join("m.rsm");
    std::fs::write(&machine, "machine M {\r\nstates A;\r\n}\r\n").expect("write");
    let output = srtr(&["fmt", arg(&machine)]);
    assert_eq!(output.status.code(), Some(0), "{}", stderr(&output));
    assert_eq!(read(&machine), "machine M {\r\n  states A;\r\n}\r\n");
}

#[test]
fn a_syntax_error_exits_2_naming_file_line_and_column_and_the_rest_is_formatted() {
    let dir = scratch("syntax");
    let broken = dir.join("a_broken.rsm");
    let messy = dir.join("b_messy.rsm");
    let text = "machine M {\n  states A, B\n  start A;\n}\n";
    std::fs::write(&broken, text).expect("write");
    std::fs::write(&messy, "machine M {states A;}").expect("write");

    let output = srtr(&["fmt", "--check", arg(&dir)]);
    assert_eq!(output.status.code(), Some(2));
    assert_eq!(
        stderr(&output),
        format!(
            "error: {}:3:3: cannot format: expected `,` or `;`, found `start`\n",
            shown(&broken)
        )
    );
    assert!(
        stdout(&output).contains("+  states A;"),
        "{}",
        stdout(&output)
    );

    let output = srtr(&["fmt", arg(&dir)]);
    assert_eq!(output.status.code(), Some(2));
    assert!(
        stderr(&output).contains(&format!("formatted {}", shown(&messy))),
        "{}",
        stderr(&output)
    );
    assert_eq!(read(&broken), text, "a broken file was changed");
    assert_eq!(read(&messy), "machine M {\n  states A;\n}\n");
}

#[test]
fn a_missing_path_exits_2() {
    let output = srtr(&["fmt", "--check", "no/such/folder"]);
    assert_eq!(output.status.code(), Some(2));
    assert_eq!(
        stderr(&output),
        "error: cannot read `no/such/folder`: no such file or folder\n"
    );
}
