//! A project held open: its parsed `srtr.toml` and its traces opened for
//! random access by `t`, so that the corrections can be checked and
//! evaluated against any version of the machine, saved or not.
//!
//! The check gate ([`crate::gate`]) opens one per project file; the language
//! server keeps one per project and reopens it when the project file or a
//! trace changes. Traces are never read whole: a correction or a selected
//! timestep reads one element (one chunk of an MCAP file). Nothing here
//! runs a solver or renders anything.

use std::path::Path;
use std::sync::{Arc, Mutex};

use crate::diagnostic::{Code, Diagnostic};
use crate::eval::{self, EvalError};
use crate::machine::{Machine, StateId};
use crate::project::{Project, Timestep};
use crate::repair::CorrectionInput;
use crate::span::Span;
use crate::trace::{TraceElement, TraceError, TraceFile};

/// A project with its traces open.
#[derive(Debug)]
pub struct Session {
    pub project: Project,
    traces: Vec<OpenTrace>,
}

#[derive(Debug)]
struct OpenTrace {
    name: String,
    path: std::path::PathBuf,
    topic: Option<String>,
    /// The reader, behind a lock because a lookup moves its cache; shared
    /// with the next session of the same project when the trace stays.
    file: Result<Arc<Mutex<TraceFile>>, TraceError>,
}

/// A correction of the project that names a readable trace, an element that
/// exists and a state of the machine.
#[derive(Clone, Debug, PartialEq)]
pub struct ResolvedCorrection {
    /// Its position among the project's `[[corrections]]` (0-based).
    pub index: usize,
    pub trace: String,
    pub t: u64,
    pub expected: StateId,
}

