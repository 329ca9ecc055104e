//! The project file `srtr.toml` (SPEC §6): which machine, which traces, which
//! corrections, and how to repair.
//!
//! [`parse`] reads the text with toml's span-keeping `DeTable` rather than
//! serde derive, so that every error points at the key or value at fault and
//! says what was expected in srtr's words. Paths are resolved against the
//! project file's directory but not opened: the caller reads the machine and
//! the traces, and then [`Project::check_corrections`] checks the corrections
//! against them. [`find`] and [`load`] are the only functions here that touch
//! the file system.

use std::borrow::Cow;
use std::collections::BTreeMap;
use std::fmt;
use std::ops::Range;
use std::path::{Path, PathBuf};

use toml::Spanned;
use toml::de::{DeTable, DeValue};

use crate::machine::Machine;
use crate::repair::KeepWeight;
pub use crate::repair::policy::RepairSettings;
use crate::span::{LineCol, LineIndex, Span};

pub(crate) mod mapping;

/// `corrections = "corrections.jsonl"`: corrections from a file of JSON Lines.
pub mod corrections_file;
pub use corrections_file::CorrectionsFile;

pub use crate::trace::{Conversion, FieldMap, FieldSource, Initial, RosMapping, SpannedText};

/// The name of the project file.
pub const FILE_NAME: &str = "srtr.toml";

/// A parsed `srtr.toml`.
#[derive(Clone, Debug, PartialEq)]
pub struct Project {
    /// The `srtr.toml` itself.
    pub path: PathBuf,
    /// Its text, which every span points into.
    pub source: String,
    /// The machine's `.rsm` file, resolved against the project's directory.
    pub machine: PathBuf,
    /// The value of `machine`.
    pub machine_span: Span,
    pub repair: RepairSettings,
    /// In source order.
    pub traces: Vec<TraceRef>,
    /// In source order, then those of `corrections_file` in its order; no
    /// two name the same trace and `t`.
    pub corrections: Vec<Correction>,
    /// `corrections = "…"`: the file of JSON Lines the corrections come
    /// from, read by [`corrections_file::read`] (the session does it).
    pub corrections_file: Option<CorrectionsFile>,
    /// `[[keep]]`, in source order: the stretches of traces whose outcomes
    /// a repair should keep (SPEC §4.2).
    pub keeps: Vec<Keep>,
    /// `[deploy]`: the ROS 2 parameters file the machine's parameters are
    /// bound to (SPEC §6.1).
    pub deploy: Option<Deploy>,
    /// `[codegen]`: the files generated from the machine, in source order
    /// (SPEC §9).
    pub codegen: Vec<GeneratedFile>,
}

/// One entry of `[traces]`: `name = "path"` or `name = { path, topic }`.
#[derive(Clone, Debug, PartialEq)]
pub struct TraceRef {
    pub name: String,
    /// Resolved against the project's directory.
    pub path: PathBuf,
    /// The MCAP topic, when not the default.
    pub topic: Option<String>,
    /// The name, as the key of the entry.
    pub span: Span,
    /// The value that names the file (the whole entry when it is inline).
    pub path_span: Span,
    /// For a ROS 2 recording (a table with `tick`): how its messages
    /// become elements.
    pub ros: Option<RosMapping>,
}

/// One `[[corrections]]` table: at `t` of `trace` the machine should go to
/// `expect`, or anywhere but `expect_not`.
#[derive(Clone, Debug, PartialEq)]
pub struct Correction {
    /// A name of `[traces]`.
    pub trace: String,
    /// `t = …` or `time = …`.
    pub at: At,
    /// The name of the state the machine should return; empty when the
    /// correction has `expect_not` instead.
    pub expect: String,
    /// `expect_not = "S"` or `["S", …]`: the states it should not return,
    /// each with its string's span; empty for `expect`.
    pub expect_not: Vec<(String, Span)>,
    pub note: Option<String>,
    /// The `[[corrections]]` header, or the inline table.
    pub span: Span,
    /// The whole correction: from `span` to its last line before the next
    /// correction or table (blank lines left out), for a hover over any of
    /// it.
    pub extent: Span,
    pub trace_span: Span,
    /// The value of `t` or `time`.
    pub t_span: Span,
    /// The value of `expect` (or `expect_not`).
    pub expect_span: Span,
    /// For a correction of the corrections file: its line there (every
    /// span is then the `corrections` value of `srtr.toml`).
    pub line: Option<u64>,
}

impl Correction {
    /// Where a message should say the correction is, beyond its span:
    /// ` (corrections.jsonl line 12)` for one of the corrections file.
    pub fn origin_suffix(&self, project: &Project) -> String {
        match (self.line, &project.corrections_file) {
            (Some(line), Some(file)) => format!(" ({} line {line})", file.written),
            _ => String::new(),
        }
    }

    /// Every state name the correction names, with its span: `expect`'s,
    /// or each of `expect_not`'s.
    pub fn state_names(&self) -> Vec<(&str, Span)> {
        if self.expect_not.is_empty() {
            vec![(self.expect.as_str(), self.expect_span)]
        } else {
            self.expect_not
                .iter()
                .map(|(name, span)| (name.as_str(), *span))
                .collect()
        }
    }
}

/// One `[[keep]]` table: the timesteps of `trace` from `from` to `to`
/// (inclusive; the whole trace without them) whose outcomes a repair should
/// keep.
#[derive(Clone, Debug, PartialEq)]
pub struct Keep {
    /// A name of `[traces]`.
    pub trace: String,
    /// `from = T` or `from_time = SECONDS`.
    pub from: Option<At>,
    /// `to = T` or `to_time = SECONDS`.
    pub to: Option<At>,
    /// The `[[keep]]` header, or the inline table.
    pub span: Span,
    pub trace_span: Span,
}

/// Where in its trace a correction is.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum At {
    /// `t = 5`: a timestep.
    Timestep(u64),
    /// `time = 12.35`: seconds since the recording's first message; the
    /// last tick at or before it (SPEC §5.1).
    Time(f64),
}

impl At {
    /// The timestep, when the correction names one.
    pub fn timestep(self) -> Option<u64> {
        match self {
            At::Timestep(t) => Some(t),
            At::Time(_) => None,
        }
    }
}

impl std::str::FromStr for At {
    type Err = String;

    /// `--at` on the command line (SPEC §5.1): `50` is a timestep, `5.0s`
    /// seconds since the recording's first message.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let expected = "expected a timestep (`50`) or a time in seconds since the \
                        recording's first message (`5.0s`)";
        if let Some(seconds) = s.strip_suffix('s') {
            return match seconds.parse::<f64>() {
                Ok(x) if x.is_finite() && x >= 0.0 && !seconds.starts_with('+') => Ok(At::Time(x)),
                _ => Err(format!("{expected}, found `{s}`")),
            };
        }
        match s.parse::<u64>() {
            Ok(t) if !s.starts_with('+') => Ok(At::Timestep(t)),
            _ if s.parse::<f64>().is_ok_and(|x| x.is_finite() && x >= 0.0) => Err(format!(
                "{expected}, found `{s}`: a time needs its unit, as in `{s}s`"
            )),
            _ => Err(format!("{expected}, found `{s}`")),
        }
    }
}

impl fmt::Display for At {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            At::Timestep(t) => write!(f, "t={t}"),
            At::Time(seconds) => write!(f, "time={seconds}"),
        }
    }
}

/// Something wrong with a project file: where, and what was expected.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ProjectError {
    /// The `srtr.toml`.
    pub path: PathBuf,
    /// The key or value at fault; `None` when the file could not be read.
    pub span: Option<Span>,
    /// Where `span` starts, 1-based, for [`fmt::Display`] (which has no
    /// source text to compute it from).
    pub line_col: Option<LineCol>,
    pub message: String,
}

impl fmt::Display for ProjectError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.line_col {
            Some(LineCol { line, column }) => write!(
                f,
                "{}:{line}:{column}: {}",
                self.path.display(),
                self.message
            ),
            None => write!(f, "{}: {}", self.path.display(), self.message),
        }
    }
}

impl std::error::Error for ProjectError {}

/// The nearest `srtr.toml` in the directory of `start` (a file or a
/// directory) or above it, as Cargo finds `Cargo.toml`. The search starts
/// from the canonical directory, so `..` and symbolic links mean what they
/// mean to the file system, and the path returned is absolute.
pub fn find(start: &Path) -> Option<PathBuf> {
    let directory = if start.is_dir() {
        start
    } else {
        start.parent()?
    };
    let directory = if directory.as_os_str().is_empty() {
        Path::new(".")
    } else {
        directory
    };
    let directory = std::fs::canonicalize(directory).ok()?;
    directory
        .ancestors()
        .map(|ancestor| ancestor.join(FILE_NAME))
        .find(|candidate| candidate.is_file())
}

/// Reads and parses the project file at `path`.
pub fn load(path: &Path) -> Result<Project, ProjectError> {
    let text = crate::source_file::read_text(path, crate::source_file::Kind::Project).map_err(
        |error| ProjectError {
            path: path.to_owned(),
            span: None,
            line_col: None,
            message: format!("cannot read the project file: {error}"),
        },
    )?;
    parse(path, &text)
}

/// Parses `text`, the contents of the project file at `path`. The error is
/// the first of [`parse_all`]'s.
pub fn parse(path: &Path, text: &str) -> Result<Project, ProjectError> {
    parse_all(path, text).map_err(|mut errors| errors.swap_remove(0))
}

/// Parses `text`, the contents of the project file at `path`; on failure
/// every error that is not a consequence of another, in source order (at
/// least one). TOML syntax comes first and alone. Then the keys of each
/// table are read in source order, `[[corrections]]` last (they name
/// `[traces]`): every unknown key is reported, and reading stops at the
/// first other problem, which is reported too, unless it is a missing key
/// and there are unknown ones (a misspelt `expect` makes `expect` missing).
pub fn parse_all(path: &Path, text: &str) -> Result<Project, Vec<ProjectError>> {
    let reader = Reader::new(path, text);
    let read = parse_with(&reader);
    let mut errors = reader.unknown.take();
    match read {
        Ok(project) if errors.is_empty() => return Ok(project),
        Ok(_) => {}
        // A key reported missing beside unknown keys is most likely one of
        // them misspelt: the unknown key says it better.
        Err(_) if !errors.is_empty() && reader.missing_key.get() => {}
        Err(error) => errors.push(error),
    }
    errors.sort_by_key(|e| e.span.map(|s| s.start));
    Err(errors)
}

