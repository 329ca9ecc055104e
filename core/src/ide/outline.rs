//! The document outline (symbols nested machine → declarations → `let`s)
//! and the folding ranges of a source.
//!
//! Both work on broken text: the outline reads core's syntax tree, which
//! keeps every declaration that parsed, and folding reads the tree-sitter
//! tree directly.

use crate::check::Analysis;
use crate::span::Span;
use crate::syntax::ast::{self, DeclKind, Else, StmtKind};

/// What an outline entry is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum OutlineKind {
    Machine,
    State,
    Input,
    Var,
    Param,
    Transition,
    Let,
}

#[derive(Clone, Debug, PartialEq)]
pub struct OutlineItem {
    pub name: String,
    pub kind: OutlineKind,
    /// A short description: the type, the value.
    pub detail: Option<String>,
    /// The whole declaration.
    pub span: Span,
    /// The name.
    pub selection: Span,
    pub children: Vec<OutlineItem>,
}

/// The outline of the file.
pub fn outline(analysis: &Analysis, source: &str) -> Vec<OutlineItem> {
    analysis
        .file
        .machines
        .iter()
        .map(|machine| OutlineItem {
            name: machine.name.text.clone(),
            kind: OutlineKind::Machine,
            detail: Some("machine".to_owned()),
            span: machine.span,
            selection: machine.name.span,
            children: machine
                .decls
                .iter()
                .flat_map(|decl| declaration(decl, source))
                .collect(),
        })
        .collect()
}

fn declaration(decl: &ast::Decl, source: &str) -> Vec<OutlineItem> {
    let item = |name: &ast::Ident, kind, detail: Option<String>, span| OutlineItem {
        name: name.text.clone(),
        kind,
        detail,
        span,
        selection: name.span,
        children: Vec::new(),
    };
    let text = |span: Span| source.get(span.range()).map(collapse);
    match &decl.kind {
        DeclKind::States(names) => names
            .iter()
            .map(|n| item(n, OutlineKind::State, Some("state".into()), n.span))
            .collect(),
        DeclKind::Input(slot) => vec![item(
            &slot.name,
            OutlineKind::Input,
            slot.ty.and_then(|t| text(t.span)),
            decl.span,
        )],
        DeclKind::Var(slot) => vec![item(
            &slot.name,
            OutlineKind::Var,
            slot.ty.and_then(|t| text(t.span)),
            decl.span,
        )],
        DeclKind::Param(param) => {
            let mut detail = text(param.value.span).unwrap_or_default();
            if let Some(bounds) = &param.bounds {
                detail += &format!(" in {}", text(bounds.span).unwrap_or_default());
            }
            vec![item(
                &param.name,
                OutlineKind::Param,
                Some(detail),
                decl.span,
            )]
        }
        DeclKind::Transition(block) => {
            let mut lets = Vec::new();
            collect_lets(&block.stmts, &mut lets);
            let keyword = Span::new(decl.span.start, decl.span.start + "transition".len());
            vec![OutlineItem {
                name: "transition".into(),
                kind: OutlineKind::Transition,
                detail: None,
                span: decl.span,
                selection: if source.get(keyword.range()) == Some("transition") {
                    keyword
                } else {
                    Span::empty(decl.span.start)
                },
                children: lets,
            }]
        }
        DeclKind::Start(_) | DeclKind::Final(_) => Vec::new(),
    }
}

fn collect_lets(stmts: &[ast::Stmt], out: &mut Vec<OutlineItem>) {
    for stmt in stmts {
        match &stmt.kind {
            StmtKind::Let { name, .. } => out.push(OutlineItem {
                name: name.text.clone(),
                kind: OutlineKind::Let,
                detail: None,
                span: stmt.span,
                selection: name.span,
                children: Vec::new(),
            }),
            StmtKind::If(branch) => collect_if(branch, out),
            StmtKind::Return(_) => {}
        }
    }
}

fn collect_if(branch: &ast::IfStmt, out: &mut Vec<OutlineItem>) {
    collect_lets(&branch.consequence.stmts, out);
    match &branch.alternative {
        Some(Else::If(next, _)) => collect_if(next, out),
        Some(Else::Block(block)) => collect_lets(&block.stmts, out),
        None => {}
    }
}

