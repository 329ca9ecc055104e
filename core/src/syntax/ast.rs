//! Core's own syntax tree: what the source says, with a byte span on every node.
//!
//! Lowered from the tree-sitter tree by [`super::lower`]. Names are not resolved
//! and nothing is type-checked here; [`crate::check`] does that. Where the source
//! is broken the tree holds [`ExprKind::Error`] or leaves the broken part out:
//! the syntax error has already been reported.

use crate::span::Span;

/// A whole `.rsm` file.
#[derive(Clone, Debug, PartialEq)]
pub struct SourceFile {
    /// Every `machine` in the file; a valid file has exactly one.
    pub machines: Vec<MachineDecl>,
    /// Names that occur inside text the parser skipped (sorted, unique). A
    /// declaration lost to a syntax error may have declared one of them, so
    /// the checker does not call them unknown.
    pub names_in_errors: Vec<String>,
    /// The first node that lay deeper than [`super::MAX_DEPTH`] levels and
    /// was not lowered (the checker reports `too-deep` there).
    pub too_deep: Option<crate::span::Span>,
}

/// A name as written, with its span.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Ident {
    pub text: String,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub struct MachineDecl {
    pub name: Ident,
    pub docs: Option<String>,
    pub decls: Vec<Decl>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Decl {
    pub kind: DeclKind,
    /// The text of the `///` comments right before the declaration, one line
    /// each, without the slashes and the first space.
    pub docs: Option<String>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub enum DeclKind {
    States(Vec<Ident>),
    Start(Ident),
    Final(Vec<Ident>),
    Input(Slot),
    Var(Slot),
    Param(Box<ParamDecl>),
    Transition(Block),
}

/// An `input` or `var` declaration.
#[derive(Clone, Debug, PartialEq)]
pub struct Slot {
    pub name: Ident,
    pub ty: Option<TypeAnnotation>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TypeAnnotation {
    pub ty: TypeName,
    pub span: Span,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TypeName {
    Num,
    Bool,
    Vec2,
}

#[derive(Clone, Debug, PartialEq)]
pub struct ParamDecl {
    pub name: Ident,
    pub ty: Option<TypeAnnotation>,
    pub value: Expr,
    pub bounds: Option<Bounds>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Bounds {
    pub lo: Expr,
    pub hi: Expr,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Block {
    pub stmts: Vec<Stmt>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Stmt {
    pub kind: StmtKind,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub enum StmtKind {
    Let { name: Ident, value: Expr },
    If(IfStmt),
    Return(Expr),
}

#[derive(Clone, Debug, PartialEq)]
pub struct IfStmt {
    pub condition: Expr,
    pub consequence: Block,
    pub alternative: Option<Else>,
}

#[derive(Clone, Debug, PartialEq)]
pub enum Else {
    If(Box<IfStmt>, Span),
    Block(Block),
}

#[derive(Clone, Debug, PartialEq)]
pub struct Expr {
    pub kind: ExprKind,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub enum ExprKind {
    /// A numeric literal, already converted to f64.
    Number(f64),
    Bool(bool),
    Pi,
    /// The keyword `state`: the current state.
    CurrentState,
    Name(Ident),
    Unary {
        op: UnaryOp,
        operand: Box<Expr>,
    },
    Binary {
        op: BinaryOp,
        op_span: Span,
        left: Box<Expr>,
        right: Box<Expr>,
    },
    Field {
        value: Box<Expr>,
        field: Ident,
    },
    Call {
        function: Ident,
        args: Vec<Expr>,
    },
    Paren(Box<Expr>),
    /// Broken source; its syntax error is already reported.
    Error,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum UnaryOp {
    Neg,
    Not,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum BinaryOp {
    Or,
    And,
    Eq,
    Ne,
    Lt,
    Le,
    Gt,
    Ge,
    Add,
    Sub,
    Mul,
    Div,
}

impl BinaryOp {
    pub fn as_str(self) -> &'static str {
        match self {
            BinaryOp::Or => "||",
            BinaryOp::And => "&&",
            BinaryOp::Eq => "==",
            BinaryOp::Ne => "!=",
            BinaryOp::Lt => "<",
            BinaryOp::Le => "<=",
            BinaryOp::Gt => ">",
            BinaryOp::Ge => ">=",
            BinaryOp::Add => "+",
            BinaryOp::Sub => "-",
            BinaryOp::Mul => "*",
            BinaryOp::Div => "/",
        }
    }

    pub fn is_comparison(self) -> bool {
        matches!(
            self,
            BinaryOp::Lt | BinaryOp::Le | BinaryOp::Gt | BinaryOp::Ge
        )
    }

    fn from_token(token: &str) -> Option<BinaryOp> {
        Some(match token {
            "||" => BinaryOp::Or,
            "&&" => BinaryOp::And,
            "==" => BinaryOp::Eq,
            "!=" => BinaryOp::Ne,
            "<" => BinaryOp::Lt,
            "<=" => BinaryOp::Le,
            ">" => BinaryOp::Gt,
            ">=" => BinaryOp::Ge,
            "+" => BinaryOp::Add,
            "-" => BinaryOp::Sub,
            "*" => BinaryOp::Mul,
            "/" => BinaryOp::Div,
            _ => return None,
        })
    }
}

impl UnaryOp {
    pub fn as_str(self) -> &'static str {
        match self {
            UnaryOp::Neg => "-",
            UnaryOp::Not => "!",
        }
    }
}

pub(crate) fn binary_op(token: &str) -> Option<BinaryOp> {
    BinaryOp::from_token(token)
}
