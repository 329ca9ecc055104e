//! The paper's experiments (section 5): Table 2 (baseline versus repaired
//! success rates on held-out scenarios), Table 1 (SRTR versus exhaustive
//! grid search), Figure 7 (success and solver time against the number of
//! corrections) and Figure 8 (attacker success over initial ball positions).
//!
//! Every experiment follows the paper's loop: run the baseline parameters in
//! the test world on training scenarios, let the [`crate::oracle`] find
//! corrections in the failed runs, repair with srtr-core, and measure the
//! parameters on test scenarios the corrections never saw. Training and test
//! scenarios come from disjoint streams of one seed. Episodes run in
//! parallel (rayon); results are plain data that the binary prints.

use std::collections::HashMap;
use std::sync::Mutex;
use std::time::Instant;

use rayon::prelude::*;
use serde::Serialize;
use srtr_core::repair::Options;

use crate::attacker::Attacker;
use crate::deflector::Deflector;
use crate::docker::Docker;
use crate::oracle;
use crate::progress::Progress;
use crate::repair::{self, Correction};
use crate::rng::Rng;
use crate::runner::{Behavior, Gap, Runner, SimError};

/// The three machines.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum MachineKind {
    Attacker,
    Deflector,
    Docker,
}

impl MachineKind {
    pub const ALL: [MachineKind; 3] = [
        MachineKind::Attacker,
        MachineKind::Deflector,
        MachineKind::Docker,
    ];

    pub fn name(self) -> &'static str {
        match self {
            MachineKind::Attacker => "attacker",
            MachineKind::Deflector => "deflector",
            MachineKind::Docker => "docker",
        }
    }

    /// The sample's `srtr.toml`, for its repair settings.
    pub fn project(self) -> &'static str {
        match self {
            MachineKind::Attacker => include_str!("../../attacker/srtr.toml"),
            MachineKind::Deflector => include_str!("../../deflector/srtr.toml"),
            MachineKind::Docker => include_str!("../../docker/srtr.toml"),
        }
    }

    /// Corrections the paper used (Table 2).
    pub fn paper_corrections(self) -> usize {
        match self {
            MachineKind::Attacker => 2,
            MachineKind::Deflector | MachineKind::Docker => 3,
        }
    }

    /// Table 2 of the paper: baseline and SRTR success rates.
    pub fn paper_rates(self) -> (f64, f64) {
        match self {
            MachineKind::Attacker => (0.42, 0.89),
            MachineKind::Deflector => (0.01, 0.80),
            MachineKind::Docker => (0.0, 1.0),
        }
    }

    pub fn options(self) -> Result<Options, SimError> {
        repair::options_from_project(self.name(), self.project())
    }
}

impl std::str::FromStr for MachineKind {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        MachineKind::ALL
            .into_iter()
            .find(|m| m.name() == s)
            .ok_or_else(|| format!("expected `attacker`, `deflector` or `docker`, found `{s}`"))
    }
}

/// Scenario streams: training and test scenarios never overlap.
const TRAIN_STREAM: u64 = 1 << 40;
const TEST_STREAM: u64 = 2 << 40;

pub fn train_scenario<B: Behavior>(behavior: &B, seed: u64, i: usize) -> B::Scenario {
    behavior.scenario(&mut Rng::derive(seed, TRAIN_STREAM + i as u64))
}

pub fn test_scenarios<B: Behavior>(behavior: &B, seed: u64, n: usize) -> Vec<B::Scenario> {
    (0..n)
        .map(|i| behavior.scenario(&mut Rng::derive(seed, TEST_STREAM + i as u64)))
        .collect()
}

