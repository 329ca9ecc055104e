//! rosbag2's SQLite3 storage (`.db3`, Humble's default): the `topics`
//! table, the `messages` table found by topic and timestamp through
//! rosbag2's own index (`timestamp_idx`) and by row id, and the
//! `message_definitions` table that Iron and newer write.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use rusqlite::limits::Limit;
use rusqlite::{Connection, OpenFlags, params};

use super::super::TraceError;
use super::super::mcap_file::error_at;

/// The largest value (a message's data, a definition's text) read from a
/// `.db3`: 256 MiB, as SQLite's length limit.
const VALUE_CAP: i32 = 256 << 20;

/// The `file:` URI that opens `path` immutable, its bytes percent-encoded
/// where a URI would read them otherwise (`?`, `#`, `%`, spaces, …).
fn immutable_uri(path: &Path) -> String {
    use std::os::unix::ffi::OsStrExt;
    let mut uri = String::from("file:");
    for &byte in path.as_os_str().as_bytes() {
        if byte.is_ascii_alphanumeric() || b"/._-~".contains(&byte) {
            uri.push(char::from(byte));
        } else {
            uri.push_str(&format!("%{byte:02X}"));
        }
    }
    uri.push_str("?immutable=1");
    uri
}

/// Whether `error` is SQLite's "string or blob too big" (the length limit).
fn too_big(error: &rusqlite::Error) -> bool {
    error.sqlite_error_code() == Some(rusqlite::ErrorCode::TooBig)
}

/// A topic as the `topics` table lists it.
#[derive(Clone, Debug)]
pub(super) struct SqliteTopic {
    pub(super) id: u64,
    pub(super) name: String,
    pub(super) type_name: String,
    pub(super) serialization: String,
    pub(super) definition: Option<Arc<(String, String)>>,
}

/// An open `.db3` file, read only.
pub(super) struct SqliteStorage {
    path: PathBuf,
    /// `None` once closed ([`SqliteStorage::close`]): opened again at the
    /// next read, so that a recording of many files holds few open.
    connection: Option<Connection>,
    topics: Vec<SqliteTopic>,
    /// The bytes of the last message read.
    data: Vec<u8>,
    /// Per topic id: how many messages, the first and the last timestamp;
    /// read at the first [`SqliteStorage::stats`], all topics at once.
    stats: Option<HashMap<u64, (usize, u64, u64)>>,
}

impl std::fmt::Debug for SqliteStorage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SqliteStorage")
            .field("path", &self.path)
            .field("topics", &self.topics.len())
            .finish_non_exhaustive()
    }
}

/// Refuses a database whose last writes are not in its file: a
/// write-ahead log with frames (`run.db3-wal`: the recorder is still
/// running, or stopped without closing the bag) or a rollback journal
/// (`run.db3-journal`: a transaction was cut off, and the file may hold
/// part of it). An immutable open would ignore either and read the file
/// as it stands, silently missing messages or keeping rolled-back ones;
/// a read-only open cannot replay or roll them back.
/// The first bytes of a rollback journal that holds a transaction.
const JOURNAL_MAGIC: [u8; 8] = [0xd9, 0xd5, 0x05, 0xf9, 0x20, 0xa1, 0x63, 0xd7];

fn refuse_unfinished(path: &Path) -> Result<(), TraceError> {
    for (suffix, what, fix) in [
        (
            "-wal",
            "its write-ahead log NAME holds messages not yet in the database (the recorder is \
             still running, or stopped without closing the bag)",
            "let the recording finish, or fold the log in once with \
             `sqlite3 FILE 'PRAGMA wal_checkpoint(TRUNCATE)'`",
        ),
        (
            "-journal",
            "it has a hot journal, NAME: a transaction was cut off and the database may hold \
             part of it",
            "roll it back once by opening the bag with a writer, e.g. \
             `sqlite3 FILE 'PRAGMA integrity_check'`",
        ),
    ] {
        let mut beside = path.as_os_str().to_owned();
        beside.push(suffix);
        let beside = PathBuf::from(beside);
        let present = match crate::source_file::open_regular(&beside) {
            Ok(mut file) => {
                // A journal left by `journal_mode = PERSIST` starts with
                // zeros, an emptied log has no frame: neither is pending.
                let mut head = [0u8; 33];
                let mut read = 0;
                while read < head.len() {
                    match std::io::Read::read(&mut file, &mut head[read..]) {
                        Ok(0) => break,
                        Ok(n) => read += n,
                        Err(error) if error.kind() == std::io::ErrorKind::Interrupted => {}
                        Err(_) => break,
                    }
                }
                match suffix {
                    "-wal" => read > 32 && matches!(head[..4], [0x37, 0x7f, 0x06, 0x82 | 0x83]),
                    _ => read >= 8 && head[..8] == JOURNAL_MAGIC,
                }
            }
            Err(error) => error.kind() != std::io::ErrorKind::NotFound,
        };
        if present {
            let name = beside.file_name().map_or_else(
                || beside.display().to_string(),
                |n| n.to_string_lossy().into_owned(),
            );
            let file = path.file_name().map_or_else(
                || path.display().to_string(),
                |n| n.to_string_lossy().into_owned(),
            );
            return Err(error_at(
                path,
                format!(
                    "{}; srtr reads a recording without writing to it, so it cannot take that in: \
                     {}",
                    what.replace("NAME", &format!("`{name}`")),
                    fix.replace("FILE", &file)
                ),
            ));
        }
    }
    Ok(())
}

