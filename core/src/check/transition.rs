//! Checking the transition function: resolving names, typing expressions,
//! and building the machine's statements.

use std::f64::consts::PI;

use super::{Checker, Global, Symbol, list, similar};
use crate::builtins::Builtin;
use crate::diagnostic::{Code, Diagnostic};
use crate::machine::{Axis, Expr, ExprKind, Let, LetId, Stmt};
use crate::span::Span;
use crate::span::TextEdit;
use crate::syntax::MAX_DEPTH;
use crate::syntax::ast::{self, BinaryOp, UnaryOp};
use crate::types::Type;

impl Checker {
    pub(super) fn transition(&mut self, block: &ast::Block) -> Vec<Stmt> {
        self.block(block).0
    }

    /// The block's statements, and whether every path through it returns.
    /// Each statement says so as it is checked, bottom up: asking again at
    /// every level would make nested `if`s quadratic.
    fn block(&mut self, block: &ast::Block) -> (Vec<Stmt>, bool) {
        let mark = self.scope_log.len();
        let mut stmts = Vec::with_capacity(block.stmts.len());
        let mut ended_by: Option<Span> = None;
        let mut warned = false;
        for stmt in &block.stmts {
            if let Some(end) = ended_by {
                if !warned && !self.has_syntax_errors {
                    let rest =
                        Span::new(stmt.span.start, block.stmts[block.stmts.len() - 1].span.end);
                    let diagnostic =
                        Diagnostic::warning(Code::UnreachableCode, rest, "unreachable code")
                            .with_span_label("this never runs")
                            .with_label(end, "every path through this returns");
                    self.diagnostics.push(diagnostic);
                }
                warned = true;
            }
            // Unreachable statements are checked all the same, so their
            // errors show too.
            let (checked, returns) = self.statement(stmt);
            if ended_by.is_none() && returns {
                ended_by = Some(stmt.span);
            }
            stmts.push(checked);
        }
        for id in self.scope_log.drain(mark..) {
            self.scope.remove(&self.lets[id.index()].name);
        }
        (stmts, ended_by.is_some())
    }

    /// The checked statement, and whether every path through it returns.
    fn statement(&mut self, stmt: &ast::Stmt) -> (Stmt, bool) {
        match &stmt.kind {
            ast::StmtKind::Let { name, value } => {
                // Expressions declare no `let`s, so the id is known before the
                // value is checked, and the definition goes before the uses
                // in the value: symbols come out in source order, which makes
                // sorting them cheap.
                let id = LetId(self.lets.len() as u32);
                self.define(name.span, Symbol::Let(id));
                let value = self.expr(value);
                // A residual substitutes the `let`s a value uses: its depth
                // is the depth with them substituted, which a chain of
                // `let`s grows past what the source shows.
                // A `let` built on one already too deep is not reported again.
                let substituted = substituted_depth(&value, &self.let_depths);
                let depth = substituted.filter(|&depth| depth <= MAX_DEPTH);
                self.let_depths.push(depth);
                if substituted.is_some() && depth.is_none() {
                    let diagnostic = Diagnostic::error(
                        Code::TooDeep,
                        value.span,
                        format!(
                            "`{}` nests deeper than {MAX_DEPTH} levels once the `let`s it uses \
                             are substituted, the most srtr analyses",
                            name.text
                        ),
                    )
                    .with_span_label("too deep with its `let`s substituted")
                    .with_note(
                        "each `let` built on another adds its depth to it; \
                         combine fewer of them into one value",
                    );
                    self.error(diagnostic);
                }
                self.lets.push(Let {
                    name: name.text.clone(),
                    ty: value.ty,
                    span: name.span,
                });
                if self.reject_keyword(name) {
                } else if let Some(global) = self.globals.get(&name.text).copied() {
                    let diagnostic = Diagnostic::error(
                        Code::ShadowedName,
                        name.span,
                        format!(
                            "`let {}` shadows {} of the same name",
                            name.text,
                            global.symbol.describe()
                        ),
                    )
                    .with_label(global.span, "declared here")
                    .with_note("a `let` may not reuse the name of a declaration: rename it");
                    self.error(diagnostic);
                } else if let Some(&earlier) = self.scope.get(&name.text) {
                    let diagnostic = Diagnostic::error(
                        Code::ShadowedName,
                        name.span,
                        format!("`{}` is already defined in this scope", name.text),
                    )
                    .with_label(self.lets[earlier.index()].span, "first defined here")
                    .with_note("`let`s are immutable and may not be shadowed: rename one of them");
                    self.error(diagnostic);
                } else {
                    self.scope.insert(name.text.clone(), id);
                    self.scope_log.push(id);
                }
                let stmt = Stmt::Let {
                    id,
                    value,
                    span: stmt.span,
                };
                (stmt, false)
            }
            ast::StmtKind::If(if_stmt) => self.if_statement(if_stmt, stmt.span),
            ast::StmtKind::Return(value) => {
                let checked = self.return_value(value);
                let stmt = Stmt::Return {
                    value: checked,
                    span: stmt.span,
                };
                (stmt, true)
            }
        }
    }

