//! What a PATH means, settled once: the machine ([`open`]), the project
//! around it, its traces opened for random access by `t`, and its
//! corrections resolved to one type ([`Correction`]), with what the command
//! line adds ([`TraceSpec`], [`CorrectionSpec`]).
//!
//! Every command and the language server start here: `srtr check` (through
//! [`crate::gate`]), `params`, `residual`, `repair` and `trace`, and the
//! server, which keeps one [`Session`] per project and reopens it when the
//! project file or a trace changes. A session does not hold the machine: the
//! server evaluates it against whatever version the editor has, saved or
//! not. Traces are never read whole: a correction or a selected timestep
//! reads one element (one chunk of an MCAP file), and the impact count walks
//! a trace through the same reader. Nothing here runs a solver or renders
//! anything.

mod diagnostics;
mod error;
mod open;
mod spec;

use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};

pub use error::{ElementError, LoadError};
pub use open::{Located, Opened, locate, open, parse_project, read_project};
pub use spec::{CorrectionSpec, KeepSpec, TraceSpec};

use crate::eval::{self, EvalError};
use crate::machine::{Machine, StateId};
use crate::project::{At, Project, RosMapping};
use crate::repair::{CorrectionInput, Expect, Impact, ImpactCount, KeepInput};
use crate::span::Span;
use crate::trace::{RosError, TraceElement, TraceError, TraceFile, ament_prefix_path};

/// A project (or none, for a bare machine) with its traces open, and the
/// traces and corrections the command line adds.
#[derive(Debug)]
pub struct Session {
    project: Option<Project>,
    /// The project's traces in order, then the command line's.
    traces: Vec<OpenTrace>,
    /// `--correct`s, in order; each replaces a correction of the project at
    /// the same trace and `t`.
    added: Vec<Added>,
    /// `--keep`s, in order, after the project's `[[keep]]`s.
    added_keeps: Vec<KeepSpec>,
    /// The parameters file of the project's `[deploy]`, read when the
    /// session is opened (SPEC §6.1).
    deployed: Option<crate::deploy::ParamsFile>,
}

#[derive(Debug)]
struct OpenTrace {
    name: String,
    path: PathBuf,
    topic: Option<String>,
    /// How a ROS 2 recording is mapped.
    ros: Option<RosMapping>,
    /// The reader, behind a lock because a lookup moves its cache; shared
    /// with the next session of the same project when the trace stays.
    file: Result<Arc<Mutex<TraceFile>>, TraceError>,
    /// Where in `srtr.toml` the error of `file` is, when it is the
    /// mapping's rather than the recording's.
    error_span: Option<Span>,
}

#[derive(Clone, Debug, PartialEq)]
struct Added {
    trace: String,
    t: u64,
    expect: String,
    /// `T!=STATE`: any state but `expect`.
    not: bool,
}

impl Added {
    fn expected(&self, machine: &Machine) -> Option<Expect> {
        let state = machine.state_named(&self.expect)?;
        Some(if self.not {
            Expect::Not(vec![state])
        } else {
            Expect::State(state)
        })
    }
}

/// Where a correction came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Origin {
    /// `[[corrections]]` number `index` (0-based) of the project file.
    Project { index: usize },
    /// `--correct` on the command line.
    CommandLine,
}

/// A correction that names a readable trace, an element that exists and a
/// state of the machine it was resolved against.
#[derive(Clone, Debug, PartialEq)]
pub struct Correction {
    pub origin: Origin,
    pub trace: String,
    pub t: u64,
    pub expected: Expect,
    pub note: Option<String>,
}

/// Why an element could not be evaluated.
#[derive(Clone, Debug, PartialEq)]
pub enum ElementProblem {
    Trace(TraceError),
    /// The element does not fit the machine, or the machine fails on it.
    Eval(EvalError),
}

impl std::fmt::Display for ElementProblem {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ElementProblem::Trace(error) => write!(f, "{error}"),
            ElementProblem::Eval(error) => write!(f, "{error}"),
        }
    }
}

impl Session {
    /// Opens every trace of `project` (a trace that cannot be opened is
    /// kept as its error, reported by [`Session::diagnostics`]).
    pub fn open(project: Project) -> Session {
        Session::reopen(project, None)
    }

