//! Reading MCAP traces (SPEC §5): one channel of `json` messages with a
//! `jsonschema` schema, each message one trace element.
//!
//! [`read_mcap`] reads a whole trace into a [`Trace`]. [`McapTrace`] finds
//! one timestep without reading the file: it reads the summary at the end of
//! the file and then, per lookup, the one chunk that holds the timestep, and
//! keeps that chunk decompressed for the lookups near it.
//!
//! Finding a chunk by `t` needs each chunk's first `t`, which MCAP's own
//! indexes do not give: they index log times, which are stamps when the
//! recorder kept them. So the index of an [`McapTrace`] comes from, in order:
//! the chunk list that [`super::TraceWriter`] stores in a metadata record
//! ([`super::chunk_list`]), checked against the chunk indexes; else the chunk
//! indexes and message indexes of the summary, decompressing the start of
//! each chunk once, at open, to read its first `t`; else (no summary, or one
//! that does not index the channel) one scan of the whole file at open.
//!
//! Everything read from the file is untrusted. Lengths and offsets are
//! checked before use, chunk and summary CRCs are checked when present, and
//! every failure is a [`TraceError`] naming the message, the chunk or the byte
//! offset; no input makes this module panic. Whether the states and inputs
//! fit a machine is not checked here: the reader knows no machine.

use std::collections::{BTreeMap, BTreeSet};
use std::fmt;
use std::io::{BufReader, Read, Seek, SeekFrom};
use std::ops::ControlFlow;
use std::path::Path;

use mcap::MAGIC;
use mcap::records::{self, ChunkIndex, Record, op};
use mcap::sans_io::{LinearReader, LinearReaderOptions};
use serde::Deserialize;

use super::chunk_list::{CHUNKS_METADATA, ChunkEntry, DEFAULT_TOPIC};
use super::mcap_file::{
    ChannelInfo, MessageRecord, SchemaInfo, Source, SummaryData, block_reader, describe, drive,
    error_at, le_u16, le_u32, le_u64, lengths_fit, read_footer, read_summary, records_fit,
    reopened,
};
use super::sequence::order_problem;
use super::{Trace, TraceElement, TraceError};

/// How a trace was stored, for telling the user what reading it cost.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct McapInfo {
    /// Whether the file has a summary section. Without one, finding a
    /// timestep ([`McapTrace::open`]) means scanning the whole file first.
    pub has_summary: bool,
    /// The number of chunks in the file.
    pub chunks: usize,
    /// The chunks' compression (`zstd`, `lz4`; several are listed
    /// comma-separated), or `None` when no chunk is compressed.
    pub compression: Option<String>,
    /// The number of messages of the trace channel.
    pub messages: u64,
}

/// Reads the whole MCAP trace at `path` from the channel `topic` (default
/// [`DEFAULT_TOPIC`]).
pub fn read_mcap(path: &Path, topic: Option<&str>) -> Result<Trace, TraceError> {
    read_mcap_with_info(path, topic).map(|(trace, _)| trace)
}

/// Like [`read_mcap`], also saying how the file was stored.
///
/// The data section is read once from start to end (chunks that the
/// summary says hold no message of the channel are skipped undecompressed).
/// The summary, when present, is used to check the channel before reading
/// anything else.
pub fn read_mcap_with_info(
    path: &Path,
    topic: Option<&str>,
) -> Result<(Trace, McapInfo), TraceError> {
    let topic = topic.unwrap_or(DEFAULT_TOPIC);
    let mut source = Source::open(path)?;
    let footer = read_footer(&mut source)?;
    let summary = read_summary(&mut source, &footer)?;
    let mut known_channel = None;
    let mut skip = BTreeSet::new();
    if let Some(summary) = &summary
        && !summary.channels.is_empty()
    {
        let channel = select_channel(&summary.channels, &summary.schemas, topic)
            .map_err(|message| source.error(message))?;
        known_channel = Some(channel);
        if has_message_indexes(summary) {
            skip = summary
                .chunk_indexes
                .iter()
                .filter(|chunk| !chunk.message_index_offsets.contains_key(&channel))
                .map(|chunk| chunk.chunk_start_offset)
                .collect();
        }
    }
    let mut elements: Vec<TraceElement> = Vec::new();
    let mut previous: Option<(u64, usize)> = None;
    let streamed = stream_file(
        &mut source,
        topic,
        known_channel,
        &skip,
        &mut |found: Found<'_>| {
            let name = MessageName::new(found.number, Some(found.log_time));
            let element = parse_element(found.data).map_err(|problem| name.error(path, problem))?;
            check_order(path, previous, element.t, name)?;
            previous = Some((element.t, found.number));
            elements.push(element);
            Ok(())
        },
    )?;
    let info = McapInfo {
        has_summary: summary.is_some(),
        chunks: streamed.chunks,
        compression: if streamed.compressions.is_empty() {
            None
        } else {
            Some(
                streamed
                    .compressions
                    .into_iter()
                    .collect::<Vec<_>>()
                    .join(", "),
            )
        },
        messages: elements.len() as u64,
    };
    Ok((Trace::from_elements(path, elements)?, info))
}

/// An MCAP trace opened for random access by `t`: see the module
/// documentation for how the index is built. A lookup decompresses at most
/// one chunk, and none when it falls in the chunk of the previous lookup.
pub struct McapTrace {
    source: Source,
    topic: String,
    /// The id of the trace channel.
    channel: u16,
    /// The stretches of the file that hold the channel's messages, in order
    /// of `t` (which is file order).
    blocks: Vec<Block>,
    /// The number of elements.
    len: usize,
    /// The last `t`, read when the trace is opened.
    last_t: Option<u64>,
    /// Whether the index was built by scanning the file.
    indexed_by_scan: bool,
    /// The block of the previous lookup, decompressed.
    cache: Option<LoadedBlock>,
    /// The compressed bytes of the last block read, kept for their capacity.
    scratch: Vec<u8>,
}

/// A stretch of the file to read and decode for some of the channel's
/// messages.
#[derive(Clone, Debug, PartialEq, Eq)]
struct Block {
    kind: BlockKind,
    /// The byte offset of its first record (the opcode).
    offset: u64,
    /// Its length in bytes, whole records.
    length: u64,
    /// The `t` of its first message of the channel.
    first_t: u64,
    /// The `t` of its last message, when known without decompressing it.
    last_t: Option<u64>,
    /// How many messages of the channel it holds.
    messages: usize,
    /// The number of its first message among the channel's, counted from 1.
    first_message: usize,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum BlockKind {
    /// One chunk record.
    Chunk,
    /// Message records outside chunks (and whatever records lie between).
    Records,
}

impl BlockKind {
    fn noun(self) -> &'static str {
        match self {
            BlockKind::Chunk => "chunk",
            BlockKind::Records => "records",
        }
    }
}

/// A block's messages of the channel, decompressed.
#[derive(Default)]
struct LoadedBlock {
    /// Which block, in [`McapTrace::blocks`].
    block: usize,
    /// The messages' data, one after the other.
    bytes: Vec<u8>,
    /// In order of `t`.
    messages: Vec<LoadedMessage>,
}

#[derive(Clone, Copy, Debug)]
struct LoadedMessage {
    t: u64,
    log_time: u64,
    /// The message's data is `bytes[start..end]`.
    start: usize,
    end: usize,
}

/// What an index holds before it becomes an [`McapTrace`].
struct Index {
    channel: u16,
    blocks: Vec<Block>,
    len: usize,
}

impl McapTrace {
    /// Opens the trace at `path`, channel `topic` (default
    /// [`DEFAULT_TOPIC`]), reading its summary, or scanning it once when it
    /// has none that indexes the channel.
    pub fn open(path: &Path, topic: Option<&str>) -> Result<McapTrace, TraceError> {
        let topic = topic.unwrap_or(DEFAULT_TOPIC);
        let mut source = Source::open(path)?;
        let footer = read_footer(&mut source)?;
        let summary = read_summary(&mut source, &footer)?;
        let from_summary = match &summary {
            Some(summary) => index_from_summary(&mut source, summary, topic)?,
            None => None,
        };
        let (index, indexed_by_scan) = match from_summary {
            Some(index) => (index, false),
            None => (index_by_scan(&mut source, summary.as_ref(), topic)?, true),
        };
        let mut trace = McapTrace {
            source,
            topic: topic.to_owned(),
            channel: index.channel,
            blocks: index.blocks,
            len: index.len,
            last_t: None,
            indexed_by_scan,
            cache: None,
            scratch: Vec::new(),
        };
        trace.last_t = match trace.blocks.last() {
            None => None,
            Some(Block {
                last_t: Some(last_t),
                ..
            }) => Some(*last_t),
            Some(_) => {
                trace.load(trace.blocks.len() - 1)?;
                trace
                    .cache
                    .as_ref()
                    .and_then(|cache| cache.messages.last())
                    .map(|message| message.t)
            }
        };
        Ok(trace)
    }

    pub fn path(&self) -> &Path {
        &self.source.path
    }

    /// The topic of the trace channel.
    pub fn topic(&self) -> &str {
        &self.topic
    }