/// The open connection in `slot`, opened again (as at first, with the
/// same checks) after [`SqliteStorage::close`].
fn live<'c>(slot: &'c mut Option<Connection>, path: &Path) -> Result<&'c Connection, TraceError> {
    if slot.is_none() {
        *slot = Some(connect(path)?);
    }
    slot.as_ref()
        .ok_or_else(|| error_at(path, "cannot read the recording: the database is not open"))
}

/// Opens the database at `path` read only and immutable, with the limits
/// an untrusted schema needs; again after [`SqliteStorage::close`].
#[allow(
    clippy::disallowed_methods,
    reason = "SQLite opens the database itself, after open_regular has refused what is not a regular file"
)]
fn connect(path: &Path) -> Result<Connection, TraceError> {
    let fail = |what: &str, e: rusqlite::Error| error_at(path, format!("{what}: {e}"));
    let mut head = [0u8; 16];
    // The one reader that refuses a FIFO or a device, before SQLite
    // opens the path on its own (and would block on a FIFO).
    let read = crate::source_file::open_regular(path)
        .and_then(|mut file| std::io::Read::read(&mut file, &mut head))
        .map_err(|io_error| error_at(path, format!("cannot read the recording: {io_error}")))?;
    if read < 16 || &head != b"SQLite format 3\0" {
        return Err(error_at(
            path,
            "not a SQLite3 database: a `.db3` recording starts with `SQLite format 3`",
        ));
    }
    refuse_unfinished(path)?;
    // Immutable: SQLite then writes nothing beside the recording (no
    // `-shm` for a WAL database) and ignores a hot journal instead of
    // asking to roll it back, which a read-only open cannot.
    let connection = Connection::open_with_flags(
        immutable_uri(path),
        OpenFlags::SQLITE_OPEN_READ_ONLY
            | OpenFlags::SQLITE_OPEN_URI
            | OpenFlags::SQLITE_OPEN_NO_MUTEX,
    )
    .map_err(|e| fail("cannot open the database", e))?;
    // The schema is the recording's, so untrusted: no functions with
    // side effects in its views or generated columns, and no value
    // (a `data` column of `zeroblob(900000000)`) past the cap.
    connection
        .pragma_update(None, "trusted_schema", "OFF")
        .map_err(|e| fail("cannot open the database", e))?;
    connection
        .set_limit(Limit::SQLITE_LIMIT_LENGTH, VALUE_CAP)
        .map_err(|e| fail("cannot open the database", e))?;
    Ok(connection)
}

impl SqliteStorage {
    pub(super) fn open(path: &Path) -> Result<SqliteStorage, TraceError> {
        let fail = |what: &str, e: rusqlite::Error| error_at(path, format!("{what}: {e}"));
        let connection = connect(path)?;
        let tables: Vec<String> = connection
            .prepare("SELECT name FROM sqlite_master WHERE type = 'table'")
            .and_then(|mut statement| {
                statement
                    .query_map([], |row| row.get(0))?
                    .collect::<Result<Vec<String>, _>>()
            })
            .map_err(|e| fail("corrupt database", e))?;
        for needed in ["topics", "messages"] {
            if !tables.iter().any(|t| t == needed) {
                return Err(error_at(
                    path,
                    format!("not a rosbag2 recording: the database has no `{needed}` table"),
                ));
            }
        }
        let mut topics: Vec<SqliteTopic> = connection
            .prepare("SELECT id, name, type, serialization_format FROM topics ORDER BY id")
            .and_then(|mut statement| {
                statement
                    .query_map([], |row| {
                        Ok(SqliteTopic {
                            id: row.get::<_, i64>(0)? as u64,
                            name: row.get(1)?,
                            type_name: row.get(2)?,
                            serialization: row.get(3)?,
                            definition: None,
                        })
                    })?
                    .collect::<Result<Vec<_>, _>>()
            })
            .map_err(|e| fail("cannot read the `topics` table", e))?;
        if tables.iter().any(|t| t == "message_definitions") {
            // The table read once, not searched per topic: it has no index
            // by type, and a recording may have tens of thousands of topics.
            // The first row of a type counts, as rosbag2 writes one.
            let mut by_type: HashMap<String, Option<Arc<(String, String)>>> = HashMap::new();
            let mut statement = connection
                .prepare(
                    "SELECT topic_type, encoding, encoded_message_definition \
                     FROM message_definitions ORDER BY rowid",
                )
                .map_err(|e| fail("cannot read the `message_definitions` table", e))?;
            let rows = statement
                .query_map([], |row| {
                    Ok((row.get::<_, String>(0)?, row.get(1)?, row.get(2)?))
                })
                .map_err(|e| fail("cannot read the `message_definitions` table", e))?;
            for row in rows {
                let (type_name, encoding, text): (String, String, String) =
                    row.map_err(|e| fail("cannot read the `message_definitions` table", e))?;
                by_type.entry(type_name).or_insert_with(|| {
                    (!text.trim().is_empty()).then(|| Arc::new((encoding, text)))
                });
            }
            for topic in &mut topics {
                topic.definition = by_type.get(&topic.type_name).cloned().flatten();
            }
        }
        Ok(SqliteStorage {
            path: path.to_owned(),
            connection: Some(connection),
            topics,
            data: Vec::new(),
            stats: None,
        })
    }

