//! The `LanguageServer` implementation: takes snapshots of the [`World`],
//! runs the handlers, publishes diagnostics.
//!
//! Every handler is either state-changing (document sync, watched files,
//! selecting a timestep, the delta bookkeeping of semantic tokens) and
//! takes the write lock briefly, or read-only and works on a snapshot taken
//! under the read lock. No lock is held across an `.await`. Work that reads
//! traces or runs the solver goes to `spawn_blocking`. Every handler runs
//! guarded: a panic becomes an error response and a log line, and the
//! server lives on.

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, PoisonError, RwLock};

use serde_json::{Value, json};
use tower_lsp_server::jsonrpc::{self, Result};
use tower_lsp_server::ls_types::*;
use tower_lsp_server::{Client, LanguageServer};

use crate::capabilities::{self, command};
use crate::document::{Document, Kind};
use crate::handlers;
use crate::world::{ClientSupport, MachineSnapshot, ProjectEntry, Selection, World};

pub struct Server {
    client: Client,
    world: RwLock<World>,
    progress_tokens: AtomicU64,
    /// Set by `shutdown`, read when the session ends.
    shut_down: Arc<AtomicBool>,
}

impl std::fmt::Debug for Server {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Server").finish_non_exhaustive()
    }
}

impl Server {
    /// A server for `client`, which sets `shut_down` when asked to.
    pub fn new(client: Client, shut_down: Arc<AtomicBool>) -> Server {
        Server {
            client,
            world: RwLock::new(World::default()),
            progress_tokens: AtomicU64::new(0),
            shut_down,
        }
    }

    fn read<T>(&self, f: impl FnOnce(&World) -> T) -> T {
        f(&self.world.read().unwrap_or_else(PoisonError::into_inner))
    }

    fn write<T>(&self, f: impl FnOnce(&mut World) -> T) -> T {
        f(&mut self.world.write().unwrap_or_else(PoisonError::into_inner))
    }

    /// Runs `f` here, turning a panic into an error response.
    async fn guarded<T>(&self, name: &str, f: impl FnOnce() -> T) -> Result<T> {
        match catch_unwind(AssertUnwindSafe(f)) {
            Ok(value) => Ok(value),
            Err(panic) => Err(self.panicked(name, panic_message(&*panic)).await),
        }
    }

