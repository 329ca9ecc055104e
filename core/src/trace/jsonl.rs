//! Reading a JSON Lines trace (SPEC §5), one element a line: fully into
//! memory ([`read_jsonl`]), or through an index of lines ([`JsonlTrace`]).
//!
//! Each line is parsed straight into a [`TraceElement`]; only when that fails
//! is the line parsed again as a plain JSON value, to say which field is
//! missing or ill-typed in words rather than in serde's. Blank lines are
//! skipped, a UTF-8 byte order mark and CRLF line ends are accepted. Whether
//! the states and inputs fit a machine is not checked here: the reader knows
//! no machine.
//!
//! [`JsonlTrace::open`] reads the file once, keeping for each element only
//! its `t`, where its line starts and how long it is; a line is parsed in
//! full only when [`JsonlTrace::get`] asks for it. Opening checks what
//! [`read_jsonl`] checks, with the same messages, except for values nested in
//! `inputs` and `vars`, which are only skipped (a number too large for an
//! `f64` among them is reported by `get`, naming the line).

use std::fmt;
use std::fs::File;
use std::io::{BufRead, BufReader, Read, Seek, SeekFrom};
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use serde::Deserialize;
use serde::de::{self, Deserializer, IgnoredAny, MapAccess, Visitor};
use serde_json::Value;

use super::scan::{self, Field, Scan};
use super::sequence::order_problem;
use super::{Trace, TraceElement, TraceError};
use crate::source_file::TRACE_LINE_CAP;

/// Reads and parses the JSON Lines trace at `path`.
pub fn read_jsonl(path: &Path) -> Result<Trace, TraceError> {
    let read = || -> std::io::Result<Vec<u8>> {
        let mut bytes = Vec::new();
        crate::source_file::open_regular(path)?.read_to_end(&mut bytes)?;
        Ok(bytes)
    };
    let bytes = read().map_err(|error| TraceError {
        path: path.to_owned(),
        line: None,
        message: format!("cannot read the trace: {error}"),
    })?;
    let text = std::str::from_utf8(&bytes).map_err(|error| {
        let valid = &bytes[..error.valid_up_to()];
        let line_start = valid
            .iter()
            .rposition(|&byte| byte == b'\n')
            .map_or(0, |newline| newline + 1);
        TraceError {
            path: path.to_owned(),
            line: Some(valid.iter().filter(|&&byte| byte == b'\n').count() + 1),
            message: format!(
                "invalid UTF-8 at byte {} of the line: a trace must be UTF-8 text",
                valid.len() - line_start + 1
            ),
        }
    })?;
    parse_jsonl(path, text)
}

/// Parses `text` as a JSON Lines trace; `path` names it in errors.
pub fn parse_jsonl(path: &Path, text: &str) -> Result<Trace, TraceError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut elements: Vec<TraceElement> = Vec::new();
    let mut previous_line = 0;
    for (index, line) in text.split('\n').enumerate() {
        let line_number = index + 1;
        let error = |message: String| TraceError {
            path: path.to_owned(),
            line: Some(line_number),
            message,
        };
        if line.len() as u64 >= TRACE_LINE_CAP {
            return Err(error(line_too_long()));
        }
        let line = line.strip_suffix('\r').unwrap_or(line);
        if line.trim().is_empty() {
            continue;
        }
        let element = parse_element(line).map_err(error)?;
        if let Some(previous) = elements.last()
            && let Some(problem) = order_problem(previous.t, element.t)
        {
            return Err(error(format!("{problem} (line {previous_line})")));
        }
        previous_line = line_number;
        elements.push(element);
    }
    // The loop has already checked the order, with line numbers.
    Trace::from_elements(path, elements)
}

fn line_too_long() -> String {
    format!(
        "the line is longer than {} MiB, the most one element may be",
        TRACE_LINE_CAP >> 20
    )
}

/// A JSON Lines trace opened for random access by `t`: see the module
/// documentation. The file stays open; a lookup reads one line.
pub struct JsonlTrace {
    path: PathBuf,
    file: File,
    /// `(t, byte offset, length)` of each element's line, in order of `t`;
    /// the length leaves out the line end. Shared by every reader of the
    /// file ([`JsonlTrace::another_reader`]).
    index: Arc<[(u64, u64, u32)]>,
    /// `(i, n)`: `n` lines before element `i`, and before every later element
    /// up to the next entry, are blank. Empty when no line is blank.
    blanks: Arc<[(usize, usize)]>,
    /// The bytes of the file from `window_start` on, as last read: the
    /// line asked for and, in a walk in order, up to [`WINDOW`] of the lines
    /// after it, so that the walk reads the file in large blocks, not a
    /// line at a time (a lookup out of order reads its line alone).
    window: Vec<u8>,
    window_start: u64,
    /// The element after the one last read: asked for next, it is a walk.
    next: usize,
}

