//! Repair: from residuals and corrections to verified new parameter values
//! (SPEC §4).

use std::fmt;
use std::str::FromStr;

/// How a parameter's change is weighed in the objective (SPEC §4).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum CostMode {
    /// `w_p = 1`: the paper's cost.
    #[default]
    Absolute,
    /// `w_p = 1 / max(|P(p)|, 0.001)`.
    Relative,
    /// `w_p = 1 / (HI_p - LO_p)`, relative for parameters without bounds.
    Range,
}

impl CostMode {
    pub const ALL: [CostMode; 3] = [CostMode::Absolute, CostMode::Relative, CostMode::Range];

    pub fn as_str(self) -> &'static str {
        match self {
            CostMode::Absolute => "absolute",
            CostMode::Relative => "relative",
            CostMode::Range => "range",
        }
    }
}

impl fmt::Display for CostMode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl FromStr for CostMode {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        CostMode::ALL
            .into_iter()
            .find(|mode| mode.as_str() == s)
            .ok_or_else(|| format!("expected `absolute`, `relative` or `range`, found `{s}`"))
    }
}

/// The knobs of one repair, as `[repair]` in `srtr.toml` and the flags of
/// `srtr repair` set them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Options {
    /// H: what leaving one correction violated costs.
    pub penalty: f64,
    pub cost: CostMode,
    pub timeout_ms: u64,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            penalty: 1.0,
            cost: CostMode::Absolute,
            timeout_ms: 10_000,
        }
    }
}

mod boxes;
mod budget;
mod chunks;
pub mod formula;
mod impact;
mod linear;
pub mod policy;
pub mod problem;
mod simplex;
mod smt;
mod verify;

use std::sync::atomic::AtomicBool;
use std::time::Duration;

use crate::eval::{self, Env, EvalError};
use crate::machine::{Machine, ParamId, StateId};
use crate::repairability::Repairabilities;
use crate::residual::{self, Residual};
use budget::Budget;
use formula::Formula;
pub use impact::{Impact, ImpactCount};
pub use policy::Writable;
use problem::{Problem, ProblemParam, Solution, SolveError};

/// One correction: at trace element `t` of `trace`, the transition function
/// should return `expected`.
#[derive(Clone, Debug, PartialEq)]
pub struct CorrectionInput {
    pub trace: String,
    pub t: u64,
    pub env: Env,
    pub expected: StateId,
}

/// What came of a repair.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Status {
    /// New parameter values; at least one changed.
    Repaired,
    /// The best values are the current ones.
    Unchanged,
    /// Corrections are violated and none of them can hold: each is
    /// impossible or impossible within the bounds.
    Infeasible,
    /// The solver ran out of time; the values are the best found, if any.
    Timeout,
}

impl Status {
    pub fn as_str(self) -> &'static str {
        match self {
            Status::Repaired => "repaired",
            Status::Unchanged => "unchanged",
            Status::Infeasible => "infeasible",
            Status::Timeout => "timeout",
        }
    }
}

/// Which solver answered.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Engine {
    /// No correction mentions a repairable parameter.
    None,
    /// The exact threshold solver (every atom bounds one parameter).
    Thresholds,
    /// The exact engine for linear problems (atoms linear in the δ's,
    /// through `abs`, `min`, `max` and `clamp`).
    Linear,
    /// Z3's optimizer on the linear encoding.
    Z3Optimize,
    /// Bisection with Z3's solver on a nonlinear encoding.
    Z3Bisection,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Change {
    pub param: ParamId,
    pub old: f64,
    pub new: f64,
}

