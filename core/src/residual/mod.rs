//! Residual transition functions (SPEC §3): the transition function partially
//! evaluated at one trace element.
//!
//! Everything the element fixes — inputs, vars, the current state — and every
//! unrepairable parameter is known; only the repairable parameters stay
//! symbolic. Known conditions are decided and their dead branches dropped,
//! `let`s of known values disappear, and constants are folded with exactly
//! the arithmetic of [`crate::eval`], so a residual evaluated at the current
//! parameters returns what the machine returns.
//!
//! Short-circuit semantics are kept: the right operand of `&&`/`||` is only
//! evaluated when the left one does not decide, and a run-time error in a
//! part that a symbolic condition guards becomes a [`Sym::Fail`] or
//! [`RStmt::Fail`] node (the path fails for those parameter values) instead of
//! failing the whole residual.

mod print;

use std::sync::Arc;

use nalgebra::Vector2;

use crate::builtins::{Builtin, FunctionClass};
use crate::eval::{self, Env, EvalError, Value};
use crate::machine::{Axis, Expr, ExprKind, Machine, ParamId, StateId, Stmt};
use crate::span::Span;
use crate::syntax::ast::{BinaryOp, UnaryOp};

pub use print::{PrintedResidual, expression};

/// A symbolic expression over the repairable parameters: a number or a
/// boolean that depends on them. Shared, so `let`s used twice cost nothing.
#[derive(Clone, Debug, PartialEq)]
pub enum Sym {
    Num(f64),
    Bool(bool),
    Param(ParamId),
    Neg(Arc<Sym>),
    Not(Arc<Sym>),
    /// Arithmetic, comparisons, `==`/`!=`, `&&`, `||`.
    Binary(BinaryOp, Arc<Sym>, Arc<Sym>),
    /// Only the piecewise-linear built-ins: everything else is transcendental
    /// or polynomial and is folded or expanded before it gets here.
    Call(Builtin, Vec<Arc<Sym>>),
    /// A run-time error under a symbolic guard: evaluating this fails.
    Fail(EvalError),
}

/// A statement of the residual.
#[derive(Clone, Debug, PartialEq)]
pub enum RStmt {
    If {
        condition: Arc<Sym>,
        then: Vec<RStmt>,
        otherwise: Vec<RStmt>,
    },
    Return(StateId),
    /// A run-time error under a symbolic guard.
    Fail(EvalError),
}

/// The residual of the transition function at one trace element.
#[derive(Clone, Debug, PartialEq)]
pub struct Residual {
    /// The current state of the element.
    pub state: StateId,
    /// Always ends in a return or a failure on every path.
    pub body: Vec<RStmt>,
}

impl Residual {
    /// The parameters left symbolic in it, in id order.
    pub fn params(&self) -> Vec<ParamId> {
        let mut out = Vec::new();
        fn sym(s: &Sym, out: &mut Vec<ParamId>) {
            match s {
                Sym::Param(id) => out.push(*id),
                Sym::Neg(a) | Sym::Not(a) => sym(a, out),
                Sym::Binary(_, a, b) => {
                    sym(a, out);
                    sym(b, out);
                }
                Sym::Call(_, args) => args.iter().for_each(|a| sym(a, out)),
                Sym::Num(_) | Sym::Bool(_) | Sym::Fail(_) => {}
            }
        }
        fn block(stmts: &[RStmt], out: &mut Vec<ParamId>) {
            for stmt in stmts {
                if let RStmt::If {
                    condition,
                    then,
                    otherwise,
                } = stmt
                {
                    sym(condition, out);
                    block(then, out);
                    block(otherwise, out);
                }
            }
        }
        block(&self.body, &mut out);
        out.sort();
        out.dedup();
        out
    }

    /// Every state some path of the residual returns, in id order.
    pub fn returnable_states(&self) -> Vec<StateId> {
        let mut out = Vec::new();
        fn block(stmts: &[RStmt], out: &mut Vec<StateId>) {
            for stmt in stmts {
                match stmt {
                    RStmt::If {
                        then, otherwise, ..
                    } => {
                        block(then, out);
                        block(otherwise, out);
                    }
                    RStmt::Return(state) => out.push(*state),
                    RStmt::Fail(_) => {}
                }
            }
        }
        block(&self.body, &mut out);
        out.sort();
        out.dedup();
        out
    }

