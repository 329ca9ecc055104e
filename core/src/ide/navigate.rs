//! Go to definition, find references and rename, over the analysis's
//! resolved occurrences.
//!
//! Every name in the machine is one [`Occurrence`] with its [`Symbol`], so
//! all three are lookups. Rename checks that the new name is an identifier,
//! not a keyword or built-in, and not already taken; renaming a state does
//! not touch the project file (the server adds those edits).

use crate::builtins::Builtin;
use crate::check::{Analysis, KEYWORDS, Occurrence, Symbol};
use crate::span::Span;
use crate::span::TextEdit;

/// The occurrence under `offset`: the one containing it, or ending at it
/// (a cursor just after a name).
pub fn occurrence_at(analysis: &Analysis, offset: usize) -> Option<&Occurrence> {
    let symbols = &analysis.symbols;
    let i = symbols.partition_point(|o| o.span.end < offset);
    symbols[i..]
        .iter()
        .take_while(|o| o.span.start <= offset)
        .find(|o| o.span.start <= offset && offset <= o.span.end)
}

/// Where the name under `offset` is defined. Built-ins have no definition.
pub fn definition(analysis: &Analysis, offset: usize) -> Option<Span> {
    let symbol = occurrence_at(analysis, offset)?.symbol;
    analysis
        .symbols
        .iter()
        .find(|o| o.symbol == symbol && o.is_definition)
        .map(|o| o.span)
}

/// Every occurrence of the name under `offset`, in source order, with or
/// without its definition.
pub fn references(analysis: &Analysis, offset: usize, include_definition: bool) -> Vec<Span> {
    let Some(symbol) = occurrence_at(analysis, offset).map(|o| o.symbol) else {
        return Vec::new();
    };
    analysis
        .symbols
        .iter()
        .filter(|o| o.symbol == symbol && (include_definition || !o.is_definition))
        .map(|o| o.span)
        .collect()
}

/// Why a rename cannot be done.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RenameError(pub String);

/// The span a rename at `offset` would replace, if the name there can be
/// renamed.
pub fn prepare_rename(analysis: &Analysis, offset: usize) -> Result<Span, RenameError> {
    let occurrence = occurrence_at(analysis, offset)
        .ok_or_else(|| RenameError("there is no name here to rename".into()))?;
    if let Symbol::Builtin(builtin) = occurrence.symbol {
        return Err(RenameError(format!(
            "`{}` is a built-in function and cannot be renamed",
            builtin.name()
        )));
    }
    Ok(occurrence.span)
}

/// The edits that rename the name under `offset` to `new_name`, and the
/// symbol renamed.
pub fn rename(
    analysis: &Analysis,
    source: &str,
    offset: usize,
    new_name: &str,
) -> Result<(Symbol, Vec<TextEdit>), RenameError> {
    let span = prepare_rename(analysis, offset)?;
    let symbol = occurrence_at(analysis, offset)
        .map(|o| o.symbol)
        .ok_or_else(|| RenameError("there is no name here to rename".into()))?;
    let old = source.get(span.range()).unwrap_or("");
    if !is_identifier(new_name) {
        return Err(RenameError(format!(
            "`{new_name}` is not a name: expected a letter or `_` followed by letters, digits or `_`"
        )));
    }
    if is_reserved(new_name) {
        return Err(RenameError(format!(
            "`{new_name}` is reserved in RSM and cannot name anything"
        )));
    }
    if new_name != old
        && analysis.symbols.iter().any(|o| {
            o.is_definition && o.symbol != symbol && source.get(o.span.range()) == Some(new_name)
        })
    {
        return Err(RenameError(format!("`{new_name}` is already declared")));
    }
    let edits = analysis
        .symbols
        .iter()
        .filter(|o| o.symbol == symbol)
        .map(|o| TextEdit {
            span: o.span,
            new_text: new_name.to_owned(),
        })
        .collect();
    Ok((symbol, edits))
}

fn is_identifier(name: &str) -> bool {
    let mut chars = name.chars();
    chars
        .next()
        .is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_')
}

/// Keywords, literals, type names, the fields `x` and `y`, and built-in
/// names.
fn is_reserved(name: &str) -> bool {
    KEYWORDS.contains(&name) || matches!(name, "x" | "y") || Builtin::from_name(name).is_some()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::check::analyze;

    const SOURCE: &str = "machine M {
  states A, B;
  param p = 1;
  transition {
    let d = p + 1;
    if (state == A && d > p) { return B; }
    return A;
  }
}
";

    fn at(needle: &str, nth: usize) -> usize {
        SOURCE
            .match_indices(needle)
            .nth(nth)
            .map(|(i, _)| i)
            .expect("the needle is in the source")
    }

    fn texts(spans: &[Span]) -> Vec<String> {
        spans
            .iter()
            .map(|s| format!("{}@{}", &SOURCE[s.range()], s.start))
            .collect()
    }

    #[test]
    fn definitions_and_references() {
        let analysis = analyze(SOURCE);
        let use_of_p = at("p + 1", 0);
        assert_eq!(
            definition(&analysis, use_of_p),
            Some(Span::new(at("p = 1", 0), at("p = 1", 0) + 1))
        );
        // A cursor right after the name still finds it.
        assert_eq!(
            definition(&analysis, use_of_p + 1).map(|s| s.start),
            Some(at("p = 1", 0))
        );
        assert_eq!(
            texts(&references(&analysis, use_of_p, true)),
            [
                format!("p@{}", at("p = 1", 0)),
                format!("p@{}", use_of_p),
                format!("p@{}", at("p)", 0))
            ]
        );
        assert_eq!(references(&analysis, use_of_p, false).len(), 2);
        assert_eq!(references(&analysis, at("A;", 0), true).len(), 3);
        assert_eq!(definition(&analysis, at("transition", 0) + 3), None);
    }

    #[test]
    fn rename_checks_the_new_name() {
        let analysis = analyze(SOURCE);
        let (_, edits) = rename(&analysis, SOURCE, at("d >", 0), "gap").expect("renames");
        let renamed = crate::edit::apply(SOURCE, &edits);
        assert!(renamed.contains("let gap = p + 1;") && renamed.contains("gap > p"));
        assert!(crate::check::analyze(&renamed).diagnostics.is_empty());
        let error = |name: &str| {
            rename(&analysis, SOURCE, at("p + 1", 0), name)
                .expect_err(name)
                .0
        };
        assert_eq!(error("B"), "`B` is already declared");
        assert_eq!(
            error("if"),
            "`if` is reserved in RSM and cannot name anything"
        );
        assert_eq!(
            error("sin"),
            "`sin` is reserved in RSM and cannot name anything"
        );
        assert!(error("2x").starts_with("`2x` is not a name"));
        assert!(rename(&analysis, SOURCE, at("p + 1", 0), "p").is_ok());
        assert_eq!(
            prepare_rename(&analysis, at("machine", 0))
                .expect_err("a keyword")
                .0,
            "there is no name here to rename"
        );
    }
}
