//! Writing a trace one element at a time, as a robot's recorder does once a
//! tick: JSON Lines or MCAP (SPEC §5), chosen by the file extension.
//!
//! The writer checks what the readers check — `t` strictly increasing, every
//! number finite — so that whatever it wrote reads back element for element
//! and bit for bit. Output is buffered: [`TraceWriter::finish`] flushes it and
//! reports the last errors, and dropping an unfinished writer finishes the
//! file as well as it can, ignoring errors (there is nobody to report them
//! to). The writer knows no machine: pass [`super::element_schema`] of the
//! machine so that MCAP tools see the inputs' types.
//!
//! MCAP output is one channel (`json` messages, a `jsonschema` schema) in
//! zstd chunks of about [`CHUNK_SIZE`] bytes. The writer cuts the chunks
//! itself and lists each chunk's range of `t` in a metadata record
//! ([`super::chunk_list`]), which lets [`super::McapTrace`] find a
//! timestep without decompressing anything but the chunk that holds it.

use std::collections::BTreeMap;
use std::fmt;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use mcap::records::{MessageHeader, Metadata};
use mcap::{Compression, WriteOptions, Writer};

use super::chunk_list::{CHUNKS_METADATA, ChunkEntry, DEFAULT_TOPIC};
use super::schema::generic_element_schema;
use super::sequence::order_problem;
use super::{TraceElement, TraceError, TraceValue};

/// The uncompressed size after which the writer starts a new MCAP chunk.
/// A lookup decompresses one chunk, so this bounds its cost; larger chunks
/// compress a little better.
pub const CHUNK_SIZE: u64 = 512 * 1024;

/// The bytes a message record adds to a chunk besides its data: opcode,
/// length, channel id, sequence, log time and publish time.
const MESSAGE_RECORD_OVERHEAD: u64 = 1 + 8 + 2 + 4 + 8 + 8;

/// The two trace formats of SPEC §5.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TraceFormat {
    Jsonl,
    Mcap,
}

impl TraceFormat {
    /// The format named by the extension of `path`, in any case: `.jsonl`
    /// (or `.ndjson`) or `.mcap`; `None` for anything else.
    pub fn from_path(path: &Path) -> Option<TraceFormat> {
        let extension = path.extension()?.to_str()?.to_ascii_lowercase();
        match extension.as_str() {
            "jsonl" | "ndjson" => Some(TraceFormat::Jsonl),
            "mcap" => Some(TraceFormat::Mcap),
            _ => None,
        }
    }
}

/// Writes a trace element by element; see the module documentation.
pub struct TraceWriter {
    path: PathBuf,
    format: TraceFormat,
    /// `None` once finished, or after a write failed half-way.
    sink: Option<Sink>,
    /// The `t` of the last element written.
    last_t: Option<u64>,
    /// How many elements have been written.
    written: u64,
    /// Reused for serializing each element.
    buffer: Vec<u8>,
}

enum Sink {
    Jsonl(BufWriter<File>),
    Mcap(Box<McapSink>),
}

/// How MCAP output is laid out. [`TraceWriter::create`] uses the default;
/// tests vary it to produce every kind of file the readers must handle.
#[derive(Clone, Copy, Debug)]
pub(crate) struct McapLayout {
    /// `None` writes uncompressed chunks.
    pub(crate) compression: Option<Compression>,
    /// See [`CHUNK_SIZE`].
    pub(crate) chunk_size: u64,
    /// Whether to write the summary section (and the chunk list in it).
    pub(crate) summary: bool,
}

impl Default for McapLayout {
    fn default() -> McapLayout {
        McapLayout {
            compression: Some(Compression::Zstd),
            chunk_size: CHUNK_SIZE,
            summary: true,
        }
    }
}

/// The state of MCAP output.
struct McapSink {
    writer: Writer<BufWriter<File>>,
    channel_id: u16,
    topic: String,
    layout: McapLayout,
    /// The chunks finished so far, in file order.
    chunks: Vec<ChunkEntry>,
    /// The messages of the chunk being written, if it has any.
    open: Option<ChunkEntry>,
    /// The uncompressed bytes of messages in the open chunk.
    open_bytes: u64,
    sequence: u32,
}

