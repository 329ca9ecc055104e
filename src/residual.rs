//! `srtr residual PATH --trace [NAME=]FILE --at T`: the transition function
//! partially evaluated at one timestep.

use std::io::Write;
use std::path::Path;

use serde::Serialize;
use srtr_core::repairability;
use srtr_core::residual;
use srtr_core::workspace::{LoadError, TraceSpec};

use crate::{ColorMode, Format, Outcome, load};

#[derive(Serialize)]
struct JsonResidual {
    t: u64,
    state: String,
    residual: String,
    params: Vec<String>,
}

pub fn run(
    path: &Path,
    trace: Option<&TraceSpec>,
    at: u64,
    format: Format,
    color: ColorMode,
) -> Outcome {
    let traces: Vec<TraceSpec> = trace.into_iter().cloned().collect();
    let mut workspace = match load::open(path, &[], &[]) {
        Ok(w) => w,
        Err(error) => return load::report(&error, color),
    };
    let name = match traces.first() {
        Some(spec) => workspace.add_trace(spec),
        None if workspace.traces.len() > 1 => Err(LoadError::Usage(format!(
            "several traces ({}): pick one with `--trace NAME`",
            workspace
                .traces
                .iter()
                .map(|(n, _)| format!("`{n}`"))
                .collect::<Vec<_>>()
                .join(", ")
        ))),
        None => workspace.default_trace(),
    };
    let name = match name {
        Ok(name) => name,
        Err(error) => return load::report(&error, color),
    };
    let env = match workspace.env(&name, at) {
        Ok(env) => env,
        Err(error) => {
            let error = match error {
                LoadError::Usage(_) => missing_timestep(&workspace, &name, at),
                other => other,
            };
            return load::report(&error, color);
        }
    };
    let Ok(machine) = workspace.machine() else {
        return Outcome::Failed;
    };
    let analysis = repairability::analyze(machine);
    let values = machine.param_values();
    let result = residual::residual(machine, &values, &|id| analysis.is_repairable(id), &env);
    let residual = match result {
        Ok(r) => r,
        Err(error) => return load::report(&workspace.element_error(&name, at, error), color),
    };
    let text = residual.print(machine).to_string();
    let params: Vec<String> = residual
        .params()
        .iter()
        .map(|id| machine.param(*id).name.clone())
        .collect();
    let state = machine.state(residual.state).name.clone();
    let mut out = std::io::stdout().lock();
    let written = match format {
        Format::Json => serde_json::to_writer_pretty(
            &mut out,
            &JsonResidual {
                t: at,
                state,
                residual: text,
                params,
            },
        )
        .map_err(std::io::Error::from)
        .and_then(|()| writeln!(out)),
        Format::Human => (|| {
            let mut out = crate::render::Printable(&mut out);
            writeln!(
                out,
                "// residual of {} at {name} t={at} (state {state}); symbolic: {}",
                machine.name,
                if params.is_empty() {
                    "nothing".to_owned()
                } else {
                    params.join(", ")
                }
            )?;
            write!(out, "{text}")
        })(),
    };
    match written {
        Ok(()) => Outcome::Clean,
        Err(error) if error.kind() == std::io::ErrorKind::BrokenPipe => Outcome::Clean,
        Err(error) => {
            eprintln!("error: cannot write the residual: {error}");
            Outcome::Failed
        }
    }
}

fn missing_timestep(workspace: &srtr_core::workspace::Workspace, name: &str, at: u64) -> LoadError {
    let Some(trace) = workspace.trace(name) else {
        return LoadError::Usage(format!("no trace `{name}`"));
    };
    let (below, above) = trace.nearest(at);
    let nearest: Vec<String> = [below, above]
        .into_iter()
        .flatten()
        .map(|t| format!("t={t}"))
        .collect();
    LoadError::Usage(format!(
        "{}: no element at t={at} (the trace has {}{})",
        load::shown(trace.path()),
        trace.range_text(),
        if nearest.is_empty() {
            String::new()
        } else {
            format!("; nearest: {}", nearest.join(", "))
        }
    ))
}
