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
