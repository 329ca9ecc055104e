//! The project's side of the check gate (SPEC §7): its problems and its
//! corrections evaluated with the current parameters, each a diagnostic at
//! its place in `srtr.toml`.

use std::path::Path;

use super::{ElementProblem, Session};
use crate::diagnostic::{Code, Diagnostic};
use crate::eval;
use crate::machine::Machine;
use crate::project::{At, Correction, ProjectError, Timestep};
use crate::repair::Expect;
use crate::span::Span;
use crate::trace::Initial;
use crate::{repairability, residual};

impl Session {
    /// The project's problems and violated corrections against `machine`
    /// (SPEC §7), every one at its place in `srtr.toml`, sorted; and the
    /// number of corrections evaluated. Without a runnable machine only
    /// the traces are checked.
    pub fn diagnostics(&self, machine: Option<&Machine>) -> (Vec<Diagnostic>, usize) {
        let Some(project) = &self.project else {
            return (Vec::new(), 0);
        };
        let mut diagnostics = Vec::new();
        let directory = project.path.parent().unwrap_or(Path::new(""));
        for (open, reference) in self.traces.iter().zip(&project.traces) {
            if let Err(error) = &open.file {
                if let Some(span) = open.error_span {
                    // The mapping does not fit the recording: said there.
                    diagnostics.push(invalid(
                        span,
                        format!("trace `{}`: {}", reference.name, error.message),
                    ));
                    continue;
                }
                // Paths as the project file writes them.
                let mut error = error.clone();
                if let Ok(relative) = error.path.strip_prefix(directory) {
                    error.path = relative.to_path_buf();
                }
                diagnostics.push(invalid(
                    reference.span,
                    format!("cannot read trace `{}`: {error}", reference.name),
                ));
            }
        }
        let Some(machine) = machine else {
            return (diagnostics, 0);
        };
        diagnostics.extend(self.mapping_diagnostics(machine));
        let readable = |name: &str| self.traces.iter().any(|t| t.name == name && t.file.is_ok());
        // A correction of a trace that could not be read is not blamed for it.
        let unreadable: Vec<Span> = project
            .corrections
            .iter()
            .filter(|c| !readable(&c.trace) && self.traces.iter().any(|t| t.name == c.trace))
            .map(|c| c.trace_span)
            .collect();
        for error in self.check_corrections(machine) {
            let span = error.span.unwrap_or_default();
            if !unreadable.contains(&span) {
                diagnostics.push(invalid(span, error.message));
            }
        }
        let broken: Vec<Span> = diagnostics.iter().map(|d| d.span).collect();
        let params = machine.param_values();
        // For a violated correction only: whether a repair could satisfy it.
        let mut repairability = None;
        let mut evaluated = 0;
        for correction in &project.corrections {
            let spans = [
                correction.trace_span,
                correction.t_span,
                correction.expect_span,
            ];
            // The spans of a correction of the corrections file are all the
            // `corrections` value: its own problems stopped it below.
            let from_file = correction.line.is_some();
            if !readable(&correction.trace)
                || (!from_file && spans.iter().any(|s| broken.contains(s)))
            {
                continue;
            }
            let Some(expected) = expectation(machine, correction) else {
                continue;
            };
            let Some(t) = self.timestep_of(correction) else {
                continue;
            };
            let at = match correction.at {
                At::Timestep(_) => format!("{} t={t}", correction.trace),
                At::Time(seconds) => format!("{} time={seconds} (t={t})", correction.trace),
            } + &correction.origin_suffix(project);
            let env = self.env(machine, &correction.trace, t);
            let result = match &env {
                Ok(env) => eval::next_state(machine, &params, env).map_err(ElementProblem::Eval),
                Err(problem) => Err(problem.clone()),
            };
            evaluated += 1;
            match result {
                Ok(actual) if expected.accepts(actual) => {}
                Ok(actual) => {
                    let mut d = Diagnostic::error(
                        Code::ViolatedCorrection,
                        correction.expect_span,
                        match &expected {
                            Expect::State(_) => format!(
                                "correction violated: at {at} the machine returns `{}`, not `{}`",
                                machine.state(actual).name,
                                correction.expect
                            ),
                            Expect::Not(_) => format!(
                                "correction violated: at {at} the machine returns `{}`, which the correction rules out ({})",
                                machine.state(actual).name,
                                crate::repair::policy::expectation(machine, &expected)
                            ),
                        },
                    )
                    .with_span_label(format!(
                        "expected here; the machine returns `{}`",
                        machine.state(actual).name
                    ))
                    .with_label(correction.span, "this correction");
                    if let Some(note) = &correction.note {
                        d = d.with_note(format!("the correction says: {note}"));
                    }
                    let repairability =
                        repairability.get_or_insert_with(|| repairability::analyze(machine));
                    let can_return = env.as_ref().ok().and_then(|env| {
                        let symbolic = |id| repairability.is_repairable(id);
                        let residual = residual::residual(machine, &params, &symbolic, env).ok()?;
                        Some(residual.returnable_states())
                    });
                    diagnostics.push(d.with_note(match can_return {
                        Some(can_return) if !can_return.iter().any(|s| expected.accepts(*s)) => {
                            let states: Vec<String> = can_return
                                .iter()
                                .map(|&s| format!("`{}`", machine.state(s).name))
                                .collect();
                            format!(
                                "no values of the repairable parameters make the machine return {} here: it can return only {}",
                                match &expected {
                                    Expect::State(_) => format!("`{}`", correction.expect),
                                    Expect::Not(_) => format!(
                                        "anything but {}",
                                        correction
                                            .expect_not
                                            .iter()
                                            .map(|(n, _)| format!("`{n}`"))
                                            .collect::<Vec<_>>()
                                            .join(", ")
                                    ),
                                },
                                states.join(", ")
                            )
                        }
                        _ => "the current parameters break it; `srtr repair` looks for values that satisfy it".to_owned(),
                    }));
                }
                Err(ElementProblem::Trace(error)) => {
                    let mut error = error;
                    if let Ok(relative) = error.path.strip_prefix(directory) {
                        error.path = relative.to_path_buf();
                    }
                    diagnostics.push(
                        invalid(
                            correction.t_span,
                            format!("cannot read the element at {at}: {error}"),
                        )
                        .with_label(correction.span, "this correction"),
                    );
                }
                Err(ElementProblem::Eval(error)) => {
                    diagnostics.push(
                        Diagnostic::error(
                            Code::ViolatedCorrection,
                            correction.t_span,
                            format!("correction violated: at {at} the machine fails: {error}"),
                        )
                        .with_label(correction.span, "this correction"),
                    );
                }
            }
        }
        diagnostics.sort_by_key(|d| (d.span.start, d.span.end));
        (diagnostics, evaluated)
    }
}

