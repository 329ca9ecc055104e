//! `srtr`, the command line: argument parsing and output formatting only.
//!
//! Every command calls into `srtr-core` and presents what comes back. Exit
//! status (SPEC §7): 0 nothing to report, 1 findings, 2 usage or I/O error.

mod check;
mod files;
mod render;

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand, ValueEnum};

/// Repair the parameters of robot state machines from a few corrections.
#[derive(Debug, Parser)]
#[command(name = "srtr", version, about, propagate_version = true)]
struct Cli {
    /// When to colour human output.
    #[arg(long, value_enum, default_value_t = ColorMode::Auto, global = true)]
    color: ColorMode,

    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Parse, type-check and analyse machines; report every problem.
    ///
    /// PATH is an .rsm file or a folder, searched recursively for .rsm files
    /// (default: the current folder). Exits 1 when any error is found.
    Check {
        /// Files or folders to check.
        #[arg(value_name = "PATH", default_value = ".")]
        paths: Vec<PathBuf>,

        /// Output format.
        #[arg(long, value_enum, default_value_t = Format::Human)]
        format: Format,
    },
}

/// How a command reports.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Format {
    /// Compiler-style messages with source snippets.
    Human,
    /// Machine-readable JSON on stdout.
    Json,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum ColorMode {
    Auto,
    Always,
    Never,
}

/// What a command found, as the process exit status.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Outcome {
    Clean,
    Findings,
    Failed,
}

impl From<Outcome> for ExitCode {
    fn from(outcome: Outcome) -> ExitCode {
        ExitCode::from(match outcome {
            Outcome::Clean => 0,
            Outcome::Findings => 1,
            Outcome::Failed => 2,
        })
    }
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(error) => {
            // clap prints help and version as "errors" that exit 0.
            let code = if error.use_stderr() { 2 } else { 0 };
            let _ = error.print();
            return ExitCode::from(code);
        }
    };
    let outcome = match cli.command {
        Command::Check { paths, format } => check::run(&paths, format, cli.color),
    };
    outcome.into()
}
