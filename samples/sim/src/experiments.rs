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

use indicatif::ProgressBar;
use rayon::prelude::*;
use serde::Serialize;
use srtr_core::machine::ParamId;
use srtr_core::repair::{KeepWeight, Options, Placement};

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

/// The runs that went right with `params` among the first `examined`
/// training scenarios (those the oracle looked at), recorded whole, each
/// named `train<i>` after its scenario.
pub fn kept_runs<B: Behavior>(
    runner: &Runner<B>,
    params: &[f64],
    seed: u64,
    examined: usize,
) -> Result<Vec<repair::Kept>, SimError> {
    Ok((0..examined)
        .into_par_iter()
        .map(|i| {
            let scenario = train_scenario(&runner.behavior, seed, i);
            let record = crate::runner::Record {
                steps: true,
                worlds: false,
            };
            let episode = runner.run(params, &scenario, Gap::Test, record)?;
            Ok(episode.success().then(|| repair::Kept {
                trace: format!("train{i}"),
                steps: episode.steps,
            }))
        })
        .collect::<Result<Vec<_>, SimError>>()?
        .into_iter()
        .flatten()
        .collect())
}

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
    /// How many of them the repaired parameters satisfy (the repair may
    /// leave one violated when it costs more than the penalty H).
    pub satisfied: usize,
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
    /// Keep the training runs that went right (`[[keep]]`, SPEC §4.2).
    pub keep: bool,
}

impl Table2Config {
    pub fn quick(seed: u64) -> Table2Config {
        Table2Config {
            seed,
            scenarios: 100,
            pool: 40,
            corrections: None,
            keep: false,
        }
    }

