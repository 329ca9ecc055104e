//! The MCAP file format as srtr reads it, for MCAP traces (`mcap.rs`) and
//! the MCAP storage of ROS 2 recordings (`ros2/recording.rs`) alike: an
//! open file ([`Source`]), its footer and summary section, records and
//! their bounds checked before the `mcap` crate parses them, and chunks
//! decompressed and CRC-checked, whole ([`decompress_chunk`]) or streamed
//! record by record ([`drive`] with [`block_reader`]: a probe decompresses
//! no more of a chunk than the record it wants). Nothing here knows what a
//! message holds.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{self, Read, Seek, SeekFrom};
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};

use mcap::records::{self, ChunkIndex, Record, op};
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};
use mcap::{MAGIC, McapError};

use super::TraceError;

/// Checks that every length-prefixed field of a record fits in its body,
/// before the `mcap` crate parses it: the crate reserves a string's length
/// up front, so a corrupt length of gigabytes would allocate gigabytes (found
/// by the `mcap_trace` fuzz target).
pub(super) fn lengths_fit(opcode: u8, body: &[u8]) -> Result<(), String> {
    struct Fields<'a> {
        rest: &'a [u8],
    }
    impl Fields<'_> {
        fn skip(&mut self, n: usize) -> Result<(), String> {
            if self.rest.len() < n {
                return Err("the record is shorter than its fields".to_owned());
            }
            self.rest = &self.rest[n..];
            Ok(())
        }
        fn length(&mut self) -> Result<usize, String> {
            let bytes: [u8; 4] = self
                .rest
                .get(..4)
                .and_then(|b| b.try_into().ok())
                .ok_or_else(|| "the record is shorter than its fields".to_owned())?;
            self.rest = &self.rest[4..];
            let n = u32::from_le_bytes(bytes) as usize;
            if n > self.rest.len() {
                return Err(format!(
                    "a field claims {n} bytes but the record has only {} left",
                    self.rest.len()
                ));
            }
            Ok(n)
        }
        fn string(&mut self) -> Result<(), String> {
            let n = self.length()?;
            self.skip(n)
        }
        /// A map of strings to strings, prefixed by its length in bytes.
        fn string_map(&mut self) -> Result<(), String> {
            let n = self.length()?;
            let mut inner = Fields {
                rest: &self.rest[..n],
            };
            while !inner.rest.is_empty() {
                inner.string()?;
                inner.string()?;
            }
            self.skip(n)
        }
        /// A map or array of fixed-size entries, prefixed by its length.
        fn block(&mut self) -> Result<(), String> {
            let n = self.length()?;
            self.skip(n)
        }
    }
    let mut f = Fields { rest: body };
    match opcode {
        op::HEADER => {
            f.string()?;
            f.string()
        }
        op::SCHEMA => {
            f.skip(2)?;
            f.string()?;
            f.string()?;
            f.block()
        }
        op::CHANNEL => {
            f.skip(4)?;
            f.string()?;
            f.string()?;
            f.string_map()
        }
        op::CHUNK => {
            f.skip(28)?;
            f.string()?;
            f.skip(8)
        }
        op::CHUNK_INDEX => {
            f.skip(32)?;
            f.block()?;
            f.skip(8)?;
            f.string()?;
            f.skip(16)
        }
        op::ATTACHMENT_INDEX => {
            f.skip(40)?;
            f.string()?;
            f.string()
        }
        op::STATISTICS => {
            f.skip(8 + 2 + 4 * 4 + 16)?;
            f.block()
        }
        op::METADATA => {
            f.string()?;
            f.string_map()
        }
        op::METADATA_INDEX => {
            f.skip(16)?;
            f.string()
        }
        op::MESSAGE_INDEX => {
            f.skip(2)?;
            f.block()
        }
        _ => Ok(()),
    }
}

