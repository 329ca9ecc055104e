//! Semantic highlighting: every keyword, literal, comment and name of the
//! source with what it is, for the server's semantic tokens (SPEC §8).
//!
//! Keywords, literals and comments come from lexing the text, names from the
//! analysis's resolved occurrences, so a parameter is coloured as a
//! parameter wherever it is used, with the modifier `repairable` or
//! `unrepairable`. Operators and punctuation are left to the editor's own
//! grammar; a name nothing resolves is left uncoloured.

use crate::check::{Analysis, KEYWORDS, Symbol};
use crate::machine::ParamId;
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

/// The tokens of `source` in source order, limited to those overlapping
/// `range` when given. `repairable(id)` gives the modifier of a parameter
/// (`None`: neither; an editor passes the last known answer while the
/// machine has errors, so the colours do not flicker as the user types).
///
/// The source is lexed directly (RSM's tokens are few and regular, see
/// `grammar.js`), and each name is matched against the analysis's
/// occurrences in one merge: no tree walk, so a 10,000-line file takes a
/// few milliseconds.
pub fn tokens(
    source: &str,
    analysis: &Analysis,
    repairable: &dyn Fn(ParamId) -> Option<bool>,
    range: Option<Span>,
) -> Vec<Token> {
    let bytes = source.as_bytes();
    let (from, to) = match range {
        Some(r) => (r.start, r.end.max(r.start + 1)),
        None => (0, usize::MAX),
    };
    let symbols = &analysis.symbols;
    let mut next_symbol = 0;
    let mut out = Vec::new();
    let mut i = 0;
    // The last byte that is not whitespace, for `.x`.
    let mut previous = 0u8;
    while i < bytes.len() {
        let b = bytes[i];
        let start = i;
        let (kind, modifiers) = match b {
            b' ' | b'\t' | b'\r' | b'\n' => {
                i += 1;
                continue;
            }
            b'/' if bytes.get(i + 1) == Some(&b'/') => {
                let end = source[i..].find('\n').map_or(bytes.len(), |n| i + n);
                let doc = bytes.get(i + 2) == Some(&b'/') && bytes.get(i + 3) != Some(&b'/');
                i = end;
                (
                    TokenKind::Comment,
                    if doc { modifier::DOCUMENTATION } else { 0 },
                )
            }
            b'/' if bytes.get(i + 1) == Some(&b'*') => {
                // An unterminated comment runs to the end, as an editor shows it.
                i = source[i + 2..]
                    .find("*/")
                    .map_or(bytes.len(), |n| i + 2 + n + 2);
                (TokenKind::Comment, 0)
            }
            b'0'..=b'9' => {
                i = number_end(bytes, i);
                (TokenKind::Number, 0)
            }
            b'.' if bytes.get(i + 1).is_some_and(u8::is_ascii_digit) => {
                i = number_end(bytes, i);
                (TokenKind::Number, 0)
            }
            b'A'..=b'Z' | b'a'..=b'z' | b'_' => {
                while i < bytes.len() && (bytes[i].is_ascii_alphanumeric() || bytes[i] == b'_') {
                    i += 1;
                }
                let span = Span::new(start, i);
                while next_symbol < symbols.len() && symbols[next_symbol].span.start < start {
                    next_symbol += 1;
                }
                let occurrence = symbols.get(next_symbol).filter(|o| o.span == span);
                match word(&source[start..i], previous, occurrence, repairable) {
                    Some(kind) => kind,
                    None => {
                        previous = b'a';
                        continue;
                    }
                }
            }
            _ => {
                // Operators, punctuation, and anything the grammar rejects.
                previous = b;
                i += source[i..].chars().next().map_or(1, char::len_utf8);
                continue;
            }
        };
        previous = bytes[i - 1];
        if start >= to {
            break;
        }
        if i > from {
            out.push(Token {
                span: Span::new(start, i),
                kind,
                modifiers,
            });
        }
    }
    out
}