fn collapse(text: &str) -> String {
    text.split_whitespace().collect::<Vec<_>>().join(" ")
}

/// What a folding range folds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FoldKind {
    Region,
    Comment,
}

/// Every stretch worth folding: `{ … }` blocks over more than one line,
/// block comments and runs of line comments.
pub fn folds(tree: &tree_sitter::Tree, source: &str) -> Vec<(Span, FoldKind)> {
    let mut out = Vec::new();
    let mut comment_run: Option<Span> = None;
    let mut cursor = tree.walk();
    let multiline = |span: Span| source.get(span.range()).is_some_and(|t| t.contains('\n'));
    'walk: loop {
        let node = cursor.node();
        let span = Span::new(node.start_byte(), node.end_byte());
        match node.kind() {
            "line_comment" | "doc_comment" => {
                comment_run = Some(match comment_run {
                    Some(run)
                        if source.get(run.end..span.start).is_some_and(|gap| {
                            gap.trim().is_empty() && gap.matches('\n').count() == 1
                        }) =>
                    {
                        run.cover(span)
                    }
                    Some(run) => {
                        if multiline(run) {
                            out.push((run, FoldKind::Comment));
                        }
                        span
                    }
                    None => span,
                });
            }
            "block_comment" if multiline(span) => out.push((span, FoldKind::Comment)),
            "block" | "machine_body" | "transition_declaration" | "machine_declaration" => {
                if let Some(open) = (0..node.child_count())
                    .filter_map(|i| node.child(i))
                    .find(|c| c.kind() == "{")
                {
                    let folded = Span::new(open.start_byte(), node.end_byte());
                    if multiline(folded) && !out.iter().any(|(s, _)| *s == folded) {
                        out.push((folded, FoldKind::Region));
                    }
                }
            }
            _ => {}
        }
        if cursor.goto_first_child() {
            continue;
        }
        while !cursor.goto_next_sibling() {
            if !cursor.goto_parent() {
                break 'walk;
            }
        }
    }
    if let Some(run) = comment_run.filter(|run| multiline(*run)) {
        out.push((run, FoldKind::Comment));
    }
    out.sort_by_key(|(s, _)| (s.start, s.end));
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::check::analyze;

    const FIG3: &str = include_str!("../../../samples/fig3/attacker.rsm");

    fn show(items: &[OutlineItem], depth: usize, out: &mut String) {
        for item in items {
            out.push_str(&format!(
                "{}{:?} {}{}\n",
                "  ".repeat(depth),
                item.kind,
                item.name,
                item.detail
                    .as_ref()
                    .map(|d| format!(" : {d}"))
                    .unwrap_or_default()
            ));
            show(&item.children, depth + 1, out);
        }
    }

    #[test]
    fn the_fig3_outline() {
        let analysis = analyze(FIG3);
        let mut out = String::new();
        show(&outline(&analysis, FIG3), 0, &mut out);
        expect_test::expect![[r#"
            Machine Attacker : machine
              State START : state
              State GOTO : state
              State KICK : state
              State END : state
              Input ballLoc : vec2
              Input robotLoc : vec2
              Input robotAng : num
              Input targetAng : num
              Input time : num
              Var lastKick : num
              Var timeInKick : num
              Param aimMargin : pi / 50
              Param maxDist : 80 in in [0, 500]
              Param viewAng : pi / 6
              Param kickTimeout : 2
              Transition transition
                Let relLoc
                Let aimErr
                Let robotYAxis
                Let relLocY
                Let maxYLoc
        "#]]
        .assert_eq(&out);
    }

    #[test]
    fn the_fig3_folds() {
        let tree = crate::syntax::parse_tree(&mut crate::syntax::parser(), FIG3, None);
        let lines = |offset: usize| FIG3[..offset].matches('\n').count() + 1;
        let got: Vec<String> = folds(&tree, FIG3)
            .iter()
            .map(|(s, k)| format!("{:?} {}-{}", k, lines(s.start), lines(s.end)))
            .collect();
        expect_test::expect![[r#"
            Region 2-42
            Region 22-41
            Region 23-25
            Region 25-37
            Region 32-34
            Region 34-36
            Region 37-39"#]]
        .assert_eq(&got.join("\n"));
    }
}