/// `bytes` as a run of records whose fields all fit (see [`lengths_fit`]).
pub(super) fn records_fit(bytes: &[u8]) -> Result<(), String> {
    let mut rest = bytes;
    while !rest.is_empty() {
        if rest.len() < 9 {
            return Err("a record is cut short".to_owned());
        }
        let opcode = rest[0];
        let mut length = [0u8; 8];
        length.copy_from_slice(&rest[1..9]);
        let length = u64::from_le_bytes(length);
        let Some(body) = usize::try_from(length)
            .ok()
            .and_then(|n| rest.get(9..9usize.checked_add(n)?))
        else {
            return Err(format!(
                "a record claims {length} bytes, more than are left"
            ));
        };
        lengths_fit(opcode, body)?;
        rest = &rest[9 + body.len()..];
    }
    Ok(())
}

#[derive(Clone, Debug)]
pub(super) struct ChannelInfo {
    pub(super) id: u16,
    pub(super) topic: String,
    pub(super) message_encoding: String,
    pub(super) schema_id: u16,
}

impl From<records::Channel> for ChannelInfo {
    fn from(channel: records::Channel) -> Self {
        ChannelInfo {
            id: channel.id,
            topic: channel.topic,
            message_encoding: channel.message_encoding,
            schema_id: channel.schema_id,
        }
    }
}

#[derive(Clone, Debug)]
pub(super) struct SchemaInfo {
    pub(super) name: String,
    pub(super) encoding: String,
    /// The schema's text (a ROS 2 recording's message definition).
    pub(super) data: Vec<u8>,
}

/// An open MCAP file: the handle, its length and its path for messages.
/// The handle may be closed ([`Source::close`]) and is opened again at the
/// next read, so that a recording of many files holds few of them open.
#[derive(Debug)]
pub(super) struct Source {
    pub(super) path: PathBuf,
    pub(super) file: Option<File>,
    pub(super) len: u64,
}

/// `file`, opened again if it was closed; a file that is no longer the
/// length it had is an error, not a misread.
pub(super) fn reopened<'f>(
    file: &'f mut Option<File>,
    path: &Path,
    len: u64,
) -> Result<&'f mut File, TraceError> {
    if file.is_none() {
        let error =
            |io_error: io::Error| error_at(path, format!("cannot read the trace: {io_error}"));
        let opened = crate::source_file::open_regular(path).map_err(error)?;
        let now = opened.metadata().map_err(error)?.len();
        if now != len {
            return Err(error_at(
                path,
                format!("the file changed while it was read: it was {len} bytes, now {now}"),
            ));
        }
        *file = Some(opened);
    }
    file.as_mut()
        .ok_or_else(|| error_at(path, "cannot read the trace: the file is not open"))
}

impl Source {
    pub(super) fn open(path: &Path) -> Result<Source, TraceError> {
        let error =
            |io_error: io::Error| error_at(path, format!("cannot read the trace: {io_error}"));
        let file = crate::source_file::open_regular(path).map_err(error)?;
        let len = file.metadata().map_err(error)?.len();
        Ok(Source {
            path: path.to_owned(),
            file: Some(file),
            len,
        })
    }

    /// Closes the handle; the next read opens the file again.
    pub(super) fn close(&mut self) {
        self.file = None;
    }

    pub(super) fn error(&self, message: impl Into<String>) -> TraceError {
        error_at(&self.path, message)
    }

    pub(super) fn io_error(&self, io_error: io::Error) -> TraceError {
        self.error(format!("cannot read the trace: {io_error}"))
    }

    /// Reads `buf.len()` bytes at `offset`.
    pub(super) fn read_at(&mut self, offset: u64, buf: &mut [u8]) -> Result<(), TraceError> {
        let end = offset.saturating_add(buf.len() as u64);
        if end > self.len {
            return Err(self.error(format!(
                "truncated: the file ends at byte {}, before byte {end}",
                self.len
            )));
        }
        let file = reopened(&mut self.file, &self.path, self.len)?;
        let read = file
            .seek(SeekFrom::Start(offset))
            .and_then(|_| file.read_exact(buf));
        read.map_err(|io_error| self.io_error(io_error))
    }

    /// The largest decompressed chunk or record this reader agrees to
    /// allocate, so that a corrupt length cannot exhaust memory.
    pub(super) fn record_limit(&self) -> usize {
        const FLOOR: u64 = 64 << 20;
        const CEILING: u64 = 4 << 30;
        let limit = self.len.saturating_mul(32).clamp(FLOOR, CEILING);
        usize::try_from(limit).unwrap_or(usize::MAX)
    }
}

