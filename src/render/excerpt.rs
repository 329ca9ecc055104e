//! The part of a source one diagnostic shows: only the lines it labels and
//! their neighbours, each long line cut to windows around the labels in it.
//!
//! codespan-reporting prints every labelled line whole. A machine with
//! 10,000 parameters on one line then printed that line once per warning
//! (gigabytes, minutes); with an [`Excerpt`] a diagnostic costs what it
//! shows. Line numbers and columns in the header stay those of the real
//! file: the excerpt maps its bytes back.

use std::ops::Range;

use codespan_reporting::diagnostic as cs;
use codespan_reporting::files::{Error, Files};

/// Lines longer than this (in bytes, with the newline) are cut.
const LONG_LINE: usize = 240;
/// Bytes kept on each side of a labelled place on a long line.
const WINDOW: usize = 48;
/// What stands for a cut stretch.
const ELLIPSIS: &str = "…";

/// A source with its line starts, computed once for all its diagnostics.
pub struct Source<'a> {
    name: &'a str,
    text: &'a str,
    /// The start of every line, then `text.len()`.
    starts: Vec<usize>,
}

impl<'a> Source<'a> {
    pub fn new(name: &'a str, text: &'a str) -> Source<'a> {
        let mut starts = vec![0];
        starts.extend(text.match_indices('\n').map(|(i, _)| i + 1));
        // As codespan's own files count: a text ending in a newline has an
        // empty last line. The sentinel closes the last line.
        starts.push(text.len());
        Source { name, text, starts }
    }

    fn lines(&self) -> usize {
        self.starts.len() - 1
    }

    /// The line holding byte `at` (the last line for the end of the text).
    fn line_of(&self, at: usize) -> usize {
        let line = self.starts.partition_point(|&s| s <= at).saturating_sub(1);
        line.min(self.lines().saturating_sub(1))
    }

    fn range(&self, line: usize) -> Range<usize> {
        self.starts[line]..self.starts[line + 1]
    }

    /// `diagnostic` over the real text, ready to emit over an excerpt.
    pub fn excerpt(&self, diagnostic: &cs::Diagnostic<()>) -> (Excerpt<'_>, cs::Diagnostic<()>) {
        let excerpt = Excerpt::new(self, &diagnostic.labels);
        let mut mapped = diagnostic.clone();
        for label in &mut mapped.labels {
            let start = excerpt.to_excerpt(label.range.start);
            let end = excerpt.to_excerpt(label.range.end).max(start);
            label.range = start..end;
        }
        (excerpt, mapped)
    }
}

/// One real line as the excerpt shows it.
struct Shown {
    line: usize,
    /// Where it is in the excerpt's text.
    range: Range<usize>,
    /// The kept stretches, in order; an ellipsis stands between them.
    pieces: Vec<Piece>,
}

#[derive(Clone, Copy)]
struct Piece {
    /// Where it starts in the excerpt's text.
    at: usize,
    /// Where it starts in the real text.
    real: usize,
    len: usize,
}

/// The lines one diagnostic shows (a [`Files`] for codespan-reporting).
pub struct Excerpt<'a> {
    source: &'a Source<'a>,
    text: String,
    shown: Vec<Shown>,
}

impl<'a> Excerpt<'a> {
    fn new(source: &'a Source<'a>, labels: &[cs::Label<()>]) -> Excerpt<'a> {
        let last = source.lines().saturating_sub(1);
        let mut points: Vec<usize> = labels
            .iter()
            .flat_map(|l| [l.range.start, l.range.end])
            .map(|p| p.min(source.text.len()))
            .collect();
        points.sort_unstable();
        points.dedup();
        // codespan renders a multi-line label's first four and last two
        // lines, and a single line between two rendered ones: a line either
        // side of those covers everything it can ask to see.
        let mut lines: Vec<usize> = Vec::new();
        for label in labels {
            let start = source.line_of(label.range.start);
            let end = source.line_of(label.range.end).max(start);
            lines.extend(start.saturating_sub(1)..=(start + 4).min(end + 1).min(last));
            lines.extend(end.saturating_sub(2).max(start)..=(end + 1).min(last));
        }
        lines.sort_unstable();
        lines.dedup();

