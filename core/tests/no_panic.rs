//! Property tests: parse + lower + check never panic, whatever the bytes, and
//! neither does evaluating a machine that checked clean.
//!
//! Inputs are random bytes, and random mutations (deletions, duplications,
//! insertions of RSM tokens) of the samples, which reach far more of the
//! checker than noise does.

use proptest::prelude::*;

const SAMPLES: &[&str] = &[include_str!("../../samples/fig3/attacker.rsm")];

const TOKENS: &[&str] = &[
    "{",
    "}",
    "(",
    ")",
    ";",
    ",",
    "=",
    "<",
    "&&",
    "||",
    "!",
    "-",
    "/",
    "*",
    ".x",
    ".z",
    "return",
    "let",
    "if",
    "else",
    "state",
    "states",
    "param",
    "input",
    "var",
    "transition",
    "machine",
    "pi",
    "1e400",
    "0",
    ".5",
    "/*",
    "*/",
    "///",
    "\n",
    "é",
    "\u{0}",
    "sin(",
    "vec2(",
    "maxDist",
    "GOTO",
    "[",
    "]",
    "in",
];

#[derive(Clone, Debug)]
enum Mutation {
    Delete { at: usize, len: usize },
    Duplicate { at: usize, len: usize },
    Insert { at: usize, token: usize },
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        (any::<usize>(), 1usize..40).prop_map(|(at, len)| Mutation::Delete { at, len }),
        (any::<usize>(), 1usize..40).prop_map(|(at, len)| Mutation::Duplicate { at, len }),
        (any::<usize>(), any::<usize>()).prop_map(|(at, token)| Mutation::Insert { at, token }),
    ]
}

fn apply(text: &str, mutations: &[Mutation]) -> String {
    let mut bytes = text.as_bytes().to_vec();
    for mutation in mutations {
        let n = bytes.len().max(1);
        match *mutation {
            Mutation::Delete { at, len } => {
                let at = at % n;
                let end = (at + len).min(bytes.len());
                bytes.drain(at.min(end)..end);
            }
            Mutation::Duplicate { at, len } => {
                let at = at % n;
                let end = (at + len).min(bytes.len());
                let copy: Vec<u8> = bytes[at.min(end)..end].to_vec();
                bytes.splice(at.min(end)..at.min(end), copy);
            }
            Mutation::Insert { at, token } => {
                let at = (at % n).min(bytes.len());
                let token = TOKENS[token % TOKENS.len()].as_bytes();
                bytes.splice(at..at, token.iter().copied());
            }
        }
    }
    String::from_utf8_lossy(&bytes).into_owned()
}

/// Checks, and when the machine is runnable evaluates the paper's τ5 and an
/// empty element: neither may panic.
fn exercise(text: &str) {
    let analysis = srtr_core::analyze(text);
    for diagnostic in &analysis.diagnostics {
        assert!(
            diagnostic.span.end <= text.len(),
            "span past the end: {diagnostic:?}"
        );
        assert!(
            text.is_char_boundary(diagnostic.span.start)
                && text.is_char_boundary(diagnostic.span.end)
        );
    }
    if let Some(machine) = analysis.runnable() {
        let params = machine.param_values();
        for element in [
            r#"{"t": 5, "state": "GOTO", "inputs": {"ballLoc": [30, 40], "robotLoc": [0, 0], "robotAng": 0, "targetAng": 0.05235987755982988, "time": 5}, "vars": {"lastKick": 2, "timeInKick": 0}}"#,
            r#"{"t": 0, "state": "START"}"#,
        ] {
            let element = serde_json::from_str(element).expect("valid JSON");
            let _ = srtr_core::eval::step(machine, &params, &element);
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, ..ProptestConfig::default() })]

    #[test]
    fn random_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..400)) {
        exercise(&String::from_utf8_lossy(&bytes));
    }

    #[test]
    fn mutated_samples_never_panic(
        sample in 0..SAMPLES.len(),
        mutations in proptest::collection::vec(mutation(), 1..8),
    ) {
        exercise(&apply(SAMPLES[sample], &mutations));
    }
}

#[test]
fn samples_are_clean() {
    for sample in SAMPLES {
        let analysis = srtr_core::analyze(sample);
        let problems: Vec<_> = analysis
            .diagnostics
            .iter()
            .filter(|d| d.severity != srtr_core::diagnostic::Severity::Info)
            .collect();
        assert_eq!(problems, Vec::<&srtr_core::diagnostic::Diagnostic>::new());
    }
}