fn parse_with(reader: &Reader<'_>) -> Result<Project, ProjectError> {
    let text = reader.source;
    let document = DeTable::parse(text).map_err(|error| {
        let span = error.span().unwrap_or(0..0);
        let mut message = error.message().to_owned();
        // toml says only "duplicate key"; which one is worth saying.
        if message == "duplicate key"
            && let Some(key) = text.get(span.clone())
        {
            message = format!("duplicate key `{}`", key.trim_matches(['"', '\'']));
        }
        reader.error(span, message)
    })?;
    reader.project(document.get_ref())
}

impl Project {
    /// The 1-based line of `span`'s start, for messages.
    pub fn line_of(&self, span: Span) -> usize {
        LineIndex::new(&self.source)
            .line_col(&self.source, span.start)
            .line
    }

    /// Checks every correction against the machine and the traces: the
    /// trace exists, has an element at `t`, and `expect` is a state.
    /// `loaded` names the traces that could be read, and `lookup(trace, t)`
    /// says whether a trace is loaded (`None` if not) and whether it has an
    /// element at `t`.
    pub fn check_corrections(
        &self,
        machine: &Machine,
        loaded: &[&str],
        lookup: &mut dyn FnMut(&str, At) -> Option<Timestep>,
    ) -> Vec<ProjectError> {
        let reader = Reader::new(&self.path, &self.source);
        let trace_names: Vec<&str> = self
            .traces
            .iter()
            .map(|t| t.name.as_str())
            .filter(|name| loaded.contains(name))
            .collect();
        let state_names: Vec<&str> = machine.states.iter().map(|s| s.name.as_str()).collect();
        let mut errors = Vec::new();
        for correction in &self.corrections {
            // A correction of the corrections file says its line first.
            let error = |span: Span, message: String| {
                let message = match (correction.line, &self.corrections_file) {
                    (Some(line), Some(file)) => {
                        format!("`{}` line {line}: {message}", file.written)
                    }
                    _ => message,
                };
                reader.error(span.range(), message)
            };
            match lookup(&correction.trace, correction.at) {
                None => errors.push(error(
                    correction.trace_span,
                    unknown_trace(&correction.trace, &trace_names),
                )),
                Some(Timestep::Present) => {}
                Some(Timestep::Missing { range, nearest }) => errors.push(error(
                    correction.t_span,
                    missing_timestep(
                        &correction.trace,
                        range,
                        nearest,
                        correction.at.timestep().unwrap_or_default(),
                    ),
                )),
                Some(Timestep::NoTick(why)) => {
                    errors.push(error(correction.t_span, why));
                }
            }
            for (name, span) in correction.state_names() {
                if machine.state_named(name).is_some() {
                    continue;
                }
                let mut message = format!(
                    "`{name}` is not a state of `{}`; expected one of {}",
                    machine.name,
                    quoted(&state_names)
                );
                if let Some(similar) = crate::check::similar(name, state_names.iter().copied()) {
                    message += &format!("; did you mean `{similar}`?");
                }
                errors.push(error(span, message));
            }
        }
        errors
    }
}

/// Whether a loaded trace has an element at some `t`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Timestep {
    Present,
    /// No element at `t`: the trace's first and last `t`, and the nearest
    /// timesteps below and above, where the reader knows them.
    Missing {
        range: Option<(u64, u64)>,
        nearest: (Option<u64>, Option<u64>),
    },
    /// A `time` that names no tick of the trace, and why.
    NoTick(String),
}

const TOP_KEYS: [&str; 7] = [
    "machine",
    "repair",
    "traces",
    "corrections",
    "keep",
    "deploy",
    "codegen",
];
pub(crate) const REPAIR_KEYS: [&str; 5] =
    ["penalty", "cost", "timeout_ms", "keep_weight", "placement"];
pub(crate) const KEEP_KEYS: [&str; 5] = ["trace", "from", "to", "from_time", "to_time"];
const TRACE_KEYS: [&str; 2] = ["path", "topic"];
pub(crate) const CORRECTION_KEYS: [&str; 6] =
    ["trace", "t", "time", "expect", "expect_not", "note"];

/// `[deploy]`, read with this file's [`Reader`].
pub(crate) mod deploy_section;
pub use deploy_section::{Deploy, DeployName};

/// `[codegen]`, read with this file's [`Reader`].
pub(crate) mod codegen_section;
pub use codegen_section::GeneratedFile;

type Key<'i> = Spanned<Cow<'i, str>>;
type Value<'i> = Spanned<DeValue<'i>>;

/// One project file being read.
struct Reader<'a> {
    /// The `srtr.toml`, for errors.
    path: &'a Path,
    /// Its text, for positions and for quoting values.
    source: &'a str,
    index: LineIndex,
    /// What relative paths are relative to.
    directory: &'a Path,
    /// Every unknown key met: reading goes on past them, so that all are
    /// reported at once.
    unknown: std::cell::RefCell<Vec<ProjectError>>,
    /// Whether the problem that stopped the reading is a missing key.
    missing_key: std::cell::Cell<bool>,
}

