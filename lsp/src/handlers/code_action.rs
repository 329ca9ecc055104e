//! `textDocument/codeAction` and `codeAction/resolve`: quick fixes from the
//! diagnostics' fixes, "Repair parameters from N corrections", and "Add
//! correction at t=T: expect S" at the selected timestep.
//!
//! The repair runs the solver, so the action carries only `data`; the
//! server computes its edit with [`repair_edit`] in `spawn_blocking`, when
//! the user picks it or, for clients that cannot resolve, right away.

use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, Ordering};

use serde::{Deserialize, Serialize};
use srtr_core::edit::param_edits;
use srtr_core::project_edit::with_correction;
use srtr_core::repair::{self, Status, Writable, policy};
use tower_lsp_server::ls_types::{
    CodeAction, CodeActionKind, CodeActionOrCommand, Range, TextEdit, Uri, WorkspaceEdit,
};

use super::formatting::minimal_edit_of;
use crate::convert::{self, Text};
use crate::position::LineIndex;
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
            diagnostics: Some(vec![convert::diagnostic(&doc.uri, text, d)]),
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

fn workspace_edit(uri: Uri, edits: Vec<TextEdit>) -> WorkspaceEdit {
    WorkspaceEdit {
        changes: Some(HashMap::from([(uri, edits)])),
        document_changes: None,
        change_annotations: None,
    }
}

/// Runs the repair on the snapshot: the edit of the changed constants and a
/// one-line report. Blocking (it runs the solver); stops early when
/// `cancel` is set.
pub fn repair_edit(
    snapshot: &MachineSnapshot,
    cancel: Option<&AtomicBool>,
) -> Result<(WorkspaceEdit, String), String> {
    let doc = &snapshot.doc;
    let (machine, repairability) = snapshot
        .runnable()
        .ok_or("the machine has errors; fix them first")?;
    let project = snapshot
        .project
        .as_ref()
        .ok_or("no project names this machine")?;
    let session = project.session().ok_or("the project file has errors")?;
    let inputs = session.correction_inputs(machine).map_err(|failed| {
        let (c, problem) = *failed;
        format!(
            "cannot evaluate the correction at {} t={}: {problem}",
            c.trace, c.t
        )
    })?;
    if inputs.is_empty() {
        return Err("the project has no corrections to repair from".into());
    }
    let project = session.project().map(|p| p.repair);
    let options = policy::options(Default::default(), project, snapshot.editor_repair);
    let outcome = repair::repair_cancellable(machine, repairability, &inputs, &options, cancel)
        .map_err(|e| e.to_string())?;
    if cancel.is_some_and(|c| c.load(Ordering::Relaxed)) {
        return Err("the repair was cancelled".into());
    }
    let changes: Vec<_> = outcome.changes.iter().map(|c| (c.param, c.new)).collect();
    let edits = param_edits(machine, &changes);
    let satisfied = outcome.corrections.iter().filter(|c| c.satisfied).count();
    let violated = policy::violated(machine, &outcome, options.penalty);
    let reasons = |lead: String| {
        if violated.is_empty() {
            lead
        } else {
            format!("{lead}: {}", violated.join("; "))
        }
    };
    let writable = outcome.writable();
    if writable == Writable::Nothing || edits.is_empty() {
        return Err(match outcome.status {
            Status::Unchanged if satisfied == inputs.len() => {
                "every correction already holds: nothing to change".into()
            }
            Status::Unchanged => reasons(format!(
                "changing nothing is the best repair (penalty {})",
                srtr_core::number::format_number(options.penalty)
            )),
            Status::Infeasible => reasons("no parameter values satisfy the corrections".into()),
            status => format!("the repair found nothing to change ({})", status.as_str()),
        });
    }
    let changes = outcome
        .changes
        .iter()
        .map(|c| {
            format!(
                "{} {} → {}",
                machine.param(c.param).name,
                srtr_core::number::format_number(c.old),
                srtr_core::number::format_number(c.new)
            )
        })
        .collect::<Vec<_>>()
        .join(", ");
    let best = if writable == Writable::Incumbent {
        "; the best found before the timeout, not proven optimal"
    } else {
        ""
    };
    let summary = reasons(format!(
        "{changes}; {satisfied} of {} corrections hold{best}",
        inputs.len()
    ));
    let text = Text {
        text: &doc.text,
        index: &doc.index,
    };
    let edits = edits.iter().map(|e| text.edit(e)).collect();
    Ok((workspace_edit(doc.uri.clone(), edits), summary))
}

#[cfg(test)]
mod tests {
    use std::path::Path;
    use std::sync::Arc;

    use super::*;
    use crate::document::Document;
    use crate::world::ProjectEntry;

    fn fig3() -> MachineSnapshot {
        let root = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../samples/fig3")
            .canonicalize()
            .expect("the sample exists");
        let path = root.join("attacker.rsm");
        let text = std::fs::read_to_string(&path).expect("reads");
        let uri = Uri::from_file_path(&path).expect("a file URI");
        MachineSnapshot {
            doc: Arc::new(Document::open(uri, Some("rsm"), 1, text)),
            project: Some(Arc::new(ProjectEntry::load(
                &root.join("srtr.toml"),
                None,
                None,
            ))),
            selection: None,
            editor_repair: Default::default(),
            moment: Default::default(),
        }
    }

    #[test]
    fn the_repair_changes_maxdist_and_stops_when_cancelled() {
        let snapshot = fig3();
        let (edit, summary) = repair_edit(&snapshot, None).expect("repairs");
        assert!(summary.starts_with("maxDist 80 → 80.0"), "{summary}");
        assert_eq!(
            edit.changes.expect("changes").values().next().map(Vec::len),
            Some(1)
        );
        let cancelled = AtomicBool::new(true);
        assert_eq!(
            repair_edit(&snapshot, Some(&cancelled)).expect_err("cancelled"),
            "the repair was cancelled"
        );
    }
}
