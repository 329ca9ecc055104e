//! Hover: what the name under the cursor is, and inside `transition` what
//! the transition function reduces to at the selected trace element.
//!
//! Parameters show their declaration, docs, value, bounds and repairability
//! with the reason chain; inputs, vars and `let`s their type and their value
//! at the selected moment; states the transitions into and out of them as
//! the `state == S` guards of the transition function allow. Anywhere in
//! `transition` the hover ends with the residual at the moment, the state
//! it returns and the correction there (SPEC §8).

use std::collections::BTreeSet;

use super::moment::{Moment, show_value};
use super::navigate::occurrence_at;
use crate::check::{Analysis, Symbol};
use crate::eval::Value;
use crate::machine::{Machine, Slot, StateId};
use crate::number::format_number;
use crate::repair::Options;
use crate::repairability::{Repairabilities, Repairability};
use crate::span::Span;

/// Markdown for the range it describes.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Hover {
    pub span: Span,
    pub markdown: String,
}

/// What the hover may draw on.
#[derive(Clone, Copy, Debug)]
pub struct HoverContext<'a> {
    pub source: &'a str,
    pub analysis: &'a Analysis,
    /// `None` when the machine has errors.
    pub repairability: Option<&'a Repairabilities>,
    /// The selected trace element, if any.
    pub moment: Option<&'a Moment>,
    /// Why there is no moment, shown instead of the residual.
    pub no_moment: &'a str,
    /// The repair's settings for this project: the margin of the moment's
    /// correction is measured in their cost.
    pub repair_options: Options,
}

/// The hover at byte `offset`.
pub fn hover(cx: &HoverContext<'_>, offset: usize) -> Option<Hover> {
    let machine = cx.analysis.machine.as_ref()?;
    let occurrence = occurrence_at(cx.analysis, offset);
    let in_transition =
        machine.transition_span.contains(offset) && !machine.transition_span.is_empty();
    let mut parts = Vec::new();
    let mut span = None;
    if let Some(occurrence) = occurrence {
        span = Some(occurrence.span);
        parts.push(symbol(cx, machine, occurrence.symbol));
    }
    if in_transition {
        parts.push(residual_section(cx, machine));
        span.get_or_insert_with(|| word_at(cx.source, offset));
    }
    let span = span?;
    Some(Hover {
        span,
        markdown: parts.join("\n\n---\n\n"),
    })
}

/// The word (identifier, keyword or number) around `offset`, or the
/// empty span there.
fn word_at(source: &str, offset: usize) -> Span {
    let is_word = |c: char| c.is_ascii_alphanumeric() || c == '_' || c == '.';
    let offset = offset.min(source.len());
    let (Some(before), Some(after)) = (source.get(..offset), source.get(offset..)) else {
        return Span::empty(offset);
    };
    let start = offset
        - before
            .chars()
            .rev()
            .take_while(|c| is_word(*c))
            .map(char::len_utf8)
            .sum::<usize>();
    let end = offset
        + after
            .chars()
            .take_while(|c| is_word(*c))
            .map(char::len_utf8)
            .sum::<usize>();
    Span::new(start, end)
}

fn code(text: &str) -> String {
    format!("```rsm\n{text}\n```")
}

/// The text of `span`, on one line, without a trailing `;`.
fn declaration(source: &str, span: Span) -> String {
    let text = source.get(span.range()).unwrap_or("");
    // Leading doc comments are part of some declaration spans.
    let text: Vec<&str> = text
        .lines()
        .map(str::trim)
        .filter(|l| !l.starts_with("//"))
        .collect();
    let text = text.join(" ");
    let text = text.split("//").next().unwrap_or("").trim();
    text.trim_end_matches(';').trim().to_owned()
}

