//! The exact engine for linear problems (SPEC §4.1): atoms linear in the
//! δ's, through sums, multiples, `abs`, `min`, `max` and `clamp` of them.
//!
//! Each φ_i becomes a union of closed polyhedra in δ-space (piecewise
//! functions split into their pieces, strict comparisons given the SMT
//! encoding's margin). Every row of them bounds one linear form: a
//! coordinate δ_d, or a direction over several (`maxDist + slack`). The
//! optimum of `Σ H·[δ ∉ φ_i] + Σ w_p·|δ_p|` is then found by branch and
//! bound over boxes in the space of those forms, group by group of linked
//! parameters:
//!
//! - a box is bounded below by the cost of its cheapest point (a small
//!   linear program, [`super::simplex`], when its bounds on the forms cut
//!   δ's box) plus H for every correction no polyhedron of which meets the
//!   box, raised by the cheapest point where each of the corrections that
//!   point misses most holds;
//! - that point is also a candidate, and when it satisfies every
//!   correction still open the box is solved;
//! - a box with few open corrections is solved exactly: for each way of
//!   satisfying them (one polyhedron each, or leaving it violated) a small
//!   linear program gives the cheapest point;
//! - otherwise the box is split at the threshold of a row that the point
//!   violates, on the row's form, which decides that row on both sides.
//!
//! The start box is finite: a change costing more than the objective of
//! changing nothing is never better. The box with the least bound goes
//! first, so the search examines only boxes whose bound is below the
//! optimum; every few boxes it follows the newest instead, whose points
//! are the incumbents an answer cut short reports. Tests compare the
//! optimum with Z3's.

use super::boxes;
use super::budget::Budget;
use super::chunks;
use super::formula::{self, Cmp, Formula, Linear};
use super::problem::{Problem, ProblemParam, Solution, SolveError, groups};
use super::simplex::{self, Lp};
use crate::builtins::Builtin;
use crate::machine::ParamId;
use crate::residual::Sym;
use crate::syntax::ast::BinaryOp;

/// `Σ coeffs·δ ≤ rhs` over dimensions of δ-space, sorted by dimension;
/// `coeffs` is `scale` times the direction of linear form `form` (see
/// [`Polyhedra::forms`]), so the row says `scale · y_form ≤ rhs`.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Row {
    coeffs: Vec<(usize, f64)>,
    rhs: f64,
    form: usize,
    scale: f64,
    /// Σ |coeffs|.
    norm: f64,
}

/// The corrections' polyhedra, and the linear forms their rows bound.
///
/// The search runs over boxes in the space of these forms, not of δ: every
/// row bounds one form, so a split at a row's threshold decides the row
/// exactly on both sides, where a box of δ-space meets a slanted row in
/// its corner and must be cut again and again along it. Forms `0..dims`
/// are the coordinates δ_d themselves; the others are the distinct
/// directions of rows over two or more parameters (`maxDist + slack`),
/// each scaled so that its first coefficient is 1.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Polyhedra {
    corrections: Vec<Vec<Poly>>,
    forms: Vec<Vec<(usize, f64)>>,
}

/// A conjunction of rows: a closed convex polyhedron (empty: everywhere).
pub(crate) type Poly = Vec<Row>;

/// Most polyhedra one correction may expand to, and most pieces one
/// piecewise expression may; beyond them the problem goes to Z3.
const MAX_POLYS: usize = 64;
const MAX_PIECES: usize = 16;

/// Open corrections few enough to solve a box by enumeration: at most this
/// many ways of satisfying them.
const LEAF_WAYS: usize = 64;

/// Most open corrections the boxes waiting may hold in all for the search
/// to go best first (64 MB); beyond, it goes depth first.
const BEST_FIRST_STORED: usize = 1 << 24;

/// Open corrections few enough to scan on one thread.
const SCAN_CHUNK: usize = 4_000;

/// Most forms a group's rows may bound for [`Search::relax`] to try the
/// thresholds relaxation, and most parameters a group may have for the
/// change of coordinates ([`Thresholds`]).
const RELAXED_FORMS: usize = 4;

/// One box in this many is the newest rather than the least bound.
const DIVE_EVERY: u64 = 4;

/// How many of the corrections a box's nearest point misses have their
/// cheapest point in the box computed, for its bound.
const ALONE: usize = 4;

/// The polyhedra of each correction, when every atom is piecewise linear
/// and the expansion stays small. `None` sends the problem elsewhere.
#[cfg(test)]
pub(crate) fn polyhedra_of(problem: &Problem) -> Option<Polyhedra> {
    polyhedra_one_by_one(problem, || false).flatten()
}

/// [`polyhedra_of`] while the budget lasts (looking at it every 1,024
/// corrections): `None` once it is spent.
pub(crate) fn polyhedra_within(problem: &Problem, budget: Budget<'_>) -> Option<Option<Polyhedra>> {
    polyhedra_one_by_one(problem, || budget.spent())
}

fn polyhedra_one_by_one(problem: &Problem, spent: impl Fn() -> bool) -> Option<Option<Polyhedra>> {
    let current = current_values(problem);
    let encoder = Encoder {
        problem,
        current: &current,
    };
    let mut corrections: Vec<Vec<Poly>> = Vec::with_capacity(problem.corrections.len());
    for (i, f) in problem.corrections.iter().enumerate() {
        if i % 1_024 == 0 && spent() {
            return None;
        }
        let Some(polys) = encoder.dnf(f) else {
            return Some(None);
        };
        corrections.push(polys);
    }
    let forms = assign_forms(problem.params.len(), &mut corrections);
    let bounds = bounds_box(problem, forms.len());
    for polys in &mut corrections {
        polys.retain(|poly| meets(poly, &bounds));
    }
    Some(Some(Polyhedra { corrections, forms }))
}

/// The current values by parameter id, for the margins.
fn current_values(problem: &Problem) -> Vec<f64> {
    let mut current = Vec::new();
    for p in &problem.params {
        let i = p.id.index();
        if current.len() <= i {
            current.resize(i + 1, 0.0);
        }
        current[i] = p.value;
    }
    current
}

/// What correction `i` needs on its own, as [`boxes::alone`] says it of
/// threshold problems: the cheapest point of each of its polyhedra, by
/// linear programs. `None` when it is not piecewise linear or a program
/// gave no answer (the caller asks Z3).
pub(crate) fn alone(problem: &Problem, i: usize) -> Option<boxes::Alone> {
    let current = current_values(problem);
    let encoder = Encoder {
        problem,
        current: &current,
    };
    let polys = encoder.dnf(&problem.corrections[i])?;
    if polys.is_empty() {
        return Some(boxes::Alone::Contradictory);
    }
    // The least cost over its polyhedra, within the bounds or not.
    let least = |bounded: bool| -> Option<Option<f64>> {
        let mut best: Option<f64> = None;
        for poly in &polys {
            if let Some(cost) = cheapest_alone(problem, poly, bounded)? {
                best = Some(best.map_or(cost, |b| b.min(cost)));
            }
        }
        Some(best)
    };
    Some(match least(true)? {
        Some(cost) => boxes::Alone::Cost(cost),
        None => match least(false)? {
            Some(_) => boxes::Alone::OutsideBounds,
            None => boxes::Alone::Contradictory,
        },
    })
}

/// The cheapest point of a polyhedron (within the bounds when `bounded`):
/// `Some(None)` when it has none, `None` when the program gave no answer
/// or one that fails a row. Each dimension a row mentions is `u - v` with
/// `u, v ≥ 0`, so nothing needs a box.
fn cheapest_alone(problem: &Problem, poly: &Poly, bounded: bool) -> Option<Option<f64>> {
    let mut dims: Vec<usize> = poly
        .iter()
        .flat_map(|r| r.coeffs.iter().map(|c| c.0))
        .collect();
    dims.sort_unstable();
    dims.dedup();
    let column = |d: usize| dims.binary_search(&d).unwrap_or(0);
    let n = 2 * dims.len();
    let c: Vec<f64> = dims
        .iter()
        .flat_map(|&d| [problem.params[d].weight; 2])
        .collect();
    let mut a: Vec<Vec<f64>> = Vec::new();
    let mut b: Vec<f64> = Vec::new();
    let mut push = |terms: &[(usize, f64)], rhs: f64| {
        let mut r = vec![0.0; n];
        for &(d, coeff) in terms {
            let j = column(d);
            r[2 * j] += coeff;
            r[2 * j + 1] -= coeff;
        }
        a.push(r);
        b.push(rhs);
    };
    for row in poly {
        push(&row.coeffs, row.rhs);
    }
    if bounded {
        for &d in &dims {
            let (lo, hi) = problem.delta_bounds(d);
            if hi.is_finite() {
                push(&[(d, 1.0)], hi);
            }
            if lo.is_finite() {
                push(&[(d, -1.0)], -lo);
            }
        }
    }
    match simplex::minimize(&c, &a, &b) {
        Lp::Optimal(cost, x) => {
            let mut point = vec![0.0; problem.params.len()];
            for (j, &d) in dims.iter().enumerate() {
                point[d] = x[2 * j] - x[2 * j + 1];
            }
            holds_at(poly, &point).then_some(Some(cost))
        }
        Lp::Infeasible => Some(None),
        Lp::Unknown => None,
    }
}

/// Gives every row its form (see [`Polyhedra`]); returns the forms.
fn assign_forms(dims: usize, corrections: &mut [Vec<Poly>]) -> Vec<Vec<(usize, f64)>> {
    let mut forms: Vec<Vec<(usize, f64)>> = (0..dims).map(|d| vec![(d, 1.0)]).collect();
    let mut index: std::collections::HashMap<Vec<(usize, u64)>, usize> = Default::default();
    for row in corrections.iter_mut().flatten().flatten() {
        let first = row.coeffs[0].1;
        row.scale = first;
        if let [(d, _)] = row.coeffs[..] {
            row.form = d;
            continue;
        }
        let direction: Vec<(usize, f64)> =
            row.coeffs.iter().map(|&(d, a)| (d, a / first)).collect();
        let key = direction.iter().map(|&(d, a)| (d, a.to_bits())).collect();
        row.form = *index.entry(key).or_insert_with(|| {
            forms.push(direction);
            forms.len() - 1
        });
    }
    forms
}

/// The bounds on δ, with every other form free.
fn bounds_box(problem: &Problem, forms: usize) -> Region {
    let (mut lo, mut hi): (Vec<f64>, Vec<f64>) = (0..problem.params.len())
        .map(|d| problem.delta_bounds(d))
        .unzip();
    lo.resize(forms, f64::NEG_INFINITY);
    hi.resize(forms, f64::INFINITY);
    Region {
        dims: problem.params.len(),
        lo,
        hi,
    }
}

/// One piece of a piecewise-linear expression: its value where every
/// condition (`≤ 0`) holds.
#[derive(Clone, Debug)]
struct Piece {
    when: Vec<Linear>,
    value: Linear,
}

struct Encoder<'a> {
    problem: &'a Problem,
    /// Current values by parameter id, for margins.
    current: &'a [f64],
}

