//! Writing an oracle's corrections as an ordinary srtr project: each failed
//! episode as an MCAP trace (SPEC §5) under `traces/`, and `srtr.toml` with
//! the machine, the repair settings, the traces and the corrections
//! (SPEC §6), so that `srtr check`, `srtr residual` and `srtr repair` work
//! on them like on any recorded log.

use std::fmt::Write as _;
use std::path::Path;

use srtr_core::trace::{TraceFormat, TraceWriter, element_schema};

use crate::attacker::Attacker;
use crate::deflector::Deflector;
use crate::docker::Docker;
use crate::experiments::{self, MachineKind};
use crate::progress::Progress;
use crate::runner::{Behavior, Runner, SimError};

/// Runs one episode of `kind` (test scenario `index` of `seed`, in `gap`'s
/// world, with `overrides` on the baseline parameters) and writes its trace
/// to `path` (`.mcap` or `.jsonl`); returns whether it succeeded and how
/// many ticks it ran.
pub fn write_episode(
    kind: MachineKind,
    path: &Path,
    seed: u64,
    index: usize,
    gap: crate::runner::Gap,
    overrides: &[(String, f64)],
) -> Result<(bool, u64), SimError> {
    fn write<B: Behavior>(
        runner: &Runner<B>,
        path: &Path,
        seed: u64,
        index: usize,
        gap: crate::runner::Gap,
        overrides: &[(String, f64)],
    ) -> Result<(bool, u64), SimError> {
        let params = experiments::with_overrides(runner, overrides)?;
        let scenario = experiments::test_scenarios(&runner.behavior, seed, index + 1)
            .pop()
            .ok_or_else(|| SimError("no scenario".to_owned()))?;
        let record = crate::runner::Record {
            steps: true,
            worlds: false,
        };
        let episode = runner.run(&params, &scenario, gap, record)?;
        write_trace(runner, path, &episode.steps)?;
        Ok((episode.success(), episode.ticks))
    }
    match kind {
        MachineKind::Attacker => write(&Runner::new(Attacker)?, path, seed, index, gap, overrides),
        MachineKind::Deflector => {
            write(&Runner::new(Deflector)?, path, seed, index, gap, overrides)
        }
        MachineKind::Docker => write(&Runner::new(Docker)?, path, seed, index, gap, overrides),
    }
}

/// Writes `steps` as a trace of `runner`'s machine, in the format of
/// `path`'s extension.
pub fn write_trace<B: Behavior>(
    runner: &Runner<B>,
    path: &Path,
    steps: &[crate::runner::Step],
) -> Result<(), SimError> {
    let io = |e: &dyn std::fmt::Display| SimError(format!("{}: {e}", path.display()));
    let format =
        TraceFormat::from_path(path).ok_or_else(|| io(&"expected a `.mcap` or `.jsonl` file"))?;
    let mut writer = TraceWriter::create(path, format, None, Some(element_schema(&runner.machine)))
        .map_err(|e| io(&e))?;
    for step in steps {
        writer.write(&runner.element(step)).map_err(|e| io(&e))?;
    }
    writer.finish().map_err(|e| io(&e))
}

/// Finds `count` corrections for `kind`'s baseline and writes them into
/// the sample folder `out`; returns one line per file written.
pub fn write_corrections(
    kind: MachineKind,
    out: &Path,
    seed: u64,
    count: usize,
) -> Result<Vec<String>, SimError> {
    match kind {
        MachineKind::Attacker => write_for(kind, &Runner::new(Attacker)?, out, seed, count),
        MachineKind::Deflector => write_for(kind, &Runner::new(Deflector)?, out, seed, count),
        MachineKind::Docker => write_for(kind, &Runner::new(Docker)?, out, seed, count),
    }
}

fn write_for<B: Behavior>(
    kind: MachineKind,
    runner: &Runner<B>,
    out: &Path,
    seed: u64,
    count: usize,
) -> Result<Vec<String>, SimError> {
    let options = kind.options()?;
    let (corrections, _) = experiments::collect_corrections(
        runner,
        &runner.baseline(),
        seed,
        count,
        200,
        &options,
        Progress::new(false),
    )?;
    let io = |what: &str, e: &dyn std::fmt::Display| SimError(format!("{what}: {e}"));
    let traces = out.join("traces");
    std::fs::create_dir_all(&traces).map_err(|e| io(&traces.display().to_string(), &e))?;
    let mut lines = Vec::new();
    let mut toml = String::new();
    let header: String = kind
        .project()
        .lines()
        .take_while(|l| !l.starts_with("[traces]") && !l.starts_with("[[corrections]]"))
        .map(|l| format!("{l}\n"))
        .collect();
    toml.push_str(header.trim_end());
    toml.push_str("\n\n[traces]\n");
    for (_, c) in &corrections {
        let path = traces.join(format!("{}.mcap", c.trace));
        write_trace(runner, &path, &c.found.steps)?;
        lines.push(format!("wrote {}", path.display()));
        let _ = writeln!(toml, "{} = \"traces/{}.mcap\"", c.trace, c.trace);
    }
    for (i, c) in &corrections {
        let _ = write!(
            toml,
            "\n[[corrections]]\ntrace = \"{}\"\nt = {}\nexpect = \"{}\"\nnote = \"oracle (seed {seed}, training scenario {i}): the machine chose {} here; forcing {} from t = {} to {} saves the run\"\n",
            c.trace,
            c.found.t,
            runner.state_name(c.found.expected),
            runner.state_name(c.found.actual),
            runner.state_name(c.found.expected),
            c.found.first_t,
            c.found.first_t + c.found.stretch as u64 - 1,
        );
    }
    let project = out.join("srtr.toml");
    std::fs::write(&project, toml).map_err(|e| io(&project.display().to_string(), &e))?;
    lines.push(format!(
        "wrote {} ({} corrections)",
        project.display(),
        corrections.len()
    ));
    Ok(lines)
}
