//! `textDocument/foldingRange`: blocks and comment runs, by line.

use srtr_core::ide::outline::{self, FoldKind};
use tower_lsp_server::ls_types::{FoldingRange, FoldingRangeKind};

use crate::document::Document;

pub fn folding_ranges(doc: &Document) -> Vec<FoldingRange> {
    let Some(syntax) = &doc.machine else {
        return Vec::new();
    };
    outline::folds(&syntax.tree, &doc.text)
        .into_iter()
        .filter_map(|(span, kind)| {
            let start = doc.index.line_of(span.start) as u32;
            // A block folds up to the line before its `}`, which stays shown.
            let mut end = doc.index.line_of(span.end) as u32;
            if kind == FoldKind::Region {
                end = end.saturating_sub(1);
            }
            (end > start).then_some(FoldingRange {
                start_line: start,
                start_character: None,
                end_line: end,
                end_character: None,
                kind: Some(match kind {
                    FoldKind::Region => FoldingRangeKind::Region,
                    FoldKind::Comment => FoldingRangeKind::Comment,
                }),
                collapsed_text: None,
            })
        })
        .collect()
}
