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

use std::time::Instant;

use super::formula::{Cmp, Formula};
use super::problem::{Problem, Solution, SolveError};
use crate::machine::ParamId;

/// A closed interval `[lo, hi]` on one dimension of δ-space.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Interval {
    dim: usize,
    lo: f64,
    hi: f64,
}

/// A conjunction of intervals on distinct dimensions, sorted by dimension.
/// Empty means "everywhere".
pub(crate) type Bx = Vec<Interval>;

/// Largest number of boxes a single correction may expand to before the
/// problem is handed to the SMT solver instead.
const MAX_BOXES: usize = 4096;

/// The boxes of each correction, if every atom bounds one parameter and the
/// expansion stays small. Boxes are clipped to the bounds.
pub(crate) fn boxes_of(problem: &Problem) -> Option<Vec<Vec<Bx>>> {
    problem
        .corrections
        .iter()
        .map(|formula| {
            let mut boxes = dnf(problem, formula)?;
            boxes.retain_mut(|b| clip(problem, b));
            Some(boxes)
        })
        .collect()
}

/// What correction `i` needs on its own.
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

/// Solves the problem exactly (or returns the best found when `deadline`
/// passes, with `Err(Timeout)`).
pub(crate) fn solve(
    problem: &Problem,
    corrections: &[Vec<Bx>],
    deadline: Instant,
) -> Result<Solution, SolveError> {
    let dims = problem.params.len();
    // Group the dimensions that corrections link.
    let mut parent: Vec<usize> = (0..dims).collect();
    fn find(parent: &mut [usize], x: usize) -> usize {
        let mut root = x;
        while parent[root] != root {
            root = parent[root];
        }
        let mut x = x;
        while parent[x] != root {
            let next = parent[x];
            parent[x] = root;
            x = next;
        }
        root
    }
    for boxes in corrections {
        let mut first = None;
        for iv in boxes.iter().flatten() {
            match first {
                None => first = Some(iv.dim),
                Some(f) => {
                    let (a, b) = (find(&mut parent, f), find(&mut parent, iv.dim));
                    parent[a] = b;
                }
            }
        }
    }
    let mut deltas = vec![0.0; dims];
    let mut timed_out = false;
    let mut groups: Vec<Vec<usize>> = Vec::new();
    let mut group_of = vec![usize::MAX; dims];
    for d in 0..dims {
        let root = find(&mut parent, d);
        if group_of[root] == usize::MAX {
            group_of[root] = groups.len();
            groups.push(Vec::new());
        }
        let g = group_of[root];
        group_of[d] = g;
        groups[g].push(d);
    }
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
    for (group, members) in groups.iter().zip(&members) {
        if members.is_empty() {
            continue;
        }
        let mut search = Search::new(problem, corrections, group, members, deadline);
        search.run();
        timed_out |= search.timed_out;
        for &d in group {
            deltas[d] = search.best_assign[d];
        }
    }
    let satisfied: Vec<bool> = corrections
        .iter()
        .map(|boxes| boxes.iter().any(|b| contains(b, &deltas)))
        .collect();
    let objective = problem.objective(&deltas, &satisfied);
    let solution = Solution {
        deltas,
        satisfied,
        objective,
        proven_optimal: !timed_out,
    };
    if timed_out {
        Err(SolveError::Timeout(Some(solution)))
    } else {
        Ok(solution)
    }
}

fn contains(b: &Bx, point: &[f64]) -> bool {
    b.iter()
        .all(|iv| iv.lo <= point[iv.dim] && point[iv.dim] <= iv.hi)
}

/// Branch and bound over one group of dimensions.
struct Search<'a> {
    problem: &'a Problem,
    corrections: &'a [Vec<Bx>],
    /// The group's dimensions in search order; the last is swept.
    order: Vec<usize>,
    /// For each correction and box, the deepest level it constrains.
    last_level: Vec<Vec<usize>>,
    members: &'a [usize],
    best: f64,
    best_assign: Vec<f64>,
    assign: Vec<f64>,
    deadline: Instant,
    nodes: u64,
    timed_out: bool,
}

/// A correction still undecided at a node, with the boxes still possible.
#[derive(Clone, Debug)]
struct Active {
    correction: usize,
    boxes: Vec<u32>,
}

impl<'a> Search<'a> {
    fn new(
        problem: &'a Problem,
        corrections: &'a [Vec<Bx>],
        group: &[usize],
        members: &'a [usize],
        deadline: Instant,
    ) -> Self {
        let dims = problem.params.len();
        // Sweep the dimension with the most distinct endpoints last: the
        // sweep handles many candidates at once.
        let mut endpoints = vec![0usize; dims];
        for &i in members {
            for iv in corrections[i].iter().flatten() {
                endpoints[iv.dim] += 1;
            }
        }
        let mut order = group.to_vec();
        order.sort_by_key(|&d| (endpoints[d], d));
        let mut level_of = vec![usize::MAX; dims];
        for (level, &d) in order.iter().enumerate() {
            level_of[d] = level;
        }
        let last_level = corrections
            .iter()
            .map(|boxes| {
                boxes
                    .iter()
                    .map(|b| b.iter().map(|iv| level_of[iv.dim]).max().unwrap_or(0))
                    .collect()
            })
            .collect();
        Search {
            problem,
            corrections,
            order,
            last_level,
            members,
            best: f64::INFINITY,
            best_assign: vec![0.0; dims],
            assign: vec![0.0; dims],
            deadline,
            nodes: 0,
            timed_out: false,
        }
    }