pub(super) fn error_at(path: &Path, message: impl Into<String>) -> TraceError {
    TraceError {
        path: path.to_owned(),
        line: None,
        message: message.into(),
    }
}

/// The fields of the footer srtr uses.
#[derive(Clone, Copy, Debug)]
pub(super) struct Footer {
    /// 0 when there is no summary section.
    pub(super) summary_start: u64,
    /// 0 when the writer computed none.
    pub(super) summary_crc: u32,
}

/// The footer record and the closing magic.
pub(super) const FOOTER_AND_MAGIC: u64 = 1 + 8 + 20 + 8;

/// Checks both magics and reads the footer.
pub(super) fn read_footer(source: &mut Source) -> Result<Footer, TraceError> {
    let head_length = source.len.min(MAGIC.len() as u64) as usize;
    let mut head = [0u8; 8];
    source.read_at(0, &mut head[..head_length])?;
    if head[..head_length] != MAGIC[..head_length] {
        return Err(source.error("not an MCAP file: it does not start with the MCAP magic bytes"));
    }
    if source.len < MAGIC.len() as u64 + FOOTER_AND_MAGIC {
        return Err(source.error(format!(
            "truncated: {} bytes is too short for an MCAP file",
            source.len
        )));
    }
    let footer_offset = source.len - FOOTER_AND_MAGIC;
    let mut tail = [0u8; FOOTER_AND_MAGIC as usize];
    source.read_at(footer_offset, &mut tail)?;
    if tail[29..] != *MAGIC {
        return Err(source.error(
            "truncated or corrupt: the file does not end with the MCAP magic bytes (was the recording cut short?)",
        ));
    }
    let (Some(20), Some(summary_start), Some(summary_crc)) =
        (le_u64(&tail, 1), le_u64(&tail, 9), le_u32(&tail, 25))
    else {
        return Err(source.error("corrupt: no footer record before the closing magic bytes"));
    };
    if tail[0] != op::FOOTER {
        return Err(source.error("corrupt: no footer record before the closing magic bytes"));
    }
    if summary_start != 0 && !(MAGIC.len() as u64..=footer_offset).contains(&summary_start) {
        return Err(source.error(format!(
            "corrupt footer: the summary would start at byte {summary_start}, outside the file"
        )));
    }
    Ok(Footer {
        summary_start,
        summary_crc,
    })
}

/// The summary records srtr uses, for [`McapTrace`] and the ROS 2
/// recordings' MCAP storage alike.
#[derive(Debug, Default)]
pub(super) struct SummaryData {
    pub(super) schemas: BTreeMap<u16, SchemaInfo>,
    pub(super) channels: BTreeMap<u16, ChannelInfo>,
    /// In file order.
    pub(super) chunk_indexes: Vec<ChunkIndex>,
    pub(super) statistics: Option<records::Statistics>,
    pub(super) metadata_indexes: Vec<records::MetadataIndex>,
    /// Where the data section ends: indexed records lie before it.
    pub(super) data_end: u64,
}

