//! The correction gate of `srtr check` (SPEC §7): a project's corrections
//! evaluated with the current parameters, every violated one a diagnostic
//! at its `[[corrections]]` table in `srtr.toml`.
//!
//! Problems with the project itself — a key it does not know, a trace it
//! cannot read, a correction naming a trace, timestep or state that does not
//! exist — are diagnostics too (`invalid-project`), so that a pre-commit hook
//! or a CI annotation points at the line to fix. No solver runs here.

use std::path::{Path, PathBuf};

use crate::check::analyze;
use crate::diagnostic::{Code, Diagnostic};
use crate::eval;
use crate::project::{self, Project};
use crate::span::Span;
use crate::trace::Trace;
use crate::workspace::{LoadError, read_trace};

/// What the gate found in one project file.
#[derive(Debug)]
pub struct ProjectCheck {
    /// The `srtr.toml`.
    pub path: PathBuf,
    /// Its text (empty when it cannot be read), which the spans point into.
    pub source: String,
    /// The machine the project names, when the file says.
    pub machine: Option<PathBuf>,
    pub diagnostics: Vec<Diagnostic>,
    /// The number of corrections evaluated.
    pub corrections: usize,
}

/// Checks the project file at `path`: parses it, reads its machine and
/// traces, and evaluates every correction. The machine's own diagnostics are
/// not included (check the `.rsm` for those); a machine with errors leaves
/// its corrections unevaluated.
pub fn check_project(path: &Path) -> ProjectCheck {
    let mut out = ProjectCheck {
        path: path.to_owned(),
        source: String::new(),
        machine: None,
        diagnostics: Vec::new(),
        corrections: 0,
    };
    let source = match std::fs::read(path) {
        Ok(bytes) => match String::from_utf8(bytes) {
            Ok(text) => text,
            Err(error) => {
                out.diagnostics.push(invalid(
                    Span::empty(0),
                    format!(
                        "the project file is not UTF-8 text (invalid byte at offset {})",
                        error.utf8_error().valid_up_to()
                    ),
                ));
                return out;
            }
        },
        Err(error) => {
            out.diagnostics.push(invalid(
                Span::empty(0),
                format!("cannot read the project file: {error}"),
            ));
            return out;
        }
    };
    out.source = source;
    let project = match project::parse(path, &out.source) {
        Ok(project) => project,
        Err(error) => {
            out.diagnostics
                .push(invalid(error.span.unwrap_or_default(), error.message));
            return out;
        }
    };
    out.machine = Some(project.machine.clone());
    out.diagnostics = evaluate(&project, &mut out.corrections);
    out
}

fn invalid(span: Span, message: impl Into<String>) -> Diagnostic {
    Diagnostic::error(Code::InvalidProject, span, message)
}

fn evaluate(project: &Project, evaluated: &mut usize) -> Vec<Diagnostic> {
    let mut diagnostics = Vec::new();
    let source = match std::fs::read_to_string(&project.machine) {
        Ok(text) => text,
        Err(error) => {
            diagnostics.push(invalid(
                project.machine_span,
                format!(
                    "cannot read the machine `{}`: {error}",
                    project.machine.display()
                ),
            ));
            return diagnostics;
        }
    };
    let analysis = analyze(&source);
    let Some(machine) = analysis.runnable() else {
        // The machine's errors are reported on the .rsm file; without a
        // runnable machine there is nothing to evaluate.
        return diagnostics;
    };
    let mut traces: Vec<(String, Trace)> = Vec::new();
    for trace in &project.traces {
        match read_trace(&trace.path, trace.topic.as_deref()) {
            Ok(t) => traces.push((trace.name.clone(), t)),
            Err(error) => {
                // Paths as the project file writes them.
                let directory = project.path.parent().unwrap_or(Path::new(""));
                let why = match error {
                    LoadError::Trace(mut e) => {
                        if let Ok(relative) = e.path.strip_prefix(directory) {
                            e.path = relative.to_path_buf();
                        }
                        e.to_string()
                    }
                    other => other.to_string(),
                };
                diagnostics.push(invalid(
                    trace.span,
                    format!("cannot read trace `{}`: {why}", trace.name),
                ));
            }
        }
    }
    let readable = |name: &str| traces.iter().any(|(n, _)| n == name);
    // A correction of a trace that could not be read is not blamed for it.
    let unreadable: Vec<Span> = project
        .corrections
        .iter()
        .filter(|c| !readable(&c.trace) && project.traces.iter().any(|t| t.name == c.trace))
        .map(|c| c.trace_span)
        .collect();
    for error in project.check_corrections(machine, &traces) {
        let span = error.span.unwrap_or_default();
        if !unreadable.contains(&span) {
            diagnostics.push(invalid(span, error.message));
        }
    }
    let broken: Vec<Span> = diagnostics.iter().map(|d| d.span).collect();
    let params = machine.param_values();
    for correction in &project.corrections {
        let spans = [
            correction.trace_span,
            correction.t_span,
            correction.expect_span,
        ];
        if !readable(&correction.trace) || spans.iter().any(|s| broken.contains(s)) {
            continue;
        }
        let (Some(element), Some(expected)) = (
            traces
                .iter()
                .find(|(n, _)| *n == correction.trace)
                .and_then(|(_, t)| t.get(correction.t)),
            machine.state_named(&correction.expect),
        ) else {
            continue;
        };
        *evaluated += 1;
        let at = format!("{} t={}", correction.trace, correction.t);
        let result =
            eval::bind(machine, element).and_then(|env| eval::next_state(machine, &params, &env));
        match result {
            Ok(actual) if actual == expected => {}
            Ok(actual) => {
                let mut d = Diagnostic::error(
                    Code::ViolatedCorrection,
                    correction.expect_span,
                    format!(
                        "correction violated: at {at} the machine returns `{}`, not `{}`",
                        machine.state(actual).name,
                        correction.expect
                    ),
                )
                .with_span_label(format!(
                    "expected here; the machine returns `{}`",
                    machine.state(actual).name
                ))
                .with_label(correction.span, "this correction");
                if let Some(note) = &correction.note {
                    d = d.with_note(format!("the correction says: {note}"));
                }
                diagnostics.push(d.with_note(
                    "the current parameters break it; `srtr repair` finds values that satisfy it",
                ));
            }
            Err(error) => {
                diagnostics.push(
                    Diagnostic::error(
                        Code::ViolatedCorrection,
                        correction.t_span,
                        format!("correction violated: at {at} the machine fails: {error}"),
                    )
                    .with_label(correction.span, "this correction"),
                );
            }
        }
    }
    diagnostics.sort_by_key(|d| (d.span.start, d.span.end));
    diagnostics
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_fig3_project_holds_after_its_repair_only() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../samples/fig3");
        let check = check_project(&dir.join("srtr.toml"));
        assert_eq!(check.corrections, 1);
        assert_eq!(check.diagnostics.len(), 1, "{:?}", check.diagnostics);
        let d = &check.diagnostics[0];
        assert_eq!(d.code, Code::ViolatedCorrection);
        assert_eq!(
            d.message,
            "correction violated: at run1 t=5 the machine returns `GOTO`, not `KICK`"
        );
        assert_eq!(&check.source[d.span.range()], "\"KICK\"");
    }
}