fn symbol(cx: &HoverContext<'_>, machine: &Machine, symbol: Symbol) -> String {
    let moment_value = |value: Option<Value>| -> Option<String> {
        let moment = cx.moment?;
        Some(match value {
            Some(value) => format!(
                "At {} t={}: `{}`",
                moment.trace,
                moment.t,
                show_value(machine, value)
            ),
            None => format!("At {} t={}: not evaluated", moment.trace, moment.t),
        })
    };
    // The element the moment is bound to, when it binds.
    let bound = || cx.moment.and_then(|m| m.env.as_ref().ok());
    // An input's or var's declaration, docs and value at the moment.
    let slot = |out: &mut Vec<String>, keyword: &str, slot: &Slot, value: Option<Value>| {
        out.push(code(&format!("{keyword} {}: {}", slot.name, slot.ty)));
        out.extend(slot.docs.clone());
        out.extend(moment_value(value));
    };
    let mut out = Vec::new();
    match symbol {
        Symbol::Machine => {
            out.push(code(&format!("machine {}", machine.name)));
            out.extend(machine.docs.clone());
            out.push(format!(
                "{} states, {} inputs, {} vars, {} parameters",
                machine.states.len(),
                machine.inputs.len(),
                machine.vars.len(),
                machine.params.len()
            ));
        }
        Symbol::Param(id) => {
            let param = machine.param(id);
            out.push(code(
                &format!("param {}", declaration(cx.source, param.decl_span))
                    .replace("param param ", "param "),
            ));
            out.extend(param.docs.clone());
            let mut facts = format!("Value: `{}`", format_number(param.value));
            if let Some(bounds) = &param.bounds {
                facts += &format!(
                    " · bounds: [{}, {}]",
                    format_number(bounds.lo),
                    format_number(bounds.hi)
                );
            }
            out.push(facts);
            match cx.repairability.map(|r| r.get(id)) {
                Some(Repairability::Repairable) => {
                    out.push("**Repairable**: a repair may change it.".to_owned())
                }
                Some(Repairability::Unrepairable(reason)) => out.push(format!(
                    "**Not repairable**: `{}`; `{}` is transcendental, so a repair keeps it fixed.",
                    reason.describe(machine, cx.source),
                    reason.function.name()
                )),
                None => out.push("Repairability: unknown until the machine has no errors.".into()),
            }
        }
        Symbol::Input(id) => {
            let value = bound().map(|env| env.inputs[id.index()]);
            slot(&mut out, "input", &machine.inputs[id.index()], value);
        }
        Symbol::Var(id) => {
            let value = bound().map(|env| env.vars[id.index()]);
            slot(&mut out, "var", &machine.vars[id.index()], value);
        }
        Symbol::Let(id) => {
            let binding = &machine.lets[id.index()];
            out.push(code(&format!("let {}: {}", binding.name, binding.ty)));
            let value = cx
                .moment
                .and_then(|m| m.explanation.as_ref())
                .and_then(|e| e.lets.iter().find(|(l, _)| *l == id).map(|(_, v)| *v));
            out.extend(moment_value(value));
        }
        Symbol::State(id) => {
            out.push(code(&format!("state {}", machine.state(id).name)));
            let mut roles = Vec::new();
            if machine.start == id {
                roles.push("the start state");
            }
            if machine.finals.contains(&id) {
                roles.push("a final state");
            }
            if !roles.is_empty() {
                out.push(format!("This is {}.", roles.join(" and ")));
            }
            let edges = crate::graph::transitions(machine);
            let names = |ids: &BTreeSet<StateId>| -> String {
                ids.iter()
                    .map(|s| format!("`{}`", machine.state(*s).name))
                    .collect::<Vec<_>>()
                    .join(", ")
            };
            let incoming: BTreeSet<StateId> = edges
                .iter()
                .filter(|(_, to)| *to == id)
                .map(|(from, _)| *from)
                .collect();
            let outgoing: BTreeSet<StateId> = edges
                .iter()
                .filter(|(from, _)| *from == id)
                .map(|(_, to)| *to)
                .collect();
            out.push(format!(
                "Entered from: {}  \nLeaves to: {}",
                if incoming.is_empty() {
                    "no state".into()
                } else {
                    names(&incoming)
                },
                if outgoing.is_empty() {
                    "no other state".into()
                } else {
                    names(&outgoing)
                },
            ));
        }
        Symbol::Builtin(builtin) => out.push(code(&builtin.signature())),
    }
    out.join("\n\n")
}

/// The residual section: at which moment, what it returns, the residual.
fn residual_section(cx: &HoverContext<'_>, machine: &Machine) -> String {
    let Some(moment) = cx.moment else {
        return cx.no_moment.to_owned();
    };
    let margin = cx
        .repairability
        .and_then(|rep| moment.margin(machine, rep, &cx.repair_options));
    residual_markdown(machine, moment, margin)
}

