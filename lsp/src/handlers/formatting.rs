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
    let mut span = Span::new(prefix, old.len() - suffix);
    let mut inserted = new[prefix..new.len() - suffix].to_owned();
    // Appending lines to a text that ends in a newline: insert before that
    // newline, newline first. The same text results, and clients that add
    // a blank line at an insertion past the last line (Neovim 0.8–0.11,
    // neovim/neovim#40133) get it right.
    if span.is_empty()
        && span.start == old.len()
        && old.ends_with('\n')
        && !old.ends_with("\r\n")
        && inserted.ends_with('\n')
    {
        inserted.pop();
        inserted.insert(0, '\n');
        span = Span::empty(span.start - 1);
    }
    TextEdit::new(index.range(old, span), inserted)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::position::LineIndex;

    fn apply(old: &str, edit: &TextEdit) -> String {
        let index = LineIndex::new(old);
        let span = index.span(old, edit.range);
        let mut out = old.to_owned();
        out.replace_range(span.range(), &edit.new_text);
        out
    }

    #[test]
    fn minimal_edits_rebuild_the_new_text() {
        for (old, new) in [
            ("a = 1\n", "a = 1\n\n[[c]]\nt = 2\n"),
            ("a = 1\nb = 2\n", "a = 1\nb = 3\n"),
            ("é𝜃 = 1\n", "é𝜃 = 2\n"),
            ("x", "xy"),
            ("a\r\n", "a\r\nb\r\n"),
            ("same\n", "same\n"),
            ("", "new\n"),
        ] {
            let edit = minimal_edit_of(old, &LineIndex::new(old), new);
            assert_eq!(apply(old, &edit), new, "{old:?} → {new:?}");
        }
        // An append goes before the last newline, not on the line past it.
        let old = "a = 1\n";
        let edit = minimal_edit_of(old, &LineIndex::new(old), "a = 1\nb = 2\n");
        assert_eq!(
            edit.range.start,
            tower_lsp_server::ls_types::Position::new(0, 5)
        );
        assert_eq!(edit.new_text, "\nb = 2");
    }
}
