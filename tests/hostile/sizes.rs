//! Sizes that once cost quadratic time: a line with 10,000 diagnostics on
//! it, and `fmt --check` of a re-indented 100,000-line file. Each finishes
//! within the suite's bound and prints a bounded amount.

use crate::common::{self, arg};
use crate::{bounded, expect};

/// 10,000 unused parameters on one line: every warning used to print the
/// whole 200 KB line (over 60 s and 2.9 GB); now each shows a window of it.
#[test]
fn diagnostics_on_a_very_long_line_show_a_window_of_it() {
    let dir = tempfile::tempdir().expect("a temporary folder");
    let params: Vec<String> = (0..10_000).map(|i| format!("param p{i} = {i};")).collect();
    let text = format!(
        "machine M {{\n  states A, B;\n  input x: num;\n  {}\n  transition {{\n    if (x > 1) {{ return B; }}\n    return A;\n  }}\n}}\n",
        params.join(" ")
    );
    let path = dir.path().join("long.rsm");
    std::fs::write(&path, &text).expect("writes");
    let output = bounded(&["check", arg(&path), "--color", "never"]);
    expect(
        &output,
        0,
        &["10000 warnings", "parameter `p5000` is never used"],
    );
    let stdout = common::stdout(&output);
    // The real column of `p5000`, and a window of the line around it.
    let column =
        text.find("p5000 ").expect("present") - text.find("  param p0").expect("present") + 1;
    assert!(
        stdout.contains(&format!("long.rsm:4:{column}")),
        "the column of p5000"
    );
    let longest = stdout.lines().map(str::len).max().unwrap_or(0);
    assert!(longest < 400, "a line of {longest} bytes was printed");
    assert!(stdout.len() < 8 << 20, "{} bytes printed", stdout.len());
}

/// Every line of a 90,000-line machine re-indented: the diff no longer
/// searches for a shortest edit script past its deadline.
#[test]
fn fmt_check_of_a_reindented_large_file_answers() {
    let dir = tempfile::tempdir().expect("a temporary folder");
    let mut text = String::from("machine M {\n  states A, B;\n  input x: num;\n  transition {\n");
    for i in 0..30_000 {
        text.push_str(&format!(
            "      if (x > {i}) {{\n        return B;\n      }}\n"
        ));
    }
    text.push_str("    return A;\n  }\n}\n");
    let path = dir.path().join("wide.rsm");
    std::fs::write(&path, &text).expect("writes");
    let output = bounded(&["fmt", "--check", arg(&path)]);
    assert_eq!(output.status.code(), Some(1), "{}", common::stderr(&output));
    let diff = common::stdout(&output);
    assert!(diff.starts_with("--- "), "a unified diff");
    assert!(
        diff.contains("\n-      if (x > 29999) {\n"),
        "the last line is in the diff"
    );
    assert!(
        diff.contains("\n+    if (x > 29999) {\n"),
        "and its new indentation"
    );
}

/// A `[deploy]` parameters file of 200,000 keys besides the machine's
/// (3.5 MiB, under the 4 MiB cap): reading and binding it took 43–58 s in
/// a release build (a search per key); `check` and `repair --write` now
/// answer within the suite's bound in a debug build, the repair changing
/// the one bound value and no other line.
#[test]
fn a_parameters_file_of_200_000_keys_is_checked_and_rewritten() {
    use std::fmt::Write as _;
    let dir = crate::fig3("deploy_200k");
    let mut yaml = String::from("attacker:\n  ros__parameters:\n    maxDist: 80.0\n");
    for key in 0..200_000 {
        let _ = writeln!(yaml, "    k{key}: {}.5", key % 100);
    }
    assert!(yaml.len() < 4 << 20, "{} bytes", yaml.len());
    std::fs::write(dir.join("params.yaml"), &yaml).expect("writes the parameters");
    crate::rewrite(&dir.join("srtr.toml"), |text| {
        format!("{text}\n[deploy]\nfile = \"params.yaml\"\nnode = \"attacker\"\n")
    });
    let output = bounded(&["check", arg(&dir), "--color", "never"]);
    // The one correction is violated; the parameters file holds no drift.
    expect(&output, 1, &["violated-correction"]);
    let said = format!("{}{}", common::stdout(&output), common::stderr(&output));
    assert!(!said.contains("param-drift"), "{said}");
    let output = bounded(&["repair", arg(&dir), "--write", "--color", "never"]);
    expect(&output, 0, &["params.yaml"]);
    let written = std::fs::read_to_string(dir.join("params.yaml")).expect("reads");
    let (old, new): (Vec<&str>, Vec<&str>) = (yaml.lines().collect(), written.lines().collect());
    assert_eq!(old.len(), new.len());
    let changed: Vec<(&str, &str)> = old
        .iter()
        .zip(&new)
        .filter(|(a, b)| a != b)
        .map(|(a, b)| (*a, *b))
        .collect();
    assert_eq!(changed.len(), 1, "{changed:?}");
    assert!(
        changed[0].0 == "    maxDist: 80.0" && changed[0].1.starts_with("    maxDist: "),
        "{changed:?}"
    );
    let output = bounded(&["check", arg(&dir), "--color", "never"]);
    expect(&output, 0, &[]);
}
