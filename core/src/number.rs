//! Numbers as RSM source text.
//!
//! Every number srtr prints (residuals, repaired initializers, reports) goes
//! through [`format_number`], so that what a user reads parses back to the
//! same f64.

/// The shortest RSM literal that reads back as `x` exactly; negative numbers
/// get a leading `-` (unary minus in RSM). Very large and very small
/// magnitudes use an exponent (`1e-7`, `2.5e20`), which RSM accepts.
///
/// `x` must be finite; NaN and infinities print as Rust prints them, which is
/// not RSM.
pub fn format_number(x: f64) -> String {
    if x == 0.0 {
        return "0".to_owned();
    }
    let magnitude = x.abs();
    if (1e-5..1e16).contains(&magnitude) {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

#[cfg(test)]
mod tests {
    use super::format_number;

    #[test]
    fn prints_the_shortest_round_trip_form() {
        for (x, text) in [
            (80.0, "80"),
            (80.01, "80.01"),
            (-0.5, "-0.5"),
            (0.1 + 0.2, "0.30000000000000004"),
            (std::f64::consts::PI / 60.0, "0.05235987755982988"),
            (1e-7, "1e-7"),
            (2.5e20, "2.5e20"),
            (-0.0, "0"),
        ] {
            assert_eq!(format_number(x), text);
            assert_eq!(
                text.parse::<f64>().ok(),
                Some(if x == 0.0 { 0.0 } else { x })
            );
        }
    }
}
