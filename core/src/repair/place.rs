//! Where a repair puts the parameters it changes, and how far each
//! satisfied correction is from failing (SPEC §4.2).
//!
//! The least change (`placement = "edge"`, the paper's) leaves every moved
//! threshold on the edge of the evidence that moved it: a run a centimetre
//! further along fails again. `"center"` keeps the same evidence satisfied
//! and moves the changed parameters to the middle of the region where it all
//! holds, measured in the cost's metric; a side of that region that no
//! evidence closes is cut at the edge value plus the edge's own change
//! |δ_p| (or at the declared bound, if nearer), so that a lone correction
//! moves a parameter at most half as far again as the least change did: a
//! physical limit far away (`maxDist in [0, 500]`) says nothing of where
//! the behaviour works.
//!
//! Both work on the evidence as boxes (every atom bounds one parameter, the
//! threshold solver's problems): a box is a product of intervals, the
//! cheapest way out of one moves a single parameter, and its center is the
//! middle of each interval.

use super::boxes::{Bx, contains};
use super::problem::Problem;

/// The distance from δ to the nearest edge of the region where evidence of
/// `boxes` holds, in the cost's units: over the boxes holding δ, the largest
/// least w_p·(distance to an end). Infinite when a box holding δ constrains
/// nothing; 0 when none holds it.
pub(crate) fn margin(problem: &Problem, boxes: &[Bx], deltas: &[f64]) -> f64 {
    boxes
        .iter()
        .filter(|b| contains(b, deltas))
        .map(|b| box_margin(problem, b, deltas, &|_| true))
        .fold(0.0, f64::max)
}

/// The margin of one box holding δ, over the dimensions `counted`.
fn box_margin(problem: &Problem, b: &Bx, deltas: &[f64], counted: &dyn Fn(usize) -> bool) -> f64 {
    b.iter()
        .filter(|iv| counted(iv.dim))
        .map(|iv| {
            let d = deltas[iv.dim];
            problem.params[iv.dim].weight * (d - iv.lo).min(iv.hi - d)
        })
        .fold(f64::INFINITY, f64::min)
}

/// The values, by parameter id, with every parameter the edge placement
/// changed moved to the middle of the region where the evidence that
/// `values` satisfies goes on holding; `None` when nothing changed.
/// `satisfied` is by piece of evidence, as `boxes` is. No parameter moves
/// further from its current value than `farthest / w_p`: the kept
/// timesteps left out of the problem hold within that.
pub(crate) fn center(
    problem: &Problem,
    boxes: &[Vec<Bx>],
    satisfied: &[bool],
    values: &[f64],
    farthest: f64,
) -> Option<Vec<f64>> {
    let deltas: Vec<f64> = problem
        .params
        .iter()
        .map(|p| values[p.id.index()] - p.value)
        .collect();
    let changed: Vec<bool> = deltas.iter().map(|d| *d != 0.0).collect();
    if !changed.iter().any(|c| *c) {
        return None;
    }
    // The region the evidence closes: for each satisfied piece the box
    // holding δ that leaves the changed parameters the most room.
    let mut lo = vec![f64::NEG_INFINITY; deltas.len()];
    let mut hi = vec![f64::INFINITY; deltas.len()];
    for (pieces, _) in boxes.iter().zip(satisfied).filter(|(_, s)| **s) {
        if pieces
            .iter()
            .any(|b| contains(b, &deltas) && b.iter().all(|iv| !changed[iv.dim]))
        {
            // It holds in a box that the changed parameters cannot leave.
            continue;
        }
        let widest = pieces
            .iter()
            .filter(|b| contains(b, &deltas))
            .max_by(|a, b| {
                let m = |x: &Bx| box_margin(problem, x, &deltas, &|d| changed[d]);
                m(a).total_cmp(&m(b))
            });
        let Some(widest) = widest else {
            // The evaluator and the boxes disagree at the edge: leave the
            // values where the least change put them.
            return None;
        };
        for iv in widest.iter().filter(|iv| changed[iv.dim]) {
            lo[iv.dim] = lo[iv.dim].max(iv.lo);
            hi[iv.dim] = hi[iv.dim].min(iv.hi);
        }
    }
    let mut out = values.to_vec();
    for (d, p) in problem.params.iter().enumerate() {
        if !changed[d] {
            continue;
        }
        let edge = deltas[d];
        let reach = edge.abs();
        // A side no evidence closes is cut at the edge plus its change, and
        // no further than the declared bound: a physical limit far away
        // (`maxDist in [0, 500]`) says nothing of where kicking works.
        // (The boxes are clipped to the bounds: an end at the bound is the
        // bound's, not the evidence's.)
        let (bound_lo, bound_hi) = problem.delta_bounds(d);
        let a = if lo[d] > bound_lo {
            lo[d]
        } else {
            edge - reach
        };
        let b = if hi[d] < bound_hi {
            hi[d]
        } else {
            edge + reach
        };
        let limit = farthest / p.weight;
        let (a, b) = (a.max(bound_lo).max(-limit), b.min(bound_hi).min(limit));
        if !(a <= edge && edge <= b) {
            return None;
        }
        let middle = (a + b) / 2.0;
        // A short decimal near the middle, well inside the region.
        let tolerance = 0.01 * (b - a) / 2.0;
        let rounded = super::verify::shortest_within(p.value + middle, tolerance);
        out[p.id.index()] = if rounded - p.value >= a && rounded - p.value <= b {
            rounded
        } else {
            p.value + middle
        };
    }
    Some(out)
}
