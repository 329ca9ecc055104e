//! `workspace/executeCommand`, and the repair that the command and the
//! code action both run, with `$/progress` and cancellation.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use serde_json::{Value, json};
use tower_lsp_server::jsonrpc::{self, Result};
use tower_lsp_server::ls_types::*;

use super::Server;
use crate::capabilities::command;
use crate::document::Kind;
use crate::handlers;
use crate::world::{MachineSnapshot, Selection};

impl Server {
    /// `workspace/executeCommand`: finds the machine the command is about,
    /// then runs the command's handler.
    pub(super) async fn execute(&self, params: ExecuteCommandParams) -> Result<Option<Value>> {
        let mut args = handlers::command::arguments(&params.arguments)?;
        // Projects are known by their canonical path (links resolved).
        args.project = args.project.as_deref().map(crate::paths::canonical);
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
                let t = match (args.t, args.time, &args.trace, snapshot.clone()) {
                    (Some(t), _, _, _) => Some(t),
                    (None, Some(seconds), Some(trace), Some(snapshot)) => {
                        // It reads the trace's ticks: off the loop.
                        let trace = trace.clone();
                        Some(
                            self.blocking("selectTimestep", move || {
                                handlers::command::select_timestep::at_time(
                                    &snapshot, &trace, seconds,
                                )
                            })
                            .await??,
                        )
                    }
                    _ => None,
                };
                if let (Some(trace), Some(t)) = (args.trace.clone(), t) {
                    let selection = Selection { trace, t };
                    if let Some(snapshot) = snapshot.clone() {
                        // It reads the trace: off the loop.
                        let wanted = selection.clone();
                        self.blocking("selectTimestep", move || {
                            handlers::command::select_timestep::check(&snapshot, &wanted)
                        })
                        .await??;
                    }
                    self.write(|w| w.selections.insert(project.clone(), selection));
                    self.project_changed(&project).await;
                }
                // Taken again: the selection has changed.
                let snapshot = uri.as_ref().and_then(|u| self.machine(u));
                self.read_only(
                    "selectTimestep",
                    snapshot,
                    handlers::command::select_timestep::status,
                )
                .await
            }
            command::LIST_TIMESTEPS => {
                self.read_only(
                    "listTimesteps",
                    snapshot,
                    handlers::command::list_timesteps::run,
                )
                .await
            }
            command::SHOW_RESIDUAL => {
                self.read_only(
                    "showResidual",
                    snapshot,
                    handlers::command::show_residual::run,
                )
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
                let not = args.expect_not;
                let mut snapshot = snapshot;
                if let (Some(trace), Some(t)) = (args.trace.clone(), args.t) {
                    snapshot.selection = Some(Selection { trace, t });
                }
                self.project_text_is_current(&snapshot)?;
                let version = snapshot.project.as_ref().and_then(|p| p.version);
                let edit = self
                    .blocking("addCorrection", move || {
                        handlers::command::add_correction::edit(&snapshot, &expect, not)
                    })
                    .await??;
                let edit = self.for_version(edit, version);
                Ok(Some(json!({ "applied": self.apply(edit).await })))
            }
            command::ADD_KEEP => {
                let Some(snapshot) = snapshot else {
                    return Ok(None);
                };
                self.project_text_is_current(&snapshot)?;
                let version = snapshot.project.as_ref().and_then(|p| p.version);
                let stretch = handlers::command::add_keep::Stretch {
                    trace: args.trace.clone(),
                    from: args.from,
                    to: args.to,
                };
                let edit = self
                    .blocking("addKeep", move || {
                        handlers::command::add_keep::edit(&snapshot, &stretch)
                    })
                    .await??;
                let edit = self.for_version(edit, version);
                Ok(Some(json!({ "applied": self.apply(edit).await })))
            }
            command::STATE_GRAPH => {
                let Some(snapshot) = snapshot else {
                    return Ok(None);
                };
                let trace = args.trace.clone();
                let answer = self
                    .long("stateGraph", move || {
                        handlers::command::state_graph::run(&snapshot, trace.as_deref())
                    })
                    .await?;
                answer.map(Some).map_err(jsonrpc::Error::invalid_params)
            }
            command::TIMELINE => {
                let Some(snapshot) = snapshot else {
                    return Ok(None);
                };
                let (trace, repaired) = (args.trace.clone(), args.repaired);
                // Dropping this future (`$/cancelRequest`) stops a repair.
                let cancel = Arc::new(AtomicBool::new(false));
                let _guard = CancelOnDrop(cancel.clone());
                let answer = self
                    .long("timeline", move || {
                        handlers::command::timeline::run(
                            &snapshot,
                            trace.as_deref(),
                            repaired,
                            Some(&cancel),
                        )
                    })
                    .await?;
                answer.map(Some).map_err(jsonrpc::Error::invalid_params)
            }
            command::GENERATE_CODE => {
                let Some(project) = project_path else {
                    return Err(jsonrpc::Error::invalid_params(match &snapshot {
                        Some(_) => "no srtr.toml names this machine (or it is still loading)",
                        None => {
                            "say which machine: pass `uri` (an open .rsm of a project) or `project`"
                        }
                    }));
                };
                let Some(view) = self.read(|w| w.project_snapshot(&project).map(|s| s.view)) else {
                    return Err(jsonrpc::Error::invalid_params(format!(
                        "no project `{}` is loaded: open a machine it names first",
                        project.display()
                    )));
                };
                let create_files = self.read(|w| w.client.create_files);
                let generated = self
                    .blocking("generateCode", move || {
                        handlers::command::generate_code::edit(&view, create_files)
                    })
                    .await?
                    .map_err(jsonrpc::Error::invalid_params)?;
                let applied = match generated.edit {
                    Some(edit) => self.apply(edit).await,
                    None => false,
                };
                Ok(Some(json!({
                    "applied": applied,
                    "summary": generated.summary,
                    "files": generated.files,
                })))
            }
            other => Err(jsonrpc::Error::invalid_params(format!(
                "unknown command `{other}`; the commands are {}",
                command::ALL.join(", ")
            ))),
        }
    }

    /// A command that only reads: `answer` of the machine's snapshot, off
    /// the loop; nothing when no machine is open to answer about.
    async fn read_only(
        &self,
        name: &str,
        snapshot: Option<MachineSnapshot>,
        answer: fn(&MachineSnapshot) -> Value,
    ) -> Result<Option<Value>> {
        let Some(snapshot) = snapshot else {
            return Ok(None);
        };
        self.blocking(name, move || Some(answer(&snapshot))).await
    }

    /// An edit of `srtr.toml` is computed from the text the project was
    /// read from: refused while the editor holds a newer version of that
    /// file (typed, not yet reloaded), whose text the edit would replace.
    fn project_text_is_current(&self, snapshot: &MachineSnapshot) -> Result<()> {
        let Some(project) = &snapshot.project else {
            return Ok(());
        };
        let open = self.read(|w| w.document_at(&project.path).map(|d| d.version));
        match open {
            Some(version) if project.version != Some(version) => {
                Err(jsonrpc::Error::invalid_params(format!(
                    "`{}` changed since it was read; try again in a moment",
                    srtr_core::project::FILE_NAME
                )))
            }
            _ => Ok(()),
        }
    }

    /// An edit of the open `srtr.toml` computed from its `version`: sent
    /// as an edit of that version when the client can take one, so that a
    /// change the server has not seen yet (a client debounces its
    /// `didChange`) makes the client refuse it rather than misplace it.
    fn for_version(&self, edit: WorkspaceEdit, version: Option<i32>) -> WorkspaceEdit {
        match version {
            Some(version) if self.read(|w| w.client.document_changes) => {
                crate::to_proto::versioned(edit, version)
            }
            _ => edit,
        }
    }

    /// Sends `edit` to the client; whether it was applied.
    pub(super) async fn apply(&self, edit: WorkspaceEdit) -> bool {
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
    pub(crate) async fn repair_with_progress(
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
            .long("repair", move || {
                handlers::command::repair::edit(&snapshot, Some(&cancel))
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
