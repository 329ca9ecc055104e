//! The JSON Schema (draft 2020-12) of one trace element: for a machine
//! ([`element_schema`], what `srtr trace schema` prints and what an MCAP
//! trace of that machine carries), or for any machine
//! ([`generic_element_schema`], what [`super::TraceWriter`] falls back to).
//!
//! The schema says what a recorder writes (SPEC §5), so that tools such as
//! Foxglove know the type of every field. It is deliberately not used when
//! reading: extra keys are allowed, and a trace whose values do not fit the
//! machine is reported by the evaluator in its own words, not by a validator.

use serde_json::{Map, Value, json};

use crate::machine::{Machine, Slot};
use crate::types::Type;

/// The `$schema` of every schema built here.
pub const JSON_SCHEMA_DRAFT: &str = "https://json-schema.org/draft/2020-12/schema";

/// The JSON Schema of one trace element of `machine`: `t`, `state` (one of
/// the machine's state names), `inputs` and `vars` with one required property
/// per declaration, and the optional `stamp`.
pub fn element_schema(machine: &Machine) -> Value {
    let states: Vec<&str> = machine
        .states
        .iter()
        .map(|state| state.name.as_str())
        .collect();
    let description = machine.docs.clone().unwrap_or_else(|| {
        format!(
            "One timestep of a trace of the state machine {}",
            machine.name
        )
    });
    json!({
        "$schema": JSON_SCHEMA_DRAFT,
        "title": machine.name,
        "description": description,
        "type": "object",
        "properties": {
            "t": t_schema(),
            "state": {
                "description": "The name of the current state",
                "type": "string",
                "enum": states,
            },
            "inputs": slots_schema(
                "The inputs at the start of the timestep",
                &machine.inputs,
                &states,
            ),
            "vars": slots_schema(
                "The program variables at the start of the timestep",
                &machine.vars,
                &states,
            ),
            "stamp": stamp_schema(),
        },
        "required": ["t", "state", "inputs", "vars"],
    })
}

/// The JSON Schema of a trace element of any machine: inputs and variables
/// may be named anything and hold a number, a boolean or a `vec2`.
pub fn generic_element_schema() -> Value {
    let value = json!({
        "anyOf": [
            type_schema(Type::Num, &[]),
            type_schema(Type::Bool, &[]),
            type_schema(Type::Vec2, &[]),
        ],
    });
    json!({
        "$schema": JSON_SCHEMA_DRAFT,
        "title": "TraceElement",
        "description": "One timestep of a trace of an srtr state machine",
        "type": "object",
        "properties": {
            "t": t_schema(),
            "state": {
                "description": "The name of the current state",
                "type": "string",
            },
            "inputs": {
                "description": "The inputs at the start of the timestep",
                "type": "object",
                "additionalProperties": value,
            },
            "vars": {
                "description": "The program variables at the start of the timestep",
                "type": "object",
                "additionalProperties": value,
            },
            "stamp": stamp_schema(),
        },
        "required": ["t", "state"],
    })
}

fn t_schema() -> Value {
    json!({
        "description": "The timestep: a non-negative integer, strictly increasing in a trace",
        "type": "integer",
        "minimum": 0,
    })
}

fn stamp_schema() -> Value {
    json!({
        "description": "Wall-clock time in seconds, if the recorder kept it",
        "type": "number",
    })
}

/// An object with one required property per slot, in declaration order.
fn slots_schema(description: &str, slots: &[Slot], states: &[&str]) -> Value {
    let mut properties = Map::new();
    for slot in slots {
        let mut property = type_schema(slot.ty, states);
        if let (Some(docs), Value::Object(fields)) = (&slot.docs, &mut property) {
            fields.insert("description".to_owned(), Value::String(docs.clone()));
        }
        properties.insert(slot.name.clone(), property);
    }
    let required: Vec<&str> = slots.iter().map(|slot| slot.name.as_str()).collect();
    json!({
        "description": description,
        "type": "object",
        "properties": properties,
        "required": required,
    })
}

