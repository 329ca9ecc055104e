//! A rosbag2 recording opened for random access (SPEC §5.1): a folder with
//! `metadata.yaml` and its storage files (split bags included), or one
//! `.mcap` or `.db3` file. [`Recording`] lists the topics and, per topic,
//! where each message is ([`MessageRef`]), from the storage's own indexes:
//! MCAP's chunk and message indexes (the message index records are read,
//! the chunks are not), SQLite's table by timestamp. A message's bytes are
//! read one at a time ([`Recording::data`]); for MCAP that decompresses
//! its chunk, and the last few chunks stay decompressed.
//!
//! The MCAP file format (footer, summary section, chunk decompression and
//! its checks) is [`super::super::mcap`]'s, which `McapTrace` reads with
//! too. An MCAP file without a summary, or whose summary indexes no
//! messages, is scanned once at open instead. Everything read is untrusted: lengths are
//! checked before use and every failure is a [`TraceError`] naming the file
//! and the record or row.
//!
//! A compressed recording (`ros2 bag record --compression-mode`) is read
//! through [`super::compression`]: message by message, or from a cached
//! decompressed copy of each file-compressed storage file.

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use mcap::records::{Record, op};

use super::super::TraceError;
use super::super::mcap_file::{
    Footer, MessageRecord, Source, decompress_chunk, describe, error_at, le_u32, le_u64,
    read_footer, read_summary, records_fit,
};
use super::metadata::Compression;

/// One topic of a recording, over all its storage files.
#[derive(Clone, Debug, PartialEq)]
pub struct Topic {
    pub name: String,
    /// As rosbag2 writes it: `std_msgs/msg/String`.
    pub type_name: String,
    /// The messages' serialization (`cdr` for every ROS 2 recording).
    pub serialization: String,
    /// The definition the recording carries: its encoding (`ros2msg`,
    /// `ros2idl`) and text. `None` for `.db3` files older than Iron.
    /// Shared: many topics may have one type.
    pub definition: Option<Arc<(String, String)>>,
    /// The topic's ids in each storage file (several when a file lists
    /// the topic more than once).
    ids: Vec<Vec<u64>>,
}

/// One topic as `srtr trace info` shows it; times in seconds since the
/// recording's first message.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct TopicSummary {
    pub name: String,
    #[serde(rename = "type")]
    pub type_name: String,
    pub count: usize,
    /// Messages per second between the first and the last.
    pub rate_hz: Option<f64>,
    pub first_s: Option<f64>,
    pub last_s: Option<f64>,
}

/// Where one message is: its log time and its place in a storage file.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MessageRef {
    pub log_time: u64,
    file: u32,
    /// MCAP: the chunk (an index into the file's chunks), or [`NO_CHUNK`]
    /// for a message outside chunks. SQLite: 0.
    chunk: u32,
    /// MCAP: the record's offset in its chunk's records, or in the file.
    /// SQLite: the row id.
    offset: u64,
}

const NO_CHUNK: u32 = u32::MAX;

/// A recording opened for random access.
#[derive(Debug)]
pub struct Recording {
    /// What was opened: the folder or the file.
    path: PathBuf,
    files: Storages,
    /// Each storage file as the recording names it, and the decompressed
    /// copy read instead of a file-compressed one.
    originals: Vec<(PathBuf, Option<PathBuf>)>,
    /// Whether `metadata.yaml` says `compression_mode: message`.
    message_compression: bool,
    /// The last message decompressed.
    decompressed: Vec<u8>,
    topics: Vec<Topic>,
    /// The index of each topic in `topics`, by name.
    by_name: HashMap<String, usize>,
}

#[derive(Debug)]
enum Storage {
    Mcap(Box<McapStorage>),
    Sqlite(Box<super::sqlite::SqliteStorage>),
}

impl Recording {
    /// Opens the recording at `path`: a rosbag2 folder, an `.mcap` or a
    /// `.db3` file (or either file-compressed, `.mcap.zstd`), with
    /// file-compressed storage decompressed into `rosbag2/` of the user's
    /// cache folder ([`super::cache_dir`]).
    pub fn open(path: &Path) -> Result<Recording, TraceError> {
        let cache = super::cache_dir().map(|srtr| srtr.join("rosbag2"));
        Recording::open_with_cache(path, cache.as_deref())
    }

