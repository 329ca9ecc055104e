//! A machine with everything around it: its source and analysis, its
//! project file (if any), the traces, and the corrections resolved against
//! both. The CLI's `params`, `residual` and `repair` (and the server) start
//! here, so they agree on what a PATH means and on every error.
//!
//! PATH may be a `.rsm` file (its project is found by walking up, and used
//! when it names this machine), a `srtr.toml`, or a directory holding one.

use std::fmt;
use std::path::{Path, PathBuf};
use std::str::FromStr;

use crate::check::{Analysis, analyze};
use crate::diagnostic::Diagnostic;
use crate::eval::{self, EvalError};
use crate::machine::{Machine, StateId};
use crate::project::{self, Project, ProjectError};
use crate::repair::{CorrectionInput, Options, TraceSteps};
use crate::trace::{self, Trace, TraceError};

/// Where a correction came from.
#[derive(Clone, Debug, PartialEq)]
pub enum Origin {
    /// `[[corrections]]` number `index` (0-based) of the project file.
    Project { index: usize },
    /// `--correct` on the command line.
    CommandLine,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Correction {
    pub trace: String,
    pub t: u64,
    pub expected: StateId,
    pub note: Option<String>,
    pub origin: Origin,
}

#[derive(Debug)]
pub struct Workspace {
    pub machine_path: PathBuf,
    pub source: String,
    pub analysis: Analysis,
    pub project: Option<Project>,
    /// By name, project traces first, in order.
    pub traces: Vec<(String, Trace)>,
    pub corrections: Vec<Correction>,
    /// `[repair]` of the project, with defaults.
    pub options: Options,
}

/// Why a workspace cannot be used. Each says which file and where.
#[derive(Debug)]
pub enum LoadError {
    /// A file that cannot be read, or a PATH that is not what was expected.
    Io {
        path: PathBuf,
        message: String,
    },
    Project(ProjectError),
    /// Several problems with the project's corrections.
    Corrections(Vec<ProjectError>),
    Trace(TraceError),
    /// The machine has errors; they are the diagnostics with error severity.
    Machine {
        path: PathBuf,
        source: String,
        diagnostics: Vec<Diagnostic>,
    },
    /// A trace element that does not fit the machine (missing or ill-typed
    /// input, unknown state), or on which the machine fails.
    Element(Box<ElementError>),
    /// A command-line argument that does not make sense here.
    Usage(String),
}

impl fmt::Display for LoadError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            LoadError::Io { path, message } => write!(f, "{}: {message}", path.display()),
            LoadError::Project(error) => write!(f, "{error}"),
            LoadError::Corrections(errors) => {
                for (i, error) in errors.iter().enumerate() {
                    if i > 0 {
                        writeln!(f)?;
                    }
                    write!(f, "{error}")?;
                }
                Ok(())
            }
            LoadError::Trace(error) => write!(f, "{error}"),
            LoadError::Machine { path, .. } => {
                write!(f, "{}: the machine has errors", path.display())
            }
            LoadError::Element(e) => {
                write!(f, "{}: t={}: {}", e.trace_path.display(), e.t, e.error)
            }
            LoadError::Usage(message) => f.write_str(message),
        }
    }
}

impl std::error::Error for LoadError {}

/// A trace element the machine cannot run on.
#[derive(Debug)]
pub struct ElementError {
    pub trace: String,
    pub trace_path: PathBuf,
    pub t: u64,
    pub machine_path: PathBuf,
    /// The machine's source, which `error.span` points into.
    pub source: String,
    pub error: EvalError,
}

/// `--trace [NAME=]FILE`, or the name of a project trace.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TraceSpec {
    pub name: Option<String>,
    pub file: PathBuf,
}

impl FromStr for TraceSpec {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        if s.is_empty() {
            return Err("expected `[NAME=]FILE`".into());
        }
        Ok(match s.split_once('=') {
            Some((name, file)) if is_name(name) && !file.is_empty() => TraceSpec {
                name: Some(name.to_owned()),
                file: PathBuf::from(file),
            },
            _ => TraceSpec {
                name: None,
                file: PathBuf::from(s),
            },
        })
    }
}

