//! The machine at one selected trace element: what it does there with the
//! current parameters, its residual, and the correction recorded there.
//!
//! A [`Moment`] is computed once per selection and shared by the hover, the
//! inlay hints and the code lens, so they agree. It is plain data; the
//! caller reads the element (see [`crate::session::Session::element`]).

use crate::eval::{self, Env, EvalError, Explanation, Value};
use crate::machine::{Machine, StateId};
use crate::number::format_number;
use crate::repairability::Repairabilities;
use crate::residual::{self, Residual};
use crate::trace::TraceElement;

/// The machine evaluated at one trace element.
#[derive(Clone, Debug)]
pub struct Moment {
    pub trace: String,
    pub t: u64,
    /// The state the element records.
    pub recorded: String,
    /// The element bound to the machine, or why it cannot be.
    pub env: Result<Env, EvalError>,
    /// Each step of the evaluation with the current parameters.
    pub explanation: Option<Explanation>,
    /// The residual with the repairable parameters symbolic.
    pub residual: Option<Result<Residual, EvalError>>,
    /// The state a correction at this element expects, if there is one.
    pub expected: Option<StateId>,
}

impl Moment {
    /// Evaluates `machine` at `element` of trace `trace`.
    pub fn new(
        machine: &Machine,
        repairability: &Repairabilities,
        trace: &str,
        element: &TraceElement,
        expected: Option<StateId>,
    ) -> Moment {
        let env = eval::bind(machine, element);
        let params = machine.param_values();
        let (explanation, residual) = match &env {
            Ok(env) => (
                Some(eval::explain(machine, &params, env)),
                Some(residual::residual(
                    machine,
                    &params,
                    &|id| repairability.is_repairable(id),
                    env,
                )),
            ),
            Err(_) => (None, None),
        };
        Moment {
            trace: trace.to_owned(),
            t: element.t,
            recorded: element.state.clone(),
            env,
            explanation,
            residual,
            expected,
        }
    }

    /// The state the machine goes to, if the evaluation succeeds.
    pub fn next(&self) -> Option<StateId> {
        match &self.explanation {
            Some(Explanation {
                result: Ok(state), ..
            }) => Some(*state),
            _ => None,
        }
    }

    /// The error that stops the evaluation, if any.
    pub fn error(&self) -> Option<&EvalError> {
        match (&self.env, &self.explanation) {
            (Err(error), _) => Some(error),
            (
                _,
                Some(Explanation {
                    result: Err(error), ..
                }),
            ) => Some(error),
            _ => None,
        }
    }

    /// Whether the correction here holds: `None` without one.
    pub fn holds(&self) -> Option<bool> {
        let expected = self.expected?;
        Some(self.next() == Some(expected))
    }

    /// One line for a code lens or a status bar:
    /// `run1 t=5: GOTO → GOTO, expected KICK ✗`.
    pub fn summary(&self, machine: &Machine) -> String {
        let next = match (self.next(), self.error()) {
            (Some(state), _) => machine.state(state).name.clone(),
            (None, Some(error)) => format!("error ({error})"),
            (None, None) => "?".to_owned(),
        };
        let mut out = format!("{} t={}: {} → {}", self.trace, self.t, self.recorded, next);
        if let Some(expected) = self.expected {
            let mark = if self.holds() == Some(true) {
                "✓"
            } else {
                "✗"
            };
            out += &format!(", expected {} {mark}", machine.state(expected).name);
        }
        out
    }
}

/// A value as the editor shows it: `3.5`, `true`, `(1, -2)`, `KICK`.
pub fn show_value(machine: &Machine, value: Value) -> String {
    match value {
        Value::Num(x) => show_number(x),
        Value::Bool(b) => b.to_string(),
        Value::Vec2(v) => format!("({}, {})", show_number(v.x), show_number(v.y)),
        Value::State(id) => machine
            .states
            .get(id.index())
            .map_or_else(|| "?".to_owned(), |s| s.name.clone()),
    }
}

/// A number to 6 significant digits, as a debugger shows it; exact
/// integers and short decimals as written.
fn show_number(x: f64) -> String {
    let exact = format_number(x);
    if exact.len() <= 8 {
        return exact;
    }
    let rounded: f64 = format!("{x:.5e}").parse().unwrap_or(x);
    format_number(rounded)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::check::analyze;
    use crate::repairability;

    const FIG3: &str = include_str!("../../../samples/fig3/attacker.rsm");

    fn element() -> TraceElement {
        let text = include_str!("../../../samples/fig3/traces/run1.jsonl");
        let trace = crate::trace::parse_jsonl(std::path::Path::new("run1.jsonl"), text)
            .expect("the sample parses");
        trace.get(5).expect("t=5 is in the sample").clone()
    }

    #[test]
    fn the_fig3_correction_moment() {
        let analysis = analyze(FIG3);
        let machine = analysis.runnable().expect("the sample is valid");
        let rep = repairability::analyze(machine);
        let kick = machine.state_named("KICK");
        let moment = Moment::new(machine, &rep, "run1", &element(), kick);
        assert_eq!(
            moment.summary(machine),
            "run1 t=5: GOTO → GOTO, expected KICK ✗"
        );
        assert_eq!(moment.holds(), Some(false));
        let explanation = moment.explanation.as_ref().expect("evaluates");
        assert_eq!(explanation.lets.len(), 5);
        assert!(matches!(moment.residual, Some(Ok(_))));
    }

    #[test]
    fn values_read_like_a_debugger() {
        let analysis = analyze(FIG3);
        let machine = analysis.runnable().expect("valid");
        assert_eq!(show_value(machine, Value::Num(80.0)), "80");
        assert_eq!(show_value(machine, Value::Num(0.1 + 0.2)), "0.3");
        assert_eq!(
            show_value(machine, Value::Num(std::f64::consts::PI)),
            "3.14159"
        );
        assert_eq!(show_value(machine, Value::Num(-1.5e-9)), "-1.5e-9");
        assert_eq!(show_value(machine, Value::Bool(true)), "true");
        assert_eq!(
            show_value(machine, Value::Vec2(nalgebra::Vector2::new(1.0, -2.25))),
            "(1, -2.25)"
        );
        assert_eq!(show_value(machine, Value::State(StateId(2))), "KICK");
    }
}
