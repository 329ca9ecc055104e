//! `workspace/symbol`: the declarations of every machine the server knows
//! (open, or named by a project it has loaded), whose name contains the
//! query's characters in order, ignoring case.

use std::path::PathBuf;
use std::sync::Arc;

use srtr_core::check::Analysis;
use srtr_core::ide::outline::{self, OutlineItem, OutlineKind};
use tower_lsp_server::ls_types::{Location, OneOf, Uri, WorkspaceSymbol};

use super::document_symbol::symbol_kind;
use crate::document::Document;
use crate::position::LineIndex;
use crate::to_proto;
use crate::world::read_machine;

/// One machine to search: where it is, its text and its analysis.
struct Machine<'a> {
    uri: Uri,
    text: &'a str,
    analysis: &'a Analysis,
}

/// The symbols matching `query` in the `open` machines and in those at
/// `unopened` (read here; one that does not read is left out).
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
    let machines = open
        .iter()
        .filter_map(|doc| {
            Some(Machine {
                uri: doc.uri.clone(),
                text: &doc.text,
                analysis: &doc.machine.as_ref()?.analysis,
            })
        })
        .chain(read.iter().map(|(uri, text, analysis)| Machine {
            uri: uri.clone(),
            text,
            analysis,
        }));
    let query: Vec<char> = query.to_lowercase().chars().collect();
    let mut out = Vec::new();
    for machine in machines {
        let index = LineIndex::new(machine.text);
        for item in outline::outline(machine.analysis, machine.text) {
            collect(&machine, &index, &item, None, &query, &mut out);
        }
    }
    out
}

fn collect(
    machine: &Machine<'_>,
    index: &LineIndex,
    item: &OutlineItem,
    container: Option<&str>,
    query: &[char],
    out: &mut Vec<WorkspaceSymbol>,
) {
    // `transition` is not a name anyone looks for; its lets are.
    if item.kind != OutlineKind::Transition && matches(&item.name, query) {
        out.push(WorkspaceSymbol {
            name: item.name.clone(),
            kind: symbol_kind(item.kind),
            tags: None,
            container_name: container.map(str::to_owned),
            location: OneOf::Left(Location::new(
                machine.uri.clone(),
                to_proto::range(machine.text, index, item.selection),
            )),
            data: None,
        });
    }
    let inner = if item.kind == OutlineKind::Machine {
        Some(item.name.as_str())
    } else {
        container
    };
    for child in &item.children {
        collect(machine, index, child, inner, query, out);
    }
}

/// Whether `name` holds the query's characters in order, ignoring case.
fn matches(name: &str, query: &[char]) -> bool {
    let mut rest = query.iter().peekable();
    for c in name.to_lowercase().chars() {
        if rest.peek() == Some(&&c) {
            rest.next();
        }
    }
    rest.peek().is_none()
}
