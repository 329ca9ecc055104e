//! From a residual and an expected state to φ: the condition on the
//! repairable parameters under which the residual returns that state
//! (SPEC §4), in negation normal form over comparison atoms.
//!
//! Short-circuit semantics carry over exactly: a condition is split into
//! "evaluates to true" and "evaluates to false", and a path through a
//! run-time error satisfies neither.

use std::sync::Arc;

use crate::machine::{ParamId, StateId};
use crate::residual::{RStmt, Residual, Sym};
use crate::syntax::ast::BinaryOp;

/// A condition on the parameters. Plain data: it crosses threads.
#[derive(Clone, Debug, PartialEq)]
pub enum Formula {
    Const(bool),
    Atom(Atom),
    And(Vec<Formula>),
    Or(Vec<Formula>),
}

/// `left op right` over numbers.
#[derive(Clone, Debug, PartialEq)]
pub struct Atom {
    pub left: Arc<Sym>,
    pub op: Cmp,
    pub right: Arc<Sym>,
}

/// The comparisons an atom makes; `>` and `>=` are written with the sides
/// swapped.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Cmp {
    Lt,
    Le,
    Eq,
    Ne,
}

impl Formula {
    /// The conjunction of `parts`, flattened. The first part's own list is
    /// extended in place, so a left-nested chain costs its length, not its
    /// square.
    fn and(parts: Vec<Formula>) -> Formula {
        let mut parts = parts.into_iter();
        let mut out = match parts.next() {
            Some(Formula::And(inner)) => inner,
            Some(Formula::Const(true)) | None => Vec::new(),
            Some(Formula::Const(false)) => return Formula::Const(false),
            Some(other) => vec![other],
        };
        for part in parts {
            match part {
                Formula::Const(true) => {}
                Formula::Const(false) => return Formula::Const(false),
                Formula::And(inner) => out.extend(inner),
                other => out.push(other),
            }
        }
        match out.len() {
            0 => Formula::Const(true),
            1 => out.pop().unwrap_or(Formula::Const(true)),
            _ => Formula::And(out),
        }
    }

    /// The disjunction of `parts`, flattened like [`Formula::and`].
    fn or(parts: Vec<Formula>) -> Formula {
        let mut parts = parts.into_iter();
        let mut out = match parts.next() {
            Some(Formula::Or(inner)) => inner,
            Some(Formula::Const(false)) | None => Vec::new(),
            Some(Formula::Const(true)) => return Formula::Const(true),
            Some(other) => vec![other],
        };
        for part in parts {
            match part {
                Formula::Const(false) => {}
                Formula::Const(true) => return Formula::Const(true),
                Formula::Or(inner) => out.extend(inner),
                other => out.push(other),
            }
        }
        match out.len() {
            0 => Formula::Const(false),
            1 => out.pop().unwrap_or(Formula::Const(false)),
            _ => Formula::Or(out),
        }
    }