/// Why a correction is violated after the repair.
#[derive(Clone, Debug, PartialEq)]
pub enum Unsatisfied {
    /// No path of the residual returns the expected state (or every such
    /// path is contradictory); these are the states it can return.
    Impossible { can_return: Vec<StateId> },
    /// It could hold, but not with the parameters inside their bounds.
    OutsideBounds,
    /// Satisfying it alone needs a change costing `cost` (Σ w_p·|δ_p|),
    /// at least the penalty H: the optimum leaves it violated.
    CostsMoreThanPenalty { cost: f64 },
    /// Alone it would cost only `cost`, less than the penalty, so the
    /// optimum leaves it violated for the sake of other corrections.
    Conflicts { cost: f64 },
    /// It could hold alone, but the optimum leaves it violated: it costs
    /// more than the penalty or conflicts with other corrections (the SMT
    /// route does not tell which).
    NotWorthIt,
    /// The budget ran out before the question could be put to Z3: a
    /// timeout is honoured, and the report says so rather than guess.
    Unexplained,
}

#[derive(Clone, Debug, PartialEq)]
pub struct CorrectionOutcome {
    pub trace: String,
    pub t: u64,
    pub expected: StateId,
    /// What the machine returns with the old values, and with the new.
    pub before: StateId,
    pub after: StateId,
    pub satisfied: bool,
    pub unsatisfied: Option<Unsatisfied>,
    /// The residual it was encoded from.
    pub residual: Residual,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Repair {
    pub status: Status,
    pub changes: Vec<Change>,
    /// Every parameter's value after the repair, by [`ParamId`].
    pub values: Vec<f64>,
    pub corrections: Vec<CorrectionOutcome>,
    /// Σ H·[violated] + Σ w_p·|δ_p| at the reported values.
    pub objective: f64,
    /// The objective of leaving everything unchanged.
    pub objective_unchanged: f64,
    pub solve_ms: f64,
    pub engine: Engine,
    pub proven_optimal: bool,
    /// The best proven bound on the optimum's objective: `objective -
    /// lower_bound` is the gap still open (the rounding's slack, when
    /// `proven_optimal`).
    pub lower_bound: f64,
    /// Whether the problem had products of parameters.
    pub nonlinear: bool,
}

/// A correction that cannot be evaluated at all.
#[derive(Clone, Debug, PartialEq)]
pub struct RepairError {
    pub trace: String,
    pub t: u64,
    pub error: EvalError,
}

impl std::fmt::Display for RepairError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} t={}: {}", self.trace, self.t, self.error)
    }
}

impl std::error::Error for RepairError {}

/// The weight of a parameter's change under `cost`.
pub fn weight(cost: CostMode, value: f64, bounds: Option<(f64, f64)>) -> f64 {
    let relative = 1.0 / value.abs().max(0.001);
    match (cost, bounds) {
        (CostMode::Absolute, _) => 1.0,
        (CostMode::Relative, _) => relative,
        (CostMode::Range, Some((lo, hi))) if hi > lo => 1.0 / (hi - lo),
        (CostMode::Range, _) => relative,
    }
}

/// Repairs `machine`'s parameters from `corrections` (SPEC §4): residuals
/// and their formulas, the solver, then rounding checked by the evaluator.
pub fn repair(
    machine: &Machine,
    repairability: &Repairabilities,
    corrections: &[CorrectionInput],
    options: &Options,
) -> Result<Repair, RepairError> {
    repair_cancellable(machine, repairability, corrections, options, None)
}

/// [`repair`], stopping early (as on a timeout: the best values found so
/// far, `Status::Timeout`) once `cancel` is set. The exact solver looks at
/// the flag as often as at the clock; Z3 between its checks.
pub fn repair_cancellable(
    machine: &Machine,
    repairability: &Repairabilities,
    corrections: &[CorrectionInput],
    options: &Options,
    cancel: Option<&AtomicBool>,
) -> Result<Repair, RepairError> {
    let budget = Budget::new(Duration::from_millis(options.timeout_ms), cancel);
    let encoded = encode(machine, repairability, corrections, options)?;
    // Verification evaluates every correction a few times after the
    // solve: the engines stop early enough to leave it that.
    let verification = VERIFY_PER_CORRECTION * corrections.len().min(u32::MAX as usize) as u32;
    let solved = solve(&encoded, budget.reserve(verification));
    let solve_ms = budget.elapsed().as_secs_f64() * 1000.0;
    let verified = verify(machine, &encoded, &solved, corrections);
    Ok(report(
        &encoded,
        &solved,
        verified,
        corrections,
        solve_ms,
        budget,
    ))
}

