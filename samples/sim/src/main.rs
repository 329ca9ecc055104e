//! The `srtr-sim` binary: the SRTR paper's experiments as subcommands
//! (`table2`, `table1`, `fig7`, `fig8`); `corrections`, which writes an
//! oracle's corrections and their traces into a sample's `srtr.toml`;
//! `eval`, which measures parameter values; and `episode`, which records
//! one run as a trace.
//!
//! Argument parsing and printing only; the work is in the library.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Args, Parser, Subcommand, ValueEnum};
use srtr_sim::experiments::{self, MachineKind, Table2Config};
use srtr_sim::export;
use srtr_sim::progress::Progress;

#[derive(Parser, Debug)]
#[command(
    name = "srtr-sim",
    version,
    about = "Reproduce the SRTR paper's experiments in simulation"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum Format {
    Human,
    Json,
}

#[derive(Args, Debug, Clone)]
struct Common {
    /// CI-sized run: small scenario sets (seconds, not minutes).
    #[arg(long)]
    quick: bool,
    /// Seeds every scenario, subset and noise sample.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    #[arg(long, value_enum, default_value_t = Format::Human)]
    format: Format,
}

impl Common {
    /// The experiment's configuration at this size and seed.
    fn config<C>(&self, quick: fn(u64) -> C, full: fn(u64) -> C) -> C {
        if self.quick {
            quick(self.seed)
        } else {
            full(self.seed)
        }
    }
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Table 2: baseline versus repaired success rates per machine.
    Table2 {
        #[command(flatten)]
        common: Common,
        /// Only these machines (default: all three).
        #[arg(long = "machine")]
        machines: Vec<MachineKind>,
        /// Corrections per machine (default: the paper's 2, 3, 3).
        #[arg(long)]
        corrections: Option<usize>,
        /// Test scenarios per machine (default: 100 quick, 5000 full).
        #[arg(long)]
        scenarios: Option<usize>,
        /// Keep the training runs that went right (`[[keep]]`).
        #[arg(long)]
        keep: bool,
    },
    /// Figure 8: attacker success over initial ball positions, before and
    /// after the repair, as an SVG heat map.
    Fig8 {
        #[command(flatten)]
        common: Common,
        /// Where to write the figure.
        #[arg(long, default_value = "docs/results/fig8.svg")]
        out: PathBuf,
    },
    /// Figure 7: success rate and solver time against the number of
    /// corrections (random subsets of a training set), as an SVG plot.
    Fig7 {
        #[command(flatten)]
        common: Common,
        #[arg(long, default_value = "docs/results/fig7.svg")]
        out: PathBuf,
        /// Random subsets per number of corrections (default: 5 quick, 50
        /// full).
        #[arg(long)]
        subsets: Option<usize>,
        /// Test scenarios (default: 50 quick, 150 full).
        #[arg(long)]
        scenarios: Option<usize>,
        /// Keep the training runs that went right (`[[keep]]`).
        #[arg(long)]
        keep: bool,
        /// `keep_weight`: `auto` or a fraction of the penalty.
        #[arg(long)]
        keep_weight: Option<srtr_core::repair::KeepWeight>,
        /// `placement`: `edge` or `center`.
        #[arg(long)]
        placement: Option<srtr_core::repair::Placement>,
        /// The numbers of corrections to try, e.g. `1,3,10,40`.
        #[arg(long, value_delimiter = ',')]
        counts: Vec<usize>,
        /// Weigh each kept timestep SHARE·N/K of a correction (N
        /// corrections, K kept timesteps), overriding --keep-weight.
        #[arg(long, value_name = "SHARE")]
        keep_share: Option<f64>,
        /// Also measure the ceiling: the best grid point (LEVELS per
        /// parameter over Table 1's parameters) on the test scenarios.
        #[arg(long, value_name = "LEVELS")]
        ceiling: Option<usize>,
        /// `penalty` over the sample's `[repair]`.
        #[arg(long, value_name = "H")]
        penalty: Option<f64>,
        /// `cost` over the sample's `[repair]`.
        #[arg(long)]
        cost: Option<srtr_core::repair::CostMode>,
        /// Each correction weighs SHARE / N (N corrections), over `penalty`.
        #[arg(long, value_name = "SHARE")]
        penalty_share: Option<f64>,
        /// With --penalty-share: each correction weighs SHARE / N^POWER.
        #[arg(long, value_name = "POWER", default_value_t = 1.0)]
        penalty_power: f64,
        /// Each correction weighs K times the median, over the subset, of
        /// what satisfying one correction alone costs, divided by N.
        #[arg(long, value_name = "K")]
        penalty_calibrated: Option<f64>,
        /// Subset `s` of N corrections is the first N of one random order
        /// of the training set: each N adds corrections to the same
        /// subsets, as a user who corrects again does.
        #[arg(long)]
        nested: bool,
        /// Like --nested, and each N's repair starts from the values the
        /// previous N's repair gave: the robot corrected round by round.
        #[arg(long)]
        rounds: bool,
    },
    /// Table 1: SRTR versus exhaustive grid search over the attacker's
    /// kick-related parameters.
    Table1 {
        #[command(flatten)]
        common: Common,
        /// Grid levels per parameter (default: 3 quick, 5 full).
        #[arg(long)]
        levels: Option<usize>,
        /// Test scenarios (default: 100 quick, 2000 full).
        #[arg(long)]
        scenarios: Option<usize>,
    },
    /// The success rate of a machine's parameters (the source's, with
    /// `--set NAME=VALUE` overrides) in the tuning and the test world.
    Eval {
        machine: MachineKind,
        #[arg(long = "set", value_name = "NAME=VALUE")]
        set: Vec<String>,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        #[arg(long, default_value_t = 500)]
        scenarios: usize,
    },
    /// Run one test scenario and write its trace (MCAP or JSON Lines, by
    /// the extension).
    Episode {
        machine: MachineKind,
        /// Which test scenario of the seed.
        #[arg(long, default_value_t = 0)]
        scenario: usize,
        /// Run in the tuning world instead of the test world.
        #[arg(long)]
        tuning: bool,
        #[arg(long = "set", value_name = "NAME=VALUE")]
        set: Vec<String>,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        #[arg(long)]
        out: PathBuf,
    },
    /// Find corrections with the oracle and write them, with their traces
    /// (MCAP), into a sample's folder and srtr.toml.
    Corrections {
        machine: MachineKind,
        /// The sample folder (default: samples/<machine>).
        #[arg(long)]
        out: Option<PathBuf>,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// How many (default: the paper's).
        #[arg(long)]
        count: Option<usize>,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli.command) {
        Ok(()) => ExitCode::SUCCESS,
        Err(message) => {
            eprintln!("error: {message}");
            ExitCode::from(2)
        }
    }
}

