//! `eval::Decoder`, which reads a trace element's JSON straight into an
//! environment for the impact count, against the ordinary path (parse the
//! element, then `eval::bind`) on generated elements: clean ones, and ones
//! with missing, doubled, ill-typed, escaped and extra fields. Whenever the
//! decoder answers, the ordinary path gives the same environment and `t`;
//! whenever it declines, the ordinary path fails too, or the element has an
//! escaped name (which the decoder leaves to it). "The same environment"
//! means the same bits: `-0` stays negative, and every number is the one
//! `serde_json` reads, to the last ulp.

use proptest::prelude::*;
use srtr_core::eval::{self, Decoder};
use srtr_core::trace::TraceElement;

const MACHINE: &str = "machine M {
  states A, B;
  input x: num;
  input p: vec2;
  var on: bool;
  param k = 2;
  transition { return A; }
}
";

/// One value as JSON text: numbers of every shape, and the wrong types.
fn value() -> impl Strategy<Value = String> {
    prop_oneof![
        (-1_000_000i64..1_000_000).prop_map(|n| n.to_string()),
        (-1e6f64..1e6).prop_map(|x| format!("{x}")),
        (-1e6f64..1e6).prop_map(|x| format!("{x:e}")),
        // Every f64, written as Rust writes it (the shortest digits that
        // read back) and with more digits than that.
        any::<f64>().prop_map(|x| format!("{x:?}")),
        any::<f64>().prop_map(|x| format!("{x:.20e}")),
        (0u64..1 << 60, -30i32..30).prop_map(|(m, e)| format!("{m}e{e}")),
        (0u64..100_000, 0u32..25)
            .prop_map(|(m, zeros)| format!("{m}.{}1", "0".repeat(zeros as usize))),
        prop::sample::select(vec![
            "-0",
            "-0.0",
            "-0e5",
            "0e0",
            "1E+2",
            "1e-400",
            "-1e-400",
            "4.9e-324",
            "2.2250738585072011e-308",
            "1.7976931348623157e308",
            "1.7976931348623159e308",
            "9007199254740993",
            "123456789012345678901234567890",
            "1.0000000000000000000001",
            // Not JSON numbers: the decoder must decline what serde_json refuses.
            "01",
            "1.",
            ".5",
            "+1",
            "1e",
            "-",
            "1.5.2",
            "0x10",
            "Infinity",
            "NaN",
        ])
        .prop_map(str::to_owned),
        Just("-0".to_owned()),
        Just("1e400".to_owned()),
        Just("18446744073709551615".to_owned()),
        Just("true".to_owned()),
        Just("false".to_owned()),
        Just("null".to_owned()),
        Just("\"1\"".to_owned()),
        ((-1e3f64..1e3), (-1e3f64..1e3)).prop_map(|(x, y)| format!("[{x}, {y}]")),
        Just("[1, 2, 3]".to_owned()),
        Just("[1]".to_owned()),
        Just("{\"a\": [1, {}]}".to_owned()),
        Just("{\"a\": [1e400]}".to_owned()),
        Just(
            "[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[1]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]"
                .to_owned()
        ),
        Just("\"caf\u{e9}\"".to_owned()),
        Just("\"tab\there\"".to_owned()),
        Just("\"\\n\"".to_owned()),
        Just("tru".to_owned()),
        Just("nul".to_owned()),
    ]
}

/// An object of `key: value` pairs, from keys that mostly are the slots'.
fn object(keys: &'static [&'static str]) -> impl Strategy<Value = String> {
    prop::collection::vec((prop::sample::select(keys.to_vec()), value()), 0..5).prop_map(|pairs| {
        let fields: Vec<String> = pairs
            .iter()
            .map(|(k, v)| format!("{}: {v}", json_string(k)))
            .collect();
        format!("{{{}}}", fields.join(", "))
    })
}

fn json_string(text: &str) -> String {
    if let Some(rest) = text.strip_prefix('\\') {
        // An escaped first letter: the same name, written another way.
        let first = rest.chars().next().unwrap_or('A');
        format!("\"\\u{:04x}{}\"", first as u32, &rest[first.len_utf8()..])
    } else {
        format!("\"{text}\"")
    }
}

