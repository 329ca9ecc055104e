//! A small YAML tree that remembers where everything is: mappings with their
//! keys in order, sequences, and scalars with their text, style and byte
//! span, built from `saphyr-parser`'s events.
//!
//! It exists for ROS 2 parameter files (SPEC §6.1, [`crate::deploy`]): srtr
//! reads a value there, reports it at its line and column, and rewrites the
//! bytes of that one scalar, so every scalar knows the bytes it was written
//! as ([`Scalar::span`]) and the bytes a new value may replace
//! ([`Scalar::content`]: inside the quotes of a quoted scalar). It does not
//! resolve types (a scalar is its text; [`crate::deploy`] decides what is a
//! number), does not follow aliases (they are an error: a repair could not
//! say which value it rewrites), and holds one document. Input is capped in
//! size ([`MAX_LEN`]) and nesting ([`MAX_DEPTH`]); the tree is built with an
//! explicit stack, so no input recurses. It reads no files.

use std::collections::HashMap;
use std::fmt;

use saphyr_parser::{Event, Parser, ScalarStyle};

use crate::span::{LineCol, LineIndex, Span};

/// The largest text parsed: 4 MiB, the cap of a project file.
pub const MAX_LEN: usize = 4 << 20;

/// The deepest nesting of mappings and sequences accepted. A parameters
/// file nests a namespace or two, the node, `ros__parameters` and the
/// parameters' own groups.
pub const MAX_DEPTH: usize = 64;

/// One node of the tree.
#[derive(Clone, Debug, PartialEq)]
pub enum Node {
    Mapping(Mapping),
    Sequence(Sequence),
    Scalar(Scalar),
}

/// `key: value` pairs, in the order written.
#[derive(Clone, Debug, PartialEq)]
pub struct Mapping {
    pub entries: Vec<Entry>,
    /// From the first key (or `{`) to the end of the last value (or `}`).
    pub span: Span,
    /// Written `{ … }`.
    pub flow: bool,
}

/// One entry of a [`Mapping`]. Keys are scalars: a mapping or sequence as
/// a key is an error.
#[derive(Clone, Debug, PartialEq)]
pub struct Entry {
    pub key: Scalar,
    pub value: Node,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Sequence {
    pub items: Vec<Node>,
    pub span: Span,
}

/// A scalar: its value (quotes and escapes resolved), how it was written,
/// and where.
#[derive(Clone, Debug, PartialEq)]
pub struct Scalar {
    pub value: String,
    pub style: Style,
    /// The scalar as written, quotes included, anchor and tag left out.
    pub span: Span,
    /// The bytes a new value replaces while the style stays: the scalar
    /// itself when plain and on one line, what lies between the quotes when
    /// quoted; `None` for block scalars, multi-line plain scalars and empty
    /// values, which cannot be rewritten in place.
    pub content: Option<Span>,
    /// The type a core-schema tag gives it (`!!str 80` is a string), which
    /// overrides what its text reads as.
    pub tag: Option<CoreTag>,
}

/// A tag of YAML's core schema on a scalar: `!!str`, `!!int`, `!!float`,
/// `!!bool`, or any other (`!custom`, `!!binary`).
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum CoreTag {
    Str,
    Int,
    Float,
    Bool,
    /// Another tag, as written.
    Other(String),
}

/// How a scalar is written.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Style {
    Plain,
    SingleQuoted,
    DoubleQuoted,
    /// `|`
    Literal,
    /// `>`
    Folded,
}

impl Style {
    /// Whether the scalar is written in quotes.
    pub fn is_quoted(self) -> bool {
        matches!(self, Style::SingleQuoted | Style::DoubleQuoted)
    }
}

impl Node {
    pub fn span(&self) -> Span {
        match self {
            Node::Mapping(m) => m.span,
            Node::Sequence(s) => s.span,
            Node::Scalar(s) => s.span,
        }
    }

