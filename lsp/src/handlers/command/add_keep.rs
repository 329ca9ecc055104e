//! `srtr.addKeep`: the edit of `srtr.toml` keeping what a stretch of a
//! trace did (SPEC §4.2, `[[keep]]`): the trace named, else the selected
//! timestep's, from `from` to `to` (its ends when absent).

use srtr_core::project_edit::with_keep;
use tower_lsp_server::jsonrpc;
use tower_lsp_server::ls_types::WorkspaceEdit;

use super::project_file_edit;
use crate::world::MachineSnapshot;

/// The stretch of a trace to keep, as the command names it.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Stretch {
    pub trace: Option<String>,
    pub from: Option<u64>,
    pub to: Option<u64>,
}

/// The edit of `srtr.toml` adding a `[[keep]]` of `stretch`. A trace the
/// project does not have, or a stretch outside the trace's timesteps, is
/// refused with what it has; a stretch already kept leaves the file as it
/// is (an empty edit).
pub fn edit(snapshot: &MachineSnapshot, stretch: &Stretch) -> jsonrpc::Result<WorkspaceEdit> {
    let project = snapshot
        .project
        .as_ref()
        .ok_or_else(|| jsonrpc::Error::invalid_params("no project names this machine"))?;
    let trace = match (&stretch.trace, snapshot.selection()) {
        (Some(trace), _) => trace.clone(),
        (None, Some(selection)) => selection.trace,
        (None, None) => {
            return Err(jsonrpc::Error::invalid_params(
                "say which trace to keep: pass `trace`, or select a timestep",
            ));
        }
    };
    // Checked against the loaded project when there is one; a project with
    // errors is still edited as text, as a correction is.
    if let Some(session) = snapshot.session() {
        if !session.trace_names().any(|name| name == trace) {
            let names: Vec<String> = session.trace_names().map(|n| format!("`{n}`")).collect();
            return Err(jsonrpc::Error::invalid_params(format!(
                "`{trace}` is not a trace of the project; expected one of {}",
                names.join(", ")
            )));
        }
        if let Some((first, last)) = session.t_range(&trace) {
            let (from, to) = (stretch.from.unwrap_or(first), stretch.to.unwrap_or(last));
            if from > last || to < first {
                return Err(jsonrpc::Error::invalid_params(format!(
                    "trace `{trace}` runs from t={first} to t={last}; the stretch t={from}..={to} is outside it"
                )));
            }
        }
    }
    let new = with_keep(&project.source, &trace, stretch.from, stretch.to)
        .map_err(|e| jsonrpc::Error::invalid_params(e.0))?;
    project_file_edit(project, &new)
}