    /// The state it returns when nothing is symbolic, i.e. the residual is a
    /// plain `return`.
    pub fn concrete(&self) -> Option<StateId> {
        match self.body.as_slice() {
            [RStmt::Return(state)] => Some(*state),
            _ => None,
        }
    }

    /// The residual as RSM text.
    pub fn print<'a>(&'a self, machine: &'a Machine) -> PrintedResidual<'a> {
        PrintedResidual::new(self, machine)
    }
}

/// The residual of `machine` at `env`, with the parameters for which
/// `symbolic(id)` holds left symbolic and the others at `params`.
///
/// Fails with the concrete evaluator's error when the element makes the
/// transition function fail no matter what the symbolic parameters are.
pub fn residual(
    machine: &Machine,
    params: &[f64],
    symbolic: &dyn Fn(ParamId) -> bool,
    env: &Env,
) -> Result<Residual, EvalError> {
    if params.len() != machine.params.len() {
        return Err(EvalError {
            kind: eval::EvalErrorKind::WrongParamCount {
                expected: machine.params.len(),
                found: params.len(),
            },
            span: machine.name_span,
        });
    }
    let symbolic: Vec<bool> = (0..params.len())
        .map(|i| symbolic(ParamId(i as u32)))
        .collect();
    let mut peval = Peval {
        params,
        symbolic: &symbolic,
        env,
        lets: vec![None; machine.lets.len()],
    };
    let mut body = Vec::new();
    let returns = peval.block(&machine.transition, &mut body)?;
    if !returns {
        body.push(RStmt::Return(env.state));
    }
    Ok(Residual {
        state: env.state,
        body,
    })
}

/// A partially evaluated value.
#[derive(Clone, Debug, PartialEq)]
enum PVal {
    Known(Value),
    /// A symbolic `num`.
    Num(Arc<Sym>),
    /// A symbolic `bool`.
    Bool(Arc<Sym>),
    /// A `vec2` with at least one symbolic component.
    Vec2(Arc<Sym>, Arc<Sym>),
}

struct Peval<'a> {
    params: &'a [f64],
    symbolic: &'a [bool],
    env: &'a Env,
    lets: Vec<Option<PVal>>,
}

