//! `textDocument/completion`: core's completion in a machine (with the
//! values at the selected timestep) and in `srtr.toml` (with the timesteps
//! of a correction's trace).

use srtr_core::ide::completion::{self, CompletionContext, CompletionItem, Completions, ItemKind};
use srtr_core::ide::project_completion::{self, ProjectCompletionContext, TimestepItem};
use tower_lsp_server::ls_types::{
    CompletionItem as LspItem, CompletionItemKind, CompletionList, CompletionTextEdit,
    Documentation, InsertTextFormat, MarkupContent, MarkupKind, Position, TextEdit,
};

use super::command::list_timesteps;
use crate::document::Document;
use crate::from_proto;
use crate::position::LineIndex;
use crate::to_proto;
use crate::world::{MachineSnapshot, ProjectSnapshot, read_machine};

/// The completions in a machine at `position`; `snippets` when the client
/// takes snippets.
pub fn machine(snapshot: &MachineSnapshot, position: Position, snippets: bool) -> CompletionList {
    let doc = &snapshot.doc;
    let Some(syntax) = doc.machine.as_ref() else {
        return list((Vec::new(), false));
    };
    let offset = from_proto::offset(&doc.text, &doc.index, position);
    let cx = CompletionContext {
        source: &doc.text,
        analysis: &syntax.analysis,
        repairability: syntax.repairability.as_deref(),
        moment: snapshot.moment(),
    };
    let completions = completion::complete(&cx, offset);
    list(items(&doc.text, &doc.index, completions, snippets))
}

/// The completions in `srtr.toml` (the editor's `doc`) at `position`.
pub fn project(
    snapshot: &ProjectSnapshot,
    doc: &Document,
    position: Position,
    snippets: bool,
) -> CompletionList {
    let offset = from_proto::offset(&doc.text, &doc.index, position);
    // While the file is half typed it does not load: the last version that
    // did names the machine and has the traces open.
    let good = snapshot.entry.good();
    let read;
    let machine = match snapshot.machine() {
        Some(machine) => machine.analysis.machine.as_ref(),
        None => {
            read = good
                .and_then(|g| g.project())
                .and_then(|p| read_machine(&p.machine));
            read.as_ref().and_then(|(_, a)| a.machine.as_ref())
        }
    };
    let timesteps = |trace: &str| -> Option<Vec<TimestepItem>> {
        let session = good?.session()?;
        list_timesteps::listed(session, trace).map(|steps| {
            steps
                .into_iter()
                .map(|(t, state, time)| TimestepItem { t, state, time })
                .collect()
        })
    };
    let cx = ProjectCompletionContext {
        source: &doc.text,
        machine,
        timesteps: &timesteps,
    };
    let completions = project_completion::complete(&cx, offset);
    list(items(&doc.text, &doc.index, completions, snippets))
}

/// The most items sent at once. Past it the list is filtered here by what
/// is typed, cut, and marked incomplete, so that the client asks again as
/// the user types: a machine of 800 states would otherwise send all of them
/// on every keystroke (the JSON, not the completion, is what costs).
pub const LIMIT: usize = 200;

fn list((items, is_incomplete): (Vec<LspItem>, bool)) -> CompletionList {
    CompletionList {
        is_incomplete,
        items,
    }
}

fn items(
    text: &str,
    index: &LineIndex,
    completions: Completions,
    snippets: bool,
) -> (Vec<LspItem>, bool) {
    let range = to_proto::range(text, index, completions.replace);
    let typed = text
        .get(completions.replace.range())
        .unwrap_or("")
        .to_lowercase();
    let total = completions.items.len();
    let kept: Vec<LspItem> = completions
        .items
        .into_iter()
        .enumerate()
        .filter(|(_, item)| total <= LIMIT || matches(&item.label, &typed))
        .take(LIMIT)
        .map(|(i, item)| item_of(item, i, range, snippets))
        .collect();
    let incomplete = total > LIMIT;
    (kept, incomplete)
}

/// Whether `label` holds the characters of `typed` (lowercase) in order,
/// ignoring case: what clients filter by.
fn matches(label: &str, typed: &str) -> bool {
    let mut rest = typed.chars().peekable();
    for c in label.chars().flat_map(char::to_lowercase) {
        if rest.peek() == Some(&c) {
            rest.next();
        }
    }
    rest.peek().is_none()
}

fn item_of(
    item: CompletionItem,
    order: usize,
    range: tower_lsp_server::ls_types::Range,
    snippets: bool,
) -> LspItem {
    let (new_text, format) = match (&item.snippet, snippets) {
        (Some(snippet), true) => (snippet.clone(), InsertTextFormat::SNIPPET),
        _ => (plain(&item), InsertTextFormat::PLAIN_TEXT),
    };
    LspItem {
        kind: Some(kind(item.kind)),
        detail: item.detail,
        documentation: item.documentation.map(|value| {
            Documentation::MarkupContent(MarkupContent {
                kind: MarkupKind::Markdown,
                value,
            })
        }),
        // Core's order is the order to show: nearest scope first.
        sort_text: Some(format!("{order:04}")),
        // The label filters, and plain text is the default: both left out
        // of every item of a long list.
        insert_text_format: (format == InsertTextFormat::SNIPPET).then_some(format),
        text_edit: Some(CompletionTextEdit::Edit(TextEdit { range, new_text })),
        label: item.label,
        ..LspItem::default()
    }
}

/// What a client without snippets inserts: the label, quoted where the
/// snippet quotes it.
fn plain(item: &CompletionItem) -> String {
    match &item.snippet {
        Some(snippet) if snippet.starts_with('"') => format!("\"{}\"", item.label),
        Some(snippet) if snippet.ends_with('"') && !snippet.contains('$') => {
            format!("{}\"", item.label)
        }
        _ => item.label.clone(),
    }
}

fn kind(kind: ItemKind) -> CompletionItemKind {
    match kind {
        ItemKind::Keyword => CompletionItemKind::KEYWORD,
        ItemKind::State => CompletionItemKind::ENUM_MEMBER,
        ItemKind::Input | ItemKind::Var | ItemKind::Let => CompletionItemKind::VARIABLE,
        ItemKind::Param => CompletionItemKind::CONSTANT,
        ItemKind::Builtin => CompletionItemKind::FUNCTION,
        ItemKind::Type => CompletionItemKind::TYPE_PARAMETER,
        ItemKind::Field => CompletionItemKind::FIELD,
    }
}
