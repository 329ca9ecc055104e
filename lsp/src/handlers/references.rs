//! `textDocument/references`.

use srtr_core::ide::navigate;
use tower_lsp_server::ls_types::{Location, Position};

use crate::document::Document;
use crate::from_proto;
use crate::to_proto;

pub fn references(doc: &Document, position: Position, include_declaration: bool) -> Vec<Location> {
    let Some(syntax) = &doc.machine else {
        return Vec::new();
    };
    let offset = from_proto::offset(&doc.text, &doc.index, position);
    navigate::references(&syntax.analysis, offset, include_declaration)
        .into_iter()
        .map(|span| {
            Location::new(
                doc.uri.clone(),
                to_proto::range(&doc.text, &doc.index, span),
            )
        })
        .collect()
}
