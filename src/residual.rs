//! `srtr residual PATH --trace [NAME=]FILE --at T`: the transition function
//! partially evaluated at one timestep.

use std::io::Write;
use std::path::Path;

use serde::Serialize;
use srtr_core::project::At;
use srtr_core::repairability;
use srtr_core::residual;
use srtr_core::session::TraceSpec;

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
    at: At,
    format: Format,
    color: ColorMode,
) -> Outcome {
    let at_text = match at {
        At::Timestep(t) => t.to_string(),
        At::Time(seconds) => format!("{seconds}s"),
    };
    let mut opened = match load::open(path, &[], &[]) {
        Ok(opened) => opened,
        Err(error) => return load::report(&error, color),
    };
    let name = match trace {
        Some(spec) => opened.session.add_trace(spec),
        None => opened.session.default_trace("pick one with `--trace NAME`"),
    };
    let name = match name {
        Ok(name) => name,
        Err(error) => return load::report(&error, color),
    };
    let at = match opened.timestep(&name, at, &format!("--at {at_text}")) {
        Ok(t) => t,
        Err(error) => return load::report(&error, color),
    };
    let env = match opened.env(&name, at) {
        Ok(env) => env,
        Err(error) => return load::report(&error, color),
    };
    let Ok(machine) = opened.machine() else {
        return Outcome::Failed;
    };
    let analysis = repairability::analyze(machine);
    let values = machine.param_values();
    let result = residual::residual(machine, &values, &|id| analysis.is_repairable(id), &env);
    let residual = match result {
        Ok(r) => r,
        Err(error) => return load::report(&opened.element_error(&name, at, error), color),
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