/// The end of the number starting at `i` (`grammar.js`: digits, an
/// optional fraction, an optional exponent; or a fraction alone).
fn number_end(bytes: &[u8], mut i: usize) -> usize {
    let digits = |mut i: usize| {
        while i < bytes.len() && bytes[i].is_ascii_digit() {
            i += 1;
        }
        i
    };
    i = digits(i);
    if bytes.get(i) == Some(&b'.') && bytes.get(i + 1).is_some_and(u8::is_ascii_digit) {
        i = digits(i + 1);
    }
    if matches!(bytes.get(i), Some(b'e' | b'E')) {
        let sign = usize::from(matches!(bytes.get(i + 1), Some(b'+' | b'-')));
        if bytes.get(i + 1 + sign).is_some_and(u8::is_ascii_digit) {
            i = digits(i + 1 + sign);
        }
    }
    i
}

/// What a word is: a resolved name, a keyword, a type, `pi`, a field.
fn word(
    text: &str,
    previous: u8,
    occurrence: Option<&crate::check::Occurrence>,
    repairable: &dyn Fn(ParamId) -> Option<bool>,
) -> Option<(TokenKind, u32)> {
    if let Some(occurrence) = occurrence {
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
                match repairable(id) {
                    Some(true) => modifiers |= modifier::REPAIRABLE,
                    Some(false) => modifiers |= modifier::UNREPAIRABLE,
                    None => {}
                }
                TokenKind::Parameter
            }
            Symbol::Builtin(_) => {
                modifiers |= modifier::DEFAULT_LIBRARY;
                TokenKind::Function
            }
        };
        return Some((kind, modifiers));
    }
    if previous == b'.' {
        return Some((TokenKind::Property, 0));
    }
    match text {
        "true" | "false" | "state" => Some((TokenKind::Keyword, 0)),
        "pi" => Some((
            TokenKind::Variable,
            modifier::READONLY | modifier::DEFAULT_LIBRARY,
        )),
        "num" | "bool" | "vec2" => Some((TokenKind::Type, 0)),
        // The other reserved words are keywords; those above come first.
        _ if KEYWORDS.contains(&text) => Some((TokenKind::Keyword, 0)),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use expect_test::{Expect, expect};

    use super::*;
    use crate::check::analyze;
    use crate::repairability;

    fn check(source: &str, expect: Expect) {
        let analysis = analyze(source);
        let rep = analysis.runnable().map(repairability::analyze);
        let repairable = |id| rep.as_ref().map(|r| r.is_repairable(id));
        let out: Vec<String> = tokens(source, &analysis, &repairable, None)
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
                "machine" Property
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
    fn lexing_edge_cases() {
        check(
            "machine M { states A; //// not docs\n /* multi\nline */ input v: vec2; param p = .5e3 in [1.5, 1e9];\n transition { if (v.x > 1.e) { return A; } } } /* open",
            expect![[r#"
                "machine" Keyword
                "M" Namespace declaration
                "states" Keyword
                "A" EnumMember declaration
                "//// not docs" Comment
                "/* multi\nline */" Comment
                "input" Keyword
                "v" Variable declaration readonly
                "vec2" Type
                "param" Keyword
                "p" Parameter declaration
                ".5e3" Number
                "in" Keyword
                "1.5" Number
                "1e9" Number
                "transition" Keyword
                "if" Keyword
                "v" Variable readonly
                "x" Property
                "1" Number
                "e" Property
                "return" Keyword
                "A" EnumMember
                "/* open" Comment"#]],
        );
    }

    #[test]
    fn a_range_limits_the_tokens() {
        let source = "machine M {\n  states A;\n  transition { return A; }\n}\n";
        let analysis = analyze(source);
        let start = source.find("transition").expect("there");
        let got = tokens(
            source,
            &analysis,
            &|_| None,
            Some(Span::new(start, source.len())),
        );
        let texts: Vec<&str> = got.iter().map(|t| &source[t.span.range()]).collect();
        assert_eq!(texts, ["transition", "return", "A"]);
    }
}
