//! The syntax stage: source text to tree-sitter tree to core's syntax tree.
//!
//! Parsing never fails. Broken text still gives a tree, and every ERROR or
//! MISSING node of the tree-sitter tree becomes one `syntax-error` diagnostic
//! saying what was expected. Names and types are not looked at here.

pub mod ast;
mod errors;
mod lower;

use crate::diagnostic::Diagnostic;

/// How deep a machine may nest: every block, `else if` and operand is one
/// level, and so is a `let` that another uses, once substituted. Past it the
/// checker reports `too-deep` (docs/diagnostics.md), and no later stage
/// walks the deeper part; every walk of the syntax tree, the machine and
/// residuals stays within a stack of [`STACK_SIZE`] at this depth.
pub const MAX_DEPTH: usize = 10_000;

/// The stack of every thread that analyses, evaluates or repairs a machine
/// (the CLI's and the server's): enough for [`MAX_DEPTH`] levels in every
/// walk, with room to spare. Only what a walk touches is ever committed.
pub const STACK_SIZE: usize = 256 << 20;

pub use lower::lower;

/// The tree-sitter language of RSM.
pub fn language() -> tree_sitter::Language {
    tree_sitter_rsm::LANGUAGE.into()
}

/// A tree-sitter parser for RSM.
pub fn parser() -> tree_sitter::Parser {
    let mut parser = tree_sitter::Parser::new();
    parser
        .set_language(&language())
        .expect("the generated parser's ABI is one the tree-sitter crate accepts");
    parser
}

/// Parses `text` from scratch, or incrementally when `old_tree` is the edited
/// tree of the previous version of the text.
pub fn parse_tree(
    parser: &mut tree_sitter::Parser,
    text: &str,
    old_tree: Option<&tree_sitter::Tree>,
) -> tree_sitter::Tree {
    // `parse` gives up only when a timeout or cancellation flag is set, and
    // this parser has neither.
    parser
        .parse(text, old_tree)
        .expect("a parser without timeout or cancellation always returns a tree")
}

/// The syntax errors of a tree, in source order.
pub fn syntax_errors(tree: &tree_sitter::Tree, text: &str) -> Vec<Diagnostic> {
    errors::collect(tree, text)
}

/// Parses and lowers `text`: the syntax tree and the syntax errors.
pub fn parse(text: &str) -> (ast::SourceFile, Vec<Diagnostic>) {
    let tree = parse_tree(&mut parser(), text, None);
    let diagnostics = syntax_errors(&tree, text);
    (lower(&tree, text), diagnostics)
}
