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

/// What a kept timestep whose outcome changes costs, as a fraction of H
/// (SPEC §4.2).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum KeepWeight {
    /// Corrections and kept timesteps weigh by the share of the recorded
    /// behaviour each stands for: see [`KeepWeight::resolve`].
    #[default]
    Auto,
    /// This fraction of H for every kept timestep.
    Fixed(f64),
}

impl KeepWeight {
    /// The fraction of H one kept timestep costs, with `corrections`
    /// corrections and `kept` kept timesteps. "auto": the kept timesteps
    /// together weigh [`AUTO_KEEP_SHARE`] of what the corrections together
    /// weigh, so that the weight of what worked grows with the evidence of
    /// what went wrong and neither drowns the other however many of each
    /// there are; no kept timestep weighs more than a correction.
    /// docs/repair.md gives the measurements behind the rule.
    pub fn resolve(self, corrections: usize, kept: usize) -> f64 {
        match self {
            KeepWeight::Fixed(w) => w,
            KeepWeight::Auto if kept == 0 => 1.0,
            KeepWeight::Auto => {
                (AUTO_KEEP_SHARE * corrections.max(1) as f64 / kept as f64).min(1.0)
            }
        }
    }
}

/// What the kept timesteps together weigh beside the corrections together
/// under `keep_weight = "auto"`: of the shares measured on Figure 7 (3 %,
/// 10 %, 30 %, 100 %, 300 %), 3 % was never worse than no keep at any
/// number of corrections and the best at 30 and 40 (docs/results.md).
pub const AUTO_KEEP_SHARE: f64 = 0.03;

impl fmt::Display for KeepWeight {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            KeepWeight::Auto => f.write_str("auto"),
            KeepWeight::Fixed(w) => write!(f, "{}", crate::number::format_number(*w)),
        }
    }
}

impl FromStr for KeepWeight {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        if s == "auto" {
            return Ok(KeepWeight::Auto);
        }
        match s.parse::<f64>() {
            Ok(w) if w.is_finite() && w > 0.0 => Ok(KeepWeight::Fixed(w)),
            _ => Err(format!(
                "expected `auto` or a positive finite number, found `{s}`"
            )),
        }
    }
}

/// Where a repair puts the parameters it changes (SPEC §4.2).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Placement {
    /// The least change: the paper's.
    #[default]
    Edge,
    /// The point of the region the least change found (the same evidence
    /// satisfied) farthest from its boundary in the cost's metric.
    Center,
}

impl Placement {
    pub const ALL: [Placement; 2] = [Placement::Edge, Placement::Center];

    pub fn as_str(self) -> &'static str {
        match self {
            Placement::Edge => "edge",
            Placement::Center => "center",
        }
    }
}

impl fmt::Display for Placement {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl FromStr for Placement {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Placement::ALL
            .into_iter()
            .find(|p| p.as_str() == s)
            .ok_or_else(|| format!("expected `edge` or `center`, found `{s}`"))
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
    /// What a kept timestep that changes costs, as a fraction of H.
    pub keep_weight: KeepWeight,
    pub placement: Placement,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            penalty: 1.0,
            cost: CostMode::Absolute,
            timeout_ms: 10_000,
            keep_weight: KeepWeight::Auto,
            placement: Placement::Edge,
        }
    }
}

mod boxes;
mod budget;
mod chunks;
pub mod formula;
mod impact;
mod linear;
mod place;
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

/// What a correction says the transition function should return.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Expect {
    /// This state (`expect`).
    State(StateId),
    /// Any state but these (`expect_not`).
    Not(Vec<StateId>),
}

impl Expect {
    pub fn accepts(&self, state: StateId) -> bool {
        match self {
            Expect::State(s) => *s == state,
            Expect::Not(not) => !not.contains(&state),
        }
    }

    /// The state expected, for `expect`.
    pub fn state(&self) -> Option<StateId> {
        match self {
            Expect::State(s) => Some(*s),
            Expect::Not(_) => None,
        }
    }
}

impl From<StateId> for Expect {
    fn from(state: StateId) -> Expect {
        Expect::State(state)
    }
}

/// One correction: at trace element `t` of `trace`, the transition function
/// should return what `expected` accepts.
#[derive(Clone, Debug, PartialEq)]
pub struct CorrectionInput {
    pub trace: String,
    pub t: u64,
    pub env: Env,
    pub expected: Expect,
}