/// Why a correction could not be evaluated.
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
                            && t.file.is_ok()
                    })
                });
                OpenTrace {
                    name: reference.name.clone(),
                    path: reference.path.clone(),
                    topic: reference.topic.clone(),
                    file: match kept {
                        Some(t) => t.file.clone(),
                        None => TraceFile::open(&reference.path, reference.topic.as_deref())
                            .map(|f| Arc::new(Mutex::new(f))),
                    },
                }
            })
            .collect();
        Session { project, traces }
    }

    /// The names of the traces that could be opened, in project order.
    pub fn trace_names(&self) -> impl Iterator<Item = &str> + '_ {
        self.traces
            .iter()
            .filter(|t| t.file.is_ok())
            .map(|t| t.name.as_str())
    }

    /// The first and last `t` of trace `name`, if it is open and not empty.
    pub fn t_range(&self, name: &str) -> Option<(u64, u64)> {
        self.file(name)?.ok()?.t_range()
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

    fn file(&self, name: &str) -> Option<Result<std::sync::MutexGuard<'_, TraceFile>, ()>> {
        let open = self.traces.iter().find(|t| t.name == name)?;
        Some(match &open.file {
            Ok(lock) => Ok(lock.lock().unwrap_or_else(|poisoned| poisoned.into_inner())),
            Err(_) => Err(()),
        })
    }

    /// The corrections that can be evaluated against `machine`, in project
    /// order.
    pub fn corrections(&self, machine: &Machine) -> Vec<ResolvedCorrection> {
        (0..self.project.corrections.len())
            .filter_map(|index| self.resolve(machine, index))
            .collect()
    }

    /// Correction `index` of the project, if it can be evaluated.
    fn resolve(&self, machine: &Machine, index: usize) -> Option<ResolvedCorrection> {
        let c = self.project.corrections.get(index)?;
        let expected = machine.state_named(&c.expect)?;
        matches!(self.element(&c.trace, c.t), Ok(Some(_))).then(|| ResolvedCorrection {
            index,
            trace: c.trace.clone(),
            t: c.t,
            expected,
        })
    }

    /// The timestep an editor selects first: the first correction that can
    /// be evaluated, else the first element of the first trace.
    pub fn default_selection(&self, machine: &Machine) -> Option<(String, u64)> {
        // The first that evaluates, reading elements only up to it.
        if let Some(c) = (0..self.project.corrections.len()).find_map(|i| self.resolve(machine, i))
        {
            return Some((c.trace, c.t));
        }
        let name = self.trace_names().find(|n| self.t_range(n).is_some())?;
        Some((name.to_owned(), self.t_range(name)?.0))
    }

    /// The state the project's correction at `trace`/`t` expects, if there
    /// is one naming a state of `machine` (the last, if several).
    pub fn expected_at(&self, machine: &Machine, trace: &str, t: u64) -> Option<StateId> {
        self.project
            .corrections
            .iter()
            .rev()
            .find(|c| c.trace == trace && c.t == t)
            .and_then(|c| machine.state_named(&c.expect))
    }

    /// The element of `trace` at `t`, bound to `machine`.
    pub fn env(&self, machine: &Machine, trace: &str, t: u64) -> Result<eval::Env, ElementProblem> {
        match self.element(trace, t).map_err(ElementProblem::Trace)? {
            Some(element) => eval::bind(machine, &element).map_err(ElementProblem::Eval),
            None => Err(ElementProblem::Trace(TraceError {
                path: self
                    .project
                    .traces
                    .iter()
                    .find(|r| r.name == trace)
                    .map(|r| r.path.clone())
                    .unwrap_or_default(),
                line: None,
                message: format!("trace `{trace}` has no element at t={t}"),
            })),
        }
    }

    /// Every resolved correction bound to its element, for a repair; the
    /// first that cannot be bound is the error, with its correction.
    pub fn correction_inputs(
        &self,
        machine: &Machine,
    ) -> Result<Vec<CorrectionInput>, (ResolvedCorrection, ElementProblem)> {
        self.corrections(machine)
            .into_iter()
            .map(|c| match self.env(machine, &c.trace, c.t) {
                Ok(env) => Ok(CorrectionInput {
                    trace: c.trace.clone(),
                    t: c.t,
                    env,
                    expected: c.expected,
                }),
                Err(problem) => Err((c, problem)),
            })
            .collect()
    }

    /// The project's problems and violated corrections against `machine`
    /// (SPEC §7), every one at its place in `srtr.toml`, sorted; and the
    /// number of corrections evaluated. Without a runnable machine only
    /// the traces are checked.
    pub fn diagnostics(&self, machine: Option<&Machine>) -> (Vec<Diagnostic>, usize) {
        let mut diagnostics = Vec::new();
        let directory = self.project.path.parent().unwrap_or(Path::new(""));
        for (open, reference) in self.traces.iter().zip(&self.project.traces) {
            if let Err(error) = &open.file {
                // Paths as the project file writes them.
                let mut error = error.clone();
                if let Ok(relative) = error.path.strip_prefix(directory) {
                    error.path = relative.to_path_buf();
                }
                diagnostics.push(invalid(
                    reference.span,
                    format!("cannot read trace `{}`: {error}", reference.name),
                ));
            }
        }
        let Some(machine) = machine else {
            return (diagnostics, 0);
        };
        let readable = |name: &str| self.traces.iter().any(|t| t.name == name && t.file.is_ok());
        // A correction of a trace that could not be read is not blamed for it.
        let unreadable: Vec<Span> = self
            .project
            .corrections
            .iter()
            .filter(|c| !readable(&c.trace) && self.traces.iter().any(|t| t.name == c.trace))
            .map(|c| c.trace_span)
            .collect();
        let mut lookup = |name: &str, t: u64| -> Option<Timestep> {
            let file = self.file(name)?.ok();
            let mut file = file?;
            Some(match file.get(t) {
                Ok(Some(_)) => Timestep::Present,
                // An unreadable element is reported when it is evaluated.
                Err(_) => Timestep::Present,
                Ok(None) => Timestep::Missing {
                    range: file.t_range(),
                    nearest: file.nearest(t),
                },
            })
        };
        let loaded: Vec<&str> = self.trace_names().collect();
        for error in self
            .project
            .check_corrections_with(machine, &loaded, &mut lookup)
        {
            let span = error.span.unwrap_or_default();
            if !unreadable.contains(&span) {
                diagnostics.push(invalid(span, error.message));
            }
        }
        let broken: Vec<Span> = diagnostics.iter().map(|d| d.span).collect();
        let params = machine.param_values();
        let mut evaluated = 0;
        for correction in &self.project.corrections {
            let spans = [
                correction.trace_span,
                correction.t_span,
                correction.expect_span,
            ];
            if !readable(&correction.trace) || spans.iter().any(|s| broken.contains(s)) {
                continue;
            }
            let Some(expected) = machine.state_named(&correction.expect) else {
                continue;
            };
            let at = format!("{} t={}", correction.trace, correction.t);
            let result = match self.env(machine, &correction.trace, correction.t) {
                Ok(env) => eval::next_state(machine, &params, &env).map_err(ElementProblem::Eval),
                Err(problem) => Err(problem),
            };
            evaluated += 1;
            match result {
                Ok(actual) if actual == expected => {}
                Ok(actual) => {
                    let mut d = Diagnostic::error(
                        Code::ViolatedCorrection,
                        correction.expect_span,
                        format!(
                            "correction violated: at {at} the machine returns `{}`, not `{}`",
                            machine.state(actual).name,
                            correction.expect
                        ),
                    )
                    .with_span_label(format!(
                        "expected here; the machine returns `{}`",
                        machine.state(actual).name
                    ))
                    .with_label(correction.span, "this correction");
                    if let Some(note) = &correction.note {
                        d = d.with_note(format!("the correction says: {note}"));
                    }
                    diagnostics.push(d.with_note(
                        "the current parameters break it; `srtr repair` finds values that satisfy it",
                    ));
                }
                Err(ElementProblem::Trace(error)) => {
                    let mut error = error;
                    if let Ok(relative) = error.path.strip_prefix(directory) {
                        error.path = relative.to_path_buf();
                    }
                    diagnostics.push(
                        invalid(
                            correction.t_span,
                            format!("cannot read the element at {at}: {error}"),
                        )
                        .with_label(correction.span, "this correction"),
                    );
                }
                Err(ElementProblem::Eval(error)) => {
                    diagnostics.push(
                        Diagnostic::error(
                            Code::ViolatedCorrection,
                            correction.t_span,
                            format!("correction violated: at {at} the machine fails: {error}"),
                        )
                        .with_label(correction.span, "this correction"),
                    );
                }
            }
        }
        diagnostics.sort_by_key(|d| (d.span.start, d.span.end));
        (diagnostics, evaluated)
    }
}

fn invalid(span: Span, message: impl Into<String>) -> Diagnostic {
    Diagnostic::error(Code::InvalidProject, span, message)
}