/// The hover of the correction in the project file whose text holds
/// `offset` (`session` read from that text): the residual at the
/// correction's timestep, headed by what it expects and its margin; or why
/// there is none. `runnable` is the machine when it has no errors.
pub fn correction(
    session: &crate::session::Session,
    runnable: Option<(&Machine, &Repairabilities)>,
    options: &Options,
    offset: usize,
) -> Option<Hover> {
    let correction = session
        .recorded_corrections()
        .iter()
        .find(|c| c.extent.start <= offset && offset <= c.extent.end)?;
    let span = correction.extent;
    let markdown = match (runnable, session.timestep_of(correction)) {
        (None, _) => {
            "The machine has errors; fix them to see the residual of this correction.".to_owned()
        }
        (Some(_), None) => format!(
            "Trace `{}` has no tick at {} to evaluate.",
            correction.trace, correction.at
        ),
        (Some((machine, repairability)), Some(t)) => {
            match super::moment::at(
                machine,
                repairability,
                session,
                Some((&correction.trace, t)),
            ) {
                Ok(moment) => {
                    let margin = moment.margin(machine, repairability, options);
                    residual_markdown(machine, &moment, margin)
                }
                Err(_) => format!(
                    "Trace `{}` has no element at t={t} to evaluate.",
                    correction.trace
                ),
            }
        }
    };
    Some(Hover { span, markdown })
}

/// The residual at `moment` as markdown: a heading line with what the
/// machine returns and the correction (with its `margin`, when it holds),
/// then the residual as RSM. Also the hover of a correction in `srtr.toml`.
pub fn residual_markdown(machine: &Machine, moment: &Moment, margin: Option<f64>) -> String {
    let mut out = format!("**{}**", moment.summary(machine, margin));
    if let Some(error) = moment.error() {
        out += &format!("\n\nThe machine cannot be evaluated here: {error}");
        return out;
    }
    match &moment.residual {
        Some(Ok(residual)) => {
            let printed = residual.print(machine).to_string();
            out += "\n\nResidual (repairable parameters kept symbolic):\n\n";
            out += &code(printed.trim_end());
        }
        Some(Err(error)) => out += &format!("\n\nNo residual: {error}"),
        None => {}
    }
    out
}

#[cfg(test)]
mod tests {
    use expect_test::{Expect, expect};

    use super::*;
    use crate::check::analyze;
    use crate::repairability;

    const FIG3: &str = include_str!("../../../samples/fig3/attacker.rsm");

    fn moment(machine: &Machine, rep: &Repairabilities) -> Moment {
        let text = include_str!("../../../samples/fig3/traces/run1.jsonl");
        let trace = crate::trace::parse_jsonl(std::path::Path::new("run1.jsonl"), text)
            .expect("the sample parses");
        let element = trace.get(5).expect("t=5");
        let kick = machine
            .state_named("KICK")
            .map(crate::repair::Expect::State);
        Moment::new(machine, rep, "run1", element, kick)
    }

    /// The hover at the `nth` occurrence of `needle` (plus `shift` bytes).
    fn check(needle: &str, nth: usize, shift: usize, with_moment: bool, expect: Expect) {
        let analysis = analyze(FIG3);
        let machine = analysis.runnable().expect("valid");
        let rep = repairability::analyze(machine);
        let moment = moment(machine, &rep);
        let offset = FIG3.match_indices(needle).nth(nth).expect("needle").0 + shift;
        let cx = HoverContext {
            source: FIG3,
            analysis: &analysis,
            repairability: Some(&rep),
            moment: with_moment.then_some(&moment),
            no_moment: "No trace timestep selected.",
            repair_options: Options::default(),
        };
        let hover = hover(&cx, offset);
        let text = match hover {
            Some(h) => format!("{}\n{}", &FIG3[h.span.range()], h.markdown),
            None => "(none)".into(),
        };
        expect.assert_eq(&text);
    }