/// What rounding and verifying the answer takes per correction, at most
/// (measured: about 7 µs with 40,000 fig3 corrections).
const VERIFY_PER_CORRECTION: Duration = Duration::from_micros(10);

/// Corrections few enough to encode on one thread (a residual is a few
/// microseconds; a thread costs tens).
const ENCODE_CHUNK: usize = 2_000;

/// The corrections as a [`Problem`], with what the machine does now.
struct Encoded {
    /// The current value of every parameter, by id.
    old: Vec<f64>,
    /// What the machine returns at each correction with `old`.
    before: Vec<StateId>,
    residuals: Vec<Residual>,
    problem: Problem,
    nonlinear: bool,
    /// The objective of changing nothing.
    objective_unchanged: f64,
}

fn encode(
    machine: &Machine,
    repairability: &Repairabilities,
    corrections: &[CorrectionInput],
    options: &Options,
) -> Result<Encoded, RepairError> {
    let old = machine.param_values();
    let symbolic = |id: ParamId| repairability.is_repairable(id);
    // A residual each, on every core; the first error in the corrections'
    // order is the one reported.
    let encoded = chunks::map(corrections, ENCODE_CHUNK, |chunk| {
        let mut out = Vec::with_capacity(chunk.len());
        for c in chunk {
            let error = |error| RepairError {
                trace: c.trace.clone(),
                t: c.t,
                error,
            };
            let before = eval::next_state(machine, &old, &c.env).map_err(error)?;
            let residual = residual::residual(machine, &old, &symbolic, &c.env).map_err(error)?;
            let formula = formula::returns(&residual, c.expected);
            out.push((before, residual, formula));
        }
        Ok(out)
    });
    let mut residuals = Vec::with_capacity(corrections.len());
    let mut before = Vec::with_capacity(corrections.len());
    let mut formulas: Vec<Formula> = Vec::with_capacity(corrections.len());
    for chunk in encoded {
        for (b, r, f) in chunk? {
            before.push(b);
            residuals.push(r);
            formulas.push(f);
        }
    }
    // The parameters any correction mentions; the others keep δ = 0.
    let mut ids: Vec<ParamId> = formulas.iter().flat_map(Formula::params).collect();
    ids.sort();
    ids.dedup();
    let nonlinear = formulas.iter().any(|f| {
        f.atoms()
            .iter()
            .any(|a| has_product(&a.left) || has_product(&a.right))
    });
    let problem = Problem {
        params: ids
            .iter()
            .map(|&id| {
                let p = machine.param(id);
                let bounds = p.bounds.map(|b| (b.lo, b.hi));
                ProblemParam {
                    id,
                    value: p.value,
                    lo: bounds.map_or(f64::NEG_INFINITY, |b| b.0),
                    hi: bounds.map_or(f64::INFINITY, |b| b.1),
                    weight: weight(options.cost, p.value, bounds),
                }
            })
            .collect(),
        corrections: formulas,
        penalty: options.penalty,
    };
    let unchanged: Vec<bool> = before
        .iter()
        .zip(corrections)
        .map(|(b, c)| *b == c.expected)
        .collect();
    let objective_unchanged = problem.objective(&vec![0.0; problem.params.len()], &unchanged);
    Ok(Encoded {
        old,
        before,
        residuals,
        problem,
        nonlinear,
        objective_unchanged,
    })
}

/// What the solver claims.
struct Solved {
    engine: Engine,
    /// `None` when the solver failed or timed out without an answer.
    solution: Option<Solution>,
    timed_out: bool,
}