/// One kept timestep (`[[keep]]`, SPEC §4.2): at trace element `t` of
/// `trace` the machine did right, and should go on returning, with the new
/// values, what it returns with the current ones.
#[derive(Clone, Debug, PartialEq)]
pub struct KeepInput {
    pub trace: String,
    pub t: u64,
    pub env: Env,
}

/// For one trace, how many of its kept timesteps the repair weighed and how
/// many of them return another state with the new values.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct KeepCount {
    pub trace: String,
    pub kept: usize,
    /// The kept timesteps whose outcome changes, in order.
    pub changed: Vec<u64>,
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
    pub expected: Expect,
    /// What the machine returns with the old values, and with the new.
    pub before: StateId,
    pub after: StateId,
    pub satisfied: bool,
    pub unsatisfied: Option<Unsatisfied>,
    /// For a satisfied correction whose atoms bound one parameter each:
    /// how far, in the cost's units (Σ w_p·|Δp| of the cheapest move), the
    /// values are from the nearest edge of the region where it holds.
    /// Infinite when no change of the repairable parameters breaks it.
    pub margin: Option<f64>,
    /// The residual it was encoded from; `None` when the budget ran out
    /// before it was formed (the repair then changes nothing).
    pub residual: Option<Residual>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Repair {
    pub status: Status,
    pub changes: Vec<Change>,
    /// Every parameter's value after the repair, by [`ParamId`].
    pub values: Vec<f64>,
    pub corrections: Vec<CorrectionOutcome>,
    /// The kept timesteps, per trace in the order first named.
    pub keeps: Vec<KeepCount>,
    /// The fraction of H a kept timestep that changes costs.
    pub keep_weight: f64,
    /// Σ H·[violated] + Σ H·keep_weight·[kept changes] + Σ w_p·|δ_p| at
    /// the reported values.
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
    repair_keeping(machine, repairability, corrections, &[], options, cancel)
}

/// [`repair_cancellable`] with kept timesteps (SPEC §4.2): each is one more
/// piece of evidence, worth H·keep_weight, that the machine goes on
/// returning there what it returns now. A keep at a corrected timestep is
/// dropped (the correction replaces it).
pub fn repair_keeping(
    machine: &Machine,
    repairability: &Repairabilities,
    corrections: &[CorrectionInput],
    keeps: &[KeepInput],
    options: &Options,
    cancel: Option<&AtomicBool>,
) -> Result<Repair, RepairError> {
    let budget = Budget::new(Duration::from_millis(options.timeout_ms), cancel);
    let mut encoded = encode(machine, repairability, corrections, keeps, options, budget)?;
    // The report owns them: moved, not copied, into its outcomes.
    let residuals = std::mem::take(&mut encoded.residuals);
    let evidence = Evidence {
        corrections,
        keeps,
        encoded: &encoded,
    };
    // Verification evaluates every piece of evidence a few times after the
    // solve: the engines stop early enough to leave it that.
    let pieces = encoded.problem.corrections.len().min(u32::MAX as usize) as u32;
    if !encoded.complete {
        // The budget ran out while the evidence was being encoded: nothing
        // is solved, and the current values are what the report gives.
        let solved = Solved {
            engine: Engine::None,
            solution: None,
            timed_out: true,
            boxes: None,
        };
        let verified = encoded.unchanged();
        let solve_ms = budget.elapsed().as_secs_f64() * 1000.0;
        return Ok(report(
            &evidence, residuals, &solved, verified, solve_ms, budget,
        ));
    }
    let solved = solve(&encoded, budget.reserve(VERIFY_PER_CORRECTION * pieces));
    let solve_ms = budget.elapsed().as_secs_f64() * 1000.0;
    let mut verified = verify(machine, &evidence, &solved);
    if options.placement == Placement::Center
        && let Some(boxes) = &solved.boxes
        && let Some(centered) = place::center(
            &encoded.problem,
            boxes,
            &verified.satisfied,
            &verified.values,
            encoded.reach,
        )
    {
        // The same evidence must hold in f64, or the edge stays.
        let centered = assess(machine, &evidence, centered, verified.proven_optimal);
        let keeps_all = verified
            .satisfied
            .iter()
            .zip(&centered.satisfied)
            .all(|(edge, center)| !edge || *center);
        if keeps_all {
            verified = centered;
        }
    }
    Ok(report(
        &evidence, residuals, &solved, verified, solve_ms, budget,
    ))
}

