//! One trace element, in the JSON shape of SPEC §5:
//! `{"t": 5, "state": "GOTO", "inputs": {...}, "vars": {...}, "stamp": 0.5}`.

use std::collections::BTreeMap;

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
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum TraceValue {
    Bool(bool),
    Num(f64),
    Vec2([f64; 2]),
    Other(serde_json::Value),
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
