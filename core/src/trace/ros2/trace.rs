//! A ROS 2 recording as a trace (SPEC §5.1): one element per message on
//! the tick topic, each field the newest message on its topic at the
//! tick's log time (zero-order hold), or its `initial` before the topic's
//! first message. Each field has its own age limit (its `max_age_ms`, else
//! the trace's), so completeness is decided field by field.
//!
//! Opening resolves the mapping against the recording (topics, message
//! definitions, field paths) and reads the indexes of the topics it uses
//! (and, of a topic whose paths index into sequences, each message, for
//! its lengths); from those it knows which elements are complete. An element is
//! built on demand from one message per topic, read through the indexes.
//! Incomplete elements are not elements of the trace: walks skip them, and
//! asking for one by `t` says which field is missing and why.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use super::super::mcap_file::error_at;
use super::super::{TraceElement, TraceError, TraceValue};
use super::recording::{MessageRef, Recording};
use super::{Conversion, FieldMap, FieldSource, Initial, RosMapping};
use super::{Definitions, Extractor, LeafKind, MessageType, Scalar, Step, parse_field_path};
use crate::span::Span;

/// Why a mapped recording cannot be opened.
#[derive(Clone, Debug, PartialEq)]
pub enum RosError {
    /// The recording itself: missing, truncated, corrupt.
    Recording(TraceError),
    /// The mapping does not fit the recording: at `span` of `srtr.toml`.
    Mapping { span: Span, message: String },
}

/// A mapped ROS 2 recording, opened for random access by `t`.
#[derive(Debug)]
pub struct RosTrace {
    recording: Recording,
    /// The log time that `stamp` and `time` count from.
    start: u64,
    /// The log time of the last message read of any mapped topic.
    end: u64,
    /// The tick topic's messages: element `t` is built at `ticks[t]`.
    ticks: Vec<MessageRef>,
    /// One per topic read.
    readers: Vec<Reader>,
    /// The state, then the inputs, then the vars.
    fields: Vec<Mapped>,
    /// Per tick: `None` when complete, else the first field it lacks.
    missing: Vec<Option<Missing>>,
    /// The `t` of every complete element, in order.
    complete: Vec<u64>,
}

/// A topic that feeds some fields.
#[derive(Debug)]
struct Reader {
    topic: String,
    /// Whether this is the tick topic (its message at a tick is the tick's own).
    is_tick: bool,
    messages: Vec<MessageRef>,
    extractor: Extractor,
    /// For a topic whose paths index into sequences: per message, the
    /// leaves it lacks (an index past its sequence's end), read at open;
    /// empty for every other topic, whose messages lack nothing.
    absent: Vec<Box<[usize]>>,
}

