//! Finding declarations by name across machines (`workspace/symbol`): each
//! machine's outline flattened once into [`Searchable`]s, then every name
//! that holds the query's characters in order, ignoring case, ranked, and
//! the best few kept. A query over thousands of machines answers in
//! milliseconds because the index of each is made once and a query only
//! compares names.

use super::outline::{self, OutlineItem, OutlineKind};
use crate::check::Analysis;
use crate::span::Span;

/// One declaration as the search sees it, its name also in lowercase.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Searchable {
    pub name: String,
    lower: String,
    /// The name's length in characters.
    length: usize,
    pub kind: OutlineKind,
    /// The machine it is declared in, for a declaration inside one.
    pub container: Option<String>,
    pub selection: Span,
}

/// The declarations of a machine that a search answers, in outline order
/// (`transition` itself is not a name anyone looks for; its lets are).
pub fn index(analysis: &Analysis, source: &str) -> Vec<Searchable> {
    let mut out = Vec::new();
    for item in outline::outline(analysis, source) {
        flatten(&item, None, &mut out);
    }
    out
}

fn flatten(item: &OutlineItem, container: Option<&str>, out: &mut Vec<Searchable>) {
    if item.kind != OutlineKind::Transition {
        out.push(Searchable {
            name: item.name.clone(),
            lower: item.name.to_lowercase(),
            length: item.name.chars().count(),
            kind: item.kind,
            container: container.map(str::to_owned),
            selection: item.selection,
        });
    }
    let inner = if item.kind == OutlineKind::Machine {
        Some(item.name.as_str())
    } else {
        container
    };
    for child in &item.children {
        flatten(child, inner, out);
    }
}

/// One declaration found: the machine's place in the list searched and the
/// declaration's in its index.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Found {
    pub machine: usize,
    pub symbol: usize,
}

/// How well a name matches, best first: the whole name, a prefix, a
/// substring (earlier is better), the characters in order; then shorter
/// names first.
#[derive(Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Debug)]
struct Rank {
    class: u8,
    at: usize,
    length: usize,
}

/// The best `most` declarations of `machines` matching `query`, best
/// first; ties in the order the machines and their declarations come. An
/// empty query matches everything.
pub fn search<'a>(
    machines: impl IntoIterator<Item = &'a [Searchable]>,
    query: &str,
    most: usize,
) -> Vec<Found> {
    let query = query.to_lowercase();
    let mut found: Vec<(Rank, Found)> = Vec::new();
    'machines: for (machine, symbols) in machines.into_iter().enumerate() {
        for (symbol, searchable) in symbols.iter().enumerate() {
            if let Some(rank) = rank(&searchable.lower, searchable.length, &query) {
                found.push((rank, Found { machine, symbol }));
                // Every name ranks alike for an empty query: the first
                // ones found are the answer.
                if query.is_empty() && found.len() == most {
                    break 'machines;
                }
            }
        }
    }
    let key = |(rank, f): &(Rank, Found)| (*rank, f.machine, f.symbol);
    if found.len() > most {
        found.select_nth_unstable_by_key(most, key);
        found.truncate(most);
    }
    found.sort_unstable_by_key(key);
    found.into_iter().map(|(_, f)| f).collect()
}

/// How a name, `lower` in lowercase and `length` characters long, matches
/// `query` (lowercase), if it does.
fn rank(lower: &str, length: usize, query: &str) -> Option<Rank> {
    if query.is_empty() {
        return Some(Rank {
            class: 0,
            at: 0,
            length: 0,
        });
    }
    let (class, at) = if lower == query {
        (0, 0)
    } else if let Some(at) = lower.find(query) {
        (if at == 0 { 1 } else { 2 }, at)
    } else {
        let mut rest = query.chars().peekable();
        for c in lower.chars() {
            if rest.peek() == Some(&c) {
                rest.next();
            }
        }
        if rest.peek().is_some() {
            return None;
        }
        (3, 0)
    };
    Some(Rank { class, at, length })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn searchables(names: &[&str]) -> Vec<Searchable> {
        names
            .iter()
            .map(|n| Searchable {
                name: (*n).to_owned(),
                lower: n.to_lowercase(),
                length: n.chars().count(),
                kind: OutlineKind::Let,
                container: None,
                selection: Span { start: 0, end: 0 },
            })
            .collect()
    }

    fn ranked(names: &[&str], query: &str, most: usize) -> Vec<String> {
        let symbols = searchables(names);
        search([symbols.as_slice()], query, most)
            .into_iter()
            .map(|f| symbols[f.symbol].name.clone())
            .collect()
    }

    #[test]
    fn the_whole_name_then_prefixes_then_substrings_then_the_characters_in_order() {
        let names = [
            "lastKick",
            "KICK",
            "kickTimeout",
            "timeInKick",
            "k_i_c_k",
            "goto",
        ];
        assert_eq!(
            ranked(&names, "kick", 10),
            ["KICK", "kickTimeout", "lastKick", "timeInKick", "k_i_c_k"]
        );
        // An empty query matches everything, in the order given.
        assert_eq!(ranked(&names, "", 10), names);
        // The best few only.
        assert_eq!(ranked(&names, "kick", 2), ["KICK", "kickTimeout"]);
        assert_eq!(ranked(&names, "", 2), ["lastKick", "KICK"]);
    }

    #[test]
    fn ties_come_in_the_order_of_machines_then_declarations() {
        let first = searchables(&["goal", "go"]);
        let second = searchables(&["go", "goto"]);
        let found = search([first.as_slice(), second.as_slice()], "go", 10);
        assert_eq!(
            found,
            [
                // The whole name `go`, in both machines.
                Found {
                    machine: 0,
                    symbol: 1
                },
                Found {
                    machine: 1,
                    symbol: 0
                },
                // Prefixes of the same length: `goal`, then `goto`.
                Found {
                    machine: 0,
                    symbol: 0
                },
                Found {
                    machine: 1,
                    symbol: 1
                },
            ]
        );
    }

    #[test]
    fn the_index_flattens_the_outline_with_containers() {
        let source = "machine M {\n  states A, B;\n  param p = 1;\n  transition { let near = p > 0; if (near) { return B; } return A; }\n}\n";
        let analysis = crate::check::analyze(source);
        let names: Vec<(String, Option<String>)> = index(&analysis, source)
            .into_iter()
            .map(|s| (s.name, s.container))
            .collect();
        let m = Some("M".to_owned());
        assert_eq!(
            names,
            [
                ("M".to_owned(), None),
                ("A".to_owned(), m.clone()),
                ("B".to_owned(), m.clone()),
                ("p".to_owned(), m.clone()),
                ("near".to_owned(), m),
            ]
        );
    }
}