/// How a value of type `ty` is written in a trace.
fn type_schema(ty: Type, states: &[&str]) -> Value {
    match ty {
        Type::Num => json!({ "type": "number" }),
        Type::Bool => json!({ "type": "boolean" }),
        Type::Vec2 => json!({
            "type": "array",
            "items": { "type": "number" },
            "minItems": 2,
            "maxItems": 2,
        }),
        Type::State => json!({ "type": "string", "enum": states }),
        // A declaration whose type is already reported as wrong: anything goes.
        Type::Error => json!({}),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const FIG3: &str = include_str!("../../../samples/fig3/attacker.rsm");

    fn machine(text: &str) -> Machine {
        let analysis = crate::analyze(text);
        analysis
            .runnable()
            .cloned()
            .expect("the test machine checks clean")
    }

    #[test]
    fn fig3_has_every_input_and_var_typed() {
        let schema = element_schema(&machine(FIG3));
        let vec2 = json!({
            "type": "array", "items": { "type": "number" }, "minItems": 2, "maxItems": 2,
        });
        let num = json!({ "type": "number" });
        assert_eq!(
            schema,
            json!({
                "$schema": "https://json-schema.org/draft/2020-12/schema",
                "title": "Attacker",
                "description": "Simplified attacker from the SRTR paper (Figure 3a).",
                "type": "object",
                "properties": {
                    "t": {
                        "description": "The timestep: a non-negative integer, strictly increasing in a trace",
                        "type": "integer",
                        "minimum": 0,
                    },
                    "state": {
                        "description": "The name of the current state",
                        "type": "string",
                        "enum": ["START", "GOTO", "KICK", "END"],
                    },
                    "inputs": {
                        "description": "The inputs at the start of the timestep",
                        "type": "object",
                        "properties": {
                            "ballLoc": vec2,
                            "robotLoc": vec2,
                            "robotAng": num,
                            "targetAng": num,
                            "time": num,
                        },
                        "required": ["ballLoc", "robotLoc", "robotAng", "targetAng", "time"],
                    },
                    "vars": {
                        "description": "The program variables at the start of the timestep",
                        "type": "object",
                        "properties": { "lastKick": num, "timeInKick": num },
                        "required": ["lastKick", "timeInKick"],
                    },
                    "stamp": {
                        "description": "Wall-clock time in seconds, if the recorder kept it",
                        "type": "number",
                    },
                },
                "required": ["t", "state", "inputs", "vars"],
            })
        );
    }

    #[test]
    fn booleans_and_doc_comments() {
        let schema = element_schema(&machine(
            r#"
machine Door {
  states CLOSED, OPEN;
  /// True while someone stands in the doorway.
  input present: bool;
  /// Seconds since the door last moved.
  var idle: num;
  transition {
    if (present) { return OPEN; }
    return CLOSED;
  }
}
"#,
        ));
        assert_eq!(schema["title"], "Door");
        assert_eq!(
            schema["description"],
            "One timestep of a trace of the state machine Door"
        );
        assert_eq!(
            schema["properties"]["inputs"]["properties"]["present"],
            json!({ "type": "boolean", "description": "True while someone stands in the doorway." })
        );
        assert_eq!(
            schema["properties"]["vars"]["properties"]["idle"],
            json!({ "type": "number", "description": "Seconds since the door last moved." })
        );
        assert_eq!(
            schema["properties"]["state"]["enum"],
            json!(["CLOSED", "OPEN"])
        );
    }

    #[test]
    fn a_machine_without_inputs_still_lists_the_objects() {
        let schema = element_schema(&machine(
            "machine Idle {\n  states A;\n  transition { return A; }\n}\n",
        ));
        assert_eq!(schema["properties"]["inputs"]["properties"], json!({}));
        assert_eq!(schema["properties"]["inputs"]["required"], json!([]));
        assert_eq!(schema["required"], json!(["t", "state", "inputs", "vars"]));
    }

    #[test]
    fn the_generic_schema_accepts_any_names() {
        let schema = generic_element_schema();
        assert_eq!(schema["$schema"], JSON_SCHEMA_DRAFT);
        assert_eq!(schema["title"], "TraceElement");
        assert_eq!(schema["required"], json!(["t", "state"]));
        assert_eq!(
            schema["properties"]["inputs"]["additionalProperties"]["anyOf"][2],
            json!({ "type": "array", "items": { "type": "number" }, "minItems": 2, "maxItems": 2 })
        );
    }
}
