//! `srtr repair`: new parameter values from the corrections, as a report a
//! roboticist reads (or JSON), a diff, or the rewritten file.

use std::io::Write;
use std::path::Path;

use serde::Serialize;
use srtr_core::deploy::DeployError;
use srtr_core::edit;
use srtr_core::machine::Machine;
use srtr_core::number::format_number;
use srtr_core::project::RepairSettings;
use srtr_core::repair::Impact;
use srtr_core::repair::policy::{self, short, why};
use srtr_core::repair::{
    CostMode, Engine, KeepWeight, Options, Placement, Repair, Status, Writable,
};
use srtr_core::repairability::{self, Repairabilities, Repairability};
use srtr_core::session::{
    self, CorrectionSpec, ElementProblem, KeepSpec, LoadError, Opened, Origin, TraceSpec,
};
use srtr_core::timeline::Timeline;
use srtr_core::view::repair::{DeployedEdits, RepairInput};
use srtr_core::view::{self, RepairRefusal, RepairRequest};

use crate::{ColorMode, Format, Outcome, load, render};

/// What to do with the new values.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Output {
    Report,
    Diff,
    Write,
}

pub struct Args<'a> {
    pub path: &'a Path,
    pub traces: &'a [TraceSpec],
    pub corrections: &'a [CorrectionSpec],
    pub keeps: &'a [KeepSpec],
    pub penalty: Option<f64>,
    pub cost: Option<CostMode>,
    pub timeout_ms: Option<u64>,
    pub keep_weight: Option<KeepWeight>,
    pub placement: Option<Placement>,
    pub output: Output,
    pub format: Format,
    pub color: ColorMode,
    /// `--plot FILE.svg`.
    pub plot: Option<&'a Path>,
}

#[derive(Serialize)]
struct JsonRepair {
    status: &'static str,
    changes: Vec<JsonChange>,
    corrections: Vec<JsonCorrection>,
    objective: f64,
    /// The best proven bound on the objective (SPEC §4.1).
    lower_bound: f64,
    solve_ms: f64,
    proven_optimal: bool,
    impact: Vec<JsonImpact>,
    /// The kept timesteps (SPEC §4.2), per trace; empty without any.
    keep: Vec<JsonKeep>,
    /// The fraction of the penalty a kept timestep that changes costs.
    #[serde(skip_serializing_if = "Option::is_none")]
    keep_weight: Option<f64>,
    written: bool,
    /// The bound values of the ROS 2 parameters file (`[deploy]`) that
    /// change with the machine's constants.
    #[serde(skip_serializing_if = "Option::is_none")]
    deployed: Option<JsonDeployed>,
    #[serde(skip_serializing_if = "Option::is_none")]
    diff: Option<String>,
}

#[derive(Serialize)]
struct JsonDeployed {
    file: String,
    /// Whether `--write` rewrote the file.
    written: bool,
    values: Vec<JsonDeployedValue>,
}

#[derive(Serialize)]
struct JsonDeployedValue {
    param: String,
    /// The ROS parameter name.
    name: String,
    /// As written in the file, and as it is rewritten.
    old: String,
    new: String,
    line: usize,
    column: usize,
}

#[derive(Serialize)]
struct JsonChange {
    param: String,
    old: f64,
    new: f64,
}

#[derive(Serialize)]
struct JsonCorrection {
    trace: String,
    t: u64,
    #[serde(skip_serializing_if = "Option::is_none")]
    expect: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    expect_not: Option<Vec<String>>,
    before: String,
    after: String,
    satisfied: bool,
    /// For a satisfied correction of a threshold problem: the distance, in
    /// the cost's units, to the nearest edge of where it holds (SPEC §4.2);
    /// `null` when no change of the repairable parameters breaks it.
    #[serde(skip_serializing_if = "Option::is_none")]
    margin: Option<Option<f64>>,
    reason: Option<String>,
}

#[derive(Serialize)]
struct JsonKeep {
    trace: String,
    kept: usize,
    changed: Vec<u64>,
}

#[derive(Serialize)]
struct JsonImpact {
    trace: String,
    examined: usize,
    changed: Vec<u64>,
}

