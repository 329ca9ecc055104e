//! The canonical layout of RSM source, for `srtr fmt` and editors.
//!
//! [`format`] prints a file again from the leaves of its tree-sitter tree:
//! every token and every comment, in source order, with the whitespace
//! between them decided here. Working on tokens rather than on core's syntax
//! tree is what keeps comments: tree-sitter puts a comment wherever it falls,
//! at any depth of the tree, and the token stream has all of them in order.
//!
//! The formatter changes whitespace and nothing else. It never changes a
//! token: a number keeps its spelling (repairs rewrite numbers, and a
//! formatter must never change a value), parentheses stay as written, and
//! declarations keep their order. It never formats text with syntax errors,
//! and before it returns it parses its own output and compares the tokens and
//! comments with the input's, so that a bug here shows up as an error rather
//! than as a changed program. It does not reflow long lines or align
//! anything.
//!
//! # The canonical style
//!
//! `samples/fig3/attacker.rsm` is the model, and is its own formatting.
//!
//! - Two spaces of indentation per `{`; `{` ends the line that opens it, `}`
//!   is on a line of its own, and `} else {` and `} else if (…) {` share one.
//!   A body with nothing in it is `{}`.
//! - One declaration or statement per line.
//! - One space around binary operators, `=`, `in` and before `{`; one after
//!   `,` and `:`; none inside parentheses and brackets, before `,` `:` `;`,
//!   after a unary `-` or `!`, around the `.` of a field, or between a
//!   function's name and its `(`.
//! - Line breaks that the author put inside a declaration or statement are
//!   kept, and the continuation lines are indented four spaces more than the
//!   line the declaration or statement starts on. Breaks before `,` `;` `)`
//!   `]` `.` `{` and `else`, or after a unary operator or a `.`, are joined.
//!   Nothing else is broken or joined, and blank lines inside a statement go.
//! - Blank lines between declarations, statements and comments are kept, at
//!   most one in a row; none at the start or end of a block or of the file.
//! - A comment on a line of its own is indented like the code around it (in
//!   the middle of a statement, like a continuation line). A comment after
//!   code on the same line stays there, after the spaces the author put
//!   before it, so aligned comments stay aligned; with no space or with a tab
//!   before it, one space. A line comment always ends its line.
//! - Comment text is kept, without trailing whitespace. The lines after the
//!   first of a block comment move left or right with its first line, when
//!   they have the spaces to do so.
//! - No trailing whitespace and no tabs outside comments; the file ends with
//!   exactly one newline (an empty file stays empty).
//! - Line endings follow the first line of the input: a file that starts
//!   with CRLF comes out CRLF throughout, any other file LF.

use std::fmt;

use tree_sitter::Tree;

use crate::diagnostic::Diagnostic;
use crate::span::Span;
use crate::syntax;

/// Why a text was not formatted.
#[derive(Clone, Debug, PartialEq)]
pub enum FormatError {
    /// The text does not parse; this is its first syntax error. Like
    /// rustfmt, the formatter leaves broken code alone.
    Syntax(Box<Diagnostic>),
    /// Formatting would have changed the program: the output's tokens or
    /// comments differ from the input's at `span`. A bug in the formatter,
    /// caught before anyone writes the output.
    Unfaithful { span: Span },
}

impl FormatError {
    /// Where in the input the problem is.
    pub fn span(&self) -> Span {
        match self {
            FormatError::Syntax(diagnostic) => diagnostic.span,
            FormatError::Unfaithful { span } => *span,
        }
    }

    /// What is wrong, in the words of a diagnostic message.
    pub fn message(&self) -> &str {
        match self {
            FormatError::Syntax(diagnostic) => &diagnostic.message,
            FormatError::Unfaithful { .. } => {
                "formatting would change the tokens here (a bug in the formatter)"
            }
        }
    }
}

impl fmt::Display for FormatError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.message())
    }
}

impl std::error::Error for FormatError {}

