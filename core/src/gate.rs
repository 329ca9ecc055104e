//! The correction gate of `srtr check` (SPEC §7): a project's corrections
//! evaluated with the current parameters, every violated one a diagnostic
//! at its `[[corrections]]` table in `srtr.toml`.
//!
//! Problems with the project itself — a key it does not know, a trace it
//! cannot read, a correction naming a trace, timestep or state that does not
//! exist — are diagnostics too (`invalid-project`), so that a pre-commit hook
//! or a CI annotation points at the line to fix. Traces are opened for random
//! access ([`Session`]): only the corrections' elements are read. No solver
//! runs here.

use std::path::{Path, PathBuf};

use crate::check::analyze;
use crate::deploy;
use crate::diagnostic::{Code, Diagnostic};
use crate::project::Project;
use crate::session::{Session, read_project};
use crate::source_file::{self, Kind};
use crate::span::Span;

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
    /// The ROS 2 parameters file of `[deploy]`, when the project has one,
    /// with its own diagnostics; the drift at the machine's parameters is
    /// in `machine_diagnostics`, and `[deploy]`'s problems in
    /// `diagnostics` (SPEC §6.1).
    pub deployed: Option<FileCheck>,
    /// Diagnostics on the machine's text that the project causes
    /// (`param-drift`), to report with the `.rsm`'s own.
    pub machine_diagnostics: Vec<Diagnostic>,
}

/// A file other than `srtr.toml` and the `.rsm` that a project check
/// reports on.
#[derive(Debug)]
pub struct FileCheck {
    pub path: PathBuf,
    /// Its text, which the spans point into.
    pub source: String,
    pub diagnostics: Vec<Diagnostic>,
}

/// Checks the project file at `path`: parses it, reads its machine and
/// traces, and evaluates every correction. The machine's own diagnostics are
/// not included: the caller checks the `.rsm` ([`ProjectCheck::machine`])
/// for those. A machine with errors leaves the corrections unevaluated, and
/// that is an error here too: the gate never passes what it did not check.
pub fn check_project(path: &Path) -> ProjectCheck {
    let mut out = ProjectCheck {
        path: path.to_owned(),
        source: String::new(),
        machine: None,
        diagnostics: Vec::new(),
        corrections: 0,
        deployed: None,
        machine_diagnostics: Vec::new(),
    };
    let (source, project) = read_project(path);
    out.source = source;
    let project = match project {
        Ok(project) => project,
        Err(errors) => {
            out.diagnostics.extend(
                errors
                    .into_iter()
                    .map(|error| invalid(error.span.unwrap_or_default(), error.message)),
            );
            return out;
        }
    };
    out.machine = Some(project.machine.clone());
    evaluate(project, &mut out);
    out
}

fn invalid(span: Span, message: impl Into<String>) -> Diagnostic {
    Diagnostic::error(Code::InvalidProject, span, message)
}

/// The project's diagnostics against the machine it names, read from disk.
fn evaluate(project: Project, out: &mut ProjectCheck) {
    let source = match source_file::read_text(&project.machine, Kind::Machine) {
        Ok(text) => text,
        Err(error) => {
            out.diagnostics = vec![invalid(
                project.machine_span,
                format!(
                    "cannot read the machine `{}`: {error}",
                    project.machine.display()
                ),
            )];
            return;
        }
    };
    let analysis = analyze(&source);
    let machine_span = project.machine_span;
    let directory = project.path.parent().unwrap_or(Path::new(""));
    let machine_name = project
        .machine
        .strip_prefix(directory)
        .unwrap_or(&project.machine)
        .display()
        .to_string();
    let pending = project.corrections.len();
    // The machine's errors are reported on the .rsm file; without a
    // runnable machine only the traces are checked.
    let machine = analysis.runnable();
    let session = Session::open(project);
    let (mut diagnostics, count) = session.diagnostics(machine);
    out.corrections = count;
    if let (Some(project), Some(file)) = (session.project(), session.deployed()) {
        let check = deploy::check(project, file, machine.map(|m| (m, source.as_str())));
        diagnostics.extend(check.project);
        diagnostics.sort_by_key(|d| (d.span.start, d.span.end));
        out.machine_diagnostics = check.machine;
        out.deployed = Some(FileCheck {
            path: file.path.clone(),
            source: file.source.clone(),
            diagnostics: check.file,
        });
    }
    if machine.is_none() {
        diagnostics.insert(
            0,
            Diagnostic::error(
                Code::UncheckedCorrections,
                machine_span,
                format!(
                    "{} not checked: the machine `{machine_name}` has errors",
                    match pending {
                        1 => "the 1 correction was".to_owned(),
                        n => format!("the {n} corrections were"),
                    }
                ),
            ),
        );
    }
    out.diagnostics = diagnostics;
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
        assert_eq!(
            d.notes.last().map(String::as_str),
            Some("the current parameters break it; `srtr repair` looks for values that satisfy it")
        );
    }

    #[test]
    fn a_correction_no_repair_can_satisfy_says_so() {
        let dir = tempfile::tempdir().expect("a temporary folder");
        let fig3 = Path::new(env!("CARGO_MANIFEST_DIR")).join("../samples/fig3");
        std::fs::copy(fig3.join("attacker.rsm"), dir.path().join("attacker.rsm")).expect("copies");
        std::fs::create_dir(dir.path().join("traces")).expect("a folder");
        std::fs::copy(
            fig3.join("traces/run1.jsonl"),
            dir.path().join("traces/run1.jsonl"),
        )
        .expect("copies");
        // At t=0 the machine is in START, which always goes to GOTO.
        std::fs::write(
            dir.path().join("srtr.toml"),
            "machine = \"attacker.rsm\"\n\n[traces]\nrun1 = \"traces/run1.jsonl\"\n\n[[corrections]]\ntrace = \"run1\"\nt = 0\nexpect = \"KICK\"\n",
        )
        .expect("writes");
        let check = check_project(&dir.path().join("srtr.toml"));
        assert_eq!(check.diagnostics.len(), 1, "{:?}", check.diagnostics);
        assert_eq!(
            check.diagnostics[0].notes,
            [
                "no values of the repairable parameters make the machine return `KICK` here: it can return only `GOTO`"
            ]
        );
    }
}