        let mut text = String::new();
        let mut shown = Vec::with_capacity(lines.len());
        for line in lines {
            let real = source.range(line);
            let from = points.partition_point(|&p| p < real.start);
            let to = points.partition_point(|&p| p <= real.end);
            let windows = windows(source.text, real.clone(), &points[from..to]);
            let begin = text.len();
            let mut pieces = Vec::with_capacity(windows.len());
            let mut cursor = real.start;
            for window in windows {
                if window.start > cursor {
                    text.push_str(ELLIPSIS);
                }
                pieces.push(Piece {
                    at: text.len(),
                    real: window.start,
                    len: window.len(),
                });
                text.push_str(&source.text[window.clone()]);
                cursor = window.end;
            }
            if cursor < real.end {
                text.push_str(ELLIPSIS);
                if source.text[..real.end].ends_with('\n') {
                    text.push('\n');
                }
            }
            shown.push(Shown {
                line,
                range: begin..text.len(),
                pieces,
            });
        }
        Excerpt {
            source,
            text,
            shown,
        }
    }

    /// Where real byte `at` is in the excerpt (the start of the next kept
    /// stretch, if it was cut).
    fn to_excerpt(&self, at: usize) -> usize {
        let line = self.source.line_of(at);
        let Ok(i) = self.shown.binary_search_by_key(&line, |s| s.line) else {
            return self.text.len();
        };
        let shown = &self.shown[i];
        for piece in &shown.pieces {
            if at < piece.real {
                return piece.at;
            }
            if at <= piece.real + piece.len {
                return piece.at + (at - piece.real);
            }
        }
        shown.range.end
    }

    /// The shown line holding excerpt byte `at`.
    fn shown_at(&self, at: usize) -> Option<&Shown> {
        let i = self.shown.partition_point(|s| s.range.start <= at);
        let i = i.checked_sub(1)?;
        Some(&self.shown[i])
    }

    /// The real byte of excerpt byte `at` (a cut stretch counts as the
    /// start of what follows it).
    fn to_real(&self, at: usize) -> usize {
        let Some(shown) = self.shown_at(at) else {
            return 0;
        };
        shown
            .pieces
            .iter()
            .find(|piece| at < piece.at + piece.len)
            .map_or(self.source.range(shown.line).end, |piece| {
                piece.real + at.saturating_sub(piece.at)
            })
    }
}

/// The stretches of a line to keep: all of a short line; around each of
/// `points` on a long one (the start alone if there are none).
fn windows(text: &str, line: Range<usize>, points: &[usize]) -> Vec<Range<usize>> {
    if line.len() <= LONG_LINE {
        return std::iter::once(line).collect();
    }
    let floor = |mut i: usize| {
        while !text.is_char_boundary(i) {
            i -= 1;
        }
        i
    };
    let ceil = |mut i: usize| {
        while !text.is_char_boundary(i) {
            i += 1;
        }
        i
    };
    // A line without labels shows its start.
    let fallback = [line.start + WINDOW];
    let centres = if points.is_empty() {
        &fallback[..]
    } else {
        points
    };
    let mut out: Vec<Range<usize>> = Vec::new();
    for &centre in centres {
        // Keep the line's start and end whole when a window nearly reaches
        // them.
        let start = match centre.saturating_sub(WINDOW) {
            start if start < line.start + WINDOW => line.start,
            start => floor(start),
        };
        let end = match centre + WINDOW {
            end if end + WINDOW >= line.end => line.end,
            end => ceil(end),
        };
        match out.last_mut() {
            Some(last) if start <= last.end => last.end = last.end.max(end),
            _ => out.push(start..end),
        }
    }
    out
}