impl Encoder<'_> {
    fn dnf(&self, f: &Formula) -> Option<Vec<Poly>> {
        Some(match f {
            Formula::Const(true) => vec![Vec::new()],
            Formula::Const(false) => Vec::new(),
            Formula::Atom(atom) => {
                let (left, right) = (pieces(&atom.left)?, pieces(&atom.right)?);
                // The same margin as the SMT encoding.
                let scale = [&atom.left, &atom.right]
                    .iter()
                    .filter_map(|s| formula::value(s, self.current))
                    .fold(1.0_f64, |m, v| m.max(v.abs()));
                let margin = 1e-9 * scale;
                let mut out = Vec::new();
                for l in &left {
                    for r in &right {
                        let when: Vec<Linear> = l.when.iter().chain(&r.when).cloned().collect();
                        let d = l.value.clone().add(r.value.clone(), -1.0);
                        let mut shapes: Vec<Vec<(Linear, f64)>> = match atom.op {
                            Cmp::Lt => vec![vec![(d, margin)]],
                            Cmp::Le => vec![vec![(d, 0.0)]],
                            Cmp::Eq => vec![vec![(d.clone(), 0.0), (d.scale(-1.0), 0.0)]],
                            Cmp::Ne => {
                                vec![vec![(d.clone(), margin)], vec![(d.scale(-1.0), margin)]]
                            }
                        };
                        for shape in &mut shapes {
                            shape.extend(when.iter().map(|w| (w.clone(), 0.0)));
                            if let Some(poly) = self.poly(shape)? {
                                out.push(poly);
                            }
                        }
                        if out.len() > MAX_POLYS {
                            return None;
                        }
                    }
                }
                out
            }
            Formula::Or(parts) => {
                let mut out = Vec::new();
                for part in parts {
                    out.extend(self.dnf(part)?);
                    if out.len() > MAX_POLYS {
                        return None;
                    }
                }
                out
            }
            Formula::And(parts) => {
                let mut out: Vec<Poly> = vec![Vec::new()];
                for part in parts {
                    let part = self.dnf(part)?;
                    let mut next = Vec::new();
                    for a in &out {
                        for b in &part {
                            next.push(a.iter().chain(b).cloned().collect());
                        }
                    }
                    if next.len() > MAX_POLYS {
                        return None;
                    }
                    out = next;
                    if out.is_empty() {
                        break;
                    }
                }
                out
            }
        })
    }

    /// `L + margin ≤ 0` for each `(L, margin)` over parameters, as rows
    /// over δ; `Some(None)` when a constant row fails.
    fn poly(&self, shape: &[(Linear, f64)]) -> Option<Option<Poly>> {
        let mut rows = Vec::with_capacity(shape.len());
        for (l, margin) in shape {
            // Σ a·(P + δ) + c + m ≤ 0  ⇔  Σ a·δ ≤ -(c + m + Σ a·P)
            let mut rhs = -(l.constant + margin);
            let mut coeffs = Vec::with_capacity(l.coeffs.len());
            for &(id, a) in &l.coeffs {
                let dim = self.problem.params.iter().position(|p| p.id == id)?;
                rhs -= a * self.problem.params[dim].value;
                coeffs.push((dim, a));
            }
            if !rhs.is_finite() || coeffs.iter().any(|(_, a)| !a.is_finite()) {
                return None;
            }
            if coeffs.is_empty() {
                if rhs < 0.0 {
                    return Some(None);
                }
                continue;
            }
            coeffs.sort_by_key(|c| c.0);
            // The form is given once every row is known.
            let norm = coeffs.iter().map(|c| c.1.abs()).sum();
            rows.push(Row {
                coeffs,
                rhs,
                form: usize::MAX,
                scale: 1.0,
                norm,
            });
        }
        Some(Some(rows))
    }
}

/// The pieces of a numeric expression, or `None` when it is not piecewise
/// linear in the parameters (or has too many pieces).
fn pieces(sym: &Sym) -> Option<Vec<Piece>> {
    if let Some(value) = formula::linear(sym) {
        return Some(vec![Piece {
            when: Vec::new(),
            value,
        }]);
    }
    let out = match sym {
        Sym::Neg(a) => pieces(a)?
            .into_iter()
            .map(|p| Piece {
                value: p.value.scale(-1.0),
                ..p
            })
            .collect(),
        Sym::Binary(op @ (BinaryOp::Add | BinaryOp::Sub), a, b) => {
            let sign = if *op == BinaryOp::Add { 1.0 } else { -1.0 };
            combine(&pieces(a)?, &pieces(b)?, |x, y| Some(x.add(y, sign)))?
        }
        Sym::Binary(BinaryOp::Mul, a, b) => combine(&pieces(a)?, &pieces(b)?, |x, y| {
            if x.coeffs.is_empty() {
                Some(y.scale(x.constant))
            } else if y.coeffs.is_empty() {
                Some(x.scale(y.constant))
            } else {
                None
            }
        })?,
        Sym::Binary(BinaryOp::Div, a, b) => combine(&pieces(a)?, &pieces(b)?, |x, y| {
            (y.coeffs.is_empty() && y.constant != 0.0).then(|| x.scale(1.0 / y.constant))
        })?,
        Sym::Call(builtin, args) => match (builtin, args.as_slice()) {
            (Builtin::Abs, [x]) => {
                let mut out = Vec::new();
                for p in pieces(x)? {
                    let negated = p.value.clone().scale(-1.0);
                    out.push(Piece {
                        when: with(&p.when, negated.clone()),
                        value: p.value.clone(),
                    });
                    out.push(Piece {
                        when: with(&p.when, p.value),
                        value: negated,
                    });
                }
                out
            }
            (Builtin::Min, [a, b]) => extreme(&pieces(a)?, &pieces(b)?, true),
            (Builtin::Max, [a, b]) => extreme(&pieces(a)?, &pieces(b)?, false),
            (Builtin::Clamp, [x, lo, hi]) => {
                let low = extreme(&pieces(x)?, &pieces(lo)?, false);
                extreme(&low, &pieces(hi)?, true)
            }
            _ => return None,
        },
        _ => return None,
    };
    (out.len() <= MAX_PIECES).then_some(out)
}

fn with(when: &[Linear], condition: Linear) -> Vec<Linear> {
    let mut out = when.to_vec();
    out.push(condition);
    out
}

fn combine(
    a: &[Piece],
    b: &[Piece],
    value: impl Fn(Linear, Linear) -> Option<Linear>,
) -> Option<Vec<Piece>> {
    let mut out = Vec::with_capacity(a.len() * b.len());
    for x in a {
        for y in b {
            out.push(Piece {
                when: x.when.iter().chain(&y.when).cloned().collect(),
                value: value(x.value.clone(), y.value.clone())?,
            });
        }
    }
    Some(out)
}

/// `min(a, b)` (or `max`) piece by piece: `a` where `a - b ≤ 0`, `b` where
/// `b - a ≤ 0` (for `max`, the other way round).
fn extreme(a: &[Piece], b: &[Piece], min: bool) -> Vec<Piece> {
    let mut out = Vec::with_capacity(2 * a.len() * b.len());
    for x in a {
        for y in b {
            let when: Vec<Linear> = x.when.iter().chain(&y.when).cloned().collect();
            let x_first = x.value.clone().add(y.value.clone(), -1.0);
            let x_first = if min { x_first } else { x_first.scale(-1.0) };
            out.push(Piece {
                when: with(&when, x_first.clone()),
                value: x.value.clone(),
            });
            out.push(Piece {
                when: with(&when, x_first.scale(-1.0)),
                value: y.value.clone(),
            });
        }
    }
    out
}

/// A box in the space of the forms: `[lo, hi]` on every form, the first
/// `dims` of which are δ's coordinates (so those make a box of δ-space).
#[derive(Clone, Debug, PartialEq)]
struct Region {
    dims: usize,
    lo: Vec<f64>,
    hi: Vec<f64>,
}

impl Region {
    /// The point of δ's box nearest 0 (it may lie outside the bounds on the
    /// other forms: its cost bounds the region's from below).
    fn nearest(&self) -> Vec<f64> {
        self.lo[..self.dims]
            .iter()
            .zip(&self.hi[..self.dims])
            .map(|(&lo, &hi)| 0.0_f64.clamp(lo, hi))
            .collect()
    }
}

/// The range of a row's left side over a box: its form's bounds, narrowed
/// by interval arithmetic over δ's box when the form is not a coordinate.
fn range(row: &Row, region: &Region) -> (f64, f64) {
    let (x, y) = (
        row.scale * region.lo[row.form],
        row.scale * region.hi[row.form],
    );
    let (min, max) = (x.min(y), x.max(y));
    if row.form < region.dims {
        return (min, max);
    }
    let (imin, imax) = row.coeffs.iter().fold((0.0, 0.0), |(min, max), &(d, a)| {
        let (x, y) = (a * region.lo[d], a * region.hi[d]);
        (min + x.min(y), max + x.max(y))
    });
    (min.max(imin), max.min(imax))
}

/// How far below its right side a row must reach to count as failing
/// everywhere in a box: f64 sums of a few terms are this exact.
fn tolerance(row: &Row) -> f64 {
    1e-12 * row.rhs.abs().max(1.0)
}

/// Whether a polyhedron can meet the box (each row alone can).
fn meets(poly: &Poly, region: &Region) -> bool {
    poly.iter()
        .all(|row| range(row, region).0 <= row.rhs + tolerance(row))
}

/// How far a row's left side exceeds its right at a point, less what the
/// simplex's arithmetic leaves: a tenth of the margin of a strict
/// comparison, so a strict comparison counted as holding holds exactly
/// (rounding then checks every claim in f64 on the machine itself). The row
/// holds where this is at most 0.
fn excess(row: &Row, point: &[f64]) -> f64 {
    let (value, scale) =
        row.coeffs
            .iter()
            .fold((0.0, row.rhs.abs().max(1.0)), |(v, s), &(d, a)| {
                let term = a * point[d];
                (v + term, s.max(term.abs()))
            });
    value - row.rhs - 1e-10 * scale
}

/// Whether a point lies in a polyhedron (see [`excess`]).
fn holds_at(poly: &Poly, point: &[f64]) -> bool {
    poly.iter().all(|row| excess(row, point) <= 0.0)
}

/// How far a point is from a correction, given the forms' values there:
/// over its polyhedra, the least of the largest excess of a row (as
/// [`excess`] has it, with the tolerance of the row's value rather than of
/// its largest term, so no smaller), scaled by the row's coefficients;
/// above 0 when no polyhedron holds at the point.
fn shortfall(polys: &[Poly], values: &[f64]) -> f64 {
    polys
        .iter()
        .map(|poly| {
            poly.iter().fold(f64::NEG_INFINITY, |worst, row| {
                let value = row.scale * values[row.form];
                let scale = row.rhs.abs().max(1.0).max(value.abs());
                worst.max((value - row.rhs - 1e-10 * scale) / row.norm)
            })
        })
        .fold(f64::INFINITY, f64::min)
}

/// Each form's value at a point, for [`shortfall`].
fn form_values(forms: &[Vec<(usize, f64)>], point: &[f64]) -> Vec<f64> {
    forms
        .iter()
        .map(|direction| direction.iter().map(|&(d, a)| a * point[d]).sum())
        .collect()
}

/// Each form's range over a box (as [`range`] gives it, divided by the
/// row's scale), for [`classify`].
fn form_ranges(forms: &[Vec<(usize, f64)>], region: &Region) -> Vec<(f64, f64)> {
    forms
        .iter()
        .enumerate()
        .map(|(f, direction)| {
            let (lo, hi) = (region.lo[f], region.hi[f]);
            if f < region.dims {
                return (lo, hi);
            }
            let (min, max) = direction.iter().fold((0.0, 0.0), |(min, max), &(d, a)| {
                let (x, y) = (a * region.lo[d], a * region.hi[d]);
                (min + x.min(y), max + x.max(y))
            });
            (lo.max(min), hi.min(max))
        })
        .collect()
}

/// A correction over a box.
enum Verdict {
    /// One polyhedron contains the whole box.
    Holds,
    /// No polyhedron meets it.
    Fails,
    /// Undecided: these polyhedra may meet it.
    Open,
}

/// A correction over a box, given the forms' ranges there
/// ([`form_ranges`]).
fn classify(polys: &[Poly], ranges: &[(f64, f64)]) -> Verdict {
    let mut open = false;
    for poly in polys {
        let mut inside = true;
        let mut empty = false;
        for row in poly {
            let (lo, hi) = ranges[row.form];
            let (x, y) = (row.scale * lo, row.scale * hi);
            let (min, max) = (x.min(y), x.max(y));
            if min > row.rhs + tolerance(row) {
                empty = true;
                break;
            }
            if max > row.rhs {
                inside = false;
            }
        }
        if empty {
            continue;
        }
        if inside {
            return Verdict::Holds;
        }
        open = true;
    }
    if open { Verdict::Open } else { Verdict::Fails }
}

