//! Inlay hints at the selected trace element, like a debugger paused
//! there: the value of every `let` evaluated, the value of every `if`
//! condition evaluated, and the `return` taken.

use super::moment::{Moment, show_value};
use crate::machine::{Machine, Stmt};
use crate::span::Span;

/// A label to show at a byte offset.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct InlayHint {
    /// Where: at the end of the `let` statement (the way a debugger shows
    /// inline values), after the condition, after the `return`.
    pub offset: usize,
    pub label: String,
}

/// The hints of `moment`, in source order.
pub fn inlay_hints(machine: &Machine, moment: &Moment) -> Vec<InlayHint> {
    let Some(explanation) = &moment.explanation else {
        return Vec::new();
    };
    let mut statements = vec![None; machine.lets.len()];
    let_statements(&machine.transition, &mut statements);
    let mut out = Vec::new();
    for (id, value) in &explanation.lets {
        if let (Some(binding), Some(Some(span))) =
            (machine.lets.get(id.index()), statements.get(id.index()))
        {
            out.push(InlayHint {
                offset: span.end,
                label: format!(" {} = {}", binding.name, show_value(machine, *value)),
            });
        }
    }
    for (span, taken) in &explanation.branches {
        out.push(InlayHint {
            offset: span.end,
            label: format!(" ⇒ {taken}"),
        });
    }
    if let Some(span) = explanation.returned {
        out.push(InlayHint {
            offset: span.end,
            label: format!(" ← returned at {} t={}", moment.trace, moment.t),
        });
    } else if explanation.result.is_ok()
        && let Some(last) = machine.transition.last()
    {
        let end = match last {
            Stmt::Let { span, .. } | Stmt::If { span, .. } | Stmt::Return { span, .. } => *span,
        };
        out.push(InlayHint {
            offset: end.end,
            label: " ← no return taken: the state stays".to_owned(),
        });
    }
    out.sort_by_key(|h| h.offset);
    out
}

/// The span of each `let` statement, by id.
fn let_statements(stmts: &[Stmt], out: &mut [Option<Span>]) {
    for stmt in stmts {
        match stmt {
            Stmt::Let { id, span, .. } => {
                if let Some(slot) = out.get_mut(id.index()) {
                    *slot = Some(*span);
                }
            }
            Stmt::If {
                then, otherwise, ..
            } => {
                let_statements(then, out);
                let_statements(otherwise, out);
            }
            Stmt::Return { .. } => {}
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::check::analyze;
    use crate::repairability;

    const FIG3: &str = include_str!("../../../samples/fig3/attacker.rsm");

    #[test]
    fn the_fig3_hints_at_the_correction() {
        let analysis = analyze(FIG3);
        let machine = analysis.runnable().expect("valid");
        let rep = repairability::analyze(machine);
        let text = include_str!("../../../samples/fig3/traces/run1.jsonl");
        let trace = crate::trace::parse_jsonl(std::path::Path::new("run1.jsonl"), text)
            .expect("the sample parses");
        let moment = Moment::new(machine, &rep, "run1", trace.get(5).expect("t=5"), None);
        let mut shown = String::new();
        let mut last = 0;
        for hint in inlay_hints(machine, &moment) {
            shown.push_str(&FIG3[last..hint.offset]);
            shown.push_str(&format!("«{}»", hint.label.trim()));
            last = hint.offset;
        }
        shown.push_str(&FIG3[last..]);
        let transition = &shown[shown.find("  transition").expect("there")..];
        expect_test::expect![[r#"
              transition {
                if (state == START«⇒ false») {
                  return GOTO;
                } else if (state == GOTO«⇒ true») {
                  let relLoc = ballLoc - robotLoc;«relLoc = (30, 40)»
                  let aimErr = angle_mod(targetAng - robotAng);«aimErr = 0.0523599»
                  let robotYAxis = vec2(sin(robotAng), -cos(robotAng));«robotYAxis = (0, -1)»
                  let relLocY = dot(robotYAxis, relLoc);«relLocY = -40»
                  let maxYLoc = maxDist * sin(viewAng);«maxYLoc = 40»
                  if (aimErr < aimMargin && norm(relLoc) < maxDist &&
                      abs(relLocY) < maxYLoc && time > lastKick + kickTimeout«⇒ false») {
                    return KICK;
                  } else {
                    return GOTO;«← returned at run1 t=5»
                  }
                } else if (state == KICK && timeInKick > kickTimeout) {
                  return END;
                }
                return state;
              }
            }
        "#]]
        .assert_eq(transition);
    }
}
