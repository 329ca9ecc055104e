//! Finding the files a command works on, and reading them.

use std::fs;
use std::io;
use std::path::{Path, PathBuf};

use srtr_core::source_file::{self, Kind};

/// Folders never searched: build output and dependencies.
const SKIPPED_FOLDERS: &[&str] = &["target", "node_modules"];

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

/// Every `.rsm` and `srtr.toml` file below `folder`, in sorted order,
/// skipping hidden folders and build output.
fn walk(folder: &Path, found: &mut Vec<PathBuf>) -> Result<(), (PathBuf, io::Error)> {
    let entries = fs::read_dir(folder).map_err(|error| (folder.to_owned(), error))?;
    let mut entries: Vec<_> = entries
        .collect::<Result<Vec<_>, _>>()
        .map_err(|error| (folder.to_owned(), error))?;
    entries.sort_by_key(|entry| entry.file_name());
    for entry in entries {
        let path = entry.path();
        let name = entry.file_name();
        let name = name.to_string_lossy();
        let file_type = entry.file_type().map_err(|error| (path.clone(), error))?;
        if file_type.is_dir() {
            if !name.starts_with('.') && !SKIPPED_FOLDERS.contains(&name.as_ref()) {
                walk(&path, found)?;
            }
        } else if path.extension().is_some_and(|ext| ext == "rsm")
            || name == srtr_core::project::FILE_NAME
        {
            found.push(path);
        }
    }
    Ok(())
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