/// Corrections from the first failed training scenarios in which the oracle
/// finds one, at most `wanted`, looking at no more than `pool` scenarios.
/// Each correction's trace is named `train<i>` after its scenario.
pub fn collect_corrections<B: Behavior>(
    runner: &Runner<B>,
    params: &[f64],
    seed: u64,
    wanted: usize,
    pool: usize,
    options: &Options,
    progress: Progress,
) -> Result<(Vec<(usize, Correction)>, f64), SimError> {
    let bar = progress.bar(
        wanted as u64,
        &format!("{}: corrections", runner.behavior.name()),
    );
    let started = Instant::now();
    let mut found = Vec::new();
    // Batches of scenarios in parallel, kept in scenario order.
    let batch = rayon::current_num_threads().max(1) * 2;
    let mut next = 0;
    while found.len() < wanted && next < pool {
        let end = (next + batch).min(pool);
        let results = (next..end)
            .into_par_iter()
            .map(|i| {
                let scenario = train_scenario(&runner.behavior, seed, i);
                oracle::find(runner, params, &scenario, Gap::Test, options).map(|f| (i, f))
            })
            .collect::<Result<Vec<_>, _>>()?;
        for (i, f) in results {
            if let Some(f) = f
                && found.len() < wanted
            {
                bar.inc(1);
                found.push((
                    i,
                    Correction {
                        trace: format!("train{i}"),
                        found: f,
                    },
                ));
            }
        }
        next = end;
    }
    bar.finish_and_clear();
    Ok((found, started.elapsed().as_secs_f64() * 1000.0))
}

/// One machine's row of Table 2.
#[derive(Clone, Debug, Serialize)]
pub struct Table2Row {
    pub machine: MachineKind,
    pub params: usize,
    /// Success rates in [0, 1] on the held-out test scenarios.
    pub baseline: f64,
    pub repaired: f64,
    pub corrections: usize,
    pub scenarios: usize,
    /// The baseline in the world it was tuned in, on the same scenarios.
    pub baseline_tuning_world: f64,
    pub changes: Vec<ParamChange>,
    pub status: String,
    pub solve_ms: f64,
    pub oracle_ms: f64,
    pub paper: PaperRow,
}

#[derive(Clone, Debug, Serialize)]
pub struct ParamChange {
    pub param: String,
    pub old: f64,
    pub new: f64,
}

#[derive(Clone, Debug, Serialize)]
pub struct PaperRow {
    pub baseline: f64,
    pub repaired: f64,
    pub corrections: usize,
}

/// The sizes of a Table 2 run.
#[derive(Clone, Copy, Debug)]
pub struct Table2Config {
    pub seed: u64,
    pub scenarios: usize,
    /// How many training scenarios the oracle may look at.
    pub pool: usize,
    /// Corrections per machine; `None` takes the paper's.
    pub corrections: Option<usize>,
}

impl Table2Config {
    pub fn quick(seed: u64) -> Table2Config {
        Table2Config {
            seed,
            scenarios: 100,
            pool: 40,
            corrections: None,
        }
    }

    pub fn full(seed: u64) -> Table2Config {
        Table2Config {
            seed,
            scenarios: 5000,
            pool: 200,
            corrections: None,
        }
    }
}

pub fn table2(
    machines: &[MachineKind],
    config: &Table2Config,
    progress: Progress,
) -> Result<Vec<Table2Row>, SimError> {
    machines
        .iter()
        .map(|&m| match m {
            MachineKind::Attacker => table2_row(m, Runner::new(Attacker)?, config, progress),
            MachineKind::Deflector => table2_row(m, Runner::new(Deflector)?, config, progress),
            MachineKind::Docker => table2_row(m, Runner::new(Docker)?, config, progress),
        })
        .collect()
}

/// What SRTR makes of the baseline: corrections, then the repair.
#[derive(Debug)]
pub struct Repaired {
    pub corrections: Vec<(usize, Correction)>,
    pub repair: srtr_core::repair::Repair,
    pub oracle_ms: f64,
}

