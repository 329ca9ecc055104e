//! Traces: the recorded inputs, program variables and states of a run.
//!
//! For now only the element type of SPEC §5; the readers with random access
//! by `t` come with the traces work.

mod element;
mod jsonl;
mod sequence;

pub use element::{TraceElement, TraceValue};
pub use jsonl::{parse_jsonl, read_jsonl};
pub use sequence::{Trace, TraceError};
