//! LSP's types as core's: a position as a byte offset into the document's
//! text, a document's URI as its file path (the other way is
//! [`crate::to_proto`]).

use std::path::PathBuf;

use tower_lsp_server::ls_types::{Position, Uri};

use crate::position::LineIndex;

/// The byte offset in `text` of the UTF-16 `position` (clamped to the text).
pub fn offset(text: &str, index: &LineIndex, position: Position) -> usize {
    index.offset(text, position)
}

/// The file `uri` names, if it is a `file:` URI.
pub fn file_path(uri: &Uri) -> Option<PathBuf> {
    uri.to_file_path().map(|path| path.into_owned())
}