    fn if_statement(&mut self, if_stmt: &ast::IfStmt, span: Span) -> (Stmt, bool) {
        let condition = self.expr(&if_stmt.condition);
        if !condition.ty.fits(Type::Bool) {
            let diagnostic = Diagnostic::error(
                Code::TypeMismatch,
                condition.span,
                format!("expected `bool`, found `{}`", condition.ty),
            )
            .with_span_label("the condition of an `if` must be a `bool`");
            self.error(diagnostic);
        }
        let (then, then_returns) = self.block(&if_stmt.consequence);
        let (otherwise, otherwise_returns) = match &if_stmt.alternative {
            None => (Vec::new(), false),
            Some(ast::Else::Block(block)) => self.block(block),
            Some(ast::Else::If(nested, else_span)) => {
                let (nested, returns) = self.if_statement(nested, *else_span);
                (vec![nested], returns)
            }
        };
        let stmt = Stmt::If {
            condition,
            then,
            otherwise,
            span,
        };
        (stmt, then_returns && otherwise_returns)
    }

    fn return_value(&mut self, value: &ast::Expr) -> Expr {
        // A misspelt state in `return` gets the states as candidates and a fix
        // that declares it, since that is what the user most likely meant.
        if let ast::ExprKind::Name(name) = &value.kind
            && self.lookup(&name.text).is_none()
        {
            if !self.maybe_lost(&name.text) {
                let diagnostic = self.unknown_return_state(name);
                self.error(diagnostic);
            }
            return Expr {
                kind: ExprKind::Error,
                ty: Type::Error,
                span: value.span,
            };
        }
        let checked = self.expr(value);
        if let ExprKind::State(id) = checked.kind {
            self.returned[id.index()] = true;
        }
        if !checked.ty.fits(Type::State) {
            let states: Vec<&str> = self.state_names();
            let diagnostic = Diagnostic::error(
                Code::ReturnNotState,
                checked.span,
                format!("`return` needs a state, found `{}`", checked.ty),
            )
            .with_span_label(format!("this is a `{}`", checked.ty))
            .with_note(format!(
                "return one of the states {}, or `state` to stay",
                list(&states)
            ));
            self.error(diagnostic);
        }
        checked
    }

    fn state_names(&self) -> Vec<&str> {
        self.globals
            .iter()
            .filter(|(_, g)| matches!(g.symbol, Symbol::State(_)))
            .map(|(name, g)| (g.span, name.as_str()))
            .collect::<std::collections::BTreeMap<_, _>>()
            .into_values()
            .collect()
    }

    fn unknown_return_state(&self, name: &ast::Ident) -> Diagnostic {
        let states = self.state_names();
        let mut diagnostic = Diagnostic::error(
            Code::UnknownName,
            name.span,
            format!("unknown state `{}`", name.text),
        )
        .with_span_label("no state of this name is declared");
        if let Some(similar) = similar(&name.text, states.iter().copied()) {
            diagnostic = diagnostic
                .with_note(format!("a state with a similar name exists: `{similar}`"))
                .with_fix(
                    format!("replace with `{similar}`"),
                    vec![TextEdit {
                        span: name.span,
                        new_text: similar.to_owned(),
                    }],
                );
        } else {
            diagnostic = diagnostic.with_note(format!("the states are {}", list(&states)));
            if let Some(decl) = self.first_states_decl {
                // `states A, B;` ends with `;`: insert before it.
                let at = Span::empty(decl.end.saturating_sub(1));
                diagnostic = diagnostic.with_fix(
                    format!("declare state `{}`", name.text),
                    vec![TextEdit {
                        span: at,
                        new_text: format!(", {}", name.text),
                    }],
                );
            }
        }
        diagnostic
    }