fn solve(encoded: &Encoded, budget: Budget<'_>) -> Solved {
    let problem = &encoded.problem;
    let boxes = if encoded.nonlinear {
        None
    } else {
        boxes::boxes_of(problem)
    };
    let (engine, result) = if problem.params.is_empty() {
        let satisfied = problem.corrections.iter().map(|f| f.holds(&[])).collect();
        let solution = Solution {
            deltas: Vec::new(),
            satisfied,
            objective: encoded.objective_unchanged,
            proven_optimal: true,
            lower_bound: encoded.objective_unchanged,
        };
        (Engine::None, Ok(solution))
    } else if let Some(boxes) = &boxes {
        (Engine::Thresholds, boxes::solve(problem, boxes, budget))
    } else if let Some(polyhedra) = (!encoded.nonlinear)
        .then(|| linear::polyhedra_of(problem))
        .flatten()
    {
        (Engine::Linear, linear::solve(problem, &polyhedra, budget))
    } else if encoded.nonlinear {
        (Engine::Z3Bisection, smt::solve(problem, true, budget))
    } else {
        (Engine::Z3Optimize, smt::solve(problem, false, budget))
    };
    let (solution, timed_out) = match result {
        Ok(solution) => (Some(solution), false),
        Err(SolveError::Timeout(best)) => (best, true),
        Err(SolveError::Failed(_)) => (None, false),
    };
    Solved {
        engine,
        solution,
        timed_out,
    }
}

/// The values to report, checked by the evaluator.
struct Verified {
    /// Every parameter, by id.
    values: Vec<f64>,
    /// What the machine returns at each correction with `values` (`None`
    /// for a run-time error, which satisfies nothing).
    after: Vec<Option<StateId>>,
    objective: f64,
    proven_optimal: bool,
}

/// Rounds the solver's answer and re-checks it; never returns something
/// worse than changing nothing (a claim that does not survive the concrete
/// re-check falls back to the unrounded optimum, then to the current values).
fn verify(
    machine: &Machine,
    encoded: &Encoded,
    solved: &Solved,
    corrections: &[CorrectionInput],
) -> Verified {
    let problem = &encoded.problem;
    let assess = |values: Vec<f64>, proven_optimal: bool| {
        let after: Vec<Option<StateId>> = corrections
            .iter()
            .map(|c| eval::next_state(machine, &values, &c.env).ok())
            .collect();
        let satisfied: Vec<bool> = after
            .iter()
            .zip(corrections)
            .map(|(a, c)| *a == Some(c.expected))
            .collect();
        let deltas: Vec<f64> = problem
            .params
            .iter()
            .map(|p| values[p.id.index()] - p.value)
            .collect();
        Verified {
            objective: problem.objective(&deltas, &satisfied),
            values,
            after,
            proven_optimal,
        }
    };
    let unchanged = || {
        let mut v = assess(encoded.old.clone(), false);
        v.objective = v.objective.min(encoded.objective_unchanged);
        v
    };
    let Some(solution) = &solved.solution else {
        return unchanged();
    };
    let rounded = assess(
        round_and_verify(machine, &encoded.old, problem, solution, corrections),
        solution.proven_optimal,
    );
    if rounded.objective <= encoded.objective_unchanged {
        return rounded;
    }
    // Rounding may cost more than a small penalty is worth.
    let mut exact = encoded.old.clone();
    for (p, d) in problem.params.iter().zip(&solution.deltas) {
        exact[p.id.index()] = p.value + d;
    }
    let exact = assess(exact, solution.proven_optimal);
    if exact.objective <= encoded.objective_unchanged {
        exact
    } else {
        unchanged()
    }
}

