//! One module per request: each a plain function from a snapshot and the
//! request's parameters to its answer, calling into core. The server
//! (`crate::server`) takes the snapshots, runs these, and sends the answers.

pub mod code_action;
pub mod code_lens;
pub mod command;
pub mod completion;
pub mod definition;
pub mod diagnostics;
pub mod document_highlight;
pub mod document_symbol;
pub mod folding_range;
pub mod formatting;
pub mod hover;
pub mod inlay_hint;
pub mod references;
pub mod rename;
pub mod semantic_tokens;
pub mod signature_help;
pub mod workspace_symbol;