impl TraceWriter {
    /// Creates (or truncates) the trace at `path`. For MCAP, `topic` names
    /// the channel (default [`DEFAULT_TOPIC`]) and `schema` is its JSON
    /// Schema (default [`generic_element_schema`]); JSON Lines uses neither.
    pub fn create(
        path: &Path,
        format: TraceFormat,
        topic: Option<&str>,
        schema: Option<serde_json::Value>,
    ) -> Result<TraceWriter, TraceError> {
        TraceWriter::create_with(path, format, topic, schema, McapLayout::default())
    }

    #[allow(
        clippy::disallowed_methods,
        reason = "`trace export` and the recorder write a new trace where their caller says"
    )]
    pub(crate) fn create_with(
        path: &Path,
        format: TraceFormat,
        topic: Option<&str>,
        schema: Option<serde_json::Value>,
        layout: McapLayout,
    ) -> Result<TraceWriter, TraceError> {
        let error = |message: String| TraceError {
            path: path.to_owned(),
            line: None,
            message,
        };
        let file = File::create(path)
            .map_err(|io_error| error(format!("cannot create the trace: {io_error}")))?;
        let out = BufWriter::with_capacity(256 * 1024, file);
        let sink = match format {
            TraceFormat::Jsonl => Sink::Jsonl(out),
            TraceFormat::Mcap => Sink::Mcap(Box::new(
                McapSink::create(
                    out,
                    topic.unwrap_or(DEFAULT_TOPIC),
                    schema.unwrap_or_else(generic_element_schema),
                    layout,
                )
                .map_err(error)?,
            )),
        };
        Ok(TraceWriter {
            path: path.to_owned(),
            format,
            sink: Some(sink),
            last_t: None,
            written: 0,
            buffer: Vec::with_capacity(512),
        })
    }

    /// Appends `element`, whose `t` must be greater than the last one's.
    /// Nothing is written when the element is refused; after an I/O error
    /// the writer refuses everything, as the file may hold half an element.
    pub fn write(&mut self, element: &TraceElement) -> Result<(), TraceError> {
        let number = self.written + 1;
        let refuse = |writer: &TraceWriter, problem: String| {
            Err(writer.error(format!("element {number} (t {}): {problem}", element.t)))
        };
        if self.sink.is_none() {
            return refuse(
                self,
                "an earlier write failed; the trace is incomplete".to_owned(),
            );
        }
        let problem = self
            .last_t
            .and_then(|last_t| order_problem(last_t, element.t))
            .or_else(|| non_finite(element));
        if let Some(problem) = problem {
            return refuse(self, problem);
        }
        let log_time = match (&self.sink, log_time(element)) {
            (Some(Sink::Mcap(_)), Err(problem)) => return refuse(self, problem),
            (_, log_time) => log_time.unwrap_or(element.t),
        };
        self.buffer.clear();
        if let Err(json_error) = serde_json::to_writer(&mut self.buffer, element) {
            return refuse(self, format!("cannot serialize it: {json_error}"));
        }
        let written = match &mut self.sink {
            Some(Sink::Jsonl(out)) => {
                self.buffer.push(b'\n');
                out.write_all(&self.buffer)
                    .map_err(|io_error| format!("cannot write the trace: {io_error}"))
            }
            Some(Sink::Mcap(sink)) => sink.write(element.t, log_time, &self.buffer),
            None => Err("an earlier write failed; the trace is incomplete".to_owned()),
        };
        match written {
            Ok(()) => {
                self.last_t = Some(element.t);
                self.written = number;
                Ok(())
            }
            Err(problem) => {
                self.sink = None;
                refuse(self, problem)
            }
        }
    }

    /// Flushes everything and, for MCAP, writes the summary section.
    pub fn finish(mut self) -> Result<(), TraceError> {
        match self.sink.take() {
            Some(sink) => sink.finish().map_err(|message| self.error(message)),
            None => Err(self.error("an earlier write failed; the trace is incomplete")),
        }
    }

    fn error(&self, message: impl Into<String>) -> TraceError {
        TraceError {
            path: self.path.clone(),
            line: None,
            message: message.into(),
        }
    }
}

