//! Lowering: the tree-sitter tree to core's [`ast`] with byte spans.
//!
//! Lowering trusts the grammar's node and field names (see `grammar/grammar.js`)
//! and reports nothing: broken parts become [`ast::ExprKind::Error`] or are left
//! out, since [`super::errors`] reports every ERROR and MISSING node. Well-formed
//! declarations that error recovery wrapped inside an ERROR node are still
//! lowered, so one typo does not make every later use of a name "unknown".

use tree_sitter::{Node, Tree};

use super::ast::{self, *};
use crate::span::Span;

/// Lowers a parsed tree of `text`.
pub fn lower(tree: &Tree, text: &str) -> SourceFile {
    let lowerer = Lowerer { text };
    let root = tree.root_node();
    let mut machines = Vec::new();
    let mut docs = DocComments::default();
    for child in children(root) {
        match child.kind() {
            "doc_comment" => docs.push(lowerer.text(child)),
            "machine_declaration" => {
                machines.push(lowerer.machine(child, docs.take()));
            }
            "line_comment" | "block_comment" => {}
            _ => docs.clear(),
        }
    }
    let mut names_in_errors = Vec::new();
    if root.has_error() {
        lowerer.names_in_errors(root, &mut names_in_errors);
        names_in_errors.sort();
        names_in_errors.dedup();
    }
    SourceFile {
        machines,
        names_in_errors,
    }
}

/// The children of `node` in order. A cursor, not `Node::child(i)`, which
/// walks the siblings from the start on every call.
fn children(node: Node<'_>) -> impl Iterator<Item = Node<'_>> {
    let mut cursor = node.walk();
    let mut started = false;
    std::iter::from_fn(move || {
        let moved = if started {
            cursor.goto_next_sibling()
        } else {
            started = true;
            cursor.goto_first_child()
        };
        moved.then(|| cursor.node())
    })
}

fn span(node: Node<'_>) -> Span {
    Span::new(node.start_byte(), node.end_byte())
}

/// Consecutive `///` lines waiting for the declaration they document.
#[derive(Default)]
struct DocComments {
    lines: Vec<String>,
}

impl DocComments {
    fn push(&mut self, comment: &str) {
        let line = comment.strip_prefix("///").unwrap_or(comment);
        let line = line.strip_prefix(' ').unwrap_or(line);
        self.lines.push(line.trim_end().to_owned());
    }

    fn take(&mut self) -> Option<String> {
        if self.lines.is_empty() {
            None
        } else {
            Some(std::mem::take(&mut self.lines).join("\n"))
        }
    }

    fn clear(&mut self) {
        self.lines.clear();
    }
}

struct Lowerer<'t> {
    text: &'t str,
}

