//! Where a project may reach: every path a project file names (its machine,
//! its traces, its deployed parameters file) must resolve, after symbolic
//! links, inside the repository that holds the project — the nearest folder
//! above the project file with a `.git` in it, else the project's own
//! folder. A project is text from a commit, and `srtr check` runs it in CI:
//! `machine = "/proc/self/environ"` must not print the environment as a
//! source snippet, nor `[deploy] file = "../../.ssh/config"` be rewritten.
//!
//! The user may lift the rule for one run with `--allow-outside` (which the
//! command line turns into [`allow_outside`]) or for every run with
//! `SRTR_ALLOW_OUTSIDE=1`. Paths given on the command line are the user's
//! own choice and are not checked.

use std::path::{Component, Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

use crate::project::{Project, ProjectError};
use crate::span::{LineIndex, Span};

/// The environment variable that allows paths outside the repository.
pub const ALLOW_ENV: &str = "SRTR_ALLOW_OUTSIDE";

static ALLOWED: AtomicBool = AtomicBool::new(false);

/// Allows paths outside the repository for the rest of the process
/// (`--allow-outside`).
pub fn allow_outside() {
    ALLOWED.store(true, Ordering::Relaxed);
}

/// Whether paths outside the repository are allowed: [`allow_outside`] was
/// called, or `SRTR_ALLOW_OUTSIDE` is `1` (or `true`, `yes`).
#[allow(
    clippy::disallowed_methods,
    reason = "SRTR_ALLOW_OUTSIDE is the user's switch for paths outside the repository, for every front door alike"
)]
pub fn outside_allowed() -> bool {
    ALLOWED.load(Ordering::Relaxed)
        || std::env::var(ALLOW_ENV).is_ok_and(|value| {
            matches!(
                value.trim().to_ascii_lowercase().as_str(),
                "1" | "true" | "yes"
            )
        })
}

/// The folder a project's paths must stay in.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Boundary {
    /// Canonical.
    root: PathBuf,
    /// Whether the root is a repository (else the project's own folder).
    repository: bool,
}

impl Boundary {
    /// The boundary of the project file at `project_file`: the nearest
    /// folder above it (its own included) that holds `.git` (a folder, or
    /// the file of a worktree or submodule), else its own folder. Blocking.
    pub fn of(project_file: &Path) -> Boundary {
        let folder = match project_file.parent() {
            Some(parent) if !parent.as_os_str().is_empty() => parent.to_owned(),
            _ => PathBuf::from("."),
        };
        let folder = resolve(&folder);
        let repository = folder
            .ancestors()
            .find(|ancestor| ancestor.join(".git").symlink_metadata().is_ok());
        match repository {
            Some(root) => Boundary {
                root: root.to_owned(),
                repository: true,
            },
            None => Boundary {
                root: folder,
                repository: false,
            },
        }
    }

    /// The folder itself.
    pub fn root(&self) -> &Path {
        &self.root
    }

    /// `Ok` when `path` resolves inside the boundary; otherwise why not, in
    /// words for an error at the place that names it.
    pub fn check(&self, path: &Path) -> Result<(), String> {
        let resolved = resolve(path);
        if resolved.starts_with(&self.root) {
            return Ok(());
        }
        let what = if self.repository {
            "the repository"
        } else {
            "the project's folder (there is no `.git` above it)"
        };
        let through = if resolved != lexical(path) {
            format!(" (it resolves to `{}`)", resolved.display())
        } else {
            String::new()
        };
        Err(format!(
            "`{}`{through} is outside {what} `{}`: srtr reads and writes only files inside it; \
             pass `--allow-outside` or set {ALLOW_ENV}=1 to allow it",
            path.display(),
            self.root.display()
        ))
    }
}

/// Checks every path `project` names against the boundary of its file:
/// one error for each path outside, at the value that names it. None when
/// paths outside are allowed. Blocking.
pub fn confine(project: &Project) -> Vec<ProjectError> {
    if outside_allowed() {
        return Vec::new();
    }
    let boundary = Boundary::of(&project.path);
    let mut named: Vec<(&Path, Span)> = vec![(&project.machine, project.machine_span)];
    named.extend(
        project
            .traces
            .iter()
            .map(|trace| (trace.path.as_path(), trace.path_span)),
    );
    named.extend(
        project
            .deploy
            .iter()
            .map(|deploy| (deploy.file.as_path(), deploy.file_span)),
    );
    named.extend(
        project
            .corrections_file
            .iter()
            .map(|file| (file.path.as_path(), file.span)),
    );
    named.extend(
        project
            .codegen
            .iter()
            .map(|file| (file.path.as_path(), file.span)),
    );
    let index = LineIndex::new(&project.source);
    named
        .into_iter()
        .filter_map(|(path, span)| {
            let message = boundary.check(path).err()?;
            Some(ProjectError {
                path: project.path.clone(),
                span: Some(span),
                line_col: Some(index.line_col(&project.source, span.start)),
                message,
            })
        })
        .collect()
}

