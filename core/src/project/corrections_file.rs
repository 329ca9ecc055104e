//! `corrections = "corrections.jsonl"` (SPEC §6): corrections too many to
//! write by hand, one JSON object a line with the keys of
//! `[[corrections]]`, read as a stream. Every error names the file's line;
//! it is reported at the `corrections` value of `srtr.toml`, where the file
//! is named, and every correction of the file points there too (with its
//! line in [`Correction::line`]).

use std::collections::HashMap;
use std::io::{BufRead, BufReader, Read};
use std::path::PathBuf;

use serde_json::Value;

use super::{At, CORRECTION_KEYS, Correction, Project, ProjectError, unknown_trace};
use crate::span::{LineIndex, Span};

/// The file `corrections = "…"` names.
#[derive(Clone, Debug, PartialEq)]
pub struct CorrectionsFile {
    /// Resolved against the project's directory.
    pub path: PathBuf,
    /// The path as `srtr.toml` writes it, for messages.
    pub written: String,
    /// The value in `srtr.toml`.
    pub span: Span,
}

/// The longest line read: a correction is a few dozen bytes, its note a
/// sentence.
pub const LINE_CAP: usize = 64 << 10;
/// The most corrections a file may hold.
pub const MAX_CORRECTIONS: usize = 10_000_000;

/// Reads the project's corrections file, if it names one, into its
/// corrections (after those of `[[corrections]]`). Blocking; the first
/// error stops the reading.
pub fn read(project: &mut Project) -> Result<(), ProjectError> {
    let Some(file) = project.corrections_file.clone() else {
        return Ok(());
    };
    let at_value = |message: String| {
        let index = LineIndex::new(&project.source);
        ProjectError {
            path: project.path.clone(),
            span: Some(file.span),
            line_col: Some(index.line_col(&project.source, file.span.start)),
            message,
        }
    };
    let opened = crate::source_file::open_regular(&file.path).map_err(|error| {
        at_value(format!(
            "cannot read the corrections file `{}`: {}",
            file.written,
            crate::source_file::describe_io_error(&error)
        ))
    })?;
    let names: Vec<String> = project.traces.iter().map(|t| t.name.clone()).collect();
    let mut reader = BufReader::new(opened);
    let mut seen: HashMap<(String, String), u64> = HashMap::new();
    let mut line = Vec::new();
    let mut number = 0u64;
    loop {
        line.clear();
        number += 1;
        let read = (&mut reader)
            .take(LINE_CAP as u64 + 1)
            .read_until(b'\n', &mut line)
            .map_err(|error| {
                at_value(format!(
                    "cannot read the corrections file `{}` at line {number}: {error}",
                    file.written
                ))
            })?;
        if read == 0 {
            break;
        }
        let at_line =
            |message: String| at_value(format!("`{}` line {number}: {message}", file.written));
        if line.len() > LINE_CAP && !line.ends_with(b"\n") {
            return Err(at_line(format!(
                "the line is longer than {} KiB; a correction is one short JSON object",
                LINE_CAP >> 10
            )));
        }
        let text = std::str::from_utf8(&line)
            .map_err(|_| at_line("the line is not UTF-8 text".to_owned()))?;
        if text.trim().is_empty() {
            continue;
        }
        if project.corrections.len() >= MAX_CORRECTIONS {
            return Err(at_line(format!(
                "more than {MAX_CORRECTIONS} corrections; split the file"
            )));
        }
        let value: Value = serde_json::from_str(text)
            .map_err(|error| at_line(format!("expected a JSON object: {error}")))?;
        let correction = correction(&value, &file, number).map_err(at_line)?;
        if !names.contains(&correction.trace) {
            let defined: Vec<&str> = names.iter().map(String::as_str).collect();
            return Err(at_line(unknown_trace(&correction.trace, &defined)));
        }
        let key = (correction.trace.clone(), at_text(correction.at));
        if let Some(first) = seen.get(&key) {
            return Err(at_line(format!(
                "a second correction for trace `{}` at {}; the first is on line {first}",
                key.0, key.1
            )));
        }
        seen.insert(key, number);
        project.corrections.push(correction);
    }
    Ok(())
}

/// The corrections file's text, and that text with a correction "at `t`
/// of `trace` the machine should (or should not) go to" a state
/// ([`crate::project_edit::with_correction_line`]): what the editor's
/// "Add correction" writes when the corrections are in a file.
pub fn with_correction(
    file: &CorrectionsFile,
    trace: &str,
    t: u64,
    expected: crate::project_edit::Expectation<'_>,
) -> Result<(String, String), crate::project_edit::EditError> {
    let old = crate::source_file::read_text(&file.path, crate::source_file::Kind::Corrections)
        .map_err(|error| {
            crate::project_edit::EditError(format!(
                "cannot read the corrections file `{}`: {}",
                file.written,
                crate::source_file::describe_io_error(&error)
            ))
        })?;
    let new = crate::project_edit::with_correction_line(&old, trace, t, expected);
    Ok((old, new))
}

