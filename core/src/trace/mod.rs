//! Traces: the recorded inputs, program variables and states of a run.
//!
//! A [`TraceElement`] is one timestep in the shape of SPEC §5; a [`Trace`]
//! holds a whole trace, found by `t`. JSON Lines traces are read whole by
//! [`read_jsonl`]; MCAP and an indexed random-access reader come with the
//! traces work, behind the same [`Trace`] API.

mod element;
mod jsonl;
mod sequence;

pub use element::{TraceElement, TraceValue};
pub use jsonl::{parse_jsonl, read_jsonl};
pub use sequence::{Trace, TraceError};