    /// A session without a project: what the command line adds is all.
    pub fn bare() -> Session {
        Session {
            project: None,
            traces: Vec::new(),
            added: Vec::new(),
            added_keeps: Vec::new(),
            deployed: None,
        }
    }

    /// [`Session::open`], keeping the open readers of `previous` for the
    /// traces that have the same name, file and topic: an edit of the
    /// project file does not re-index its traces. A trace whose file
    /// changed on disk must be opened afresh (pass `None`).
    pub fn reopen(project: Project, previous: Option<&Session>) -> Session {
        let traces = project
            .traces
            .iter()
            .map(|reference| {
                let kept = previous.and_then(|p| {
                    p.traces.iter().find(|t| {
                        t.name == reference.name
                            && t.path == reference.path
                            && t.topic == reference.topic
                            && t.ros == reference.ros
                            && t.file.is_ok()
                    })
                });
                let (file, error_span) = match (kept, &reference.ros) {
                    (Some(t), _) => (t.file.clone(), None),
                    (None, None) => (
                        TraceFile::open(&reference.path, reference.topic.as_deref())
                            .map(|f| Arc::new(Mutex::new(f))),
                        None,
                    ),
                    (None, Some(mapping)) => {
                        match TraceFile::open_ros(&reference.path, mapping, &ament_prefix_path()) {
                            Ok(file) => (Ok(Arc::new(Mutex::new(file))), None),
                            Err(RosError::Recording(error)) => (Err(error), None),
                            Err(RosError::Mapping { span, message }) => (
                                Err(TraceError {
                                    path: project.path.clone(),
                                    line: Some(project.line_of(span)),
                                    message,
                                }),
                                Some(span),
                            ),
                        }
                    }
                };
                OpenTrace {
                    name: reference.name.clone(),
                    path: reference.path.clone(),
                    topic: reference.topic.clone(),
                    ros: reference.ros.clone(),
                    file,
                    error_span,
                }
            })
            .collect();
        let deployed = project
            .deploy
            .as_ref()
            .map(|deploy| crate::deploy::ParamsFile::read(&deploy.file));
        Session {
            project: Some(project),
            traces,
            added: Vec::new(),
            added_keeps: Vec::new(),
            deployed,
        }
    }

    /// The first trace that could not be opened, with its error.
    pub fn unreadable_trace(&self) -> Option<&TraceError> {
        self.traces.iter().find_map(|t| t.file.as_ref().err())
    }

    /// Why trace `name` could not be opened, if it could not.
    pub fn trace_error(&self, name: &str) -> Option<&TraceError> {
        let open = self.traces.iter().find(|t| t.name == name)?;
        open.file.as_ref().err()
    }

    /// Adds a trace from the command line; returns its name. A spec without
    /// `NAME=` that names a trace of the session (and no file) selects it;
    /// otherwise the file's stem is the name, and a trace of that name is
    /// replaced.
    pub fn add_trace(&mut self, spec: &TraceSpec) -> Result<String, LoadError> {
        if spec.name.is_none() {
            let name = spec.file.to_string_lossy();
            if self.traces.iter().any(|t| *t.name == *name) && !spec.file.exists() {
                return Ok(name.into_owned());
            }
        }
        let name = match &spec.name {
            Some(name) => name.clone(),
            None => spec
                .file
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .ok_or_else(|| {
                    LoadError::Usage(format!("`{}` is not a file", spec.file.display()))
                })?,
        };
        let file = TraceFile::open(&spec.file, None).map_err(LoadError::Trace)?;
        let open = OpenTrace {
            name: name.clone(),
            path: spec.file.clone(),
            topic: None,
            ros: None,
            file: Ok(Arc::new(Mutex::new(file))),
            error_span: None,
        };
        match self.traces.iter_mut().find(|t| t.name == name) {
            Some(existing) => *existing = open,
            None => self.traces.push(open),
        }
        Ok(name)
    }

