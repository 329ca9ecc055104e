//! A rosbag2 folder's `metadata.yaml`: the storage files, in order.

use std::path::Path;

use saphyr_parser::{Event, Parser};

use super::super::TraceError;
use super::super::mcap::error_at;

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
    let mut parser = Parser::new_from_str(text);
    // The keys from the top mapping down to the value being read, and
    // whether that value is the list sought.
    let mut keys: Vec<Option<String>> = Vec::new();
    // Per open collection: whether it is a mapping, and whether the next
    // scalar in it is a key.
    let mut open: Vec<(bool, bool)> = Vec::new();
    let mut files = None;
    let mut found: Vec<String> = Vec::new();
    let mut in_list = false;
    while let Some(event) = parser.next_event() {
        let (event, span) = event.map_err(|e| {
            (
                Some(e.marker().line()),
                format!("not valid YAML: {}", e.info()),
            )
        })?;
        let is_key = matches!(open.last(), Some((true, true)));
        if let Some(top) = open.last_mut()
            && top.0
            && !matches!(event, Event::MappingEnd)
        {
            top.1 = !top.1;
        }
        match event {
            Event::Scalar(value, ..) => {
                if is_key {
                    keys.truncate(open.len() - 1);
                    keys.push(Some(value.into_owned()));
                } else if in_list && open.len() == 3 {
                    found.push(value.into_owned());
                }
            }
            Event::SequenceStart(..) => {
                in_list = open.len() == 2
                    && keys.len() == 2
                    && keys[0].as_deref() == Some("rosbag2_bagfile_information")
                    && keys[1].as_deref() == Some("relative_file_paths");
                open.push((false, false));
                if open.len() > 64 {
                    return Err((Some(span.start.line()), "nested too deeply".to_owned()));
                }
            }
            Event::MappingStart(..) => {
                open.push((true, true));
                if open.len() > 64 {
                    return Err((Some(span.start.line()), "nested too deeply".to_owned()));
                }
            }
            Event::SequenceEnd => {
                if in_list && open.len() == 3 {
                    files = Some(std::mem::take(&mut found));
                    in_list = false;
                }
                open.pop();
            }
            Event::MappingEnd => {
                open.pop();
                keys.truncate(open.len());
            }
            Event::Alias(_) if in_list => {
                return Err((
                    Some(span.start.line()),
                    "`relative_file_paths` holds an alias; expected file names".to_owned(),
                ));
            }
            _ => {}
        }
    }
    files.ok_or((
        None,
        "not rosbag2 metadata: no `rosbag2_bagfile_information.relative_file_paths` list"
            .to_owned(),
    ))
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
