//! `textDocument/codeAction` and `codeAction/resolve` on the server: which
//! snapshot answers, and the repair's edit computed in the long lane when
//! the client cannot resolve it later. The actions themselves are
//! `handlers/code_action.rs`.

use tower_lsp_server::jsonrpc::Result;
use tower_lsp_server::ls_types::{
    CodeAction, CodeActionDisabled, CodeActionOrCommand, CodeActionParams, CodeActionResponse,
    MessageType,
};

use super::Server;
use crate::document::Kind;
use crate::handlers::code_action;
use crate::world::{DeployedSnapshot, MachineSnapshot};

impl Server {
    /// `textDocument/codeAction`: the drift fixes of a parameters file, or
    /// the actions of a machine, with the repair's edit computed now for a
    /// client that cannot resolve it later.
    pub(super) async fn code_actions(
        &self,
        params: CodeActionParams,
    ) -> Result<Option<CodeActionResponse>> {
        let range = params.range;
        let uri = &params.text_document.uri;
        if self.read(|w| w.document(uri).is_some_and(|d| d.kind == Kind::Other)) {
            return self
                .request("codeAction", uri, move |snapshot: DeployedSnapshot| {
                    Ok(Some(code_action::deployed(&snapshot, range)))
                })
                .await;
        }
        // `srtr.toml`, open or not (a client may ask of a file it shows
        // without having sent it).
        let project_path = crate::from_proto::file_path(uri).filter(|p| {
            p.file_name()
                .is_some_and(|n| n == srtr_core::project::FILE_NAME)
        });
        if let Some(path) = project_path {
            return Ok(Some(code_action::codegen_fixes(
                &path,
                &params.context.diagnostics,
            )));
        }
        let Some((mut actions, snapshot)) = self
            .request("codeAction", uri, move |snapshot: MachineSnapshot| {
                Ok(Some((code_action::actions(&snapshot, range), snapshot)))
            })
            .await?
        else {
            return Ok(None);
        };
        if !self.read(|w| w.client.resolve_edit) {
            let token = params.work_done_progress_params.work_done_token;
            for action in &mut actions {
                if let CodeActionOrCommand::CodeAction(action) = action
                    && action.kind.as_ref().map(|k| k.as_str()) == Some(code_action::REPAIR_KIND)
                {
                    match self
                        .repair_with_progress(snapshot.clone(), token.clone())
                        .await?
                    {
                        Ok((edit, _)) => action.edit = Some(edit),
                        Err(reason) => action.disabled = Some(CodeActionDisabled { reason }),
                    }
                }
            }
        }
        Ok(Some(actions))
    }

    /// `codeAction/resolve`: the repair's edit, or why there is none (also
    /// shown as a warning).
    pub(super) async fn resolve_code_action(&self, mut action: CodeAction) -> Result<CodeAction> {
        let is_repair = action.kind.as_ref().map(|k| k.as_str()) == Some(code_action::REPAIR_KIND);
        let data: Option<code_action::RepairData> = action
            .data
            .clone()
            .and_then(|d| serde_json::from_value(d).ok());
        let (true, Some(data), None) = (is_repair, data, &action.edit) else {
            return Ok(action);
        };
        let Some(snapshot) = self.take::<MachineSnapshot>(&data.uri).await else {
            return Ok(action);
        };
        match self.repair_with_progress(snapshot, None).await? {
            Ok((edit, _)) => action.edit = Some(edit),
            Err(reason) => {
                self.client
                    .show_message(MessageType::WARNING, format!("srtr: {reason}"))
                    .await;
                action.disabled = Some(CodeActionDisabled { reason });
            }
        }
        Ok(action)
    }
}
