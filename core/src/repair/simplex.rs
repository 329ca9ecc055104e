//! A dense two-phase simplex for the small linear programs at the leaves of
//! the linear engine: a dozen variables and a few dozen rows. Bland's rule
//! (the lowest index enters and leaves) so it cannot cycle; an iteration
//! cap all the same, answered as `Unknown` rather than with a guess.
//!
//! Why our own: the programs are tiny and solved by the thousand, so a
//! tableau on the stack of one allocation beats building a model for a
//! general library, and the one pure-Rust library that fits
//! (`microlp`) says of itself that it may panic or cycle on hard problems,
//! which a repair must not.

/// What a linear program came to.
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum Lp {
    /// The minimum and a point reaching it.
    Optimal(f64, Vec<f64>),
    Infeasible,
    /// Unbounded below, or the iteration cap was reached.
    Unknown,
}

/// Tolerance of pivot elements and reduced costs.
const EPS: f64 = 1e-9;
/// Tolerance of feasibility and of ties in the ratio test: far below the
/// margin of a strict comparison (1e-9 of the values compared), so that a
/// point the simplex returns meets every row to well within it.
const TIGHT: f64 = 1e-13;

/// `min c·x subject to a·x ≤ b, x ≥ 0`, with `a` given by rows.
pub(crate) fn minimize(c: &[f64], a: &[Vec<f64>], b: &[f64]) -> Lp {
    let n = c.len();
    let m = a.len();
    // Columns: the variables, one slack per row, one artificial per row
    // whose right-hand side is negative, then the right-hand side.
    let negative: Vec<bool> = b.iter().map(|&v| v < 0.0).collect();
    let artificials = negative.iter().filter(|&&x| x).count();
    let cols = n + m + artificials;
    let width = cols + 1;
    let mut t = vec![0.0; (m + 1) * width];
    let mut basis = vec![0usize; m];
    let mut next_artificial = n + m;
    for i in 0..m {
        let sign = if negative[i] { -1.0 } else { 1.0 };
        let row = &mut t[i * width..(i + 1) * width];
        for j in 0..n {
            row[j] = sign * a[i][j];
        }
        row[n + i] = sign;
        row[cols] = sign * b[i];
        if negative[i] {
            row[next_artificial] = 1.0;
            basis[i] = next_artificial;
            next_artificial += 1;
        } else {
            basis[i] = n + i;
        }
    }
    let scale = b.iter().fold(1.0_f64, |s, v| s.max(v.abs()));
    let limit = 50 * (m + cols + 1);
    if artificials > 0 {
        // Phase one: minimize the sum of the artificials.
        let objective: Vec<f64> = (0..cols)
            .map(|j| if j >= n + m { 1.0 } else { 0.0 })
            .collect();
        set_objective(&mut t, width, m, &basis, &objective);
        if !run(&mut t, width, m, cols, &mut basis, limit) {
            return Lp::Unknown;
        }
        if -t[m * width + cols] > TIGHT * scale {
            return Lp::Infeasible;
        }
        // Drive artificials still basic (at zero) out of the basis.
        for i in 0..m {
            if basis[i] >= n + m
                && let Some(j) = (0..n + m).find(|&j| t[i * width + j].abs() > EPS)
            {
                pivot(&mut t, width, m, i, j);
                basis[i] = j;
            }
        }
        // An artificial may never enter again.
        for i in 0..=m {
            for j in n + m..cols {
                if !basis.contains(&j) {
                    t[i * width + j] = 0.0;
                }
            }
        }
    }
    let mut objective = c.to_vec();
    objective.resize(cols, 0.0);
    set_objective(&mut t, width, m, &basis, &objective);
    if !run(&mut t, width, m, n + m, &mut basis, limit) {
        return Lp::Unknown;
    }
    let mut x = vec![0.0; n];
    for (i, &j) in basis.iter().enumerate() {
        if j < n {
            x[j] = t[i * width + cols].max(0.0);
        }
    }
    let value = c.iter().zip(&x).map(|(c, x)| c * x).sum();
    Lp::Optimal(value, x)
}

/// Writes the reduced costs of `objective` for `basis` into the last row.
fn set_objective(t: &mut [f64], width: usize, m: usize, basis: &[usize], objective: &[f64]) {
    let cols = width - 1;
    let (body, last) = t.split_at_mut(m * width);
    last[..cols].copy_from_slice(&objective[..cols]);
    last[cols] = 0.0;
    for (i, &j) in basis.iter().enumerate() {
        let k = objective[j];
        if k != 0.0 {
            let row = &body[i * width..(i + 1) * width];
            for (l, r) in last.iter_mut().zip(row) {
                *l -= k * r;
            }
        }
    }
}