impl Peval<'_> {
    /// Appends the residual of `stmts` to `out`; whether it returns (or
    /// fails) on every path.
    fn block(&mut self, stmts: &[Stmt], out: &mut Vec<RStmt>) -> Result<bool, EvalError> {
        for stmt in stmts {
            match stmt {
                Stmt::Let { id, value, .. } => {
                    let value = self.expr(value)?;
                    self.lets[id.index()] = Some(value);
                }
                Stmt::If {
                    condition,
                    then,
                    otherwise,
                    ..
                } => match self.expr(condition)? {
                    PVal::Known(Value::Bool(b)) => {
                        if self.block(if b { then } else { otherwise }, out)? {
                            return Ok(true);
                        }
                    }
                    PVal::Bool(condition) => {
                        let mut then_out = Vec::new();
                        let then_returns = self.guarded_block(then, &mut then_out);
                        let mut else_out = Vec::new();
                        let else_returns = self.guarded_block(otherwise, &mut else_out);
                        out.push(RStmt::If {
                            condition,
                            then: then_out,
                            otherwise: else_out,
                        });
                        if then_returns && else_returns {
                            return Ok(true);
                        }
                    }
                    _ => return Err(eval::not_runnable(condition.span)),
                },
                Stmt::Return { value, .. } => match self.expr(value)? {
                    PVal::Known(Value::State(state)) => {
                        out.push(RStmt::Return(state));
                        return Ok(true);
                    }
                    _ => return Err(eval::not_runnable(value.span)),
                },
            }
        }
        Ok(false)
    }

    /// A block under a symbolic condition: a run-time error ends the path
    /// instead of the residual.
    fn guarded_block(&mut self, stmts: &[Stmt], out: &mut Vec<RStmt>) -> bool {
        match self.block(stmts, out) {
            Ok(returns) => returns,
            Err(error) => {
                out.push(RStmt::Fail(error));
                true
            }
        }
    }

    fn expr(&mut self, expr: &Expr) -> Result<PVal, EvalError> {
        let span = expr.span;
        Ok(match &expr.kind {
            ExprKind::Num(x) => PVal::Known(Value::Num(*x)),
            ExprKind::Bool(b) => PVal::Known(Value::Bool(*b)),
            ExprKind::State(id) => PVal::Known(Value::State(*id)),
            ExprKind::CurrentState => PVal::Known(Value::State(self.env.state)),
            ExprKind::Input(id) => PVal::Known(self.env.inputs[id.index()]),
            ExprKind::Var(id) => PVal::Known(self.env.vars[id.index()]),
            ExprKind::Param(id) => {
                if self.symbolic[id.index()] {
                    PVal::Num(Arc::new(Sym::Param(*id)))
                } else {
                    PVal::Known(Value::Num(self.params[id.index()]))
                }
            }
            ExprKind::Let(id) => self.lets[id.index()]
                .clone()
                .ok_or_else(|| eval::not_runnable(span))?,
            ExprKind::Unary(op, operand) => {
                let value = self.expr(operand)?;
                self.unary(*op, value, span)?
            }
            ExprKind::Binary(BinaryOp::And, left, right) => self.logic(true, left, right, span)?,
            ExprKind::Binary(BinaryOp::Or, left, right) => self.logic(false, left, right, span)?,
            ExprKind::Binary(op, left, right) => {
                let (a, b) = (self.expr(left)?, self.expr(right)?);
                self.binary(*op, a, b, span, right.span)?
            }
            ExprKind::Field(value, axis) => match self.expr(value)? {
                PVal::Known(Value::Vec2(v)) => PVal::Known(Value::Num(match axis {
                    Axis::X => v.x,
                    Axis::Y => v.y,
                })),
                PVal::Vec2(x, y) => num(match axis {
                    Axis::X => x,
                    Axis::Y => y,
                }),
                _ => return Err(eval::not_runnable(span)),
            },
            ExprKind::Call(builtin, args) => {
                let mut values = Vec::with_capacity(args.len());
                for arg in args {
                    values.push(self.expr(arg)?);
                }
                self.call(*builtin, values, span)?
            }
            ExprKind::Error => return Err(eval::not_runnable(span)),
        })
    }

    fn unary(&self, op: UnaryOp, value: PVal, span: Span) -> Result<PVal, EvalError> {
        Ok(match (op, value) {
            (UnaryOp::Not, PVal::Known(Value::Bool(b))) => PVal::Known(Value::Bool(!b)),
            (UnaryOp::Not, PVal::Bool(s)) => PVal::Bool(Arc::new(Sym::Not(s))),
            (UnaryOp::Neg, PVal::Known(Value::Num(x))) => PVal::Known(Value::Num(-x)),
            (UnaryOp::Neg, PVal::Known(Value::Vec2(v))) => PVal::Known(Value::Vec2(-v)),
            (UnaryOp::Neg, PVal::Num(s)) => num(neg(s)),
            (UnaryOp::Neg, PVal::Vec2(x, y)) => vec2(neg(x), neg(y)),
            _ => return Err(eval::not_runnable(span)),
        })
    }

    /// `&&` (`and`) or `||`, short-circuiting as the evaluator does.
    fn logic(
        &mut self,
        and: bool,
        left: &Expr,
        right: &Expr,
        span: Span,
    ) -> Result<PVal, EvalError> {
        let op = if and { BinaryOp::And } else { BinaryOp::Or };
        match self.expr(left)? {
            // `false && _` and `true || _` decide without the right operand.
            PVal::Known(Value::Bool(b)) if b != and => Ok(PVal::Known(Value::Bool(b))),
            PVal::Known(Value::Bool(_)) => match self.expr(right)? {
                value @ (PVal::Known(Value::Bool(_)) | PVal::Bool(_)) => Ok(value),
                _ => Err(eval::not_runnable(right.span)),
            },
            PVal::Bool(l) => {
                // The right operand runs only for some parameter values, so
                // its failure is a failing path, not a failing residual.
                let r = match self.expr(right) {
                    Ok(PVal::Known(Value::Bool(b))) => {
                        // `l && true` is `l`; `l && false` is `false`.
                        return Ok(if b == and {
                            PVal::Bool(l)
                        } else {
                            PVal::Known(Value::Bool(b))
                        });
                    }
                    Ok(PVal::Bool(r)) => r,
                    Ok(_) => return Err(eval::not_runnable(right.span)),
                    Err(error) => Arc::new(Sym::Fail(error)),
                };
                Ok(PVal::Bool(Arc::new(Sym::Binary(op, l, r))))
            }
            _ => Err(eval::not_runnable(span)),
        }
    }

    fn binary(
        &self,
        op: BinaryOp,
        a: PVal,
        b: PVal,
        span: Span,
        right_span: Span,
    ) -> Result<PVal, EvalError> {
        use BinaryOp::*;
        if let (PVal::Known(a), PVal::Known(b)) = (&a, &b) {
            return eval::binary_values(op, *a, *b, span, right_span)
                .and_then(|v| eval::check_number(v, span))
                .map(PVal::Known);
        }
        let sym = |op, l, r| Arc::new(Sym::Binary(op, l, r));
        Ok(match op {
            Eq | Ne => match (a, b) {
                (
                    a @ (PVal::Num(_) | PVal::Known(Value::Num(_))),
                    b @ (PVal::Num(_) | PVal::Known(Value::Num(_))),
                )
                | (
                    a @ (PVal::Bool(_) | PVal::Known(Value::Bool(_))),
                    b @ (PVal::Bool(_) | PVal::Known(Value::Bool(_))),
                ) => PVal::Bool(sym(op, to_sym(a), to_sym(b))),
                _ => return Err(eval::not_runnable(span)),
            },
            Lt | Le | Gt | Ge => match (a, b) {
                (
                    a @ (PVal::Num(_) | PVal::Known(Value::Num(_))),
                    b @ (PVal::Num(_) | PVal::Known(Value::Num(_))),
                ) => PVal::Bool(sym(op, to_sym(a), to_sym(b))),
                _ => return Err(eval::not_runnable(span)),
            },
            Add | Sub => match (a, b) {
                (
                    a @ (PVal::Num(_) | PVal::Known(Value::Num(_))),
                    b @ (PVal::Num(_) | PVal::Known(Value::Num(_))),
                ) => num(arith(op, to_sym(a), to_sym(b))),
                (a, b) => match (components(a), components(b)) {
                    (Some((ax, ay)), Some((bx, by))) => vec2(arith(op, ax, bx), arith(op, ay, by)),
                    _ => return Err(eval::not_runnable(span)),
                },
            },
            Mul => match (a, b) {
                (
                    a @ (PVal::Num(_) | PVal::Known(Value::Num(_))),
                    b @ (PVal::Num(_) | PVal::Known(Value::Num(_))),
                ) => num(arith(Mul, to_sym(a), to_sym(b))),
                (k @ (PVal::Num(_) | PVal::Known(Value::Num(_))), v) => match components(v) {
                    Some((x, y)) => {
                        let k = to_sym(k);
                        vec2(arith(Mul, x, k.clone()), arith(Mul, y, k))
                    }
                    None => return Err(eval::not_runnable(span)),
                },
                (v, k @ (PVal::Num(_) | PVal::Known(Value::Num(_)))) => match components(v) {
                    Some((x, y)) => {
                        let k = to_sym(k);
                        vec2(arith(Mul, x, k.clone()), arith(Mul, y, k))
                    }
                    None => return Err(eval::not_runnable(span)),
                },
                _ => return Err(eval::not_runnable(span)),
            },
            Div => {
                if let PVal::Known(Value::Num(d)) = b
                    && d == 0.0
                {
                    return Err(EvalError {
                        kind: eval::EvalErrorKind::DivisionByZero,
                        span: right_span,
                    });
                }
                match (a, b) {
                    (
                        a @ (PVal::Num(_) | PVal::Known(Value::Num(_))),
                        b @ (PVal::Num(_) | PVal::Known(Value::Num(_))),
                    ) => num(arith(Div, to_sym(a), to_sym(b))),
                    (v, k @ (PVal::Num(_) | PVal::Known(Value::Num(_)))) => match components(v) {
                        Some((x, y)) => {
                            let k = to_sym(k);
                            vec2(arith(Div, x, k.clone()), arith(Div, y, k))
                        }
                        None => return Err(eval::not_runnable(span)),
                    },
                    _ => return Err(eval::not_runnable(span)),
                }
            }
            And | Or => unreachable!("`&&` and `||` are handled by `logic`"),
        })
    }

    fn call(&self, builtin: Builtin, args: Vec<PVal>, span: Span) -> Result<PVal, EvalError> {
        if args.iter().all(|a| matches!(a, PVal::Known(_))) {
            let values: Vec<Value> = args
                .into_iter()
                .filter_map(|a| match a {
                    PVal::Known(v) => Some(v),
                    _ => None,
                })
                .collect();
            return eval::apply_builtin(builtin, &values, span).map(PVal::Known);
        }
        let mut args = args.into_iter();
        let mut next = || args.next().ok_or_else(|| eval::not_runnable(span));
        Ok(match builtin {
            Builtin::Vec2 => {
                let (x, y) = (next()?, next()?);
                vec2(to_sym(x), to_sym(y))
            }
            Builtin::Dot | Builtin::Cross => {
                let (a, b) = (next()?, next()?);
                let ((ax, ay), (bx, by)) = match (components(a), components(b)) {
                    (Some(a), Some(b)) => (a, b),
                    _ => return Err(eval::not_runnable(span)),
                };
                if builtin == Builtin::Dot {
                    num(arith(
                        BinaryOp::Add,
                        arith(BinaryOp::Mul, ax, bx),
                        arith(BinaryOp::Mul, ay, by),
                    ))
                } else {
                    num(arith(
                        BinaryOp::Sub,
                        arith(BinaryOp::Mul, ax, by),
                        arith(BinaryOp::Mul, ay, bx),
                    ))
                }
            }
            _ if builtin.class() == FunctionClass::PiecewiseLinear => {
                let args: Vec<Arc<Sym>> = std::iter::from_fn(|| next().ok()).map(to_sym).collect();
                num(Arc::new(Sym::Call(builtin, args)))
            }
            // A transcendental function of a symbolic parameter: the
            // repairability analysis makes such parameters concrete, so only
            // a caller that ignores it gets here.
            _ => return Err(eval::not_runnable(span)),
        })
    }
}

