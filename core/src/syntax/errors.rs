//! Syntax errors: one diagnostic per ERROR or MISSING node, saying what the
//! parser expected there and what it found instead.
//!
//! The expected set comes from the parse table: the symbols valid in the parse
//! state right after the last good token, grouped into words a user knows
//! ("an expression", "a declaration") instead of a list of forty tokens.

use std::collections::BTreeSet;

use tree_sitter::{Language, Node, Tree};

use crate::diagnostic::{Code, Diagnostic};
use crate::span::Span;

pub(super) fn collect(tree: &Tree, text: &str) -> Vec<Diagnostic> {
    if let Some(at) = lone_carriage_return(text) {
        return vec![carriage_return_line_endings(text, at)];
    }
    let mut diagnostics = parse_errors(tree, text);
    diagnostics.extend(direction_controls_in_comments(tree, text));
    diagnostics.sort_by_key(|d| (d.span.start, d.span.end));
    diagnostics
}

/// The first `\r` not followed by `\n`.
fn lone_carriage_return(text: &str) -> Option<usize> {
    text.match_indices('\r')
        .map(|(at, _)| at)
        .find(|&at| text.as_bytes().get(at + 1) != Some(&b'\n'))
}

/// Lines ended by a carriage return alone (classic Mac OS): srtr, like
/// rustc, ends lines only at `\n` (or `\r\n`), so the first `//` comment
/// would run to the end of the file and every line number would be 1. The
/// only diagnostic of such a file: the rest would follow from it.
fn carriage_return_line_endings(text: &str, at: usize) -> Diagnostic {
    let mut fixed = String::with_capacity(text.len());
    let mut chars = text.chars().peekable();
    while let Some(c) = chars.next() {
        if c == '\r' && chars.peek() != Some(&'\n') {
            fixed.push('\n');
        } else {
            fixed.push(c);
        }
    }
    Diagnostic::error(
        Code::LineEndings,
        Span::new(at, at + 1),
        "this line ends with a carriage return alone; srtr reads lines ended by LF or CRLF",
    )
    .with_span_label("a lone `\\r`")
    .with_note(
        "classic Mac OS line endings: read as one line, the first `//` comment \
         would hide the rest of the file",
    )
    .with_fix(
        "end every line with LF",
        vec![crate::span::TextEdit {
            span: Span::new(0, text.len()),
            new_text: fixed,
        }],
    )
}

/// The characters that change the order in which text is shown (the
/// explicit embeddings, overrides and isolates of Unicode's bidirectional
/// algorithm), as rustc lists them.
const DIRECTION_CONTROLS: [(char, &str); 9] = [
    ('\u{202a}', "LEFT-TO-RIGHT EMBEDDING"),
    ('\u{202b}', "RIGHT-TO-LEFT EMBEDDING"),
    ('\u{202c}', "POP DIRECTIONAL FORMATTING"),
    ('\u{202d}', "LEFT-TO-RIGHT OVERRIDE"),
    ('\u{202e}', "RIGHT-TO-LEFT OVERRIDE"),
    ('\u{2066}', "LEFT-TO-RIGHT ISOLATE"),
    ('\u{2067}', "RIGHT-TO-LEFT ISOLATE"),
    ('\u{2068}', "FIRST STRONG ISOLATE"),
    ('\u{2069}', "POP DIRECTIONAL ISOLATE"),
];

/// An error for every direction control inside a comment: the "Trojan
/// Source" trick (CVE-2021-42574), where a comment reorders how the code
/// after it is shown, so that a reviewer reads one program and srtr runs
/// another. Outside comments such a character is a syntax error already.
fn direction_controls_in_comments(tree: &Tree, text: &str) -> Vec<Diagnostic> {
    // Each encodes in UTF-8 as 0xE2 and two more: text without that byte
    // (all ASCII text) has none, and costs one byte scan.
    if !text.as_bytes().contains(&0xe2) {
        return Vec::new();
    }
    let root = tree.root_node();
    text.char_indices()
        .filter_map(|(at, c)| {
            let (_, name) = DIRECTION_CONTROLS.iter().find(|(d, _)| *d == c)?;
            let end = at + c.len_utf8();
            let node = root.descendant_for_byte_range(at, end)?;
            node.kind().ends_with("comment").then(|| {
                Diagnostic::error(
                    Code::TextDirectionControl,
                    Span::new(at, end),
                    format!(
                        "this comment holds U+{:04X} {name}, which changes how the text after it is shown",
                        u32::from(c)
                    ),
                )
                .with_span_label("invisible here")
                .with_note(
                    "an editor may then show code in another order than srtr reads it \
                     (the \"Trojan Source\" attack, CVE-2021-42574)",
                )
                .with_fix(
                    "remove the character",
                    vec![crate::span::TextEdit {
                        span: Span::new(at, end),
                        new_text: String::new(),
                    }],
                )
            })
        })
        .collect()
}

