//! Presenting core's diagnostics: compiler-style text through
//! codespan-reporting, or the JSON objects of SPEC §7.

use codespan_reporting::diagnostic as cs;
use codespan_reporting::term::{self, termcolor};
use serde::Serialize;
use srtr_core::diagnostic::{Diagnostic, Severity};
use srtr_core::span::{LineIndex, Span};

use crate::ColorMode;

pub mod excerpt;

/// One source file and its diagnostics.
pub struct FileReport<'a> {
    /// The path as the user should see it.
    pub name: String,
    pub text: &'a str,
    pub diagnostics: &'a [Diagnostic],
}

/// A diagnostic as `--format json` prints it; lines and columns are 1-based,
/// columns count characters.
#[derive(Debug, Serialize)]
pub struct JsonDiagnostic {
    pub file: String,
    pub line: usize,
    pub column: usize,
    pub end_line: usize,
    pub end_column: usize,
    pub severity: &'static str,
    pub code: &'static str,
    pub message: String,
}

pub fn json_diagnostics(report: &FileReport<'_>) -> Vec<JsonDiagnostic> {
    let index = LineIndex::new(report.text);
    report
        .diagnostics
        .iter()
        .map(|d| {
            let start = index.line_col(report.text, d.span.start);
            let end = index.line_col(report.text, d.span.end);
            JsonDiagnostic {
                file: report.name.clone(),
                line: start.line,
                column: start.column,
                end_line: end.line,
                end_column: end.column,
                severity: d.severity.as_str(),
                code: d.code.as_str(),
                message: d.message.clone(),
            }
        })
        .collect()
}

/// A buffered writer for stdout that colours as `mode` says. Reports are
/// rendered into its buffers and printed whole, so a closed pipe shows up as
/// an I/O error of its own kind rather than a formatting error.
pub fn stdout(mode: ColorMode) -> termcolor::BufferWriter {
    let choice = match mode {
        ColorMode::Always => termcolor::ColorChoice::Always,
        ColorMode::Never => termcolor::ColorChoice::Never,
        ColorMode::Auto if std::io::IsTerminal::is_terminal(&std::io::stdout()) => {
            termcolor::ColorChoice::Auto
        }
        ColorMode::Auto => termcolor::ColorChoice::Never,
    };
    termcolor::BufferWriter::stdout(choice)
}

/// Like [`stdout`], for stderr.
pub fn stderr(mode: ColorMode) -> termcolor::BufferWriter {
    let choice = match mode {
        ColorMode::Always => termcolor::ColorChoice::Always,
        ColorMode::Never => termcolor::ColorChoice::Never,
        ColorMode::Auto if std::io::IsTerminal::is_terminal(&std::io::stderr()) => {
            termcolor::ColorChoice::Auto
        }
        ColorMode::Auto => termcolor::ColorChoice::Never,
    };
    termcolor::BufferWriter::stderr(choice)
}

/// Writes every diagnostic of `report` with source snippets.
pub fn human(
    writer: &mut dyn termcolor::WriteColor,
    report: &FileReport<'_>,
) -> std::io::Result<()> {
    let name = printable(&report.name);
    let text = printable(report.text);
    let source = excerpt::Source::new(name.as_ref(), text.as_ref());
    for diagnostic in report.diagnostics {
        emit(writer, &source, &to_codespan(diagnostic, &text))?;
    }
    Ok(())
}

/// Writes one codespan diagnostic over `source`, showing only the lines it
/// labels (long ones cut around the labels).
pub fn emit(
    writer: &mut dyn termcolor::WriteColor,
    source: &excerpt::Source<'_>,
    diagnostic: &cs::Diagnostic<()>,
) -> std::io::Result<()> {
    let (excerpt, diagnostic) = source.excerpt(diagnostic);
    term::emit_to_write_style(writer, &term::Config::default(), &excerpt, &diagnostic)
        .map_err(std::io::Error::other)
}

/// [`emit`] for a source given as a name and its text, made printable.
pub fn emit_over(
    writer: &mut dyn termcolor::WriteColor,
    name: &str,
    text: &str,
    diagnostic: &cs::Diagnostic<()>,
) -> std::io::Result<()> {
    let name = printable(name);
    let text = printable(text);
    emit(
        writer,
        &excerpt::Source::new(name.as_ref(), text.as_ref()),
        diagnostic,
    )
}