/// What rounding and verifying the answer takes per correction, at most
/// (measured: about 7 µs with 40,000 fig3 corrections).
const VERIFY_PER_CORRECTION: Duration = Duration::from_micros(10);

/// Corrections few enough to encode on one thread (a residual is a few
/// microseconds; a thread costs tens).
const ENCODE_CHUNK: usize = 2_000;

/// Residuals formed between two looks at the budget while encoding (a few
/// hundred microseconds).
const ENCODE_LOOK: usize = 64;

/// Encodes `items` on every core: `form` for each while the budget lasts
/// (looking at it every [`ENCODE_LOOK`] items), `rest` for each once it is
/// spent. With how many were formed, and whether all were.
fn encode_within<T: Sync, R: Send>(
    items: &[T],
    budget: Budget<'_>,
    form: impl Fn(&T) -> R + Sync,
    rest: impl Fn(&T) -> R + Sync,
) -> (Vec<Vec<R>>, usize) {
    let chunks = chunks::map(items, ENCODE_CHUNK, |chunk| {
        let mut out = Vec::with_capacity(chunk.len());
        for (k, item) in chunk.iter().enumerate() {
            if k % ENCODE_LOOK == 0 && budget.spent() {
                out.extend(chunk[k..].iter().map(&rest));
                return (out, k);
            }
            out.push(form(item));
        }
        (out, chunk.len())
    });
    let mut formed = 0;
    let out = chunks
        .into_iter()
        .map(|(out, n)| {
            formed += n;
            out
        })
        .collect();
    (out, formed)
}

/// The corrections and the kept timesteps as a [`Problem`], with what the
/// machine does now. The problem's evidence is the corrections, in order,
/// then the kept timesteps that some change of the parameters could break.
struct Encoded {
    /// The current value of every parameter, by id.
    old: Vec<f64>,
    /// What the machine returns at each correction with `old`.
    before: Vec<StateId>,
    /// By correction; `None` for those the budget left unencoded.
    residuals: Vec<Option<Residual>>,
    problem: Problem,
    /// Whether every piece of evidence was encoded before the budget ran
    /// out; when not, `problem` is incomplete and must not be solved.
    complete: bool,
    /// How many residuals (of corrections and kept timesteps) were formed:
    /// the budget's own account of how promptly encoding stopped.
    #[cfg_attr(not(test), expect(dead_code, reason = "read by the tests"))]
    formed: usize,
    /// For each kept timestep in the problem (after the corrections): its
    /// index into the keeps and the state it keeps.
    weighed: Vec<(usize, StateId)>,
    /// Per trace, in the order first named: the kept timesteps counted.
    kept: Vec<(String, usize)>,
    /// The fraction of H a kept timestep costs.
    keep_weight: f64,
    /// How far (in the cost's units) the repair may move the parameters:
    /// the kept timesteps left out of the problem hold within it.
    reach: f64,
    nonlinear: bool,
    /// The objective of changing nothing, and which evidence holds then.
    objective_unchanged: f64,
    holds_now: Vec<bool>,
}

impl Encoded {
    /// The current values, as the evaluator found them while encoding:
    /// what a repair whose budget ran out before its solve reports.
    fn unchanged(&self) -> Verified {
        Verified {
            values: self.old.clone(),
            after: self.before.iter().copied().map(Some).collect(),
            satisfied: self.holds_now.clone(),
            objective: self.objective_unchanged,
            proven_optimal: false,
        }
    }
}

/// The evidence a repair weighs, by its index in the problem.
struct Evidence<'a> {
    corrections: &'a [CorrectionInput],
    keeps: &'a [KeepInput],
    encoded: &'a Encoded,
}

impl Evidence<'_> {
    fn len(&self) -> usize {
        self.encoded.problem.corrections.len()
    }

    fn env(&self, i: usize) -> &Env {
        match i.checked_sub(self.corrections.len()) {
            None => &self.corrections[i].env,
            Some(k) => &self.keeps[self.encoded.weighed[k].0].env,
        }
    }

    fn accepts(&self, i: usize, state: StateId) -> bool {
        match i.checked_sub(self.corrections.len()) {
            None => self.corrections[i].expected.accepts(state),
            Some(k) => self.encoded.weighed[k].1 == state,
        }
    }

    /// Whether piece `i` holds with `values`: a run-time error satisfies
    /// nothing.
    fn holds(&self, machine: &Machine, values: &[f64], i: usize) -> bool {
        eval::next_state(machine, values, self.env(i)).is_ok_and(|s| self.accepts(i, s))
    }
}

