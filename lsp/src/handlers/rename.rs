//! `textDocument/prepareRename` and `textDocument/rename`. Renaming a state
//! also rewrites the corrections of the project that expect it (or, with
//! `expect_not`, that expect anything but it).

use std::collections::HashMap;

use srtr_core::check::Symbol;
use srtr_core::ide::navigate;
use tower_lsp_server::jsonrpc;
use tower_lsp_server::ls_types::{Position, PrepareRenameResponse, TextEdit, Uri, WorkspaceEdit};

use crate::from_proto;
use crate::position::LineIndex;
use crate::to_proto;
use crate::world::MachineSnapshot;

pub fn prepare(
    snapshot: &MachineSnapshot,
    position: Position,
) -> jsonrpc::Result<Option<PrepareRenameResponse>> {
    let doc = &snapshot.doc;
    let Some(syntax) = &doc.machine else {
        return Ok(None);
    };
    let offset = from_proto::offset(&doc.text, &doc.index, position);
    match navigate::prepare_rename(&syntax.analysis, offset) {
        Ok(span) => Ok(Some(PrepareRenameResponse::Range(to_proto::range(
            &doc.text, &doc.index, span,
        )))),
        Err(error) => Err(jsonrpc::Error::invalid_params(error.0)),
    }
}

pub fn rename(
    snapshot: &MachineSnapshot,
    position: Position,
    new_name: &str,
) -> jsonrpc::Result<Option<WorkspaceEdit>> {
    let doc = &snapshot.doc;
    let Some(syntax) = &doc.machine else {
        return Ok(None);
    };
    let offset = from_proto::offset(&doc.text, &doc.index, position);
    let (symbol, edits) = navigate::rename(&syntax.analysis, &doc.text, offset, new_name)
        .map_err(|e| jsonrpc::Error::invalid_params(e.0))?;
    let mut changes: HashMap<Uri, Vec<TextEdit>> = HashMap::new();
    changes.insert(
        doc.uri.clone(),
        edits
            .iter()
            .map(|e| {
                TextEdit::new(
                    to_proto::range(&doc.text, &doc.index, e.span),
                    e.new_text.clone(),
                )
            })
            .collect(),
    );
    if let (Symbol::State(id), Some(project), Some(machine)) = (
        symbol,
        snapshot.project.as_ref(),
        syntax.analysis.machine.as_ref(),
    ) && let Some(session) = project.session()
    {
        let old = &machine.state(id).name;
        let index = LineIndex::new(&project.source);
        let edits: Vec<TextEdit> = session
            .recorded_corrections()
            .iter()
            // `expect`, or each name of `expect_not`.
            .flat_map(|c| c.state_names())
            .filter(|(name, _)| name == old)
            .map(|(_, span)| {
                TextEdit::new(
                    to_proto::range(&project.source, &index, span),
                    format!("\"{new_name}\""),
                )
            })
            .collect();
        if let (false, Some(uri)) = (edits.is_empty(), Uri::from_file_path(&project.path)) {
            changes.insert(uri, edits);
        }
    }
    Ok(Some(WorkspaceEdit {
        changes: Some(changes),
        document_changes: None,
        change_annotations: None,
    }))
}