    /// Every atom, in order.
    pub fn atoms(&self) -> Vec<&Atom> {
        let mut out = Vec::new();
        fn walk<'a>(f: &'a Formula, out: &mut Vec<&'a Atom>) {
            match f {
                Formula::Const(_) => {}
                Formula::Atom(atom) => out.push(atom),
                Formula::And(parts) | Formula::Or(parts) => parts.iter().for_each(|p| walk(p, out)),
            }
        }
        walk(self, &mut out);
        out
    }

    /// The parameters it mentions, sorted.
    pub fn params(&self) -> Vec<ParamId> {
        let mut out = Vec::new();
        for atom in self.atoms() {
            collect_params(&atom.left, &mut out);
            collect_params(&atom.right, &mut out);
        }
        out.sort();
        out.dedup();
        out
    }

    /// Evaluates it at concrete parameter values (f64). Used to check the
    /// encodings against one another in tests and to count what a solution
    /// satisfies.
    /// Whether it holds wherever every parameter it mentions lies in its
    /// range (`range(p)`: the values p may take; `None` when unknown).
    /// Sufficient, not necessary: an atom that is not linear, or a
    /// disjunction none of whose parts holds throughout, answers `false`.
    pub fn holds_throughout(&self, range: &dyn Fn(ParamId) -> Option<(f64, f64)>) -> bool {
        match self {
            Formula::Const(b) => *b,
            Formula::And(parts) => parts.iter().all(|p| p.holds_throughout(range)),
            Formula::Or(parts) => parts.iter().any(|p| p.holds_throughout(range)),
            Formula::Atom(atom) => {
                let Some(d) = atom.difference() else {
                    return false;
                };
                // The difference's least and greatest value over the ranges.
                let (mut lo, mut hi) = (d.constant, d.constant);
                for &(id, a) in &d.coeffs {
                    let Some((from, to)) = range(id) else {
                        return false;
                    };
                    let (x, y) = (a * from, a * to);
                    lo += x.min(y);
                    hi += x.max(y);
                }
                if !(lo.is_finite() && hi.is_finite()) {
                    return false;
                }
                match atom.op {
                    Cmp::Lt => hi < 0.0,
                    Cmp::Le => hi <= 0.0,
                    Cmp::Eq => lo == 0.0 && hi == 0.0,
                    Cmp::Ne => lo > 0.0 || hi < 0.0,
                }
            }
        }
    }

    pub fn holds(&self, params: &[f64]) -> bool {
        match self {
            Formula::Const(b) => *b,
            Formula::Atom(atom) => match (value(&atom.left, params), value(&atom.right, params)) {
                (Some(a), Some(b)) => match atom.op {
                    Cmp::Lt => a < b,
                    Cmp::Le => a <= b,
                    Cmp::Eq => a == b,
                    Cmp::Ne => a != b,
                },
                _ => false,
            },
            Formula::And(parts) => parts.iter().all(|p| p.holds(params)),
            Formula::Or(parts) => parts.iter().any(|p| p.holds(params)),
        }
    }
}

pub(crate) fn collect_params(sym: &Sym, out: &mut Vec<ParamId>) {
    match sym {
        Sym::Param(id) => out.push(*id),
        Sym::Neg(a) | Sym::Not(a) => collect_params(a, out),
        Sym::Binary(_, a, b) => {
            collect_params(a, out);
            collect_params(b, out);
        }
        Sym::Call(_, args) => args.iter().for_each(|a| collect_params(a, out)),
        Sym::Num(_) | Sym::Bool(_) | Sym::Fail(_) => {}
    }
}

/// A numeric symbolic expression at concrete parameter values.
pub(crate) fn value(sym: &Sym, params: &[f64]) -> Option<f64> {
    use crate::eval::{self, Value};
    let number = |v: Value| match v {
        Value::Num(x) => Some(x),
        _ => None,
    };
    // The evaluator's own arithmetic and built-ins, so that a formula holds
    // exactly when the machine agrees.
    Some(match sym {
        Sym::Num(x) => *x,
        Sym::Param(id) => *params.get(id.index())?,
        Sym::Neg(a) => -value(a, params)?,
        Sym::Binary(op, a, b) => {
            let (a, b) = (value(a, params)?, value(b, params)?);
            number(eval::arithmetic(*op, Value::Num(a), Value::Num(b))?.ok()?)?
        }
        Sym::Call(builtin, args) => {
            let args: Vec<Value> = args
                .iter()
                .map(|a| value(a, params).map(Value::Num))
                .collect::<Option<_>>()?;
            number(eval::apply_builtin(*builtin, &args, crate::span::Span::default()).ok()?)?
        }
        Sym::Bool(_) | Sym::Not(_) | Sym::Fail(_) => return None,
    })
}

/// φ: the residual returns `expected`.
pub fn returns(residual: &Residual, expected: StateId) -> Formula {
    returns_any(residual, &|state| state == expected)
}

/// φ: the residual returns a state that `accept` accepts (for
/// `expect_not`, any state but the ones named).
pub fn returns_any(residual: &Residual, accept: &dyn Fn(StateId) -> bool) -> Formula {
    block(&residual.body, accept).0
}