    fn lookup(&self, name: &str) -> Option<Symbol> {
        if let Some(&id) = self.scope.get(name) {
            return Some(Symbol::Let(id));
        }
        self.globals.get(name).map(|g| g.symbol)
    }

    fn symbol_type(&self, symbol: Symbol) -> Type {
        match symbol {
            Symbol::State(_) => Type::State,
            Symbol::Input(id) => self.inputs[id.index()].ty,
            Symbol::Var(id) => self.vars[id.index()].ty,
            Symbol::Param(_) => Type::Num,
            Symbol::Let(id) => self.lets[id.index()].ty,
            Symbol::Machine | Symbol::Builtin(_) => Type::Error,
        }
    }

    fn expr(&mut self, expr: &ast::Expr) -> Expr {
        let span = expr.span;
        let error = Expr {
            kind: ExprKind::Error,
            ty: Type::Error,
            span,
        };
        match &expr.kind {
            ast::ExprKind::Number(value) => Expr {
                kind: ExprKind::Num(*value),
                ty: Type::Num,
                span,
            },
            ast::ExprKind::Pi => Expr {
                kind: ExprKind::Num(PI),
                ty: Type::Num,
                span,
            },
            ast::ExprKind::Bool(value) => Expr {
                kind: ExprKind::Bool(*value),
                ty: Type::Bool,
                span,
            },
            ast::ExprKind::CurrentState => Expr {
                kind: ExprKind::CurrentState,
                ty: Type::State,
                span,
            },
            ast::ExprKind::Paren(inner) => {
                let inner = self.expr(inner);
                Expr { span, ..inner }
            }
            ast::ExprKind::Error => error,
            ast::ExprKind::Name(name) => self.name(name).unwrap_or(error),
            ast::ExprKind::Unary { op, operand } => self.unary(*op, operand, span),
            ast::ExprKind::Binary {
                op,
                op_span,
                left,
                right,
            } => self.binary(*op, *op_span, left, right, span),
            ast::ExprKind::Field { value, field } => self.field(value, field, span),
            ast::ExprKind::Call { function, args } => self.call(function, args, span),
        }
    }

    fn name(&mut self, name: &ast::Ident) -> Option<Expr> {
        let Some(symbol) = self.lookup(&name.text) else {
            if !self.maybe_lost(&name.text) {
                let diagnostic = self.unknown_name(name);
                self.error(diagnostic);
            }
            return None;
        };
        self.reference(name.span, symbol);
        let kind = match symbol {
            Symbol::State(id) => ExprKind::State(id),
            Symbol::Input(id) => ExprKind::Input(id),
            Symbol::Var(id) => ExprKind::Var(id),
            Symbol::Param(id) => ExprKind::Param(id),
            Symbol::Let(id) => ExprKind::Let(id),
            Symbol::Machine | Symbol::Builtin(_) => return None,
        };
        Some(Expr {
            kind,
            ty: self.symbol_type(symbol),
            span: name.span,
        })
    }

    fn unknown_name(&self, name: &ast::Ident) -> Diagnostic {
        let mut diagnostic = Diagnostic::error(
            Code::UnknownName,
            name.span,
            format!("unknown name `{}`", name.text),
        )
        .with_span_label("not declared, and no `let` of this name is in scope");
        if Builtin::from_name(&name.text).is_some() {
            return diagnostic.with_note(format!(
                "`{0}` is a built-in function: call it, as in `{0}(x)`",
                name.text
            ));
        }
        let candidates = self
            .scope
            .keys()
            .chain(self.globals.keys())
            .map(String::as_str)
            .chain(std::iter::once("state"));
        if let Some(similar) = similar(&name.text, candidates) {
            diagnostic = diagnostic
                .with_note(format!(
                    "a name with a similar spelling is in scope: `{similar}`"
                ))
                .with_fix(
                    format!("replace with `{similar}`"),
                    vec![TextEdit {
                        span: name.span,
                        new_text: similar.to_owned(),
                    }],
                );
        }
        diagnostic
    }