    /// What the node is, for messages: "a mapping", "a sequence", "a scalar".
    pub fn kind(&self) -> &'static str {
        match self {
            Node::Mapping(_) => "a mapping",
            Node::Sequence(_) => "a sequence",
            Node::Scalar(_) => "a scalar",
        }
    }
}

impl Mapping {
    /// The value of the first entry whose key is `key`.
    pub fn get(&self, key: &str) -> Option<&Node> {
        self.entries
            .iter()
            .find(|e| e.key.value == key)
            .map(|e| &e.value)
    }
}

/// Text that is not YAML this reader accepts: where, and why.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct YamlError {
    /// Byte offsets into the text.
    pub span: Span,
    /// Where `span` starts, 1-based (the column counts characters).
    pub line_col: LineCol,
    pub message: String,
}

impl fmt::Display for YamlError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let LineCol { line, column } = self.line_col;
        write!(f, "{line}:{column}: {}", self.message)
    }
}

impl std::error::Error for YamlError {}

/// The tree of the one document in `text`; `None` when the text holds no
/// document (empty, or comments only).
pub fn parse(text: &str) -> Result<Option<Node>, YamlError> {
    let mut builder = Builder {
        text,
        index: LineIndex::new(text),
        bytes: Bytes::new(text),
        stack: Vec::new(),
        root: None,
        documents: 0,
    };
    if text.len() > MAX_LEN {
        return Err(builder.error(
            Span::empty(0),
            format!(
                "the file is {} bytes; srtr reads parameter files of at most {MAX_LEN} bytes",
                text.len()
            ),
        ));
    }
    for event in Parser::new_from_str(text) {
        match event {
            Ok((event, span)) => {
                let start = builder.bytes.byte(span.start.index());
                let end = builder.bytes.byte(span.end.index()).max(start);
                builder.event(event, start, end)?;
            }
            Err(error) => {
                let at = builder.bytes.byte(error.marker().index());
                return Err(
                    builder.error(Span::empty(at), format!("invalid YAML: {}", error.info()))
                );
            }
        }
    }
    Ok(builder.root)
}

/// A mapping or sequence whose end has not come yet.
enum Open {
    Mapping {
        entries: Vec<Entry>,
        /// Where each key of `entries` starts, by its value, to find a
        /// duplicate in constant time.
        keys: HashMap<String, usize>,
        /// A key read, waiting for its value.
        key: Option<Scalar>,
        start: usize,
        flow: bool,
    },
    Sequence {
        items: Vec<Node>,
        start: usize,
        flow: bool,
    },
}

/// The tree being built from the events, one at a time.
struct Builder<'a> {
    text: &'a str,
    /// For the line of an earlier key in "duplicate key" errors.
    index: LineIndex,
    /// The parser's positions count characters; spans are bytes.
    bytes: Bytes<'a>,
    /// The mappings and sequences open, innermost last.
    stack: Vec<Open>,
    root: Option<Node>,
    /// Documents begun so far.
    documents: usize,
}

