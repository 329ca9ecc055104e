//! `textDocument/formatting` with core's canonical formatter; a document
//! with syntax errors is left alone (the answer is an error saying why).

use srtr_core::format;
use srtr_core::span::Span;
use tower_lsp_server::jsonrpc;
use tower_lsp_server::ls_types::TextEdit;

use crate::document::Document;

pub fn formatting(doc: &Document) -> jsonrpc::Result<Option<Vec<TextEdit>>> {
    if doc.machine.is_none() {
        return Ok(None);
    }
    let formatted =
        format::format(&doc.text).map_err(|e| jsonrpc::Error::invalid_params(e.to_string()))?;
    if formatted == doc.text {
        return Ok(Some(Vec::new()));
    }
    Ok(Some(vec![minimal_edit(doc, &formatted)]))
}

/// One edit replacing only what differs between the text and `new`.
pub fn minimal_edit(doc: &Document, new: &str) -> TextEdit {
    minimal_edit_of(&doc.text, &doc.index, new)
}

pub fn minimal_edit_of(old: &str, index: &crate::position::LineIndex, new: &str) -> TextEdit {
    let prefix = old
        .char_indices()
        .zip(new.chars())
        .find(|((_, a), b)| a != b)
        .map_or(old.len().min(new.len()), |((i, _), _)| i);
    let max_suffix = old.len().min(new.len()) - prefix;
    let suffix = old[prefix..]
        .chars()
        .rev()
        .zip(new[prefix..].chars().rev())
        .take_while(|(a, b)| a == b)
        .map(|(a, _)| a.len_utf8())
        .scan(0, |total, n| {
            *total += n;
            Some(*total)
        })
        .take_while(|total| *total <= max_suffix)
        .last()
        .unwrap_or(0);
    let span = Span::new(prefix, old.len() - suffix);
    TextEdit::new(
        index.range(old, span),
        new[prefix..new.len() - suffix].to_owned(),
    )
}