/// The summary section that `footer` points to, its CRC checked; `None`
/// when there is none.
pub(super) fn read_summary(
    source: &mut Source,
    footer: &Footer,
) -> Result<Option<SummaryData>, TraceError> {
    if footer.summary_start == 0 {
        return Ok(None);
    }
    // From the summary start to the footer's CRC field, inclusive.
    let end = source.len - MAGIC.len() as u64;
    let length = usize::try_from(end - footer.summary_start)
        .map_err(|_| source.error("the summary section is too large to read"))?;
    let mut bytes = vec![0; length];
    source.read_at(footer.summary_start, &mut bytes)?;
    if footer.summary_crc != 0 {
        let computed = crc32(&bytes[..length.saturating_sub(4)]);
        if computed != footer.summary_crc {
            return Err(source.error(format!(
                "corrupt summary section: CRC mismatch (stored {:08x}, computed {computed:08x})",
                footer.summary_crc
            )));
        }
    }
    let mut summary = SummaryData {
        data_end: footer.summary_start,
        ..SummaryData::default()
    };
    records_fit(&bytes).map_err(|m| {
        source.error(format!(
            "corrupt summary section (at byte {}): {m}",
            footer.summary_start
        ))
    })?;
    for record in mcap::read::LinearReader::sans_magic(&bytes) {
        let record = record.map_err(|mcap_error| {
            source.error(format!(
                "corrupt summary section (at byte {}): {}",
                footer.summary_start,
                describe(&mcap_error)
            ))
        })?;
        match record {
            Record::Schema { header, data } => {
                summary.schemas.insert(
                    header.id,
                    SchemaInfo {
                        name: header.name,
                        encoding: header.encoding,
                        data: data.into_owned(),
                    },
                );
            }
            Record::Channel(channel) => {
                summary.channels.insert(channel.id, channel.into());
            }
            Record::ChunkIndex(index) => summary.chunk_indexes.push(index),
            Record::Statistics(statistics) => summary.statistics = Some(statistics),
            Record::MetadataIndex(index) => summary.metadata_indexes.push(index),
            Record::Footer(_) => break,
            _ => {}
        }
    }
    summary
        .chunk_indexes
        .sort_by_key(|chunk| chunk.chunk_start_offset);
    Ok(Some(summary))
}

/// A chunk record's body: its records, decompressed and checked. Start
/// time (8), end time (8), uncompressed size (8), uncompressed CRC (4),
/// compression (a string), records (8-byte length, then the bytes).
pub(super) fn decompress_chunk(body: &[u8], limit: usize) -> Result<Vec<u8>, String> {
    let short = || "the chunk record is shorter than its fields".to_owned();
    let uncompressed_size = le_u64(body, 16).ok_or_else(short)?;
    let crc = le_u32(body, 24).ok_or_else(short)?;
    let name_length = le_u32(body, 28).ok_or_else(short)? as usize;
    let name = body.get(32..32 + name_length).ok_or_else(short)?;
    let records_at = 32 + name_length;
    let records_length = le_u64(body, records_at).ok_or_else(short)?;
    let compressed = usize::try_from(records_length)
        .ok()
        .and_then(|n| body.get(records_at + 8..(records_at + 8).checked_add(n)?))
        .ok_or_else(short)?;
    let size = usize::try_from(uncompressed_size)
        .ok()
        .filter(|&n| n <= limit)
        .ok_or_else(|| {
            format!("its uncompressed size {uncompressed_size} is more than this reader accepts")
        })?;
    let records = match name {
        b"" => compressed.to_vec(),
        b"zstd" => zstd::bulk::decompress(compressed, size)
            .map_err(|e| format!("it cannot be decompressed: {e}"))?,
        b"lz4" => {
            use std::io::Read;
            let mut out = Vec::with_capacity(size.min(64 << 20));
            let decoder = lz4::Decoder::new(compressed)
                .map_err(|e| format!("it cannot be decompressed: {e}"))?;
            decoder
                .take(size as u64 + 1)
                .read_to_end(&mut out)
                .map_err(|e| format!("it cannot be decompressed: {e}"))?;
            out
        }
        other => {
            return Err(format!(
                "it is compressed with `{}`, which srtr cannot read (it reads zstd and lz4)",
                String::from_utf8_lossy(other)
            ));
        }
    };
    if records.len() != size {
        return Err(format!(
            "it decompresses to {} bytes, but says {size}",
            records.len()
        ));
    }
    if crc != 0 {
        let computed = crc32(&records);
        if computed != crc {
            return Err(format!(
                "corrupt chunk: CRC mismatch (stored {crc:08x}, computed {computed:08x})"
            ));
        }
    }
    Ok(records)
}

/// Why [`drive`] stopped early.
pub(super) enum Halt {
    Mcap(McapError),
    Io(io::Error),
    Trace(TraceError),
}

impl Halt {
    /// The error, saying where (`place`) for the mcap crate's.
    pub(super) fn into_error(self, path: &Path, place: &str) -> TraceError {
        match self {
            Halt::Mcap(mcap_error) => error_at(path, format!("{place}: {}", describe(&mcap_error))),
            Halt::Io(io_error) => error_at(path, format!("cannot read the trace: {io_error}")),
            Halt::Trace(error) => error,
        }
    }
}