impl Builder<'_> {
    fn error(&self, span: Span, message: impl Into<String>) -> YamlError {
        YamlError {
            span,
            line_col: self.index.line_col(self.text, span.start),
            message: message.into(),
        }
    }

    fn event(&mut self, event: Event<'_>, start: usize, end: usize) -> Result<(), YamlError> {
        match event {
            Event::DocumentStart(_) => {
                self.documents += 1;
                if self.documents > 1 {
                    return Err(self.error(
                        Span::new(start, end),
                        "a second YAML document; a parameters file holds one",
                    ));
                }
            }
            Event::Alias(_) => {
                return Err(self.error(
                    Span::new(start, end),
                    "aliases (`*name`) are not supported: a repair could not tell which value \
                     to rewrite; write the value out",
                ));
            }
            Event::Scalar(value, style, _anchor, tag) => {
                let mut scalar = self.scalar(value.into_owned(), style, start, end);
                scalar.tag =
                    tag.map(
                        |tag| match (tag.is_yaml_core_schema(), tag.suffix.as_str()) {
                            (true, "str") => CoreTag::Str,
                            (true, "int") => CoreTag::Int,
                            (true, "float") => CoreTag::Float,
                            (true, "bool") => CoreTag::Bool,
                            _ => CoreTag::Other(tag.to_string()),
                        },
                    );
                self.add(Node::Scalar(scalar))?;
            }
            Event::MappingStart(..) | Event::SequenceStart(..) => {
                if self.stack.len() >= MAX_DEPTH {
                    return Err(self.error(
                        Span::new(start, end),
                        format!("nesting deeper than {MAX_DEPTH} levels"),
                    ));
                }
                // A block collection starts with an empty span at its first
                // entry; a flow one at its bracket.
                let flow = end > start;
                self.stack.push(match event {
                    Event::MappingStart(..) => Open::Mapping {
                        entries: Vec::new(),
                        keys: HashMap::new(),
                        key: None,
                        start,
                        flow,
                    },
                    _ => Open::Sequence {
                        items: Vec::new(),
                        start,
                        flow,
                    },
                });
            }
            Event::MappingEnd | Event::SequenceEnd => {
                let Some(open) = self.stack.pop() else {
                    return Ok(());
                };
                let node = match open {
                    Open::Mapping {
                        entries,
                        start,
                        flow,
                        ..
                    } => {
                        let last = entries.last().map_or(start, |e| e.value.span().end);
                        let end = if flow { end } else { last };
                        Node::Mapping(Mapping {
                            entries,
                            span: Span::new(start, end.max(start)),
                            flow,
                        })
                    }
                    Open::Sequence { items, start, flow } => {
                        let last = items.last().map_or(start, |i| i.span().end);
                        let end = if flow { end } else { last };
                        Node::Sequence(Sequence {
                            items,
                            span: Span::new(start, end.max(start)),
                        })
                    }
                };
                self.add(node)?;
            }
            Event::Nothing | Event::StreamStart | Event::StreamEnd | Event::DocumentEnd => {}
        }
        Ok(())
    }

    /// Puts a finished node where it belongs: the root, a key, a value or
    /// an item.
    fn add(&mut self, node: Node) -> Result<(), YamlError> {
        let (first_key, wants_key) = match self.stack.last() {
            None => {
                self.root = Some(node);
                return Ok(());
            }
            Some(Open::Mapping {
                keys, key: None, ..
            }) => {
                let first = match &node {
                    Node::Scalar(scalar) => keys.get(&scalar.value).copied(),
                    _ => None,
                };
                (first, true)
            }
            Some(_) => (None, false),
        };
        if wants_key {
            let Node::Scalar(scalar) = node else {
                return Err(self.error(
                    node.span(),
                    format!(
                        "a key that is {}; keys of a parameters file are names",
                        node.kind()
                    ),
                ));
            };
            if let Some(first) = first_key {
                let line = self.index.line_col(self.text, first).line;
                return Err(self.error(
                    scalar.span,
                    format!(
                        "duplicate key `{}`; the first is on line {line}",
                        scalar.value
                    ),
                ));
            }
            if let Some(Open::Mapping { key, .. }) = self.stack.last_mut() {
                *key = Some(scalar);
            }
            return Ok(());
        }
        match self.stack.last_mut() {
            Some(Open::Sequence { items, .. }) => items.push(node),
            Some(Open::Mapping {
                entries, keys, key, ..
            }) => {
                if let Some(key) = key.take() {
                    keys.insert(key.value.clone(), key.span.start);
                    entries.push(Entry { key, value: node });
                }
            }
            None => {}
        }
        Ok(())
    }

    /// The scalar `value` whose event spans the bytes `start..end`: that
    /// span may include an anchor or a tag before it and, when quoted, the
    /// spaces and comment after it, so the scalar's own bytes are found in
    /// the text.
    fn scalar(&self, value: String, style: ScalarStyle, start: usize, end: usize) -> Scalar {
        let text = self.text;
        let style = match style {
            ScalarStyle::Plain => Style::Plain,
            ScalarStyle::SingleQuoted => Style::SingleQuoted,
            ScalarStyle::DoubleQuoted => Style::DoubleQuoted,
            ScalarStyle::Literal => Style::Literal,
            ScalarStyle::Folded => Style::Folded,
        };
        let whole = Span::new(start, end);
        let (span, content) = match style {
            Style::Plain => {
                // A plain scalar's event ends where it ends.
                let before = text.get(..end).unwrap_or("");
                if !value.is_empty() && before.ends_with(value.as_str()) {
                    let own = Span::new(end - value.len(), end);
                    (own, Some(own))
                } else {
                    (whole, None)
                }
            }
            Style::SingleQuoted | Style::DoubleQuoted => {
                let quote = if style == Style::SingleQuoted {
                    '\''
                } else {
                    '"'
                };
                match quoted_extent(text, start, quote) {
                    Some((open, close)) => {
                        (Span::new(open, close + 1), Some(Span::new(open + 1, close)))
                    }
                    None => (whole, None),
                }
            }
            Style::Literal | Style::Folded => (whole, None),
        };
        Scalar {
            value,
            style,
            span,
            content,
            tag: None,
        }
    }
}

