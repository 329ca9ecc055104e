//! `srtr.repair`, and the code action "Repair parameters": the repair of a
//! machine from its project's corrections as an edit of its constants, with
//! the one-line report both show.

use std::sync::atomic::AtomicBool;

use srtr_core::deploy::DeployError;
use srtr_core::repair::{Options, Repair, Status, Writable, policy};
use srtr_core::view::{RepairPlan, RepairRefusal, RepairRequest};
use tower_lsp_server::ls_types::{Uri, WorkspaceEdit};

use crate::position::LineIndex;
use crate::to_proto::{Text, workspace_edit};
use crate::world::MachineSnapshot;

/// The repair plan of the snapshot's machine from its project's
/// corrections (core's `ProjectView::repair`). Blocking (it runs the
/// solver); stops early when `cancel` is set.
pub fn plan<'a>(
    snapshot: &'a MachineSnapshot,
    cancel: Option<&AtomicBool>,
) -> Result<RepairPlan<'a>, String> {
    if snapshot.runnable().is_none() {
        return Err(refused(RepairRefusal::MachineHasErrors));
    }
    let view = snapshot
        .view
        .as_ref()
        .ok_or("no project names this machine")?;
    let request = RepairRequest {
        settings: Default::default(),
        editor: snapshot.editor_repair,
    };
    view.repair(request, cancel).map_err(refused)
}

/// Why there is no plan, as the editor says it.
fn refused(refusal: RepairRefusal) -> String {
    match refusal {
        RepairRefusal::MachineHasErrors => "the machine has errors; fix them first".into(),
        RepairRefusal::ProjectHasErrors => "the project file has errors".into(),
        RepairRefusal::NoCorrections => "the project has no corrections to repair from".into(),
        RepairRefusal::Correction(failed) => {
            let (c, problem) = *failed;
            format!(
                "cannot evaluate the correction at {} t={}: {problem}",
                c.trace, c.t
            )
        }
        RepairRefusal::Keep(failed) => format!(
            "cannot evaluate the kept timesteps of `{}`{}: {}",
            failed.trace,
            failed.t.map(|t| format!(" at t={t}")).unwrap_or_default(),
            failed.problem
        ),
        RepairRefusal::Solver(error) => error.to_string(),
        RepairRefusal::Cancelled => "the repair was cancelled".into(),
    }
}

/// The repair of the snapshot's machine from its project's corrections,
/// with the options it ran with. Blocking (it runs the solver); stops
/// early when `cancel` is set.
pub fn solve(
    snapshot: &MachineSnapshot,
    cancel: Option<&AtomicBool>,
) -> Result<(Repair, Options), String> {
    let plan = plan(snapshot, cancel)?;
    Ok((plan.repair, plan.options))
}