fn parse_errors(tree: &Tree, text: &str) -> Vec<Diagnostic> {
    let mut diagnostics = Vec::new();
    let root = tree.root_node();
    if !root.has_error() {
        return diagnostics;
    }
    let language = tree.language();
    let mut stack = vec![root];
    while let Some(node) = stack.pop() {
        if node.is_error() {
            // A lone `}` after an earlier error is that error's echo: the
            // parser skipped the `{` it closes.
            if diagnostics.is_empty() || !only_closing_braces(node) {
                diagnostics.push(unexpected(&language, node, text));
            }
        } else if node.is_missing() {
            diagnostics.push(missing(node, text));
        } else if node.has_error() {
            // Push in reverse so that errors come out in source order.
            for i in (0..node.child_count()).rev() {
                if let Some(child) = node.child(i as _) {
                    stack.push(child);
                }
            }
        }
    }
    diagnostics
}

fn only_closing_braces(node: Node<'_>) -> bool {
    let mut cursor = node.walk();
    let kids: Vec<Node<'_>> = node
        .children(&mut cursor)
        .filter(|kid| !kid.is_extra())
        .collect();
    !kids.is_empty() && kids.iter().all(|kid| kid.kind() == "}")
}

/// A MISSING node: the parser inserted a token to recover.
fn missing(node: Node<'_>, text: &str) -> Diagnostic {
    let what = if node.kind() == "identifier" && !names_only(node) {
        "an expression".to_owned()
    } else {
        describe(node.kind(), node.is_named())
    };
    let found = next_token(node, text);
    let message = format!("expected {what}, found {}", found.description);
    // Point at the end of the token before, where the missing one belongs:
    // `let x = 1` + newline + `return` should underline after `1`, not `return`.
    let at = previous_leaf(node).map_or(node.start_byte(), |leaf| leaf.end_byte());
    Diagnostic::error(Code::SyntaxError, Span::empty(at), message)
        .with_span_label(format!("expected {what} here"))
}

/// An ERROR node: tokens the parser could not fit anywhere.
fn unexpected(language: &Language, node: Node<'_>, text: &str) -> Diagnostic {
    // Where inside the skipped text the parse actually went wrong: in
    // `if (k > 0 { ... }` it is the `{`, where a `)` was expected, and not the
    // `if` where the skipped text starts.
    let (offender, state) = match first_invalid_child(language, node) {
        Some((child, state)) => (child, Some(state)),
        None => {
            // The state in which the parser met the first skipped token; 0
            // is the error state, which says nothing.
            let state = [
                Some(first_leaf(node).parse_state()),
                previous_leaf(node).map(|leaf| leaf.next_parse_state()),
            ]
            .into_iter()
            .flatten()
            .find(|&state| state != 0);
            (node, state)
        }
    };
    let found = first_token(offender, text);
    let expected = state.and_then(|state| expected_in_state(language, state));
    let span = if node.start_byte() == node.end_byte() {
        Span::empty(node.start_byte())
    } else {
        found.span
    };
    let message = match &expected {
        Some(expected) => format!("expected {expected}, found {}", found.description),
        None => format!("unexpected {}", found.description),
    };
    let mut diagnostic = Diagnostic::error(Code::SyntaxError, span, message);
    diagnostic = diagnostic.with_span_label(format!("unexpected {}", found.description));
    if node.end_byte() > found.span.end {
        diagnostic = diagnostic.with_label(
            Span::new(node.start_byte(), node.end_byte()),
            "the parser skipped this text",
        );
    }
    diagnostic
}