impl Drop for TraceWriter {
    /// Finishes the file if [`TraceWriter::finish`] was not called. Errors
    /// are ignored: call `finish` to see them.
    fn drop(&mut self) {
        if let Some(sink) = self.sink.take() {
            let _ = sink.finish();
        }
    }
}

impl fmt::Debug for TraceWriter {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("TraceWriter")
            .field("path", &self.path)
            .field("format", &self.format)
            .field("last_t", &self.last_t)
            .field("written", &self.written)
            .field("finished", &self.sink.is_none())
            .finish()
    }
}

impl Sink {
    fn finish(self) -> Result<(), String> {
        match self {
            Sink::Jsonl(mut out) => out
                .flush()
                .map_err(|io_error| format!("cannot write the trace: {io_error}")),
            Sink::Mcap(sink) => sink.finish(),
        }
    }
}

impl McapSink {
    fn create(
        out: BufWriter<File>,
        topic: &str,
        schema: serde_json::Value,
        layout: McapLayout,
    ) -> Result<McapSink, String> {
        let mut options = WriteOptions::new()
            .compression(layout.compression)
            .library(concat!("srtr-core/", env!("CARGO_PKG_VERSION")))
            // The writer cuts chunks itself, to know what each one holds.
            .chunk_size(None)
            // Compress on the caller's thread: worker threads (the default
            // is one a core) would compete with the robot's own and hold
            // large job buffers, for little gain on chunks this small.
            .compression_threads(0);
        if !layout.summary {
            options = options
                .emit_summary_records(false)
                .emit_summary_offsets(false);
        }
        let mut writer = options.create(out).map_err(mcap_write_error)?;
        let name = schema
            .get("title")
            .and_then(serde_json::Value::as_str)
            .unwrap_or("TraceElement")
            .to_owned();
        let schema_data = serde_json::to_vec(&schema)
            .map_err(|json_error| format!("cannot serialize the schema: {json_error}"))?;
        let schema_id = writer
            .add_schema(&name, "jsonschema", &schema_data)
            .map_err(mcap_write_error)?;
        let channel_id = writer
            .add_channel(schema_id, topic, "json", &BTreeMap::new())
            .map_err(mcap_write_error)?;
        Ok(McapSink {
            writer,
            channel_id,
            topic: topic.to_owned(),
            layout,
            chunks: Vec::new(),
            open: None,
            open_bytes: 0,
            sequence: 0,
        })
    }

    /// Writes one message; any error is an I/O error.
    fn write(&mut self, t: u64, log_time: u64, data: &[u8]) -> Result<(), String> {
        self.writer
            .write_to_known_channel(
                &MessageHeader {
                    channel_id: self.channel_id,
                    sequence: self.sequence,
                    log_time,
                    publish_time: log_time,
                },
                data,
            )
            .map_err(mcap_write_error)?;
        self.sequence = self.sequence.wrapping_add(1);
        match &mut self.open {
            Some(entry) => {
                entry.last_t = t;
                entry.messages += 1;
                entry.start_time = entry.start_time.min(log_time);
                entry.end_time = entry.end_time.max(log_time);
            }
            None => {
                self.open = Some(ChunkEntry {
                    first_t: t,
                    last_t: t,
                    messages: 1,
                    start_time: log_time,
                    end_time: log_time,
                });
            }
        }
        self.open_bytes += MESSAGE_RECORD_OVERHEAD + data.len() as u64;
        if self.open_bytes >= self.layout.chunk_size {
            self.close_chunk()?;
        }
        Ok(())
    }

    /// Ends the chunk being written, if it holds any message.
    fn close_chunk(&mut self) -> Result<(), String> {
        if let Some(entry) = self.open.take() {
            // `flush` ends the chunk (and flushes the file buffer).
            self.writer.flush().map_err(mcap_write_error)?;
            self.chunks.push(entry);
            self.open_bytes = 0;
        }
        Ok(())
    }

