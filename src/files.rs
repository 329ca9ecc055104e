//! Finding the files a command works on, and reading them.

use std::fs;
use std::io;
use std::path::{Path, PathBuf};

use srtr_core::source_file::{self, Kind};

/// Folders never searched: build output and dependencies.
const SKIPPED_FOLDERS: &[&str] = &["target", "node_modules"];

/// A folder holding one of these files is not searched, as colcon, ament
/// and catkin do not search it for packages (colcon puts `COLCON_IGNORE`
/// into its `build/`, `install/` and `log/`).
const IGNORE_MARKERS: &[&str] = &["COLCON_IGNORE", "AMENT_IGNORE", "CATKIN_IGNORE"];

/// The folders colcon writes beside a workspace's `src/`: copies of the
/// sources (symlinked or installed) and logs.
const COLCON_OUTPUT: &[&str] = &["build", "install", "log"];

/// What `srtr check` works on: machines and project files.
#[derive(Debug, Default)]
pub struct CheckInputs {
    pub machines: Vec<PathBuf>,
    pub projects: Vec<PathBuf>,
}

/// The `.rsm` files and `srtr.toml` projects that `paths` name: folders are
/// searched recursively for both; a `.rsm` file is that machine alone (its
/// project's corrections are checked when the folder or the `srtr.toml` is
/// given).
pub fn check_inputs(paths: &[PathBuf]) -> Result<CheckInputs, String> {
    let mut found = CheckInputs::default();
    let push = |list: &mut Vec<PathBuf>, path: PathBuf| {
        if !list.contains(&path) {
            list.push(path);
        }
    };
    for path in paths {
        let metadata = fs::metadata(path).map_err(|error| cannot_read(path, &error))?;
        if metadata.is_dir() {
            let mut files = Vec::new();
            walk(path, &mut files).map_err(|(path, error)| cannot_read(&path, &error))?;
            for file in files {
                if file.extension().is_some_and(|e| e == "rsm") {
                    push(&mut found.machines, file);
                } else {
                    push(&mut found.projects, file);
                }
            }
        } else if path
            .file_name()
            .is_some_and(|n| n == srtr_core::project::FILE_NAME)
        {
            push(&mut found.projects, path.clone());
        } else {
            push(&mut found.machines, path.clone());
        }
    }
    Ok(found)
}

/// The machines that `paths` name, for `srtr fmt`: the `.rsm` files of
/// [`check_inputs`]. A `srtr.toml` named on its own is not RSM and is
/// skipped; any other file named on its own is taken for a machine.
pub fn machines(paths: &[PathBuf]) -> Result<Vec<PathBuf>, String> {
    Ok(check_inputs(paths)?.machines)
}

/// Every `.rsm` and `srtr.toml` file below `folder`, in sorted order.
/// Skipped, as ripgrep and colcon skip them: hidden files and folders,
/// what `.gitignore`, `.ignore` and `.git/info/exclude` exclude (in a Git
/// repository or not), [`SKIPPED_FOLDERS`], folders marked with an
/// [`IGNORE_MARKERS`] file, and a colcon workspace's [`COLCON_OUTPUT`].
/// Symbolic links are not followed into folders; a linked file is listed
/// (and refused when read, if it is not a regular file).
fn walk(folder: &Path, found: &mut Vec<PathBuf>) -> Result<(), (PathBuf, io::Error)> {
    let walker = ignore::WalkBuilder::new(folder)
        .standard_filters(true)
        .require_git(false)
        .git_global(false)
        .follow_links(false)
        .sort_by_file_name(|a, b| a.cmp(b))
        .filter_entry(|entry| {
            !entry.file_type().is_some_and(|t| t.is_dir())
                || entry.depth() == 0
                || searched(entry.path())
        })
        .build();
    for entry in walker {
        let entry = match entry {
            Ok(entry) => entry,
            // A folder that cannot be read stops the walk, as a file does;
            // a pattern of an ignore file that is not valid is skipped, as
            // Git skips it.
            Err(error) => match io_error(folder, &error) {
                Some(error) => return Err(error),
                None => continue,
            },
        };
        let path = entry.path();
        if entry.file_type().is_some_and(|t| t.is_dir()) {
            continue;
        }
        if path.extension().is_some_and(|ext| ext == "rsm")
            || path
                .file_name()
                .is_some_and(|n| n == srtr_core::project::FILE_NAME)
        {
            found.push(path.to_owned());
        }
    }
    Ok(())
}

/// Whether the walk goes into `folder` (below the one it started from).
fn searched(folder: &Path) -> bool {
    let Some(name) = folder.file_name().and_then(|n| n.to_str()) else {
        return true;
    };
    if SKIPPED_FOLDERS.contains(&name) {
        return false;
    }
    if IGNORE_MARKERS
        .iter()
        .any(|marker| folder.join(marker).exists())
    {
        return false;
    }
    let colcon_output = COLCON_OUTPUT.contains(&name)
        && folder
            .parent()
            .is_some_and(|workspace| workspace.join("src").is_dir());
    !colcon_output
}

/// The path and I/O error inside an error of the walk, if it is one.
fn io_error(folder: &Path, error: &ignore::Error) -> Option<(PathBuf, io::Error)> {
    let mut path = folder.to_owned();
    let mut inner = error;
    loop {
        match inner {
            ignore::Error::WithPath { path: p, err } => {
                path = p.clone();
                inner = err;
            }
            ignore::Error::WithDepth { err, .. } | ignore::Error::WithLineNumber { err, .. } => {
                inner = err;
            }
            ignore::Error::Io(io) => {
                return Some((path, io::Error::new(io.kind(), io.to_string())));
            }
            _ => return None,
        }
    }
}

/// Reads a source file as UTF-8 text.
pub fn read_source(path: &Path) -> Result<String, String> {
    source_file::read_text(path, Kind::Machine).map_err(|error| cannot_read(path, &error))
}

fn cannot_read(path: &Path, error: &io::Error) -> String {
    let reason = match error.kind() {
        io::ErrorKind::NotFound => "no such file or folder".to_owned(),
        io::ErrorKind::PermissionDenied => "permission denied".to_owned(),
        _ => error.to_string(),
    };
    format!("cannot read `{}`: {reason}", path.display())
}