fn report(
    encoded: &Encoded,
    solved: &Solved,
    verified: Verified,
    corrections: &[CorrectionInput],
    solve_ms: f64,
    budget: Budget<'_>,
) -> Repair {
    let Verified {
        values,
        after,
        objective,
        proven_optimal,
    } = verified;
    // After a timeout the budget is spent: explanations that would ask Z3
    // again say so rather than run past it.
    let explaining = if solved.timed_out {
        budget.share(0.0)
    } else {
        budget
    };
    let outcomes: Vec<CorrectionOutcome> = corrections
        .iter()
        .enumerate()
        .map(|(i, c)| {
            let satisfied = after[i] == Some(c.expected);
            let unsatisfied = (!satisfied).then(|| {
                explain(
                    &encoded.problem,
                    solved.engine,
                    i,
                    &encoded.residuals[i],
                    explaining,
                )
            });
            CorrectionOutcome {
                trace: c.trace.clone(),
                t: c.t,
                expected: c.expected,
                before: encoded.before[i],
                after: after[i].unwrap_or(encoded.before[i]),
                satisfied,
                unsatisfied,
                residual: encoded.residuals[i].clone(),
            }
        })
        .collect();
    let old = &encoded.old;
    let changes: Vec<Change> = encoded
        .problem
        .params
        .iter()
        .filter(|p| values[p.id.index()] != old[p.id.index()])
        .map(|p| Change {
            param: p.id,
            old: old[p.id.index()],
            new: values[p.id.index()],
        })
        .collect();
    let status = if solved.timed_out {
        Status::Timeout
    } else if !changes.is_empty() {
        Status::Repaired
    } else if outcomes.iter().any(|o| !o.satisfied)
        && outcomes.iter().all(|o| {
            matches!(
                o.unsatisfied,
                None | Some(Unsatisfied::Impossible { .. } | Unsatisfied::OutsideBounds)
            )
        })
    {
        Status::Infeasible
    } else {
        Status::Unchanged
    };
    Repair {
        status,
        changes,
        values,
        corrections: outcomes,
        objective,
        objective_unchanged: encoded.objective_unchanged,
        solve_ms,
        engine: solved.engine,
        proven_optimal,
        lower_bound: solved
            .solution
            .as_ref()
            .map_or(0.0, |s| s.lower_bound)
            .max(0.0)
            .min(objective),
        nonlinear: encoded.nonlinear,
    }
}

fn has_product(sym: &residual::Sym) -> bool {
    // Piecewise functions are linear with case splits; products and
    // divisions by parameters are not.
    fn product(sym: &residual::Sym) -> bool {
        use crate::syntax::ast::BinaryOp;
        use residual::Sym;
        match sym {
            Sym::Binary(op @ (BinaryOp::Mul | BinaryOp::Div), a, b) => {
                let mut left = Vec::new();
                let mut right = Vec::new();
                formula::collect_params(a, &mut left);
                formula::collect_params(b, &mut right);
                (!right.is_empty() && (*op == BinaryOp::Div || !left.is_empty()))
                    || product(a)
                    || product(b)
            }
            Sym::Binary(_, a, b) => product(a) || product(b),
            Sym::Neg(a) | Sym::Not(a) => product(a),
            Sym::Call(_, args) => args.iter().any(|a| product(a)),
            _ => false,
        }
    }
    // The walk first: it allocates nothing on the common path. The linear
    // form then forgives products that cancel (`(p - p) * p`).
    product(sym) && formula::linear(sym).is_none()
}

