//! `workspace/executeCommand`: the arguments every command takes, and one
//! module per command computing its answer from a snapshot. Selecting a
//! timestep, repairing and adding a correction change the world or the
//! client's files; the server does that with what these compute.

use serde::Deserialize;
use serde_json::Value;
use tower_lsp_server::jsonrpc;
use tower_lsp_server::ls_types::Uri;

pub mod add_correction;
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
    pub expect: Option<String>,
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
