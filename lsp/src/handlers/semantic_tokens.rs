//! Semantic tokens, full, by range and as a delta against the last result.
//!
//! Tokens are encoded as LSP wants them: relative lines and UTF-16 columns,
//! five numbers each, one token per line (a block comment over three lines
//! is three tokens), so clients without multi-line token support work.

#[cfg(test)]
use srtr_core::ide::highlight::modifier;
use srtr_core::ide::{TokenKind, highlight};
use tower_lsp_server::ls_types::{Range, SemanticTokensEdit};

use crate::document::Document;
use crate::position::utf16_len;

/// The encoded tokens of `doc`, within `range` when given.
pub fn encode(doc: &Document, range: Option<Range>) -> Vec<u32> {
    let Some(syntax) = &doc.machine else {
        return Vec::new();
    };
    let span = range.map(|r| doc.index.span(&doc.text, r));
    let tokens = highlight::tokens(
        &doc.text,
        &syntax.analysis,
        &|id| syntax.repairable(id),
        span,
    );
    let mut data = Vec::with_capacity(tokens.len() * 5);
    let (mut last_line, mut last_start) = (0u32, 0u32);
    // Tokens come in order: walk the lines along with them.
    let mut line = 0;
    let lines = doc.index.line_count();
    for token in tokens {
        let kind = TokenKind::ALL
            .iter()
            .position(|k| *k == token.kind)
            .unwrap_or(0) as u32;
        while line + 1 < lines && doc.index.line_start(line + 1) <= token.span.start {
            line += 1;
        }
        let mut piece_line = line;
        let mut start = token.span.start;
        // One piece per line the token covers.
        while start < token.span.end {
            let line_start = doc.index.line_start(piece_line);
            let end = token
                .span
                .end
                .min(doc.index.content_end(&doc.text, piece_line));
            if end > start {
                let prefix = doc.text.get(line_start..start).unwrap_or("");
                let piece = doc.text.get(start..end).unwrap_or("");
                let column = if prefix.is_ascii() {
                    prefix.len() as u32
                } else {
                    utf16_len(prefix)
                };
                let length = if piece.is_ascii() {
                    piece.len() as u32
                } else {
                    utf16_len(piece)
                };
                let at = piece_line as u32;
                let delta_line = at - last_line;
                let delta_start = if delta_line == 0 {
                    column - last_start
                } else {
                    column
                };
                data.extend([delta_line, delta_start, length, kind, token.modifiers]);
                last_line = at;
                last_start = column;
            }
            if piece_line + 1 >= lines {
                break;
            }
            piece_line += 1;
            start = doc.index.line_start(piece_line);
        }
    }
    data
}

/// The edit that turns `old` into `new`, in whole tokens.
pub fn delta(old: &[u32], new: &[u32]) -> Vec<SemanticTokensEdit> {
    if old == new {
        return Vec::new();
    }
    let tokens = |data: &[u32]| data.len() / 5;
    let mut prefix = 0;
    while prefix < tokens(old).min(tokens(new))
        && old[prefix * 5..prefix * 5 + 5] == new[prefix * 5..prefix * 5 + 5]
    {
        prefix += 1;
    }
    let mut suffix = 0;
    while suffix < tokens(old).min(tokens(new)) - prefix {
        let (o, n) = (tokens(old) - 1 - suffix, tokens(new) - 1 - suffix);
        if old[o * 5..o * 5 + 5] != new[n * 5..n * 5 + 5] {
            break;
        }
        suffix += 1;
    }
    let start = prefix * 5;
    let delete = old.len() - suffix * 5 - start;
    let insert = &new[start..new.len() - suffix * 5];
    vec![SemanticTokensEdit {
        start: start as u32,
        delete_count: delete as u32,
        data: Some(to_tokens(insert)),
    }]
}

