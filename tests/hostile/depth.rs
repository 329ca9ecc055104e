//! Nesting: up to `MAX_DEPTH` (10,000) levels every command answers; past
//! it a clear `too-deep` error at the place; never a stack overflow.

use std::path::PathBuf;

use crate::common::arg;
use crate::{bounded, expect, fig3};

const MAX_DEPTH: usize = 10_000;

/// The fig3 machine with its transition replaced by `body`.
fn machine_with(name: &str, body: &str) -> PathBuf {
    let dir = fig3(name);
    let path = dir.join("attacker.rsm");
    let text = std::fs::read_to_string(&path).expect("reads");
    let head = &text[..text.find("  transition {").expect("a transition")];
    std::fs::write(&path, format!("{head}  transition {{\n{body}\n  }}\n}}\n")).expect("writes");
    dir
}

/// The transition bodies that nest `n` levels deep, by construct.
fn bodies(n: usize) -> Vec<(&'static str, String)> {
    let ifs = format!(
        "{}return KICK;\n{}return state;",
        "if (time > 1) {\n".repeat(n),
        "}\n".repeat(n)
    );
    let negations = format!(
        "if ({}time > maxDist) {{ return KICK; }}\nreturn state;",
        "-".repeat(n)
    );
    let parens = format!(
        "if ({}time{} > maxDist) {{ return KICK; }}\nreturn state;",
        "(".repeat(n),
        ")".repeat(n)
    );
    let ands = format!(
        "if ({}) {{ return KICK; }}\nreturn state;",
        vec!["time > maxDist"; n].join(" && ")
    );
    let sums = format!(
        "if (time > maxDist{}) {{ return KICK; }}\nreturn state;",
        " + 1".repeat(n)
    );
    let else_ifs = format!(
        "if (time > 0) {{ return KICK; }}{}\nreturn state;",
        " else if (time > maxDist) { return GOTO; }".repeat(n)
    );
    let mut lets = String::from("let a0 = time;\n");
    for i in 1..n {
        lets.push_str(&format!("let a{i} = a{} + maxDist;\n", i - 1));
    }
    lets.push_str(&format!(
        "if (a{} > 0) {{ return KICK; }}\nreturn state;",
        n - 1
    ));
    vec![
        ("ifs", ifs),
        ("negations", negations),
        ("parens", parens),
        ("ands", ands),
        ("sums", sums),
        ("else_ifs", else_ifs),
        ("lets", lets),
    ]
}

/// Just within the limit, check, residual and repair all answer: no
/// `too-deep`, no abort (`bounded` fails on a signal).
#[test]
fn every_construct_nested_just_within_the_limit_is_analysed() {
    for (kind, body) in bodies(MAX_DEPTH - 20) {
        let dir = machine_with(&format!("depth_within_{kind}"), &body);
        let trace = format!("run1={}", arg(&dir.join("traces/run1.jsonl")));
        for args in [
            vec!["check", arg(&dir)],
            vec!["residual", arg(&dir), "--trace", &trace, "--at", "5"],
            vec!["repair", arg(&dir), "--timeout-ms", "20000"],
        ] {
            let output = bounded(&args);
            let text = format!(
                "{}{}",
                crate::common::stdout(&output),
                crate::common::stderr(&output)
            );
            assert!(!text.contains("too-deep"), "{kind} {args:?}: {text}");
            assert!(
                matches!(output.status.code(), Some(0 | 1)),
                "{kind} {args:?}: {text}"
            );
        }
    }
}

/// Ten times past the limit: one `too-deep` error at the place, exit 1 for
/// the check and the gate, and the commands that need a runnable machine
/// stop with it.
#[test]
fn every_construct_nested_past_the_limit_is_a_too_deep_error() {
    for (kind, body) in bodies(10 * MAX_DEPTH) {
        let dir = machine_with(&format!("depth_past_{kind}"), &body);
        let output = bounded(&["check", arg(&dir), "--format", "json"]);
        let json: Vec<serde_json::Value> = serde_json::from_slice(&output.stdout).expect("JSON");
        let deep: Vec<_> = json.iter().filter(|d| d["code"] == "too-deep").collect();
        assert_eq!(deep.len(), 1, "{kind}: {:?}", deep.get(..3));
        assert_eq!(deep[0]["severity"], "error", "{kind}");
        assert!(
            deep[0]["file"]
                .as_str()
                .expect("file")
                .ends_with("attacker.rsm"),
            "{kind}"
        );
        assert_eq!(output.status.code(), Some(1), "{kind}");
        let output = bounded(&["repair", arg(&dir)]);
        expect(&output, 1, &["too-deep", "10000 levels"]);
    }
}