/// The byte offsets of the opening and closing `quote` of the quoted
/// scalar that starts at or after `from` (after any anchor or tag).
fn quoted_extent(text: &str, from: usize, quote: char) -> Option<(usize, usize)> {
    let rest = text.get(from..)?;
    let open = from + rest.find(quote)?;
    let mut chars = text.get(open + 1..)?.char_indices();
    while let Some((i, c)) = chars.next() {
        let at = open + 1 + i;
        match (quote, c) {
            // `''` is a quote inside a single-quoted scalar.
            ('\'', '\'') => {
                if text[at + 1..].starts_with('\'') {
                    chars.next();
                } else {
                    return Some((open, at));
                }
            }
            ('"', '\\') => {
                chars.next();
            }
            ('"', '"') => return Some((open, at)),
            _ => {}
        }
    }
    None
}

/// Character offsets (what the parser counts) to byte offsets.
struct Bytes<'a> {
    text: &'a str,
    ascii: bool,
    /// The byte offset of every [`Bytes::STRIDE`]-th character.
    marks: Vec<usize>,
}

impl<'a> Bytes<'a> {
    const STRIDE: usize = 256;

    fn new(text: &'a str) -> Bytes<'a> {
        let ascii = text.is_ascii();
        let marks = if ascii {
            Vec::new()
        } else {
            text.char_indices()
                .step_by(Self::STRIDE)
                .map(|(i, _)| i)
                .collect()
        };
        Bytes { text, ascii, marks }
    }

    /// The byte offset of character `chars`, clamped to the text.
    fn byte(&self, chars: usize) -> usize {
        if self.ascii {
            return chars.min(self.text.len());
        }
        let Some(&mark) = self.marks.get(chars / Self::STRIDE) else {
            return self.text.len();
        };
        self.text[mark..]
            .char_indices()
            .nth(chars % Self::STRIDE)
            .map_or(self.text.len(), |(i, _)| mark + i)
    }
}

#[cfg(test)]
mod tests {
    use expect_test::{Expect, expect};

    use super::*;

    /// The tree of `text`, one node a line: each scalar with its style and
    /// the text of its span and content.
    fn check(text: &str, expect: Expect) {
        let shown = match parse(text) {
            Ok(Some(node)) => {
                let mut out = String::new();
                dump(text, &node, 0, &mut out);
                out
            }
            Ok(None) => "no document\n".to_owned(),
            Err(error) => format!("error {error}\n  at {:?}\n", &text[error.span.range()]),
        };
        expect.assert_eq(&shown);
    }

