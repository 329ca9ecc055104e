//! The repair problem as plain data (SPEC §4, the paper's Figure 5): what
//! the encoders and solvers take and give back. Nothing here knows a solver.

use super::formula::Formula;
use crate::machine::ParamId;

/// One parameter a repair may change.
#[derive(Clone, Debug, PartialEq)]
pub struct ProblemParam {
    pub id: ParamId,
    /// P(p), the current value.
    pub value: f64,
    /// Bounds on the new value P(p) + δ_p; infinite when there are none.
    pub lo: f64,
    pub hi: f64,
    /// w_p in the objective.
    pub weight: f64,
}

/// minimize Σ_i H_i·[φ_i violated] + Σ_p w_p·|δ_p| subject to the bounds.
///
/// Every φ_i is a piece of evidence: a correction (H_i = H) or a kept
/// timestep (H_i = H·keep weight, SPEC §4.2); the solvers see no difference.
#[derive(Clone, Debug, PartialEq)]
pub struct Problem {
    pub params: Vec<ProblemParam>,
    /// φ_i over the parameters (by id; each id is one of `params`).
    pub corrections: Vec<Formula>,
    /// H_i, by correction: positive and finite.
    pub penalties: Vec<f64>,
}

/// An assignment of δ and what it satisfies, as a solver claims it.
#[derive(Clone, Debug, PartialEq)]
pub struct Solution {
    /// δ_p by index into [`Problem::params`].
    pub deltas: Vec<f64>,
    /// By correction.
    pub satisfied: Vec<bool>,
    pub objective: f64,
    /// False when the solver could not prove optimality (a nonlinear
    /// problem, or the best found before a timeout).
    pub proven_optimal: bool,
    /// What the solver proved of the optimum: no assignment has a smaller
    /// objective. Equal to `objective` (within the solver's tolerance) when
    /// `proven_optimal`; 0 when nothing is proven.
    pub lower_bound: f64,
}

#[derive(Clone, Debug, PartialEq)]
pub enum SolveError {
    /// Out of time; the best solution found so far, if any.
    Timeout(Option<Solution>),
    /// The solver gave up (`unknown`) or failed; the message says why.
    Failed(String),
}

impl Problem {
    /// Bounds on δ_p: `[lo - P, hi - P]`.
    pub fn delta_bounds(&self, dim: usize) -> (f64, f64) {
        let p = &self.params[dim];
        (p.lo - p.value, p.hi - p.value)
    }

    /// The margin that turns `δ < k` into `δ ≤ k - m`: far above f64
    /// resolution at the parameter's scale, far below any tolerance a
    /// repair reports.
    pub fn margin(&self, dim: usize, k: f64) -> f64 {
        let p = &self.params[dim];
        1e-9 * p.value.abs().max((p.value + k).abs()).max(1.0)
    }

    /// H_i: what leaving φ_i violated costs.
    pub fn penalty(&self, i: usize) -> f64 {
        self.penalties[i]
    }

    /// Σ H_i over the evidence `of`.
    pub fn penalty_of(&self, of: impl IntoIterator<Item = usize>) -> f64 {
        of.into_iter().map(|i| self.penalties[i]).sum()
    }

    /// The largest H_i.
    pub fn max_penalty(&self) -> f64 {
        self.penalties.iter().copied().fold(0.0, f64::max)
    }

    /// Σ H_i·[violated] + Σ w|δ|.
    pub fn objective(&self, deltas: &[f64], satisfied: &[bool]) -> f64 {
        let violated: f64 = satisfied
            .iter()
            .zip(&self.penalties)
            .filter(|(s, _)| !**s)
            .map(|(_, h)| h)
            .sum();
        violated
            + self
                .params
                .iter()
                .zip(deltas)
                .map(|(p, d)| p.weight * d.abs())
                .sum::<f64>()
    }

    /// The parameter values for δ, by index into `params`.
    pub fn values(&self, deltas: &[f64]) -> Vec<f64> {
        self.params
            .iter()
            .zip(deltas)
            .map(|(p, d)| p.value + d)
            .collect()
    }
}

/// The dimensions that corrections link, as groups solved independently:
/// `links` gives the dimensions each correction mentions. Returns the
/// groups (each sorted) and the group of every dimension.
pub(crate) fn groups<L: IntoIterator<Item = usize>>(
    dims: usize,
    links: impl IntoIterator<Item = L>,
) -> (Vec<Vec<usize>>, Vec<usize>) {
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
    let mut parent: Vec<usize> = (0..dims).collect();
    for link in links {
        let mut first = None;
        for d in link {
            match first {
                None => first = Some(d),
                Some(f) => {
                    let (a, b) = (find(&mut parent, f), find(&mut parent, d));
                    parent[a] = b;
                }
            }
        }
    }
    let mut groups: Vec<Vec<usize>> = Vec::new();
    let mut group_of = vec![usize::MAX; dims];
    let mut of_root = vec![usize::MAX; dims];
    for (d, group) in group_of.iter_mut().enumerate() {
        let root = find(&mut parent, d);
        if of_root[root] == usize::MAX {
            of_root[root] = groups.len();
            groups.push(Vec::new());
        }
        *group = of_root[root];
        groups[of_root[root]].push(d);
    }
    (groups, group_of)
}