fn encode(
    machine: &Machine,
    repairability: &Repairabilities,
    corrections: &[CorrectionInput],
    keeps: &[KeepInput],
    options: &Options,
    budget: Budget<'_>,
) -> Result<Encoded, RepairError> {
    let old = machine.param_values();
    let symbolic = |id: ParamId| repairability.is_repairable(id);
    // A residual each, on every core, while the budget lasts; what the
    // machine does now at each in any case. The first error in the
    // corrections' order is the one reported.
    fn error(c: &CorrectionInput) -> impl Fn(EvalError) -> RepairError + '_ {
        move |error| RepairError {
            trace: c.trace.clone(),
            t: c.t,
            error,
        }
    }
    let (encoded, mut formed) = encode_within(
        corrections,
        budget,
        |c| {
            let before = eval::next_state(machine, &old, &c.env).map_err(error(c))?;
            let residual =
                residual::residual(machine, &old, &symbolic, &c.env).map_err(error(c))?;
            let formula = formula::returns_any(&residual, &|s| c.expected.accepts(s));
            Ok((before, Some(residual), formula))
        },
        |c| {
            let before = eval::next_state(machine, &old, &c.env).map_err(error(c))?;
            Ok((before, None, Formula::Const(false)))
        },
    );
    let mut complete = formed == corrections.len();
    let mut residuals = Vec::with_capacity(corrections.len());
    let mut before = Vec::with_capacity(corrections.len());
    let mut formulas: Vec<Formula> = Vec::with_capacity(corrections.len());
    for result in encoded.into_iter().flatten() {
        let (b, r, f) = result?;
        before.push(b);
        residuals.push(r);
        formulas.push(f);
    }
    // The kept timesteps: a correction at the same timestep replaces the
    // keep; one the machine fails at now keeps nothing; one that no change
    // an optimum can make breaks is counted but not weighed. No optimum
    // costs more than changing nothing, which keeps all of them and leaves
    // the violated corrections violated, so none moves p further than
    // reach / w_p (twice that for the center placement, which may move a
    // parameter as far again; it stays within that).
    let violated_now = before
        .iter()
        .zip(corrections)
        .filter(|(b, c)| !c.expected.accepts(**b))
        .count();
    let reach = screening_reach(options, violated_now);
    // Each parameter's reachable values, once, by id.
    let ranges: Vec<(f64, f64)> = machine
        .params
        .iter()
        .map(|p| {
            let bounds = p.bounds.map(|b| (b.lo, b.hi));
            let r = reach / weight(options.cost, p.value, bounds);
            let r = r + 1e-9 * r.abs().max(1.0);
            let (lo, hi) = bounds.unwrap_or((f64::NEG_INFINITY, f64::INFINITY));
            ((p.value - r).max(lo), (p.value + r).min(hi))
        })
        .collect();
    let range = |id: ParamId| ranges.get(id.index()).copied();
    let corrected: std::collections::HashSet<(&str, u64)> = corrections
        .iter()
        .map(|c| (c.trace.as_str(), c.t))
        .collect();
    let indices: Vec<usize> = (0..keeps.len()).collect();
    // Once the budget is spent a kept timestep is only counted: with the
    // current values, which are then the answer, it holds.
    let count = |&index: &usize| {
        let k = &keeps[index];
        let counted = !corrected.contains(&(k.trace.as_str(), k.t))
            && eval::next_state(machine, &old, &k.env).is_ok();
        counted.then_some((index, None))
    };
    let (encoded_keeps, formed_keeps) = encode_within(
        &indices,
        if complete { budget } else { budget.share(0.0) },
        |&index| {
            let k = &keeps[index];
            if corrected.contains(&(k.trace.as_str(), k.t)) {
                return None;
            }
            let state = eval::next_state(machine, &old, &k.env).ok()?;
            let residual = residual::residual(machine, &old, &symbolic, &k.env).ok()?;
            let formula = formula::returns(&residual, state);
            let formula = if formula.holds_throughout(&range) {
                Formula::Const(true)
            } else {
                formula
            };
            // What the problem asks of it, here on every core: the
            // parameters it mentions and whether it multiplies them.
            let piece = (!matches!(formula, Formula::Const(_))).then(|| KeptPiece {
                index,
                state,
                params: formula.params(),
                nonlinear: is_nonlinear(&formula),
                formula,
            });
            Some((index, piece))
        },
        count,
    );
    complete &= formed_keeps == keeps.len();
    formed += formed_keeps;
    let encoded_keeps: Vec<Vec<(usize, Option<KeptPiece>)>> = encoded_keeps
        .into_iter()
        .map(|chunk| chunk.into_iter().flatten().collect())
        .collect();
    let mut kept: Vec<(String, usize)> = Vec::new();
    let mut pieces: Vec<KeptPiece> = Vec::new();
    for (index, piece) in encoded_keeps.into_iter().flatten() {
        let trace = &keeps[index].trace;
        match kept.iter_mut().rev().find(|(name, _)| name == trace) {
            Some((_, n)) => *n += 1,
            None => kept.push((trace.clone(), 1)),
        }
        pieces.extend(piece);
    }
    let kept_total: usize = kept.iter().map(|(_, n)| n).sum();
    let keep_weight = options.keep_weight.resolve(corrections.len(), kept_total);
    // Kept timesteps on parameters that no correction moves, directly or
    // through other kept timesteps, hold where they are: they leave the
    // problem (counted, never changed).
    // Spent while encoding: the problem is never solved, so what it would
    // ask of the parameters is not worked out.
    let correction_params: Vec<Vec<ParamId>> = if complete {
        formulas.iter().map(Formula::params).collect()
    } else {
        Vec::new()
    };
    relevant_keeps(&correction_params, &mut pieces);
    let mut penalties = vec![options.penalty; formulas.len()];
    penalties.resize(formulas.len() + pieces.len(), options.penalty * keep_weight);
    // The parameters any evidence mentions; the others keep δ = 0.
    let mut ids: Vec<ParamId> = correction_params
        .iter()
        .chain(pieces.iter().map(|p| &p.params))
        .flatten()
        .copied()
        .collect();
    ids.sort();
    ids.dedup();
    let nonlinear =
        complete && (pieces.iter().any(|p| p.nonlinear) || formulas.iter().any(is_nonlinear));
    let weighed: Vec<(usize, StateId)> = pieces.iter().map(|p| (p.index, p.state)).collect();
    formulas.extend(pieces.into_iter().map(|p| p.formula));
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
        penalties,
    };
    let mut unchanged: Vec<bool> = before
        .iter()
        .zip(corrections)
        .map(|(b, c)| c.expected.accepts(*b))
        .collect();
    unchanged.resize(problem.corrections.len(), true);
    let objective_unchanged = problem.objective(&vec![0.0; problem.params.len()], &unchanged);
    Ok(Encoded {
        holds_now: unchanged,
        old,
        before,
        residuals,
        problem,
        complete,
        formed,
        weighed,
        kept,
        keep_weight,
        reach,
        nonlinear,
        objective_unchanged,
    })
}