/// What `correction` accepts, by `machine`'s states (`None` when it names
/// a state the machine lacks: reported by the check of the corrections).
fn expectation(machine: &Machine, correction: &Correction) -> Option<Expect> {
    if correction.expect_not.is_empty() {
        Some(Expect::State(machine.state_named(&correction.expect)?))
    } else {
        correction
            .expect_not
            .iter()
            .map(|(name, _)| machine.state_named(name))
            .collect::<Option<Vec<_>>>()
            .map(Expect::Not)
    }
}

impl Session {
    /// The project's corrections checked against `machine` and the traces
    /// (`Project::check_corrections`): each names a trace that could be
    /// opened, an element it has and a state of the machine. One element is
    /// read per correction.
    pub(super) fn check_corrections(&self, machine: &Machine) -> Vec<ProjectError> {
        let Some(project) = &self.project else {
            return Vec::new();
        };
        let loaded: Vec<&str> = self.trace_names().collect();
        project.check_corrections(machine, &loaded, &mut |name, at| {
            let mut file = self.file(name)?.ok()?;
            let t = match at {
                At::Timestep(t) => t,
                At::Time(seconds) => match file.t_at_time(seconds) {
                    Ok(t) => t,
                    Err(why) => return Some(Timestep::NoTick(format!("trace `{name}`: {why}"))),
                },
            };
            Some(match file.get(t) {
                Ok(Some(_)) => Timestep::Present,
                // An unreadable element is reported when it is evaluated.
                Err(_) => Timestep::Present,
                Ok(None) => Timestep::Missing {
                    range: file.t_range(),
                    nearest: file.nearest(t).unwrap_or_default(),
                },
            })
        })
    }
}

