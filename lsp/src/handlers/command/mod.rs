//! `workspace/executeCommand`: the arguments every command takes, and one
//! module per command computing its answer from a snapshot. Selecting a
//! timestep, repairing, adding a correction and keeping a stretch change the world or the
//! client's files; the server does that with what these compute.

use serde::Deserialize;
use serde_json::Value;
use tower_lsp_server::jsonrpc;
use tower_lsp_server::ls_types::{Uri, WorkspaceEdit};

use crate::handlers::formatting::minimal_edit_of;
use crate::position::LineIndex;
use crate::to_proto::workspace_edit;
use crate::world::ProjectEntry;

pub mod add_correction;
pub mod add_keep;
pub mod generate_code;
pub mod list_timesteps;
pub mod repair;
pub mod select_timestep;
pub mod show_residual;
pub mod state_graph;
pub mod timeline;

/// The argument object of every command (the first argument; a client may
/// also pass `[trace, t]` to `srtr.selectTimestep`).
#[derive(Clone, Debug, Default, Deserialize)]
pub struct Arguments {
    /// The machine document the command is about.
    pub uri: Option<Uri>,
    /// Or the project file.
    pub project: Option<std::path::PathBuf>,
    pub trace: Option<String>,
    pub t: Option<u64>,
    /// `srtr.selectTimestep`: instead of `t`, seconds since a ROS 2
    /// recording's first message (the last tick at or before them).
    pub time: Option<f64>,
    /// `srtr.addCorrection`: the state the machine should return there, or
    /// with `expectNot` the one it should not have returned.
    pub expect: Option<String>,
    #[serde(default, rename = "expectNot")]
    pub expect_not: bool,
    /// `srtr.addKeep`: the first and last timestep of the stretch to keep
    /// (inclusive; the trace's ends when absent).
    pub from: Option<u64>,
    pub to: Option<u64>,
    /// `srtr.timeline`: run the repair and show before and after it.
    #[serde(default)]
    pub repaired: bool,
}

pub fn arguments(args: &[Value]) -> jsonrpc::Result<Arguments> {
    match args {
        [] => Ok(Arguments::default()),
        [Value::String(trace), t] => Ok(Arguments {
            trace: Some(trace.clone()),
            t: t.as_u64(),
            ..Arguments::default()
        }),
        [object, ..] => serde_json::from_value(object.clone()).map_err(|e| {
            jsonrpc::Error::invalid_params(format!(
                "expected an argument object `{{uri, trace, t, expect}}`: {e}"
            ))
        }),
    }
}

/// The edit of the project file from the text it was read from (the
/// editor's, when it has it open) to `new`: the smallest replacement, so
/// the client's cursor and undo history stay where they were.
pub fn project_file_edit(project: &ProjectEntry, new: &str) -> jsonrpc::Result<WorkspaceEdit> {
    file_edit(&project.path, &project.source, new)
}

/// The edit of the file at `path` from `old`, the text it was read from,
/// to `new`: the smallest replacement.
pub fn file_edit(path: &std::path::Path, old: &str, new: &str) -> jsonrpc::Result<WorkspaceEdit> {
    let uri = Uri::from_file_path(path)
        .ok_or_else(|| jsonrpc::Error::invalid_params("the file has no file URI"))?;
    let index = LineIndex::new(old);
    let edit = minimal_edit_of(old, &index, new);
    Ok(workspace_edit(uri, vec![edit]))
}