fn run(command: Command) -> Result<(), String> {
    match command {
        Command::Table2 {
            common,
            machines,
            corrections,
            scenarios,
            keep,
        } => {
            let mut config = common.config(Table2Config::quick, Table2Config::full);
            config.corrections = corrections;
            config.keep = keep;
            if let Some(n) = scenarios {
                config.scenarios = n;
            }
            let machines = if machines.is_empty() {
                MachineKind::ALL.to_vec()
            } else {
                machines
            };
            let json = common.format == Format::Json;
            let rows = experiments::table2(&machines, &config, Progress::new(json))
                .map_err(|e| e.to_string())?;
            if json {
                let object: serde_json::Map<String, serde_json::Value> = rows
                    .iter()
                    .map(|row| {
                        serde_json::to_value(row)
                            .map(|v| (row.machine.name().to_owned(), v))
                            .map_err(|e| e.to_string())
                    })
                    .collect::<Result<_, _>>()?;
                println!(
                    "{}",
                    serde_json::to_string_pretty(&object).map_err(|e| e.to_string())?
                );
            } else {
                println!(
                    "{:<10} {:>6} {:>11} {:>9} {:>9} {:>8}   paper (baseline → SRTR, corrections)",
                    "RSM", "params", "corrections", "tests", "baseline", "SRTR"
                );
                for row in &rows {
                    println!(
                        "{:<10} {:>6} {:>11} {:>9} {:>8.1}% {:>7.1}%   {:.0}% → {:.0}% with {}",
                        row.machine.name(),
                        row.params,
                        row.corrections,
                        row.scenarios,
                        100.0 * row.baseline,
                        100.0 * row.repaired,
                        100.0 * row.paper.baseline,
                        100.0 * row.paper.repaired,
                        row.paper.corrections
                    );
                }
                for row in &rows {
                    println!(
                        "{}: {} ({}); {} of {} corrections satisfied; baseline in the tuning world {:.1}%; oracle {:.0} ms, repair {:.2} ms",
                        row.machine.name(),
                        row.status,
                        describe(&row.changes),
                        row.satisfied,
                        row.corrections,
                        100.0 * row.baseline_tuning_world,
                        row.oracle_ms,
                        row.solve_ms
                    );
                }
            }
            Ok(())
        }
        Command::Fig8 { common, out } => {
            let config = common.config(
                experiments::Fig8Config::quick,
                experiments::Fig8Config::full,
            );
            let json = common.format == Format::Json;
            let fig = experiments::fig8(&config, Progress::new(json)).map_err(|e| e.to_string())?;
            create_parent(&out)?;
            fig.draw(&out).map_err(|e| e.to_string())?;
            if json {
                print_json(&fig)?;
            } else {
                println!(
                    "Figure 8: {} positions × {} directions at {} m/s; success {:.1}% → {:.1}% ({}); wrote {}",
                    fig.cells.len(),
                    fig.angles,
                    fig.speed,
                    100.0 * fig.baseline,
                    100.0 * fig.repaired,
                    describe(&fig.changes),
                    out.display()
                );
            }
            Ok(())
        }
        Command::Fig7 {
            common,
            out,
            subsets,
            scenarios,
            keep,
            keep_weight,
            placement,
            counts,
            keep_share,
            ceiling,
            penalty,
            cost,
            penalty_share,
            penalty_power,
            penalty_calibrated,
            nested,
            rounds,
        } => {
            let mut config = common.config(
                experiments::Fig7Config::quick,
                experiments::Fig7Config::full,
            );
            config.keep = keep;
            config.keep_weight = keep_weight;
            config.placement = placement;
            config.keep_share = keep_share;
            config.ceiling = ceiling;
            config.penalty = penalty;
            config.cost = cost;
            config.penalty_share = penalty_share;
            config.penalty_power = penalty_power;
            config.penalty_calibrated = penalty_calibrated;
            config.nested = nested;
            config.rounds = rounds;
            if !counts.is_empty() {
                config.counts = counts;
            }
            if let Some(n) = subsets {
                config.subsets = n;
            }
            if let Some(n) = scenarios {
                config.scenarios = n;
            }
            let json = common.format == Format::Json;
            let fig = experiments::fig7(&config, Progress::new(json)).map_err(|e| e.to_string())?;
            create_parent(&out)?;
            fig.draw(&out).map_err(|e| e.to_string())?;
            if json {
                print_json(&fig)?;
            } else {
                println!(
                    "Figure 7: {} training corrections, {} subsets each, {} test scenarios; baseline {:.1}%",
                    fig.training,
                    fig.subsets,
                    fig.scenarios,
                    100.0 * fig.baseline
                );
                println!(
                    "kept: {} runs, {} steps; keep_weight {}, placement {}",
                    fig.kept_runs, fig.kept_steps, fig.keep_weight, fig.placement
                );
                if let Some((levels, rate)) = fig.ceiling {
                    println!(
                        "ceiling: {:.1}% (the best of a {levels}-level grid on the test scenarios)",
                        100.0 * rate
                    );
                }
                println!(
                    "{:>11} {:>9} {:>17} {:>12}",
                    "corrections", "success", "99% CI", "solver ms"
                );
                for s in &fig.summary {
                    println!(
                        "{:>11} {:>8.1}% {:>7.1}%–{:>5.1}% {:>12.3}",
                        s.corrections,
                        100.0 * s.success_mean,
                        100.0 * s.success_ci99.0,
                        100.0 * s.success_ci99.1,
                        s.solve_ms_mean
                    );
                }
                println!("wrote {}", out.display());
            }
            Ok(())
        }
        Command::Table1 {
            common,
            levels,
            scenarios,
        } => {
            let mut config = common.config(
                experiments::Table1Config::quick,
                experiments::Table1Config::full,
            );
            if let Some(n) = levels {
                config.levels = n;
            }
            if let Some(n) = scenarios {
                config.scenarios = n;
            }
            let json = common.format == Format::Json;
            let table =
                experiments::table1(&config, Progress::new(json)).map_err(|e| e.to_string())?;
            if json {
                print_json(&table)?;
            } else {
                println!(
                    "Table 1: {} test scenarios; grid of {} levels over {} parameters, each point simulated on {} training scenarios",
                    table.scenarios,
                    table.levels,
                    experiments::KICK_PARAMS.len(),
                    table.training
                );
                println!("{:<44} {:>8} {:>14}", "method", "success", "CPU time");
                for m in &table.methods {
                    let cpu = match m.cpu_seconds {
                        Some(s) if s < 1.0 => format!("{:.1} ms", s * 1000.0),
                        Some(s) => format!("{s:.1} s"),
                        None => "—".to_owned(),
                    };
                    println!("{:<44} {:>7.1}% {:>14}", m.method, 100.0 * m.success, cpu);
                }
                println!(
                    "SRTR's oracle (finding the corrections in simulation) took {:.1} CPU s",
                    table.srtr_oracle_cpu_seconds
                );
                for (levels, points, hours) in &table.extrapolation {
                    println!(
                        "a grid of {levels} levels ({points:.2e} points) would take {hours:.1} CPU hours"
                    );
                }
            }
            Ok(())
        }
        Command::Episode {
            machine,
            scenario,
            tuning,
            set,
            seed,
            out,
        } => {
            let gap = if tuning {
                srtr_sim::runner::Gap::Tuning
            } else {
                srtr_sim::runner::Gap::Test
            };
            let (success, ticks) =
                export::write_episode(machine, &out, seed, scenario, gap, &overrides(&set)?)
                    .map_err(|e| e.to_string())?;
            println!(
                "{} test scenario {scenario}: {} after {ticks} ticks; wrote {}",
                machine.name(),
                if success { "success" } else { "failure" },
                out.display()
            );
            Ok(())
        }
        Command::Eval {
            machine,
            set,
            seed,
            scenarios,
        } => {
            let overrides = overrides(&set)?;
            let (tuning, test) = experiments::evaluate(machine, &overrides, seed, scenarios)
                .map_err(|e| e.to_string())?;
            println!(
                "{}: success {:.1}% in the tuning world, {:.1}% in the test world ({scenarios} scenarios)",
                machine.name(),
                100.0 * tuning,
                100.0 * test
            );
            Ok(())
        }
        Command::Corrections {
            machine,
            out,
            seed,
            count,
        } => {
            let out = out.unwrap_or_else(|| PathBuf::from(format!("samples/{}", machine.name())));
            let written = export::write_corrections(
                machine,
                &out,
                seed,
                count.unwrap_or(machine.paper_corrections()),
            )
            .map_err(|e| e.to_string())?;
            for line in written {
                println!("{line}");
            }
            Ok(())
        }
    }
}

fn print_json(value: &impl serde::Serialize) -> Result<(), String> {
    println!(
        "{}",
        serde_json::to_string_pretty(value).map_err(|e| e.to_string())?
    );
    Ok(())
}

fn create_parent(path: &std::path::Path) -> Result<(), String> {
    match path.parent() {
        Some(dir) if !dir.as_os_str().is_empty() => {
            std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))
        }
        _ => Ok(()),
    }
}

fn describe(changes: &[experiments::ParamChange]) -> String {
    if changes.is_empty() {
        return "no change".to_owned();
    }
    changes
        .iter()
        .map(|c| format!("{} {} → {}", c.param, c.old, c.new))
        .collect::<Vec<_>>()
        .join(", ")
}

/// `--set NAME=VALUE` arguments.
fn overrides(set: &[String]) -> Result<Vec<(String, f64)>, String> {
    set.iter()
        .map(|s| {
            let (name, value) = s
                .split_once('=')
                .ok_or_else(|| format!("`--set {s}`: expected NAME=VALUE"))?;
            let value: f64 = value
                .parse()
                .map_err(|_| format!("`--set {s}`: `{value}` is not a number"))?;
            Ok((name.to_owned(), value))
        })
        .collect()
}