    /// [`Recording::open`], with file-compressed storage files decompressed
    /// into `cache` (`None`: a file-compressed recording is an error).
    pub fn open_with_cache(path: &Path, cache: Option<&Path>) -> Result<Recording, TraceError> {
        let (files, compression) = storage_files(path)?;
        let mut storages = Storages::with_capacity(files.len());
        let mut originals = Vec::with_capacity(files.len());
        for file in &files {
            let compressed =
                compression == Compression::File || super::compression::inner_name(file).is_some();
            let copy = if compressed {
                Some(super::compression::decompressed(file, cache)?)
            } else {
                None
            };
            let name = match &copy {
                Some(_) => super::compression::inner_name(file).map(PathBuf::from),
                None => None,
            };
            let storage = open_storage(
                copy.as_deref().unwrap_or(file),
                name.as_deref().unwrap_or(file),
            )
            .map_err(|error| match &copy {
                // The copy is srtr's; the user knows the file they named.
                Some(copy) => error_at(
                    file,
                    format!(
                        "in its decompressed copy {}: {}",
                        copy.display(),
                        error.message
                    ),
                ),
                None => error,
            })?;
            storages.push(storage);
            originals.push((file.clone(), copy));
            // Opened one after another, never more than a few at once.
            let last = storages.len() - 1;
            storages.used(last);
        }
        let mut topics: Vec<Topic> = Vec::new();
        let mut by_name: HashMap<String, usize> = HashMap::new();
        for (index, storage) in storages.list.iter().enumerate() {
            for found in storage.topics() {
                let position = *by_name.entry(found.name.clone()).or_insert_with(|| {
                    topics.push(Topic {
                        name: found.name.clone(),
                        type_name: found.type_name.clone(),
                        serialization: found.serialization.clone(),
                        definition: None,
                        ids: vec![Vec::new(); storages.len()],
                    });
                    topics.len() - 1
                });
                let topic = &mut topics[position];
                // One topic may be listed more than once (two rows of the
                // `topics` table, two MCAP channels): its messages are
                // merged when the types agree.
                if topic.type_name != found.type_name {
                    let first = topic
                        .ids
                        .iter()
                        .position(|ids| !ids.is_empty())
                        .unwrap_or(0);
                    let there = if first == index {
                        "here too".to_owned()
                    } else {
                        format!("in {}", files[first].display())
                    };
                    return Err(error_at(
                        &files[index],
                        format!(
                            "topic `{}` is listed with type `{}` here but `{}` {there}; \
                             expected one type per topic",
                            found.name, found.type_name, topic.type_name
                        ),
                    ));
                }
                topic.ids[index].push(found.id);
                if topic.definition.is_none() {
                    topic.definition = found.definition.clone();
                }
            }
        }
        Ok(Recording {
            path: path.to_owned(),
            files: storages,
            originals,
            message_compression: compression == Compression::Message,
            decompressed: Vec::new(),
            topics,
            by_name,
        })
    }

    /// The folder or file that was opened.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The storage files, in order, as the recording names them.
    pub fn file_paths(&self) -> Vec<&Path> {
        self.originals
            .iter()
            .map(|(file, _)| file.as_path())
            .collect()
    }

    /// Each file-compressed storage file and the decompressed copy in the
    /// cache that is read instead.
    pub fn decompressed_copies(&self) -> Vec<(&Path, &Path)> {
        self.originals
            .iter()
            .filter_map(|(file, copy)| Some((file.as_path(), copy.as_deref()?)))
            .collect()
    }

    pub fn topics(&self) -> &[Topic] {
        &self.topics
    }

    /// The index of the topic called `name`.
    pub fn topic(&self, name: &str) -> Option<usize> {
        self.by_name.get(name).copied()
    }

    /// The log time of the recording's first message, of any topic (`None`
    /// when it has none): what "seconds since the start" counts from.
    pub fn start_time(&mut self) -> Result<Option<u64>, TraceError> {
        let mut first: Option<u64> = None;
        for index in 0..self.files.list.len() {
            let Some(storage) = self.files.get(index) else {
                continue;
            };
            if let Some(time) = storage.start_time()? {
                first = Some(first.map_or(time, |f| f.min(time)));
            }
        }
        Ok(first)
    }

    /// Where each message of topic `topic` is, in order of log time (file
    /// order among equal times), from the indexes.
    pub fn messages(&mut self, topic: usize) -> Result<Vec<MessageRef>, TraceError> {
        let Some(ids) = self.topics.get(topic).map(|t| t.ids.clone()) else {
            return Ok(Vec::new());
        };
        let mut all = Vec::new();
        for (file, ids) in ids.into_iter().enumerate() {
            let file = u32::try_from(file).unwrap_or(u32::MAX);
            for id in ids {
                if let Some(storage) = self.files.get(file as usize) {
                    storage.messages(id, file, &mut all)?;
                }
            }
        }
        // Stable: a file's messages of equal time stay in file order.
        all.sort_by_key(|m| (m.log_time, m.file));
        Ok(all)
    }