/// `--correct [NAME:]T=STATE`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct CorrectionSpec {
    pub trace: Option<String>,
    pub t: u64,
    pub expect: String,
}

impl FromStr for CorrectionSpec {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let expected = "expected `[TRACE:]T=STATE`, e.g. `run1:5=KICK`";
        let (left, state) = s
            .split_once('=')
            .ok_or_else(|| format!("{expected}; found no `=`"))?;
        let (trace, t) = match left.rsplit_once(':') {
            Some((trace, t)) => (Some(trace), t),
            None => (None, left),
        };
        if let Some(trace) = trace
            && !is_name(trace)
        {
            return Err(format!("{expected}; `{trace}` is not a trace name"));
        }
        let t = t
            .trim()
            .parse::<u64>()
            .map_err(|_| format!("{expected}; `{t}` is not a non-negative integer timestep"))?;
        let state = state.trim();
        if !is_name(state) {
            return Err(format!("{expected}; `{state}` is not a state name"));
        }
        Ok(CorrectionSpec {
            trace: trace.map(str::to_owned),
            t,
            expect: state.to_owned(),
        })
    }
}

fn is_name(s: &str) -> bool {
    let mut chars = s.chars();
    chars
        .next()
        .is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
}

/// Reads a trace file, by its extension: JSON Lines (`.jsonl`, `.ndjson`)
/// or MCAP (`.mcap`, on `topic` or the default `/srtr/trace`).
pub fn read_trace(path: &Path, topic: Option<&str>) -> Result<Trace, LoadError> {
    match path.extension().and_then(|e| e.to_str()) {
        Some("jsonl") | Some("ndjson") => trace::read_jsonl(path).map_err(LoadError::Trace),
        Some("mcap") => trace::read_mcap(path, topic).map_err(LoadError::Trace),
        _ => Err(LoadError::Io {
            path: path.to_owned(),
            message: "expected a trace file ending in `.jsonl` or `.mcap`".into(),
        }),
    }
}

impl Workspace {
    /// Opens PATH: the machine, its project (when there is one) and the
    /// project's traces, with the corrections checked.
    pub fn open(path: &Path) -> Result<Workspace, LoadError> {
        let io = |message: String| LoadError::Io {
            path: path.to_owned(),
            message,
        };
        let (machine_path, project) = if path.is_dir() {
            let file = path.join(project::FILE_NAME);
            if !file.is_file() {
                return Err(io(format!(
                    "no `{}` in this directory; pass a `.rsm` file or a directory with a project file",
                    project::FILE_NAME
                )));
            }
            let project = project::load(&file).map_err(LoadError::Project)?;
            (project.machine.clone(), Some(project))
        } else if path.file_name().is_some_and(|n| n == project::FILE_NAME) {
            let project = project::load(path).map_err(LoadError::Project)?;
            (project.machine.clone(), Some(project))
        } else if path.extension().is_some_and(|e| e == "rsm") {
            // Not `is_file`: a FIFO or a device is refused by the read,
            // which says what it is.
            if !path.exists() {
                return Err(io("no such file".into()));
            }
            let project = match project::find(path) {
                Some(file) => {
                    let project = project::load(&file).map_err(LoadError::Project)?;
                    let same = std::fs::canonicalize(path).ok()
                        == std::fs::canonicalize(&project.machine).ok();
                    same.then_some(project)
                }
                None => None,
            };
            (path.to_owned(), project)
        } else if !path.exists() {
            return Err(io("no such file or directory".into()));
        } else {
            return Err(io(
                "expected a `.rsm` file, a `srtr.toml` or a directory holding one".into(),
            ));
        };
        let source = read_source(&machine_path)?;
        let analysis = analyze(&source);
        let mut traces = Vec::new();
        if let Some(project) = &project {
            for trace in &project.traces {
                traces.push((
                    trace.name.clone(),
                    read_trace(&trace.path, trace.topic.as_deref())?,
                ));
            }
        }
        let options = project
            .as_ref()
            .map(|p| p.repair.options())
            .unwrap_or_default();
        let mut workspace = Workspace {
            machine_path,
            source,
            analysis,
            project,
            traces,
            corrections: Vec::new(),
            options,
        };
        if let (Some(project), Some(machine)) = (&workspace.project, workspace.analysis.runnable())
        {
            let errors = project.check_corrections(machine, &workspace.traces);
            if !errors.is_empty() {
                return Err(LoadError::Corrections(errors));
            }
            workspace.corrections = project
                .corrections
                .iter()
                .enumerate()
                .filter_map(|(index, c)| {
                    Some(Correction {
                        trace: c.trace.clone(),
                        t: c.t,
                        expected: machine.state_named(&c.expect)?,
                        note: c.note.clone(),
                        origin: Origin::Project { index },
                    })
                })
                .collect();
        }
        Ok(workspace)
    }