    /// The number of elements.
    pub fn len(&self) -> usize {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The first and the last `t`, or `None` for an empty trace.
    pub fn t_range(&self) -> Option<(u64, u64)> {
        Some((self.blocks.first()?.first_t, self.last_t?))
    }

    /// Whether the index was built by scanning the whole file (no usable
    /// summary), which is slow for a large trace: worth telling the user.
    pub fn indexed_by_scan(&self) -> bool {
        self.indexed_by_scan
    }

    /// Every timestep, in order. The index knows only each block's first
    /// `t`, so each block is decompressed once: a cost in the trace's size.
    pub fn timesteps(&mut self) -> Result<Vec<u64>, TraceError> {
        let mut all = Vec::with_capacity(self.len);
        for block in 0..self.blocks.len() {
            self.load(block)?;
            if let Some(loaded) = &self.cache {
                all.extend(loaded.messages.iter().map(|message| message.t));
            }
        }
        Ok(all)
    }

    /// The element recorded at timestep `t`, if there is one. Errors are
    /// about the chunk that would hold it: corrupt, or holding a message
    /// that is not a trace element.
    pub fn get(&mut self, t: u64) -> Result<Option<TraceElement>, TraceError> {
        let Some(block) = self
            .blocks
            .partition_point(|block| block.first_t <= t)
            .checked_sub(1)
        else {
            return Ok(None);
        };
        if self.blocks[block].last_t.is_some_and(|last_t| t > last_t) {
            return Ok(None);
        }
        self.load(block)?;
        let Some(loaded) = &self.cache else {
            return Ok(None);
        };
        let Ok(index) = loaded
            .messages
            .binary_search_by_key(&t, |message| message.t)
        else {
            return Ok(None);
        };
        self.decode(block, index).map(Some)
    }

    /// Element `position` (0-based, in order of `t`) of the trace's
    /// `len()`: a walk in this order decompresses each block once.
    pub fn element_at(&mut self, position: usize) -> Result<Option<TraceElement>, TraceError> {
        let Some((block, index)) = self.locate(position) else {
            return Ok(None);
        };
        self.load(block)?;
        self.decode(block, index).map(Some)
    }

    /// The block of element `position`, and its index there.
    fn locate(&self, position: usize) -> Option<(usize, usize)> {
        let number = position.saturating_add(1);
        let block = self
            .blocks
            .partition_point(|block| block.first_message <= number)
            .checked_sub(1)?;
        let index = number - self.blocks[block].first_message;
        (index < self.blocks[block].messages).then_some((block, index))
    }

    /// The JSON of element `position` as stored, with the `t` the index
    /// gives it, for a reader that decodes it itself
    /// ([`crate::eval::Decoder`]); [`McapTrace::element_at`] reads the same
    /// element, checked.
    pub fn json_at(&mut self, position: usize) -> Result<Option<(u64, &[u8])>, TraceError> {
        let Some((block, index)) = self.locate(position) else {
            return Ok(None);
        };
        self.load(block)?;
        Ok(self
            .cache
            .as_ref()
            .filter(|cache| cache.block == block)
            .and_then(|cache| {
                let message = cache.messages.get(index)?;
                Some((message.t, cache.bytes.get(message.start..message.end)?))
            }))
    }

    /// The timesteps present just below and just above `t` (both strictly),
    /// as [`super::Trace::nearest`] gives them: the index knows each
    /// block's first `t`, so at most the block around `t` is decompressed.
    pub fn nearest(&mut self, t: u64) -> Result<(Option<u64>, Option<u64>), TraceError> {
        let at_or_after = self.blocks.partition_point(|block| block.first_t <= t);
        let next_first = self.blocks.get(at_or_after).map(|block| block.first_t);
        let Some(block) = at_or_after.checked_sub(1) else {
            return Ok((None, next_first));
        };
        self.load(block)?;
        let Some(loaded) = &self.cache else {
            return Ok((None, next_first));
        };
        let (before, after) = super::sequence::around(&loaded.messages, t, |message| message.t);
        let after = after.or(next_first);
        if before.is_some() || block == 0 {
            return Ok((before, after));
        }
        // `t` is the block's first: the one below ends the block before.
        let before = match self.blocks[block - 1].last_t {
            Some(last_t) => Some(last_t),
            None => {
                self.load(block - 1)?;
                self.cache
                    .as_ref()
                    .and_then(|cache| cache.messages.last())
                    .map(|message| message.t)
            }
        };
        Ok((before, after))
    }

    /// Message `index` of block `block`, which is in the cache, as an
    /// element.
    fn decode(&self, block: usize, index: usize) -> Result<TraceElement, TraceError> {
        let first_message = self.blocks[block].first_message;
        let Some((cache, message)) = self
            .cache
            .as_ref()
            .filter(|cache| cache.block == block)
            .and_then(|cache| Some((cache, *cache.messages.get(index)?)))
        else {
            return Err(self.source.error("internal error: the block is not loaded"));
        };
        let name = MessageName::new(first_message + index, Some(message.log_time));
        let data = cache.bytes.get(message.start..message.end).unwrap_or(&[]);
        let element =
            parse_element(data).map_err(|problem| name.error(&self.source.path, problem))?;
        if element.t != message.t {
            return Err(name.error(
                &self.source.path,
                format!(
                    "`t` reads as {} at first and as {} in full; is it given twice?",
                    message.t, element.t
                ),
            ));
        }
        Ok(element)
    }

    /// Decompresses block `index` into the cache, unless it is there, and
    /// checks it against the index.
    fn load(&mut self, index: usize) -> Result<(), TraceError> {
        if self.cache.as_ref().is_none_or(|cache| cache.block != index) {
            let mut cache = self.cache.take().unwrap_or_default();
            cache.block = index;
            cache.bytes.clear();
            cache.messages.clear();
            self.fill(index, &mut cache)?;
            self.cache = Some(cache);
        }
        Ok(())
    }

    fn fill(&mut self, index: usize, cache: &mut LoadedBlock) -> Result<(), TraceError> {
        let Some(block) = self.blocks.get(index).cloned() else {
            return Err(self.source.error("internal error: no such block"));
        };
        let place = format!("{} at byte {}", block.kind.noun(), block.offset);
        let length = usize::try_from(block.length)
            .map_err(|_| self.source.error(format!("{place} is too large to read")))?;
        self.scratch.resize(length, 0);
        self.source.read_at(block.offset, &mut self.scratch)?;
        let path = self.source.path.clone();
        if block.kind == BlockKind::Chunk
            && let Some(body) = self.scratch.get(9..)
            && let Ok(Record::Chunk { header, data }) = mcap::parse_record(op::CHUNK, body)
        {
            chunk_sizes(&header, data.len())
                .map_err(|m| error_at(&path, format!("{place}: {m}")))?;
        }
        let channel = self.channel;
        let mut reader = block_reader(self.source.record_limit(), true);
        let mut number = block.first_message;
        let mut previous: Option<(u64, usize)> = None;
        let mut input: &[u8] = &self.scratch;
        drive(
            &mut reader,
            &mut input,
            block.length,
            &mut |opcode, body| {
                if opcode != op::MESSAGE {
                    return Ok(ControlFlow::Continue(()));
                }
                let Some(message) = MessageRecord::parse(body) else {
                    return Err(error_at(
                        &path,
                        format!("{place}: a message record is too short"),
                    ));
                };
                if message.channel_id != channel {
                    return Ok(ControlFlow::Continue(()));
                }
                let name = MessageName::new(number, Some(message.log_time));
                let t = message_t(message.data).map_err(|problem| name.error(&path, problem))?;
                check_order(&path, previous, t, name)?;
                previous = Some((t, number));
                let start = cache.bytes.len();
                cache.bytes.extend_from_slice(message.data);
                cache.messages.push(LoadedMessage {
                    t,
                    log_time: message.log_time,
                    start,
                    end: cache.bytes.len(),
                });
                number += 1;
                Ok(ControlFlow::Continue(()))
            },
        )
        .map_err(|halt| halt.into_error(&path, &place))?;
        self.check_loaded(index, &block, &place, cache)
    }

    /// Checks a decompressed block against what the index says of it.
    fn check_loaded(
        &self,
        index: usize,
        block: &Block,
        place: &str,
        cache: &LoadedBlock,
    ) -> Result<(), TraceError> {
        let error = |message: String| self.source.error(format!("{place}: {message}"));
        let (Some(first), Some(last)) = (cache.messages.first(), cache.messages.last()) else {
            return Err(error(format!(
                "it holds no message of `{}`, but the index says {}",
                self.topic, block.messages
            )));
        };
        if cache.messages.len() != block.messages {
            return Err(error(format!(
                "it holds {} messages of `{}`, but the index says {}",
                cache.messages.len(),
                self.topic,
                block.messages
            )));
        }
        if first.t != block.first_t {
            return Err(error(format!(
                "it starts at t {}, but the index says t {}",
                first.t, block.first_t
            )));
        }
        if let Some(last_t) = block.last_t
            && last.t != last_t
        {
            return Err(error(format!(
                "it ends at t {}, but the index says t {last_t}",
                last.t
            )));
        }
        if let Some(next) = self.blocks.get(index + 1) {
            let last_number = block.first_message + block.messages - 1;
            check_order(
                &self.source.path,
                Some((last.t, last_number)),
                next.first_t,
                MessageName::new(next.first_message, None),
            )?;
        }
        Ok(())
    }
}

impl fmt::Debug for McapTrace {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("McapTrace")
            .field("path", &self.source.path)
            .field("topic", &self.topic)
            .field("len", &self.len)
            .field("t_range", &self.t_range())
            .field("chunks", &self.blocks.len())
            .field("indexed_by_scan", &self.indexed_by_scan)
            .field("cached", &self.cache.as_ref().map(|cache| cache.block))
            .finish()
    }
}

/// The index from the summary, or `None` when the summary does not index
/// the channel well enough and the file must be scanned.
fn index_from_summary(
    source: &mut Source,
    summary: &SummaryData,
    topic: &str,
) -> Result<Option<Index>, TraceError> {
    if summary.channels.is_empty() {
        return Ok(None);
    }
    let channel = select_channel(&summary.channels, &summary.schemas, topic)
        .map_err(|message| source.error(message))?;
    let counted: Option<u64> = summary.statistics.as_ref().map(|statistics| {
        statistics
            .channel_message_counts
            .get(&channel)
            .copied()
            .unwrap_or(0)
    });
    if counted == Some(0) {
        return Ok(Some(Index {
            channel,
            blocks: Vec::new(),
            len: 0,
        }));
    }
    if !has_message_indexes(summary) {
        // No chunks (messages outside chunks), or chunks without message
        // indexes: which chunks hold the channel is unknown.
        return Ok(None);
    }
    let chunks: Vec<&ChunkIndex> = summary
        .chunk_indexes
        .iter()
        .filter(|chunk| chunk.message_index_offsets.contains_key(&channel))
        .collect();
    for chunk in &chunks {
        check_chunk_bounds(source, summary, chunk)?;
    }
    let blocks = match blocks_from_chunk_list(source, summary, topic, &chunks, counted)? {
        Some(blocks) => blocks,
        None => blocks_from_probes(source, summary, channel, &chunks)?,
    };
    let len = blocks.iter().map(|block| block.messages).sum::<usize>();
    if counted.is_some_and(|counted| counted != len as u64) {
        // Some messages are outside chunks.
        return Ok(None);
    }
    for pair in blocks.windows(2) {
        let (before, after) = (&pair[0], &pair[1]);
        let before_t = before.last_t.unwrap_or(before.first_t);
        let before_number = match before.last_t {
            Some(_) => before.first_message + before.messages - 1,
            None => before.first_message,
        };
        check_order(
            &source.path,
            Some((before_t, before_number)),
            after.first_t,
            MessageName::new(after.first_message, None),
        )?;
    }
    Ok(Some(Index {
        channel,
        blocks,
        len,
    }))
}

