//! `textDocument/documentHighlight`: every occurrence of the name under
//! the cursor, its definition marked as the write.

use srtr_core::ide::navigate;
use tower_lsp_server::ls_types::{DocumentHighlight, DocumentHighlightKind, Position};

use crate::document::Document;
use crate::from_proto;
use crate::to_proto;

pub fn document_highlight(doc: &Document, position: Position) -> Vec<DocumentHighlight> {
    let Some(syntax) = &doc.machine else {
        return Vec::new();
    };
    let analysis = &syntax.analysis;
    let offset = from_proto::offset(&doc.text, &doc.index, position);
    let definition = navigate::definition(analysis, offset);
    navigate::references(analysis, offset, true)
        .into_iter()
        .map(|span| DocumentHighlight {
            range: to_proto::range(&doc.text, &doc.index, span),
            kind: Some(if Some(span) == definition {
                DocumentHighlightKind::WRITE
            } else {
                DocumentHighlightKind::READ
            }),
        })
        .collect()
}