/// Pivots until no column below `enter_below` has a negative reduced cost;
/// false when unbounded or out of iterations.
fn run(
    t: &mut [f64],
    width: usize,
    m: usize,
    enter_below: usize,
    basis: &mut [usize],
    limit: usize,
) -> bool {
    let cols = width - 1;
    for _ in 0..limit {
        let Some(enter) = (0..enter_below).find(|&j| t[m * width + j] < -EPS) else {
            return true;
        };
        let mut leave: Option<(usize, f64)> = None;
        for i in 0..m {
            let a = t[i * width + enter];
            if a > EPS {
                let ratio = t[i * width + cols] / a;
                let better = match leave {
                    None => true,
                    Some((l, r)) => {
                        ratio < r - TIGHT * r.abs().max(1.0)
                            || (ratio <= r + TIGHT * r.abs().max(1.0) && basis[i] < basis[l])
                    }
                };
                if better {
                    leave = Some((i, ratio));
                }
            }
        }
        let Some((row, _)) = leave else {
            return false;
        };
        pivot(t, width, m, row, enter);
        basis[row] = enter;
    }
    false
}

fn pivot(t: &mut [f64], width: usize, m: usize, row: usize, col: usize) {
    let p = t[row * width + col];
    for v in &mut t[row * width..(row + 1) * width] {
        *v /= p;
    }
    let pivot_row: Vec<f64> = t[row * width..(row + 1) * width].to_vec();
    for i in 0..=m {
        if i == row {
            continue;
        }
        let k = t[i * width + col];
        if k != 0.0 {
            for (v, p) in t[i * width..(i + 1) * width].iter_mut().zip(&pivot_row) {
                *v -= k * p;
            }
            t[i * width + col] = 0.0;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn optimum(c: &[f64], a: &[Vec<f64>], b: &[f64]) -> (f64, Vec<f64>) {
        match minimize(c, a, b) {
            Lp::Optimal(v, x) => (v, x),
            other => panic!("expected an optimum, got {other:?}"),
        }
    }

    #[test]
    fn solves_a_textbook_program() {
        // max 3x + 5y s.t. x ≤ 4, 2y ≤ 12, 3x + 2y ≤ 18: (2, 6), 36.
        let (v, x) = optimum(
            &[-3.0, -5.0],
            &[vec![1.0, 0.0], vec![0.0, 2.0], vec![3.0, 2.0]],
            &[4.0, 12.0, 18.0],
        );
        assert!((v + 36.0).abs() < 1e-9, "{v}");
        assert!(
            (x[0] - 2.0).abs() < 1e-9 && (x[1] - 6.0).abs() < 1e-9,
            "{x:?}"
        );
    }

    #[test]
    fn needs_phase_one_for_a_lower_bound() {
        // min x + y s.t. x + y ≥ 3 (−x − y ≤ −3), x ≤ 2: 3.
        let (v, x) = optimum(
            &[1.0, 1.0],
            &[vec![-1.0, -1.0], vec![1.0, 0.0]],
            &[-3.0, 2.0],
        );
        assert!((v - 3.0).abs() < 1e-9, "{v}");
        assert!((x[0] + x[1] - 3.0).abs() < 1e-9);
    }

    #[test]
    fn reports_infeasible_and_unbounded() {
        // x ≥ 2 and x ≤ 1.
        assert_eq!(
            minimize(&[1.0], &[vec![-1.0], vec![1.0]], &[-2.0, 1.0]),
            Lp::Infeasible
        );
        // min −x with x unbounded above.
        assert_eq!(minimize(&[-1.0], &[vec![-1.0]], &[0.0]), Lp::Unknown);
    }

    #[test]
    fn survives_degenerate_rows() {
        // Many copies of the same tight row: Bland's rule does not cycle.
        let a: Vec<Vec<f64>> = (0..12).map(|_| vec![1.0, 1.0, -1.0]).collect();
        let mut a2 = a.clone();
        a2.push(vec![-1.0, -1.0, 0.0]);
        let mut b = vec![0.0; 12];
        b.push(-1.0);
        let (v, _) = optimum(&[1.0, 2.0, 0.5], &a2, &b);
        // x + y ≤ z, x + y ≥ 1: x = 1, z = 1 → 1.5.
        assert!((v - 1.5).abs() < 1e-9, "{v}");
    }
}
