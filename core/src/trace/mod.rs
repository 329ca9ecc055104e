//! Traces: the recorded inputs, program variables and states of a run.
//!
//! For now only the element type of SPEC §5; the readers with random access
//! by `t` come with the traces work.

mod element;

pub use element::{TraceElement, TraceValue};
