//! The `LanguageServer` implementation: takes snapshots of the [`World`],
//! runs the handlers, publishes diagnostics.
//!
//! Every handler is either state-changing (document sync, watched files,
//! selecting a timestep, the delta bookkeeping of semantic tokens) and
//! takes the write lock briefly, or read-only, through the one request path
//! [`Server::request`]: a snapshot taken under the read lock, the handler
//! run on a request thread (`work.rs`). No lock is held across an `.await`, and no
//! file is read under one. Every handler runs guarded: a panic becomes an
//! error response and a log line, and the server lives on. Loading
//! projects is in `project.rs`, commands and the repair in `command.rs`.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, PoisonError, RwLock};

use serde_json::Value;
use tower_lsp_server::jsonrpc::{self, Result};
use tower_lsp_server::ls_types::*;
use tower_lsp_server::{Client, LanguageServer};

use crate::capabilities;
use crate::document::Document;
use crate::handlers;
use crate::world::{FileSnapshot, MachineSnapshot, Snapshot, World};

mod code_action;
mod command;
pub(crate) mod order;
mod poll;
mod project;
mod sync;
pub(crate) mod work;

/// Cheap to clone: a handle on the one server, for the tasks it spawns.
#[derive(Clone)]
pub struct Server {
    pub(crate) client: Client,
    world: Arc<RwLock<World>>,
    progress_tokens: Arc<AtomicU64>,
    /// Set by `shutdown`, read when the session ends.
    shut_down: Arc<AtomicBool>,
    /// Where handlers, pictures and repairs run (`work.rs`).
    workers: Arc<work::Workers>,
    /// The opens under way, which later messages wait for (`order.rs`).
    order: Arc<order::Order>,
}

impl std::fmt::Debug for Server {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Server").finish_non_exhaustive()
    }
}

impl Server {
    /// A server for `client`, which sets `shut_down` when asked to.
    /// Its service is wrapped in [`order::Ordered`] with `order`.
    pub(crate) fn new(
        client: Client,
        shut_down: Arc<AtomicBool>,
        order: Arc<order::Order>,
    ) -> Server {
        Server {
            client,
            world: Arc::new(RwLock::new(World::default())),
            progress_tokens: Arc::new(AtomicU64::new(0)),
            shut_down,
            workers: Arc::default(),
            order,
        }
    }

    pub(crate) fn read<T>(&self, f: impl FnOnce(&World) -> T) -> T {
        f(&self.world.read().unwrap_or_else(PoisonError::into_inner))
    }

    fn write<T>(&self, f: impl FnOnce(&mut World) -> T) -> T {
        f(&mut self.world.write().unwrap_or_else(PoisonError::into_inner))
    }