/// How much of the file one read takes in when a walk in order reaches the
/// end of the window: one read per 256 KiB.
const WINDOW: usize = 256 * 1024;

/// The fields of an element, checked for their types without being kept:
/// what the index asks of a line that [`scan::element`] does not take (it
/// takes most, faster; `Head` takes more: escapes, any number).
#[derive(Deserialize)]
#[allow(dead_code)] // Read only to check the types.
struct Head {
    t: u64,
    state: AnyString,
    #[serde(default)]
    inputs: AnyObject,
    #[serde(default)]
    vars: AnyObject,
    #[serde(default)]
    stamp: Option<f64>,
}

/// A JSON string, not kept.
struct AnyString;

impl<'de> Deserialize<'de> for AnyString {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<AnyString, D::Error> {
        struct StringVisitor;
        impl Visitor<'_> for StringVisitor {
            type Value = AnyString;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("a string")
            }
            fn visit_str<E: de::Error>(self, _: &str) -> Result<AnyString, E> {
                Ok(AnyString)
            }
        }
        deserializer.deserialize_str(StringVisitor)
    }
}

/// A JSON object, whatever its values, not kept.
#[derive(Default)]
struct AnyObject;

impl<'de> Deserialize<'de> for AnyObject {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<AnyObject, D::Error> {
        struct ObjectVisitor;
        impl<'de> Visitor<'de> for ObjectVisitor {
            type Value = AnyObject;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("an object")
            }
            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<AnyObject, A::Error> {
                while map.next_entry::<IgnoredAny, IgnoredAny>()?.is_some() {}
                Ok(AnyObject)
            }
        }
        deserializer.deserialize_map(ObjectVisitor)
    }
}

impl JsonlTrace {
    /// Opens the trace at `path` and indexes it, reading it once; errors are
    /// those of [`read_jsonl`], naming the same line.
    pub fn open(path: &Path) -> Result<JsonlTrace, TraceError> {
        let io_error = |io_error: std::io::Error| TraceError {
            path: path.to_owned(),
            line: None,
            message: format!("cannot read the trace: {io_error}"),
        };
        let file = crate::source_file::open_regular(path).map_err(io_error)?;
        let mut reader = BufReader::with_capacity(1 << 20, file);
        let mut index: Vec<(u64, u64, u32)> = Vec::new();
        let mut blanks: Vec<(usize, usize)> = Vec::new();
        let mut blank_count = 0;
        let mut previous_line = 0;
        let mut buffer = Vec::new();
        let mut offset: u64 = 0;
        let mut line_number = 0;
        loop {
            buffer.clear();
            // One byte past the cap tells a line over it from one at it.
            let read = (&mut reader)
                .take(TRACE_LINE_CAP + 1)
                .read_until(b'\n', &mut buffer)
                .map_err(io_error)?;
            if read == 0 {
                break;
            }
            line_number += 1;
            if read as u64 > TRACE_LINE_CAP {
                return Err(TraceError {
                    path: path.to_owned(),
                    line: Some(line_number),
                    message: line_too_long(),
                });
            }
            let line_offset = offset;
            offset += read as u64;
            let error = |message: String| TraceError {
                path: path.to_owned(),
                line: Some(line_number),
                message,
            };
            let raw = buffer.strip_suffix(b"\n").unwrap_or(&buffer);
            let raw = raw.strip_suffix(b"\r").unwrap_or(raw);
            let text = std::str::from_utf8(raw).map_err(|utf8_error| {
                error(format!(
                    "invalid UTF-8 at byte {} of the line: a trace must be UTF-8 text",
                    utf8_error.valid_up_to() + 1
                ))
            })?;
            let (start, text) = match text.strip_prefix('\u{feff}') {
                Some(rest) if line_number == 1 => (line_offset + 3, rest),
                _ => (line_offset, text),
            };
            if text.trim().is_empty() {
                blank_count += 1;
                continue;
            }
            let quick = scan::element(&mut Scan::new(text), |scan, field| match field {
                Field::State => scan.string().map(drop),
                Field::Inputs | Field::Vars => scan.object(|scan, _| scan.skip_lexically(1)),
            });
            let head = match quick {
                Some(t) => Ok(t),
                None => serde_json::from_str::<Head>(text).map(|head| head.t),
            };
            let t = match head {
                Ok(t) => t,
                // Parse again, the slow way, for the message `read_jsonl` gives.
                Err(head_error) => {
                    return Err(error(match parse_element(text) {
                        Err(message) => message,
                        Ok(_) => format!("not a trace element: {}", without_position(&head_error)),
                    }));
                }
            };
            if let Some(&(previous, _, _)) = index.last()
                && let Some(problem) = order_problem(previous, t)
            {
                return Err(error(format!("{problem} (line {previous_line})")));
            }
            let length = u32::try_from(text.len()).map_err(|_| {
                error(format!(
                    "the line is {} bytes long: at most {} are supported",
                    text.len(),
                    u32::MAX
                ))
            })?;
            if blank_count > blanks.last().map_or(0, |&(_, count)| count) {
                blanks.push((index.len(), blank_count));
            }
            previous_line = line_number;
            index.push((t, start, length));
        }
        Ok(JsonlTrace {
            path: path.to_owned(),
            file: reader.into_inner(),
            index: index.into(),
            blanks: blanks.into(),
            window: Vec::new(),
            window_start: 0,
            next: usize::MAX,
        })
    }

