//! A rosbag2 folder's `metadata.yaml`: the storage files, in order, and
//! how they are compressed (`compression_mode`, `compression_format`).

use std::path::Path;

use super::super::TraceError;
use super::super::mcap_file::error_at;
use crate::yaml::{self, Node};

/// One entry of `relative_file_paths`: the name as written and its
/// 1-based line in `metadata.yaml`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(super) struct Entry {
    pub(super) name: String,
    pub(super) line: usize,
}

/// How `ros2 bag record --compression-mode` compressed the recording.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub(super) enum Compression {
    /// `compression_mode` empty, `none` or absent.
    #[default]
    None,
    /// `message`: each message's data is one zstd frame.
    Message,
    /// `file`: each storage file is one zstd stream (`run_0.mcap.zstd`).
    File,
}

/// What `metadata.yaml` says: the storage files and their compression.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(super) struct Metadata {
    pub(super) files: Vec<Entry>,
    pub(super) compression: Compression,
}

/// `rosbag2_bagfile_information` of `path`: `relative_file_paths` and the
/// compression.
pub(super) fn read(path: &Path) -> Result<Metadata, TraceError> {
    let text = crate::source_file::read_text(path, crate::source_file::Kind::BagMetadata)
        .map_err(|e| error_at(path, format!("cannot read the recording's metadata: {e}")))?;
    metadata_of(&text).map_err(|(line, message)| TraceError {
        path: path.to_owned(),
        line,
        message,
    })
}

/// What `text` says, or the line and what is wrong.
fn metadata_of(text: &str) -> Result<Metadata, (Option<usize>, String)> {
    let not_metadata = || {
        (
            None,
            "not rosbag2 metadata: no `rosbag2_bagfile_information.relative_file_paths` list"
                .to_owned(),
        )
    };
    let root = yaml::parse(text).map_err(|e| {
        (
            Some(e.line_col.line),
            format!("not valid YAML: {}", e.message),
        )
    })?;
    let Some(Node::Mapping(root)) = root else {
        return Err(not_metadata());
    };
    let Some(Node::Mapping(info)) = root.get("rosbag2_bagfile_information") else {
        return Err(not_metadata());
    };
    let Some(Node::Sequence(list)) = info.get("relative_file_paths") else {
        return Err(not_metadata());
    };
    let lines = crate::span::LineIndex::new(text);
    let line_of = |node: &Node| lines.line_col(text, node.span().start).line;
    let files = list
        .items
        .iter()
        .map(|item| match item {
            Node::Scalar(scalar) => Ok(Entry {
                name: scalar.value.clone(),
                line: line_of(item),
            }),
            other => Err((
                Some(line_of(other)),
                format!(
                    "`relative_file_paths` holds {}; expected file names",
                    other.kind()
                ),
            )),
        })
        .collect::<Result<Vec<_>, _>>()?;
    // rosbag2 writes `FILE` or `MESSAGE` (its enum's names), rosbags the
    // lower case; `NONE` or an empty string means none.
    let scalar = |key: &str| match info.get(key) {
        None => Ok(None),
        Some(node @ Node::Scalar(scalar)) => Ok(Some((
            scalar.value.trim().to_ascii_lowercase(),
            line_of(node),
        ))),
        Some(other) => Err((
            Some(line_of(other)),
            format!("`{key}` holds {}; expected a name", other.kind()),
        )),
    };
    let mode = scalar("compression_mode")?;
    let compression = match mode.as_ref().map(|(m, line)| (m.as_str(), *line)) {
        None | Some(("" | "none", _)) => Compression::None,
        Some(("message", _)) => Compression::Message,
        Some(("file", _)) => Compression::File,
        Some((other, line)) => {
            return Err((
                Some(line),
                format!(
                    "`compression_mode` is `{other}`; expected `file`, `message` or `none`, \
                     as `ros2 bag record --compression-mode` writes it"
                ),
            ));
        }
    };
    if compression != Compression::None {
        let mode_line = mode.map(|(_, line)| line);
        match scalar("compression_format")? {
            Some((format, _)) if format == "zstd" => {}
            Some((format, line)) if !format.is_empty() => {
                return Err((
                    Some(line),
                    format!(
                        "`compression_format` is `{format}`, which srtr cannot decompress; \
                         expected `zstd`, the one format rosbag2 compresses with"
                    ),
                ));
            }
            _ => {
                return Err((
                    mode_line,
                    "`compression_mode` is set but `compression_format` names no format; \
                     expected `compression_format: zstd`"
                        .to_owned(),
                ));
            }
        }
    }
    Ok(Metadata { files, compression })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_storage_files_in_order() {
        let text = "rosbag2_bagfile_information:\n  version: 5\n  storage_identifier: mcap\n  \
                    duration:\n    nanoseconds: 5\n  relative_file_paths:\n    - run_0.mcap\n    \
                    - run_1.mcap\n  files:\n    - path: run_0.mcap\n      message_count: 3\n";
        let entry = |name: &str, line| Entry {
            name: name.to_owned(),
            line,
        };
        let files = |text| metadata_of(text).map(|m| m.files);
        assert_eq!(
            files(text),
            Ok(vec![entry("run_0.mcap", 7), entry("run_1.mcap", 8)])
        );
        let flow = "rosbag2_bagfile_information: {relative_file_paths: [a.db3], version: 4}\n";
        assert_eq!(files(flow), Ok(vec![entry("a.db3", 1)]));
    }

    #[test]
    fn the_compression() {
        let with = |mode: &str, format: &str| {
            metadata_of(&format!(
                "rosbag2_bagfile_information:\n  relative_file_paths: [a.mcap]\n  \
                 compression_mode: {mode}\n  compression_format: {format}\n"
            ))
            .map(|m| m.compression)
        };
        assert_eq!(with("''", "''"), Ok(Compression::None));
        assert_eq!(with("NONE", "zstd"), Ok(Compression::None));
        assert_eq!(with("message", "zstd"), Ok(Compression::Message));
        assert_eq!(with("FILE", "zstd"), Ok(Compression::File));
        assert_eq!(
            with("file", "lz4"),
            Err((
                Some(4),
                "`compression_format` is `lz4`, which srtr cannot decompress; expected `zstd`, \
                 the one format rosbag2 compresses with"
                    .to_owned()
            ))
        );
        assert_eq!(
            with("message", "''").map_err(|e| e.0),
            Err(Some(3)),
            "no format names the mode's line"
        );
        assert_eq!(
            with("storage", "zstd").map_err(|e| e.1),
            Err(
                "`compression_mode` is `storage`; expected `file`, `message` or `none`, as \
                 `ros2 bag record --compression-mode` writes it"
                    .to_owned()
            )
        );
        let none = "rosbag2_bagfile_information:\n  relative_file_paths: [a.mcap]\n";
        assert_eq!(
            metadata_of(none).map(|m| m.compression),
            Ok(Compression::None)
        );
    }

    #[test]
    fn not_metadata() {
        assert_eq!(
            metadata_of("a: [1, 2]\n").map_err(|e| e.1),
            Err(
                "not rosbag2 metadata: no `rosbag2_bagfile_information.relative_file_paths` list"
                    .to_owned()
            )
        );
        let Err((_, message)) = metadata_of("a: [1, 2\n") else {
            panic!("not YAML");
        };
        assert!(message.starts_with("not valid YAML"), "{message}");
    }
}
