//! The projects' life: finding a machine's project, (re)loading it off the
//! lock and off the request path, and publishing what depends on it.
//!
//! A reload opens the project's traces, which may take seconds (a
//! recording of 20,000 topics) or never end (a FIFO that SQLite waits on).
//! So nothing waits for one: asking for a reload returns at once, requests
//! answer from the project as last loaded, and the reload publishes the
//! project's diagnostics when it is done. One reload of a project runs at
//! a time, on a thread of its own; those asked for meanwhile become one,
//! run after it on the newest text, so a project that never loads holds
//! one thread and no queue.

use std::path::{Path, PathBuf};
use std::sync::{Arc, PoisonError, RwLock};

use tower_lsp_server::ls_types::Uri;

use super::{Server, work};
use crate::document::Document;
use crate::handlers;
use crate::world::{ProjectEntry, World};

/// A reload that takes longer than this is logged.
const SLOW_RELOAD: std::time::Duration = std::time::Duration::from_secs(1);

/// A line on stderr, the server's log.
fn log(line: &str) {
    use std::io::Write as _;
    let _ = writeln!(std::io::stderr().lock(), "{line}");
}

impl Server {
    /// Has the project file at `path` (re)read (the editor's text if open),
    /// keeping the open traces unless `traces_changed`, and what depends on
    /// it published. Returns at once; see the module's comment.
    pub(super) fn reload_project(&self, path: PathBuf, traces_changed: bool) {
        let start = self.write(|w| match w.reloads.get_mut(&path) {
            Some(next) => {
                *next = Some(next.unwrap_or(false) | traces_changed);
                false
            }
            None => {
                w.reloads.insert(path.clone(), None);
                true
            }
        });
        if !start {
            return;
        }
        let server = self.clone();
        tokio::spawn(async move {
            let mut traces_changed = traces_changed;
            loop {
                server.load_project(&path, traces_changed).await;
                server.project_changed(&path).await;
                let next = server.write(|w| {
                    let next = w.reloads.get_mut(&path).and_then(Option::take);
                    if next.is_none() {
                        w.reloads.remove(&path);
                    }
                    next
                });
                match next {
                    Some(changed) => traces_changed = changed,
                    None => return,
                }
            }
        });
    }

    /// Reads the project file at `path` on a thread of its own and keeps
    /// the result.
    async fn load_project(&self, path: &Path, traces_changed: bool) {
        let canonical = crate::paths::canonical(path);
        let (text, previous) = self.read(|w| {
            (
                w.document_at(&canonical)
                    .map(|d| (d.text.clone(), d.version)),
                w.projects.get(path).cloned(),
            )
        });
        let load_path = path.to_owned();
        let started = std::time::Instant::now();
        let entry = work::spawn(move || {
            let reuse = if traces_changed {
                None
            } else {
                previous.as_ref().and_then(|p| p.session())
            };
            ProjectEntry::load(&load_path, text, reuse, previous.as_deref())
        })
        .await;
        let took = started.elapsed();
        if took > SLOW_RELOAD {
            log(&format!(
                "srtr lsp: loading {} took {took:.1?}",
                path.display()
            ));
        }
        match entry {
            Ok(entry) => self.write(|w| {
                let path = path.to_owned();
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
            }),
            Err(failure) => log(&format!(
                "srtr lsp: loading {} failed (this is a bug): {failure:?}",
                path.display()
            )),
        }
    }

    /// The project file that a machine at `path` (as the client names it;
    /// `canonical` with links resolved) belongs to when no loaded project
    /// claims it: a few `stat`s, so it runs where the document was parsed,
    /// off the runtime. `None` when a loaded project has it or none is found.
    pub(super) fn find_project(
        world: &RwLock<World>,
        path: &Path,
        canonical: &Path,
    ) -> Option<PathBuf> {
        // What `find` would find first, and loaded already: the project in
        // the machine's own folder (when no link is in the way).
        let beside = path
            .parent()
            .filter(|&folder| canonical.parent() == Some(folder))
            .map(|folder| folder.join(srtr_core::project::FILE_NAME));
        let known = {
            let w = world.read().unwrap_or_else(PoisonError::into_inner);
            w.project_of(canonical).is_some() || beside.is_some_and(|p| w.projects.contains_key(&p))
        };
        if known {
            return None;
        }
        srtr_core::project::find(path)
    }