impl<'a> Reader<'a> {
    fn new(path: &'a Path, source: &'a str) -> Reader<'a> {
        Reader {
            path,
            source,
            index: LineIndex::new(source),
            directory: path.parent().unwrap_or(Path::new("")),
            unknown: std::cell::RefCell::new(Vec::new()),
            missing_key: std::cell::Cell::new(false),
        }
    }

    fn error(&self, span: Range<usize>, message: impl Into<String>) -> ProjectError {
        let span = Span::from(span);
        ProjectError {
            path: self.path.to_owned(),
            span: Some(span),
            line_col: Some(self.index.line_col(self.source, span.start)),
            message: message.into(),
        }
    }

    fn project(&self, root: &DeTable<'_>) -> Result<Project, ProjectError> {
        let mut machine = None;
        let mut repair = RepairSettings::default();
        let mut traces = Vec::new();
        let mut corrections = None;
        let mut corrections_file = None;
        let mut keeps = None;
        let mut deploy = None;
        let mut codegen = Vec::new();
        for (key, value) in in_source_order(root) {
            match key.get_ref().as_ref() {
                "machine" => {
                    let text =
                        self.non_empty_string(value, "`machine`", "the path of the `.rsm` file")?;
                    machine = Some((self.directory.join(text), Span::from(value.span())));
                }
                "repair" => repair = self.repair(value)?,
                "traces" => traces = self.traces(value)?,
                "corrections" => match value.get_ref() {
                    DeValue::String(_) => {
                        let written = self.non_empty_string(
                            value,
                            "`corrections`",
                            "the path of a file of JSON Lines, or `[[corrections]]` tables",
                        )?;
                        corrections_file = Some(CorrectionsFile {
                            path: self.directory.join(written),
                            written: written.to_owned(),
                            span: Span::from(value.span()),
                        });
                    }
                    _ => corrections = Some(value),
                },
                "keep" => keeps = Some(value),
                "deploy" => deploy = Some(self.deploy(value)?),
                "codegen" => codegen = self.codegen(value)?,
                _ => self.unknown_key(key, None, &TOP_KEYS),
            }
        }
        let Some((machine, machine_span)) = machine else {
            return Err(self.missing(0..0, "missing key `machine`, the path of the `.rsm` file"));
        };
        let corrections = match corrections {
            Some(value) => self.corrections(value, &traces)?,
            None => Vec::new(),
        };
        let keeps = match keeps {
            Some(value) => self.keeps(value, &traces)?,
            None => Vec::new(),
        };
        Ok(Project {
            path: self.path.to_owned(),
            source: self.source.to_owned(),
            machine,
            machine_span,
            repair,
            traces,
            corrections,
            corrections_file,
            keeps,
            deploy,
            codegen,
        })
    }

    fn repair(&self, value: &Value<'_>) -> Result<RepairSettings, ProjectError> {
        let table = self.table(value, "`repair`")?;
        let mut settings = RepairSettings::default();
        for (key, value) in in_source_order(table) {
            match key.get_ref().as_ref() {
                "penalty" => {
                    let penalty = number(value.get_ref()).filter(|p| p.is_finite() && *p > 0.0);
                    let Some(penalty) = penalty else {
                        return Err(self.error(
                            value.span(),
                            format!(
                                "`penalty` must be a positive finite number, found {}",
                                self.found(value)
                            ),
                        ));
                    };
                    settings.penalty = Some(penalty);
                }
                "cost" => {
                    let cost = value.get_ref().as_str().and_then(|s| s.parse().ok());
                    let Some(cost) = cost else {
                        return Err(self.error(
                            value.span(),
                            format!(
                                "`cost` must be `absolute`, `relative` or `range`, found {}",
                                self.found(value)
                            ),
                        ));
                    };
                    settings.cost = Some(cost);
                }
                "timeout_ms" => {
                    let timeout = integer(value.get_ref())
                        .filter(|&ms| ms > 0)
                        .and_then(|ms| u64::try_from(ms).ok());
                    let Some(timeout) = timeout else {
                        return Err(self.error(
                            value.span(),
                            format!(
                                "`timeout_ms` must be a positive integer (milliseconds), found {}",
                                self.found(value)
                            ),
                        ));
                    };
                    settings.timeout_ms = Some(timeout);
                }
                "keep_weight" => {
                    let weight = match value.get_ref() {
                        DeValue::String(s) if s.as_ref() == "auto" => Some(KeepWeight::Auto),
                        other => number(other)
                            .filter(|w| w.is_finite() && *w > 0.0)
                            .map(KeepWeight::Fixed),
                    };
                    let Some(weight) = weight else {
                        return Err(self.error(
                            value.span(),
                            format!(
                                "`keep_weight` must be `\"auto\"` or a positive finite number \
                                 (a fraction of `penalty`), found {}",
                                self.found(value)
                            ),
                        ));
                    };
                    settings.keep_weight = Some(weight);
                }
                "placement" => {
                    let placement = value.get_ref().as_str().and_then(|s| s.parse().ok());
                    let Some(placement) = placement else {
                        return Err(self.error(
                            value.span(),
                            format!(
                                "`placement` must be `edge` or `center`, found {}",
                                self.found(value)
                            ),
                        ));
                    };
                    settings.placement = Some(placement);
                }
                _ => self.unknown_key(key, Some("`[repair]`"), &REPAIR_KEYS),
            }
        }
        Ok(settings)
    }

    fn traces(&self, value: &Value<'_>) -> Result<Vec<TraceRef>, ProjectError> {
        let table = self.table(value, "`traces`")?;
        in_source_order(table)
            .map(|(key, value)| self.trace(key, value))
            .collect()
    }

    fn trace(&self, key: &Key<'_>, value: &Value<'_>) -> Result<TraceRef, ProjectError> {
        let name = key.get_ref().as_ref();
        if name.is_empty()
            || !name
                .chars()
                .all(|c| c.is_alphanumeric() || matches!(c, '_' | '-' | '.'))
        {
            return Err(self.error(
                key.span(),
                format!(
                    "trace name {:?} must be letters, digits, `_`, `-` and `.`, so that \
                     `--correct NAME:T=STATE` can name it",
                    name
                ),
            ));
        }
        let (path, topic, path_span) = match value.get_ref() {
            DeValue::String(_) => {
                let text = self.non_empty_string(
                    value,
                    &format!("trace `{name}`"),
                    "the path of the trace file",
                )?;
                (self.directory.join(text), None, Span::from(value.span()))
            }
            DeValue::Table(table) if is_ros_mapping(table) => {
                let Some(path) = table.get("path") else {
                    return Err(self.missing(
                        value.span(),
                        format!("missing key `path` in trace `{name}` (the rosbag2 folder, `.mcap` or `.db3`)"),
                    ));
                };
                let text = self.non_empty_string(
                    path,
                    &format!("`path` of trace `{name}`"),
                    "the rosbag2 folder, `.mcap` or `.db3`",
                )?;
                let path_span = Span::from(path.span());
                let path = self.directory.join(text);
                let ros = self.ros_mapping(name, table, value)?;
                return Ok(TraceRef {
                    name: name.to_owned(),
                    path,
                    topic: None,
                    span: Span::from(key.span()),
                    path_span,
                    ros: Some(ros),
                });
            }
            DeValue::Table(table) => {
                let mut path = None;
                let mut topic = None;
                for (entry_key, entry) in in_source_order(table) {
                    match entry_key.get_ref().as_ref() {
                        "path" => {
                            let text = self.non_empty_string(
                                entry,
                                &format!("`path` of trace `{name}`"),
                                "the path of the trace file",
                            )?;
                            path = Some((self.directory.join(text), Span::from(entry.span())));
                        }
                        "topic" => {
                            let text = self.non_empty_string(
                                entry,
                                &format!("`topic` of trace `{name}`"),
                                "the MCAP topic",
                            )?;
                            topic = Some(text.to_owned());
                        }
                        _ => self.unknown_key(
                            entry_key,
                            Some(&format!("trace `{name}`")),
                            &TRACE_KEYS,
                        ),
                    }
                }
                let Some((path, path_span)) = path else {
                    return Err(self.missing(
                        value.span(),
                        format!("missing key `path` in trace `{name}`"),
                    ));
                };
                (path, topic, path_span)
            }
            _ => {
                return Err(self.error(
                    value.span(),
                    format!(
                        "trace `{name}` must be a path or a table `{{ path = \"…\", topic = \"…\" }}`, \
                         found {}",
                        self.found(value)
                    ),
                ));
            }
        };
        Ok(TraceRef {
            name: name.to_owned(),
            path,
            topic,
            span: Span::from(key.span()),
            path_span,
            ros: None,
        })
    }

    fn corrections(
        &self,
        value: &Value<'_>,
        traces: &[TraceRef],
    ) -> Result<Vec<Correction>, ProjectError> {
        let items = match value.get_ref() {
            DeValue::Array(items) => items,
            _ => {
                return Err(self.error(
                    value.span(),
                    format!(
                        "`corrections` must be an array of tables (`[[corrections]]`), found {}",
                        self.found(value)
                    ),
                ));
            }
        };
        let trace_names: Vec<&str> = traces.iter().map(|trace| trace.name.as_str()).collect();
        let mut corrections: Vec<Correction> = Vec::new();
        let mut seen: BTreeMap<(&str, String), Span> = BTreeMap::new();
        for item in items.iter() {
            let correction = self.correction(item)?;
            if !trace_names.contains(&correction.trace.as_str()) {
                return Err(self.error(
                    correction.trace_span.range(),
                    unknown_trace(&correction.trace, &trace_names),
                ));
            }
            corrections.push(correction);
        }
        for i in 0..corrections.len() {
            corrections[i].extent = extent(self.source, &corrections, i);
        }
        for correction in &corrections {
            let at = match correction.at {
                At::Timestep(t) => format!("t {t}"),
                At::Time(seconds) => format!("time {seconds}"),
            };
            let key = (correction.trace.as_str(), at);
            if let Some(first) = seen.get(&key) {
                let first = self.index.line_col(self.source, first.start);
                return Err(self.error(
                    correction.span.range(),
                    format!(
                        "a second correction for trace `{}` at {}; the first is on line {}",
                        correction.trace, key.1, first.line
                    ),
                ));
            }
            seen.insert(key, correction.span);
        }
        Ok(corrections)
    }

    fn correction(&self, item: &Value<'_>) -> Result<Correction, ProjectError> {
        let DeValue::Table(table) = item.get_ref() else {
            return Err(self.error(
                item.span(),
                format!(
                    "a correction must be a table with `trace`, `t` and `expect`, found {}",
                    self.found(item)
                ),
            ));
        };
        let mut trace = None;
        let mut at: Option<(At, Span, &str)> = None;
        // (`expect`'s name, `expect_not`'s names, which key it was).
        type Expectation<'k> = (String, Vec<(String, Span)>, &'k str);
        let mut expect: Option<Expectation<'_>> = None;
        let mut expect_span = Span::empty(0);
        let mut note = None;
        for (key, value) in in_source_order(table) {
            let span = Span::from(value.span());
            match key.get_ref().as_ref() {
                "trace" => {
                    let text = self.non_empty_string(value, "`trace`", "a name from `[traces]`")?;
                    trace = Some((text.to_owned(), span));
                }
                "t" | "time" => {
                    let which = key.get_ref().as_ref();
                    if let Some((_, _, first)) = at {
                        return Err(self.error(
                            key.span(),
                            format!(
                                "a correction has `t` (a timestep) or `time` (seconds since the \
                                 recording's first message), not both; this one has `{first}` already"
                            ),
                        ));
                    }
                    let parsed = if which == "t" {
                        integer(value.get_ref())
                            .and_then(|t| u64::try_from(t).ok())
                            .map(At::Timestep)
                    } else {
                        number(value.get_ref())
                            .filter(|s| s.is_finite() && *s >= 0.0)
                            .map(At::Time)
                    };
                    let Some(parsed) = parsed else {
                        let expected = if which == "t" {
                            "`t` must be a non-negative integer"
                        } else {
                            "`time` must be a non-negative number of seconds"
                        };
                        return Err(self.error(
                            value.span(),
                            format!("{expected}, found {}", self.found(value)),
                        ));
                    };
                    at = Some((parsed, span, if which == "t" { "t" } else { "time" }));
                }
                "expect" | "expect_not" => {
                    let which = key.get_ref().as_ref();
                    if let Some((_, _, first)) = &expect {
                        return Err(self.error(
                            key.span(),
                            format!(
                                "a correction has `expect` (the state it should return) or \
                                 `expect_not` (states it should not), not both; this one has \
                                 `{first}` already"
                            ),
                        ));
                    }
                    if which == "expect" {
                        let text =
                            self.non_empty_string(value, "`expect`", "the name of a state")?;
                        expect = Some((text.to_owned(), Vec::new(), "expect"));
                    } else {
                        expect = Some((String::new(), self.expect_not(value)?, "expect_not"));
                    }
                    expect_span = span;
                }
                "note" => {
                    let DeValue::String(text) = value.get_ref() else {
                        return Err(self.error(
                            value.span(),
                            format!("`note` must be a string, found {}", self.found(value)),
                        ));
                    };
                    note = Some(text.to_string());
                }
                _ => self.unknown_key(key, Some("`[[corrections]]`"), &CORRECTION_KEYS),
            }
        }
        let missing = |key: &str| {
            self.missing(
                item.span(),
                format!("missing key `{key}` in `[[corrections]]`"),
            )
        };
        let (trace, trace_span) = trace.ok_or_else(|| missing("trace"))?;
        let (at, t_span, _) = at.ok_or_else(|| {
            self.missing(
                item.span(),
                "missing key `t` (a timestep) or `time` (seconds) in `[[corrections]]`",
            )
        })?;
        let (expect, expect_not, _) = expect.ok_or_else(|| {
            self.missing(
                item.span(),
                "missing key `expect` (the state it should return) or `expect_not` (states it \
                 should not) in `[[corrections]]`",
            )
        })?;
        Ok(Correction {
            trace,
            at,
            expect,
            expect_not,
            note,
            span: Span::from(item.span()),
            extent: Span::from(item.span()),
            trace_span,
            t_span,
            expect_span,
            line: None,
        })
    }

    /// `expect_not`: a state's name or a non-empty array of them.
    fn expect_not(&self, value: &Value<'_>) -> Result<Vec<(String, Span)>, ProjectError> {
        let what = "the name of a state, or an array of them";
        match value.get_ref() {
            DeValue::Array(items) if !items.is_empty() => items
                .iter()
                .map(|item| {
                    let text = self.non_empty_string(item, "each of `expect_not`", "a state")?;
                    Ok((text.to_owned(), Span::from(item.span())))
                })
                .collect(),
            DeValue::Array(_) => Err(self.error(
                value.span(),
                format!("`expect_not` must not be empty ({what})"),
            )),
            _ => {
                let text = self.non_empty_string(value, "`expect_not`", what)?;
                Ok(vec![(text.to_owned(), Span::from(value.span()))])
            }
        }
    }

    fn keeps(&self, value: &Value<'_>, traces: &[TraceRef]) -> Result<Vec<Keep>, ProjectError> {
        let DeValue::Array(items) = value.get_ref() else {
            return Err(self.error(
                value.span(),
                format!(
                    "`keep` must be an array of tables (`[[keep]]`), found {}",
                    self.found(value)
                ),
            ));
        };
        let trace_names: Vec<&str> = traces.iter().map(|trace| trace.name.as_str()).collect();
        items
            .iter()
            .map(|item| {
                let keep = self.keep(item)?;
                if !trace_names.contains(&keep.trace.as_str()) {
                    return Err(self.error(
                        keep.trace_span.range(),
                        unknown_trace_of("`[[keep]]`", &keep.trace, &trace_names),
                    ));
                }
                Ok(keep)
            })
            .collect()
    }

    fn keep(&self, item: &Value<'_>) -> Result<Keep, ProjectError> {
        let DeValue::Table(table) = item.get_ref() else {
            return Err(self.error(
                item.span(),
                format!(
                    "a `[[keep]]` must be a table with `trace` (and optionally `from` and `to`), \
                     found {}",
                    self.found(item)
                ),
            ));
        };
        let mut trace = None;
        let mut ends: [Option<(At, &str)>; 2] = [None, None];
        for (key, value) in in_source_order(table) {
            let name = key.get_ref().as_ref();
            match name {
                "trace" => {
                    let text = self.non_empty_string(value, "`trace`", "a name from `[traces]`")?;
                    trace = Some((text.to_owned(), Span::from(value.span())));
                }
                "from" | "to" | "from_time" | "to_time" => {
                    let end = usize::from(name.starts_with("to"));
                    if let Some((_, first)) = ends[end] {
                        return Err(self.error(
                            key.span(),
                            format!(
                                "a `[[keep]]` has `{}` (a timestep) or `{}` (seconds), not \
                                 both; this one has `{first}` already",
                                ["from", "to"][end],
                                ["from_time", "to_time"][end]
                            ),
                        ));
                    }
                    let at = if name.ends_with("_time") {
                        number(value.get_ref())
                            .filter(|s| s.is_finite() && *s >= 0.0)
                            .map(At::Time)
                    } else {
                        integer(value.get_ref())
                            .and_then(|t| u64::try_from(t).ok())
                            .map(At::Timestep)
                    };
                    let Some(at) = at else {
                        let expected = if name.ends_with("_time") {
                            "a non-negative number of seconds"
                        } else {
                            "a non-negative integer timestep"
                        };
                        return Err(self.error(
                            value.span(),
                            format!("`{name}` must be {expected}, found {}", self.found(value)),
                        ));
                    };
                    ends[end] = Some((at, name));
                }
                _ => self.unknown_key(key, Some("`[[keep]]`"), &KEEP_KEYS),
            }
        }
        let (trace, trace_span) =
            trace.ok_or_else(|| self.missing(item.span(), "missing key `trace` in `[[keep]]`"))?;
        let [from, to] = ends.map(|end| end.map(|(at, _)| at));
        let backwards = match (from, to) {
            (Some(At::Timestep(a)), Some(At::Timestep(b))) => a > b,
            (Some(At::Time(a)), Some(At::Time(b))) => a > b,
            _ => false,
        };
        if backwards {
            return Err(self.error(
                item.span(),
                format!(
                    "this `[[keep]]` ends before it starts ({} > {})",
                    from.map(|a| a.to_string()).unwrap_or_default(),
                    to.map(|a| a.to_string()).unwrap_or_default()
                ),
            ));
        }
        Ok(Keep {
            trace,
            from,
            to,
            span: Span::from(item.span()),
            trace_span,
        })
    }

    /// The table of `value`, or an error naming `what`.
    fn table<'v, 'i>(
        &self,
        value: &'v Value<'i>,
        what: &str,
    ) -> Result<&'v DeTable<'i>, ProjectError> {
        match value.get_ref() {
            DeValue::Table(table) => Ok(table),
            _ => Err(self.error(
                value.span(),
                format!("{what} must be a table, found {}", self.found(value)),
            )),
        }
    }

    /// The string of `value`, which must not be empty; `key` names the
    /// value in errors and `what` says what the string means.
    fn non_empty_string<'v>(
        &self,
        value: &'v Value<'_>,
        key: &str,
        what: &str,
    ) -> Result<&'v str, ProjectError> {
        match value.get_ref() {
            DeValue::String(text) if !text.is_empty() => Ok(text.as_ref()),
            DeValue::String(_) => {
                Err(self.error(value.span(), format!("{key} must not be empty ({what})")))
            }
            _ => Err(self.error(
                value.span(),
                format!(
                    "{key} must be a string ({what}), found {}",
                    self.found(value)
                ),
            )),
        }
    }

    /// The error for a required key that is absent.
    fn missing(&self, span: Range<usize>, message: impl Into<String>) -> ProjectError {
        self.missing_key.set(true);
        self.error(span, message)
    }

    /// Records an unknown key; reading goes on.
    fn unknown_key(&self, key: &Key<'_>, within: Option<&str>, known: &[&str]) {
        let within = within.map(|w| format!(" in {w}")).unwrap_or_default();
        let error = self.error(
            key.span(),
            format!(
                "unknown key `{}`{within}; expected one of {}",
                key.get_ref(),
                quoted(known)
            ),
        );
        self.unknown.borrow_mut().push(error);
    }

    /// What the file has where something else was expected: a scalar as it
    /// is written, a table or an array by its kind.
    fn found(&self, value: &Value<'_>) -> String {
        match value.get_ref() {
            DeValue::Table(_) => "a table".to_owned(),
            DeValue::Array(_) => "an array".to_owned(),
            _ => match self.source.get(value.span()) {
                Some(text) if !text.trim().is_empty() => text.trim().to_owned(),
                _ => "nothing".to_owned(),
            },
        }
    }
}

