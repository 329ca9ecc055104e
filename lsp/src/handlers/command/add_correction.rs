//! `srtr.addCorrection`: the edit of `srtr.toml` adding a correction at the
//! selected timestep.

use srtr_core::project_edit::with_correction;
use tower_lsp_server::jsonrpc;
use tower_lsp_server::ls_types::{Uri, WorkspaceEdit};

use crate::handlers::formatting::minimal_edit_of;
use crate::position::LineIndex;
use crate::to_proto::workspace_edit;
use crate::world::MachineSnapshot;

/// The edit of `srtr.toml` adding a correction at the selected timestep.
pub fn edit(snapshot: &MachineSnapshot, expect: &str) -> jsonrpc::Result<WorkspaceEdit> {
    let (machine, _) = snapshot
        .runnable()
        .ok_or_else(|| jsonrpc::Error::invalid_params("the machine has errors; fix them first"))?;
    if machine.state_named(expect).is_none() {
        let states: Vec<String> = machine
            .states
            .iter()
            .map(|s| format!("`{}`", s.name))
            .collect();
        return Err(jsonrpc::Error::invalid_params(format!(
            "`{expect}` is not a state of `{}`; expected one of {}",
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
    let new = with_correction(&project.source, &selection.trace, selection.t, expect)
        .map_err(|e| jsonrpc::Error::invalid_params(e.0))?;
    let uri = Uri::from_file_path(&project.path)
        .ok_or_else(|| jsonrpc::Error::invalid_params("the project file has no file URI"))?;
    let index = LineIndex::new(&project.source);
    let edit = minimal_edit_of(&project.source, &index, &new);
    Ok(workspace_edit(uri, vec![edit]))
}
