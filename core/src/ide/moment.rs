//! The machine at one selected trace element: what it does there with the
//! current parameters, its residual, the correction recorded there and how
//! far that correction is from failing (its margin, SPEC §4.2).
//!
//! A [`Moment`] is computed once per selection ([`at`]) and shared by the
//! hover, the inlay hints, the code lens and the commands, so they agree.
//! When there is none, [`NoMoment`] says why, in the words every editor
//! shows.

use crate::eval::{self, Env, EvalError, Explanation, Value};
use crate::machine::{Machine, StateId};
use crate::number::format_number;
use crate::repair::{self, CorrectionInput, Expect, Options, Placement, policy};
use crate::repairability::Repairabilities;
use crate::residual::{self, Residual};
use crate::session::Session;
use crate::trace::TraceElement;

/// Why there is no moment to show.
#[derive(Clone, Debug, PartialEq)]
pub enum NoMoment {
    /// The machine does not run.
    MachineHasErrors,
    /// No `srtr.toml` names the machine.
    NoProject,
    /// The project file does not read: how many errors, and the first.
    ProjectHasErrors { count: usize, first: String },
    /// No trace can be read, or every one is empty.
    NoTrace,
    /// The selected trace has no element at `t`.
    NoElement { trace: String, t: u64 },
    /// The element cannot be read.
    Unreadable {
        trace: String,
        t: u64,
        error: String,
    },
}

impl std::fmt::Display for NoMoment {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            NoMoment::MachineHasErrors => {
                f.write_str("The machine has errors; fix them to see its residual.")
            }
            NoMoment::NoProject => write!(
                f,
                "No project names this machine: add a `{}` with `machine` and `[traces]` to see residuals.",
                crate::project::FILE_NAME
            ),
            NoMoment::ProjectHasErrors { count: 1, first } => {
                write!(f, "The project file has an error: {first}")
            }
            NoMoment::ProjectHasErrors { count, first } => {
                write!(f, "The project file has {count} errors; the first: {first}")
            }
            NoMoment::NoTrace => f.write_str("The project has no readable trace."),
            NoMoment::NoElement { trace, t } => {
                write!(f, "Trace `{trace}` has no element at t={t}.")
            }
            NoMoment::Unreadable { trace, t, error } => {
                write!(f, "Trace `{trace}` cannot be read at t={t}: {error}")
            }
        }
    }
}

/// `machine` at `selection` (trace and `t`) of `session`, or at its
/// default selection, with the correction recorded there.
pub fn at(
    machine: &Machine,
    repairability: &Repairabilities,
    session: &Session,
    selection: Option<(&str, u64)>,
) -> Result<Moment, NoMoment> {
    let (trace, t) = match selection {
        Some((trace, t)) => (trace.to_owned(), t),
        None => session
            .default_selection(machine)
            .ok_or(NoMoment::NoTrace)?,
    };
    let element = match session.element(&trace, t) {
        Ok(Some(element)) => element,
        Ok(None) => return Err(NoMoment::NoElement { trace, t }),
        Err(error) => {
            return Err(NoMoment::Unreadable {
                trace,
                t,
                error: error.to_string(),
            });
        }
    };
    let expected = expectation_at(machine, session, &trace, t);
    Ok(Moment::new(
        machine,
        repairability,
        &trace,
        &element,
        expected,
    ))
}

/// What the correction at `trace`/`t` expects: the state of `expect` (the
/// command line's over the project's), or the states `expect_not` rules
/// out; `None` without a correction there or when it names a state the
/// machine lacks (its diagnostic says so).
fn expectation_at(machine: &Machine, session: &Session, trace: &str, t: u64) -> Option<Expect> {
    if let Some(state) = session.expected_at(machine, trace, t) {
        return Some(Expect::State(state));
    }
    // `expected_at` has no answer for `expect_not`: the last correction
    // here decides, as it does for `expect`.
    let last = session
        .recorded_corrections()
        .iter()
        .rev()
        .find(|c| c.trace == trace && session.timestep_of(c) == Some(t))?;
    if last.expect_not.is_empty() {
        return None;
    }
    last.expect_not
        .iter()
        .map(|(name, _)| machine.state_named(name))
        .collect::<Option<Vec<StateId>>>()
        .map(Expect::Not)
}

/// The longest a hover or lens waits for a margin: the repair that measures
/// it is a single correction, which the threshold solver answers in
/// microseconds; past this the margin is left out.
const MARGIN_BUDGET_MS: u64 = 200;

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
    /// What a correction at this element expects, if there is one.
    pub expected: Option<Expect>,
}

impl Moment {
    /// Evaluates `machine` at `element` of trace `trace`.
    pub fn new(
        machine: &Machine,
        repairability: &Repairabilities,
        trace: &str,
        element: &TraceElement,
        expected: Option<Expect>,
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
        let expected = self.expected.as_ref()?;
        Some(self.next().is_some_and(|state| expected.accepts(state)))
    }