/// Whether a trace table maps a ROS 2 recording (SPEC §5.1) rather than
/// naming a trace file and its topic.
fn is_ros_mapping(table: &DeTable<'_>) -> bool {
    ["tick", "state", "inputs", "vars", "max_age_ms", "msg_path"]
        .iter()
        .any(|key| table.contains_key(*key))
}

/// The entries of `table` in the order they appear in the file (toml keeps
/// them sorted by key), so that the first error reported is the first one.
fn in_source_order<'t, 'i>(
    table: &'t DeTable<'i>,
) -> impl Iterator<Item = (&'t Key<'i>, &'t Value<'i>)> {
    let mut entries: Vec<(&Key<'i>, &Value<'i>)> = table.iter().collect();
    entries.sort_by_key(|(key, _)| (key.span().start, key.span().end));
    entries.into_iter()
}

/// A TOML integer as a number wide enough for any of them.
fn integer(value: &DeValue<'_>) -> Option<i128> {
    let integer = value.as_integer()?;
    i128::from_str_radix(integer.as_str(), integer.radix()).ok()
}

/// A TOML integer or float as an f64 (NaN and infinities included: the
/// caller decides whether they are acceptable).
fn number(value: &DeValue<'_>) -> Option<f64> {
    match value {
        DeValue::Integer(_) => integer(value).map(|i| i as f64),
        DeValue::Float(float) => float.as_str().parse().ok(),
        _ => None,
    }
}

/// `` `a`, `b`, `c` ``.
fn quoted(names: &[&str]) -> String {
    let quoted: Vec<String> = names.iter().map(|name| format!("`{name}`")).collect();
    quoted.join(", ")
}

fn unknown_trace(name: &str, defined: &[&str]) -> String {
    unknown_trace_of("correction", name, defined)
}

/// [`unknown_trace`] for what `who` is (`correction`, `[[keep]]`).
fn unknown_trace_of(who: &str, name: &str, defined: &[&str]) -> String {
    if defined.is_empty() {
        format!("{who} names trace `{name}`, but `[traces]` defines none")
    } else {
        format!(
            "{who} names trace `{name}`, which `[traces]` does not define (defined: {})",
            defined.join(", ")
        )
    }
}

/// Why `t` is not in trace `name`, with the timesteps that are.
fn missing_timestep(
    name: &str,
    range: Option<(u64, u64)>,
    nearest: (Option<u64>, Option<u64>),
    t: u64,
) -> String {
    let Some((first, last)) = range else {
        return format!("trace `{name}` has no t {t}: it is empty");
    };
    let nearest = match nearest {
        (Some(below), Some(above)) => format!("; the nearest are t {below} and t {above}"),
        (Some(only), None) | (None, Some(only)) => format!("; the nearest is t {only}"),
        (None, None) => String::new(),
    };
    format!("trace `{name}` has no t {t}: it runs from t {first} to t {last}{nearest}")
}

/// The text of correction `i`: from its start to the next correction or
/// table, whichever comes first (toml keeps only the spans of the header or
/// inline table and of each value).
fn extent(source: &str, corrections: &[Correction], i: usize) -> Span {
    let c = &corrections[i];
    let start = c.span.start;
    let fields = [
        c.span.end,
        c.trace_span.end,
        c.t_span.end,
        c.expect_span.end,
    ];
    let mut end = fields.into_iter().max().unwrap_or(start);
    if let Some(next) = corrections
        .get(i + 1)
        .map(|n| n.span.start)
        .filter(|n| *n > end)
    {
        end = next;
    } else {
        let rest = source.get(end..).unwrap_or("");
        end += rest.find("\n[").unwrap_or(rest.len());
    }
    // Not the blank lines before whatever follows.
    let text = source.get(start..end).unwrap_or("");
    Span::new(start, start + text.trim_end().len())
}

#[cfg(test)]
mod tests {
    use expect_test::{Expect, expect};

    use super::*;
    use crate::repair::{CostMode, Options, Placement};
    use crate::trace::{Trace, TraceElement};

    /// The project of `text`, as if it were `project/srtr.toml`.
    fn parse_ok(text: &str) -> Project {
        match parse(Path::new("project/srtr.toml"), text) {
            Ok(project) => project,
            Err(error) => panic!("expected a project, got {error}"),
        }
    }

    /// An error as the CLI prints it, and the text its span covers.
    fn render(error: &ProjectError, source: &str) -> String {
        let covered = error
            .span
            .and_then(|span| source.get(span.range()))
            .unwrap_or("");
        format!("{error}\n  at `{covered}`\n")
    }

