//! `srtr.addCorrection`: the edit of `srtr.toml` adding a correction at the
//! selected timestep, "should have been S" (`expect`) or "should not have
//! been S" (`expect_not`).

use srtr_core::project::corrections_file;
use srtr_core::project_edit::{Expectation, with_correction};
use tower_lsp_server::jsonrpc;
use tower_lsp_server::ls_types::WorkspaceEdit;

use super::{file_edit, project_file_edit};
use crate::world::MachineSnapshot;

/// The edit of `srtr.toml` adding a correction at the selected timestep:
/// the machine should return `state` there, or with `not` any other state.
pub fn edit(snapshot: &MachineSnapshot, state: &str, not: bool) -> jsonrpc::Result<WorkspaceEdit> {
    let (machine, _) = snapshot
        .runnable()
        .ok_or_else(|| jsonrpc::Error::invalid_params("the machine has errors; fix them first"))?;
    if machine.state_named(state).is_none() {
        let states: Vec<String> = machine
            .states
            .iter()
            .map(|s| format!("`{}`", s.name))
            .collect();
        return Err(jsonrpc::Error::invalid_params(format!(
            "`{state}` is not a state of `{}`; expected one of {}",
            machine.name,
            states.join(", ")
        )));
    }
    let project = snapshot
        .project
        .as_ref()
        .ok_or_else(|| jsonrpc::Error::invalid_params("no project names this machine"))?;
    let selection = snapshot
        .selection()
        .ok_or_else(|| jsonrpc::Error::invalid_params("no trace timestep is selected"))?;
    let expected = if not {
        Expectation::Not(state)
    } else {
        Expectation::State(state)
    };
    // Corrections kept in a file of JSON Lines get their line there.
    if let Some(file) = project.project().and_then(|p| p.corrections_file.as_ref()) {
        let (old, new) =
            corrections_file::with_correction(file, &selection.trace, selection.t, expected)
                .map_err(|e| jsonrpc::Error::invalid_params(e.0))?;
        return file_edit(&file.path, &old, &new);
    }
    let new = with_correction(&project.source, &selection.trace, selection.t, expected)
        .map_err(|e| jsonrpc::Error::invalid_params(e.0))?;
    project_file_edit(project, &new)
}