fn to_codespan(diagnostic: &Diagnostic, text: &str) -> cs::Diagnostic<()> {
    let severity = match diagnostic.severity {
        Severity::Error => cs::Severity::Error,
        Severity::Warning => cs::Severity::Warning,
        Severity::Info => cs::Severity::Note,
    };
    let mut primary = cs::Label::primary((), visible(diagnostic.span, text));
    if let Some(message) = &diagnostic.span_label {
        primary = primary.with_message(printable(message));
    }
    let mut labels = vec![primary];
    labels.extend(diagnostic.labels.iter().map(|label| {
        cs::Label::secondary((), visible(label.span, text)).with_message(printable(&label.message))
    }));
    let mut notes: Vec<String> = diagnostic
        .notes
        .iter()
        .map(|note| format!("note: {}", printable(note)))
        .collect();
    if let Some(fix) = &diagnostic.fix {
        notes.push(format!("help: {}", printable(&fix.message)));
    }
    cs::Diagnostic::new(severity)
        .with_code(diagnostic.code.as_str())
        .with_message(printable(&diagnostic.message))
        .with_labels(labels)
        .with_notes(notes)
}

/// An empty span widened to the character after it (or before it at the end
/// of the text), so that the terminal shows a caret.
fn visible(span: Span, text: &str) -> std::ops::Range<usize> {
    if !span.is_empty() {
        return span.range();
    }
    let at = span.start.min(text.len());
    if let Some(next) = text[at..]
        .chars()
        .next()
        .filter(|c| *c != '\n' && *c != '\r')
    {
        at..at + next.len_utf8()
    } else {
        at..at
    }
}

/// `text` with every character a terminal would act on replaced by a
/// printable one of the same length in UTF-8, so that spans still point at
/// the same bytes: C0 controls but tab and newline (and a carriage return
/// before a newline), DEL and C1 controls become `?` or `¿`, the
/// bidirectional controls `�`. A comment or a trace's state name cannot
/// move the cursor, recolour or clear a terminal or a CI log this way.
pub fn printable(text: &str) -> std::borrow::Cow<'_, str> {
    let bidi = |c: char| matches!(c, '\u{061c}' | '\u{200e}' | '\u{200f}' | '\u{202a}'..='\u{202e}' | '\u{2066}'..='\u{2069}');
    let unsafe_at = |i: usize, c: char| match c {
        '\t' | '\n' => false,
        '\r' => !text[i + 1..].starts_with('\n'),
        c => c.is_control() || bidi(c),
    };
    if !text.char_indices().any(|(i, c)| unsafe_at(i, c)) {
        return std::borrow::Cow::Borrowed(text);
    }
    let mut out = String::with_capacity(text.len());
    for (i, c) in text.char_indices() {
        if unsafe_at(i, c) {
            out.push(match c.len_utf8() {
                1 => '?',
                2 => '¿',
                _ => '\u{fffd}',
            });
        } else {
            out.push(c);
        }
    }
    std::borrow::Cow::Owned(out)
}

/// A writer that passes text through [`printable`]: for the human reports
/// that are not rendered by codespan.
pub struct Printable<W>(pub W);

impl<W: std::io::Write> std::io::Write for Printable<W> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        match std::str::from_utf8(buf) {
            Ok(text) => self.0.write_all(printable(text).as_bytes())?,
            Err(_) => {
                let cleaned: Vec<u8> = buf
                    .iter()
                    .map(|&b| {
                        if b < 0x20 && b != b'\t' && b != b'\n' || b == 0x7f {
                            b'?'
                        } else {
                            b
                        }
                    })
                    .collect();
                self.0.write_all(&cleaned)?;
            }
        }
        Ok(buf.len())
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.0.flush()
    }
}

impl<W: termcolor::WriteColor> termcolor::WriteColor for Printable<W> {
    fn supports_color(&self) -> bool {
        self.0.supports_color()
    }

    // Colour escapes are the inner writer's own, not text: they pass.
    fn set_color(&mut self, spec: &termcolor::ColorSpec) -> std::io::Result<()> {
        self.0.set_color(spec)
    }

    fn reset(&mut self) -> std::io::Result<()> {
        self.0.reset()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn printable_keeps_lengths_and_replaces_what_a_terminal_acts_on() {
        let text = "a\u{1b}[2J b\tc\r\nd\re \u{9b}x \u{202e}y \u{7f}";
        let shown = printable(text);
        assert_eq!(shown, "a?[2J b\tc\r\nd?e ¿x \u{fffd}y ?");
        assert_eq!(shown.len(), text.len());
        assert!(matches!(
            printable("plain\n"),
            std::borrow::Cow::Borrowed(_)
        ));
    }
}
