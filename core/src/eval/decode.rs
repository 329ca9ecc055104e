//! Reading a trace element's JSON straight into a reused [`Env`]: what a
//! walk over a whole trace (the impact count) does instead of building a
//! [`crate::trace::TraceElement`] it throws away.
//!
//! A scanner rather than serde ([`crate::trace::scan`]): the element's shape
//! is fixed, and a general deserializer spent most of a walk validating keys
//! as UTF-8 and matching them through visitors. It takes only elements that
//! bind cleanly and whose every part it reads as `serde_json` would:
//! anything else (a missing or ill-typed value, an unknown state, a key
//! given twice, an escape in a string, a number out of range, nesting
//! deeper than the scanner's limit) makes it answer `None`, and the caller reads
//! the element the ordinary way, which gives the same result or the error
//! to show. So the two never disagree on what an element means
//! (`core/tests/decoder_agrees.rs`).

use nalgebra::Vector2;

use super::{Env, Value};
use crate::machine::{Machine, Slot};
use crate::trace::scan::{self, Field, Scan};
use crate::types::Type;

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
    /// `None` when it does not, and [`super::bind`] on the parsed element
    /// says why.
    pub fn decode(&mut self, json: &[u8], env: &mut Env) -> Option<u64> {
        self.given.fill(false);
        // Valid UTF-8 as a whole (outside strings JSON is ASCII), so that
        // each piece is a `&str` without a check of its own.
        let text = std::str::from_utf8(json).ok()?;
        let (input_given, var_given) = self.given.split_at_mut(self.machine.inputs.len());
        let machine = self.machine;
        let t = scan::element(&mut Scan::new(text), |scan, field| match field {
            Field::State => {
                env.state = machine.state_named(scan.string()?)?;
                Some(())
            }
            Field::Inputs => slots(scan, &machine.inputs, input_given, &mut env.inputs),
            Field::Vars => slots(scan, &machine.vars, var_given, &mut env.vars),
        })?;
        self.given.iter().all(|&given| given).then_some(t)
    }
}

/// `inputs` or `vars`: each declared slot's value by its type, the other
/// keys skipped. As in a parsed element, a key given twice keeps its last
/// value.
fn slots(
    scan: &mut Scan<'_>,
    slots: &[Slot],
    given: &mut [bool],
    values: &mut [Value],
) -> Option<()> {
    scan.object(|scan, key| {
        let Some(i) = slots.iter().position(|slot| slot.name == key) else {
            return scan.skip(0);
        };
        values[i] = match slots[i].ty {
            Type::Num => Value::Num(scan.number()?),
            Type::Bool => Value::Bool(scan.boolean()?),
            Type::Vec2 => {
                scan.expect(b'[')?;
                let x = scan.number()?;
                scan.expect(b',')?;
                let y = scan.number()?;
                scan.expect(b']')?;
                Value::Vec2(Vector2::new(x, y))
            }
            Type::State | Type::Error => return None,
        };
        given[i] = true;
        Some(())
    })
}
