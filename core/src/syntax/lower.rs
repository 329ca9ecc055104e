//! Lowering: the tree-sitter tree to core's [`ast`] with byte spans.
//!
//! Lowering trusts the grammar's node and field names (see `grammar/grammar.js`)
//! and reports nothing: broken parts become [`ast::ExprKind::Error`] or are left
//! out, since [`super::errors`] reports every ERROR and MISSING node. Well-formed
//! declarations that error recovery wrapped inside an ERROR node are still
//! lowered, so one typo does not make every later use of a name "unknown".
//!
//! Kinds and fields are compared as the ids the language gives them, looked
//! up once per lowering: `Node::kind` measures a C string on every call, and
//! `child_by_field_name` compares the field name with each of the grammar's
//! field names before it looks at a child. By name, lowering took half again
//! as long.

use std::cell::Cell;
use std::num::NonZeroU16 as FieldId;

use tree_sitter::{Language, Node, Tree};

use super::MAX_DEPTH;
use super::ast::{self, *};
use crate::span::Span;

/// Lowers a parsed tree of `text`.
pub fn lower(tree: &Tree, text: &str) -> SourceFile {
    let language = tree.language();
    let lowerer = Lowerer {
        text,
        kinds: Kinds::of(&language),
        fields: Fields::of(&language),
        depth: Cell::new(0),
        too_deep: Cell::new(None),
    };
    let root = tree.root_node();
    let mut machines = Vec::new();
    let mut docs = DocComments::default();
    for child in children(root) {
        match lowerer.kind(child) {
            Kind::DocComment => docs.push(lowerer.text(child)),
            Kind::MachineDeclaration => {
                machines.push(lowerer.machine(child, docs.take()));
            }
            Kind::LineComment | Kind::BlockComment => {}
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
        too_deep: lowerer.too_deep.get(),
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

/// The child of `node` in `field`, the first if there are several.
fn child(node: Node<'_>, field: FieldId) -> Option<Node<'_>> {
    node.child_by_field_id(field.get())
}

fn span(node: Node<'_>) -> Span {
    Span::new(node.start_byte(), node.end_byte())
}

/// Declares `Kind`, the node kinds that lowering tells apart, with the name
/// of each in the grammar.
macro_rules! kinds {
    ($($kind:ident = $name:literal,)+) => {
        #[derive(Clone, Copy, Debug, PartialEq, Eq)]
        enum Kind {
            /// A kind that lowering does not look for.
            Other,
            /// An ERROR node.
            Error,
            $($kind,)+
        }

        const KIND_NAMES: &[(Kind, &str)] = &[$((Kind::$kind, $name),)+];
    };
}

kinds! {
    DocComment = "doc_comment",
    LineComment = "line_comment",
    BlockComment = "block_comment",
    MachineDeclaration = "machine_declaration",
    StatesDeclaration = "states_declaration",
    StartDeclaration = "start_declaration",
    FinalDeclaration = "final_declaration",
    InputDeclaration = "input_declaration",
    VarDeclaration = "var_declaration",
    ParamDeclaration = "param_declaration",
    TransitionDeclaration = "transition_declaration",
    Block = "block",
    LetStatement = "let_statement",
    IfStatement = "if_statement",
    ReturnStatement = "return_statement",
    Identifier = "identifier",
    Number = "number",
    Boolean = "boolean",
    Pi = "pi",
    CurrentState = "current_state",
    ParenthesizedExpression = "parenthesized_expression",
    UnaryExpression = "unary_expression",
    BinaryExpression = "binary_expression",
    FieldExpression = "field_expression",
    CallExpression = "call_expression",
}

/// The [`Kind`] of every node kind id of the language.
#[derive(Debug)]
struct Kinds {
    by_id: Vec<Kind>,
    /// The id of ERROR nodes, which lies past the language's other kinds.
    error: u16,
}

impl Kinds {
    fn of(language: &Language) -> Kinds {
        let mut by_id = vec![Kind::Other; language.node_kind_count()];
        for &(kind, name) in KIND_NAMES {
            // 0 is the id of the end of input, which no name maps to.
            let id = usize::from(language.id_for_node_kind(name, true));
            assert!(
                id != 0 && id < by_id.len(),
                "grammar.js defines every node kind that lowering reads, but not `{name}`"
            );
            by_id[id] = kind;
        }
        Kinds {
            by_id,
            error: language.id_for_node_kind("ERROR", true),
        }
    }

    fn get(&self, id: u16) -> Kind {
        if id == self.error {
            return Kind::Error;
        }
        self.by_id
            .get(usize::from(id))
            .copied()
            .unwrap_or(Kind::Other)
    }
}

/// The ids of the grammar's fields.
#[derive(Debug)]
struct Fields {
    name: FieldId,
    body: FieldId,
    state: FieldId,
    ty: FieldId,
    value: FieldId,
    bounds: FieldId,
    lo: FieldId,
    hi: FieldId,
    condition: FieldId,
    consequence: FieldId,
    alternative: FieldId,
    expression: FieldId,
    operator: FieldId,
    operand: FieldId,
    left: FieldId,
    right: FieldId,
    field: FieldId,
    function: FieldId,
    arguments: FieldId,
    argument: FieldId,
}

impl Fields {
    fn of(language: &Language) -> Fields {
        let id = |name: &str| {
            language
                .field_id_for_name(name)
                .expect("grammar.js defines every field that lowering reads")
        };
        Fields {
            name: id("name"),
            body: id("body"),
            state: id("state"),
            ty: id("type"),
            value: id("value"),
            bounds: id("bounds"),
            lo: id("lo"),
            hi: id("hi"),
            condition: id("condition"),
            consequence: id("consequence"),
            alternative: id("alternative"),
            expression: id("expression"),
            operator: id("operator"),
            operand: id("operand"),
            left: id("left"),
            right: id("right"),
            field: id("field"),
            function: id("function"),
            arguments: id("arguments"),
            argument: id("argument"),
        }
    }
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
    kinds: Kinds,
    fields: Fields,
    /// How many blocks, `else if`s and expressions the lowering is inside.
    depth: Cell<usize>,
    /// The first node lowering did not enter because it lay deeper than
    /// [`MAX_DEPTH`].
    too_deep: Cell<Option<Span>>,
}

impl<'t> Lowerer<'t> {
    /// Runs `f` one level deeper, or, past [`MAX_DEPTH`], records `node`
    /// as too deep and returns `None` without entering it: every later stage
    /// then walks a tree at most [`MAX_DEPTH`] deep.
    fn nested<T>(&self, node: Node<'_>, f: impl FnOnce() -> T) -> Option<T> {
        let depth = self.depth.get();
        if depth >= MAX_DEPTH {
            if self.too_deep.get().is_none() {
                self.too_deep.set(Some(span(node)));
            }
            return None;
        }
        self.depth.set(depth + 1);
        let out = f();
        self.depth.set(depth);
        Some(out)
    }

    fn text(&self, node: Node<'_>) -> &'t str {
        &self.text[node.byte_range()]
    }

    fn kind(&self, node: Node<'_>) -> Kind {
        self.kinds.get(node.kind_id())
    }

    /// Collects the identifiers inside ERROR nodes under `node`: a loop,
    /// not a recursion, since the tree may be any depth.
    fn names_in_errors(&self, node: Node<'_>, names: &mut Vec<String>) {
        let mut stack: Vec<(Node<'_>, bool)> = children(node).map(|c| (c, false)).collect();
        while let Some((node, in_error)) = stack.pop() {
            let in_error = in_error || node.is_error();
            if in_error {
                if self.kind(node) == Kind::Identifier && !node.is_missing() {
                    names.push(self.text(node).to_owned());
                }
            } else if !node.has_error() {
                continue;
            }
            stack.extend(children(node).map(|c| (c, in_error)));
        }
    }

    fn ident(&self, node: Option<Node<'_>>) -> Option<Ident> {
        let node = node?;
        if self.kind(node) != Kind::Identifier || node.is_missing() || node.is_error() {
            return None;
        }
        Some(Ident {
            text: self.text(node).to_owned(),
            span: span(node),
        })
    }

    fn machine(&self, node: Node<'_>, docs: Option<String>) -> MachineDecl {
        let name = self
            .ident(child(node, self.fields.name))
            .unwrap_or_else(|| Ident {
                text: String::new(),
                span: Span::empty(node.start_byte()),
            });
        let mut decls = Vec::new();
        if let Some(body) = child(node, self.fields.body) {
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
            match self.kind(child) {
                Kind::DocComment => docs.push(self.text(child)),
                Kind::LineComment | Kind::BlockComment => {}
                Kind::Error => {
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
        let fields = &self.fields;
        let names = |field: FieldId| -> Vec<Ident> {
            let mut cursor = node.walk();
            node.children_by_field_id(field, &mut cursor)
                .filter_map(|n| self.ident(Some(n)))
                .collect()
        };
        Some(match self.kind(node) {
            Kind::StatesDeclaration => DeclKind::States(names(fields.name)),
            Kind::StartDeclaration => DeclKind::Start(self.ident(child(node, fields.state))?),
            Kind::FinalDeclaration => DeclKind::Final(names(fields.state)),
            Kind::InputDeclaration => DeclKind::Input(self.slot(node)?),
            Kind::VarDeclaration => DeclKind::Var(self.slot(node)?),
            Kind::ParamDeclaration => DeclKind::Param(Box::new(ParamDecl {
                name: self.ident(child(node, fields.name))?,
                ty: self.type_annotation(node),
                value: self.expr_field(node, fields.value),
                bounds: child(node, fields.bounds).map(|bounds| Bounds {
                    lo: self.expr_field(bounds, fields.lo),
                    hi: self.expr_field(bounds, fields.hi),
                    span: span(bounds),
                }),
            })),
            Kind::TransitionDeclaration => {
                DeclKind::Transition(self.block(child(node, fields.body)?))
            }
            _ => return None,
        })
    }

    fn slot(&self, node: Node<'_>) -> Option<Slot> {
        Some(Slot {
            name: self.ident(child(node, self.fields.name))?,
            ty: self.type_annotation(node),
        })
    }

    fn type_annotation(&self, node: Node<'_>) -> Option<TypeAnnotation> {
        let ty = child(node, self.fields.ty)?;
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
        self.nested(node, || self.statements(node, &mut stmts));
        Block {
            stmts,
            span: span(node),
        }
    }

    fn statements(&self, parent: Node<'_>, stmts: &mut Vec<Stmt>) {
        for child in children(parent) {
            if self.kind(child) == Kind::Error {
                self.nested(child, || self.statements(child, stmts));
            } else if let Some(kind) = self.statement(child) {
                stmts.push(Stmt {
                    kind,
                    span: span(child),
                });
            }
        }
    }

    fn statement(&self, node: Node<'_>) -> Option<StmtKind> {
        Some(match self.kind(node) {
            Kind::LetStatement => StmtKind::Let {
                name: self.ident(child(node, self.fields.name))?,
                value: self.expr_field(node, self.fields.value),
            },
            Kind::IfStatement => StmtKind::If(self.if_statement(node)),
            Kind::ReturnStatement => StmtKind::Return(self.expr_field(node, self.fields.value)),
            _ => return None,
        })
    }

    fn if_statement(&self, node: Node<'_>) -> IfStmt {
        let consequence = match child(node, self.fields.consequence) {
            Some(block) => self.block(block),
            None => Block {
                stmts: Vec::new(),
                span: Span::empty(node.end_byte()),
            },
        };
        let alternative = child(node, self.fields.alternative).and_then(|clause| {
            children(clause).find_map(|child| match self.kind(child) {
                Kind::IfStatement => self
                    .nested(child, || self.if_statement(child))
                    .map(|inner| Else::If(Box::new(inner), span(clause))),
                Kind::Block => Some(Else::Block(self.block(child))),
                _ => None,
            })
        });
        IfStmt {
            condition: self.expr_field(node, self.fields.condition),
            consequence,
            alternative,
        }
    }

    fn expr_field(&self, node: Node<'_>, field: FieldId) -> Expr {
        match child(node, field) {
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
            self.nested(node, || self.expr_kind(node))
                .unwrap_or(ExprKind::Error)
        };
        Expr {
            kind,
            span: span(node),
        }
    }

    fn expr_kind(&self, node: Node<'_>) -> ExprKind {
        let fields = &self.fields;
        let boxed = |field: FieldId| Box::new(self.expr_field(node, field));
        match self.kind(node) {
            Kind::Number => match self.text(node).parse::<f64>() {
                Ok(value) => ExprKind::Number(value),
                Err(_) => ExprKind::Error,
            },
            Kind::Boolean => ExprKind::Bool(self.text(node) == "true"),
            Kind::Pi => ExprKind::Pi,
            Kind::CurrentState => ExprKind::CurrentState,
            Kind::Identifier => match self.ident(Some(node)) {
                Some(ident) => ExprKind::Name(ident),
                None => ExprKind::Error,
            },
            Kind::ParenthesizedExpression => ExprKind::Paren(boxed(fields.expression)),
            Kind::UnaryExpression => {
                let op = match child(node, fields.operator).map(|op| self.text(op)) {
                    Some("-") => UnaryOp::Neg,
                    Some("!") => UnaryOp::Not,
                    _ => return ExprKind::Error,
                };
                ExprKind::Unary {
                    op,
                    operand: boxed(fields.operand),
                }
            }
            Kind::BinaryExpression => {
                let Some(operator) = child(node, fields.operator) else {
                    return ExprKind::Error;
                };
                let Some(op) = ast::binary_op(self.text(operator)) else {
                    return ExprKind::Error;
                };
                ExprKind::Binary {
                    op,
                    op_span: span(operator),
                    left: boxed(fields.left),
                    right: boxed(fields.right),
                }
            }
            Kind::FieldExpression => match self.ident(child(node, fields.field)) {
                Some(field) => ExprKind::Field {
                    value: boxed(fields.value),
                    field,
                },
                None => ExprKind::Error,
            },
            Kind::CallExpression => {
                let Some(function) = self.ident(child(node, fields.function)) else {
                    return ExprKind::Error;
                };
                let args = match child(node, fields.arguments) {
                    Some(arguments) => {
                        let mut cursor = arguments.walk();
                        arguments
                            .children_by_field_id(fields.argument, &mut cursor)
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
