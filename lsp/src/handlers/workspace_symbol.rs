//! `workspace/symbol`: the declarations of every machine the server knows
//! (open, or named by a project it has loaded) whose name holds the query's
//! characters in order, ignoring case; the best [`MAX_SYMBOLS`] of them,
//! best first.
//!
//! Filtering and ranking happen here, not in the client: an empty query
//! over thousands of machines would otherwise answer with hundreds of
//! thousands of symbols (tens of megabytes), and clients ask again as the
//! user types. Only the symbols answered are converted to LSP positions.

use std::path::PathBuf;
use std::sync::Arc;

use srtr_core::check::Analysis;
use srtr_core::ide::outline::{self, OutlineItem, OutlineKind};
use srtr_core::span::Span;
use tower_lsp_server::ls_types::{Location, OneOf, SymbolKind, Uri, WorkspaceSymbol};

use super::document_symbol::symbol_kind;
use crate::document::Document;
use crate::position::LineIndex;
use crate::to_proto;
use crate::world::read_machine;

/// The most symbols one answer holds (rust-analyzer's default is 128).
pub const MAX_SYMBOLS: usize = 500;

/// One declaration as `workspace/symbol` searches it: the outline
/// flattened, each name also in lowercase. An open document keeps its own
/// ([`Document::symbols`]), so a query does not walk every machine again.
#[derive(Debug)]
pub struct Searchable {
    name: String,
    lower: String,
    /// The name's length in characters.
    length: usize,
    kind: SymbolKind,
    container: Option<String>,
    selection: Span,
}

/// The declarations of a machine that `workspace/symbol` answers, in
/// outline order.
pub fn searchable(analysis: &Analysis, text: &str) -> Vec<Searchable> {
    let mut out = Vec::new();
    for item in outline::outline(analysis, text) {
        flatten(&item, None, &mut out);
    }
    out
}

fn flatten(item: &OutlineItem, container: Option<&str>, out: &mut Vec<Searchable>) {
    // `transition` is not a name anyone looks for; its lets are.
    if item.kind != OutlineKind::Transition {
        out.push(Searchable {
            name: item.name.clone(),
            lower: item.name.to_lowercase(),
            length: item.name.chars().count(),
            kind: symbol_kind(item.kind),
            container: container.map(str::to_owned),
            selection: item.selection,
        });
    }
    let inner = if item.kind == OutlineKind::Machine {
        Some(item.name.as_str())
    } else {
        container
    };
    for child in &item.children {
        flatten(child, inner, out);
    }
}

/// One machine to search: where it is, its text and its declarations.
struct Machine<'a> {
    uri: Uri,
    text: &'a str,
    symbols: &'a [Searchable],
    /// The open document's line index; built for a read machine when one
    /// of its symbols is answered.
    index: Option<&'a LineIndex>,
}

/// A declaration that matched, before it is converted.
struct Found {
    rank: Rank,
    /// Which machine, and the declaration's place in it: ties are answered
    /// in the order the machines and their declarations come.
    machine: usize,
    order: usize,
}

/// How well a name matches, best first: the whole name, a prefix, a
/// substring (earlier is better), the characters in order; then shorter
/// names first.
#[derive(Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Debug)]
struct Rank {
    class: u8,
    at: usize,
    length: usize,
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
            let symbols = searchable(&analysis, &text);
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
    let query = query.to_lowercase();
    let mut found = Vec::new();
    'machines: for (number, machine) in machines.iter().enumerate() {
        for (order, symbol) in machine.symbols.iter().enumerate() {
            if let Some(rank) = rank(&symbol.lower, symbol.length, &query) {
                found.push(Found {
                    rank,
                    machine: number,
                    order,
                });
                // Every name ranks alike for an empty query: the first
                // ones found are the answer.
                if query.is_empty() && found.len() == MAX_SYMBOLS {
                    break 'machines;
                }
            }
        }
    }
    if found.len() > MAX_SYMBOLS {
        found.select_nth_unstable_by_key(MAX_SYMBOLS, |f| (f.rank, f.machine, f.order));
        found.truncate(MAX_SYMBOLS);
    }
    found.sort_unstable_by_key(|f| (f.rank, f.machine, f.order));
    let mut built: Vec<Option<LineIndex>> = (0..machines.len()).map(|_| None).collect();
    found
        .into_iter()
        .map(|f| {
            let machine = &machines[f.machine];
            let symbol = &machine.symbols[f.order];
            let index = match machine.index {
                Some(index) => index,
                None => built[f.machine].get_or_insert_with(|| LineIndex::new(machine.text)),
            };
            WorkspaceSymbol {
                name: symbol.name.clone(),
                kind: symbol.kind,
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

/// How a name, `lower` in lowercase and `length` characters long, matches
/// `query` (lowercase), if it does: the query's characters must come in
/// order, ignoring case.
fn rank(lower: &str, length: usize, query: &str) -> Option<Rank> {
    if query.is_empty() {
        // Everything, in the order it comes.
        return Some(Rank {
            class: 0,
            at: 0,
            length: 0,
        });
    }
    let (class, at) = if lower == query {
        (0, 0)
    } else if let Some(at) = lower.find(query) {
        (if at == 0 { 1 } else { 2 }, at)
    } else {
        let mut rest = query.chars().peekable();
        for c in lower.chars() {
            if rest.peek() == Some(&c) {
                rest.next();
            }
        }
        if rest.peek().is_some() {
            return None;
        }
        (3, 0)
    };
    Some(Rank { class, at, length })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ranked(names: &[&str], query: &str) -> Vec<String> {
        let mut matched: Vec<(Rank, usize, &str)> = names
            .iter()
            .enumerate()
            .filter_map(|(i, n)| Some((rank(&n.to_lowercase(), n.chars().count(), query)?, i, *n)))
            .collect();
        matched.sort();
        matched.into_iter().map(|(_, _, n)| n.to_owned()).collect()
    }

    #[test]
    fn the_whole_name_then_prefixes_then_substrings_then_the_characters_in_order() {
        let names = [
            "lastKick",
            "KICK",
            "kickTimeout",
            "timeInKick",
            "k_i_c_k",
            "goto",
        ];
        assert_eq!(
            ranked(&names, "kick"),
            ["KICK", "kickTimeout", "lastKick", "timeInKick", "k_i_c_k"]
        );
        // An empty query matches everything, in the order given.
        assert_eq!(ranked(&names, ""), names);
    }
}
