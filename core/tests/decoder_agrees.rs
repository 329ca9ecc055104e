//! `eval::Decoder`, which reads a trace element's JSON straight into an
//! environment for the impact count, against the ordinary path (parse the
//! element, then `eval::bind`) on generated elements: clean ones, and ones
//! with missing, doubled, ill-typed, escaped and extra fields. Whenever the
//! decoder answers, the ordinary path gives the same environment and `t`;
//! whenever it declines, the ordinary path fails too, or the element has an
//! escaped name (which the decoder leaves to it).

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
        object(&["x", "p", "x", "p", "y", "\\x"]).prop_map(|o| format!("\"inputs\": {o}")),
        object(&["on", "on", "off"]).prop_map(|o| format!("\"vars\": {o}")),
        value().prop_map(|v| format!("\"stamp\": {v}")),
        value().prop_map(|v| format!("\"other\": {v}")),
    ];
    // Mostly well-formed elements, so that the decoder answers often.
    let clean = (0u64..100, prop::sample::select(vec!["A", "B"]), -1e3f64..1e3).prop_map(
        |(t, state, x)| {
            format!(
                "{{\"t\": {t}, \"state\": \"{state}\", \"inputs\": {{\"x\": {x}, \"p\": [1, {x}]}}, \"vars\": {{\"on\": true}}}}"
            )
        },
    );
    prop_oneof![
        1 => clean,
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
