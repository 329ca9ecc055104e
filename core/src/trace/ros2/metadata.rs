//! A rosbag2 folder's `metadata.yaml`: the storage files, in order.

use std::path::Path;

use super::super::TraceError;
use super::super::mcap::error_at;
use crate::yaml::{self, Node};

/// `rosbag2_bagfile_information.relative_file_paths` of `path`.
pub(super) fn relative_file_paths(path: &Path) -> Result<Vec<String>, TraceError> {
    let text = crate::source_file::read_text(path, crate::source_file::Kind::BagMetadata)
        .map_err(|e| error_at(path, format!("cannot read the recording's metadata: {e}")))?;
    files_of(&text).map_err(|(line, message)| TraceError {
        path: path.to_owned(),
        line,
        message,
    })
}

/// The storage files listed in `text`, or the line and what is wrong.
fn files_of(text: &str) -> Result<Vec<String>, (Option<usize>, String)> {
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
    list.items
        .iter()
        .map(|item| match item {
            Node::Scalar(scalar) => Ok(scalar.value.clone()),
            other => Err((
                Some(
                    crate::span::LineIndex::new(text)
                        .line_col(text, other.span().start)
                        .line,
                ),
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
        assert_eq!(
            files_of(text),
            Ok(vec!["run_0.mcap".to_owned(), "run_1.mcap".to_owned()])
        );
        let flow = "rosbag2_bagfile_information: {relative_file_paths: [a.db3], version: 4}\n";
        assert_eq!(files_of(flow), Ok(vec!["a.db3".to_owned()]));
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
