//! The SMT encoding: the only code in srtr that knows about Z3.
//!
//! Plain data in ([`Problem`]), plain data out ([`Solution`]); every Z3
//! object is created and dropped inside [`solve`] on the calling thread (Z3
//! objects are not `Send`). Numbers cross into Z3 as exact rationals built
//! from integer strings — an f64 is exactly `mantissa / 2^k` — because this
//! machine's libz3 (4.8.12) misreads decimal strings and lacks the int64
//! numeral call (`notes/toolchain.md`).
//!
//! Linear problems go to Z3's optimizer as the paper's weighted objective,
//! `minimize Σ ite(φ_i, 0, H) + Σ w_p·a_p` with `a_p ≥ ±δ_p`. Products of
//! parameters make Z3's optimizer answer `unknown`, so nonlinear problems
//! are solved by bisection on the objective with the plain solver, and the
//! result is marked as not proven optimal.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, mpsc};
use std::time::Duration;

use z3::ast::{Bool, Real};
use z3::{Context, Model, Optimize, Params, SatResult, Solver};

use super::budget::Budget;
use super::formula::{self, Cmp, Formula};
use super::problem::{Problem, Solution, SolveError};
use crate::builtins::Builtin;
use crate::residual::Sym;
use crate::syntax::ast::BinaryOp;

/// Solves `problem` within `budget`. `nonlinear` selects the bisection
/// route.
///
/// Z3 runs on a thread of its own, and the answer is awaited only until the
/// budget is spent (and a moment more, for the incumbent): Z3's optimizer
/// can take a second or more to notice an interrupt, and a timeout must be
/// honoured. A solve given up on stops at Z3's next look, on its thread.
pub(crate) fn solve(
    problem: &Problem,
    nonlinear: bool,
    budget: Budget<'_>,
) -> Result<Solution, SolveError> {
    /// How long a solve told to stop may take to hand over what it has.
    const GRACE: Duration = Duration::from_millis(10);
    const LOOK: Duration = Duration::from_millis(5);
    let zero = zero_solution(problem);
    if budget.spent() {
        return Err(SolveError::Timeout(Some(zero)));
    }
    let (sender, receiver) = mpsc::channel();
    let stop = Arc::new(AtomicBool::new(false));
    let remaining = budget.remaining();
    let spawned = {
        let (problem, zero) = (problem.clone(), zero.clone());
        let stop = stop.clone();
        std::thread::Builder::new()
            .name("srtr-z3".into())
            .stack_size(crate::syntax::STACK_SIZE)
            .spawn(move || {
                let budget = Budget::new(remaining, Some(&stop));
                let incumbent = |best: &Solution| {
                    let _ = sender.send(Message::Incumbent(best.clone()));
                };
                let result = solve_here(&problem, nonlinear, budget, &zero, &incumbent);
                let _ = sender.send(Message::Done(result));
            })
    };
    if spawned.is_err() {
        // No thread to be had: solve here, as well as Z3 honours the time.
        return solve_here(problem, nonlinear, budget, &zero, &|_| {});
    }
    // The best the solve has found so far, for when it is given up on.
    let mut best = zero;
    // Once the budget is spent: the moment the solve has to hand over.
    let mut grace: Option<Budget<'_>> = None;
    loop {
        let wait = match &grace {
            Some(grace) => grace.remaining(),
            None => LOOK,
        };
        match receiver.recv_timeout(wait) {
            Ok(Message::Done(result)) => return result,
            Ok(Message::Incumbent(solution)) => {
                if solution.objective < best.objective {
                    best = solution;
                }
            }
            Err(mpsc::RecvTimeoutError::Timeout) if grace.is_some() => {
                return Err(SolveError::Timeout(Some(best)));
            }
            Err(mpsc::RecvTimeoutError::Timeout) if budget.spent() => {
                stop.store(true, Ordering::Relaxed);
                grace = Some(Budget::new(GRACE, None));
            }
            Err(mpsc::RecvTimeoutError::Timeout) => {}
            Err(mpsc::RecvTimeoutError::Disconnected) => {
                return Err(SolveError::Failed(
                    "the Z3 solve ended without an answer".into(),
                ));
            }
        }
    }
}

/// What the Z3 thread sends: each better incumbent, then its answer.
enum Message {
    Incumbent(Solution),
    Done(Result<Solution, SolveError>),
}

