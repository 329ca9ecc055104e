//! Edits of a project file's text that keep the rest of it as written:
//! comments, order, spacing and quoting survive (toml_edit).
//!
//! The editor's "Add correction", "should not have been S" and "Keep this
//! stretch" go through here. The
//! result is new text; the caller checks it with [`crate::project::parse`]
//! if it needs a [`crate::project::Project`].

use toml_edit::{
    Array, ArrayOfTables, DocumentMut, InlineTable, Item, Key, Table, TableLike, Value,
};

/// Why the project text cannot be edited.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct EditError(pub String);

/// What a correction written by [`with_correction`] says of its timestep.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Expectation<'a> {
    /// `expect = "S"`: the machine should have returned S.
    State(&'a str),
    /// `expect_not = "S"`: it should not have returned S.
    Not(&'a str),
}

/// `source` with a correction "at `t` of `trace` the machine should (or
/// should not) go to" a state: an existing correction at the same trace and
/// timestep is changed, otherwise a `[[corrections]]` table is appended (or
/// an inline table, when the file writes `corrections = [ … ]`).
///
/// Changing a correction from `expect` to `expect_not` (or back) puts the
/// new key where the old one was. "Not S" on a correction that already says
/// not T makes it "neither T nor S", as one more piece of what the user
/// knows; "S" replaces whatever it said.
pub fn with_correction(
    source: &str,
    trace: &str,
    t: u64,
    expected: Expectation<'_>,
) -> Result<String, EditError> {
    let mut document = parse(source)?;
    let t_value =
        i64::try_from(t).map_err(|_| EditError(format!("t {t} is too large for TOML")))?;
    let same = |trace_of: Option<&str>, t_of: Option<i64>| {
        trace_of == Some(trace) && t_of == Some(t_value)
    };
    let fields = |table: &mut dyn FieldSink| {
        table.field("trace", trace.into());
        table.field("t", t_value.into());
        let (key, state) = match expected {
            Expectation::State(state) => ("expect", state),
            Expectation::Not(state) => ("expect_not", state),
        };
        table.field(key, state.into());
    };
    match document.get_mut("corrections") {
        None => {
            let mut tables = ArrayOfTables::new();
            let mut table = Table::new();
            fields(&mut table);
            tables.push(table);
            document.insert("corrections", Item::ArrayOfTables(tables));
        }
        Some(Item::ArrayOfTables(tables)) => {
            let existing = tables.iter().position(|c| {
                same(
                    c.get("trace").and_then(Item::as_str),
                    c.get("t").and_then(Item::as_integer),
                )
            });
            match existing.and_then(|i| tables.get_mut(i)) {
                Some(existing) => {
                    let order = expect_in(existing, expected);
                    existing.sort_values_by(|a, _, b, _| order(a).cmp(&order(b)));
                }
                None => {
                    let mut table = Table::new();
                    fields(&mut table);
                    tables.push(table);
                }
            }
        }
        Some(Item::Value(Value::Array(array))) => {
            let existing = array.iter_mut().find_map(|v| match v {
                Value::InlineTable(c)
                    if same(
                        c.get("trace").and_then(Value::as_str),
                        c.get("t").and_then(Value::as_integer),
                    ) =>
                {
                    Some(c)
                }
                _ => None,
            });
            match existing {
                Some(c) => {
                    let order = expect_in(c, expected);
                    c.sort_values_by(|a, _, b, _| order(a).cmp(&order(b)));
                }
                None => {
                    let mut c = InlineTable::new();
                    fields(&mut c);
                    push_inline(array, c);
                }
            }
        }
        Some(Item::Value(Value::String(file))) => {
            let (key, state) = match expected {
                Expectation::State(state) => ("expect", state),
                Expectation::Not(state) => ("expect_not", state),
            };
            let line = serde_json::json!({ "trace": trace, "t": t, key: state });
            return Err(EditError(format!(
                "this project's corrections are in `{}`; add the line {line} there",
                file.value()
            )));
        }
        Some(_) => {
            return Err(EditError(
                "`corrections` is not a list of tables: expected `[[corrections]]`".into(),
            ));
        }
    }
    Ok(document.to_string())
}

/// `source` with a `[[keep]]` table "keep what `trace` did from `from` to
/// `to`" (inclusive; the whole trace without either) appended, or an inline
/// table when the file writes `keep = [ … ]`. A keep of the same stretch
/// already there leaves the text as it is.
pub fn with_keep(
    source: &str,
    trace: &str,
    from: Option<u64>,
    to: Option<u64>,
) -> Result<String, EditError> {
    if let (Some(from), Some(to)) = (from, to)
        && from > to
    {
        return Err(EditError(format!(
            "the stretch to keep is empty: `from` ({from}) is after `to` ({to})"
        )));
    }
    let mut document = parse(source)?;
    let integer = |t: Option<u64>| {
        t.map(|t| i64::try_from(t).map_err(|_| EditError(format!("t {t} is too large for TOML"))))
            .transpose()
    };
    let (from, to) = (integer(from)?, integer(to)?);
    let fields = |table: &mut dyn FieldSink| {
        table.field("trace", trace.into());
        if let Some(from) = from {
            table.field("from", from.into());
        }
        if let Some(to) = to {
            table.field("to", to.into());
        }
    };
    let same = |get: &dyn Fn(&str) -> Option<Value>| {
        let text = |key| get(key).and_then(|v| v.as_str().map(str::to_owned));
        let integer = |key| get(key).and_then(|v| v.as_integer());
        text("trace").as_deref() == Some(trace)
            && integer("from") == from
            && integer("to") == to
            && get("from_time").is_none()
            && get("to_time").is_none()
    };
    match document.get_mut("keep") {
        None => {
            let mut tables = ArrayOfTables::new();
            let mut table = Table::new();
            fields(&mut table);
            tables.push(table);
            document.insert("keep", Item::ArrayOfTables(tables));
        }
        Some(Item::ArrayOfTables(tables)) => {
            if !tables
                .iter()
                .any(|k| same(&|key| k.get(key).and_then(|i| i.as_value().cloned())))
            {
                let mut table = Table::new();
                fields(&mut table);
                tables.push(table);
            }
        }
        Some(Item::Value(Value::Array(array))) => {
            let present = array.iter().any(|v| match v {
                Value::InlineTable(k) => same(&|key| k.get(key).cloned()),
                _ => false,
            });
            if !present {
                let mut k = InlineTable::new();
                fields(&mut k);
                push_inline(array, k);
            }
        }
        Some(_) => {
            return Err(EditError(
                "`keep` is not a list of tables: expected `[[keep]]`".into(),
            ));
        }
    }
    Ok(document.to_string())
}

fn parse(source: &str) -> Result<DocumentMut, EditError> {
    source.parse().map_err(|e: toml_edit::TomlError| {
        EditError(format!(
            "the project file is not valid TOML: {}",
            e.message()
        ))
    })
}

/// A table a new entry's fields go into, standard or inline.
trait FieldSink {
    fn field(&mut self, key: &str, value: Value);
}

impl FieldSink for Table {
    fn field(&mut self, key: &str, value: Value) {
        self.insert(key, Item::Value(value));
    }
}

impl FieldSink for InlineTable {
    fn field(&mut self, key: &str, value: Value) {
        self.insert(key, value);
    }
}

/// `table` (a correction) made to say `expected`, and the order its keys
/// should end in: the new key where the one it replaces was.
fn expect_in(
    table: &mut dyn TableLike,
    expected: Expectation<'_>,
) -> impl Fn(&Key) -> usize + use<> {
    let keys: Vec<String> = table.iter().map(|(k, _)| k.to_owned()).collect();
    match expected {
        Expectation::State(state) => {
            table.remove("expect_not");
            set_value(table, "expect", state.into());
        }
        Expectation::Not(state) => {
            let said: Option<Vec<String>> =
                table.get("expect_not").map(|item| match item.as_value() {
                    Some(Value::String(s)) => vec![s.value().clone()],
                    Some(Value::Array(list)) => list
                        .iter()
                        .filter_map(|v| v.as_str().map(str::to_owned))
                        .collect(),
                    _ => Vec::new(),
                });
            match said {
                Some(mut states) if !states.is_empty() => {
                    if !states.iter().any(|s| s == state) {
                        states.push(state.to_owned());
                        let list: Array = states.iter().map(String::as_str).collect();
                        set_value(table, "expect_not", Value::Array(list));
                    }
                }
                _ => set_value(table, "expect_not", state.into()),
            }
            table.remove("expect");
        }
    }
    let slot = |k: &str| matches!(k, "expect" | "expect_not");
    move |key: &Key| {
        let key = key.get();
        // A key the table did not have goes last.
        keys.iter()
            .position(|k| if slot(key) { slot(k) } else { k == key })
            .unwrap_or(usize::MAX)
    }
}

/// Sets `key` to `new`, keeping the old value's surrounding spaces and
/// comment when there was one.
fn set_value(table: &mut dyn TableLike, key: &str, mut new: Value) {
    if let Some(old) = table.get(key).and_then(Item::as_value) {
        *new.decor_mut() = old.decor().clone();
    }
    match table.get_mut(key).and_then(Item::as_value_mut) {
        Some(old) => *old = new,
        None => {
            table.insert(key, Item::Value(new));
        }
    }
}

/// `entry` appended to an inline list, one entry per line once there are
/// two, as a list of corrections or keeps reads best.
fn push_inline(array: &mut Array, entry: InlineTable) {
    array.push_formatted(Value::InlineTable(entry));
    if array.len() > 1 {
        for item in array.iter_mut() {
            item.decor_mut().set_prefix("\n  ");
        }
        array.set_trailing("\n");
        array.set_trailing_comma(true);
    }
}

/// `text`, a corrections file of JSON Lines (`corrections = "…"`), with a
/// correction "at `t` of `trace` the machine should (or should not) go to"
/// a state, as [`with_correction`] does it for `[[corrections]]`: the line
/// of a correction at the same trace and `t` is rewritten, otherwise a line
/// is appended. Lines that are not such a correction stay as they are.
pub fn with_correction_line(text: &str, trace: &str, t: u64, expected: Expectation<'_>) -> String {
    let mut offset = 0;
    for line in text.split_inclusive('\n') {
        let start = offset;
        offset += line.len();
        let Ok(serde_json::Value::Object(object)) = serde_json::from_str(line) else {
            continue;
        };
        let same = object.get("trace").and_then(serde_json::Value::as_str) == Some(trace)
            && object.get("t").and_then(serde_json::Value::as_u64) == Some(t);
        if !same {
            continue;
        }
        let mut not: Vec<String> = match (object.get("expect_not"), expected) {
            (Some(serde_json::Value::String(s)), Expectation::Not(_)) => vec![s.clone()],
            (Some(serde_json::Value::Array(items)), Expectation::Not(_)) => items
                .iter()
                .filter_map(|i| i.as_str().map(str::to_owned))
                .collect(),
            _ => Vec::new(),
        };
        let note = object.get("note").and_then(serde_json::Value::as_str);
        let expectation = match expected {
            Expectation::State(state) => format!("\"expect\": {}", json_string(state)),
            Expectation::Not(state) => {
                if !not.iter().any(|s| s == state) {
                    not.push(state.to_owned());
                }
                match not.as_slice() {
                    [one] => format!("\"expect_not\": {}", json_string(one)),
                    many => format!(
                        "\"expect_not\": [{}]",
                        many.iter()
                            .map(|s| json_string(s))
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                }
            }
        };
        let ending = if line.ends_with('\n') { "\n" } else { "" };
        let new = correction_line(trace, t, &expectation, note) + ending;
        return format!("{}{new}{}", &text[..start], &text[offset..]);
    }
    let expectation = match expected {
        Expectation::State(state) => format!("\"expect\": {}", json_string(state)),
        Expectation::Not(state) => format!("\"expect_not\": {}", json_string(state)),
    };
    let separator = if text.is_empty() || text.ends_with('\n') {
        ""
    } else {
        "\n"
    };
    format!(
        "{text}{separator}{}\n",
        correction_line(trace, t, &expectation, None)
    )
}

fn correction_line(trace: &str, t: u64, expectation: &str, note: Option<&str>) -> String {
    let note = note.map_or(String::new(), |n| format!(", \"note\": {}", json_string(n)));
    format!(
        "{{\"trace\": {}, \"t\": {t}, {expectation}{note}}}",
        json_string(trace)
    )
}

fn json_string(s: &str) -> String {
    serde_json::Value::String(s.to_owned()).to_string()
}

#[cfg(test)]
mod tests {
    use expect_test::expect;

    use super::*;

    const PROJECT: &str = r#"# The fig3 project.
machine = "attacker.rsm"

[traces]
run1 = "traces/run1.jsonl"   # recorded on the field

[[corrections]]
trace = "run1"
t = 5
expect = "KICK"
note = "it should kick here"
"#;

    #[test]
    fn appends_a_table_and_keeps_the_rest() {
        let out = with_correction(PROJECT, "run1", 7, Expectation::State("END")).expect("edits");
        assert!(out.starts_with(PROJECT), "{out}");
        expect![[r#"

            [[corrections]]
            trace = "run1"
            t = 7
            expect = "END"
        "#]]
        .assert_eq(&out[PROJECT.len()..]);
    }

    #[test]
    fn changes_the_correction_at_the_same_moment() {
        let out = with_correction(PROJECT, "run1", 5, Expectation::State("GOTO")).expect("edits");
        assert_eq!(
            out,
            PROJECT.replace("expect = \"KICK\"", "expect = \"GOTO\"")
        );
    }

    #[test]
    fn a_project_without_corrections_gets_its_first() {
        let source = "machine = \"m.rsm\"\n\n[traces]\nrun1 = \"run1.jsonl\"\n";
        let out = with_correction(source, "run1", 0, Expectation::State("A")).expect("edits");
        expect![[r#"
            machine = "m.rsm"

            [traces]
            run1 = "run1.jsonl"

            [[corrections]]
            trace = "run1"
            t = 0
            expect = "A"
        "#]]
        .assert_eq(&out);
        crate::project::parse(std::path::Path::new("srtr.toml"), &out).expect("still a project");
    }

    #[test]
    fn inline_lists_stay_inline() {
        let source = "machine = \"m.rsm\"\ntraces = { r = \"r.jsonl\" }\ncorrections = [{ trace = \"r\", t = 1, expect = \"A\" }]\n";
        let out = with_correction(source, "r", 2, Expectation::State("B")).expect("edits");
        expect![[r#"
            machine = "m.rsm"
            traces = { r = "r.jsonl" }
            corrections = [
              { trace = "r", t = 1, expect = "A" },
              { trace = "r", t = 2, expect = "B" },
            ]
        "#]]
        .assert_eq(&out);
        crate::project::parse(std::path::Path::new("srtr.toml"), &out).expect("still a project");
    }

    #[test]
    fn broken_files_are_not_edited() {
        let error = with_correction("machine = \n", "r", 1, Expectation::State("A"))
            .expect_err("invalid TOML");
        assert!(
            error.0.starts_with("the project file is not valid TOML"),
            "{}",
            error.0
        );
        let error = with_correction("corrections = 3\n", "r", 1, Expectation::State("A"))
            .expect_err("not a list");
        assert_eq!(
            error.0,
            "`corrections` is not a list of tables: expected `[[corrections]]`"
        );
    }

    #[test]
    fn should_not_have_been_appends_expect_not() {
        let out = with_correction(PROJECT, "run1", 7, Expectation::Not("KICK")).expect("edits");
        expect![[r#"

            [[corrections]]
            trace = "run1"
            t = 7
            expect_not = "KICK"
        "#]]
        .assert_eq(&out[PROJECT.len()..]);
        let project = crate::project::parse(std::path::Path::new("srtr.toml"), &out)
            .expect("still a project");
        let added = project.corrections.last().expect("a correction");
        assert_eq!(added.state_names().len(), 1);
        assert_eq!(added.state_names()[0].0, "KICK");
    }

    /// `expect` becomes `expect_not` in its place (the note stays after it),
    /// a second "not" makes a list, and "expect" turns it back.
    #[test]
    fn a_correction_changes_between_expect_and_expect_not_in_place() {
        let not = with_correction(PROJECT, "run1", 5, Expectation::Not("GOTO")).expect("edits");
        assert_eq!(
            not,
            PROJECT.replace("expect = \"KICK\"", "expect_not = \"GOTO\"")
        );
        let neither = with_correction(&not, "run1", 5, Expectation::Not("END")).expect("edits");
        assert_eq!(
            neither,
            PROJECT.replace("expect = \"KICK\"", "expect_not = [\"GOTO\", \"END\"]")
        );
        let same = with_correction(&neither, "run1", 5, Expectation::Not("END")).expect("edits");
        assert_eq!(same, neither);
        let back = with_correction(&neither, "run1", 5, Expectation::State("KICK")).expect("edits");
        assert_eq!(back, PROJECT);
        let source = "corrections = [{ trace = \"r\", t = 1, expect = \"A\", note = \"n\" }]\n";
        let inline = with_correction(source, "r", 1, Expectation::Not("B")).expect("edits");
        expect![[r#"
            corrections = [{ trace = "r", t = 1, expect_not = "B", note = "n" }]
        "#]]
        .assert_eq(&inline);
    }

    #[test]
    fn keeps_append_a_table_and_skip_a_stretch_already_kept() {
        let out = with_keep(PROJECT, "run1", Some(0), Some(4)).expect("edits");
        expect![[r#"

            [[keep]]
            trace = "run1"
            from = 0
            to = 4
        "#]]
        .assert_eq(&out[PROJECT.len()..]);
        assert_eq!(
            with_keep(&out, "run1", Some(0), Some(4)).expect("edits"),
            out
        );
        let whole = with_keep(&out, "run1", None, None).expect("edits");
        assert_eq!(&whole[out.len()..], "\n[[keep]]\ntrace = \"run1\"\n");
        let project = crate::project::parse(std::path::Path::new("srtr.toml"), &whole)
            .expect("still a project");
        assert_eq!(project.keeps.len(), 2);
        let tail = with_keep(PROJECT, "run1", Some(3), None).expect("edits");
        assert!(
            tail.ends_with("[[keep]]\ntrace = \"run1\"\nfrom = 3\n"),
            "{tail}"
        );
    }

    #[test]
    fn inline_keeps_stay_inline_and_empty_stretches_are_refused() {
        let source = "keep = [{ trace = \"r\" }]\n";
        let out = with_keep(source, "r", Some(2), Some(9)).expect("edits");
        expect![[r#"
            keep = [
              { trace = "r" },
              { trace = "r", from = 2, to = 9 },
            ]
        "#]]
        .assert_eq(&out);
        assert_eq!(with_keep(source, "r", None, None).expect("edits"), source);
        assert_eq!(
            with_keep(source, "r", Some(9), Some(2))
                .expect_err("empty")
                .0,
            "the stretch to keep is empty: `from` (9) is after `to` (2)"
        );
        assert_eq!(
            with_keep("keep = 1\n", "r", None, None)
                .expect_err("not a list")
                .0,
            "`keep` is not a list of tables: expected `[[keep]]`"
        );
    }
    #[test]
    fn a_correction_line_is_appended_or_rewritten_in_place() {
        let text = "{\"trace\": \"run1\", \"t\": 5, \"expect\": \"KICK\", \"note\": \"a\"}\n";
        let added = with_correction_line(text, "run1", 7, Expectation::State("END"));
        assert_eq!(
            added,
            format!("{text}{{\"trace\": \"run1\", \"t\": 7, \"expect\": \"END\"}}\n")
        );
        // No newline at the end: one is added before the new line.
        let added = with_correction_line(text.trim_end(), "run1", 7, Expectation::Not("END"));
        assert_eq!(
            added,
            format!(
                "{}\n{{\"trace\": \"run1\", \"t\": 7, \"expect_not\": \"END\"}}\n",
                text.trim_end()
            )
        );
        // The same timestep: its line changes, its note stays.
        let changed = with_correction_line(text, "run1", 5, Expectation::Not("KICK"));
        assert_eq!(
            changed,
            "{\"trace\": \"run1\", \"t\": 5, \"expect_not\": \"KICK\", \"note\": \"a\"}\n"
        );
        let twice = with_correction_line(&changed, "run1", 5, Expectation::Not("GOTO"));
        assert_eq!(
            twice,
            "{\"trace\": \"run1\", \"t\": 5, \"expect_not\": [\"KICK\", \"GOTO\"], \"note\": \"a\"}\n"
        );
        assert_eq!(
            with_correction_line("", "r", 0, Expectation::State("S")),
            "{\"trace\": \"r\", \"t\": 0, \"expect\": \"S\"}\n"
        );
    }
}
