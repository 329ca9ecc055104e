//! An exact solver for the common case: every atom of every correction
//! bounds a single parameter (a threshold compared with a measured value).
//!
//! Then each φ_i is a union of boxes in δ-space, and the objective
//! `Σ H·[δ ∉ φ_i] + Σ w_p·|δ_p|` has an optimum whose every coordinate is 0
//! or an endpoint of a box interval: for the set of boxes an optimum lies
//! in, the cheapest point of their intersection is the coordinate-wise
//! projection of 0 onto it. The search below enumerates those candidates
//! parameter by parameter, cheapest first, with branch and bound on the
//! objective, and solves the last parameter of each branch by a sweep. It
//! splits the problem into groups of parameters that no correction links,
//! which it solves independently.
//!
//! Strict comparisons get the same small margin as in the SMT encoding, so
//! every interval is closed and the optimum is attained. Tests compare the
//! result with exhaustive enumeration and with Z3.

use super::budget::Budget;
use super::chunks;
use super::formula::{Cmp, Formula};
use super::problem::{Problem, Solution, SolveError, groups};
use crate::machine::ParamId;

/// A closed interval `[lo, hi]` on one dimension of δ-space.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Interval {
    pub(crate) dim: usize,
    pub(crate) lo: f64,
    pub(crate) hi: f64,
}

/// A conjunction of intervals on distinct dimensions, sorted by dimension.
/// Empty means "everywhere".
pub(crate) type Bx = Vec<Interval>;

/// Two dimensions of a search whose costs are coupled: the linear engine's
/// change of coordinates (`linear::Thresholds`) makes `z` a form
/// over two parameters and `y` the coordinate of one of them, so that the
/// other's change is `z - y`. The objective adds `c·|z - y|` (dimension
/// `z` itself weighs nothing) and the other's bounds hold `z - y` inside
/// `window`, which contains 0. Every atom stays a threshold on one
/// dimension; only the plane of the last two levels sees the coupling.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Coupling {
    pub(crate) y: usize,
    pub(crate) z: usize,
    pub(crate) c: f64,
    pub(crate) window: (f64, f64),
}

impl Coupling {
    /// What the other parameter's change costs at (y, z).
    pub(crate) fn cost(&self, y: f64, z: f64) -> f64 {
        self.c * (z - y).abs()
    }

    /// The shifts that put `z - y` on 0 or on an end of the window.
    fn shifts(self) -> impl Iterator<Item = f64> {
        [0.0, self.window.0, self.window.1]
            .into_iter()
            .filter(|s| s.is_finite())
    }
}

/// Largest number of boxes a single correction may expand to before the
/// problem is handed to the SMT solver instead (the search keeps a
/// correction's live boxes as a 64-bit mask).
const MAX_BOXES: usize = 64;

/// The boxes of each correction, if every atom bounds one parameter and the
/// expansion stays small. Boxes are clipped to the bounds.
#[cfg(test)]
pub(crate) fn boxes_of(problem: &Problem) -> Option<Vec<Vec<Bx>>> {
    boxes_of_one_by_one(problem, || false).flatten()
}

/// [`boxes_of`] while the budget lasts (looking at it every 1,024
/// corrections): `None` once it is spent.
pub(crate) fn boxes_within(problem: &Problem, budget: Budget<'_>) -> Option<Option<Vec<Vec<Bx>>>> {
    boxes_of_one_by_one(problem, || budget.spent())
}

fn boxes_of_one_by_one(
    problem: &Problem,
    spent: impl Fn() -> bool,
) -> Option<Option<Vec<Vec<Bx>>>> {
    let mut out = Vec::with_capacity(problem.corrections.len());
    for (i, formula) in problem.corrections.iter().enumerate() {
        if i % 1_024 == 0 && spent() {
            return None;
        }
        let Some(mut boxes) = dnf(problem, formula) else {
            return Some(None);
        };
        boxes.retain_mut(|b| clip(problem, b));
        let boxes = without_subsumed(boxes);
        if boxes.len() > MAX_BOXES {
            return Some(None);
        }
        out.push(boxes);
    }
    Some(Some(out))
}

/// What correction `i` needs on its own.
#[derive(Debug)]
pub(crate) enum Alone {
    /// Its paths to the expected state contradict themselves.
    Contradictory,
    /// Only values outside the bounds satisfy it.
    OutsideBounds,
    /// The cheapest change that satisfies it, Σ w_p·|δ_p|.
    Cost(f64),
}

/// `None` when the correction is not a union of boxes.
pub(crate) fn alone(problem: &Problem, i: usize) -> Option<Alone> {
    let boxes = dnf(problem, &problem.corrections[i])?;
    if boxes.is_empty() {
        return Some(Alone::Contradictory);
    }
    let cost = boxes
        .into_iter()
        .filter_map(|mut b| {
            clip(problem, &mut b).then(|| {
                b.iter()
                    .map(|iv| {
                        let nearest = 0.0_f64.clamp(iv.lo, iv.hi);
                        problem.params[iv.dim].weight * nearest.abs()
                    })
                    .sum::<f64>()
            })
        })
        .min_by(f64::total_cmp);
    Some(match cost {
        Some(cost) => Alone::Cost(cost),
        None => Alone::OutsideBounds,
    })
}

fn dim_of(problem: &Problem, id: ParamId) -> Option<usize> {
    problem.params.iter().position(|p| p.id == id)
}