    fn unary(&mut self, op: UnaryOp, operand: &ast::Expr, span: Span) -> Expr {
        let operand = self.expr(operand);
        let ty = match (op, operand.ty) {
            (_, Type::Error) => Type::Error,
            (UnaryOp::Neg, Type::Num) => Type::Num,
            (UnaryOp::Neg, Type::Vec2) => Type::Vec2,
            (UnaryOp::Not, Type::Bool) => Type::Bool,
            (UnaryOp::Neg, found) => {
                let mut diagnostic = Diagnostic::error(
                    Code::TypeMismatch,
                    span,
                    format!("cannot negate a `{found}`"),
                )
                .with_label(operand.span, format!("this is a `{found}`"))
                .with_note("unary `-` applies to `num` and `vec2`");
                if found == Type::Bool {
                    diagnostic = diagnostic.with_note("use `!` to negate a `bool`");
                }
                self.error(diagnostic);
                Type::Error
            }
            (UnaryOp::Not, found) => {
                let diagnostic = Diagnostic::error(
                    Code::TypeMismatch,
                    span,
                    format!("cannot apply `!` to a `{found}`"),
                )
                .with_label(operand.span, format!("this is a `{found}`"))
                .with_note("`!` applies to `bool`");
                self.error(diagnostic);
                Type::Error
            }
        };
        Expr {
            kind: ExprKind::Unary(op, Box::new(operand)),
            ty,
            span,
        }
    }

    fn binary(
        &mut self,
        op: BinaryOp,
        op_span: Span,
        left: &ast::Expr,
        right: &ast::Expr,
        span: Span,
    ) -> Expr {
        if op.is_comparison() {
            let chained = [left, right].into_iter().find(
                |side| matches!(&side.kind, ast::ExprKind::Binary { op, .. } if op.is_comparison()),
            );
            if chained.is_some() {
                let diagnostic = Diagnostic::error(
                    Code::ChainedComparison,
                    span,
                    "comparison operators cannot be chained",
                )
                .with_label(op_span, "second comparison")
                .with_note("join two comparisons with `&&`: `a < b && b < c`");
                self.error(diagnostic);
                let left = self.expr(left);
                let right = self.expr(right);
                return Expr {
                    kind: ExprKind::Binary(op, Box::new(left), Box::new(right)),
                    ty: Type::Error,
                    span,
                };
            }
        }
        let left = self.expr(left);
        let right = self.expr(right);
        let ty = self.binary_type(op, op_span, &left, &right, span);
        Expr {
            kind: ExprKind::Binary(op, Box::new(left), Box::new(right)),
            ty,
            span,
        }
    }