/// Whether the file's chunks have message indexes (then a chunk without an
/// entry for a channel holds none of its messages).
fn has_message_indexes(summary: &SummaryData) -> bool {
    summary
        .chunk_indexes
        .iter()
        .any(|chunk| !chunk.message_index_offsets.is_empty())
}

/// Whether a chunk's declared uncompressed size can be true of its
/// records: the mcap reader decodes no further than it, so a chunk that
/// declares 0 bytes would read as empty, and an uncompressed one as cut
/// short.
fn chunk_sizes(header: &records::ChunkHeader, stored: usize) -> Result<(), String> {
    let declared = header.uncompressed_size;
    if header.compression.is_empty() && declared != stored as u64 {
        Err(format!(
            "corrupt chunk: it declares {declared} uncompressed bytes but holds {stored}"
        ))
    } else if declared == 0 && stored > 0 {
        Err(format!(
            "corrupt chunk: it declares 0 uncompressed bytes but holds {stored} compressed ones"
        ))
    } else {
        Ok(())
    }
}

fn check_chunk_bounds(
    source: &Source,
    summary: &SummaryData,
    chunk: &ChunkIndex,
) -> Result<(), TraceError> {
    let inside = chunk.chunk_start_offset >= MAGIC.len() as u64
        && chunk.chunk_length >= 9
        && chunk
            .chunk_start_offset
            .checked_add(chunk.chunk_length)
            .is_some_and(|end| end <= summary.data_end);
    if inside {
        Ok(())
    } else {
        Err(source.error(format!(
            "corrupt summary: the index of the chunk at byte {} (length {}) points outside the data section",
            chunk.chunk_start_offset, chunk.chunk_length
        )))
    }
}

/// The blocks from the chunk list of [`super::TraceWriter`], if there is
/// one for `topic` that matches the chunk indexes.
fn blocks_from_chunk_list(
    source: &mut Source,
    summary: &SummaryData,
    topic: &str,
    chunks: &[&ChunkIndex],
    counted: Option<u64>,
) -> Result<Option<Vec<Block>>, TraceError> {
    for metadata_index in &summary.metadata_indexes {
        if metadata_index.name != CHUNKS_METADATA {
            continue;
        }
        // The list is an optimisation: one that cannot be read is ignored,
        // and the chunks are probed instead.
        let Some(metadata) = read_metadata(source, summary, metadata_index)? else {
            continue;
        };
        if metadata.metadata.get("topic").map(String::as_str) != Some(topic) {
            continue;
        }
        let Some(entries) = metadata
            .metadata
            .get("chunks")
            .and_then(|chunks| serde_json::from_str::<Vec<[u64; 5]>>(chunks).ok())
        else {
            continue;
        };
        if entries.len() != chunks.len() {
            continue;
        }
        let mut blocks = Vec::with_capacity(chunks.len());
        let mut next_message: usize = 1;
        for (entry, chunk) in entries.into_iter().zip(chunks) {
            let entry = ChunkEntry::from_array(entry);
            let messages = usize::try_from(entry.messages).ok().filter(|&n| n > 0);
            let fits = entry.start_time == chunk.message_start_time
                && entry.end_time == chunk.message_end_time
                && entry.first_t <= entry.last_t;
            let (Some(messages), true) = (messages, fits) else {
                break;
            };
            blocks.push(Block {
                kind: BlockKind::Chunk,
                offset: chunk.chunk_start_offset,
                length: chunk.chunk_length,
                first_t: entry.first_t,
                last_t: Some(entry.last_t),
                messages,
                first_message: next_message,
            });
            let Some(next) = next_message.checked_add(messages) else {
                break;
            };
            next_message = next;
        }
        let total = (next_message - 1) as u64;
        if blocks.len() == chunks.len() && counted.is_none_or(|counted| counted == total) {
            return Ok(Some(blocks));
        }
    }
    Ok(None)
}

fn read_metadata(
    source: &mut Source,
    summary: &SummaryData,
    index: &records::MetadataIndex,
) -> Result<Option<records::Metadata>, TraceError> {
    const LIMIT: u64 = 64 << 20;
    let inside = index.offset >= MAGIC.len() as u64
        && index.length <= LIMIT
        && index
            .offset
            .checked_add(index.length)
            .is_some_and(|end| end <= summary.data_end);
    let Some(length) = inside.then(|| usize::try_from(index.length).ok()).flatten() else {
        return Ok(None);
    };
    let mut bytes = vec![0; length];
    source.read_at(index.offset, &mut bytes)?;
    if records_fit(&bytes).is_err() {
        return Ok(None);
    }
    Ok(match mcap::read::LinearReader::sans_magic(&bytes).next() {
        Some(Ok(Record::Metadata(metadata))) => Some(metadata),
        _ => None,
    })
}

/// The blocks of `chunks`, counting each chunk's messages from its message
/// index and reading its first `t` from its first message.
fn blocks_from_probes(
    source: &mut Source,
    summary: &SummaryData,
    channel: u16,
    chunks: &[&ChunkIndex],
) -> Result<Vec<Block>, TraceError> {
    let mut blocks = Vec::with_capacity(chunks.len());
    let mut next_message: usize = 1;
    for chunk in chunks {
        let Some(&message_index) = chunk.message_index_offsets.get(&channel) else {
            continue;
        };
        let messages = count_messages(source, summary, message_index, channel)?;
        if messages == 0 {
            continue;
        }
        let name = MessageName::new(next_message, None);
        let first_t = probe_first_t(source, chunk, channel, name)?;
        blocks.push(Block {
            kind: BlockKind::Chunk,
            offset: chunk.chunk_start_offset,
            length: chunk.chunk_length,
            first_t,
            last_t: None,
            messages,
            first_message: next_message,
        });
        next_message = next_message
            .checked_add(messages)
            .ok_or_else(|| source.error("corrupt message indexes: too many messages"))?;
    }
    Ok(blocks)
}

/// The number of entries of the message index record at `offset`, read from
/// its header alone.
fn count_messages(
    source: &mut Source,
    summary: &SummaryData,
    offset: u64,
    channel: u16,
) -> Result<usize, TraceError> {
    let path = source.path.clone();
    let error = || {
        error_at(
            &path,
            format!("corrupt summary: no message index for channel {channel} at byte {offset}"),
        )
    };
    const HEADER: u64 = 1 + 8 + 2 + 4;
    if offset < MAGIC.len() as u64
        || offset
            .checked_add(HEADER)
            .is_none_or(|end| end > summary.data_end)
    {
        return Err(error());
    }
    let mut header = [0u8; HEADER as usize];
    source.read_at(offset, &mut header)?;
    let record_length = le_u64(&header, 1);
    let channel_id = le_u16(&header, 9);
    let array_length = le_u32(&header, 11).map(u64::from);
    match (header[0], record_length, channel_id, array_length) {
        (op::MESSAGE_INDEX, Some(record_length), Some(id), Some(array_length))
            if id == channel && array_length % 16 == 0 && record_length == 6 + array_length =>
        {
            usize::try_from(array_length / 16).map_err(|_| error())
        }
        _ => Err(error()),
    }
}

/// The `t` of the first message of `channel` in `chunk`, decompressing no
/// more of the chunk than that message needs.
fn probe_first_t(
    source: &mut Source,
    chunk: &ChunkIndex,
    channel: u16,
    name: MessageName,
) -> Result<u64, TraceError> {
    let place = format!("chunk at byte {}", chunk.chunk_start_offset);
    let path = source.path.clone();
    let limit = source.record_limit();
    let file = reopened(&mut source.file, &path, source.len)?;
    file.seek(SeekFrom::Start(chunk.chunk_start_offset))
        .map_err(|io_error| error_at(&path, format!("cannot read the trace: {io_error}")))?;
    let mut input = BufReader::with_capacity(16 * 1024, file);
    let mut reader = block_reader(limit, false);
    let mut first: Option<Result<u64, TraceError>> = None;
    drive(
        &mut reader,
        &mut input,
        chunk.chunk_length,
        &mut |opcode, body| {
            if opcode != op::MESSAGE {
                return Ok(ControlFlow::Continue(()));
            }
            match MessageRecord::parse(body) {
                Some(message) if message.channel_id == channel => {
                    let name = MessageName {
                        log_time: Some(message.log_time),
                        ..name
                    };
                    first =
                        Some(message_t(message.data).map_err(|problem| name.error(&path, problem)));
                    Ok(ControlFlow::Break(()))
                }
                Some(_) => Ok(ControlFlow::Continue(())),
                None => Err(error_at(
                    &path,
                    format!("{place}: a message record is too short"),
                )),
            }
        },
    )
    .map_err(|halt| halt.into_error(&path, &place))?;
    match first {
        Some(t) => t,
        None => Err(error_at(
            &path,
            format!("{place}: its index lists messages of channel {channel}, but it holds none"),
        )),
    }
}