#[derive(Debug)]
struct Mapped {
    name: String,
    section: Section,
    /// What its values are: `num`, `bool` or `vec2` (RSM's names).
    value_type: &'static str,
    source: Source,
    /// The value before its topic's first message, of `value_type` (a
    /// state's name or index for the state).
    initial: Option<Initial>,
    /// Older samples make the element incomplete: the field's own
    /// `max_age_ms`, else the trace's, in nanoseconds.
    max_age: Option<u64>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Section {
    State,
    Input,
    Var,
}

#[derive(Debug)]
enum Source {
    Stamp,
    Field {
        reader: usize,
        /// The text in `srtr.toml`, for errors.
        path: String,
        /// Indexes into the reader's extracted values.
        leaves: Vec<usize>,
        shape: Shape,
    },
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Shape {
    /// A number or a bool.
    Scalar,
    /// A string (a state name) or an integer (a state's index).
    State,
    /// `x` and `y`.
    Vec2,
    /// A quaternion's `x`, `y`, `z`, `w`.
    Yaw,
    /// A `builtin_interfaces/Time`'s `sec` and `nanosec`, as seconds since
    /// the recording's first message (`relative`) or since the epoch.
    Time { relative: bool },
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Missing {
    /// Field `field` has no message at or before the tick.
    NoMessage { field: usize },
    /// Field `field`'s newest message is `age` ns old.
    TooOld { field: usize, age: u64, max: u64 },
    /// Field `field`'s newest message has no element at its path's index:
    /// the sequence is shorter.
    Short { field: usize },
}

impl Missing {
    fn field(self) -> usize {
        match self {
            Missing::NoMessage { field }
            | Missing::TooOld { field, .. }
            | Missing::Short { field } => field,
        }
    }

    /// Records this at a tick, unless a field earlier in mapping order
    /// already lacks there.
    fn note(self, at: &mut Option<Missing>) {
        if at.is_none_or(|known| known.field() > self.field()) {
            *at = Some(self);
        }
    }
}

impl RosTrace {
    /// Opens the recording at `path` with `mapping`. `ament_prefix_path`
    /// is where installed `.msg` files are (AMENT_PREFIX_PATH, split).
    pub fn open(
        path: &Path,
        mapping: &RosMapping,
        ament_prefix_path: &[PathBuf],
    ) -> Result<RosTrace, RosError> {
        let mut recording = Recording::open(path).map_err(RosError::Recording)?;
        let start = recording
            .start_time()
            .map_err(RosError::Recording)?
            .unwrap_or(0);
        let mut roots = mapping.msg_path.clone();
        roots.extend(ament_prefix_path.iter().cloned());
        let mut opener = Opener {
            recording: &mut recording,
            roots,
            topics: Vec::new(),
        };
        let tick_topic = opener.topic(&mapping.tick.value, mapping.tick.span)?;
        opener.topics[tick_topic].is_tick = true;
        let max_age = mapping.max_age_ms;
        let mut fields = Vec::new();
        fields.push(opener.field(&mapping.state, Section::State, max_age)?);
        for input in &mapping.inputs {
            fields.push(opener.field(input, Section::Input, max_age)?);
        }
        for var in &mapping.vars {
            fields.push(opener.field(var, Section::Var, max_age)?);
        }
        let topics = std::mem::take(&mut opener.topics);
        let mut readers = Vec::with_capacity(topics.len());
        for pending in topics {
            let extractor =
                Extractor::new(&pending.ty, &pending.paths).map_err(|error| RosError::Mapping {
                    span: pending.span,
                    message: format!("topic `{}`: {}", pending.name, error.message),
                })?;
            let messages = recording
                .messages(pending.index)
                .map_err(RosError::Recording)?;
            let indexed = pending
                .paths
                .iter()
                .any(|path| path.iter().any(|step| matches!(step, Step::Index(_))));
            let absent = if indexed {
                absent_leaves(&mut recording, &pending.name, &messages, &extractor)
            } else {
                Vec::new()
            };
            readers.push(Reader {
                topic: pending.name,
                is_tick: pending.is_tick,
                messages,
                extractor,
                absent,
            });
        }
        let ticks = readers[tick_topic].messages.clone();
        if ticks.is_empty() {
            return Err(RosError::Mapping {
                span: mapping.tick.span,
                message: format!(
                    "the recording has no message on `{}`, the tick topic: the trace would be empty",
                    mapping.tick.value
                ),
            });
        }
        let end = readers
            .iter()
            .filter_map(|r| r.messages.last())
            .map(|m| m.log_time)
            .max()
            .unwrap_or(start);
        let missing = completeness(&ticks, &readers, &fields);
        let complete = missing
            .iter()
            .enumerate()
            .filter(|(_, m)| m.is_none())
            .map(|(t, _)| t as u64)
            .collect();
        Ok(RosTrace {
            recording,
            start,
            end,
            ticks,
            readers,
            fields,
            missing,
            complete,
        })
    }

    pub fn path(&self) -> &Path {
        self.recording.path()
    }

    /// The number of complete elements.
    pub fn len(&self) -> usize {
        self.complete.len()
    }

    pub fn is_empty(&self) -> bool {
        self.complete.is_empty()
    }

    /// The number of ticks, complete or not.
    pub fn ticks(&self) -> usize {
        self.ticks.len()
    }

    /// The first and last `t` of a complete element.
    pub fn t_range(&self) -> Option<(u64, u64)> {
        Some((*self.complete.first()?, *self.complete.last()?))
    }

    /// The `t` of every complete element.
    pub fn timesteps(&self) -> Vec<u64> {
        self.complete.clone()
    }

    /// The complete elements nearest to `t`, below and above.
    pub fn nearest(&self, t: u64) -> (Option<u64>, Option<u64>) {
        let at = self.complete.partition_point(|&c| c < t);
        let below = at.checked_sub(1).map(|i| self.complete[i]);
        let after = if self.complete.get(at) == Some(&t) {
            at + 1
        } else {
            at
        };
        (below, self.complete.get(after).copied())
    }

    /// The RSM type (`num`, `bool`, `vec2`) of the values mapped to input
    /// (or, with `var`, program variable) `name`, if it is mapped.
    pub fn value_type(&self, name: &str, var: bool) -> Option<&'static str> {
        let section = if var { Section::Var } else { Section::Input };
        self.fields
            .iter()
            .find(|f| f.section == section && f.name == name)
            .map(|f| f.value_type)
    }

    /// Seconds since the recording's first message of tick `t`.
    pub fn time_of(&self, t: u64) -> Option<f64> {
        let tick = self.ticks.get(usize::try_from(t).ok()?)?;
        Some(seconds(tick.log_time.saturating_sub(self.start)))
    }

    /// The last tick at or before `seconds` since the recording's first
    /// message (SPEC §5.1), or why there is none.
    pub fn t_at_time(&self, seconds_in: f64) -> Result<u64, String> {
        let offset = (seconds_in * 1e9).round();
        let at = if offset >= u64::MAX as f64 {
            u64::MAX
        } else {
            self.start.saturating_add(offset as u64)
        };
        if at > self.end {
            return Err(format!(
                "time {seconds_in} s is after the end of the recording ({:.3} s)",
                seconds(self.end.saturating_sub(self.start))
            ));
        }
        let count = self.ticks.partition_point(|tick| tick.log_time <= at);
        match count.checked_sub(1) {
            Some(t) => Ok(t as u64),
            None => Err(format!(
                "time {seconds_in} s is before the first tick ({} s)",
                self.time_of(0).unwrap_or(0.0)
            )),
        }
    }

    /// The element at timestep `t`: `Ok(None)` past the last tick, an
    /// error for an incomplete element (naming the field, its topic and
    /// `t`) or a message that cannot be decoded.
    pub fn get(&mut self, t: u64) -> Result<Option<TraceElement>, TraceError> {
        let Some(k) = usize::try_from(t).ok().filter(|&k| k < self.ticks.len()) else {
            return Ok(None);
        };
        if let Some(missing) = self.missing[k] {
            return Err(self.incomplete(k, missing));
        }
        self.build(k).map(Some)
    }

    /// Complete element `position` (0-based, below [`RosTrace::len`]).
    pub fn element_at(&mut self, position: usize) -> Result<Option<TraceElement>, TraceError> {
        match self.complete.get(position) {
            Some(&t) => self.build(t as usize).map(Some),
            None => Ok(None),
        }
    }

    fn incomplete(&self, k: usize, missing: Missing) -> TraceError {
        let time = self.time_of(k as u64).unwrap_or(0.0);
        let describe = |field: usize| {
            let mapped = &self.fields[field];
            let what = match mapped.section {
                Section::State => "the state".to_owned(),
                Section::Input => format!("input `{}`", mapped.name),
                Section::Var => format!("var `{}`", mapped.name),
            };
            match &mapped.source {
                Source::Field { reader, .. } => (what, self.readers[*reader].topic.as_str()),
                Source::Stamp => (what, "stamp"),
            }
        };
        let message = match missing {
            Missing::NoMessage { field } => {
                let (what, topic) = describe(field);
                format!(
                    "the element at t={k} ({time:.3} s) is incomplete: {what} has no message on `{topic}` yet"
                )
            }
            Missing::TooOld { field, age, max } => {
                let (what, topic) = describe(field);
                format!(
                    "the element at t={k} ({time:.3} s) is incomplete: the newest message on `{topic}` for {what} \
                     is {:.3} s old, older than `max_age_ms` ({} ms)",
                    seconds(age),
                    max / 1_000_000
                )
            }
            Missing::Short { field } => {
                let (what, topic) = describe(field);
                let path = match &self.fields[field].source {
                    Source::Field { path, .. } => path.as_str(),
                    Source::Stamp => "",
                };
                format!(
                    "the element at t={k} ({time:.3} s) is incomplete: the newest message on `{topic}` for {what} \
                     has no element `{path}`: the sequence is shorter"
                )
            }
        };
        error_at(self.recording.path(), message)
    }

    /// Builds element `k`, which is complete.
    fn build(&mut self, k: usize) -> Result<TraceElement, TraceError> {
        let tick = self.ticks[k];
        // Per reader, what its newest message holds; `None` before its
        // first message (the fields it feeds take their `initial`).
        let mut values: Vec<Option<Vec<Option<Scalar>>>> = Vec::with_capacity(self.readers.len());
        for reader in &self.readers {
            let index = if reader.is_tick {
                Some(k)
            } else {
                reader
                    .messages
                    .partition_point(|m| m.log_time <= tick.log_time)
                    .checked_sub(1)
            };
            let Some(message) = index.and_then(|i| reader.messages.get(i)).copied() else {
                values.push(None);
                continue;
            };
            let start = self.start;
            let data = self
                .recording
                .data(&reader.topic, &message)
                .map_err(|mut error| {
                    error.message = format!(
                        "{} ({:.3} s, for t={k})",
                        error.message,
                        seconds(message.log_time.saturating_sub(start))
                    );
                    error
                })?;
            let extracted = reader.extractor.extract(data).map_err(|error| {
                error_at(
                    self.recording.file_of(&message),
                    format!(
                        "topic `{}`, the message at {:.3} s (for t={k}): {}",
                        reader.topic,
                        seconds(message.log_time.saturating_sub(self.start)),
                        error.message
                    ),
                )
            })?;
            values.push(Some(extracted));
        }
        let mut element = TraceElement {
            t: k as u64,
            state: String::new(),
            inputs: Default::default(),
            vars: Default::default(),
            stamp: Some(seconds(tick.log_time.saturating_sub(self.start))),
        };
        for (field, mapped) in self.fields.iter().enumerate() {
            let value = match &mapped.source {
                Source::Stamp => TraceValue::Num(seconds(tick.log_time.saturating_sub(self.start))),
                Source::Field {
                    reader,
                    path,
                    leaves,
                    shape,
                } => match &values[*reader] {
                    // No message yet, and complete: `initial` stands in.
                    None => match &mapped.initial {
                        Some(Initial::Str(name)) => {
                            element.state = name.clone();
                            continue;
                        }
                        Some(Initial::Num(index)) if mapped.section == Section::State => {
                            element.state = format!("{index}");
                            continue;
                        }
                        Some(Initial::Num(n)) => TraceValue::Num(*n),
                        Some(Initial::Bool(b)) => TraceValue::Bool(*b),
                        Some(Initial::Vec2(v)) => TraceValue::Vec2(*v),
                        None => return Err(self.incomplete(k, Missing::NoMessage { field })),
                    },
                    Some(held) => {
                        let got: Option<Vec<&Scalar>> = leaves
                            .iter()
                            .map(|&leaf| held.get(leaf).and_then(Option::as_ref))
                            .collect();
                        let Some(got) = got else {
                            return Err(error_at(
                                self.recording.path(),
                                format!(
                                    "the element at t={k} lacks `{}`: the message on `{}` has no element `{path}`",
                                    mapped.name, self.readers[*reader].topic
                                ),
                            ));
                        };
                        match shape {
                            Shape::Scalar => match got[0] {
                                Scalar::Bool(b) => TraceValue::Bool(*b),
                                other => TraceValue::Num(other.as_f64().unwrap_or(f64::NAN)),
                            },
                            Shape::State => {
                                element.state = match got[0] {
                                    Scalar::Str(name) => name.clone(),
                                    other => match other.as_f64() {
                                        Some(index) => format!("{index}"),
                                        None => String::new(),
                                    },
                                };
                                continue;
                            }
                            Shape::Vec2 => TraceValue::Vec2([
                                got[0].as_f64().unwrap_or(f64::NAN),
                                got[1].as_f64().unwrap_or(f64::NAN),
                            ]),
                            Shape::Yaw => {
                                let q: Vec<f64> =
                                    got.iter().map(|s| s.as_f64().unwrap_or(f64::NAN)).collect();
                                let (x, y, z, w) = (q[0], q[1], q[2], q[3]);
                                TraceValue::Num(
                                    (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z)),
                                )
                            }
                            Shape::Time { relative } => {
                                let whole = |s: &Scalar| match s {
                                    Scalar::Int(i) => i128::from(*i),
                                    Scalar::UInt(u) => i128::from(*u),
                                    _ => 0,
                                };
                                let nanoseconds = whole(got[0]) * 1_000_000_000 + whole(got[1]);
                                let since = if *relative { i128::from(self.start) } else { 0 };
                                // The difference in integer nanoseconds, then one
                                // rounding, as `stamp` is taken.
                                TraceValue::Num((nanoseconds - since) as f64 / 1e9)
                            }
                        }
                    }
                },
            };
            match mapped.section {
                Section::State => {}
                Section::Input => {
                    element.inputs.insert(mapped.name.clone(), value);
                }
                Section::Var => {
                    element.vars.insert(mapped.name.clone(), value);
                }
            }
        }
        Ok(element)
    }
}

fn seconds(nanoseconds: u64) -> f64 {
    nanoseconds as f64 / 1e9
}

/// Which ticks lack a field, from the indexes (and, for paths that index
/// into sequences, each message's lengths): per topic, the newest message
/// at each tick, walking both in order; then each field it feeds, with its
/// own `initial` and `max_age_ms`, and whether that message is too short. The first field lacking (in
/// mapping order) is the one named.
fn completeness(
    ticks: &[MessageRef],
    readers: &[Reader],
    fields: &[Mapped],
) -> Vec<Option<Missing>> {
    let mut missing = vec![None; ticks.len()];
    for (r, reader) in readers.iter().enumerate() {
        let fed: Vec<(usize, &Mapped)> = fields
            .iter()
            .enumerate()
            .filter(|(_, f)| matches!(f.source, Source::Field { reader, .. } if reader == r))
            .collect();
        if reader.is_tick {
            // Each tick's own message: complete unless it is short.
            for (k, absent) in reader.absent.iter().enumerate() {
                let short = fed.iter().find(|(_, mapped)| lacks_a_leaf(mapped, absent));
                if let Some(&(field, _)) = short {
                    Missing::Short { field }.note(&mut missing[k]);
                }
            }
            continue;
        }
        let mut next = 0;
        for (k, tick) in ticks.iter().enumerate() {
            while next < reader.messages.len() && reader.messages[next].log_time <= tick.log_time {
                next += 1;
            }
            let newest = next.checked_sub(1);
            for &(field, mapped) in &fed {
                let lacks = match newest {
                    None if mapped.initial.is_some() => None,
                    None => Some(Missing::NoMessage { field }),
                    Some(i) => {
                        let age = tick.log_time - reader.messages[i].log_time;
                        let short = || {
                            reader
                                .absent
                                .get(i)
                                .is_some_and(|absent| lacks_a_leaf(mapped, absent))
                        };
                        match mapped.max_age {
                            Some(max) if age > max => Some(Missing::TooOld { field, age, max }),
                            _ if short() => Some(Missing::Short { field }),
                            _ => None,
                        }
                    }
                };
                if let Some(lacks) = lacks {
                    lacks.note(&mut missing[k]);
                    break;
                }
            }
        }
    }
    missing
}

/// Whether `mapped` reads one of the leaves a message lacks (`absent`).
fn lacks_a_leaf(mapped: &Mapped, absent: &[usize]) -> bool {
    matches!(&mapped.source, Source::Field { leaves, .. }
        if leaves.iter().any(|leaf| absent.contains(leaf)))
}

/// Per message of a topic whose paths index into sequences, the leaves it
/// lacks. A message that cannot be read here lacks nothing: building the
/// element reads it again and says what is wrong with it.
fn absent_leaves(
    recording: &mut Recording,
    topic: &str,
    messages: &[MessageRef],
    extractor: &Extractor,
) -> Vec<Box<[usize]>> {
    messages
        .iter()
        .map(|message| match recording.data(topic, message) {
            Ok(data) => match extractor.extract(data) {
                Ok(values) => values
                    .iter()
                    .enumerate()
                    .filter(|(_, value)| value.is_none())
                    .map(|(leaf, _)| leaf)
                    .collect(),
                Err(_) => Box::default(),
            },
            Err(_) => Box::default(),
        })
        .collect()
}

/// The topics a mapping reads, gathered while its fields are resolved.
struct Opener<'r> {
    recording: &'r mut Recording,
    roots: Vec<PathBuf>,
    topics: Vec<PendingTopic>,
}

