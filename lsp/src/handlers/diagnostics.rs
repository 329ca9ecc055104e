//! The diagnostics to publish: a machine's as `srtr check` gives them, and a
//! project file's (its own problems and the violated corrections, evaluated
//! against the machine as the editor has it).

use srtr_core::diagnostic::{Code, Diagnostic as CoreDiagnostic};
use srtr_core::span::Span;
use tower_lsp_server::ls_types::{Diagnostic, Uri};

use crate::document::Document;
use crate::position::LineIndex;
use crate::to_proto::{self, Text};
use crate::world::ProjectSnapshot;

pub fn machine(doc: &Document) -> Vec<Diagnostic> {
    let Some(syntax) = &doc.machine else {
        return Vec::new();
    };
    let text = Text {
        text: &doc.text,
        index: &doc.index,
    };
    syntax
        .analysis
        .diagnostics
        .iter()
        .map(|d| to_proto::diagnostic(&doc.uri, text, d))
        .collect()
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