/// (returns a state `accept` accepts, falls through without returning).
fn block(stmts: &[RStmt], accept: &dyn Fn(StateId) -> bool) -> (Formula, Formula) {
    let mut returns = Vec::new();
    // The condition under which control reaches the current statement.
    let mut reach = Vec::new();
    for stmt in stmts {
        let (r, through) = match stmt {
            RStmt::Return(state) => (Formula::Const(accept(*state)), Formula::Const(false)),
            RStmt::Fail(_) => (Formula::Const(false), Formula::Const(false)),
            RStmt::If {
                condition,
                then,
                otherwise,
            } => {
                let Truth {
                    when_true: t,
                    when_false: f,
                    ..
                } = truth(condition);
                let (then_r, then_through) = block(then, accept);
                let (else_r, else_through) = block(otherwise, accept);
                (
                    Formula::or(vec![
                        Formula::and(vec![t.clone(), then_r]),
                        Formula::and(vec![f.clone(), else_r]),
                    ]),
                    Formula::or(vec![
                        Formula::and(vec![t, then_through]),
                        Formula::and(vec![f, else_through]),
                    ]),
                )
            }
        };
        let mut path = reach.clone();
        path.push(r);
        returns.push(Formula::and(path));
        reach.push(through);
        if matches!(reach.last(), Some(Formula::Const(false))) {
            break;
        }
    }
    (Formula::or(returns), Formula::and(reach))
}

/// The conditions under which a boolean [`Sym`] evaluates, without error,
/// to true and to false, and whether it can fail (a [`Sym::Fail`] reachable
/// through its connectives). Without a failure the two are complements.
struct Truth {
    when_true: Formula,
    when_false: Formula,
    can_fail: bool,
}

/// Both conditions of `sym` at once, each node visited once: asking for
/// one polarity at a time visits the left operand of a chain of `&&`s
/// again at every level, and the formula grows with the square of its
/// length. The guard that short-circuiting needs (`a && b` is false when
/// `a` is, or when `a` is true and `b` false) is only written out when `a`
/// can fail; otherwise `a` true is what `a` false leaves.
fn truth(sym: &Sym) -> Truth {
    let known = |b: bool| Truth {
        when_true: Formula::Const(b),
        when_false: Formula::Const(!b),
        can_fail: false,
    };
    match sym {
        Sym::Bool(b) => known(*b),
        Sym::Not(a) => {
            let a = truth(a);
            Truth {
                when_true: a.when_false,
                when_false: a.when_true,
                can_fail: a.can_fail,
            }
        }
        Sym::Fail(_) => Truth {
            when_true: Formula::Const(false),
            when_false: Formula::Const(false),
            can_fail: true,
        },
        Sym::Binary(BinaryOp::And, a, b) => {
            let (a, b) = (truth(a), truth(b));
            let when_false = if a.can_fail {
                Formula::or(vec![
                    a.when_false,
                    Formula::and(vec![a.when_true.clone(), b.when_false]),
                ])
            } else {
                Formula::or(vec![a.when_false, b.when_false])
            };
            Truth {
                when_true: Formula::and(vec![a.when_true, b.when_true]),
                when_false,
                can_fail: a.can_fail || b.can_fail,
            }
        }
        Sym::Binary(BinaryOp::Or, a, b) => {
            let (a, b) = (truth(a), truth(b));
            let when_true = if a.can_fail {
                Formula::or(vec![
                    a.when_true,
                    Formula::and(vec![a.when_false.clone(), b.when_true]),
                ])
            } else {
                Formula::or(vec![a.when_true, b.when_true])
            };
            Truth {
                when_true,
                when_false: Formula::and(vec![a.when_false, b.when_false]),
                can_fail: a.can_fail || b.can_fail,
            }
        }
        Sym::Binary(op @ (BinaryOp::Eq | BinaryOp::Ne), a, b) if is_bool(a) || is_bool(b) => {
            let (a, b) = (truth(a), truth(b));
            let same = Formula::or(vec![
                Formula::and(vec![a.when_true.clone(), b.when_true.clone()]),
                Formula::and(vec![a.when_false.clone(), b.when_false.clone()]),
            ]);
            let different = Formula::or(vec![
                Formula::and(vec![a.when_true, b.when_false]),
                Formula::and(vec![a.when_false, b.when_true]),
            ]);
            let (when_true, when_false) = if *op == BinaryOp::Eq {
                (same, different)
            } else {
                (different, same)
            };
            Truth {
                when_true,
                when_false,
                can_fail: a.can_fail || b.can_fail,
            }
        }
        Sym::Binary(op, a, b) => {
            let atom = |left: &Arc<Sym>, op, right: &Arc<Sym>| {
                Formula::Atom(Atom {
                    left: left.clone(),
                    op,
                    right: right.clone(),
                })
            };
            let (when_true, when_false) = match op {
                BinaryOp::Lt => (atom(a, Cmp::Lt, b), atom(b, Cmp::Le, a)),
                BinaryOp::Le => (atom(a, Cmp::Le, b), atom(b, Cmp::Lt, a)),
                BinaryOp::Gt => (atom(b, Cmp::Lt, a), atom(a, Cmp::Le, b)),
                BinaryOp::Ge => (atom(b, Cmp::Le, a), atom(a, Cmp::Lt, b)),
                BinaryOp::Eq => (atom(a, Cmp::Eq, b), atom(a, Cmp::Ne, b)),
                BinaryOp::Ne => (atom(a, Cmp::Ne, b), atom(a, Cmp::Eq, b)),
                // Arithmetic is not a condition; a checked machine never
                // gets here.
                _ => (Formula::Const(false), Formula::Const(false)),
            };
            Truth {
                when_true,
                when_false,
                can_fail: false,
            }
        }
        Sym::Num(_) | Sym::Param(_) | Sym::Neg(_) | Sym::Call(..) => Truth {
            when_true: Formula::Const(false),
            when_false: Formula::Const(false),
            can_fail: false,
        },
    }
}

