//! Completion in `srtr.toml` (SPEC §6, §8): the keys of the table the
//! cursor is in, table headers, and the values that name something: trace
//! names for a correction's or a keep's `trace`, the machine's states for
//! `expect` and `expect_not`, the trace's timesteps (with the recorded
//! state) for `t` and for a keep's `from` and `to`, the words of `[repair]`
//! (cost modes, `keep_weight = "auto"`, the placements), and the machine's
//! inputs, vars and parameters as the keys of a mapping or of
//! `[deploy.names]`.
//!
//! Like completion in a machine, this reads the text, not a parsed
//! project: the file is half written exactly when completion is asked for.

use super::completion::{CompletionItem, Completions, ItemKind};
use crate::machine::Machine;
use crate::project::deploy_section::DEPLOY_KEYS;
use crate::project::mapping::{FIELD_KEYS, MAPPING_KEYS};
use crate::project::{CORRECTION_KEYS, KEEP_KEYS, REPAIR_KEYS};
use crate::span::Span;

/// One timestep of a trace, as `t = ` offers it.
#[derive(Clone, Debug, PartialEq)]
pub struct TimestepItem {
    pub t: u64,
    /// The recorded state.
    pub state: String,
    /// A ROS 2 recording's tick time, seconds since its first message.
    pub time: Option<f64>,
}

/// What completion in `srtr.toml` may draw on.
#[allow(missing_debug_implementations)] // `timesteps` is a closure.
pub struct ProjectCompletionContext<'a> {
    pub source: &'a str,
    /// The project's machine, if it analyses.
    pub machine: Option<&'a Machine>,
    /// The timesteps of the trace of this name, when there are few enough
    /// to list (called only for `t = `).
    pub timesteps: &'a dyn Fn(&str) -> Option<Vec<TimestepItem>>,
}

/// The completions at byte `offset` of `srtr.toml`.
pub fn complete(cx: &ProjectCompletionContext<'_>, offset: usize) -> Completions {
    let mut offset = offset.min(cx.source.len());
    while !cx.source.is_char_boundary(offset) {
        offset -= 1;
    }
    let line_start = cx.source[..offset].rfind('\n').map_or(0, |i| i + 1);
    let line = &cx.source[line_start..offset];
    let word_len = line
        .chars()
        .rev()
        .take_while(|c| is_key_char(*c))
        .map(char::len_utf8)
        .sum::<usize>();
    let replace = Span::new(offset - word_len, offset);
    let before_word = &line[..line.len() - word_len];
    let table = Table::at(cx.source, line_start);
    let trimmed = before_word.trim_start();
    let items = if before_word.contains('#') {
        Vec::new()
    } else if trimmed.is_empty() {
        keys(cx, &table, cx.source, line_start)
    } else if let Some(inline) = field_table(&table, trimmed) {
        field_table_items(inline)
    } else if trimmed == "[" || trimmed == "[[" {
        headers(cx.source, trimmed == "[[")
    } else if let Some((key, rest)) = trimmed.split_once('=') {
        let key = key.trim();
        let rest = rest.trim_start();
        match rest {
            "" => values(cx, &table, key, false),
            "\"" => values(cx, &table, key, true),
            _ => Vec::new(),
        }
    } else {
        Vec::new()
    };
    Completions { replace, items }
}

/// In a mapping's table, the text after the `{` of a field written as an
/// inline table (`ballLoc = { field = "…", `) that is not closed yet.
fn field_table<'s>(table: &Table, before_word: &'s str) -> Option<&'s str> {
    if !matches!(
        table,
        Table::Trace(_) | Table::TraceInputs | Table::TraceVars
    ) {
        return None;
    }
    let (_, inline) = before_word.rsplit_once('{')?;
    (!inline.contains('}')).then_some(inline)
}

