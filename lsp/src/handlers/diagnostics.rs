//! The diagnostics to publish: a machine's as `srtr check` gives them, a
//! project file's (its own problems and the violated corrections, evaluated
//! against the machine as the editor has it), and those of the ROS 2
//! parameters file a project deploys to (SPEC §6.1), open or not. Drift
//! between that file and the machine shows on both.

use srtr_core::diagnostic::Diagnostic as CoreDiagnostic;
use srtr_core::view::FileCheck;
use tower_lsp_server::ls_types::{Diagnostic, Uri};

use crate::position::LineIndex;
use crate::to_proto::{self, Text};
use crate::world::{MachineSnapshot, ProjectSnapshot};

pub fn machine(snapshot: &MachineSnapshot) -> Vec<Diagnostic> {
    let doc = &snapshot.doc;
    let Some(syntax) = &doc.machine else {
        return Vec::new();
    };
    let text = Text {
        text: &doc.text,
        index: &doc.index,
    };
    let drift = snapshot.deploy().map_or(&[][..], |d| &d.check.machine[..]);
    let mut all: Vec<&CoreDiagnostic> = syntax.analysis.diagnostics.iter().chain(drift).collect();
    all.sort_by_key(|d| (d.span.start, d.span.end));
    all.into_iter()
        .map(|d| to_proto::diagnostic(&doc.uri, text, d))
        .collect()
}

/// The diagnostics of the parameters file a project deploys to: its URI,
/// them, and the version of its open document.
pub type Deployed = (Uri, Vec<Diagnostic>, Option<i32>);

/// The project file's diagnostics, as `srtr check` gives them (core's
/// `ProjectView::project_diagnostics`), and those of its parameters file.
pub fn project(uri: &Uri, snapshot: &ProjectSnapshot) -> (Vec<Diagnostic>, Option<Deployed>) {
    let said = snapshot.view.project_diagnostics();
    let source = &snapshot.entry.source;
    let index = LineIndex::new(source);
    let text = Text {
        text: source,
        index: &index,
    };
    let project = said
        .project
        .iter()
        .map(|d| to_proto::diagnostic(uri, text, d))
        .collect();
    let version = snapshot.deployed_doc.as_ref().map(|d| d.version);
    (
        project,
        said.deployed.and_then(|file| deployed(&file, version)),
    )
}

fn deployed(file: &FileCheck, version: Option<i32>) -> Option<Deployed> {
    let uri = Uri::from_file_path(&file.path)?;
    let index = LineIndex::new(&file.source);
    let text = Text {
        text: &file.source,
        index: &index,
    };
    let diagnostics = file
        .diagnostics
        .iter()
        .map(|d| to_proto::diagnostic(&uri, text, d))
        .collect();
    Some((uri, diagnostics, version))
}