/// The index from one scan of the whole file.
fn index_by_scan(
    source: &mut Source,
    summary: Option<&SummaryData>,
    topic: &str,
) -> Result<Index, TraceError> {
    /// The most bytes of message records outside chunks that one lookup
    /// reads.
    const RUN_LIMIT: u64 = 1 << 20;
    let known_channel = match summary {
        Some(summary) if !summary.channels.is_empty() => Some(
            select_channel(&summary.channels, &summary.schemas, topic)
                .map_err(|message| source.error(message))?,
        ),
        _ => None,
    };
    let path = source.path.clone();
    let mut blocks: Vec<Block> = Vec::new();
    let mut previous: Option<(u64, usize)> = None;
    let streamed = stream_file(
        source,
        topic,
        known_channel,
        &BTreeSet::new(),
        &mut |found: Found<'_>| {
            let name = MessageName::new(found.number, Some(found.log_time));
            let t = message_t(found.data).map_err(|problem| name.error(&path, problem))?;
            check_order(&path, previous, t, name)?;
            previous = Some((t, found.number));
            let (kind, offset, length) = found.block;
            let end = offset.saturating_add(length);
            match blocks.last_mut() {
                Some(block)
                    if kind == BlockKind::Chunk
                        && block.kind == BlockKind::Chunk
                        && block.offset == offset =>
                {
                    block.messages += 1;
                    block.last_t = Some(t);
                }
                Some(block)
                    if kind == BlockKind::Records
                        && block.kind == BlockKind::Records
                        && end.saturating_sub(block.offset) <= RUN_LIMIT =>
                {
                    block.length = end - block.offset;
                    block.messages += 1;
                    block.last_t = Some(t);
                }
                _ => blocks.push(Block {
                    kind,
                    offset,
                    length,
                    first_t: t,
                    last_t: Some(t),
                    messages: 1,
                    first_message: found.number,
                }),
            }
            Ok(())
        },
    )?;
    Ok(Index {
        channel: streamed.channel,
        blocks,
        len: streamed.messages,
    })
}

/// One message of the trace channel met by [`stream_file`].
struct Found<'a> {
    /// Its number among the channel's messages, from 1.
    number: usize,
    log_time: u64,
    data: &'a [u8],
    /// The block that holds it: kind, offset and length.
    block: (BlockKind, u64, u64),
}

/// What [`stream_file`] learned besides the messages.
struct Streamed {
    channel: u16,
    /// The number of the channel's messages.
    messages: usize,
    chunks: usize,
    compressions: BTreeSet<String>,
}

/// Reads the data section from start to end, handing every message of the
/// trace channel to `visit`. Channels are learned as they appear unless
/// `known_channel` is given; chunks at the offsets in `skip` are not
/// decompressed.
fn stream_file(
    source: &mut Source,
    topic: &str,
    known_channel: Option<u16>,
    skip: &BTreeSet<u64>,
    visit: &mut dyn FnMut(Found<'_>) -> Result<(), TraceError>,
) -> Result<Streamed, TraceError> {
    let path = source.path.clone();
    let length = source.len;
    let limit = source.record_limit();
    let file_limit = usize::try_from(length).unwrap_or(usize::MAX);
    let file = reopened(&mut source.file, &path, length)?;
    file.seek(SeekFrom::Start(0))
        .map_err(|io_error| error_at(&path, format!("cannot read the trace: {io_error}")))?;
    let mut input = BufReader::with_capacity(1 << 20, file);
    let mut top = LinearReader::new_with_options(
        LinearReaderOptions::default()
            .with_emit_chunks(true)
            .with_validate_data_section_crc(true)
            .with_record_length_limit(file_limit),
    );
    let mut channels = Channels::new(topic, known_channel);
    let mut offset = MAGIC.len() as u64;
    let mut messages: usize = 0;
    let mut chunks: usize = 0;
    let mut compressions = BTreeSet::new();
    let result = drive(&mut top, &mut input, length, &mut |opcode, body| {
        let record_offset = offset;
        let record_length = 9 + body.len() as u64;
        offset += record_length;
        let at =
            |message: String| error_at(&path, format!("record at byte {record_offset}: {message}"));
        match opcode {
            op::SCHEMA | op::CHANNEL => channels.add(opcode, body).map_err(at)?,
            op::MESSAGE => {
                let message = MessageRecord::parse(body)
                    .ok_or_else(|| at("the message record is too short".to_owned()))?;
                if Some(message.channel_id) == channels.trace {
                    messages += 1;
                    visit(Found {
                        number: messages,
                        log_time: message.log_time,
                        data: message.data,
                        block: (BlockKind::Records, record_offset, record_length),
                    })?;
                }
            }
            op::CHUNK => {
                chunks += 1;
                let place = format!("chunk at byte {record_offset}");
                lengths_fit(op::CHUNK, body)
                    .map_err(|m| error_at(&path, format!("{place}: {m}")))?;
                match mcap::parse_record(op::CHUNK, body) {
                    Ok(Record::Chunk { header, data }) => {
                        chunk_sizes(&header, data.len())
                            .map_err(|m| error_at(&path, format!("{place}: {m}")))?;
                        if !header.compression.is_empty() {
                            compressions.insert(header.compression);
                        }
                    }
                    Ok(_) => {}
                    Err(mcap_error) => {
                        return Err(error_at(
                            &path,
                            format!("{place}: {}", describe(&mcap_error)),
                        ));
                    }
                }
                if skip.contains(&record_offset) {
                    return Ok(ControlFlow::Continue(()));
                }
                let mut prefix = [0u8; 9];
                prefix[0] = op::CHUNK;
                prefix[1..].copy_from_slice(&(body.len() as u64).to_le_bytes());
                let mut chunk_input = (&prefix[..]).chain(body);
                let mut inner = block_reader(limit, true);
                drive(
                    &mut inner,
                    &mut chunk_input,
                    record_length,
                    &mut |opcode, body| {
                        match opcode {
                            op::SCHEMA | op::CHANNEL => {
                                channels.add(opcode, body).map_err(|message| {
                                    error_at(&path, format!("{place}: {message}"))
                                })?
                            }
                            op::MESSAGE => {
                                let message = MessageRecord::parse(body).ok_or_else(|| {
                                    error_at(
                                        &path,
                                        format!("{place}: a message record is too short"),
                                    )
                                })?;
                                if Some(message.channel_id) == channels.trace {
                                    messages += 1;
                                    visit(Found {
                                        number: messages,
                                        log_time: message.log_time,
                                        data: message.data,
                                        block: (BlockKind::Chunk, record_offset, record_length),
                                    })?;
                                }
                            }
                            _ => {}
                        }
                        Ok(ControlFlow::Continue(()))
                    },
                )
                .map_err(|halt| halt.into_error(&path, &place))?;
            }
            // The summary follows; it was read already, or there is none.
            op::DATA_END | op::FOOTER => return Ok(ControlFlow::Break(())),
            _ => {}
        }
        Ok(ControlFlow::Continue(()))
    });
    result.map_err(|halt| halt.into_error(&path, &format!("at byte {offset}")))?;
    let Some(channel) = channels.trace else {
        return Err(error_at(
            &path,
            unknown_topic(topic, channels.channels.values()),
        ));
    };
    Ok(Streamed {
        channel,
        messages,
        chunks,
        compressions,
    })
}

/// The channels and schemas met so far in a scan, and the trace channel.
struct Channels<'t> {
    topic: &'t str,
    schemas: BTreeMap<u16, SchemaInfo>,
    channels: BTreeMap<u16, ChannelInfo>,
    trace: Option<u16>,
}

impl<'t> Channels<'t> {
    fn new(topic: &'t str, trace: Option<u16>) -> Self {
        Channels {
            topic,
            schemas: BTreeMap::new(),
            channels: BTreeMap::new(),
            trace,
        }
    }

    /// Learns a schema or channel record.
    fn add(&mut self, opcode: u8, body: &[u8]) -> Result<(), String> {
        lengths_fit(opcode, body)?;
        match mcap::parse_record(opcode, body) {
            Ok(Record::Schema { header, data }) => {
                self.schemas.insert(
                    header.id,
                    SchemaInfo {
                        name: header.name,
                        encoding: header.encoding,
                        data: data.into_owned(),
                    },
                );
            }
            Ok(Record::Channel(channel)) => {
                let channel = ChannelInfo::from(channel);
                if channel.topic == self.topic {
                    match self.trace {
                        None => {
                            check_channel(&channel, &self.schemas)?;
                            self.trace = Some(channel.id);
                        }
                        Some(id) if id == channel.id => {}
                        Some(id) => {
                            return Err(format!(
                                "topic `{}` has two channels (ids {id} and {}): expected one",
                                self.topic, channel.id
                            ));
                        }
                    }
                }
                self.channels.insert(channel.id, channel);
            }
            Ok(_) => {}
            Err(mcap_error) => return Err(describe(&mcap_error)),
        }
        Ok(())
    }
}

/// The id of the one channel with `topic`, checked to carry trace elements.
fn select_channel(
    channels: &BTreeMap<u16, ChannelInfo>,
    schemas: &BTreeMap<u16, SchemaInfo>,
    topic: &str,
) -> Result<u16, String> {
    let matching: Vec<&ChannelInfo> = channels
        .values()
        .filter(|channel| channel.topic == topic)
        .collect();
    match matching.as_slice() {
        [] => Err(unknown_topic(topic, channels.values())),
        [channel] => {
            check_channel(channel, schemas)?;
            Ok(channel.id)
        }
        [first, second, ..] => Err(format!(
            "topic `{topic}` has {} channels (ids {} and {}): expected one",
            matching.len(),
            first.id,
            second.id
        )),
    }
}

/// Checks that `channel` carries JSON with a JSON Schema.
fn check_channel(channel: &ChannelInfo, schemas: &BTreeMap<u16, SchemaInfo>) -> Result<(), String> {
    let topic = &channel.topic;
    if channel.message_encoding != "json" {
        return Err(format!(
            "channel `{topic}` has message encoding `{}`: expected `json`",
            channel.message_encoding
        ));
    }
    if channel.schema_id == 0 {
        return Err(format!(
            "channel `{topic}` has no schema: expected one of encoding `jsonschema`"
        ));
    }
    match schemas.get(&channel.schema_id) {
        None => Err(format!(
            "channel `{topic}` refers to schema {}, which the file does not define before it",
            channel.schema_id
        )),
        Some(schema) if schema.encoding != "jsonschema" => Err(format!(
            "channel `{topic}` has a schema of encoding `{}`: expected `jsonschema`",
            schema.encoding
        )),
        Some(_) => Ok(()),
    }
}