    /// The trace a command means when none is named: the only one there is.
    /// With several, the error says them and then `pick`, how to name one.
    pub fn default_trace(&self, pick: &str) -> Result<String, LoadError> {
        match self.traces.as_slice() {
            [only] => Ok(only.name.clone()),
            [] => Err(LoadError::Usage(
                "no trace to use: pass one with `--trace [NAME=]FILE` or list it in `[traces]` of srtr.toml".into(),
            )),
            many => Err(LoadError::Usage(format!(
                "several traces ({}): {pick}",
                many.iter()
                    .map(|t| format!("`{}`", t.name))
                    .collect::<Vec<_>>()
                    .join(", ")
            ))),
        }
    }

    /// Adds a correction from the command line, replacing one at the same
    /// trace and timestep. The trace, the element and the state must exist.
    pub fn add_correction(
        &mut self,
        machine: &Machine,
        spec: &CorrectionSpec,
    ) -> Result<(), LoadError> {
        let trace = match &spec.trace {
            Some(name) => name.clone(),
            None => self.default_trace("say which one, as `TRACE:T=STATE`")?,
        };
        let Some(open) = self.traces.iter().find(|t| t.name == trace) else {
            return Err(self.not_loaded("--correct", &trace));
        };
        let t = self.timestep(
            &trace,
            spec.at,
            &match spec.at {
                At::Time(seconds) => format!("--correct {trace}@{seconds}"),
                At::Timestep(t) => format!("--correct {trace}:{t}"),
            },
        )?;
        let present = match self.element(&trace, t) {
            Ok(element) => element.is_some(),
            Err(error) => return Err(LoadError::Trace(error)),
        };
        if !present {
            let message = self.no_element(&trace, t).map_err(LoadError::Trace)?;
            return Err(LoadError::Usage(format!(
                "trace `{trace}` ({}) {message}",
                open.path.display(),
            )));
        }
        if machine.state_named(&spec.expect).is_none() {
            let states: Vec<String> = machine
                .states
                .iter()
                .map(|s| format!("`{}`", s.name))
                .collect();
            return Err(LoadError::Usage(format!(
                "`{}` is not a state of `{}`; expected one of {}",
                spec.expect,
                machine.name,
                states.join(", ")
            )));
        }
        self.added.retain(|a| !(a.trace == trace && a.t == t));
        self.added.push(Added {
            trace,
            t,
            expect: spec.expect.clone(),
            not: spec.not,
        });
        Ok(())
    }

    /// Adds a stretch of a trace to keep from the command line
    /// (`--keep NAME[@FROM..TO]`); the trace must be loaded.
    pub fn add_keep(&mut self, spec: &KeepSpec) -> Result<(), LoadError> {
        if !self.traces.iter().any(|t| t.name == spec.trace) {
            return Err(self.not_loaded("--keep", &spec.trace));
        }
        self.added_keeps.push(spec.clone());
        Ok(())
    }

    /// `flag` names a trace the session does not have: the error, with
    /// the traces it has.
    fn not_loaded(&self, flag: &str, trace: &str) -> LoadError {
        let names: Vec<String> = self
            .traces
            .iter()
            .map(|t| format!("`{}`", t.name))
            .collect();
        LoadError::Usage(format!(
            "{flag} names trace `{trace}`, which is not loaded (traces: {})",
            if names.is_empty() {
                "none".into()
            } else {
                names.join(", ")
            }
        ))
    }

