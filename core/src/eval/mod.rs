//! The concrete evaluator: the next state for one trace element, in f64.
//!
//! This is the semantics every other stage must agree with: the repair's
//! verification re-runs corrections through it. `&&` and `||` short-circuit,
//! so a right operand that would fail (a division by zero, say) is never
//! evaluated when the left decides. Run-time errors are values, never panics.
//! Binding a trace element to the machine ([`bind`]) is separate from
//! evaluating it ([`next_state`]), so that evaluating many parameter sets on
//! one element does not look names up again.

use std::fmt;

use nalgebra::Vector2;

use crate::builtins::Builtin;
use crate::machine::{Axis, Expr, ExprKind, LetId, Machine, StateId, Stmt};
use crate::span::Span;
use crate::syntax::ast::{BinaryOp, UnaryOp};
use crate::trace::TraceElement;
use crate::types::Type;

mod bind;

pub use bind::{Decoder, bind};

/// A run-time value.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Value {
    Num(f64),
    Bool(bool),
    Vec2(Vector2<f64>),
    State(StateId),
}

/// A trace element bound to a machine: the current state and every input and
/// var by id, type-checked against the declarations.
#[derive(Clone, Debug, PartialEq)]
pub struct Env {
    pub state: StateId,
    pub inputs: Vec<Value>,
    pub vars: Vec<Value>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct EvalError {
    pub kind: EvalErrorKind,
    /// Where in the machine: the expression that failed, or the declaration
    /// of the missing or ill-typed input or var.
    pub span: Span,
}

/// Whether a slot of the trace element is an input or a program variable.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SlotKind {
    Input,
    Var,
}

impl SlotKind {
    fn as_str(self) -> &'static str {
        match self {
            SlotKind::Input => "input",
            SlotKind::Var => "var",
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub enum EvalErrorKind {
    DivisionByZero,
    /// A function applied outside its domain: `sqrt(-1)`, `ln(0)`, `asin(2)`,
    /// `clamp(x, 1, 0)`.
    Domain {
        function: Builtin,
        argument: f64,
    },
    /// Arithmetic that gave no number (`inf - inf`).
    NotANumber,
    MissingValue {
        slot: SlotKind,
        name: String,
    },
    IllTyped {
        slot: SlotKind,
        name: String,
        expected: Type,
        found: &'static str,
    },
    UnknownState {
        name: String,
    },
    /// The parameter slice does not match the machine's parameters.
    WrongParamCount {
        expected: usize,
        found: usize,
    },
    /// The machine has errors and cannot be run.
    NotRunnable,
}

impl fmt::Display for EvalError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.kind {
            EvalErrorKind::DivisionByZero => write!(f, "division by zero"),
            EvalErrorKind::Domain { function, argument } => {
                write!(f, "`{}` is undefined for {argument}", function.name())
            }
            EvalErrorKind::NotANumber => write!(f, "the arithmetic here gives no number (NaN)"),
            EvalErrorKind::MissingValue { slot, name } => {
                write!(f, "the trace element has no {} `{name}`", slot.as_str())
            }
            EvalErrorKind::IllTyped {
                slot,
                name,
                expected,
                found,
            } => {
                write!(
                    f,
                    "{} `{name}` should be a `{expected}`, but the trace element has {found}",
                    slot.as_str()
                )
            }
            EvalErrorKind::UnknownState { name } => {
                write!(
                    f,
                    "the trace element's state `{name}` is not a state of this machine"
                )
            }
            EvalErrorKind::WrongParamCount { expected, found } => {
                write!(f, "expected {expected} parameter values, got {found}")
            }
            EvalErrorKind::NotRunnable => {
                write!(f, "the machine has errors and cannot be evaluated")
            }
        }
    }
}

impl std::error::Error for EvalError {}

/// The state the transition function returns for `env`, with the parameters
/// at `params` (indexed by [`crate::machine::ParamId`]).
pub fn next_state(machine: &Machine, params: &[f64], env: &Env) -> Result<StateId, EvalError> {
    if params.len() != machine.params.len() {
        return Err(EvalError {
            kind: EvalErrorKind::WrongParamCount {
                expected: machine.params.len(),
                found: params.len(),
            },
            span: machine.name_span,
        });
    }
    let mut evaluator = Evaluator::new(machine, params, env);
    Ok(evaluator.block(&machine.transition)?.unwrap_or(env.state))
}