fn unknown_topic<'c>(topic: &str, channels: impl Iterator<Item = &'c ChannelInfo>) -> String {
    let topics: BTreeSet<&str> = channels.map(|channel| channel.topic.as_str()).collect();
    if topics.is_empty() {
        format!("no channel has topic `{topic}`: the file has no channels")
    } else {
        let listed: Vec<String> = topics.iter().map(|topic| format!("`{topic}`")).collect();
        format!(
            "no channel has topic `{topic}`; the topics present are {}",
            listed.join(", ")
        )
    }
}

/// How errors name a message: by its number among the channel's messages,
/// and its log time when known.
#[derive(Clone, Copy, Debug)]
struct MessageName {
    number: usize,
    log_time: Option<u64>,
}

impl MessageName {
    fn new(number: usize, log_time: Option<u64>) -> Self {
        MessageName { number, log_time }
    }

    fn error(self, path: &Path, problem: impl fmt::Display) -> TraceError {
        error_at(path, format!("{self}: {problem}"))
    }
}

impl fmt::Display for MessageName {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.log_time {
            Some(log_time) => write!(f, "message {} (log_time {log_time})", self.number),
            None => write!(f, "message {}", self.number),
        }
    }
}

/// Checks that `t` (of message `name`) follows `previous` (a `t` and its
/// message number).
fn check_order(
    path: &Path,
    previous: Option<(u64, usize)>,
    t: u64,
    name: MessageName,
) -> Result<(), TraceError> {
    match previous.and_then(|(previous_t, previous_number)| {
        order_problem(previous_t, t).map(|problem| (problem, previous_number))
    }) {
        Some((problem, previous_number)) => {
            Err(name.error(path, format!("{problem} (message {previous_number})")))
        }
        None => Ok(()),
    }
}

/// A message's data as a trace element.
fn parse_element(data: &[u8]) -> Result<TraceElement, String> {
    serde_json::from_slice::<TraceElement>(data).map_err(|json_error| json_problem(&json_error))
}

/// A message's `t` alone. Elements as serde_json writes them start with
/// `{"t":`, which is read directly; anything else is parsed, skipping the
/// other fields.
fn message_t(data: &[u8]) -> Result<u64, String> {
    if let Some(t) = leading_t(data) {
        return Ok(t);
    }
    #[derive(Deserialize)]
    struct OnlyT {
        t: u64,
    }
    serde_json::from_slice::<OnlyT>(data)
        .map(|only| only.t)
        .map_err(|json_error| json_problem(&json_error))
}

/// The `t` of data that starts `{"t": 123,` or `{"t": 123}` (spaces
/// allowed), or `None` to leave it to serde_json.
fn leading_t(data: &[u8]) -> Option<u64> {
    fn skip_space(bytes: &[u8]) -> &[u8] {
        let start = bytes
            .iter()
            .position(|byte| !matches!(byte, b' ' | b'\t' | b'\n' | b'\r'))
            .unwrap_or(bytes.len());
        &bytes[start..]
    }
    let rest = skip_space(skip_space(data).strip_prefix(b"{")?);
    let rest = skip_space(rest.strip_prefix(b"\"t\"")?);
    let rest = skip_space(rest.strip_prefix(b":")?);
    let digits = rest.iter().take_while(|byte| byte.is_ascii_digit()).count();
    // JSON forbids leading zeros; let serde_json say so.
    if digits == 0 || (digits > 1 && rest[0] == b'0') {
        return None;
    }
    if !matches!(skip_space(&rest[digits..]).first(), Some(b',' | b'}')) {
        return None;
    }
    rest[..digits].iter().try_fold(0u64, |t, digit| {
        t.checked_mul(10)?.checked_add(u64::from(digit - b'0'))
    })
}

/// serde_json's error in words, with the column for malformed JSON.
fn json_problem(json_error: &serde_json::Error) -> String {
    let message = json_error.to_string();
    let message = match message.rfind(" at line ") {
        Some(index) => message[..index].to_owned(),
        None => message,
    };
    if json_error.is_syntax() || json_error.is_eof() {
        format!(
            "malformed JSON at column {}: {message}",
            json_error.column()
        )
    } else {
        message
    }
}

#[cfg(test)]
mod tests {
    use std::collections::BTreeMap;

    use mcap::records::MessageHeader;
    use mcap::{Compression, WriteOptions};
    use proptest::prelude::*;

    use super::*;
    use crate::trace::writer::McapLayout;
    use crate::trace::{TraceFormat, TraceValue, TraceWriter, read_jsonl};

    /// Awkward numbers that must come back bit for bit.
    const EXTREMES: [f64; 10] = [
        1e-300,
        0.1 + 0.2,
        -0.0,
        5e-324,
        f64::MAX,
        -f64::MIN_POSITIVE,
        1.0 / 3.0,
        123_456_789.123_456_79,
        std::f64::consts::PI,
        -2.5e17,
    ];

    /// An element shaped like the fig3 attacker's, with a few extras.
    fn element(t: u64) -> TraceElement {
        let x = EXTREMES[t as usize % EXTREMES.len()];
        let angle = (t as f64 * 0.01).sin();
        TraceElement {
            t,
            state: ["START", "GOTO", "KICK", "END"][t as usize % 4].to_owned(),
            inputs: BTreeMap::from([
                ("ballLoc".to_owned(), TraceValue::Vec2([x, angle * 30.0])),
                ("robotLoc".to_owned(), TraceValue::Vec2([0.0, -x])),
                ("robotAng".to_owned(), TraceValue::Num(angle)),
                ("targetAng".to_owned(), TraceValue::Num(0.05235987755982988)),
                ("time".to_owned(), TraceValue::Num(t as f64 / 60.0)),
                ("seen".to_owned(), TraceValue::Bool(t.is_multiple_of(3))),
            ]),
            vars: BTreeMap::from([
                ("lastKick".to_owned(), TraceValue::Num(x * 0.5)),
                ("timeInKick".to_owned(), TraceValue::Num(0.0)),
            ]),
            // Stamps on some elements only: log times are then a mix of
            // stamps and timesteps, which must not matter.
            stamp: (!t.is_multiple_of(5)).then_some(t as f64 * 0.016 + 0.1 + 0.2),
        }
    }

    /// `count` elements with gaps in `t`.
    fn elements(count: u64) -> Vec<TraceElement> {
        (0..count).map(|i| element(i * 3 + i % 2)).collect()
    }

    fn json(elements: &[TraceElement]) -> Vec<String> {
        elements
            .iter()
            .map(|element| serde_json::to_string(element).expect("serializes"))
            .collect()
    }

    fn all(trace: &Trace) -> Vec<TraceElement> {
        trace.iter().cloned().collect()
    }

    fn write(path: &Path, elements: &[TraceElement], layout: McapLayout) {
        let mut writer =
            TraceWriter::create_with(path, TraceFormat::Mcap, None, None, layout).expect("creates");
        for element in elements {
            writer.write(element).expect("writes");
        }
        writer.finish().expect("finishes");
    }

    /// Small chunks, so that a few dozen elements make several.
    fn small_chunks(compression: Option<Compression>, summary: bool) -> McapLayout {
        McapLayout {
            compression,
            chunk_size: 2000,
            summary,
        }
    }

    /// Every lookup from `t` 0 to past the end agrees with `expected`.
    fn assert_lookups(trace: &mut McapTrace, expected: &[TraceElement]) {
        let in_memory =
            Trace::from_elements("expected", expected.to_vec()).expect("increasing timesteps");
        assert_eq!(trace.len(), expected.len());
        assert_eq!(trace.is_empty(), expected.is_empty());
        assert_eq!(trace.t_range(), in_memory.t_range());
        let end = in_memory.t_range().map_or(3, |(_, last)| last + 3);
        for t in 0..end {
            let found = trace.get(t).expect("looks up");
            assert_eq!(
                found
                    .as_ref()
                    .map(|element| json(std::slice::from_ref(element))),
                in_memory
                    .get(t)
                    .map(|element| json(std::slice::from_ref(element))),
                "t {t}"
            );
        }
        // Backwards and at random, across chunks.
        for t in (0..end).rev().step_by(7) {
            assert_eq!(
                trace.get(t).expect("looks up").is_some(),
                in_memory.get(t).is_some()
            );
        }
        assert_eq!(trace.get(u64::MAX).expect("looks up"), None);
    }

    fn assert_reads_back(path: &Path, expected: &[TraceElement], by_scan: bool) {
        let trace = read_mcap(path, None).expect("reads");
        assert_eq!(json(&all(&trace)), json(expected));
        assert_eq!(trace.path(), path);
        let mut random = McapTrace::open(path, None).expect("opens");
        assert_eq!(random.indexed_by_scan(), by_scan);
        assert_eq!(random.path(), path);
        assert_eq!(random.topic(), DEFAULT_TOPIC);
        assert_lookups(&mut random, expected);
    }

    fn error(result: Result<impl fmt::Debug, TraceError>) -> String {
        result.expect_err("expected an error").message
    }

    /// Messages as (log time, data).
    type Messages = Vec<(u64, Vec<u8>)>;