    /// A second reader of the same file with the same index, without
    /// reading the file again: for walking stretches of a long trace side
    /// by side. A line that changed since the index was made is reported as
    /// by this reader.
    pub fn another_reader(&self) -> Result<JsonlTrace, TraceError> {
        let file = crate::source_file::open_regular(&self.path).map_err(|io_error| TraceError {
            path: self.path.clone(),
            line: None,
            message: format!("cannot read the trace: {io_error}"),
        })?;
        Ok(JsonlTrace {
            path: self.path.clone(),
            file,
            index: Arc::clone(&self.index),
            blanks: Arc::clone(&self.blanks),
            window: Vec::new(),
            window_start: 0,
            next: usize::MAX,
        })
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The number of elements.
    pub fn len(&self) -> usize {
        self.index.len()
    }

    pub fn is_empty(&self) -> bool {
        self.index.is_empty()
    }

    /// The first and the last `t`, or `None` for an empty trace.
    pub fn t_range(&self) -> Option<(u64, u64)> {
        Some((self.index.first()?.0, self.index.last()?.0))
    }

    /// Every timestep, in order, from the index.
    pub fn timesteps(&self) -> Vec<u64> {
        self.index.iter().map(|&(t, _, _)| t).collect()
    }

    /// The timesteps present just below and just above `t` (both strictly),
    /// as [`Trace::nearest`] gives them.
    pub fn nearest(&self, t: u64) -> (Option<u64>, Option<u64>) {
        let below = self.index.partition_point(|&(other, _, _)| other < t);
        let above = self.index.partition_point(|&(other, _, _)| other <= t);
        let before = below
            .checked_sub(1)
            .and_then(|position| self.index.get(position))
            .map(|&(other, _, _)| other);
        let after = self.index.get(above).map(|&(other, _, _)| other);
        (before, after)
    }

    /// The element recorded at timestep `t`, if there is one: its line is
    /// read and parsed. Errors name the line; they arise when the values in
    /// `inputs` or `vars` do not parse, or when the file changed since it
    /// was opened.
    pub fn get(&mut self, t: u64) -> Result<Option<TraceElement>, TraceError> {
        let Ok(position) = self.index.binary_search_by_key(&t, |&(other, _, _)| other) else {
            return Ok(None);
        };
        self.element_at(position)
    }

    /// Element `position` (0-based, in order of `t`) of the trace's
    /// `len()`: its line is read and parsed.
    pub fn element_at(&mut self, position: usize) -> Result<Option<TraceElement>, TraceError> {
        let Some((t, line)) = self.line(position)? else {
            return Ok(None);
        };
        let error = |message: String| TraceError {
            path: self.path.clone(),
            line: Some(self.line_of(position)),
            message,
        };
        let changed = || error("the file has changed since it was opened".to_owned());
        let text = std::str::from_utf8(&self.window[line]).map_err(|_| changed())?;
        let element = parse_element(text).map_err(error)?;
        if element.t != t {
            return Err(changed());
        }
        Ok(Some(element))
    }

    /// The line of element `position` as it is in the file, with the `t`
    /// the index gives it, for a reader that decodes it itself
    /// ([`crate::eval::Decoder`]); [`JsonlTrace::element_at`] reads the
    /// same element, checked.
    pub fn json_at(&mut self, position: usize) -> Result<Option<(u64, &[u8])>, TraceError> {
        Ok(self
            .line(position)?
            .map(|(t, line)| (t, &self.window[line])))
    }

    /// Where element `position`'s line is in the window, read into it
    /// first when it is not there, with its `t` from the index.
    fn line(&mut self, position: usize) -> Result<Option<(u64, Range<usize>)>, TraceError> {
        let Some(&(t, offset, length)) = self.index.get(position) else {
            return Ok(None);
        };
        let length = length as usize;
        let in_window = offset
            .checked_sub(self.window_start)
            .and_then(|from| usize::try_from(from).ok())
            .filter(|&from| from + length <= self.window.len());
        let walking = position == self.next;
        self.next = position + 1;
        let from = match in_window {
            Some(from) => from,
            None => {
                let want = if walking { length.max(WINDOW) } else { length };
                self.fill(offset, length, want)
                    .map_err(|io_error| TraceError {
                        path: self.path.clone(),
                        line: Some(self.line_of(position)),
                        message: format!("cannot read the trace: {io_error}"),
                    })?;
                0
            }
        };
        Ok(Some((t, from..from + length)))
    }

    /// Reads the file from `offset` into the window: at least `length`
    /// bytes (else the file is shorter than when it was indexed: an
    /// error), and up to `want`.
    fn fill(&mut self, offset: u64, length: usize, want: usize) -> std::io::Result<()> {
        self.window.clear();
        self.window_start = offset;
        self.file.seek(SeekFrom::Start(offset))?;
        (&mut self.file)
            .take(want as u64)
            .read_to_end(&mut self.window)?;
        if self.window.len() < length {
            self.window.clear();
            return Err(std::io::Error::new(
                std::io::ErrorKind::UnexpectedEof,
                "the file is shorter than when it was opened",
            ));
        }
        Ok(())
    }

    /// The 1-based line of element `position`.
    fn line_of(&self, position: usize) -> usize {
        let runs = self.blanks.partition_point(|&(first, _)| first <= position);
        let blank = runs
            .checked_sub(1)
            .and_then(|run| self.blanks.get(run))
            .map_or(0, |&(_, count)| count);
        position + 1 + blank
    }
}

impl fmt::Debug for JsonlTrace {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("JsonlTrace")
            .field("path", &self.path)
            .field("len", &self.index.len())
            .field("t_range", &self.t_range())
            .finish()
    }
}

