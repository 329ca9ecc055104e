//! Verification and rounding (SPEC §4): the values a repair reports are
//! short decimals, checked by the concrete evaluator, never the solver's
//! word alone.
//!
//! Strict comparisons make the optimum an infimum, so the solver's δ* sits
//! a margin inside the satisfying region. For each changed parameter the
//! candidates are the decimals with the fewest significant digits that lie
//! on the far side of the optimum (|δ| ≥ |δ*|, same sign) within the
//! tolerance `|δ*| + max(1 % of |δ*|, 0.1 % of max(|P|, 1))` and within the
//! bounds, ending with the optimum itself. All parameters start at their
//! shortest candidate; while a correction the solver satisfied fails in f64,
//! the parameters it mentions move on to their next candidate.

/// The decimals a parameter may take, best first: fewest significant
/// digits, then nearest the optimum; the last is the optimum itself.
pub(crate) fn candidates(old: f64, delta: f64, lo: f64, hi: f64) -> Vec<f64> {
    let target = old + delta;
    if delta == 0.0 {
        return vec![old];
    }
    let tolerance = (0.01 * delta.abs()).max(0.001 * old.abs().max(1.0));
    let far = delta.abs() + tolerance;
    let up = delta > 0.0;
    let acceptable = |v: f64| {
        let d = v - old;
        (d > 0.0) == up && d.abs() >= delta.abs() && d.abs() <= far && lo <= v && v <= hi
    };
    let mut out: Vec<f64> = Vec::new();
    for digits in 1..=17 {
        if let Some(v) = directed(target, digits, up)
            && acceptable(v)
            && !out.contains(&v)
        {
            out.push(v);
        }
    }
    if !out.contains(&target) {
        out.push(target);
    }
    out
}

/// The decimal with `digits` significant digits nearest `t` on the side
/// `up` (≥ t) or not (≤ t).
fn directed(t: f64, digits: i32, up: bool) -> Option<f64> {
    if t == 0.0 {
        return Some(0.0);
    }
    let exponent = t.abs().log10().floor() as i32 - (digits - 1);
    let scaled = t / 10f64.powi(exponent);
    let mut m = if up { scaled.ceil() } else { scaled.floor() } as i64;
    let value = |m: i64| format!("{m}e{exponent}").parse::<f64>().ok();
    let mut v = value(m)?;
    // The scaling above is inexact; step to the right side of `t`, then
    // back while the neighbour is still on it.
    for _ in 0..3 {
        if up && v < t {
            m += 1;
        } else if !up && v > t {
            m -= 1;
        } else {
            break;
        }
        v = value(m)?;
    }
    for _ in 0..3 {
        let closer = if up { m - 1 } else { m + 1 };
        match value(closer) {
            Some(c) if (up && c >= t) || (!up && c <= t) => {
                m = closer;
                v = c;
            }
            _ => break,
        }
    }
    Some(v)
}

/// The decimal with the fewest significant digits within `tolerance` of
/// `target` (the nearest of equally short ones); `target` itself when none.
pub(crate) fn shortest_within(target: f64, tolerance: f64) -> f64 {
    if !target.is_finite() || tolerance.is_nan() || tolerance <= 0.0 {
        return target;
    }
    for digits in 1..=17 {
        let below = directed(target, digits, false);
        let above = directed(target, digits, true);
        let best = [below, above]
            .into_iter()
            .flatten()
            .filter(|v| (v - target).abs() <= tolerance)
            .min_by(|a, b| (a - target).abs().total_cmp(&(b - target).abs()));
        if let Some(v) = best {
            return v;
        }
    }
    target
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shortest_decimal_near_a_center() {
        assert_eq!(shortest_within(85.04, 0.05), 85.0);
        assert_eq!(shortest_within(85.04, 0.01), 85.04);
        assert_eq!(shortest_within(0.123456, 0.001), 0.123);
        assert_eq!(shortest_within(-2.49, 0.2), -2.5);
    }

    #[test]
    fn the_papers_max_dist_rounds_to_80_01() {
        // maxDist = 80 needs δ just above 1.6e-8 (the margin).
        let c = candidates(80.0, 8.0e-8, 0.0, 500.0);
        assert_eq!(c[0], 80.01);
        assert_eq!(*c.last().expect("the optimum"), 80.0 + 8.0e-8);
        assert!(c.iter().all(|v| *v > 80.0 && *v <= 80.08));
    }

    #[test]
    fn candidates_stay_on_the_far_side_and_within_tolerance() {
        let c = candidates(2.0, -0.123456, f64::NEG_INFINITY, f64::INFINITY);
        // |δ| in [0.123456, 0.12469...]: 1.876 has 4 digits.
        assert_eq!(c[0], 1.876);
        for v in &c {
            let d = v - 2.0;
            assert!(
                (-0.123456 - 0.0012346 - 1e-12..=-0.123456).contains(&d),
                "{v}"
            );
        }
    }

    #[test]
    fn bounds_cut_candidates() {
        let c = candidates(10.0, 5.0, 0.0, 15.0);
        assert_eq!(c, vec![15.0]);
    }

    #[test]
    fn directed_rounding_is_on_the_requested_side() {
        assert_eq!(directed(80.00000008, 4, true), Some(80.01));
        assert_eq!(directed(80.00000008, 2, true), Some(81.0));
        assert_eq!(directed(0.062831853, 2, false), Some(0.062));
        assert_eq!(directed(-1.25, 2, true), Some(-1.2));
        assert_eq!(directed(-1.25, 2, false), Some(-1.3));
    }
}