struct PendingTopic {
    name: String,
    index: usize,
    ty: Arc<MessageType>,
    is_tick: bool,
    /// The leaf paths to extract.
    paths: Vec<Vec<Step>>,
    /// The first mapping entry that reads it, for errors.
    span: Span,
}

impl Opener<'_> {
    /// The reader of topic `name`, resolving its type the first time.
    fn topic(&mut self, name: &str, span: Span) -> Result<usize, RosError> {
        if let Some(at) = self.topics.iter().position(|t| t.name == name) {
            return Ok(at);
        }
        let Some(index) = self.recording.topic(name) else {
            return Err(RosError::Mapping {
                span,
                message: unknown_topic(name, self.recording.topics()),
            });
        };
        let topic = &self.recording.topics()[index];
        if topic.serialization != "cdr" {
            return Err(RosError::Mapping {
                span,
                message: format!(
                    "topic `{name}` is serialized as `{}`; srtr reads ROS 2 `cdr` messages",
                    topic.serialization
                ),
            });
        }
        let type_name = topic.type_name.clone();
        let mut definitions = Definitions::new();
        let mut origin = "the recording".to_owned();
        if let Some((encoding, text)) = topic.definition.as_deref() {
            definitions
                .add_schema(&type_name, encoding, text)
                .map_err(|error| RosError::Mapping {
                    span,
                    message: format!(
                        "the recording's definition of `{type_name}` (topic `{name}`) cannot be read: {error}"
                    ),
                })?;
        }
        let mut looked = Vec::new();
        if topic.definition.is_none() {
            origin = "`.msg` files".to_owned();
            definitions
                .want(&type_name)
                .map_err(|error| RosError::Mapping {
                    span,
                    message: format!("topic `{name}` has type `{type_name}`: {error}"),
                })?;
        }
        if !definitions.missing().is_empty() {
            looked = definitions.load_from_roots(&self.roots);
        }
        let ty = definitions.resolve(&type_name).map_err(|error| {
            if definitions.missing().is_empty() {
                // Every type is there: the definition itself is at fault
                // (a cycle, too deep, too many fields).
                return RosError::Mapping {
                    span,
                    message: format!(
                        "topic `{name}` has type `{type_name}`, whose definition from {origin} cannot be read: {error}"
                    ),
                };
            }
            let places = if looked.is_empty() {
                "no `msg_path` in srtr.toml and no AMENT_PREFIX_PATH".to_owned()
            } else {
                let shown: Vec<String> = looked
                    .iter()
                    .take(6)
                    .map(|p| p.display().to_string())
                    .collect();
                format!(
                    "{}{}",
                    shown.join(", "),
                    if looked.len() > 6 {
                        format!(" and {} more", looked.len() - 6)
                    } else {
                        String::new()
                    }
                )
            };
            RosError::Mapping {
                span,
                message: format!(
                    "topic `{name}` has type `{type_name}`, whose definition is incomplete in {origin}: \
                     {error}; looked in {places} (add the install folder of its package to `msg_path`)"
                ),
            }
        })?;
        self.topics.push(PendingTopic {
            name: name.to_owned(),
            index,
            ty,
            is_tick: false,
            paths: Vec::new(),
            span,
        });
        Ok(self.topics.len() - 1)
    }

    /// Resolves one entry of the mapping; `max_age_ms` is the trace's.
    fn field(
        &mut self,
        map: &FieldMap,
        section: Section,
        max_age_ms: Option<u64>,
    ) -> Result<Mapped, RosError> {
        let mapping_error = |message: String| RosError::Mapping {
            span: map.span,
            message,
        };
        let (topic, path, conversion) = match &map.source {
            FieldSource::Stamp => {
                return Ok(Mapped {
                    name: map.name.clone(),
                    section,
                    value_type: "num",
                    source: Source::Stamp,
                    initial: None,
                    max_age: None,
                });
            }
            FieldSource::Field {
                topic,
                path,
                conversion,
            } => (topic, path, *conversion),
        };
        let reader = self.topic(topic, map.span)?;
        let steps = if path.is_empty() {
            Vec::new()
        } else {
            parse_field_path(path)
                .map_err(|problem| mapping_error(format!("field `{path}`: {problem}")))?
        };
        let pending = &self.topics[reader];
        let type_name = pending.ty.name.clone();
        let leaf = pending.ty.leaf(&steps).map_err(|error| {
            mapping_error(format!("topic `{topic}` ({type_name}): {}", error.message))
        })?;
        let what = if path.is_empty() {
            format!("`{topic}` ({type_name})")
        } else {
            format!("`{topic}.{path}`")
        };
        let value_type = match (&leaf, conversion) {
            (LeafKind::Bool, Conversion::Value) => "bool",
            (LeafKind::Message(_), Conversion::Value) => "vec2",
            _ => "num",
        };
        let (shape, suffixes): (Shape, &[&str]) = match (section, conversion, &leaf) {
            (Section::State, Conversion::Value, LeafKind::String | LeafKind::Integer) => {
                (Shape::State, &[])
            }
            (Section::State, ..) => {
                return Err(mapping_error(format!(
                    "the state must be a string field (the state's name) or an integer (its index \
                     in `states`); {what} is {}",
                    leaf_noun(&leaf)
                )));
            }
            (_, Conversion::Yaw, LeafKind::Message(ty))
                if has_numeric(ty, &["x", "y", "z", "w"]) =>
            {
                (Shape::Yaw, &["x", "y", "z", "w"])
            }
            (_, Conversion::Yaw, _) => {
                return Err(mapping_error(format!(
                    "`as = \"yaw\"` takes a quaternion (a message with `x`, `y`, `z`, `w`); {what} is {}",
                    leaf_noun(&leaf)
                )));
            }
            (_, Conversion::Seconds | Conversion::UnixSeconds, LeafKind::Message(ty))
                if has_integer(ty, &["sec", "nanosec"]) =>
            {
                (
                    Shape::Time {
                        relative: conversion == Conversion::Seconds,
                    },
                    &["sec", "nanosec"],
                )
            }
            (_, Conversion::Seconds | Conversion::UnixSeconds, _) => {
                return Err(mapping_error(format!(
                    "`as = \"{}\"` takes a time (a `builtin_interfaces/msg/Time`, with integer `sec` \
                     and `nanosec`, such as `header.stamp`); {what} is {}",
                    if conversion == Conversion::Seconds {
                        "seconds"
                    } else {
                        "unix_seconds"
                    },
                    leaf_noun(&leaf)
                )));
            }
            (_, Conversion::Value, LeafKind::Bool | LeafKind::Integer | LeafKind::Float) => {
                (Shape::Scalar, &[])
            }
            (_, Conversion::Value, LeafKind::Message(ty)) if has_numeric(ty, &["x", "y"]) => {
                (Shape::Vec2, &["x", "y"])
            }
            _ => {
                return Err(mapping_error(format!(
                    "{what} is {}; an input or var takes a number, a bool, or a message with \
                     numeric `x` and `y` (a vec2){}",
                    leaf_noun(&leaf),
                    match &leaf {
                        LeafKind::Array => "; name one element with `[i]`",
                        LeafKind::Message(ty) if has_integer(ty, &["sec", "nanosec"]) => {
                            "; a time (a header stamp) is read with `as = \"seconds\"` or \
                             `as = \"unix_seconds\"`"
                        }
                        LeafKind::Message(_) => "; name one of its fields",
                        _ => "",
                    }
                )));
            }
        };
        if let Some(initial) = &map.initial {
            let fits = match (&initial.value, shape) {
                (Initial::Str(_), Shape::State) => true,
                (Initial::Num(n), Shape::State) => n.fract() == 0.0 && *n >= 0.0,
                (Initial::Num(_), _) => value_type == "num",
                (Initial::Bool(_), _) => value_type == "bool",
                (Initial::Vec2(_), _) => value_type == "vec2",
                (Initial::Str(_), _) => false,
            };
            if !fits {
                let (field_gives, wanted) = if shape == Shape::State {
                    (
                        "a state".to_owned(),
                        "a state's name (or its index in `states`)".to_owned(),
                    )
                } else {
                    (
                        format!("{value_type} values"),
                        match value_type {
                            "vec2" => "`[x, y]`".to_owned(),
                            "bool" => "`true` or `false`".to_owned(),
                            _ => "a number".to_owned(),
                        },
                    )
                };
                return Err(RosError::Mapping {
                    span: initial.span,
                    message: format!(
                        "`initial` of `{}` is {}, but {what} gives {field_gives}: write {wanted}",
                        map.name,
                        match &initial.value {
                            Initial::Num(n) => format!("the number {n}"),
                            Initial::Bool(b) => format!("the bool {b}"),
                            Initial::Str(text) => format!("the string \"{text}\""),
                            Initial::Vec2([x, y]) => format!("the vec2 [{x}, {y}]"),
                        }
                    ),
                });
            }
        }
        let pending = &mut self.topics[reader];
        let mut leaves = Vec::new();
        let mut add = |steps: Vec<Step>| {
            let at = match pending.paths.iter().position(|p| *p == steps) {
                Some(at) => at,
                None => {
                    pending.paths.push(steps);
                    pending.paths.len() - 1
                }
            };
            leaves.push(at);
        };
        if suffixes.is_empty() {
            add(steps);
        } else {
            for suffix in suffixes {
                let mut leaf = steps.clone();
                leaf.push(Step::Field((*suffix).to_owned()));
                add(leaf);
            }
        }
        Ok(Mapped {
            name: map.name.clone(),
            section,
            value_type,
            source: Source::Field {
                reader,
                path: path.clone(),
                leaves,
                shape,
            },
            initial: map.initial.as_ref().map(|i| i.value.clone()),
            max_age: map
                .max_age_ms
                .or(max_age_ms)
                .map(|ms| ms.saturating_mul(1_000_000)),
        })
    }
}

