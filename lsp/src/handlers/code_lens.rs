//! `textDocument/codeLens`: over `transition`, what the machine does at the
//! selected timestep ("run1 t=5: GOTO → GOTO, expected KICK ✗", and the
//! correction's margin when it holds: "…, expected GOTO ✓, margin 15");
//! over each correction in `srtr.toml`, the same for that correction (the
//! margin for the selected one: each costs a small repair), with the
//! command that selects it.

use serde_json::json;
use srtr_core::ide::moment;
use tower_lsp_server::ls_types::{CodeLens, Command, Range};

use crate::capabilities::command;
use crate::position::LineIndex;
use crate::world::{MachineSnapshot, ProjectSnapshot};

pub fn machine(snapshot: &MachineSnapshot) -> Vec<CodeLens> {
    let doc = &snapshot.doc;
    let Some(machine) = doc
        .machine
        .as_ref()
        .and_then(|m| m.analysis.machine.as_ref())
    else {
        return Vec::new();
    };
    if machine.transition_span.is_empty() {
        return Vec::new();
    }
    let start = doc.index.position(&doc.text, machine.transition_span.start);
    let range = Range::new(start, start);
    let selection = snapshot.selection();
    let title = snapshot.summary().unwrap_or_else(|| snapshot.no_moment());
    vec![CodeLens {
        range,
        command: Some(Command {
            title,
            command: command::SELECT_TIMESTEP.to_owned(),
            arguments: Some(vec![json!({
                "uri": doc.uri,
                "trace": selection.as_ref().map(|s| s.trace.clone()),
                "t": selection.as_ref().map(|s| s.t),
            })]),
        }),
        data: None,
    }]
}

pub fn project(snapshot: &ProjectSnapshot) -> Vec<CodeLens> {
    let entry = &snapshot.entry;
    let Some(session) = entry.session() else {
        return Vec::new();
    };
    let selected = snapshot.selection.as_ref().map(|s| (s.trace.as_str(), s.t));
    let index = LineIndex::new(&entry.source);
    moment::correction_lines(
        session,
        snapshot.runnable(),
        &snapshot.repair_options(),
        selected,
    )
    .into_iter()
    .map(|line| {
        let start = index.position(&entry.source, line.span.start);
        CodeLens {
            range: Range::new(start, start),
            command: Some(Command {
                title: if line.selected {
                    format!("{} (selected)", line.title)
                } else {
                    line.title
                },
                command: command::SELECT_TIMESTEP.to_owned(),
                arguments: Some(vec![json!({
                    "project": entry.path,
                    "trace": line.trace,
                    "t": line.t,
                })]),
            }),
            data: None,
        }
    })
    .collect()
}