    fn run(&mut self) {
        let active: Vec<Active> = self
            .members
            .iter()
            .map(|&i| Active {
                correction: i,
                boxes: (0..self.corrections[i].len() as u32).collect(),
            })
            .collect();
        self.node(0, 0.0, 0, active);
    }

    fn interval(&self, correction: usize, b: u32, dim: usize) -> Option<Interval> {
        self.corrections[correction][b as usize]
            .iter()
            .find(|iv| iv.dim == dim)
            .copied()
    }

    fn improves(&self, objective: f64) -> bool {
        !self.best.is_finite() || objective < self.best - 1e-12 * self.best.abs().max(1.0)
    }

    fn node(&mut self, level: usize, cost: f64, violated: usize, active: Vec<Active>) {
        self.nodes += 1;
        if self.nodes.is_multiple_of(1024) && Instant::now() > self.deadline {
            self.timed_out = true;
        }
        if self.timed_out {
            return;
        }
        let h = self.problem.penalty;
        if level + 1 == self.order.len() {
            self.sweep(level, cost, violated, &active);
            return;
        }
        let dim = self.order[level];
        let w = self.problem.params[dim].weight;
        let mut candidates = vec![0.0];
        for a in &active {
            for &b in &a.boxes {
                if let Some(iv) = self.interval(a.correction, b, dim) {
                    candidates.extend([iv.lo, iv.hi].into_iter().filter(|v| v.is_finite()));
                }
            }
        }
        candidates.sort_by(|x, y| x.abs().total_cmp(&y.abs()).then(x.total_cmp(y)));
        candidates.dedup();
        for v in candidates {
            let c = cost + w * v.abs();
            if !self.improves(c + h * violated as f64) {
                break;
            }
            let mut next = Vec::with_capacity(active.len());
            let mut nv = violated;
            for a in &active {
                let kept: Vec<u32> = a
                    .boxes
                    .iter()
                    .copied()
                    .filter(|&b| {
                        self.interval(a.correction, b, dim)
                            .is_none_or(|iv| iv.lo <= v && v <= iv.hi)
                    })
                    .collect();
                if kept.is_empty() {
                    nv += 1;
                } else if kept
                    .iter()
                    .any(|&b| self.last_level[a.correction][b as usize] <= level)
                {
                    // A box with nothing left to constrain: it holds.
                } else {
                    next.push(Active {
                        correction: a.correction,
                        boxes: kept,
                    });
                }
            }
            if !self.improves(c + h * nv as f64) {
                continue;
            }
            self.assign[dim] = v;
            if next.is_empty() {
                self.record(level, c + h * nv as f64);
            } else {
                self.node(level + 1, c, nv, next);
            }
            self.assign[dim] = 0.0;
            if self.timed_out {
                return;
            }
        }
    }

    /// The last dimension: every active box is now an interval on it.
    fn sweep(&mut self, level: usize, cost: f64, violated: usize, active: &[Active]) {
        let dim = self.order[level];
        let w = self.problem.params[dim].weight;
        let h = self.problem.penalty;
        let mut los = Vec::new();
        let mut his = Vec::new();
        let mut candidates = vec![0.0];
        for a in active {
            let mut intervals: Vec<(f64, f64)> = a
                .boxes
                .iter()
                .filter_map(|&b| self.interval(a.correction, b, dim))
                .map(|iv| (iv.lo, iv.hi))
                .collect();
            intervals.sort_by(|x, y| x.0.total_cmp(&y.0));
            // Merge, so that each correction counts once where its boxes
            // overlap.
            let mut merged: Vec<(f64, f64)> = Vec::new();
            for (lo, hi) in intervals {
                match merged.last_mut() {
                    Some(last) if lo <= last.1 => last.1 = last.1.max(hi),
                    _ => merged.push((lo, hi)),
                }
            }
            for (lo, hi) in merged {
                los.push(lo);
                his.push(hi);
                candidates.extend([lo, hi].into_iter().filter(|v| v.is_finite()));
            }
        }
        los.sort_by(f64::total_cmp);
        his.sort_by(f64::total_cmp);
        let n = active.len();
        let mut best_here: Option<(f64, f64)> = None;
        for v in candidates {
            let started = los.partition_point(|&lo| lo <= v);
            let ended = his.partition_point(|&hi| hi < v);
            let covered = started - ended;
            let objective = cost + w * v.abs() + h * (violated + n - covered) as f64;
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
    }

    fn record(&mut self, level: usize, objective: f64) {
        self.best = objective;
        for (i, &d) in self.order.iter().enumerate() {
            self.best_assign[d] = if i <= level { self.assign[d] } else { 0.0 };
        }
    }
}