    fn dump(text: &str, node: &Node, depth: usize, out: &mut String) {
        let pad = "  ".repeat(depth);
        match node {
            Node::Mapping(m) => {
                out.push_str(&format!(
                    "{pad}mapping{} {:?}\n",
                    if m.flow { " (flow)" } else { "" },
                    &text[m.span.range()]
                ));
                for entry in &m.entries {
                    out.push_str(&format!("{pad}  key {}\n", scalar(text, &entry.key)));
                    dump(text, &entry.value, depth + 2, out);
                }
            }
            Node::Sequence(s) => {
                out.push_str(&format!("{pad}sequence {:?}\n", &text[s.span.range()]));
                for item in &s.items {
                    dump(text, item, depth + 1, out);
                }
            }
            Node::Scalar(s) => out.push_str(&format!("{pad}{}\n", scalar(text, s))),
        }
    }

    fn scalar(text: &str, s: &Scalar) -> String {
        let content = match s.content {
            Some(c) => format!("{:?}", &text[c.range()]),
            None => "none".to_owned(),
        };
        format!(
            "{:?} {:?} at {:?} content {content}",
            s.value,
            s.style,
            &text[s.span.range()]
        )
    }

    #[test]
    fn a_parameters_file() {
        check(
            "# tuned on the field\nattacker:\n  ros__parameters:\n    max_dist: 80.0   # metres\n    kick: {timeout: 2, aim: 'x'}\n    list: [1, 2]\n",
            expect![[r#"
                mapping "attacker:\n  ros__parameters:\n    max_dist: 80.0   # metres\n    kick: {timeout: 2, aim: 'x'}\n    list: [1, 2]"
                  key "attacker" Plain at "attacker" content "attacker"
                    mapping "ros__parameters:\n    max_dist: 80.0   # metres\n    kick: {timeout: 2, aim: 'x'}\n    list: [1, 2]"
                      key "ros__parameters" Plain at "ros__parameters" content "ros__parameters"
                        mapping "max_dist: 80.0   # metres\n    kick: {timeout: 2, aim: 'x'}\n    list: [1, 2]"
                          key "max_dist" Plain at "max_dist" content "max_dist"
                            "80.0" Plain at "80.0" content "80.0"
                          key "kick" Plain at "kick" content "kick"
                            mapping (flow) "{timeout: 2, aim: 'x'}"
                              key "timeout" Plain at "timeout" content "timeout"
                                "2" Plain at "2" content "2"
                              key "aim" Plain at "aim" content "aim"
                                "x" SingleQuoted at "'x'" content "x"
                          key "list" Plain at "list" content "list"
                            sequence "[1, 2]"
                              "1" Plain at "1" content "1"
                              "2" Plain at "2" content "2"
            "#]],
        );
    }

    #[test]
    fn quoted_scalars_span_their_quotes_and_not_what_follows() {
        check(
            "a: 'it''s'  # c\nb: \"x\\\"y\" #d\nc: &anchor \"2.5\"\nd: !!float 3\n",
            expect![[r#"
                mapping "a: 'it''s'  # c\nb: \"x\\\"y\" #d\nc: &anchor \"2.5\"\nd: !!float 3"
                  key "a" Plain at "a" content "a"
                    "it's" SingleQuoted at "'it''s'" content "it''s"
                  key "b" Plain at "b" content "b"
                    "x\"y" DoubleQuoted at "\"x\\\"y\"" content "x\\\"y"
                  key "c" Plain at "c" content "c"
                    "2.5" DoubleQuoted at "\"2.5\"" content "2.5"
                  key "d" Plain at "d" content "d"
                    "3" Plain at "3" content "3"
            "#]],
        );
    }

    #[test]
    fn spans_are_bytes_though_the_parser_counts_characters() {
        let text = "# Größe, π\ngröße: 1.5\nπ: \"2\"\n";
        check(
            text,
            expect![[r#"
                mapping "größe: 1.5\nπ: \"2\""
                  key "größe" Plain at "größe" content "größe"
                    "1.5" Plain at "1.5" content "1.5"
                  key "π" Plain at "π" content "π"
                    "2" DoubleQuoted at "\"2\"" content "2"
            "#]],
        );
        // Past the stride of the offset table too.
        let long = format!("# {}\nk: 7\n", "é".repeat(600));
        let Ok(Some(Node::Mapping(m))) = parse(&long) else {
            panic!("a mapping");
        };
        let Node::Scalar(s) = &m.entries[0].value else {
            panic!("a scalar");
        };
        assert_eq!(&long[s.span.range()], "7");
    }

    #[test]
    fn crlf_line_endings() {
        check(
            "a:\r\n  b: 1 # c\r\n  c: '2'\r\n",
            expect![[r#"
                mapping "a:\r\n  b: 1 # c\r\n  c: '2'"
                  key "a" Plain at "a" content "a"
                    mapping "b: 1 # c\r\n  c: '2'"
                      key "b" Plain at "b" content "b"
                        "1" Plain at "1" content "1"
                      key "c" Plain at "c" content "c"
                        "2" SingleQuoted at "'2'" content "2"
            "#]],
        );
    }

    #[test]
    fn what_cannot_be_rewritten_in_place_has_no_content() {
        check(
            "a: |\n  80\nb:\nc: two\n  lines\n",
            expect![[r#"
                mapping "a: |\n  80\nb:\nc: two\n  lines"
                  key "a" Plain at "a" content "a"
                    "80\n" Literal at "|\n  80\n" content none
                  key "b" Plain at "b" content "b"
                    "" Plain at "" content none
                  key "c" Plain at "c" content "c"
                    "two lines" Plain at "two\n  lines" content none
            "#]],
        );
    }

    #[test]
    fn empty_documents() {
        check("", expect!["no document\n"]);
        check("# nothing here\n\n", expect!["no document\n"]);
    }

    #[test]
    fn errors_name_line_and_column() {
        check(
            "a:\n  b: [1, 2\n",
            expect![[r#"
                error 3:1: invalid YAML: while parsing a flow sequence, expected ',' or ']'
                  at ""
            "#]],
        );
        check(
            "a: b: c\n",
            expect![[r#"
                error 1:5: invalid YAML: mapping values are not allowed in this context
                  at ""
            "#]],
        );
        check(
            "a: &x 1\nb: *x\n",
            expect![[r#"
                error 2:4: aliases (`*name`) are not supported: a repair could not tell which value to rewrite; write the value out
                  at "*x"
            "#]],
        );
        check(
            "a: 1\nb: 2\na: 3\n",
            expect![[r#"
                error 3:1: duplicate key `a`; the first is on line 1
                  at "a"
            "#]],
        );
        check(
            "a: 1\n---\nb: 2\n",
            expect![[r#"
                error 2:1: a second YAML document; a parameters file holds one
                  at "---"
            "#]],
        );
        check(
            "? [a, b]\n: 1\n",
            expect![[r#"
                error 1:3: a key that is a sequence; keys of a parameters file are names
                  at "[a, b]"
            "#]],
        );
    }

    #[test]
    fn input_is_capped_in_depth_and_size() {
        let deep = format!(
            "{}1{}",
            "[".repeat(MAX_DEPTH + 1),
            "]".repeat(MAX_DEPTH + 1)
        );
        let error = parse(&deep).expect_err("too deep");
        assert_eq!(error.message, "nesting deeper than 64 levels");
        assert_eq!(
            error.line_col,
            LineCol {
                line: 1,
                column: 65
            }
        );
        let fine = format!("{}1{}", "[".repeat(MAX_DEPTH), "]".repeat(MAX_DEPTH));
        assert!(parse(&fine).is_ok());
        // Deep block nesting is refused as early, without recursion.
        let block: String = (0..10_000)
            .map(|i| format!("{}k:\n", " ".repeat(i)))
            .collect();
        assert!(parse(&block).is_err());
        let big = "#".repeat(MAX_LEN + 1);
        let error = parse(&big).expect_err("too big");
        assert!(error.message.contains("at most 4194304 bytes"), "{error}");
    }
}