    /// Parses `text` and snapshots its error.
    fn check_error(text: &str, expect: Expect) {
        match parse(Path::new("srtr.toml"), text) {
            Ok(project) => panic!("expected an error, got {project:?}"),
            Err(error) => expect.assert_eq(&render(&error, text)),
        }
    }

    const SPEC_EXAMPLE: &str = r#"machine = "attacker.rsm"

[repair]
penalty = 1.0          # H
cost = "absolute"      # or "relative", "range"
timeout_ms = 10000

[traces]
run1 = "traces/run1.jsonl"
game3 = { path = "traces/game3.mcap", topic = "/attacker/trace" }

[[corrections]]
trace = "run1"
t = 5
expect = "KICK"
note = "should have kicked: ball right in front"   # optional
"#;

    #[test]
    fn reads_the_spec_example() {
        let project = parse_ok(SPEC_EXAMPLE);
        let at = |span: Span| &SPEC_EXAMPLE[span.range()];
        assert_eq!(project.path, Path::new("project/srtr.toml"));
        assert_eq!(project.source, SPEC_EXAMPLE);
        assert_eq!(project.machine, Path::new("project/attacker.rsm"));
        assert_eq!(at(project.machine_span), "\"attacker.rsm\"");
        assert_eq!(
            project.repair,
            RepairSettings {
                penalty: Some(1.0),
                cost: Some(CostMode::Absolute),
                timeout_ms: Some(10_000),
                ..RepairSettings::default()
            }
        );
        assert_eq!(
            project.traces,
            [
                TraceRef {
                    name: "run1".to_owned(),
                    path: PathBuf::from("project/traces/run1.jsonl"),
                    topic: None,
                    span: project.traces[0].span,
                    path_span: project.traces[0].path_span,
                    ros: None,
                },
                TraceRef {
                    name: "game3".to_owned(),
                    path: PathBuf::from("project/traces/game3.mcap"),
                    topic: Some("/attacker/trace".to_owned()),
                    span: project.traces[1].span,
                    path_span: project.traces[1].path_span,
                    ros: None,
                },
            ]
        );
        assert_eq!(at(project.traces[0].span), "run1");
        assert_eq!(at(project.traces[1].span), "game3");
        let [correction] = project.corrections.as_slice() else {
            panic!("one correction: {:?}", project.corrections);
        };
        assert_eq!(correction.trace, "run1");
        assert_eq!(correction.at, At::Timestep(5));
        assert_eq!(correction.expect, "KICK");
        assert_eq!(
            correction.note.as_deref(),
            Some("should have kicked: ball right in front")
        );
        assert_eq!(at(correction.span), "[[corrections]]");
        assert_eq!(at(correction.trace_span), "\"run1\"");
        assert_eq!(at(correction.t_span), "5");
        assert_eq!(at(correction.expect_span), "\"KICK\"");
    }

    #[test]
    fn only_the_machine_is_required() {
        let project = parse_ok("machine = \"m.rsm\"\n");
        assert_eq!(project.repair, RepairSettings::default());
        assert_eq!(project.repair.options(), Options::default());
        assert!(project.traces.is_empty());
        assert!(project.corrections.is_empty());
    }

    #[test]
    fn settings_fill_in_defaults() {
        let project = parse_ok("machine = \"m.rsm\"\n[repair]\ncost = \"range\"\npenalty = 10\n");
        assert_eq!(
            project.repair.options(),
            Options {
                penalty: 10.0,
                cost: CostMode::Range,
                timeout_ms: Options::default().timeout_ms,
                ..Options::default()
            }
        );
        let project = parse_ok("machine = \"m.rsm\"\nrepair = { timeout_ms = 1_000 }\n");
        assert_eq!(project.repair.timeout_ms, Some(1000));
        assert_eq!(project.repair.options().penalty, 1.0);
    }

    #[test]
    fn paths_resolve_against_the_project_directory() {
        let text = "machine = \"../m.rsm\"\n[traces]\na = \"/abs/a.jsonl\"\n";
        let project = parse(Path::new("srtr.toml"), text).expect("parses");
        assert_eq!(project.machine, Path::new("../m.rsm"));
        let project = parse(Path::new("/work/p/srtr.toml"), text).expect("parses");
        assert_eq!(project.machine, Path::new("/work/p/../m.rsm"));
        assert_eq!(project.traces[0].path, Path::new("/abs/a.jsonl"));
    }

    #[test]
    fn at_reads_a_timestep_or_seconds() {
        assert_eq!("50".parse::<At>(), Ok(At::Timestep(50)));
        assert_eq!("5.0s".parse::<At>(), Ok(At::Time(5.0)));
        assert_eq!("0s".parse::<At>(), Ok(At::Time(0.0)));
        let unitless = "5.0".parse::<At>().expect_err("a time needs its unit");
        assert!(
            unitless.ends_with("found `5.0`: a time needs its unit, as in `5.0s`"),
            "{unitless}"
        );
        for bad in ["-1", "-1s", "abc", "", "s", "infs", "NaNs", "+5", "1e400s"] {
            let error = bad.parse::<At>().expect_err("not a timestep or a time");
            assert!(
                error.starts_with("expected a timestep (`50`)"),
                "{bad}: {error}"
            );
        }
    }

    #[test]
    fn corrections_may_be_inline_and_keep_source_order() {
        let text = r#"machine = "m.rsm"
traces = { b = "b.jsonl", a = "a.jsonl" }
corrections = [
  { trace = "b", t = 9, expect = "X" },
  { trace = "a", t = 0x10, expect = "Y" },
]
"#;
        let project = parse_ok(text);
        let names: Vec<&str> = project.traces.iter().map(|t| t.name.as_str()).collect();
        assert_eq!(names, ["b", "a"]);
        let corrections: Vec<(&str, u64)> = project
            .corrections
            .iter()
            .map(|c| (c.trace.as_str(), c.at.timestep().expect("a t")))
            .collect();
        assert_eq!(corrections, [("b", 9), ("a", 16)]);
        assert_eq!(
            &text[project.corrections[0].span.range()],
            r#"{ trace = "b", t = 9, expect = "X" }"#
        );
    }

    #[test]
    fn a_ros_2_recording_is_mapped_field_by_field() {
        let text = r#"machine = "m.rsm"

[traces.game3]
path = "bags/game3"
tick = "/attacker/state"
state = "/attacker/state.data"
max_age_ms = 200
msg_path = ["../ws/install"]

[traces.game3.inputs]
ballLoc = "/vision/ball.pose.position"
robotAng = { field = "/odom.pose.pose.orientation", as = "yaw" }
time = "stamp"
whole = "/point"

[traces.game3.vars]
lastKick = "/attacker/last_kick.data[2]"

[[corrections]]
trace = "game3"
time = 12.35
expect = "KICK"
"#;
        let project = parse_ok(text);
        let trace = &project.traces[0];
        assert_eq!(trace.path, PathBuf::from("project/bags/game3"));
        let ros = trace.ros.as_ref().expect("a mapping");
        assert_eq!(ros.tick.value, "/attacker/state");
        assert_eq!(&text[ros.tick.span.range()], "\"/attacker/state\"");
        assert_eq!(ros.max_age_ms, Some(200));
        assert_eq!(ros.msg_path, [PathBuf::from("project/../ws/install")]);
        let field = |topic: &str, path: &str, conversion| FieldSource::Field {
            topic: topic.to_owned(),
            path: path.to_owned(),
            conversion,
        };
        assert_eq!(
            ros.state.source,
            field("/attacker/state", "data", Conversion::Value)
        );
        let inputs: Vec<(&str, &FieldSource)> = ros
            .inputs
            .iter()
            .map(|f| (f.name.as_str(), &f.source))
            .collect();
        assert_eq!(
            inputs,
            [
                (
                    "ballLoc",
                    &field("/vision/ball", "pose.position", Conversion::Value)
                ),
                (
                    "robotAng",
                    &field("/odom", "pose.pose.orientation", Conversion::Yaw)
                ),
                ("time", &FieldSource::Stamp),
                ("whole", &field("/point", "", Conversion::Value)),
            ]
        );
        assert_eq!(
            &text[ros.inputs[1].span.range()],
            "\"/odom.pose.pose.orientation\""
        );
        assert_eq!(
            ros.vars[0].source,
            field("/attacker/last_kick", "data[2]", Conversion::Value)
        );
        assert_eq!(project.corrections[0].at, At::Time(12.35));
        assert_eq!(&text[project.corrections[0].t_span.range()], "12.35");
    }