impl Session {
    /// A ROS 2 recording's mapping against the machine: every input and
    /// var mapped, each to values of its type (SPEC §5.1), said at its line
    /// of `srtr.toml`.
    fn mapping_diagnostics(&self, machine: &Machine) -> Vec<Diagnostic> {
        let Some(project) = &self.project else {
            return Vec::new();
        };
        let mut diagnostics = Vec::new();
        for reference in &project.traces {
            let Some(mapping) = &reference.ros else {
                continue;
            };
            if let Some(initial) = &mapping.state.initial {
                diagnostics.extend(initial_state(machine, &reference.name, initial));
            }
            let Some(Ok(file)) = self.file(&reference.name) else {
                continue;
            };
            for (section, slots, maps, var) in [
                ("inputs", &machine.inputs, &mapping.inputs, false),
                ("vars", &machine.vars, &mapping.vars, true),
            ] {
                for slot in slots {
                    let Some(map) = maps.iter().find(|m| m.name == slot.name) else {
                        diagnostics.push(invalid(
                            reference.span,
                            format!(
                                "trace `{}` maps no field to {} `{}` ({}) of the machine: \
                                 add `{} = \"/topic.field\"` to `[traces.{}.{section}]`",
                                reference.name,
                                if var { "var" } else { "input" },
                                slot.name,
                                slot.ty,
                                slot.name,
                                reference.name
                            ),
                        ));
                        continue;
                    };
                    let Some(found) = file.mapped_type(&slot.name, var) else {
                        continue;
                    };
                    if found != slot.ty.to_string() {
                        diagnostics.push(invalid(
                            map.span,
                            format!(
                                "trace `{}`: {} `{}` of the machine is a {}, but this field gives {} values{}",
                                reference.name,
                                if var { "var" } else { "input" },
                                slot.name,
                                slot.ty,
                                found,
                                match (slot.ty.to_string().as_str(), found) {
                                    ("num", "vec2") => "; name one of its numeric fields, such as `.x`",
                                    ("vec2", _) => "; a vec2 comes from a message with numeric `x` and `y`",
                                    _ => "",
                                }
                            ),
                        ));
                    }
                }
            }
        }
        diagnostics
    }
}

/// The `initial` of a trace's state names a state of the machine (by name
/// or by its index in `states`).
fn initial_state(
    machine: &Machine,
    trace: &str,
    initial: &crate::trace::SpannedText<Initial>,
) -> Option<Diagnostic> {
    let names: Vec<&str> = machine.states.iter().map(|s| s.name.as_str()).collect();
    let message = match &initial.value {
        Initial::Str(name) if names.contains(&name.as_str()) => return None,
        Initial::Str(name) => format!(
            "trace `{trace}`: the `initial` state `{name}` is not a state of the machine (its states are {}){}",
            names.join(", "),
            crate::check::similar(name, names.iter().copied())
                .map(|similar| format!("; did you mean `{similar}`?"))
                .unwrap_or_default()
        ),
        Initial::Num(index)
            if index.fract() == 0.0 && *index >= 0.0 && (*index as usize) < names.len() =>
        {
            return None;
        }
        Initial::Num(index) => format!(
            "trace `{trace}`: the `initial` state {index} is no index in `states`, which has {} states (0 to {})",
            names.len(),
            names.len().saturating_sub(1)
        ),
        // The recording says that a bool or a vec2 is not a state.
        Initial::Bool(_) | Initial::Vec2(_) => return None,
    };
    Some(invalid(initial.span, message))
}

fn invalid(span: Span, message: impl Into<String>) -> Diagnostic {
    Diagnostic::error(Code::InvalidProject, span, message)
}