/// `data` as the protocol's token structs.
pub fn to_tokens(data: &[u32]) -> Vec<tower_lsp_server::ls_types::SemanticToken> {
    data.chunks(5)
        .map(|c| tower_lsp_server::ls_types::SemanticToken {
            delta_line: c[0],
            delta_start: c[1],
            length: c[2],
            token_type: c[3],
            token_modifiers_bitset: c[4],
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Applies `edits` to `old` as a client does.
    fn apply(old: &[u32], edits: &[SemanticTokensEdit]) -> Vec<u32> {
        let mut out = old.to_vec();
        for edit in edits.iter().rev() {
            let data: Vec<u32> = edit
                .data
                .iter()
                .flatten()
                .flat_map(|t| {
                    [
                        t.delta_line,
                        t.delta_start,
                        t.length,
                        t.token_type,
                        t.token_modifiers_bitset,
                    ]
                })
                .collect();
            let start = edit.start as usize;
            out.splice(start..start + edit.delete_count as usize, data);
        }
        out
    }

    #[test]
    fn multi_line_tokens_split_per_line_in_utf16() {
        let text = "machine M { states A; /* é𝜃\r\n  x */ transition { return A; } }";
        let doc = crate::document::Document::open(
            "file:///m.rsm".parse().expect("a URI"),
            None,
            1,
            text.to_owned(),
        );
        let data = encode(&doc, None);
        let comment = TokenKind::ALL
            .iter()
            .position(|k| *k == TokenKind::Comment)
            .expect("a kind") as u32;
        let pieces: Vec<&[u32]> = data.chunks(5).filter(|c| c[3] == comment).collect();
        // `/* é𝜃` is 6 UTF-16 units, 3 columns after `A`; then `  x */`.
        assert_eq!(
            pieces,
            [&[0, 3, 6, comment, 0][..], &[1, 0, 6, comment, 0][..]]
        );
        let last = &data[data.len() - 5..];
        assert_eq!(last[0], 0, "on the comment's second line");
    }

    #[test]
    fn parameters_keep_their_last_known_repairability_while_broken() {
        let text = "machine M { states A; param p = 1; param q = 2; transition { if (p > sin(q)) { return A; } } }";
        let doc = crate::document::Document::open(
            "file:///m.rsm".parse().expect("a URI"),
            None,
            1,
            text.to_owned(),
        );
        let modifiers = |doc: &crate::document::Document| -> Vec<u32> {
            let parameter = TokenKind::ALL
                .iter()
                .position(|k| *k == TokenKind::Parameter)
                .expect("a kind") as u32;
            encode(doc, None)
                .chunks(5)
                .filter(|c| c[3] == parameter)
                .map(|c| c[4] & (modifier::REPAIRABLE | modifier::UNREPAIRABLE))
                .collect()
        };
        let expected = [
            modifier::REPAIRABLE,
            modifier::UNREPAIRABLE,
            modifier::REPAIRABLE,
            modifier::UNREPAIRABLE,
        ];
        assert_eq!(modifiers(&doc), expected);
        // Half-typed: `return A` without its `;`.
        let broken = doc.changed(
            2,
            &[tower_lsp_server::ls_types::TextDocumentContentChangeEvent {
                range: None,
                range_length: None,
                text: text.replace("return A;", "return A"),
            }],
        );
        assert!(
            broken
                .machine
                .as_ref()
                .expect("a machine")
                .repairability
                .is_none()
        );
        assert_eq!(modifiers(&broken), expected);
    }

    #[test]
    fn deltas_rebuild_the_new_tokens() {
        let a: Vec<u32> = (0..50).collect();
        let mut b = a.clone();
        b.splice(10..15, [9, 9, 9, 9, 9, 8, 8, 8, 8, 8]);
        for (old, new) in [(&a, &b), (&b, &a), (&a, &vec![]), (&vec![], &a), (&a, &a)] {
            assert_eq!(&apply(old, &delta(old, new)), new);
        }
    }
}