/// One line as an element, or what is wrong with it.
fn parse_element(line: &str) -> Result<TraceElement, String> {
    match serde_json::from_str::<TraceElement>(line) {
        Ok(element) => Ok(element),
        Err(error) if error.is_syntax() || error.is_eof() => {
            // serde_json counts columns in bytes; the rest of srtr counts
            // characters.
            let byte = error.column().saturating_sub(1).min(line.len());
            let prefix = line.get(..byte).unwrap_or(line);
            let column = prefix.chars().count() + 1;
            Err(format!(
                "malformed JSON at column {column}: {}",
                without_position(&error)
            ))
        }
        Err(error) => Err(describe_shape_error(line)
            .unwrap_or_else(|| format!("not a trace element: {}", without_position(&error)))),
    }
}

/// serde_json's message without its " at line 1 column 7" suffix, which
/// would repeat (and, for the line, contradict) our own position.
fn without_position(error: &serde_json::Error) -> String {
    let message = error.to_string();
    match message.rfind(" at line ") {
        Some(index) => message[..index].to_owned(),
        None => message,
    }
}

/// Says which field of a well-formed JSON line does not have the shape of a
/// trace element; `None` if none is found and serde's message must do.
fn describe_shape_error(line: &str) -> Option<String> {
    let value: Value = serde_json::from_str(line).ok()?;
    let Value::Object(object) = &value else {
        return Some(format!(
            "a trace element must be a JSON object, found {}",
            show(&value)
        ));
    };
    match object.get("t") {
        None => return Some("missing `t`: expected a non-negative integer timestep".to_owned()),
        Some(t) if !t.is_u64() => {
            return Some(format!(
                "`t` must be a non-negative integer, found {}",
                show(t)
            ));
        }
        Some(_) => {}
    }
    match object.get("state") {
        None => {
            return Some("missing `state`: expected the name of the current state".to_owned());
        }
        Some(state) if !state.is_string() => {
            return Some(format!(
                "`state` must be a string naming a state, found {}",
                show(state)
            ));
        }
        Some(_) => {}
    }
    for key in ["inputs", "vars"] {
        if let Some(values) = object.get(key)
            && !values.is_object()
        {
            return Some(format!(
                "`{key}` must be an object of named values, found {}",
                show(values)
            ));
        }
    }
    if let Some(stamp) = object.get("stamp")
        && !stamp.is_number()
        && !stamp.is_null()
    {
        return Some(format!(
            "`stamp` must be a number of seconds, found {}",
            show(stamp)
        ));
    }
    None
}

/// A JSON value as it might be written, shortened when long.
fn show(value: &Value) -> String {
    const LIMIT: usize = 40;
    let text = value.to_string();
    if text.chars().count() <= LIMIT {
        text
    } else {
        let kept: String = text.chars().take(LIMIT).collect();
        format!("{kept}…")
    }
}

#[cfg(test)]
mod tests {
    use std::path::PathBuf;

    use super::*;
    use crate::trace::TraceValue;

    fn parse(text: &str) -> Result<Trace, TraceError> {
        parse_jsonl(Path::new("run.jsonl"), text)
    }

    /// The error for `text`, as the CLI prints it.
    fn error(text: &str) -> String {
        match parse(text) {
            Ok(trace) => panic!("expected an error, read {} elements", trace.len()),
            Err(error) => error.to_string(),
        }
    }

    fn ts(trace: &Trace) -> Vec<u64> {
        trace.iter().map(|element| element.t).collect()
    }