    fn binary_type(
        &mut self,
        op: BinaryOp,
        op_span: Span,
        left: &Expr,
        right: &Expr,
        span: Span,
    ) -> Type {
        use Type::*;
        let (l, r) = (left.ty, right.ty);
        match op {
            BinaryOp::And | BinaryOp::Or => {
                for side in [left, right] {
                    if !side.ty.fits(Bool) {
                        let diagnostic = Diagnostic::error(
                            Code::TypeMismatch,
                            side.span,
                            format!("expected `bool`, found `{}`", side.ty),
                        )
                        .with_span_label(format!("operand of `{}`", op.as_str()))
                        .with_label(op_span, format!("`{}` joins two `bool`s", op.as_str()));
                        self.error(diagnostic);
                    }
                }
                Bool
            }
            BinaryOp::Eq | BinaryOp::Ne => {
                if l == Error || r == Error {
                    return Bool;
                }
                if l != r {
                    let diagnostic = Diagnostic::error(
                        Code::TypeMismatch,
                        span,
                        format!("cannot compare a `{l}` with a `{r}`"),
                    )
                    .with_label(left.span, format!("this is a `{l}`"))
                    .with_label(right.span, format!("this is a `{r}`"));
                    self.error(diagnostic);
                } else if l == Vec2 {
                    let diagnostic = Diagnostic::error(
                        Code::TypeMismatch,
                        op_span,
                        format!("`{}` does not compare `vec2`s", op.as_str()),
                    )
                    .with_note("`==` and `!=` compare `num`s, `bool`s and states; compare the fields, as in `a.x == b.x`");
                    self.error(diagnostic);
                }
                Bool
            }
            BinaryOp::Lt | BinaryOp::Le | BinaryOp::Gt | BinaryOp::Ge => {
                for side in [left, right] {
                    if !side.ty.fits(Num) {
                        let diagnostic = Diagnostic::error(
                            Code::TypeMismatch,
                            side.span,
                            format!("expected `num`, found `{}`", side.ty),
                        )
                        .with_span_label(format!("operand of `{}`", op.as_str()))
                        .with_note("ordering comparisons apply to `num` only");
                        self.error(diagnostic);
                    }
                }
                Bool
            }
            BinaryOp::Add | BinaryOp::Sub | BinaryOp::Mul | BinaryOp::Div => {
                let result = match (op, l, r) {
                    (_, Error, _) | (_, _, Error) => Some(Error),
                    (_, Num, Num) => Some(Num),
                    (BinaryOp::Add | BinaryOp::Sub, Vec2, Vec2) => Some(Vec2),
                    (BinaryOp::Mul, Num, Vec2) | (BinaryOp::Mul, Vec2, Num) => Some(Vec2),
                    (BinaryOp::Div, Vec2, Num) => Some(Vec2),
                    _ => None,
                };
                if let Some(result) = result {
                    return result;
                }
                let verb = match op {
                    BinaryOp::Add => format!("cannot add a `{l}` and a `{r}`"),
                    BinaryOp::Sub => format!("cannot subtract a `{r}` from a `{l}`"),
                    BinaryOp::Mul => format!("cannot multiply a `{l}` by a `{r}`"),
                    _ => format!("cannot divide a `{l}` by a `{r}`"),
                };
                let note = match op {
                    BinaryOp::Add | BinaryOp::Sub => "`+` and `-` take two `num`s or two `vec2`s",
                    BinaryOp::Mul if l == Vec2 && r == Vec2 => {
                        "`*` scales a `vec2` by a `num`; for two vectors use `dot(a, b)` or `cross(a, b)`"
                    }
                    BinaryOp::Mul => "`*` takes two `num`s, or a `num` and a `vec2`",
                    _ => "`/` divides a `num` or a `vec2` by a `num`",
                };
                let diagnostic = Diagnostic::error(Code::TypeMismatch, span, verb)
                    .with_label(left.span, format!("this is a `{l}`"))
                    .with_label(right.span, format!("this is a `{r}`"))
                    .with_note(note);
                self.error(diagnostic);
                Error
            }
        }
    }

    fn field(&mut self, value: &ast::Expr, field: &ast::Ident, span: Span) -> Expr {
        let value = self.expr(value);
        let axis = match field.text.as_str() {
            "x" => Some(Axis::X),
            "y" => Some(Axis::Y),
            _ => None,
        };
        match (value.ty, axis) {
            (Type::Vec2, Some(axis)) => Expr {
                kind: ExprKind::Field(Box::new(value), axis),
                ty: Type::Num,
                span,
            },
            (Type::Error, _) => Expr {
                kind: ExprKind::Error,
                ty: Type::Error,
                span,
            },
            (Type::Vec2, None) => {
                let diagnostic = Diagnostic::error(
                    Code::UnknownField,
                    field.span,
                    format!("no field `{}` on a `vec2`", field.text),
                )
                .with_note("a `vec2` has the fields `x` and `y`");
                self.error(diagnostic);
                Expr {
                    kind: ExprKind::Error,
                    ty: Type::Error,
                    span,
                }
            }
            (found, _) => {
                let diagnostic = Diagnostic::error(
                    Code::UnknownField,
                    field.span,
                    format!("a `{found}` has no field `{}`", field.text),
                )
                .with_label(value.span, format!("this is a `{found}`"))
                .with_note("only `vec2` values have fields (`x` and `y`)");
                self.error(diagnostic);
                Expr {
                    kind: ExprKind::Error,
                    ty: Type::Error,
                    span,
                }
            }
        }
    }