/// [`solve`] on this thread, with Z3 interrupted when `budget` is spent,
/// from `zero` (δ = 0); `incumbent` hears of each better solution as it is
/// found.
fn solve_here(
    problem: &Problem,
    nonlinear: bool,
    budget: Budget<'_>,
    zero: &Solution,
    incumbent: &dyn Fn(&Solution),
) -> Result<Solution, SolveError> {
    watched(budget, || {
        let Some(encoding) = Encoding::new(problem, Some(&budget))? else {
            return Err(SolveError::Timeout(Some(zero.clone())));
        };
        if nonlinear {
            return encoding.bisect(problem, budget, zero.clone(), false, incumbent);
        }
        // Z3 4.8.12's optimizer is sometimes wrong (notes/toolchain.md): its
        // answer is only a starting point, which the plain solver then proves
        // optimal (no assignment is cheaper) or improves on.
        let start = match encoding.optimize(problem, budget) {
            Ok(solution) if solution.objective < zero.objective => solution,
            Ok(_) | Err(SolveError::Failed(_)) => zero.clone(),
            Err(SolveError::Timeout(_)) => return Err(SolveError::Timeout(Some(zero.clone()))),
        };
        incumbent(&start);
        encoding.bisect(problem, budget, start, true, incumbent)
    })
}

/// Runs `solve` with a watchdog that interrupts Z3 on this thread once the
/// budget is spent (the deadline passes, or the caller cancels): Z3's own
/// `timeout` parameter is honoured late by its optimizer (by 100 ms and
/// more), and it never sees the caller's flag. An interrupt stops only the
/// check running then (`core/tests/timeout.rs` solves again after one).
fn watched<T>(budget: Budget<'_>, solve: impl FnOnce() -> T) -> T {
    const LOOK: Duration = Duration::from_millis(5);
    let context = Context::thread_local();
    let handle = context.handle();
    let finished = AtomicBool::new(false);
    std::thread::scope(|scope| {
        let watchdog = scope.spawn(|| {
            while !finished.load(Ordering::Acquire) {
                if budget.spent() {
                    handle.interrupt();
                    return;
                }
                std::thread::park_timeout(
                    LOOK.min(budget.remaining().max(Duration::from_millis(1))),
                );
            }
        });
        let out = solve();
        finished.store(true, Ordering::Release);
        watchdog.thread().unpark();
        out
    })
}

/// δ = 0 and what it satisfies.
fn zero_solution(problem: &Problem) -> Solution {
    let zero = vec![0.0; problem.params.len()];
    let values = by_id(problem, &problem.values(&zero));
    let satisfied: Vec<bool> = problem
        .corrections
        .iter()
        .map(|f| f.holds(&values))
        .collect();
    Solution {
        objective: problem.objective(&zero, &satisfied),
        deltas: zero,
        satisfied,
        proven_optimal: false,
        lower_bound: 0.0,
    }
}

/// Whether φ alone can hold within the bounds (for explaining corrections a
/// repair leaves violated). `None` when Z3 cannot tell in time.
pub(crate) fn satisfiable_alone(
    problem: &Problem,
    correction: usize,
    timeout: Duration,
) -> Option<bool> {
    // Encode this one correction, not the whole problem.
    let alone = Problem {
        params: problem.params.clone(),
        corrections: vec![problem.corrections.get(correction)?.clone()],
        penalties: vec![problem.penalty(correction)],
    };
    let encoding = Encoding::new(&alone, None).ok()??;
    let solver = Solver::new();
    let mut params = Params::new();
    params.set_u32("timeout", millis(timeout));
    solver.set_params(&params);
    for bound in &encoding.bounds {
        solver.assert(bound);
    }
    solver.assert(&encoding.phis[0]);
    match solver.check() {
        SatResult::Sat => Some(true),
        SatResult::Unsat => Some(false),
        SatResult::Unknown => None,
    }
}

struct Encoding {
    /// δ_p.
    deltas: Vec<Real>,
    /// a_p ≥ |δ_p|.
    abs: Vec<Real>,
    /// Bounds and the definition of a_p.
    bounds: Vec<Bool>,
    phis: Vec<Bool>,
    /// Σ ite(φ_i, 0, H) + Σ w_p·a_p.
    objective: Real,
}