    #[test]
    fn reads_the_spec_example() {
        let trace = parse(
            r#"{"t": 5, "state": "GOTO", "inputs": {"ballLoc": [30, 40], "robotLoc": [0, 0], "robotAng": 0, "targetAng": 0.05235987755982988, "time": 5}, "vars": {"lastKick": 2, "timeInKick": 0}}
"#,
        )
        .expect("the SPEC example reads");
        assert_eq!(trace.len(), 1);
        let element = trace.get(5).expect("t 5 is present");
        assert_eq!(element.state, "GOTO");
        assert_eq!(element.inputs["ballLoc"], TraceValue::Vec2([30.0, 40.0]));
        assert_eq!(element.vars["timeInKick"], TraceValue::Num(0.0));
    }

    #[test]
    fn skips_blank_lines_and_accepts_crlf_and_a_bom() {
        let trace = parse(
            "\u{feff}{\"t\": 0, \"state\": \"A\"}\r\n\r\n   \n{\"t\": 3, \"state\": \"B\", \"stamp\": 0.5}\r\n",
        )
        .expect("reads");
        assert_eq!(ts(&trace), [0, 3]);
        assert_eq!(trace.get(3).and_then(|e| e.stamp), Some(0.5));
    }

    #[test]
    fn the_last_line_needs_no_newline() {
        let trace =
            parse("{\"t\": 1, \"state\": \"A\"}\n{\"t\": 2, \"state\": \"A\"}").expect("reads");
        assert_eq!(ts(&trace), [1, 2]);
    }

    #[test]
    fn an_empty_file_is_an_empty_trace() {
        assert!(parse("").expect("reads").is_empty());
        assert!(parse("\n\n").expect("reads").is_empty());
    }

    #[test]
    fn extra_keys_and_gaps_are_fine() {
        let trace = parse(
            "{\"t\": 0, \"state\": \"A\", \"robot\": \"r2\"}\n{\"t\": 10, \"state\": \"A\"}\n",
        )
        .expect("reads");
        assert_eq!(trace.nearest(4), (Some(0), Some(10)));
    }

    #[test]
    fn malformed_json_names_line_and_column() {
        assert_eq!(
            error("{\"t\": 0, \"state\": \"A\"}\n{\"t\": 1 \"state\": \"A\"}\n"),
            "run.jsonl:2: malformed JSON at column 9: expected `,` or `}`"
        );
        assert_eq!(
            error("{\"t\": 0, \"state\": \"A\""),
            "run.jsonl:1: malformed JSON at column 21: EOF while parsing an object"
        );
        assert_eq!(
            error("{\"t\": 0, \"state\": \"A\"} x"),
            "run.jsonl:1: malformed JSON at column 24: trailing characters"
        );
    }

    #[test]
    fn columns_count_characters() {
        // `ä` is two bytes: the unexpected `"` is the 16th byte, the 15th character.
        assert_eq!(
            error("{\"state\": \"ä\" \"t\": 1}"),
            "run.jsonl:1: malformed JSON at column 15: expected `,` or `}`"
        );
    }

    #[test]
    fn missing_and_ill_typed_fields_are_named() {
        assert_eq!(
            error("{\"state\": \"A\"}"),
            "run.jsonl:1: missing `t`: expected a non-negative integer timestep"
        );
        assert_eq!(
            error("{\"t\": -1, \"state\": \"A\"}"),
            "run.jsonl:1: `t` must be a non-negative integer, found -1"
        );
        assert_eq!(
            error("{\"t\": 1.5, \"state\": \"A\"}"),
            "run.jsonl:1: `t` must be a non-negative integer, found 1.5"
        );
        assert_eq!(
            error("{\"t\": \"5\", \"state\": \"A\"}"),
            "run.jsonl:1: `t` must be a non-negative integer, found \"5\""
        );
        assert_eq!(
            error("{\"t\": 1}"),
            "run.jsonl:1: missing `state`: expected the name of the current state"
        );
        assert_eq!(
            error("{\"t\": 1, \"state\": 3}"),
            "run.jsonl:1: `state` must be a string naming a state, found 3"
        );
        assert_eq!(
            error("{\"t\": 1, \"state\": \"A\", \"inputs\": [1, 2]}"),
            "run.jsonl:1: `inputs` must be an object of named values, found [1,2]"
        );
        assert_eq!(
            error("{\"t\": 1, \"state\": \"A\", \"vars\": null}"),
            "run.jsonl:1: `vars` must be an object of named values, found null"
        );
        assert_eq!(
            error("{\"t\": 1, \"state\": \"A\", \"stamp\": \"now\"}"),
            "run.jsonl:1: `stamp` must be a number of seconds, found \"now\""
        );
        assert_eq!(
            error("[1, 2, 3]"),
            "run.jsonl:1: a trace element must be a JSON object, found [1,2,3]"
        );
    }