pub fn run(args: &Args<'_>) -> Outcome {
    let mut opened = match load::open(args.path, args.traces, args.corrections) {
        Ok(opened) => opened,
        Err(error) => return load::report(&error, args.color),
    };
    for spec in args.keeps {
        if let Err(error) = opened.session.add_keep(spec) {
            return load::report(&error, args.color);
        }
    }
    let Ok(machine) = opened.machine() else {
        return Outcome::Failed;
    };
    let analysis = repairability::analyze(machine);
    let request = RepairRequest {
        settings: RepairSettings {
            penalty: args.penalty,
            cost: args.cost,
            timeout_ms: args.timeout_ms,
            keep_weight: args.keep_weight,
            placement: args.placement,
        },
        editor: RepairSettings::default(),
    };
    let input = RepairInput::opened(&opened, machine, &analysis);
    let plan = match view::repair::repair(input, request, None) {
        Ok(plan) => plan,
        Err(RepairRefusal::NoCorrections) => {
            eprintln!(
                "error: no corrections: add `[[corrections]]` to srtr.toml or pass `--correct [TRACE:]T=STATE`"
            );
            return Outcome::Failed;
        }
        Err(RepairRefusal::Correction(failed)) => {
            let (c, problem) = *failed;
            let error = match problem {
                ElementProblem::Trace(error) => LoadError::Trace(error),
                ElementProblem::Eval(error) => opened.element_error(&c.trace, c.t, error),
            };
            return load::report(&error, args.color);
        }
        Err(RepairRefusal::Keep(failed)) => {
            let error = opened.problem(&failed.trace, failed.t.unwrap_or_default(), failed.problem);
            return load::report(&error, args.color);
        }
        Err(RepairRefusal::Solver(error)) => {
            return load::report(
                &opened.element_error(&error.trace, error.t, error.error),
                args.color,
            );
        }
        // The machine runs and nothing cancels a command-line repair.
        Err(
            RepairRefusal::MachineHasErrors
            | RepairRefusal::ProjectHasErrors
            | RepairRefusal::Cancelled,
        ) => {
            return Outcome::Failed;
        }
    };
    let (result, options, corrections) = (&plan.repair, &plan.options, &plan.corrections);
    let impact = if result.changes.is_empty() {
        opened
            .session
            .trace_names()
            .map(|name| Impact {
                trace: name.to_owned(),
                examined: 0,
                changed: Vec::new(),
            })
            .collect()
    } else {
        let mut progress = Progress::new();
        let counted = opened.impact(&result.values, &mut |done, total| {
            progress.show(done, total)
        });
        progress.clear();
        match counted {
            Ok(impact) => impact,
            Err(error) => return load::report(&error, args.color),
        }
    };

    if let Some(plot) = args.plot
        && let Err(outcome) = write_plot(&opened, machine, corrections, &result.values, plot)
    {
        return outcome;
    }

    let new_source = plan.machine.new_text();
    let shown = load::shown(&opened.machine_path);
    let deployed = match &plan.deployed {
        None => None,
        Some(Ok(deployed)) => Some(DeployedRewrite {
            new_source: deployed.file.new_text(),
            plan: deployed,
        }),
        // Without the file's new text, --write and --diff would put the
        // .rsm and the robot's file out of step: they stop. The report
        // alone goes on, with a warning.
        Some(Err(errors)) if args.output != Output::Report => {
            for error in errors {
                eprintln!("error: {}", render::printable(&deploy_error(error)));
            }
            eprintln!(
                "error: [deploy] of srtr.toml: the parameters file cannot be rewritten with the machine; nothing written"
            );
            return Outcome::Failed;
        }
        Some(Err(errors)) => {
            for error in errors {
                eprintln!("warning: {}", render::printable(&deploy_error(error)));
            }
            None
        }
    };
    let diff = (args.output == Output::Diff).then(|| {
        let mut diff = edit::unified_diff(
            &format!("a/{shown}"),
            &format!("b/{shown}"),
            &opened.source,
            &new_source,
        );
        if let Some(d) = &deployed {
            let name = load::shown(d.plan.file.path);
            diff += &edit::unified_diff(
                &format!("a/{name}"),
                &format!("b/{name}"),
                d.plan.file.source,
                &d.new_source,
            );
        }
        diff
    });
    let mut written = false;
    if args.output == Output::Write
        && result.writable() == Writable::Repaired
        && !plan.machine.edits.is_empty()
    {
        // In the plan's order (the robot's file first, the machine last);
        // neither is written if either changed since read.
        let files = plan.write_order().unwrap_or_default();
        let texts: Vec<String> = files.iter().map(|f| f.new_text()).collect();
        let mut changes: Vec<edit::FileChange<'_>> = files
            .iter()
            .zip(&texts)
            .map(|(file, text)| edit::FileChange {
                path: file.path,
                expected: file.source.as_bytes(),
                contents: text.as_bytes(),
            })
            .collect();
        // The generated code of [codegen] goes before the machine, like the
        // robot's parameters: a write cut short leaves the .rsm unrepaired,
        // which `srtr check` reports (`codegen-stale`). Files that do not
        // exist yet are created first, each atomically.
        let machine_change = if plan.machine.edits.is_empty() {
            None
        } else {
            changes.pop()
        };
        changes.extend(plan.generated.iter().filter_map(|generated| {
            Some(edit::FileChange {
                path: &generated.path,
                expected: generated.old.as_ref()?.as_bytes(),
                contents: generated.new.as_bytes(),
            })
        }));
        changes.extend(machine_change);
        for generated in plan.generated.iter().filter(|g| g.old.is_none()) {
            if let Err(error) = edit::write_atomic(&generated.path, generated.new.as_bytes()) {
                eprintln!(
                    "error: cannot write {}: {error}; nothing else written",
                    render::printable(&load::shown(&generated.path))
                );
                return Outcome::Failed;
            }
        }
        if let Err((path, error)) = edit::replace_files(&changes) {
            eprintln!(
                "error: cannot write {}: {error}",
                render::printable(&load::shown(&path))
            );
            return Outcome::Failed;
        }
        written = true;
    }

    let printed = match args.format {
        Format::Json => json(
            machine,
            result,
            &impact,
            options.penalty,
            written,
            deployed.as_ref(),
            diff,
        ),
        Format::Human => {
            let mut report = human(
                &Shown {
                    opened: &opened,
                    machine,
                    corrections,
                    impact: &impact,
                    deployed: deployed.as_ref(),
                },
                &analysis,
                options,
                result,
                args.output,
                written,
            );
            if written {
                for generated in &plan.generated {
                    report += &format!(
                        "regenerated {} from the repaired machine\n",
                        render::printable(&load::shown(&generated.path))
                    );
                }
            }
            match diff {
                // The diff alone on stdout, so that it can be piped to
                // `git apply`; the report goes to stderr.
                Some(diff) => {
                    eprint!("{}", render::printable(&report));
                    let mut out = render::Printable(std::io::stdout().lock());
                    out.write_all(diff.as_bytes())
                }
                None => render::Printable(std::io::stdout().lock()).write_all(report.as_bytes()),
            }
        }
    };
    if let Err(error) = printed
        && error.kind() != std::io::ErrorKind::BrokenPipe
    {
        eprintln!("error: cannot write the report: {error}");
        return Outcome::Failed;
    }
    let all_hold = result.corrections.iter().all(|c| c.satisfied);
    if all_hold && result.status != Status::Timeout {
        Outcome::Clean
    } else {
        Outcome::Findings
    }
}

