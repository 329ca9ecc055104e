//! Traces: the recorded inputs, program variables and states of a run.
//!
//! A [`TraceElement`] is one timestep in the shape of SPEC §5; a [`Trace`]
//! holds a whole trace, found by `t`. [`read_jsonl`] and [`read_mcap`] read
//! a file whole into a [`Trace`]; [`McapTrace`] looks elements up in an MCAP
//! file through its indexes, decompressing one chunk at a time.
//! [`TraceWriter`] records traces (robot side, once per tick),
//! [`element_schema`] is the JSON Schema of a machine's element, and
//! [`Summary`] is what `srtr trace info` shows. [`RosTrace`] reads a ROS 2
//! recording as a trace through its indexes; [`Definitions`] and
//! [`Extractor`] read its message definitions and CDR messages.

mod chunk_list;
mod element;
mod file;
mod jsonl;
mod mcap;
mod mcap_file;
mod ros2;
pub(crate) mod scan;
mod schema;
mod sequence;
mod summary;
mod writer;

pub use self::mcap::{McapInfo, McapTrace, read_mcap, read_mcap_with_info};
pub use self::ros2::{
    Arity, CdrError, Conversion, DefinitionError, Definitions, Extractor, Field, FieldMap,
    FieldSource, FieldType, Initial, LeafKind, MessageType, PathError, Recording, RosError,
    RosMapping, RosTrace, Scalar, Spanned as SpannedText, Step, Topic as RosTopic, TopicSummary,
    ament_prefix_path, guess_mapping, how_to_define, parse_field_path, undefined_types,
};
pub use chunk_list::DEFAULT_TOPIC;
pub use element::{TraceElement, TraceValue};
pub use file::TraceFile;
pub use jsonl::{JsonlTrace, parse_jsonl, read_jsonl};

pub use schema::{element_schema, generic_element_schema};
pub use sequence::{Trace, TraceError};
pub use summary::Summary;
pub use writer::{CHUNK_SIZE, TraceFormat, TraceWriter};
