//! `srtr`, the command line: argument parsing and output formatting only.
//!
//! Every command calls into `srtr-core` and presents what comes back. Exit
//! status (SPEC §7): 0 nothing to report, 1 findings, 2 usage or I/O error.

mod check;
mod codegen;
mod eval;
mod files;
mod fmt;
mod graph;
mod load;
mod params;
mod render;
mod repair;
mod residual;
mod trace;

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Args, Parser, Subcommand, ValueEnum};
use srtr_core::repair::{CostMode, KeepWeight, Placement};
use srtr_core::session::{CorrectionSpec, KeepSpec, TraceSpec};

/// Repair the parameters of robot state machines from a few corrections.
#[derive(Debug, Parser)]
#[command(name = "srtr", version, about, propagate_version = true)]
struct Cli {
    /// When to colour human output.
    #[arg(long, value_enum, default_value_t = ColorMode::Auto, global = true)]
    color: ColorMode,

    /// Let projects name files outside their repository (the folder with
    /// `.git` above srtr.toml, else its own folder); also SRTR_ALLOW_OUTSIDE=1.
    #[arg(long, global = true)]
    allow_outside: bool,

    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Check machines and their recorded corrections; report every problem.
    ///
    /// PATH is an .rsm file, a srtr.toml or a folder, searched recursively
    /// for both (default: the current folder). Machines are parsed,
    /// type-checked and analysed; every project's corrections are evaluated
    /// with the current parameters, and each violated one is an error at its
    /// line in srtr.toml. No solver runs. Exits 1 when any error is found.
    Check {
        /// Files or folders to check.
        #[arg(value_name = "PATH", default_value = ".")]
        paths: Vec<PathBuf>,

        /// Output format.
        #[arg(long, value_enum, default_value_t = check::CheckFormat::Human)]
        format: check::CheckFormat,

        /// Exit 0 even when errors are found (usage and I/O errors still exit 2).
        #[arg(long)]
        exit_zero: bool,
    },

    /// Rewrite machines in the canonical layout, or check that they are in it.
    ///
    /// PATH is an .rsm file or a folder, searched recursively for .rsm
    /// files (default: the current folder). Only whitespace changes: tokens,
    /// numbers and comments stay as written. A file with syntax errors is
    /// reported and left alone (exit 2).
    Fmt {
        /// Files or folders to format.
        #[arg(value_name = "PATH", default_value = ".")]
        paths: Vec<PathBuf>,

        /// Write nothing: print a unified diff of each file that would
        /// change, and exit 1 if any would.
        #[arg(long)]
        check: bool,
    },

    /// Run the language server on stdin and stdout (LSP 3.17).
    ///
    /// Editors start this: the VS Code extension and Neovim's LSP client.
    /// It offers diagnostics, repairability highlighting, residual hovers at
    /// a selected trace timestep and the repair code action (SPEC §8).
    Lsp {
        /// Accepted for clients that pass it; stdio is the only transport.
        #[arg(long)]
        stdio: bool,
    },

    /// List each parameter with its value, bounds and repairability.
    ///
    /// PATH is an .rsm file, a srtr.toml, or a folder holding one. With
    /// `--format ros2`, print the parameters as a ROS 2 parameters file
    /// for the node of the project's `[deploy]`.
    Params {
        #[arg(value_name = "PATH", default_value = ".")]
        path: PathBuf,

        #[arg(long, value_enum, default_value_t = params::ParamsFormat::Human)]
        format: params::ParamsFormat,
    },

    /// Print the residual transition function at one timestep of a trace.
    ///
    /// Inputs, vars, the state and unrepairable parameters take their
    /// values at t=T; repairable parameters stay symbolic.
    Residual {
        #[arg(value_name = "PATH", default_value = ".")]
        path: PathBuf,

        /// The trace: `[NAME=]FILE`, or the name of a trace of srtr.toml
        /// (default: the project's only trace).
        #[arg(long, value_name = "[NAME=]FILE")]
        trace: Option<TraceSpec>,

        /// The timestep (`50`), or a time in seconds since a ROS 2
        /// recording's first message (`5.0s`: the last tick at or before it).
        #[arg(long, value_name = "T|SECONDSs")]
        at: srtr_core::project::At,

        #[arg(long, value_enum, default_value_t = Format::Human)]
        format: Format,
    },

