//! srtr-core: everything srtr does, as a library.
//!
//! Source text flows through [`syntax`] (tree-sitter parse, lowering to core's
//! syntax tree) and [`check`] (names, types, constants, lints) into a
//! [`machine::Machine`], which [`eval`] runs on one trace element. Core does
//! no I/O of its own and renders nothing: diagnostics are data
//! ([`diagnostic::Diagnostic`]) that the CLI and the language server present.

pub mod builtins;
pub mod check;
pub mod diagnostic;
pub mod edit;
pub mod eval;
pub mod machine;
pub mod number;
pub mod project;
pub mod repair;
pub mod repairability;
pub mod residual;
pub mod span;
pub mod syntax;
pub mod trace;
pub mod types;
pub mod workspace;

pub use check::{Analysis, analyze};
