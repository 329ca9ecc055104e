//! `textDocument/codeLens`: over `transition`, what the machine does at the
//! selected timestep ("run1 t=5: GOTO → GOTO, expected KICK ✗", and the
//! correction's margin when it holds: "…, expected GOTO ✓, margin 15");
//! over each correction in `srtr.toml`, the same for that correction (the
//! margin for the selected one: each costs a small repair), with the
//! command that selects it.

use serde_json::json;
use tower_lsp_server::ls_types::{CodeLens, Command, Range};

use crate::capabilities::command;
use crate::position::LineIndex;
use crate::world::{MachineSnapshot, ProjectSnapshot, Selection, moment_at};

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
    let runnable = snapshot.runnable();
    let options = snapshot.repair_options();
    let index = LineIndex::new(&entry.source);
    session
        .recorded_corrections()
        .iter()
        // A `time` that names no tick has no lens: its diagnostic says why.
        .filter_map(|c| Some((c, session.timestep_of(c)?)))
        .map(|(c, t)| {
            let start = index.position(&entry.source, c.span.start);
            let selection = Selection {
                trace: c.trace.clone(),
                t,
            };
            let selected = snapshot.selection.as_ref() == Some(&selection);
            let title = match &runnable {
                Some((machine, repairability)) => {
                    match moment_at(machine, repairability, session, &selection) {
                        Some(moment) => {
                            let margin = selected
                                .then(|| moment.margin(machine, repairability, &options))
                                .flatten();
                            moment.summary(machine, margin)
                        }
                        None => format!("{} t={t}: no such element", c.trace),
                    }
                }
                None => format!("{} t={t}: the machine has errors", c.trace),
            };
            CodeLens {
                range: Range::new(start, start),
                command: Some(Command {
                    title: if selected {
                        format!("{title} (selected)")
                    } else {
                        title
                    },
                    command: command::SELECT_TIMESTEP.to_owned(),
                    arguments: Some(vec![json!({
                        "project": entry.path,
                        "trace": c.trace,
                        "t": t,
                    })]),
                }),
                data: None,
            }
        })
        .collect()
}
