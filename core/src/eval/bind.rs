//! Binding a trace element to a machine: the state and every declared
//! input and var by id, type-checked ([`bind`]), or read straight from the
//! element's JSON into a reused [`Env`] ([`Decoder`]) when a walk over a
//! whole trace would otherwise spend most of its time building
//! [`TraceElement`]s it throws away.
//!
//! The decoder takes only elements that bind cleanly: anything else
//! (a missing or ill-typed value, an unknown state, a key given twice, an
//! escaped name) makes it answer `None`, and the caller reads the element
//! the ordinary way, which gives the same result or the error to show. So
//! the two can never disagree on what an element means.

use std::fmt;

use nalgebra::Vector2;
use serde::de::{self, DeserializeSeed, IgnoredAny, MapAccess, Visitor};

use super::{Env, EvalError, EvalErrorKind, SlotKind, Value};
use crate::machine::{Machine, Slot};
use crate::trace::{TraceElement, TraceValue};
use crate::types::Type;

/// Binds `element` to `machine`: looks up the state and every declared input
/// and var, checking their types. Extra keys in the element are ignored.
pub fn bind(machine: &Machine, element: &TraceElement) -> Result<Env, EvalError> {
    // A ROS 2 recording may give the state as its index in `states`
    // (SPEC §5.1); no state name is all digits, so the two cannot clash.
    let by_index = || {
        let index: usize = element.state.parse().ok()?;
        (index < machine.states.len()).then_some(crate::machine::StateId(index as u32))
    };
    let state = machine
        .state_named(&element.state)
        .or_else(by_index)
        .ok_or_else(|| EvalError {
            kind: EvalErrorKind::UnknownState {
                name: element.state.clone(),
            },
            span: machine.name_span,
        })?;
    let slots = |slots: &[Slot], values: &std::collections::BTreeMap<String, TraceValue>, kind| {
        slots
            .iter()
            .map(|slot| {
                let value = values.get(&slot.name).ok_or_else(|| EvalError {
                    kind: EvalErrorKind::MissingValue {
                        slot: kind,
                        name: slot.name.clone(),
                    },
                    span: slot.span,
                })?;
                convert(value, slot.ty).ok_or_else(|| EvalError {
                    kind: EvalErrorKind::IllTyped {
                        slot: kind,
                        name: slot.name.clone(),
                        expected: slot.ty,
                        found: value.describe(),
                    },
                    span: slot.span,
                })
            })
            .collect::<Result<Vec<Value>, EvalError>>()
    };
    Ok(Env {
        state,
        inputs: slots(&machine.inputs, &element.inputs, SlotKind::Input)?,
        vars: slots(&machine.vars, &element.vars, SlotKind::Var)?,
    })
}

fn convert(value: &TraceValue, ty: Type) -> Option<Value> {
    let value = match (value, ty) {
        (TraceValue::Num(x), Type::Num) => Value::Num(*x),
        (TraceValue::Bool(b), Type::Bool) => Value::Bool(*b),
        (TraceValue::Vec2([x, y]), Type::Vec2) => Value::Vec2(Vector2::new(*x, *y)),
        _ => return None,
    };
    finite(value).then_some(value)
}

/// Whether a trace value is usable: a number or vector with no NaN or
/// infinity (both ways of binding refuse the others).
fn finite(value: Value) -> bool {
    match value {
        Value::Num(x) => x.is_finite(),
        Value::Vec2(v) => v.x.is_finite() && v.y.is_finite(),
        Value::Bool(_) | Value::State(_) => true,
    }
}

/// Reads trace elements' JSON straight into an [`Env`] for one machine.
#[derive(Debug)]
pub struct Decoder<'m> {
    machine: &'m Machine,
    /// Which inputs, then which vars, the element being read has given.
    given: Vec<bool>,
}