    pub(super) fn topics(&self) -> &[SqliteTopic] {
        &self.topics
    }

    /// Closes the database; the next read opens it again.
    pub(super) fn close(&mut self) {
        self.connection = None;
    }

    pub(super) fn start_time(&mut self) -> Result<Option<u64>, TraceError> {
        live(&mut self.connection, &self.path)?
            .query_row("SELECT MIN(timestamp) FROM messages", [], |row| {
                row.get::<_, Option<i64>>(0)
            })
            .map(|time| time.map(|t| t.max(0) as u64))
            .map_err(|e| error_at(&self.path, format!("cannot read the `messages` table: {e}")))
    }

    /// How many messages topic `id` has, and its first and last
    /// timestamps: one pass over the table for every topic (it has no
    /// index by topic), kept.
    pub(super) fn stats(&mut self, id: u64) -> Result<Option<(usize, u64, u64)>, TraceError> {
        if self.stats.is_none() {
            let fail = |e: rusqlite::Error| {
                error_at(&self.path, format!("cannot read the `messages` table: {e}"))
            };
            let mut statement = live(&mut self.connection, &self.path)?
                .prepare(
                    "SELECT topic_id, COUNT(*), MIN(timestamp), MAX(timestamp) \
                     FROM messages GROUP BY topic_id",
                )
                .map_err(fail)?;
            let rows = statement
                .query_map([], |row| {
                    Ok((
                        row.get::<_, i64>(0)? as u64,
                        (
                            row.get::<_, i64>(1)?.max(0) as usize,
                            row.get::<_, i64>(2)?.max(0) as u64,
                            row.get::<_, i64>(3)?.max(0) as u64,
                        ),
                    ))
                })
                .map_err(fail)?;
            let stats = rows.collect::<Result<HashMap<_, _>, _>>().map_err(fail)?;
            self.stats = Some(stats);
        }
        Ok(self
            .stats
            .as_ref()
            .and_then(|stats| stats.get(&id).copied()))
    }

    /// The row id and timestamp of every message of topic `id`, in order
    /// of timestamp.
    pub(super) fn messages(&mut self, id: u64) -> Result<Vec<(u64, u64)>, TraceError> {
        let fail = |e: rusqlite::Error| {
            error_at(&self.path, format!("cannot read the `messages` table: {e}"))
        };
        let mut statement = live(&mut self.connection, &self.path)?
            .prepare(
                "SELECT id, timestamp FROM messages WHERE topic_id = ?1 ORDER BY timestamp, id",
            )
            .map_err(fail)?;
        let rows = statement
            .query_map(params![id as i64], |row| {
                Ok((
                    row.get::<_, i64>(0)? as u64,
                    row.get::<_, i64>(1)?.max(0) as u64,
                ))
            })
            .map_err(fail)?;
        rows.collect::<Result<Vec<_>, _>>().map_err(fail)
    }

    /// The data of the message in row `row`.
    pub(super) fn data(&mut self, row: u64) -> Result<&[u8], TraceError> {
        let path = &self.path;
        let fail = |e: rusqlite::Error| {
            if too_big(&e) {
                return error_at(
                    path,
                    format!(
                        "message row {row} of the `messages` table is larger than the {} MiB srtr reads in one message",
                        VALUE_CAP >> 20
                    ),
                );
            }
            error_at(
                path,
                format!("cannot read message row {row} of the `messages` table: {e}"),
            )
        };
        let data: Vec<u8> = live(&mut self.connection, path)?
            .prepare_cached("SELECT data FROM messages WHERE id = ?1")
            .and_then(|mut statement| statement.query_row(params![row as i64], |r| r.get(0)))
            .map_err(fail)?;
        self.data = data;
        Ok(&self.data)
    }
}