    /// Repair the parameters from the corrections of srtr.toml and those given.
    ///
    /// Nothing is written without --write. Exits 0 when every correction
    /// holds with the reported values, 1 when some correction stays
    /// violated (or the solver timed out).
    Repair(RepairArgs),

    /// Print the state graph: one node per state, one edge per transition.
    ///
    /// Start and final states are marked and states no path from the start
    /// reaches are flagged; each edge is labelled with its condition as
    /// written (shortened). With --trace, the steps the trace took are
    /// counted on the edges and its corrections drawn, ✓ when the current
    /// parameters satisfy them and ✗ when not.
    Graph {
        #[arg(value_name = "PATH", default_value = ".")]
        path: PathBuf,

        #[arg(long, value_enum, default_value_t = graph::GraphFormat::Dot)]
        format: graph::GraphFormat,

        /// A trace of srtr.toml to draw over the graph.
        #[arg(long, value_name = "NAME")]
        trace: Option<String>,
    },

    /// Run the machine over a trace: the state it returns at each timestep.
    ///
    /// Each timestep gives one line: the recorded state and the state the
    /// transition function returns, or the run-time error (division by
    /// zero, a domain error, NaN, an input missing from the element). The
    /// trace is read as a stream. Exits 1 when any timestep fails.
    Eval {
        #[arg(value_name = "PATH", default_value = ".")]
        path: PathBuf,

        /// The trace: `[NAME=]FILE`, or the name of a trace of srtr.toml
        /// (default: the project's only trace).
        #[arg(long, value_name = "[NAME=]FILE")]
        trace: Option<TraceSpec>,

        /// Run with PARAM at VALUE instead of its value in the machine.
        #[arg(
            long = "set",
            value_name = "PARAM=VALUE",
            allow_negative_numbers = true
        )]
        set: Vec<eval::ParamSetting>,

        /// The first timestep to run (inclusive): `50`, or `5.0s` on a ROS 2
        /// recording (the last tick at or before it).
        #[arg(long, value_name = "T|SECONDSs")]
        from: Option<srtr_core::project::At>,

        /// The last timestep to run (inclusive), as `--from`.
        #[arg(long, value_name = "T|SECONDSs")]
        to: Option<srtr_core::project::At>,

        #[arg(long, value_enum, default_value_t = Format::Human)]
        format: Format,
    },

    /// Write the transition function as code the robot runs (SPEC §9).
    ///
    /// C++: one C++17 header, standard library only. Python: one module,
    /// Python 3.9+, standard library only. Both behave exactly as `srtr
    /// eval`, and take their parameters' ROS names from `[deploy.names]`.
    /// Exits 1 when the machine has errors or names something the language
    /// reserves (a C++ keyword, say).
    Codegen {
        #[arg(value_name = "PATH", default_value = ".")]
        path: PathBuf,

        #[arg(long, value_enum)]
        lang: codegen::CodegenLang,

        /// Write the code to FILE, atomically (default: stdout).
        #[arg(short = 'o', long = "output", value_name = "FILE")]
        output: Option<PathBuf>,
    },

    /// Summarise a trace, print a machine's trace-element schema, or
    /// convert a trace between JSON Lines and MCAP.
    #[command(subcommand)]
    Trace(TraceCommand),
}

#[derive(Debug, Subcommand)]
enum TraceCommand {
    /// Elements, timesteps, states, inputs and duration of a trace; the
    /// topics of a ROS 2 recording (type, count, rate, first and last time).
    Info {
        /// A `.jsonl` or `.mcap` trace, or a ROS 2 recording (a rosbag2
        /// folder, `.mcap` or `.db3`).
        file: PathBuf,

        /// The MCAP topic (default `/srtr/trace`).
        #[arg(long)]
        topic: Option<String>,

        #[arg(long, value_enum, default_value_t = Format::Human)]
        format: Format,
    },

    /// The JSON Schema of one trace element of a machine (SPEC §5).
    ///
    /// PATH is an .rsm file, a srtr.toml, or a folder holding one.
    Schema {
        #[arg(value_name = "PATH", default_value = ".")]
        path: PathBuf,
    },