/// Solves the problem to its optimum (or returns the best found when the
/// budget is spent, with `Err(Timeout)`).
pub(crate) fn solve(
    problem: &Problem,
    polyhedra: &Polyhedra,
    budget: Budget<'_>,
) -> Result<Solution, SolveError> {
    let corrections = &polyhedra.corrections;
    let dims = problem.params.len();
    let mentions = |polys: &Vec<Poly>| {
        polys
            .iter()
            .flatten()
            .flat_map(|row| row.coeffs.iter().map(|c| c.0))
            .collect::<Vec<usize>>()
    };
    let (groups, group_of) = groups(dims, corrections.iter().map(mentions));
    let mut members: Vec<Vec<u32>> = vec![Vec::new(); groups.len()];
    let mut never = 0.0;
    for (i, polys) in corrections.iter().enumerate() {
        if polys.is_empty() {
            never += problem.penalty(i);
        } else if polys.iter().any(|p| p.is_empty()) {
            // Holds everywhere.
        } else if let Some(&d) = mentions(polys).first() {
            members[group_of[d]].push(i as u32);
        }
    }
    let mut deltas = vec![0.0; dims];
    let mut lower_bound = never;
    let mut timed_out = false;
    let mut incomplete = false;
    for (group, members) in groups.iter().zip(&members) {
        if members.is_empty() {
            continue;
        }
        // A group the threshold search can take in other coordinates goes
        // to it where the box search would relax its corrections, if they
        // still conflict once relaxed: the easy ones it solves sooner
        // itself.
        let shape = Thresholds::shape(problem, polyhedra, group, members);
        let mut search = Search::new(problem, polyhedra, group, budget);
        search.hand_over = shape.is_some();
        let mut bound = search.run(members);
        let thresholds = shape
            .filter(|_| search.handed_over)
            .and_then(|shape| Thresholds::of(problem, polyhedra, group, members, shape));
        if search.handed_over && thresholds.is_none() {
            // A row the coordinates could not take: the box search after
            // all, from the start.
            search = Search::new(problem, polyhedra, group, budget);
            bound = search.run(members);
        }
        if let Some(thresholds) = thresholds {
            // The thresholds relaxation's point (see [`Search::relax`],
            // solved before the hand-over) is the threshold search's first
            // incumbent, its bound a floor.
            let seed = thresholds.local(&search.best_point);
            let (point, _, bound, finished) = thresholds.solve(seed, budget);
            for &d in group {
                deltas[d] = point[d];
            }
            lower_bound += if finished {
                bound
            } else {
                bound.max(search.floor)
            };
            timed_out |= !finished;
            continue;
        }
        lower_bound += bound;
        timed_out |= search.timed_out;
        incomplete |= search.incomplete;
        for &d in group {
            deltas[d] = search.best_point[d];
        }
    }
    let satisfied: Vec<bool> = corrections
        .iter()
        .map(|polys| polys.iter().any(|p| holds_at(p, &deltas)))
        .collect();
    let objective = problem.objective(&deltas, &satisfied);
    let proven_optimal = !timed_out && !incomplete;
    let solution = Solution {
        deltas,
        satisfied,
        objective,
        proven_optimal,
        // A finished search proves its optimum; the sum of the groups'
        // optima is the same number but for rounding.
        lower_bound: if proven_optimal {
            objective
        } else {
            lower_bound.min(objective)
        },
    };
    if timed_out {
        Err(SolveError::Timeout(Some(solution)))
    } else {
        Ok(solution)
    }
}

/// A group whose rows bound coordinates and one form over two parameters,
/// `δ_p + β·δ_q`, where at most one of the two has rows of its own (issue
/// 31's `maxDist + slack` beside `maxDist`). With that form as a coordinate
/// in place of the parameter without rows, every polyhedron is a box: the
/// threshold search solves the group exactly, the other parameter's change
/// being the difference of the two coupled coordinates
/// ([`boxes::Coupling`]).
struct Thresholds {
    shape: Shape,
    /// The original dimension of each coordinate but the form (`z`).
    dims: Vec<usize>,
    /// The coordinates `y = scale·δ` of the parameter with rows and `z` of
    /// the form.
    y: usize,
    z: usize,
    /// The group's problem in these coordinates, and its evidence as boxes.
    problem: Problem,
    boxes: Vec<Vec<boxes::Bx>>,
    /// How many dimensions δ has.
    all: usize,
}

/// What [`Thresholds::shape`] finds: the form, the parameter with rows
/// (`alone`, whose coordinate y is `scale·δ`), the other (`δ = factor·(z −
/// y)`, costing `c·|z − y|` with `z − y` in `window`), y's weight and
/// bounds, and z's bounds.
#[derive(Clone, Copy)]
struct Shape {
    form: usize,
    alone: usize,
    scale: f64,
    wy: f64,
    y_bounds: (f64, f64),
    other: usize,
    factor: f64,
    c: f64,
    window: (f64, f64),
    z_bounds: (f64, f64),
}

impl Thresholds {
    /// Whether the group's rows allow the change of coordinates, and how:
    /// a scan of its rows, without building anything.
    fn shape(
        problem: &Problem,
        polyhedra: &Polyhedra,
        group: &[usize],
        members: &[u32],
    ) -> Option<Shape> {
        // The threshold search branches on all but the last two of its
        // dimensions: past a few, it costs more than the box search.
        if group.len() > RELAXED_FORMS {
            return None;
        }
        let dims = problem.params.len();
        let mut used = vec![false; polyhedra.forms.len()];
        for &i in members {
            for row in polyhedra.corrections[i as usize].iter().flatten() {
                used[row.form] = true;
            }
        }
        let combinations: Vec<usize> = (dims..used.len()).filter(|&f| used[f]).collect();
        let &[form] = &combinations[..] else {
            return None;
        };
        let &[(p, one), (q, beta)] = &polyhedra.forms[form][..] else {
            return None;
        };
        if one != 1.0 || used[p] && used[q] {
            return None;
        }
        let sorted = |a: f64, b: f64| (a.min(b), a.max(b));
        let (lp, hp) = problem.delta_bounds(p);
        let (lq, hq) = problem.delta_bounds(q);
        let (lq, hq) = sorted(beta * lq, beta * hq);
        let w = |d: usize| problem.params[d].weight;
        // (the parameter with rows, y's scale, y's weight and bounds, the
        // other, its factor, its weight in z - y, the window)
        let (alone, scale, wy, (ly, hy), other, factor, c, window) = if used[q] {
            (q, beta, w(q) / beta.abs(), (lq, hq), p, 1.0, w(p), (lp, hp))
        } else {
            (
                p,
                1.0,
                w(p),
                (lp, hp),
                q,
                1.0 / beta,
                w(q) / beta.abs(),
                (lq, hq),
            )
        };
        let holds_zero = |(lo, hi): (f64, f64)| lo <= 0.0 && 0.0 <= hi;
        if !holds_zero((ly, hy))
            || !holds_zero(window)
            || c.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater)
            || !c.is_finite()
        {
            return None;
        }
        Some(Shape {
            form,
            alone,
            scale,
            wy,
            y_bounds: (ly, hy),
            other,
            factor,
            c,
            window,
            z_bounds: (lp + lq, hp + hq),
        })
    }

    /// The group in the coordinates `shape` says, its evidence as boxes;
    /// `None` when a row cannot be one.
    fn of(
        problem: &Problem,
        polyhedra: &Polyhedra,
        group: &[usize],
        members: &[u32],
        shape: Shape,
    ) -> Option<Thresholds> {
        let Shape {
            form,
            alone,
            scale,
            wy,
            y_bounds: (ly, hy),
            other,
            z_bounds: (lz, hz),
            ..
        } = shape;
        let all = problem.params.len();
        let w = |d: usize| problem.params[d].weight;
        let (p, q) = (alone.min(other), alone.max(other));
        let mut local_dims: Vec<usize> = group
            .iter()
            .copied()
            .filter(|&d| d != p && d != q)
            .collect();
        let y = local_dims.len();
        local_dims.push(alone);
        let z = y + 1;
        let mut params: Vec<ProblemParam> = local_dims
            .iter()
            .map(|&d| {
                let (lo, hi) = problem.delta_bounds(d);
                ProblemParam {
                    id: problem.params[d].id,
                    value: 0.0,
                    lo,
                    hi,
                    weight: w(d),
                }
            })
            .collect();
        params[y].lo = ly;
        params[y].hi = hy;
        params[y].weight = wy;
        params.push(ProblemParam {
            id: problem.params[other].id,
            value: 0.0,
            lo: lz,
            hi: hz,
            weight: 0.0,
        });
        // Each row as a bound on one coordinate: k·x ≤ rhs.
        let local_of = |f: usize| -> Option<(usize, f64)> {
            if f == form {
                Some((z, 1.0))
            } else if f == alone {
                Some((y, 1.0 / scale))
            } else {
                local_dims[..y]
                    .iter()
                    .position(|&d| d == f)
                    .map(|j| (j, 1.0))
            }
        };
        let mut corrections = Vec::with_capacity(members.len());
        for &i in members {
            let mut out: Vec<boxes::Bx> = Vec::new();
            'poly: for poly in &polyhedra.corrections[i as usize] {
                let mut lo: Vec<f64> = params.iter().map(|p| p.lo).collect();
                let mut hi: Vec<f64> = params.iter().map(|p| p.hi).collect();
                let mut constrained = vec![false; params.len()];
                for row in poly {
                    let (j, k) = local_of(row.form)?;
                    let k = k * row.scale;
                    let bound = row.rhs / k;
                    if !bound.is_finite() {
                        return None;
                    }
                    if k > 0.0 {
                        hi[j] = hi[j].min(bound);
                    } else {
                        lo[j] = lo[j].max(bound);
                    }
                    constrained[j] = true;
                    if lo[j] > hi[j] {
                        continue 'poly;
                    }
                }
                out.push(
                    (0..params.len())
                        .filter(|&j| constrained[j])
                        .map(|j| boxes::Interval {
                            dim: j,
                            lo: lo[j],
                            hi: hi[j],
                        })
                        .collect(),
                );
            }
            corrections.push(out);
        }
        let problem = Problem {
            params,
            corrections: vec![Formula::Const(true); members.len()],
            penalties: members
                .iter()
                .map(|&i| problem.penalty(i as usize))
                .collect(),
        };
        let boxes = corrections;
        Some(Thresholds {
            shape,
            dims: local_dims,
            y,
            z,
            problem,
            boxes,
            all,
        })
    }

    /// The cost the coordinates y and z share.
    fn coupling(&self) -> boxes::Coupling {
        boxes::Coupling {
            y: self.y,
            z: self.z,
            c: self.shape.c,
            window: self.shape.window,
        }
    }

    /// A point of δ in these coordinates, with its objective.
    fn local(&self, deltas: &[f64]) -> (Vec<f64>, f64) {
        let mut x: Vec<f64> = self.dims.iter().map(|&d| deltas[d]).collect();
        let Shape {
            alone,
            scale,
            other,
            factor,
            ..
        } = self.shape;
        x[self.y] = scale * deltas[alone];
        x.push(x[self.y] + deltas[other] / factor);
        let objective = self.objective(&x);
        (x, objective)
    }

    /// The objective at a point of these coordinates.
    fn objective(&self, x: &[f64]) -> f64 {
        let violated = self.problem.penalty_of(
            (0..self.boxes.len()).filter(|&i| !self.boxes[i].iter().any(|b| boxes::contains(b, x))),
        );
        let cost: f64 = self
            .problem
            .params
            .iter()
            .zip(x)
            .map(|(p, v)| p.weight * v.abs())
            .sum();
        violated + cost + self.coupling().cost(x[self.y], x[self.z])
    }

    /// Solves the group from the incumbent `seed` (a point of these
    /// coordinates and its objective): δ over every dimension (0 outside
    /// the group), its objective, the bound proven and whether the search
    /// finished.
    fn solve(&self, seed: (Vec<f64>, f64), budget: Budget<'_>) -> (Vec<f64>, f64, f64, bool) {
        let zero = vec![0.0; self.problem.params.len()];
        // No optimum costs more than changing nothing.
        let within = boxes::within_reach(&self.problem, &self.boxes, self.objective(&zero));
        let (solution, done) =
            match boxes::solve_coupled(&self.problem, &within, self.coupling(), Some(seed), budget)
            {
                Ok(solution) => (solution, true),
                Err(SolveError::Timeout(Some(solution))) => (solution, false),
                Err(_) => return (vec![0.0; self.all], f64::INFINITY, 0.0, false),
            };
        let x = &solution.deltas;
        let mut deltas = vec![0.0; self.all];
        for (j, &d) in self.dims.iter().enumerate() {
            deltas[d] = x[j];
        }
        let Shape {
            alone,
            scale,
            other,
            factor,
            window: (lo, hi),
            ..
        } = self.shape;
        deltas[alone] = x[self.y] / scale;
        deltas[other] = factor * (x[self.z] - x[self.y]).clamp(lo, hi);
        let bound = if done {
            solution.objective
        } else {
            solution.lower_bound
        };
        (deltas, solution.objective, bound, done)
    }
}