impl Encoding {
    /// The encoding of `problem`; `None` when `budget` is spent before it
    /// is built (building it for thousands of corrections takes a while).
    fn new(problem: &Problem, budget: Option<&Budget<'_>>) -> Result<Option<Encoding>, SolveError> {
        let deltas: Vec<Real> = (0..problem.params.len())
            .map(|i| Real::new_const(format!("d{i}")))
            .collect();
        let abs: Vec<Real> = (0..problem.params.len())
            .map(|i| Real::new_const(format!("a{i}")))
            .collect();
        let mut bounds = Vec::new();
        for (i, p) in problem.params.iter().enumerate() {
            let value = rational(p.value)?;
            let new = Real::add(&[&value, &deltas[i]]);
            if p.lo.is_finite() {
                bounds.push(new.ge(&rational(p.lo)?));
            }
            if p.hi.is_finite() {
                bounds.push(new.le(&rational(p.hi)?));
            }
            bounds.push(abs[i].ge(&deltas[i]));
            bounds.push(abs[i].ge(deltas[i].unary_minus()));
        }
        let current = by_id(problem, &problem.values(&vec![0.0; problem.params.len()]));
        let mut terms = TermBuilder {
            problem,
            deltas: &deltas,
            current: &current,
        };
        let mut phis = Vec::with_capacity(problem.corrections.len());
        for (i, f) in problem.corrections.iter().enumerate() {
            if i % 64 == 63 && budget.is_some_and(Budget::spent) {
                return Ok(None);
            }
            phis.push(terms.formula(f)?);
        }
        let zero = rational(0.0)?;
        let mut parts: Vec<Real> = Vec::with_capacity(phis.len() + problem.params.len() + 1);
        for (phi, h) in phis.iter().zip(&problem.penalties) {
            parts.push(phi.ite(&zero, &rational(*h)?));
        }
        for (i, p) in problem.params.iter().enumerate() {
            parts.push(Real::mul(&[&rational(p.weight)?, &abs[i]]));
        }
        parts.push(zero);
        let objective = Real::add(&parts);
        Ok(Some(Encoding {
            deltas,
            abs,
            bounds,
            phis,
            objective,
        }))
    }

    fn optimize(&self, problem: &Problem, budget: Budget<'_>) -> Result<Solution, SolveError> {
        let optimize = Optimize::new();
        let mut params = Params::new();
        params.set_u32("timeout", millis(budget.remaining()));
        optimize.set_params(&params);
        for bound in &self.bounds {
            optimize.assert(bound);
        }
        optimize.minimize(&self.objective);
        match optimize.check(&[]) {
            SatResult::Sat => {
                let model = optimize
                    .get_model()
                    .ok_or_else(|| SolveError::Failed("Z3 gave no model".into()))?;
                Ok(self.solution(problem, &model, true))
            }
            SatResult::Unsat => Err(SolveError::Failed(
                "Z3 found the bounds contradictory".into(),
            )),
            SatResult::Unknown => {
                let reason = optimize.get_reason_unknown().unwrap_or_default();
                if budget.spent() || reason.contains("timeout") || reason.contains("canceled") {
                    Err(SolveError::Timeout(None))
                } else {
                    Err(SolveError::Failed(format!("Z3 gave up: {reason}")))
                }
            }
        }
    }

    /// Bisection on the objective with the plain solver, from `start`:
    /// each step asks for an assignment with objective at most a target
    /// between the best lower bound and the incumbent. With `proves` (linear
    /// arithmetic, where the solver is complete) the first target is just
    /// below the incumbent, and an `unsat` there proves it optimal.
    fn bisect(
        &self,
        problem: &Problem,
        budget: Budget<'_>,
        start: Solution,
        proves: bool,
        incumbent: &dyn Fn(&Solution),
    ) -> Result<Solution, SolveError> {
        let mut best = start;
        best.proven_optimal = false;
        // `lo` is where the search looks; `proven` only moves on `unsat`,
        // the one answer that bounds the optimum.
        let mut lo = 0.0_f64;
        let mut proven = 0.0_f64;
        let mut first = proves;
        for _ in 0..60 {
            best.lower_bound = proven;
            let hi = best.objective;
            let tolerance = 1e-6 * hi.max(1.0);
            if hi - lo <= tolerance {
                best.proven_optimal = proves;
                // What the search stands on when it claims the optimum.
                proven = if proves { lo } else { proven };
                break;
            }
            if budget.spent() {
                return Err(SolveError::Timeout(Some(best)));
            }
            let target = if first {
                (hi - tolerance).max(lo)
            } else {
                (lo + hi) / 2.0
            };
            first = false;
            let solver = Solver::new();
            let mut params = Params::new();
            params.set_u32("timeout", millis(budget.remaining()));
            solver.set_params(&params);
            for bound in &self.bounds {
                solver.assert(bound);
            }
            for (d, a) in self.deltas.iter().zip(&self.abs) {
                // a_p = |δ_p| exactly, so the objective is the true one.
                solver.assert(Bool::or(&[a.eq(d), a.eq(d.unary_minus())]));
            }
            solver.assert(self.objective.le(&rational(target)?));
            match solver.check() {
                SatResult::Sat => {
                    let model = solver
                        .get_model()
                        .ok_or_else(|| SolveError::Failed("Z3 gave no model".into()))?;
                    let candidate = self.solution(problem, &model, false);
                    if candidate.objective < best.objective {
                        best = candidate;
                        incumbent(&best);
                    } else {
                        // Only f64 rounding of the model separates it from
                        // the target.
                        lo = target;
                    }
                }
                SatResult::Unsat => {
                    lo = target;
                    proven = target;
                }
                SatResult::Unknown => {
                    if budget.spent() {
                        return Err(SolveError::Timeout(Some(best)));
                    }
                    break;
                }
            }
        }
        best.lower_bound = proven;
        Ok(best)
    }

