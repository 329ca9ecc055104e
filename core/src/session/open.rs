//! Opening a PATH: a `.rsm` file (its project is found by walking up, and
//! used when it names this machine), a `srtr.toml`, or a folder holding
//! one. The machine is read and analysed, the project's traces opened for
//! random access, and the corrections checked against both.

use std::path::{Path, PathBuf};

use super::{ElementError, ElementProblem, LoadError, Session};
use crate::boundary;
use crate::check::{Analysis, analyze};
use crate::eval::{self, EvalError};
use crate::machine::Machine;
use crate::project::{self, Project, ProjectError};
use crate::repair::{CorrectionInput, Impact};
use crate::source_file::{self, Kind};

/// A PATH opened: its machine, and the session around it.
#[derive(Debug)]
pub struct Opened {
    pub machine_path: PathBuf,
    pub source: String,
    pub analysis: Analysis,
    pub session: Session,
}

/// Reads and parses the project file at `path`: its text (empty when it
/// cannot be read), which the errors' spans point into, and the project or
/// every error of it (at least one). The gate, the server and [`open`]
/// read project files only through this (or [`parse_project`], for the
/// editor's text).
pub fn read_project(path: &Path) -> (String, Result<Project, Vec<ProjectError>>) {
    match source_file::read_text(path, Kind::Project) {
        Ok(text) => {
            let project = parse_project(path, &text);
            (text, project)
        }
        Err(error) => (
            String::new(),
            Err(vec![ProjectError {
                path: path.to_owned(),
                span: None,
                line_col: None,
                message: format!("cannot read the project file: {error}"),
            }]),
        ),
    }
}

/// Parses `text`, the project file at `path`, checks that every path it
/// names stays inside its repository ([`boundary::confine`]), and reads
/// its corrections file, if it names one. Blocking.
pub fn parse_project(path: &Path, text: &str) -> Result<Project, Vec<ProjectError>> {
    let mut project = project::parse_all(path, text)?;
    let outside = boundary::confine(&project);
    if !outside.is_empty() {
        return Err(outside);
    }
    project::corrections_file::read(&mut project).map_err(|error| vec![error])?;
    Ok(project)
}

fn project_at(path: &Path) -> Result<Project, LoadError> {
    read_project(path).1.map_err(LoadError::Project)
}

/// PATH's machine, read and analysed, and its project, found as [`open`]
/// finds them, with the project's traces not opened nor its corrections
/// checked: what `srtr trace map` needs to map a new recording beside
/// traces that may be broken.
#[derive(Debug)]
pub struct Located {
    pub machine_path: PathBuf,
    pub source: String,
    pub analysis: Analysis,
    pub project: Option<Project>,
}

impl Located {
    /// The machine, if it has no errors.
    pub fn machine(&self) -> Result<&Machine, LoadError> {
        runnable(&self.machine_path, &self.source, &self.analysis)
    }
}

/// Opens PATH: the machine, its project (when there is one) and the
/// project's traces, with the corrections checked when the machine runs.
pub fn open(path: &Path) -> Result<Opened, LoadError> {
    let Located {
        machine_path,
        source,
        analysis,
        project,
    } = locate(path)?;
    let session = match project {
        Some(project) => Session::open(project),
        None => Session::bare(),
    };
    if let Some(error) = session.unreadable_trace() {
        return Err(LoadError::Trace(error.clone()));
    }
    let opened = Opened {
        machine_path,
        source,
        analysis,
        session,
    };
    if let Some(machine) = opened.analysis.runnable() {
        let errors = opened.session.check_corrections(machine);
        if !errors.is_empty() {
            return Err(LoadError::Project(errors));
        }
    }
    Ok(opened)
}

/// Finds and reads PATH's machine and project ([`Located`]).
pub fn locate(path: &Path) -> Result<Located, LoadError> {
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
        let project = project_at(&file)?;
        (project.machine.clone(), Some(project))
    } else if path.file_name().is_some_and(|n| n == project::FILE_NAME) {
        let project = project_at(path)?;
        (project.machine.clone(), Some(project))
    } else if path.extension().is_some_and(|e| e == "rsm") {
        // Not `is_file`: a FIFO or a device is refused by the read, which
        // says what it is.
        if !path.exists() {
            return Err(io("no such file".into()));
        }
        let project = match project::find(path) {
            Some(file) => {
                let project = project_at(&file)?;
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
    let source = read_machine(&machine_path)?;
    let analysis = analyze(&source);
    Ok(Located {
        machine_path,
        source,
        analysis,
        project,
    })
}

/// The analysed machine at `path`, or its errors.
fn runnable<'a>(
    path: &Path,
    source: &str,
    analysis: &'a Analysis,
) -> Result<&'a Machine, LoadError> {
    analysis.runnable().ok_or_else(|| LoadError::Machine {
        path: path.to_owned(),
        source: source.to_owned(),
        diagnostics: analysis
            .diagnostics
            .iter()
            .filter(|d| d.is_error())
            .cloned()
            .collect(),
    })
}