    /// Print a `[traces.NAME]` mapping of a ROS 2 recording for a machine.
    ///
    /// Inputs and vars are matched to topic fields by name and type; each
    /// guess carries a comment saying why. PATH is an .rsm file, a
    /// srtr.toml, or a folder holding one.
    Map {
        #[arg(value_name = "PATH", default_value = ".")]
        path: PathBuf,

        /// The recording: a rosbag2 folder, `.mcap` or `.db3`.
        #[arg(long, value_name = "BAG")]
        bag: PathBuf,

        /// The name of the trace in `[traces]`.
        #[arg(long, value_name = "NAME", default_value = "run")]
        name: String,
    },

    /// Write a project's trace as trace elements (SPEC §5), complete ones
    /// only, `t` kept: a ROS 2 recording turned once into a fast trace.
    ///
    /// PATH is an .rsm file, a srtr.toml, or a folder holding one.
    Export {
        #[arg(value_name = "PATH", default_value = ".")]
        path: PathBuf,

        /// The trace of `[traces]` (default: the only one).
        #[arg(long, value_name = "NAME")]
        trace: Option<String>,

        /// A `.jsonl` or `.mcap` file.
        #[arg(short = 'o', long = "output", value_name = "OUT")]
        output: PathBuf,

        /// Replace OUT if it exists.
        #[arg(long)]
        force: bool,
    },

    /// Convert a trace between JSON Lines and MCAP, losslessly.
    ///
    /// The output format follows OUTPUT's extension (.jsonl or .mcap).
    Convert {
        input: PathBuf,
        output: PathBuf,

        /// The MCAP topic to read or write (default `/srtr/trace`).
        #[arg(long)]
        topic: Option<String>,

        /// A machine (.rsm, srtr.toml or folder) whose element schema an MCAP
        /// output carries; without it, a generic element schema.
        #[arg(long, value_name = "PATH")]
        machine: Option<PathBuf>,

        /// Replace OUTPUT if it exists.
        #[arg(long)]
        force: bool,
    },
}

#[derive(Debug, Args)]
struct RepairArgs {
    #[arg(value_name = "PATH", default_value = ".")]
    path: PathBuf,

    /// Add a trace: `[NAME=]FILE` (the name defaults to the file's stem).
    #[arg(long = "trace", value_name = "[NAME=]FILE")]
    traces: Vec<TraceSpec>,

    /// Add a correction: at T of trace NAME the machine should return
    /// STATE; `NAME@SECONDS=STATE` names the last tick of a ROS 2 recording
    /// at or before SECONDS since its first message.
    #[arg(long = "correct", value_name = "[NAME:]T=STATE")]
    corrections: Vec<CorrectionSpec>,

    /// Keep what a run that went right did: every timestep of trace NAME,
    /// or those from FROM to TO (inclusive); a repair that changes a kept
    /// outcome pays for it (SPEC §4.2).
    #[arg(long = "keep", value_name = "NAME[@FROM..TO]")]
    keeps: Vec<KeepSpec>,

    /// What a kept timestep that changes costs, as a fraction of the
    /// penalty: `auto` (the default) or a number.
    #[arg(long, value_name = "auto|W", allow_negative_numbers = true)]
    keep_weight: Option<KeepWeight>,

    /// Where the changed parameters go: `edge`, the least change (the
    /// default), or `center`, the middle of where the same evidence holds.
    #[arg(long, value_name = "edge|center")]
    placement: Option<Placement>,

    /// H, what leaving one correction violated costs (default: srtr.toml's, or 1).
    #[arg(long, value_name = "H", value_parser = positive_number, allow_negative_numbers = true)]
    penalty: Option<f64>,

    /// How a parameter's change is weighed (default: srtr.toml's, or absolute).
    #[arg(long, value_parser = cost_mode)]
    cost: Option<CostMode>,

    /// Give up after N milliseconds (default: srtr.toml's, or 10000).
    #[arg(
        long,
        value_name = "N",
        value_parser = clap::value_parser!(u64).range(1..),
        allow_negative_numbers = true
    )]
    timeout_ms: Option<u64>,

    /// Rewrite the changed constants in the .rsm file, atomically.
    #[arg(long, conflicts_with = "diff")]
    write: bool,

    /// Print the change as a unified diff (the report goes to stderr).
    #[arg(long)]
    diff: bool,

    /// Draw the timeline of each corrected trace to FILE.svg: the state
    /// returned at each timestep before and after the repair, the changed
    /// timesteps highlighted, the corrections marked.
    #[arg(long, value_name = "FILE.svg")]
    plot: Option<PathBuf>,

    #[arg(long, value_enum, default_value_t = Format::Human)]
    format: Format,
}