    /// Runs `f` on the blocking pool, turning a panic into an error.
    async fn blocking<T: Send + 'static>(
        &self,
        name: &str,
        f: impl FnOnce() -> T + Send + 'static,
    ) -> Result<T> {
        match tokio::task::spawn_blocking(f).await {
            Ok(value) => Ok(value),
            Err(error) if error.is_panic() => {
                let panic = error.into_panic();
                Err(self.panicked(name, panic_message(&*panic)).await)
            }
            Err(error) => Err(internal(error.to_string())),
        }
    }

    async fn panicked(&self, name: &str, message: String) -> jsonrpc::Error {
        let text = format!("srtr: the {name} handler failed (this is a bug): {message}");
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

    /// A snapshot of the machine `uri`, or a logged `None`.
    async fn machine_or_log(&self, uri: &Uri) -> Option<MachineSnapshot> {
        let snapshot = self.machine(uri);
        if snapshot.is_none() && self.document(uri).is_none() {
            self.not_open(uri).await;
        }
        snapshot
    }

    /// The project file an open document is, if it is one.
    fn project_path(&self, uri: &Uri) -> Option<PathBuf> {
        let doc = self.document(uri)?;
        (doc.kind == Kind::Project)
            .then(|| doc.path.clone())
            .flatten()
    }

    /// (Re)reads the project file at `path` (the editor's text if open),
    /// keeping the open traces unless `traces_changed`.
    async fn reload_project(&self, path: PathBuf, traces_changed: bool) {
        let (text, previous, generation) = self.write(|w| {
            let generation = w.project_generations.entry(path.clone()).or_default();
            *generation += 1;
            let generation = *generation;
            (
                w.document_at(&path).map(|d| (d.text.clone(), d.version)),
                w.projects.get(&path).cloned(),
                generation,
            )
        });
        let load_path = path.clone();
        let entry = self
            .blocking("project", move || {
                let reuse = if traces_changed {
                    None
                } else {
                    previous.as_ref().and_then(|p| p.session())
                };
                ProjectEntry::load(&load_path, text, reuse)
            })
            .await;
        if let Ok(entry) = entry {
            self.write(|w| {
                // A later reload started since: its result is the one to keep.
                if w.project_generations.get(&path) != Some(&generation) {
                    return;
                }
                w.projects.insert(path.clone(), Arc::new(entry));
                // A selection the project no longer has goes back to the default.
                if let Some(selection) = w.selections.get(&path).cloned() {
                    let keep = w.projects[&path].session().is_some_and(|s| {
                        matches!(s.element(&selection.trace, selection.t), Ok(Some(_)))
                    });
                    if !keep {
                        w.selections.remove(&path);
                    }
                }
            });
        }
    }

    /// Finds and loads the project of the machine at `path` (as the client
    /// names it; `canonical` with links resolved), if not loaded.
    async fn discover_project(&self, path: &Path, canonical: &Path) {
        if self.read(|w| w.project_of(canonical).is_some()) {
            return;
        }
        let start = path.to_owned();
        let found = self
            .blocking("project", move || srtr_core::project::find(&start))
            .await
            .ok()
            .flatten();
        if let Some(toml) = found
            && !self.read(|w| w.projects.contains_key(&toml))
        {
            self.reload_project(toml, true).await;
        }
    }

    async fn publish_machine(&self, uri: &Uri) {
        let Some(doc) = self.document(uri) else {
            return;
        };
        if let Ok(diagnostics) = self
            .guarded("diagnostics", || handlers::diagnostics::machine(&doc))
            .await
        {
            self.client
                .publish_diagnostics(uri.clone(), diagnostics, Some(doc.version))
                .await;
        }
    }

    async fn publish_project(&self, path: &Path) {
        let Some((snapshot, publish)) = self.write(|w| {
            let snapshot = w.project_snapshot(path)?;
            let publish = w.project_publishes.entry(path.to_owned()).or_default();
            *publish += 1;
            Some((snapshot, *publish))
        }) else {
            return;
        };
        let Some(uri) = Uri::from_file_path(path) else {
            return;
        };
        // The version the entry was read from, not the document's newest.
        let version = snapshot.entry.version;
        let for_uri = uri.clone();
        if let Ok(diagnostics) = self
            .blocking("diagnostics", move || {
                handlers::diagnostics::project(&for_uri, &snapshot)
            })
            .await
            && self.read(|w| w.project_publishes.get(path) == Some(&publish))
        {
            self.client
                .publish_diagnostics(uri, diagnostics, version)
                .await;
        }
    }

    /// The project file of the machine `uri`.
    fn project_of_machine(&self, uri: &Uri) -> Option<PathBuf> {
        self.machine(uri)?.project.map(|p| p.path.clone())
    }

    /// Asks the client to ask again for what depends on the selection.
    async fn refresh(&self) {
        let (support, shutting_down) = self.read(|w| (w.client, w.shutting_down));
        if shutting_down {
            return;
        }
        if support.code_lens_refresh {
            let _ = self.client.code_lens_refresh().await;
        }
        if support.inlay_hint_refresh {
            let _ = self.client.inlay_hint_refresh().await;
        }
    }

    /// Everything that depends on the project at `path` changed: its own
    /// diagnostics, and the lenses and hints of its machine (whose
    /// diagnostics depend on the machine's text alone).
    async fn project_changed(&self, path: &Path) {
        self.publish_project(path).await;
        self.refresh().await;
    }

    /// Sends `edit` to the client; whether it was applied.
    async fn apply(&self, edit: WorkspaceEdit) -> bool {
        self.client
            .apply_edit(edit)
            .await
            .map(|r| r.applied)
            .unwrap_or(false)
    }

    fn progress_token(&self) -> ProgressToken {
        let n = self.progress_tokens.fetch_add(1, Ordering::Relaxed);
        NumberOrString::String(format!("srtr/repair/{n}"))
    }

    /// Runs the repair of `snapshot` off the main loop with `$/progress`.
    async fn repair_with_progress(
        &self,
        snapshot: MachineSnapshot,
        token: Option<ProgressToken>,
    ) -> Result<std::result::Result<(WorkspaceEdit, String), String>> {
        let token = match token {
            Some(token) => Some(token),
            None if self.read(|w| w.client.work_done_progress) => {
                let token = self.progress_token();
                self.client
                    .create_work_done_progress(token.clone())
                    .await
                    .ok()
                    .map(|_| token)
            }
            None => None,
        };
        let progress = match token {
            Some(token) => Some(
                self.client
                    .progress(token, "Repairing parameters")
                    .with_message("solving")
                    .begin()
                    .await,
            ),
            None => None,
        };
        // Dropping this future (`$/cancelRequest`) sets the flag through
        // the guard, and the solver stops at its next look.
        let cancel = Arc::new(AtomicBool::new(false));
        let _guard = CancelOnDrop(cancel.clone());
        let result = self
            .blocking("repair", move || {
                handlers::code_action::repair_edit(&snapshot, Some(&cancel))
            })
            .await;
        if let Some(progress) = progress {
            let message = match &result {
                Ok(Ok((_, summary))) => summary.clone(),
                Ok(Err(reason)) => reason.clone(),
                Err(error) => error.message.to_string(),
            };
            progress.finish_with_message(message).await;
        }
        result
    }
}