    fn solution(&self, problem: &Problem, model: &Model, proven_optimal: bool) -> Solution {
        let deltas: Vec<f64> = self
            .deltas
            .iter()
            .map(|d| {
                model
                    .eval(d, true)
                    .map(|value| match value.as_rational() {
                        Some((n, d)) if d != 0 => n as f64 / d as f64,
                        _ => value.approx_f64(),
                    })
                    .unwrap_or(0.0)
            })
            .collect();
        let satisfied: Vec<bool> = self
            .phis
            .iter()
            .map(|phi| {
                model
                    .eval(phi, true)
                    .and_then(|b| b.as_bool())
                    .unwrap_or(false)
            })
            .collect();
        Solution {
            objective: problem.objective(&deltas, &satisfied),
            deltas,
            satisfied,
            proven_optimal,
            lower_bound: 0.0,
        }
    }
}

/// Parameter values indexed by [`crate::machine::ParamId`], for
/// [`Formula::holds`].
fn by_id(problem: &Problem, values: &[f64]) -> Vec<f64> {
    let mut out = Vec::new();
    for (p, v) in problem.params.iter().zip(values) {
        let i = p.id.index();
        if out.len() <= i {
            out.resize(i + 1, 0.0);
        }
        out[i] = *v;
    }
    out
}

struct TermBuilder<'a> {
    problem: &'a Problem,
    deltas: &'a [Real],
    /// Current values by parameter id, for margins.
    current: &'a [f64],
}

impl TermBuilder<'_> {
    fn formula(&mut self, f: &Formula) -> Result<Bool, SolveError> {
        Ok(match f {
            Formula::Const(b) => Bool::from_bool(*b),
            Formula::And(parts) => {
                let parts = parts
                    .iter()
                    .map(|p| self.formula(p))
                    .collect::<Result<Vec<_>, _>>()?;
                Bool::and(&parts)
            }
            Formula::Or(parts) => {
                let parts = parts
                    .iter()
                    .map(|p| self.formula(p))
                    .collect::<Result<Vec<_>, _>>()?;
                Bool::or(&parts)
            }
            Formula::Atom(atom) => {
                let (left, right) = (self.term(&atom.left)?, self.term(&atom.right)?);
                let scale = [&atom.left, &atom.right]
                    .iter()
                    .filter_map(|s| formula::value(s, self.current))
                    .fold(1.0_f64, |m, v| m.max(v.abs()));
                let margin = rational(1e-9 * scale)?;
                let strictly_below = |a: &Real, b: &Real| Real::add(&[a, &margin]).le(b);
                match atom.op {
                    Cmp::Lt => strictly_below(&left, &right),
                    Cmp::Le => left.le(&right),
                    Cmp::Eq => left.eq(&right),
                    Cmp::Ne => {
                        Bool::or(&[strictly_below(&left, &right), strictly_below(&right, &left)])
                    }
                }
            }
        })
    }

    fn term(&mut self, sym: &Sym) -> Result<Real, SolveError> {
        Ok(match sym {
            Sym::Num(x) => rational(*x)?,
            Sym::Param(id) => {
                let i = self
                    .problem
                    .params
                    .iter()
                    .position(|p| p.id == *id)
                    .ok_or_else(|| SolveError::Failed("a parameter outside the problem".into()))?;
                Real::add(&[&rational(self.problem.params[i].value)?, &self.deltas[i]])
            }
            Sym::Neg(a) => self.term(a)?.unary_minus(),
            Sym::Binary(op, a, b) => {
                let (a, b) = (self.term(a)?, self.term(b)?);
                match op {
                    BinaryOp::Add => Real::add(&[&a, &b]),
                    BinaryOp::Sub => Real::sub(&[&a, &b]),
                    BinaryOp::Mul => Real::mul(&[&a, &b]),
                    BinaryOp::Div => a.div(&b),
                    _ => return Err(SolveError::Failed("a condition used as a number".into())),
                }
            }
            Sym::Call(builtin, args) => {
                let args = args
                    .iter()
                    .map(|a| self.term(a))
                    .collect::<Result<Vec<_>, _>>()?;
                let min = |a: &Real, b: &Real| a.le(b).ite(a, b);
                let max = |a: &Real, b: &Real| a.ge(b).ite(a, b);
                match (builtin, args.as_slice()) {
                    (Builtin::Abs, [x]) => x.ge(&rational(0.0)?).ite(x, &x.unary_minus()),
                    (Builtin::Min, [a, b]) => min(a, b),
                    (Builtin::Max, [a, b]) => max(a, b),
                    (Builtin::Clamp, [x, lo, hi]) => min(&max(x, lo), hi),
                    _ => {
                        return Err(SolveError::Failed(format!(
                            "`{}` cannot be encoded",
                            builtin.name()
                        )));
                    }
                }
            }
            Sym::Bool(_) | Sym::Not(_) | Sym::Fail(_) => {
                return Err(SolveError::Failed("a condition used as a number".into()));
            }
        })
    }
}