/// How far (in the cost's units) a repair may move the parameters, at
/// most: the objective of changing nothing with `violated` corrections
/// violated, twice that for the center placement.
fn screening_reach(options: &Options, violated: usize) -> f64 {
    let edge = options.penalty * violated as f64;
    match options.placement {
        Placement::Edge => edge,
        Placement::Center => 2.0 * edge,
    }
}

/// A kept timestep some change of the parameters could break, as the
/// problem weighs it.
struct KeptPiece {
    /// Into the keeps.
    index: usize,
    /// What the machine returns there now, and must go on returning.
    state: StateId,
    formula: Formula,
    /// The parameters `formula` mentions, and whether it multiplies them.
    params: Vec<ParamId>,
    nonlinear: bool,
}

/// Drops the kept timesteps whose parameters no correction reaches: of the
/// groups of parameters that the evidence links, only those holding a
/// parameter some correction mentions can move. `corrections` are the
/// parameters each correction mentions.
fn relevant_keeps(corrections: &[Vec<ParamId>], pieces: &mut Vec<KeptPiece>) {
    let mut moved: Vec<ParamId> = corrections.iter().flatten().copied().collect();
    moved.sort();
    moved.dedup();
    // The common case: every kept timestep is on parameters some
    // correction mentions, and all of them count.
    if pieces
        .iter()
        .flat_map(|p| &p.params)
        .all(|id| moved.binary_search(id).is_ok())
    {
        return;
    }
    let mut ids: Vec<ParamId> = moved
        .iter()
        .chain(pieces.iter().flat_map(|p| &p.params))
        .copied()
        .collect();
    ids.sort();
    ids.dedup();
    let dims = |params: &Vec<ParamId>| -> Vec<usize> {
        params
            .iter()
            .filter_map(|id| ids.binary_search(id).ok())
            .collect()
    };
    let links: Vec<Vec<usize>> = corrections
        .iter()
        .chain(pieces.iter().map(|p| &p.params))
        .map(dims)
        .collect();
    let (groups, group_of) = problem::groups(ids.len(), links.iter().map(|l| l.iter().copied()));
    let mut moves = vec![false; groups.len()];
    for &d in links[..corrections.len()].iter().flatten() {
        moves[group_of[d]] = true;
    }
    let mut relevant = links[corrections.len()..]
        .iter()
        .map(|link| link.iter().any(|&d| moves[group_of[d]]));
    pieces.retain(|_| relevant.next().unwrap_or(false));
}

