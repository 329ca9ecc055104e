//! Reading a JSON Lines trace (SPEC §5), one element a line, fully into memory.
//!
//! Each line is parsed straight into a [`TraceElement`]; only when that fails
//! is the line parsed again as a plain JSON value, to say which field is
//! missing or ill-typed in words rather than in serde's. Blank lines are
//! skipped, a UTF-8 byte order mark and CRLF line ends are accepted. Whether
//! the states and inputs fit a machine is not checked here: the reader knows
//! no machine.

use std::path::Path;

use serde_json::Value;

use super::sequence::order_problem;
use super::{Trace, TraceElement, TraceError};

/// Reads and parses the JSON Lines trace at `path`.
pub fn read_jsonl(path: &Path) -> Result<Trace, TraceError> {
    let bytes = std::fs::read(path).map_err(|error| TraceError {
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
        let line = line.strip_suffix('\r').unwrap_or(line);
        if line.trim().is_empty() {
            continue;
        }
        let error = |message: String| TraceError {
            path: path.to_owned(),
            line: Some(line_number),
            message,
        };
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
}