/// One line's object as a correction, or what is wrong with it.
fn correction(value: &Value, file: &CorrectionsFile, line: u64) -> Result<Correction, String> {
    let Value::Object(object) = value else {
        return Err(format!(
            "expected an object with `trace`, `t` and `expect`, found {}",
            kind(value)
        ));
    };
    let mut trace = None;
    let mut at = None;
    let mut expect = None;
    let mut expect_not = Vec::new();
    let mut note = None;
    for (key, value) in object {
        match key.as_str() {
            "trace" => trace = Some(name(value, "`trace`", "a name from `[traces]`")?),
            "t" | "time" if at.is_some() => {
                return Err(
                    "a correction has `t` (a timestep) or `time` (seconds), not both".to_owned(),
                );
            }
            "t" => {
                let t = value.as_u64().ok_or_else(|| {
                    format!("`t` must be a non-negative integer, found {}", kind(value))
                })?;
                at = Some(At::Timestep(t));
            }
            "time" => {
                let seconds = value
                    .as_f64()
                    .filter(|s| s.is_finite() && *s >= 0.0)
                    .ok_or_else(|| {
                        format!(
                            "`time` must be a non-negative number of seconds, found {}",
                            kind(value)
                        )
                    })?;
                at = Some(At::Time(seconds));
            }
            "expect" | "expect_not" if expect.is_some() || !expect_not.is_empty() => {
                return Err(
                    "a correction has `expect` (the state it should return) or `expect_not` \
                     (states it should not), not both"
                        .to_owned(),
                );
            }
            "expect" => expect = Some(name(value, "`expect`", "the name of a state")?),
            "expect_not" => {
                let what = "the name of a state, or an array of them";
                expect_not = match value {
                    Value::Array(items) if items.is_empty() => {
                        return Err(format!("`expect_not` must not be empty ({what})"));
                    }
                    Value::Array(items) => items
                        .iter()
                        .map(|item| name(item, "each of `expect_not`", "a state"))
                        .collect::<Result<_, _>>()?,
                    _ => vec![name(value, "`expect_not`", what)?],
                }
                .into_iter()
                .map(|name| (name, file.span))
                .collect();
            }
            "note" => {
                let Value::String(text) = value else {
                    return Err(format!("`note` must be a string, found {}", kind(value)));
                };
                note = Some(text.clone());
            }
            other => {
                let mut message = format!(
                    "unknown key `{other}`; a correction has {}",
                    CORRECTION_KEYS
                        .iter()
                        .map(|k| format!("`{k}`"))
                        .collect::<Vec<_>>()
                        .join(", ")
                );
                if let Some(similar) = crate::check::similar(other, CORRECTION_KEYS.iter().copied())
                {
                    message += &format!("; did you mean `{similar}`?");
                }
                return Err(message);
            }
        }
    }
    let trace = trace.ok_or("missing key `trace`")?;
    let at = at.ok_or("missing key `t` (a timestep) or `time` (seconds)")?;
    if expect.is_none() && expect_not.is_empty() {
        return Err(
            "missing key `expect` (the state it should return) or `expect_not` (states it \
             should not)"
                .to_owned(),
        );
    }
    Ok(Correction {
        trace,
        at,
        expect: expect.unwrap_or_default(),
        expect_not,
        note,
        span: file.span,
        extent: file.span,
        trace_span: file.span,
        t_span: file.span,
        expect_span: file.span,
        line: Some(line),
    })
}

/// `t 5` or `time 1.5`, as the duplicate's message says it.
fn at_text(at: At) -> String {
    match at {
        At::Timestep(t) => format!("t {t}"),
        At::Time(seconds) => format!("time {seconds}"),
    }
}

/// A non-empty string, or what was found instead.
fn name(value: &Value, key: &str, expected: &str) -> Result<String, String> {
    match value {
        Value::String(text) if !text.trim().is_empty() => Ok(text.clone()),
        Value::String(_) => Err(format!("{key} must not be empty ({expected})")),
        _ => Err(format!("{key} must be {expected}, found {}", kind(value))),
    }
}

fn kind(value: &Value) -> String {
    match value {
        Value::Null => "null".to_owned(),
        Value::Bool(b) => format!("`{b}`"),
        Value::Number(n) => format!("`{n}`"),
        Value::String(s) if s.chars().count() > 40 => {
            format!("\"{}…\"", s.chars().take(40).collect::<String>())
        }
        Value::String(s) => format!("\"{s}\""),
        Value::Array(_) => "an array".to_owned(),
        Value::Object(_) => "an object".to_owned(),
    }
}