    /// Runs `f` before this handler goes on (on a deep thread, waited
    /// for here), turning a panic into an error response.
    async fn guarded<T: Send + 'static>(
        &self,
        name: &str,
        f: impl FnOnce() -> T + Send + 'static,
    ) -> Result<T> {
        match self.workers.now(f) {
            Ok(value) => Ok(value),
            Err(failure) => Err(self.failed(name, failure).await),
        }
    }

    /// Runs `f` in the request lane (`work.rs`), turning a panic into an
    /// error.
    async fn blocking<T: Send + 'static>(
        &self,
        name: &str,
        f: impl FnOnce() -> T + Send + 'static,
    ) -> Result<T> {
        self.in_lane(work::Lane::Request, name, f).await
    }

    /// Runs `f` in the long lane: for work whose cost the input decides,
    /// so that it never holds a request back.
    async fn long<T: Send + 'static>(
        &self,
        name: &str,
        f: impl FnOnce() -> T + Send + 'static,
    ) -> Result<T> {
        self.in_lane(work::Lane::Long, name, f).await
    }

    async fn in_lane<T: Send + 'static>(
        &self,
        lane: work::Lane,
        name: &str,
        f: impl FnOnce() -> T + Send + 'static,
    ) -> Result<T> {
        match self.workers.run(lane, f).await {
            Ok(value) => Ok(value),
            Err(failure) => Err(self.failed(name, failure).await),
        }
    }

    async fn failed(&self, name: &str, failure: work::Failure) -> jsonrpc::Error {
        let text = match failure {
            work::Failure::Panicked(message) => {
                format!("srtr: the {name} handler failed (this is a bug): {message}")
            }
            work::Failure::NoThread(error) => {
                format!("srtr: the {name} handler could not start a thread: {error}")
            }
        };
        self.client.log_message(MessageType::ERROR, &text).await;
        internal(text)
    }

    async fn not_open(&self, uri: &Uri) {
        self.client
            .log_message(
                MessageType::WARNING,
                format!("srtr: a request for {} which is not open", uri.as_str()),
            )
            .await;
    }

    fn machine(&self, uri: &Uri) -> Option<MachineSnapshot> {
        self.read(|w| w.machine_snapshot(uri))
    }

    fn document(&self, uri: &Uri) -> Option<Arc<Document>> {
        self.read(|w| w.document(uri))
    }

    /// The snapshot a request on `uri` works on, taken under the read lock;
    /// `None`, logged once, when the document is not open.
    pub(crate) async fn take<S: Snapshot>(&self, uri: &Uri) -> Option<S> {
        let snapshot = self.read(|w| S::take(w, uri));
        if snapshot.is_none() && self.document(uri).is_none() {
            self.not_open(uri).await;
        }
        snapshot
    }

    /// The one path of a read-only request on `uri`: the snapshot taken
    /// under the read lock (see [`Server::take`]), then `f` on it on the
    /// request lane (`work.rs`), a panic turned into an error response.
    pub(crate) async fn request<S: Snapshot, R: Send + 'static>(
        &self,
        name: &str,
        uri: &Uri,
        f: impl FnOnce(S) -> Result<Option<R>> + Send + 'static,
    ) -> Result<Option<R>> {
        let Some(snapshot) = self.take::<S>(uri).await else {
            return Ok(None);
        };
        self.blocking(name, move || f(snapshot)).await?
    }

    /// The semantic tokens of the whole document `uri`, kept as the last
    /// sent (for deltas), with their result id.
    async fn whole_tokens(&self, uri: Uri) -> Result<Option<(String, Vec<u32>)>> {
        let Some(data) = self
            .request("semanticTokens", &uri, |doc: Arc<Document>| {
                Ok(Some(handlers::semantic_tokens::encode(&doc, None)))
            })
            .await?
        else {
            return Ok(None);
        };
        let id = self.write(|w| {
            let id = w.next_result_id();
            w.tokens.insert(uri, (id.clone(), data.clone()));
            id
        });
        Ok(Some((id, data)))
    }
}

/// The files whose changes the client tells the server of.
fn watch_registration() -> Registration {
    let watchers: Vec<FileSystemWatcher> = [
        "**/srtr.toml",
        "**/*.jsonl",
        "**/*.ndjson",
        "**/*.mcap",
        // ROS 2 recordings: SQLite3 storage and a rosbag2 folder's list.
        "**/*.db3",
        // File-compressed storage (`ros2 bag record --compression-mode file`).
        "**/*.mcap.zstd",
        "**/*.db3.zstd",
        "**/metadata.yaml",
        "**/*.rsm",
        // ROS 2 parameters files of `[deploy]`.
        "**/*.yaml",
        "**/*.yml",
        // Generated code of `[codegen]` (`codegen-stale`), by the
        // extensions its files take.
        "**/*.hpp",
        "**/*.hh",
        "**/*.hxx",
        "**/*.h",
        "**/*.py",
    ]
    .iter()
    .map(|glob| FileSystemWatcher {
        glob_pattern: GlobPattern::String((*glob).to_owned()),
        kind: None,
    })
    .collect();
    Registration {
        id: "srtr-watch".to_owned(),
        method: "workspace/didChangeWatchedFiles".to_owned(),
        register_options: serde_json::to_value(DidChangeWatchedFilesRegistrationOptions {
            watchers,
        })
        .ok(),
    }
}

fn internal(message: String) -> jsonrpc::Error {
    jsonrpc::Error {
        code: jsonrpc::ErrorCode::InternalError,
        message: message.into(),
        data: None,
    }
}