    fn call(&mut self, function: &ast::Ident, args: &[ast::Expr], span: Span) -> Expr {
        let builtin = Builtin::from_name(&function.text);
        if let Some(builtin) = builtin {
            // Before the arguments' symbols, in source order (see `let`).
            self.occurrences.push(super::Occurrence {
                span: function.span,
                symbol: Symbol::Builtin(builtin),
                is_definition: false,
            });
        }
        let args: Vec<Expr> = args.iter().map(|arg| self.expr(arg)).collect();
        let Some(builtin) = builtin else {
            let diagnostic = self.unknown_function(function);
            self.error(diagnostic);
            return Expr {
                kind: ExprKind::Error,
                ty: Type::Error,
                span,
            };
        };
        let params = builtin.params();
        if params.len() != args.len() {
            let plural = if params.len() == 1 { "" } else { "s" };
            let were = if args.len() == 1 { "was" } else { "were" };
            let diagnostic = Diagnostic::error(
                Code::WrongArgumentCount,
                span,
                format!(
                    "`{}` takes {} argument{plural} but {} {were} given",
                    builtin.name(),
                    params.len(),
                    args.len()
                ),
            )
            .with_label(function.span, format!("`{}`", builtin.signature()));
            self.error(diagnostic);
        } else {
            for (i, (arg, &expected)) in args.iter().zip(params).enumerate() {
                if !arg.ty.fits(expected) {
                    let diagnostic = Diagnostic::error(
                        Code::TypeMismatch,
                        arg.span,
                        format!("expected `{expected}`, found `{}`", arg.ty),
                    )
                    .with_span_label(format!("argument {} of `{}`", i + 1, builtin.name()))
                    .with_label(function.span, format!("`{}`", builtin.signature()));
                    self.error(diagnostic);
                }
            }
        }
        Expr {
            kind: ExprKind::Call(builtin, args),
            ty: builtin.returns(),
            span,
        }
    }

    fn unknown_function(&self, function: &ast::Ident) -> Diagnostic {
        if let Some(symbol) = self.lookup(&function.text) {
            let declared = match symbol {
                Symbol::Let(id) => Some(self.lets[id.index()].span),
                _ => self.globals.get(&function.text).map(|g: &Global| g.span),
            };
            let mut diagnostic = Diagnostic::error(
                Code::UnknownFunction,
                function.span,
                format!(
                    "`{}` is {}, not a function",
                    function.text,
                    symbol.describe()
                ),
            );
            if let Some(declared) = declared {
                diagnostic = diagnostic.with_label(declared, "declared here");
            }
            return diagnostic;
        }
        let mut diagnostic = Diagnostic::error(
            Code::UnknownFunction,
            function.span,
            format!("unknown function `{}`", function.text),
        )
        .with_span_label("not a built-in function");
        if let Some(similar) = similar(&function.text, Builtin::ALL.iter().map(|b| b.name())) {
            diagnostic = diagnostic
                .with_note(format!(
                    "a built-in with a similar name exists: `{similar}`"
                ))
                .with_fix(
                    format!("replace with `{similar}`"),
                    vec![TextEdit {
                        span: function.span,
                        new_text: similar.to_owned(),
                    }],
                );
        } else {
            let names: Vec<&str> = Builtin::ALL.iter().map(|b| b.name()).collect();
            diagnostic =
                diagnostic.with_note(format!("the built-in functions are {}", list(&names)));
        }
        diagnostic
    }
}

/// Whether every path through `stmt` ends in a `return`.
/// The depth of `expr` with every `let` it reads replaced by its value, each
/// of whose depth is in `lets` (`None`: too deep, and reported); `None` when
/// it reads such a `let`. The recursion is as deep as the source expression,
/// which lowering keeps within [`MAX_DEPTH`].
fn substituted_depth(expr: &Expr, lets: &[Option<usize>]) -> Option<usize> {
    if let ExprKind::Let(id) = expr.kind {
        return lets.get(id.index()).copied().unwrap_or(Some(1));
    }
    let mut deepest = 0;
    for operand in expr.operands() {
        deepest = deepest.max(substituted_depth(operand, lets)?);
    }
    Some(deepest + 1)
}
