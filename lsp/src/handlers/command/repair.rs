//! `srtr.repair`, and the code action "Repair parameters": the repair of a
//! machine from its project's corrections as an edit of its constants, with
//! the one-line report both show.

use std::sync::atomic::{AtomicBool, Ordering};

use srtr_core::edit::param_edits;
use srtr_core::repair::{self, Options, Repair, Status, Writable, policy};
use tower_lsp_server::ls_types::{Uri, WorkspaceEdit};

use crate::position::LineIndex;
use crate::to_proto::{Text, workspace_edit};
use crate::world::MachineSnapshot;

/// The repair of the snapshot's machine from its project's corrections,
/// with the options it ran with. Blocking (it runs the solver); stops
/// early when `cancel` is set.
pub fn solve(
    snapshot: &MachineSnapshot,
    cancel: Option<&AtomicBool>,
) -> Result<(Repair, Options), String> {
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
    Ok((outcome, options))
}

/// Runs the repair on the snapshot: the edit of the changed constants and a
/// one-line report. Blocking (it runs the solver); stops early when
/// `cancel` is set.
pub fn edit(
    snapshot: &MachineSnapshot,
    cancel: Option<&AtomicBool>,
) -> Result<(WorkspaceEdit, String), String> {
    let doc = &snapshot.doc;
    let (outcome, options) = solve(snapshot, cancel)?;
    let (machine, _) = snapshot
        .runnable()
        .ok_or("the machine has errors; fix them first")?;
    let new_values: Vec<_> = outcome.changes.iter().map(|c| (c.param, c.new)).collect();
    let edits = param_edits(machine, &new_values);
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
            Status::Unchanged if satisfied == outcome.corrections.len() => {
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
        // `optimality` leads with a comma.
        format!(
            "; the best found before the timeout{}",
            policy::optimality(&outcome)
        )
    } else {
        String::new()
    };
    let summary = reasons(format!(
        "{changes}; {satisfied} of {} corrections hold{best}",
        outcome.corrections.len()
    ));
    let text = Text {
        text: &doc.text,
        index: &doc.index,
    };
    let edits = edits.iter().map(|e| text.edit(e)).collect();
    let mut edit = workspace_edit(doc.uri.clone(), edits);
    // The deployed parameters file, in the same edit (SPEC §6.1): the
    // values the robot loads stay those of the machine.
    if let (Some(deploy), Some(project)) = (
        snapshot.deploy(),
        snapshot.session().and_then(|s| s.project()),
    ) {
        let binding = srtr_core::deploy::bind(project, machine, &deploy.file)
            .map_err(|errors| deploy_error(&errors))?;
        let yaml_edits = binding
            .edits(&deploy.file, &new_values)
            .map_err(|error| deploy_error(&[error]))?;
        let yaml_uri = snapshot
            .deployed_doc
            .as_ref()
            .map(|d| d.uri.clone())
            .or_else(|| Uri::from_file_path(&deploy.file.path));
        if let (false, Some(uri), Some(map)) =
            (yaml_edits.is_empty(), yaml_uri, edit.changes.as_mut())
        {
            let index = LineIndex::new(&deploy.file.source);
            let yaml = Text {
                text: &deploy.file.source,
                index: &index,
            };
            map.insert(uri, yaml_edits.iter().map(|e| yaml.edit(e)).collect());
        }
    }
    Ok((edit, summary))
}

/// Why the deployed parameters cannot take the repair.
fn deploy_error(errors: &[srtr_core::deploy::DeployError]) -> String {
    let said: Vec<String> = errors.iter().map(|e| e.to_string()).collect();
    format!(
        "the repair cannot be written into the deployed parameters: {}",
        said.join("; ")
    )
}

#[cfg(test)]
mod tests {
    use std::path::Path;
    use std::sync::Arc;

    use tower_lsp_server::ls_types::Uri;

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
            deployed_doc: None,
            deploy: Default::default(),
        }
    }

    #[test]
    fn the_repair_changes_maxdist_and_stops_when_cancelled() {
        let snapshot = fig3();
        let (repaired, summary) = edit(&snapshot, None).expect("repairs");
        assert!(summary.starts_with("maxDist 80 → 80.0"), "{summary}");
        assert_eq!(
            repaired
                .changes
                .expect("changes")
                .values()
                .next()
                .map(Vec::len),
            Some(1)
        );
        let cancelled = AtomicBool::new(true);
        assert_eq!(
            edit(&snapshot, Some(&cancelled)).expect_err("cancelled"),
            "the repair was cancelled"
        );
    }
}