/// Replays the parse over the ERROR node's children from the state of the
/// first one, and returns the first child that is not valid in the state
/// reached, with that state.
fn first_invalid_child<'t>(language: &Language, node: Node<'t>) -> Option<(Node<'t>, u16)> {
    let mut cursor = node.walk();
    let kids: Vec<Node<'t>> = node
        .children(&mut cursor)
        .filter(|kid| !kid.is_extra())
        .collect();
    let mut state = first_leaf(*kids.first()?).parse_state();
    for kid in kids {
        if state == 0 {
            return None;
        }
        let token = first_leaf(kid);
        if token.is_error() || kid.is_error() {
            return None;
        }
        if !valid_in(language, state, token.kind_id()) {
            return Some((kid, state));
        }
        state = language.next_state(state, kid.grammar_id());
    }
    None
}

fn valid_in(language: &Language, state: u16, symbol: u16) -> bool {
    language
        .lookahead_iterator(state)
        .is_some_and(|mut symbols| symbols.any(|s| s == symbol))
}

struct Found {
    description: String,
    span: Span,
}

fn first_leaf(node: Node<'_>) -> Node<'_> {
    let mut leaf = node;
    while let Some(child) = leaf.child(0) {
        leaf = child;
    }
    leaf
}

fn first_token(node: Node<'_>, text: &str) -> Found {
    describe_token(first_leaf(node), text)
}

fn next_token(node: Node<'_>, text: &str) -> Found {
    let mut current = node;
    loop {
        if let Some(sibling) = current.next_sibling() {
            let mut leaf = sibling;
            while let Some(child) = leaf.child(0) {
                leaf = child;
            }
            return describe_token(leaf, text);
        }
        match current.parent() {
            Some(parent) => current = parent,
            None => {
                return Found {
                    description: "end of file".to_owned(),
                    span: Span::empty(text.len()),
                };
            }
        }
    }
}

fn describe_token(leaf: Node<'_>, text: &str) -> Found {
    let span = Span::new(leaf.start_byte(), leaf.end_byte());
    if span.is_empty() {
        return Found {
            description: "end of file".to_owned(),
            span,
        };
    }
    let token = &text[span.range()];
    let description = match leaf.kind() {
        "line_comment" | "block_comment" | "doc_comment" => "a comment".to_owned(),
        _ => {
            let shown: String = token.chars().take(24).collect();
            format!("`{shown}`")
        }
    };
    Found { description, span }
}

/// The last leaf before `node` in source order, skipping comments.
fn previous_leaf(node: Node<'_>) -> Option<Node<'_>> {
    let mut current = node;
    loop {
        match current.prev_sibling() {
            Some(sibling) => {
                let mut leaf = sibling;
                while leaf.child_count() > 0 {
                    leaf = leaf.child(leaf.child_count() - 1)?;
                }
                if leaf.is_extra() || leaf.is_missing() || leaf.start_byte() == leaf.end_byte() {
                    current = sibling;
                    continue;
                }
                return Some(leaf);
            }
            None => current = current.parent()?,
        }
    }
}

/// The tokens valid in `state`, in words.
fn expected_in_state(language: &Language, state: u16) -> Option<String> {
    let iterator = language.lookahead_iterator(state)?;
    let mut tokens = BTreeSet::new();
    for symbol in iterator {
        if !language.node_kind_is_visible(symbol) {
            continue;
        }
        let Some(kind) = language.node_kind_for_id(symbol) else {
            continue;
        };
        let named = language.node_kind_is_named(symbol);
        // Named symbols other than these two are rules, not tokens; their
        // first tokens are in the set already.
        if named && !matches!(kind, "identifier" | "number") {
            continue;
        }
        if kind != "end" {
            tokens.insert((named, kind));
        }
    }
    let names = group(&tokens);
    match names.len() {
        0 => None,
        1 => Some(names[0].clone()),
        2 => Some(format!("{} or {}", names[0], names[1])),
        _ => {
            let (last, rest) = names.split_last()?;
            Some(format!("one of {}, or {last}", rest.join(", ")))
        }
    }
}

const EXPRESSION_STARTS: &[&str] = &[
    "identifier",
    "number",
    "(",
    "-",
    "!",
    "true",
    "false",
    "pi",
    "state",
];
const DECLARATION_STARTS: &[&str] = &[
    "states",
    "start",
    "final",
    "input",
    "var",
    "param",
    "transition",
];
const STATEMENT_STARTS: &[&str] = &["let", "if", "return"];
const BINARY_OPERATORS: &[&str] = &[
    "||", "&&", "==", "!=", "<", "<=", ">", ">=", "+", "-", "*", "/",
];

/// Names a set of tokens the way a user thinks of it.
fn group(tokens: &BTreeSet<(bool, &str)>) -> Vec<String> {
    let kinds: BTreeSet<&str> = tokens.iter().map(|&(_, kind)| kind).collect();
    let has_all = |set: &[&str]| set.iter().all(|kind| kinds.contains(kind));
    let mut covered = BTreeSet::new();
    let mut names = Vec::new();
    for (set, name) in [
        (DECLARATION_STARTS, "a declaration"),
        (STATEMENT_STARTS, "a statement"),
        (EXPRESSION_STARTS, "an expression"),
        (BINARY_OPERATORS, "an operator"),
    ] {
        if has_all(set) {
            names.push(name.to_owned());
            covered.extend(set.iter().copied());
        }
    }
    // `.field` is part of "an operator" for a user reading "expected an operator".
    if covered.contains("+") {
        covered.insert(".");
        covered.insert("(");
    }
    for &(named, kind) in tokens {
        if covered.contains(kind) {
            continue;
        }
        names.push(describe(kind, named));
    }
    names
}

/// Whether `node` sits where only a name may stand (a declared name, a
/// function, a field), as opposed to where any expression may.
fn names_only(node: Node<'_>) -> bool {
    let Some(parent) = node.parent() else {
        return false;
    };
    let index = (0..parent.child_count()).find(|&i| parent.child(i) == Some(node));
    let field = index.and_then(|i| parent.field_name_for_child(i as u32));
    matches!(field, Some("name" | "state" | "function" | "field"))
}

fn describe(kind: &str, named: bool) -> String {
    if !named {
        return format!("`{kind}`");
    }
    match kind {
        "identifier" => "a name".to_owned(),
        "number" => "a number".to_owned(),
        "primitive_type" => "a type (`num`, `bool` or `vec2`)".to_owned(),
        "boolean" => "`true` or `false`".to_owned(),
        other => other.replace('_', " "),
    }
}

#[cfg(test)]
mod tests {
    use crate::diagnostic::Code;

    #[test]
    fn direction_controls_in_comments_are_errors() {
        let text = "machine M {\n  states A, B; // \u{202e}} ;B nruter {\u{2066}\n  /* \u{2067} */\n  /// \u{202a}\n  input x: num;\n  transition { return A; }\n}\n";
        let analysis = crate::analyze(text);
        let found: Vec<&str> = analysis
            .diagnostics
            .iter()
            .filter(|d| d.code == Code::TextDirectionControl)
            .map(|d| &text[d.span.range()])
            .collect();
        assert_eq!(found, ["\u{202e}", "\u{2066}", "\u{2067}", "\u{202a}"]);
        let first = &analysis.diagnostics[0];
        assert_eq!(
            first.message,
            "this comment holds U+202E RIGHT-TO-LEFT OVERRIDE, which changes how the text after it is shown"
        );
        assert!(first.fix.is_some(), "a fix removes it");
        assert!(analysis.runnable().is_none(), "an error: the gate fails");
        // Right-to-left text itself is fine.
        let hebrew = "machine M {\n  states A; // שלום\n  transition { return A; }\n}\n";
        assert!(crate::analyze(hebrew).diagnostics.is_empty());
    }

    #[test]
    fn lines_ended_by_a_lone_carriage_return_are_one_clear_error() {
        let lf = "machine M {\n  states A; // a comment\n  transition { return A; }\n}\n";
        let cr = lf.replace('\n', "\r");
        let analysis = crate::analyze(&cr);
        let codes: Vec<Code> = analysis.diagnostics.iter().map(|d| d.code).collect();
        assert_eq!(codes, [Code::LineEndings]);
        let error = &analysis.diagnostics[0];
        assert_eq!(error.span.start, cr.find('\r').expect("a CR"));
        let fix = error.fix.as_ref().expect("a fix");
        assert_eq!(fix.edits[0].new_text, lf);
        assert!(
            crate::analyze(&fix.edits[0].new_text)
                .diagnostics
                .is_empty()
        );
        // CRLF is fine, and so is a mix of LF and CRLF.
        assert!(
            crate::analyze(&lf.replace('\n', "\r\n"))
                .diagnostics
                .is_empty()
        );
        assert!(
            crate::analyze(&lf.replacen('\n', "\r\n", 2))
                .diagnostics
                .is_empty()
        );
    }
}