    #[test]
    fn long_values_are_shortened() {
        let state = "S".repeat(60);
        assert_eq!(
            error(&format!("{{\"t\": \"{state}\", \"state\": \"A\"}}")),
            format!(
                "run.jsonl:1: `t` must be a non-negative integer, found \"{}…",
                "S".repeat(39)
            )
        );
    }

    #[test]
    fn timesteps_must_increase() {
        assert_eq!(
            error(
                "{\"t\": 1, \"state\": \"A\"}\n\n{\"t\": 7, \"state\": \"A\"}\n{\"t\": 4, \"state\": \"A\"}\n"
            ),
            "run.jsonl:4: t 4 after t 7: timesteps must increase strictly (line 3)"
        );
        assert_eq!(
            error("{\"t\": 7, \"state\": \"A\"}\n{\"t\": 7, \"state\": \"B\"}\n"),
            "run.jsonl:2: t 7 appears twice: timesteps must increase strictly (line 1)"
        );
    }

    #[test]
    fn reads_files_and_reports_io_and_utf8_errors() {
        let dir = tempfile::tempdir().expect("a temporary directory");
        let path = dir.path().join("run.jsonl");
        std::fs::write(&path, "{\"t\": 0, \"state\": \"A\"}\n").expect("write");
        let trace = read_jsonl(&path).expect("reads");
        assert_eq!(trace.path(), path);
        assert_eq!(ts(&trace), [0]);

        let missing = dir.path().join("missing.jsonl");
        let error = read_jsonl(&missing).expect_err("no such file");
        assert_eq!(error.path, missing);
        assert_eq!(error.line, None);
        assert!(
            error.message.starts_with("cannot read the trace: "),
            "{}",
            error.message
        );

        let bad = dir.path().join("bad.jsonl");
        std::fs::write(
            &bad,
            b"{\"t\": 0, \"state\": \"A\"}\n{\"t\": 1, \"state\": \"\xff\"}\n",
        )
        .expect("write");
        let error = read_jsonl(&bad).expect_err("not UTF-8");
        assert_eq!(
            error,
            TraceError {
                path: bad,
                line: Some(2),
                message: "invalid UTF-8 at byte 20 of the line: a trace must be UTF-8 text"
                    .to_owned(),
            }
        );
    }

    #[test]
    fn never_panics_on_garbage() {
        for text in [
            "\0",
            "{",
            "}",
            "\"",
            "[",
            "{\"t\":",
            "{\"t\": 1e400, \"state\": \"A\"}",
            "{\"t\": 18446744073709551616, \"state\": \"A\"}",
            "null",
            "\r",
            "\u{feff}",
        ] {
            let _ = parse(text);
        }
        let error = parse("{\"t\": 18446744073709551616, \"state\": \"A\"}").expect_err("too big");
        assert_eq!(error.path, PathBuf::from("run.jsonl"));
    }

    /// Writes `text` to `run.jsonl` in a new temporary directory and opens it.
    fn open_text(text: &[u8]) -> (tempfile::TempDir, PathBuf, Result<JsonlTrace, TraceError>) {
        let dir = tempfile::tempdir().expect("a temporary directory");
        let path = dir.path().join("run.jsonl");
        std::fs::write(&path, text).expect("write");
        let opened = JsonlTrace::open(&path);
        (dir, path, opened)
    }

    /// The error of opening `text`, as the CLI prints it, without the directory.
    fn open_error(text: &str) -> String {
        match open_text(text.as_bytes()) {
            (_, _, Ok(trace)) => panic!("expected an error, indexed {} elements", trace.len()),
            (_, path, Err(error)) => {
                error
                    .to_string()
                    .replacen(&path.display().to_string(), "run.jsonl", 1)
            }
        }
    }