impl LanguageServer for Server {
    async fn initialize(&self, params: InitializeParams) -> Result<InitializeResult> {
        let support = capabilities::client_support(&params.capabilities);
        let (repair, problems) = params
            .initialization_options
            .as_ref()
            .and_then(|o| o.get("repair"))
            .map(crate::world::editor_repair)
            .unwrap_or_default();
        self.write(|w| {
            w.client = support;
            w.editor_repair = repair;
        });
        for problem in problems {
            self.client
                .show_message(MessageType::WARNING, format!("srtr: {problem}"))
                .await;
        }
        Ok(InitializeResult {
            capabilities: capabilities::server_capabilities(&support),
            server_info: Some(ServerInfo {
                name: "srtr".to_owned(),
                version: Some(env!("CARGO_PKG_VERSION").to_owned()),
            }),
            offset_encoding: None,
        })
    }

    async fn initialized(&self, _: InitializedParams) {
        let support = self.read(|w| w.client);
        let mut registrations = Vec::new();
        if support.register_formatting {
            registrations.push(capabilities::formatting_registration());
        }
        if support.watch_files {
            registrations.push(watch_registration());
        } else {
            // The client cannot watch files for us: look at them ourselves.
            self.poll_files();
        }
        if registrations.is_empty() {
            return;
        }
        let client = self.client.clone();
        // Not awaited here: the client answers after this notification.
        tokio::spawn(async move {
            let _ = client.register_capability(registrations).await;
        });
    }

    async fn shutdown(&self) -> Result<()> {
        self.write(|w| w.shutting_down = true);
        self.shut_down.store(true, Ordering::SeqCst);
        Ok(())
    }

    async fn did_open(&self, params: DidOpenTextDocumentParams) {
        self.opened(params).await;
    }

    async fn did_change(&self, params: DidChangeTextDocumentParams) {
        self.changed(params).await;
    }

    async fn did_save(&self, _: DidSaveTextDocumentParams) {}

    async fn did_change_configuration(&self, params: DidChangeConfigurationParams) {
        self.configuration_changed(params).await;
    }

    async fn did_close(&self, params: DidCloseTextDocumentParams) {
        self.closed(params).await;
    }

    async fn did_change_watched_files(&self, params: DidChangeWatchedFilesParams) {
        self.files_changed(params).await;
    }

    async fn hover(&self, params: HoverParams) -> Result<Option<Hover>> {
        let position = params.text_document_position_params;
        let at = position.position;
        self.request("hover", &position.text_document.uri, move |file| {
            Ok(match file {
                FileSnapshot::Machine(snapshot) => handlers::hover::machine(&snapshot, at),
                FileSnapshot::Project(snapshot) => handlers::hover::project(&snapshot, at),
            })
        })
        .await
    }

    async fn semantic_tokens_full(
        &self,
        params: SemanticTokensParams,
    ) -> Result<Option<SemanticTokensResult>> {
        let Some((id, data)) = self.whole_tokens(params.text_document.uri).await? else {
            return Ok(None);
        };
        Ok(Some(SemanticTokensResult::Tokens(SemanticTokens {
            result_id: Some(id),
            data: handlers::semantic_tokens::to_tokens(&data),
        })))
    }

    async fn semantic_tokens_full_delta(
        &self,
        params: SemanticTokensDeltaParams,
    ) -> Result<Option<SemanticTokensFullDeltaResult>> {
        let uri = params.text_document.uri;
        let previous = self.read(|w| w.tokens.get(&uri).cloned());
        let Some((id, data)) = self.whole_tokens(uri).await? else {
            return Ok(None);
        };
        Ok(Some(match previous {
            Some((previous_id, old)) if previous_id == params.previous_result_id => {
                SemanticTokensFullDeltaResult::TokensDelta(SemanticTokensDelta {
                    result_id: Some(id),
                    edits: handlers::semantic_tokens::delta(&old, &data),
                })
            }
            _ => SemanticTokensFullDeltaResult::Tokens(SemanticTokens {
                result_id: Some(id),
                data: handlers::semantic_tokens::to_tokens(&data),
            }),
        }))
    }

