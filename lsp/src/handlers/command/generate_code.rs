//! `srtr.generateCode {uri}` or `{project}`, and the quick fix of
//! `codegen-stale`: the files of the project's `[codegen]` written as
//! `srtr codegen` writes them now (core's `view::stale_files`), as one
//! edit. A file that does not exist is created when the client can take
//! a `create` in an edit; otherwise the command says what writes it.

use std::collections::HashMap;

use srtr_core::codegen::Lang;
use srtr_core::view::{ProjectView, stale_files};
use tower_lsp_server::ls_types::{
    CreateFile, CreateFileOptions, DocumentChangeOperation, DocumentChanges, OneOf,
    OptionalVersionedTextDocumentIdentifier, Position, Range, ResourceOp, TextDocumentEdit,
    TextEdit, Uri, WorkspaceEdit,
};

use crate::position::LineIndex;
use crate::to_proto::Text;

/// What the command does for `view`'s project.
#[derive(Debug)]
pub struct Generated {
    /// `None` when every file is current.
    pub edit: Option<WorkspaceEdit>,
    /// "generated `attacker.hpp`", or that every file is current.
    pub summary: String,
    /// The files the edit writes, for the client to save: `codegen-stale`
    /// compares the files on disk.
    pub files: Vec<Uri>,
}

/// The edit writing every stale file of `view`'s project. `create_files`:
/// the client can create files through an edit. Blocking (it reads the
/// generated files).
pub fn edit(view: &ProjectView, create_files: bool) -> Result<Generated, String> {
    let stale = stale_files(view).map_err(|refusal| refusal.to_string())?;
    if stale.is_empty() {
        return Ok(Generated {
            edit: None,
            summary: "every generated file is up to date".into(),
            files: Vec::new(),
        });
    }
    let directory = view
        .host()
        .path
        .parent()
        .map(ToOwned::to_owned)
        .unwrap_or_default();
    let shown = |path: &std::path::Path| {
        path.strip_prefix(&directory)
            .unwrap_or(path)
            .display()
            .to_string()
    };
    let mut operations = Vec::new();
    let mut changes = HashMap::new();
    let mut names = Vec::new();
    let mut files = Vec::new();
    let mut missing = Vec::new();
    for file in &stale {
        let uri = Uri::from_file_path(&file.path)
            .ok_or_else(|| format!("`{}` has no file URI", file.path.display()))?;
        names.push(format!("`{}`", shown(&file.path)));
        let edit = match &file.old {
            Some(old) => {
                let index = LineIndex::new(old);
                let text = Text {
                    text: old,
                    index: &index,
                };
                text.edit(&srtr_core::span::TextEdit {
                    span: srtr_core::span::Span::new(0, old.len()),
                    new_text: file.new.clone(),
                })
            }
            None if create_files => {
                operations.push(DocumentChangeOperation::Op(ResourceOp::Create(
                    CreateFile {
                        uri: uri.clone(),
                        options: Some(CreateFileOptions {
                            overwrite: Some(false),
                            ignore_if_exists: Some(true),
                        }),
                        annotation_id: None,
                    },
                )));
                TextEdit::new(
                    Range::new(Position::new(0, 0), Position::new(0, 0)),
                    file.new.clone(),
                )
            }
            None => {
                let lang = match file.lang {
                    Lang::Cpp => "cpp",
                    Lang::Python => "python",
                };
                missing.push((shown(&file.path), lang));
                continue;
            }
        };
        operations.push(DocumentChangeOperation::Edit(TextDocumentEdit {
            text_document: OptionalVersionedTextDocumentIdentifier {
                uri: uri.clone(),
                version: None,
            },
            edits: vec![OneOf::Left(edit.clone())],
        }));
        files.push(uri.clone());
        changes.insert(uri, vec![edit]);
    }
    if !missing.is_empty() {
        let machine = view
            .host()
            .project()
            .map(|p| shown(&p.machine))
            .unwrap_or_default();
        let commands: Vec<String> = missing
            .iter()
            .map(|(name, lang)| {
                format!("`{name}` does not exist (`srtr codegen {machine} --lang {lang} -o {name}` writes it)")
            })
            .collect();
        return Err(format!(
            "this editor cannot create files through an edit: {}",
            commands.join("; ")
        ));
    }
    // Plain `changes` for a client that cannot take operations; the
    // operations (creations first in order) when a file is created.
    let created = operations
        .iter()
        .any(|op| matches!(op, DocumentChangeOperation::Op(_)));
    let edit = if created {
        WorkspaceEdit {
            changes: None,
            document_changes: Some(DocumentChanges::Operations(operations)),
            change_annotations: None,
        }
    } else {
        WorkspaceEdit {
            changes: Some(changes),
            document_changes: None,
            change_annotations: None,
        }
    };
    Ok(Generated {
        edit: Some(edit),
        summary: format!("generated {}", names.join(", ")),
        files,
    })
}
