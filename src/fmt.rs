//! `srtr fmt`: machines rewritten in the canonical layout of
//! `srtr_core::format`, or, with `--check`, the change shown as a diff.
//!
//! The layout is core's; this file only finds, reads, compares and writes
//! files. A file that cannot be formatted is reported and the others are
//! still done, so that one broken file does not hide the state of the rest.

use std::io::Write;
use std::path::PathBuf;

use srtr_core::edit;
use srtr_core::format::{self, FormatError};
use srtr_core::span::LineIndex;

use crate::Outcome;

/// What `srtr fmt` does with a file that is not in the canonical layout.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// Rewrite it, atomically, and say so on stderr.
    Write,
    /// Print the change as a unified diff on stdout and write nothing.
    Check,
}

pub fn run(paths: &[PathBuf], mode: Mode) -> Outcome {
    let files = match crate::files::machines(paths) {
        Ok(files) => files,
        Err(message) => {
            eprintln!("error: {message}");
            return Outcome::Failed;
        }
    };
    if files.is_empty() {
        eprintln!("warning: no .rsm files found");
    }
    let mut failed = false;
    let mut unformatted = false;
    let mut out = std::io::stdout().lock();
    for path in &files {
        let shown = crate::load::shown(path);
        let text = match crate::files::read_source(path) {
            Ok(text) => text,
            Err(message) => {
                eprintln!("error: {message}");
                failed = true;
                continue;
            }
        };
        let formatted = match format::format(&text) {
            Ok(formatted) => formatted,
            Err(error) => {
                eprintln!("error: {}", cannot_format(&shown, &text, &error));
                failed = true;
                continue;
            }
        };
        if formatted == text {
            continue;
        }
        match mode {
            Mode::Check => {
                unformatted = true;
                let diff = edit::unified_diff(
                    &format!("a/{shown}"),
                    &format!("b/{shown}"),
                    &text,
                    &formatted,
                );
                if let Err(error) = crate::render::Printable(&mut out).write_all(diff.as_bytes()) {
                    if error.kind() != std::io::ErrorKind::BrokenPipe {
                        eprintln!("error: cannot write the diff: {error}");
                    }
                    return Outcome::Failed;
                }
            }
            Mode::Write => match edit::replace_file(path, text.as_bytes(), formatted.as_bytes()) {
                Ok(()) => eprintln!("formatted {shown}"),
                Err(error) => {
                    eprintln!("error: cannot write {shown}: {error}");
                    failed = true;
                }
            },
        }
    }
    if failed {
        Outcome::Failed
    } else if unformatted {
        Outcome::Findings
    } else {
        Outcome::Clean
    }
}

/// `FILE:LINE:COLUMN: cannot format: MESSAGE`, with 1-based line and column.
fn cannot_format(shown: &str, text: &str, error: &FormatError) -> String {
    let at = LineIndex::new(text).line_col(text, error.span().start);
    format!("{shown}:{}:{}: cannot format: {error}", at.line, at.column)
}
