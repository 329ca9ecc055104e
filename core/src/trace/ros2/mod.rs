//! ROS 2 recordings: message definitions ([`Definitions`]), field paths
//! into them ([`parse_field_path`]) and a CDR decoder that pulls chosen
//! fields out of serialised messages ([`Extractor`]).
//!
//! Nothing here reads a bag: it decodes what a bag reader hands it.

mod cdr;
mod definition;
mod path;

pub use cdr::{CdrError, Extractor, Scalar};
pub use definition::{Arity, DefinitionError, Definitions, Field, FieldType, MessageType};
pub use path::{LeafKind, PathError, Step, parse_field_path};