    /// How far the current values are from breaking the correction here,
    /// in the cost's units (SPEC §4.2): what `srtr repair` reports as its
    /// margin at these values. `None` without a correction, while it is
    /// violated, when no change of the repairable parameters breaks it
    /// (the CLI shows nothing then either), or when its atoms do not each
    /// bound one parameter.
    ///
    /// It runs the repair of this one correction at the least change
    /// (`placement = "edge"`): the correction holds, so nothing moves and
    /// the repair measures the margin at the current values, with the
    /// project's cost (`options`).
    pub fn margin(
        &self,
        machine: &Machine,
        repairability: &Repairabilities,
        options: &Options,
    ) -> Option<f64> {
        if self.holds() != Some(true) {
            return None;
        }
        let input = CorrectionInput {
            trace: self.trace.clone(),
            t: self.t,
            env: self.env.as_ref().ok()?.clone(),
            expected: self.expected.clone()?,
        };
        let options = Options {
            placement: Placement::Edge,
            timeout_ms: options.timeout_ms.min(MARGIN_BUDGET_MS),
            ..*options
        };
        let outcome = repair::repair(machine, repairability, &[input], &options).ok()?;
        let correction = outcome.corrections.first()?;
        correction
            .satisfied
            .then_some(correction.margin?)
            .filter(|m| m.is_finite())
    }

    /// One line for a code lens or a status bar:
    /// `run1 t=5: GOTO → GOTO, expected KICK ✗`, with the correction's
    /// margin when it holds and one is given
    /// (`run1 t=2: START → GOTO, expected GOTO ✓, margin 15`), in the words
    /// of `srtr repair`.
    pub fn summary(&self, machine: &Machine, margin: Option<f64>) -> String {
        let next = match (self.next(), self.error()) {
            (Some(state), _) => machine.state(state).name.clone(),
            (None, Some(error)) => format!("error ({error})"),
            (None, None) => "?".to_owned(),
        };
        let mut out = format!("{} t={}: {} → {}", self.trace, self.t, self.recorded, next);
        if let Some(expected) = &self.expected {
            let mark = if self.holds() == Some(true) {
                "✓"
            } else {
                "✗"
            };
            out += &format!(
                ", expected {} {mark}",
                policy::expectation(machine, expected)
            );
            if let (Some(true), Some(margin)) = (self.holds(), margin) {
                out += &format!(", margin {}", policy::short(margin));
            }
        }
        out
    }
}

/// What one correction of the project file does now: the line its code
/// lens shows.
#[derive(Clone, Debug, PartialEq)]
pub struct CorrectionLine {
    /// Where the correction is in the project file.
    pub span: crate::span::Span,
    pub trace: String,
    /// The timestep it is at.
    pub t: u64,
    /// "run1 t=5: GOTO → GOTO, expected KICK ✗", with the margin when the
    /// correction is the `selected` one and holds.
    pub title: String,
    pub selected: bool,
}

/// A [`CorrectionLine`] for each correction of `session` whose timestep
/// exists (a `time` that names no tick has none: its diagnostic says why);
/// `runnable` is the machine when it has no errors, `selected` the selected
/// timestep. Only the selected one's margin is computed: each costs a small
/// repair.
pub fn correction_lines(
    session: &Session,
    runnable: Option<(&Machine, &Repairabilities)>,
    options: &crate::repair::Options,
    selected: Option<(&str, u64)>,
) -> Vec<CorrectionLine> {
    session
        .recorded_corrections()
        .iter()
        .filter_map(|c| Some((c, session.timestep_of(c)?)))
        .map(|(c, t)| {
            let is_selected = selected == Some((c.trace.as_str(), t));
            let title = match runnable {
                Some((machine, repairability)) => {
                    match at(machine, repairability, session, Some((&c.trace, t))) {
                        Ok(moment) => {
                            let margin = is_selected
                                .then(|| moment.margin(machine, repairability, options))
                                .flatten();
                            moment.summary(machine, margin)
                        }
                        Err(_) => format!("{} t={t}: no such element", c.trace),
                    }
                }
                None => format!("{} t={t}: the machine has errors", c.trace),
            };
            CorrectionLine {
                span: c.span,
                trace: c.trace.clone(),
                t,
                title,
                selected: is_selected,
            }
        })
        .collect()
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
        let kick = machine.state_named("KICK").map(Expect::State);
        let moment = Moment::new(machine, &rep, "run1", &element(), kick);
        assert_eq!(
            moment.summary(machine, None),
            "run1 t=5: GOTO → GOTO, expected KICK ✗"
        );
        assert_eq!(moment.holds(), Some(false));
        assert_eq!(moment.margin(machine, &rep, &Options::default()), None);
        let explanation = moment.explanation.as_ref().expect("evaluates");
        assert_eq!(explanation.lets.len(), 5);
        assert!(matches!(moment.residual, Some(Ok(_))));
    }

    /// The project's session picks the first correction by default, and a
    /// missing element says which.
    #[test]
    fn a_moment_at_a_selection_of_the_sample_project() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../samples/fig3");
        let opened = crate::session::open(&dir).expect("opens");
        let machine = opened.machine().expect("runs");
        let rep = repairability::analyze(machine);
        let session = &opened.session;
        let moment = at(machine, &rep, session, None).expect("the first correction");
        assert_eq!((moment.trace.as_str(), moment.t), ("run1", 5));
        assert_eq!(
            moment.expected,
            machine.state_named("KICK").map(Expect::State)
        );
        let moment = at(machine, &rep, session, Some(("run1", 2))).expect("t=2");
        assert_eq!((moment.t, moment.expected), (2, None));
        let missing = at(machine, &rep, session, Some(("run1", 99))).expect_err("no t=99");
        assert_eq!(missing.to_string(), "Trace `run1` has no element at t=99.");
        let bare = crate::session::Session::bare();
        assert_eq!(
            at(machine, &rep, &bare, None).expect_err("no trace"),
            NoMoment::NoTrace
        );
        assert_eq!(
            NoMoment::ProjectHasErrors {
                count: 2,
                first: "unknown key `x`".into()
            }
            .to_string(),
            "The project file has 2 errors; the first: unknown key `x`"
        );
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
