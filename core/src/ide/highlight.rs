//! Semantic highlighting: every keyword, literal, comment and name of the
//! source with what it is, for the server's semantic tokens (SPEC §8).
//!
//! Keywords, literals and comments come from the tree-sitter tree, names from
//! the analysis's resolved occurrences, so a parameter is coloured as a
//! parameter wherever it is used, with the modifier `repairable` or
//! `unrepairable`. Operators and punctuation are left to the editor's own
//! grammar.

use crate::check::{Analysis, Symbol};
use crate::repairability::Repairabilities;
use crate::span::Span;

/// What a token is; the server maps each to an LSP token type.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum TokenKind {
    Keyword,
    Number,
    Comment,
    /// `num`, `bool`, `vec2`.
    Type,
    /// The machine's name.
    Namespace,
    /// A state.
    EnumMember,
    /// An input, a var, a `let`, `pi`.
    Variable,
    Parameter,
    Function,
    /// `.x` and `.y`.
    Property,
}

impl TokenKind {
    pub const ALL: [TokenKind; 10] = [
        TokenKind::Keyword,
        TokenKind::Number,
        TokenKind::Comment,
        TokenKind::Type,
        TokenKind::Namespace,
        TokenKind::EnumMember,
        TokenKind::Variable,
        TokenKind::Parameter,
        TokenKind::Function,
        TokenKind::Property,
    ];
}

/// Modifier bits of a [`Token`]; the order is the server's legend order.
pub mod modifier {
    pub const DECLARATION: u32 = 1 << 0;
    pub const READONLY: u32 = 1 << 1;
    pub const DOCUMENTATION: u32 = 1 << 2;
    pub const DEFAULT_LIBRARY: u32 = 1 << 3;
    pub const REPAIRABLE: u32 = 1 << 4;
    pub const UNREPAIRABLE: u32 = 1 << 5;
    /// The names, in bit order.
    pub const NAMES: [&str; 6] = [
        "declaration",
        "readonly",
        "documentation",
        "defaultLibrary",
        "repairable",
        "unrepairable",
    ];
}

/// One classified stretch of source. Comments may span lines.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Token {
    pub span: Span,
    pub kind: TokenKind,
    /// [`modifier`] bits.
    pub modifiers: u32,
}

const KEYWORDS: &[&str] = &[
    "machine",
    "states",
    "start",
    "final",
    "input",
    "var",
    "param",
    "transition",
    "let",
    "in",
    "if",
    "else",
    "return",
];

/// The tokens of `tree` (the tree of `source`) in source order, limited to
/// those overlapping `range` when given. `repairability` adds the modifiers
/// of parameters; without it (a machine with errors) parameters have none.
pub fn tokens(
    tree: &tree_sitter::Tree,
    source: &str,
    analysis: &Analysis,
    repairability: Option<&Repairabilities>,
    range: Option<Span>,
) -> Vec<Token> {
    let mut out = Vec::new();
    let mut cursor = tree.walk();
    let overlaps = |node: &tree_sitter::Node<'_>| match range {
        Some(r) => node.end_byte() > r.start && node.start_byte() < r.end.max(r.start + 1),
        None => true,
    };
    let mut descend = true;
    loop {
        let node = cursor.node();
        if descend && overlaps(&node) {
            if let Some(token) = classify(&node, source, analysis, repairability) {
                out.push(token);
            } else if cursor.goto_first_child() {
                continue;
            }
        }
        if cursor.goto_next_sibling() {
            descend = true;
            continue;
        }
        // Up until a parent has a next sibling.
        loop {
            if !cursor.goto_parent() {
                return out;
            }
            if cursor.goto_next_sibling() {
                descend = true;
                break;
            }
        }
    }
}

/// The token of a node that is one, or `None` to look at its children.
fn classify(
    node: &tree_sitter::Node<'_>,
    source: &str,
    analysis: &Analysis,
    repairability: Option<&Repairabilities>,
) -> Option<Token> {
    let span = Span::new(node.start_byte(), node.end_byte());
    let token = |kind, modifiers| {
        Some(Token {
            span,
            kind,
            modifiers,
        })
    };
    match node.kind() {
        "line_comment" | "block_comment" => token(TokenKind::Comment, 0),
        "doc_comment" => token(TokenKind::Comment, modifier::DOCUMENTATION),
        "number" => token(TokenKind::Number, 0),
        "boolean" | "current_state" => token(TokenKind::Keyword, 0),
        "pi" => token(
            TokenKind::Variable,
            modifier::READONLY | modifier::DEFAULT_LIBRARY,
        ),
        "primitive_type" => token(TokenKind::Type, 0),
        "identifier" => {
            if node.parent().is_some_and(|p| {
                p.kind() == "field_expression" && p.child_by_field_name("field") == Some(*node)
            }) {
                return token(TokenKind::Property, 0);
            }
            let occurrence = occurrence_at(analysis, span)?;
            let mut modifiers = if occurrence.is_definition {
                modifier::DECLARATION
            } else {
                0
            };
            let kind = match occurrence.symbol {
                Symbol::Machine => TokenKind::Namespace,
                Symbol::State(_) => TokenKind::EnumMember,
                Symbol::Input(_) | Symbol::Var(_) => {
                    modifiers |= modifier::READONLY;
                    TokenKind::Variable
                }
                Symbol::Let(_) => TokenKind::Variable,
                Symbol::Param(id) => {
                    if let Some(r) = repairability.filter(|r| id.index() < r.params.len()) {
                        modifiers |= if r.is_repairable(id) {
                            modifier::REPAIRABLE
                        } else {
                            modifier::UNREPAIRABLE
                        };
                    }
                    TokenKind::Parameter
                }
                Symbol::Builtin(_) => {
                    modifiers |= modifier::DEFAULT_LIBRARY;
                    TokenKind::Function
                }
            };
            token(kind, modifiers)
        }
        kind if !node.is_named() && KEYWORDS.contains(&kind) => {
            // A MISSING keyword has no text to colour.
            if span.is_empty() || source.get(span.range()) != Some(kind) {
                return None;
            }
            token(TokenKind::Keyword, 0)
        }
        _ => None,
    }
}