    async fn semantic_tokens_range(
        &self,
        params: SemanticTokensRangeParams,
    ) -> Result<Option<SemanticTokensRangeResult>> {
        let range = params.range;
        self.request(
            "semanticTokens",
            &params.text_document.uri,
            move |doc: Arc<Document>| {
                let data = handlers::semantic_tokens::encode(&doc, Some(range));
                Ok(Some(SemanticTokensRangeResult::Tokens(SemanticTokens {
                    result_id: None,
                    data: handlers::semantic_tokens::to_tokens(&data),
                })))
            },
        )
        .await
    }

    async fn code_action(&self, params: CodeActionParams) -> Result<Option<CodeActionResponse>> {
        self.code_actions(params).await
    }

    async fn code_action_resolve(&self, action: CodeAction) -> Result<CodeAction> {
        self.resolve_code_action(action).await
    }

    async fn code_lens(&self, params: CodeLensParams) -> Result<Option<Vec<CodeLens>>> {
        self.request("codeLens", &params.text_document.uri, |file| {
            Ok(Some(match file {
                FileSnapshot::Machine(snapshot) => handlers::code_lens::machine(&snapshot),
                FileSnapshot::Project(snapshot) => handlers::code_lens::project(&snapshot),
            }))
        })
        .await
    }

    async fn inlay_hint(&self, params: InlayHintParams) -> Result<Option<Vec<InlayHint>>> {
        let range = params.range;
        self.request(
            "inlayHint",
            &params.text_document.uri,
            move |snapshot: MachineSnapshot| {
                Ok(Some(handlers::inlay_hint::inlay_hints(&snapshot, range)))
            },
        )
        .await
    }

    async fn goto_definition(
        &self,
        params: GotoDefinitionParams,
    ) -> Result<Option<GotoDefinitionResponse>> {
        let position = params.text_document_position_params;
        let at = position.position;
        self.request(
            "definition",
            &position.text_document.uri,
            move |doc: Arc<Document>| {
                Ok(handlers::definition::definition(&doc, at).map(GotoDefinitionResponse::Scalar))
            },
        )
        .await
    }

    async fn references(&self, params: ReferenceParams) -> Result<Option<Vec<Location>>> {
        let position = params.text_document_position;
        let (at, include) = (position.position, params.context.include_declaration);
        self.request(
            "references",
            &position.text_document.uri,
            move |doc: Arc<Document>| Ok(Some(handlers::references::references(&doc, at, include))),
        )
        .await
    }

    async fn prepare_rename(
        &self,
        params: TextDocumentPositionParams,
    ) -> Result<Option<PrepareRenameResponse>> {
        let at = params.position;
        self.request(
            "prepareRename",
            &params.text_document.uri,
            move |snapshot: MachineSnapshot| handlers::rename::prepare(&snapshot, at),
        )
        .await
    }

    async fn rename(&self, params: RenameParams) -> Result<Option<WorkspaceEdit>> {
        let position = params.text_document_position;
        let (at, new_name) = (position.position, params.new_name);
        self.request(
            "rename",
            &position.text_document.uri,
            move |snapshot: MachineSnapshot| handlers::rename::rename(&snapshot, at, &new_name),
        )
        .await
    }

    async fn document_symbol(
        &self,
        params: DocumentSymbolParams,
    ) -> Result<Option<DocumentSymbolResponse>> {
        self.request(
            "documentSymbol",
            &params.text_document.uri,
            |doc: Arc<Document>| {
                Ok(Some(DocumentSymbolResponse::Nested(
                    handlers::document_symbol::document_symbols(&doc),
                )))
            },
        )
        .await
    }

    async fn folding_range(&self, params: FoldingRangeParams) -> Result<Option<Vec<FoldingRange>>> {
        self.request(
            "foldingRange",
            &params.text_document.uri,
            |doc: Arc<Document>| Ok(Some(handlers::folding_range::folding_ranges(&doc))),
        )
        .await
    }