fn json(
    machine: &Machine,
    result: &Repair,
    impact: &[Impact],
    penalty: f64,
    written: bool,
    deployed: Option<&DeployedRewrite<'_>>,
    diff: Option<String>,
) -> std::io::Result<()> {
    let state = |id| machine.state(id).name.clone();
    let report = JsonRepair {
        status: result.status.as_str(),
        changes: result
            .changes
            .iter()
            .map(|c| JsonChange {
                param: machine.param(c.param).name.clone(),
                old: c.old,
                new: c.new,
            })
            .collect(),
        corrections: result
            .corrections
            .iter()
            .map(|c| JsonCorrection {
                trace: c.trace.clone(),
                t: c.t,
                expect: c.expected.state().map(state),
                expect_not: match &c.expected {
                    srtr_core::repair::Expect::State(_) => None,
                    srtr_core::repair::Expect::Not(states) => {
                        Some(states.iter().map(|s| state(*s)).collect())
                    }
                },
                before: state(c.before),
                after: state(c.after),
                satisfied: c.satisfied,
                margin: c.margin.map(|m| m.is_finite().then(|| tidy(m))),
                reason: c
                    .unsatisfied
                    .as_ref()
                    .map(|u| why(machine, u, result.corrections.len(), penalty)),
            })
            .collect(),
        objective: tidy(result.objective),
        lower_bound: tidy(result.lower_bound),
        solve_ms: result.solve_ms,
        proven_optimal: result.proven_optimal,
        impact: impact
            .iter()
            .map(|i| JsonImpact {
                trace: i.trace.clone(),
                examined: i.examined,
                changed: i.changed.clone(),
            })
            .collect(),
        keep: result
            .keeps
            .iter()
            .map(|k| JsonKeep {
                trace: k.trace.clone(),
                kept: k.kept,
                changed: k.changed.clone(),
            })
            .collect(),
        keep_weight: (!result.keeps.is_empty()).then(|| tidy(result.keep_weight)),
        written,
        deployed: deployed.map(|d| JsonDeployed {
            file: load::shown(d.plan.file.path),
            written: written && !d.plan.values.is_empty(),
            values: d
                .plan
                .values
                .iter()
                .map(|v| JsonDeployedValue {
                    param: machine.param(v.param).name.clone(),
                    name: v.name.clone(),
                    old: v.old.clone(),
                    new: v.new.clone(),
                    line: v.at.line,
                    column: v.at.column,
                })
                .collect(),
        }),
        diff,
    };
    let mut out = std::io::stdout().lock();
    serde_json::to_writer_pretty(&mut out, &report).map_err(std::io::Error::from)?;
    writeln!(out)
}