/// A box waiting to be examined: the corrections still open in its parent,
/// those violated in all of it, and its parent's bound (which holds for it).
struct Waiting {
    region: Region,
    undecided: Vec<u32>,
    /// Σ H_i of those violated in all of it.
    violated: f64,
    floor: f64,
}

/// The boxes waiting, taken by least bound (the newest of equal ones) or
/// newest first, each in O(log n): a box taken one way is skipped when met
/// the other way.
#[derive(Default)]
struct Frontier {
    boxes: std::collections::HashMap<u64, Waiting>,
    /// Max-heap: the least bound, then the newest.
    by_bound: std::collections::BinaryHeap<(std::cmp::Reverse<Bound>, u64)>,
    by_age: Vec<u64>,
    next: u64,
    /// Open corrections held by the boxes waiting.
    stored: usize,
}

/// A bound, ordered as `f64::total_cmp` orders it.
#[derive(Clone, Copy, PartialEq)]
struct Bound(f64);

impl Eq for Bound {}

impl PartialOrd for Bound {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for Bound {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        self.0.total_cmp(&other.0)
    }
}

impl Frontier {
    fn push(&mut self, waiting: Waiting) {
        let id = self.next;
        self.next += 1;
        self.stored += waiting.undecided.len();
        self.by_bound
            .push((std::cmp::Reverse(Bound(waiting.floor)), id));
        self.by_age.push(id);
        self.boxes.insert(id, waiting);
    }

    /// The newest box when `newest`, else the one with the least bound.
    fn pop(&mut self, newest: bool) -> Option<Waiting> {
        loop {
            let id = if newest {
                self.by_age.pop()?
            } else {
                self.by_bound.pop()?.1
            };
            if let Some(waiting) = self.boxes.remove(&id) {
                self.stored -= waiting.undecided.len();
                return Some(waiting);
            }
        }
    }
}

/// Corrections (and kept timesteps) up to which a group that agrees once
/// relaxed stays with the box search rather than going to the threshold
/// search in other coordinates (see [`Search::search`]).
const FEW_TO_HAND_OVER: usize = 1_000;

/// The ways [`Search::relax`] tries, in order, each with its share of
/// what is left of the budget.
const RELAXATIONS: [(Split, f64); 3] = [
    (Split::Even, 0.25),
    (Split::ToCoordinates, 0.1),
    (Split::ToCombinations, 0.1),
];

/// How [`Search::relax`] shares a parameter's weight among the forms
/// that hold it.
#[derive(Clone, Copy)]
enum Split {
    /// Evenly among all of them.
    Even,
    /// All to its own coordinate, when a row bounds it.
    ToCoordinates,
    /// All to the combinations of it with other parameters, when a row
    /// bounds one.
    ToCombinations,
}

/// Branch and bound over one group of dimensions.
struct Search<'a> {
    problem: &'a Problem,
    corrections: &'a [Vec<Poly>],
    forms: &'a [Vec<(usize, f64)>],
    group: &'a [usize],
    best: f64,
    /// Over every dimension (0 outside the group).
    best_point: Vec<f64>,
    budget: Budget<'a>,
    nodes: u64,
    timed_out: bool,
    /// A linear program gave no answer: the bound stands, the optimum is
    /// not proven.
    incomplete: bool,
    /// A lower bound on the group's optimum found before the search (the
    /// thresholds relaxation, [`Search::relax`]): every box's optimum is at
    /// least the group's, so no box whose bound is below it needs
    /// more than it.
    floor: f64,
    /// Stop where the search would relax the corrections, for the
    /// threshold search in other coordinates ([`Thresholds`]) to take over;
    /// `handed_over` says it did.
    hand_over: bool,
    handed_over: bool,
}

impl<'a> Search<'a> {
    fn new(
        problem: &'a Problem,
        polyhedra: &'a Polyhedra,
        group: &'a [usize],
        budget: Budget<'a>,
    ) -> Self {
        Search {
            problem,
            corrections: &polyhedra.corrections,
            forms: &polyhedra.forms,
            group,
            best: f64::INFINITY,
            best_point: vec![0.0; problem.params.len()],
            budget,
            nodes: 0,
            timed_out: false,
            incomplete: false,
            floor: 0.0,
            hand_over: false,
            handed_over: false,
        }
    }

    /// Searches the group; a lower bound on its optimum (the optimum itself
    /// unless the search was cut short).
    fn run(&mut self, members: &[u32]) -> f64 {
        let zero = vec![0.0; self.problem.params.len()];
        let violated = self.misses(members, &zero);
        // Changing nothing is the first incumbent.
        self.best = violated;
        if violated == 0.0 {
            return 0.0;
        }
        let region = self.start();
        self.search(region, members.to_vec())
            .max(self.floor)
            .min(self.best)
    }

    /// The box an optimum lies in: within the bounds, and no further from
    /// the current values than the incumbent's objective can pay for.
    fn start(&self) -> Region {
        let mut region = bounds_box(self.problem, self.forms.len());
        let in_group = |d: usize| self.group.contains(&d);
        for d in 0..self.problem.params.len() {
            if in_group(d) {
                let reach = self.best / self.problem.params[d].weight;
                region.lo[d] = region.lo[d].max(-reach);
                region.hi[d] = region.hi[d].min(reach);
            } else {
                region.lo[d] = 0.0;
                region.hi[d] = 0.0;
            }
        }
        region
    }

    /// Whether a bound (or an objective) could beat the incumbent: nothing
    /// is below the floor.
    fn improves(&self, objective: f64) -> bool {
        objective.max(self.floor) < self.best - 1e-12 * self.best.abs().max(1.0)
    }

    /// The thresholds relaxation of the group, solved exactly by the
    /// threshold solver with a share of the budget; its optimum (or the
    /// bound it proved) becomes the floor, and its point, made a point of
    /// δ by a linear program, an incumbent.
    ///
    /// Every row bounds one form, so in the space of the forms the members'
    /// rows bound, each polyhedron is a box, cut to the region's ranges.
    /// The relaxation treats those forms as independent coordinates and
    /// weighs each `c_f = min_p w_p / (|a_fp| · n_p)` over the parameters p
    /// of its direction `a_f` (n_p: how many of the forms hold p). By the
    /// triangle inequality `Σ_f c_f·|y_f(δ)| ≤ Σ_p w_p·|δ_p|`, and every
    /// polyhedron that holds at δ holds as a box at y(δ), so each point
    /// of the region costs at least as much as its image in the relaxation:
    /// the relaxation's optimum bounds the group's from below.
    ///
    /// Each of `splits` (a way of sharing the weights, with its share of
    /// the budget, see [`RELAXATIONS`]) gives a bound; while each proves
    /// its optimum and still leaves the incumbent unproven, the next is
    /// tried. Whether each of them did (so that another is worth trying).
    fn relax(&mut self, members: &[u32], region: &Region, splits: &[(Split, f64)]) -> bool {
        for &(split, share) in splits {
            let proven = self.relax_with(members, region, split, share);
            if !proven || !self.improves(self.floor) {
                return false;
            }
        }
        true
    }

    /// [`Search::relax`] with one way of sharing each parameter's weight
    /// among the forms that hold it; whether the relaxation was solved to
    /// its optimum.
    fn relax_with(&mut self, members: &[u32], region: &Region, split: Split, share: f64) -> bool {
        let ranges = form_ranges(self.forms, region);
        let dims = self.problem.params.len();
        let mut bounded = vec![false; self.forms.len()];
        for &i in members {
            for row in self.corrections[i as usize].iter().flatten() {
                bounded[row.form] = true;
            }
        }
        // Too many forms: the rows on the coordinates of parameters that
        // combinations also hold are left out (a polyhedron without some of
        // its rows is larger, so the relaxation stays one).
        let combined: Vec<bool> = (0..dims)
            .map(|d| {
                (dims..self.forms.len())
                    .any(|g| bounded[g] && self.forms[g].iter().any(|c| c.0 == d))
            })
            .collect();
        for d in 0..dims {
            if bounded.iter().filter(|&&b| b).count() <= RELAXED_FORMS {
                break;
            }
            if combined[d] {
                bounded[d] = false;
            }
        }
        let mut dim_of = vec![usize::MAX; self.forms.len()];
        let mut used: Vec<usize> = Vec::new();
        for (f, _) in bounded.iter().enumerate().filter(|(_, b)| **b) {
            dim_of[f] = used.len();
            used.push(f);
        }
        // For each parameter, how many of the used forms take a share of
        // its weight: all that hold it, or only its own coordinate, or only
        // the combinations (its coordinate then weighs nothing).
        let takes = |f: usize, d: usize| match split {
            Split::Even => true,
            Split::ToCoordinates => f == d || dim_of[d] == usize::MAX,
            Split::ToCombinations => {
                f >= dims
                    || !used
                        .iter()
                        .any(|&g| g >= dims && self.forms[g].iter().any(|c| c.0 == d))
            }
        };
        let mut shares = vec![0usize; dims];
        for &f in &used {
            for &(d, _) in &self.forms[f] {
                shares[d] += usize::from(takes(f, d));
            }
        }
        let params: Vec<ProblemParam> = used
            .iter()
            .enumerate()
            .map(|(k, &f)| ProblemParam {
                id: ParamId(k as u32),
                value: 0.0,
                lo: ranges[f].0,
                hi: ranges[f].1,
                weight: self.forms[f]
                    .iter()
                    .map(|&(d, a)| {
                        if takes(f, d) {
                            self.problem.params[d].weight / (a.abs() * shares[d] as f64)
                        } else {
                            0.0
                        }
                    })
                    .fold(f64::INFINITY, f64::min),
            })
            .collect();
        // The threshold solver branches on all but the last two of its
        // dimensions: past a few, the relaxation costs more than it saves.
        if params.len() > RELAXED_FORMS
            || params
                .iter()
                .any(|p| !(p.weight.is_finite() && p.weight >= 0.0) || p.lo > p.hi)
        {
            return false;
        }
        let boxes: Vec<Vec<boxes::Bx>> = members
            .iter()
            .map(|&i| {
                self.corrections[i as usize]
                    .iter()
                    .filter_map(|poly| {
                        let mut b: boxes::Bx = Vec::with_capacity(poly.len());
                        for row in poly {
                            let dim = dim_of[row.form];
                            if dim == usize::MAX {
                                continue;
                            }
                            let at = match b.iter().position(|iv| iv.dim == dim) {
                                Some(at) => at,
                                None => {
                                    let (lo, hi) = ranges[row.form];
                                    b.push(boxes::Interval { dim, lo, hi });
                                    b.len() - 1
                                }
                            };
                            let k = row.rhs / row.scale;
                            let iv = &mut b[at];
                            if row.scale > 0.0 {
                                iv.hi = iv.hi.min(k);
                            } else {
                                iv.lo = iv.lo.max(k);
                            }
                            // Empty only beyond what the division rounds:
                            // a relaxation may keep too much, never too
                            // little.
                            if iv.lo > iv.hi {
                                if iv.lo - iv.hi > 1e-12 * iv.lo.abs().max(iv.hi.abs()).max(1.0) {
                                    return None;
                                }
                                iv.hi = iv.lo;
                            }
                        }
                        b.sort_by_key(|iv| iv.dim);
                        Some(b)
                    })
                    .collect()
            })
            .collect();
        let relaxed = Problem {
            params,
            corrections: Vec::new(),
            penalties: members
                .iter()
                .map(|&i| self.problem.penalty(i as usize))
                .collect(),
        };
        let (solution, proven) = match boxes::solve(&relaxed, &boxes, self.budget.share(share)) {
            Ok(solution) => (solution, true),
            Err(SolveError::Timeout(Some(solution))) => (solution, false),
            Err(_) => return false,
        };
        self.floor = self.floor.max(solution.lower_bound);
        // Its point as a point of δ: the cheapest one inside the boxes it
        // satisfies, on every form.
        let mut inside = region.clone();
        for (j, held) in solution.satisfied.iter().enumerate() {
            let Some(b) = boxes[j]
                .iter()
                .find(|b| *held && boxes::contains(b, &solution.deltas))
            else {
                continue;
            };
            for iv in b {
                let f = used[iv.dim];
                inside.lo[f] = inside.lo[f].max(iv.lo);
                inside.hi[f] = inside.hi[f].min(iv.hi);
            }
        }
        if let Lp::Optimal(cost, point) = self.cheapest(&inside, &[]) {
            let objective = cost + self.misses(members, &point);
            self.record(&point, objective);
        }
        proven
    }

