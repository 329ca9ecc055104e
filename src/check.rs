//! `srtr check`: parse, type-check and analyse every machine under PATH.

use std::io::Write;
use std::path::PathBuf;

use codespan_reporting::term::termcolor::WriteColor;
use srtr_core::diagnostic::Severity;

use crate::render::{self, FileReport};
use crate::{ColorMode, Format, Outcome};

pub fn run(paths: &[PathBuf], format: Format, color: ColorMode) -> Outcome {
    let files = match crate::files::rsm_files(paths) {
        Ok(files) => files,
        Err(message) => return usage_error(&message),
    };
    let mut sources = Vec::with_capacity(files.len());
    for path in &files {
        match crate::files::read_source(path) {
            Ok(text) => sources.push((path, text)),
            Err(message) => return usage_error(&message),
        }
    }
    let analyses: Vec<_> = sources
        .iter()
        .map(|(_, text)| srtr_core::analyze(text))
        .collect();
    let reports: Vec<FileReport<'_>> = sources
        .iter()
        .zip(&analyses)
        .map(|((path, text), analysis)| FileReport {
            name: path.display().to_string(),
            text,
            diagnostics: &analysis.diagnostics,
        })
        .collect();

    let count = |severity| {
        analyses
            .iter()
            .flat_map(|a| &a.diagnostics)
            .filter(|d| d.severity == severity)
            .count()
    };
    let errors = count(Severity::Error);
    let warnings = count(Severity::Warning);

    let written = match format {
        Format::Json => {
            let all: Vec<_> = reports.iter().flat_map(render::json_diagnostics).collect();
            let mut out = std::io::stdout().lock();
            serde_json::to_writer_pretty(&mut out, &all)
                .map_err(std::io::Error::from)
                .and_then(|()| writeln!(out))
        }
        Format::Human => {
            let writer = render::stdout(color);
            let mut buffer = writer.buffer();
            human(&mut buffer, &reports, files.len(), errors, warnings)
                .and_then(|()| writer.print(&buffer))
        }
    };
    if let Err(error) = written
        && error.kind() != std::io::ErrorKind::BrokenPipe
    {
        return usage_error(&format!("cannot write the report: {error}"));
    }
    if files.is_empty() {
        eprintln!("warning: no .rsm files found");
    }
    if errors > 0 {
        Outcome::Findings
    } else {
        Outcome::Clean
    }
}

fn human(
    out: &mut dyn WriteColor,
    reports: &[FileReport<'_>],
    files: usize,
    errors: usize,
    warnings: usize,
) -> std::io::Result<()> {
    for report in reports {
        render::human(out, report)?;
    }
    let plural = |n: usize, word: &str| format!("{n} {word}{}", if n == 1 { "" } else { "s" });
    let checked = plural(files, "file");
    match (errors, warnings) {
        (0, 0) => writeln!(out, "checked {checked}: no problems found"),
        (0, w) => writeln!(out, "checked {checked}: {}", plural(w, "warning")),
        (e, 0) => writeln!(out, "checked {checked}: {}", plural(e, "error")),
        (e, w) => writeln!(
            out,
            "checked {checked}: {}, {}",
            plural(e, "error"),
            plural(w, "warning")
        ),
    }
}

fn usage_error(message: &str) -> Outcome {
    eprintln!("error: {message}");
    Outcome::Failed
}
