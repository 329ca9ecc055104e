//! `textDocument/references`.

use srtr_core::ide::navigate;
use tower_lsp_server::ls_types::{Location, Position};

use crate::document::Document;

pub fn references(doc: &Document, position: Position, include_declaration: bool) -> Vec<Location> {
    let Some(syntax) = &doc.machine else {
        return Vec::new();
    };
    let offset = doc.index.offset(&doc.text, position);
    navigate::references(&syntax.analysis, offset, include_declaration)
        .into_iter()
        .map(|span| Location::new(doc.uri.clone(), doc.index.range(&doc.text, span)))
        .collect()
}