/// The machine's text: a regular UTF-8 file within the size cap.
pub fn read_machine(path: &Path) -> Result<String, LoadError> {
    source_file::read_text(path, Kind::Machine).map_err(|e| LoadError::Io {
        path: path.to_owned(),
        message: format!("cannot read the machine: {e}"),
    })
}

impl Opened {
    /// The machine, if it has no errors.
    pub fn machine(&self) -> Result<&Machine, LoadError> {
        runnable(&self.machine_path, &self.source, &self.analysis)
    }

    /// `error` of the machine at `trace`/`t`, with the places to show.
    pub fn element_error(&self, trace: &str, t: u64, error: EvalError) -> LoadError {
        LoadError::Element(Box::new(ElementError {
            trace: trace.to_owned(),
            trace_path: self
                .session
                .trace_path(trace)
                .map(Path::to_owned)
                .unwrap_or_default(),
            t,
            machine_path: self.machine_path.clone(),
            source: self.source.clone(),
            error,
        }))
    }

    pub fn problem(&self, trace: &str, t: u64, problem: ElementProblem) -> LoadError {
        match problem {
            ElementProblem::Trace(error) => LoadError::Trace(error),
            ElementProblem::Eval(error) => self.element_error(trace, t, error),
        }
    }

    /// [`Session::timestep`]: the timestep `at` names in `trace`.
    pub fn timestep(
        &self,
        trace: &str,
        at: crate::project::At,
        what: &str,
    ) -> Result<u64, LoadError> {
        self.session.timestep(trace, at, what)
    }

    /// The element at `trace`/`t` bound to the machine; a missing one says
    /// which timesteps the trace has near `t`.
    pub fn env(&self, trace: &str, t: u64) -> Result<eval::Env, LoadError> {
        let machine = self.machine()?;
        let element = self.session.element(trace, t).map_err(LoadError::Trace)?;
        let Some(element) = element else {
            return Err(self.missing(trace, t));
        };
        eval::bind(machine, &element).map_err(|error| self.element_error(trace, t, error))
    }

    fn missing(&self, trace: &str, t: u64) -> LoadError {
        let Some(path) = self.session.trace_path(trace) else {
            return LoadError::Usage(format!("no trace `{trace}`"));
        };
        match self.session.no_element(trace, t) {
            Ok(message) => {
                LoadError::Usage(format!("{}: trace `{trace}` {message}", path.display()))
            }
            Err(error) => LoadError::Trace(error),
        }
    }

    /// Every correction, bound to its element.
    pub fn correction_inputs(&self) -> Result<Vec<CorrectionInput>, LoadError> {
        let machine = self.machine()?;
        self.session.correction_inputs(machine).map_err(|failed| {
            let (c, problem) = *failed;
            self.problem(&c.trace, c.t, problem)
        })
    }

    /// [`Session::impact`] of a change of the parameters to `new`.
    pub fn impact(
        &self,
        new: &[f64],
        progress: &mut dyn FnMut(usize, usize),
    ) -> Result<Vec<Impact>, LoadError> {
        let machine = self.machine()?;
        let old = machine.param_values();
        let corrections = self.session.corrections(machine);
        self.session
            .impact(machine, &old, new, &corrections, progress)
            // A trace problem without a `t` keeps its own place in the file.
            .map_err(|failed| {
                self.problem(&failed.trace, failed.t.unwrap_or_default(), failed.problem)
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn opens_the_fig3_sample() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../samples/fig3");
        let opened = open(&dir).expect("opens");
        assert_eq!(opened.session.trace_names().count(), 1);
        let machine = opened.machine().expect("runs");
        assert_eq!(opened.session.corrections(machine).len(), 1);
        let inputs = opened.correction_inputs().expect("binds");
        assert_eq!(inputs[0].t, 5);
    }
}