/// Whether a formula multiplies or divides parameters.
fn is_nonlinear(formula: &Formula) -> bool {
    formula
        .atoms()
        .iter()
        .any(|a| has_product(&a.left) || has_product(&a.right))
}

/// What the solver claims.
struct Solved {
    engine: Engine,
    /// `None` when the solver failed or timed out without an answer.
    solution: Option<Solution>,
    timed_out: bool,
    /// The evidence as boxes, when every atom bounds one parameter: for
    /// margins and the center placement.
    boxes: Option<Vec<Vec<boxes::Bx>>>,
}

fn solve(encoded: &Encoded, budget: Budget<'_>) -> Solved {
    let problem = &encoded.problem;
    // Spent before the engine could start: nothing is solved.
    let spent = || Solved {
        engine: Engine::None,
        solution: None,
        timed_out: true,
        boxes: None,
    };
    let boxes = if encoded.nonlinear {
        None
    } else {
        match boxes::boxes_within(problem, budget) {
            Some(boxes) => boxes,
            None => return spent(),
        }
    };
    // The polyhedra when the boxes do not do, within the budget too.
    let polyhedra = if boxes.is_some() || encoded.nonlinear || problem.params.is_empty() {
        None
    } else {
        match linear::polyhedra_within(problem, budget) {
            Some(polyhedra) => polyhedra,
            None => return spent(),
        }
    };
    if budget.spent() {
        return spent();
    }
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
        let reach = encoded.objective_unchanged;
        let within = boxes::within_reach(problem, boxes, reach);
        (Engine::Thresholds, boxes::solve(problem, &within, budget))
    } else if let Some(polyhedra) = &polyhedra {
        (Engine::Linear, linear::solve(problem, polyhedra, budget))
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
        boxes,
    }
}

/// The values to report, checked by the evaluator.
struct Verified {
    /// Every parameter, by id.
    values: Vec<f64>,
    /// What the machine returns at each correction with `values` (`None`
    /// for a run-time error, which satisfies nothing).
    after: Vec<Option<StateId>>,
    /// By piece of evidence in the problem (corrections, then kept
    /// timesteps): whether it holds with `values`.
    satisfied: Vec<bool>,
    objective: f64,
    proven_optimal: bool,
}

/// `values` checked by the evaluator against every piece of evidence.
fn assess(
    machine: &Machine,
    evidence: &Evidence<'_>,
    values: Vec<f64>,
    proven_optimal: bool,
) -> Verified {
    let problem = &evidence.encoded.problem;
    let after: Vec<Option<StateId>> = evidence
        .corrections
        .iter()
        .map(|c| eval::next_state(machine, &values, &c.env).ok())
        .collect();
    let kept = evidence.corrections.len()..evidence.len();
    let kept: Vec<usize> = kept.collect();
    let held = chunks::map(&kept, ENCODE_CHUNK, |chunk| {
        chunk
            .iter()
            .map(|&i| evidence.holds(machine, &values, i))
            .collect::<Vec<bool>>()
    });
    let satisfied: Vec<bool> = after
        .iter()
        .zip(evidence.corrections)
        .map(|(a, c)| a.is_some_and(|s| c.expected.accepts(s)))
        .chain(held.into_iter().flatten())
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
        satisfied,
        proven_optimal,
    }
}