fn num(sym: Arc<Sym>) -> PVal {
    match *sym {
        Sym::Num(x) => PVal::Known(Value::Num(x)),
        _ => PVal::Num(sym),
    }
}

fn neg(s: Arc<Sym>) -> Arc<Sym> {
    match *s {
        Sym::Num(x) => Arc::new(Sym::Num(-x)),
        _ => Arc::new(Sym::Neg(s)),
    }
}

/// `a op b` for arithmetic on symbolic numbers, with the identities that
/// hold exactly in f64 for finite values (`x + 0`, `x * 1`, `x / 1`).
fn arith(op: BinaryOp, a: Arc<Sym>, b: Arc<Sym>) -> Arc<Sym> {
    use BinaryOp::*;
    match (op, &*a, &*b) {
        (Add | Sub | Mul | Div, Sym::Num(x), Sym::Num(y)) => {
            if let Some(Ok(Value::Num(z))) = eval::arithmetic(op, Value::Num(*x), Value::Num(*y))
                && !z.is_nan()
            {
                return Arc::new(Sym::Num(z));
            }
        }
        (Add, Sym::Num(z), _) if *z == 0.0 => return b,
        (Add | Sub, _, Sym::Num(z)) if *z == 0.0 => return a,
        (Mul, Sym::Num(one), _) if *one == 1.0 => return b,
        (Mul | Div, _, Sym::Num(one)) if *one == 1.0 => return a,
        (Mul, Sym::Num(z), _) | (Mul, _, Sym::Num(z)) if *z == 0.0 => {
            return Arc::new(Sym::Num(0.0));
        }
        _ => {}
    }
    Arc::new(Sym::Binary(op, a, b))
}