pub(super) type Visit<'v> = dyn FnMut(u8, &[u8]) -> Result<ControlFlow<()>, TraceError> + 'v;

/// Runs the sans-I/O `reader` over at most `remaining` bytes of `input`,
/// handing every record to `visit` until it breaks or the records end.
pub(super) fn drive(
    reader: &mut LinearReader,
    input: &mut dyn Read,
    mut remaining: u64,
    visit: &mut Visit<'_>,
) -> Result<(), Halt> {
    while let Some(event) = reader.next_event() {
        match event.map_err(Halt::Mcap)? {
            LinearReadEvent::ReadRequest(need) => {
                let want = usize::try_from(remaining).map_or(need, |remaining| need.min(remaining));
                let got = if want == 0 {
                    0
                } else {
                    read_some(input, reader.insert(want)).map_err(Halt::Io)?
                };
                reader.notify_read(got);
                remaining = remaining.saturating_sub(got as u64);
            }
            LinearReadEvent::Record { opcode, data } => {
                if visit(opcode, data).map_err(Halt::Trace)?.is_break() {
                    return Ok(());
                }
            }
        }
    }
    Ok(())
}

pub(super) fn read_some(input: &mut dyn Read, buf: &mut [u8]) -> io::Result<usize> {
    loop {
        match input.read(buf) {
            Err(io_error) if io_error.kind() == io::ErrorKind::Interrupted => {}
            result => return result,
        }
    }
}

/// A reader of whole records taken out of the file (no magic bytes),
/// decompressing chunks; `validate` checks chunk CRCs before yielding any
/// record of the chunk.
pub(super) fn block_reader(limit: usize, validate: bool) -> LinearReader {
    LinearReader::new_with_options(
        LinearReaderOptions::default()
            .with_skip_start_magic(true)
            .with_skip_end_magic(true)
            .with_prevalidate_chunk_crcs(validate)
            .with_record_length_limit(limit),
    )
}

/// The fields of a message record srtr uses.
pub(super) struct MessageRecord<'a> {
    pub(super) channel_id: u16,
    pub(super) log_time: u64,
    pub(super) data: &'a [u8],
}

