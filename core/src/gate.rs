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
use std::sync::Arc;

use crate::diagnostic::Diagnostic;
pub use crate::view::FileCheck;
use crate::view::{MachineInput, ProjectHost, ProjectView};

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

/// Checks the project file at `path`: parses it, reads its machine and
/// traces, and evaluates every correction, as the project's
/// [`ProjectView`] of the machine on disk says
/// ([`ProjectView::project_diagnostics`], which the server publishes too).
/// The machine's own diagnostics are not included: the caller checks the
/// `.rsm` ([`ProjectCheck::machine`]) for those. A machine with errors
/// leaves the corrections unevaluated, and that is an error here too: the
/// gate never passes what it did not check.
pub fn check_project(path: &Path) -> ProjectCheck {
    let host = Arc::new(ProjectHost::load(path, None, None));
    let view = ProjectView::new(host.clone(), MachineInput::Disk, None);
    let said = view.project_diagnostics();
    ProjectCheck {
        path: path.to_owned(),
        machine: host.project().map(|p| p.machine.clone()),
        diagnostics: said.project,
        corrections: said.corrections,
        deployed: said.deployed,
        machine_diagnostics: said.machine,
        source: host.source.clone(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::diagnostic::Code;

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
