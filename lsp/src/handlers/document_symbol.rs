//! `textDocument/documentSymbol`: the outline, nested.

use srtr_core::ide::outline::{self, OutlineItem, OutlineKind};
use tower_lsp_server::ls_types::{DocumentSymbol, SymbolKind};

use crate::document::Document;
use crate::to_proto;

pub fn document_symbols(doc: &Document) -> Vec<DocumentSymbol> {
    let Some(syntax) = &doc.machine else {
        return Vec::new();
    };
    outline::outline(&syntax.analysis, &doc.text)
        .iter()
        .map(|item| symbol(doc, item))
        .collect()
}

#[allow(deprecated)] // `deprecated` is a required field of the struct.
fn symbol(doc: &Document, item: &OutlineItem) -> DocumentSymbol {
    let range = to_proto::range(&doc.text, &doc.index, item.span);
    let mut selection = to_proto::range(&doc.text, &doc.index, item.selection);
    // The selection must lie inside the range.
    if selection.start < range.start || selection.end > range.end {
        selection = range;
    }
    DocumentSymbol {
        name: item.name.clone(),
        detail: item.detail.clone(),
        kind: symbol_kind(item.kind),
        tags: None,
        deprecated: None,
        range,
        selection_range: selection,
        children: (!item.children.is_empty())
            .then(|| item.children.iter().map(|c| symbol(doc, c)).collect()),
    }
}

/// The LSP kind of an outline entry (also for `workspace/symbol`).
pub fn symbol_kind(kind: OutlineKind) -> SymbolKind {
    match kind {
        OutlineKind::Machine => SymbolKind::CLASS,
        OutlineKind::State => SymbolKind::ENUM_MEMBER,
        OutlineKind::Input | OutlineKind::Var => SymbolKind::FIELD,
        OutlineKind::Param => SymbolKind::CONSTANT,
        OutlineKind::Transition => SymbolKind::FUNCTION,
        OutlineKind::Let => SymbolKind::VARIABLE,
    }
}