    fn cost(&self, point: &[f64]) -> f64 {
        self.group
            .iter()
            .map(|&d| self.problem.params[d].weight * point[d].abs())
            .sum()
    }

    fn record(&mut self, point: &[f64], objective: f64) {
        if self.improves(objective) {
            self.best = objective;
            self.best_point.copy_from_slice(point);
        }
    }

    /// Line searches from the incumbent: along each parameter of the group
    /// and, for each combination form over two or more of them, along the
    /// directions that keep the form or move it alone with a pair of its
    /// parameters (aim bias: `aimMargin ± aimBias` moves with one fixed).
    /// Each line goes to its best point, exactly on that line (every
    /// polyhedron meets it in an interval, and the cost is piecewise
    /// linear), while that lowers the objective. A heuristic for
    /// incumbents; nothing is proven by it.
    fn line_searches(&mut self, members: &[u32]) {
        const ROUNDS: usize = 16;
        let dims = self.problem.params.len();
        let mut directions: Vec<Vec<(usize, f64)>> =
            self.group.iter().map(|&d| vec![(d, 1.0)]).collect();
        let in_group = |form: &&Vec<(usize, f64)>| form.iter().all(|c| self.group.contains(&c.0));
        for form in self.forms[dims..].iter().filter(in_group) {
            for (k, &(d1, a1)) in form.iter().enumerate() {
                for &(d2, a2) in &form[k + 1..] {
                    if a1 != 0.0 && a2 != 0.0 {
                        directions.push(vec![(d1, 1.0 / a1), (d2, -1.0 / a2)]);
                        directions.push(vec![(d1, 1.0 / a1), (d2, 1.0 / a2)]);
                    }
                }
            }
        }
        directions.sort_by(|x, y| {
            x.iter()
                .map(|c| (c.0, c.1.to_bits()))
                .cmp(y.iter().map(|c| (c.0, c.1.to_bits())))
        });
        directions.dedup();
        let mut point = self.best_point.clone();
        let mut intervals: Vec<(f64, f64)> = Vec::new();
        let mut covered: Vec<(f64, f64, f64)> = Vec::new();
        let mut ends: Vec<f64> = Vec::new();
        let mut gain: Vec<f64> = Vec::new();
        for _ in 0..ROUNDS {
            let start = self.best;
            for direction in &directions {
                if self.budget.spent() {
                    return;
                }
                // The line p + t·u within the bounds.
                let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
                for &(d, u) in direction {
                    let (l, h) = self.problem.delta_bounds(d);
                    let (a, b) = ((l - point[d]) / u, (h - point[d]) / u);
                    lo = lo.max(a.min(b));
                    hi = hi.min(a.max(b));
                }
                if lo > hi || lo.is_nan() || hi.is_nan() {
                    continue;
                }
                // Each member's union of intervals of t, merged, with H.
                covered.clear();
                for &i in members {
                    intervals.clear();
                    for poly in &self.corrections[i as usize] {
                        let (mut from, mut to) = (lo, hi);
                        for row in poly {
                            let (mut a, mut at) = (0.0, 0.0);
                            for &(k, c) in &row.coeffs {
                                at += c * point[k];
                                if let Some(&(_, u)) = direction.iter().find(|e| e.0 == k) {
                                    a += c * u;
                                }
                            }
                            let room = row.rhs - at;
                            if a > 0.0 {
                                to = to.min(room / a);
                            } else if a < 0.0 {
                                from = from.max(room / a);
                            } else if room < -1e-10 * row.rhs.abs().max(1.0) {
                                to = f64::NEG_INFINITY;
                            }
                        }
                        if from <= to {
                            intervals.push((from, to));
                        }
                    }
                    let h = self.problem.penalty(i as usize);
                    boxes::merged(&mut intervals, |l, e| covered.push((l, e, h)));
                }
                // The best t is where the cost bends (a parameter at its
                // current value), a bound, or an end of an interval.
                ends.clear();
                ends.push(0.0);
                ends.extend(direction.iter().map(|&(d, u)| -point[d] / u));
                ends.extend([lo, hi]);
                for &(l, e, _) in &covered {
                    ends.extend([l, e]);
                }
                ends.retain(|v| v.is_finite() && lo <= *v && *v <= hi);
                ends.sort_by(f64::total_cmp);
                ends.dedup();
                gain.clear();
                gain.resize(ends.len() + 1, 0.0);
                for &(l, e, h) in &covered {
                    gain[ends.partition_point(|&v| v < l)] += h;
                    gain[ends.partition_point(|&v| v <= e)] -= h;
                }
                let moved = |t: f64| {
                    direction
                        .iter()
                        .map(|&(d, u)| {
                            let w = self.problem.params[d].weight;
                            w * ((point[d] + t * u).abs() - point[d].abs())
                        })
                        .sum::<f64>()
                };
                let (mut running, mut best) = (0.0, None::<(f64, f64)>);
                for (k, &t) in ends.iter().enumerate() {
                    running += gain[k];
                    let score = moved(t) - running;
                    if best.is_none_or(|(b, _)| score < b) {
                        best = Some((score, t));
                    }
                }
                let Some((_, t)) = best.filter(|&(_, t)| t != 0.0) else {
                    continue;
                };
                // Kept only if the exact objective says so.
                let old = point.clone();
                for &(d, u) in direction {
                    point[d] += t * u;
                }
                let objective = self.cost(&point) + self.misses(members, &point);
                if self.improves(objective) {
                    self.record(&point, objective);
                } else {
                    point = old;
                }
            }
            if self.best >= start - 1e-12 * start.abs().max(1.0) {
                return;
            }
        }
    }

    /// Σ H_i of the corrections of `open` that `point` violates.
    fn misses(&self, open: &[u32], point: &[f64]) -> f64 {
        open.iter()
            .filter(|&&i| {
                !self.corrections[i as usize]
                    .iter()
                    .any(|p| holds_at(p, point))
            })
            .map(|&i| self.problem.penalty(i as usize))
            .sum()
    }

    /// Searches the boxes depth first; returns a lower bound on the
    /// optimum: the incumbent, or less when the search was cut short.
    fn search(&mut self, region: Region, undecided: Vec<u32>) -> f64 {
        // The thresholds relaxation waits until the search has scanned its
        // corrections 16 times and still leaves more than half the penalty
        // of changing nothing (the corrections conflict), or 1,024 times: the
        // easy problems are solved before, and would only pay for it.
        const RELAX_CONFLICTING: usize = 16;
        const RELAX_ANYWAY: usize = 1_024;
        let unchanged = self.best;
        let members = undecided.clone();
        let start = region.clone();
        let mut scanned = 0;
        let mut relaxed = false;
        // The incumbent the last coordinate descent ended at, once there
        // was one.
        let mut descended = None;
        let mut frontier = Frontier::default();
        frontier.push(Waiting {
            region,
            undecided,
            violated: 0.0,
            floor: 0.0,
        });
        let mut lower = f64::INFINITY;
        loop {
            let conflicting = self.best > 0.5 * unchanged;
            if !relaxed
                && (scanned > RELAX_ANYWAY * members.len()
                    || (conflicting && scanned > RELAX_CONFLICTING * members.len()))
            {
                relaxed = true;
                if self.hand_over {
                    // The thresholds relaxation first, with half of what is
                    // left: its point is what a short budget answers (4,000
                    // conflicting corrections in 300 ms: +0.13 % with half,
                    // +2.2 % with a quarter). Unless it proves the
                    // incumbent, or the corrections are few and agree once
                    // relaxed (400 easy `maxDist + slack` corrections: 13 ms
                    // here against 18 ms), the threshold search in other
                    // coordinates takes the group over (400 conflicting: 0.8
                    // s against more than 10; 400 easy with 10,000 kept
                    // timesteps: 0.8 s against more than 10).
                    let go_on = self.relax(&members, &start, &[(Split::Even, 0.5)]);
                    let settled = !self.improves(self.floor);
                    let agree = self.best <= 0.5 * unchanged && members.len() <= FEW_TO_HAND_OVER;
                    if !settled && !agree {
                        self.handed_over = true;
                        return lower.min(self.best);
                    }
                    if go_on {
                        self.relax(&members, &start, &RELAXATIONS[1..]);
                    }
                } else {
                    self.relax(&members, &start, &RELAXATIONS);
                    // Where the relaxation's point is no point of δ (more
                    // forms than parameters), the incumbent is still what
                    // the search found: when the corrections conflict, a
                    // descent from it and from every later incumbent, for
                    // what a short budget answers (aim bias, 400: 180.26 in
                    // 300 ms, where it had found nothing; 188.49 in 10 s
                    // before). The easy families find incumbents often and
                    // would pay for each (aim bias, 4,000: 0.9 s against
                    // 0.1).
                    if self.best > 0.5 * unchanged {
                        self.line_searches(&members);
                        descended = Some(self.best);
                    }
                }
            }
            // And from each incumbent the search finds after.
            if let Some(from) = descended
                && self.best < from - 1e-12 * from.abs().max(1.0)
            {
                self.line_searches(&members);
                descended = Some(self.best);
            }
            // The box with the least bound first (the deepest of equal
            // ones), so that the search examines no box whose bound is above
            // the optimum, whatever the incumbent; every few boxes, and
            // while the boxes waiting hold too many open corrections, the
            // newest, which dives towards points that satisfy more of them:
            // the incumbents of an answer cut short.
            let dive = self.nodes % DIVE_EVERY == DIVE_EVERY - 1;
            let Some(Waiting {
                region,
                undecided,
                violated,
                floor,
            }) = frontier.pop(dive || frontier.stored > BEST_FIRST_STORED)
            else {
                break;
            };
            self.nodes += 1;
            scanned += undecided.len();
            // A node costs as much as its open corrections: the clock is
            // cheap beside it.
            if self.budget.spent() {
                self.timed_out = true;
            }
            let relaxed = floor.max(self.cost(&region.nearest()) + violated);
            if self.timed_out {
                // What is left is bounded by its parents' bounds and its
                // boxes' nearest points.
                lower = lower.min(relaxed);
                for waiting in frontier.boxes.values() {
                    let relaxed = self.cost(&waiting.region.nearest()) + waiting.violated;
                    lower = lower.min(waiting.floor.max(relaxed));
                }
                break;
            }
            if !self.improves(relaxed) {
                continue;
            }
            // The cheapest point of the box, in its bounds on every form.
            let (base, nearest) = match self.cheapest(&region, &[]) {
                Lp::Optimal(cost, point) => (cost, point),
                Lp::Infeasible => continue,
                Lp::Unknown => {
                    self.incomplete = true;
                    lower = lower.min(relaxed);
                    continue;
                }
            };
            if !self.improves(base + violated) {
                continue;
            }
            // Every open correction classified over the box, then measured
            // at its cheapest point: the work that grows with the
            // corrections, on every core when they are many.
            let corrections = self.corrections;
            let problem = self.problem;
            let ranges = form_ranges(self.forms, &region);
            let mut open = Vec::with_capacity(undecided.len());
            let mut violated = violated;
            for (part, fails) in chunks::map(&undecided, SCAN_CHUNK, |chunk| {
                let mut open = Vec::with_capacity(chunk.len());
                let mut fails = 0.0;
                for &i in chunk {
                    match classify(&corrections[i as usize], &ranges) {
                        Verdict::Holds => {}
                        Verdict::Fails => fails += problem.penalty(i as usize),
                        Verdict::Open => open.push(i),
                    }
                }
                (open, fails)
            }) {
                open.extend(part);
                violated += fails;
            }
            let bound = base + violated;
            if !self.improves(bound) {
                continue;
            }
            // The open corrections the nearest point misses, the furthest
            // first.
            let values = form_values(self.forms, &nearest);
            let mut missing: Vec<(f64, u32)> = chunks::map(&open, SCAN_CHUNK, |chunk| {
                chunk
                    .iter()
                    .filter_map(|&i| {
                        let short = shortfall(&corrections[i as usize], &values);
                        (short > 0.0).then_some((short, i))
                    })
                    .collect::<Vec<_>>()
            })
            .concat();
            let short: f64 = missing.iter().map(|m| problem.penalty(m.1 as usize)).sum();
            self.record(&nearest, bound + short);
            if missing.is_empty() {
                continue;
            }
            missing.sort_by(|x, y| y.0.total_cmp(&x.0));
            let missing: Vec<u32> = missing.into_iter().map(|(_, i)| i).collect();
            // Each of them is either satisfied, at no less than the
            // cheapest point of the box it holds at, or violated.
            // Such a bound is at most base + H_i above the violated ones: when
            // that cannot reach the incumbent, no linear program is worth it.
            let mut bound = bound;
            let mut alone = Vec::with_capacity(ALONE);
            let most = missing
                .iter()
                .take(ALONE)
                .map(|&i| problem.penalty(i as usize))
                .fold(0.0, f64::max);
            if !self.improves(base + most + violated) {
                for &i in missing.iter().take(ALONE) {
                    let cost = self
                        .alone(&region, i)
                        .min(base + problem.penalty(i as usize));
                    alone.push((i, cost));
                    bound = bound.max(cost + violated);
                }
                if !self.improves(bound) {
                    continue;
                }
            }
            if self.ways(&open, &region) <= LEAF_WAYS {
                let mut rows = Vec::new();
                lower = lower.min(self.leaf(&region, &open, 0, &mut rows, violated, violated));
                continue;
            }
            let (first, second) = match self.split_on_row(&region, &missing, &nearest) {
                Some((i, holds, fails)) => {
                    // Where satisfying the correction costs less than
                    // violating it, look there first: its incumbent
                    // prunes the other side.
                    let cost = match alone.iter().find(|a| a.0 == i) {
                        Some(&(_, cost)) => cost,
                        None => self.alone(&region, i),
                    };
                    if cost < base + problem.penalty(i as usize) {
                        (holds, fails)
                    } else {
                        (fails, holds)
                    }
                }
                None => match self.split_in_half(&region) {
                    Some(halves) => halves,
                    None => {
                        // Too narrow to split in f64: only its nearest
                        // point was tried, so the optimum is not proven.
                        self.incomplete = true;
                        lower = lower.min(bound);
                        continue;
                    }
                },
            };
            frontier.push(Waiting {
                region: second,
                undecided: open.clone(),
                violated,
                floor: bound,
            });
            frontier.push(Waiting {
                region: first,
                undecided: open,
                violated,
                floor: bound,
            });
        }
        lower.min(self.best)
    }

