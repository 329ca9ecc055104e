//! Every conversion between LSP positions (line, UTF-16 code unit) and
//! core's byte offsets happens here.
//!
//! LSP 3.17 counts columns in UTF-16 code units by default, and this server
//! only offers that encoding. Positions past the end of a line clamp to the
//! line's end, lines past the end of the text clamp to the end, and a
//! position inside a surrogate pair or a multi-byte character moves to the
//! character's start: a client with a stale or wrong position gets a nearby
//! answer, never a panic.

use srtr_core::span::Span;
use tower_lsp_server::ls_types::{Position, Range};

/// Where each line starts, for one version of a text.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LineIndex {
    /// Byte offset of the start of every line; the first is 0.
    starts: Vec<usize>,
    /// The length of the text.
    len: usize,
    /// Whether every byte is ASCII (then UTF-16 columns are byte columns).
    ascii: bool,
}

impl LineIndex {
    pub fn new(text: &str) -> LineIndex {
        let mut starts = vec![0];
        starts.extend(
            text.bytes()
                .enumerate()
                .filter(|(_, b)| *b == b'\n')
                .map(|(i, _)| i + 1),
        );
        LineIndex {
            starts,
            len: text.len(),
            ascii: text.is_ascii(),
        }
    }

    /// The number of lines (a text ending in `\n` has an empty last line).
    pub fn line_count(&self) -> usize {
        self.starts.len()
    }

    /// The byte offset of `position` in `text` (the text this index is of).
    pub fn offset(&self, text: &str, position: Position) -> usize {
        let line = position.line as usize;
        let Some(&start) = self.starts.get(line) else {
            return self.len;
        };
        let end = self.content_end(text, line);
        let column = position.character as usize;
        if self.ascii {
            return (start + column).min(end);
        }
        let mut units = 0;
        for (i, c) in text[start..end].char_indices() {
            if units + c.len_utf16() > column {
                return start + i;
            }
            units += c.len_utf16();
        }
        end
    }

    /// The position of byte `offset` in `text`; an offset inside a
    /// character counts as the character's start.
    pub fn position(&self, text: &str, offset: usize) -> Position {
        let offset = offset.min(self.len);
        let line = self.starts.partition_point(|&s| s <= offset) - 1;
        let start = self.starts[line];
        let column = if self.ascii {
            offset - start
        } else {
            let mut end = offset;
            while !text.is_char_boundary(end) {
                end -= 1;
            }
            text[start..end].encode_utf16().count()
        };
        Position::new(line as u32, column as u32)
    }

    pub fn range(&self, text: &str, span: Span) -> Range {
        Range::new(
            self.position(text, span.start),
            self.position(text, span.end.max(span.start)),
        )
    }

    /// The byte span of `range`, ordered even when the client's is not.
    pub fn span(&self, text: &str, range: Range) -> Span {
        let a = self.offset(text, range.start);
        let b = self.offset(text, range.end);
        Span::new(a.min(b), a.max(b))
    }

    /// The byte offset of the start of `line`, clamped.
    pub fn line_start(&self, line: usize) -> usize {
        self.starts.get(line).copied().unwrap_or(self.len)
    }

    /// The end of `line`, before its `\n` (and a `\r` before that).
    fn line_end(&self, line: usize) -> usize {
        match self.starts.get(line + 1) {
            Some(&next) => next - 1,
            None => self.len,
        }
    }

    /// The end of `line` as [`LineIndex::line_end`] gives it, without a
    /// `\r` of a CRLF line end.
    pub fn content_end(&self, text: &str, line: usize) -> usize {
        let end = self.line_end(line);
        if end > self.line_start(line) && text.as_bytes().get(end - 1) == Some(&b'\r') {
            end - 1
        } else {
            end
        }
    }

    /// The 0-based line holding byte `offset`.
    pub fn line_of(&self, offset: usize) -> usize {
        self.starts.partition_point(|&s| s <= offset.min(self.len)) - 1
    }
}

/// The length of `text` in UTF-16 code units.
pub fn utf16_len(text: &str) -> u32 {
    text.encode_utf16().count() as u32
}

#[cfg(test)]
mod tests {
    use super::*;

    fn round_trip(text: &str) {
        let index = LineIndex::new(text);
        for (offset, c) in text.char_indices().chain([(text.len(), ' ')]) {
            // Between `\r` and `\n` is no place a cursor can be.
            if c == '\n' && text[..offset].ends_with('\r') {
                continue;
            }
            let position = index.position(text, offset);
            assert_eq!(index.offset(text, position), offset, "{text:?} at {offset}");
        }
    }

    #[test]
    fn ascii_positions() {
        let text = "machine M {\n  states A;\n}\n";
        let index = LineIndex::new(text);
        assert_eq!(index.line_count(), 4);
        assert_eq!(index.offset(text, Position::new(1, 2)), 14);
        assert_eq!(index.position(text, 14), Position::new(1, 2));
        round_trip(text);
    }

    #[test]
    fn utf16_counts_surrogate_pairs_as_two() {
        // `é` is 2 bytes and 1 unit; `𝜃` is 4 bytes and 2 units.
        let text = "// é𝜃x\nparam p = 1;";
        let index = LineIndex::new(text);
        let x = text.find('x').expect("x");
        assert_eq!(index.position(text, x), Position::new(0, 6));
        assert_eq!(index.offset(text, Position::new(0, 6)), x);
        // Inside the surrogate pair: the character's start.
        let theta = text.find('𝜃').expect("theta");
        assert_eq!(index.offset(text, Position::new(0, 5)), theta);
        // An offset inside a character maps to its start.
        assert_eq!(index.position(text, theta + 1), Position::new(0, 4));
        round_trip(text);
        round_trip("a\u{10000}b\r\nc");
    }

    #[test]
    fn out_of_range_positions_clamp() {
        let text = "ab\r\ncd";
        let index = LineIndex::new(text);
        // Past the end of a line: its end (before the `\r\n`).
        assert_eq!(index.offset(text, Position::new(0, 99)), 2);
        assert_eq!(index.content_end(text, 0), 2);
        // Past the last line: the end of the text.
        assert_eq!(index.offset(text, Position::new(9, 0)), text.len());
        assert_eq!(index.position(text, 999), Position::new(1, 2));
        let backwards = Range::new(Position::new(1, 1), Position::new(0, 1));
        assert_eq!(index.span(text, backwards), Span::new(1, 5));
    }

    #[test]
    fn empty_text() {
        let index = LineIndex::new("");
        assert_eq!(index.line_count(), 1);
        assert_eq!(index.offset("", Position::new(0, 5)), 0);
        assert_eq!(index.position("", 0), Position::new(0, 0));
        assert_eq!(utf16_len("é𝜃"), 3);
    }
}
