//! Files changed on disk, for clients that cannot watch them. Neovim 0.7
//! has no file watching and 0.11 says so on Linux (`didChangeWatchedFiles`
//! without `dynamicRegistration`); then a repair saved to a ROS 2
//! parameters file that no srtr buffer shows, a trace recorded again or a
//! project file edited elsewhere would go unseen until a restart. So the
//! server looks at the files its projects read, once a second (a few
//! `stat`s, off the lock), and handles what changed since its project read
//! it (`ProjectEntry::stamps`) as it handles the client's
//! `workspace/didChangeWatchedFiles`.

use std::collections::HashMap;
use std::path::PathBuf;
use std::time::Duration;

use tower_lsp_server::LanguageServer;
use tower_lsp_server::ls_types::{DidChangeWatchedFilesParams, FileChangeType, FileEvent, Uri};

use super::Server;
use crate::world::{Stamp, stamp};

/// How often the files are looked at.
const EVERY: Duration = Duration::from_secs(1);

impl Server {
    /// Starts looking at the projects' files, until the server shuts down.
    pub(super) fn poll_files(&self) {
        let server = self.clone();
        tokio::spawn(async move {
            let mut seen: HashMap<PathBuf, Stamp> = HashMap::new();
            let mut tick = tokio::time::interval(EVERY);
            loop {
                tick.tick().await;
                if server.read(|w| w.shutting_down) {
                    return;
                }
                // Each file with its stamp when its project read it.
                let mut files: Vec<(PathBuf, Stamp)> = server.read(|w| {
                    w.projects
                        .values()
                        .flat_map(|p| p.stamps.iter().cloned())
                        .collect()
                });
                files.sort_by(|a, b| a.0.cmp(&b.0));
                files.dedup_by(|a, b| a.0 == b.0);
                let Ok(stamps) = tokio::task::spawn_blocking(move || {
                    files
                        .into_iter()
                        .map(|(p, read)| {
                            let now = stamp(&p);
                            (p, read, now)
                        })
                        .collect::<Vec<_>>()
                })
                .await
                else {
                    continue;
                };
                let mut changes = Vec::new();
                for (path, read, now) in stamps {
                    // First seen: compared with the stamp its project read.
                    let before = seen.insert(path.clone(), now).unwrap_or(read);
                    let typ = match (before, now) {
                        _ if before == now => continue,
                        (_, None) => FileChangeType::DELETED,
                        (None, Some(_)) => FileChangeType::CREATED,
                        (Some(_), Some(_)) => FileChangeType::CHANGED,
                    };
                    if let Some(uri) = Uri::from_file_path(&path) {
                        changes.push(FileEvent { uri, typ });
                    }
                }
                if !changes.is_empty() {
                    server
                        .did_change_watched_files(DidChangeWatchedFilesParams { changes })
                        .await;
                }
            }
        });
    }
}