/// Sets its flag when dropped: a cancelled request's work stops.
struct CancelOnDrop(Arc<AtomicBool>);

impl Drop for CancelOnDrop {
    fn drop(&mut self) {
        self.0.store(true, Ordering::Relaxed);
    }
}

fn internal(message: String) -> jsonrpc::Error {
    jsonrpc::Error {
        code: jsonrpc::ErrorCode::InternalError,
        message: message.into(),
        data: None,
    }
}

fn panic_message(panic: &(dyn std::any::Any + Send)) -> String {
    panic
        .downcast_ref::<&str>()
        .map(|s| (*s).to_owned())
        .or_else(|| panic.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "a panic without a message".to_owned())
}

fn client_support(capabilities: &ClientCapabilities) -> ClientSupport {
    let text = capabilities.text_document.as_ref();
    let workspace = capabilities.workspace.as_ref();
    ClientSupport {
        resolve_edit: text
            .and_then(|t| t.code_action.as_ref())
            .and_then(|c| c.resolve_support.as_ref())
            .is_some_and(|r| r.properties.iter().any(|p| p == "edit")),
        work_done_progress: capabilities
            .window
            .as_ref()
            .and_then(|w| w.work_done_progress)
            .unwrap_or(false),
        code_lens_refresh: workspace
            .and_then(|w| w.code_lens.as_ref())
            .and_then(|c| c.refresh_support)
            .unwrap_or(false),
        inlay_hint_refresh: workspace
            .and_then(|w| w.inlay_hint.as_ref())
            .and_then(|c| c.refresh_support)
            .unwrap_or(false),
        semantic_tokens_refresh: workspace
            .and_then(|w| w.semantic_tokens.as_ref())
            .and_then(|c| c.refresh_support)
            .unwrap_or(false),
        watch_files: workspace
            .and_then(|w| w.did_change_watched_files.as_ref())
            .and_then(|c| c.dynamic_registration)
            .unwrap_or(false),
    }
}