impl<'e> Files<'e> for Excerpt<'_> {
    type FileId = ();
    type Name = &'e str;
    type Source = &'e str;

    fn name(&'e self, (): ()) -> Result<&'e str, Error> {
        Ok(self.source.name)
    }

    fn source(&'e self, (): ()) -> Result<&'e str, Error> {
        Ok(&self.text)
    }

    fn line_index(&'e self, (): (), byte_index: usize) -> Result<usize, Error> {
        match self.shown_at(byte_index) {
            Some(shown) => Ok(shown.line),
            None => Ok(0),
        }
    }

    fn column_number(
        &'e self,
        (): (),
        line_index: usize,
        byte_index: usize,
    ) -> Result<usize, Error> {
        let start = self.source.range(line_index).start;
        let real = self.to_real(byte_index).max(start);
        Ok(self.source.text[start..real].chars().count() + 1)
    }

    fn line_range(&'e self, (): (), line_index: usize) -> Result<Range<usize>, Error> {
        if line_index >= self.source.lines().max(1) {
            return Err(Error::LineTooLarge {
                given: line_index,
                max: self.source.lines(),
            });
        }
        // A line codespan only passes by (inside a long multi-line label)
        // is never printed: an empty range serves.
        Ok(
            match self.shown.binary_search_by_key(&line_index, |s| s.line) {
                Ok(i) => self.shown[i].range.clone(),
                Err(_) => self.text.len()..self.text.len(),
            },
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use codespan_reporting::term::{self, termcolor::NoColor};

    fn render(text: &str, labels: Vec<cs::Label<()>>) -> String {
        let source = Source::new("m.rsm", text);
        let diagnostic = cs::Diagnostic::error()
            .with_message("boom")
            .with_labels(labels);
        let (excerpt, mapped) = source.excerpt(&diagnostic);
        let mut out = NoColor::new(Vec::new());
        term::emit_to_write_style(&mut out, &term::Config::default(), &excerpt, &mapped)
            .expect("renders");
        String::from_utf8(out.into_inner()).expect("utf-8")
    }

    fn plain(text: &str, labels: Vec<cs::Label<()>>) -> String {
        let file = codespan_reporting::files::SimpleFile::new("m.rsm", text);
        let diagnostic = cs::Diagnostic::error()
            .with_message("boom")
            .with_labels(labels);
        let mut out = NoColor::new(Vec::new());
        term::emit_to_write_style(&mut out, &term::Config::default(), &file, &diagnostic)
            .expect("renders");
        String::from_utf8(out.into_inner()).expect("utf-8")
    }

    #[test]
    fn short_lines_render_as_the_whole_file_does() {
        let text = "machine M {\n  states A, B;\n  transition {\n    return A;\n  }\n}\n";
        let cases = [
            vec![cs::Label::primary((), 14..20)],
            vec![cs::Label::primary((), 14..20).with_message("here")],
            vec![
                cs::Label::primary((), 42..50),
                cs::Label::secondary((), 0..7).with_message("in"),
            ],
            // Multi-line, and a label at the very end.
            vec![cs::Label::primary((), 29..text.len())],
            vec![cs::Label::primary((), text.len()..text.len())],
            vec![cs::Label::primary((), 0..text.len() - 1)],
        ];
        for labels in cases {
            assert_eq!(render(text, labels.clone()), plain(text, labels));
        }
    }

    #[test]
    fn a_long_line_is_cut_around_its_labels_and_keeps_its_real_column() {
        let params: Vec<String> = (0..2000).map(|i| format!("param p{i} = {i};")).collect();
        let line = params.join(" ");
        let text = format!("machine M {{\n{line}\n}}\n");
        let at = text.find("param p1000 ").expect("present");
        let label = cs::Label::primary((), at..at + 11).with_message("unused");
        let shown = render(&text, vec![label]);
        let column = text[..at].len() - text.find('\n').expect("newline");
        assert!(shown.contains(&format!("m.rsm:2:{column}")), "{shown}");
        assert!(shown.contains("param p1000 = 1000;"), "{shown}");
        assert!(shown.contains(ELLIPSIS), "{shown}");
        assert!(shown.len() < 1000, "{} bytes", shown.len());
        let carets = shown.lines().find(|l| l.contains("^^^")).expect("carets");
        let code = shown
            .lines()
            .find(|l| l.contains("param p1000"))
            .expect("code");
        assert_eq!(
            carets.find('^').map(|c| carets[..c].chars().count()),
            code.find("param p1000").map(|c| code[..c].chars().count()),
            "{shown}"
        );
    }

    #[test]
    fn labels_far_apart_on_one_line_and_a_long_multi_line_label_stay_small() {
        let line = "x".repeat(100_000);
        let text = format!("{line}\n{line}\n{line}\n{line}\n");
        let second = line.len() + 1;
        let labels = vec![
            cs::Label::primary((), second + 10..second + 12),
            cs::Label::secondary((), second + 90_000..second + 90_001),
            cs::Label::secondary((), 5..text.len() - 5),
        ];
        let shown = render(&text, labels);
        assert!(shown.len() < 3000, "{} bytes", shown.len());
        assert!(shown.contains("m.rsm:2:11"), "{shown}");
    }

    #[test]
    fn multibyte_text_is_cut_on_character_boundaries() {
        let line = "é".repeat(10_000);
        let text = format!("{line}\n");
        for at in [0, 2, 5_000, 10_000, 19_998, 20_000] {
            let shown = render(&text, vec![cs::Label::primary((), at..at)]);
            assert!(shown.len() < 1000);
        }
    }
}