    /// The serialized bytes of message `message` of topic `topic` (its
    /// name, for errors), decompressed when the recording is
    /// message-compressed (or, without `metadata.yaml`, when the data is a
    /// zstd frame: no CDR message starts as one does).
    pub fn data(&mut self, topic: &str, message: &MessageRef) -> Result<&[u8], TraceError> {
        let Some(storage) = self.files.get(message.file as usize) else {
            return Err(error_at(&self.path, "internal error: no such storage file"));
        };
        let data = storage.data(message)?;
        if !self.message_compression && !super::compression::is_zstd(data) {
            return Ok(data);
        }
        let path = match self.originals.get(message.file as usize) {
            Some((file, _)) => file.as_path(),
            None => &self.path,
        };
        let place = || {
            format!(
                "topic `{topic}`, the message at log time {}",
                message.log_time
            )
        };
        if !super::compression::is_zstd(data) {
            return Err(error_at(
                path,
                format!(
                    "{}: its data is not a zstd frame, but `metadata.yaml` says \
                     `compression_mode: message`",
                    place()
                ),
            ));
        }
        super::compression::decompress_message(
            data,
            super::compression::MESSAGE_CAP,
            &mut self.decompressed,
        )
        .map_err(|m| error_at(path, format!("{}: {m}", place())))?;
        Ok(&self.decompressed)
    }

    /// What `srtr trace info` shows of each topic, in the order the
    /// recording lists them: each topic's count, first and last log time
    /// (from MCAP's message indexes; from one pass over a `.db3`'s
    /// `messages` table for all its topics).
    pub fn summaries(&mut self) -> Result<Vec<TopicSummary>, TraceError> {
        let start = self.start_time()?.unwrap_or(0);
        let since = |time: u64| time.saturating_sub(start) as f64 / 1e9;
        let mut summaries = Vec::with_capacity(self.topics.len());
        for topic in &self.topics {
            let mut count = 0usize;
            let mut range: Option<(u64, u64)> = None;
            for (file, ids) in topic.ids.iter().enumerate() {
                for &id in ids {
                    let file_number = u32::try_from(file).unwrap_or(u32::MAX);
                    let Some(storage) = self.files.get(file) else {
                        continue;
                    };
                    if let Some((n, first, last)) = storage.stats(id, file_number)? {
                        count += n;
                        range =
                            Some(range.map_or((first, last), |(a, b)| (a.min(first), b.max(last))));
                    }
                }
            }
            let first = range.map(|r| since(r.0));
            let last = range.map(|r| since(r.1));
            let rate = match (first, last) {
                (Some(first), Some(last)) if count > 1 && last > first => {
                    Some((count - 1) as f64 / (last - first))
                }
                _ => None,
            };
            summaries.push(TopicSummary {
                name: topic.name.clone(),
                type_name: topic.type_name.clone(),
                count,
                rate_hz: rate,
                first_s: first,
                last_s: last,
            });
        }
        Ok(summaries)
    }

    /// Whether `path` is a ROS 2 recording rather than a trace of srtr's
    /// own: a folder, a `.db3`, or an MCAP file of `cdr` messages.
    pub fn is_recording(path: &Path) -> bool {
        match std::fs::metadata(path) {
            Ok(metadata) if metadata.is_dir() => return true,
            // A symbolic link loop: opening it as a recording says so.
            Err(error) if error.raw_os_error() == Some(libc::ELOOP) => return true,
            _ => {}
        }
        let extension = path
            .extension()
            .map(|e| e.to_string_lossy().to_ascii_lowercase());
        match extension.as_deref() {
            Some("db3") => true,
            Some("mcap") => McapStorage::open(path)
                .is_ok_and(|m| m.channels.values().any(|c| c.message_encoding == "cdr")),
            // A file-compressed storage file: srtr's own traces never are.
            Some("zstd") => super::compression::inner_name(path).is_some_and(|inner| {
                let inner = inner.to_ascii_lowercase();
                inner.ends_with(".mcap") || inner.ends_with(".db3")
            }),
            _ => false,
        }
    }

    /// The storage file of `message` as the recording names it, for errors.
    pub fn file_of(&self, message: &MessageRef) -> &Path {
        self.originals
            .get(message.file as usize)
            .map_or(&self.path, |(file, _)| file.as_path())
    }
}

/// A topic as one storage file lists it.
struct FoundTopic {
    id: u64,
    name: String,
    type_name: String,
    serialization: String,
    definition: Option<Arc<(String, String)>>,
}

/// How many storage files a recording keeps open at once: a split bag of
/// thousands of files is read with a few handles (the least recently used
/// closed, and opened again when read), not one per file.
const OPEN_STORAGES: usize = 64;

/// The storage files of a recording, the most recently used kept open.
#[derive(Debug)]
struct Storages {
    list: Vec<Storage>,
    /// The indexes of the open ones, least recently used first.
    open: std::collections::VecDeque<usize>,
}

impl Storages {
    fn with_capacity(n: usize) -> Storages {
        Storages {
            list: Vec::with_capacity(n),
            open: std::collections::VecDeque::new(),
        }
    }

    fn push(&mut self, storage: Storage) {
        self.list.push(storage);
    }

    fn len(&self) -> usize {
        self.list.len()
    }

    /// Storage `index`, marked as used: it will be open when read, and the
    /// least recently used one beyond [`OPEN_STORAGES`] is closed.
    fn get(&mut self, index: usize) -> Option<&mut Storage> {
        self.used(index);
        self.list.get_mut(index)
    }