/// The occurrence whose span is exactly `span`.
pub(crate) fn occurrence_at(analysis: &Analysis, span: Span) -> Option<&crate::check::Occurrence> {
    let symbols = &analysis.symbols;
    let i = symbols.partition_point(|o| (o.span.start, o.span.end) < (span.start, span.end));
    symbols.get(i).filter(|o| o.span == span)
}

#[cfg(test)]
mod tests {
    use expect_test::{Expect, expect};

    use super::*;
    use crate::check::analyze;
    use crate::repairability;

    fn check(source: &str, expect: Expect) {
        let tree = crate::syntax::parse_tree(&mut crate::syntax::parser(), source, None);
        let analysis = analyze(source);
        let rep = analysis.runnable().map(repairability::analyze);
        let out: Vec<String> = tokens(&tree, source, &analysis, rep.as_ref(), None)
            .iter()
            .map(|t| {
                let mods: Vec<&str> = modifier::NAMES
                    .iter()
                    .enumerate()
                    .filter(|(i, _)| t.modifiers & (1 << i) != 0)
                    .map(|(_, n)| *n)
                    .collect();
                format!(
                    "{:?} {:?} {}",
                    &source[t.span.range()],
                    t.kind,
                    mods.join(" ")
                )
                .trim_end()
                .to_owned()
            })
            .collect();
        expect.assert_eq(&out.join("\n"));
    }

    #[test]
    fn every_kind_of_token() {
        check(
            r#"/// The machine.
machine M {
  states A, B; // two
  input x: vec2;
  param p = 1 in [0, 2];
  param q = pi;
  transition {
    let d = norm(x) * sin(q);
    if (state == A && x.y < p && d > 0 || true) { return B; }
  }
}
"#,
            expect![[r#"
                "/// The machine." Comment documentation
                "machine" Keyword
                "M" Namespace declaration
                "states" Keyword
                "A" EnumMember declaration
                "B" EnumMember declaration
                "// two" Comment
                "input" Keyword
                "x" Variable declaration readonly
                "vec2" Type
                "param" Keyword
                "p" Parameter declaration repairable
                "1" Number
                "in" Keyword
                "0" Number
                "2" Number
                "param" Keyword
                "q" Parameter declaration unrepairable
                "pi" Variable readonly defaultLibrary
                "transition" Keyword
                "let" Keyword
                "d" Variable declaration
                "norm" Function defaultLibrary
                "x" Variable readonly
                "sin" Function defaultLibrary
                "q" Parameter unrepairable
                "if" Keyword
                "state" Keyword
                "A" EnumMember
                "x" Variable readonly
                "y" Property
                "p" Parameter repairable
                "d" Variable
                "0" Number
                "true" Keyword
                "return" Keyword
                "B" EnumMember"#]],
        );
    }

    #[test]
    fn broken_text_still_has_tokens_and_no_modifiers() {
        check(
            "machine M { states A; param p = 1; transition { return A } }",
            expect![[r#"
                "machine" Keyword
                "M" Namespace declaration
                "states" Keyword
                "A" EnumMember declaration
                "param" Keyword
                "p" Parameter declaration
                "1" Number
                "transition" Keyword
                "return" Keyword
                "A" EnumMember"#]],
        );
    }

    #[test]
    fn a_range_limits_the_tokens() {
        let source = "machine M {\n  states A;\n  transition { return A; }\n}\n";
        let tree = crate::syntax::parse_tree(&mut crate::syntax::parser(), source, None);
        let analysis = analyze(source);
        let start = source.find("transition").expect("there");
        let got = tokens(
            &tree,
            source,
            &analysis,
            None,
            Some(Span::new(start, source.len())),
        );
        let texts: Vec<&str> = got.iter().map(|t| &source[t.span.range()]).collect();
        assert_eq!(texts, ["transition", "return", "A"]);
    }
}