fn millis(duration: Duration) -> u32 {
    duration.as_millis().clamp(1, u32::MAX as u128) as u32
}

/// An f64 as an exact Z3 rational.
fn rational(x: f64) -> Result<Real, SolveError> {
    let (num, den) =
        exact_ratio(x).ok_or_else(|| SolveError::Failed(format!("{x} is not a finite number")))?;
    Real::from_rational_str(&num, &den)
        .ok_or_else(|| SolveError::Failed(format!("Z3 rejected the number {x}")))
}

/// `x` as `numerator / denominator` in decimal integer strings, exactly.
pub(crate) fn exact_ratio(x: f64) -> Option<(String, String)> {
    if !x.is_finite() {
        return None;
    }
    if x == 0.0 {
        return Some(("0".into(), "1".into()));
    }
    let bits = x.to_bits();
    let negative = bits >> 63 == 1;
    let exponent = ((bits >> 52) & 0x7ff) as i32;
    let fraction = bits & ((1u64 << 52) - 1);
    let (mut mantissa, mut exp) = if exponent == 0 {
        (fraction, -1074)
    } else {
        (fraction | (1u64 << 52), exponent - 1075)
    };
    while mantissa & 1 == 0 && exp < 0 {
        mantissa >>= 1;
        exp += 1;
    }
    let sign = if negative { "-" } else { "" };
    Some(if exp >= 0 {
        (
            format!("{sign}{}", times_pow2(mantissa, exp as u32)),
            "1".into(),
        )
    } else {
        (format!("{sign}{mantissa}"), times_pow2(1, (-exp) as u32))
    })
}

/// `m · 2^k` in decimal.
fn times_pow2(m: u64, k: u32) -> String {
    // Little-endian base-10^9 limbs.
    const BASE: u64 = 1_000_000_000;
    let mut limbs = vec![m % BASE, (m / BASE) % BASE, m / BASE / BASE];
    for _ in 0..k {
        let mut carry = 0;
        for limb in &mut limbs {
            let v = *limb * 2 + carry;
            *limb = v % BASE;
            carry = v / BASE;
        }
        if carry > 0 {
            limbs.push(carry);
        }
    }
    while limbs.len() > 1 && limbs.last() == Some(&0) {
        limbs.pop();
    }
    let mut out = String::new();
    for (i, limb) in limbs.iter().rev().enumerate() {
        if i == 0 {
            out.push_str(&limb.to_string());
        } else {
            out.push_str(&format!("{limb:09}"));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ratios_are_exact() {
        assert_eq!(exact_ratio(0.5), Some(("1".into(), "2".into())));
        assert_eq!(exact_ratio(-80.0), Some(("-80".into(), "1".into())));
        assert_eq!(
            exact_ratio(3.0e20),
            Some(("300000000000000000000".into(), "1".into()))
        );
        let (n, d) = exact_ratio(0.1).expect("finite");
        assert_eq!(n, "3602879701896397");
        assert_eq!(d, "36028797018963968");
        assert_eq!(exact_ratio(f64::NAN), None);
    }
}