    fn used(&mut self, index: usize) {
        if index >= self.list.len() {
            return;
        }
        if let Some(at) = self.open.iter().rposition(|&i| i == index) {
            self.open.remove(at);
        }
        self.open.push_back(index);
        while self.open.len() > OPEN_STORAGES {
            if let Some(oldest) = self.open.pop_front()
                && let Some(storage) = self.list.get_mut(oldest)
            {
                storage.close();
            }
        }
    }
}

impl Storage {
    /// Closes the file; it is opened again when next read.
    fn close(&mut self) {
        match self {
            Storage::Mcap(mcap) => mcap.source.close(),
            Storage::Sqlite(sqlite) => sqlite.close(),
        }
    }

    fn topics(&self) -> Vec<FoundTopic> {
        match self {
            Storage::Mcap(mcap) => mcap.topics(),
            Storage::Sqlite(sqlite) => sqlite
                .topics()
                .iter()
                .map(|t| FoundTopic {
                    id: t.id,
                    name: t.name.clone(),
                    type_name: t.type_name.clone(),
                    serialization: t.serialization.clone(),
                    definition: t.definition.clone(),
                })
                .collect(),
        }
    }

    fn start_time(&mut self) -> Result<Option<u64>, TraceError> {
        match self {
            Storage::Mcap(mcap) => Ok(mcap.start_time()),
            Storage::Sqlite(sqlite) => sqlite.start_time(),
        }
    }

    fn messages(
        &mut self,
        id: u64,
        file: u32,
        out: &mut Vec<MessageRef>,
    ) -> Result<(), TraceError> {
        match self {
            Storage::Mcap(mcap) => mcap.messages(id, file, out),
            Storage::Sqlite(sqlite) => {
                for (row, log_time) in sqlite.messages(id)? {
                    out.push(MessageRef {
                        log_time,
                        file,
                        chunk: 0,
                        offset: row,
                    });
                }
                Ok(())
            }
        }
    }

    fn data(&mut self, message: &MessageRef) -> Result<&[u8], TraceError> {
        match self {
            Storage::Mcap(mcap) => mcap.data(message),
            Storage::Sqlite(sqlite) => sqlite.data(message.offset),
        }
    }

    /// How many messages topic `id` has here, and its first and last log
    /// times; `None` when it has none.
    fn stats(&mut self, id: u64, file: u32) -> Result<Option<(usize, u64, u64)>, TraceError> {
        match self {
            Storage::Mcap(mcap) => {
                let mut messages = Vec::new();
                mcap.messages(id, file, &mut messages)?;
                let first = messages.iter().map(|m| m.log_time).min();
                let last = messages.iter().map(|m| m.log_time).max();
                Ok(first
                    .zip(last)
                    .map(|(first, last)| (messages.len(), first, last)))
            }
            Storage::Sqlite(sqlite) => sqlite.stats(id),
        }
    }
}

/// The storage files of the recording at `path`, in order.
#[allow(
    clippy::disallowed_methods,
    reason = "a recording without metadata.yaml is the storage files its folder lists"
)]
fn storage_files(path: &Path) -> Result<(Vec<PathBuf>, Compression), TraceError> {
    let metadata = std::fs::metadata(path).map_err(|io_error| {
        error_at(
            path,
            format!(
                "cannot read the recording: {}",
                crate::source_file::describe_io_error(&io_error)
            ),
        )
    })?;
    if !metadata.is_dir() {
        return Ok((vec![path.to_owned()], Compression::None));
    }
    let listed = path.join("metadata.yaml");
    if listed.is_file() {
        return listed_files(path, &listed);
    }
    // No metadata (a folder copied without it): the storage files by name,
    // `run_0.mcap` before `run_1.mcap` before `run_10.mcap`.
    let entries = std::fs::read_dir(path)
        .map_err(|io_error| error_at(path, format!("cannot read the recording: {io_error}")))?;
    let mut files: Vec<PathBuf> = entries
        .filter_map(Result::ok)
        .map(|entry| entry.path())
        .filter(|file| {
            let name = file
                .file_name()
                .map(|n| n.to_string_lossy().to_ascii_lowercase())
                .unwrap_or_default();
            file.is_file()
                && [".mcap", ".db3", ".mcap.zstd", ".db3.zstd"]
                    .iter()
                    .any(|suffix| name.ends_with(suffix))
        })
        .collect();
    files.sort_by_key(|file| natural_key(file));
    if files.is_empty() {
        return Err(error_at(
            path,
            "not a rosbag2 recording: the folder has no `metadata.yaml` and no `.mcap` or `.db3` file \
             (nor a file-compressed `.mcap.zstd` or `.db3.zstd`)",
        ));
    }
    // As for listed files: a link may not lead out of the recording.
    let inside = std::fs::canonicalize(path)
        .map_err(|io_error| error_at(path, format!("cannot read the recording: {io_error}")))?;
    for file in &files {
        match std::fs::canonicalize(file) {
            Ok(resolved) if resolved.starts_with(&inside) => {}
            Ok(resolved) => {
                return Err(error_at(
                    file,
                    format!(
                        "it is {} through a symbolic link, outside the recording; expected a storage file inside {}",
                        resolved.display(),
                        path.display()
                    ),
                ));
            }
            Err(io_error) => {
                return Err(error_at(
                    file,
                    format!(
                        "cannot read it: {}",
                        crate::source_file::describe_io_error(&io_error)
                    ),
                ));
            }
        }
    }
    Ok((files, Compression::None))
}

