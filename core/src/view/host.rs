//! A project as last loaded: its `srtr.toml` text, its [`Session`] or every
//! error of the file, the files it reads with their stamps, and the last
//! version of it that loaded. What the server keeps per project between
//! edits and what `srtr check` loads once; it holds no machine.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use crate::deploy::ParamsFile;
use crate::project::{Project, ProjectError};
use crate::session::{self, Session};

/// What a change of a file on disk changes: its time and length (`None`:
/// no such file).
pub type Stamp = Option<(std::time::SystemTime, u64)>;

/// A file's [`Stamp`] now. Blocking.
pub fn stamp(path: &Path) -> Stamp {
    let meta = std::fs::metadata(path).ok()?;
    Some((meta.modified().ok()?, meta.len()))
}

/// `path` with links resolved, or as it is when it does not exist: how the
/// files a project reads are compared. Blocking.
pub fn canonical(path: &Path) -> PathBuf {
    std::fs::canonicalize(path).unwrap_or_else(|_| path.to_owned())
}

/// One `srtr.toml` as last read.
#[derive(Debug)]
pub struct ProjectHost {
    pub path: PathBuf,
    /// Its text (the editor's, when given), which spans point into.
    pub source: String,
    /// The project's machine, canonical, when the file parses.
    pub machine: Option<PathBuf>,
    /// The ROS 2 parameters file of its `[deploy]`, canonical, if any.
    pub deployed: Option<PathBuf>,
    /// Every file the project reads (its machine, traces and parameters
    /// file), each as the project names it and canonical.
    reads: Vec<(PathBuf, PathBuf)>,
    /// The files of its `[codegen]`, canonical: their changes on disk
    /// change `codegen-stale`, and nothing the project reads.
    pub generated: Vec<PathBuf>,
    /// Every file on disk the project depends on (its project file, then
    /// its machine, traces, parameters file and generated files,
    /// canonical), with its stamp when the project read it.
    pub stamps: Vec<(PathBuf, Stamp)>,
    /// The session, or every error of the project file (at least one).
    pub loaded: Result<Session, Vec<ProjectError>>,
    /// While the file has errors (half typed), the newest version of it
    /// that loaded: completion still offers its traces' timesteps and its
    /// machine's names.
    pub last_good: Option<Arc<ProjectHost>>,
}

impl ProjectHost {
    /// Reads (or takes, as `text`) the project file at `path` and opens its
    /// traces, keeping the readers of `previous` for traces that stay the
    /// same. Blocking.
    pub fn load(path: &Path, text: Option<String>, previous: Option<&Session>) -> ProjectHost {
        // Each file's stamp before it is read: a change after shows later.
        let mut stamps = vec![(path.to_owned(), stamp(path))];
        let (source, project) = match text {
            Some(text) => {
                let project = session::parse_project(path, &text);
                (text, project)
            }
            None => session::read_project(path),
        };
        let reads: Vec<(PathBuf, PathBuf)> = project
            .iter()
            .flat_map(|p| {
                std::iter::once(&p.machine)
                    .chain(p.traces.iter().map(|t| &t.path))
                    .chain(p.deploy.iter().map(|d| &d.file))
                    .chain(p.corrections_file.iter().map(|c| &c.path))
            })
            .map(|path| (path.clone(), canonical(path)))
            .collect();
        stamps.extend(
            reads
                .iter()
                .map(|(named, resolved)| (resolved.clone(), stamp(named))),
        );
        let generated: Vec<PathBuf> = project
            .iter()
            .flat_map(|p| p.codegen.iter().map(|g| canonical(&g.path)))
            .collect();
        stamps.extend(generated.iter().map(|path| (path.clone(), stamp(path))));
        let loaded = project.map(|p| Session::reopen(p, previous));
        let project = loaded.as_ref().ok().and_then(Session::project);
        ProjectHost {
            path: path.to_owned(),
            machine: project.map(|p| canonical(&p.machine)),
            deployed: project
                .and_then(|p| p.deploy.as_ref())
                .map(|d| canonical(&d.file)),
            reads,
            generated,
            stamps,
            loaded,
            source,
            last_good: None,
        }
    }

    /// Remembers `previous` (the load this one replaces) as the last good
    /// version while this one has errors.
    pub fn keep_last_good(&mut self, previous: Option<&Arc<ProjectHost>>) {
        self.last_good = match (&self.loaded, previous) {
            (Err(_), Some(previous)) if previous.loaded.is_ok() => Some(previous.clone()),
            (Err(_), Some(previous)) => previous.last_good.clone(),
            _ => None,
        };
    }

    /// This load if it succeeded, else the last good one, if any.
    pub fn good(&self) -> Option<&ProjectHost> {
        match &self.loaded {
            Ok(_) => Some(self),
            Err(_) => self.last_good.as_deref(),
        }
    }

    pub fn session(&self) -> Option<&Session> {
        self.loaded.as_ref().ok()
    }

    /// The project file as read, when it has no errors.
    pub fn project(&self) -> Option<&Project> {
        self.session()?.project()
    }

    /// Whether the project's machine is the file at `machine` (canonical).
    pub fn is_for(&self, machine: &Path) -> bool {
        self.machine.as_deref() == Some(machine)
    }

    /// Whether `[deploy]` binds the project to the file at `path`
    /// (canonical).
    pub fn deploys_to(&self, path: &Path) -> bool {
        self.deployed.as_deref() == Some(path)
    }

    /// Whether the file at `path` (canonical) is one of `[codegen]`.
    pub fn generates(&self, path: &Path) -> bool {
        self.generated.iter().any(|g| g == path)
    }

    /// Whether the project reads `path` (a trace, or its machine), given
    /// as the client names it and `canonical`.
    pub fn reads(&self, path: &Path, canonical: &Path) -> bool {
        self.reads
            .iter()
            // A rosbag2 folder is read through the files in it.
            .any(|(named, resolved)| path.starts_with(named) || canonical.starts_with(resolved))
    }

    /// The parameters file as the session read it from disk.
    pub fn params_file(&self) -> Option<&ParamsFile> {
        self.session()?.deployed()
    }
}