/// The reported values: the shortest verified decimals (see [`verify`]).
fn round_and_verify(
    machine: &Machine,
    old: &[f64],
    problem: &Problem,
    solution: &Solution,
    corrections: &[CorrectionInput],
) -> Vec<f64> {
    let candidates: Vec<Vec<f64>> = problem
        .params
        .iter()
        .zip(&solution.deltas)
        .map(|(p, d)| verify::candidates(p.value, *d, p.lo, p.hi))
        .collect();
    let mut choice = vec![0usize; candidates.len()];
    let must_hold: Vec<usize> = (0..corrections.len())
        .filter(|&i| solution.satisfied.get(i).copied().unwrap_or(false))
        .collect();
    let mentions: Vec<Vec<usize>> = problem
        .corrections
        .iter()
        .map(|f| {
            f.params()
                .iter()
                .filter_map(|id| problem.params.iter().position(|p| p.id == *id))
                .collect()
        })
        .collect();
    let values_for = |choice: &[usize]| {
        let mut values = old.to_vec();
        for (dim, p) in problem.params.iter().enumerate() {
            values[p.id.index()] = candidates[dim][choice[dim]];
        }
        values
    };
    let max_rounds: usize = candidates.iter().map(Vec::len).sum::<usize>() + 1;
    for _ in 0..max_rounds {
        let values = values_for(&choice);
        let failing: Vec<usize> = must_hold
            .iter()
            .copied()
            .filter(|&i| {
                eval::next_state(machine, &values, &corrections[i].env).ok()
                    != Some(corrections[i].expected)
            })
            .collect();
        if failing.is_empty() {
            return values;
        }
        let mut advanced = false;
        for i in failing {
            for &dim in &mentions[i] {
                if choice[dim] + 1 < candidates[dim].len() {
                    choice[dim] += 1;
                    advanced = true;
                }
            }
        }
        if !advanced {
            break;
        }
    }
    // Nothing shorter verifies: report the optimum itself; corrections it
    // does not satisfy in f64 are reported as violated.
    let last: Vec<usize> = candidates.iter().map(|c| c.len() - 1).collect();
    values_for(&last)
}

/// Why correction `i` is violated after the repair.
fn explain(
    problem: &Problem,
    engine: Engine,
    i: usize,
    residual: &Residual,
    budget: Budget<'_>,
) -> Unsatisfied {
    let impossible = || Unsatisfied::Impossible {
        can_return: residual.returnable_states(),
    };
    if problem.corrections[i] == Formula::Const(false) {
        return impossible();
    }
    // The exact engines say what a correction needs alone; Z3 for the rest.
    let alone = match engine {
        Engine::Thresholds => boxes::alone(problem, i),
        // Linear programs, one per polyhedron: within the budget.
        Engine::Linear if !budget.spent() => linear::alone(problem, i),
        _ => None,
    };
    if let Some(alone) = alone {
        return match alone {
            boxes::Alone::Contradictory => impossible(),
            boxes::Alone::OutsideBounds => Unsatisfied::OutsideBounds,
            boxes::Alone::Cost(cost) if cost >= problem.penalty => {
                Unsatisfied::CostsMoreThanPenalty { cost }
            }
            boxes::Alone::Cost(cost) => Unsatisfied::Conflicts { cost },
        };
    }
    // Only what is left of the budget: a timeout is honoured.
    let time = budget.remaining();
    if time.is_zero() || budget.cancelled() {
        return Unsatisfied::Unexplained;
    }
    match smt::satisfiable_alone(problem, i, time) {
        Some(false) => {
            let mut unbounded = problem.clone();
            for p in &mut unbounded.params {
                p.lo = f64::NEG_INFINITY;
                p.hi = f64::INFINITY;
            }
            let time = budget.remaining();
            if time.is_zero() || budget.cancelled() {
                return Unsatisfied::Unexplained;
            }
            match smt::satisfiable_alone(&unbounded, i, time) {
                Some(false) => impossible(),
                _ => Unsatisfied::OutsideBounds,
            }
        }
        _ => Unsatisfied::NotWorthIt,
    }
}

/// xorshift64*: a fixed, dependency-free stream of numbers for the solvers'
/// generated problems.
#[cfg(test)]
pub(crate) struct TestRng(pub u64);

#[cfg(test)]
impl TestRng {
    pub(crate) fn below(&mut self, n: u64) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 32) % n
    }

    pub(crate) fn int(&mut self, lo: i64, hi: i64) -> f64 {
        (lo + self.below((hi - lo + 1) as u64) as i64) as f64
    }
}

#[cfg(test)]
mod tests;
