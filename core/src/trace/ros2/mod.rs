//! ROS 2 recordings as traces (SPEC §5.1): rosbag2 folders, `.mcap` and
//! `.db3` files of CDR-encoded messages on many topics.
//!
//! [`Definitions`] reads message definitions (from the recording's
//! schemas, else `.msg` files), [`parse_field_path`] names fields in them,
//! [`Extractor`] pulls chosen fields out of CDR bytes, [`Recording`] finds
//! messages through the storage's indexes, and [`RosTrace`] turns a
//! recording and a mapping from `srtr.toml` into trace elements by
//! zero-order hold.

mod cdr;
mod compression;
mod definition;
mod guess;
mod mapping;
mod metadata;
mod path;
mod recording;
mod sqlite;
mod trace;

pub use cdr::{CdrError, Extractor, Scalar};
pub use definition::{Arity, DefinitionError, Definitions, Field, FieldType, MessageType};
pub use guess::{guess_mapping, how_to_define, undefined_types};
pub use mapping::{Conversion, FieldMap, FieldSource, Initial, RosMapping, Spanned};
pub use path::{LeafKind, PathError, Step, parse_field_path};
pub use recording::{Recording, Topic, TopicSummary};
pub use trace::{RosError, RosTrace};

/// Where installed ROS 2 packages are: `AMENT_PREFIX_PATH`, as a sourced
/// workspace sets it (the one variable of the environment that core reads).
#[allow(
    clippy::disallowed_methods,
    reason = "where a ROS 2 workspace installs its message definitions, as every ROS 2 tool finds them"
)]
pub fn ament_prefix_path() -> Vec<std::path::PathBuf> {
    std::env::var_os("AMENT_PREFIX_PATH")
        .map(|paths| std::env::split_paths(&paths).collect())
        .unwrap_or_default()
}

/// Where srtr keeps what it makes once and reuses (a file-compressed
/// recording, decompressed): `$XDG_CACHE_HOME/srtr`, else
/// `$HOME/.cache/srtr`, as the XDG base directories say; `None` when
/// neither is set.
#[allow(
    clippy::disallowed_methods,
    reason = "the user's cache folder, as the XDG base directory specification finds it"
)]
pub fn cache_dir() -> Option<std::path::PathBuf> {
    let absolute = |v: std::ffi::OsString| {
        let path = std::path::PathBuf::from(v);
        path.is_absolute().then_some(path)
    };
    std::env::var_os("XDG_CACHE_HOME")
        .and_then(absolute)
        .or_else(|| {
            std::env::var_os("HOME")
                .and_then(absolute)
                .map(|home| home.join(".cache"))
        })
        .map(|cache| cache.join("srtr"))
}