    /// The machine, if it has no errors.
    pub fn machine(&self) -> Result<&Machine, LoadError> {
        self.analysis.runnable().ok_or_else(|| LoadError::Machine {
            path: self.machine_path.clone(),
            source: self.source.clone(),
            diagnostics: self
                .analysis
                .diagnostics
                .iter()
                .filter(|d| d.is_error())
                .cloned()
                .collect(),
        })
    }

    /// Adds a trace from the command line; returns its name. A spec without
    /// `NAME=` that names a project trace selects it; otherwise the file's
    /// stem is the name.
    pub fn add_trace(&mut self, spec: &TraceSpec) -> Result<String, LoadError> {
        if spec.name.is_none() {
            let name = spec.file.to_string_lossy();
            if self.traces.iter().any(|(n, _)| *n == name) && !spec.file.exists() {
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
        let trace = read_trace(&spec.file, None)?;
        match self.traces.iter_mut().find(|(n, _)| *n == name) {
            Some(existing) => existing.1 = trace,
            None => self.traces.push((name.clone(), trace)),
        }
        Ok(name)
    }

    /// The trace named `name`.
    pub fn trace(&self, name: &str) -> Option<&Trace> {
        self.traces.iter().find(|(n, _)| n == name).map(|(_, t)| t)
    }

    /// The trace a spec without a name means: the only one there is.
    pub fn default_trace(&self) -> Result<String, LoadError> {
        match self.traces.as_slice() {
            [(name, _)] => Ok(name.clone()),
            [] => Err(LoadError::Usage(
                "no trace to use: pass one with `--trace [NAME=]FILE` or list it in `[traces]` of srtr.toml".into(),
            )),
            many => Err(LoadError::Usage(format!(
                "several traces ({}): say which one, as `TRACE:T=STATE`",
                many.iter()
                    .map(|(n, _)| format!("`{n}`"))
                    .collect::<Vec<_>>()
                    .join(", ")
            ))),
        }
    }

    /// Adds a correction from the command line, replacing one the project
    /// has at the same trace and timestep.
    pub fn add_correction(&mut self, spec: &CorrectionSpec) -> Result<(), LoadError> {
        let machine = self.machine()?;
        let trace = match &spec.trace {
            Some(name) => name.clone(),
            None => self.default_trace()?,
        };
        let Some(recorded) = self.trace(&trace) else {
            let names: Vec<String> = self.traces.iter().map(|(n, _)| format!("`{n}`")).collect();
            return Err(LoadError::Usage(format!(
                "--correct names trace `{trace}`, which is not loaded (traces: {})",
                if names.is_empty() {
                    "none".into()
                } else {
                    names.join(", ")
                }
            )));
        };
        if recorded.get(spec.t).is_none() {
            return Err(LoadError::Usage(format!(
                "trace `{trace}` ({}) has no element at t={} (it has {})",
                recorded.path().display(),
                spec.t,
                recorded.range_text()
            )));
        }
        let expected = machine.state_named(&spec.expect).ok_or_else(|| {
            let states: Vec<String> = machine
                .states
                .iter()
                .map(|s| format!("`{}`", s.name))
                .collect();
            LoadError::Usage(format!(
                "`{}` is not a state of `{}`; expected one of {}",
                spec.expect,
                machine.name,
                states.join(", ")
            ))
        })?;
        self.corrections
            .retain(|c| !(c.trace == trace && c.t == spec.t));
        self.corrections.push(Correction {
            trace,
            t: spec.t,
            expected,
            note: None,
            origin: Origin::CommandLine,
        });
        Ok(())
    }

    /// `error` of the machine at `trace`/`t`, with the places to show.
    pub fn element_error(&self, trace: &str, t: u64, error: EvalError) -> LoadError {
        LoadError::Element(Box::new(ElementError {
            trace: trace.to_owned(),
            trace_path: self
                .trace(trace)
                .map(|tr| tr.path().to_owned())
                .unwrap_or_default(),
            t,
            machine_path: self.machine_path.clone(),
            source: self.source.clone(),
            error,
        }))
    }

    /// The element at `trace`/`t` bound to the machine.
    pub fn env(&self, trace: &str, t: u64) -> Result<eval::Env, LoadError> {
        let machine = self.machine()?;
        let element = self
            .trace(trace)
            .and_then(|tr| tr.get(t))
            .ok_or_else(|| LoadError::Usage(format!("trace `{trace}` has no element at t={t}")))?;
        eval::bind(machine, element).map_err(|error| self.element_error(trace, t, error))
    }

    /// Every correction, bound to its element.
    pub fn correction_inputs(&self) -> Result<Vec<CorrectionInput>, LoadError> {
        self.corrections
            .iter()
            .map(|c| {
                Ok(CorrectionInput {
                    trace: c.trace.clone(),
                    t: c.t,
                    env: self.env(&c.trace, c.t)?,
                    expected: c.expected,
                })
            })
            .collect()
    }

    /// Every element of every trace, bound, for the impact count.
    pub fn trace_steps(&self) -> Result<Vec<TraceSteps>, LoadError> {
        let machine = self.machine()?;
        self.traces
            .iter()
            .map(|(name, trace)| {
                let steps = trace
                    .iter()
                    .map(|element| {
                        eval::bind(machine, element)
                            .map(|env| (element.t, env))
                            .map_err(|error| self.element_error(name, element.t, error))
                    })
                    .collect::<Result<Vec<_>, _>>()?;
                Ok(TraceSteps {
                    name: name.clone(),
                    steps,
                })
            })
            .collect()
    }
}

fn read_source(path: &Path) -> Result<String, LoadError> {
    let bytes =
        crate::source_file::read_bytes(path, crate::source_file::Kind::Machine).map_err(|e| {
            LoadError::Io {
                path: path.to_owned(),
                message: format!("cannot read the machine: {e}"),
            }
        })?;
    String::from_utf8(bytes).map_err(|e| LoadError::Io {
        path: path.to_owned(),
        message: format!(
            "not UTF-8 text (invalid byte at offset {})",
            e.utf8_error().valid_up_to()
        ),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trace_specs() {
        assert_eq!(
            "run1=traces/a.jsonl".parse::<TraceSpec>(),
            Ok(TraceSpec {
                name: Some("run1".into()),
                file: "traces/a.jsonl".into()
            })
        );
        assert_eq!(
            "traces/a=b.jsonl".parse::<TraceSpec>(),
            Ok(TraceSpec {
                name: None,
                file: "traces/a=b.jsonl".into()
            })
        );
    }

    #[test]
    fn correction_specs() {
        assert_eq!(
            "run1:5=KICK".parse::<CorrectionSpec>(),
            Ok(CorrectionSpec {
                trace: Some("run1".into()),
                t: 5,
                expect: "KICK".into()
            })
        );
        assert_eq!(
            "7=GOTO".parse::<CorrectionSpec>(),
            Ok(CorrectionSpec {
                trace: None,
                t: 7,
                expect: "GOTO".into()
            })
        );
        let error = "run1:x=KICK".parse::<CorrectionSpec>().expect_err("bad t");
        assert!(
            error.contains("`x` is not a non-negative integer timestep"),
            "{error}"
        );
        assert!("5".parse::<CorrectionSpec>().is_err());
        assert!("5=".parse::<CorrectionSpec>().is_err());
    }

    #[test]
    fn opens_the_fig3_sample() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../samples/fig3");
        let workspace = Workspace::open(&dir).expect("opens");
        assert_eq!(workspace.traces.len(), 1);
        assert_eq!(workspace.corrections.len(), 1);
        let inputs = workspace.correction_inputs().expect("binds");
        assert_eq!(inputs[0].t, 5);
    }
}