impl<'a> MessageRecord<'a> {
    /// Channel id (2 bytes), sequence (4), log time (8), publish time (8),
    /// then the data.
    pub(super) fn parse(body: &'a [u8]) -> Option<MessageRecord<'a>> {
        Some(MessageRecord {
            channel_id: le_u16(body, 0)?,
            log_time: le_u64(body, 6)?,
            data: body.get(22..)?,
        })
    }
}

pub(super) fn le_u16(bytes: &[u8], at: usize) -> Option<u16> {
    Some(u16::from_le_bytes(bytes.get(at..at + 2)?.try_into().ok()?))
}

pub(super) fn le_u32(bytes: &[u8], at: usize) -> Option<u32> {
    Some(u32::from_le_bytes(bytes.get(at..at + 4)?.try_into().ok()?))
}

pub(super) fn le_u64(bytes: &[u8], at: usize) -> Option<u64> {
    Some(u64::from_le_bytes(bytes.get(at..at + 8)?.try_into().ok()?))
}

/// The mcap crate's error in words.
pub(super) fn describe(error: &McapError) -> String {
    match error {
        McapError::BadMagic => "bad magic bytes: not an MCAP file, or a corrupt one".to_owned(),
        McapError::BadFooter => {
            "corrupt: no footer record before the closing magic bytes".to_owned()
        }
        McapError::UnexpectedEof => "truncated: the file ends in the middle of a record".to_owned(),
        McapError::UnexpectedEoc => "corrupt chunk: it ends in the middle of a record".to_owned(),
        McapError::BadChunkCrc { saved, calculated } => {
            format!("corrupt chunk: CRC mismatch (stored {saved:08x}, computed {calculated:08x})")
        }
        McapError::BadDataCrc { saved, calculated } => format!(
            "corrupt data section: CRC mismatch (stored {saved:08x}, computed {calculated:08x})"
        ),
        McapError::BadSummaryCrc { saved, calculated } => format!(
            "corrupt summary section: CRC mismatch (stored {saved:08x}, computed {calculated:08x})"
        ),
        McapError::RecordTooLarge { opcode, len } => format!(
            "corrupt record (opcode {opcode:#04x}): its length {len} is more than the file can hold"
        ),
        McapError::ChunkTooLarge(len) => {
            format!("corrupt chunk: its size {len} is more than this reader accepts")
        }
        McapError::BadChunkLength { header, available } => format!(
            "corrupt chunk: it claims {header} bytes of data, but its record has {available}"
        ),
        McapError::BadSchemaLength { header, available } => format!(
            "corrupt schema: it claims {header} bytes of data, but its record has {available}"
        ),
        McapError::UnsupportedCompression(name) => format!(
            "the chunk is compressed with `{name}`, which srtr cannot read (it reads zstd and lz4)"
        ),
        McapError::DecompressionError(message) => {
            format!("corrupt chunk: it cannot be decompressed: {message}")
        }
        McapError::Parse(_) => "corrupt record: its fields cannot be read".to_owned(),
        // The sans-I/O readers do no I/O: their I/O errors come from a
        // decompressor (lz4 reports its errors so).
        McapError::Io(io_error) => {
            format!("corrupt chunk: it cannot be decompressed: {io_error}")
        }
        other => format!("corrupt MCAP: {other}"),
    }
}

/// CRC-32 (IEEE), as MCAP uses for its CRCs: `crc32fast`, which the
/// `mcap` crate already builds, with its table-slicing and SIMD paths (a
/// 768 KiB chunk in well under a millisecond, where a bytewise table took
/// about two).
pub(super) fn crc32(bytes: &[u8]) -> u32 {
    crc32fast::hash(bytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crc32_is_the_ieee_one() {
        assert_eq!(crc32(b""), 0);
        assert_eq!(crc32(b"123456789"), 0xCBF4_3926);
    }

    fn mcap_errors() -> Vec<McapError> {
        vec![
            McapError::BadMagic,
            McapError::BadFooter,
            McapError::UnexpectedEof,
            McapError::UnexpectedEoc,
            McapError::BadChunkCrc {
                saved: 1,
                calculated: 2,
            },
            McapError::BadDataCrc {
                saved: 1,
                calculated: 2,
            },
            McapError::BadSummaryCrc {
                saved: 1,
                calculated: 2,
            },
            McapError::RecordTooLarge { opcode: 5, len: 9 },
            McapError::ChunkTooLarge(9),
            McapError::BadChunkLength {
                header: 9,
                available: 2,
            },
            McapError::BadSchemaLength {
                header: 9,
                available: 2,
            },
            McapError::UnsupportedCompression("bz2".to_owned()),
            McapError::DecompressionError("bad frame".to_owned()),
            McapError::Io(io::Error::other("disk on fire")),
            McapError::BadIndex,
        ]
    }

    #[test]
    fn mcap_errors_read_as_sentences() {
        let described: Vec<String> = mcap_errors().iter().map(describe).collect();
        assert_eq!(
            described,
            [
                "bad magic bytes: not an MCAP file, or a corrupt one",
                "corrupt: no footer record before the closing magic bytes",
                "truncated: the file ends in the middle of a record",
                "corrupt chunk: it ends in the middle of a record",
                "corrupt chunk: CRC mismatch (stored 00000001, computed 00000002)",
                "corrupt data section: CRC mismatch (stored 00000001, computed 00000002)",
                "corrupt summary section: CRC mismatch (stored 00000001, computed 00000002)",
                "corrupt record (opcode 0x05): its length 9 is more than the file can hold",
                "corrupt chunk: its size 9 is more than this reader accepts",
                "corrupt chunk: it claims 9 bytes of data, but its record has 2",
                "corrupt schema: it claims 9 bytes of data, but its record has 2",
                "the chunk is compressed with `bz2`, which srtr cannot read (it reads zstd and lz4)",
                "corrupt chunk: it cannot be decompressed: bad frame",
                "corrupt chunk: it cannot be decompressed: disk on fire",
                "corrupt MCAP: Index offset and length didn't point to the expected record type",
            ]
        );
    }
}
