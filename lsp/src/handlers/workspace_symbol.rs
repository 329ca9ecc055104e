//! `workspace/symbol`: the declarations of every machine the server knows
//! (open, or named by a project it has loaded) whose name holds the query's
//! characters in order, ignoring case; the best [`MAX_SYMBOLS`] of them,
//! best first.
//!
//! Filtering and ranking happen in the server (core's `ide::symbols`), not
//! in the client: an empty query over thousands of machines would
//! otherwise answer with hundreds of thousands of symbols (tens of
//! megabytes), and clients ask again as the user types. Only the symbols
//! answered are converted to LSP positions.

use std::path::PathBuf;
use std::sync::Arc;

use srtr_core::ide::symbols::{self, Searchable};
use tower_lsp_server::ls_types::{Location, OneOf, Uri, WorkspaceSymbol};

use super::document_symbol::symbol_kind;
use crate::document::Document;
use crate::position::LineIndex;
use crate::to_proto;
use crate::world::read_machine;

/// The most symbols one answer holds (rust-analyzer's default is 128).
pub const MAX_SYMBOLS: usize = 500;

/// One machine to search: where it is, its text and its declarations.
struct Machine<'a> {
    uri: Uri,
    text: &'a str,
    symbols: &'a [Searchable],
    /// The open document's line index; built for a read machine when one
    /// of its symbols is answered.
    index: Option<&'a LineIndex>,
}

/// The best [`MAX_SYMBOLS`] symbols matching `query` in the `open` machines
/// and in those at `unopened` (read here; one that does not read is left
/// out).
pub fn workspace_symbols(
    open: &[Arc<Document>],
    unopened: &[PathBuf],
    query: &str,
) -> Vec<WorkspaceSymbol> {
    let read: Vec<(Uri, String, Vec<Searchable>)> = unopened
        .iter()
        .filter_map(|path| {
            let uri = Uri::from_file_path(path)?;
            let (text, analysis) = read_machine(path)?;
            let symbols = symbols::index(&analysis, &text);
            Some((uri, text, symbols))
        })
        .collect();
    let machines: Vec<Machine<'_>> = open
        .iter()
        .filter_map(|doc| {
            Some(Machine {
                uri: doc.uri.clone(),
                text: &doc.text,
                symbols: doc.symbols()?,
                index: Some(&doc.index),
            })
        })
        .chain(read.iter().map(|(uri, text, symbols)| Machine {
            uri: uri.clone(),
            text,
            symbols,
            index: None,
        }))
        .collect();
    let found = symbols::search(machines.iter().map(|m| m.symbols), query, MAX_SYMBOLS);
    let mut built: Vec<Option<LineIndex>> = (0..machines.len()).map(|_| None).collect();
    found
        .into_iter()
        .map(|f| {
            let machine = &machines[f.machine];
            let symbol = &machine.symbols[f.symbol];
            let index = match machine.index {
                Some(index) => index,
                None => built[f.machine].get_or_insert_with(|| LineIndex::new(machine.text)),
            };
            WorkspaceSymbol {
                name: symbol.name.clone(),
                kind: symbol_kind(symbol.kind),
                tags: None,
                container_name: symbol.container.clone(),
                location: OneOf::Left(Location::new(
                    machine.uri.clone(),
                    to_proto::range(machine.text, index, symbol.selection),
                )),
                data: None,
            }
        })
        .collect()
}
