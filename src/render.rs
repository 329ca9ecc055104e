//! Presenting core's diagnostics: compiler-style text through
//! codespan-reporting, or the JSON objects of SPEC §7.

use codespan_reporting::diagnostic as cs;
use codespan_reporting::files::SimpleFile;
use codespan_reporting::term::{self, termcolor};
use serde::Serialize;
use srtr_core::diagnostic::{Diagnostic, Severity};
use srtr_core::span::{LineIndex, Span};

use crate::ColorMode;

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
    let file = SimpleFile::new(report.name.as_str(), report.text);
    let config = term::Config::default();
    for diagnostic in report.diagnostics {
        let rendered = to_codespan(diagnostic, report.text);
        term::emit_to_write_style(writer, &config, &file, &rendered)
            .map_err(std::io::Error::other)?;
    }
    Ok(())
}

fn to_codespan(diagnostic: &Diagnostic, text: &str) -> cs::Diagnostic<()> {
    let severity = match diagnostic.severity {
        Severity::Error => cs::Severity::Error,
        Severity::Warning => cs::Severity::Warning,
        Severity::Info => cs::Severity::Note,
    };
    let mut primary = cs::Label::primary((), visible(diagnostic.span, text));
    if let Some(message) = &diagnostic.span_label {
        primary = primary.with_message(message);
    }
    let mut labels = vec![primary];
    labels.extend(diagnostic.labels.iter().map(|label| {
        cs::Label::secondary((), visible(label.span, text)).with_message(&label.message)
    }));
    let mut notes: Vec<String> = diagnostic
        .notes
        .iter()
        .map(|note| format!("note: {note}"))
        .collect();
    if let Some(fix) = &diagnostic.fix {
        notes.push(format!("help: {}", fix.message));
    }
    cs::Diagnostic::new(severity)
        .with_code(diagnostic.code.as_str())
        .with_message(&diagnostic.message)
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