impl LanguageServer for Server {
    async fn initialize(&self, params: InitializeParams) -> Result<InitializeResult> {
        let support = client_support(&params.capabilities);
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
            capabilities: capabilities::server_capabilities(),
            server_info: Some(ServerInfo {
                name: "srtr".to_owned(),
                version: Some(env!("CARGO_PKG_VERSION").to_owned()),
            }),
            offset_encoding: None,
        })
    }

    async fn initialized(&self, _: InitializedParams) {
        if !self.read(|w| w.client.watch_files) {
            return;
        }
        let watchers: Vec<FileSystemWatcher> = [
            "**/srtr.toml",
            "**/*.jsonl",
            "**/*.ndjson",
            "**/*.mcap",
            "**/*.rsm",
        ]
        .iter()
        .map(|glob| FileSystemWatcher {
            glob_pattern: GlobPattern::String((*glob).to_owned()),
            kind: None,
        })
        .collect();
        let registration = Registration {
            id: "srtr-watch".to_owned(),
            method: "workspace/didChangeWatchedFiles".to_owned(),
            register_options: serde_json::to_value(DidChangeWatchedFilesRegistrationOptions {
                watchers,
            })
            .ok(),
        };
        let client = self.client.clone();
        // Not awaited here: the client answers after this notification.
        tokio::spawn(async move {
            let _ = client.register_capability(vec![registration]).await;
        });
    }

    async fn shutdown(&self) -> Result<()> {
        self.write(|w| w.shutting_down = true);
        self.shut_down.store(true, Ordering::SeqCst);
        Ok(())
    }

    async fn did_open(&self, params: DidOpenTextDocumentParams) {
        let item = params.text_document;
        let uri = item.uri.clone();
        let opened = self
            .guarded("didOpen", || {
                Arc::new(Document::open(
                    item.uri,
                    Some(&item.language_id),
                    item.version,
                    item.text,
                ))
            })
            .await;
        let Ok(doc) = opened else { return };
        self.write(|w| w.documents.insert(uri.clone(), doc.clone()));
        match (doc.kind, doc.path.clone()) {
            (Kind::Machine, _) => {
                self.publish_machine(&uri).await;
                if let (Some(path), Some(canonical)) = (&doc.path, &doc.canonical) {
                    self.discover_project(path, canonical).await;
                    if let Some(project) = self.project_of_machine(&uri) {
                        self.project_changed(&project).await;
                    }
                }
            }
            (Kind::Project, Some(path)) => {
                self.reload_project(path.clone(), false).await;
                self.project_changed(&path).await;
            }
            _ => {}
        }
    }

    async fn did_change(&self, params: DidChangeTextDocumentParams) {
        let uri = params.text_document.uri;
        let version = params.text_document.version;
        let Some(old) = self.document(&uri) else {
            self.not_open(&uri).await;
            return;
        };
        if version <= old.version {
            return;
        }
        let changed = self
            .guarded("didChange", || {
                Arc::new(old.changed(version, &params.content_changes))
            })
            .await;
        let Ok(doc) = changed else { return };
        let stale = self.write(|w| {
            // Another change may have landed first; keep the newest.
            let newest = w
                .documents
                .get(&uri)
                .is_none_or(|d| d.version < doc.version);
            if newest {
                w.documents.insert(uri.clone(), doc.clone());
            }
            !newest
        });
        if stale {
            return;
        }
        match (doc.kind, doc.path.clone()) {
            (Kind::Machine, _) => {
                self.publish_machine(&uri).await;
                if let Some(project) = self.project_of_machine(&uri) {
                    self.publish_project(&project).await;
                }
            }
            (Kind::Project, Some(path)) => {
                self.reload_project(path.clone(), false).await;
                self.project_changed(&path).await;
            }
            _ => {}
        }
    }

    async fn did_save(&self, _: DidSaveTextDocumentParams) {}

    async fn did_change_configuration(&self, params: DidChangeConfigurationParams) {
        let Some(repair) = params.settings.get("srtr").and_then(|s| s.get("repair")) else {
            return;
        };
        let (repair, problems) = crate::world::editor_repair(repair);
        self.write(|w| w.editor_repair = repair);
        for problem in problems {
            self.client
                .show_message(MessageType::WARNING, format!("srtr: {problem}"))
                .await;
        }
    }

    async fn did_close(&self, params: DidCloseTextDocumentParams) {
        let uri = params.text_document.uri;
        let closed = self.write(|w| {
            w.tokens.remove(&uri);
            w.documents.remove(&uri)
        });
        let Some(doc) = closed else { return };
        match (doc.kind, doc.path.clone()) {
            (Kind::Machine, _) => {
                self.client.publish_diagnostics(uri, Vec::new(), None).await;
            }
            (Kind::Project, Some(path)) => {
                // Back to the file on disk.
                self.reload_project(path.clone(), false).await;
                self.project_changed(&path).await;
            }
            _ => {}
        }
    }

    async fn did_change_watched_files(&self, params: DidChangeWatchedFilesParams) {
        let mut affected: Vec<(PathBuf, bool)> = Vec::new();
        for change in params.changes {
            let Some(path) = change.uri.to_file_path().map(|p| p.into_owned()) else {
                continue;
            };
            let is_project = path
                .file_name()
                .is_some_and(|n| n == srtr_core::project::FILE_NAME);
            let projects: Vec<PathBuf> = self.read(|w| {
                w.projects
                    .values()
                    .filter(|p| p.path == path || p.reads(&path))
                    .map(|p| p.path.clone())
                    .collect()
            });
            if is_project && !projects.contains(&path) {
                affected.push((path.clone(), false));
            }
            for project in projects {
                let traces_changed = project != path;
                affected.push((project, traces_changed));
            }
        }
        affected.sort();
        affected.dedup_by(|a, b| {
            a.0 == b.0 && {
                b.1 |= a.1;
                true
            }
        });
        for (path, traces_changed) in affected {
            self.reload_project(path.clone(), traces_changed).await;
            self.project_changed(&path).await;
        }
    }

    async fn hover(&self, params: HoverParams) -> Result<Option<Hover>> {
        let uri = params.text_document_position_params.text_document.uri;
        let position = params.text_document_position_params.position;
        if let Some(path) = self.project_path(&uri) {
            let Some(snapshot) = self.read(|w| w.project_snapshot(&path)) else {
                return Ok(None);
            };
            return self
                .blocking("hover", move || {
                    handlers::hover::project(&snapshot, position)
                })
                .await;
        }
        let Some(snapshot) = self.machine_or_log(&uri).await else {
            return Ok(None);
        };
        self.blocking("hover", move || {
            handlers::hover::machine(&snapshot, position)
        })
        .await
    }

    async fn semantic_tokens_full(
        &self,
        params: SemanticTokensParams,
    ) -> Result<Option<SemanticTokensResult>> {
        let uri = params.text_document.uri;
        let Some(doc) = self.document(&uri) else {
            self.not_open(&uri).await;
            return Ok(None);
        };
        let data = self
            .guarded("semanticTokens", || {
                handlers::semantic_tokens::encode(&doc, None)
            })
            .await?;
        let id = self.write(|w| {
            let id = w.next_result_id();
            w.tokens.insert(uri, (id.clone(), data.clone()));
            id
        });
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
        let Some(doc) = self.document(&uri) else {
            self.not_open(&uri).await;
            return Ok(None);
        };
        let previous = self.read(|w| w.tokens.get(&uri).cloned());
        let data = self
            .guarded("semanticTokens", || {
                handlers::semantic_tokens::encode(&doc, None)
            })
            .await?;
        let id = self.write(|w| {
            let id = w.next_result_id();
            w.tokens.insert(uri, (id.clone(), data.clone()));
            id
        });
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
        let uri = params.text_document.uri;
        let Some(doc) = self.document(&uri) else {
            self.not_open(&uri).await;
            return Ok(None);
        };
        let data = self
            .guarded("semanticTokens", || {
                handlers::semantic_tokens::encode(&doc, Some(params.range))
            })
            .await?;
        Ok(Some(SemanticTokensRangeResult::Tokens(SemanticTokens {
            result_id: None,
            data: handlers::semantic_tokens::to_tokens(&data),
        })))
    }

    async fn code_action(&self, params: CodeActionParams) -> Result<Option<CodeActionResponse>> {
        let uri = params.text_document.uri;
        let Some(snapshot) = self.machine_or_log(&uri).await else {
            return Ok(None);
        };
        let resolve_later = self.read(|w| w.client.resolve_edit);
        let token = params.work_done_progress_params.work_done_token;
        let range = params.range;
        let for_actions = snapshot.clone();
        let mut actions = self
            .blocking("codeAction", move || {
                handlers::code_action::actions(&for_actions, range)
            })
            .await?;
        if !resolve_later {
            // This client cannot resolve edits later: compute the repair now.
            for action in &mut actions {
                if let CodeActionOrCommand::CodeAction(action) = action
                    && action.kind.as_ref().map(|k| k.as_str())
                        == Some(handlers::code_action::REPAIR_KIND)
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

    async fn code_action_resolve(&self, mut action: CodeAction) -> Result<CodeAction> {
        let is_repair =
            action.kind.as_ref().map(|k| k.as_str()) == Some(handlers::code_action::REPAIR_KIND);
        let data: Option<handlers::code_action::RepairData> = action
            .data
            .clone()
            .and_then(|d| serde_json::from_value(d).ok());
        let (true, Some(data), None) = (is_repair, data, &action.edit) else {
            return Ok(action);
        };
        let Some(snapshot) = self.machine_or_log(&data.uri).await else {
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

    async fn code_lens(&self, params: CodeLensParams) -> Result<Option<Vec<CodeLens>>> {
        let uri = params.text_document.uri;
        if let Some(path) = self.project_path(&uri) {
            let Some(snapshot) = self.read(|w| w.project_snapshot(&path)) else {
                return Ok(None);
            };
            return self
                .blocking("codeLens", move || {
                    Some(handlers::code_lens::project(&snapshot))
                })
                .await;
        }
        let Some(snapshot) = self.machine_or_log(&uri).await else {
            return Ok(None);
        };
        self.blocking("codeLens", move || {
            Some(handlers::code_lens::machine(&snapshot))
        })
        .await
    }

    async fn inlay_hint(&self, params: InlayHintParams) -> Result<Option<Vec<InlayHint>>> {
        let Some(snapshot) = self.machine_or_log(&params.text_document.uri).await else {
            return Ok(None);
        };
        let range = params.range;
        self.blocking("inlayHint", move || {
            Some(handlers::inlay_hint::inlay_hints(&snapshot, range))
        })
        .await
    }

    async fn goto_definition(
        &self,
        params: GotoDefinitionParams,
    ) -> Result<Option<GotoDefinitionResponse>> {
        let position = params.text_document_position_params;
        let Some(doc) = self.document(&position.text_document.uri) else {
            self.not_open(&position.text_document.uri).await;
            return Ok(None);
        };
        self.guarded("definition", || {
            handlers::definition::definition(&doc, position.position)
                .map(GotoDefinitionResponse::Scalar)
        })
        .await
    }

    async fn references(&self, params: ReferenceParams) -> Result<Option<Vec<Location>>> {
        let position = params.text_document_position;
        let Some(doc) = self.document(&position.text_document.uri) else {
            self.not_open(&position.text_document.uri).await;
            return Ok(None);
        };
        let include = params.context.include_declaration;
        self.guarded("references", || {
            Some(handlers::references::references(
                &doc,
                position.position,
                include,
            ))
        })
        .await
    }

    async fn prepare_rename(
        &self,
        params: TextDocumentPositionParams,
    ) -> Result<Option<PrepareRenameResponse>> {
        let Some(snapshot) = self.machine_or_log(&params.text_document.uri).await else {
            return Ok(None);
        };
        self.guarded("prepareRename", || {
            handlers::rename::prepare(&snapshot, params.position)
        })
        .await?
    }

    async fn rename(&self, params: RenameParams) -> Result<Option<WorkspaceEdit>> {
        let position = params.text_document_position;
        let Some(snapshot) = self.machine_or_log(&position.text_document.uri).await else {
            return Ok(None);
        };
        self.guarded("rename", || {
            handlers::rename::rename(&snapshot, position.position, &params.new_name)
        })
        .await?
    }

    async fn document_symbol(
        &self,
        params: DocumentSymbolParams,
    ) -> Result<Option<DocumentSymbolResponse>> {
        let Some(doc) = self.document(&params.text_document.uri) else {
            self.not_open(&params.text_document.uri).await;
            return Ok(None);
        };
        self.guarded("documentSymbol", || {
            Some(DocumentSymbolResponse::Nested(
                handlers::document_symbol::document_symbols(&doc),
            ))
        })
        .await
    }

    async fn folding_range(&self, params: FoldingRangeParams) -> Result<Option<Vec<FoldingRange>>> {
        let Some(doc) = self.document(&params.text_document.uri) else {
            self.not_open(&params.text_document.uri).await;
            return Ok(None);
        };
        self.guarded("foldingRange", || {
            Some(handlers::folding_range::folding_ranges(&doc))
        })
        .await
    }

    async fn formatting(&self, params: DocumentFormattingParams) -> Result<Option<Vec<TextEdit>>> {
        let Some(doc) = self.document(&params.text_document.uri) else {
            self.not_open(&params.text_document.uri).await;
            return Ok(None);
        };
        self.guarded("formatting", || handlers::formatting::formatting(&doc))
            .await?
    }

    async fn execute_command(&self, params: ExecuteCommandParams) -> Result<Option<Value>> {
        let mut args = handlers::command::arguments(&params.arguments)?;
        // Projects are known by their canonical path (links resolved).
        args.project = args.project.as_deref().map(crate::world::canonical);
        // The machine the command is about: by URI, by project, or the
        // only machine open.
        let uri = match (&args.uri, &args.project) {
            (Some(uri), _) => Some(uri.clone()),
            (None, Some(project)) => self.read(|w| {
                let entry = w.projects.get(project)?;
                w.documents
                    .values()
                    .find(|d| d.canonical.as_deref().is_some_and(|p| entry.is_for(p)))
                    .map(|d| d.uri.clone())
            }),
            (None, None) => self.read(|w| {
                let mut machines = w.documents.values().filter(|d| d.kind == Kind::Machine);
                match (machines.next(), machines.next()) {
                    (Some(only), None) => Some(only.uri.clone()),
                    _ => None,
                }
            }),
        };
        let snapshot = match &uri {
            Some(uri) => self.machine(uri),
            None => None,
        };
        let project_path = snapshot
            .as_ref()
            .and_then(|s| s.project.as_ref().map(|p| p.path.clone()))
            .or_else(|| args.project.clone());
        match params.command.as_str() {
            command::SELECT_TIMESTEP => {
                let Some(project) = project_path else {
                    return Err(jsonrpc::Error::invalid_params(
                        "say which machine: pass `uri` (an open .rsm) or `project`",
                    ));
                };
                // Only a project the server has loaded: a selection is kept
                // per project, and an arbitrary path must not add one.
                if !self.read(|w| w.projects.contains_key(&project)) {
                    return Err(jsonrpc::Error::invalid_params(format!(
                        "no project `{}` is loaded: open a machine it names first",
                        project.display()
                    )));
                }
                if let (Some(trace), Some(t)) = (args.trace.clone(), args.t) {
                    let selection = Selection { trace, t };
                    if let Some(snapshot) = &snapshot {
                        handlers::command::check_selection(snapshot, &selection)?;
                    }
                    self.write(|w| w.selections.insert(project.clone(), selection));
                    self.project_changed(&project).await;
                }
                let Some(snapshot) = uri.as_ref().and_then(|u| self.machine(u)) else {
                    return Ok(None);
                };
                self.guarded("selectTimestep", || {
                    Some(handlers::command::selection_status(&snapshot))
                })
                .await
            }
            command::LIST_TIMESTEPS => {
                let Some(snapshot) = snapshot else {
                    return Ok(None);
                };
                self.blocking("listTimesteps", move || {
                    Some(handlers::command::list_timesteps(&snapshot))
                })
                .await
            }
            command::SHOW_RESIDUAL => {
                let Some(snapshot) = snapshot else {
                    return Ok(None);
                };
                self.blocking("showResidual", move || {
                    Some(handlers::command::show_residual(&snapshot))
                })
                .await
            }
            command::REPAIR => {
                let Some(snapshot) = snapshot else {
                    return Ok(None);
                };
                let token = params.work_done_progress_params.work_done_token;
                match self.repair_with_progress(snapshot, token).await? {
                    Ok((edit, summary)) => {
                        let applied = self.apply(edit).await;
                        Ok(Some(json!({ "applied": applied, "summary": summary })))
                    }
                    Err(reason) => Err(jsonrpc::Error::invalid_params(reason)),
                }
            }
            command::ADD_CORRECTION => {
                let Some(snapshot) = snapshot else {
                    return Ok(None);
                };
                let expect = args.expect.clone().ok_or_else(|| {
                    jsonrpc::Error::invalid_params("`expect` (a state) is missing")
                })?;
                let mut snapshot = snapshot;
                if let (Some(trace), Some(t)) = (args.trace.clone(), args.t) {
                    snapshot.selection = Some(Selection { trace, t });
                }
                let edit = self
                    .guarded("addCorrection", || {
                        handlers::command::add_correction(&snapshot, &expect)
                    })
                    .await??;
                Ok(Some(json!({ "applied": self.apply(edit).await })))
            }
            other => Err(jsonrpc::Error::invalid_params(format!(
                "unknown command `{other}`; the commands are {}",
                command::ALL.join(", ")
            ))),
        }
    }
}

#[cfg(test)]
mod tests {
    use tower_lsp_server::LspService;
    use tower_lsp_server::jsonrpc::ErrorCode;

    use super::*;

    #[tokio::test]
    async fn a_panicking_handler_becomes_an_error_and_the_server_lives_on() {
        let (service, socket) = LspService::new(|client| Server::new(client, Arc::default()));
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
        let _ = catch_unwind(AssertUnwindSafe(|| {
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