    /// The cheapest point of the box where correction `i` holds (+∞ when
    /// none does).
    fn alone(&mut self, region: &Region, i: u32) -> f64 {
        let corrections: &'a [Vec<Poly>] = self.corrections;
        let mut best = f64::INFINITY;
        for poly in corrections[i as usize].iter().filter(|p| meets(p, region)) {
            let rows: Vec<&Row> = poly.iter().collect();
            match self.cheapest(region, &rows) {
                Lp::Optimal(cost, _) => best = best.min(cost),
                Lp::Infeasible => {}
                // No answer: only the box's own bound is sure.
                Lp::Unknown => return self.cost(&region.nearest()),
            }
        }
        best
    }

    /// How many ways the open corrections can be satisfied or not, capped.
    fn ways(&self, open: &[u32], region: &Region) -> usize {
        let mut ways = 1usize;
        for &i in open {
            let polys = self.corrections[i as usize]
                .iter()
                .filter(|p| meets(p, region))
                .count();
            ways = ways.saturating_mul(polys + 1);
            if ways > LEAF_WAYS {
                break;
            }
        }
        ways
    }

    /// A split of a box at the threshold of a row of an open correction
    /// that `point` violates, on the row's form: the correction, the side
    /// where the row holds and the side where it fails. That side starts
    /// past the tolerance within which [`classify`] counts the row as met,
    /// so the row is decided on both sides.
    fn split_on_row(
        &self,
        region: &Region,
        open: &[u32],
        point: &[f64],
    ) -> Option<(u32, Region, Region)> {
        for &i in open {
            let polys = &self.corrections[i as usize];
            for poly in polys.iter().filter(|p| meets(p, region)) {
                for row in poly {
                    let value: f64 = row.coeffs.iter().map(|&(d, a)| a * point[d]).sum();
                    if value <= row.rhs {
                        continue;
                    }
                    // The form's range over the box, and the threshold on it.
                    let (x, y) = range(row, region);
                    let (x, y) = (x / row.scale, y / row.scale);
                    let (lo, hi) = (x.min(y), x.max(y));
                    let at = row.rhs / row.scale;
                    let gap = 2.0 * tolerance(row) / row.scale.abs();
                    let f = row.form;
                    let (mut holds, mut fails) = (region.clone(), region.clone());
                    if row.scale > 0.0 {
                        if !(at >= lo && at + gap <= hi) {
                            continue;
                        }
                        holds.hi[f] = at;
                        fails.lo[f] = at + gap;
                    } else {
                        if !(at - gap >= lo && at <= hi) {
                            continue;
                        }
                        holds.lo[f] = at;
                        fails.hi[f] = at - gap;
                    }
                    return Some((i, holds, fails));
                }
            }
        }
        None
    }

    /// The two halves of the box's widest coordinate (weighted), the half
    /// nearer 0 first; at 0 when that is inside, which makes each half's
    /// cost linear.
    fn split_in_half(&self, region: &Region) -> Option<(Region, Region)> {
        let width = |d: usize| region.hi[d] - region.lo[d];
        let d = self
            .group
            .iter()
            .copied()
            .filter(|&d| width(d) > 0.0)
            .max_by(|&x, &y| {
                let wx = self.problem.params[x].weight * width(x);
                let wy = self.problem.params[y].weight * width(y);
                wx.total_cmp(&wy)
            })?;
        let margin = 0.1 * width(d);
        let at = if region.lo[d] + margin < 0.0 && 0.0 < region.hi[d] - margin {
            0.0
        } else {
            0.5 * (region.lo[d] + region.hi[d])
        };
        if !(at > region.lo[d] && at < region.hi[d]) {
            return None;
        }
        let (mut low, mut high) = (region.clone(), region.clone());
        low.hi[d] = at;
        high.lo[d] = at;
        Some(if at > 0.0 { (low, high) } else { (high, low) })
    }

    /// The open corrections `open[k..]` of a box, exactly: each satisfied
    /// by one of its polyhedra (its rows added to `rows`) or left violated.
    /// `sure` is Σ H_i of the corrections violated in the whole box;
    /// `violated` of those and the ones left violated so far. A lower bound on the
    /// branch's optimum, exact when it beat the incumbent.
    fn leaf(
        &mut self,
        region: &Region,
        open: &[u32],
        k: usize,
        rows: &mut Vec<&'a Row>,
        sure: f64,
        violated: f64,
    ) -> f64 {
        // Up to LEAF_WAYS programs: the clock between them.
        if self.budget.spent() {
            self.timed_out = true;
            return self.cost(&region.nearest()) + violated;
        }
        let (cost, point) = match self.cheapest(region, rows) {
            Lp::Optimal(cost, point) => (cost, point),
            Lp::Infeasible => return f64::INFINITY,
            Lp::Unknown => {
                self.incomplete = true;
                return self.cost(&region.nearest()) + violated;
            }
        };
        let bound = cost + violated;
        if !self.improves(bound) {
            return bound;
        }
        // Those before `k` were decided; what the point misses after it
        // is what is left to decide.
        let (before, after) = open.split_at(k);
        let left = self.misses(after, &point);
        let misses = self.misses(before, &point) + left;
        self.record(&point, self.cost(&point) + sure + misses);
        if left == 0.0 {
            return bound;
        }
        let corrections: &'a [Vec<Poly>] = self.corrections;
        let mut lower = f64::INFINITY;
        for poly in corrections[open[k] as usize]
            .iter()
            .filter(|p| meets(p, region))
        {
            let len = rows.len();
            rows.extend(poly.iter());
            lower = lower.min(self.leaf(region, open, k + 1, rows, sure, violated));
            rows.truncate(len);
        }
        let h = self.problem.penalty(open[k] as usize);
        lower.min(self.leaf(region, open, k + 1, rows, sure, violated + h))
    }

    /// The cheapest point of the box where every row holds: rows on one
    /// dimension narrow the box; the others go to the simplex.
    fn cheapest(&self, region: &Region, rows: &[&Row]) -> Lp {
        let dims = region.dims;
        let mut lo = region.lo[..dims].to_vec();
        let mut hi = region.hi[..dims].to_vec();
        let mut general: Vec<&Row> = Vec::new();
        for row in rows {
            match row.coeffs.as_slice() {
                [(d, a)] => {
                    let k = row.rhs / a;
                    if *a > 0.0 {
                        hi[*d] = hi[*d].min(k);
                    } else {
                        lo[*d] = lo[*d].max(k);
                    }
                }
                _ => general.push(row),
            }
        }
        if lo.iter().zip(&hi).any(|(l, h)| l > h) {
            return Lp::Infeasible;
        }
        // The region's bounds on the other forms, where δ's box does not
        // already imply them.
        let mut bounds: Vec<Row> = Vec::new();
        for f in dims..region.lo.len() {
            let (l, h) = (region.lo[f], region.hi[f]);
            if l == f64::NEG_INFINITY && h == f64::INFINITY {
                continue;
            }
            let direction = &self.forms[f];
            let (min, max) = direction.iter().fold((0.0, 0.0), |(min, max), &(d, a)| {
                let (x, y) = (a * lo[d], a * hi[d]);
                (min + x.min(y), max + x.max(y))
            });
            if h < max {
                bounds.push(Row {
                    coeffs: direction.clone(),
                    rhs: h,
                    form: f,
                    scale: 1.0,
                    norm: 0.0,
                });
            }
            if l > min {
                bounds.push(Row {
                    coeffs: direction.iter().map(|&(d, a)| (d, -a)).collect(),
                    rhs: -l,
                    form: f,
                    scale: -1.0,
                    norm: 0.0,
                });
            }
        }
        general.extend(bounds.iter());
        let nearest = Region {
            dims,
            lo: lo.clone(),
            hi: hi.clone(),
        };
        let point = nearest.nearest();
        // The box's nearest point is the cheapest of all when it meets
        // every other row.
        if general
            .iter()
            .all(|row| row.coeffs.iter().map(|&(d, a)| a * point[d]).sum::<f64>() <= row.rhs)
        {
            return Lp::Optimal(self.cost(&point), point);
        }
        // Variables: y_d = δ_d - lo_d ≥ 0 for each dimension of the group
        // with room, then t_d ≥ |δ_d| for those whose range holds 0.
        let free: Vec<usize> = self
            .group
            .iter()
            .copied()
            .filter(|&d| hi[d] > lo[d])
            .collect();
        let straddle: Vec<usize> = free
            .iter()
            .copied()
            .filter(|&d| lo[d] < 0.0 && hi[d] > 0.0)
            .collect();
        let n = free.len() + straddle.len();
        let mut c = vec![0.0; n];
        let mut constant = 0.0;
        for &d in self.group {
            let w = self.problem.params[d].weight;
            if hi[d] <= lo[d] {
                constant += w * lo[d].abs();
            } else if lo[d] >= 0.0 {
                c[free.iter().position(|&f| f == d).unwrap_or(0)] = w;
                constant += w * lo[d];
            } else if hi[d] <= 0.0 {
                c[free.iter().position(|&f| f == d).unwrap_or(0)] = -w;
                constant -= w * lo[d];
            }
        }
        for (k, &d) in straddle.iter().enumerate() {
            c[free.len() + k] = self.problem.params[d].weight;
        }
        let column = |d: usize| free.iter().position(|&f| f == d);
        let mut a: Vec<Vec<f64>> = Vec::new();
        let mut b: Vec<f64> = Vec::new();
        for row in &general {
            let mut r = vec![0.0; n];
            let mut rhs = row.rhs;
            for &(d, coeff) in &row.coeffs {
                rhs -= coeff * lo[d];
                if let Some(j) = column(d) {
                    r[j] += coeff;
                }
            }
            a.push(r);
            b.push(rhs);
        }
        for (j, &d) in free.iter().enumerate() {
            let mut r = vec![0.0; n];
            r[j] = 1.0;
            a.push(r);
            b.push(hi[d] - lo[d]);
        }
        for (k, &d) in straddle.iter().enumerate() {
            let j = column(d).unwrap_or(0);
            // y - t ≤ -lo and -y - t ≤ lo: t ≥ |y + lo|.
            let mut r = vec![0.0; n];
            r[j] = 1.0;
            r[free.len() + k] = -1.0;
            a.push(r);
            b.push(-lo[d]);
            let mut r = vec![0.0; n];
            r[j] = -1.0;
            r[free.len() + k] = -1.0;
            a.push(r);
            b.push(lo[d]);
        }
        match simplex::minimize(&c, &a, &b) {
            Lp::Optimal(value, y) => {
                let mut point = nearest.nearest();
                for (j, &d) in free.iter().enumerate() {
                    point[d] = (lo[d] + y[j]).clamp(lo[d], hi[d]);
                }
                Lp::Optimal(value + constant, point)
            }
            other => other,
        }
    }
}