/// Inside `{ … }` of a field: its keys not yet set, or the words of `as`.
fn field_table_items(inline: &str) -> Vec<CompletionItem> {
    let entries: Vec<&str> = inline.split(',').collect();
    let current = entries.last().copied().unwrap_or("").trim_start();
    if current.is_empty() {
        let present: Vec<&str> = entries
            .iter()
            .filter_map(|entry| Some(entry.split_once('=')?.0.trim()))
            .collect();
        return FIELD_KEYS
            .iter()
            .filter(|key| !present.contains(key))
            .map(|key| key_item(key, field_key_doc(key).map(str::to_owned)))
            .collect();
    }
    let Some((key, rest)) = current.split_once('=') else {
        return Vec::new();
    };
    let quoted = match rest.trim_start() {
        "" => false,
        "\"" => true,
        _ => return Vec::new(),
    };
    if key.trim() != "as" {
        return Vec::new();
    }
    [
        ("yaw", "the yaw of a geometry_msgs/Quaternion"),
        (
            "seconds",
            "a builtin_interfaces/Time (a header stamp), seconds since the recording's first message",
        ),
        (
            "unix_seconds",
            "a builtin_interfaces/Time (a header stamp), seconds since the Unix epoch",
        ),
    ]
    .iter()
    .map(|(word, doc)| CompletionItem {
        label: (*word).to_owned(),
        kind: ItemKind::Keyword,
        detail: Some((*doc).to_owned()),
        documentation: None,
        snippet: Some(if quoted {
            format!("{word}\"")
        } else {
            format!("\"{word}\"")
        }),
    })
    .collect()
}

fn field_key_doc(key: &str) -> Option<&'static str> {
    Some(match key {
        "field" => "a topic, then `.` and the field: \"/odom.pose.pose.position\"",
        "as" => "\"yaw\", \"seconds\" or \"unix_seconds\": what to take of the field",
        "initial" => "the value before the topic's first message (a number, bool, state or [x, y])",
        "max_age_ms" => "this field's own max_age_ms: older samples make an element incomplete",
        _ => return None,
    })
}

fn is_key_char(c: char) -> bool {
    c.is_ascii_alphanumeric() || c == '_' || c == '-' || c == '.' || c == '/'
}

/// The table a line is in, from the last header above it.
#[derive(Clone, Debug, PartialEq, Eq)]
enum Table {
    Top,
    Repair,
    Traces,
    Trace(String),
    TraceInputs,
    TraceVars,
    Correction {
        /// Where the table's header ends and where the next header starts.
        extent: (usize, usize),
    },
    /// A `[[keep]]` table.
    Keep {
        /// As for a correction.
        extent: (usize, usize),
    },
    Deploy,
    DeployNames,
    Unknown,
}

impl Table {
    fn at(source: &str, line_start: usize) -> Table {
        let mut header: Option<(&str, usize)> = None;
        let mut at = 0;
        for line in source[..line_start].split_inclusive('\n') {
            let text = line.trim();
            if text.starts_with('[') {
                header = Some((text, at + line.len()));
            }
            at += line.len();
        }
        let Some((header, body_start)) = header else {
            return Table::Top;
        };
        let header = header.split('#').next().unwrap_or("").trim();
        if header.starts_with("[[") {
            let name = header.trim_matches(|c| c == '[' || c == ']').trim();
            if name == "corrections" || name == "keep" {
                let end = source[line_start..]
                    .split_inclusive('\n')
                    .scan(line_start, |at, line| {
                        let start = *at;
                        *at += line.len();
                        Some((start, line))
                    })
                    .find(|(start, line)| *start > line_start && line.trim_start().starts_with('['))
                    .map_or(source.len(), |(start, _)| start);
                let extent = (body_start, end);
                return if name == "keep" {
                    Table::Keep { extent }
                } else {
                    Table::Correction { extent }
                };
            }
            return Table::Unknown;
        }
        let name = header.trim_matches(|c| c == '[' || c == ']').trim();
        let parts: Vec<&str> = name
            .split('.')
            .map(|p| p.trim().trim_matches('"'))
            .collect();
        match parts.as_slice() {
            ["repair"] => Table::Repair,
            ["traces"] => Table::Traces,
            ["traces", trace] => Table::Trace((*trace).to_owned()),
            ["traces", _, "inputs"] => Table::TraceInputs,
            ["traces", _, "vars"] => Table::TraceVars,
            ["deploy"] => Table::Deploy,
            ["deploy", "names"] => Table::DeployNames,
            _ => Table::Unknown,
        }
    }
}

