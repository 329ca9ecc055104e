//! The gate never goes green by mistake.

use crate::common::arg;
use crate::{bounded, expect, fig3, rewrite};

/// Issue 17, 1: a broken machine named through its `srtr.toml` fails the
/// gate, in every output format.
#[test]
fn a_broken_machine_fails_the_gate_however_the_project_is_named() {
    let dir = fig3("gate_broken_machine");
    rewrite(&dir.join("attacker.rsm"), |text| {
        text.replace("param kickTimeout = 2;", "param kickTimeout = ;")
    });
    let project = dir.join("srtr.toml");
    for named in [arg(&project), arg(&dir)] {
        for format in ["human", "json", "github", "sarif"] {
            let output = bounded(&["check", named, "--format", format]);
            expect(&output, 1, &["syntax-error", "unchecked-corrections"]);
        }
    }
}

/// A project whose machine cannot be read at all fails the gate too.
#[test]
fn a_missing_machine_fails_the_gate() {
    let dir = fig3("gate_missing_machine");
    std::fs::remove_file(dir.join("attacker.rsm")).expect("removes");
    let output = bounded(&["check", arg(&dir.join("srtr.toml"))]);
    expect(
        &output,
        1,
        &["invalid-project", "cannot read the machine", "srtr.toml:2:"],
    );
}

/// Every unknown key of a `srtr.toml` is reported at once, not only the
/// first (issue 17, 8).
#[test]
fn every_unknown_key_of_the_project_file_is_reported() {
    let dir = fig3("gate_unknown_keys");
    let project = dir.join("srtr.toml");
    rewrite(&project, |text| {
        text.replace("penalty = 1.0", "penalti = 1.0")
            .replace("timeout_ms = 10000", "timeout = 10000")
            .replace("expect = \"KICK\"", "expected = \"KICK\"")
    });
    let output = bounded(&["check", arg(&project), "--format", "json"]);
    expect(&output, 1, &["`penalti`", "`timeout`", "`expected`"]);
    let json: Vec<serde_json::Value> =
        serde_json::from_str(&crate::common::stdout(&output)).expect("JSON");
    let unknown = json
        .iter()
        .filter(|d| {
            d["message"]
                .as_str()
                .is_some_and(|m| m.starts_with("unknown key"))
        })
        .count();
    assert_eq!(unknown, 3, "{json:?}");
}

/// A "Trojan Source" comment (a bidirectional override) fails the gate,
/// and the character itself is not printed (issue 17, 8).
#[test]
fn a_direction_override_in_a_comment_fails_the_gate() {
    let dir = fig3("gate_trojan_source");
    rewrite(&dir.join("attacker.rsm"), |text| {
        text.replace(
            "param viewAng = pi / 6;",
            "param viewAng = pi / 6; // \u{202e} }; KICK nruter {\u{2066}",
        )
    });
    let output = bounded(&["check", arg(&dir), "--color", "never"]);
    expect(
        &output,
        1,
        &[
            "text-direction-control",
            "U+202E RIGHT-TO-LEFT OVERRIDE",
            "U+2066",
        ],
    );
    let shown = format!(
        "{}{}",
        crate::common::stdout(&output),
        crate::common::stderr(&output)
    );
    assert!(
        !shown.contains('\u{202e}') && !shown.contains('\u{2066}'),
        "{shown}"
    );
}

/// Classic Mac OS line endings (a lone `\r`) are one clear error, not a
/// first `//` comment that swallows the file (issue 17, 8).
#[test]
fn lines_ended_by_a_lone_carriage_return_fail_the_gate_clearly() {
    let dir = fig3("gate_cr_line_endings");
    rewrite(&dir.join("attacker.rsm"), |text| text.replace('\n', "\r"));
    let output = bounded(&["check", arg(&dir), "--format", "json"]);
    expect(&output, 1, &["line-endings", "carriage return alone"]);
    let json: Vec<serde_json::Value> =
        serde_json::from_str(&crate::common::stdout(&output)).expect("JSON");
    let on_machine: Vec<&serde_json::Value> = json
        .iter()
        .filter(|d| {
            d["file"]
                .as_str()
                .is_some_and(|f| f.ends_with("attacker.rsm"))
        })
        .collect();
    assert_eq!(on_machine.len(), 1, "{json:?}");
    assert_eq!(on_machine[0]["code"], "line-endings");
}