    /// Every kept timestep (the project's `[[keep]]`s, then `--keep`s)
    /// bound to its element, walking each kept trace once in order. A
    /// stretch by time keeps the ticks from the last at or before `from`
    /// to the last at or before `to`. The first element that cannot be read
    /// or bound is the error, with its trace and `t`.
    pub fn keep_inputs(&self, machine: &Machine) -> Result<Vec<KeepInput>, ImpactError> {
        let mut stretches: Vec<(&str, Option<At>, Option<At>)> = self
            .project
            .iter()
            .flat_map(|p| &p.keeps)
            .map(|k| (k.trace.as_str(), k.from, k.to))
            .collect();
        stretches.extend(self.added_keeps.iter().map(|k| {
            (
                k.trace.as_str(),
                k.from.map(At::Timestep),
                k.to.map(At::Timestep),
            )
        }));
        let mut out: Vec<KeepInput> = Vec::new();
        let mut seen: std::collections::HashSet<(&str, u64)> = std::collections::HashSet::new();
        for (name, from, to) in stretches {
            let Some(Ok(mut file)) = self.file(name) else {
                continue;
            };
            let fail = |t, problem| ImpactError {
                trace: name.to_owned(),
                t,
                problem,
            };
            let bound = |at: Option<At>| -> Result<Option<u64>, ImpactError> {
                Ok(match at {
                    None => None,
                    Some(At::Timestep(t)) => Some(t),
                    Some(At::Time(seconds)) => Some(file.t_at_time(seconds).map_err(|why| {
                        fail(
                            None,
                            ElementProblem::Trace(TraceError {
                                path: PathBuf::new(),
                                line: None,
                                message: format!("[[keep]] of `{name}` at {seconds} s: {why}"),
                            }),
                        )
                    })?),
                })
            };
            let (lo, hi) = (bound(from)?, bound(to)?);
            for position in 0..file.len() {
                let element = match file.element_at(position) {
                    Ok(Some(element)) => element,
                    Ok(None) => break,
                    Err(error) => return Err(fail(None, ElementProblem::Trace(error))),
                };
                let t = element.t;
                if lo.is_some_and(|lo| t < lo) {
                    continue;
                }
                if hi.is_some_and(|hi| t > hi) {
                    break;
                }
                if !seen.insert((name, t)) {
                    continue;
                }
                let env = eval::bind(machine, &element)
                    .map_err(|error| fail(Some(t), ElementProblem::Eval(error)))?;
                out.push(KeepInput {
                    trace: name.to_owned(),
                    t,
                    env,
                });
            }
        }
        Ok(out)
    }

