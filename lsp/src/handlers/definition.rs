//! `textDocument/definition`.

use srtr_core::ide::navigate;
use tower_lsp_server::ls_types::{Location, Position};

use crate::document::Document;

pub fn definition(doc: &Document, position: Position) -> Option<Location> {
    let analysis = &doc.machine.as_ref()?.analysis;
    let offset = doc.index.offset(&doc.text, position);
    let span = navigate::definition(analysis, offset)?;
    Some(Location::new(
        doc.uri.clone(),
        doc.index.range(&doc.text, span),
    ))
}
