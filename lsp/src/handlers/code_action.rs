//! `textDocument/codeAction` and `codeAction/resolve`: quick fixes from the
//! diagnostics' fixes, "Repair parameters from N corrections", and "Add
//! correction at t=T: expect S" at the selected timestep.
//!
//! The repair runs the solver, so the action carries only `data`; the
//! server computes its edit with [`super::command::repair::edit`] in `spawn_blocking`, when
//! the user picks it or, for clients that cannot resolve, right away.

use serde::{Deserialize, Serialize};
use srtr_core::project_edit::with_correction;
use tower_lsp_server::ls_types::{CodeAction, CodeActionKind, CodeActionOrCommand, Range, Uri};

use super::formatting::minimal_edit_of;
use crate::position::LineIndex;
use crate::to_proto::{self, Text, workspace_edit};
use crate::world::MachineSnapshot;

pub const REPAIR_KIND: &str = "refactor.rewrite.repair";

/// What a repair action carries until it is resolved.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq, Eq)]
pub struct RepairData {
    pub uri: Uri,
    pub version: i32,
}

pub fn actions(snapshot: &MachineSnapshot, range: Range) -> Vec<CodeActionOrCommand> {
    let doc = &snapshot.doc;
    let Some(syntax) = &doc.machine else {
        return Vec::new();
    };
    let span = doc.index.span(&doc.text, range);
    let text = Text {
        text: &doc.text,
        index: &doc.index,
    };
    let mut out = Vec::new();
    for d in &syntax.analysis.diagnostics {
        let Some(fix) = &d.fix else { continue };
        if d.span.end < span.start || d.span.start > span.end {
            continue;
        }
        out.push(CodeActionOrCommand::CodeAction(CodeAction {
            title: fix.message.clone(),
            kind: Some(CodeActionKind::QUICKFIX),
            diagnostics: Some(vec![to_proto::diagnostic(&doc.uri, text, d)]),
            edit: Some(workspace_edit(
                doc.uri.clone(),
                fix.edits.iter().map(|e| text.edit(e)).collect(),
            )),
            is_preferred: Some(true),
            ..CodeAction::default()
        }));
    }
    let Some((machine, _)) = snapshot.runnable() else {
        return out;
    };
    let Some(session) = snapshot.session() else {
        return out;
    };
    let corrections = session.corrections(machine).len();
    if corrections > 0 {
        let title = format!(
            "Repair parameters from {corrections} correction{}",
            if corrections == 1 { "" } else { "s" }
        );
        let data = RepairData {
            uri: doc.uri.clone(),
            version: doc.version,
        };
        // The edit comes with `codeAction/resolve`, or the server adds it
        // for clients that cannot resolve.
        out.push(CodeActionOrCommand::CodeAction(CodeAction {
            title,
            kind: Some(CodeActionKind::new(REPAIR_KIND)),
            data: serde_json::to_value(&data).ok(),
            ..CodeAction::default()
        }));
    }
    if let Some(moment) = snapshot.moment() {
        let project = snapshot
            .project
            .as_ref()
            .expect("a moment comes from a project");
        if let Some(uri) = Uri::from_file_path(&project.path) {
            let index = LineIndex::new(&project.source);
            let next = moment.next();
            for (i, state) in machine.states.iter().enumerate() {
                let id = srtr_core::machine::StateId(i as u32);
                if moment.expected == Some(id) || (moment.expected.is_none() && next == Some(id)) {
                    continue;
                }
                let Ok(new) =
                    with_correction(&project.source, &moment.trace, moment.t, &state.name)
                else {
                    continue;
                };
                let verb = if moment.expected.is_some() {
                    "Change"
                } else {
                    "Add"
                };
                out.push(CodeActionOrCommand::CodeAction(CodeAction {
                    title: format!("{verb} correction at t={}: expect {}", moment.t, state.name),
                    kind: Some(CodeActionKind::REFACTOR_REWRITE),
                    edit: Some(workspace_edit(
                        uri.clone(),
                        vec![minimal_edit_of(&project.source, &index, &new)],
                    )),
                    ..CodeAction::default()
                }));
            }
        }
    }
    out
}