/// The storage files that `metadata.yaml` (at `listed`) lists, each a
/// regular file inside the recording's folder `folder`, none twice, and
/// their compression.
fn listed_files(folder: &Path, listed: &Path) -> Result<(Vec<PathBuf>, Compression), TraceError> {
    let super::metadata::Metadata {
        files: entries,
        compression,
    } = super::metadata::read(listed)?;
    if entries.is_empty() {
        return Err(error_at(
            listed,
            "`relative_file_paths` lists no storage file: the recording is empty",
        ));
    }
    let inside = std::fs::canonicalize(folder)
        .map_err(|io_error| error_at(folder, format!("cannot read the recording: {io_error}")))?;
    let mut files = Vec::with_capacity(entries.len());
    // Each file as resolved, with the line that first listed it.
    let mut seen: std::collections::HashMap<PathBuf, usize> = std::collections::HashMap::new();
    for entry in entries {
        let fail = |what: String| TraceError {
            path: listed.to_owned(),
            line: Some(entry.line),
            message: format!("`relative_file_paths` lists `{}`, {what}", entry.name),
        };
        let name = Path::new(&entry.name);
        if entry.name.is_empty() || name.has_root() {
            return Err(fail(format!(
                "which is not a file name; expected a storage file relative to {}",
                folder.display()
            )));
        }
        if name
            .components()
            .any(|c| matches!(c, std::path::Component::ParentDir))
        {
            return Err(fail(format!(
                "which leaves the recording's folder through `..`; expected a storage file inside {}",
                folder.display()
            )));
        }
        // rosbag2 older than Foxy wrote the paths with the folder in front;
        // newer ones write them relative to it.
        let mut file = folder.join(name);
        if std::fs::symlink_metadata(&file).is_err()
            && let Some(bare) = name.file_name().map(|n| folder.join(n))
            && std::fs::symlink_metadata(&bare).is_ok()
        {
            file = bare;
        }
        // The one reader says what the file is when it is not a regular one
        // (a FIFO, a device, a folder, a symbolic link loop).
        if let Err(io_error) = crate::source_file::open_regular(&file) {
            return Err(fail(if io_error.kind() == std::io::ErrorKind::NotFound {
                format!("which is not in {}", folder.display())
            } else {
                format!(
                    "which cannot be read: {}",
                    crate::source_file::describe_io_error(&io_error)
                )
            }));
        }
        let resolved = std::fs::canonicalize(&file).map_err(|io_error| {
            fail(format!(
                "which cannot be read: {}",
                crate::source_file::describe_io_error(&io_error)
            ))
        })?;
        if !resolved.starts_with(&inside) {
            return Err(fail(format!(
                "which is {} through a symbolic link, outside the recording; expected a storage file inside {}",
                resolved.display(),
                folder.display()
            )));
        }
        if let Some(first) = seen.insert(resolved, entry.line) {
            return Err(fail(format!(
                "which line {first} lists already; expected each storage file once"
            )));
        }
        files.push(file);
    }
    Ok((files, compression))
}

/// A file name as text with its last run of digits as a number, for
/// ordering split bags.
fn natural_key(file: &Path) -> (String, u64) {
    let name = super::compression::inner_name(file).map_or_else(|| file.to_owned(), PathBuf::from);
    let stem = name
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let digits = stem.len() - stem.trim_end_matches(|c: char| c.is_ascii_digit()).len();
    let (prefix, number) = stem.split_at(stem.len() - digits);
    (prefix.to_owned(), number.parse().unwrap_or(0))
}

/// Opens the storage file at `file`, whose kind is `name`'s extension
/// (`name` is `file` but for a decompressed copy, which is named as the
/// file it was decompressed from, without `.zstd`).
fn open_storage(file: &Path, name: &Path) -> Result<Storage, TraceError> {
    let extension = name
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase());
    match extension.as_deref() {
        Some("mcap") => McapStorage::open(file).map(|m| Storage::Mcap(Box::new(m))),
        Some("db3") => {
            super::sqlite::SqliteStorage::open(file).map(|s| Storage::Sqlite(Box::new(s)))
        }
        _ => Err(error_at(
            file,
            "not a rosbag2 storage file: expected a `.mcap` or `.db3` file (or one \
             file-compressed, `.mcap.zstd` or `.db3.zstd`), or a rosbag2 folder",
        )),
    }
}

