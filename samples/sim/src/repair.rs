//! From oracle corrections to repaired parameters: srtr-core's repair
//! (`repair::repair`), with the repair settings of the machine's own
//! `srtr.toml`.
//!
//! The repair sees exactly what `srtr repair` would see had the traces been
//! written to disk: for each correction, the trace element at its `t` bound
//! to the machine and the expected state. Parameters are repaired starting
//! from the values the corrections were recorded with, which this module
//! writes into a copy of the machine (core's repair starts from the values
//! in the machine it is given).

use srtr_core::machine::Machine;
use srtr_core::repair::{self, CorrectionInput, KeepInput, Options, Repair};

use crate::oracle::Found;
use crate::runner::{Behavior, Runner, SimError};

/// One correction with the name of the trace it came from.
#[derive(Clone, Debug)]
pub struct Correction {
    pub trace: String,
    pub found: Found,
}

impl Correction {
    pub fn input(&self) -> Result<CorrectionInput, SimError> {
        let step = self
            .found
            .steps
            .iter()
            .find(|s| s.t == self.found.t)
            .ok_or_else(|| SimError(format!("{}: no step at t={}", self.trace, self.found.t)))?;
        Ok(CorrectionInput {
            trace: self.trace.clone(),
            t: self.found.t,
            env: step.env.clone(),
            expected: self.found.expected.into(),
        })
    }
}

/// The repair settings in a sample's `srtr.toml` text (`[repair]`).
pub fn options_from_project(name: &str, text: &str) -> Result<Options, SimError> {
    let path = std::path::PathBuf::from(format!("samples/{name}/srtr.toml"));
    let project = srtr_core::project::parse(&path, text)
        .map_err(|e| SimError(format!("{name}'s srtr.toml: {e}")))?;
    Ok(project.repair.options())
}

/// Repairs `params` from `corrections`.
pub fn repair<B: Behavior>(
    runner: &Runner<B>,
    params: &[f64],
    corrections: &[Correction],
    options: &Options,
) -> Result<Repair, SimError> {
    repair_keeping(runner, params, corrections, &[], options)
}

/// A run that went right, kept whole (`[[keep]]`): every step of it.
#[derive(Clone, Debug)]
pub struct Kept {
    pub trace: String,
    pub steps: Vec<crate::runner::Step>,
}

/// Repairs `params` from `corrections`, keeping what the runs of `kept`
/// did (SPEC §4.2).
pub fn repair_keeping<B: Behavior>(
    runner: &Runner<B>,
    params: &[f64],
    corrections: &[Correction],
    kept: &[Kept],
    options: &Options,
) -> Result<Repair, SimError> {
    let machine = with_values(&runner.machine, params);
    let inputs = corrections
        .iter()
        .map(Correction::input)
        .collect::<Result<Vec<_>, _>>()?;
    let keeps: Vec<KeepInput> = kept
        .iter()
        .flat_map(|k| {
            k.steps.iter().map(|s| KeepInput {
                trace: k.trace.clone(),
                t: s.t,
                env: s.env.clone(),
            })
        })
        .collect();
    repair::repair_keeping(
        &machine,
        &runner.repairability,
        &inputs,
        &keeps,
        options,
        None,
    )
    .map_err(|e| SimError(format!("{} repair: {e}", runner.behavior.name())))
}

/// `machine` with its parameters at `values`.
pub fn with_values(machine: &Machine, values: &[f64]) -> Machine {
    let mut machine = machine.clone();
    for (param, value) in machine.params.iter_mut().zip(values) {
        param.value = *value;
    }
    machine
}
