//! How a ROS 2 recording becomes trace elements (SPEC §5.1): which message
//! field feeds the state, each input and each var. These are the reader's
//! own types, so that [`super::RosTrace`] takes nothing from the project;
//! `project` reads them from `[traces.NAME]` of `srtr.toml` and re-exports
//! them. Whether the topics and fields exist is the recording's question,
//! and whether their types fit the machine is the evaluator's.

use std::path::PathBuf;

use crate::span::Span;

/// How a ROS 2 recording becomes trace elements.
#[derive(Clone, Debug, PartialEq)]
pub struct RosMapping {
    /// One element per message on this topic.
    pub tick: Spanned<String>,
    /// The field that holds the state: a string (its name) or an integer
    /// (its index in `states`).
    pub state: FieldMap,
    /// Samples older than this make the element incomplete.
    pub max_age_ms: Option<u64>,
    /// More places to look for `.msg` files, resolved against the project.
    pub msg_path: Vec<PathBuf>,
    /// In source order.
    pub inputs: Vec<FieldMap>,
    /// In source order.
    pub vars: Vec<FieldMap>,
}

/// A value with the span of its text in `srtr.toml`.
#[derive(Clone, Debug, PartialEq)]
pub struct Spanned<T> {
    pub value: T,
    pub span: Span,
}

/// One input, var or the state, and where its value comes from.
#[derive(Clone, Debug, PartialEq)]
pub struct FieldMap {
    /// The RSM name (`state` for the state).
    pub name: String,
    pub source: FieldSource,
    /// The value in `srtr.toml`, for errors.
    pub span: Span,
    /// `initial`: the value before the topic's first message, so that
    /// the elements before it are complete.
    pub initial: Option<Spanned<Initial>>,
    /// The field's own `max_age_ms`, in place of the trace's.
    pub max_age_ms: Option<u64>,
}

/// An `initial` value as `srtr.toml` writes it; whether it has the type
/// of the field is the recording's question, whether it is a state of the
/// machine the evaluator's.
#[derive(Clone, Debug, PartialEq)]
pub enum Initial {
    Num(f64),
    Bool(bool),
    /// A state's name.
    Str(String),
    Vec2([f64; 2]),
}

impl Initial {
    /// What it is, in RSM's words (`num`, `bool`, `vec2`) or `string`.
    pub fn kind(&self) -> &'static str {
        match self {
            Initial::Num(_) => "num",
            Initial::Bool(_) => "bool",
            Initial::Str(_) => "string",
            Initial::Vec2(_) => "vec2",
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub enum FieldSource {
    /// `"stamp"`: the tick's time, seconds since the recording's first
    /// message.
    Stamp,
    /// A message field: `topic` then `path` (`.`-separated names and
    /// `[i]`, empty for the whole message), as `as`.
    Field {
        topic: String,
        path: String,
        conversion: Conversion,
    },
}

/// What is taken of a field.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Conversion {
    /// A number, a bool, or a message with numeric `x` and `y` as a `vec2`.
    Value,
    /// The yaw of a `geometry_msgs/Quaternion`.
    Yaw,
    /// A `builtin_interfaces/Time` (`sec`, `nanosec`) as seconds since
    /// the recording's first message, like `stamp`.
    Seconds,
    /// A `builtin_interfaces/Time` as seconds since the Unix epoch.
    UnixSeconds,
}
