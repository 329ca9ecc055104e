//! srtr-core: everything srtr does, as a library.
//!
//! Source text flows through [`syntax`] (tree-sitter parse, lowering to core's
//! syntax tree) and [`check`] (names, types, constants, lints) into a
//! [`machine::Machine`], which [`eval`] runs on one trace element. From the
//! machine, [`repairability`] says which parameters a repair may change,
//! [`residual`] partially evaluates the transition function at one trace
//! element, and [`repair`] turns residuals and corrections into verified new
//! values, which [`edit`] writes back into the source.
//!
//! Core renders nothing: diagnostics, reports and errors are data that the
//! CLI and the language server present. [`session`] settles what a PATH
//! means (machine, project, traces, corrections) for every command and the
//! server, and [`view`] is one project seen with one version of its machine:
//! its diagnostics and its repair plan, for both. The only file system
//! access is in [`session`] and the functions it calls ([`project::find`],
//! the trace readers of [`trace`]), in [`view`] (which reads a project's
//! machine when no version is given, and the stamps and canonical paths of
//! the files a project reads), and in [`edit`]'s atomic writes. Every file a user names is opened through [`source_file`]:
//! regular files only, within a size cap.
//!
//! These rules fail the build: `core/clippy.toml` lists what the library
//! may not call (the clock, the environment, the terminal, opening and
//! writing files), the attribute below turns the lists on outside tests,
//! and each place allowed one names its reason (docs/architecture.md,
//! "Invariants").

#![cfg_attr(not(test), deny(clippy::disallowed_methods, clippy::disallowed_macros))]

pub mod boundary;
pub mod builtins;
pub mod check;
pub mod codegen;
pub mod deploy;
pub mod diagnostic;
pub mod edit;
pub mod eval;
pub mod format;
pub mod gate;
pub mod graph;
pub mod ide;
pub mod machine;
pub mod number;
pub mod project;
pub mod project_edit;
pub mod repair;
pub mod repairability;
pub mod residual;
pub mod session;
pub mod source_file;
pub mod span;
pub mod syntax;
pub mod timeline;
pub mod trace;
pub mod types;
pub mod view;
pub mod yaml;

pub use check::{Analysis, analyze};