    /// The names of the traces that could be opened, in order.
    pub fn trace_names(&self) -> impl Iterator<Item = &str> + '_ {
        self.traces
            .iter()
            .filter(|t| t.file.is_ok())
            .map(|t| t.name.as_str())
    }

    /// The file of trace `name`, as the project or the command line gave it.
    pub fn trace_path(&self, name: &str) -> Option<&std::path::Path> {
        let open = self.traces.iter().find(|t| t.name == name)?;
        Some(&open.path)
    }

    /// The first and last `t` of trace `name`, if it is open and not empty.
    pub fn t_range(&self, name: &str) -> Option<(u64, u64)> {
        self.file(name)?.ok()?.t_range()
    }

    /// The range of `t` of trace `name` for messages: `t = 0..=8`, or `no
    /// elements`.
    pub fn range_text(&self, name: &str) -> String {
        match self.file(name) {
            Some(Ok(file)) => file.range_text(),
            _ => "no elements".to_owned(),
        }
    }

    /// The number of elements of trace `name` (0 when it is not open).
    pub fn len(&self, name: &str) -> usize {
        self.file(name).and_then(Result::ok).map_or(0, |f| f.len())
    }

    /// Every timestep of trace `name`, in order (none when it is not open).
    /// Costs a read of the whole index, and for MCAP of every chunk: for
    /// listing short traces, not for walking long ones.
    pub fn timesteps(&self, name: &str) -> Result<Vec<u64>, TraceError> {
        match self.file(name) {
            Some(Ok(mut file)) => file.timesteps(),
            _ => Ok(Vec::new()),
        }
    }

    /// The element of trace `name` at `t`: `Ok(None)` when the trace is not
    /// open or has no element there.
    pub fn element(&self, name: &str, t: u64) -> Result<Option<TraceElement>, TraceError> {
        match self.file(name) {
            Some(Ok(mut file)) => file.get(t),
            _ => Ok(None),
        }
    }

    /// Hands every element of trace `name` to `visit`, in order of `t`,
    /// through its reader (one chunk at a time): the complete elements of
    /// a ROS 2 recording, `t` kept. The number visited.
    pub fn walk(
        &self,
        name: &str,
        visit: &mut dyn FnMut(&TraceElement) -> Result<(), TraceError>,
    ) -> Result<usize, TraceError> {
        let Some(Ok(mut file)) = self.file(name) else {
            return Ok(0);
        };
        let mut count = 0;
        for position in 0..file.len() {
            let Some(element) = file.element_at(position)? else {
                break;
            };
            visit(&element)?;
            count += 1;
        }
        Ok(count)
    }

    /// The timesteps of trace `name` nearest to `t` below and above it.
    pub fn nearest(&self, name: &str, t: u64) -> Result<(Option<u64>, Option<u64>), TraceError> {
        match self.file(name) {
            Some(Ok(mut file)) => file.nearest(t),
            _ => Ok((None, None)),
        }
    }

    fn file(&self, name: &str) -> Option<Result<MutexGuard<'_, TraceFile>, ()>> {
        let open = self.traces.iter().find(|t| t.name == name)?;
        Some(match &open.file {
            Ok(lock) => Ok(lock.lock().unwrap_or_else(|poisoned| poisoned.into_inner())),
            Err(_) => Err(()),
        })
    }

    /// The project file's corrections as recorded, resolved or not (none
    /// without a project).
    pub fn recorded_corrections(&self) -> &[crate::project::Correction] {
        self.project.as_ref().map_or(&[], |p| &p.corrections)
    }

    /// The project file, when there is one.
    pub fn project(&self) -> Option<&Project> {
        self.project.as_ref()
    }

    /// The parameters file of the project's `[deploy]`, as read when the
    /// session was opened.
    pub fn deployed(&self) -> Option<&crate::deploy::ParamsFile> {
        self.deployed.as_ref()
    }

    /// The corrections that can be evaluated against `machine`: the
    /// project's in order, then the command line's.
    pub fn corrections(&self, machine: &Machine) -> Vec<Correction> {
        let mut all: Vec<Correction> = (0..self.project_len())
            .filter_map(|index| self.resolve(machine, index))
            .collect();
        all.extend(self.added.iter().filter_map(|a| {
            Some(Correction {
                origin: Origin::CommandLine,
                trace: a.trace.clone(),
                t: a.t,
                expected: a.expected(machine)?,
                note: None,
            })
        }));
        all
    }

    fn project_len(&self) -> usize {
        self.project.as_ref().map_or(0, |p| p.corrections.len())
    }

    /// Correction `index` of the project, if it can be evaluated and the
    /// command line does not replace it.
    fn resolve(&self, machine: &Machine, index: usize) -> Option<Correction> {
        let c = self.project.as_ref()?.corrections.get(index)?;
        let t = self.timestep_of(c)?;
        if self.added.iter().any(|a| a.trace == c.trace && a.t == t) {
            return None;
        }
        let expected = if c.expect_not.is_empty() {
            Expect::State(machine.state_named(&c.expect)?)
        } else {
            Expect::Not(
                c.expect_not
                    .iter()
                    .map(|(name, _)| machine.state_named(name))
                    .collect::<Option<Vec<StateId>>>()?,
            )
        };
        matches!(self.element(&c.trace, t), Ok(Some(_))).then(|| Correction {
            origin: Origin::Project { index },
            trace: c.trace.clone(),
            t,
            expected,
            note: c.note.clone(),
        })
    }

    /// The timestep of a correction of the project: its `t`, or the tick
    /// its `time` names (`None` when the trace is not open or has no tick
    /// there; [`Session::diagnostics`] says why).
    pub fn timestep_of(&self, correction: &crate::project::Correction) -> Option<u64> {
        match correction.at {
            At::Timestep(t) => Some(t),
            At::Time(seconds) => self.file(&correction.trace)?.ok()?.t_at_time(seconds).ok(),
        }
    }

    /// Seconds since the recording's first message of timestep `t` of
    /// trace `name`, for a ROS 2 recording.
    pub fn time_of(&self, name: &str, t: u64) -> Option<f64> {
        self.file(name)?.ok()?.time_of(t)
    }

    /// The timestep an editor selects first: the first correction that can
    /// be evaluated, else the first element of the first trace.
    pub fn default_selection(&self, machine: &Machine) -> Option<(String, u64)> {
        // The first that evaluates, reading elements only up to it.
        if let Some(c) = (0..self.project_len()).find_map(|i| self.resolve(machine, i)) {
            return Some((c.trace, c.t));
        }
        let name = self.trace_names().find(|n| self.t_range(n).is_some())?;
        Some((name.to_owned(), self.t_range(name)?.0))
    }

    /// The state the correction at `trace`/`t` expects, if there is one
    /// naming a state of `machine` (the command line's over the project's;
    /// the last, if several); `None` for one with `expect_not`, which
    /// names no single state.
    pub fn expected_at(&self, machine: &Machine, trace: &str, t: u64) -> Option<StateId> {
        let added = self
            .added
            .iter()
            .rev()
            .find(|a| a.trace == trace && a.t == t);
        let expect = match added {
            Some(a) if a.not => return None,
            Some(a) => &a.expect,
            None => {
                let c = self
                    .project
                    .as_ref()?
                    .corrections
                    .iter()
                    .rev()
                    .find(|c| c.trace == trace && self.timestep_of(c) == Some(t))?;
                if !c.expect_not.is_empty() {
                    return None;
                }
                &c.expect
            }
        };
        machine.state_named(expect)
    }
    /// The timestep `at` names in trace `name`: itself, or for a time the
    /// last tick at or before it (SPEC §5.1); `what` is how the user wrote
    /// it, for the error.
    pub fn timestep(&self, name: &str, at: At, what: &str) -> Result<u64, LoadError> {
        let seconds = match at {
            At::Timestep(t) => return Ok(t),
            At::Time(seconds) => seconds,
        };
        let Some(open) = self.traces.iter().find(|t| t.name == name) else {
            return Err(self.not_loaded(what, name));
        };
        match self.file(name) {
            Some(Ok(file)) => file.t_at_time(seconds).map_err(|why| {
                LoadError::Usage(format!(
                    "{what}: trace `{name}` ({}): {why}",
                    open.path.display()
                ))
            }),
            Some(Err(())) | None => Err(LoadError::Usage(format!(
                "{what} names trace `{name}`, which could not be opened"
            ))),
        }
    }

    /// The element of `trace` at `t`, bound to `machine`.
    pub fn env(&self, machine: &Machine, trace: &str, t: u64) -> Result<eval::Env, ElementProblem> {
        match self.element(trace, t).map_err(ElementProblem::Trace)? {
            Some(element) => eval::bind(machine, &element).map_err(ElementProblem::Eval),
            None => Err(ElementProblem::Trace(TraceError {
                path: self
                    .trace_path(trace)
                    .map(PathBuf::from)
                    .unwrap_or_default(),
                line: None,
                message: format!(
                    "trace `{trace}` {}",
                    self.no_element(trace, t).map_err(ElementProblem::Trace)?
                ),
            })),
        }
    }

    /// What to say when trace `trace` has no element at `t` (after its
    /// name): the range it has and the timesteps nearest to `t`.
    pub fn no_element(&self, trace: &str, t: u64) -> Result<String, TraceError> {
        let (below, above) = self.nearest(trace, t)?;
        let nearest: Vec<String> = [below, above]
            .into_iter()
            .flatten()
            .map(|t| format!("t={t}"))
            .collect();
        Ok(format!(
            "has no element at t={t} (it has {}{})",
            self.range_text(trace),
            if nearest.is_empty() {
                String::new()
            } else {
                format!("; nearest: {}", nearest.join(", "))
            }
        ))
    }

    /// Every correction bound to its element, for a repair; the first that
    /// cannot be bound is the error, with its correction.
    pub fn correction_inputs(
        &self,
        machine: &Machine,
    ) -> Result<Vec<CorrectionInput>, Box<(Correction, ElementProblem)>> {
        self.corrections(machine)
            .into_iter()
            .map(|c| match self.env(machine, &c.trace, c.t) {
                Ok(env) => Ok(CorrectionInput {
                    trace: c.trace.clone(),
                    t: c.t,
                    env,
                    expected: c.expected.clone(),
                }),
                Err(problem) => Err(Box::new((c, problem))),
            })
            .collect()
    }

    /// The other timesteps of every trace whose outcome changes from `old`
    /// to `new` values, each trace walked once through its reader in order
    /// of `t`. An MCAP trace is cut into stretches walked side by side, one
    /// reader each (opening one reads only the summary); a JSON Lines
    /// trace, whose opening reads the whole file, is walked by one.
    /// `progress(done, total)` is told every few thousand elements. An
    /// element that cannot be read or bound stops the count, with its trace
    /// and `t` (`None` when the reader cannot say which).
    pub fn impact(
        &self,
        machine: &Machine,
        old: &[f64],
        new: &[f64],
        corrections: &[Correction],
        progress: &mut dyn FnMut(usize, usize),
    ) -> Result<Vec<Impact>, ImpactError> {
        let mut corrected: HashMap<&str, Vec<u64>> = HashMap::new();
        for c in corrections {
            corrected.entry(c.trace.as_str()).or_default().push(c.t);
        }
        let total: usize = self.trace_names().map(|name| self.len(name)).sum();
        let done = AtomicUsize::new(0);
        let workers = std::thread::available_parallelism().map_or(1, |n| n.get().min(8));
        let mut impacts = Vec::new();
        for open in &self.traces {
            let Ok(lock) = &open.file else {
                continue;
            };
            let mut file = lock.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
            let name = open.name.as_str();
            let skip = corrected.get(name).map_or(&[][..], Vec::as_slice);
            let len = file.len();
            let readers: Vec<Result<TraceFile, TraceError>> = if workers > 1 && len >= 65_536 {
                (1..workers).map_while(|_| file.another_reader()).collect()
            } else {
                Vec::new()
            };
            let stretches = 1 + readers.len();
            let bounds: Vec<usize> = (0..=stretches).map(|i| len * i / stretches).collect();
            let count = |file: &mut TraceFile, from: usize, to: usize, report: &mut dyn FnMut()| {
                let mut count = ImpactCount::new(machine, old, new, name, skip.iter().copied());
                let fail = |t, problem| ImpactError {
                    trace: name.to_owned(),
                    t,
                    problem,
                };
                let mut pending = 0;
                let mut decoder = eval::Decoder::new(machine);
                let mut env = decoder.env();
                let has_json = file.has_json();
                for position in from..to {
                    // Straight from the JSON into `env` when the element
                    // binds cleanly; else (and for the corrections, which
                    // are not counted, and a ROS 2 recording, which has no
                    // JSON) read whole, which says what is wrong.
                    let decoded = match file.json_at(position) {
                        Ok(Some((t, json))) => (count.wants(t)
                            && decoder.decode(json, &mut env) == Some(t))
                        .then_some(t),
                        Ok(None) if has_json => break,
                        Ok(None) => None,
                        Err(error) => return Err(fail(None, ElementProblem::Trace(error))),
                    };
                    if let Some(t) = decoded {
                        count.visit(t, &env);
                    } else {
                        let element = match file.element_at(position) {
                            Ok(Some(element)) => element,
                            Ok(None) => break,
                            Err(error) => return Err(fail(None, ElementProblem::Trace(error))),
                        };
                        if count.wants(element.t) {
                            let env = eval::bind(machine, &element).map_err(|error| {
                                fail(Some(element.t), ElementProblem::Eval(error))
                            })?;
                            count.visit(element.t, &env);
                        }
                    }
                    pending += 1;
                    if pending == 4096 {
                        done.fetch_add(pending, Ordering::Relaxed);
                        pending = 0;
                        report();
                    }
                }
                done.fetch_add(pending, Ordering::Relaxed);
                Ok(count.finish())
            };
            let parts: Vec<Result<Impact, ImpactError>> = std::thread::scope(|scope| {
                let others: Vec<_> = readers
                    .into_iter()
                    .enumerate()
                    .map(|(i, reader)| {
                        let (from, to) = (bounds[i + 1], bounds[i + 2]);
                        let count = &count;
                        scope.spawn(move || {
                            let mut file = reader.map_err(|error| ImpactError {
                                trace: name.to_owned(),
                                t: None,
                                problem: ElementProblem::Trace(error),
                            })?;
                            count(&mut file, from, to, &mut || {})
                        })
                    })
                    .collect();
                let mut report = || progress(done.load(Ordering::Relaxed), total);
                let first = count(&mut file, bounds[0], bounds[1], &mut report);
                std::iter::once(first)
                    .chain(others.into_iter().map(|handle| {
                        handle.join().unwrap_or_else(|_| {
                            Err(ImpactError {
                                trace: name.to_owned(),
                                t: None,
                                problem: ElementProblem::Trace(TraceError {
                                    path: open.path.clone(),
                                    line: None,
                                    message: "internal error: a reader of the trace failed".into(),
                                }),
                            })
                        })
                    }))
                    .collect()
            });
            let mut whole = Impact {
                trace: name.to_owned(),
                examined: 0,
                changed: Vec::new(),
            };
            for part in parts {
                let part = part?;
                whole.examined += part.examined;
                whole.changed.extend(part.changed);
            }
            impacts.push(whole);
        }
        progress(done.load(Ordering::Relaxed), total);
        Ok(impacts)
    }
}

