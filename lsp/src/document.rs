//! The documents the client has open: text, version, line index and, for
//! machines, the tree-sitter tree and core's analysis of that version.
//!
//! A [`Document`] never changes once built: an edit makes a new one (the old
//! tree is edited and reparsed incrementally), so a handler holding an
//! `Arc<Document>` works on a consistent snapshot while edits go on.

use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::{Arc, OnceLock};

use srtr_core::check::{self, Analysis};
use srtr_core::ide;
use srtr_core::ide::symbols::{self, Searchable};
use srtr_core::machine::ParamId;
use srtr_core::repairability::{self, Repairabilities};
use srtr_core::syntax;
use tower_lsp_server::ls_types::{TextDocumentContentChangeEvent, Uri};
use tree_sitter::{InputEdit, Point};

use crate::paths::canonical;
use crate::position::LineIndex;

/// What a document is to the server.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// An `.rsm` machine.
    Machine,
    /// A `srtr.toml`.
    Project,
    /// Anything else the client sends; kept, never analysed.
    Other,
}

impl Kind {
    pub fn of(uri: &Uri, language_id: Option<&str>) -> Kind {
        let path = uri.as_str().split(['?', '#']).next().unwrap_or("");
        let name = path.rsplit('/').next().unwrap_or("");
        if language_id == Some("rsm") || name.ends_with(".rsm") {
            Kind::Machine
        } else if name == srtr_core::project::FILE_NAME {
            Kind::Project
        } else {
            Kind::Other
        }
    }
}

/// One version of an open document.
#[derive(Debug)]
pub struct Document {
    pub uri: Uri,
    /// The file it is, for `file:` URIs.
    pub path: Option<PathBuf>,
    /// `path` with links resolved, to compare with the paths projects name.
    pub canonical: Option<PathBuf>,
    pub kind: Kind,
    pub version: i32,
    pub text: String,
    pub index: LineIndex,
    /// The machine's tree and analysis; `None` for other kinds.
    pub machine: Option<MachineSyntax>,
}

/// What core knows about one version of a machine.
#[derive(Debug)]
pub struct MachineSyntax {
    pub tree: tree_sitter::Tree,
    pub analysis: Arc<Analysis>,
    /// Present when the machine has no errors.
    pub repairability: Option<Arc<Repairabilities>>,
    /// Whether each parameter, by name, was repairable when the machine
    /// last had no errors: what highlighting shows while it has some.
    pub last_repairable: Arc<HashMap<String, bool>>,
    /// Its declarations as `workspace/symbol` searches them, made by the
    /// first search.
    symbols: OnceLock<Vec<Searchable>>,
}

impl MachineSyntax {
    /// Whether parameter `id` is repairable, or was when last known.
    pub fn repairable(&self, id: ParamId) -> Option<bool> {
        if let Some(r) = &self.repairability {
            return r.params.get(id.index()).map(|p| p.is_repairable());
        }
        let name = &self.analysis.machine.as_ref()?.params.get(id.index())?.name;
        self.last_repairable.get(name).copied()
    }
}

impl Document {
    /// A machine's declarations as `workspace/symbol` searches them;
    /// `None` for other kinds.
    pub fn symbols(&self) -> Option<&[Searchable]> {
        let machine = self.machine.as_ref()?;
        Some(
            machine
                .symbols
                .get_or_init(|| symbols::index(&machine.analysis, &self.text)),
        )
    }

    pub fn open(uri: Uri, language_id: Option<&str>, version: i32, text: String) -> Document {
        let kind = Kind::of(&uri, language_id);
        let machine = (kind == Kind::Machine).then(|| analyse(&text, None, None));
        let path = crate::from_proto::file_path(&uri);
        Document {
            canonical: path.as_deref().map(canonical),
            path,
            uri,
            kind,
            version,
            index: LineIndex::new(&text),
            text,
            machine,
        }
    }

    /// The next version: `changes` applied in order (ranges in the
    /// coordinates of the text as each change finds it), then reparsed
    /// incrementally.
    pub fn changed(&self, version: i32, changes: &[TextDocumentContentChangeEvent]) -> Document {
        let mut text = self.text.clone();
        let mut index = self.index.clone();
        // The stand-in tree of a text past the cap is not that text's.
        let mut tree = self
            .machine
            .as_ref()
            .filter(|_| self.text.len() <= ide::LIVE_ANALYSIS_CAP)
            .map(|m| m.tree.clone());
        for change in changes {
            match change.range {
                Some(range) => {
                    let span = index.span(&text, range);
                    let start_point = point(&index, &text, span.start);
                    let old_end_point = point(&index, &text, span.end);
                    text.replace_range(span.range(), &change.text);
                    index = LineIndex::new(&text);
                    let new_end = span.start + change.text.len();
                    if let Some(tree) = tree.as_mut() {
                        tree.edit(&InputEdit {
                            start_byte: span.start,
                            old_end_byte: span.end,
                            new_end_byte: new_end,
                            start_position: start_point,
                            old_end_position: old_end_point,
                            new_end_position: point(&index, &text, new_end),
                        });
                    }
                }
                None => {
                    text.clone_from(&change.text);
                    index = LineIndex::new(&text);
                    tree = None;
                }
            }
        }
        let previous = self.machine.as_ref().map(|m| m.last_repairable.clone());
        let machine = (self.kind == Kind::Machine).then(|| analyse(&text, tree.as_ref(), previous));
        Document {
            uri: self.uri.clone(),
            path: self.path.clone(),
            canonical: self.canonical.clone(),
            kind: self.kind,
            version,
            text,
            index,
            machine,
        }
    }
}