/// [`next_state`], and whether the evaluation read a parameter marked in
/// `watched` (by id). When it read none, the same element gives the same
/// result whatever values those parameters have: a walk comparing two
/// parameter sets evaluates the second only where it can differ.
pub fn next_state_watching(
    machine: &Machine,
    params: &[f64],
    env: &Env,
    watched: &[bool],
) -> (Result<StateId, EvalError>, bool) {
    if params.len() != machine.params.len() {
        return (next_state(machine, params, env), false);
    }
    let mut evaluator = Evaluator::new(machine, params, env);
    evaluator.watched = watched;
    let result = evaluator
        .block(&machine.transition)
        .map(|state| state.unwrap_or(env.state));
    (result, evaluator.read_watched)
}

/// What one evaluation did, step by step: what a debugger paused at this
/// trace element would show.
#[derive(Clone, Debug, PartialEq)]
pub struct Explanation {
    /// Every `let` evaluated, in evaluation order.
    pub lets: Vec<(LetId, Value)>,
    /// Every `if` condition evaluated: its span and its value (whether the
    /// `then` branch was taken).
    pub branches: Vec<(Span, bool)>,
    /// The `return` statement that ended the evaluation; `None` when it fell
    /// off the end (the state stays) or failed.
    pub returned: Option<Span>,
    /// The state returned, or the error that stopped the evaluation (the
    /// steps before it are kept).
    pub result: Result<StateId, EvalError>,
}

/// [`next_state`], recording every `let` value and every branch taken.
pub fn explain(machine: &Machine, params: &[f64], env: &Env) -> Explanation {
    let mut log = Explanation {
        lets: Vec::new(),
        branches: Vec::new(),
        returned: None,
        result: Ok(env.state),
    };
    if params.len() != machine.params.len() {
        log.result = next_state(machine, params, env);
        return log;
    }
    let mut evaluator = Evaluator::new(machine, params, env);
    evaluator.log = Some(&mut log);
    let result = evaluator
        .block(&machine.transition)
        .map(|state| state.unwrap_or(env.state));
    log.result = result;
    log
}

/// [`bind`] then [`next_state`].
pub fn step(
    machine: &Machine,
    params: &[f64],
    element: &TraceElement,
) -> Result<StateId, EvalError> {
    next_state(machine, params, &bind(machine, element)?)
}

/// One evaluation of the transition function.
struct Evaluator<'a> {
    /// Parameter values by id.
    params: &'a [f64],
    /// The bound trace element.
    env: &'a Env,
    /// The value of every `let` evaluated so far, by id.
    lets: Vec<Option<Value>>,
    /// Where [`explain`] records the steps.
    log: Option<&'a mut Explanation>,
    /// The parameters whose reading [`next_state_watching`] reports.
    watched: &'a [bool],
    read_watched: bool,
}

