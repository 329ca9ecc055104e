//! `srtr.selectTimestep`: the selection checked against the project, and
//! what it is now, for the client's status bar.

use serde_json::{Value, json};
use tower_lsp_server::jsonrpc;

use srtr_core::project::At;

use crate::world::{MachineSnapshot, Selection};

/// Checks a selection against the project of `snapshot`.
pub fn check(snapshot: &MachineSnapshot, selection: &Selection) -> jsonrpc::Result<()> {
    let session = snapshot.session().ok_or_else(|| {
        jsonrpc::Error::invalid_params("no project with traces names this machine")
    })?;
    if !session.trace_names().any(|n| n == selection.trace) {
        let names: Vec<String> = session.trace_names().map(|n| format!("`{n}`")).collect();
        return Err(jsonrpc::Error::invalid_params(format!(
            "the project has no trace `{}` (traces: {})",
            selection.trace,
            if names.is_empty() {
                "none".into()
            } else {
                names.join(", ")
            }
        )));
    }
    match session.element(&selection.trace, selection.t) {
        Ok(Some(_)) => Ok(()),
        Ok(None) => Err(jsonrpc::Error::invalid_params(format!(
            "trace `{}` has no element at t={}{}",
            selection.trace,
            selection.t,
            session
                .t_range(&selection.trace)
                .map(|(a, b)| format!(" (it runs from t={a} to t={b})"))
                .unwrap_or_default()
        ))),
        Err(error) => Err(jsonrpc::Error::invalid_params(error.to_string())),
    }
}

/// The timestep that `seconds` since the recording's first message names
/// in `trace`: the last tick at or before it (SPEC §5.1).
pub fn at_time(snapshot: &MachineSnapshot, trace: &str, seconds: f64) -> jsonrpc::Result<u64> {
    let session = snapshot.session().ok_or_else(|| {
        jsonrpc::Error::invalid_params("no project with traces names this machine")
    })?;
    session
        .timestep(trace, At::Time(seconds), &format!("time {seconds}"))
        .map_err(|error| jsonrpc::Error::invalid_params(error.to_string()))
}

/// What the selection is now, for the client's status bar.
pub fn status(snapshot: &MachineSnapshot) -> Value {
    let selection = snapshot.selection();
    let summary = snapshot.summary();
    json!({
        "trace": selection.as_ref().map(|s| s.trace.clone()),
        "t": selection.as_ref().map(|s| s.t),
        // The state the trace records, whether or not the machine has errors.
        "state": selection
            .as_ref()
            .and_then(|s| snapshot.session()?.element(&s.trace, s.t).ok().flatten())
            .map(|e| e.state),
        "summary": summary,
    })
}
