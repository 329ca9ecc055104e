//! Binding a trace element to a machine: the state and every declared
//! input and var by id, type-checked. (A walk over a whole trace reads the
//! element's JSON straight into an [`Env`] instead: [`super::Decoder`].)

use nalgebra::Vector2;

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
