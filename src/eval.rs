//! `srtr eval PATH --trace [NAME=]FILE|NAME [--set P=V]... [--from T] [--to T]`:
//! the machine run over a trace, one timestep at a time.
//!
//! The trace is walked through its reader, one element at a time, and each
//! result is written as soon as it is known, so a trace of any size runs in
//! constant memory. A timestep on which the machine fails (a run-time error,
//! or an element that does not fit the machine) is reported in place and
//! the walk goes on; the exit status is then 1.

use std::io::Write;
use std::path::Path;
use std::str::FromStr;

use serde::Serialize;
use srtr_core::eval::{self, EvalError};
use srtr_core::machine::Machine;
use srtr_core::project::At;
use srtr_core::session::{LoadError, TraceSpec};
use srtr_core::span::LineIndex;
use srtr_core::trace::{TraceElement, TraceError};

use crate::{ColorMode, Format, Outcome, load};

/// `--set PARAM=VALUE`: a parameter's value for this run only.
#[derive(Clone, Debug, PartialEq)]
pub struct ParamSetting {
    pub name: String,
    pub value: f64,
}

impl FromStr for ParamSetting {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let Some((name, value)) = s.split_once('=') else {
            return Err(format!("expected `PARAM=VALUE`, found `{s}`"));
        };
        let name = name.trim();
        if name.is_empty() {
            return Err(format!("expected `PARAM=VALUE`, found `{s}`"));
        }
        match value.trim().parse::<f64>() {
            Ok(x) if x.is_finite() => Ok(ParamSetting {
                name: name.to_owned(),
                value: x,
            }),
            _ => Err(format!(
                "expected a finite number for `{name}`, found `{}`",
                value.trim()
            )),
        }
    }
}

pub struct Args<'a> {
    pub path: &'a Path,
    pub trace: Option<&'a TraceSpec>,
    pub set: &'a [ParamSetting],
    pub from: Option<At>,
    pub to: Option<At>,
    pub format: Format,
    pub color: ColorMode,
}

/// One timestep's line of JSON.
#[derive(Serialize)]
#[serde(untagged)]
enum JsonStep<'a> {
    Next {
        t: u64,
        state: &'a str,
        next: &'a str,
    },
    Error {
        t: u64,
        state: &'a str,
        error: String,
    },
}