/// Runs the repair on the snapshot: the edit of the changed constants (and
/// of the deployed parameters file, SPEC §6.1) and a one-line report.
/// Blocking (it runs the solver); stops early when `cancel` is set.
pub fn edit(
    snapshot: &MachineSnapshot,
    cancel: Option<&AtomicBool>,
) -> Result<(WorkspaceEdit, String), String> {
    let doc = &snapshot.doc;
    let plan = plan(snapshot, cancel)?;
    let (machine, _) = snapshot
        .runnable()
        .ok_or("the machine has errors; fix them first")?;
    let (outcome, options) = (&plan.repair, &plan.options);
    let satisfied = outcome.corrections.iter().filter(|c| c.satisfied).count();
    let violated = policy::violated(machine, outcome, options.penalty);
    let reasons = |lead: String| {
        if violated.is_empty() {
            lead
        } else {
            format!("{lead}: {}", violated.join("; "))
        }
    };
    let writable = outcome.writable();
    if writable == Writable::Nothing || plan.machine.edits.is_empty() {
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
            policy::optimality(outcome)
        )
    } else {
        String::new()
    };
    let summary = reasons(format!(
        "{changes}; {satisfied} of {} corrections hold{best}",
        outcome.corrections.len()
    ));
    // Every file of the plan in the one edit: the values the robot loads
    // (SPEC §6.1) stay those of the machine.
    let files = plan.write_order().map_err(deploy_error)?;
    let mut edit = workspace_edit(doc.uri.clone(), Vec::new());
    for file in files {
        let uri = if std::ptr::eq(file, &plan.machine) {
            Some(doc.uri.clone())
        } else {
            snapshot
                .deployed_doc
                .as_ref()
                .map(|d| d.uri.clone())
                .or_else(|| Uri::from_file_path(file.path))
        };
        let (Some(uri), Some(map)) = (uri, edit.changes.as_mut()) else {
            continue;
        };
        let index = LineIndex::new(file.source);
        let text = Text {
            text: file.source,
            index: &index,
        };
        map.insert(uri, file.edits.iter().map(|e| text.edit(e)).collect());
    }
    // The files of [codegen] that exist, regenerated whole from the
    // repaired machine (SPEC §9). A plain edit cannot create a file: one
    // that does not exist yet stays `codegen-stale` until `srtr codegen`,
    // `srtr repair --write` or `srtr.generateCode` writes it.
    for generated in &plan.generated {
        let (Some(old), Some(uri), Some(map)) = (
            generated.old.as_deref(),
            Uri::from_file_path(&generated.path),
            edit.changes.as_mut(),
        ) else {
            continue;
        };
        let index = LineIndex::new(old);
        let text = Text {
            text: old,
            index: &index,
        };
        let whole = srtr_core::span::TextEdit {
            span: srtr_core::span::Span::new(0, old.len()),
            new_text: generated.new.clone(),
        };
        map.insert(uri, vec![text.edit(&whole)]);
    }
    Ok((edit, summary))
}

/// Why the deployed parameters cannot take the repair.
fn deploy_error(errors: &[DeployError]) -> String {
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
        snapshot_of(&root)
    }

    fn snapshot_of(root: &Path) -> MachineSnapshot {
        let path = root.join("attacker.rsm");
        let text = std::fs::read_to_string(&path).expect("reads");
        let uri = Uri::from_file_path(&path).expect("a file URI");
        MachineSnapshot::new(
            Arc::new(Document::open(uri, Some("rsm"), 1, text)),
            Some(Arc::new(ProjectEntry::load(
                &root.join("srtr.toml"),
                None,
                None,
                None,
            ))),
            None,
        )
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

    #[test]
    fn the_repair_regenerates_the_code_of_codegen_that_exists() {
        let sample = Path::new(env!("CARGO_MANIFEST_DIR")).join("../samples/fig3");
        let scratch = tempfile::tempdir().expect("scratch folder");
        let dir = scratch.path().to_path_buf();
        std::fs::create_dir_all(dir.join("traces")).expect("traces/");
        for file in ["attacker.rsm", "traces/run1.jsonl"] {
            std::fs::copy(sample.join(file), dir.join(file)).expect("copy");
        }
        let toml = std::fs::read_to_string(sample.join("srtr.toml")).expect("srtr.toml");
        std::fs::write(
            dir.join("srtr.toml"),
            format!("{toml}\n[codegen]\ncpp = \"attacker.hpp\"\npython = \"attacker.py\"\n"),
        )
        .expect("write srtr.toml");
        // The header exists (stale); the module does not.
        std::fs::write(dir.join("attacker.hpp"), "// old\n").expect("write the header");
        let dir = dir.canonicalize().expect("canonical");
        let snapshot = snapshot_of(&dir);
        let (repaired, _) = edit(&snapshot, None).expect("repairs");
        let changes = repaired.changes.expect("changes");
        let header = Uri::from_file_path(dir.join("attacker.hpp")).expect("a URI");
        let edits = changes.get(&header).expect("the header is regenerated");
        assert_eq!(edits.len(), 1);
        assert!(
            edits[0].new_text.contains("double maxDist = 80.0"),
            "{}",
            edits[0].new_text
        );
        assert!(
            edits[0]
                .new_text
                .starts_with("// Generated by `srtr codegen")
        );
        let module = Uri::from_file_path(dir.join("attacker.py")).expect("a URI");
        assert!(
            !changes.contains_key(&module),
            "a plain edit creates no file"
        );
        assert_eq!(changes.len(), 2, "the machine and the header");
    }
}
