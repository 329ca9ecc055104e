//! A rosbag2 folder's `metadata.yaml`: the storage files, in order.

use std::path::Path;

use super::super::TraceError;
use super::super::mcap::error_at;
use crate::yaml::{self, Node};

/// One entry of `relative_file_paths`: the name as written and its
/// 1-based line in `metadata.yaml`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(super) struct Entry {
    pub(super) name: String,
    pub(super) line: usize,
}

/// `rosbag2_bagfile_information.relative_file_paths` of `path`.
pub(super) fn relative_file_paths(path: &Path) -> Result<Vec<Entry>, TraceError> {
    let text = crate::source_file::read_text(path, crate::source_file::Kind::BagMetadata)
        .map_err(|e| error_at(path, format!("cannot read the recording's metadata: {e}")))?;
    files_of(&text).map_err(|(line, message)| TraceError {
        path: path.to_owned(),
        line,
        message,
    })
}

/// The storage files listed in `text`, or the line and what is wrong.
fn files_of(text: &str) -> Result<Vec<Entry>, (Option<usize>, String)> {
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
    list.items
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
        .collect()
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
        assert_eq!(
            files_of(text),
            Ok(vec![entry("run_0.mcap", 7), entry("run_1.mcap", 8)])
        );
        let flow = "rosbag2_bagfile_information: {relative_file_paths: [a.db3], version: 4}\n";
        assert_eq!(files_of(flow), Ok(vec![entry("a.db3", 1)]));
    }

    #[test]
    fn not_metadata() {
        assert_eq!(
            files_of("a: [1, 2]\n").map_err(|e| e.1),
            Err(
                "not rosbag2 metadata: no `rosbag2_bagfile_information.relative_file_paths` list"
                    .to_owned()
            )
        );
        let Err((_, message)) = files_of("a: [1, 2\n") else {
            panic!("not YAML");
        };
        assert!(message.starts_with("not valid YAML"), "{message}");
    }
}
