//! The diagnostics to publish: a machine's as `srtr check` gives them, a
//! project file's (its own problems and the violated corrections, evaluated
//! against the machine as the editor has it), and those of the ROS 2
//! parameters file a project deploys to (SPEC §6.1), open or not. Drift
//! between that file and the machine shows on both.

use srtr_core::diagnostic::{Code, Diagnostic as CoreDiagnostic};
use srtr_core::span::Span;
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

/// The diagnostics of the parameters file the project deploys to: its URI,
/// them, and the version of its open document.
pub fn deployed(snapshot: &ProjectSnapshot) -> Option<(Uri, Vec<Diagnostic>, Option<i32>)> {
    let deploy = snapshot.deploy()?;
    let uri = Uri::from_file_path(&deploy.file.path)?;
    let index = LineIndex::new(&deploy.file.source);
    let text = Text {
        text: &deploy.file.source,
        index: &index,
    };
    let diagnostics = deploy
        .check
        .file
        .iter()
        .map(|d| to_proto::diagnostic(&uri, text, d))
        .collect();
    Some((uri, diagnostics, deploy.version))
}

pub fn project(uri: &Uri, snapshot: &ProjectSnapshot) -> Vec<Diagnostic> {
    let entry = &snapshot.entry;
    let index = LineIndex::new(&entry.source);
    let text = Text {
        text: &entry.source,
        index: &index,
    };
    let core: Vec<CoreDiagnostic> = match &entry.loaded {
        Err(errors) => errors
            .iter()
            .map(|error| {
                CoreDiagnostic::error(
                    Code::InvalidProject,
                    error.span.unwrap_or(Span::empty(0)),
                    error.message.clone(),
                )
            })
            .collect(),
        Ok(session) => {
            let machine = snapshot.machine().and_then(|m| m.analysis.runnable());
            let mut out = session.diagnostics(machine).0;
            if let Some(deploy) = snapshot.deploy() {
                out.extend(deploy.check.project.iter().cloned());
                out.sort_by_key(|d| (d.span.start, d.span.end));
            }
            if snapshot.machine().is_none()
                && let Some(project) = session.project()
            {
                out.insert(
                    0,
                    CoreDiagnostic::error(
                        Code::InvalidProject,
                        project.machine_span,
                        format!("cannot read the machine `{}`", project.machine.display()),
                    ),
                );
            }
            out
        }
    };
    core.iter()
        .map(|d| to_proto::diagnostic(uri, text, d))
        .collect()
}
