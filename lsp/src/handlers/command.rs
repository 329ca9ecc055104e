//! `workspace/executeCommand`: the arguments of each command, and the
//! answers of the read-only ones (`srtr.listTimesteps`,
//! `srtr.showResidual`). Selecting a timestep, repairing and adding a
//! correction change state or the client's files; the server does those
//! with what these functions compute.

use serde::Deserialize;
use serde_json::{Value, json};
use srtr_core::project_edit::with_correction;
use tower_lsp_server::jsonrpc;
use tower_lsp_server::ls_types::{Uri, WorkspaceEdit};

use super::formatting::minimal_edit_of;
use crate::position::LineIndex;
use crate::world::{MachineSnapshot, Selection};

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

/// Checks a selection against the project of `snapshot`.
pub fn check_selection(snapshot: &MachineSnapshot, selection: &Selection) -> jsonrpc::Result<()> {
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

/// What the selection is now, for the client's status bar.
pub fn selection_status(snapshot: &MachineSnapshot) -> Value {
    let selection = snapshot.selection();
    let summary = match (snapshot.moment(), snapshot.runnable()) {
        (Some(moment), Some((machine, _))) => Some(moment.summary(machine)),
        _ => None,
    };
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

/// Traces whose every timestep is listed (with its recorded state).
const LIST_LIMIT: usize = 2000;

/// The traces, the corrections and the timesteps to pick from.
pub fn list_timesteps(snapshot: &MachineSnapshot) -> Value {
    let Some(session) = snapshot.session() else {
        return json!({ "traces": [], "corrections": [], "selected": null, "states": [] });
    };
    let states: Vec<String> = snapshot
        .runnable()
        .map(|(m, _)| m.states.iter().map(|s| s.name.clone()).collect())
        .unwrap_or_default();
    let traces: Vec<Value> = session
        .trace_names()
        .map(|name| {
            let range = session.t_range(name);
            let len = session.len(name);
            // The timesteps the trace holds, not every t in its range: a
            // sparse trace (nanosecond stamps as `t`) spans up to 2^64.
            let timesteps: Option<Vec<Value>> = (len <= LIST_LIMIT).then(|| {
                session
                    .timesteps(name)
                    .unwrap_or_default()
                    .into_iter()
                    .filter_map(|t| session.element(name, t).ok().flatten())
                    .map(|e| json!({ "t": e.t, "state": e.state }))
                    .collect()
            });
            json!({
                "name": name,
                "len": len,
                "first": range.map(|r| r.0),
                "last": range.map(|r| r.1),
                "timesteps": timesteps,
            })
        })
        .collect();
    let corrections: Vec<Value> = session
        .recorded_corrections()
        .iter()
        .map(|c| {
            let recorded = session.element(&c.trace, c.t).ok().flatten().map(|e| e.state);
            json!({ "trace": c.trace, "t": c.t, "expect": c.expect, "state": recorded, "note": c.note })
        })
        .collect();
    json!({
        "traces": traces,
        "corrections": corrections,
        "selected": snapshot.selection().map(|s| json!({ "trace": s.trace, "t": s.t })),
        "states": states,
    })
}

/// The residual at the selected timestep as an RSM document.
pub fn show_residual(snapshot: &MachineSnapshot) -> Value {
    let (Some((machine, _)), Some(moment)) = (snapshot.runnable(), snapshot.moment()) else {
        return json!({ "text": format!("// {}\n", snapshot.no_moment()), "summary": null });
    };
    let mut text = format!("// {}\n", moment.summary(machine));
    match &moment.residual {
        Some(Ok(residual)) => {
            text += "// The residual transition function: inputs, vars and unrepairable\n";
            text += "// parameters at their values here; repairable parameters symbolic.\n";
            text += &residual.print(machine).to_string();
        }
        Some(Err(error)) => text += &format!("// no residual: {error}\n"),
        None => {
            if let Some(error) = moment.error() {
                text += &format!("// the machine cannot be evaluated here: {error}\n");
            }
        }
    }
    json!({ "text": text, "summary": moment.summary(machine) })
}

/// The edit of `srtr.toml` adding a correction at the selected timestep.
pub fn add_correction(snapshot: &MachineSnapshot, expect: &str) -> jsonrpc::Result<WorkspaceEdit> {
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
    Ok(WorkspaceEdit {
        changes: Some(std::collections::HashMap::from([(
            uri,
            vec![minimal_edit_of(&project.source, &index, &new)],
        )])),
        document_changes: None,
        change_annotations: None,
    })
}
