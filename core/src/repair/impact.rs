//! The impact count: which other timesteps of a trace change outcome when
//! the parameters go from the old values to the new ones. It is fed one
//! bound element at a time, so that a caller walks a trace of any length
//! through its reader and never holds it whole.

use crate::eval::{Comparison, Env};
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
    /// The two evaluations of a step: a step that reads no parameter whose
    /// value changes cannot change outcome, and is evaluated once.
    comparison: Comparison<'a>,
    /// The corrected timesteps of this trace, sorted: a step is looked up
    /// in O(log corrections).
    corrected: Vec<u64>,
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
            comparison: Comparison::new(machine, old, new),
            corrected: {
                let mut corrected: Vec<u64> = corrected.into_iter().collect();
                corrected.sort_unstable();
                corrected
            },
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
        self.corrected.binary_search(&t).is_err()
    }

    /// Counts the step at `t` (in increasing order of `t`), bound to the
    /// machine.
    pub fn visit(&mut self, t: u64, env: &Env) {
        if !self.wants(t) {
            return;
        }
        self.impact.examined += 1;
        let (before, after) = self.comparison.next_states(env);
        if before.ok() != after.ok() {
            self.impact.changed.push(t);
        }
    }

    pub fn finish(self) -> Impact {
        self.impact
    }
}