impl<'a> Evaluator<'a> {
    fn new(machine: &Machine, params: &'a [f64], env: &'a Env) -> Evaluator<'a> {
        Evaluator {
            params,
            env,
            lets: vec![None; machine.lets.len()],
            log: None,
            watched: &[],
            read_watched: false,
        }
    }

    fn block(&mut self, stmts: &[Stmt]) -> Result<Option<StateId>, EvalError> {
        for stmt in stmts {
            match stmt {
                Stmt::Let { id, value, .. } => {
                    let value = self.expr(value)?;
                    self.lets[id.index()] = Some(value);
                    if let Some(log) = self.log.as_deref_mut() {
                        log.lets.push((*id, value));
                    }
                }
                Stmt::If {
                    condition,
                    then,
                    otherwise,
                    ..
                } => {
                    let taken = self.bool(condition)?;
                    if let Some(log) = self.log.as_deref_mut() {
                        log.branches.push((condition.span, taken));
                    }
                    let branch = if taken { then } else { otherwise };
                    if let Some(state) = self.block(branch)? {
                        return Ok(Some(state));
                    }
                }
                Stmt::Return { value, span } => match self.expr(value)? {
                    Value::State(state) => {
                        if let Some(log) = self.log.as_deref_mut() {
                            log.returned = Some(*span);
                        }
                        return Ok(Some(state));
                    }
                    _ => return Err(not_runnable(value.span)),
                },
            }
        }
        Ok(None)
    }

    fn bool(&mut self, expr: &Expr) -> Result<bool, EvalError> {
        match self.expr(expr)? {
            Value::Bool(b) => Ok(b),
            _ => Err(not_runnable(expr.span)),
        }
    }

    fn vec2(&mut self, expr: &Expr) -> Result<Vector2<f64>, EvalError> {
        match self.expr(expr)? {
            Value::Vec2(v) => Ok(v),
            _ => Err(not_runnable(expr.span)),
        }
    }

    fn expr(&mut self, expr: &Expr) -> Result<Value, EvalError> {
        let span = expr.span;
        let value = match &expr.kind {
            ExprKind::Num(x) => Value::Num(*x),
            ExprKind::Bool(b) => Value::Bool(*b),
            ExprKind::State(id) => Value::State(*id),
            ExprKind::CurrentState => Value::State(self.env.state),
            ExprKind::Input(id) => self.env.inputs[id.index()],
            ExprKind::Var(id) => self.env.vars[id.index()],
            ExprKind::Param(id) => {
                if self.watched.get(id.index()).copied().unwrap_or(false) {
                    self.read_watched = true;
                }
                Value::Num(self.params[id.index()])
            }
            ExprKind::Let(id) => self.lets[id.index()].ok_or_else(|| not_runnable(span))?,
            ExprKind::Unary(UnaryOp::Not, operand) => Value::Bool(!self.bool(operand)?),
            ExprKind::Unary(UnaryOp::Neg, operand) => match self.expr(operand)? {
                Value::Num(x) => Value::Num(-x),
                Value::Vec2(v) => Value::Vec2(-v),
                _ => return Err(not_runnable(span)),
            },
            ExprKind::Binary(op, left, right) => self.binary(*op, left, right, span)?,
            ExprKind::Field(value, axis) => {
                let v = self.vec2(value)?;
                Value::Num(match axis {
                    Axis::X => v.x,
                    Axis::Y => v.y,
                })
            }
            ExprKind::Call(builtin, args) => self.call(*builtin, args, span)?,
            ExprKind::Error => return Err(not_runnable(span)),
        };
        check_number(value, span)
    }

    fn binary(
        &mut self,
        op: BinaryOp,
        left: &Expr,
        right: &Expr,
        span: Span,
    ) -> Result<Value, EvalError> {
        match op {
            BinaryOp::And => Ok(Value::Bool(self.bool(left)? && self.bool(right)?)),
            BinaryOp::Or => Ok(Value::Bool(self.bool(left)? || self.bool(right)?)),
            _ => {
                let (a, b) = (self.expr(left)?, self.expr(right)?);
                binary_values(op, a, b, span, right.span)
            }
        }
    }

    fn call(&mut self, builtin: Builtin, args: &[Expr], span: Span) -> Result<Value, EvalError> {
        let mut values = [Value::Num(0.0); 3];
        if args.len() > values.len() {
            return Err(not_runnable(span));
        }
        for (slot, arg) in values.iter_mut().zip(args) {
            *slot = self.expr(arg)?;
        }
        apply_builtin(builtin, &values[..args.len()], span)
    }
}

/// `builtin(args)` on evaluated arguments; `span` is the call's, for errors.
pub(crate) fn apply_builtin(
    builtin: Builtin,
    args: &[Value],
    span: Span,
) -> Result<Value, EvalError> {
    let domain = |argument: f64| EvalError {
        kind: EvalErrorKind::Domain {
            function: builtin,
            argument,
        },
        span,
    };
    let num = |i: usize| match args.get(i) {
        Some(Value::Num(x)) => Ok(*x),
        _ => Err(not_runnable(span)),
    };
    let vec = |i: usize| match args.get(i) {
        Some(Value::Vec2(v)) => Ok(*v),
        _ => Err(not_runnable(span)),
    };
    let value = Value::Num(match builtin {
        Builtin::Abs => num(0)?.abs(),
        Builtin::Min => num(0)?.min(num(1)?),
        Builtin::Max => num(0)?.max(num(1)?),
        Builtin::Clamp => {
            let (x, lo, hi) = (num(0)?, num(1)?, num(2)?);
            if lo > hi {
                return Err(domain(lo));
            }
            x.max(lo).min(hi)
        }
        Builtin::Dot => vec(0)?.dot(&vec(1)?),
        Builtin::Cross => {
            let (a, b) = (vec(0)?, vec(1)?);
            a.x * b.y - a.y * b.x
        }
        Builtin::Vec2 => return check_number(Value::Vec2(Vector2::new(num(0)?, num(1)?)), span),
        Builtin::Sqrt => {
            let x = num(0)?;
            if x < 0.0 {
                return Err(domain(x));
            }
            x.sqrt()
        }
        Builtin::Exp => num(0)?.exp(),
        Builtin::Ln => {
            let x = num(0)?;
            if x <= 0.0 {
                return Err(domain(x));
            }
            x.ln()
        }
        Builtin::Sin => num(0)?.sin(),
        Builtin::Cos => num(0)?.cos(),
        Builtin::Tan => num(0)?.tan(),
        Builtin::Asin | Builtin::Acos => {
            let x = num(0)?;
            if !(-1.0..=1.0).contains(&x) {
                return Err(domain(x));
            }
            if builtin == Builtin::Asin {
                x.asin()
            } else {
                x.acos()
            }
        }
        Builtin::Atan => num(0)?.atan(),
        Builtin::Atan2 => num(0)?.atan2(num(1)?),
        Builtin::Norm => vec(0)?.norm(),
        Builtin::Dist => (vec(0)? - vec(1)?).norm(),
        Builtin::AngleMod => angle_mod(num(0)?),
        Builtin::Floor => num(0)?.floor(),
        Builtin::Ceil => num(0)?.ceil(),
    });
    check_number(value, span)
}