/// An MCAP storage file of a recording.
struct McapStorage {
    source: Source,
    schemas: BTreeMap<u16, SchemaRecord>,
    channels: BTreeMap<u16, ChannelRecord>,
    /// In file order.
    chunks: Vec<ChunkPlace>,
    /// The smallest log time of any message, from the statistics or the
    /// chunk indexes.
    start_time: Option<u64>,
    /// When the file has no usable indexes: every message found by one
    /// scan at open, by channel.
    scanned: Option<Scanned>,
    /// The last chunks read, decompressed, most recent last.
    cache: Vec<(u32, Vec<u8>)>,
    /// The bytes of the last message read from outside any chunk.
    loose: Vec<u8>,
}

impl std::fmt::Debug for McapStorage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("McapStorage")
            .field("path", &self.source.path)
            .field("channels", &self.channels.len())
            .field("chunks", &self.chunks.len())
            .finish_non_exhaustive()
    }
}

#[derive(Clone, Debug)]
struct SchemaRecord {
    name: String,
    /// Its encoding and text, shared by the topics of its channels.
    definition: Arc<(String, String)>,
}

impl SchemaRecord {
    fn new(name: String, encoding: String, data: &[u8]) -> SchemaRecord {
        SchemaRecord {
            name,
            definition: Arc::new((encoding, String::from_utf8_lossy(data).into_owned())),
        }
    }
}

#[derive(Clone, Debug)]
struct ChannelRecord {
    topic: String,
    schema_id: u16,
    message_encoding: String,
}

/// Messages found by a scan, by channel: log time, chunk, offset.
type Scanned = BTreeMap<u16, Vec<(u64, u32, u64)>>;

/// A chunk: where its record is and where its message indexes are.
#[derive(Clone, Debug)]
struct ChunkPlace {
    /// The chunk record's offset (its opcode).
    offset: u64,
    length: u64,
    /// The message index records of each channel, by file offset.
    message_indexes: BTreeMap<u16, u64>,
    message_index_end: u64,
}

/// How many decompressed chunks stay in memory: an element's fields are
/// in the chunk of its tick or in one of the few before it.
const CACHED_CHUNKS: usize = 4;

impl McapStorage {
    fn open(path: &Path) -> Result<McapStorage, TraceError> {
        let mut source = Source::open(path)?;
        let footer = read_footer(&mut source)?;
        let mut storage = McapStorage {
            source,
            schemas: BTreeMap::new(),
            channels: BTreeMap::new(),
            chunks: Vec::new(),
            start_time: None,
            scanned: None,
            cache: Vec::new(),
            loose: Vec::new(),
        };
        let indexed = storage.read_summary(&footer)?;
        if !indexed {
            storage.scan()?;
        }
        Ok(storage)
    }

    /// Takes what the summary section says (read by the MCAP layer);
    /// whether it indexes the messages (chunk indexes with message
    /// indexes, or no messages at all).
    fn read_summary(&mut self, footer: &Footer) -> Result<bool, TraceError> {
        let Some(summary) = read_summary(&mut self.source, footer)? else {
            return Ok(false);
        };
        for (id, schema) in summary.schemas {
            self.schemas.insert(
                id,
                SchemaRecord::new(schema.name, schema.encoding, &schema.data),
            );
        }
        for (id, channel) in summary.channels {
            self.channels.insert(
                id,
                ChannelRecord {
                    topic: channel.topic,
                    schema_id: channel.schema_id,
                    message_encoding: channel.message_encoding,
                },
            );
        }
        let place = format!("corrupt summary section (at byte {})", footer.summary_start);
        for index in &summary.chunk_indexes {
            let message_index_end = index
                .chunk_start_offset
                .saturating_add(index.chunk_length)
                .saturating_add(index.message_index_length);
            if message_index_end > self.source.len {
                return Err(self.source.error(format!(
                    "{place}: a chunk index points past the end of the file (byte {message_index_end})"
                )));
            }
            self.start_time = Some(self.start_time.map_or(index.message_start_time, |t| {
                t.min(index.message_start_time)
            }));
            self.chunks.push(ChunkPlace {
                offset: index.chunk_start_offset,
                length: index.chunk_length,
                message_indexes: index.message_index_offsets.clone(),
                message_index_end,
            });
        }
        let statistics_messages = summary.statistics.map(|statistics| {
            if statistics.message_count > 0 {
                self.start_time = Some(statistics.message_start_time);
            }
            statistics.message_count
        });
        let indexed = !self.chunks.is_empty()
            && self
                .chunks
                .iter()
                .all(|chunk| !chunk.message_indexes.is_empty());
        Ok(indexed || statistics_messages == Some(0))
    }

    fn topics(&self) -> Vec<FoundTopic> {
        self.channels
            .iter()
            .map(|(&id, channel)| {
                let schema = self.schemas.get(&channel.schema_id);
                FoundTopic {
                    id: u64::from(id),
                    name: channel.topic.clone(),
                    type_name: schema.map(|s| s.name.clone()).unwrap_or_default(),
                    serialization: channel.message_encoding.clone(),
                    definition: schema
                        .filter(|s| !s.definition.1.trim().is_empty())
                        .map(|s| s.definition.clone()),
                }
            })
            .collect()
    }