    /// How a file written by another tool is laid out.
    #[derive(Clone, Copy)]
    struct Foreign<'a> {
        topic: &'a str,
        message_encoding: &'a str,
        /// `None` for a channel without a schema.
        schema_encoding: Option<&'a str>,
        compression: Option<Compression>,
        chunk_size: Option<u64>,
        use_chunks: bool,
        summary: bool,
        crcs: bool,
        /// Interleave messages of a second channel.
        other_channel: bool,
    }

    impl Default for Foreign<'_> {
        fn default() -> Self {
            Foreign {
                topic: DEFAULT_TOPIC,
                message_encoding: "json",
                schema_encoding: Some("jsonschema"),
                compression: Some(Compression::Zstd),
                chunk_size: Some(1500),
                use_chunks: true,
                summary: true,
                crcs: true,
                other_channel: false,
            }
        }
    }

    /// Writes `messages` (data as given) the way another tool might: no
    /// chunk list, JSON keys in another order.
    fn write_foreign(path: &Path, messages: &[(u64, Vec<u8>)], layout: Foreign<'_>) {
        let mut options = WriteOptions::new()
            .compression(layout.compression)
            .chunk_size(layout.chunk_size)
            .use_chunks(layout.use_chunks);
        if !layout.summary {
            options = options
                .emit_summary_records(false)
                .emit_summary_offsets(false);
        }
        if !layout.crcs {
            options = options
                .calculate_chunk_crcs(false)
                .calculate_data_section_crc(false)
                .calculate_summary_section_crc(false);
        }
        let file = std::fs::File::create(path).expect("creates");
        let mut writer = options
            .create(std::io::BufWriter::new(file))
            .expect("a writer");
        let schema = match layout.schema_encoding {
            Some(encoding) => writer
                .add_schema("Element", encoding, b"{}")
                .expect("a schema"),
            None => 0,
        };
        let channel = writer
            .add_channel(
                schema,
                layout.topic,
                layout.message_encoding,
                &BTreeMap::new(),
            )
            .expect("a channel");
        let other = writer
            .add_channel(0, "/camera", "cdr", &BTreeMap::new())
            .expect("a channel");
        for (sequence, (log_time, data)) in messages.iter().enumerate() {
            if layout.other_channel {
                let header = MessageHeader {
                    channel_id: other,
                    sequence: sequence as u32,
                    log_time: *log_time,
                    publish_time: *log_time,
                };
                writer
                    .write_to_known_channel(&header, &[0xff; 40])
                    .expect("writes");
            }
            let header = MessageHeader {
                channel_id: channel,
                sequence: sequence as u32,
                log_time: *log_time,
                publish_time: *log_time,
            };
            writer
                .write_to_known_channel(&header, data)
                .expect("writes");
        }
        writer.finish().expect("finishes");
    }

    /// Elements as messages another tool would write: keys sorted (so `t`
    /// is not first), log time from the stamp.
    fn foreign_messages(elements: &[TraceElement]) -> Messages {
        elements
            .iter()
            .map(|element| {
                let value = serde_json::to_value(element).expect("a value");
                let log_time = crate::trace::writer::log_time(element).expect("a valid stamp");
                (log_time, serde_json::to_vec(&value).expect("serializes"))
            })
            .collect()
    }

    fn raw(log_time: u64, text: &str) -> (u64, Vec<u8>) {
        (log_time, text.as_bytes().to_vec())
    }

    #[test]
    fn jsonl_and_mcap_round_trip_exactly() {
        let dir = tempfile::tempdir().expect("a temporary directory");
        let expected = elements(300);
        let jsonl = dir.path().join("run.jsonl");
        let mut writer =
            TraceWriter::create(&jsonl, TraceFormat::Jsonl, None, None).expect("creates");
        for element in &expected {
            writer.write(element).expect("writes");
        }
        writer.finish().expect("finishes");
        let from_jsonl = all(&read_jsonl(&jsonl).expect("reads"));
        assert_eq!(json(&from_jsonl), json(&expected));

        let mcap = dir.path().join("run.mcap");
        let mut writer =
            TraceWriter::create(&mcap, TraceFormat::Mcap, None, None).expect("creates");
        for element in &from_jsonl {
            writer.write(element).expect("writes");
        }
        writer.finish().expect("finishes");
        let (trace, info) = read_mcap_with_info(&mcap, None).expect("reads");
        assert_eq!(json(&all(&trace)), json(&expected));
        assert_eq!(
            info,
            McapInfo {
                has_summary: true,
                chunks: 1,
                compression: Some("zstd".to_owned()),
                messages: 300,
            }
        );
        let mut random = McapTrace::open(&mcap, None).expect("opens");
        assert_lookups(&mut random, &expected);

        let back = dir.path().join("back.jsonl");
        let mut writer =
            TraceWriter::create(&back, TraceFormat::Jsonl, None, None).expect("creates");
        for element in trace.iter() {
            writer.write(element).expect("writes");
        }
        writer.finish().expect("finishes");
        assert_eq!(
            std::fs::read(&back).expect("reads"),
            std::fs::read(&jsonl).expect("reads")
        );
    }

    #[test]
    fn every_layout_reads_back() {
        let dir = tempfile::tempdir().expect("a temporary directory");
        let expected = elements(120);
        for compression in [Some(Compression::Zstd), Some(Compression::Lz4), None] {
            for summary in [true, false] {
                for chunk_size in [2000, 300, crate::trace::CHUNK_SIZE] {
                    let path = dir.path().join("run.mcap");
                    let layout = McapLayout {
                        compression,
                        chunk_size,
                        summary,
                    };
                    write(&path, &expected, layout);
                    assert_reads_back(&path, &expected, !summary);
                    let (_, info) = read_mcap_with_info(&path, None).expect("reads");
                    assert_eq!(info.has_summary, summary);
                    assert_eq!(info.messages, 120);
                    assert_eq!(
                        info.compression.as_deref(),
                        match compression {
                            Some(Compression::Zstd) => Some("zstd"),
                            Some(Compression::Lz4) => Some("lz4"),
                            None => None,
                        }
                    );
                    if chunk_size == 300 {
                        // One or two messages a chunk.
                        assert!((60..=120).contains(&info.chunks), "{}", info.chunks);
                    }
                }
            }
        }
    }

    #[test]
    fn lookups_decompress_one_chunk_and_keep_it() {
        let dir = tempfile::tempdir().expect("a temporary directory");
        let path = dir.path().join("run.mcap");
        let expected = elements(100);
        write(
            &path,
            &expected,
            small_chunks(Some(Compression::Zstd), true),
        );
        let mut trace = McapTrace::open(&path, None).expect("opens");
        assert!(trace.blocks.len() > 5, "{} chunks", trace.blocks.len());
        assert!(
            trace.cache.is_none(),
            "the chunk list makes open read no chunk"
        );
        let t = expected[40].t;
        trace.get(t).expect("looks up");
        let block = trace.cache.as_ref().map(|cache| cache.block);
        assert!(block.is_some());
        // A neighbour in the same chunk is served from the cache.
        trace.get(expected[41].t).expect("looks up");
        assert_eq!(trace.cache.as_ref().map(|cache| cache.block), block);
        // A gap between chunks needs no chunk at all.
        let gap = (trace.blocks[1].last_t.expect("known") + 1..trace.blocks[2].first_t).next();
        if let Some(gap) = gap {
            assert_eq!(trace.get(gap).expect("looks up"), None);
            assert_eq!(trace.cache.as_ref().map(|cache| cache.block), block);
        }
        let debug = format!("{trace:?}");
        assert!(debug.contains("indexed_by_scan: false"), "{debug}");
    }

    #[test]
    fn an_empty_trace_reads_as_empty() {
        let dir = tempfile::tempdir().expect("a temporary directory");
        for summary in [true, false] {
            let path = dir.path().join("empty.mcap");
            write(&path, &[], small_chunks(Some(Compression::Zstd), summary));
            assert_reads_back(&path, &[], !summary);
            let trace = McapTrace::open(&path, None).expect("opens");
            assert_eq!(trace.t_range(), None);
        }
    }

    #[test]
    fn files_from_other_tools_read_back() {
        let dir = tempfile::tempdir().expect("a temporary directory");
        let expected = elements(80);
        let messages = foreign_messages(&expected);
        let layouts = [
            // Summary, chunks and message indexes but no chunk list: the
            // chunks are probed at open.
            (Foreign::default(), false),
            (
                Foreign {
                    compression: Some(Compression::Lz4),
                    other_channel: true,
                    ..Foreign::default()
                },
                false,
            ),
            (
                Foreign {
                    compression: None,
                    crcs: false,
                    ..Foreign::default()
                },
                false,
            ),
            // No chunks: the summary indexes no message, so the file is
            // scanned.
            (
                Foreign {
                    use_chunks: false,
                    ..Foreign::default()
                },
                true,
            ),
            (
                Foreign {
                    use_chunks: false,
                    other_channel: true,
                    summary: false,
                    ..Foreign::default()
                },
                true,
            ),
            (
                Foreign {
                    summary: false,
                    other_channel: true,
                    ..Foreign::default()
                },
                true,
            ),
        ];
        for (layout, by_scan) in layouts {
            let path = dir.path().join("foreign.mcap");
            write_foreign(&path, &messages, layout);
            assert_reads_back(&path, &expected, by_scan);
        }
    }

    #[test]
    fn messages_outside_chunks_are_read_in_runs() {
        let dir = tempfile::tempdir().expect("a temporary directory");
        let path = dir.path().join("plain.mcap");
        let expected = elements(4000);
        write_foreign(
            &path,
            &foreign_messages(&expected),
            Foreign {
                use_chunks: false,
                ..Foreign::default()
            },
        );
        let mut trace = McapTrace::open(&path, None).expect("opens");
        assert!(trace.indexed_by_scan());
        assert!(
            trace.blocks.len() > 1,
            "runs are bounded: {} blocks",
            trace.blocks.len()
        );
        assert!(
            trace
                .blocks
                .iter()
                .all(|block| block.kind == BlockKind::Records)
        );
        assert_lookups(&mut trace, &expected);
    }

    #[test]
    fn a_chunk_list_that_does_not_fit_is_ignored() {
        let dir = tempfile::tempdir().expect("a temporary directory");
        let path = dir.path().join("list.mcap");
        let expected = elements(60);
        let messages = foreign_messages(&expected);
        let options = WriteOptions::new().chunk_size(Some(1500));
        let file = std::fs::File::create(&path).expect("creates");
        let mut writer = options
            .create(std::io::BufWriter::new(file))
            .expect("a writer");
        let schema = writer
            .add_schema("E", "jsonschema", b"{}")
            .expect("a schema");
        let channel = writer
            .add_channel(schema, DEFAULT_TOPIC, "json", &BTreeMap::new())
            .expect("a channel");
        for (sequence, (log_time, data)) in messages.iter().enumerate() {
            let header = MessageHeader {
                channel_id: channel,
                sequence: sequence as u32,
                log_time: *log_time,
                publish_time: *log_time,
            };
            writer
                .write_to_known_channel(&header, data)
                .expect("writes");
        }
        // A list for another topic, and one that lies about this one.
        for (topic, chunks) in [("/elsewhere", "[]"), (DEFAULT_TOPIC, "[[0,1000,60,0,0]]")] {
            writer
                .write_metadata(&records::Metadata {
                    name: CHUNKS_METADATA.to_owned(),
                    metadata: BTreeMap::from([
                        ("topic".to_owned(), topic.to_owned()),
                        ("chunks".to_owned(), chunks.to_owned()),
                    ]),
                })
                .expect("writes");
        }
        writer.finish().expect("finishes");
        drop(writer);
        let mut trace = McapTrace::open(&path, None).expect("opens");
        assert!(!trace.indexed_by_scan());
        assert!(trace.blocks.len() > 1);
        assert!(trace.blocks.iter().all(|block| block.last_t.is_none()));
        assert_lookups(&mut trace, &expected);
    }

    #[test]
    fn other_topics_are_chosen_by_name() {
        let dir = tempfile::tempdir().expect("a temporary directory");
        let path = dir.path().join("robot.mcap");
        let expected = elements(30);
        let mut writer =
            TraceWriter::create(&path, TraceFormat::Mcap, Some("/robot/2"), None).expect("creates");
        for element in &expected {
            writer.write(element).expect("writes");
        }
        writer.finish().expect("finishes");
        let trace = read_mcap(&path, Some("/robot/2")).expect("reads");
        assert_eq!(json(&all(&trace)), json(&expected));
        let mut random = McapTrace::open(&path, Some("/robot/2")).expect("opens");
        assert_eq!(random.topic(), "/robot/2");
        assert_lookups(&mut random, &expected);
    }

    #[test]
    fn a_missing_topic_lists_the_topics_present() {
        let dir = tempfile::tempdir().expect("a temporary directory");
        for summary in [true, false] {
            let path = dir.path().join("topics.mcap");
            write_foreign(
                &path,
                &foreign_messages(&elements(3)),
                Foreign {
                    summary,
                    topic: "/robot/trace",
                    ..Foreign::default()
                },
            );
            let expected = "no channel has topic `/srtr/trace`; the topics present are `/camera`, `/robot/trace`";
            assert_eq!(error(read_mcap(&path, None)), expected);
            assert_eq!(error(McapTrace::open(&path, None)), expected);
        }
        let path = dir.path().join("none.mcap");
        let file = std::fs::File::create(&path).expect("creates");
        mcap::Writer::new(std::io::BufWriter::new(file))
            .expect("a writer")
            .finish()
            .expect("finishes");
        assert_eq!(
            error(read_mcap(&path, Some("/x"))),
            "no channel has topic `/x`: the file has no channels"
        );
    }

    #[test]
    fn encodings_are_checked() {
        let dir = tempfile::tempdir().expect("a temporary directory");
        let cases = [
            (
                Foreign {
                    message_encoding: "cdr",
                    ..Foreign::default()
                },
                "channel `/srtr/trace` has message encoding `cdr`: expected `json`",
            ),
            (
                Foreign {
                    schema_encoding: Some("protobuf"),
                    ..Foreign::default()
                },
                "channel `/srtr/trace` has a schema of encoding `protobuf`: expected `jsonschema`",
            ),
            (
                Foreign {
                    schema_encoding: None,
                    ..Foreign::default()
                },
                "channel `/srtr/trace` has no schema: expected one of encoding `jsonschema`",
            ),
        ];
        for (layout, expected) in cases {
            for summary in [true, false] {
                let path = dir.path().join("encoding.mcap");
                write_foreign(
                    &path,
                    &foreign_messages(&elements(3)),
                    Foreign { summary, ..layout },
                );
                let read = error(read_mcap(&path, None));
                let opened = error(McapTrace::open(&path, None));
                if summary {
                    assert_eq!(read, expected);
                    assert_eq!(opened, expected);
                } else {
                    // Found while scanning: the message names the chunk
                    // that holds the channel record.
                    assert_eq!(read, format!("chunk at byte 41: {expected}"));
                    assert_eq!(opened, read);
                }
            }
        }
    }

    #[test]
    fn two_channels_on_the_topic_are_refused() {
        let dir = tempfile::tempdir().expect("a temporary directory");
        let path = dir.path().join("two.mcap");
        let file = std::fs::File::create(&path).expect("creates");
        let mut writer = mcap::Writer::new(std::io::BufWriter::new(file)).expect("a writer");
        let schema = writer
            .add_schema("E", "jsonschema", b"{}")
            .expect("a schema");
        for encoding in ["json", "json "] {
            writer
                .add_channel(schema, DEFAULT_TOPIC, encoding, &BTreeMap::new())
                .expect("a channel");
        }
        writer.finish().expect("finishes");
        drop(writer);
        assert_eq!(
            error(read_mcap(&path, None)),
            "topic `/srtr/trace` has 2 channels (ids 1 and 2): expected one"
        );
    }

    #[test]
    fn bad_messages_are_named() {
        let dir = tempfile::tempdir().expect("a temporary directory");
        let good = |t: u64| {
            let element = element(t);
            (
                t,
                serde_json::to_vec(&TraceElement {
                    stamp: None,
                    ..element
                })
                .expect("JSON"),
            )
        };
        let cases: [(Messages, &str); 6] = [
            (
                vec![good(0), good(1), raw(2, r#"{"state": "A"}"#), good(3)],
                "message 3 (log_time 2): missing field `t`",
            ),
            (
                vec![good(0), raw(1, "not json"), good(2)],
                "message 2 (log_time 1): malformed JSON at column 2: expected ident",
            ),
            (
                vec![good(0), raw(1, r#"{"t": 1, "state": "A""#)],
                "message 2 (log_time 1): malformed JSON at column 21: EOF while parsing an object",
            ),
            (
                vec![good(0), raw(1, r#"{"t": -1, "state": "A"}"#)],
                "message 2 (log_time 1): invalid value: integer `-1`, expected u64",
            ),
            (
                vec![good(0), good(5), good(3)],
                "message 3 (log_time 3): t 3 after t 5: timesteps must increase strictly (message 2)",
            ),
            (
                vec![good(0), good(5), good(5)],
                "message 3 (log_time 5): t 5 appears twice: timesteps must increase strictly (message 2)",
            ),
        ];
        for (messages, expected) in cases {
            for summary in [true, false] {
                let path = dir.path().join("bad.mcap");
                write_foreign(
                    &path,
                    &messages,
                    Foreign {
                        summary,
                        ..Foreign::default()
                    },
                );
                assert_eq!(error(read_mcap(&path, None)), expected, "summary {summary}");
                // The random-access reader finds it at open or at the
                // lookup of its chunk.
                let found = McapTrace::open(&path, None)
                    .and_then(|mut trace| (0..7).try_for_each(|t| trace.get(t).map(drop)));
                assert_eq!(error(found), expected, "summary {summary}");
            }
        }
        // A message that is not an element but has a good `t` fails only
        // its own lookup.
        let path = dir.path().join("state.mcap");
        write_foreign(
            &path,
            &[good(0), raw(1, r#"{"t": 1, "inputs": 3}"#), good(2)],
            Foreign::default(),
        );
        assert_eq!(
            error(read_mcap(&path, None)),
            "message 2 (log_time 1): invalid type: integer `3`, expected a map"
        );
        let mut trace = McapTrace::open(&path, None).expect("opens");
        assert!(trace.get(0).expect("looks up").is_some());
        assert_eq!(
            error(trace.get(1)),
            "message 2 (log_time 1): invalid type: integer `3`, expected a map"
        );
        assert!(trace.get(2).expect("looks up").is_some());
    }

    #[test]
    fn chunks_out_of_order_are_found_at_open() {
        let dir = tempfile::tempdir().expect("a temporary directory");
        let path = dir.path().join("order.mcap");
        // One message a chunk: chunk 3 goes back in time.
        let messages: Messages = [0, 10, 5, 20]
            .into_iter()
            .map(|t| (t, serde_json::to_vec(&element(t)).expect("JSON")))
            .collect();
        write_foreign(
            &path,
            &messages,
            Foreign {
                chunk_size: Some(1),
                ..Foreign::default()
            },
        );
        assert_eq!(
            error(McapTrace::open(&path, None)),
            "message 3: t 5 after t 10: timesteps must increase strictly (message 2)"
        );
    }

    #[test]
    fn a_bad_magic_is_not_an_mcap() {
        let dir = tempfile::tempdir().expect("a temporary directory");
        let path = dir.path().join("text.mcap");
        std::fs::write(&path, "{\"t\": 0, \"state\": \"A\"}\n".repeat(10)).expect("writes");
        let expected = "not an MCAP file: it does not start with the MCAP magic bytes";
        assert_eq!(error(read_mcap(&path, None)), expected);
        assert_eq!(error(McapTrace::open(&path, None)), expected);
        std::fs::write(&path, b"\x89MC").expect("writes");
        assert_eq!(
            error(read_mcap(&path, None)),
            "truncated: 3 bytes is too short for an MCAP file"
        );
        let missing = dir.path().join("missing.mcap");
        let message = error(read_mcap(&missing, None));
        assert!(message.starts_with("cannot read the trace: "), "{message}");
    }

    #[test]
    fn every_truncation_is_an_error() {
        let dir = tempfile::tempdir().expect("a temporary directory");
        let source = dir.path().join("whole.mcap");
        write(
            &source,
            &elements(12),
            small_chunks(Some(Compression::Zstd), true),
        );
        let bytes = std::fs::read(&source).expect("reads");
        let path = dir.path().join("cut.mcap");
        for length in 0..bytes.len() {
            std::fs::write(&path, &bytes[..length]).expect("writes");
            let read = error(read_mcap(&path, None));
            let opened = error(McapTrace::open(&path, None));
            assert_eq!(read, opened);
            if length >= 45 {
                assert_eq!(
                    read,
                    "truncated or corrupt: the file does not end with the MCAP magic bytes (was the recording cut short?)",
                    "cut at {length}"
                );
            }
        }
    }

    /// The byte ranges of the chunks' compressed data.
    fn chunk_data(bytes: &[u8]) -> Vec<std::ops::Range<usize>> {
        let summary = mcap::Summary::read(bytes)
            .expect("a valid file")
            .expect("a summary");
        let mut ranges: Vec<std::ops::Range<usize>> = summary
            .chunk_indexes
            .iter()
            .map(|chunk| {
                let start = chunk.compressed_data_offset().expect("an offset") as usize;
                start..start + chunk.compressed_size as usize
            })
            .collect();
        ranges.sort_by_key(|range| range.start);
        ranges
    }

    #[test]
    fn a_flipped_byte_in_a_chunk_is_an_error() {
        let dir = tempfile::tempdir().expect("a temporary directory");
        let expected = elements(40);
        for compression in [None, Some(Compression::Zstd), Some(Compression::Lz4)] {
            let source = dir.path().join("whole.mcap");
            write(&source, &expected, small_chunks(compression, true));
            let bytes = std::fs::read(&source).expect("reads");
            let chunks = chunk_data(&bytes);
            assert!(chunks.len() > 2);
            let path = dir.path().join("flipped.mcap");
            let mut intact = 0;
            for position in chunks[1].clone() {
                let mut flipped = bytes.clone();
                flipped[position] ^= 0x20;
                std::fs::write(&path, &flipped).expect("writes");
                let read = error(read_mcap(&path, None));
                assert!(read.contains("corrupt"), "{read}");
                let mut trace = McapTrace::open(&path, None).expect("the summary is intact");
                let looked_up = expected
                    .iter()
                    .try_for_each(|element| trace.get(element.t).map(drop));
                if looked_up.is_ok() {
                    // Some bits of a zstd or lz4 frame do not change what
                    // it decompresses to (the window size, unused table
                    // bits, lz4's header flags): the chunk CRC then holds,
                    // and so does the data.
                    intact += 1;
                    assert_lookups(&mut trace, &expected);
                    continue;
                }
                let message = error(looked_up);
                assert!(
                    message.starts_with(&format!(
                        "chunk at byte {}: corrupt chunk",
                        trace.blocks[1].offset
                    )),
                    "{compression:?} at {position}: {message}"
                );
            }
            match compression {
                None => assert_eq!(intact, 0),
                Some(_) => assert!(intact * 20 < chunks[1].len(), "{compression:?}: {intact}"),
            }
        }
    }

    /// The mcap reader decodes a chunk no further than its declared
    /// uncompressed size: a chunk declaring 0 bytes read as empty, and the
    /// trace as one without its messages (exit 0). Without CRCs nothing else
    /// notices.
    #[test]
    fn a_chunk_declaring_the_wrong_uncompressed_size_is_an_error() {
        let dir = tempfile::tempdir().expect("a temporary directory");
        let expected = elements(40);
        let path = dir.path().join("sized.mcap");
        for compression in [None, Some(Compression::Zstd), Some(Compression::Lz4)] {
            write_foreign(
                &path,
                &foreign_messages(&expected),
                Foreign {
                    compression,
                    crcs: false,
                    ..Foreign::default()
                },
            );
            let bytes = std::fs::read(&path).expect("reads");
            let summary = mcap::Summary::read(&bytes)
                .expect("a valid file")
                .expect("a summary");
            let chunk = &summary.chunk_indexes[0];
            // Opcode, length, start and end time: then the size.
            let at = chunk.chunk_start_offset as usize + 1 + 8 + 16;
            let declared = |size: u64| {
                let mut bytes = bytes.clone();
                bytes[at..at + 8].copy_from_slice(&size.to_le_bytes());
                std::fs::write(&path, &bytes).expect("writes");
            };
            declared(0);
            let read = error(read_mcap(&path, None));
            assert!(
                read.contains("corrupt chunk: it declares 0 uncompressed bytes"),
                "{compression:?}: {read}"
            );
            // Opened at random: the probe of the chunk's first `t` finds
            // nothing (a foreign file has no chunk list), or the lookup does.
            let message = match McapTrace::open(&path, None) {
                Err(opening) => opening.to_string(),
                Ok(mut trace) => error(trace.get(expected[0].t)),
            };
            assert!(
                message.contains("corrupt chunk: it declares 0 uncompressed bytes")
                    || message.contains(&format!(
                        "chunk at byte {}: its index lists messages of channel 1, but it holds none",
                        chunk.chunk_start_offset
                    )),
                "{compression:?}: {message}"
            );
            if compression.is_none() {
                declared(chunk.uncompressed_size - 1);
                let read = error(read_mcap(&path, None));
                assert!(
                    read.contains(&format!(
                        "it declares {} uncompressed bytes but holds {}",
                        chunk.uncompressed_size - 1,
                        chunk.uncompressed_size
                    )),
                    "{read}"
                );
            }
        }
    }

    #[test]
    fn a_corrupt_summary_is_an_error() {
        let dir = tempfile::tempdir().expect("a temporary directory");
        let source = dir.path().join("whole.mcap");
        write(
            &source,
            &elements(40),
            small_chunks(Some(Compression::Zstd), true),
        );
        let bytes = std::fs::read(&source).expect("reads");
        let summary_start = le_u64(&bytes, bytes.len() - 28).expect("a footer") as usize;
        let path = dir.path().join("flipped.mcap");
        for position in (summary_start..bytes.len() - 12).step_by(5) {
            let mut flipped = bytes.clone();
            flipped[position] ^= 0x01;
            std::fs::write(&path, &flipped).expect("writes");
            let message = error(McapTrace::open(&path, None));
            assert!(message.contains("corrupt"), "at {position}: {message}");
        }
    }

    #[test]
    fn json_problems_and_leading_t() {
        assert_eq!(leading_t(br#"{"t":5,"state":"A"}"#), Some(5));
        assert_eq!(
            leading_t(b" {\n \"t\" : 18446744073709551615 }"),
            Some(u64::MAX)
        );
        assert_eq!(leading_t(br#"{"t":18446744073709551616}"#), None);
        assert_eq!(leading_t(br#"{"t":05,"state":"A"}"#), None);
        assert_eq!(leading_t(br#"{"t":5.0,"state":"A"}"#), None);
        assert_eq!(leading_t(br#"{"t":-5}"#), None);
        assert_eq!(leading_t(br#"{"state":"A","t":5}"#), None);
        assert_eq!(leading_t(b""), None);
        assert_eq!(message_t(br#"{"state":"A","t":5}"#), Ok(5));
        assert_eq!(message_t(br#"{"t":0}"#), Ok(0));
        assert_eq!(
            message_t(br#"{"t":5.0}"#),
            Err("invalid type: floating point `5.0`, expected u64".to_owned())
        );
        assert_eq!(
            message_t(br#"{"t":05}"#),
            Err("malformed JSON at column 7: invalid number".to_owned())
        );
        assert_eq!(
            message_t(b"[]"),
            Err("invalid length 0, expected struct OnlyT with 1 element".to_owned())
        );
        assert_eq!(
            parse_element(br#"{"t":1,"t":2,"state":"A"}"#),
            Err("duplicate field `t`".to_owned())
        );
    }

    /// Reads `bytes` as a trace through both readers; the result does not
    /// matter, only that there is one.
    fn read_anything(path: &Path, bytes: &[u8]) {
        std::fs::write(path, bytes).expect("writes");
        let _ = read_mcap(path, None);
        if let Ok(mut trace) = McapTrace::open(path, None) {
            for t in [0, 1, 2, 3, 10, 50, u64::MAX] {
                let _ = trace.get(t);
            }
        }
    }

    /// Valid files of several layouts, for mutating.
    fn valid_files() -> Vec<Vec<u8>> {
        let dir = tempfile::tempdir().expect("a temporary directory");
        let path = dir.path().join("valid.mcap");
        let expected = elements(20);
        let mut files = Vec::new();
        for compression in [None, Some(Compression::Zstd), Some(Compression::Lz4)] {
            for summary in [true, false] {
                write(&path, &expected, small_chunks(compression, summary));
                files.push(std::fs::read(&path).expect("reads"));
            }
            // Without CRCs, damage reaches the parsers.
            write_foreign(
                &path,
                &foreign_messages(&expected),
                Foreign {
                    compression,
                    crcs: false,
                    other_channel: true,
                    ..Foreign::default()
                },
            );
            files.push(std::fs::read(&path).expect("reads"));
        }
        write_foreign(
            &path,
            &foreign_messages(&expected),
            Foreign {
                use_chunks: false,
                crcs: false,
                ..Foreign::default()
            },
        );
        files.push(std::fs::read(&path).expect("reads"));
        files
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(300))]

        #[test]
        fn random_bytes_never_panic(mut bytes in proptest::collection::vec(any::<u8>(), 0..600), magic in any::<bool>()) {
            if magic && bytes.len() >= 16 {
                bytes[..8].copy_from_slice(MAGIC);
                let end = bytes.len() - 8;
                bytes[end..].copy_from_slice(MAGIC);
            }
            let dir = tempfile::tempdir().expect("a temporary directory");
            read_anything(&dir.path().join("random.mcap"), &bytes);
        }

        #[test]
        fn damaged_files_never_panic(
            file in 0usize..11,
            cut in any::<prop::sample::Index>(),
            flips in proptest::collection::vec((any::<prop::sample::Index>(), 1u8..=255), 0..4),
            truncate in any::<bool>(),
        ) {
            thread_local! {
                static FILES: Vec<Vec<u8>> = valid_files();
            }
            let mut bytes = FILES.with(|files| files[file % files.len()].clone());
            for (position, mask) in flips {
                let position = position.index(bytes.len());
                bytes[position] ^= mask;
            }
            if truncate {
                bytes.truncate(cut.index(bytes.len()));
            }
            let dir = tempfile::tempdir().expect("a temporary directory");
            read_anything(&dir.path().join("damaged.mcap"), &bytes);
        }
    }
}

#[cfg(test)]
mod fuzz_regressions {
    use super::*;

    /// Found by the `mcap_trace` fuzz target: a chunk header whose
    /// compression string claims ~2.9 GB made the `mcap` crate allocate it.
    #[test]
    fn a_huge_string_length_is_an_error_not_an_allocation() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../tests/fixtures/traces/fuzz-oom-chunk-string.mcap");
        let error = read_mcap(&path, None).expect_err("corrupt");
        assert!(error.message.contains("claims"), "{error}");
        let _ = McapTrace::open(&path, None);
    }
}