fn positive_number(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(x) if x.is_finite() && x > 0.0 => Ok(x),
        _ => Err(format!("expected a positive number, found `{s}`")),
    }
}

fn cost_mode(s: &str) -> Result<CostMode, String> {
    s.parse()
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
    // The server starts its own deep threads when it has work for them
    // (lsp/src/server/work.rs): a big stack here would be reserved for the
    // whole session and never used.
    if matches!(cli.command, Command::Lsp { .. }) {
        return run(cli).into();
    }
    // Every command runs on a thread whose stack holds a machine nested as
    // deep as core analyses (syntax::MAX_DEPTH), so deep input gets a
    // `too-deep` error at worst, never a stack overflow.
    let worker = std::thread::Builder::new()
        .name("srtr".to_owned())
        .stack_size(srtr_core::syntax::STACK_SIZE)
        .spawn(move || run(cli));
    match worker.map(std::thread::JoinHandle::join) {
        Ok(Ok(outcome)) => outcome.into(),
        // The panic has printed its message.
        Ok(Err(_)) => ExitCode::from(101),
        Err(error) => {
            eprintln!("error: cannot start a thread: {error}");
            ExitCode::from(2)
        }
    }
}

fn run(cli: Cli) -> Outcome {
    if cli.allow_outside {
        srtr_core::boundary::allow_outside();
    }
    match cli.command {
        Command::Check {
            paths,
            format,
            exit_zero,
        } => check::run(&paths, format, exit_zero, cli.color),
        Command::Fmt { paths, check } => fmt::run(
            &paths,
            if check {
                fmt::Mode::Check
            } else {
                fmt::Mode::Write
            },
        ),
        Command::Lsp { stdio: _ } => match srtr_lsp::run_stdio() {
            Ok(true) => Outcome::Clean,
            // LSP: exit status 1 when `exit` came without `shutdown`.
            Ok(false) => {
                eprintln!("srtr lsp: the client exited without asking to shut down");
                Outcome::Findings
            }
            Err(error) => {
                eprintln!("error: cannot start the language server: {error}");
                Outcome::Failed
            }
        },
        Command::Params { path, format } => params::run(&path, format, cli.color),
        Command::Graph {
            path,
            format,
            trace,
        } => graph::run(&path, format, trace.as_deref(), cli.color),
        Command::Residual {
            path,
            trace,
            at,
            format,
        } => residual::run(&path, trace.as_ref(), at, format, cli.color),
        Command::Codegen { path, lang, output } => {
            codegen::run(&path, lang, output.as_deref(), cli.color)
        }
        Command::Eval {
            path,
            trace,
            set,
            from,
            to,
            format,
        } => eval::run(&eval::Args {
            path: &path,
            trace: trace.as_ref(),
            set: &set,
            from,
            to,
            format,
            color: cli.color,
        }),
        Command::Trace(TraceCommand::Info {
            file,
            topic,
            format,
        }) => trace::info(&file, topic.as_deref(), format, cli.color),
        Command::Trace(TraceCommand::Schema { path }) => trace::schema(&path, cli.color),
        Command::Trace(TraceCommand::Convert {
            input,
            output,
            topic,
            machine,
            force,
        }) => trace::convert(&trace::ConvertArgs {
            input: &input,
            output: &output,
            topic: topic.as_deref(),
            machine: machine.as_deref(),
            force,
            color: cli.color,
        }),
        Command::Trace(TraceCommand::Map { path, bag, name }) => {
            trace::map(&path, &bag, &name, cli.color)
        }
        Command::Trace(TraceCommand::Export {
            path,
            trace,
            output,
            force,
        }) => trace::export(&trace::ExportArgs {
            path: &path,
            trace: trace.as_deref(),
            output: &output,
            force,
            color: cli.color,
        }),
        Command::Repair(args) => repair::run(&repair::Args {
            path: &args.path,
            traces: &args.traces,
            corrections: &args.corrections,
            keeps: &args.keeps,
            penalty: args.penalty,
            cost: args.cost,
            timeout_ms: args.timeout_ms,
            keep_weight: args.keep_weight,
            placement: args.placement,
            output: if args.write {
                repair::Output::Write
            } else if args.diff {
                repair::Output::Diff
            } else {
                repair::Output::Report
            },
            plot: args.plot.as_deref(),
            format: args.format,
            color: cli.color,
        }),
    }
}