/// The keys already set in the table whose body holds `line_start`.
fn keys_present(source: &str, line_start: usize) -> Vec<String> {
    let table_start = source[..line_start]
        .split_inclusive('\n')
        .scan(0, |at, line| {
            let start = *at;
            *at += line.len();
            Some((start + line.len(), line))
        })
        .filter(|(_, line)| line.trim_start().starts_with('['))
        .last()
        .map_or(0, |(end, _)| end);
    let mut present = Vec::new();
    for line in source[table_start..].lines() {
        let text = line.trim_start();
        if text.starts_with('[') {
            break;
        }
        if let Some((key, _)) = text.split_once('=') {
            present.push(key.trim().trim_matches('"').to_owned());
        }
    }
    present
}

fn keys(
    cx: &ProjectCompletionContext<'_>,
    table: &Table,
    source: &str,
    line_start: usize,
) -> Vec<CompletionItem> {
    let machine_names = |names: Vec<(&str, String)>| -> Vec<CompletionItem> {
        names
            .into_iter()
            .map(|(name, detail)| key_item(name, Some(detail)))
            .collect()
    };
    let candidates: Vec<CompletionItem> = match table {
        Table::Top => vec![key_item(
            "machine",
            Some("the machine, a path to an .rsm file".into()),
        )],
        Table::Repair => REPAIR_KEYS
            .iter()
            .map(|k| key_item(k, repair_doc(k).map(str::to_owned)))
            .collect(),
        Table::Trace(_) => MAPPING_KEYS
            .iter()
            .filter(|k| !matches!(**k, "inputs" | "vars"))
            .map(|k| key_item(k, mapping_doc(k).map(str::to_owned)))
            .collect(),
        Table::Correction { .. } => CORRECTION_KEYS
            .iter()
            .map(|k| key_item(k, correction_doc(k).map(str::to_owned)))
            .collect(),
        Table::Keep { .. } => KEEP_KEYS
            .iter()
            .map(|k| key_item(k, keep_doc(k).map(str::to_owned)))
            .collect(),
        Table::Deploy => DEPLOY_KEYS
            .iter()
            .filter(|k| **k != "names")
            .map(|k| key_item(k, deploy_doc(k).map(str::to_owned)))
            .collect(),
        Table::TraceInputs => cx.machine.map_or_else(Vec::new, |m| {
            machine_names(
                m.inputs
                    .iter()
                    .map(|s| (s.name.as_str(), format!("input {}: {}", s.name, s.ty)))
                    .collect(),
            )
        }),
        Table::TraceVars => cx.machine.map_or_else(Vec::new, |m| {
            machine_names(
                m.vars
                    .iter()
                    .map(|s| (s.name.as_str(), format!("var {}: {}", s.name, s.ty)))
                    .collect(),
            )
        }),
        Table::DeployNames => cx.machine.map_or_else(Vec::new, |m| {
            machine_names(
                m.params
                    .iter()
                    .map(|p| (p.name.as_str(), format!("param {}", p.name)))
                    .collect(),
            )
        }),
        Table::Traces | Table::Unknown => Vec::new(),
    };
    let present = keys_present(source, line_start);
    candidates
        .into_iter()
        .filter(|item| !present.contains(&item.label))
        .collect()
}

fn repair_doc(key: &str) -> Option<&'static str> {
    Some(match key {
        "penalty" => "H: what leaving a correction violated costs",
        "cost" => "\"absolute\", \"relative\" or \"range\"",
        "timeout_ms" => "the repair's time budget, in milliseconds",
        "keep_weight" => {
            "\"auto\" or a number: a kept timestep that changes, as a fraction of penalty"
        }
        "placement" => "\"edge\" (the least change) or \"center\" (farthest from failing)",
        _ => return None,
    })
}

