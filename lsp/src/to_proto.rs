//! Core's data as LSP types: spans as ranges, edits, diagnostics (the other
//! way is [`crate::from_proto`]).

use std::collections::HashMap;

use srtr_core::diagnostic::{self, Code, Severity};
use srtr_core::span::Span;
use srtr_core::span::TextEdit as CoreEdit;
use tower_lsp_server::ls_types::{
    Diagnostic, DiagnosticRelatedInformation, DiagnosticSeverity, DiagnosticTag, DocumentChanges,
    Location, NumberOrString, OneOf, OptionalVersionedTextDocumentIdentifier, Range,
    TextDocumentEdit, TextEdit, Uri, WorkspaceEdit,
};

use crate::position::LineIndex;

/// `span` of `text` (whose index is `index`) as an LSP range.
pub fn range(text: &str, index: &LineIndex, span: Span) -> Range {
    index.range(text, span)
}

/// A text with its line index, for converting spans.
#[derive(Clone, Copy, Debug)]
pub struct Text<'a> {
    pub text: &'a str,
    pub index: &'a LineIndex,
}

impl Text<'_> {
    pub fn range(&self, span: Span) -> Range {
        range(self.text, self.index, span)
    }

    pub fn edit(&self, edit: &CoreEdit) -> TextEdit {
        TextEdit::new(self.range(edit.span), edit.new_text.clone())
    }
}

/// A core diagnostic of the document `uri` (whose text is `text`).
pub fn diagnostic(uri: &Uri, text: Text<'_>, d: &diagnostic::Diagnostic) -> Diagnostic {
    let mut message = d.message.clone();
    for note in &d.notes {
        message.push_str("\nnote: ");
        message.push_str(note);
    }
    let mut related: Vec<DiagnosticRelatedInformation> = d
        .labels
        .iter()
        .map(|label| DiagnosticRelatedInformation {
            location: Location::new(uri.clone(), text.range(label.span)),
            message: label.message.clone(),
        })
        .collect();
    if let Some(label) = &d.span_label {
        related.insert(
            0,
            DiagnosticRelatedInformation {
                location: Location::new(uri.clone(), text.range(d.span)),
                message: label.clone(),
            },
        );
    }
    let tags = matches!(
        d.code,
        Code::UnusedDeclaration | Code::UnreachableState | Code::UnreachableCode
    )
    .then(|| vec![DiagnosticTag::UNNECESSARY]);
    Diagnostic {
        range: text.range(d.span),
        severity: Some(match d.severity {
            Severity::Error => DiagnosticSeverity::ERROR,
            Severity::Warning => DiagnosticSeverity::WARNING,
            Severity::Info => DiagnosticSeverity::INFORMATION,
        }),
        code: Some(NumberOrString::String(d.code.as_str().to_owned())),
        code_description: None,
        source: Some("srtr".to_owned()),
        message,
        related_information: (!related.is_empty()).then_some(related),
        tags,
        data: None,
    }
}

/// `edits` of the document `uri` as a workspace edit.
/// `edit` (of one file) as a `documentChanges` edit of `version` of the
/// open document, which a client refuses once its text is newer: the
/// edits' positions are those of that version.
pub fn versioned(edit: WorkspaceEdit, version: i32) -> WorkspaceEdit {
    let changes = edit
        .changes
        .unwrap_or_default()
        .into_iter()
        .map(|(uri, edits)| TextDocumentEdit {
            text_document: OptionalVersionedTextDocumentIdentifier {
                uri,
                version: Some(version),
            },
            edits: edits.into_iter().map(OneOf::Left).collect(),
        })
        .collect();
    WorkspaceEdit {
        changes: None,
        document_changes: Some(DocumentChanges::Edits(changes)),
        change_annotations: None,
    }
}

pub fn workspace_edit(uri: Uri, edits: Vec<TextEdit>) -> WorkspaceEdit {
    WorkspaceEdit {
        changes: Some(HashMap::from([(uri, edits)])),
        document_changes: None,
        change_annotations: None,
    }
}