#[cfg(test)]
mod tests {
    use std::sync::Arc;
    use std::time::Duration;

    use super::*;
    use crate::machine::ParamId;
    use crate::repair::formula::Atom;
    use crate::repair::problem::ProblemParam;
    use crate::repair::{CostMode, boxes, smt, weight};

    use crate::repair::TestRng as Rng;

    fn num(x: f64) -> Arc<Sym> {
        Arc::new(Sym::Num(x))
    }

    /// `Σ k·p` over one to three of the parameters, now and then through
    /// `abs`, `min` or `max`.
    fn term(rng: &mut Rng, dims: usize) -> Arc<Sym> {
        let mut sym = num(rng.int(-6, 6));
        for _ in 0..1 + rng.below(3) {
            let p = Arc::new(Sym::Param(ParamId(rng.below(dims as u64) as u32)));
            let k = [1.0, -1.0, 2.0, 0.5][rng.below(4) as usize];
            let scaled = Arc::new(Sym::Binary(BinaryOp::Mul, num(k), p));
            sym = Arc::new(Sym::Binary(BinaryOp::Add, sym, scaled));
        }
        match rng.below(8) {
            0 => Arc::new(Sym::Call(Builtin::Abs, vec![sym])),
            1 => Arc::new(Sym::Call(Builtin::Min, vec![sym, num(rng.int(-3, 3))])),
            2 => Arc::new(Sym::Call(Builtin::Max, vec![sym, num(rng.int(-3, 3))])),
            _ => sym,
        }
    }

    fn formula(rng: &mut Rng, dims: usize, depth: u32) -> Formula {
        if depth == 0 || rng.below(3) == 0 {
            let op = [Cmp::Lt, Cmp::Le, Cmp::Lt, Cmp::Le, Cmp::Eq, Cmp::Ne][rng.below(6) as usize];
            let (left, right) = if rng.below(2) == 0 {
                (term(rng, dims), num(rng.int(-8, 8)))
            } else {
                (num(rng.int(-8, 8)), term(rng, dims))
            };
            return Formula::Atom(Atom { left, op, right });
        }
        let parts = (0..2 + rng.below(2))
            .map(|_| formula(rng, dims, depth - 1))
            .collect();
        if rng.below(2) == 0 {
            Formula::And(parts)
        } else {
            Formula::Or(parts)
        }
    }

    fn random_problem(rng: &mut Rng) -> Problem {
        let dims = 2 + rng.below(5) as usize;
        let cost = CostMode::ALL[rng.below(3) as usize];
        let params = (0..dims)
            .map(|d| {
                let value = rng.int(-3, 3);
                let bounds =
                    (rng.below(3) == 0).then(|| (value - rng.int(1, 6), value + rng.int(1, 6)));
                ProblemParam {
                    id: ParamId(d as u32),
                    value,
                    lo: bounds.map_or(f64::NEG_INFINITY, |b| b.0),
                    hi: bounds.map_or(f64::INFINITY, |b| b.1),
                    weight: weight(cost, value, bounds),
                }
            })
            .collect();
        let corrections: Vec<Formula> = (0..1 + rng.below(6))
            .map(|_| formula(rng, dims, 2))
            .collect();
        // One penalty for all, or one each (corrections and kept timesteps).
        let shared = [1.0, 3.0, 10.0][rng.below(3) as usize];
        let each = rng.below(2) == 0;
        let penalties = corrections
            .iter()
            .map(|_| {
                if each {
                    [0.1, 1.0, 3.0, 10.0][rng.below(4) as usize]
                } else {
                    shared
                }
            })
            .collect();
        Problem {
            params,
            corrections,
            penalties,
        }
    }

    /// [`Formula::holds`], with `<=` and `==` allowed f64's error.
    fn holds_in_f64(f: &Formula, params: &[f64]) -> bool {
        match f {
            Formula::Const(b) => *b,
            Formula::And(parts) => parts.iter().all(|p| holds_in_f64(p, params)),
            Formula::Or(parts) => parts.iter().any(|p| holds_in_f64(p, params)),
            Formula::Atom(atom) => {
                let (Some(a), Some(b)) = (
                    formula::value(&atom.left, params),
                    formula::value(&atom.right, params),
                ) else {
                    return false;
                };
                let slack = 1e-12 * a.abs().max(b.abs()).max(1.0);
                match atom.op {
                    Cmp::Lt => a < b,
                    Cmp::Ne => a != b,
                    Cmp::Le => a <= b + slack,
                    Cmp::Eq => (a - b).abs() <= slack,
                }
            }
        }
    }