pub fn run(args: &Args<'_>) -> Outcome {
    let mut opened = match load::open(args.path, &[], &[]) {
        Ok(opened) => opened,
        Err(error) => return load::report(&error, args.color),
    };
    let name = match args.trace {
        Some(spec) => opened.session.add_trace(spec),
        None => opened.session.default_trace("pick one with `--trace NAME`"),
    };
    let name = match name {
        Ok(name) => name,
        Err(error) => return load::report(&error, args.color),
    };
    let resolve = |at: Option<At>, flag: &str| -> Result<Option<u64>, LoadError> {
        at.map(|at| {
            let written = match at {
                At::Timestep(t) => t.to_string(),
                At::Time(seconds) => format!("{seconds}s"),
            };
            opened.timestep(&name, at, &format!("{flag} {written}"))
        })
        .transpose()
    };
    let (from, to) = match (resolve(args.from, "--from"), resolve(args.to, "--to")) {
        (Ok(from), Ok(to)) => (from, to),
        (Err(error), _) | (_, Err(error)) => return load::report(&error, args.color),
    };
    if let (Some(from), Some(to)) = (from, to)
        && from > to
    {
        let message = format!("`--from {from}` is after `--to {to}`: no timestep between them");
        return load::report(&LoadError::Usage(message), args.color);
    }
    let Ok(machine) = opened.machine() else {
        return Outcome::Failed;
    };
    let params = match param_values(machine, args.set) {
        Ok(params) => params,
        Err(message) => return load::report(&LoadError::Usage(message), args.color),
    };
    let machine_name = load::shown(&opened.machine_path);
    let lines = LineIndex::new(&opened.source);
    let place = |error: &EvalError| {
        let at = lines.line_col(&opened.source, error.span.start);
        format!("{error} at {machine_name}:{}:{}", at.line, at.column)
    };

    let mut out = std::io::BufWriter::new(std::io::stdout().lock());
    let mut failed = 0usize;
    let mut written = 0usize;
    // Output errors end the walk: a closed pipe is not a failure of the
    // machine, and nothing more can be said on a broken stdout.
    let mut output_error: Option<std::io::Error> = None;
    let mut visit = |element: &TraceElement| -> Result<(), TraceError> {
        if from.is_some_and(|from| element.t < from) || to.is_some_and(|to| element.t > to) {
            return Ok(());
        }
        let result = eval::step(machine, &params, element);
        if result.is_err() {
            failed += 1;
        }
        let line = match (args.format, &result) {
            (Format::Json, Ok(next)) => json_line(&JsonStep::Next {
                t: element.t,
                state: &element.state,
                next: &machine.state(*next).name,
            }),
            (Format::Json, Err(error)) => json_line(&JsonStep::Error {
                t: element.t,
                state: &element.state,
                error: place(error),
            }),
            (Format::Human, Ok(next)) => format!(
                "t={} {} -> {}",
                element.t,
                element.state,
                machine.state(*next).name
            ),
            (Format::Human, Err(error)) => {
                format!("t={} {} error: {}", element.t, element.state, place(error))
            }
        };
        let separator = match (args.format, written) {
            (Format::Json, 0) => "[\n  ",
            (Format::Json, _) => ",\n  ",
            (Format::Human, _) => "",
        };
        let line = match args.format {
            Format::Human => crate::render::printable(&line).into_owned(),
            Format::Json => line,
        };
        let result = write!(out, "{separator}{line}").and_then(|()| {
            if args.format == Format::Human {
                writeln!(out)
            } else {
                Ok(())
            }
        });
        written += 1;
        match result {
            Ok(()) => Ok(()),
            Err(error) => {
                output_error = Some(error);
                Err(stop_walk())
            }
        }
    };
    let walked = opened.session.walk(&name, &mut visit);
    if let Some(error) = output_error {
        return output_failure(&error);
    }
    if let Err(error) = walked {
        let _ = out.flush();
        return load::report(&LoadError::Trace(error), args.color);
    }
    let closed = match (args.format, written) {
        (Format::Json, 0) => writeln!(out, "[]"),
        (Format::Json, _) => writeln!(out, "\n]"),
        (Format::Human, _) => Ok(()),
    };
    if let Err(error) = closed.and_then(|()| out.flush()) {
        return output_failure(&error);
    }
    if written == 0 && args.format == Format::Human {
        eprintln!(
            "note: trace `{name}` has no timestep{}",
            match (from, to) {
                (None, None) => String::new(),
                (from, to) => format!(
                    " in {}..={}",
                    from.map(|t| t.to_string()).unwrap_or_default(),
                    to.map(|t| t.to_string()).unwrap_or_default()
                ),
            }
        );
    }
    if failed > 0 {
        if args.format == Format::Human {
            eprintln!(
                "error: the machine failed at {failed} of {written} timestep{}",
                if written == 1 { "" } else { "s" }
            );
        }
        Outcome::Findings
    } else {
        Outcome::Clean
    }
}

/// The machine's parameter values with the `--set` ones in place.
fn param_values(machine: &Machine, set: &[ParamSetting]) -> Result<Vec<f64>, String> {
    let mut values = machine.param_values();
    for setting in set {
        let Some(id) = machine.param_named(&setting.name) else {
            let known: Vec<String> = machine
                .params
                .iter()
                .map(|p| format!("`{}`", p.name))
                .collect();
            return Err(format!(
                "`--set {}=…`: machine {} has no parameter `{}` (it has {})",
                setting.name,
                machine.name,
                setting.name,
                if known.is_empty() {
                    "none".to_owned()
                } else {
                    known.join(", ")
                }
            ));
        };
        values[id.index()] = setting.value;
    }
    Ok(values)
}

fn json_line(step: &JsonStep<'_>) -> String {
    // Serialising plain strings and integers cannot fail.
    serde_json::to_string(step).unwrap_or_default()
}

/// What the visitor returns to end the walk early; never shown.
fn stop_walk() -> TraceError {
    TraceError {
        path: Default::default(),
        line: None,
        message: "output closed".to_owned(),
    }
}

fn output_failure(error: &std::io::Error) -> Outcome {
    if error.kind() == std::io::ErrorKind::BrokenPipe {
        return Outcome::Clean;
    }
    eprintln!("error: cannot write the results: {error}");
    Outcome::Failed
}
