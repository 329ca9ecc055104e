//! Edits of a project file's text that keep the rest of it as written:
//! comments, order, spacing and quoting survive (toml_edit).
//!
//! The editor's "Add correction" and a state rename go through here. The
//! result is new text; the caller checks it with [`crate::project::parse`]
//! if it needs a [`crate::project::Project`].

use toml_edit::{ArrayOfTables, DocumentMut, InlineTable, Item, Table, Value, value};

/// Why the project text cannot be edited.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct EditError(pub String);

/// `source` with a correction "at `t` of `trace` the machine should go to
/// `expect`": an existing correction at the same trace and timestep is
/// changed, otherwise a `[[corrections]]` table is appended (or an inline
/// table, when the file writes `corrections = [ … ]`).
pub fn with_correction(
    source: &str,
    trace: &str,
    t: u64,
    expect: &str,
) -> Result<String, EditError> {
    let mut document: DocumentMut = source.parse().map_err(|e: toml_edit::TomlError| {
        EditError(format!(
            "the project file is not valid TOML: {}",
            e.message()
        ))
    })?;
    let t_value =
        i64::try_from(t).map_err(|_| EditError(format!("t {t} is too large for TOML")))?;
    let same = |trace_of: Option<&str>, t_of: Option<i64>| {
        trace_of == Some(trace) && t_of == Some(t_value)
    };
    match document.get_mut("corrections") {
        None => {
            let mut tables = ArrayOfTables::new();
            tables.push(correction_table(trace, t_value, expect));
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
                Some(existing) => existing["expect"] = value(expect),
                None => tables.push(correction_table(trace, t_value, expect)),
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
                    c.insert("expect", expect.into());
                }
                None => {
                    let mut c = InlineTable::new();
                    c.insert("trace", trace.into());
                    c.insert("t", t_value.into());
                    c.insert("expect", expect.into());
                    array.push_formatted(Value::InlineTable(c));
                    if array.len() > 1 {
                        // One per line, as a list of corrections reads best.
                        for item in array.iter_mut() {
                            item.decor_mut().set_prefix("\n  ");
                        }
                        array.set_trailing("\n");
                        array.set_trailing_comma(true);
                    }
                }
            }
        }
        Some(_) => {
            return Err(EditError(
                "`corrections` is not a list of tables: expected `[[corrections]]`".into(),
            ));
        }
    }
    Ok(document.to_string())
}

fn correction_table(trace: &str, t: i64, expect: &str) -> Table {
    let mut table = Table::new();
    table.insert("trace", value(trace));
    table.insert("t", value(t));
    table.insert("expect", value(expect));
    table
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
        let out = with_correction(PROJECT, "run1", 7, "END").expect("edits");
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
        let out = with_correction(PROJECT, "run1", 5, "GOTO").expect("edits");
        assert_eq!(
            out,
            PROJECT.replace("expect = \"KICK\"", "expect = \"GOTO\"")
        );
    }

    #[test]
    fn a_project_without_corrections_gets_its_first() {
        let source = "machine = \"m.rsm\"\n\n[traces]\nrun1 = \"run1.jsonl\"\n";
        let out = with_correction(source, "run1", 0, "A").expect("edits");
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
        let out = with_correction(source, "r", 2, "B").expect("edits");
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
        let error = with_correction("machine = \n", "r", 1, "A").expect_err("invalid TOML");
        assert!(
            error.0.starts_with("the project file is not valid TOML"),
            "{}",
            error.0
        );
        let error = with_correction("corrections = 3\n", "r", 1, "A").expect_err("not a list");
        assert_eq!(
            error.0,
            "`corrections` is not a list of tables: expected `[[corrections]]`"
        );
    }
}