fn to_sym(value: PVal) -> Arc<Sym> {
    match value {
        PVal::Known(Value::Num(x)) => Arc::new(Sym::Num(x)),
        PVal::Known(Value::Bool(b)) => Arc::new(Sym::Bool(b)),
        PVal::Num(s) | PVal::Bool(s) => s,
        // Vectors and states never reach a scalar position in a checked
        // machine; keep something printable rather than panic.
        PVal::Known(Value::Vec2(_) | Value::State(_)) | PVal::Vec2(..) => {
            Arc::new(Sym::Num(f64::NAN))
        }
    }
}

/// A `vec2` from components, known when both are.
fn vec2(x: Arc<Sym>, y: Arc<Sym>) -> PVal {
    match (&*x, &*y) {
        (Sym::Num(a), Sym::Num(b)) => PVal::Known(Value::Vec2(Vector2::new(*a, *b))),
        _ => PVal::Vec2(x, y),
    }
}

fn components(value: PVal) -> Option<(Arc<Sym>, Arc<Sym>)> {
    match value {
        PVal::Vec2(x, y) => Some((x, y)),
        PVal::Known(Value::Vec2(v)) => Some(split(v)),
        _ => None,
    }
}

fn split(v: Vector2<f64>) -> (Arc<Sym>, Arc<Sym>) {
    (Arc::new(Sym::Num(v.x)), Arc::new(Sym::Num(v.y)))
}

#[cfg(test)]
mod tests;