/// The tree-sitter point of a byte offset (column in bytes).
fn point(index: &LineIndex, text: &str, offset: usize) -> Point {
    let offset = offset.min(text.len());
    let row = index.line_of(offset);
    Point::new(row, offset - index.line_start(row))
}

/// Parses (incrementally from `old`, already edited) and checks `text`;
/// `previous` is the last known repairability, kept while `text` has errors.
fn analyse(
    text: &str,
    old: Option<&tree_sitter::Tree>,
    previous: Option<Arc<HashMap<String, bool>>>,
) -> MachineSyntax {
    if text.len() > ide::LIVE_ANALYSIS_CAP {
        // Not even parsed: tree-sitter's incremental reparse of a block of
        // 300,000 statements rebalances it whole (seconds an edit). The
        // tree of the empty text stands in; folding has nothing to fold.
        return MachineSyntax {
            tree: syntax::parse_tree(&mut syntax::parser(), "", None),
            analysis: Arc::new(ide::too_large_to_analyse(text.len())),
            repairability: None,
            last_repairable: previous.unwrap_or_default(),
            symbols: OnceLock::new(),
        };
    }
    let tree = syntax::parse_tree(&mut syntax::parser(), text, old);
    let errors = syntax::syntax_errors(&tree, text);
    let analysis = check::check(syntax::lower(&tree, text), errors);
    let repairability = analysis
        .runnable()
        .map(|machine| Arc::new(repairability::analyze(machine)));
    let last_repairable = match (&repairability, analysis.runnable()) {
        (Some(r), Some(machine)) => Arc::new(
            machine
                .params
                .iter()
                .zip(&r.params)
                .map(|(p, r)| (p.name.clone(), r.is_repairable()))
                .collect(),
        ),
        _ => previous.unwrap_or_default(),
    };
    MachineSyntax {
        tree,
        analysis: Arc::new(analysis),
        repairability,
        last_repairable,
        symbols: OnceLock::new(),
    }
}

#[cfg(test)]
mod tests {
    use tower_lsp_server::ls_types::{Position, Range};

    use super::*;

    fn uri(name: &str) -> Uri {
        format!("file:///work/{name}").parse().expect("a URI")
    }

    fn change(
        range: Option<((u32, u32), (u32, u32))>,
        text: &str,
    ) -> TextDocumentContentChangeEvent {
        TextDocumentContentChangeEvent {
            range: range
                .map(|((a, b), (c, d))| Range::new(Position::new(a, b), Position::new(c, d))),
            range_length: None,
            text: text.to_owned(),
        }
    }

    const MACHINE: &str = "machine M {\n  states A, B;\n  param p = 1;\n  transition { if (p > 0) { return B; } return A; }\n}\n";

    #[test]
    fn incremental_edits_match_a_fresh_parse() {
        let doc = Document::open(uri("m.rsm"), None, 1, MACHINE.to_owned());
        assert_eq!(doc.kind, Kind::Machine);
        let doc = doc.changed(
            2,
            &[
                change(Some(((2, 12), (2, 13))), "2.5"),
                change(Some(((1, 13), (1, 13))), ", C"),
                change(Some(((0, 0), (0, 0))), "// é𝜃\n"),
            ],
        );
        let expected = MACHINE
            .replacen("p = 1", "p = 2.5", 1)
            .replacen("A, B", "A, B, C", 1);
        let expected = format!("// é𝜃\n{expected}");
        assert_eq!(doc.text, expected);
        let fresh = Document::open(uri("m.rsm"), None, 2, expected);
        let (ours, theirs) = (
            doc.machine.as_ref().expect("a machine"),
            fresh.machine.as_ref().expect("a machine"),
        );
        assert_eq!(
            ours.tree.root_node().to_sexp(),
            theirs.tree.root_node().to_sexp()
        );
        assert_eq!(ours.analysis.diagnostics, theirs.analysis.diagnostics);
        assert_eq!(doc.index, fresh.index);
    }

    #[test]
    fn a_full_change_replaces_everything_and_other_files_are_not_analysed() {
        let doc = Document::open(uri("m.rsm"), None, 1, MACHINE.to_owned());
        let doc = doc.changed(2, &[change(None, "machine")]);
        assert_eq!(doc.text, "machine");
        assert!(
            doc.machine
                .as_ref()
                .expect("a machine")
                .analysis
                .has_errors()
        );
        let toml = Document::open(uri("srtr.toml"), None, 1, "machine = \"m.rsm\"".into());
        assert_eq!(toml.kind, Kind::Project);
        assert!(toml.machine.is_none());
        assert_eq!(
            Document::open(uri("notes.txt"), None, 1, String::new()).kind,
            Kind::Other
        );
        assert_eq!(
            Document::open(uri("x"), Some("rsm"), 1, String::new()).kind,
            Kind::Machine
        );
    }

    #[test]
    fn ranges_out_of_bounds_clamp() {
        let doc = Document::open(uri("m.rsm"), None, 1, "ab\ncd".to_owned());
        let doc = doc.changed(2, &[change(Some(((5, 0), (0, 1))), "X")]);
        assert_eq!(doc.text, "aX");
    }
}
