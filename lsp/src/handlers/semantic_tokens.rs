//! Semantic tokens, full, by range and as a delta against the last result.
//!
//! Tokens are encoded as LSP wants them: relative lines and UTF-16 columns,
//! five numbers each, one token per line (a block comment over three lines
//! is three tokens), so clients without multi-line token support work.

use srtr_core::ide::{TokenKind, highlight};
use srtr_core::span::Span;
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
        &syntax.tree,
        &doc.text,
        &syntax.analysis,
        syntax.repairability.as_deref(),
        span,
    );
    let mut data = Vec::with_capacity(tokens.len() * 5);
    let (mut last_line, mut last_start) = (0u32, 0u32);
    for token in tokens {
        let kind = TokenKind::ALL
            .iter()
            .position(|k| *k == token.kind)
            .unwrap_or(0) as u32;
        let first = doc.index.line_of(token.span.start);
        let last = doc.index.line_of(token.span.end);
        for line in first..=last {
            let start = token.span.start.max(doc.index.line_start(line));
            let end = token.span.end.min(doc.index.content_end(&doc.text, line));
            if end <= start {
                continue;
            }
            let position = doc.index.position(&doc.text, start);
            let length = utf16_len(doc.text.get(Span::new(start, end).range()).unwrap_or(""));
            let delta_line = position.line - last_line;
            let delta_start = if delta_line == 0 {
                position.character - last_start
            } else {
                position.character
            };
            data.extend([delta_line, delta_start, length, kind, token.modifiers]);
            last_line = position.line;
            last_start = position.character;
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
        data: Some(
            insert
                .chunks(5)
                .map(|c| tower_lsp_server::ls_types::SemanticToken {
                    delta_line: c[0],
                    delta_start: c[1],
                    length: c[2],
                    token_type: c[3],
                    token_modifiers_bitset: c[4],
                })
                .collect(),
        ),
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
    fn deltas_rebuild_the_new_tokens() {
        let a: Vec<u32> = (0..50).collect();
        let mut b = a.clone();
        b.splice(10..15, [9, 9, 9, 9, 9, 8, 8, 8, 8, 8]);
        for (old, new) in [(&a, &b), (&b, &a), (&a, &vec![]), (&vec![], &a), (&a, &a)] {
            assert_eq!(&apply(old, &delta(old, new)), new);
        }
    }
}
