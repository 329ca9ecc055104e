//! Document sync and watched files: the notifications that change the
//! [`World`](crate::world::World). Each takes the write lock briefly, then
//! publishes and (re)loads projects off the request path.

use std::path::PathBuf;
use std::sync::Arc;

use tower_lsp_server::ls_types::*;

use super::{Server, work};
use crate::document::{Document, Kind};

impl Server {
    /// A document opened: parsed beside other opens (`order.rs`), kept,
    /// published, and its project found and loaded.
    pub(super) async fn opened(&self, params: DidOpenTextDocumentParams) {
        let item = params.text_document;
        let uri = item.uri.clone();
        let world = self.world.clone();
        let opened = self
            .in_lane(work::Lane::Document, "didOpen", move || {
                let doc =
                    Document::open(item.uri, Some(&item.language_id), item.version, item.text);
                let project = match (doc.kind, &doc.path, &doc.canonical) {
                    (Kind::Machine, Some(path), Some(canonical)) => {
                        Server::find_project(&world, path, canonical)
                    }
                    _ => None,
                };
                (Arc::new(doc), project)
            })
            .await;
        let Ok((doc, project)) = opened else {
            self.order.opened(&uri);
            return;
        };
        self.write(|w| w.documents.insert(uri.clone(), doc.clone()));
        // The messages that came after the open may go on.
        self.order.opened(&uri);
        match (doc.kind, doc.path.clone()) {
            (Kind::Machine, _) => {
                self.publish_machine(&uri).await;
                if let Some(found) = project {
                    self.discovered_project(found);
                }
                if let Some(project) = self.project_of_machine(&uri) {
                    self.project_changed(&project).await;
                }
            }
            (Kind::Project, Some(path)) => self.project_edited(path),
            (Kind::Other, _) => self.other_edited(&doc).await,
            _ => {}
        }
    }

    /// A document changed: the newest version kept and published again, with its project.
    pub(super) async fn changed(&self, params: DidChangeTextDocumentParams) {
        let uri = params.text_document.uri;
        let version = params.text_document.version;
        let Some(old) = self.document(&uri) else {
            self.not_open(&uri).await;
            return;
        };
        if version <= old.version {
            return;
        }
        let changes = params.content_changes;
        // The old document is dropped there too: its trees drop deep.
        let changed = self
            .guarded("didChange", move || {
                Arc::new(old.changed(version, &changes))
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
            (Kind::Project, Some(path)) => self.project_edited(path),
            (Kind::Other, _) => self.other_edited(&doc).await,
            _ => {}
        }
    }

    /// The editor's `srtr.repair` settings changed.
    pub(super) async fn configuration_changed(&self, params: DidChangeConfigurationParams) {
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

    /// A document closed: its diagnostics cleared, or its project read from disk again.
    pub(super) async fn closed(&self, params: DidCloseTextDocumentParams) {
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
            // Back to the file on disk.
            (Kind::Project, Some(path)) => self.project_edited(path),
            (Kind::Other, _) => self.other_edited(&doc).await,
            _ => {}
        }
    }

    /// Files changed on disk: the projects that read them reloaded, each once.
    pub(super) async fn files_changed(&self, params: DidChangeWatchedFilesParams) {
        let mut affected: Vec<(PathBuf, bool)> = Vec::new();
        for change in params.changes {
            let Some(path) = crate::from_proto::file_path(&change.uri) else {
                continue;
            };
            let is_project = path
                .file_name()
                .is_some_and(|n| n == srtr_core::project::FILE_NAME);
            let canonical = crate::paths::canonical(&path);
            let projects: Vec<(PathBuf, bool)> = self.read(|w| {
                w.projects
                    .values()
                    .filter(|p| {
                        p.path == path || p.reads(&path, &canonical) || p.generates(&canonical)
                    })
                    .map(|p| {
                        let traces_unchanged = p.deploys_to(&canonical) || p.generates(&canonical);
                        (p.path.clone(), traces_unchanged)
                    })
                    .collect()
            });
            if is_project && !projects.iter().any(|(p, _)| *p == path) {
                affected.push((path.clone(), false));
            }
            // A new session re-reads the parameters file, and
            // `codegen-stale` reads the generated files again: only a trace
            // needs its reader opened afresh.
            for (project, traces_unchanged) in projects {
                let traces_changed = project != path && !traces_unchanged;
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
            self.reload_project(path, traces_changed);
        }
    }
}