    #[test]
    fn the_index_agrees_with_read_jsonl() {
        let texts = [
            "",
            "\n\n",
            "{\"t\": 5, \"state\": \"GOTO\", \"inputs\": {\"ballLoc\": [30, 40], \"p\": [1, 2, 3], \"q\": \"x\"}, \"vars\": {\"lastKick\": 2}}\n",
            "\u{feff}{\"t\": 0, \"state\": \"A\"}\r\n\r\n   \n{\"t\": 3, \"state\": \"B\", \"stamp\": 0.5}\r\n",
            "{\"t\": 1, \"state\": \"A\"}\n{\"t\": 2, \"state\": \"A\"}",
            "{\"t\": 0, \"state\": \"A\", \"robot\": \"r2\", \"stamp\": null}\n\n\n{\"t\": 10, \"state\": \"ä\"}\n",
            "{\"t\": 0, \"state\": \"A\"}\n{\"t\": 1 \"state\": \"A\"}\n",
            "{\"t\": 0, \"state\": \"A\"",
            "{\"t\": 0, \"state\": \"A\"} x",
            "{\"state\": \"ä\" \"t\": 1}",
            "{\"state\": \"A\"}",
            "{\"t\": -1, \"state\": \"A\"}",
            "{\"t\": 1.5, \"state\": \"A\"}",
            "{\"t\": \"5\", \"state\": \"A\"}",
            "{\"t\": 1}",
            "{\"t\": 1, \"state\": 3}",
            "{\"t\": 1, \"state\": \"A\", \"inputs\": [1, 2]}",
            "{\"t\": 1, \"state\": \"A\", \"vars\": null}",
            "{\"t\": 1, \"state\": \"A\", \"stamp\": \"now\"}",
            "{\"t\": 1, \"t\": 2, \"state\": \"A\"}",
            "[1, 2, 3]",
            "{\"t\": 1, \"state\": \"A\"}\n\n{\"t\": 7, \"state\": \"A\"}\n{\"t\": 4, \"state\": \"A\"}\n",
            "{\"t\": 7, \"state\": \"A\"}\n{\"t\": 7, \"state\": \"B\"}\n",
            "\0",
            "{",
            "}",
            "\"",
            "{\"t\":",
            "{\"t\": 1e400, \"state\": \"A\"}",
            "{\"t\": 18446744073709551616, \"state\": \"A\"}",
            "null",
            "\r",
            "\u{feff}",
            " \u{feff}{\"t\": 0, \"state\": \"A\"}",
        ];
        for text in texts {
            let (_dir, path, opened) = open_text(text.as_bytes());
            match (opened, parse_jsonl(&path, text)) {
                (Ok(mut indexed), Ok(whole)) => {
                    assert_eq!(indexed.len(), whole.len(), "{text:?}");
                    assert_eq!(indexed.t_range(), whole.t_range(), "{text:?}");
                    for t in 0..12 {
                        assert_eq!(indexed.get(t).expect("reads").as_ref(), whole.get(t));
                        assert_eq!(indexed.nearest(t), whole.nearest(t));
                    }
                }
                (Err(indexed), Err(whole)) => assert_eq!(indexed, whole, "{text:?}"),
                (indexed, whole) => panic!("{text:?}: {indexed:?} but {whole:?}"),
            }
        }
    }

    #[test]
    fn opening_names_the_line_at_fault() {
        assert_eq!(
            open_error(
                "{\"t\": 0, \"state\": \"A\"}\n\n{\"t\": 1, \"state\": \"A\"}\n{\"t\": 2 \"state\": \"A\"}\n"
            ),
            "run.jsonl:4: malformed JSON at column 9: expected `,` or `}`"
        );
        assert_eq!(
            open_error("{\"t\": 3, \"state\": \"A\"}\n{\"t\": 2, \"state\": \"A\"}\n"),
            "run.jsonl:2: t 2 after t 3: timesteps must increase strictly (line 1)"
        );
        assert_eq!(
            open_error("{\"t\": 0, \"state\": \"A\"}\n{\"state\": \"A\"}\n"),
            "run.jsonl:2: missing `t`: expected a non-negative integer timestep"
        );
        assert_eq!(
            open_error(
                "{\"t\": 0, \"state\": \"A\"}\n{\"t\": 1, \"state\": \"A\", \"inputs\": {\"x\": [1, 2}}"
            ),
            "run.jsonl:2: malformed JSON at column 45: expected `,` or `]`"
        );
    }

    #[test]
    fn a_truncated_last_line_reads_when_it_is_whole() {
        let (_dir, _path, opened) =
            open_text(b"{\"t\": 0, \"state\": \"A\"}\n{\"t\": 1, \"state\": \"B\"}");
        let mut trace = opened.expect("the last line is whole");
        assert_eq!(trace.len(), 2);
        assert_eq!(
            trace.get(1).expect("reads").map(|e| e.state),
            Some("B".to_owned())
        );
        assert_eq!(
            open_error("{\"t\": 0, \"state\": \"A\"}\n{\"t\": 1, \"state\": \"B"),
            "run.jsonl:2: malformed JSON at column 20: EOF while parsing a string"
        );
    }

    #[test]
    fn looks_up_lines_after_a_bom_crlf_and_blank_lines() {
        let text = "\u{feff}{\"t\": 2, \"state\": \"A\"}\r\n\r\n\n{\"t\": 5, \"state\": \"B\", \"stamp\": 0.25}\r\n\n{\"t\": 9, \"state\": \"C\"}";
        let (_dir, path, opened) = open_text(text.as_bytes());
        let mut trace = opened.expect("opens");
        let whole = parse_jsonl(&path, text).expect("reads");
        assert_eq!(trace.path(), path);
        assert!(!trace.is_empty());
        assert_eq!(trace.t_range(), Some((2, 9)));
        assert_eq!(trace.nearest(5), (Some(2), Some(9)));
        assert_eq!(trace.nearest(0), (None, Some(2)));
        assert_eq!(trace.nearest(u64::MAX), (Some(9), None));
        for t in [9, 2, 5, 3] {
            assert_eq!(trace.get(t).expect("reads").as_ref(), whole.get(t), "t {t}");
        }
        assert_eq!(trace.line_of(0), 1);
        assert_eq!(trace.line_of(1), 4);
        assert_eq!(trace.line_of(2), 6);
        assert!(format!("{trace:?}").contains("len: 3"));
    }

