//! Editor queries over one analysed machine: what a language server asks
//! of core, answered in byte spans and plain data.
//!
//! Each submodule answers one kind of question: [`highlight`] classifies
//! every token (with the repairability of parameters), [`navigate`] finds
//! definitions, references and rename edits, [`outline`] gives the symbol
//! tree and folding ranges, [`symbols`] finds declarations by name across
//! machines, [`moment`] evaluates the machine at a selected
//! trace element, and [`hover`] and [`inlay`] describe what is under the
//! cursor and what each `let` holds at that moment. [`completion`] offers
//! what may be typed next in a machine (and signature help in builtin
//! calls), [`project_completion`] in `srtr.toml`. Nothing here knows
//! about LSP positions (UTF-16, lines) or protocol types: the server
//! converts. Nothing here reads files.

pub mod completion;
pub mod highlight;
pub mod hover;
pub mod inlay;
pub mod moment;
pub mod navigate;
pub mod outline;
pub mod project_completion;
pub mod symbols;

use crate::check::Analysis;
use crate::diagnostic::{Code, Diagnostic};
use crate::span::Span;

pub use highlight::{Token, TokenKind};
pub use hover::Hover;
pub use inlay::InlayHint;
pub use moment::{Moment, NoMoment};

/// The largest machine text (in bytes) an editor analyses as it is edited:
/// about 30,000 lines, a few hundred milliseconds per edit. Lowering and
/// checking are not incremental, so a 10 MB text would cost seconds and
/// gigabytes on every keystroke; past the cap the editor keeps the text and
/// the syntax tree, and says so once (`srtr check` analyses such a file
/// whole, up to [`crate::source_file::MACHINE_CAP`]).
pub const LIVE_ANALYSIS_CAP: usize = 1 << 20;

/// The analysis an editor shows for a machine text of `len` bytes, past
/// [`LIVE_ANALYSIS_CAP`]: nothing but a `too-large` warning at the top.
pub fn too_large_to_analyse(len: usize) -> Analysis {
    let megabytes = |bytes: usize| bytes as f64 / f64::from(1 << 20);
    let diagnostic = Diagnostic::warning(
        Code::TooLarge,
        Span { start: 0, end: 0 },
        format!(
            "this machine is {:.1} MiB; the editor analyses machines up to {:.0} MiB as they are edited",
            megabytes(len),
            megabytes(LIVE_ANALYSIS_CAP)
        ),
    )
    .with_note("run `srtr check` on the file: it analyses machines whole");
    Analysis {
        file: crate::syntax::ast::SourceFile {
            machines: Vec::new(),
            names_in_errors: Vec::new(),
            too_deep: None,
        },
        machine: None,
        symbols: Vec::new(),
        diagnostics: vec![diagnostic],
    }
}