/// An element the impact count could not read or bind: its trace, and its
/// `t` when the reader can say.
#[derive(Debug)]
pub struct ImpactError {
    pub trace: String,
    pub t: Option<u64>,
    pub problem: ElementProblem,
}

#[cfg(test)]
mod tests {
    use std::collections::BTreeMap;

    use super::*;
    use crate::trace::{TraceFormat, TraceValue, TraceWriter};

    const MACHINE: &str = "machine M {
  states A, B;
  input x: num;
  param p = 5;
  transition {
    if (x > p) { return B; }
    return A;
  }
}
";

    /// A project of `MACHINE` whose trace `run` has `len` elements with
    /// `x = t % 10`, in `format`, and corrections at `corrected`.
    fn project(dir: &std::path::Path, format: TraceFormat, len: u64, corrected: &[u64]) -> Session {
        let name = match format {
            TraceFormat::Jsonl => "run.jsonl",
            TraceFormat::Mcap => "run.mcap",
        };
        let mut writer = TraceWriter::create(&dir.join(name), format, None, None).expect("creates");
        for t in 0..len {
            writer
                .write(&TraceElement {
                    t,
                    state: "A".into(),
                    inputs: BTreeMap::from([("x".to_owned(), TraceValue::Num((t % 10) as f64))]),
                    vars: BTreeMap::new(),
                    stamp: None,
                })
                .expect("writes");
        }
        writer.finish().expect("finishes");
        let mut toml = format!("machine = \"m.rsm\"\n[traces]\nrun = \"{name}\"\n");
        for t in corrected {
            toml += &format!("[[corrections]]\ntrace = \"run\"\nt = {t}\nexpect = \"B\"\n");
        }
        let path = dir.join("srtr.toml");
        let project = crate::project::parse(&path, &toml).expect("parses");
        Session::open(project)
    }

    /// The count is the same whether a trace is walked by one reader or cut
    /// into stretches walked side by side, and it skips the corrections.
    #[test]
    fn the_impact_count_walks_every_element_once() {
        let machine = crate::analyze(MACHINE).machine.expect("a machine");
        let old = machine.param_values();
        let new = vec![3.0];
        let corrected = [4, 70_004, 99_999];
        // Both long enough to be walked in stretches side by side.
        for (format, len) in [(TraceFormat::Mcap, 100_000), (TraceFormat::Jsonl, 100_000)] {
            let dir = tempfile::tempdir().expect("a temporary folder");
            let session = project(dir.path(), format, len, &corrected);
            let corrections = session.corrections(&machine);
            let expected_corrections = corrected.iter().filter(|t| **t < len).count();
            assert_eq!(corrections.len(), expected_corrections);
            let mut reported = Vec::new();
            let impact = session
                .impact(&machine, &old, &new, &corrections, &mut |done, total| {
                    reported.push((done, total))
                })
                .expect("counts");
            // x = 4 and x = 5 go from A to B: every t ending in 4 or 5.
            let changed: Vec<u64> = (0..len)
                .filter(|t| matches!(t % 10, 4 | 5) && !corrected.contains(t))
                .collect();
            assert_eq!(impact.len(), 1);
            assert_eq!(impact[0].trace, "run");
            assert_eq!(impact[0].examined, len as usize - expected_corrections);
            assert_eq!(impact[0].changed, changed, "{format:?}");
            assert_eq!(reported.last(), Some(&(len as usize, len as usize)));
        }
    }
}
