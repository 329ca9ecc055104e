//! Human output shows only printable text: escape sequences and
//! bidirectional controls in comments, names and trace states are shown
//! replaced, never sent to the terminal (or a CI log) as they are.

use std::process::Output;

use crate::common::arg;
use crate::{bounded, fig3, rewrite};

fn assert_printable(output: &Output, what: &str) {
    for (stream, bytes) in [("stdout", &output.stdout), ("stderr", &output.stderr)] {
        let text = String::from_utf8_lossy(bytes);
        let bad: Vec<char> = text
            .chars()
            .filter(|&c| {
                (c.is_control() && c != '\n' && c != '\t')
                    || matches!(c, '\u{202a}'..='\u{202e}' | '\u{2066}'..='\u{2069}')
            })
            .collect();
        assert!(bad.is_empty(), "{what}: {stream} has {bad:?}:\n{text}");
    }
}

#[test]
fn escapes_in_comments_names_and_states_do_not_reach_the_terminal() {
    let dir = fig3("terminal_escapes");
    let machine = dir.join("attacker.rsm");
    // A comment that would clear the screen and recolour it, on the line a
    // diagnostic shows. (A bidirectional override in a comment is an error
    // of its own now, which would stop `params` and `repair` before their
    // reports: gate.rs checks that it is not printed either.)
    rewrite(&machine, |text| {
        text.replace(
            "param viewAng = pi / 6;",
            "param viewAng = pi / 6; // \u{1b}[2J\u{1b}[31mred \u{9b}0m",
        )
    });
    let trace = dir.join("traces/run1.jsonl");
    rewrite(&trace, |lines| {
        lines.replace("\"state\": \"START\"", "\"state\": \"\\u001b[2JSTART\"")
    });

    for args in [
        vec!["check", arg(&dir), "--color", "never"],
        vec!["check", arg(&dir), "--color", "always"],
        vec!["params", arg(&machine)],
        vec!["trace", "info", arg(&trace)],
        vec!["repair", arg(&dir)],
        vec!["repair", arg(&dir), "--diff"],
    ] {
        let output = bounded(&args);
        if args.contains(&"always") {
            // Colour is ours to send; nothing else is.
            let text = strip_colour(&String::from_utf8_lossy(&output.stdout));
            assert!(!text.contains('\u{1b}'), "{text}");
            continue;
        }
        assert_printable(&output, &format!("{args:?}"));
    }
}

#[test]
fn escapes_in_github_annotations_are_made_printable() {
    let dir = fig3("terminal_github");
    // An unknown state with ESC, BEL and a right-to-left override, which
    // the annotation's message quotes.
    rewrite(&dir.join("srtr.toml"), |text| {
        text.replace(
            "expect = \"KICK\"",
            "expect = \"\\u001b]0;title\\u0007\\u202eKICK\"",
        )
    });
    let output = bounded(&["check", arg(&dir), "--format", "github"]);
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(
        stdout.contains("::error file=") && stdout.contains("]0;title?"),
        "{stdout}"
    );
    assert_printable(&output, "--format github");
}

/// Removes the colour sequences termcolor writes (`ESC [ digits ; … m`),
/// leaving any other escape in place.
fn strip_colour(text: &str) -> String {
    let mut out = String::new();
    let mut rest = text;
    while let Some(at) = rest.find('\u{1b}') {
        out.push_str(&rest[..at]);
        let tail = &rest[at + 1..];
        let colour = tail.strip_prefix('[').and_then(|t| {
            let end = t.find(|c: char| !(c.is_ascii_digit() || c == ';'))?;
            t[end..].starts_with('m').then(|| &t[end + 1..])
        });
        match colour {
            Some(after) => rest = after,
            None => {
                out.push('\u{1b}');
                rest = tail;
            }
        }
    }
    out.push_str(rest);
    out
}
