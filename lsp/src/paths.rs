//! File paths as the server keeps them: a document, a project and the files
//! a project reads are compared by their canonical path (links resolved),
//! which is computed once, where a file is opened or loaded, and never
//! under the world's lock.

/// `path` with links resolved, or as it is when it does not exist (core's,
/// by which a project compares the files it reads).
pub use srtr_core::view::canonical;