    fn finish(mut self) -> Result<(), String> {
        self.close_chunk()?;
        if self.layout.summary {
            let chunks: Vec<[u64; 5]> = self.chunks.iter().map(|entry| entry.to_array()).collect();
            let chunks = serde_json::to_string(&chunks)
                .map_err(|json_error| format!("cannot serialize the chunk list: {json_error}"))?;
            let metadata = BTreeMap::from([
                ("topic".to_owned(), self.topic.clone()),
                ("chunks".to_owned(), chunks),
            ]);
            self.writer
                .write_metadata(&Metadata {
                    name: CHUNKS_METADATA.to_owned(),
                    metadata,
                })
                .map_err(mcap_write_error)?;
        }
        self.writer.finish().map_err(mcap_write_error)?;
        self.writer
            .into_inner()
            .flush()
            .map_err(|io_error| format!("cannot write the trace: {io_error}"))
    }
}

/// The MCAP log time of `element`: its stamp in nanoseconds, or `t` when it
/// has no stamp (SPEC §5).
pub(crate) fn log_time(element: &TraceElement) -> Result<u64, String> {
    // The largest f64 below 2^64, so that the conversion cannot saturate.
    const LIMIT: f64 = 18_446_744_073_709_549_568.0;
    match element.stamp {
        None => Ok(element.t),
        Some(stamp) if stamp >= 0.0 && stamp * 1e9 <= LIMIT => Ok((stamp * 1e9).round() as u64),
        Some(stamp) => Err(format!(
            "`stamp` {stamp} cannot be an MCAP log time: expected a non-negative number of seconds below 1.8e10"
        )),
    }
}

/// Names the first value of `element` that JSON cannot represent (NaN or
/// an infinity, which serde_json would silently write as `null`).
fn non_finite(element: &TraceElement) -> Option<String> {
    for (kind, values) in [("input", &element.inputs), ("var", &element.vars)] {
        for (name, value) in values {
            let finite = match value {
                TraceValue::Num(x) => x.is_finite(),
                TraceValue::Vec2([x, y]) => x.is_finite() && y.is_finite(),
                TraceValue::Bool(_) | TraceValue::Other(_) => true,
            };
            if !finite {
                return Some(format!(
                    "{kind} `{name}` is {}, which JSON cannot represent",
                    show(value)
                ));
            }
        }
    }
    match element.stamp {
        Some(stamp) if !stamp.is_finite() => {
            Some(format!("`stamp` is {stamp}, which JSON cannot represent"))
        }
        _ => None,
    }
}

fn show(value: &TraceValue) -> String {
    match value {
        TraceValue::Num(x) => x.to_string(),
        TraceValue::Vec2([x, y]) => format!("[{x}, {y}]"),
        TraceValue::Bool(b) => b.to_string(),
        TraceValue::Other(other) => other.to_string(),
    }
}