fn mapping_doc(key: &str) -> Option<&'static str> {
    Some(match key {
        "path" => {
            "the trace file: .jsonl, .mcap, a rosbag2 folder or .db3 (compressed too: .mcap.zstd, .db3.zstd)"
        }
        "topic" => "the MCAP channel of the trace elements",
        "tick" => "a ROS 2 topic: one trace element per message",
        "state" => "the field holding the state (name or index)",
        "max_age_ms" => "older samples make an element incomplete",
        "msg_path" => "extra folders to find .msg files in",
        _ => return None,
    })
}

fn correction_doc(key: &str) -> Option<&'static str> {
    Some(match key {
        "trace" => "the trace's name in [traces]",
        "t" => "the timestep",
        "time" => "seconds since the recording's first message (instead of t)",
        "expect" => "the state the machine should return",
        "expect_not" => "a state (or a list) it should not return, instead of expect",
        "note" => "why, for the reader",
        _ => return None,
    })
}

fn keep_doc(key: &str) -> Option<&'static str> {
    Some(match key {
        "trace" => "the trace whose outcomes to keep, a name in [traces]",
        "from" => "the first timestep kept (the trace's first without it)",
        "to" => "the last timestep kept (the trace's last without it)",
        "from_time" => "seconds since the recording's first message (instead of from)",
        "to_time" => "seconds since the recording's first message (instead of to)",
        _ => return None,
    })
}

fn deploy_doc(key: &str) -> Option<&'static str> {
    Some(match key {
        "file" => "the ROS 2 parameters YAML file",
        "node" => "its node key",
        _ => return None,
    })
}

fn key_item(key: &str, detail: Option<String>) -> CompletionItem {
    CompletionItem {
        label: key.to_owned(),
        kind: ItemKind::Field,
        detail,
        documentation: None,
        snippet: Some(format!("{key} = $0")),
    }
}

/// The trace names the file declares: `[traces.NAME]` headers and the keys
/// of `[traces]`.
fn trace_names(source: &str) -> Vec<String> {
    let mut names: Vec<String> = Vec::new();
    let mut in_traces = false;
    for line in source.lines() {
        let text = line.split('#').next().unwrap_or("").trim();
        if text.starts_with('[') {
            let name = text.trim_matches(|c| c == '[' || c == ']').trim();
            in_traces = name == "traces";
            if let Some(rest) = name.strip_prefix("traces.") {
                let trace = rest
                    .split('.')
                    .next()
                    .unwrap_or("")
                    .trim()
                    .trim_matches('"');
                if !trace.is_empty() && !names.iter().any(|n| n == trace) {
                    names.push(trace.to_owned());
                }
            }
            continue;
        }
        if in_traces && let Some((key, _)) = text.split_once('=') {
            let key = key.trim().trim_matches('"');
            if !key.is_empty() && !names.iter().any(|n| n == key) {
                names.push(key.to_owned());
            }
        }
    }
    names
}

fn headers(source: &str, array: bool) -> Vec<CompletionItem> {
    if array {
        return vec![
            header_item("corrections", "[[corrections]]", "a correction"),
            header_item(
                "keep",
                "[[keep]]",
                "a run, or a stretch of one, whose outcomes to keep",
            ),
        ];
    }
    let mut items = vec![
        header_item(
            "repair",
            "[repair]",
            "penalty, cost and timeout of the repair",
        ),
        header_item("traces", "[traces]", "the traces, by name"),
        header_item(
            "deploy",
            "[deploy]",
            "the ROS 2 parameters file the robot loads",
        ),
        header_item(
            "deploy.names",
            "[deploy.names]",
            "RSM name = ROS parameter name",
        ),
    ];
    for trace in trace_names(source) {
        for (suffix, what) in [
            ("", "the mapping"),
            (".inputs", "its inputs"),
            (".vars", "its vars"),
        ] {
            let name = format!("traces.{trace}{suffix}");
            items.push(header_item(
                &name,
                &format!("[{name}]"),
                &format!("trace {trace}: {what}"),
            ));
        }
    }
    items
}