    async fn formatting(&self, params: DocumentFormattingParams) -> Result<Option<Vec<TextEdit>>> {
        self.request(
            "formatting",
            &params.text_document.uri,
            |doc: Arc<Document>| handlers::formatting::formatting(&doc),
        )
        .await
    }

    async fn completion(&self, params: CompletionParams) -> Result<Option<CompletionResponse>> {
        let position = params.text_document_position;
        let (uri, at) = (position.text_document.uri, position.position);
        let snippets = self.read(|w| w.client.snippets);
        // The project file's text as the editor has it now: its project
        // entry is reloaded after the edit, maybe not yet.
        let doc = self.document(&uri);
        self.request("completion", &uri, move |file| {
            Ok(Some(CompletionResponse::List(match (file, doc) {
                (FileSnapshot::Project(snapshot), Some(doc)) => {
                    handlers::completion::project(&snapshot, &doc, at, snippets)
                }
                (FileSnapshot::Machine(snapshot), _) => {
                    handlers::completion::machine(&snapshot, at, snippets)
                }
                (FileSnapshot::Project(_), None) => return Ok(None),
            })))
        })
        .await
    }

    async fn signature_help(&self, params: SignatureHelpParams) -> Result<Option<SignatureHelp>> {
        let position = params.text_document_position_params;
        let at = position.position;
        self.request(
            "signatureHelp",
            &position.text_document.uri,
            move |snapshot: MachineSnapshot| {
                Ok(handlers::signature_help::signature_help(&snapshot.doc, at))
            },
        )
        .await
    }

    async fn document_highlight(
        &self,
        params: DocumentHighlightParams,
    ) -> Result<Option<Vec<DocumentHighlight>>> {
        let position = params.text_document_position_params;
        let at = position.position;
        self.request(
            "documentHighlight",
            &position.text_document.uri,
            move |doc: Arc<Document>| {
                Ok(Some(handlers::document_highlight::document_highlight(
                    &doc, at,
                )))
            },
        )
        .await
    }

    async fn symbol(
        &self,
        params: WorkspaceSymbolParams,
    ) -> Result<Option<WorkspaceSymbolResponse>> {
        // Under the lock only what to search; the files are read after.
        let (open, unopened) = self.read(|w| w.machines());
        let query = params.query;
        self.blocking("workspaceSymbol", move || {
            Some(WorkspaceSymbolResponse::Nested(
                handlers::workspace_symbol::workspace_symbols(&open, &unopened, &query),
            ))
        })
        .await
    }

    async fn execute_command(&self, params: ExecuteCommandParams) -> Result<Option<Value>> {
        self.execute(params).await
    }
}

#[cfg(test)]
mod tests {
    use tower_lsp_server::LspService;
    use tower_lsp_server::jsonrpc::ErrorCode;

    use super::*;

    #[tokio::test]
    async fn a_panicking_handler_becomes_an_error_and_the_server_lives_on() {
        let (service, socket) =
            LspService::new(|client| Server::new(client, Arc::default(), Arc::default()));
        // Take what the server sends (its log lines), as a client would.
        let logs = tokio::spawn(futures::StreamExt::collect::<Vec<_>>(socket));
        let server = service.inner();
        let error = server
            .guarded("hover", || -> u8 { panic!("boom") })
            .await
            .expect_err("the panic is an error");
        assert_eq!(error.code, ErrorCode::InternalError);
        assert_eq!(
            error.message,
            "srtr: the hover handler failed (this is a bug): boom"
        );
        let error = server
            .blocking("repair", || -> u8 { panic!("bang {}", 1) })
            .await
            .expect_err("the panic is an error");
        assert_eq!(
            error.message,
            "srtr: the repair handler failed (this is a bug): bang 1"
        );
        // A poisoned lock does not stop later handlers.
        let _ = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            server.write(|_| panic!("while writing"));
        }));
        assert_eq!(server.read(|w| w.documents.len()), 0);
        assert_eq!(server.guarded("x", || 7).await.ok(), Some(7));
        drop(service);
        let logs = logs.await.expect("collects");
        let text = format!("{logs:?}");
        assert!(text.contains("the hover handler failed"), "{text}");
    }
}