fn mcap_write_error(error: mcap::McapError) -> String {
    match error {
        mcap::McapError::Io(io_error) => format!("cannot write the trace: {io_error}"),
        other => format!("cannot write the trace: {other}"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::trace::{McapTrace, read_jsonl, read_mcap};

    fn element(t: u64, stamp: Option<f64>) -> TraceElement {
        TraceElement {
            t,
            state: "GOTO".to_owned(),
            inputs: BTreeMap::from([
                ("ballLoc".to_owned(), TraceValue::Vec2([30.0, 0.1 + 0.2])),
                ("time".to_owned(), TraceValue::Num(t as f64 * 1e-300)),
                ("seen".to_owned(), TraceValue::Bool(t.is_multiple_of(2))),
            ]),
            vars: BTreeMap::from([("lastKick".to_owned(), TraceValue::Num(-0.0))]),
            stamp,
        }
    }

    fn json(elements: &[TraceElement]) -> Vec<String> {
        elements
            .iter()
            .map(|element| serde_json::to_string(element).expect("serializes"))
            .collect()
    }

    #[test]
    fn formats_come_from_the_extension() {
        let format = |path: &str| TraceFormat::from_path(Path::new(path));
        assert_eq!(format("runs/a.jsonl"), Some(TraceFormat::Jsonl));
        assert_eq!(format("a.NDJSON"), Some(TraceFormat::Jsonl));
        assert_eq!(format("a.MCAP"), Some(TraceFormat::Mcap));
        for path in ["a.json", "a", "a.mcap.gz", ".jsonl/x", "mcap"] {
            assert_eq!(format(path), None, "{path}");
        }
    }

    #[test]
    fn jsonl_is_one_serde_line_per_element() {
        let dir = tempfile::tempdir().expect("a temporary directory");
        let path = dir.path().join("run.jsonl");
        let elements = [element(0, None), element(3, Some(0.25)), element(4, None)];
        let mut writer =
            TraceWriter::create(&path, TraceFormat::Jsonl, None, None).expect("creates");
        for element in &elements {
            writer.write(element).expect("writes");
        }
        writer.finish().expect("finishes");
        let text = std::fs::read_to_string(&path).expect("reads");
        let lines: Vec<String> = text.lines().map(str::to_owned).collect();
        assert_eq!(lines, json(&elements));
        assert!(text.ends_with('\n'));
        let trace = read_jsonl(&path).expect("reads back");
        let read: Vec<TraceElement> = trace.iter().cloned().collect();
        assert_eq!(json(&read), json(&elements));
    }

    #[test]
    fn timesteps_must_increase() {
        let dir = tempfile::tempdir().expect("a temporary directory");
        for format in [TraceFormat::Jsonl, TraceFormat::Mcap] {
            let path = dir.path().join("run");
            let mut writer = TraceWriter::create(&path, format, None, None).expect("creates");
            writer.write(&element(5, None)).expect("writes");
            let error = writer.write(&element(5, None)).expect_err("5 twice");
            assert_eq!(
                error.message,
                "element 2 (t 5): t 5 appears twice: timesteps must increase strictly"
            );
            let error = writer.write(&element(2, None)).expect_err("2 after 5");
            assert_eq!(
                error.message,
                "element 2 (t 2): t 2 after t 5: timesteps must increase strictly"
            );
            // A refused element leaves the writer usable.
            writer.write(&element(6, None)).expect("writes");
            writer.finish().expect("finishes");
        }
    }

    #[test]
    fn numbers_must_be_finite() {
        let dir = tempfile::tempdir().expect("a temporary directory");
        let path = dir.path().join("run.jsonl");
        let mut writer =
            TraceWriter::create(&path, TraceFormat::Jsonl, None, None).expect("creates");
        let mut bad = element(1, None);
        bad.inputs
            .insert("ballLoc".to_owned(), TraceValue::Vec2([f64::NAN, 1.0]));
        assert_eq!(
            writer.write(&bad).expect_err("NaN").message,
            "element 1 (t 1): input `ballLoc` is [NaN, 1], which JSON cannot represent"
        );
        let mut bad = element(1, None);
        bad.vars
            .insert("lastKick".to_owned(), TraceValue::Num(f64::NEG_INFINITY));
        assert_eq!(
            writer.write(&bad).expect_err("-inf").message,
            "element 1 (t 1): var `lastKick` is -inf, which JSON cannot represent"
        );
        let bad = element(1, Some(f64::INFINITY));
        assert_eq!(
            writer.write(&bad).expect_err("inf").message,
            "element 1 (t 1): `stamp` is inf, which JSON cannot represent"
        );
        writer.finish().expect("finishes");
        assert_eq!(std::fs::read_to_string(&path).expect("reads"), "");
    }

    #[test]
    fn mcap_stamps_must_be_log_times() {
        let dir = tempfile::tempdir().expect("a temporary directory");
        let path = dir.path().join("run.mcap");
        let mut writer =
            TraceWriter::create(&path, TraceFormat::Mcap, None, None).expect("creates");
        let error = writer
            .write(&element(1, Some(-1.0)))
            .expect_err("negative stamp");
        assert_eq!(
            error.message,
            "element 1 (t 1): `stamp` -1 cannot be an MCAP log time: expected a non-negative number of seconds below 1.8e10"
        );
        writer.write(&element(1, Some(2.5))).expect("writes");
        writer.finish().expect("finishes");
        assert_eq!(read_mcap(&path, None).expect("reads").len(), 1);
    }

    #[test]
    fn log_times_are_stamps_in_nanoseconds_or_t() {
        assert_eq!(log_time(&element(7, None)), Ok(7));
        assert_eq!(log_time(&element(7, Some(1.5))), Ok(1_500_000_000));
        assert_eq!(log_time(&element(7, Some(0.1 + 0.2))), Ok(300_000_000));
        assert_eq!(log_time(&element(7, Some(0.0))), Ok(0));
        assert!(log_time(&element(7, Some(2e10))).is_err());
    }

    #[test]
    fn mcap_has_one_json_channel_with_the_schema() {
        let dir = tempfile::tempdir().expect("a temporary directory");
        let path = dir.path().join("run.mcap");
        let schema = serde_json::json!({ "title": "Attacker", "type": "object" });
        let mut writer = TraceWriter::create(
            &path,
            TraceFormat::Mcap,
            Some("/robot/trace"),
            Some(schema.clone()),
        )
        .expect("creates");
        writer.write(&element(0, None)).expect("writes");
        writer.write(&element(9, Some(4.0))).expect("writes");
        writer.finish().expect("finishes");

        let bytes = std::fs::read(&path).expect("reads");
        let summary = mcap::Summary::read(&bytes)
            .expect("a valid MCAP")
            .expect("with a summary");
        assert_eq!(summary.channels.len(), 1);
        let channel = summary.channels.values().next().expect("one channel");
        assert_eq!(channel.topic, "/robot/trace");
        assert_eq!(channel.message_encoding, "json");
        let channel_schema = channel.schema.as_ref().expect("a schema");
        assert_eq!(channel_schema.name, "Attacker");
        assert_eq!(channel_schema.encoding, "jsonschema");
        let data: serde_json::Value =
            serde_json::from_slice(&channel_schema.data).expect("JSON schema data");
        assert_eq!(data, schema);
        let messages: Vec<(u64, Vec<u8>)> = mcap::MessageStream::new(&bytes)
            .expect("streams")
            .map(|message| {
                let message = message.expect("a message");
                (message.log_time, message.data.into_owned())
            })
            .collect();
        assert_eq!(messages.len(), 2);
        assert_eq!(messages[0].0, 0);
        assert_eq!(messages[1].0, 4_000_000_000);
        assert_eq!(
            String::from_utf8(messages[1].1.clone()).expect("UTF-8"),
            json(&[element(9, Some(4.0))])[0]
        );
        let chunks = summary
            .chunk_indexes
            .iter()
            .map(|chunk| chunk.compression.as_str())
            .collect::<Vec<_>>();
        assert_eq!(chunks, ["zstd"]);
        assert!(
            summary
                .metadata_indexes
                .iter()
                .any(|index| index.name == CHUNKS_METADATA)
        );
    }

    #[test]
    fn the_generic_schema_is_the_default() {
        let dir = tempfile::tempdir().expect("a temporary directory");
        let path = dir.path().join("run.mcap");
        let writer = TraceWriter::create(&path, TraceFormat::Mcap, None, None).expect("creates");
        writer.finish().expect("finishes");
        let bytes = std::fs::read(&path).expect("reads");
        let summary = mcap::Summary::read(&bytes)
            .expect("a valid MCAP")
            .expect("with a summary");
        let channel = summary.channels.values().next().expect("one channel");
        assert_eq!(channel.topic, DEFAULT_TOPIC);
        let schema = channel.schema.as_ref().expect("a schema");
        assert_eq!(schema.name, "TraceElement");
        let data: serde_json::Value = serde_json::from_slice(&schema.data).expect("JSON");
        assert_eq!(data, generic_element_schema());
        assert!(read_mcap(&path, None).expect("reads").is_empty());
    }

    #[test]
    fn chunks_are_cut_at_the_chunk_size_and_listed() {
        let dir = tempfile::tempdir().expect("a temporary directory");
        let path = dir.path().join("run.mcap");
        let layout = McapLayout {
            chunk_size: 1000,
            ..McapLayout::default()
        };
        let mut writer = TraceWriter::create_with(&path, TraceFormat::Mcap, None, None, layout)
            .expect("creates");
        for t in 0..40 {
            writer.write(&element(t * 2, None)).expect("writes");
        }
        writer.finish().expect("finishes");
        let bytes = std::fs::read(&path).expect("reads");
        let summary = mcap::Summary::read(&bytes)
            .expect("a valid MCAP")
            .expect("with a summary");
        assert!(
            summary.chunk_indexes.len() > 5,
            "{}",
            summary.chunk_indexes.len()
        );
        // The first chunk also holds the schema and the channel.
        for chunk in &summary.chunk_indexes[1..] {
            // One message past the size at most.
            assert!(chunk.uncompressed_size < 1000 + 600, "{chunk:?}");
        }
        let index = summary
            .metadata_indexes
            .iter()
            .find(|index| index.name == CHUNKS_METADATA)
            .expect("the chunk list");
        let metadata = mcap::read::metadata(&bytes, index).expect("reads");
        assert_eq!(metadata.metadata["topic"], DEFAULT_TOPIC);
        let chunks: Vec<[u64; 5]> =
            serde_json::from_str(&metadata.metadata["chunks"]).expect("a list");
        assert_eq!(chunks.len(), summary.chunk_indexes.len());
        let mut next_t = 0;
        for (entry, chunk) in chunks.iter().zip(&summary.chunk_indexes) {
            let entry = ChunkEntry::from_array(*entry);
            assert_eq!(entry.first_t, next_t);
            assert_eq!(entry.last_t, next_t + (entry.messages - 1) * 2);
            assert_eq!(entry.start_time, chunk.message_start_time);
            assert_eq!(entry.end_time, chunk.message_end_time);
            next_t = entry.last_t + 2;
        }
        assert_eq!(next_t, 80);
    }

    #[test]
    fn dropping_a_writer_finishes_the_file() {
        let dir = tempfile::tempdir().expect("a temporary directory");
        let elements = [element(1, None), element(2, Some(1.0))];
        for name in ["run.jsonl", "run.mcap"] {
            let path = dir.path().join(name);
            let format = TraceFormat::from_path(&path).expect("a trace path");
            let mut writer = TraceWriter::create(&path, format, None, None).expect("creates");
            for element in &elements {
                writer.write(element).expect("writes");
            }
            drop(writer);
            let trace = match format {
                TraceFormat::Jsonl => read_jsonl(&path),
                TraceFormat::Mcap => read_mcap(&path, None),
            }
            .expect("the dropped writer's file reads");
            let read: Vec<TraceElement> = trace.iter().cloned().collect();
            assert_eq!(json(&read), json(&elements));
        }
        let path = dir.path().join("run.mcap");
        let mut trace = McapTrace::open(&path, None).expect("opens");
        assert_eq!(trace.get(2).expect("reads"), Some(elements[1].clone()));
    }

    #[test]
    fn creating_in_a_missing_directory_fails() {
        let dir = tempfile::tempdir().expect("a temporary directory");
        let path = dir.path().join("missing").join("run.mcap");
        let error =
            TraceWriter::create(&path, TraceFormat::Mcap, None, None).expect_err("no directory");
        assert!(
            error.message.starts_with("cannot create the trace: "),
            "{}",
            error.message
        );
    }

    #[test]
    fn debug_shows_the_state() {
        let dir = tempfile::tempdir().expect("a temporary directory");
        let path = dir.path().join("run.jsonl");
        let mut writer =
            TraceWriter::create(&path, TraceFormat::Jsonl, None, None).expect("creates");
        writer.write(&element(4, None)).expect("writes");
        let debug = format!("{writer:?}");
        assert!(debug.contains("last_t: Some(4)"), "{debug}");
        assert!(debug.contains("written: 1"), "{debug}");
    }
}