    #[test]
    fn get_names_the_line_of_values_it_could_not_skip() {
        // Opening skips the values of `inputs` without converting numbers.
        let text = "{\"t\": 0, \"state\": \"A\"}\n\n\n{\"t\": 1, \"state\": \"A\", \"inputs\": {\"x\": 1e400}}\n";
        let (_dir, path, opened) = open_text(text.as_bytes());
        let mut trace = opened.expect("opens");
        assert!(trace.get(0).expect("reads").is_some());
        let error = trace.get(1).expect_err("1e400 is no f64");
        let whole = parse_jsonl(&path, text).expect_err("1e400 is no f64");
        assert_eq!(error, whole);
        assert_eq!(error.line, Some(4));
    }

    #[test]
    fn elements_read_in_any_order_by_any_reader_are_the_files() {
        // Lines of many lengths, one longer than a window, blank lines and
        // CRLF between: enough for many windows.
        let mut text = String::new();
        for t in 0..6_000u64 {
            let pad = "x".repeat((t as usize * 37) % 400);
            let long = if t == 2_500 {
                "y".repeat(WINDOW + 10)
            } else {
                String::new()
            };
            text += &format!(
                "{{\"t\": {t}, \"state\": \"A\", \"inputs\": {{\"x\": {t}.5, \"pad\": \"{pad}{long}\"}}}}"
            );
            text += if t % 7 == 0 { "\r\n\n" } else { "\n" };
        }
        let (_dir, path, opened) = open_text(text.as_bytes());
        let mut trace = opened.expect("opens");
        let whole = parse_jsonl(&path, &text).expect("parses");
        let expected: Vec<&TraceElement> = whole.iter().collect();
        assert_eq!(trace.len(), expected.len());
        let mut other = trace.another_reader().expect("a second reader");
        let forward: Vec<usize> = (0..expected.len()).collect();
        let mut random = Vec::new();
        let mut state = 0x2545_f491_u64;
        for _ in 0..2_000 {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            random.push((state % expected.len() as u64) as usize);
        }
        let backward: Vec<usize> = forward.iter().rev().copied().collect();
        for order in [&forward, &backward, &random] {
            for reader in [&mut trace, &mut other] {
                for &position in order {
                    let element = reader.element_at(position).expect("reads");
                    assert_eq!(element.as_ref(), Some(expected[position]), "{position}");
                    let (t, json) = reader.json_at(position).expect("reads").expect("there");
                    assert_eq!(t, expected[position].t);
                    let parsed: TraceElement = serde_json::from_slice(json).expect("a line");
                    assert_eq!(&parsed, expected[position]);
                }
            }
        }
        assert_eq!(trace.element_at(expected.len()).expect("reads"), None);
    }

    #[test]
    fn get_notices_a_changed_file() {
        let (_dir, path, opened) =
            open_text(b"{\"t\": 0, \"state\": \"A\"}\n{\"t\": 1, \"state\": \"A\"}\n");
        let mut trace = opened.expect("opens");
        std::fs::write(
            &path,
            "{\"t\": 0, \"state\": \"A\"}\n{\"t\": 2, \"state\": \"A\"}\n",
        )
        .expect("rewrite");
        let error = trace.get(1).expect_err("changed");
        assert_eq!(error.line, Some(2));
        assert_eq!(error.message, "the file has changed since it was opened");
        std::fs::write(&path, "").expect("truncate");
        let error = trace.get(0).expect_err("truncated");
        assert_eq!(error.line, Some(1));
        assert!(
            error.message.starts_with("cannot read the trace: "),
            "{}",
            error.message
        );
    }

    #[test]
    fn opening_reports_io_and_utf8_errors_as_read_jsonl_does() {
        let dir = tempfile::tempdir().expect("a temporary directory");
        let missing = dir.path().join("missing.jsonl");
        let error = JsonlTrace::open(&missing).expect_err("no such file");
        assert_eq!(error.line, None);
        assert!(error.message.starts_with("cannot read the trace: "));

        for bytes in [
            &b"{\"t\": 0, \"state\": \"A\"}\n{\"t\": 1, \"state\": \"\xff\"}\n"[..],
            &b"\xef\xbb\xbf{\"t\": 0, \"state\": \"\xc3\"}"[..],
        ] {
            let (_dir, path, opened) = open_text(bytes);
            let error = opened.expect_err("not UTF-8");
            assert_eq!(error, read_jsonl(&path).expect_err("not UTF-8"));
        }
    }
}