/// `text` in the canonical style (see the module documentation), or why it
/// cannot be formatted. Formatting a formatted text gives it back unchanged.
pub fn format(text: &str) -> Result<String, FormatError> {
    let mut parser = syntax::parser();
    let tree = syntax::parse_tree(&mut parser, text, None);
    check_syntax(&tree, text)?;
    let input_tokens = tokens(&tree, text);
    let printed = Printer::print(text, &input_tokens);

    let output_tree = syntax::parse_tree(&mut parser, &printed, None);
    if output_tree.root_node().has_error() {
        let span = input_tokens
            .first()
            .map_or(Span::empty(0), |token| token.span);
        return Err(FormatError::Unfaithful { span });
    }
    let output_tokens = tokens(&output_tree, &printed);
    if let Some(span) = first_difference(&input_tokens, &output_tokens) {
        return Err(FormatError::Unfaithful { span });
    }

    if starts_with_crlf(text) {
        Ok(printed.replace('\n', "\r\n"))
    } else {
        Ok(printed)
    }
}

fn check_syntax(tree: &Tree, text: &str) -> Result<(), FormatError> {
    if !tree.root_node().has_error() {
        return Ok(());
    }
    let diagnostic = syntax::syntax_errors(tree, text)
        .into_iter()
        .next()
        .unwrap_or_else(|| {
            // Every ERROR and MISSING node gets a diagnostic, so this is only
            // a guard: a tree with errors is never formatted.
            Diagnostic::error(
                crate::diagnostic::Code::SyntaxError,
                Span::empty(0),
                "the text does not parse",
            )
        });
    Err(FormatError::Syntax(Box::new(diagnostic)))
}

fn starts_with_crlf(text: &str) -> bool {
    text.find('\n')
        .is_some_and(|newline| text[..newline].ends_with('\r'))
}

/// What a token asks of the whitespace around it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Class {
    /// `{`, opening a machine body or a block: it ends its line.
    Open,
    /// `}`: on a line of its own.
    Close,
    /// `;`, which ends every declaration and statement.
    Semicolon,
    /// `else`, which stays on the line of the `}` before it.
    Else,
    /// `//` and `///` comments, which run to the end of the line.
    LineComment,
    /// `/* */` comments.
    BlockComment,
    /// `,` `:` `)` `]`: no space before.
    Closing,
    /// `(` and `[`, except a call's `(`: no space after.
    Opening,
    /// The `(` of a call's arguments: no space on either side.
    CallOpening,
    /// A unary `-` or `!`: no space or line break after.
    Prefix,
    /// The `.` of a field: no space or line break on either side.
    Dot,
    /// Names, keywords, literals, binary operators and `=`: a space on each
    /// side.
    Word,
}

impl Class {
    fn is_comment(self) -> bool {
        matches!(self, Class::LineComment | Class::BlockComment)
    }

    /// No space between this token and the one after it.
    fn glues_after(self) -> bool {
        matches!(
            self,
            Class::Opening | Class::CallOpening | Class::Prefix | Class::Dot
        )
    }

    /// No space between this token and the one before it.
    fn glues_before(self) -> bool {
        matches!(
            self,
            Class::Closing | Class::Semicolon | Class::CallOpening | Class::Dot
        )
    }
}

/// One leaf of the tree: a token or a comment.
#[derive(Clone, Copy, Debug)]
struct Token<'t> {
    class: Class,
    /// The token's text in the source.
    text: &'t str,
    span: Span,
}

/// The leaves of a tree without errors, in source order.
fn tokens<'t>(tree: &Tree, text: &'t str) -> Vec<Token<'t>> {
    let mut tokens = Vec::new();
    let mut cursor = tree.walk();
    // The kinds of the nodes above the cursor, innermost last. The walk is a
    // loop, not a recursion, so that deeply nested input cannot overflow the
    // stack.
    let mut parents: Vec<&'static str> = Vec::new();
    if !cursor.goto_first_child() {
        return tokens;
    }
    parents.push(tree.root_node().kind());
    loop {
        let node = cursor.node();
        if node.child_count() > 0 {
            parents.push(node.kind());
            cursor.goto_first_child();
            continue;
        }
        let parent = parents.last().copied().unwrap_or("");
        let span = Span::new(node.start_byte(), node.end_byte());
        tokens.push(Token {
            class: classify(node.kind(), parent),
            text: &text[span.range()],
            span,
        });
        while !cursor.goto_next_sibling() {
            if !cursor.goto_parent() {
                return tokens;
            }
            parents.pop();
        }
    }
}

