//! The checked machine: every name resolved to an id, every expression typed,
//! every parameter's constant evaluated.
//!
//! This is what the evaluator, the repairability analysis, the partial
//! evaluator and the repair consume. It is built by [`crate::check`] and never
//! by hand; it holds no tree-sitter or syntax-tree nodes, only spans.

use crate::builtins::Builtin;
use crate::span::Span;
use crate::syntax::ast::{BinaryOp, UnaryOp};
use crate::types::Type;

macro_rules! ids {
    ($($(#[$doc:meta])* $name:ident;)*) => {$(
        $(#[$doc])*
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
        pub struct $name(pub u32);

        impl $name {
            pub fn index(self) -> usize {
                self.0 as usize
            }
        }
    )*};
}

ids! {
    /// Index into [`Machine::states`].
    StateId;
    /// Index into [`Machine::inputs`].
    InputId;
    /// Index into [`Machine::vars`].
    VarId;
    /// Index into [`Machine::params`].
    ParamId;
    /// Index into [`Machine::lets`].
    LetId;
}

#[derive(Clone, Debug, PartialEq)]
pub struct Machine {
    pub name: String,
    pub name_span: Span,
    pub docs: Option<String>,
    /// At least one.
    pub states: Vec<State>,
    pub start: StateId,
    pub finals: Vec<StateId>,
    pub inputs: Vec<Slot>,
    pub vars: Vec<Slot>,
    pub params: Vec<Param>,
    /// Every `let` of the transition function, in source order.
    pub lets: Vec<Let>,
    /// The body of `transition`; empty when it is missing.
    pub transition: Vec<Stmt>,
    /// The span of the `transition` declaration, or the machine name's when
    /// it is missing.
    pub transition_span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub struct State {
    pub name: String,
    /// The name in its `states` declaration.
    pub span: Span,
}

/// An input or a program variable: a named, typed value of the trace element.
#[derive(Clone, Debug, PartialEq)]
pub struct Slot {
    pub name: String,
    pub ty: Type,
    /// The name in its declaration.
    pub span: Span,
    pub decl_span: Span,
    pub docs: Option<String>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Param {
    pub name: String,
    /// The value of its initializer.
    pub value: f64,
    pub bounds: Option<ParamBounds>,
    /// The name in its declaration.
    pub span: Span,
    /// The initializer expression, which a repair rewrites.
    pub value_span: Span,
    pub decl_span: Span,
    pub docs: Option<String>,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ParamBounds {
    pub lo: f64,
    pub hi: f64,
    /// `in [LO, HI]`.
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Let {
    pub name: String,
    pub ty: Type,
    /// The name in the `let`.
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub enum Stmt {
    Let {
        id: LetId,
        value: Expr,
        span: Span,
    },
    If {
        condition: Expr,
        then: Vec<Stmt>,
        otherwise: Vec<Stmt>,
        span: Span,
    },
    Return {
        value: Expr,
        span: Span,
    },
}

#[derive(Clone, Debug, PartialEq)]
pub struct Expr {
    pub kind: ExprKind,
    pub ty: Type,
    pub span: Span,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Axis {
    X,
    Y,
}

#[derive(Clone, Debug, PartialEq)]
pub enum ExprKind {
    /// A number; `pi` is `Num(PI)`.
    Num(f64),
    Bool(bool),
    State(StateId),
    /// The keyword `state`.
    CurrentState,
    Input(InputId),
    Var(VarId),
    Param(ParamId),
    Let(LetId),
    Unary(UnaryOp, Box<Expr>),
    Binary(BinaryOp, Box<Expr>, Box<Expr>),
    Field(Box<Expr>, Axis),
    Call(Builtin, Vec<Expr>),
    /// Broken source; its error is already reported. Machines with errors are
    /// never evaluated.
    Error,
}

impl Expr {
    /// The expressions this one is made of, left to right (none for a
    /// name or a literal).
    pub fn operands(&self) -> impl Iterator<Item = &Expr> {
        let (first, second, rest): (Option<&Expr>, Option<&Expr>, &[Expr]) = match &self.kind {
            ExprKind::Unary(_, operand) | ExprKind::Field(operand, _) => (Some(operand), None, &[]),
            ExprKind::Binary(_, left, right) => (Some(left), Some(right), &[]),
            ExprKind::Call(_, args) => (None, None, args),
            ExprKind::Num(_)
            | ExprKind::Bool(_)
            | ExprKind::State(_)
            | ExprKind::CurrentState
            | ExprKind::Input(_)
            | ExprKind::Var(_)
            | ExprKind::Param(_)
            | ExprKind::Let(_)
            | ExprKind::Error => (None, None, &[]),
        };
        first.into_iter().chain(second).chain(rest)
    }
}

impl Machine {
    pub fn state_named(&self, name: &str) -> Option<StateId> {
        self.states
            .iter()
            .position(|s| s.name == name)
            .map(|i| StateId(i as u32))
    }

    pub fn param_named(&self, name: &str) -> Option<ParamId> {
        self.params
            .iter()
            .position(|p| p.name == name)
            .map(|i| ParamId(i as u32))
    }

    pub fn state(&self, id: StateId) -> &State {
        &self.states[id.index()]
    }

    pub fn param(&self, id: ParamId) -> &Param {
        &self.params[id.index()]
    }

    /// The current value of every parameter, indexed by [`ParamId`].
    pub fn param_values(&self) -> Vec<f64> {
        self.params.iter().map(|p| p.value).collect()
    }
}
