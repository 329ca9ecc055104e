//! The impact count: which other timesteps of a trace change outcome when
//! the parameters go from the old values to the new ones. It is fed one
//! bound element at a time, so that a caller walks a trace of any length
//! through its reader and never holds it whole.

use std::collections::HashSet;

use crate::eval::{self, Env};
use crate::machine::Machine;

/// How many other timesteps of a trace change outcome with the new values.
#[derive(Clone, Debug, PartialEq)]
pub struct Impact {
    pub trace: String,
    /// The timesteps examined (every step that is not a correction).
    pub examined: usize,
    /// The timesteps whose next state differs, in order.
    pub changed: Vec<u64>,
}

/// The count for one trace, in progress.
#[derive(Debug)]
pub struct ImpactCount<'a> {
    machine: &'a Machine,
    old: &'a [f64],
    new: &'a [f64],
    /// The corrected timesteps of this trace: a set, so that the walk is
    /// O(steps + corrections), not their product.
    corrected: HashSet<u64>,
    /// The parameters whose values differ, by id: a step that reads none
    /// of them cannot change outcome, and is evaluated once.
    changed: Vec<bool>,
    impact: Impact,
}

impl<'a> ImpactCount<'a> {
    /// A count for `trace`, skipping the timesteps in `corrected`.
    pub fn new(
        machine: &'a Machine,
        old: &'a [f64],
        new: &'a [f64],
        trace: &str,
        corrected: impl IntoIterator<Item = u64>,
    ) -> ImpactCount<'a> {
        ImpactCount {
            machine,
            old,
            new,
            corrected: corrected.into_iter().collect(),
            changed: old
                .iter()
                .zip(new)
                .map(|(a, b)| a.to_bits() != b.to_bits())
                .collect(),
            impact: Impact {
                trace: trace.to_owned(),
                examined: 0,
                changed: Vec::new(),
            },
        }
    }

    /// Whether the step at `t` is counted: a correction's is not, and
    /// need not be read.
    pub fn wants(&self, t: u64) -> bool {
        !self.corrected.contains(&t)
    }

    /// Counts the step at `t` (in increasing order of `t`), bound to the
    /// machine.
    pub fn visit(&mut self, t: u64, env: &Env) {
        if !self.wants(t) {
            return;
        }
        self.impact.examined += 1;
        let (before, read_changed) =
            eval::next_state_watching(self.machine, self.old, env, &self.changed);
        let before = before.ok();
        let after = if read_changed {
            eval::next_state(self.machine, self.new, env).ok()
        } else {
            before
        };
        if before != after {
            self.impact.changed.push(t);
        }
    }

    pub fn finish(self) -> Impact {
        self.impact
    }
}
