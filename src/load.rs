//! Opening a PATH for `params`, `residual`, `repair` and `trace schema`,
//! and presenting the reasons it cannot be opened: compiler-style, with the
//! snippet of the file at fault.

use std::path::Path;

use codespan_reporting::diagnostic as cs;
use codespan_reporting::term::termcolor::WriteColor;
use srtr_core::session::{self, CorrectionSpec, ElementError, LoadError, Opened, TraceSpec};
use srtr_core::source_file;

use crate::render::{self, FileReport};
use crate::{ColorMode, Outcome};

/// The path as the user should see it: relative to the current folder when
/// it is below it.
pub fn shown(path: &Path) -> String {
    let relative = std::env::current_dir()
        .ok()
        .and_then(|cwd| path.strip_prefix(&cwd).ok().map(Path::to_path_buf));
    let path = relative.unwrap_or_else(|| path.to_path_buf());
    // `./a/../b.rsm` as `b.rsm` would be wrong with symbolic links; only
    // the harmless `.` components go.
    let cleaned: std::path::PathBuf = path
        .components()
        .filter(|c| !matches!(c, std::path::Component::CurDir))
        .collect();
    if cleaned.as_os_str().is_empty() {
        ".".to_owned()
    } else {
        cleaned.display().to_string()
    }
}

/// Opens PATH, whose machine must run, and adds the command line's traces
/// and corrections.
pub fn open(
    path: &Path,
    traces: &[TraceSpec],
    corrections: &[CorrectionSpec],
) -> Result<Opened, LoadError> {
    let mut opened = session::open(path)?;
    opened.machine()?;
    for spec in traces {
        opened.session.add_trace(spec)?;
    }
    let Opened {
        analysis, session, ..
    } = &mut opened;
    if let Some(machine) = analysis.runnable() {
        for spec in corrections {
            session.add_correction(machine, spec)?;
        }
    }
    Ok(opened)
}

/// Reports `error` on stderr; the outcome it means.
pub fn report(error: &LoadError, color: ColorMode) -> Outcome {
    let writer = render::stderr(color);
    let mut buffer = writer.buffer();
    let outcome = match error {
        // The machine is wrong, or fails on the data: findings, as in
        // `srtr check`. A broken project file or trace is a usage error.
        LoadError::Machine { .. } | LoadError::Element(_) => Outcome::Findings,
        _ => Outcome::Failed,
    };
    let _ = write_error(&mut render::Printable(&mut buffer), error)
        .and_then(|()| writer.print(&buffer));
    outcome
}

fn write_error(out: &mut dyn WriteColor, error: &LoadError) -> std::io::Result<()> {
    match error {
        LoadError::Machine {
            path,
            source,
            diagnostics,
        } => {
            render::human(
                out,
                &FileReport {
                    name: shown(path),
                    text: source,
                    diagnostics,
                },
            )?;
            let n = diagnostics.len();
            writeln!(
                out,
                "error: {} has {n} error{}; fix {} first (see `srtr check`)",
                shown(path),
                if n == 1 { "" } else { "s" },
                if n == 1 { "it" } else { "them" }
            )
        }
        LoadError::Element(e) => {
            let ElementError {
                trace,
                trace_path,
                t,
                machine_path,
                source,
                error,
            } = &**e;
            let name = shown(machine_path);
            let diagnostic = cs::Diagnostic::error()
                .with_message(format!(
                    "{} (trace `{trace}`, {}, t={t})",
                    error,
                    shown(trace_path)
                ))
                .with_labels(vec![cs::Label::primary((), error.span.range())]);
            render::emit_over(out, &name, source, &diagnostic)
        }
        LoadError::Project(errors) => {
            for error in errors {
                project_error(out, error)?;
            }
            Ok(())
        }
        LoadError::Trace(error) => match error.line {
            Some(line) => writeln!(
                out,
                "error: {}:{line}: {}",
                shown(&error.path),
                error.message
            ),
            None => writeln!(out, "error: {}: {}", shown(&error.path), error.message),
        },
        LoadError::Io { path, message } => writeln!(out, "error: {}: {message}", shown(path)),
        LoadError::Usage(message) => writeln!(out, "error: {message}"),
    }
}

/// A project-file error with its snippet, when the file can be read again.
fn project_error(
    out: &mut dyn WriteColor,
    error: &srtr_core::project::ProjectError,
) -> std::io::Result<()> {
    let text = error
        .span
        .and_then(|_| source_file::read_text(&error.path, source_file::Kind::Project).ok());
    match (error.span, text) {
        (Some(span), Some(text)) if span.end <= text.len() => {
            let diagnostic = cs::Diagnostic::error()
                .with_message(&error.message)
                .with_labels(vec![cs::Label::primary((), span.range())]);
            render::emit_over(out, &shown(&error.path), &text, &diagnostic)
        }
        _ => writeln!(out, "error: {}: {}", shown(&error.path), error.message),
    }
}