/// A whole element: its top-level fields in any order, some missing, some
/// twice, some of the wrong type.
fn element() -> impl Strategy<Value = String> {
    let field = prop_oneof![
        (0u64..100).prop_map(|t| format!("\"t\": {t}")),
        Just("\"t\": -1".to_owned()),
        Just("\"t\": 1.5".to_owned()),
        prop::sample::select(vec!["A", "B", "C", "\\A", ""])
            .prop_map(|s| format!("\"state\": {}", json_string(s))),
        Just("\"state\": 1".to_owned()),
        object(&["x", "p", "x", "p", "y", "\\x", "\u{e9}t\u{e9}"])
            .prop_map(|o| format!("\"inputs\": {o}")),
        object(&["on", "on", "off"]).prop_map(|o| format!("\"vars\": {o}")),
        value().prop_map(|v| format!("\"stamp\": {v}")),
        value().prop_map(|v| format!("\"other\": {v}")),
    ];
    // Mostly well-formed elements, so that the decoder answers often, with
    // each number (and `t`) now and then of another shape.
    let t = prop_oneof![
        9 => (0u64..100).prop_map(|t| t.to_string()),
        1 => prop::sample::select(vec!["007", "1e1", "-0", "18446744073709551615", "18446744073709551616"])
            .prop_map(str::to_owned),
    ];
    let number = || {
        prop_oneof![
            3 => (-1e3f64..1e3).prop_map(|x| x.to_string()),
            2 => value(),
        ]
    };
    // Now and then an input the machine does not declare, whose value the
    // ordinary reader still reads (a number out of range fails it there).
    let undeclared = prop_oneof![
        3 => Just(String::new()),
        1 => prop::sample::select(vec![
            "\"y\": 1e400",
            "\"y\": [1, 1e400]",
            "\"y\": {\"deep\": [1e-400, -0]}",
            "\"y\": \"s\"",
            "\"\u{e9}t\u{e9}\": 1",
        ])
        .prop_map(|extra| format!(", {extra}")),
    ];
    let clean = (t, prop::sample::select(vec!["A", "B"]), number(), number(), undeclared).prop_map(
        |(t, state, x, y, extra)| {
            format!(
                "{{\"t\": {t}, \"state\": \"{state}\", \"inputs\": {{\"x\": {x}, \"p\": [1, {y}]{extra}}}, \"vars\": {{\"on\": true}}}}"
            )
        },
    );
    let spaced = (
        clean.clone(),
        prop::sample::select(vec!["", " ", "\n", "\t", "\r\n  "]),
    )
        .prop_map(|(json, space)| {
            let mut out = String::new();
            for c in json.chars() {
                match c {
                    ' ' => out += space,
                    ',' | ':' | '[' | ']' | '{' | '}' => {
                        out.push(c);
                        out += space;
                    }
                    _ => out.push(c),
                }
            }
            format!("{space}{out}{space}")
        });
    // A clean element with one more field: a key it has already (which the
    // ordinary readers refuse), or a new one.
    let doubled = (
        clean.clone(),
        prop::sample::select(vec![
            "\"t\": 3",
            "\"state\": \"B\"",
            "\"inputs\": {}",
            "\"vars\": {\"on\": false}",
            "\"stamp\": 1.5, \"stamp\": null",
            "\"stamp\": 2",
            "\"stamp\": \"now\"",
            "\"robot\": \"r2\"",
        ]),
    )
        .prop_map(|(json, extra)| format!("{}, {extra}}}", &json[..json.len() - 1]));
    prop_oneof![
        1 => clean,
        1 => spaced,
        1 => doubled,
        3 => prop::collection::vec(field, 0..8)
            .prop_map(|fields| format!("{{{}}}", fields.join(", "))),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(4000))]

    #[test]
    fn the_decoder_and_bind_agree(json in element()) {
        let analysis = srtr_core::analyze(MACHINE);
        let machine = analysis.runnable().expect("the machine checks clean");
        let mut decoder = Decoder::new(machine);
        let mut env = decoder.env();
        let decoded = decoder.decode(json.as_bytes(), &mut env);
        let parsed = serde_json::from_str::<TraceElement>(&json);
        let bound = parsed
            .as_ref()
            .ok()
            .map(|element| (element.t, eval::bind(machine, element)));
        match decoded {
            Some(t) => {
                let Some((parsed_t, Ok(bound))) = bound else {
                    panic!("decoded, but the ordinary path fails: {json}");
                };
                prop_assert_eq!(t, parsed_t, "{}", json);
                prop_assert_eq!(format!("{env:?}"), format!("{bound:?}"), "{}", json);
                prop_assert_eq!(env, bound, "{}", json);
            }
            None => prop_assert!(
                !matches!(bound, Some((_, Ok(_)))) || json.contains('\\'),
                "declined, but the ordinary path binds: {}",
                json
            ),
        }
    }
}

/// What the JSON Lines index asks of a line (`trace/jsonl.rs`'s `Head`):
/// `t`, a string `state`, objects `inputs` and `vars` of any values, a
/// `stamp` that is a number or `null`.
#[derive(serde::Deserialize)]
#[allow(dead_code)] // Read only to check the types.
struct Head {
    t: u64,
    state: String,
    #[serde(default)]
    inputs: std::collections::HashMap<String, serde::de::IgnoredAny>,
    #[serde(default)]
    vars: std::collections::HashMap<String, serde::de::IgnoredAny>,
    #[serde(default)]
    stamp: Option<f64>,
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    /// The index reads most lines with the scanner the decoder uses, and
    /// the rest with serde: either way it takes a line, with its `t`, just
    /// when serde takes it.
    #[test]
    fn the_json_lines_index_takes_what_serde_takes(json in element()) {
        prop_assume!(!json.contains(['\n', '\r']) && !json.trim().is_empty());
        let dir = tempfile::tempdir().expect("a temporary folder");
        let path = dir.path().join("run.jsonl");
        std::fs::write(&path, format!("{json}\n")).expect("writes");
        let indexed = srtr_core::trace::JsonlTrace::open(&path).map(|trace| trace.timesteps());
        let head = serde_json::from_str::<Head>(&json).map(|head| vec![head.t]);
        prop_assert_eq!(indexed.ok(), head.ok(), "{}", json);
    }
}