impl<'m> Decoder<'m> {
    pub fn new(machine: &'m Machine) -> Decoder<'m> {
        Decoder {
            machine,
            given: vec![false; machine.inputs.len() + machine.vars.len()],
        }
    }

    /// An environment of the right shape for [`Decoder::decode`] to fill.
    pub fn env(&self) -> Env {
        Env {
            state: self.machine.start,
            inputs: vec![Value::Num(0.0); self.machine.inputs.len()],
            vars: vec![Value::Num(0.0); self.machine.vars.len()],
        }
    }

    /// Reads the element `json` (SPEC §5) into `env` (from
    /// [`Decoder::env`]) and gives its `t`, when the element binds cleanly;
    /// `None` when it does not, and [`bind`] on the parsed element says why.
    pub fn decode(&mut self, json: &[u8], env: &mut Env) -> Option<u64> {
        self.given.fill(false);
        let mut deserializer = serde_json::Deserializer::from_slice(json);
        let t = ElementSeed {
            machine: self.machine,
            given: &mut self.given,
            env,
        }
        .deserialize(&mut deserializer)
        .ok()?;
        deserializer.end().ok()?;
        self.given.iter().all(|&given| given).then_some(t)
    }
}

/// The whole element.
struct ElementSeed<'a> {
    machine: &'a Machine,
    given: &'a mut [bool],
    env: &'a mut Env,
}

impl<'de> DeserializeSeed<'de> for ElementSeed<'_> {
    type Value = u64;

    fn deserialize<D: de::Deserializer<'de>>(self, deserializer: D) -> Result<u64, D::Error> {
        deserializer.deserialize_map(self)
    }
}

impl<'de> Visitor<'de> for ElementSeed<'_> {
    type Value = u64;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("a trace element")
    }

    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<u64, A::Error> {
        let (input_given, var_given) = self.given.split_at_mut(self.machine.inputs.len());
        let mut t = None;
        let mut state = None;
        let (mut inputs, mut vars, mut stamp) = (false, false, false);
        let twice = || de::Error::custom("a key given twice");
        while let Some(key) = map.next_key::<&str>()? {
            match key {
                "t" if t.is_none() => t = Some(map.next_value::<u64>()?),
                "state" if state.is_none() => {
                    let name = map.next_value::<&str>()?;
                    let id = self
                        .machine
                        .state_named(name)
                        .ok_or_else(|| de::Error::custom("not a state"))?;
                    state = Some(id);
                }
                "inputs" if !inputs => {
                    inputs = true;
                    map.next_value_seed(SlotsSeed {
                        slots: &self.machine.inputs,
                        given: input_given,
                        values: &mut self.env.inputs,
                    })?;
                }
                "vars" if !vars => {
                    vars = true;
                    map.next_value_seed(SlotsSeed {
                        slots: &self.machine.vars,
                        given: var_given,
                        values: &mut self.env.vars,
                    })?;
                }
                "stamp" if !stamp => {
                    stamp = true;
                    map.next_value::<Option<f64>>()?;
                }
                "t" | "state" | "inputs" | "vars" | "stamp" => return Err(twice()),
                _ => {
                    map.next_value::<IgnoredAny>()?;
                }
            }
        }
        let (Some(t), Some(state)) = (t, state) else {
            return Err(de::Error::custom("no `t` or no `state`"));
        };
        self.env.state = state;
        Ok(t)
    }
}

/// `inputs` or `vars`: each declared slot's value by its type, the other
/// keys skipped.
struct SlotsSeed<'a> {
    slots: &'a [Slot],
    given: &'a mut [bool],
    values: &'a mut [Value],
}

impl<'de> DeserializeSeed<'de> for SlotsSeed<'_> {
    type Value = ();

    fn deserialize<D: de::Deserializer<'de>>(self, deserializer: D) -> Result<(), D::Error> {
        deserializer.deserialize_map(self)
    }
}

impl<'de> Visitor<'de> for SlotsSeed<'_> {
    type Value = ();

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("an object of values")
    }

    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<(), A::Error> {
        while let Some(key) = map.next_key::<&str>()? {
            let Some(i) = self.slots.iter().position(|slot| slot.name == key) else {
                map.next_value::<IgnoredAny>()?;
                continue;
            };
            let value = match self.slots[i].ty {
                Type::Num => Value::Num(map.next_value::<f64>()?),
                Type::Bool => Value::Bool(map.next_value::<bool>()?),
                Type::Vec2 => {
                    let [x, y] = map.next_value::<[f64; 2]>()?;
                    Value::Vec2(Vector2::new(x, y))
                }
                _ => return Err(de::Error::custom("not a slot type")),
            };
            if !finite(value) {
                return Err(de::Error::custom("not finite"));
            }
            // As in a parsed element, a key given twice keeps its last value.
            self.values[i] = value;
            self.given[i] = true;
        }
        Ok(())
    }
}
