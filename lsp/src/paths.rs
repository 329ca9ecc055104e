//! File paths as the server keeps them: a document, a project and the files
//! a project reads are compared by their canonical path (links resolved),
//! which is computed once, where a file is opened or loaded, and never
//! under the world's lock.

use std::path::{Path, PathBuf};

/// `path` with links resolved, or as it is when it does not exist.
pub fn canonical(path: &Path) -> PathBuf {
    std::fs::canonicalize(path).unwrap_or_else(|_| path.to_owned())
}