    fn far() -> Budget<'static> {
        Budget::new(Duration::from_secs(60), None)
    }

    #[test]
    fn the_optimum_is_z3s() {
        let mut rng = Rng(0x0dd_ba11_5eed_f00d);
        let mut compared = 0;
        for case in 0..300 {
            let problem = random_problem(&mut rng);
            let Some(polyhedra) = polyhedra_of(&problem) else {
                continue;
            };
            let found = solve(&problem, &polyhedra, far()).expect("no timeout");
            assert!(found.proven_optimal, "case {case}");
            let z3 = smt::solve(&problem, false, far()).expect("Z3 solves");
            let tolerance = 1e-6 * z3.objective.abs().max(1.0);
            assert!(
                (found.objective - z3.objective).abs() <= tolerance,
                "case {case}: engine {} vs Z3 {}\n{problem:?}\n{found:?}\n{z3:?}",
                found.objective,
                z3.objective
            );
            // What the engine claims holds at its values in f64, bounds too:
            // strict comparisons exactly (that is what the margin is for),
            // `<=` and `==` to within f64's error at a boundary (the
            // rounding step moves values off the boundary and re-checks on
            // the machine; `repair_properties` tests that end to end).
            let values = problem.values(&found.deltas);
            let mut by_id = vec![0.0; problem.params.len()];
            for (p, v) in problem.params.iter().zip(&values) {
                by_id[p.id.index()] = *v;
                assert!(p.lo <= *v && *v <= p.hi, "case {case}: bounds");
            }
            for (i, f) in problem.corrections.iter().enumerate() {
                if found.satisfied[i] {
                    assert!(
                        holds_in_f64(f, &by_id),
                        "case {case}: correction {i} claimed at {by_id:?}\n{f:?}"
                    );
                }
            }
            compared += 1;
        }
        assert!(compared > 250, "only {compared} problems were linear");
    }

    /// Turning formulas into polyhedra looks at the budget every 1,024
    /// corrections and stops at the first look that finds it spent.
    #[test]
    fn polyhedra_stop_at_the_look_that_finds_the_budget_spent() {
        use crate::repair::budget::Looks;
        let mut rng = Rng(0x5ee_b0d9);
        let mut problem = random_problem(&mut rng);
        let p = |d: u32| Arc::new(Sym::Param(ParamId(d)));
        let sum = Arc::new(Sym::Binary(BinaryOp::Add, p(0), p(1)));
        problem.corrections = (0..5_000)
            .map(|k| {
                Formula::Atom(Atom {
                    left: sum.clone(),
                    op: Cmp::Lt,
                    right: num((k % 7) as f64),
                })
            })
            .collect();
        problem.penalties = vec![1.0; 5_000];
        // Looks at corrections 0, 1,024, …, 4,096: five in all.
        for limit in [1, 2, 5] {
            let looks = Looks {
                limit,
                ..Default::default()
            };
            assert!(polyhedra_within(&problem, Budget::after_looks(&looks)).is_none());
            assert_eq!(
                looks.count.load(std::sync::atomic::Ordering::Relaxed),
                limit
            );
        }
        let looks = Looks {
            limit: 6,
            ..Default::default()
        };
        let whole = polyhedra_within(&problem, Budget::after_looks(&looks));
        assert_eq!(whole, Some(polyhedra_of(&problem)));
        assert_eq!(looks.count.load(std::sync::atomic::Ordering::Relaxed), 5);
    }

    /// A problem the change of coordinates takes (issue 31): thresholds on
    /// every parameter but the last, and atoms on one form over the first
    /// and the last (`p + β·q`), in random nests of `and` and `or`; the
    /// roles of the two swapped now and then (the form's first parameter
    /// without rows of its own).
    fn coupled_problem(rng: &mut Rng) -> Problem {
        let mut problem = random_problem(rng);
        let dims = problem.params.len();
        let (p, q) = if rng.below(3) == 0 {
            (dims - 1, 0)
        } else {
            (0, dims - 1)
        };
        let beta = [1.0, -1.0, 2.0, 0.5][rng.below(4) as usize];
        // The form's other parameter mostly bounded, and tightly: its
        // bounds are a window on the difference of the two coordinates.
        if rng.below(3) != 0 {
            let v = problem.params[q].value;
            problem.params[q].lo = v - rng.int(0, 2) - 0.5;
            problem.params[q].hi = v + rng.int(0, 2) + 0.5;
        }
        let param = |d: usize| Arc::new(Sym::Param(ParamId(d as u32)));
        fn atom(rng: &mut Rng, left: Arc<Sym>) -> Formula {
            let op = [Cmp::Lt, Cmp::Le][rng.below(2) as usize];
            let k = num(rng.int(-8, 8));
            let (left, right) = if rng.below(2) == 0 {
                (left, k)
            } else {
                (k, left)
            };
            Formula::Atom(Atom { left, op, right })
        }
        fn nest(rng: &mut Rng, depth: u32, leaf: &mut dyn FnMut(&mut Rng) -> Formula) -> Formula {
            if depth == 0 || rng.below(3) == 0 {
                return leaf(rng);
            }
            let parts = (0..2 + rng.below(2))
                .map(|_| nest(rng, depth - 1, leaf))
                .collect();
            if rng.below(2) == 0 {
                Formula::And(parts)
            } else {
                Formula::Or(parts)
            }
        }
        let mut leaf = |rng: &mut Rng| {
            if rng.below(3) == 0 {
                let scaled = Arc::new(Sym::Binary(BinaryOp::Mul, num(beta), param(q)));
                atom(rng, Arc::new(Sym::Binary(BinaryOp::Add, param(p), scaled)))
            } else {
                let mut d = rng.below(dims as u64 - 1) as usize;
                if d == q {
                    d = p;
                }
                atom(rng, param(d))
            }
        };
        let n = 1 + rng.below(8) as usize;
        problem.corrections = (0..n).map(|_| nest(rng, 2, &mut leaf)).collect();
        let h = problem.penalties[0];
        problem.penalties = (0..n)
            .map(|i| if i % 3 == 2 { 0.5 * h } else { h })
            .collect();
        problem
    }

    /// The corrections as `solve` sorts them: the open ones (neither never
    /// nor everywhere satisfied), and the penalty of those never satisfied.
    fn sorted(problem: &Problem, polyhedra: &Polyhedra) -> (Vec<u32>, f64) {
        let open = (0..problem.corrections.len() as u32)
            .filter(|&i| {
                let polys = &polyhedra.corrections[i as usize];
                !polys.is_empty() && !polys.iter().any(|p| p.is_empty())
            })
            .collect();
        let never = problem.penalty_of(
            (0..problem.corrections.len()).filter(|&i| polyhedra.corrections[i].is_empty()),
        );
        (open, never)
    }

    /// The line searches from changing nothing only ever improve the
    /// incumbent, to a point within the bounds whose objective is what
    /// they recorded and no better than Z3's optimum; they reach that
    /// optimum on most small problems.
    #[test]
    fn line_searches_improve_the_incumbent_within_the_optimum() {
        let mut rng = Rng(0x11e_5ea2_c4e5_0031);
        let (mut improved, mut optimal, mut cases) = (0, 0, 0);
        for case in 0..300 {
            let problem = random_problem(&mut rng);
            let Some(polyhedra) = polyhedra_of(&problem) else {
                continue;
            };
            let (members, never) = sorted(&problem, &polyhedra);
            let group: Vec<usize> = (0..problem.params.len()).collect();
            let mut search = Search::new(&problem, &polyhedra, &group, far());
            let zero = vec![0.0; group.len()];
            let unchanged = search.misses(&members, &zero);
            search.best = unchanged;
            search.line_searches(&members);
            let point = search.best_point.clone();
            let objective = search.cost(&point) + search.misses(&members, &point);
            let z3 = smt::solve(&problem, false, far()).expect("Z3 solves");
            let tolerance = 1e-6 * z3.objective.abs().max(1.0);
            assert!(search.best <= unchanged, "case {case}: worse than nothing");
            assert!(
                (objective - search.best).abs() <= tolerance,
                "case {case}: recorded {} but the point's objective is {objective}",
                search.best
            );
            assert!(
                search.best + never >= z3.objective - tolerance,
                "case {case}: {} + {never} below Z3's optimum {}\n{problem:?}",
                search.best,
                z3.objective
            );
            for (d, p) in problem.params.iter().enumerate() {
                let (lo, hi) = problem.delta_bounds(d);
                assert!(
                    lo <= point[d] && point[d] <= hi,
                    "case {case}: {p:?} out of bounds"
                );
            }
            // Only where changing nothing is not already optimal.
            if z3.objective + tolerance < unchanged + never {
                cases += 1;
                improved += usize::from(search.best < unchanged - tolerance);
                optimal += usize::from(search.best + never <= z3.objective + tolerance);
            }
        }
        assert!(improved * 10 >= cases * 9, "{improved} of {cases} improved");
        assert!(optimal * 3 >= cases * 2, "{optimal} of {cases} optimal");
    }

    /// Problems whose forms are a change of coordinates go to the
    /// threshold search with a coupled cost, and it reaches Z3's optimum.
    #[test]
    fn coupled_coordinates_reach_z3s_optimum() {
        let mut rng = Rng(0xc0_0b1e_d5ea_2031);
        let mut coupled = 0;
        for case in 0..300 {
            let problem = coupled_problem(&mut rng);
            let Some(polyhedra) = polyhedra_of(&problem) else {
                continue;
            };
            let (everyone, never) = sorted(&problem, &polyhedra);
            let dims: Vec<usize> = (0..problem.params.len()).collect();
            let z3 = smt::solve(&problem, false, far()).expect("Z3 solves");
            let tolerance = 1e-6 * z3.objective.abs().max(1.0);
            // The threshold search in the new coordinates, on its own (the
            // engine hands over to it only once the corrections conflict).
            let shape = Thresholds::shape(&problem, &polyhedra, &dims, &everyone);
            if let Some(thresholds) = shape
                .and_then(|shape| Thresholds::of(&problem, &polyhedra, &dims, &everyone, shape))
            {
                coupled += 1;
                let seed = thresholds.local(&vec![0.0; dims.len()]);
                let (point, objective, _, finished) = thresholds.solve(seed, far());
                assert!(finished, "case {case}");
                assert!(
                    (objective + never - z3.objective).abs() <= tolerance,
                    "case {case}: coupled {} vs Z3 {}\n{problem:?}",
                    objective + never,
                    z3.objective
                );
                let satisfied: Vec<bool> = polyhedra
                    .corrections
                    .iter()
                    .map(|polys| polys.iter().any(|p| holds_at(p, &point)))
                    .collect();
                assert!(
                    (problem.objective(&point, &satisfied) - z3.objective).abs() <= tolerance,
                    "case {case}: the coupled point's objective"
                );
            }
            let found = solve(&problem, &polyhedra, far()).expect("no timeout");
            assert!(found.proven_optimal, "case {case}");
            assert!(
                (found.objective - z3.objective).abs() <= tolerance,
                "case {case}: engine {} vs Z3 {}\n{problem:?}\n{found:?}\n{z3:?}",
                found.objective,
                z3.objective
            );
            let values = problem.values(&found.deltas);
            for (p, v) in problem.params.iter().zip(&values) {
                assert!(p.lo <= *v && *v <= p.hi, "case {case}: bounds");
            }
            let mut by_id = vec![0.0; problem.params.len()];
            for (p, v) in problem.params.iter().zip(&values) {
                by_id[p.id.index()] = *v;
            }
            for (i, f) in problem.corrections.iter().enumerate() {
                if found.satisfied[i] {
                    assert!(
                        holds_in_f64(f, &by_id),
                        "case {case}: correction {i} claimed"
                    );
                }
            }
        }
        assert!(
            coupled > 100,
            "only {coupled} problems took the change of coordinates"
        );
    }

    /// The thresholds relaxation's floor never exceeds Z3's optimum, and
    /// its incumbent is a real point: no better than that optimum.
    #[test]
    fn the_thresholds_relaxation_bounds_the_optimum_from_below() {
        let mut rng = Rng(0x7e1a_5ed0_0000_0031);
        let mut floors = 0;
        for case in 0..400 {
            let problem = random_problem(&mut rng);
            let Some(polyhedra) = polyhedra_of(&problem) else {
                continue;
            };
            let (members, never) = sorted(&problem, &polyhedra);
            if members.is_empty() {
                continue;
            }
            let group: Vec<usize> = (0..problem.params.len()).collect();
            let mut search = Search::new(&problem, &polyhedra, &group, far());
            search.best = search.misses(&members, &vec![0.0; group.len()]);
            let start = search.start();
            search.relax(&members, &start, &RELAXATIONS);
            let z3 = smt::solve(&problem, false, far()).expect("Z3 solves");
            let tolerance = 1e-6 * z3.objective.abs().max(1.0);
            assert!(
                search.floor + never <= z3.objective + tolerance,
                "case {case}: floor {} + {never} above Z3's {}\n{problem:?}",
                search.floor,
                z3.objective
            );
            assert!(
                search.best + never >= z3.objective - tolerance,
                "case {case}: incumbent {} + {never} below Z3's {}",
                search.best,
                z3.objective
            );
            floors += usize::from(search.floor > 0.0);
        }
        assert!(floors > 40, "only {floors} relaxations raised a floor");
    }

    /// What a correction needs alone, against Z3: satisfiable within the
    /// bounds at the same least cost, only without them, or not at all.
    #[test]
    fn a_correction_alone_costs_what_z3_says() {
        let mut rng = Rng(0xa10e_5eed_0000_0014);
        let (mut costs, mut outside, mut contradictory) = (0, 0, 0);
        for case in 0..150 {
            let problem = random_problem(&mut rng);
            for i in 0..problem.corrections.len() {
                let Some(found) = alone(&problem, i) else {
                    continue;
                };
                let one = |bounded: bool| {
                    let mut one = Problem {
                        corrections: vec![problem.corrections[i].clone()],
                        penalties: vec![1e6],
                        ..problem.clone()
                    };
                    if !bounded {
                        for p in &mut one.params {
                            (p.lo, p.hi) = (f64::NEG_INFINITY, f64::INFINITY);
                        }
                    }
                    let z3 = smt::solve(&one, false, far()).expect("Z3 solves");
                    z3.satisfied[0].then_some(z3.objective)
                };
                match (found, one(true)) {
                    (boxes::Alone::Cost(cost), Some(z3)) => {
                        assert!(
                            (cost - z3).abs() <= 1e-6 * z3.max(1.0),
                            "case {case}, correction {i}: {cost} vs Z3 {z3}\n{problem:?}"
                        );
                        costs += 1;
                    }
                    (boxes::Alone::OutsideBounds, None) => {
                        assert!(one(false).is_some(), "case {case}, correction {i}");
                        outside += 1;
                    }
                    (boxes::Alone::Contradictory, None) => {
                        assert!(one(false).is_none(), "case {case}, correction {i}");
                        contradictory += 1;
                    }
                    (found, z3) => panic!(
                        "case {case}, correction {i}: {found:?}, Z3 says {z3:?}\n{problem:?}"
                    ),
                }
            }
        }
        assert!(
            costs > 100 && outside > 0 && contradictory > 0,
            "{costs} costs, {outside} outside the bounds, {contradictory} contradictory"
        );
    }

    #[test]
    fn threshold_problems_get_the_threshold_solvers_answer() {
        let mut rng = Rng(0x7e57_ab1e_0000_0001);
        for case in 0..300 {
            let dims = 1 + rng.below(4) as usize;
            let params = (0..dims)
                .map(|d| ProblemParam {
                    id: ParamId(d as u32),
                    value: rng.int(-3, 3),
                    lo: f64::NEG_INFINITY,
                    hi: f64::INFINITY,
                    weight: [1.0, 0.5, 2.0][rng.below(3) as usize],
                })
                .collect();
            let atom = |rng: &mut Rng| {
                let p = Arc::new(Sym::Param(ParamId(rng.below(dims as u64) as u32)));
                let op = [Cmp::Lt, Cmp::Le, Cmp::Ne][rng.below(3) as usize];
                let k = num(rng.int(-8, 8));
                let (left, right) = if rng.below(2) == 0 { (p, k) } else { (k, p) };
                Formula::Atom(Atom { left, op, right })
            };
            let corrections: Vec<Formula> = (0..1 + rng.below(10))
                .map(|_| {
                    let parts = (0..1 + rng.below(3)).map(|_| atom(&mut rng)).collect();
                    if rng.below(2) == 0 {
                        Formula::And(parts)
                    } else {
                        Formula::Or(parts)
                    }
                })
                .collect();
            let h = [1.0, 4.0][rng.below(2) as usize];
            let penalties = corrections
                .iter()
                .map(|_| if rng.below(3) == 0 { h / 4.0 } else { h })
                .collect();
            let problem = Problem {
                params,
                corrections,
                penalties,
            };
            let boxes = boxes::boxes_of(&problem).expect("thresholds");
            let thresholds = boxes::solve(&problem, &boxes, far()).expect("solves");
            let polyhedra = polyhedra_of(&problem).expect("linear");
            let linear = solve(&problem, &polyhedra, far()).expect("solves");
            assert!(
                (thresholds.objective - linear.objective).abs()
                    <= 1e-9 * thresholds.objective.max(1.0),
                "case {case}: thresholds {} vs linear {}\n{problem:?}",
                thresholds.objective,
                linear.objective
            );
        }
    }

    #[test]
    fn piecewise_functions_split_into_their_pieces() {
        let p = Arc::new(Sym::Param(ParamId(0)));
        let abs = Sym::Call(Builtin::Abs, vec![p.clone()]);
        assert_eq!(pieces(&abs).map(|p| p.len()), Some(2));
        let clamp = Sym::Call(Builtin::Clamp, vec![p.clone(), num(0.0), num(1.0)]);
        assert_eq!(pieces(&clamp).map(|p| p.len()), Some(4));
        let product = Sym::Binary(BinaryOp::Mul, p.clone(), p);
        assert!(pieces(&product).is_none());
    }
}