/// `x` without the last bits of f64 noise (`0.010000000000005116` is the
/// objective of a change from 80 to 80.01).
fn tidy(x: f64) -> f64 {
    format!("{x:.12e}").parse().unwrap_or(x)
}

/// What the human report shows besides the repair.
struct Shown<'a> {
    opened: &'a Opened,
    machine: &'a Machine,
    /// The corrections in the order of the repair's outcomes.
    corrections: &'a [srtr_core::session::Correction],
    impact: &'a [Impact],
    deployed: Option<&'a DeployedRewrite<'a>>,
}

/// The ROS 2 parameters file of `[deploy]` with the machine's new values.
struct DeployedRewrite<'a> {
    plan: &'a DeployedEdits<'a>,
    new_source: String,
}

/// `error` with its file as the user should see it.
fn deploy_error(error: &DeployError) -> String {
    match error.line_col {
        Some(at) => format!(
            "{}:{}:{}: {}",
            load::shown(&error.path),
            at.line,
            at.column,
            error.message
        ),
        None => format!("{}: {}", load::shown(&error.path), error.message),
    }
}

fn human(
    shown: &Shown<'_>,
    analysis: &Repairabilities,
    options: &Options,
    result: &Repair,
    output: Output,
    written: bool,
) -> String {
    use std::fmt::Write as _;
    let Shown {
        opened,
        machine,
        corrections,
        impact,
        deployed,
    } = *shown;
    let mut out = String::new();
    let n = result.corrections.len();
    let shown = load::shown(&opened.machine_path);
    let _ = writeln!(
        out,
        "Repair of {} ({shown}) from {n} correction{}",
        machine.name,
        if n == 1 { "" } else { "s" }
    );
    let engine = match result.engine {
        Engine::None => "no solver needed",
        Engine::Thresholds => "exact threshold solver",
        Engine::Linear => "exact linear solver",
        Engine::Z3Optimize => "Z3 optimizer",
        Engine::Z3Bisection => "Z3 with bisection (nonlinear)",
    };
    let _ = writeln!(
        out,
        "  penalty {}, cost {}, {engine}, {} ms{}",
        format_number(options.penalty),
        options.cost,
        short(result.solve_ms),
        policy::optimality(result)
    );

    let _ = writeln!(out);
    if result.changes.is_empty() {
        let _ = writeln!(out, "No parameter changes.");
    } else {
        let _ = writeln!(out, "Changed:");
        let width = result
            .changes
            .iter()
            .map(|c| machine.param(c.param).name.len())
            .max()
            .unwrap_or(0);
        for c in &result.changes {
            let delta = c.new - c.old;
            let sign = if delta > 0.0 { "+" } else { "-" };
            let _ = writeln!(
                out,
                "  {:width$}  {} → {}  (Δ {sign}{})",
                machine.param(c.param).name,
                format_number(c.old),
                format_number(c.new),
                short(delta.abs()),
            );
        }
    }
    if let Some(d) = deployed.filter(|d| !d.plan.values.is_empty()) {
        let _ = writeln!(out, "Deployed ({}):", load::shown(d.plan.file.path));
        for v in &d.plan.values {
            let _ = writeln!(
                out,
                "  {}  {} → {}  (line {}, for {})",
                v.name,
                v.old,
                v.new,
                v.at.line,
                machine.param(v.param).name
            );
        }
    }
    let unchanged: Vec<&str> = machine
        .params
        .iter()
        .enumerate()
        .filter(|(i, _)| {
            analysis.params[*i].is_repairable()
                && !result.changes.iter().any(|c| c.param.index() == *i)
        })
        .map(|(_, p)| p.name.as_str())
        .collect();
    if !unchanged.is_empty() {
        let _ = writeln!(out, "Unchanged: {}", unchanged.join(", "));
    }
    for (i, r) in analysis.params.iter().enumerate() {
        if let Repairability::Unrepairable(reason) = r {
            let _ = writeln!(
                out,
                "Not repairable: {} ({}; `{}` is transcendental)",
                machine.params[i].name,
                reason.describe(machine, &opened.source),
                reason.function.name()
            );
        }
    }

    let _ = writeln!(out);
    let _ = writeln!(out, "Corrections:");
    for (c, info) in result.corrections.iter().zip(corrections) {
        let mark = if c.satisfied { "✓" } else { "✗" };
        let state = |id| machine.state(id).name.as_str();
        let origin = match info.origin {
            Origin::CommandLine => " (--correct)",
            Origin::Project { .. } => "",
        };
        let change = if c.before == c.after && c.satisfied {
            format!("already {}", state(c.after))
        } else if c.before == c.after {
            format!("still {}", state(c.after))
        } else {
            format!("{} → {}", state(c.before), state(c.after))
        };
        let margin = match c.margin {
            Some(m) if m.is_finite() => format!(" (margin {})", short(m)),
            _ => String::new(),
        };
        let _ = writeln!(
            out,
            "  {mark} {} t={}{origin}: expect {}, {change}{margin}",
            c.trace,
            c.t,
            policy::expectation(machine, &c.expected)
        );
        if let Some(note) = &info.note {
            let _ = writeln!(out, "      note: {note}");
        }
        if let Some(u) = &c.unsatisfied {
            let _ = writeln!(out, "      {}", why(machine, u, n, options.penalty));
        }
    }
    if !result.keeps.is_empty() {
        let _ = writeln!(out);
        let _ = writeln!(
            out,
            "Kept timesteps whose outcome changes (each weighs {} of a correction):",
            short(result.keep_weight)
        );
        for k in &result.keeps {
            let shown: Vec<String> = k
                .changed
                .iter()
                .take(10)
                .map(|t| format!("t={t}"))
                .collect();
            let more = match k.changed.len() {
                0 => String::new(),
                n if n > 10 => format!(" ({}, … {} more)", shown.join(", "), n - 10),
                _ => format!(" ({})", shown.join(", ")),
            };
            let _ = writeln!(
                out,
                "  {}: {} of {}{more}",
                k.trace,
                k.changed.len(),
                k.kept
            );
        }
    }
    if !impact.is_empty() && !result.changes.is_empty() {
        let _ = writeln!(out);
        let _ = writeln!(out, "Other timesteps whose outcome changes:");
        for i in impact {
            let list = if i.changed.is_empty() {
                String::new()
            } else {
                let shown: Vec<String> = i
                    .changed
                    .iter()
                    .take(10)
                    .map(|t| format!("t={t}"))
                    .collect();
                let more = if i.changed.len() > 10 {
                    format!(", … {} more", i.changed.len() - 10)
                } else {
                    String::new()
                };
                format!(" ({}{more})", shown.join(", "))
            };
            let _ = writeln!(
                out,
                "  {}: {} of {}{list}",
                i.trace,
                i.changed.len(),
                i.examined
            );
        }
    }

    let _ = writeln!(out);
    let summary = match result.status {
        Status::Repaired => "repaired",
        Status::Unchanged => "unchanged: the current values are the best",
        Status::Infeasible => "infeasible: no parameter values satisfy the violated corrections",
        Status::Timeout => "timeout: the solver ran out of time (raise --timeout-ms)",
    };
    let _ = writeln!(
        out,
        "status: {summary}; objective {} (unchanged: {})",
        short(result.objective),
        short(result.objective_unchanged)
    );
    if result.status == Status::Repaired {
        match output {
            Output::Write if written => match deployed.filter(|d| !d.plan.values.is_empty()) {
                Some(d) => {
                    let _ = writeln!(out, "wrote {} and {shown}", load::shown(d.plan.file.path));
                }
                None => {
                    let _ = writeln!(out, "wrote {shown}");
                }
            },
            Output::Write => {}
            Output::Diff => {}
            Output::Report => {
                let _ = writeln!(
                    out,
                    "nothing written: pass --write to rewrite the constants, or --diff to see the change"
                );
            }
        }
    }
    out
}

