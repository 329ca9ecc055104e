//! The repair policy that the CLI and the editor share: which settings a
//! repair runs with, what of its result may be written, and why each
//! correction it leaves violated stays so, in the words both show.

use super::{CostMode, Expect, KeepWeight, Options, Placement, Repair, Status, Unsatisfied};
use crate::machine::{Machine, StateId};
use crate::number::format_number;

/// `[repair]`: what the file sets; the rest takes [`Options::default`] (`[repair]` of `srtr.toml`,
/// the command line's flags, an editor's settings).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RepairSettings {
    /// H; positive and finite.
    pub penalty: Option<f64>,
    pub cost: Option<CostMode>,
    /// Positive.
    pub timeout_ms: Option<u64>,
    pub keep_weight: Option<KeepWeight>,
    pub placement: Option<Placement>,
}

impl RepairSettings {
    /// These settings, with `fallback`'s for what these leave out (the
    /// project file's over an editor's).
    pub fn or(self, fallback: RepairSettings) -> RepairSettings {
        RepairSettings {
            penalty: self.penalty.or(fallback.penalty),
            cost: self.cost.or(fallback.cost),
            timeout_ms: self.timeout_ms.or(fallback.timeout_ms),
            keep_weight: self.keep_weight.or(fallback.keep_weight),
            placement: self.placement.or(fallback.placement),
        }
    }

    /// The settings with defaults for what the file leaves out.
    pub fn options(&self) -> Options {
        let defaults = Options::default();
        Options {
            penalty: self.penalty.unwrap_or(defaults.penalty),
            cost: self.cost.unwrap_or(defaults.cost),
            timeout_ms: self.timeout_ms.unwrap_or(defaults.timeout_ms),
            keep_weight: self.keep_weight.unwrap_or(defaults.keep_weight),
            placement: self.placement.unwrap_or(defaults.placement),
        }
    }
}

/// The settings a repair runs with: the request's (the command line's
/// flags, or the editor's request), then the project's `[repair]`, then the
/// editor's defaults, then [`Options::default`].
pub fn options(
    request: RepairSettings,
    project: Option<RepairSettings>,
    editor: RepairSettings,
) -> Options {
    request.or(project.unwrap_or_default()).or(editor).options()
}

/// What a repair's values may become.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Writable {
    /// New verified values, at the optimum found: written by
    /// `srtr repair --write` and by the editor's repair action.
    Repaired,
    /// The solver ran out of time with verified values better than no
    /// change: the editor offers them (saying they are not proven best);
    /// the command line does not write them.
    Incumbent,
    /// Nothing to write: no parameter changes.
    Nothing,
}

impl Repair {
    pub fn writable(&self) -> Writable {
        match self.status {
            Status::Repaired => Writable::Repaired,
            Status::Timeout if !self.changes.is_empty() => Writable::Incumbent,
            _ => Writable::Nothing,
        }
    }
}

/// Why a correction stays violated, in a sentence; `corrections` is how
/// many the repair had and `penalty` its H.
pub fn why(
    machine: &Machine,
    unsatisfied: &Unsatisfied,
    corrections: usize,
    penalty: f64,
) -> String {
    match unsatisfied {
        Unsatisfied::Impossible { can_return } => {
            let states: Vec<&str> = can_return
                .iter()
                .map(|s| machine.state(*s).name.as_str())
                .collect();
            format!(
                "impossible: no parameter values make the machine return it here; it can only return {}",
                or_list(&states)
            )
        }
        Unsatisfied::OutsideBounds => {
            "impossible within the parameters' bounds (`in [LO, HI]`)".to_owned()
        }
        Unsatisfied::CostsMoreThanPenalty { cost } => format!(
            "left violated: the change it needs costs {}, more than the penalty {}",
            short(*cost),
            format_number(penalty)
        ),
        Unsatisfied::Conflicts { cost } => format!(
            "left violated: it conflicts with other corrections (alone, it would cost {})",
            short(*cost)
        ),
        Unsatisfied::NotWorthIt if corrections > 1 => {
            "left violated: it conflicts with other corrections or costs more than the penalty"
                .to_owned()
        }
        Unsatisfied::NotWorthIt => {
            "left violated: the change it needs costs more than the penalty".to_owned()
        }
        Unsatisfied::Unexplained => {
            "left violated; the repair's time ran out before it could say why".to_owned()
        }
    }
}

