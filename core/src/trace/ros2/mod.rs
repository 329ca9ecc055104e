//! ROS 2 recordings: message definitions ([`Definitions`]) and field paths
//! into them ([`parse_field_path`]).
//!
//! Nothing here reads a bag: it decodes what a bag reader hands it.

mod definition;
mod path;

pub use definition::{Arity, DefinitionError, Definitions, Field, FieldType, MessageType};
pub use path::{LeafKind, PathError, Step, parse_field_path};