pub fn repair_baseline<B: Behavior>(
    kind: MachineKind,
    runner: &Runner<B>,
    seed: u64,
    wanted: usize,
    pool: usize,
    progress: Progress,
) -> Result<Repaired, SimError> {
    let options = kind.options()?;
    let baseline = runner.baseline();
    let (corrections, oracle_ms) =
        collect_corrections(runner, &baseline, seed, wanted, pool, &options, progress)?;
    let just: Vec<Correction> = corrections.iter().map(|(_, c)| c.clone()).collect();
    let repair = repair::repair(runner, &baseline, &just, &options)?;
    Ok(Repaired {
        corrections,
        repair,
        oracle_ms,
    })
}

fn table2_row<B: Behavior>(
    kind: MachineKind,
    runner: Runner<B>,
    config: &Table2Config,
    progress: Progress,
) -> Result<Table2Row, SimError> {
    let wanted = config.corrections.unwrap_or(kind.paper_corrections());
    let repaired = repair_baseline(kind, &runner, config.seed, wanted, config.pool, progress)?;
    let tests = test_scenarios(&runner.behavior, config.seed, config.scenarios);
    let baseline = runner.baseline();
    let bar = progress.bar(
        3 * tests.len() as u64,
        &format!("{}: test runs", kind.name()),
    );
    let rate = |params: &[f64], gap| rate_with_bar(&runner, params, &tests, gap, &bar);
    let row = Table2Row {
        machine: kind,
        params: runner.machine.params.len(),
        baseline: rate(&baseline, Gap::Test)?,
        repaired: rate(&repaired.repair.values, Gap::Test)?,
        corrections: repaired.corrections.len(),
        scenarios: tests.len(),
        baseline_tuning_world: rate(&baseline, Gap::Tuning)?,
        changes: changes(&runner, &repaired.repair),
        status: repaired.repair.status.as_str().to_owned(),
        solve_ms: repaired.repair.solve_ms,
        oracle_ms: repaired.oracle_ms,
        paper: {
            let (b, r) = kind.paper_rates();
            PaperRow {
                baseline: b,
                repaired: r,
                corrections: kind.paper_corrections(),
            }
        },
    };
    bar.finish_and_clear();
    Ok(row)
}

pub fn changes<B: Behavior>(
    runner: &Runner<B>,
    repair: &srtr_core::repair::Repair,
) -> Vec<ParamChange> {
    repair
        .changes
        .iter()
        .map(|c| ParamChange {
            param: runner.machine.param(c.param).name.clone(),
            old: c.old,
            new: c.new,
        })
        .collect()
}

/// [`Runner::success_rate`], advancing `bar` once per episode.
pub fn rate_with_bar<B: Behavior>(
    runner: &Runner<B>,
    params: &[f64],
    scenarios: &[B::Scenario],
    gap: Gap,
    bar: &indicatif::ProgressBar,
) -> Result<f64, SimError> {
    if scenarios.is_empty() {
        return Ok(0.0);
    }
    let successes = scenarios
        .par_iter()
        .map(|s| {
            let episode = runner.run(params, s, gap, crate::runner::Record::default());
            bar.inc(1);
            episode.map(|e| e.success() as usize)
        })
        .try_reduce(|| 0, |a, b| Ok(a + b))?;
    Ok(successes as f64 / scenarios.len() as f64)
}

/// Success rates by parameter vector, so that repairs that land on the
/// same values are measured once.
#[derive(Debug, Default)]
pub struct RateCache {
    rates: Mutex<HashMap<Vec<u64>, f64>>,
}

impl RateCache {
    pub fn get_or_measure(
        &self,
        params: &[f64],
        measure: impl FnOnce() -> Result<f64, SimError>,
    ) -> Result<f64, SimError> {
        let key: Vec<u64> = params.iter().map(|p| p.to_bits()).collect();
        if let Some(rate) = self.rates.lock().ok().and_then(|r| r.get(&key).copied()) {
            return Ok(rate);
        }
        let rate = measure()?;
        if let Ok(mut rates) = self.rates.lock() {
            rates.insert(key, rate);
        }
        Ok(rate)
    }
}