    #[test]
    fn a_repairable_parameter() {
        check(
            "maxDist",
            0,
            2,
            false,
            expect![[r#"
            maxDist
            ```rsm
            param maxDist = 80 in [0, 500]
            ```

            Value: `80` · bounds: [0, 500]

            **Repairable**: a repair may change it."#]],
        );
    }

    #[test]
    fn an_unrepairable_parameter_with_its_docs_and_reason() {
        check(
            "viewAng",
            0,
            0,
            false,
            expect![[r#"
            viewAng
            ```rsm
            param viewAng = pi / 6
            ```

            Value: `0.5235987755982988`

            **Not repairable**: `viewAng → maxYLoc = maxDist * sin(viewAng)`; `sin` is transcendental, so a repair keeps it fixed."#]],
        );
        check(
            "aimMargin",
            0,
            0,
            false,
            expect![[r#"
            aimMargin
            ```rsm
            param aimMargin = pi / 50
            ```

            Largest aim error at which the robot may kick.

            Value: `0.06283185307179587`

            **Repairable**: a repair may change it."#]],
        );
    }

    #[test]
    fn an_input_at_the_moment() {
        check(
            "ballLoc",
            0,
            0,
            true,
            expect![[r#"
            ballLoc
            ```rsm
            input ballLoc: vec2
            ```

            At run1 t=5: `(30, 40)`"#]],
        );
    }

    #[test]
    fn a_state_and_its_transitions() {
        check(
            "KICK",
            0,
            0,
            false,
            expect![[r#"
            KICK
            ```rsm
            state KICK
            ```

            Entered from: `GOTO`  
            Leaves to: `END`"#]],
        );
        check(
            "START",
            0,
            0,
            false,
            expect![[r#"
            START
            ```rsm
            state START
            ```

            This is the start state.

            Entered from: no state  
            Leaves to: `GOTO`"#]],
        );
    }

    #[test]
    fn inside_the_transition_the_residual() {
        check(
            "return GOTO;\n      }",
            0,
            2,
            true,
            expect![[r#"
            return
            **run1 t=5: GOTO → GOTO, expected KICK ✗**

            Residual (repairable parameters kept symbolic):

            ```rsm
            if (0.05235987755982988 < aimMargin && 50 < maxDist && 40 < maxDist * 0.49999999999999994 && 5 > 2 + kickTimeout) {
              return KICK;
            } else {
              return GOTO;
            }
            ```"#]],
        );
        check(
            "relLocY) < maxYLoc",
            0,
            0,
            true,
            expect![[r#"
            relLocY
            ```rsm
            let relLocY: num
            ```

            At run1 t=5: `-40`

            ---

            **run1 t=5: GOTO → GOTO, expected KICK ✗**

            Residual (repairable parameters kept symbolic):

            ```rsm
            if (0.05235987755982988 < aimMargin && 50 < maxDist && 40 < maxDist * 0.49999999999999994 && 5 > 2 + kickTimeout) {
              return KICK;
            } else {
              return GOTO;
            }
            ```"#]],
        );
    }

    #[test]
    fn without_a_moment_the_hover_says_why() {
        check(
            "if (state == START)",
            0,
            0,
            false,
            expect![[r#"
            if
            No trace timestep selected."#]],
        );
    }

    /// A correction that holds shows its margin, in the CLI's words; one
    /// with `expect_not` says what it rules out. With `maxDist = 70` the
    /// robot at t=5 keeps going to the ball until `maxDist` passes 80
    /// (`abs(relLocY) = 40 < maxDist * sin(pi / 6)`): a margin of 10.
    #[test]
    fn a_correction_that_holds_shows_its_margin() {
        let source = FIG3.replace("param maxDist = 80", "param maxDist = 70");
        let analysis = analyze(&source);
        let machine = analysis.runnable().expect("valid");
        let rep = repairability::analyze(machine);
        let text = include_str!("../../../samples/fig3/traces/run1.jsonl");
        let trace = crate::trace::parse_jsonl(std::path::Path::new("run1.jsonl"), text)
            .expect("the sample parses");
        let heading = |t: u64, expected: crate::repair::Expect| {
            let element = trace.get(t).expect("in the sample");
            let moment = Moment::new(machine, &rep, "run1", element, Some(expected));
            let margin = moment.margin(machine, &rep, &Options::default());
            residual_markdown(machine, &moment, margin)
                .lines()
                .next()
                .unwrap_or_default()
                .to_owned()
        };
        let state = |name| machine.state_named(name).expect("a state");
        use crate::repair::Expect::{Not, State};
        let shown = [
            heading(5, State(state("GOTO"))),
            heading(5, Not(vec![state("KICK")])),
            heading(5, Not(vec![state("GOTO"), state("END")])),
            heading(5, State(state("KICK"))),
            // START always goes to GOTO: nothing breaks it, no margin.
            heading(0, State(state("GOTO"))),
        ];
        expect![[r#"
            **run1 t=5: GOTO → GOTO, expected GOTO ✓, margin 10**
            **run1 t=5: GOTO → GOTO, expected not KICK ✓, margin 10**
            **run1 t=5: GOTO → GOTO, expected neither GOTO nor END ✗**
            **run1 t=5: GOTO → GOTO, expected KICK ✗**
            **run1 t=0: START → GOTO, expected GOTO ✓**"#]]
        .assert_eq(&shown.join("\n"));
    }
}