/// Rounds the solver's answer and re-checks it; never returns something
/// worse than changing nothing (a claim that does not survive the concrete
/// re-check falls back to the unrounded optimum, then to the current values).
fn verify(machine: &Machine, evidence: &Evidence<'_>, solved: &Solved) -> Verified {
    let encoded = evidence.encoded;
    let problem = &encoded.problem;
    let unchanged = || {
        let mut v = assess(machine, evidence, encoded.old.clone(), false);
        v.objective = v.objective.min(encoded.objective_unchanged);
        v
    };
    let Some(solution) = &solved.solution else {
        return unchanged();
    };
    let rounded = assess(
        machine,
        evidence,
        round_and_verify(machine, evidence, solution),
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
    let exact = assess(machine, evidence, exact, solution.proven_optimal);
    if exact.objective <= encoded.objective_unchanged {
        exact
    } else {
        unchanged()
    }
}

fn report(
    evidence: &Evidence<'_>,
    residuals: Vec<Option<Residual>>,
    solved: &Solved,
    verified: Verified,
    solve_ms: f64,
    budget: Budget<'_>,
) -> Repair {
    let encoded = evidence.encoded;
    let corrections = evidence.corrections;
    let Verified {
        values,
        after,
        satisfied,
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
    let deltas: Vec<f64> = encoded
        .problem
        .params
        .iter()
        .map(|p| values[p.id.index()] - p.value)
        .collect();
    let outcomes: Vec<CorrectionOutcome> = corrections
        .iter()
        .zip(residuals)
        .enumerate()
        .map(|(i, (c, residual))| {
            let satisfied = satisfied[i];
            let unsatisfied = (!satisfied).then(|| match &residual {
                // Spent while encoding: nothing was weighed, so nothing
                // explains why it stays violated.
                Some(_) if !encoded.complete => Unsatisfied::Unexplained,
                Some(residual) => explain(&encoded.problem, solved.engine, i, residual, explaining),
                None => Unsatisfied::Unexplained,
            });
            let margin = satisfied
                .then(|| {
                    let boxes = solved.boxes.as_ref()?;
                    Some(place::margin(&encoded.problem, &boxes[i], &deltas))
                })
                .flatten();
            CorrectionOutcome {
                trace: c.trace.clone(),
                t: c.t,
                expected: c.expected.clone(),
                before: encoded.before[i],
                after: after[i].unwrap_or(encoded.before[i]),
                satisfied,
                unsatisfied,
                margin,
                residual,
            }
        })
        .collect();
    let mut keeps: Vec<KeepCount> = encoded
        .kept
        .iter()
        .map(|(trace, kept)| KeepCount {
            trace: trace.clone(),
            kept: *kept,
            changed: Vec::new(),
        })
        .collect();
    for (k, &(index, _)) in encoded.weighed.iter().enumerate() {
        if !satisfied[corrections.len() + k] {
            let keep = &evidence.keeps[index];
            if let Some(count) = keeps.iter_mut().find(|c| c.trace == keep.trace) {
                count.changed.push(keep.t);
            }
        }
    }
    for count in &mut keeps {
        count.changed.sort_unstable();
    }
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
        keeps,
        keep_weight: encoded.keep_weight,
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
fn round_and_verify(machine: &Machine, evidence: &Evidence<'_>, solution: &Solution) -> Vec<f64> {
    let problem = &evidence.encoded.problem;
    let old = &evidence.encoded.old;
    let candidates: Vec<Vec<f64>> = problem
        .params
        .iter()
        .zip(&solution.deltas)
        .map(|(p, d)| verify::candidates(p.value, *d, p.lo, p.hi))
        .collect();
    let mut choice = vec![0usize; candidates.len()];
    let must_hold: Vec<usize> = (0..evidence.len())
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
        let failing: Vec<usize> = chunks::map(&must_hold, ENCODE_CHUNK, |chunk| {
            chunk
                .iter()
                .copied()
                .filter(|&i| !evidence.holds(machine, &values, i))
                .collect::<Vec<usize>>()
        })
        .concat();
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
            boxes::Alone::Cost(cost) if cost >= problem.penalty(i) => {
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