fn is_bool(sym: &Sym) -> bool {
    match sym {
        Sym::Bool(_) | Sym::Not(_) | Sym::Fail(_) => true,
        Sym::Binary(op, ..) => !matches!(
            op,
            BinaryOp::Add | BinaryOp::Sub | BinaryOp::Mul | BinaryOp::Div
        ),
        Sym::Num(_) | Sym::Param(_) | Sym::Neg(_) | Sym::Call(..) => false,
    }
}

/// `Σ coeffs·p + constant`, when a numeric expression is linear.
#[derive(Clone, Debug, PartialEq)]
pub struct Linear {
    /// Sorted by parameter, no zero coefficients.
    pub coeffs: Vec<(ParamId, f64)>,
    pub constant: f64,
}

impl Linear {
    pub(crate) fn constant(c: f64) -> Linear {
        Linear {
            coeffs: Vec::new(),
            constant: c,
        }
    }

    pub(crate) fn scale(mut self, k: f64) -> Linear {
        for (_, c) in &mut self.coeffs {
            *c *= k;
        }
        self.coeffs.retain(|(_, c)| *c != 0.0);
        self.constant *= k;
        self
    }

    pub(crate) fn add(self, other: Linear, sign: f64) -> Linear {
        let mut coeffs = self.coeffs;
        for (p, c) in other.coeffs {
            match coeffs.iter_mut().find(|(q, _)| *q == p) {
                Some((_, existing)) => *existing += sign * c,
                None => coeffs.push((p, sign * c)),
            }
        }
        coeffs.retain(|(_, c)| *c != 0.0);
        coeffs.sort_by_key(|(p, _)| *p);
        Linear {
            coeffs,
            constant: self.constant + sign * other.constant,
        }
    }
}

/// The linear form of a numeric expression, or `None` when it has products
/// of parameters, divisions by them or piecewise functions of them.
pub fn linear(sym: &Sym) -> Option<Linear> {
    Some(match sym {
        Sym::Num(x) => Linear::constant(*x),
        Sym::Param(id) => Linear {
            coeffs: vec![(*id, 1.0)],
            constant: 0.0,
        },
        Sym::Neg(a) => linear(a)?.scale(-1.0),
        Sym::Binary(BinaryOp::Add, a, b) => linear(a)?.add(linear(b)?, 1.0),
        Sym::Binary(BinaryOp::Sub, a, b) => linear(a)?.add(linear(b)?, -1.0),
        Sym::Binary(BinaryOp::Mul, a, b) => {
            let (a, b) = (linear(a)?, linear(b)?);
            if a.coeffs.is_empty() {
                b.scale(a.constant)
            } else if b.coeffs.is_empty() {
                a.scale(b.constant)
            } else {
                return None;
            }
        }
        Sym::Binary(BinaryOp::Div, a, b) => {
            let (a, b) = (linear(a)?, linear(b)?);
            if b.coeffs.is_empty() && b.constant != 0.0 {
                a.scale(1.0 / b.constant)
            } else {
                return None;
            }
        }
        _ => return None,
    })
}

impl Atom {
    /// `left - right` in linear form, if linear.
    pub fn difference(&self) -> Option<Linear> {
        Some(linear(&self.left)?.add(linear(&self.right)?, -1.0))
    }
}
