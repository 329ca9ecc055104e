//! `srtr params PATH`: each parameter with its value, bounds, repairability
//! and the reason.

use std::io::Write;
use std::path::Path;

use serde::Serialize;
use srtr_core::number::format_number;
use srtr_core::repairability::{self, Repairability};

use crate::{ColorMode, Outcome, load};

/// How `params` reports.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum ParamsFormat {
    /// Each parameter with its value, bounds and repairability.
    Human,
    /// `[{name, value, repairable, reason}]`.
    Json,
    /// A ROS 2 parameters file for the node of `[deploy]` (`/**` without
    /// one), under the names of `[deploy.names]`.
    Ros2,
}

#[derive(Serialize)]
struct JsonParam {
    name: String,
    value: f64,
    repairable: bool,
    reason: Option<String>,
}

pub fn run(path: &Path, format: ParamsFormat, color: ColorMode) -> Outcome {
    let opened = match load::open(path, &[], &[]) {
        Ok(opened) => opened,
        Err(error) => return load::report(&error, color),
    };
    let Ok(machine) = opened.machine() else {
        return Outcome::Failed;
    };
    let analysis = repairability::analyze(machine);
    let reason = |i: usize| match &analysis.params[i] {
        Repairability::Repairable => None,
        Repairability::Unrepairable(reason) => Some(reason.describe(machine, &opened.source)),
    };
    let mut out = std::io::stdout().lock();
    let written = match format {
        ParamsFormat::Ros2 => {
            let deploy = opened.session.project().and_then(|p| p.deploy.as_ref());
            let (node, names) = match deploy {
                Some(deploy) => (deploy.node.as_str(), deploy.names.as_slice()),
                None => ("/**", &[][..]),
            };
            let text = srtr_core::deploy::ros2_file(machine, node, names);
            writeln!(
                out,
                "# The parameters of {} ({}), as `srtr params --format ros2` prints them.",
                machine.name,
                load::shown(&opened.machine_path)
            )
            .and_then(|()| out.write_all(text.as_bytes()))
        }
        ParamsFormat::Json => {
            let params: Vec<JsonParam> = machine
                .params
                .iter()
                .enumerate()
                .map(|(i, p)| JsonParam {
                    name: p.name.clone(),
                    value: p.value,
                    repairable: analysis.params[i].is_repairable(),
                    reason: reason(i),
                })
                .collect();
            serde_json::to_writer_pretty(&mut out, &params)
                .map_err(std::io::Error::from)
                .and_then(|()| writeln!(out))
        }
        ParamsFormat::Human => (|| {
            let mut out = crate::render::Printable(&mut out);
            writeln!(
                out,
                "{} ({}): {} parameter{}",
                machine.name,
                load::shown(&opened.machine_path),
                machine.params.len(),
                if machine.params.len() == 1 { "" } else { "s" }
            )?;
            let width = machine
                .params
                .iter()
                .map(|p| p.name.len())
                .max()
                .unwrap_or(0);
            for (i, p) in machine.params.iter().enumerate() {
                let initializer = opened.source.get(p.value_span.range()).unwrap_or("");
                let mut value = format_number(p.value);
                if initializer.trim() != value {
                    value = format!("{value} (= {})", initializer.trim());
                }
                let bounds = p
                    .bounds
                    .map(|b| format!(" in [{}, {}]", format_number(b.lo), format_number(b.hi)))
                    .unwrap_or_default();
                let verdict = match reason(i) {
                    None => "repairable".to_owned(),
                    Some(reason) => format!("unrepairable: {reason}"),
                };
                writeln!(out, "  {:width$}  {value}{bounds}", p.name)?;
                writeln!(out, "  {:width$}  {verdict}", "")?;
            }
            if analysis.is_nonlinear() {
                writeln!(
                    out,
                    "note: repairable parameters meet in a product; repairs are nonlinear (see `srtr check`)"
                )?;
            }
            Ok(())
        })(),
    };
    match written {
        Ok(()) => Outcome::Clean,
        Err(error) if error.kind() == std::io::ErrorKind::BrokenPipe => Outcome::Clean,
        Err(error) => {
            eprintln!("error: cannot write the report: {error}");
            Outcome::Failed
        }
    }
}
