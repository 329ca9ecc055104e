//! `textDocument/definition`.

use srtr_core::ide::navigate;
use tower_lsp_server::ls_types::{Location, Position};

use crate::document::Document;
use crate::from_proto;
use crate::to_proto;

pub fn definition(doc: &Document, position: Position) -> Option<Location> {
    let analysis = &doc.machine.as_ref()?.analysis;
    let offset = from_proto::offset(&doc.text, &doc.index, position);
    let span = navigate::definition(analysis, offset)?;
    Some(Location::new(
        doc.uri.clone(),
        to_proto::range(&doc.text, &doc.index, span),
    ))
}
