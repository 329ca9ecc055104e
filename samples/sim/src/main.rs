//! The `srtr-sim` binary: the SRTR paper's experiments as subcommands
//! (`table2`, `table1`, `fig7`, `fig8`) and `corrections`, which writes an
//! oracle's corrections and their traces into a sample's `srtr.toml`.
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
        } => {
            let mut config = if common.quick {
                Table2Config::quick(common.seed)
            } else {
                Table2Config::full(common.seed)
            };
            config.corrections = corrections;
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
                    let changes: Vec<String> = row
                        .changes
                        .iter()
                        .map(|c| format!("{} {} → {}", c.param, c.old, c.new))
                        .collect();
                    println!(
                        "{}: {} ({}); baseline in the tuning world {:.1}%; oracle {:.0} ms, repair {:.2} ms",
                        row.machine.name(),
                        row.status,
                        if changes.is_empty() {
                            "no change".to_owned()
                        } else {
                            changes.join(", ")
                        },
                        100.0 * row.baseline_tuning_world,
                        row.oracle_ms,
                        row.solve_ms
                    );
                }
            }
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