/// `a op b` on evaluated operands, for every operator (`&&` and `||`
/// without their short circuit: the caller decides whether the right operand
/// is evaluated). `span` is the whole expression's, `right_span` the right
/// operand's, which a division by zero points at.
pub(crate) fn binary_values(
    op: BinaryOp,
    a: Value,
    b: Value,
    span: Span,
    right_span: Span,
) -> Result<Value, EvalError> {
    use BinaryOp::*;
    let value = match op {
        Eq | Ne => {
            let equal = match (a, b) {
                (Value::Num(a), Value::Num(b)) => a == b,
                (Value::Bool(a), Value::Bool(b)) => a == b,
                (Value::State(a), Value::State(b)) => a == b,
                _ => return Err(not_runnable(span)),
            };
            Value::Bool(equal == (op == Eq))
        }
        Lt | Le | Gt | Ge => match (a, b) {
            (Value::Num(a), Value::Num(b)) => Value::Bool(compare(op, a, b)),
            _ => return Err(not_runnable(span)),
        },
        And | Or => match (a, b) {
            (Value::Bool(a), Value::Bool(b)) => {
                Value::Bool(if op == And { a && b } else { a || b })
            }
            _ => return Err(not_runnable(span)),
        },
        Add | Sub | Mul | Div => arithmetic(op, a, b)
            .ok_or_else(|| not_runnable(span))?
            .map_err(|kind| EvalError {
                kind,
                span: right_span,
            })?,
    };
    Ok(value)
}

/// `a op b` for the ordering comparisons.
pub(crate) fn compare(op: BinaryOp, a: f64, b: f64) -> bool {
    match op {
        BinaryOp::Lt => a < b,
        BinaryOp::Le => a <= b,
        BinaryOp::Gt => a > b,
        _ => a >= b,
    }
}

/// `a op b` for the arithmetic operators: `None` for ill-typed operands.
pub(crate) fn arithmetic(op: BinaryOp, a: Value, b: Value) -> Option<Result<Value, EvalErrorKind>> {
    use Value::{Num, Vec2};
    let value = match (op, a, b) {
        (BinaryOp::Add, Num(a), Num(b)) => Num(a + b),
        (BinaryOp::Sub, Num(a), Num(b)) => Num(a - b),
        (BinaryOp::Mul, Num(a), Num(b)) => Num(a * b),
        (BinaryOp::Add, Vec2(a), Vec2(b)) => Vec2(a + b),
        (BinaryOp::Sub, Vec2(a), Vec2(b)) => Vec2(a - b),
        (BinaryOp::Mul, Num(a), Vec2(b)) | (BinaryOp::Mul, Vec2(b), Num(a)) => Vec2(b * a),
        (BinaryOp::Div, _, Num(0.0)) => return Some(Err(EvalErrorKind::DivisionByZero)),
        (BinaryOp::Div, Num(a), Num(b)) => Num(a / b),
        (BinaryOp::Div, Vec2(a), Num(b)) => Vec2(a / b),
        _ => return None,
    };
    Some(Ok(value))
}

/// Maps an angle to (-pi, pi].
pub fn angle_mod(angle: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    angle - TAU * ((angle - PI) / TAU).ceil()
}

pub(crate) fn check_number(value: Value, span: Span) -> Result<Value, EvalError> {
    let nan = match value {
        Value::Num(x) => x.is_nan(),
        Value::Vec2(v) => v.x.is_nan() || v.y.is_nan(),
        Value::Bool(_) | Value::State(_) => false,
    };
    if nan {
        Err(EvalError {
            kind: EvalErrorKind::NotANumber,
            span,
        })
    } else {
        Ok(value)
    }
}

pub(crate) fn not_runnable(span: Span) -> EvalError {
    EvalError {
        kind: EvalErrorKind::NotRunnable,
        span,
    }
}

#[cfg(test)]
mod tests;