/// What a correction expects, in words: `KICK`, `not KICK`, `neither KICK
/// nor GOTO`.
pub fn expectation(machine: &Machine, expected: &Expect) -> String {
    let name = |s: &StateId| machine.state(*s).name.as_str();
    match expected {
        Expect::State(s) => name(s).to_owned(),
        Expect::Not(states) => match states.as_slice() {
            [one] => format!("not {}", name(one)),
            [init @ .., last] => format!(
                "neither {} nor {}",
                init.iter().map(name).collect::<Vec<_>>().join(", "),
                name(last)
            ),
            [] => "any state".to_owned(),
        },
    }
}

/// Every violated correction of `repair` with [`why`] it stays so, one
/// `TRACE t=T: reason` each.
pub fn violated(machine: &Machine, repair: &Repair, penalty: f64) -> Vec<String> {
    let n = repair.corrections.len();
    repair
        .corrections
        .iter()
        .filter_map(|c| {
            let reason = c.unsatisfied.as_ref()?;
            Some(format!(
                "{} t={}: {}",
                c.trace,
                c.t,
                why(machine, reason, n, penalty)
            ))
        })
        .collect()
}

fn or_list(items: &[&str]) -> String {
    match items {
        [] => "nothing (every path fails)".to_owned(),
        [one] => one.to_string(),
        [init @ .., last] => format!("{} or {last}", init.join(", ")),
    }
}

/// A number for reading: 4 significant digits; below 0.0001, in
/// scientific notation (`1.421e-14`, not seventeen zeros).
pub fn short(x: f64) -> String {
    if x == 0.0 {
        return "0".into();
    }
    if x.abs() < 1e-4 {
        let text = format!("{x:.3e}");
        let (mantissa, exponent) = text.split_once('e').unwrap_or((&text, "0"));
        let mantissa = mantissa.trim_end_matches('0').trim_end_matches('.');
        return format!("{mantissa}e{exponent}");
    }
    let digits = 4 - 1 - x.abs().log10().floor() as i32;
    if digits > 0 {
        let text = format!("{:.*}", digits as usize, x);
        let text = text.trim_end_matches('0').trim_end_matches('.');
        text.to_owned()
    } else {
        format!("{}", x.round())
    }
}

/// How far from the optimum the result is, after a comma: "optimal", or
/// "within X of optimal" (the objective less the proven lower bound).
pub fn optimality(repair: &Repair) -> String {
    if repair.proven_optimal {
        ", optimal".to_owned()
    } else {
        format!(
            ", within {} of optimal",
            short(repair.objective - repair.lower_bound)
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::repair::CostMode;

    #[test]
    fn the_request_wins_then_the_project_then_the_editor() {
        let request = RepairSettings {
            timeout_ms: Some(5),
            ..RepairSettings::default()
        };
        let project = RepairSettings {
            penalty: Some(2.0),
            timeout_ms: Some(9),
            ..RepairSettings::default()
        };
        let editor = RepairSettings {
            penalty: Some(0.5),
            cost: Some(CostMode::Range),
            timeout_ms: Some(7),
            placement: Some(crate::repair::Placement::Center),
            ..RepairSettings::default()
        };
        let chosen = options(request, Some(project), editor);
        assert_eq!(chosen.timeout_ms, 5);
        assert_eq!(chosen.penalty, 2.0);
        assert_eq!(chosen.cost, CostMode::Range);
        let defaults = options(RepairSettings::default(), None, RepairSettings::default());
        assert_eq!(defaults, Options::default());
    }

    #[test]
    fn numbers_for_reading() {
        assert_eq!(short(0.0), "0");
        assert_eq!(short(0.010000000000005116), "0.01");
        assert_eq!(short(12345.6), "12346");
        assert_eq!(short(1.23456), "1.235");
        assert_eq!(short(1.4210854715202004e-14), "1.421e-14");
        assert_eq!(short(-2e-7), "-2e-7");
        assert_eq!(short(0.00012345), "0.0001234");
    }
}