fn header_item(name: &str, header: &str, detail: &str) -> CompletionItem {
    CompletionItem {
        label: name.to_owned(),
        kind: ItemKind::Keyword,
        detail: Some(detail.to_owned()),
        documentation: Some(format!("`{header}`")),
        snippet: None,
    }
}

/// The values of `key` in `table`; `quoted` when the opening `"` is typed.
fn values(
    cx: &ProjectCompletionContext<'_>,
    table: &Table,
    key: &str,
    quoted: bool,
) -> Vec<CompletionItem> {
    let string = |value: &str, kind: ItemKind, detail: Option<String>| CompletionItem {
        label: value.to_owned(),
        kind,
        detail,
        documentation: None,
        snippet: Some(if quoted {
            format!("{value}\"")
        } else {
            format!("\"{value}\"")
        }),
    };
    match (table, key) {
        (Table::Repair, "cost") => ["absolute", "relative", "range"]
            .iter()
            .map(|c| string(c, ItemKind::Keyword, repair_cost_doc(c)))
            .collect(),
        (Table::Repair, "placement") => ["edge", "center"]
            .iter()
            .map(|p| string(p, ItemKind::Keyword, placement_doc(p)))
            .collect(),
        (Table::Repair, "keep_weight") => vec![string(
            "auto",
            ItemKind::Keyword,
            Some("weigh kept timesteps and corrections by the behaviour each stands for".into()),
        )],
        (Table::Correction { .. } | Table::Keep { .. }, "trace") => trace_names(cx.source)
            .iter()
            .map(|name| string(name, ItemKind::Field, Some("trace".to_owned())))
            .collect(),
        (Table::Correction { .. }, "expect" | "expect_not") => {
            cx.machine.map_or_else(Vec::new, |m| {
                m.states
                    .iter()
                    .map(|s| string(&s.name, ItemKind::State, Some("state".to_owned())))
                    .collect()
            })
        }
        (Table::Correction { extent }, "t") | (Table::Keep { extent }, "from" | "to")
            if !quoted =>
        {
            let Some(trace) = correction_trace(cx.source, *extent) else {
                return Vec::new();
            };
            (cx.timesteps)(&trace)
                .unwrap_or_default()
                .into_iter()
                .map(|step| CompletionItem {
                    label: step.t.to_string(),
                    kind: ItemKind::Field,
                    detail: Some(match step.time {
                        Some(time) => format!("recorded {} at {time:.3} s", step.state),
                        None => format!("recorded {}", step.state),
                    }),
                    documentation: None,
                    snippet: None,
                })
                .collect()
        }
        _ => Vec::new(),
    }
}

fn placement_doc(placement: &str) -> Option<String> {
    Some(
        match placement {
            "edge" => "the least change (the paper's)",
            "center" => "the same evidence, parameters farthest from failing",
            _ => return None,
        }
        .to_owned(),
    )
}

fn repair_cost_doc(cost: &str) -> Option<String> {
    Some(
        match cost {
            "absolute" => "every unit of change costs 1 (the paper's)",
            "relative" => "change relative to the current value",
            "range" => "change relative to the parameter's bounds",
            _ => return None,
        }
        .to_owned(),
    )
}

/// The `trace = "NAME"` of the correction or keep table spanning `extent`.
fn correction_trace(source: &str, (start, end): (usize, usize)) -> Option<String> {
    let body = source.get(start..end.min(source.len()))?;
    body.lines().find_map(|line| {
        let (key, value) = line.split('#').next()?.split_once('=')?;
        (key.trim() == "trace").then(|| value.trim().trim_matches('"').to_owned())
    })
}
