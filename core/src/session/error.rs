//! Why a PATH cannot be opened, or a command cannot run on it. Each error
//! says which file and where; the CLI presents them.

use std::fmt;
use std::path::PathBuf;

use crate::diagnostic::Diagnostic;
use crate::eval::EvalError;
use crate::project::ProjectError;
use crate::trace::TraceError;

/// Why a PATH cannot be used. Each says which file and where.
#[derive(Debug)]
pub enum LoadError {
    /// A file that cannot be read, or a PATH that is not what was expected.
    Io {
        path: PathBuf,
        message: String,
    },
    /// Every problem of the project file, at least one: its syntax and
    /// keys, or corrections that name no trace, timestep or state.
    Project(Vec<ProjectError>),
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
            LoadError::Project(errors) => {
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
