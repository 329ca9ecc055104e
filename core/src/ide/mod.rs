//! Editor queries over one analysed machine: what a language server asks
//! of core, answered in byte spans and plain data.
//!
//! Each submodule answers one kind of question: [`highlight`] classifies
//! every token (with the repairability of parameters), [`navigate`] finds
//! definitions, references and rename edits, [`outline`] gives the symbol
//! tree and folding ranges, [`moment`] evaluates the machine at a selected
//! trace element, and [`hover`] and [`inlay`] describe what is under the
//! cursor and what each `let` holds at that moment. Nothing here knows
//! about LSP positions (UTF-16, lines) or protocol types: the server
//! converts. Nothing here reads files.

pub mod highlight;
pub mod hover;
pub mod inlay;
pub mod moment;
pub mod navigate;
pub mod outline;

pub use highlight::{Token, TokenKind};
pub use hover::Hover;
pub use inlay::InlayHint;
pub use moment::Moment;