/// `path` with its symbolic links resolved: the longest prefix that exists
/// canonicalised, the rest (which does not exist, so cannot be a link)
/// joined to it with `.` and `..` applied.
fn resolve(path: &Path) -> PathBuf {
    let path = lexical(path);
    let mut existing = path.as_path();
    let mut rest = Vec::new();
    loop {
        if let Ok(canonical) = std::fs::canonicalize(existing) {
            let mut resolved = canonical;
            for component in rest.iter().rev() {
                resolved.push(component);
            }
            return lexical(&resolved);
        }
        match (existing.parent(), existing.file_name()) {
            (Some(parent), Some(name)) => {
                rest.push(name.to_owned());
                existing = parent;
            }
            _ => return path,
        }
    }
}

/// `path` made absolute against the current directory, with `.` and `..`
/// applied by name.
#[allow(
    clippy::disallowed_methods,
    reason = "a relative path a user names is relative to the current directory"
)]
fn lexical(path: &Path) -> PathBuf {
    let absolute = if path.is_absolute() {
        path.to_owned()
    } else {
        std::env::current_dir()
            .unwrap_or_else(|_| PathBuf::from("/"))
            .join(path)
    };
    let mut out = PathBuf::new();
    for component in absolute.components() {
        match component {
            Component::CurDir => {}
            Component::ParentDir => {
                out.pop();
            }
            other => out.push(other),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paths_inside_the_repository_pass_and_others_do_not() {
        let dir = tempfile::tempdir().expect("a temporary directory");
        let repo = dir.path().join("repo");
        let project = repo.join("pkg").join("srtr");
        std::fs::create_dir_all(repo.join(".git")).expect("mkdir");
        std::fs::create_dir_all(&project).expect("mkdir");
        std::fs::create_dir_all(repo.join("config")).expect("mkdir");
        std::fs::write(repo.join("config/a.yaml"), "").expect("writes");
        std::fs::write(dir.path().join("secret"), "").expect("writes");
        std::os::unix::fs::symlink(dir.path().join("secret"), project.join("link")).expect("links");

        let boundary = Boundary::of(&project.join("srtr.toml"));
        assert_eq!(
            boundary.root(),
            std::fs::canonicalize(&repo).expect("exists")
        );
        // A sibling package of the same repository is the normal case.
        assert_eq!(boundary.check(&project.join("../../config/a.yaml")), Ok(()));
        assert_eq!(boundary.check(&project.join("not/yet/there.rsm")), Ok(()));
        let outside = boundary
            .check(&project.join("../../../secret"))
            .expect_err("outside");
        assert!(outside.contains("is outside the repository"), "{outside}");
        let linked = boundary
            .check(&project.join("link"))
            .expect_err("a link to outside");
        assert!(linked.contains("it resolves to"), "{linked}");
        assert!(boundary.check(Path::new("/proc/self/environ")).is_err());
        assert!(
            boundary
                .check(&project.join("../../../missing/../../etc/passwd"))
                .is_err()
        );
    }

    #[test]
    fn without_a_repository_the_project_folder_is_the_boundary() {
        let dir = tempfile::tempdir().expect("a temporary directory");
        let project = dir.path().join("p");
        std::fs::create_dir_all(&project).expect("mkdir");
        std::fs::write(dir.path().join("beside.rsm"), "").expect("writes");
        let boundary = Boundary::of(&project.join("srtr.toml"));
        // tempdir is not inside a repository on any sane machine.
        if boundary.repository {
            return;
        }
        assert!(boundary.check(&project.join("m.rsm")).is_ok());
        let error = boundary
            .check(&project.join("../beside.rsm"))
            .expect_err("outside the project's folder");
        assert!(error.contains("no `.git` above it"), "{error}");
    }
}
