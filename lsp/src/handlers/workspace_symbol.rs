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

/// One machine to search: where it is, its text and its analysis.
struct Machine<'a> {
    uri: Uri,
    text: &'a str,
    analysis: &'a Analysis,
    /// The open document's line index; built for a read machine when one
    /// of its symbols is answered.
    index: Option<&'a LineIndex>,
}

/// A declaration that matched, before it is converted.
struct Found {
    rank: Rank,
    /// Which machine, and the declaration's place in its outline: ties are
    /// answered in the order the machines and their declarations come.
    machine: usize,
    order: usize,
    name: String,
    kind: SymbolKind,
    container: Option<String>,
    selection: Span,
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
    let read: Vec<(Uri, String, Analysis)> = unopened
        .iter()
        .filter_map(|path| {
            let uri = Uri::from_file_path(path)?;
            let (text, analysis) = read_machine(path)?;
            Some((uri, text, analysis))
        })
        .collect();
    let machines: Vec<Machine<'_>> = open
        .iter()
        .filter_map(|doc| {
            Some(Machine {
                uri: doc.uri.clone(),
                text: &doc.text,
                analysis: &doc.machine.as_ref()?.analysis,
                index: Some(&doc.index),
            })
        })
        .chain(read.iter().map(|(uri, text, analysis)| Machine {
            uri: uri.clone(),
            text,
            analysis,
            index: None,
        }))
        .collect();
    let query = query.to_lowercase();
    let mut found = Vec::new();
    for (number, machine) in machines.iter().enumerate() {
        let mut order = 0;
        for item in outline::outline(machine.analysis, machine.text) {
            collect(number, &mut order, &item, None, &query, &mut found);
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
            let index = match machine.index {
                Some(index) => index,
                None => built[f.machine].get_or_insert_with(|| LineIndex::new(machine.text)),
            };
            WorkspaceSymbol {
                name: f.name,
                kind: f.kind,
                tags: None,
                container_name: f.container,
                location: OneOf::Left(Location::new(
                    machine.uri.clone(),
                    to_proto::range(machine.text, index, f.selection),
                )),
                data: None,
            }
        })
        .collect()
}

fn collect(
    machine: usize,
    order: &mut usize,
    item: &OutlineItem,
    container: Option<&str>,
    query: &str,
    out: &mut Vec<Found>,
) {
    // `transition` is not a name anyone looks for; its lets are.
    if item.kind != OutlineKind::Transition
        && let Some(rank) = rank(&item.name, query)
    {
        out.push(Found {
            rank,
            machine,
            order: *order,
            name: item.name.clone(),
            kind: symbol_kind(item.kind),
            container: container.map(str::to_owned),
            selection: item.selection,
        });
    }
    *order += 1;
    let inner = if item.kind == OutlineKind::Machine {
        Some(item.name.as_str())
    } else {
        container
    };
    for child in &item.children {
        collect(machine, order, child, inner, query, out);
    }
}

/// How `name` matches `query` (lowercase), if it does: the query's
/// characters must come in order, ignoring case.
fn rank(name: &str, query: &str) -> Option<Rank> {
    if query.is_empty() {
        // Everything, in the order it comes.
        return Some(Rank {
            class: 0,
            at: 0,
            length: 0,
        });
    }
    let lower = name.to_lowercase();
    let length = name.chars().count();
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
            .filter_map(|(i, n)| Some((rank(n, query)?, i, *n)))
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