/// Whether `ty` has integer fields called `names`.
fn has_integer(ty: &MessageType, names: &[&str]) -> bool {
    names.iter().all(|name| {
        ty.leaf(&[Step::Field((*name).to_owned())])
            .is_ok_and(|leaf| matches!(leaf, LeafKind::Integer))
    })
}

/// Whether `ty` has numeric fields called `names`.
fn has_numeric(ty: &MessageType, names: &[&str]) -> bool {
    names.iter().all(|name| {
        ty.leaf(&[Step::Field((*name).to_owned())])
            .is_ok_and(|leaf| matches!(leaf, LeafKind::Integer | LeafKind::Float))
    })
}

fn leaf_noun(leaf: &LeafKind) -> String {
    match leaf {
        LeafKind::Bool => "a bool".to_owned(),
        LeafKind::Integer => "an integer".to_owned(),
        LeafKind::Float => "a float".to_owned(),
        LeafKind::String => "a string".to_owned(),
        LeafKind::Message(ty) => format!("a message ({})", ty.name),
        LeafKind::Array => "an array".to_owned(),
    }
}

/// The error for a topic the recording lacks, with those it has.
fn unknown_topic(name: &str, topics: &[super::recording::Topic]) -> String {
    let mut message = format!("the recording has no topic `{name}`");
    if let Some(similar) = crate::check::similar(name, topics.iter().map(|t| t.name.as_str())) {
        message += &format!("; did you mean `{similar}`?");
    }
    let listed: Vec<String> = topics
        .iter()
        .take(12)
        .map(|t| format!("`{}` ({})", t.name, t.type_name))
        .collect();
    if listed.is_empty() {
        message += " (it has no topics)";
    } else {
        message += &format!(
            " (it has {}{})",
            listed.join(", "),
            if topics.len() > 12 { ", …" } else { "" }
        );
    }
    message
}