    /// Has the project file `found` loaded unless it is already.
    pub(super) fn discovered_project(&self, found: PathBuf) {
        if !self.read(|w| w.projects.contains_key(&found)) {
            self.reload_project(found, true);
        }
    }

    /// The diagnostics of the machine `uri` as it is now, computed in the
    /// request lane without holding the next message back; not published
    /// when a newer version came meanwhile (its own publish follows).
    pub(super) async fn publish_machine(&self, uri: &Uri) {
        let Some(snapshot) = self.machine(uri) else {
            return;
        };
        let version = snapshot.doc.version;
        let Ok(diagnostics) = self
            .blocking("diagnostics", move || {
                handlers::diagnostics::machine(&snapshot)
            })
            .await
        else {
            return;
        };
        if self.read(|w| w.document(uri).map(|d| d.version)) == Some(version) {
            self.client
                .publish_diagnostics(uri.clone(), diagnostics, Some(version))
                .await;
        }
    }

    pub(super) async fn publish_project(&self, path: &Path) {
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
        if let Ok((diagnostics, deployed)) = self
            .blocking("diagnostics", move || {
                handlers::diagnostics::project(&for_uri, &snapshot)
            })
            .await
            && self.read(|w| w.project_publishes.get(path) == Some(&publish))
        {
            self.client
                .publish_diagnostics(uri, diagnostics, version)
                .await;
            // The parameters file's, open or not; a file the project no
            // longer deploys to is cleared.
            let new = deployed.as_ref().map(|(uri, ..)| uri.clone());
            let old = self.write(|w| match &new {
                Some(uri) => w.deployed_published.insert(path.to_owned(), uri.clone()),
                None => w.deployed_published.remove(path),
            });
            if let Some(old) = old.filter(|old| Some(old) != new.as_ref()) {
                self.client.publish_diagnostics(old, Vec::new(), None).await;
            }
            if let Some((uri, diagnostics, version)) = deployed {
                self.client
                    .publish_diagnostics(uri, diagnostics, version)
                    .await;
            }
        }
    }

    /// The project file of the machine `uri`.
    pub(super) fn project_of_machine(&self, uri: &Uri) -> Option<PathBuf> {
        self.machine(uri)?.project.map(|p| p.path.clone())
    }

    /// Asks the client to ask again for what depends on the selection.
    pub(super) async fn refresh(&self) {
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

    /// The text of the project file at `path` changed (opened, edited,
    /// closed): read it again, keeping its traces open.
    pub(super) fn project_edited(&self, path: PathBuf) {
        self.reload_project(path, false);
    }

    /// Everything that depends on the project at `path` changed: its own
    /// diagnostics, and the lenses and hints of its machine (whose
    /// diagnostics depend on the machine's text alone).
    pub(super) async fn project_changed(&self, path: &Path) {
        self.publish_project(path).await;
        // Drift with the deployed parameters shows on the machine too.
        let machine = self.read(|w| {
            let machine = w.projects.get(path)?.machine.clone()?;
            Some(w.document_at(&machine)?.uri.clone())
        });
        if let Some(uri) = machine {
            self.publish_machine(&uri).await;
        }
        self.refresh().await;
    }

    /// A document the server does not analyse was opened, edited or
    /// closed: when it is a project's parameters file, what depends on it.
    pub(super) async fn other_edited(&self, doc: &Document) {
        if let Some(canonical) = &doc.canonical {
            self.deployed_edited(canonical).await;
        }
    }

    /// The parameters file at `canonical` changed in the editor: what
    /// depends on it in the projects that deploy to it.
    async fn deployed_edited(&self, canonical: &Path) {
        let projects: Vec<PathBuf> = self.read(|w| {
            w.projects
                .values()
                .filter(|p| p.deploys_to(canonical))
                .map(|p| p.path.clone())
                .collect()
        });
        for project in projects {
            self.project_changed(&project).await;
        }
    }
}