    fn start_time(&self) -> Option<u64> {
        match &self.scanned {
            Some(scanned) => scanned
                .values()
                .filter_map(|m| m.first())
                .map(|m| m.0)
                .min(),
            None => self.start_time,
        }
    }

    fn messages(
        &mut self,
        id: u64,
        file: u32,
        out: &mut Vec<MessageRef>,
    ) -> Result<(), TraceError> {
        let Ok(channel) = u16::try_from(id) else {
            return Ok(());
        };
        if let Some(scanned) = &self.scanned {
            out.extend(scanned.get(&channel).into_iter().flatten().map(
                |&(log_time, chunk, offset)| MessageRef {
                    log_time,
                    file,
                    chunk,
                    offset,
                },
            ));
            return Ok(());
        }
        let mut bytes = Vec::new();
        for (number, chunk) in self.chunks.iter().enumerate() {
            let Some(&at) = chunk.message_indexes.get(&channel) else {
                continue;
            };
            let place = || format!("the message index of channel {channel} at byte {at}");
            if at < chunk.offset || at.saturating_add(9) > chunk.message_index_end {
                return Err(self
                    .source
                    .error(format!("{}: outside its chunk's indexes", place())));
            }
            let mut head = [0u8; 9];
            self.source.read_at(at, &mut head)?;
            let length = le_u64(&head, 1).unwrap_or(0);
            if head[0] != op::MESSAGE_INDEX
                || at.saturating_add(9).saturating_add(length) > chunk.message_index_end
            {
                return Err(self
                    .source
                    .error(format!("{}: not a message index record", place())));
            }
            bytes.resize(length as usize, 0);
            self.source.read_at(at + 9, &mut bytes)?;
            // Channel id (2), then the entries' length in bytes (4), then
            // entries of log time (8) and offset (8).
            let entries = le_u32(&bytes, 2).map_or(0, |n| n as usize);
            if !entries.is_multiple_of(16) || 6 + entries > bytes.len() {
                return Err(self
                    .source
                    .error(format!("{}: its entries do not fit it", place())));
            }
            let chunk_number = u32::try_from(number).unwrap_or(NO_CHUNK - 1);
            for entry in bytes[6..6 + entries].chunks_exact(16) {
                out.push(MessageRef {
                    log_time: le_u64(entry, 0).unwrap_or(0),
                    file,
                    chunk: chunk_number,
                    offset: le_u64(entry, 8).unwrap_or(0),
                });
            }
        }
        Ok(())
    }

    fn data(&mut self, message: &MessageRef) -> Result<&[u8], TraceError> {
        let place = |source: &Source| {
            format!(
                "{}: the message at log time {} ",
                source.path.display(),
                message.log_time
            )
        };
        let record: &[u8] = if message.chunk == NO_CHUNK {
            let mut head = [0u8; 9];
            self.source.read_at(message.offset, &mut head)?;
            let length = le_u64(&head, 1).unwrap_or(0);
            if head[0] != op::MESSAGE || length > self.source.len {
                return Err(self.source.error(format!(
                    "{}is not a message record (byte {})",
                    place(&self.source),
                    message.offset
                )));
            }
            self.loose.resize(9 + length as usize, 0);
            self.source.read_at(message.offset, &mut self.loose)?;
            &self.loose
        } else {
            self.load(message.chunk)?;
            let records = self.cache.last().map_or(&[][..], |(_, records)| records);
            let start = usize::try_from(message.offset).unwrap_or(usize::MAX);
            match records.get(start..) {
                Some(record) => record,
                None => {
                    return Err(error_at(
                        &self.source.path,
                        format!(
                            "corrupt message index: offset {} is past the end of its chunk",
                            message.offset
                        ),
                    ));
                }
            }
        };
        let length = le_u64(record, 1).and_then(|n| usize::try_from(n).ok());
        let body = length.and_then(|n| record.get(9..9usize.checked_add(n)?));
        match (record.first(), body.and_then(MessageRecord::parse)) {
            (Some(&op::MESSAGE), Some(parsed)) => Ok(parsed.data),
            _ => Err(error_at(
                &self.source.path,
                format!(
                    "corrupt message index: no message record at offset {} of chunk {} (log time {})",
                    message.offset, message.chunk, message.log_time
                ),
            )),
        }
    }

    /// Puts chunk `number`'s records, decompressed, last in the cache.
    fn load(&mut self, number: u32) -> Result<(), TraceError> {
        if let Some(at) = self.cache.iter().position(|(n, _)| *n == number) {
            let entry = self.cache.remove(at);
            self.cache.push(entry);
        } else {
            let Some(place) = self.chunks.get(number as usize).cloned() else {
                return Err(self.source.error("internal error: no such chunk"));
            };
            let records = self.read_chunk(place.offset, place.length)?;
            if self.cache.len() == CACHED_CHUNKS {
                self.cache.remove(0);
            }
            self.cache.push((number, records));
        }
        Ok(())
    }