/// The class of a leaf of kind `kind` whose parent is of kind `parent`.
fn classify(kind: &str, parent: &str) -> Class {
    match kind {
        "{" => Class::Open,
        "}" => Class::Close,
        ";" => Class::Semicolon,
        "else" => Class::Else,
        "line_comment" | "doc_comment" => Class::LineComment,
        "block_comment" => Class::BlockComment,
        "," | ":" | ")" | "]" => Class::Closing,
        "(" if parent == "arguments" => Class::CallOpening,
        "(" | "[" => Class::Opening,
        "-" | "!" if parent == "unary_expression" => Class::Prefix,
        "." => Class::Dot,
        _ => Class::Word,
    }
}

/// What goes between two tokens.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Gap {
    /// Nothing: `f(`, `a;`.
    None,
    /// This many spaces.
    Spaces(usize),
    /// A line break, with a blank line before the next line if `blank`, and
    /// the next line indented as a continuation if `continuation`.
    Line { blank: bool, continuation: bool },
}

/// Prints tokens in the canonical layout, with LF line endings.
struct Printer<'t> {
    /// The source the tokens come from, for the whitespace between them.
    text: &'t str,
    /// The formatted text so far.
    out: String,
    /// How many `{` are open: two spaces of indentation each.
    depth: usize,
    /// Whether the next code token starts a declaration or a statement (or
    /// is the `else` after a `}`). Comments leave it as it is.
    at_boundary: bool,
    /// Whether the current output line holds code, not only comments.
    line_has_code: bool,
}

/// Extra indentation of a continuation line.
const CONTINUATION: usize = 4;

impl<'t> Printer<'t> {
    fn print(text: &'t str, tokens: &[Token<'t>]) -> String {
        let mut printer = Printer {
            text,
            out: String::with_capacity(text.len() + text.len() / 8),
            depth: 0,
            at_boundary: true,
            line_has_code: false,
        };
        for (i, token) in tokens.iter().enumerate() {
            if token.class == Class::Close {
                printer.depth = printer.depth.saturating_sub(1);
            }
            if let Some(previous) = i.checked_sub(1).map(|j| &tokens[j]) {
                let next_start = tokens.get(i + 1).map_or(text.len(), |t| t.span.start);
                let gap = printer.gap(previous, token, next_start);
                printer.write_gap(gap);
            }
            printer.write_token(token);
        }
        if !tokens.is_empty() {
            printer.out.push('\n');
        }
        printer.out
    }

    /// The gap between `previous` and `next`; `next_start` is where the
    /// token after `next` starts (the end of the text if there is none).
    fn gap(&self, previous: &Token<'_>, next: &Token<'_>, next_start: usize) -> Gap {
        let between = &self.text[previous.span.end..next.span.start];
        let newlines = between.matches('\n').count();
        let blank = newlines >= 2 && previous.class != Class::Open;

        if next.class == Class::Close {
            return if previous.class == Class::Open {
                Gap::None
            } else {
                Gap::Line {
                    blank: false,
                    continuation: false,
                }
            };
        }
        if previous.class == Class::LineComment {
            return self.own_line(blank);
        }
        if next.class.is_comment() {
            if newlines > 0 {
                return self.own_line(blank);
            }
            let ends_line = next.class == Class::LineComment
                || self.text[next.span.end..next_start].contains('\n')
                || next_start == self.text.len();
            if ends_line {
                return Gap::Spaces(trailing_spaces(between, previous.class));
            }
            return canonical(previous.class, next.class);
        }
        // `next` is code from here on.
        if previous.class == Class::BlockComment
            && newlines > 0
            && (self.at_boundary || breakable(previous.class, next.class))
        {
            return self.own_line(blank);
        }
        if next.class == Class::Else {
            return Gap::Spaces(1);
        }
        if self.at_boundary {
            if self.line_has_code {
                return Gap::Line {
                    blank,
                    continuation: false,
                };
            }
            // Only comments on this line so far: `/* note */ states A;`.
            return canonical(previous.class, next.class);
        }
        if newlines > 0 && breakable(previous.class, next.class) {
            return Gap::Line {
                blank: false,
                continuation: true,
            };
        }
        canonical(previous.class, next.class)
    }

    /// The break before something on a line of its own: at the block's
    /// indentation between declarations and statements, keeping one blank
    /// line; as a continuation line inside one, without blank lines.
    fn own_line(&self, blank: bool) -> Gap {
        if self.at_boundary {
            Gap::Line {
                blank,
                continuation: false,
            }
        } else {
            Gap::Line {
                blank: false,
                continuation: true,
            }
        }
    }

    fn write_gap(&mut self, gap: Gap) {
        match gap {
            Gap::None => {}
            Gap::Spaces(n) => self.out.extend(std::iter::repeat_n(' ', n)),
            Gap::Line {
                blank,
                continuation,
            } => {
                self.out.push('\n');
                if blank {
                    self.out.push('\n');
                }
                let indent = 2 * self.depth + if continuation { CONTINUATION } else { 0 };
                self.out.extend(std::iter::repeat_n(' ', indent));
                self.line_has_code = false;
            }
        }
    }

    fn write_token(&mut self, token: &Token<'_>) {
        match token.class {
            Class::LineComment => self.out.push_str(token.text.trim_end()),
            Class::BlockComment => self.write_block_comment(token),
            class => {
                self.out.push_str(token.text);
                self.line_has_code = true;
                match class {
                    Class::Open => {
                        self.depth += 1;
                        self.at_boundary = true;
                    }
                    Class::Semicolon | Class::Close => self.at_boundary = true,
                    _ => self.at_boundary = false,
                }
            }
        }
    }

    /// A block comment, its lines without trailing whitespace, and the lines
    /// after the first moved by as many columns as the first one moved.
    fn write_block_comment(&mut self, token: &Token<'_>) {
        let line_start = self.out.rfind('\n').map_or(0, |i| i + 1);
        let new_column = self.out[line_start..].chars().count();
        let old_column = column(self.text, token.span.start);
        let mut lines = token.text.split('\n').map(str::trim_end);
        self.out.push_str(lines.next().unwrap_or_default());
        let rest: Vec<&str> = lines.collect();
        // Moving left takes spaces off the front of every line; a line
        // without them (a tab, or text further left) keeps the comment as it
        // is.
        let (pad, cut) = if new_column >= old_column {
            (new_column - old_column, 0)
        } else {
            let cut = old_column - new_column;
            let room = rest.iter().all(|line| {
                line.is_empty() || (line.len() >= cut && line.bytes().take(cut).all(|b| b == b' '))
            });
            (0, if room { cut } else { 0 })
        };
        for line in rest {
            self.out.push('\n');
            if !line.is_empty() {
                self.out.extend(std::iter::repeat_n(' ', pad));
                self.out.push_str(&line[cut..]);
            }
        }
    }
}