/// The impact count's progress on standard error, when it is a terminal
/// and the count takes long enough to wonder about (a quarter second).
struct Progress {
    terminal: bool,
    started: std::time::Instant,
    last: Option<std::time::Instant>,
}

impl Progress {
    fn new() -> Progress {
        use std::io::IsTerminal;
        Progress {
            terminal: std::io::stderr().is_terminal(),
            started: std::time::Instant::now(),
            last: None,
        }
    }

    fn show(&mut self, done: usize, total: usize) {
        let now = std::time::Instant::now();
        let due = match self.last {
            None => now.duration_since(self.started).as_millis() >= 250,
            Some(last) => now.duration_since(last).as_millis() >= 100,
        };
        if !self.terminal || !due {
            return;
        }
        self.last = Some(now);
        let percent = (done * 100).checked_div(total).unwrap_or(100);
        eprint!("\r\x1b[2Kcounting the other timesteps: {done} of {total} ({percent}%)");
    }

    fn clear(&self) {
        if self.last.is_some() {
            eprint!("\r\x1b[2K");
        }
    }
}

/// `--plot`: the timeline of each corrected trace, before and after the
/// repair (`values`), one below the other, written beside `path` and then
/// renamed over it.
fn write_plot(
    opened: &Opened,
    machine: &Machine,
    corrections: &[session::Correction],
    values: &[f64],
    path: &Path,
) -> Result<(), Outcome> {
    let old: Vec<f64> = machine.params.iter().map(|p| p.value).collect();
    let new = (values != old.as_slice()).then_some(values);
    let mut traces: Vec<&str> = Vec::new();
    for c in corrections {
        if !traces.contains(&c.trace.as_str()) {
            traces.push(&c.trace);
        }
    }
    let mut timelines = Vec::new();
    for trace in traces {
        match srtr_core::timeline::timeline(machine, &opened.session, trace, &old, new) {
            Ok(timeline) => timelines.push(timeline),
            Err(error) => {
                eprintln!("error: --plot: {}", render::printable(&error.to_string()));
                return Err(Outcome::Failed);
            }
        }
    }
    let svg = Timeline::stack_svg(&timelines);
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let temp = path.with_file_name(format!(".{name}.srtr-tmp-{}", std::process::id()));
    let written = std::fs::write(&temp, svg).and_then(|()| std::fs::rename(&temp, path));
    if let Err(error) = written {
        let _ = std::fs::remove_file(&temp);
        eprintln!(
            "error: --plot: cannot write {}: {error}",
            render::printable(&load::shown(path))
        );
        return Err(Outcome::Failed);
    }
    Ok(())
}