    /// The chunk record at `offset` (`length` bytes of body), decompressed
    /// and checked against its CRC.
    fn read_chunk(&mut self, offset: u64, length: u64) -> Result<Vec<u8>, TraceError> {
        let place = format!("chunk at byte {offset}");
        let size = usize::try_from(length)
            .ok()
            .filter(|&n| n <= self.source.record_limit())
            .ok_or_else(|| self.source.error(format!("{place} is too large to read")))?;
        let mut record = vec![0; size];
        self.source.read_at(offset, &mut record)?;
        if record.first() != Some(&op::CHUNK) {
            return Err(self.source.error(format!("{place}: not a chunk record")));
        }
        decompress_chunk(record.get(9..).unwrap_or(&[]), self.source.record_limit())
            .map_err(|m| self.source.error(format!("{place}: {m}")))
    }

    /// Reads the whole file once for its schemas, channels and messages:
    /// for a file whose summary is missing or indexes nothing.
    fn scan(&mut self) -> Result<(), TraceError> {
        let mut scanned: Scanned = BTreeMap::new();
        let mut at = mcap::MAGIC.len() as u64;
        let end = self.source.len;
        let mut head = [0u8; 9];
        let mut body = Vec::new();
        while at + 9 <= end {
            self.source.read_at(at, &mut head)?;
            let opcode = head[0];
            let length = le_u64(&head, 1).unwrap_or(u64::MAX);
            let body_at = at + 9;
            if length > end - body_at {
                return Err(self.source.error(format!(
                    "truncated: the record at byte {at} claims {length} bytes, more than the file has \
                     (was the recording cut short? `ros2 bag reindex` rebuilds a damaged bag)"
                )));
            }
            match opcode {
                op::FOOTER | op::DATA_END => break,
                op::SCHEMA | op::CHANNEL | op::MESSAGE | op::CHUNK => {
                    if length as usize > self.source.record_limit() {
                        return Err(self
                            .source
                            .error(format!("the record at byte {at} is too large to read")));
                    }
                    body.resize(length as usize, 0);
                    self.source.read_at(body_at, &mut body)?;
                    if opcode == op::CHUNK {
                        let number = u32::try_from(self.chunks.len()).unwrap_or(NO_CHUNK - 1);
                        self.chunks.push(ChunkPlace {
                            offset: at,
                            length: 9 + length,
                            message_indexes: BTreeMap::new(),
                            message_index_end: 0,
                        });
                        let records = decompress_chunk(&body, self.source.record_limit())
                            .map_err(|m| self.source.error(format!("chunk at byte {at}: {m}")))?;
                        self.visit_records(&records, number, 0, &mut scanned)
                            .map_err(|m| self.source.error(format!("chunk at byte {at}: {m}")))?;
                    } else {
                        let mut record = Vec::with_capacity(9 + body.len());
                        record.extend_from_slice(&head);
                        record.extend_from_slice(&body);
                        self.visit_records(&record, NO_CHUNK, at, &mut scanned)
                            .map_err(|m| self.source.error(format!("record at byte {at}: {m}")))?;
                    }
                }
                _ => {}
            }
            at = body_at + length;
        }
        self.scanned = Some(scanned);
        Ok(())
    }

    /// Takes the schemas, channels and messages of a run of records;
    /// `base` is added to each message's offset.
    fn visit_records(
        &mut self,
        records: &[u8],
        chunk: u32,
        base: u64,
        scanned: &mut Scanned,
    ) -> Result<(), String> {
        records_fit(records)?;
        let mut offset = 0usize;
        while offset + 9 <= records.len() {
            let opcode = records[offset];
            let length = le_u64(records, offset + 1).unwrap_or(0) as usize;
            let body = &records[offset + 9..offset + 9 + length];
            match opcode {
                op::MESSAGE => {
                    let message =
                        MessageRecord::parse(body).ok_or("a message record is too short")?;
                    scanned.entry(message.channel_id).or_default().push((
                        message.log_time,
                        chunk,
                        base + offset as u64,
                    ));
                }
                op::SCHEMA | op::CHANNEL => match mcap::parse_record(opcode, body) {
                    Ok(Record::Schema { header, data }) => {
                        self.schemas.insert(
                            header.id,
                            SchemaRecord::new(header.name, header.encoding, &data),
                        );
                    }
                    Ok(Record::Channel(channel)) => {
                        self.channels.insert(
                            channel.id,
                            ChannelRecord {
                                topic: channel.topic,
                                schema_id: channel.schema_id,
                                message_encoding: channel.message_encoding,
                            },
                        );
                    }
                    Ok(_) => {}
                    Err(e) => return Err(describe(&e)),
                },
                _ => {}
            }
            offset += 9 + length;
        }
        Ok(())
    }
}
