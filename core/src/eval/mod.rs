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
mod decode;

pub use bind::bind;
pub use decode::Decoder;

/// A run-time value.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, u64)]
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
    let mut lets = vec![None; machine.lets.len()];
    Evaluator::new(params, env, &mut lets).run(machine)
}

/// Two parameter sets compared on many trace elements: does the next state
/// change from the old values to the new? (The impact count's question.)
/// Each element gets one evaluation with the old values and, only where
/// that read a parameter whose value changes, a second with the new ones,
/// which takes from the first every `let` that reads none (the same element
/// gives it the same value). The `let` slots are kept between elements.
#[derive(Debug)]
pub struct Comparison<'a> {
    machine: &'a Machine,
    old: &'a [f64],
    new: &'a [f64],
    /// The parameters whose values differ, by id.
    changed: Vec<bool>,
    /// The `let`s whose value may read a changed parameter, by id.
    varies: Vec<bool>,
    first: Vec<Option<Value>>,
    second: Vec<Option<Value>>,
}

impl<'a> Comparison<'a> {
    pub fn new(machine: &'a Machine, old: &'a [f64], new: &'a [f64]) -> Comparison<'a> {
        let changed: Vec<bool> = (0..machine.params.len())
            .map(|i| match (old.get(i), new.get(i)) {
                (Some(a), Some(b)) => a.to_bits() != b.to_bits(),
                _ => true,
            })
            .collect();
        let mut varies = vec![false; machine.lets.len()];
        mark_varying(&machine.transition, &changed, &mut varies);
        Comparison {
            machine,
            old,
            new,
            changed,
            varies,
            first: vec![None; machine.lets.len()],
            second: vec![None; machine.lets.len()],
        }
    }

    /// The next state for `env` with the old values, then with the new.
    pub fn next_states(
        &mut self,
        env: &Env,
    ) -> (Result<StateId, EvalError>, Result<StateId, EvalError>) {
        let machine = self.machine;
        let count = machine.params.len();
        if self.old.len() != count || self.new.len() != count {
            return (
                next_state(machine, self.old, env),
                next_state(machine, self.new, env),
            );
        }
        self.first.fill(None);
        let mut evaluator = Evaluator::new(self.old, env, &mut self.first);
        evaluator.watched = &self.changed;
        let before = evaluator.run(machine);
        if !evaluator.read_watched {
            return (before.clone(), before);
        }
        self.second.fill(None);
        let mut evaluator = Evaluator::new(self.new, env, &mut self.second);
        evaluator.reuse = Some((&self.varies, &self.first));
        let after = evaluator.run(machine);
        (before, after)
    }
}

/// Marks in `varies` every `let` of `stmts` whose value reads a parameter
/// marked in `changed`, or a `let` already marked. A `let` is only read
/// after it, so one pass in program order sees every dependency.
fn mark_varying(stmts: &[Stmt], changed: &[bool], varies: &mut [bool]) {
    fn reads(expr: &Expr, changed: &[bool], varies: &[bool]) -> bool {
        match &expr.kind {
            ExprKind::Param(id) => changed.get(id.index()).copied().unwrap_or(true),
            ExprKind::Let(id) => varies.get(id.index()).copied().unwrap_or(true),
            ExprKind::Num(_)
            | ExprKind::Bool(_)
            | ExprKind::State(_)
            | ExprKind::CurrentState
            | ExprKind::Input(_)
            | ExprKind::Var(_)
            | ExprKind::Unary(..)
            | ExprKind::Binary(..)
            | ExprKind::Field(..)
            | ExprKind::Call(..)
            | ExprKind::Error => expr
                .operands()
                .any(|operand| reads(operand, changed, varies)),
        }
    }
    for stmt in stmts {
        match stmt {
            Stmt::Let { id, value, .. } => {
                if reads(value, changed, varies) {
                    varies[id.index()] = true;
                }
            }
            Stmt::If {
                then, otherwise, ..
            } => {
                mark_varying(then, changed, varies);
                mark_varying(otherwise, changed, varies);
            }
            Stmt::Return { .. } => {}
        }
    }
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
    let mut lets = vec![None; machine.lets.len()];
    let mut evaluator = Evaluator::new(params, env, &mut lets);
    evaluator.log = Some(&mut log);
    log.result = evaluator.run(machine);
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
    /// The value of every `let` evaluated so far, by id (all `None` at the
    /// start).
    lets: &'a mut [Option<Value>],
    /// What [`Comparison`] gives a second evaluation: which `let`s may
    /// differ from the first's, and the first's values of the others.
    reuse: Option<(&'a [bool], &'a [Option<Value>])>,
    /// Where [`explain`] records the steps.
    log: Option<&'a mut Explanation>,
    /// The parameters whose reading [`Comparison`] wants to know of.
    watched: &'a [bool],
    read_watched: bool,
}

impl<'a> Evaluator<'a> {
    fn new(params: &'a [f64], env: &'a Env, lets: &'a mut [Option<Value>]) -> Evaluator<'a> {
        Evaluator {
            params,
            env,
            lets,
            reuse: None,
            log: None,
            watched: &[],
            read_watched: false,
        }
    }

    /// The transition function's answer: the state returned, or the
    /// current one when it falls off the end.
    fn run(&mut self, machine: &Machine) -> Result<StateId, EvalError> {
        match self.block(&machine.transition) {
            Ok(state) => Ok(state.unwrap_or(self.env.state)),
            Err(error) => Err(*error),
        }
    }

    fn block(&mut self, stmts: &[Stmt]) -> Flow<Option<StateId>> {
        for stmt in stmts {
            match stmt {
                Stmt::Let { id, value, .. } => {
                    let same = self.reuse.and_then(|(varies, first)| {
                        if varies[id.index()] {
                            None
                        } else {
                            first[id.index()]
                        }
                    });
                    let value = match same {
                        Some(value) => value,
                        None => self.expr(value)?,
                    };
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
                    _ => return Err(stop(value.span)),
                },
            }
        }
        Ok(None)
    }

    // Every expression is evaluated by the function for its type (the
    // checker has given each one), so that a step passes a plain f64, bool
    // or vector rather than a tagged `Value`. An operand whose value is not
    // of the type the checker gave means a machine that should not run; the
    // generic `value` path reports it where it is found.

    fn expr(&mut self, expr: &Expr) -> Flow<Value> {
        match expr.ty {
            Type::Num => self.num(expr).map(Value::Num),
            Type::Bool => self.bool(expr).map(Value::Bool),
            Type::Vec2 => self.vec2(expr).map(Value::Vec2),
            Type::State => self.state(expr).map(Value::State),
            Type::Error => Err(stop(expr.span)),
        }
    }

    fn num(&mut self, expr: &Expr) -> Flow<f64> {
        let span = expr.span;
        let x = match &expr.kind {
            ExprKind::Num(x) => *x,
            ExprKind::Input(id) => finite_num(self.env.inputs[id.index()], span)?,
            ExprKind::Var(id) => finite_num(self.env.vars[id.index()], span)?,
            ExprKind::Param(id) => {
                if self.watched.get(id.index()).copied().unwrap_or(false) {
                    self.read_watched = true;
                }
                finite_num(Value::Num(self.params[id.index()]), span)?
            }
            ExprKind::Let(id) => match self.lets[id.index()] {
                Some(Value::Num(x)) => x,
                _ => return Err(stop(span)),
            },
            ExprKind::Unary(UnaryOp::Neg, operand) if operand.ty == Type::Num => {
                -self.num(operand)?
            }
            ExprKind::Binary(
                op @ (BinaryOp::Add | BinaryOp::Sub | BinaryOp::Mul | BinaryOp::Div),
                left,
                right,
            ) if left.ty == Type::Num && right.ty == Type::Num => {
                let (a, b) = (self.num(left)?, self.num(right)?);
                let x = match op {
                    BinaryOp::Add => a + b,
                    BinaryOp::Sub => a - b,
                    BinaryOp::Mul => a * b,
                    BinaryOp::Div if b == 0.0 => return Err(division_by_zero(right.span)),
                    BinaryOp::Div => a / b,
                    // Not arithmetic: the pattern above lets none through.
                    BinaryOp::Or
                    | BinaryOp::And
                    | BinaryOp::Eq
                    | BinaryOp::Ne
                    | BinaryOp::Lt
                    | BinaryOp::Le
                    | BinaryOp::Gt
                    | BinaryOp::Ge => return Err(stop(span)),
                };
                finite_num(Value::Num(x), span)?
            }
            ExprKind::Field(value, axis) => {
                let v = self.vec2(value)?;
                match axis {
                    Axis::X => v.x,
                    Axis::Y => v.y,
                }
            }
            ExprKind::Call(builtin, args) => {
                if let Some(x) = self.num_call(*builtin, args)? {
                    finite_num(Value::Num(x), span)?
                } else {
                    finite_num(self.call(*builtin, args, span)?, span)?
                }
            }
            // Not a number by their types, or operands of other types: the
            // generic path checks them.
            ExprKind::Bool(_)
            | ExprKind::State(_)
            | ExprKind::CurrentState
            | ExprKind::Unary(..)
            | ExprKind::Binary(..)
            | ExprKind::Error => match self.value(expr)? {
                Value::Num(x) => x,
                _ => return Err(stop(span)),
            },
        };
        Ok(x)
    }

    fn bool(&mut self, expr: &Expr) -> Flow<bool> {
        let b = match &expr.kind {
            ExprKind::Bool(b) => *b,
            ExprKind::Unary(UnaryOp::Not, operand) => !self.bool(operand)?,
            ExprKind::Binary(BinaryOp::And, left, right) => self.bool(left)? && self.bool(right)?,
            ExprKind::Binary(BinaryOp::Or, left, right) => self.bool(left)? || self.bool(right)?,
            ExprKind::Binary(op, left, right) if left.ty == Type::Num && right.ty == Type::Num => {
                let (a, b) = (self.num(left)?, self.num(right)?);
                match op {
                    BinaryOp::Eq => a == b,
                    BinaryOp::Ne => a != b,
                    BinaryOp::Lt | BinaryOp::Le | BinaryOp::Gt | BinaryOp::Ge => compare(*op, a, b),
                    // `&&` and `||` on numbers, or arithmetic: not a truth value.
                    BinaryOp::Or
                    | BinaryOp::And
                    | BinaryOp::Add
                    | BinaryOp::Sub
                    | BinaryOp::Mul
                    | BinaryOp::Div => return Err(stop(expr.span)),
                }
            }
            ExprKind::Binary(op @ (BinaryOp::Eq | BinaryOp::Ne), left, right)
                if left.ty == Type::State && right.ty == Type::State =>
            {
                let equal = self.state(left)? == self.state(right)?;
                equal == (*op == BinaryOp::Eq)
            }
            ExprKind::Num(_)
            | ExprKind::State(_)
            | ExprKind::CurrentState
            | ExprKind::Input(_)
            | ExprKind::Var(_)
            | ExprKind::Param(_)
            | ExprKind::Let(_)
            | ExprKind::Unary(UnaryOp::Neg, _)
            | ExprKind::Binary(..)
            | ExprKind::Field(..)
            | ExprKind::Call(..)
            | ExprKind::Error => match self.value(expr)? {
                Value::Bool(b) => b,
                _ => return Err(stop(expr.span)),
            },
        };
        Ok(b)
    }

    fn vec2(&mut self, expr: &Expr) -> Flow<Vector2<f64>> {
        let span = expr.span;
        let v = match &expr.kind {
            ExprKind::Input(id) => finite_vec2(self.env.inputs[id.index()], span)?,
            ExprKind::Var(id) => finite_vec2(self.env.vars[id.index()], span)?,
            ExprKind::Let(id) => match self.lets[id.index()] {
                Some(Value::Vec2(v)) => v,
                _ => return Err(stop(span)),
            },
            ExprKind::Unary(UnaryOp::Neg, operand) if operand.ty == Type::Vec2 => {
                -self.vec2(operand)?
            }
            ExprKind::Binary(op @ (BinaryOp::Add | BinaryOp::Sub), left, right)
                if left.ty == Type::Vec2 && right.ty == Type::Vec2 =>
            {
                let (a, b) = (self.vec2(left)?, self.vec2(right)?);
                let v = if *op == BinaryOp::Add { a + b } else { a - b };
                finite_vec2(Value::Vec2(v), span)?
            }
            ExprKind::Call(Builtin::Vec2, args) if matches!(&args[..], [x, y] if x.ty == Type::Num && y.ty == Type::Num) =>
            {
                let (x, y) = (self.num(&args[0])?, self.num(&args[1])?);
                finite_vec2(Value::Vec2(Vector2::new(x, y)), span)?
            }
            ExprKind::Num(_)
            | ExprKind::Bool(_)
            | ExprKind::State(_)
            | ExprKind::CurrentState
            | ExprKind::Param(_)
            | ExprKind::Unary(..)
            | ExprKind::Binary(..)
            | ExprKind::Field(..)
            | ExprKind::Call(..)
            | ExprKind::Error => match self.value(expr)? {
                Value::Vec2(v) => v,
                _ => return Err(stop(span)),
            },
        };
        Ok(v)
    }

    fn state(&mut self, expr: &Expr) -> Flow<StateId> {
        match &expr.kind {
            ExprKind::State(id) => Ok(*id),
            ExprKind::CurrentState => Ok(self.env.state),
            ExprKind::Num(_)
            | ExprKind::Bool(_)
            | ExprKind::Input(_)
            | ExprKind::Var(_)
            | ExprKind::Param(_)
            | ExprKind::Let(_)
            | ExprKind::Unary(..)
            | ExprKind::Binary(..)
            | ExprKind::Field(..)
            | ExprKind::Call(..)
            | ExprKind::Error => match self.value(expr)? {
                Value::State(state) => Ok(state),
                _ => Err(stop(expr.span)),
            },
        }
    }

    /// Any expression as a tagged value: the shapes the typed functions do
    /// not take themselves (calls, vector products, a `let` of a state, a
    /// machine whose types do not hold).
    fn value(&mut self, expr: &Expr) -> Flow<Value> {
        let span = expr.span;
        let value = match &expr.kind {
            ExprKind::Num(x) => Value::Num(*x),
            ExprKind::Bool(b) => Value::Bool(*b),
            ExprKind::State(id) => Value::State(*id),
            ExprKind::CurrentState => Value::State(self.env.state),
            ExprKind::Input(id) => check(self.env.inputs[id.index()], span)?,
            ExprKind::Var(id) => check(self.env.vars[id.index()], span)?,
            ExprKind::Param(_) => Value::Num(self.num(expr)?),
            ExprKind::Let(id) => self.lets[id.index()].ok_or_else(|| stop(span))?,
            ExprKind::Unary(UnaryOp::Not, operand) => Value::Bool(!self.bool(operand)?),
            ExprKind::Unary(UnaryOp::Neg, operand) => match self.expr(operand)? {
                Value::Num(x) => Value::Num(-x),
                Value::Vec2(v) => Value::Vec2(-v),
                _ => return Err(stop(span)),
            },
            ExprKind::Binary(BinaryOp::And, left, right) => {
                Value::Bool(self.bool(left)? && self.bool(right)?)
            }
            ExprKind::Binary(BinaryOp::Or, left, right) => {
                Value::Bool(self.bool(left)? || self.bool(right)?)
            }
            ExprKind::Binary(op, left, right) => {
                let (a, b) = (self.expr(left)?, self.expr(right)?);
                let value = binary_values(*op, a, b, span, right.span).map_err(Box::new)?;
                check(value, span)?
            }
            ExprKind::Field(value, axis) => {
                let v = self.vec2(value)?;
                Value::Num(match axis {
                    Axis::X => v.x,
                    Axis::Y => v.y,
                })
            }
            ExprKind::Call(builtin, args) => self.call(*builtin, args, span)?,
            ExprKind::Error => return Err(stop(span)),
        };
        Ok(value)
    }

    /// A builtin of [`plain_builtin`] on its operands, each evaluated by
    /// its type: its value before the NaN check, or `None` for
    /// [`Evaluator::call`] to apply.
    fn num_call(&mut self, builtin: Builtin, args: &[Expr]) -> Flow<Option<f64>> {
        if !builtin.is_plain() {
            return Ok(None);
        }
        let x = match args {
            [a] if a.ty == Type::Num => num_builtin(builtin, self.num(a)?),
            [a, b] if a.ty == Type::Num && b.ty == Type::Num => {
                let a = self.num(a)?;
                nums_builtin(builtin, a, self.num(b)?)
            }
            [v] if v.ty == Type::Vec2 => vec_builtin(builtin, self.vec2(v)?),
            [a, b] if a.ty == Type::Vec2 && b.ty == Type::Vec2 => {
                let a = self.vec2(a)?;
                vecs_builtin(builtin, a, self.vec2(b)?)
            }
            _ => None,
        };
        Ok(x)
    }

    fn call(&mut self, builtin: Builtin, args: &[Expr], span: Span) -> Flow<Value> {
        let mut values = [Value::Num(0.0); 3];
        if args.len() > values.len() {
            return Err(stop(span));
        }
        for (slot, arg) in values.iter_mut().zip(args) {
            *slot = self.expr(arg)?;
        }
        apply_builtin(builtin, &values[..args.len()], span).map_err(Box::new)
    }
}

/// `value` as a number, refusing a NaN (what a hand-built [`Env`] or a
/// parameter may hold, and what arithmetic may give).
fn finite_num(value: Value, span: Span) -> Flow<f64> {
    match check(value, span)? {
        Value::Num(x) => Ok(x),
        _ => Err(stop(span)),
    }
}

fn finite_vec2(value: Value, span: Span) -> Flow<Vector2<f64>> {
    match check(value, span)? {
        Value::Vec2(v) => Ok(v),
        _ => Err(stop(span)),
    }
}

fn check(value: Value, span: Span) -> Flow<Value> {
    check_number(value, span).map_err(Box::new)
}

#[cold]
fn division_by_zero(span: Span) -> Box<EvalError> {
    Box::new(EvalError {
        kind: EvalErrorKind::DivisionByZero,
        span,
    })
}

/// What a step of the evaluator gives: a value, or the error that stops the
/// evaluation, boxed (errors are rare; a small result keeps each step cheap).
type Flow<T> = Result<T, Box<EvalError>>;

#[cold]
fn stop(span: Span) -> Box<EvalError> {
    Box::new(not_runnable(span))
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
    if let Some(x) = plain_builtin(builtin, args) {
        return check_number(Value::Num(x), span);
    }
    let value = Value::Num(match builtin {
        Builtin::Clamp => {
            let (x, lo, hi) = (num(0)?, num(1)?, num(2)?);
            if lo > hi {
                return Err(domain(lo));
            }
            x.max(lo).min(hi)
        }
        Builtin::Vec2 => return check_number(Value::Vec2(Vector2::new(num(0)?, num(1)?)), span),
        Builtin::Sqrt => {
            let x = num(0)?;
            if x < 0.0 {
                return Err(domain(x));
            }
            x.sqrt()
        }
        Builtin::Ln => {
            let x = num(0)?;
            if x <= 0.0 {
                return Err(domain(x));
            }
            x.ln()
        }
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
        // A plain builtin on operands it does not take.
        Builtin::Abs
        | Builtin::Min
        | Builtin::Max
        | Builtin::Dot
        | Builtin::Cross
        | Builtin::Exp
        | Builtin::Sin
        | Builtin::Cos
        | Builtin::Tan
        | Builtin::Atan
        | Builtin::Atan2
        | Builtin::Norm
        | Builtin::Dist
        | Builtin::AngleMod
        | Builtin::Floor
        | Builtin::Ceil => return Err(not_runnable(span)),
    });
    check_number(value, span)
}

/// The builtins with no domain to check ([`Builtin::is_plain`]) on the
/// operands they take: the number they give, before its NaN check. `None`
/// for another builtin or other operands.
pub(crate) fn plain_builtin(builtin: Builtin, args: &[Value]) -> Option<f64> {
    match args {
        [Value::Num(a)] => num_builtin(builtin, *a),
        [Value::Num(a), Value::Num(b)] => nums_builtin(builtin, *a, *b),
        [Value::Vec2(v)] => vec_builtin(builtin, *v),
        [Value::Vec2(a), Value::Vec2(b)] => vecs_builtin(builtin, *a, *b),
        _ => None,
    }
}

fn num_builtin(builtin: Builtin, a: f64) -> Option<f64> {
    Some(match builtin {
        Builtin::Abs => a.abs(),
        Builtin::Sin => a.sin(),
        Builtin::Cos => a.cos(),
        Builtin::Tan => a.tan(),
        Builtin::Exp => a.exp(),
        Builtin::Atan => a.atan(),
        Builtin::Floor => a.floor(),
        Builtin::Ceil => a.ceil(),
        Builtin::AngleMod => angle_mod(a),
        // Not of one number, or with a domain (`Evaluator::call`).
        Builtin::Min
        | Builtin::Max
        | Builtin::Clamp
        | Builtin::Dot
        | Builtin::Cross
        | Builtin::Vec2
        | Builtin::Sqrt
        | Builtin::Ln
        | Builtin::Asin
        | Builtin::Acos
        | Builtin::Atan2
        | Builtin::Norm
        | Builtin::Dist => return None,
    })
}

fn nums_builtin(builtin: Builtin, a: f64, b: f64) -> Option<f64> {
    Some(match builtin {
        Builtin::Min => a.min(b),
        Builtin::Max => a.max(b),
        Builtin::Atan2 => a.atan2(b),
        // Not of two numbers, or with a domain (`clamp`, `vec2`).
        Builtin::Abs
        | Builtin::Clamp
        | Builtin::Dot
        | Builtin::Cross
        | Builtin::Vec2
        | Builtin::Sqrt
        | Builtin::Exp
        | Builtin::Ln
        | Builtin::Sin
        | Builtin::Cos
        | Builtin::Tan
        | Builtin::Asin
        | Builtin::Acos
        | Builtin::Atan
        | Builtin::Norm
        | Builtin::Dist
        | Builtin::AngleMod
        | Builtin::Floor
        | Builtin::Ceil => return None,
    })
}

fn vec_builtin(builtin: Builtin, v: Vector2<f64>) -> Option<f64> {
    match builtin {
        Builtin::Norm => Some(v.norm()),
        // Not of one vector.
        Builtin::Abs
        | Builtin::Min
        | Builtin::Max
        | Builtin::Clamp
        | Builtin::Dot
        | Builtin::Cross
        | Builtin::Vec2
        | Builtin::Sqrt
        | Builtin::Exp
        | Builtin::Ln
        | Builtin::Sin
        | Builtin::Cos
        | Builtin::Tan
        | Builtin::Asin
        | Builtin::Acos
        | Builtin::Atan
        | Builtin::Atan2
        | Builtin::Dist
        | Builtin::AngleMod
        | Builtin::Floor
        | Builtin::Ceil => None,
    }
}

fn vecs_builtin(builtin: Builtin, a: Vector2<f64>, b: Vector2<f64>) -> Option<f64> {
    Some(match builtin {
        Builtin::Dot => a.dot(&b),
        Builtin::Cross => a.x * b.y - a.y * b.x,
        Builtin::Dist => (a - b).norm(),
        // Not of two vectors.
        Builtin::Abs
        | Builtin::Min
        | Builtin::Max
        | Builtin::Clamp
        | Builtin::Vec2
        | Builtin::Sqrt
        | Builtin::Exp
        | Builtin::Ln
        | Builtin::Sin
        | Builtin::Cos
        | Builtin::Tan
        | Builtin::Asin
        | Builtin::Acos
        | Builtin::Atan
        | Builtin::Atan2
        | Builtin::Norm
        | Builtin::AngleMod
        | Builtin::Floor
        | Builtin::Ceil => return None,
    })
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

/// `a op b` for the ordering comparisons (every caller passes one of the
/// four; the others are answered as what they are, or false).
pub(crate) fn compare(op: BinaryOp, a: f64, b: f64) -> bool {
    match op {
        BinaryOp::Lt => a < b,
        BinaryOp::Le => a <= b,
        BinaryOp::Gt => a > b,
        BinaryOp::Ge => a >= b,
        BinaryOp::Eq => a == b,
        BinaryOp::Ne => a != b,
        BinaryOp::Or
        | BinaryOp::And
        | BinaryOp::Add
        | BinaryOp::Sub
        | BinaryOp::Mul
        | BinaryOp::Div => false,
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