    pub fn full(seed: u64) -> Table2Config {
        Table2Config {
            seed,
            scenarios: 5000,
            pool: 200,
            corrections: None,
            keep: false,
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
    let mut repaired = repair_baseline(kind, &runner, config.seed, wanted, config.pool, progress)?;
    if config.keep {
        let baseline = runner.baseline();
        let examined = repaired
            .corrections
            .iter()
            .map(|(i, _)| i + 1)
            .max()
            .unwrap_or(0);
        let kept = kept_runs(&runner, &baseline, config.seed, examined)?;
        let just: Vec<Correction> = repaired
            .corrections
            .iter()
            .map(|(_, c)| c.clone())
            .collect();
        repaired.repair =
            repair::repair_keeping(&runner, &baseline, &just, &kept, &kind.options()?)?;
    }
    let tests = test_scenarios(&runner.behavior, config.seed, config.scenarios);
    let baseline = runner.baseline();
    let bar = progress.bar(
        3 * tests.len() as u64,
        &format!("{}: test runs", kind.name()),
    );
    let rate = |params: &[f64], gap| success_rate(&runner, params, &tests, gap, &bar);
    let row = Table2Row {
        machine: kind,
        params: runner.machine.params.len(),
        baseline: rate(&baseline, Gap::Test)?,
        repaired: rate(&repaired.repair.values, Gap::Test)?,
        corrections: repaired.corrections.len(),
        satisfied: repaired
            .repair
            .corrections
            .iter()
            .filter(|c| c.satisfied)
            .count(),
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

/// The success rate of `params` on `scenarios` in `gap`'s world, the
/// episodes in parallel, advancing `bar` once per episode.
pub fn success_rate<B: Behavior>(
    runner: &Runner<B>,
    params: &[f64],
    scenarios: &[B::Scenario],
    gap: Gap,
    bar: &ProgressBar,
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

/// The sizes of a Figure 8 run.
#[derive(Clone, Copy, Debug)]
pub struct Fig8Config {
    pub seed: u64,
    /// Cell size (m) of the grid of initial ball positions.
    pub cell: f64,
    /// Initial velocity directions per position, evenly spread.
    pub angles: usize,
    /// The ball's initial speed (m/s).
    pub speed: f64,
}

impl Fig8Config {
    pub fn quick(seed: u64) -> Fig8Config {
        Fig8Config {
            seed,
            cell: 1.0,
            angles: 6,
            speed: 1.0,
        }
    }

    pub fn full(seed: u64) -> Fig8Config {
        Fig8Config {
            seed,
            cell: 0.5,
            angles: 12,
            speed: 1.0,
        }
    }
}

/// Figure 8: attacker success by initial ball position, before and after
/// the repair with the paper's two corrections.
#[derive(Clone, Debug, Serialize)]
pub struct Fig8 {
    pub cell: f64,
    pub angles: usize,
    pub speed: f64,
    /// (x, y, baseline success, repaired success) per cell.
    pub cells: Vec<(f64, f64, f64, f64)>,
    pub baseline: f64,
    pub repaired: f64,
    /// Where the ball started in the corrections' training scenarios.
    pub corrections: Vec<(f64, f64)>,
    pub changes: Vec<ParamChange>,
}

pub fn fig8(config: &Fig8Config, progress: Progress) -> Result<Fig8, SimError> {
    use crate::soccer::{FIELD_HALF_LENGTH, FIELD_HALF_WIDTH};
    let kind = MachineKind::Attacker;
    let runner = Runner::new(Attacker)?;
    let repaired = repair_baseline(
        kind,
        &runner,
        config.seed,
        kind.paper_corrections(),
        200,
        progress,
    )?;
    let marks = repaired
        .corrections
        .iter()
        .map(|(i, _)| {
            let s = train_scenario(&runner.behavior, config.seed, *i);
            (s.ball.x, s.ball.y)
        })
        .collect();
    let mut centres = Vec::new();
    let nx = (2.0 * FIELD_HALF_LENGTH / config.cell).floor() as usize;
    let ny = (2.0 * FIELD_HALF_WIDTH / config.cell).floor() as usize;
    for ix in 0..nx {
        for iy in 0..ny {
            let x = -FIELD_HALF_LENGTH + config.cell * (ix as f64 + 0.5);
            let y = -FIELD_HALF_WIDTH + config.cell * (iy as f64 + 0.5);
            // The robot stands at the centre spot.
            if (x * x + y * y).sqrt() > 0.3 {
                centres.push((x, y));
            }
        }
    }
    let bar = progress.bar(
        (2 * centres.len() * config.angles) as u64,
        "attacker: heat map runs",
    );
    let baseline = runner.baseline();
    let cells = centres
        .par_iter()
        .enumerate()
        .map(|(c, &(x, y))| {
            let scenarios: Vec<_> = (0..config.angles)
                .map(|a| {
                    let angle = std::f64::consts::TAU * a as f64 / config.angles as f64;
                    let noise = Rng::derive(config.seed, (c * config.angles + a) as u64).next_u64();
                    Attacker::scenario_at(nalgebra::Vector2::new(x, y), config.speed, angle, noise)
                })
                .collect();
            let count = |params: &[f64]| -> Result<f64, SimError> {
                let mut ok = 0;
                for s in &scenarios {
                    ok += runner
                        .run(params, s, Gap::Test, crate::runner::Record::default())?
                        .success() as usize;
                    bar.inc(1);
                }
                Ok(ok as f64 / scenarios.len() as f64)
            };
            Ok((x, y, count(&baseline)?, count(&repaired.repair.values)?))
        })
        .collect::<Result<Vec<_>, SimError>>()?;
    bar.finish_and_clear();
    let mean = |f: fn(&(f64, f64, f64, f64)) -> f64| {
        cells.iter().map(f).sum::<f64>() / cells.len().max(1) as f64
    };
    Ok(Fig8 {
        cell: config.cell,
        angles: config.angles,
        speed: config.speed,
        baseline: mean(|c| c.2),
        repaired: mean(|c| c.3),
        corrections: marks,
        changes: changes(&runner, &repaired.repair),
        cells,
    })
}

impl Fig8 {
    pub fn draw(&self, path: &std::path::Path) -> Result<(), SimError> {
        let before: Vec<_> = self.cells.iter().map(|c| (c.0, c.1, c.2)).collect();
        let after: Vec<_> = self.cells.iter().map(|c| (c.0, c.1, c.3)).collect();
        crate::plot::heat_maps(
            path,
            self.cell,
            &[
                crate::plot::HeatMap {
                    title: "(a) baseline parameters",
                    cells: &before,
                    marks: &[],
                },
                crate::plot::HeatMap {
                    title: "(b) SRTR-adjusted parameters",
                    cells: &after,
                    marks: &self.corrections,
                },
            ],
        )
    }
}

/// The sizes of a Figure 7 run.
#[derive(Clone, Debug)]
pub struct Fig7Config {
    pub seed: u64,
    /// The training set: one correction from each of this many failed runs.
    pub training: usize,
    /// The numbers of corrections to try.
    pub counts: Vec<usize>,
    /// Random subsets per number.
    pub subsets: usize,
    pub scenarios: usize,
    /// Keep the training runs that went right (`[[keep]]`, SPEC §4.2):
    /// every one of them, whatever the number of corrections.
    pub keep: bool,
    /// `keep_weight` and `placement` over the sample's `[repair]`.
    pub keep_weight: Option<KeepWeight>,
    pub placement: Option<Placement>,
    /// Instead of `keep_weight`: every kept timestep weighs `share · N / K`
    /// of a correction with N corrections and K kept timesteps (a family of
    /// rules for "auto" to be chosen from; "auto" is share 1).
    pub keep_share: Option<f64>,
    /// The ceiling: the best success rate on the same test scenarios of a
    /// grid of this many levels over Table 1's parameters.
    pub ceiling: Option<usize>,
    /// `penalty` and `cost` over the sample's `[repair]`.
    pub penalty: Option<f64>,
    pub cost: Option<srtr_core::repair::CostMode>,
    /// Instead of `penalty`: each correction weighs SHARE / N with N
    /// corrections (the corrections together weigh SHARE).
    pub penalty_share: Option<f64>,
    /// With `penalty_share`: each correction weighs SHARE / N^POWER.
    pub penalty_power: f64,
    /// Instead of `penalty`: each correction weighs K times the median,
    /// over the subset, of what satisfying it alone costs, over N.
    pub penalty_calibrated: Option<f64>,
    /// Subset `s` of every N is the first N of the same random order.
    pub nested: bool,
    /// With `nested`: the repair at each N starts from the values the
    /// repair at the previous N gave (the robot as deployed after the
    /// previous round), not from the baseline.
    pub rounds: bool,
}

impl Fig7Config {
    pub fn quick(seed: u64) -> Fig7Config {
        Fig7Config {
            seed,
            training: 40,
            counts: vec![1, 2, 4, 8, 16, 32, 40],
            subsets: 5,
            scenarios: 50,
            keep: false,
            keep_weight: None,
            placement: None,
            keep_share: None,
            ceiling: None,
            penalty: None,
            cost: None,
            penalty_share: None,
            penalty_power: 1.0,
            penalty_calibrated: None,
            nested: false,
            rounds: false,
        }
    }

    pub fn full(seed: u64) -> Fig7Config {
        Fig7Config {
            counts: (1..=40).collect(),
            subsets: 50,
            scenarios: 150,
            ..Fig7Config::quick(seed)
        }
    }
}

/// One trial of Figure 7.
#[derive(Clone, Debug, Serialize)]
pub struct Fig7Trial {
    pub corrections: usize,
    pub success: f64,
    pub solve_ms: f64,
    /// The repair's changes, `name: old -> new`.
    pub changes: Vec<String>,
    /// How many corrections it satisfied, and kept timesteps it changed.
    pub satisfied: usize,
    pub kept_changed: usize,
}

#[derive(Clone, Debug, Serialize)]
pub struct Fig7Summary {
    pub corrections: usize,
    pub success_mean: f64,
    /// The 99 % confidence interval of the mean (normal approximation).
    pub success_ci99: (f64, f64),
    pub solve_ms_mean: f64,
    pub solve_ms_ci99: (f64, f64),
}

#[derive(Clone, Debug, Serialize)]
pub struct Fig7 {
    pub training: usize,
    /// The training runs that went right and were kept, and their steps.
    pub kept_runs: usize,
    pub kept_steps: usize,
    pub keep_weight: String,
    pub placement: String,
    /// The grid's best success on the test scenarios, and its levels.
    pub ceiling: Option<(usize, f64)>,
    pub subsets: usize,
    pub scenarios: usize,
    pub baseline: f64,
    pub trials: Vec<Fig7Trial>,
    pub summary: Vec<Fig7Summary>,
}

fn mean_ci99(values: &[f64]) -> (f64, (f64, f64)) {
    let n = values.len().max(1) as f64;
    let mean = values.iter().sum::<f64>() / n;
    let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0).max(1.0);
    let half = 2.576 * (var / n).sqrt();
    (mean, (mean - half, mean + half))
}

pub fn fig7(config: &Fig7Config, progress: Progress) -> Result<Fig7, SimError> {
    let kind = MachineKind::Attacker;
    let runner = Runner::new(Attacker)?;
    let mut options = kind.options()?;
    if let Some(w) = config.keep_weight {
        options.keep_weight = w;
    }
    if let Some(p) = config.placement {
        options.placement = p;
    }
    if let Some(h) = config.penalty {
        options.penalty = h;
    }
    if let Some(c) = config.cost {
        options.cost = c;
    }
    let baseline = runner.baseline();
    let (training, _) = collect_corrections(
        &runner,
        &baseline,
        config.seed,
        config.training,
        config.training * 10,
        &options,
        progress,
    )?;
    let examined = training.iter().map(|(i, _)| i + 1).max().unwrap_or(0);
    let kept: Vec<repair::Kept> = if config.keep {
        kept_runs(&runner, &baseline, config.seed, examined)?
    } else {
        Vec::new()
    };
    let training: Vec<Correction> = training.into_iter().map(|(_, c)| c).collect();
    // What satisfying each correction alone costs (the change's weighted
    // size), for `penalty_calibrated`.
    let alone: Vec<f64> = if config.penalty_calibrated.is_some() {
        let options = srtr_core::repair::Options {
            penalty: 1e6,
            ..options
        };
        training
            .iter()
            .map(|c| {
                repair::repair(&runner, &baseline, std::slice::from_ref(c), &options).map(|r| {
                    if r.corrections.iter().all(|c| c.satisfied) {
                        r.objective
                    } else {
                        f64::NAN
                    }
                })
            })
            .collect::<Result<_, _>>()?
    } else {
        Vec::new()
    };
    let tests = test_scenarios(&runner.behavior, config.seed, config.scenarios);
    let available = training.len();
    let mut counts: Vec<usize> = config.counts.iter().map(|&n| n.min(available)).collect();
    if config.rounds {
        counts.sort_unstable();
        counts.dedup();
    }
    let cache = RateCache::default();
    let bar = progress.bar(
        (counts.len() * config.subsets) as u64,
        "attacker: Figure 7 trials",
    );
    let nested = config.nested || config.rounds;
    let trial = |n: usize, s: usize, start: &[f64]| -> Result<(Fig7Trial, Vec<f64>), SimError> {
        // A partial shuffle: the first N of order `s` are the first N
        // of the whole order.
        let stream = if nested { 999 } else { n as u64 };
        let mut rng = Rng::derive(config.seed, (3 << 40) + stream * 1000 + s as u64);
        let chosen = rng.subset(training.len(), n);
        let subset: Vec<Correction> = chosen.iter().map(|&i| training[i].clone()).collect();
        let mut options = options;
        if let Some(k) = config.penalty_calibrated {
            let mut costs: Vec<f64> = chosen
                .iter()
                .map(|&i| alone[i])
                .filter(|c| c.is_finite() && *c > 0.0)
                .collect();
            costs.sort_by(f64::total_cmp);
            if let Some(&median) = costs.get(costs.len() / 2) {
                options.penalty = k * median / n.max(1) as f64;
            }
        }
        if let Some(share) = config.penalty_share {
            options.penalty = share / (n.max(1) as f64).powf(config.penalty_power);
        }
        if let Some(share) = config.keep_share {
            let steps: usize = kept.iter().map(|k| k.steps.len()).sum();
            options.keep_weight =
                KeepWeight::Fixed((share * n as f64 / steps.max(1) as f64).min(1.0));
        }
        let repaired = repair::repair_keeping(&runner, start, &subset, &kept, &options)?;
        let success = cache.get_or_measure(&repaired.values, || {
            runner.success_rate(&repaired.values, &tests, Gap::Test)
        })?;
        bar.inc(1);
        let trial = Fig7Trial {
            corrections: n,
            success,
            solve_ms: repaired.solve_ms,
            changes: repaired
                .changes
                .iter()
                .map(|c| {
                    format!(
                        "{}: {} -> {}",
                        runner.machine.param(c.param).name,
                        c.old,
                        c.new
                    )
                })
                .collect(),
            satisfied: repaired.corrections.iter().filter(|c| c.satisfied).count(),
            kept_changed: repaired.keeps.iter().map(|k| k.changed.len()).sum(),
        };
        Ok((trial, repaired.values))
    };
    let trials: Vec<Fig7Trial> = if config.rounds {
        // Each order is one robot corrected round after round.
        let orders = (0..config.subsets)
            .into_par_iter()
            .map(|s| {
                let mut values = baseline.clone();
                let mut trials = Vec::with_capacity(counts.len());
                for &n in &counts {
                    let (trial, next) = trial(n, s, &values)?;
                    trials.push(trial);
                    values = next;
                }
                Ok(trials)
            })
            .collect::<Result<Vec<_>, SimError>>()?;
        orders.into_iter().flatten().collect()
    } else {
        let jobs: Vec<(usize, usize)> = counts
            .iter()
            .flat_map(|&n| (0..config.subsets).map(move |s| (n, s)))
            .collect();
        jobs.par_iter()
            .map(|&(n, s)| trial(n, s, &baseline).map(|(trial, _)| trial))
            .collect::<Result<Vec<_>, SimError>>()?
    };
    bar.finish_and_clear();
    let mut counts: Vec<usize> = trials.iter().map(|t| t.corrections).collect();
    counts.sort();
    counts.dedup();
    let summary = counts
        .iter()
        .map(|&n| {
            let of = |f: fn(&Fig7Trial) -> f64| -> Vec<f64> {
                trials
                    .iter()
                    .filter(|t| t.corrections == n)
                    .map(f)
                    .collect()
            };
            let (success_mean, success_ci99) = mean_ci99(&of(|t| t.success));
            let (solve_ms_mean, solve_ms_ci99) = mean_ci99(&of(|t| t.solve_ms));
            Fig7Summary {
                corrections: n,
                success_mean,
                success_ci99,
                solve_ms_mean,
                solve_ms_ci99,
            }
        })
        .collect();
    Ok(Fig7 {
        training: training.len(),
        kept_runs: kept.len(),
        kept_steps: kept.iter().map(|k| k.steps.len()).sum(),
        keep_weight: match config.keep_share {
            Some(share) => format!("{share}·N/K"),
            None => options.keep_weight.to_string(),
        },
        placement: options.placement.to_string(),
        ceiling: match config.ceiling {
            Some(levels) => Some((
                levels,
                grid_ceiling(&runner, &baseline, &tests, levels, progress)?,
            )),
            None => None,
        },
        subsets: config.subsets,
        scenarios: tests.len(),
        baseline: success_rate(
            &runner,
            &baseline,
            &tests,
            Gap::Test,
            &ProgressBar::hidden(),
        )?,
        trials,
        summary,
    })
}

impl Fig7 {
    pub fn draw(&self, path: &std::path::Path) -> Result<(), SimError> {
        let success: Vec<(f64, f64)> = self
            .trials
            .iter()
            .map(|t| (t.corrections as f64, t.success))
            .collect();
        let time: Vec<(f64, f64)> = self
            .trials
            .iter()
            .map(|t| (t.corrections as f64, t.solve_ms / 1000.0))
            .collect();
        let success_mean: Vec<_> = self
            .summary
            .iter()
            .map(|s| {
                (
                    s.corrections as f64,
                    s.success_mean,
                    s.success_ci99.0,
                    s.success_ci99.1,
                )
            })
            .collect();
        let time_mean: Vec<_> = self
            .summary
            .iter()
            .map(|s| {
                (
                    s.corrections as f64,
                    s.solve_ms_mean / 1000.0,
                    s.solve_ms_ci99.0 / 1000.0,
                    s.solve_ms_ci99.1 / 1000.0,
                )
            })
            .collect();
        crate::plot::scaling(
            path,
            &[
                crate::plot::Scaling {
                    title: "(a) success rate",
                    y_label: "success rate",
                    points: &success,
                    mean: &success_mean,
                },
                crate::plot::Scaling {
                    title: "(b) solver time",
                    y_label: "solver time (s)",
                    points: &time,
                    mean: &time_mean,
                },
            ],
        )
    }
}

/// The sizes of a Table 1 run.
#[derive(Clone, Copy, Debug)]
pub struct Table1Config {
    pub seed: u64,
    /// Grid levels per parameter.
    pub levels: usize,
    /// Training scenarios each grid point is simulated on (the paper: 13).
    pub training: usize,
    pub scenarios: usize,
}

impl Table1Config {
    pub fn quick(seed: u64) -> Table1Config {
        Table1Config {
            seed,
            levels: 3,
            training: 13,
            scenarios: 100,
        }
    }

    pub fn full(seed: u64) -> Table1Config {
        Table1Config {
            seed,
            levels: 5,
            training: 13,
            scenarios: 2000,
        }
    }
}

/// Table 1's grid: [`KICK_PARAMS`] and, for each, `levels` values at the
/// middles of equal parts of its bounds (of [0, 2·value] without bounds).
fn kick_grid(
    runner: &Runner<Attacker>,
    levels: usize,
) -> Result<(Vec<ParamId>, Vec<Vec<f64>>), SimError> {
    let ids = KICK_PARAMS
        .iter()
        .map(|name| {
            runner
                .machine
                .param_named(name)
                .ok_or_else(|| SimError(format!("the attacker has no parameter `{name}`")))
        })
        .collect::<Result<Vec<_>, _>>()?;
    let axes = ids
        .iter()
        .map(|&id| {
            let p = runner.machine.param(id);
            let (lo, hi) = p.bounds.map_or((0.0, 2.0 * p.value), |b| (b.lo, b.hi));
            (0..levels)
                .map(|k| lo + (hi - lo) * (k as f64 + 0.5) / levels as f64)
                .collect()
        })
        .collect();
    Ok((ids, axes))
}

/// The best success rate on `tests` of every point of a grid of `levels`
/// per parameter over [`KICK_PARAMS`] (Table 1's grid, measured on the test
/// scenarios themselves: a ceiling no repair from training runs can beat
/// but by the grid's coarseness).
fn grid_ceiling(
    runner: &Runner<Attacker>,
    baseline: &[f64],
    tests: &[<Attacker as Behavior>::Scenario],
    levels: usize,
    progress: Progress,
) -> Result<f64, SimError> {
    let (ids, axes) = kick_grid(runner, levels)?;
    let points = axes.iter().map(Vec::len).product::<usize>();
    let bar = progress.bar(points as u64, "attacker: grid ceiling");
    let best = (0..points)
        .into_par_iter()
        .map(|index| {
            let mut params = baseline.to_vec();
            let mut rest = index;
            for (axis, &id) in axes.iter().zip(&ids) {
                params[id.index()] = axis[rest % axis.len()];
                rest /= axis.len();
            }
            bar.inc(1);
            runner.success_rate(&params, tests, Gap::Test)
        })
        .try_reduce(|| 0.0, |a, b| Ok(a.max(b)))?;
    bar.finish_and_clear();
    // The baseline is a point too.
    Ok(best.max(runner.success_rate(baseline, tests, Gap::Test)?))
}

/// The attacker's parameters that decide transitions into Kick: the ones
/// Table 1's grid search covers.
pub const KICK_PARAMS: [&str; 6] = [
    "kickDist",
    "aimMargin",
    "kickWidth",
    "maxTurnRate",
    "interceptAimMargin",
    "maxRelSpeed",
];

#[derive(Clone, Debug, Serialize)]
pub struct Table1Method {
    pub method: String,
    pub success: f64,
    pub cpu_seconds: Option<f64>,
    pub params: Vec<ParamChange>,
}

#[derive(Clone, Debug, Serialize)]
pub struct Table1 {
    pub levels: usize,
    pub grid_points: usize,
    pub training: usize,
    pub scenarios: usize,
    pub methods: Vec<Table1Method>,
    /// CPU seconds the grid search would take at finer grids, at the
    /// measured cost per grid point: (levels, points, CPU hours).
    pub extrapolation: Vec<(usize, f64, f64)>,
    pub srtr_solver_ms: f64,
    pub srtr_oracle_cpu_seconds: f64,
}

pub fn table1(config: &Table1Config, progress: Progress) -> Result<Table1, SimError> {
    let kind = MachineKind::Attacker;
    let runner = Runner::new(Attacker)?;
    let baseline = runner.baseline();
    let tests = test_scenarios(&runner.behavior, config.seed, config.scenarios);
    let (ids, axes) = kick_grid(&runner, config.levels)?;
    let points = axes.iter().map(Vec::len).product::<usize>();
    let training: Vec<_> = (0..config.training)
        .map(|i| train_scenario(&runner.behavior, config.seed, i))
        .collect();
    let bar = progress.bar(points as u64, "attacker: grid search");
    let (best, grid_cpu) = crate::cpu::measure(|| {
        (0..points)
            .into_par_iter()
            .map(|index| {
                let mut params = baseline.clone();
                let mut rest = index;
                for (axis, &id) in axes.iter().zip(&ids) {
                    params[id.index()] = axis[rest % axis.len()];
                    rest /= axis.len();
                }
                let rate = runner.success_rate(&params, &training, Gap::Test);
                bar.inc(1);
                rate.map(|r| (r, index, params))
            })
            .try_reduce_with(|a, b| {
                // The best rate; ties go to the lower index, so the result
                // does not depend on the order the threads finish in.
                Ok(if b.0 > a.0 || (b.0 == a.0 && b.1 < a.1) {
                    b
                } else {
                    a
                })
            })
    });
    bar.finish_and_clear();
    let (_, _, grid_params) = best.ok_or_else(|| SimError("the grid is empty".to_owned()))??;
    let (repaired, srtr_cpu) = crate::cpu::measure(|| {
        repair_baseline(
            kind,
            &runner,
            config.seed,
            kind.paper_corrections(),
            200,
            Progress::hidden(),
        )
    });
    let repaired = repaired?;
    let as_changes = |values: &[f64]| -> Vec<ParamChange> {
        ids.iter()
            .map(|&id| ParamChange {
                param: runner.machine.param(id).name.clone(),
                old: baseline[id.index()],
                new: values[id.index()],
            })
            .collect()
    };
    let bar = progress.bar(3 * tests.len() as u64, "attacker: test runs");
    let methods = vec![
        Table1Method {
            method: "initial parameters".to_owned(),
            success: success_rate(&runner, &baseline, &tests, Gap::Test, &bar)?,
            cpu_seconds: None,
            params: as_changes(&baseline),
        },
        Table1Method {
            method: format!(
                "exhaustive search ({} levels, {points} points)",
                config.levels
            ),
            success: success_rate(&runner, &grid_params, &tests, Gap::Test, &bar)?,
            cpu_seconds: Some(grid_cpu),
            params: as_changes(&grid_params),
        },
        Table1Method {
            method: format!("SRTR ({} corrections)", repaired.corrections.len()),
            success: success_rate(&runner, &repaired.repair.values, &tests, Gap::Test, &bar)?,
            cpu_seconds: Some(repaired.repair.solve_ms / 1000.0),
            params: as_changes(&repaired.repair.values),
        },
    ];
    bar.finish_and_clear();
    let per_point = grid_cpu / points.max(1) as f64;
    let extrapolation = [10usize, 20, 50]
        .iter()
        .map(|&levels| {
            let n = (levels as f64).powi(KICK_PARAMS.len() as i32);
            (levels, n, n * per_point / 3600.0)
        })
        .collect();
    Ok(Table1 {
        levels: config.levels,
        grid_points: points,
        training: config.training,
        scenarios: tests.len(),
        methods,
        extrapolation,
        srtr_solver_ms: repaired.repair.solve_ms,
        srtr_oracle_cpu_seconds: srtr_cpu,
    })
}

/// The success rates, in the tuning and the test world, of `kind`'s
/// parameters with `overrides` applied.
pub fn evaluate(
    kind: MachineKind,
    overrides: &[(String, f64)],
    seed: u64,
    scenarios: usize,
) -> Result<(f64, f64), SimError> {
    fn rates<B: Behavior>(
        runner: Runner<B>,
        overrides: &[(String, f64)],
        seed: u64,
        scenarios: usize,
    ) -> Result<(f64, f64), SimError> {
        let params = with_overrides(&runner, overrides)?;
        let tests = test_scenarios(&runner.behavior, seed, scenarios);
        Ok((
            success_rate(
                &runner,
                &params,
                &tests,
                Gap::Tuning,
                &ProgressBar::hidden(),
            )?,
            success_rate(&runner, &params, &tests, Gap::Test, &ProgressBar::hidden())?,
        ))
    }
    match kind {
        MachineKind::Attacker => rates(Runner::new(Attacker)?, overrides, seed, scenarios),
        MachineKind::Deflector => rates(Runner::new(Deflector)?, overrides, seed, scenarios),
        MachineKind::Docker => rates(Runner::new(Docker)?, overrides, seed, scenarios),
    }
}

/// The baseline parameters with `overrides` (by name) applied.
pub fn with_overrides<B: Behavior>(
    runner: &Runner<B>,
    overrides: &[(String, f64)],
) -> Result<Vec<f64>, SimError> {
    let mut params = runner.baseline();
    for (name, value) in overrides {
        let id = runner.machine.param_named(name).ok_or_else(|| {
            SimError(format!(
                "the {} has no parameter `{name}`",
                runner.behavior.name()
            ))
        })?;
        params[id.index()] = *value;
    }
    Ok(params)
}
