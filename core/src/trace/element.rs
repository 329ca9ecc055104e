//! One trace element, in the JSON shape of SPEC §5:
//! `{"t": 5, "state": "GOTO", "inputs": {...}, "vars": {...}, "stamp": 0.5}`.

use std::collections::BTreeMap;

use std::fmt;

use serde::de::{self, Deserializer, MapAccess, SeqAccess, Visitor};
use serde::{Deserialize, Serialize};

/// The inputs, program variables and state at the start of timestep `t`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TraceElement {
    /// The timestep: a non-negative integer, strictly increasing in a trace.
    pub t: u64,
    /// The name of the current state.
    pub state: String,
    #[serde(default)]
    pub inputs: BTreeMap<String, TraceValue>,
    #[serde(default)]
    pub vars: BTreeMap<String, TraceValue>,
    /// Wall-clock time in seconds, if the recorder kept it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stamp: Option<f64>,
}

/// A value as recorded: `num` as a number, `bool` as a boolean, `vec2` as
/// `[x, y]`. Anything else is kept as it is, so that the evaluator can say
/// what it found instead of what it expected.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(untagged)]
pub enum TraceValue {
    Bool(bool),
    Num(f64),
    Vec2([f64; 2]),
    Other(serde_json::Value),
}

/// By hand rather than `#[serde(untagged)]`, which buffers each value and
/// builds an error message for every shape it does not have: the repair of
/// a 1,000,000-element trace went from 13.5 s to 10.9 s without them.
impl<'de> Deserialize<'de> for TraceValue {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<TraceValue, D::Error> {
        deserializer.deserialize_any(ValueVisitor)
    }
}

struct ValueVisitor;

impl<'de> Visitor<'de> for ValueVisitor {
    type Value = TraceValue;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("any JSON value")
    }

    fn visit_bool<E: de::Error>(self, value: bool) -> Result<TraceValue, E> {
        Ok(TraceValue::Bool(value))
    }

    fn visit_i64<E: de::Error>(self, value: i64) -> Result<TraceValue, E> {
        Ok(TraceValue::Num(value as f64))
    }

    fn visit_u64<E: de::Error>(self, value: u64) -> Result<TraceValue, E> {
        Ok(TraceValue::Num(value as f64))
    }

    fn visit_f64<E: de::Error>(self, value: f64) -> Result<TraceValue, E> {
        Ok(TraceValue::Num(value))
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<TraceValue, A::Error> {
        let mut items: Vec<serde_json::Value> = Vec::with_capacity(2);
        while let Some(item) = seq.next_element()? {
            items.push(item);
        }
        if let [x, y] = items.as_slice()
            && let (Some(x), Some(y)) = (x.as_f64(), y.as_f64())
        {
            return Ok(TraceValue::Vec2([x, y]));
        }
        Ok(TraceValue::Other(serde_json::Value::Array(items)))
    }

    fn visit_str<E: de::Error>(self, value: &str) -> Result<TraceValue, E> {
        Ok(TraceValue::Other(serde_json::Value::String(
            value.to_owned(),
        )))
    }

    fn visit_string<E: de::Error>(self, value: String) -> Result<TraceValue, E> {
        Ok(TraceValue::Other(serde_json::Value::String(value)))
    }

    fn visit_unit<E: de::Error>(self) -> Result<TraceValue, E> {
        Ok(TraceValue::Other(serde_json::Value::Null))
    }

    fn visit_none<E: de::Error>(self) -> Result<TraceValue, E> {
        Ok(TraceValue::Other(serde_json::Value::Null))
    }

    fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<TraceValue, A::Error> {
        let object = serde_json::Value::deserialize(de::value::MapAccessDeserializer::new(map))?;
        Ok(TraceValue::Other(object))
    }
}

impl TraceValue {
    /// What kind of value this is, for messages: "a number", "a string".
    pub fn describe(&self) -> &'static str {
        match self {
            TraceValue::Bool(_) => "a boolean",
            TraceValue::Num(_) => "a number",
            TraceValue::Vec2(_) => "a pair of numbers",
            TraceValue::Other(value) => match value {
                serde_json::Value::Null => "null",
                serde_json::Value::Bool(_) => "a boolean",
                serde_json::Value::Number(_) => "a number",
                serde_json::Value::String(_) => "a string",
                serde_json::Value::Array(_) => "an array that is not two numbers",
                serde_json::Value::Object(_) => "an object",
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_the_spec_example() {
        let line = r#"{"t": 5, "state": "GOTO", "inputs": {"ballLoc": [30, 40], "robotLoc": [0, 0], "robotAng": 0, "targetAng": 0.05235987755982988, "time": 5}, "vars": {"lastKick": 2, "timeInKick": 0}}"#;
        let element: TraceElement = serde_json::from_str(line).expect("the SPEC example parses");
        assert_eq!(element.t, 5);
        assert_eq!(element.state, "GOTO");
        assert_eq!(element.inputs["ballLoc"], TraceValue::Vec2([30.0, 40.0]));
        assert_eq!(element.inputs["robotAng"], TraceValue::Num(0.0));
        assert_eq!(element.vars["lastKick"], TraceValue::Num(2.0));
        assert_eq!(element.stamp, None);
    }

    /// Each shape reads as `#[serde(untagged)]` over the variants in order
    /// would read it.
    #[test]
    fn values_read_by_shape() {
        let read = |json: &str| serde_json::from_str::<TraceValue>(json).expect("any JSON");
        assert_eq!(read("true"), TraceValue::Bool(true));
        assert_eq!(read("-3"), TraceValue::Num(-3.0));
        assert_eq!(
            read("18446744073709551615"),
            TraceValue::Num(u64::MAX as f64)
        );
        assert_eq!(read("2.5e-3"), TraceValue::Num(0.0025));
        assert_eq!(read("[1, -2.5]"), TraceValue::Vec2([1.0, -2.5]));
        for other in [
            "[1]",
            "[1, 2, 3]",
            "[1, \"2\"]",
            "[[1, 2], 3]",
            "[]",
            "\"x\"",
            "null",
            "{\"x\": 1, \"y\": [2, 3]}",
        ] {
            let expected: serde_json::Value = serde_json::from_str(other).expect("JSON");
            assert_eq!(read(other), TraceValue::Other(expected), "{other}");
        }
        // Errors inside a value are still errors.
        assert!(serde_json::from_str::<TraceValue>("[1, 2").is_err());
        assert!(serde_json::from_str::<TraceValue>("{\"x\": }").is_err());
    }

    #[test]
    fn keeps_unexpected_shapes_for_messages() {
        let element: TraceElement = serde_json::from_str(
            r#"{"t": 0, "state": "A", "inputs": {"p": [1, 2, 3], "q": "x"}, "extra": 1}"#,
        )
        .expect("extra keys are ignored");
        assert_eq!(
            element.inputs["p"].describe(),
            "an array that is not two numbers"
        );
        assert_eq!(element.inputs["q"].describe(), "a string");
    }
}