/// The column (in characters, from 0) of `offset` in `text`.
fn column(text: &str, offset: usize) -> usize {
    let line_start = text[..offset].rfind('\n').map_or(0, |i| i + 1);
    text[line_start..offset].chars().count()
}

/// The spaces before a comment that ends a line of code: the author's, so
/// that aligned comments stay aligned, unless there were none or they hold a
/// tab.
fn trailing_spaces(between: &str, previous: Class) -> usize {
    if !between.is_empty() && between.bytes().all(|b| b == b' ') {
        between.len()
    } else {
        usize::from(!previous.glues_after())
    }
}

/// The gap between two tokens on one line.
fn canonical(previous: Class, next: Class) -> Gap {
    if previous.glues_after() || next.glues_before() {
        Gap::None
    } else {
        Gap::Spaces(1)
    }
}

/// Whether an author's line break between the two tokens is kept.
fn breakable(previous: Class, next: Class) -> bool {
    !next.glues_before()
        && !matches!(next, Class::Open | Class::Else)
        && !matches!(previous, Class::Prefix | Class::Dot)
}

/// The span of the first input token that the output does not reproduce,
/// comparing comments without the whitespace the formatter may change.
fn first_difference(input: &[Token<'_>], output: &[Token<'_>]) -> Option<Span> {
    for (i, token) in input.iter().enumerate() {
        let same = output.get(i).is_some_and(|other| same_token(token, other));
        if !same {
            return Some(token.span);
        }
    }
    (output.len() > input.len()).then(|| input.last().map_or(Span::empty(0), |token| token.span))
}

fn same_token(a: &Token<'_>, b: &Token<'_>) -> bool {
    a.class == b.class
        && if a.class.is_comment() {
            comment_lines(a.text).eq(comment_lines(b.text))
        } else {
            a.text == b.text
        }
}

/// A comment's lines as the formatter keeps them: the first without trailing
/// whitespace, the others without leading or trailing whitespace.
fn comment_lines(text: &str) -> impl Iterator<Item = &str> {
    text.split('\n')
        .enumerate()
        .map(|(i, line)| if i == 0 { line.trim_end() } else { line.trim() })
}

#[cfg(test)]
mod tests;