impl<'t> Lowerer<'t> {
    fn text(&self, node: Node<'_>) -> &'t str {
        &self.text[node.byte_range()]
    }

    /// Collects the identifiers inside ERROR nodes under `node`.
    fn names_in_errors(&self, node: Node<'_>, names: &mut Vec<String>) {
        for child in children(node) {
            if child.is_error() {
                let mut stack = vec![child];
                while let Some(inner) = stack.pop() {
                    if inner.kind() == "identifier" && !inner.is_missing() {
                        names.push(self.text(inner).to_owned());
                    }
                    stack.extend(children(inner));
                }
            } else if child.has_error() {
                self.names_in_errors(child, names);
            }
        }
    }

    fn ident(&self, node: Option<Node<'_>>) -> Option<Ident> {
        let node = node?;
        if node.kind() != "identifier" || node.is_missing() || node.is_error() {
            return None;
        }
        Some(Ident {
            text: self.text(node).to_owned(),
            span: span(node),
        })
    }

    fn machine(&self, node: Node<'_>, docs: Option<String>) -> MachineDecl {
        let name = self
            .ident(node.child_by_field_name("name"))
            .unwrap_or_else(|| Ident {
                text: String::new(),
                span: Span::empty(node.start_byte()),
            });
        let mut decls = Vec::new();
        if let Some(body) = node.child_by_field_name("body") {
            self.declarations(body, &mut decls);
        }
        MachineDecl {
            name,
            docs,
            decls,
            span: span(node),
        }
    }

    /// The declarations among `parent`'s children, looking inside ERROR nodes.
    fn declarations(&self, parent: Node<'_>, decls: &mut Vec<Decl>) {
        let mut docs = DocComments::default();
        for child in children(parent) {
            match child.kind() {
                "doc_comment" => docs.push(self.text(child)),
                "line_comment" | "block_comment" => {}
                "ERROR" => {
                    docs.clear();
                    self.declarations(child, decls);
                }
                _ => {
                    if let Some(kind) = self.declaration(child) {
                        decls.push(Decl {
                            kind,
                            docs: docs.take(),
                            span: span(child),
                        });
                    }
                    docs.clear();
                }
            }
        }
    }

    fn declaration(&self, node: Node<'_>) -> Option<DeclKind> {
        let names = |field: &str| -> Vec<Ident> {
            let mut cursor = node.walk();
            node.children_by_field_name(field, &mut cursor)
                .filter_map(|n| self.ident(Some(n)))
                .collect()
        };
        Some(match node.kind() {
            "states_declaration" => DeclKind::States(names("name")),
            "start_declaration" => DeclKind::Start(self.ident(node.child_by_field_name("state"))?),
            "final_declaration" => DeclKind::Final(names("state")),
            "input_declaration" => DeclKind::Input(self.slot(node)?),
            "var_declaration" => DeclKind::Var(self.slot(node)?),
            "param_declaration" => DeclKind::Param(Box::new(ParamDecl {
                name: self.ident(node.child_by_field_name("name"))?,
                ty: self.type_annotation(node),
                value: self.expr_field(node, "value"),
                bounds: node.child_by_field_name("bounds").map(|bounds| Bounds {
                    lo: self.expr_field(bounds, "lo"),
                    hi: self.expr_field(bounds, "hi"),
                    span: span(bounds),
                }),
            })),
            "transition_declaration" => {
                DeclKind::Transition(self.block(node.child_by_field_name("body")?))
            }
            _ => return None,
        })
    }

    fn slot(&self, node: Node<'_>) -> Option<Slot> {
        Some(Slot {
            name: self.ident(node.child_by_field_name("name"))?,
            ty: self.type_annotation(node),
        })
    }

    fn type_annotation(&self, node: Node<'_>) -> Option<TypeAnnotation> {
        let ty = node.child_by_field_name("type")?;
        let name = match self.text(ty) {
            "num" => TypeName::Num,
            "bool" => TypeName::Bool,
            "vec2" => TypeName::Vec2,
            _ => return None,
        };
        Some(TypeAnnotation {
            ty: name,
            span: span(ty),
        })
    }

    fn block(&self, node: Node<'_>) -> Block {
        let mut stmts = Vec::new();
        self.statements(node, &mut stmts);
        Block {
            stmts,
            span: span(node),
        }
    }

    fn statements(&self, parent: Node<'_>, stmts: &mut Vec<Stmt>) {
        for child in children(parent) {
            if child.kind() == "ERROR" {
                self.statements(child, stmts);
            } else if let Some(kind) = self.statement(child) {
                stmts.push(Stmt {
                    kind,
                    span: span(child),
                });
            }
        }
    }

    fn statement(&self, node: Node<'_>) -> Option<StmtKind> {
        Some(match node.kind() {
            "let_statement" => StmtKind::Let {
                name: self.ident(node.child_by_field_name("name"))?,
                value: self.expr_field(node, "value"),
            },
            "if_statement" => StmtKind::If(self.if_statement(node)),
            "return_statement" => StmtKind::Return(self.expr_field(node, "value")),
            _ => return None,
        })
    }

    fn if_statement(&self, node: Node<'_>) -> IfStmt {
        let consequence = match node.child_by_field_name("consequence") {
            Some(block) => self.block(block),
            None => Block {
                stmts: Vec::new(),
                span: Span::empty(node.end_byte()),
            },
        };
        let alternative = node.child_by_field_name("alternative").and_then(|clause| {
            children(clause).find_map(|child| match child.kind() {
                "if_statement" => Some(Else::If(Box::new(self.if_statement(child)), span(clause))),
                "block" => Some(Else::Block(self.block(child))),
                _ => None,
            })
        });
        IfStmt {
            condition: self.expr_field(node, "condition"),
            consequence,
            alternative,
        }
    }

    fn expr_field(&self, node: Node<'_>, field: &str) -> Expr {
        match node.child_by_field_name(field) {
            Some(child) => self.expr(child),
            None => Expr {
                kind: ExprKind::Error,
                span: Span::empty(node.end_byte()),
            },
        }
    }

    fn expr(&self, node: Node<'_>) -> Expr {
        let kind = if node.is_missing() || node.is_error() {
            ExprKind::Error
        } else {
            self.expr_kind(node)
        };
        Expr {
            kind,
            span: span(node),
        }
    }

    fn expr_kind(&self, node: Node<'_>) -> ExprKind {
        let boxed = |field: &str| Box::new(self.expr_field(node, field));
        match node.kind() {
            "number" => match self.text(node).parse::<f64>() {
                Ok(value) => ExprKind::Number(value),
                Err(_) => ExprKind::Error,
            },
            "boolean" => ExprKind::Bool(self.text(node) == "true"),
            "pi" => ExprKind::Pi,
            "current_state" => ExprKind::CurrentState,
            "identifier" => match self.ident(Some(node)) {
                Some(ident) => ExprKind::Name(ident),
                None => ExprKind::Error,
            },
            "parenthesized_expression" => ExprKind::Paren(boxed("expression")),
            "unary_expression" => {
                let op = match node.child_by_field_name("operator").map(|op| self.text(op)) {
                    Some("-") => UnaryOp::Neg,
                    Some("!") => UnaryOp::Not,
                    _ => return ExprKind::Error,
                };
                ExprKind::Unary {
                    op,
                    operand: boxed("operand"),
                }
            }
            "binary_expression" => {
                let Some(operator) = node.child_by_field_name("operator") else {
                    return ExprKind::Error;
                };
                let Some(op) = ast::binary_op(self.text(operator)) else {
                    return ExprKind::Error;
                };
                ExprKind::Binary {
                    op,
                    op_span: span(operator),
                    left: boxed("left"),
                    right: boxed("right"),
                }
            }
            "field_expression" => match self.ident(node.child_by_field_name("field")) {
                Some(field) => ExprKind::Field {
                    value: boxed("value"),
                    field,
                },
                None => ExprKind::Error,
            },
            "call_expression" => {
                let Some(function) = self.ident(node.child_by_field_name("function")) else {
                    return ExprKind::Error;
                };
                let args = match node.child_by_field_name("arguments") {
                    Some(arguments) => {
                        let mut cursor = arguments.walk();
                        arguments
                            .children_by_field_name("argument", &mut cursor)
                            .map(|arg| self.expr(arg))
                            .collect()
                    }
                    None => Vec::new(),
                };
                ExprKind::Call { function, args }
            }
            _ => ExprKind::Error,
        }
    }
}