fn dnf(problem: &Problem, formula: &Formula) -> Option<Vec<Bx>> {
    Some(match formula {
        Formula::Const(true) => vec![Vec::new()],
        Formula::Const(false) => Vec::new(),
        Formula::Atom(atom) => {
            let difference = atom.difference()?;
            match difference.coeffs.as_slice() {
                [] => {
                    let c = difference.constant;
                    let holds = match atom.op {
                        Cmp::Lt => c < 0.0,
                        Cmp::Le => c <= 0.0,
                        Cmp::Eq => c == 0.0,
                        Cmp::Ne => c != 0.0,
                    };
                    if holds { vec![Vec::new()] } else { Vec::new() }
                }
                [(id, a)] => {
                    let dim = dim_of(problem, *id)?;
                    let param = &problem.params[dim];
                    // a·(P + δ) + c op 0  ⇔  a·δ op -(a·P + c)
                    let k = -(a * param.value + difference.constant) / a;
                    if !k.is_finite() {
                        return None;
                    }
                    let m = problem.margin(dim, k);
                    let below = |hi: f64| Interval {
                        dim,
                        lo: f64::NEG_INFINITY,
                        hi,
                    };
                    let above = |lo: f64| Interval {
                        dim,
                        lo,
                        hi: f64::INFINITY,
                    };
                    let positive = *a > 0.0;
                    match atom.op {
                        Cmp::Lt if positive => vec![vec![below(k - m)]],
                        Cmp::Lt => vec![vec![above(k + m)]],
                        Cmp::Le if positive => vec![vec![below(k)]],
                        Cmp::Le => vec![vec![above(k)]],
                        Cmp::Eq => vec![vec![Interval { dim, lo: k, hi: k }]],
                        Cmp::Ne => vec![vec![below(k - m)], vec![above(k + m)]],
                    }
                }
                _ => return None,
            }
        }
        Formula::Or(parts) => {
            let mut out = Vec::new();
            for part in parts {
                out.extend(dnf(problem, part)?);
                if out.len() > MAX_BOXES {
                    return None;
                }
            }
            out
        }
        Formula::And(parts) => {
            let mut out: Vec<Bx> = vec![Vec::new()];
            for part in parts {
                let part = dnf(problem, part)?;
                let mut next = Vec::new();
                for a in &out {
                    for b in &part {
                        if let Some(both) = intersect(a, b) {
                            next.push(both);
                        }
                    }
                }
                if next.len() > MAX_BOXES {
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

/// Whether box `a` lies inside box `b` (an unconstrained dimension of `b`
/// contains anything).
fn inside(a: &Bx, b: &Bx) -> bool {
    b.iter().all(|bi| {
        a.iter()
            .find(|ai| ai.dim == bi.dim)
            .is_some_and(|ai| bi.lo <= ai.lo && ai.hi <= bi.hi)
    })
}

/// The union without boxes that another box of it contains: the same set,
/// fewer boxes (`x ≤ 3 ∪ x ≤ 5` is `x ≤ 5`).
fn without_subsumed(boxes: Vec<Bx>) -> Vec<Bx> {
    let mut kept: Vec<Bx> = Vec::with_capacity(boxes.len());
    for b in boxes {
        if kept.iter().any(|k| inside(&b, k)) {
            continue;
        }
        kept.retain(|k| !inside(k, &b));
        kept.push(b);
    }
    kept
}

fn intersect(a: &Bx, b: &Bx) -> Option<Bx> {
    let mut out = a.clone();
    for iv in b {
        match out.iter_mut().find(|x| x.dim == iv.dim) {
            Some(x) => {
                x.lo = x.lo.max(iv.lo);
                x.hi = x.hi.min(iv.hi);
                if x.lo > x.hi {
                    return None;
                }
            }
            None => out.push(*iv),
        }
    }
    out.sort_by_key(|iv| iv.dim);
    Some(out)
}

/// Clips a box to the parameters' bounds; whether anything is left.
fn clip(problem: &Problem, b: &mut Bx) -> bool {
    for iv in b.iter_mut() {
        let (lo, hi) = problem.delta_bounds(iv.dim);
        iv.lo = iv.lo.max(lo);
        iv.hi = iv.hi.min(hi);
        if iv.lo > iv.hi {
            return false;
        }
    }
    true
}

/// The boxes as far as an optimum can reach: no optimum costs more than
/// `reach` (the objective of changing nothing), so none has |δ_p| above
/// reach / w_p. Intervals are clipped to that region and boxes outside it
/// dropped; a piece with a box holding the whole region holds at every
/// optimum, and becomes one box that constrains nothing. Most kept
/// timesteps are such pieces: far from any threshold a repair can move.
pub(crate) fn within_reach(problem: &Problem, pieces: &[Vec<Bx>], reach: f64) -> Vec<Vec<Bx>> {
    let far: Vec<f64> = problem
        .params
        .iter()
        .map(|p| {
            let r = reach / p.weight;
            // A hair wider than exact: rounding never cuts an optimum off.
            r + 1e-9 * r.abs().max(1.0)
        })
        .collect();
    pieces
        .iter()
        .map(|boxes| {
            let holds_all = boxes.iter().any(|b| {
                b.iter()
                    .all(|iv| iv.lo <= -far[iv.dim] && far[iv.dim] <= iv.hi)
            });
            if holds_all {
                return vec![Vec::new()];
            }
            boxes
                .iter()
                .filter_map(|b| {
                    let mut b = b.clone();
                    for iv in &mut b {
                        iv.lo = iv.lo.max(-far[iv.dim]);
                        iv.hi = iv.hi.min(far[iv.dim]);
                        if iv.lo > iv.hi {
                            return None;
                        }
                    }
                    Some(b)
                })
                .collect()
        })
        .collect()
}

/// Solves the problem exactly (or returns the best found when the budget
/// is spent, with `Err(Timeout)`).
pub(crate) fn solve(
    problem: &Problem,
    corrections: &[Vec<Bx>],
    budget: Budget<'_>,
) -> Result<Solution, SolveError> {
    solve_within(problem, corrections, None, budget, u64::MAX)
}

/// [`solve`] with two dimensions' costs coupled (see [`Coupling`]); the
/// solution's objective includes the coupled cost. `seed`, a point and its
/// objective, is the first incumbent when the dimensions make one group.
pub(crate) fn solve_coupled(
    problem: &Problem,
    corrections: &[Vec<Bx>],
    coupling: Coupling,
    seed: Option<(Vec<f64>, f64)>,
    budget: Budget<'_>,
) -> Result<Solution, SolveError> {
    solve_seeded(problem, corrections, Some(coupling), seed, budget, u64::MAX)
}

/// [`solve`], stopping each group's search after `node_limit` nodes as a
/// timeout would (for tests of what a search cut short proves).
fn solve_within(
    problem: &Problem,
    corrections: &[Vec<Bx>],
    coupling: Option<Coupling>,
    budget: Budget<'_>,
    node_limit: u64,
) -> Result<Solution, SolveError> {
    solve_seeded(problem, corrections, coupling, None, budget, node_limit)
}

fn solve_seeded(
    problem: &Problem,
    corrections: &[Vec<Bx>],
    coupling: Option<Coupling>,
    seed: Option<(Vec<f64>, f64)>,
    budget: Budget<'_>,
    node_limit: u64,
) -> Result<Solution, SolveError> {
    let dims = problem.params.len();
    // The coupled dimensions share a cost: one group, whatever links them.
    // One more link for a coupling, as a box over its two dimensions.
    let linked: Vec<Bx> = coupling.map_or_else(Vec::new, |c| {
        vec![
            [c.y, c.z]
                .map(|dim| Interval {
                    dim,
                    lo: 0.0,
                    hi: 0.0,
                })
                .to_vec(),
        ]
    });
    let (groups, group_of) = groups(
        dims,
        corrections
            .iter()
            .chain(std::iter::once(&linked))
            .map(|boxes| boxes.iter().flatten().map(|iv| iv.dim)),
    );
    let mut deltas = vec![0.0; dims];
    let mut timed_out = false;
    // Each group's proven bound, and H for each correction that never holds.
    let never = (0..corrections.len()).filter(|&i| corrections[i].is_empty());
    let mut lower_bound = problem.penalty_of(never);
    // The corrections of each group: those whose boxes constrain one of its
    // dimensions. Corrections with an unconstrained box always hold;
    // corrections without boxes never do.
    let mut members: Vec<Vec<usize>> = vec![Vec::new(); groups.len()];
    for (i, boxes) in corrections.iter().enumerate() {
        if boxes.is_empty() || boxes.iter().any(|b| b.is_empty()) {
            continue;
        }
        if let Some(iv) = boxes.iter().flatten().next() {
            members[group_of[iv.dim]].push(i);
        }
    }
    let searched = members.iter().filter(|m| !m.is_empty()).count();
    let mut seed = seed.filter(|(point, _)| searched == 1 && point.len() == dims);
    for (group, members) in groups.iter().zip(&members) {
        if members.is_empty() {
            continue;
        }
        let mut search = Search::new(
            problem,
            corrections,
            group,
            members,
            coupling,
            budget,
            node_limit,
        );
        if let Some((point, objective)) = seed.take() {
            search.best = objective;
            for &d in group {
                search.best_assign[d] = point[d];
            }
        }
        lower_bound += search.run();
        timed_out |= search.timed_out;
        for &d in group {
            deltas[d] = search.best_assign[d];
        }
    }
    let satisfied: Vec<bool> = corrections
        .iter()
        .map(|boxes| boxes.iter().any(|b| contains(b, &deltas)))
        .collect();
    let objective = problem.objective(&deltas, &satisfied)
        + coupling.map_or(0.0, |c| c.cost(deltas[c.y], deltas[c.z]));
    let solution = Solution {
        deltas,
        satisfied,
        objective,
        proven_optimal: !timed_out,
        // A finished search proves its optimum; the sum of the groups'
        // optima is the same number but for rounding.
        lower_bound: if timed_out {
            lower_bound.min(objective)
        } else {
            objective
        },
    };
    if timed_out {
        Err(SolveError::Timeout(Some(solution)))
    } else {
        Ok(solution)
    }
}

/// Whether `objective` beats `best` by more than rounding.
fn improves(best: f64, objective: f64) -> bool {
    !best.is_finite() || objective < best - 1e-12 * best.abs().max(1.0)
}

/// The values of an interval's dimension worth trying for it: an optimum
/// moves a parameter away from 0 only as far as the nearest end of an
/// interval it needs, so `lo` when it lies above 0 and `hi` when below.
fn toward(iv: Interval) -> Option<f64> {
    if iv.lo > 0.0 && iv.lo.is_finite() {
        Some(iv.lo)
    } else if iv.hi < 0.0 && iv.hi.is_finite() {
        Some(iv.hi)
    } else {
        None
    }
}

/// A segment tree over candidate values: range add, and the maximum of
/// all or of a range, with its position (the leftmost on ties) found only
/// when asked for. Bottom-up, without pushing adds down: each node holds
/// the maximum of its subtree including the adds applied to the whole
/// subtree, so a node is one number and the maximum of all is the root's.
#[derive(Default)]
struct MaxTree {
    size: usize,
    /// For each node, the maximum of its subtree and what was added to the
    /// whole subtree, side by side: a pull reads a node's two children
    /// and writes it, two cache lines where separate arrays took three
    /// (the tree of a plane over 100,000 corrections is megabytes).
    nodes: Vec<Node>,
}

impl MaxTree {
    #[cfg(test)]
    fn new(initial: &[f64]) -> MaxTree {
        let mut tree = MaxTree::default();
        tree.reset(initial);
        tree
    }

    fn reset(&mut self, initial: &[f64]) {
        let size = initial.len().max(1).next_power_of_two();
        self.size = size;
        self.nodes.clear();
        self.nodes.resize(
            2 * size,
            Node {
                best: f64::NEG_INFINITY,
                added: 0.0,
            },
        );
        for (node, &v) in self.nodes[size..].iter_mut().zip(initial) {
            node.best = v;
        }
        for i in (1..size).rev() {
            self.pull(i);
        }
    }

    fn pull(&mut self, i: usize) {
        let best = self.nodes[2 * i].best.max(self.nodes[2 * i + 1].best);
        let node = &mut self.nodes[i];
        node.best = best + node.added;
    }

    /// Adds `v` to the leaves `from..to`.
    fn add(&mut self, from: usize, to: usize, v: f64) {
        let to = to.min(self.size);
        if from >= to {
            return;
        }
        let (mut l, mut r) = (from + self.size, to + self.size);
        let (l0, r0) = (l, r - 1);
        while l < r {
            if l & 1 == 1 {
                self.nodes[l].best += v;
                self.nodes[l].added += v;
                l += 1;
            }
            if r & 1 == 1 {
                r -= 1;
                self.nodes[r].best += v;
                self.nodes[r].added += v;
            }
            l >>= 1;
            r >>= 1;
        }
        let (mut a, mut b) = (l0 >> 1, r0 >> 1);
        while a > 0 {
            self.pull(a);
            if b != a {
                self.pull(b);
            }
            a >>= 1;
            b >>= 1;
        }
    }

    fn max(&self) -> f64 {
        self.nodes[1].best
    }

    /// The leftmost leaf reaching the maximum of the subtree of `node`.
    fn leaf_below(&self, mut node: usize) -> usize {
        while node < self.size {
            node =
                2 * node + usize::from(self.nodes[2 * node + 1].best > self.nodes[2 * node].best);
        }
        node - self.size
    }

    /// The maximum over the leaves `from..to`, `None` when the range is
    /// empty.
    fn max_in(&self, from: usize, to: usize) -> Option<f64> {
        let to = to.min(self.size);
        (from < to).then(|| self.max_below(1, 0, self.size, from, to))
    }

    /// [`MaxTree::max_in`]'s maximum within the subtree of `node`, which
    /// spans `lo..hi` and meets `from..to`: what its ancestors added is not
    /// in.
    fn max_below(&self, node: usize, lo: usize, hi: usize, from: usize, to: usize) -> f64 {
        if from <= lo && hi <= to {
            return self.nodes[node].best;
        }
        let mid = (lo + hi) / 2;
        let left = if from < mid {
            self.max_below(2 * node, lo, mid, from, to)
        } else {
            f64::NEG_INFINITY
        };
        let right = if mid < to {
            self.max_below(2 * node + 1, mid, hi, from, to)
        } else {
            f64::NEG_INFINITY
        };
        left.max(right) + self.nodes[node].added
    }

    /// Where [`MaxTree::max_in`] is reached over `from..to`, which must
    /// not be empty.
    fn position_in(&self, from: usize, to: usize) -> usize {
        self.position_below(1, 0, self.size, from, to.min(self.size))
            .1
    }

    fn position_below(
        &self,
        node: usize,
        lo: usize,
        hi: usize,
        from: usize,
        to: usize,
    ) -> (f64, usize) {
        if from <= lo && hi <= to {
            return (self.nodes[node].best, self.leaf_below(node));
        }
        let mid = (lo + hi) / 2;
        let left = (from < mid).then(|| self.position_below(2 * node, lo, mid, from, to));
        let right = (mid < to).then(|| self.position_below(2 * node + 1, mid, hi, from, to));
        let (v, i) = match (left, right) {
            (Some(l), Some(r)) => {
                if r.0 > l.0 {
                    r
                } else {
                    l
                }
            }
            (Some(l), None) => l,
            (None, Some(r)) => r,
            (None, None) => (f64::NEG_INFINITY, 0),
        };
        (v + self.nodes[node].added, i)
    }
}

/// A node of a [`MaxTree`].
#[derive(Clone, Copy)]
struct Node {
    best: f64,
    added: f64,
}

/// The tree of a plane without a coupling: the values `initial[z] +
/// Σ_{k ≤ z} d[k]` of a difference array `d`, whose maximum is the root's.
/// A range add is one or two point changes of `d`, each one path to the
/// root; one that starts at 0 is a shift of all (kept apart) and one
/// change, as is one that runs to the end, the plane's commonest ranges
/// (half planes). [`MaxTree`]'s range add walks two paths and the nodes
/// between them.
#[derive(Default)]
struct SumTree {
    size: usize,
    len: usize,
    nodes: Vec<SumNode>,
    /// What was added to every value.
    shift: f64,
}

/// A node of a [`SumTree`]: Σ d over its leaves, and the maximum over them
/// of `initial[z]` plus Σ d from its first leaf to z.
#[derive(Clone, Copy)]
struct SumNode {
    sum: f64,
    best: f64,
}

impl SumTree {
    #[cfg(test)]
    fn new(initial: &[f64]) -> SumTree {
        let mut tree = SumTree::default();
        tree.reset(initial);
        tree
    }

    fn reset(&mut self, initial: &[f64]) {
        let size = initial.len().max(1).next_power_of_two();
        self.size = size;
        self.len = initial.len();
        self.shift = 0.0;
        self.nodes.clear();
        self.nodes.resize(
            2 * size,
            SumNode {
                sum: 0.0,
                best: f64::NEG_INFINITY,
            },
        );
        for (node, &v) in self.nodes[size..].iter_mut().zip(initial) {
            node.best = v;
        }
        for i in (1..size).rev() {
            self.join(i);
        }
    }

    fn join(&mut self, i: usize) {
        let (l, r) = (self.nodes[2 * i], self.nodes[2 * i + 1]);
        self.nodes[i] = SumNode {
            sum: l.sum + r.sum,
            best: l.best.max(l.sum + r.best),
        };
    }

    /// Adds `v` to `d[at]`: to every value from `at` on.
    fn bump(&mut self, at: usize, v: f64) {
        if at >= self.len {
            return;
        }
        let mut i = at + self.size;
        self.nodes[i].sum += v;
        self.nodes[i].best += v;
        i >>= 1;
        while i > 0 {
            self.join(i);
            i >>= 1;
        }
    }

    /// Adds `v` to the values `from..to`.
    fn add(&mut self, from: usize, to: usize, v: f64) {
        let to = to.min(self.len);
        if from >= to {
            return;
        }
        if from == 0 {
            self.shift += v;
        } else {
            self.bump(from, v);
        }
        self.bump(to, -v);
    }

    fn max(&self) -> f64 {
        self.nodes[1].best + self.shift
    }

    /// Where [`SumTree::max`] is reached, the leftmost on ties.
    fn position(&self) -> usize {
        let mut i = 1;
        while i < self.size {
            let (l, r) = (self.nodes[2 * i], self.nodes[2 * i + 1]);
            i = 2 * i + usize::from(l.sum + r.best > l.best);
        }
        i - self.size
    }
}

pub(crate) fn contains(b: &Bx, point: &[f64]) -> bool {
    b.iter()
        .all(|iv| iv.lo <= point[iv.dim] && point[iv.dim] <= iv.hi)
}

/// Corrections a search works through between two readings of the clock:
/// about a millisecond.
const LOOK_WORK: u64 = 4_096;

/// Open corrections from which two planes of [`Search::ranges`] are worth
/// a second core (a plane over them takes about a millisecond).
const PARALLEL_PLANE: usize = 2_000;

/// Open corrections from which [`Search::ranges`] dives for an incumbent
/// first.
const DIVE_FROM: usize = 1_000;

/// Branch and bound over one group of dimensions.
struct Search<'a> {
    problem: &'a Problem,
    corrections: &'a [Vec<Bx>],
    /// The group's dimensions in search order; the last is swept.
    order: Vec<usize>,
    /// For each correction and box, the deepest level it constrains.
    /// For each correction and level, the boxes that constrain nothing
    /// below that level: one of them alive means the correction holds.
    done: Vec<Vec<u64>>,
    /// `spans[level][first[i] + b]`: the interval of correction `i`'s box
    /// `b` on the dimension of `level` (all of it when the box does not
    /// bound it), for the levels above the last, which
    /// [`Search::narrow`] reads for every open correction.
    spans: Vec<Vec<(f64, f64)>>,
    first: Vec<u32>,
    members: &'a [usize],
    best: f64,
    best_assign: Vec<f64>,
    assign: Vec<f64>,
    budget: Budget<'a>,
    nodes: u64,
    /// Corrections worked through since the clock was last read.
    work: u64,
    /// The search stops after this many nodes, as on a timeout.
    node_limit: u64,
    timed_out: bool,
    /// The last two dimensions' candidates, for [`Search::plane`].
    plane: Option<Plane>,
    /// Scratch space of [`Search::plane`], kept between planes, and a
    /// second one for a plane solved beside it on another core.
    buffers: PlaneBuffers,
    spare: PlaneBuffers,
    /// `rest[l]`: a lower bound on Σ w·|δ| over the dimensions from level
    /// `l` on plus H_i for every correction violated, whatever the levels
    /// before `l` chose (0 past the last level).
    rest: Vec<f64>,
    /// Set when the last two levels are a coupling's y and z.
    coupling: Option<Coupling>,
}

/// For each level `l ≥ 1` of `order`, the optimum of the relaxation that
/// forgets what every box asks of the dimensions before `l`: a correction
/// that holds at a point holds in the relaxation, so that optimum (or the
/// bound a search cut short proves) bounds from below what any branch
/// through level `l - 1` can still reach. Solved from the deepest level up,
/// each relaxation using the bounds of the ones below it.
///
/// With a coupling the relaxation of the last level alone forgets `y`, and
/// with it the coupled cost: `z` weighs nothing there, which bounds it.
fn rest_bounds(
    problem: &Problem,
    corrections: &[Vec<Bx>],
    members: &[usize],
    order: &[usize],
    coupling: Option<Coupling>,
    budget: Budget<'_>,
    node_limit: u64,
) -> Vec<f64> {
    let n = order.len();
    let mut rest = vec![0.0; n + 1];
    let mut kept = vec![false; problem.params.len()];
    for level in (1..n).rev() {
        for &d in &order[level..] {
            kept[d] = true;
        }
        let mut projected: Vec<Vec<Bx>> = vec![Vec::new(); corrections.len()];
        let mut relaxed_members = Vec::with_capacity(members.len());
        for &i in members {
            let boxes: Vec<Bx> = corrections[i]
                .iter()
                .map(|b| b.iter().filter(|iv| kept[iv.dim]).copied().collect())
                .collect();
            // A box that asks nothing of these dimensions: the correction
            // holds in the relaxation wherever they are.
            if boxes.iter().any(|b: &Bx| b.is_empty()) {
                continue;
            }
            projected[i] = without_subsumed(boxes);
            relaxed_members.push(i);
        }
        if relaxed_members.is_empty() {
            continue;
        }
        let mut sub = Search::ordered(
            problem,
            &projected,
            order[level..].to_vec(),
            &relaxed_members,
            coupling,
            budget,
            rest[level..].to_vec(),
            node_limit,
        );
        rest[level] = sub.run();
    }
    rest
}

/// What [`Search::plane`] builds and throws away each time, kept.
#[derive(Default)]
struct PlaneBuffers {
    /// Over the second dimension's candidates: `sums` without a coupling,
    /// `tree` with one (its reads are of ranges).
    sums: SumTree,
    tree: MaxTree,
    /// (y index, z from, z to, ±H_i), as made and then sorted by y.
    events: Vec<(u32, u32, u32, f64)>,
    sorted: Vec<(u32, u32, u32, f64)>,
    /// Where each y index's events start in `sorted`.
    starts: Vec<usize>,
    /// The difference array and the tree's initial values.
    diff: Vec<f64>,
    initial: Vec<f64>,
    /// With a coupling, `tree` holds the z at or above y (gain less
    /// `c·z`) and this one those at or below (gain plus `c·z`).
    below: MaxTree,
    initial_below: Vec<f64>,
    /// The plane's candidates, and `-w_z·|z|` for each z.
    ys: Vec<f64>,
    zs: Vec<f64>,
    z_costs: Vec<f64>,
    /// The open corrections of a range, for [`Search::relaxed`].
    narrowed: Vec<Active>,
}

/// Candidates of the last two dimensions and every box as index ranges
/// into them, computed once per search. A plane over fewer open
/// corrections than there are candidates of y takes the candidates of
/// those corrections alone (an optimum of the plane is a vertex of their
/// live boxes), so that its sweep is over what is left.
struct Plane {
    /// Sorted, with 0: every value either dimension's optimum can take.
    ys: Vec<f64>,
    zs: Vec<f64>,
    /// `-w_z·|z|` for each of `zs`.
    z_costs: Vec<f64>,
    /// For each correction and box: `[y from, y to, z from, z to]`, the
    /// half-open ranges of candidates inside the box.
    rects: Vec<Vec<[u32; 4]>>,
}

/// Every value an optimum of the last two dimensions can take over the
/// boxes whose intervals are `intervals`, sorted and without repeats, into
/// `ys` and `zs` (see [`Plane`]).
fn plane_candidates<'b>(
    problem: &Problem,
    intervals: impl Iterator<Item = &'b Interval>,
    (y_dim, z_dim): (usize, usize),
    coupling: Option<Coupling>,
    (ys, zs): (&mut Vec<f64>, &mut Vec<f64>),
) {
    ys.clear();
    zs.clear();
    ys.push(0.0);
    zs.push(0.0);
    match coupling {
        None => {
            for iv in intervals {
                if iv.dim == y_dim {
                    ys.extend(toward(*iv));
                } else if iv.dim == z_dim {
                    zs.extend(toward(*iv));
                }
            }
        }
        Some(coupling) => {
            // The cost is no longer the sum of one per dimension, so an
            // optimum is a vertex of the arrangement of every interval's
            // ends, y's bounds, and the lines z = y + s for the shifts of
            // the window: each vertex has a y among the ends of y (and 0)
            // or z's ends shifted back, and a z among z's ends or those
            // y's shifted.
            let ends = |iv: &Interval| [iv.lo, iv.hi].into_iter().filter(|v| v.is_finite());
            let (lo, hi) = problem.delta_bounds(y_dim);
            ys.extend([lo, hi].into_iter().filter(|v| v.is_finite()));
            for iv in intervals {
                if iv.dim == y_dim {
                    ys.extend(ends(iv));
                } else if iv.dim == z_dim {
                    zs.extend(ends(iv));
                }
            }
            let (y_ends, z_ends) = (ys.len(), zs.len());
            for s in coupling.shifts() {
                ys.extend(
                    zs[..z_ends]
                        .iter()
                        .map(|z| z - s)
                        .filter(|y| lo <= *y && *y <= hi),
                );
                zs.extend(ys[..y_ends].iter().map(|y| y + s));
            }
        }
    }
    for v in [ys, zs] {
        v.sort_unstable_by(f64::total_cmp);
        v.dedup();
    }
}

/// A box as half-open ranges of the candidates `ys` and `zs` it holds:
/// `[y from, y to, z from, z to]`.
fn rect(b: &Bx, ys: &[f64], zs: &[f64], y_dim: usize, z_dim: usize) -> [u32; 4] {
    let range = |values: &[f64], dim: usize| match b.iter().find(|iv| iv.dim == dim) {
        None => (0, values.len() as u32),
        Some(iv) => (
            values.partition_point(|&v| v < iv.lo) as u32,
            values.partition_point(|&v| v <= iv.hi) as u32,
        ),
    };
    let (y0, y1) = range(ys, y_dim);
    let (z0, z1) = range(zs, z_dim);
    [y0, y1, z0, z1]
}

impl Plane {
    fn new(
        problem: &Problem,
        corrections: &[Vec<Bx>],
        members: &[usize],
        y_dim: usize,
        z_dim: usize,
        coupling: Option<Coupling>,
    ) -> Plane {
        let (mut ys, mut zs) = (Vec::new(), Vec::new());
        plane_candidates(
            problem,
            members
                .iter()
                .flat_map(|&i| corrections[i].iter().flatten()),
            (y_dim, z_dim),
            coupling,
            (&mut ys, &mut zs),
        );
        let rects = corrections
            .iter()
            .map(|boxes| {
                boxes
                    .iter()
                    .map(|b| rect(b, &ys, &zs, y_dim, z_dim))
                    .collect()
            })
            .collect();
        let wz = problem.params[z_dim].weight;
        let z_costs = zs.iter().map(|z| -wz * z.abs()).collect();
        Plane {
            ys,
            zs,
            z_costs,
            rects,
        }
    }
}

/// A correction still undecided at a node, with the boxes still possible
/// (bit `b` for box `b`).
#[derive(Clone, Copy, Debug)]
struct Active {
    correction: usize,
    boxes: u64,
}

/// The set bits of a mask, lowest first.
fn bits(mut mask: u64) -> impl Iterator<Item = u32> {
    std::iter::from_fn(move || {
        (mask != 0).then(|| {
            let b = mask.trailing_zeros();
            mask &= mask - 1;
            b
        })
    })
}

/// The union of `intervals` as disjoint intervals, each passed to `each`
/// in order (the intervals are sorted in place).
pub(crate) fn merged(intervals: &mut [(f64, f64)], mut each: impl FnMut(f64, f64)) {
    intervals.sort_by(|x, y| x.0.total_cmp(&y.0));
    let mut open: Option<(f64, f64)> = None;
    for &(lo, hi) in intervals.iter() {
        open = match open {
            Some((l, e)) if lo <= e => Some((l, e.max(hi))),
            Some((l, e)) => {
                each(l, e);
                Some((lo, hi))
            }
            None => Some((lo, hi)),
        };
    }
    if let Some((l, e)) = open {
        each(l, e);
    }
}

/// For the active corrections, the union of their live boxes' intervals on
/// one dimension, as sorted ends with each one's H_i: what the corrections
/// that admit a value there weigh.
struct Coverage {
    /// (end, H_i), sorted by end; `*_sums[k]` is Σ H_i of the first k.
    los: Vec<(f64, f64)>,
    his: Vec<(f64, f64)>,
    lo_sums: Vec<f64>,
    hi_sums: Vec<f64>,
    total: f64,
}

impl Coverage {
    fn new(problem: &Problem, corrections: &[Vec<Bx>], active: &[Active], dim: usize) -> Coverage {
        let mut los = Vec::with_capacity(active.len());
        let mut his = Vec::with_capacity(active.len());
        let mut total = 0.0;
        let mut intervals: Vec<(f64, f64)> = Vec::new();
        for a in active {
            let h = problem.penalty(a.correction);
            total += h;
            intervals.clear();
            for b in bits(a.boxes) {
                let iv = corrections[a.correction][b as usize]
                    .iter()
                    .find(|iv| iv.dim == dim);
                intervals.push(iv.map_or((f64::NEG_INFINITY, f64::INFINITY), |iv| (iv.lo, iv.hi)));
            }
            merged(&mut intervals, |l, e| {
                los.push((l, h));
                his.push((e, h));
            });
        }
        los.sort_unstable_by(|x, y| x.0.total_cmp(&y.0));
        his.sort_unstable_by(|x, y| x.0.total_cmp(&y.0));
        let sums = |ends: &[(f64, f64)]| {
            let mut sums = Vec::with_capacity(ends.len() + 1);
            let mut sum = 0.0;
            sums.push(sum);
            for (_, h) in ends {
                sum += h;
                sums.push(sum);
            }
            sums
        };
        Coverage {
            lo_sums: sums(&los),
            hi_sums: sums(&his),
            los,
            his,
            total,
        }
    }

    /// Σ H_i of the corrections that admit no value `v` on the dimension
    /// (each correction's merged intervals are disjoint, so at most one of
    /// them contains `v`).
    fn missing(&self, v: f64) -> f64 {
        let started = self.los.partition_point(|&(lo, _)| lo <= v);
        let ended = self.his.partition_point(|&(hi, _)| hi < v);
        // Clamped: the sums are of the same numbers in other orders.
        (self.total - (self.lo_sums[started] - self.hi_sums[ended])).max(0.0)
    }
}

impl<'a> Search<'a> {
    fn new(
        problem: &'a Problem,
        corrections: &'a [Vec<Bx>],
        group: &[usize],
        members: &'a [usize],
        coupling: Option<Coupling>,
        budget: Budget<'a>,
        node_limit: u64,
    ) -> Self {
        let dims = problem.params.len();
        // Branch on the dimensions with the fewest candidates; the plane
        // and the sweep at the end handle many candidates at once. A
        // coupling's dimensions are the plane, which alone prices them.
        let mut endpoints = vec![0usize; dims];
        for &i in members {
            for iv in corrections[i].iter().flatten() {
                if toward(*iv).is_some() {
                    endpoints[iv.dim] += 1;
                }
            }
        }
        let mut order = group.to_vec();
        let coupled = |d: usize| coupling.is_some_and(|c| d == c.y || d == c.z);
        order.sort_by_key(|&d| {
            let last = coupling.map_or(0, |c| usize::from(d == c.y) + 2 * usize::from(d == c.z));
            (coupled(d), last, endpoints[d], d)
        });
        let rest = rest_bounds(
            problem,
            corrections,
            members,
            &order,
            coupling,
            budget,
            node_limit,
        );
        Search::ordered(
            problem,
            corrections,
            order,
            members,
            coupling,
            budget,
            rest,
            node_limit,
        )
    }

    /// A search over the dimensions `order`, in that order, with `rest[l]`
    /// a lower bound on what the dimensions from level `l` on add (see
    /// [`rest_bounds`]). The coupling applies when `order` ends with its
    /// y and z.
    #[allow(clippy::too_many_arguments)]
    fn ordered(
        problem: &'a Problem,
        corrections: &'a [Vec<Bx>],
        order: Vec<usize>,
        members: &'a [usize],
        coupling: Option<Coupling>,
        budget: Budget<'a>,
        rest: Vec<f64>,
        node_limit: u64,
    ) -> Self {
        let coupling = coupling.filter(|c| order.ends_with(&[c.y, c.z]));
        let dims = problem.params.len();
        let mut level_of = vec![usize::MAX; dims];
        for (level, &d) in order.iter().enumerate() {
            level_of[d] = level;
        }
        let done = corrections
            .iter()
            .map(|boxes| {
                (0..order.len())
                    .map(|level| {
                        boxes.iter().enumerate().fold(0u64, |mask, (i, b)| {
                            let last = b.iter().map(|iv| level_of[iv.dim]).max().unwrap_or(0);
                            if last <= level && i < 64 {
                                mask | 1 << i
                            } else {
                                mask
                            }
                        })
                    })
                    .collect()
            })
            .collect();
        let plane = (order.len() >= 2).then(|| {
            let n = order.len();
            Plane::new(
                problem,
                corrections,
                members,
                order[n - 2],
                order[n - 1],
                coupling,
            )
        });
        let mut first = Vec::with_capacity(corrections.len() + 1);
        let mut boxes = 0u32;
        for b in corrections {
            first.push(boxes);
            boxes = boxes.saturating_add(b.len().min(64) as u32);
        }
        first.push(boxes);
        let spans = order[..order.len().saturating_sub(1)]
            .iter()
            .map(|&dim| {
                corrections
                    .iter()
                    .flat_map(|boxes| boxes.iter().take(64))
                    .map(|b| {
                        b.iter()
                            .find(|iv| iv.dim == dim)
                            .map_or((f64::NEG_INFINITY, f64::INFINITY), |iv| (iv.lo, iv.hi))
                    })
                    .collect()
            })
            .collect();
        Search {
            problem,
            corrections,
            order,
            plane,
            spans,
            first,
            buffers: PlaneBuffers::default(),
            spare: PlaneBuffers::default(),
            done,
            members,
            best: f64::INFINITY,
            best_assign: vec![0.0; dims],
            assign: vec![0.0; dims],
            budget,
            nodes: 0,
            work: 0,
            node_limit,
            rest,
            timed_out: false,
            coupling,
        }
    }

    /// Searches the group; a lower bound on its optimum (the optimum
    /// itself unless the search was cut short).
    fn run(&mut self) -> f64 {
        let active: Vec<Active> = self
            .members
            .iter()
            .map(|&i| Active {
                correction: i,
                boxes: match self.corrections[i].len() {
                    64.. => u64::MAX,
                    n => (1u64 << n) - 1,
                },
            })
            .collect();
        // Whatever the first level chooses, the levels below it cost at
        // least `rest[1]`: a bound for a search cut short early.
        let floor = self.rest.get(1).copied().unwrap_or(0.0);
        self.node(0, 0.0, 0.0, active).max(floor)
    }

    fn interval(&self, correction: usize, b: u32, dim: usize) -> Option<Interval> {
        self.corrections[correction][b as usize]
            .iter()
            .find(|iv| iv.dim == dim)
            .copied()
    }

    fn improves(&self, objective: f64) -> bool {
        improves(self.best, objective)
    }

    /// Counts a node that works through `active` corrections and says
    /// whether the search must stop. The flag is read at every node; the
    /// clock once the work since its last reading passes [`LOOK_WORK`], so
    /// that a node over many corrections (a plane over 100,000 of them
    /// takes tens of milliseconds) is never far from a look.
    fn stops(&mut self, active: usize) -> bool {
        self.nodes += 1;
        self.work += active as u64 + 1;
        if self.budget.cancelled() || self.nodes > self.node_limit {
            self.timed_out = true;
        } else if self.work >= LOOK_WORK {
            self.work = 0;
            self.timed_out |= self.budget.spent();
        }
        self.timed_out
    }

    /// Searches the subproblem below `level`; returns a lower bound on its
    /// optimum (exact when it beat the incumbent).
    /// `violated` is Σ H_i of the corrections already violated.
    fn node(&mut self, level: usize, cost: f64, violated: f64, active: Vec<Active>) -> f64 {
        if self.stops(active.len()) {
            return cost + violated;
        }
        if level + 1 == self.order.len() {
            return self.sweep(level, cost, violated, &active);
        }
        let dim = self.order[level];
        let w = self.problem.params[dim].weight;
        if level + 2 == self.order.len()
            && let Some(bound) = self.plane(level, cost, violated, &active, true)
        {
            return bound;
        }
        // Candidates with what the boxes that come alive there weigh. A
        // coupling's y (its plane had too many boxes) takes the plane's
        // candidates, which hold every vertex; the bound between
        // candidates of one side does not hold for it (moving y can lower
        // the coupled cost), so their weights stay 0 and it is skipped.
        let coupled_y = self.coupling.is_some_and(|c| c.y == dim);
        let mut candidates: Vec<(f64, f64)> = vec![(0.0, 0.0)];
        if coupled_y {
            let ys = self.plane.as_ref().map_or(&[][..], |p| &p.ys[..]);
            candidates.extend(ys.iter().map(|&v| (v, 0.0)));
        } else {
            for a in &active {
                let h = self.problem.penalty(a.correction);
                for b in bits(a.boxes) {
                    if let Some(v) = self.interval(a.correction, b, dim).and_then(toward) {
                        candidates.push((v, h));
                    }
                }
            }
        }
        candidates.sort_by(|x, y| x.0.abs().total_cmp(&y.0.abs()).then(x.0.total_cmp(&y.0)));
        candidates.dedup_by(|later, earlier| {
            if later.0 == earlier.0 {
                earlier.1 += later.1;
                true
            } else {
                false
            }
        });
        if level + 3 == self.order.len() && self.plane.is_some() {
            return self.ranges(level, cost, violated, &active, &candidates);
        }
        // Moving from a solved candidate v to v' further out on the same
        // side costs w·(|v'| - |v|) more and can satisfy at most one more
        // correction per box that comes alive in between, so the optimum at
        // v' is at least optimum(v) + w·(|v'| - |v|) - Σ H_i (boxes). Per
        // side: (bound at the last solved candidate, its |v|, Σ H_i since).
        let mut sides = [(f64::NEG_INFINITY, 0.0_f64, 0.0_f64); 2];
        let mut lower = f64::INFINITY;
        let rest = self.rest[level + 1];
        let coverage = Coverage::new(self.problem, self.corrections, &active, dim);
        // First the candidate with the smallest bound, for an incumbent
        // that prunes the rest (cheapest first, an early incumbent is
        // often far from the optimum).
        let bound_at = |v: f64| {
            let c = cost + w * v.abs();
            (c + violated + coverage.missing(v)).max(c + rest)
        };
        let dive = candidates
            .iter()
            .enumerate()
            .map(|(k, &(v, _))| (k, bound_at(v)))
            .min_by(|x, y| x.1.total_cmp(&y.1));
        let mut dived = None;
        if let Some((k, bound)) = dive
            && self.improves(bound)
        {
            let v = candidates[k].0;
            dived = Some((
                k,
                self.descend(level, v, cost + w * v.abs(), violated, &active),
            ));
            if self.timed_out {
                return dived.map_or(f64::INFINITY, |d| d.1).min(cost + violated);
            }
        }
        for (k, &(v, alive)) in candidates.iter().enumerate() {
            let c = cost + w * v.abs();
            // Both bounds grow with |v|: no later candidate can do better.
            let bound = (c + violated).max(c + rest);
            if !self.improves(bound) {
                lower = lower.min(bound);
                break;
            }
            let side = usize::from(v < 0.0);
            if v != 0.0 && !coupled_y {
                let (last, last_v, boxes) = &mut sides[side];
                *boxes += alive;
                let bound = *last + w * (v.abs() - *last_v) - *boxes;
                if !self.improves(bound) {
                    lower = lower.min(bound);
                    continue;
                }
            }
            // The corrections no live box of which admits v are violated
            // below it, whatever the levels after this one choose.
            let bound = c + violated + coverage.missing(v);
            if !self.improves(bound) {
                lower = lower.min(bound);
                continue;
            }
            let solved = match dived {
                Some((j, solved)) if j == k => solved,
                _ => self.descend(level, v, c, violated, &active),
            };
            lower = lower.min(solved);
            if v == 0.0 {
                sides = [(solved, 0.0, 0.0); 2];
            } else {
                sides[side] = (solved, v.abs(), 0.0);
            }
            if self.timed_out {
                // The candidates not reached lie further out: each costs
                // at least the next one's move.
                if let Some(&(next, _)) = candidates.get(k + 1) {
                    lower = lower.min(cost + w * next.abs() + violated);
                }
                break;
            }
        }
        lower.min(self.best)
    }

    /// The level above the plane, best first over ranges of its candidates:
    /// a range's bound is the plane of the relaxation that lets every box
    /// whose interval on this dimension meets the range hold anywhere in
    /// it (a correction holding at a point of the range holds there), plus
    /// the cheapest move into the range. Ranges are split in halves until
    /// one candidate is left, which is solved exactly; a range whose bound
    /// cannot beat the incumbent goes whole. Narrow ranges relax little,
    /// so only the candidates near the optimum are solved one by one.
    fn ranges(
        &mut self,
        level: usize,
        cost: f64,
        violated: f64,
        active: &[Active],
        candidates: &[(f64, f64)],
    ) -> f64 {
        use std::cmp::Reverse;
        let w = self.problem.params[self.order[level]].weight;
        // Each side of 0 outward (cheapest first); 0 alone.
        let mut sides: [Vec<f64>; 2] = [Vec::new(), Vec::new()];
        for &(v, _) in candidates {
            if v > 0.0 {
                sides[0].push(v);
            } else if v < 0.0 {
                sides[1].push(v);
            }
        }
        let mut lower = f64::INFINITY;
        if candidates.iter().any(|&(v, _)| v == 0.0) {
            lower = lower.min(self.descend(level, 0.0, cost, violated, active));
        }
        // An incumbent before the first range is split, so that the ranges
        // far from the optimum go whole: see [`Search::dive`]. Few
        // corrections are solved sooner without.
        if active.len() >= DIVE_FROM
            && let Some(v) = self.dive(level, cost, violated, active, candidates)
            && v != 0.0
        {
            let c = cost + w * v.abs();
            lower = lower.min(self.descend(level, v, c, violated, active));
        }
        /// A range `lo..hi` of a side's candidates and its bound, ordered
        /// by the bound.
        #[derive(PartialEq)]
        struct Range(f64, usize, usize, usize);
        impl Eq for Range {}
        impl PartialOrd for Range {
            fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
                Some(self.cmp(other))
            }
        }
        impl Ord for Range {
            fn cmp(&self, other: &Self) -> std::cmp::Ordering {
                self.0
                    .total_cmp(&other.0)
                    .then((self.1, self.2).cmp(&(other.1, other.2)))
            }
        }
        let mut queue: std::collections::BinaryHeap<Reverse<Range>> =
            std::collections::BinaryHeap::new();
        let mut pending: Vec<(usize, usize, usize)> = (0..2)
            .filter(|&side| !sides[side].is_empty())
            .map(|side| (side, 0, sides[side].len()))
            .collect();
        loop {
            // Single candidates are solved; wider ranges bounded, two at a
            // time on two cores when they are over many corrections.
            let mut wide: Vec<(usize, usize, usize)> = Vec::with_capacity(2);
            for (side, lo, hi) in pending.drain(..) {
                if hi - lo == 1 {
                    let near = sides[side][lo];
                    let c = cost + w * near.abs();
                    let solved = self.descend(level, near, c, violated, active);
                    lower = lower.min(solved);
                } else {
                    wide.push((side, lo, hi));
                }
            }
            let bound_of =
                |this: &Self, buffers: &mut PlaneBuffers, (side, lo, hi): (usize, usize, usize)| {
                    let values = &sides[side][lo..hi];
                    let (near, far) = (values[0], values[values.len() - 1]);
                    let c = cost + w * near.abs();
                    this.relaxed(
                        buffers,
                        level,
                        near.min(far),
                        near.max(far),
                        c,
                        violated,
                        active,
                    )
                };
            let mut buffers = std::mem::take(&mut self.buffers);
            let mut spare = std::mem::take(&mut self.spare);
            let bounds: Vec<f64> = match wide[..] {
                [a, b] if active.len() >= PARALLEL_PLANE => {
                    let this = &*self;
                    let (x, y) = chunks::both(
                        || bound_of(this, &mut buffers, a),
                        || bound_of(this, &mut spare, b),
                    );
                    vec![x, y]
                }
                _ => wide
                    .iter()
                    .map(|&range| bound_of(self, &mut buffers, range))
                    .collect(),
            };
            self.buffers = buffers;
            self.spare = spare;
            for ((side, lo, hi), bound) in wide.into_iter().zip(bounds) {
                if self.improves(bound) {
                    queue.push(Reverse(Range(bound, side, lo, hi)));
                } else {
                    lower = lower.min(bound);
                }
            }
            if self.timed_out {
                // Every range still queued is bounded by the smallest.
                if let Some(Reverse(Range(bound, ..))) = queue.peek() {
                    lower = lower.min(*bound);
                }
                return lower.min(self.best).min(cost + violated);
            }
            let Some(Reverse(Range(bound, side, lo, hi))) = queue.pop() else {
                break;
            };
            if !self.improves(bound) {
                // The smallest bound left: no range does better.
                lower = lower.min(bound);
                break;
            }
            if self.stops(active.len()) {
                lower = lower.min(bound);
                return lower.min(self.best).min(cost + violated);
            }
            let mid = lo + (hi - lo) / 2;
            pending.push((side, lo, mid));
            pending.push((side, mid, hi));
        }
        lower.min(self.best)
    }

    /// The candidate of this level worth solving first: the plane of the
    /// relaxation over all of them gives a point (y, z) of the last two
    /// dimensions; the candidate at which, with (y, z), the corrections
    /// weigh least is where an optimum is likely to be. A guess, for an
    /// incumbent: nothing is proven by it.
    fn dive(
        &mut self,
        level: usize,
        cost: f64,
        violated: f64,
        active: &[Active],
        candidates: &[(f64, f64)],
    ) -> Option<f64> {
        let (from, to) = candidates
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &(v, _)| {
                (lo.min(v), hi.max(v))
            });
        if from > to {
            return None;
        }
        let mut next = Vec::with_capacity(active.len());
        let nv = self.narrow(level, from, to, violated, active, &mut next);
        let mut buffers = std::mem::take(&mut self.buffers);
        let found = self.plane_best(&mut buffers, level + 1, cost, nv, &next);
        self.buffers = buffers;
        let (_, y, z) = found??;
        let (x_dim, y_dim, z_dim) = (
            self.order[level],
            self.order[level + 1],
            self.order[level + 2],
        );
        let at = |iv: Option<Interval>, v: f64| iv.is_none_or(|iv| iv.lo <= v && v <= iv.hi);
        // Each correction's boxes that hold at (y, z): only their
        // intervals on this level's dimension are left.
        let mut lost = violated;
        let mut left = Vec::with_capacity(active.len());
        for a in active {
            let boxes = bits(a.boxes)
                .filter(|&b| {
                    at(self.interval(a.correction, b, y_dim), y)
                        && at(self.interval(a.correction, b, z_dim), z)
                })
                .fold(0u64, |mask, b| mask | 1 << b);
            if boxes == 0 {
                lost += self.problem.penalty(a.correction);
            } else {
                left.push(Active {
                    correction: a.correction,
                    boxes,
                });
            }
        }
        let w = self.problem.params[x_dim].weight;
        let coverage = Coverage::new(self.problem, self.corrections, &left, x_dim);
        candidates
            .iter()
            .map(|&(v, _)| (v, cost + w * v.abs() + lost + coverage.missing(v)))
            .min_by(|a, b| a.1.total_cmp(&b.1).then(a.0.abs().total_cmp(&b.0.abs())))
            .map(|(v, _)| v)
    }

    /// A lower bound on every branch that sets this level's dimension to a
    /// value in `[from, to]` (costing at least `c` in all): the plane of
    /// the relaxation described at [`Search::ranges`].
    #[allow(clippy::too_many_arguments)]
    fn relaxed(
        &self,
        buffers: &mut PlaneBuffers,
        level: usize,
        from: f64,
        to: f64,
        c: f64,
        violated: f64,
        active: &[Active],
    ) -> f64 {
        // Into the buffers: a range over 100,000 open corrections would
        // otherwise allocate (and the allocator map) 1.6 MB each time.
        let mut next = std::mem::take(&mut buffers.narrowed);
        let nv = self.narrow(level, from, to, violated, active, &mut next);
        let floor = (c + nv).max(c + self.rest[level + 1]);
        let bound = if !self.improves(floor) || next.is_empty() {
            floor
        } else {
            match self.plane_best(buffers, level + 1, c, nv, &next) {
                None => floor,
                Some(best_here) => best_here
                    .map_or(self.best, |(o, ..)| o.min(self.best))
                    .max(floor),
            }
        };
        buffers.narrowed = next;
        bound
    }

    /// The corrections still active once this level's dimension is known
    /// to lie in `[from, to]`: each keeps the boxes that reach that range;
    /// one with none left is violated (its penalty added to `violated`),
    /// one with a box that has nothing left to constrain holds. The rest
    /// into `next`; the violated penalty in all.
    fn narrow(
        &self,
        level: usize,
        from: f64,
        to: f64,
        violated: f64,
        active: &[Active],
        next: &mut Vec<Active>,
    ) -> f64 {
        next.clear();
        let mut nv = violated;
        let spans = &self.spans[level];
        for a in active {
            let first = self.first[a.correction] as usize;
            let kept = bits(a.boxes)
                .filter(|&b| {
                    let (lo, hi) = spans[first + b as usize];
                    lo <= to && from <= hi
                })
                .fold(0u64, |mask, b| mask | 1 << b);
            if kept == 0 {
                nv += self.problem.penalty(a.correction);
            } else if kept & self.done[a.correction][level] == 0 {
                next.push(Active {
                    correction: a.correction,
                    boxes: kept,
                });
            }
        }
        nv
    }

    /// Sets this level's dimension to `v` (costing `c` in all) and solves
    /// what is left below it; a lower bound on that branch's optimum.
    fn descend(&mut self, level: usize, v: f64, c: f64, violated: f64, active: &[Active]) -> f64 {
        let dim = self.order[level];
        let mut next = Vec::with_capacity(active.len());
        let nv = self.narrow(level, v, v, violated, active, &mut next);
        if !self.improves(c + nv) {
            c + nv
        } else if next.is_empty() {
            self.assign[dim] = v;
            match self.coupling {
                // z = y costs nothing more (0 is in the window).
                Some(coupling) if coupling.y == dim => {
                    self.assign[coupling.z] = v;
                    self.record(level + 1, c + nv);
                    self.assign[coupling.z] = 0.0;
                }
                _ => self.record(level, c + nv),
            }
            self.assign[dim] = 0.0;
            c + nv
        } else {
            self.assign[dim] = v;
            let bound = self.node(level + 1, c, nv, next);
            self.assign[dim] = 0.0;
            bound
        }
    }

    /// The last two dimensions, exactly: a sweep over the candidates of the
    /// first with a segment tree over the candidates of the second holding,
    /// for each, Σ H_i of the corrections covered (by inclusion–exclusion
    /// over each correction's boxes), less the cost. Returns a lower
    /// bound on the subproblem's optimum, or `None` when a correction has
    /// too many boxes for inclusion–exclusion (the caller then branches).
    /// With `record` false the active boxes are a relaxation's: the bound
    /// is returned and nothing is recorded.
    fn plane(
        &mut self,
        level: usize,
        cost: f64,
        violated: f64,
        active: &[Active],
        record: bool,
    ) -> Option<f64> {
        // The buffers of the last plane, for this one: a search solves
        // thousands of planes over the same candidates.
        let mut buffers = std::mem::take(&mut self.buffers);
        let found = self.plane_best(&mut buffers, level, cost, violated, active);
        self.buffers = buffers;
        let best_here = found?;
        let (y_dim, z_dim) = (self.order[level], self.order[level + 1]);
        let entry_best = self.best;
        if record
            && let Some((objective, y, z)) = best_here
            && self.improves(objective)
        {
            self.assign[y_dim] = y;
            self.assign[z_dim] = z;
            self.record(level + 1, objective);
            self.assign[y_dim] = 0.0;
            self.assign[z_dim] = 0.0;
        }
        // Values of y skipped could not beat the incumbent at entry.
        Some(best_here.map_or(entry_best, |(o, ..)| o.min(entry_best)))
    }

    /// [`Search::plane`]'s sweep, in `buffers`: the best objective of the
    /// plane with its y and z (`None` inside when no y could beat the
    /// incumbent), or `None` when a correction has too many boxes.
    fn plane_best(
        &self,
        buffers: &mut PlaneBuffers,
        level: usize,
        cost: f64,
        violated: f64,
        active: &[Active],
    ) -> Option<Option<(f64, f64, f64)>> {
        const MAX_BOXES: usize = 6;
        let plane = self.plane.as_ref()?;
        let (y_dim, z_dim) = (self.order[level], self.order[level + 1]);
        let (wy, wz) = (
            self.problem.params[y_dim].weight,
            self.problem.params[z_dim].weight,
        );
        // Few corrections open: the candidates of their live boxes (see
        // [`Plane`]), and the cost of each z. Their sort costs more than a
        // sweep over all of them until they are a quarter of those (fig3,
        // 10,000 conflicting corrections: 185 ms of search against 200-250
        // ms when local below all of them).
        let local = 4 * active.len() < plane.ys.len();
        let (mut local_ys, mut local_zs, mut local_costs) = (
            std::mem::take(&mut buffers.ys),
            std::mem::take(&mut buffers.zs),
            std::mem::take(&mut buffers.z_costs),
        );
        if local {
            plane_candidates(
                self.problem,
                active.iter().flat_map(|a| {
                    bits(a.boxes)
                        .flat_map(move |b| self.corrections[a.correction][b as usize].iter())
                }),
                (y_dim, z_dim),
                self.coupling,
                (&mut local_ys, &mut local_zs),
            );
            local_costs.clear();
            local_costs.extend(local_zs.iter().map(|z| -wz * z.abs()));
        }
        let (ys, zs, z_costs) = if local {
            (&local_ys[..], &local_zs[..], &local_costs[..])
        } else {
            (&plane.ys[..], &plane.zs[..], &plane.z_costs[..])
        };
        let rect_of = |correction: usize, b: u32| {
            if local {
                rect(
                    &self.corrections[correction][b as usize],
                    ys,
                    zs,
                    y_dim,
                    z_dim,
                )
            } else {
                plane.rects[correction][b as usize]
            }
        };
        // (y index, z from, z to, ±H_i): added from `y from`, taken away
        // from `y to`.
        let events = &mut buffers.events;
        events.clear();
        let mut n = 0.0;
        for a in active {
            let h = self.problem.penalty(a.correction);
            n += h;
            let mut boxes = [[0u32; 4]; MAX_BOXES];
            let mut len = 0;
            for b in bits(a.boxes) {
                let r = rect_of(a.correction, b);
                if r[0] >= r[1] || r[2] >= r[3] {
                    continue;
                }
                let within = |a: &[u32; 4], b: &[u32; 4]| {
                    b[0] <= a[0] && a[1] <= b[1] && b[2] <= a[2] && a[3] <= b[3]
                };
                if boxes[..len].iter().any(|k| within(&r, k)) {
                    continue;
                }
                let mut kept = 0;
                for i in 0..len {
                    if !within(&boxes[i], &r) {
                        boxes[kept] = boxes[i];
                        kept += 1;
                    }
                }
                len = kept;
                if len == MAX_BOXES {
                    return None;
                }
                boxes[len] = r;
                len += 1;
            }
            // Inclusion–exclusion: every non-empty subset's intersection,
            // with sign (-1)^(size + 1).
            for subset in 1u32..(1 << len) {
                let mut r = [0, u32::MAX, 0, u32::MAX];
                for (i, b) in boxes[..len].iter().enumerate() {
                    if subset & (1 << i) != 0 {
                        r[0] = r[0].max(b[0]);
                        r[1] = r[1].min(b[1]);
                        r[2] = r[2].max(b[2]);
                        r[3] = r[3].min(b[3]);
                    }
                }
                if r[0] < r[1] && r[2] < r[3] {
                    let sign = if subset.count_ones() % 2 == 1 { h } else { -h };
                    events.push((r[0], r[2], r[3], sign));
                    if (r[1] as usize) < ys.len() {
                        events.push((r[1], r[2], r[3], -sign));
                    }
                }
            }
        }
        // Counting sort by y index: linear in the events.
        let starts = &mut buffers.starts;
        starts.clear();
        starts.resize(ys.len() + 1, 0);
        for e in events.iter() {
            starts[e.0 as usize + 1] += 1;
        }
        for i in 1..starts.len() {
            starts[i] += starts[i - 1];
        }
        let sorted = &mut buffers.sorted;
        sorted.clear();
        sorted.resize(events.len(), (0, 0, 0, 0.0));
        for e in events.iter() {
            let slot = &mut starts[e.0 as usize];
            sorted[*slot] = *e;
            *slot += 1;
        }
        let events = &buffers.sorted;
        let incumbent = self.best;
        let kz = zs.len() as u32;
        // Events at the first y build the tree's initial values through a
        // difference array; events over every z are a scalar, not a range.
        let mut flat = 0.0;
        let diff = &mut buffers.diff;
        diff.clear();
        diff.resize(zs.len() + 1, 0.0);
        let mut next = 0;
        while next < events.len() && events[next].0 == 0 {
            let (_, from, to, sign) = events[next];
            if from == 0 && to == kz {
                flat += sign;
            } else {
                diff[from as usize] += sign;
                diff[to as usize] -= sign;
            }
            next += 1;
        }
        let coupling = self.coupling;
        let initial = &mut buffers.initial;
        initial.clear();
        match coupling {
            None => initial.extend_from_slice(z_costs),
            Some(c) => initial.extend(zs.iter().map(|z| -c.c * z)),
        }
        let mut running = 0.0;
        for (value, d) in initial.iter_mut().zip(diff.iter()) {
            running += d;
            *value += running;
        }
        let tree = &mut buffers.tree;
        let sums = &mut buffers.sums;
        let below = &mut buffers.below;
        if coupling.is_none() {
            sums.reset(initial);
        } else {
            tree.reset(initial);
        }
        if let Some(c) = coupling {
            // The same gains, priced from below: `c·z` where the other
            // tree has `-c·z`.
            let initial_below = &mut buffers.initial_below;
            initial_below.clear();
            initial_below.extend(
                buffers
                    .initial
                    .iter()
                    .zip(zs)
                    .map(|(v, z)| v + 2.0 * c.c * z),
            );
            below.reset(initial_below);
        }
        let cost_at = |y: f64, z: f64| match coupling {
            None => wy * y.abs() + wz * z.abs(),
            Some(c) => wy * y.abs() + c.cost(y, z),
        };
        let mut best_here: Option<(f64, f64, f64)> = None;
        for (i, &y) in ys.iter().enumerate() {
            while next < events.len() && events[next].0 as usize <= i {
                let (_, from, to, sign) = events[next];
                if from == 0 && to == kz {
                    flat += sign;
                } else if coupling.is_none() {
                    sums.add(from as usize, to as usize, sign);
                } else {
                    tree.add(from as usize, to as usize, sign);
                    below.add(from as usize, to as usize, sign);
                }
                next += 1;
            }
            let base = cost + wy * y.abs() + violated + n;
            if !improves(incumbent, base - n) {
                continue;
            }
            // The best gain at this y, and (found only when it may be
            // recorded) where: the z index.
            let (gain, at_z) = match coupling {
                None => (sums.max(), None),
                // Each tree's maximum bounds its side's: when even that
                // cannot beat the incumbent or this plane's best, no query.
                Some(c)
                    if {
                        let gain = (tree.max() + c.c * y).max(below.max() - c.c * y);
                        let bound = base - gain - flat;
                        !improves(incumbent, bound)
                            || best_here.is_some_and(|(o, ..)| bound > o + 1e-12 * o.abs().max(1.0))
                    } =>
                {
                    continue;
                }
                Some(c) => {
                    // z - y inside the window (a hair wider, for the
                    // rounding of the shifted candidates), each side of y
                    // from its own tree.
                    let eps = 1e-12 * y.abs().max(1.0);
                    let (lo, hi) = (y + c.window.0 - eps, y + c.window.1 + eps);
                    let at = |v: f64| zs.partition_point(|&z| z < v);
                    let after = |v: f64| zs.partition_point(|&z| z <= v);
                    let above_range = (at(lo.max(y)), after(hi));
                    let under_range = (at(lo), after(hi.min(y)));
                    let above = tree
                        .max_in(above_range.0, above_range.1)
                        .map(|g| g + c.c * y);
                    let under = below
                        .max_in(under_range.0, under_range.1)
                        .map(|g| g - c.c * y);
                    match (above, under) {
                        (Some(a), Some(b)) if b > a => (b, Some((false, under_range))),
                        (Some(a), _) => (a, Some((true, above_range))),
                        (None, Some(b)) => (b, Some((false, under_range))),
                        (None, None) => continue,
                    }
                }
            };
            let objective = base - gain - flat;
            // (Above y or not, the range of z.)
            let position = || match at_z {
                None => sums.position(),
                Some((true, (from, to))) => tree.position_in(from, to),
                Some((false, (from, to))) => below.position_in(from, to),
            };
            let (better, z) = match best_here {
                None => (true, zs[position()]),
                Some((o, by, bz)) => {
                    let eps = 1e-12 * o.abs().max(1.0);
                    if objective < o - eps {
                        (true, zs[position()])
                    } else if objective <= o + eps {
                        let z = zs[position()];
                        (cost_at(y, z) < cost_at(by, bz), z)
                    } else {
                        (false, 0.0)
                    }
                }
            };
            if better {
                best_here = Some((objective, y, z));
            }
        }
        buffers.ys = local_ys;
        buffers.zs = local_zs;
        buffers.z_costs = local_costs;
        Some(best_here)
    }

    /// The last dimension: every active box is now an interval on it.
    fn sweep(&mut self, level: usize, cost: f64, violated: f64, active: &[Active]) -> f64 {
        let dim = self.order[level];
        let w = self.problem.params[dim].weight;
        let coverage = Coverage::new(self.problem, self.corrections, active, dim);
        // Coupled, this is z with y set: z = y + s for the window's shifts
        // are candidates too, and z - y must stay in the window.
        let coupled = self.coupling.map(|c| (c, self.assign[c.y]));
        let shifted = coupled
            .into_iter()
            .flat_map(|(c, y)| c.shifts().map(move |s| y + s));
        let candidates = std::iter::once(0.0).chain(shifted).chain(
            coverage
                .los
                .iter()
                .chain(&coverage.his)
                .map(|end| end.0)
                .filter(|v| v.is_finite()),
        );
        let mut best_here: Option<(f64, f64)> = None;
        for v in candidates {
            let move_cost = match coupled {
                None => w * v.abs(),
                Some((c, y)) => {
                    let eps = 1e-12 * y.abs().max(1.0);
                    if v - y < c.window.0 - eps || v - y > c.window.1 + eps {
                        continue;
                    }
                    c.cost(y, v)
                }
            };
            let objective = cost + move_cost + violated + coverage.missing(v);
            let better = match best_here {
                None => true,
                Some((o, bv)) => {
                    objective < o - 1e-12 * o.abs().max(1.0)
                        || (objective <= o + 1e-12 * o.abs().max(1.0) && v.abs() < bv.abs())
                }
            };
            if better {
                best_here = Some((objective, v));
            }
        }
        if let Some((objective, v)) = best_here
            && self.improves(objective)
        {
            self.assign[dim] = v;
            self.record(level, objective);
            self.assign[dim] = 0.0;
        }
        best_here.map_or(f64::INFINITY, |(o, _)| o)
    }

    fn record(&mut self, level: usize, objective: f64) {
        self.best = objective;
        for (i, &d) in self.order.iter().enumerate() {
            self.best_assign[d] = if i <= level { self.assign[d] } else { 0.0 };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicBool, Ordering};
    use std::time::Duration;

    use crate::repair::budget::Looks;

    use crate::repair::problem::ProblemParam;

    /// A fixed stream of numbers (xorshift64*).
    use crate::repair::TestRng as Rng;

    fn random_problem(rng: &mut Rng) -> (Problem, Vec<Vec<Bx>>) {
        let dims = 1 + rng.below(4) as usize;
        let params = (0..dims)
            .map(|d| ProblemParam {
                id: ParamId(d as u32),
                value: 0.0,
                lo: f64::NEG_INFINITY,
                hi: f64::INFINITY,
                weight: [1.0, 0.5, 2.0][rng.below(3) as usize],
            })
            .collect();
        let corrections: Vec<Vec<Bx>> = (0..1 + rng.below(7))
            .map(|_| {
                (0..1 + rng.below(3))
                    .map(|_| {
                        let mut b: Bx = Vec::new();
                        for dim in 0..dims {
                            if rng.below(3) == 0 {
                                continue;
                            }
                            let (a, c) = (rng.int(-5, 5), rng.int(-5, 5));
                            let (lo, hi) = (a.min(c), a.max(c));
                            b.push(match rng.below(3) {
                                0 => Interval {
                                    dim,
                                    lo: f64::NEG_INFINITY,
                                    hi,
                                },
                                1 => Interval {
                                    dim,
                                    lo,
                                    hi: f64::INFINITY,
                                },
                                _ => Interval { dim, lo, hi },
                            });
                        }
                        b
                    })
                    .collect()
            })
            .collect();
        // One penalty for all, or one each (corrections and kept timesteps).
        let shared = [0.5, 1.0, 3.0][rng.below(3) as usize];
        let each = rng.below(2) == 0;
        let penalties = (0..corrections.len())
            .map(|_| {
                if each {
                    [0.05, 0.5, 1.0, 3.0][rng.below(4) as usize]
                } else {
                    shared
                }
            })
            .collect();
        let problem = Problem {
            params,
            corrections: Vec::new(),
            penalties,
        };
        (problem, corrections)
    }

    /// The minimum over every combination of 0 and every endpoint.
    fn brute_force(problem: &Problem, corrections: &[Vec<Bx>]) -> f64 {
        let dims = problem.params.len();
        let candidates: Vec<Vec<f64>> = (0..dims)
            .map(|d| {
                let mut c = vec![0.0];
                for iv in corrections.iter().flatten().flatten() {
                    if iv.dim == d {
                        c.extend([iv.lo, iv.hi].into_iter().filter(|v| v.is_finite()));
                    }
                }
                c
            })
            .collect();
        let mut best = f64::INFINITY;
        let mut index = vec![0usize; dims];
        loop {
            let point: Vec<f64> = (0..dims).map(|d| candidates[d][index[d]]).collect();
            let satisfied: Vec<bool> = corrections
                .iter()
                .map(|boxes| boxes.iter().any(|b| contains(b, &point)))
                .collect();
            best = best.min(problem.objective(&point, &satisfied));
            let mut d = 0;
            while d < dims {
                index[d] += 1;
                if index[d] < candidates[d].len() {
                    break;
                }
                index[d] = 0;
                d += 1;
            }
            if d == dims {
                return best;
            }
        }
    }

    #[test]
    fn the_search_finds_the_exhaustive_optimum() {
        let mut rng = Rng(0x1234_5678_9abc_def1);
        for case in 0..3000 {
            let (problem, corrections) = random_problem(&mut rng);
            let far = Budget::new(Duration::from_secs(60), None);
            let found = solve(&problem, &corrections, far).expect("no timeout");
            let expected = brute_force(&problem, &corrections);
            assert!(
                (found.objective - expected).abs() < 1e-9,
                "case {case}: search {} vs exhaustive {expected}\n{problem:?}\n{corrections:?}\n{found:?}",
                found.objective
            );
        }
    }

    /// Corrections shaped like fig3's with random expected states, over
    /// three parameters: "kick" is one box bounding all three (two from
    /// below, one from above), "don't" the union of the three complements.
    fn conflicting_problem(rng: &mut Rng, n: u64) -> (Problem, Vec<Vec<Bx>>) {
        let params = (0..3)
            .map(|d| ProblemParam {
                id: ParamId(d as u32),
                value: 0.0,
                lo: f64::NEG_INFINITY,
                hi: f64::INFINITY,
                weight: [1.0, 0.25, 0.1][rng.below(3) as usize],
            })
            .collect();
        let below = |dim, hi| Interval {
            dim,
            lo: f64::NEG_INFINITY,
            hi,
        };
        let above = |dim, lo| Interval {
            dim,
            lo,
            hi: f64::INFINITY,
        };
        let corrections = (0..n)
            .map(|_| {
                let p: Vec<f64> = (0..3).map(|_| rng.int(-12, 12) / 4.0).collect();
                if rng.below(2) == 0 {
                    vec![vec![above(0, p[0]), above(1, p[1]), below(2, p[2])]]
                } else {
                    vec![
                        vec![below(0, p[0] - 0.125)],
                        vec![below(1, p[1] - 0.125)],
                        vec![above(2, p[2] + 0.125)],
                    ]
                }
            })
            .collect();
        let problem = Problem {
            params,
            corrections: Vec::new(),
            penalties: vec![1.0; n as usize],
        };
        (problem, corrections)
    }

    #[test]
    fn conflicting_corrections_reach_the_exhaustive_optimum() {
        let mut rng = Rng(0xc0f1_1c75_0000_0031);
        for case in 0..40 {
            let n = 5 + rng.below(30);
            let (problem, corrections) = conflicting_problem(&mut rng, n);
            let far = Budget::new(Duration::from_secs(60), None);
            let found = solve(&problem, &corrections, far).expect("no timeout");
            let expected = brute_force(&problem, &corrections);
            assert!(
                (found.objective - expected).abs() < 1e-9 && found.proven_optimal,
                "case {case}: search {} vs exhaustive {expected}\n{corrections:?}",
                found.objective
            );
            // Cut short among the ranges: the bound still holds.
            let limit = 2 + rng.below(6);
            let cut = match solve_within(&problem, &corrections, None, far, limit) {
                Ok(found) | Err(SolveError::Timeout(Some(found))) => found,
                Err(other) => panic!("case {case}: {other:?}"),
            };
            assert!(
                cut.lower_bound <= expected + 1e-9 && expected <= cut.objective + 1e-9,
                "case {case}: bound {} optimum {expected} found {}",
                cut.lower_bound,
                cut.objective
            );
        }
    }

    #[test]
    fn a_search_cut_short_proves_a_bound_below_the_optimum() {
        let mut rng = Rng(0x5eed_0fb0_0dd0_1234);
        let mut cut = 0;
        for case in 0..1000 {
            let (problem, corrections) = random_problem(&mut rng);
            let far = Budget::new(Duration::from_secs(60), None);
            let optimum = brute_force(&problem, &corrections);
            let limit = 1 + rng.below(3);
            let found = match solve_within(&problem, &corrections, None, far, limit) {
                Ok(found) => found,
                Err(SolveError::Timeout(Some(found))) => {
                    cut += 1;
                    found
                }
                Err(other) => panic!("case {case}: {other:?}"),
            };
            assert!(
                found.lower_bound <= optimum + 1e-9 && optimum <= found.objective + 1e-9,
                "case {case}: bound {} optimum {optimum} found {}",
                found.lower_bound,
                found.objective
            );
        }
        assert!(cut > 20, "only {cut} of 1000 searches were cut short");
    }

    #[test]
    fn a_cancelled_search_stops_like_a_timeout() {
        let mut rng = Rng(0x0bad_cafe_f00d_0001);
        let cancel = AtomicBool::new(true);
        let far = Duration::from_secs(60);
        let mut searched = 0;
        for _ in 0..200 {
            let (problem, corrections) = random_problem(&mut rng);
            if let Ok(found) = solve(&problem, &corrections, Budget::new(far, Some(&cancel))) {
                // Decided without a search (every group trivial).
                assert!((found.objective - brute_force(&problem, &corrections)).abs() < 1e-9);
            } else {
                searched += 1;
            }
        }
        assert!(searched > 100, "{searched} of 200 searches saw the flag");
        let unset = AtomicBool::new(false);
        let (problem, corrections) = random_problem(&mut rng);
        let found =
            solve(&problem, &corrections, Budget::new(far, Some(&unset))).expect("not cancelled");
        assert!((found.objective - brute_force(&problem, &corrections)).abs() < 1e-9);
    }

    /// A search reads the clock once per [`LOOK_WORK`] corrections worked
    /// through, however few nodes that is, and stops at the first reading
    /// that finds the budget spent: each of its searches (one bound per
    /// level but the first, then the search itself) looks once more at
    /// most.
    #[test]
    fn a_search_stops_at_the_first_look_that_finds_the_budget_spent() {
        let mut rng = Rng(0x5ee5_0000_0000_0031);
        let (problem, corrections) = conflicting_problem(&mut rng, 3_000);
        let unlimited = Looks {
            limit: u64::MAX,
            ..Looks::default()
        };
        let found =
            solve(&problem, &corrections, Budget::after_looks(&unlimited)).expect("finishes");
        let whole = unlimited.count.load(Ordering::Relaxed);
        assert!(whole >= 8, "3,000 corrections, {whole} looks");
        let searches = problem.params.len() as u64;
        for limit in [1, 2, 3, whole / 2] {
            let looks = Looks {
                limit,
                ..Looks::default()
            };
            let best = match solve(&problem, &corrections, Budget::after_looks(&looks)) {
                Err(SolveError::Timeout(best)) => best,
                other => panic!("limit {limit}: {other:?}"),
            };
            let seen = looks.count.load(Ordering::Relaxed);
            assert!(
                seen <= limit + searches,
                "limit {limit}: {seen} looks of {whole}"
            );
            if let Some(best) = best {
                assert!(best.lower_bound <= found.objective + 1e-9, "limit {limit}");
                assert!(found.objective <= best.objective + 1e-9, "limit {limit}");
            }
        }
    }

    #[test]
    fn subsumed_boxes_go() {
        let iv = |lo, hi| Interval { dim: 0, lo, hi };
        let kept = without_subsumed(vec![
            vec![iv(f64::NEG_INFINITY, 3.0)],
            vec![iv(f64::NEG_INFINITY, 5.0)],
            vec![iv(7.0, 8.0)],
        ]);
        assert_eq!(
            kept,
            vec![vec![iv(f64::NEG_INFINITY, 5.0)], vec![iv(7.0, 8.0)]]
        );
    }

    #[test]
    fn the_tree_adds_ranges_and_finds_the_maximum() {
        let mut tree = MaxTree::new(&[-3.0, -1.0, 0.0, -2.0, -5.0]);
        let max = |tree: &MaxTree| (tree.max(), tree.position_in(0, 5));
        assert_eq!(max(&tree), (0.0, 2));
        tree.add(0, 2, 2.5);
        assert_eq!(max(&tree), (1.5, 1));
        tree.add(1, 5, -1.0);
        assert_eq!(max(&tree), (0.5, 1));
        tree.add(4, 5, 10.0);
        assert_eq!(max(&tree), (4.0, 4));
    }

    /// The maximum of all and its position, against a scan, after random
    /// range adds (from 0, to the end, and between).
    #[test]
    fn the_sum_tree_finds_the_maximum_after_range_adds() {
        let mut rng = Rng(0x5a3_7ee);
        for _ in 0..200 {
            let n = 1 + rng.below(40) as usize;
            let mut values: Vec<f64> = (0..n).map(|_| rng.int(-5, 5)).collect();
            let mut tree = SumTree::new(&values);
            for _ in 0..20 {
                let (a, b) = (
                    rng.below(n as u64 + 1) as usize,
                    rng.below(n as u64 + 1) as usize,
                );
                let (from, to) = match rng.below(4) {
                    0 => (0, a.max(b)),
                    1 => (a.min(b), n),
                    _ => (a.min(b), a.max(b)),
                };
                let v = rng.int(-3, 3);
                tree.add(from, to, v);
                for x in &mut values[from..to] {
                    *x += v;
                }
                let scan = (0..n).fold((f64::NEG_INFINITY, 0), |best, i| {
                    if values[i] > best.0 {
                        (values[i], i)
                    } else {
                        best
                    }
                });
                assert_eq!((tree.max(), tree.position()), scan, "{values:?}");
            }
        }
    }

    /// The maximum over a range, against a scan, after random range adds.
    #[test]
    fn the_tree_finds_the_maximum_of_a_range() {
        let mut rng = Rng(0x7ee_4a11);
        for _ in 0..200 {
            let n = 1 + rng.below(40) as usize;
            let mut values: Vec<f64> = (0..n).map(|_| rng.int(-5, 5)).collect();
            let mut tree = MaxTree::new(&values);
            for _ in 0..20 {
                let (a, b) = (
                    rng.below(n as u64 + 1) as usize,
                    rng.below(n as u64 + 1) as usize,
                );
                let v = rng.int(-3, 3);
                tree.add(a.min(b), a.max(b), v);
                for x in &mut values[a.min(b)..a.max(b)] {
                    *x += v;
                }
                let (from, to) = (
                    rng.below(n as u64 + 1) as usize,
                    rng.below(n as u64 + 1) as usize,
                );
                let (from, to) = (from.min(to), from.max(to));
                let scan = (from..to).fold(None, |best: Option<(f64, usize)>, i| match best {
                    Some((b, _)) if b >= values[i] => best,
                    _ => Some((values[i], i)),
                });
                let found = tree
                    .max_in(from, to)
                    .map(|v| (v, tree.position_in(from, to)));
                assert_eq!(found, scan, "{values:?} {from}..{to}");
            }
        }
    }
}