    #[test]
    fn bad_ros_2_mappings() {
        let head = "machine = \"m.rsm\"\n[traces.g]\npath = \"b\"\n";
        check_error(
            &format!("{head}state = \"/s.data\"\n"),
            expect![[r#"
                srtr.toml:2:1: missing key `tick` in trace `g` (the topic with one message per element)
                  at `[traces.g]`
            "#]],
        );
        check_error(
            &format!("{head}tick = \"/s.data\"\nstate = \"/s.data\"\n"),
            expect![[r#"
                srtr.toml:4:8: `tick` of trace `g` must be a topic, without a field: found `/s.data`; a topic name has no `.`
                  at `"/s.data"`
            "#]],
        );
        check_error(
            &format!(
                "{head}tick = \"/s\"\nstate = \"/s.data\"\n[traces.g.inputs]\nx = \"odom.x\"\n"
            ),
            expect![[r#"
                srtr.toml:7:5: `x` in `inputs` of trace `g` must start with a topic (`/…`), then `.` and the field, as in "/odom.pose.pose.position", or be "stamp"; found "odom.x"
                  at `"odom.x"`
            "#]],
        );
        check_error(
            &format!("{head}tick = \"/s\"\nstate = \"stamp\"\n"),
            expect![[r#"
                srtr.toml:5:9: `state` of trace `g` cannot be `stamp`, the tick's time: it must be a message field
                  at `"stamp"`
            "#]],
        );
        check_error(
            &format!(
                "{head}tick = \"/s\"\nstate = \"/s.data\"\n[traces.g.inputs]\na = {{ field = \"/o.q\", as = \"roll\" }}\n"
            ),
            expect![[r#"
                srtr.toml:7:28: `as` of `a` in `inputs` of trace `g` must be "yaw" (the yaw of a quaternion), "seconds" (a header stamp, since the recording's first message) or "unix_seconds" (a header stamp, since the Unix epoch), found "roll"
                  at `"roll"`
            "#]],
        );
        check_error(
            &format!("{head}tick = \"/s\"\nstate = \"/s.data\"\ntopic = \"/t\"\n"),
            expect![[r#"
                srtr.toml:6:1: trace `g` is a ROS 2 recording (it has `tick`): its topics are named in `tick`, `state`, `inputs` and `vars`, not `topic`
                  at `topic`
            "#]],
        );
        check_error(
            &format!(
                "{head}tick = \"/s\"\nstate = \"/s.data\"\n[[corrections]]\ntrace = \"g\"\nt = 1\ntime = 2.0\nexpect = \"A\"\n"
            ),
            expect![[r#"
                srtr.toml:9:1: a correction has `t` (a timestep) or `time` (seconds since the recording's first message), not both; this one has `t` already
                  at `time`
            "#]],
        );
        check_error(
            &format!(
                "{head}tick = \"/s\"\nstate = \"/s.data\"\n[[corrections]]\ntrace = \"g\"\ntime = -2.0\nexpect = \"A\"\n"
            ),
            expect![[r#"
                srtr.toml:8:8: `time` must be a non-negative number of seconds, found -2.0
                  at `-2.0`
            "#]],
        );
    }

    #[test]
    fn fields_may_have_an_initial_value_their_own_max_age_and_read_times() {
        let text = r#"machine = "m.rsm"
[traces.g]
path = "b"
tick = "/s"
state = { field = "/s.data", initial = "WAIT" }
max_age_ms = 200
[traces.g.inputs]
ballLoc = { field = "/vision/ball.pose.position", initial = [0, 0.5], max_age_ms = 500 }
kicked = { field = "/k.data", initial = false }
seen = { field = "/b.header.stamp", as = "seconds", initial = -1 }
wall = { field = "/b.header.stamp", as = "unix_seconds" }
"#;
        let project = parse_ok(text);
        let ros = project.traces[0].ros.as_ref().expect("a mapping");
        let initial = |map: &FieldMap| map.initial.as_ref().map(|i| i.value.clone());
        assert_eq!(initial(&ros.state), Some(Initial::Str("WAIT".to_owned())));
        let fields: Vec<(&str, Option<Initial>, Option<u64>)> = ros
            .inputs
            .iter()
            .map(|f| (f.name.as_str(), initial(f), f.max_age_ms))
            .collect();
        assert_eq!(
            fields,
            [
                ("ballLoc", Some(Initial::Vec2([0.0, 0.5])), Some(500)),
                ("kicked", Some(Initial::Bool(false)), None),
                ("seen", Some(Initial::Num(-1.0)), None),
                ("wall", None, None),
            ]
        );
        let span = ros.inputs[0].initial.as_ref().expect("initial").span;
        assert_eq!(&text[span.range()], "[0, 0.5]");
        let conversions: Vec<Conversion> = ros
            .inputs
            .iter()
            .filter_map(|f| match &f.source {
                FieldSource::Field { conversion, .. } => Some(*conversion),
                FieldSource::Stamp => None,
            })
            .collect();
        assert_eq!(
            conversions,
            [
                Conversion::Value,
                Conversion::Value,
                Conversion::Seconds,
                Conversion::UnixSeconds
            ]
        );
    }

    #[test]
    fn bad_initial_values_and_field_ages() {
        let head = "machine = \"m.rsm\"\n[traces.g]\npath = \"b\"\ntick = \"/s\"\nstate = \"/s.data\"\n[traces.g.inputs]\n";
        check_error(
            &format!("{head}b = {{ field = \"/b.p\", initial = [0, 0, 0] }}\n"),
            expect![[r#"
                srtr.toml:7:33: `initial` of `b` in `inputs` of trace `g` must be a number, a bool, a state's name or `[x, y]` (the value before the topic's first message), found an array
                  at `[0, 0, 0]`
            "#]],
        );
        check_error(
            &format!("{head}b = {{ field = \"/b.p\", initial = nan }}\n"),
            expect![[r#"
                srtr.toml:7:33: `initial` of `b` in `inputs` of trace `g` must be a number, a bool, a state's name or `[x, y]` (the value before the topic's first message), found nan
                  at `nan`
            "#]],
        );
        check_error(
            &format!("{head}b = {{ field = \"/b.p\", max_age_ms = -5 }}\n"),
            expect![[r#"
                srtr.toml:7:36: `max_age_ms` must be a positive integer (milliseconds), found -5
                  at `-5`
            "#]],
        );
        check_error(
            &format!("{head}t = {{ field = \"stamp\", initial = 0 }}\n"),
            expect![[r#"
                srtr.toml:7:34: `t` in `inputs` of trace `g` is `stamp`, the tick's time, which every element has: it takes no `initial`
                  at `0`
            "#]],
        );
        check_error(
            &format!("{head}t = {{ field = \"stamp\", max_age_ms = 10 }}\n"),
            expect![[r#"
                srtr.toml:7:37: `t` in `inputs` of trace `g` is `stamp`, the tick's time, which is never old: it takes no `max_age_ms`
                  at `10`
            "#]],
        );
        check_error(
            &format!("{head}b = {{ field = \"/b.p\", inital = 0 }}\n"),
            expect![[r#"
                srtr.toml:7:23: unknown key `inital` in `b` in `inputs` of trace `g`; expected one of `field`, `as`, `initial`, `max_age_ms`
                  at `inital`
            "#]],
        );
    }

    #[test]
    fn trace_tables_may_be_written_as_sections() {
        let project =
            parse_ok("machine = \"m.rsm\"\n[traces.game3]\npath = \"g.mcap\"\ntopic = \"/t\"\n");
        assert_eq!(project.traces[0].name, "game3");
        assert_eq!(project.traces[0].topic.as_deref(), Some("/t"));
    }

    #[test]
    fn syntax_errors() {
        check_error(
            "machine = \n",
            expect![[r#"
                srtr.toml:1:11: string values must be quoted, expected literal string
                  at ``
            "#]],
        );
        check_error(
            "machine = \"m.rsm\"\n[repair\npenalty = 1\n",
            expect![[r#"
                srtr.toml:2:8: unclosed table, expected `]`
                  at ``
            "#]],
        );
        check_error(
            "machine = \"m.rsm\"\n[repair]\npenalty = 1\n[repair]\n",
            expect![[r#"
                srtr.toml:4:2: duplicate key `repair`
                  at `repair`
            "#]],
        );
        check_error(
            "machine = \"a\"\nmachine = \"b\"\n",
            expect![[r#"
                srtr.toml:2:1: duplicate key `machine`
                  at `machine`
            "#]],
        );
    }

    #[test]
    fn missing_machine() {
        check_error(
            "[repair]\npenalty = 2\n",
            expect![[r#"
                srtr.toml:1:1: missing key `machine`, the path of the `.rsm` file
                  at ``
            "#]],
        );
        check_error(
            "machine = 3\n",
            expect![[r#"
                srtr.toml:1:11: `machine` must be a string (the path of the `.rsm` file), found 3
                  at `3`
            "#]],
        );
        check_error(
            "machine = ''\n",
            expect![[r#"
                srtr.toml:1:11: `machine` must not be empty (the path of the `.rsm` file)
                  at `''`
            "#]],
        );
    }

    #[test]
    fn unknown_keys() {
        check_error(
            "machine = \"m.rsm\"\ntrace = {}\n",
            expect![[r#"
                srtr.toml:2:1: unknown key `trace`; expected one of `machine`, `repair`, `traces`, `corrections`, `keep`, `deploy`, `codegen`
                  at `trace`
            "#]],
        );
        check_error(
            "machine = \"m.rsm\"\n[repair]\npenalti = 2\n",
            expect![[r#"
                srtr.toml:3:1: unknown key `penalti` in `[repair]`; expected one of `penalty`, `cost`, `timeout_ms`, `keep_weight`, `placement`
                  at `penalti`
            "#]],
        );
        check_error(
            "machine = \"m.rsm\"\n[traces]\ng = { path = \"g.mcap\", topik = \"/t\" }\n",
            expect![[r#"
                srtr.toml:3:24: unknown key `topik` in trace `g`; expected one of `path`, `topic`
                  at `topik`
            "#]],
        );
        check_error(
            "machine = \"m.rsm\"\n[traces]\nr = \"r.jsonl\"\n[[corrections]]\ntrace = \"r\"\nt = 1\nexpected = \"A\"\n",
            expect![[r#"
                srtr.toml:7:1: unknown key `expected` in `[[corrections]]`; expected one of `trace`, `t`, `time`, `expect`, `expect_not`, `note`
                  at `expected`
            "#]],
        );
    }

    #[test]
    fn every_unknown_key_is_reported_with_the_problems_before_them() {
        let text = "machine = \"m.rsm\"\n[repair]\npenalti = 2\ncost = \"absolute\"\ntimeout = 5\n\
                    [traces]\nr = \"r.jsonl\"\n[[corrections]]\ntrace = \"r\"\nt = 1\nexpected = \"A\"\n";
        let errors = parse_all(Path::new("srtr.toml"), text).expect_err("three unknown keys");
        let shown: Vec<String> = errors.iter().map(ToString::to_string).collect();
        assert_eq!(
            shown,
            [
                "srtr.toml:3:1: unknown key `penalti` in `[repair]`; expected one of `penalty`, `cost`, `timeout_ms`, `keep_weight`, `placement`",
                "srtr.toml:5:1: unknown key `timeout` in `[repair]`; expected one of `penalty`, `cost`, `timeout_ms`, `keep_weight`, `placement`",
                "srtr.toml:11:1: unknown key `expected` in `[[corrections]]`; expected one of `trace`, `t`, `time`, `expect`, `expect_not`, `note`",
            ],
            "the missing `expect` follows from the misspelt key and is not reported"
        );
        // Another problem is reported too, in its place in the file.
        let text = "machine = \"m.rsm\"\n[[corrections]]\ntrace = \"r\"\nt = -1\nexpect = \"A\"\n\
                    [traces]\nr = \"r.jsonl\"\n[repair]\npenalti = 2\n";
        let errors = parse_all(Path::new("srtr.toml"), text).expect_err("two problems");
        assert_eq!(errors.len(), 2, "{errors:?}");
        assert_eq!(errors[0].line_col.map(|l| l.line), Some(4), "{errors:?}");
        assert!(errors[1].message.contains("`penalti`"), "{errors:?}");
        // `parse` gives the first.
        let error = parse(Path::new("srtr.toml"), text).expect_err("an error");
        assert_eq!(error, errors[0]);
    }

    #[test]
    fn the_first_problem_in_the_file_is_reported() {
        // `b` sorts before `z`, but `z` comes first in the file.
        check_error(
            "machine = \"m.rsm\"\n[repair]\nzeta = 1\nbeta = 2\n",
            expect![[r#"
                srtr.toml:3:1: unknown key `zeta` in `[repair]`; expected one of `penalty`, `cost`, `timeout_ms`, `keep_weight`, `placement`
                  at `zeta`
            "#]],
        );
    }

    #[test]
    fn keeps_expect_not_and_the_generalising_settings() {
        let project = parse_ok(
            "machine = \"m.rsm\"\n[repair]\nkeep_weight = 0.2\nplacement = \"center\"\n\
             [traces]\ngood = \"g.jsonl\"\nrun = \"r.jsonl\"\n\
             [[keep]]\ntrace = \"good\"\n\
             [[keep]]\ntrace = \"run\"\nfrom = 3\nto = 40\n\
             [[keep]]\ntrace = \"run\"\nfrom_time = 1.5\n\
             [[corrections]]\ntrace = \"run\"\nt = 12\nexpect_not = \"KICK\"\n\
             [[corrections]]\ntrace = \"run\"\nt = 13\nexpect_not = [\"KICK\", \"GOTO\"]\n",
        );
        let options = project.repair.options();
        assert_eq!(options.keep_weight, KeepWeight::Fixed(0.2));
        assert_eq!(options.placement, Placement::Center);
        let ends: Vec<(&str, Option<At>, Option<At>)> = project
            .keeps
            .iter()
            .map(|k| (k.trace.as_str(), k.from, k.to))
            .collect();
        assert_eq!(
            ends,
            [
                ("good", None, None),
                ("run", Some(At::Timestep(3)), Some(At::Timestep(40))),
                ("run", Some(At::Time(1.5)), None),
            ]
        );
        let names = |i: usize| -> Vec<String> {
            project.corrections[i]
                .state_names()
                .into_iter()
                .map(|(name, span)| format!("{name} at {}", &project.source[span.range()]))
                .collect()
        };
        assert_eq!(names(0), ["KICK at \"KICK\""]);
        assert_eq!(names(1), ["KICK at \"KICK\"", "GOTO at \"GOTO\""]);
        assert_eq!(project.corrections[0].expect, "");
        let defaults = parse_ok("machine = \"m.rsm\"\n").repair.options();
        assert_eq!(defaults.keep_weight, KeepWeight::Auto);
        assert_eq!(defaults.placement, Placement::Edge);
    }

    #[test]
    fn bad_keeps_and_expect_not() {
        let head = "machine = \"m.rsm\"\n[traces]\nrun = \"r.jsonl\"\n";
        check_error(
            &format!("{head}[[keep]]\ntrace = \"other\"\n"),
            expect![[r#"
                srtr.toml:5:9: `[[keep]]` names trace `other`, which `[traces]` does not define (defined: run)
                  at `"other"`
            "#]],
        );
        check_error(
            &format!("{head}[[keep]]\nfrom = 3\n"),
            expect![[r#"
            srtr.toml:4:1: missing key `trace` in `[[keep]]`
              at `[[keep]]`
        "#]],
        );
        check_error(
            &format!("{head}[[keep]]\ntrace = \"run\"\nfrom = 9\nto = 3\n"),
            expect![[r#"
                srtr.toml:4:1: this `[[keep]]` ends before it starts (t=9 > t=3)
                  at `[[keep]]`
            "#]],
        );
        check_error(
            &format!("{head}[[keep]]\ntrace = \"run\"\nfrom = 1\nfrom_time = 2.0\n"),
            expect![[r#"
                srtr.toml:7:1: a `[[keep]]` has `from` (a timestep) or `from_time` (seconds), not both; this one has `from` already
                  at `from_time`
            "#]],
        );
        check_error(
            &format!("{head}[[keep]]\ntrace = \"run\"\nto_time = -1\n"),
            expect![[r#"
                srtr.toml:6:11: `to_time` must be a non-negative number of seconds, found -1
                  at `-1`
            "#]],
        );
        check_error(
            "machine = \"m.rsm\"\nkeep = 3\n",
            expect![[r#"
                srtr.toml:2:8: `keep` must be an array of tables (`[[keep]]`), found 3
                  at `3`
            "#]],
        );
        check_error(
            &format!(
                "{head}[[corrections]]\ntrace = \"run\"\nt = 1\nexpect = \"A\"\nexpect_not = \"B\"\n"
            ),
            expect![[r#"
                srtr.toml:8:1: a correction has `expect` (the state it should return) or `expect_not` (states it should not), not both; this one has `expect` already
                  at `expect_not`
            "#]],
        );
        check_error(
            &format!("{head}[[corrections]]\ntrace = \"run\"\nt = 1\nexpect_not = []\n"),
            expect![[r#"
                srtr.toml:7:14: `expect_not` must not be empty (the name of a state, or an array of them)
                  at `[]`
            "#]],
        );
        check_error(
            &format!("{head}[[corrections]]\ntrace = \"run\"\nt = 1\nexpect_not = [\"A\", 3]\n"),
            expect![[r#"
                srtr.toml:7:20: each of `expect_not` must be a string (a state), found 3
                  at `3`
            "#]],
        );
        check_error(
            &format!("{head}[[corrections]]\ntrace = \"run\"\nt = 1\n"),
            expect![[r#"
                srtr.toml:4:1: missing key `expect` (the state it should return) or `expect_not` (states it should not) in `[[corrections]]`
                  at `[[corrections]]`
            "#]],
        );
        check_error(
            "machine = \"m.rsm\"\n[repair]\nkeep_weight = \"heavy\"\n",
            expect![[r#"
                srtr.toml:3:15: `keep_weight` must be `"auto"` or a positive finite number (a fraction of `penalty`), found "heavy"
                  at `"heavy"`
            "#]],
        );
        check_error(
            "machine = \"m.rsm\"\n[repair]\nkeep_weight = 0\n",
            expect![[r#"
                srtr.toml:3:15: `keep_weight` must be `"auto"` or a positive finite number (a fraction of `penalty`), found 0
                  at `0`
            "#]],
        );
        check_error(
            "machine = \"m.rsm\"\n[repair]\nplacement = \"middle\"\n",
            expect![[r#"
                srtr.toml:3:13: `placement` must be `edge` or `center`, found "middle"
                  at `"middle"`
            "#]],
        );
    }

    #[test]
    fn bad_repair_settings() {
        check_error(
            "machine = \"m.rsm\"\n[repair]\npenalty = -1\n",
            expect![[r#"
                srtr.toml:3:11: `penalty` must be a positive finite number, found -1
                  at `-1`
            "#]],
        );
        check_error(
            "machine = \"m.rsm\"\n[repair]\npenalty = 0.0\n",
            expect![[r#"
                srtr.toml:3:11: `penalty` must be a positive finite number, found 0.0
                  at `0.0`
            "#]],
        );
        check_error(
            "machine = \"m.rsm\"\n[repair]\npenalty = inf\n",
            expect![[r#"
                srtr.toml:3:11: `penalty` must be a positive finite number, found inf
                  at `inf`
            "#]],
        );
        check_error(
            "machine = \"m.rsm\"\n[repair]\npenalty = nan\n",
            expect![[r#"
                srtr.toml:3:11: `penalty` must be a positive finite number, found nan
                  at `nan`
            "#]],
        );
        check_error(
            "machine = \"m.rsm\"\n[repair]\npenalty = \"1\"\n",
            expect![[r#"
                srtr.toml:3:11: `penalty` must be a positive finite number, found "1"
                  at `"1"`
            "#]],
        );
        check_error(
            "machine = \"m.rsm\"\n[repair]\ncost = \"foo\"\n",
            expect![[r#"
                srtr.toml:3:8: `cost` must be `absolute`, `relative` or `range`, found "foo"
                  at `"foo"`
            "#]],
        );
        check_error(
            "machine = \"m.rsm\"\n[repair]\ntimeout_ms = 0\n",
            expect![[r#"
                srtr.toml:3:14: `timeout_ms` must be a positive integer (milliseconds), found 0
                  at `0`
            "#]],
        );
        check_error(
            "machine = \"m.rsm\"\n[repair]\ntimeout_ms = 1.5\n",
            expect![[r#"
                srtr.toml:3:14: `timeout_ms` must be a positive integer (milliseconds), found 1.5
                  at `1.5`
            "#]],
        );
        check_error(
            "machine = \"m.rsm\"\nrepair = [1, 2]\n",
            expect![[r#"
                srtr.toml:2:10: `repair` must be a table, found an array
                  at `[1, 2]`
            "#]],
        );
    }

    #[test]
    fn bad_traces() {
        check_error(
            "machine = \"m.rsm\"\n[traces]\nrun1 = 3\n",
            expect![[r#"
                srtr.toml:3:8: trace `run1` must be a path or a table `{ path = "…", topic = "…" }`, found 3
                  at `3`
            "#]],
        );
        check_error(
            "machine = \"m.rsm\"\n[traces]\nrun1 = { topic = \"/t\" }\n",
            expect![[r#"
                srtr.toml:3:8: missing key `path` in trace `run1`
                  at `{ topic = "/t" }`
            "#]],
        );
        check_error(
            "machine = \"m.rsm\"\n[traces]\nrun1 = \"\"\n",
            expect![[r#"
                srtr.toml:3:8: trace `run1` must not be empty (the path of the trace file)
                  at `""`
            "#]],
        );
        check_error(
            "machine = \"m.rsm\"\n[traces]\n\"run:1\" = \"r.jsonl\"\n",
            expect![[r#"
                srtr.toml:3:1: trace name "run:1" must be letters, digits, `_`, `-` and `.`, so that `--correct NAME:T=STATE` can name it
                  at `"run:1"`
            "#]],
        );
        check_error(
            "machine = \"m.rsm\"\ntraces = \"r.jsonl\"\n",
            expect![[r#"
                srtr.toml:2:10: `traces` must be a table, found "r.jsonl"
                  at `"r.jsonl"`
            "#]],
        );
    }

    /// A project with trace `run1` and one correction whose body is `body`.
    fn correction(body: &str) -> String {
        format!("machine = \"m.rsm\"\n[traces]\nrun1 = \"r.jsonl\"\n[[corrections]]\n{body}")
    }

    #[test]
    fn bad_corrections() {
        check_error(
            &correction("trace = \"run1\"\nt = -1\nexpect = \"KICK\"\n"),
            expect![[r#"
                srtr.toml:6:5: `t` must be a non-negative integer, found -1
                  at `-1`
            "#]],
        );
        check_error(
            &correction("trace = \"run1\"\nt = 5.0\nexpect = \"KICK\"\n"),
            expect![[r#"
                srtr.toml:6:5: `t` must be a non-negative integer, found 5.0
                  at `5.0`
            "#]],
        );
        check_error(
            &correction("trace = \"run1\"\nt = \"5\"\nexpect = \"KICK\"\n"),
            expect![[r#"
                srtr.toml:6:5: `t` must be a non-negative integer, found "5"
                  at `"5"`
            "#]],
        );
        check_error(
            &correction("trace = \"run1\"\nexpect = \"KICK\"\n"),
            expect![[r#"
                srtr.toml:4:1: missing key `t` (a timestep) or `time` (seconds) in `[[corrections]]`
                  at `[[corrections]]`
            "#]],
        );
        check_error(
            &correction("trace = \"run1\"\nt = 5\nexpect = 1\n"),
            expect![[r#"
                srtr.toml:7:10: `expect` must be a string (the name of a state), found 1
                  at `1`
            "#]],
        );
        check_error(
            &correction("trace = \"run1\"\nt = 5\nexpect = \"A\"\nnote = false\n"),
            expect![[r#"
                srtr.toml:8:8: `note` must be a string, found false
                  at `false`
            "#]],
        );
        check_error(
            &correction("trace = \"run2\"\nt = 5\nexpect = \"KICK\"\n"),
            expect![[r#"
                srtr.toml:5:9: correction names trace `run2`, which `[traces]` does not define (defined: run1)
                  at `"run2"`
            "#]],
        );
        check_error(
            "machine = \"m.rsm\"\n[[corrections]]\ntrace = \"run1\"\nt = 5\nexpect = \"KICK\"\n",
            expect![[r#"
                srtr.toml:3:9: correction names trace `run1`, but `[traces]` defines none
                  at `"run1"`
            "#]],
        );
        check_error(
            "machine = \"m.rsm\"\n[corrections]\ntrace = \"run1\"\n",
            expect![[r#"
                srtr.toml:2:1: `corrections` must be an array of tables (`[[corrections]]`), found a table
                  at `[corrections]`
            "#]],
        );
        check_error(
            "machine = \"m.rsm\"\ncorrections = [1]\n",
            expect![[r#"
                srtr.toml:2:16: a correction must be a table with `trace`, `t` and `expect`, found 1
                  at `1`
            "#]],
        );
    }

    #[test]
    fn duplicate_corrections() {
        check_error(
            &correction(
                "trace = \"run1\"\nt = 5\nexpect = \"KICK\"\n\n[[corrections]]\ntrace = \"run1\"\nt = 5\nexpect = \"GOTO\"\n",
            ),
            expect![[r#"
                srtr.toml:9:1: a second correction for trace `run1` at t 5; the first is on line 4
                  at `[[corrections]]`
            "#]],
        );
    }

    #[test]
    fn errors_without_a_span_have_no_position() {
        let error = load(Path::new("/nonexistent/srtr.toml")).expect_err("no such file");
        assert_eq!(error.span, None);
        assert!(
            error
                .to_string()
                .starts_with("/nonexistent/srtr.toml: cannot read the project file: "),
            "{error}"
        );
    }

    #[test]
    fn columns_count_characters() {
        check_error(
            "# Größe\nmachine = \"m.rsm\" # π\n[repair]\n\"größe\" = 1\n",
            expect![[r#"
                srtr.toml:4:1: unknown key `größe` in `[repair]`; expected one of `penalty`, `cost`, `timeout_ms`, `keep_weight`, `placement`
                  at `"größe"`
            "#]],
        );
        check_error(
            "machine = \"m.rsm\"\n[repair]\ncost = \"größer\" # ä\n",
            expect![[r#"
                srtr.toml:3:8: `cost` must be `absolute`, `relative` or `range`, found "größer"
                  at `"größer"`
            "#]],
        );
    }

    #[test]
    fn find_walks_up_to_the_nearest_project() {
        let dir = tempfile::tempdir().expect("a temporary directory");
        let root = fs_canonical(dir.path());
        let nested = root.join("a").join("b");
        std::fs::create_dir_all(&nested).expect("mkdir");
        std::fs::write(nested.join("m.rsm"), "").expect("write");
        assert_eq!(find(&nested.join("m.rsm")), None);

        std::fs::write(root.join(FILE_NAME), "machine = \"a/b/m.rsm\"\n").expect("write");
        assert_eq!(find(&nested.join("m.rsm")), Some(root.join(FILE_NAME)));
        assert_eq!(find(&nested), Some(root.join(FILE_NAME)));
        assert_eq!(find(&root.join(FILE_NAME)), Some(root.join(FILE_NAME)));

        // The nearest wins, and a directory named `srtr.toml` does not count.
        std::fs::write(root.join("a").join(FILE_NAME), "machine = \"b/m.rsm\"\n").expect("write");
        std::fs::create_dir(nested.join(FILE_NAME)).expect("mkdir");
        assert_eq!(
            find(&nested.join("m.rsm")),
            Some(root.join("a").join(FILE_NAME))
        );
        // `..` means the parent on disk.
        assert_eq!(
            find(&nested.join("..").join("..").join("m.rsm")),
            Some(root.join(FILE_NAME))
        );

        let project = load(&root.join("a").join(FILE_NAME)).expect("loads");
        assert_eq!(project.machine, root.join("a").join("b/m.rsm"));
    }

    fn fs_canonical(path: &Path) -> PathBuf {
        std::fs::canonicalize(path).expect("canonical")
    }

    const MACHINE: &str = "machine Attacker {
  states START, GOTO, KICK, END;
  input x: num;
  param k = 1;
  transition {
    if (x > k) { return KICK; }
    return GOTO;
  }
}
";

    fn trace(ts: &[u64]) -> Trace {
        let elements = ts
            .iter()
            .map(|&t| TraceElement {
                t,
                state: "GOTO".to_owned(),
                inputs: Default::default(),
                vars: Default::default(),
                stamp: None,
            })
            .collect();
        Trace::from_elements("r.jsonl", elements).expect("increasing")
    }

    /// The errors of checking the corrections of `text` against [`MACHINE`]
    /// and the traces.
    fn check_corrections(text: &str, traces: &[(String, Trace)], expect: Expect) {
        let project = parse(Path::new("srtr.toml"), text).expect("parses");
        let machine = crate::analyze(MACHINE).machine.expect("a machine");
        let loaded: Vec<&str> = traces.iter().map(|(name, _)| name.as_str()).collect();
        let errors = project.check_corrections(&machine, &loaded, &mut |name, at| {
            let (_, trace) = traces.iter().find(|(n, _)| n == name)?;
            let t = at.timestep().expect("a t");
            Some(if trace.get(t).is_some() {
                Timestep::Present
            } else {
                Timestep::Missing {
                    range: trace.t_range(),
                    nearest: trace.nearest(t),
                }
            })
        });
        let rendered: String = errors.iter().map(|e| render(e, text)).collect();
        expect.assert_eq(if rendered.is_empty() {
            "ok\n"
        } else {
            &rendered
        });
    }

    fn corrections(list: &[(&str, u64, &str)]) -> String {
        let mut text =
            "machine = \"m.rsm\"\n[traces]\nrun1 = \"r1.jsonl\"\nrun2 = \"r2.jsonl\"\n".to_owned();
        for (trace, t, expect) in list {
            text +=
                &format!("[[corrections]]\ntrace = \"{trace}\"\nt = {t}\nexpect = \"{expect}\"\n");
        }
        text
    }

    #[test]
    fn corrections_that_fit() {
        check_corrections(
            &corrections(&[("run1", 5, "KICK"), ("run1", 0, "GOTO")]),
            &[("run1".to_owned(), trace(&[0, 5]))],
            expect![[r#"
                ok
            "#]],
        );
    }

    #[test]
    fn corrections_that_do_not_fit() {
        check_corrections(
            &corrections(&[
                ("run1", 6, "KICK"),
                ("run1", 50, "KIK"),
                ("run2", 0, "kick"),
                ("run1", 1, "JUMP"),
            ]),
            &[("run1".to_owned(), trace(&[2, 5, 8, 40]))],
            expect![[r#"
                srtr.toml:7:5: trace `run1` has no t 6: it runs from t 2 to t 40; the nearest are t 5 and t 8
                  at `6`
                srtr.toml:11:5: trace `run1` has no t 50: it runs from t 2 to t 40; the nearest is t 40
                  at `50`
                srtr.toml:12:10: `KIK` is not a state of `Attacker`; expected one of `START`, `GOTO`, `KICK`, `END`; did you mean `KICK`?
                  at `"KIK"`
                srtr.toml:14:9: correction names trace `run2`, which `[traces]` does not define (defined: run1)
                  at `"run2"`
                srtr.toml:16:10: `kick` is not a state of `Attacker`; expected one of `START`, `GOTO`, `KICK`, `END`; did you mean `KICK`?
                  at `"kick"`
                srtr.toml:19:5: trace `run1` has no t 1: it runs from t 2 to t 40; the nearest is t 2
                  at `1`
                srtr.toml:20:10: `JUMP` is not a state of `Attacker`; expected one of `START`, `GOTO`, `KICK`, `END`
                  at `"JUMP"`
            "#]],
        );
    }

    #[test]
    fn a_correction_on_an_empty_trace() {
        check_corrections(
            &corrections(&[("run1", 3, "KICK")]),
            &[("run1".to_owned(), trace(&[]))],
            expect![[r#"
                srtr.toml:7:5: trace `run1` has no t 3: it is empty
                  at `3`
            "#]],
        );
    }
}
