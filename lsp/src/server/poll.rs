//! Files changed on disk, for clients that cannot watch them. Neovim 0.7
//! has no file watching and 0.11 says so on Linux (`didChangeWatchedFiles`
//! without `dynamicRegistration`); then a repair saved to a ROS 2
//! parameters file that no srtr buffer shows, a trace recorded again or a
//! project file edited elsewhere would go unseen until a restart. So the
//! server looks at the files its projects read, once a second (a few
//! `stat`s, off the lock), and handles what changed as it handles the
//! client's `workspace/didChangeWatchedFiles`.

use std::collections::HashMap;
use std::path::PathBuf;
use std::time::{Duration, SystemTime};

use tower_lsp_server::LanguageServer;
use tower_lsp_server::ls_types::{DidChangeWatchedFilesParams, FileChangeType, FileEvent, Uri};

use super::Server;

/// How often the files are looked at.
const EVERY: Duration = Duration::from_secs(1);

/// What a change of a file changes: its time and length (`None`: gone).
type Stamp = Option<(SystemTime, u64)>;

fn stamp(path: &std::path::Path) -> Stamp {
    let meta = std::fs::metadata(path).ok()?;
    Some((meta.modified().ok()?, meta.len()))
}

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
                // Each file with when its project read it.
                let mut files: Vec<(PathBuf, SystemTime)> = server.read(|w| {
                    w.projects
                        .values()
                        .flat_map(|p| p.files().map(|f| (f.to_path_buf(), p.read_at)))
                        .collect()
                });
                files.sort();
                files.dedup_by(|a, b| a.0 == b.0);
                let Ok(stamps) = tokio::task::spawn_blocking(move || {
                    files
                        .into_iter()
                        .map(|(p, read_at)| {
                            let s = stamp(&p);
                            (p, read_at, s)
                        })
                        .collect::<Vec<_>>()
                })
                .await
                else {
                    continue;
                };
                let mut changes = Vec::new();
                for (path, read_at, now) in stamps {
                    let typ = match (seen.insert(path.clone(), now), now) {
                        (Some(before), _) if before == now => continue,
                        (Some(_), None) => FileChangeType::DELETED,
                        (None, None) => continue,
                        (Some(None), Some(_)) => FileChangeType::CREATED,
                        (Some(Some(_)), Some(_)) => FileChangeType::CHANGED,
                        // First seen: changed if written since its project
                        // read it.
                        (None, Some((modified, _))) if modified > read_at => {
                            FileChangeType::CHANGED
                        }
                        (None, Some(_)) => continue,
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
