use expect_test::{Expect, expect};

use super::*;
use crate::eval;
use crate::repairability;
use crate::trace::TraceElement;

const FIG3: &str = include_str!("../../../samples/fig3/attacker.rsm");

fn machine(text: &str) -> Machine {
    let analysis = crate::analyze(text);
    assert!(
        !analysis.has_errors(),
        "test machine has errors: {:?}",
        analysis.diagnostics
    );
    analysis.machine.expect("a machine")
}

fn element(json: &str) -> TraceElement {
    serde_json::from_str(json).expect("test element parses")
}

fn residual_text(text: &str, json: &str) -> String {
    let m = machine(text);
    let rep = repairability::analyze(&m);
    let env = eval::bind(&m, &element(json)).expect("element binds");
    match residual(&m, &m.param_values(), &|id| rep.is_repairable(id), &env) {
        Ok(r) => r.print(&m).to_string(),
        Err(error) => format!("error: {error}"),
    }
}

fn check(text: &str, json: &str, expected: Expect) {
    expected.assert_eq(&residual_text(text, json));
}

const TAU5: &str = r#"{"t": 5, "state": "GOTO", "inputs": {"ballLoc": [30, 40], "robotLoc": [0, 0], "robotAng": 0, "targetAng": 0.05235987755982988, "time": 5}, "vars": {"lastKick": 2, "timeInKick": 0}}"#;

#[test]
fn the_papers_tau5_reproduces_figure_3c() {
    // Figure 3c up to constants: sin(pi / 6) is 0.49999999999999994 in f64.
    check(
        FIG3,
        TAU5,
        expect![[r#"
            if (0.05235987755982988 < aimMargin && 50 < maxDist && 40 < maxDist * 0.49999999999999994 && 5 > 2 + kickTimeout) {
              return KICK;
            } else {
              return GOTO;
            }
        "#]],
    );
}

#[test]
fn known_states_leave_a_plain_return() {
    let start = TAU5.replace("\"GOTO\"", "\"START\"");
    check(
        FIG3,
        &start,
        expect![[r#"
        return GOTO;
    "#]],
    );
    let end = TAU5.replace("\"GOTO\"", "\"END\"");
    check(
        FIG3,
        &end,
        expect![[r#"
        return END;
    "#]],
    );
}

#[test]
fn the_kick_state_keeps_its_timeout_condition() {
    let kick = TAU5
        .replace("\"GOTO\"", "\"KICK\"")
        .replace("\"timeInKick\": 0", "\"timeInKick\": 3");
    check(
        FIG3,
        &kick,
        expect![[r#"
        if (3 > kickTimeout) {
          return END;
        }
        return KICK;
    "#]],
    );
}

#[test]
fn the_residual_agrees_with_the_evaluator_at_the_current_parameters() {
    let m = machine(FIG3);
    let rep = repairability::analyze(&m);
    for (state, ball) in [
        ("GOTO", "[30, 40]"),
        ("GOTO", "[10, 1]"),
        ("KICK", "[1, 1]"),
    ] {
        let json = TAU5
            .replace("\"GOTO\"", &format!("\"{state}\""))
            .replace("[30, 40]", ball);
        let env = eval::bind(&m, &element(&json)).expect("binds");
        let r =
            residual(&m, &m.param_values(), &|id| rep.is_repairable(id), &env).expect("residual");
        let expected = eval::next_state(&m, &m.param_values(), &env).expect("evaluates");
        assert_eq!(
            evaluate(&r, &m.param_values()),
            Some(expected),
            "{state} {ball}"
        );
    }
}

/// Evaluates a residual concretely (tests only): the residual's own
/// semantics, to compare with the evaluator's.
fn evaluate(residual: &Residual, params: &[f64]) -> Option<StateId> {
    fn sym(s: &Sym, params: &[f64]) -> Option<Value> {
        Some(match s {
            Sym::Num(x) => Value::Num(*x),
            Sym::Bool(b) => Value::Bool(*b),
            Sym::Param(id) => Value::Num(params[id.index()]),
            Sym::Neg(a) => match sym(a, params)? {
                Value::Num(x) => Value::Num(-x),
                _ => return None,
            },
            Sym::Not(a) => match sym(a, params)? {
                Value::Bool(b) => Value::Bool(!b),
                _ => return None,
            },
            Sym::Binary(BinaryOp::And, a, b) => match sym(a, params)? {
                Value::Bool(false) => Value::Bool(false),
                _ => sym(b, params)?,
            },
            Sym::Binary(BinaryOp::Or, a, b) => match sym(a, params)? {
                Value::Bool(true) => Value::Bool(true),
                _ => sym(b, params)?,
            },
            Sym::Binary(op, a, b) => {
                let (a, b) = (sym(a, params)?, sym(b, params)?);
                match (op, a, b) {
                    (
                        BinaryOp::Lt | BinaryOp::Le | BinaryOp::Gt | BinaryOp::Ge,
                        Value::Num(a),
                        Value::Num(b),
                    ) => Value::Bool(eval::compare(*op, a, b)),
                    (BinaryOp::Eq, a, b) => Value::Bool(a == b),
                    (BinaryOp::Ne, a, b) => Value::Bool(a != b),
                    _ => eval::arithmetic(*op, a, b)?.ok()?,
                }
            }
            Sym::Call(builtin, args) => {
                let args: Option<Vec<Value>> = args.iter().map(|a| sym(a, params)).collect();
                eval::apply_builtin(*builtin, &args?, Span::default()).ok()?
            }
            Sym::Fail(_) => return None,
        })
    }
    fn block(stmts: &[RStmt], params: &[f64]) -> Option<Option<StateId>> {
        for stmt in stmts {
            match stmt {
                RStmt::Return(s) => return Some(Some(*s)),
                RStmt::Fail(_) => return None,
                RStmt::If {
                    condition,
                    then,
                    otherwise,
                } => {
                    let branch = match sym(condition, params)? {
                        Value::Bool(true) => then,
                        Value::Bool(false) => otherwise,
                        _ => return None,
                    };
                    if let Some(s) = block(branch, params)? {
                        return Some(Some(s));
                    }
                }
            }
        }
        Some(None)
    }
    block(&residual.body, params)?
}

#[test]
fn short_circuits_keep_errors_behind_symbolic_guards() {
    let text = "machine M { states A, B; input d: num; param p = 1;
        transition {
          if (p > 0 && 10 / d > 1) { return B; }
          return A;
        } }";
    check(
        text,
        r#"{"t":0,"state":"A","inputs":{"d":0}}"#,
        expect![[r#"
        if (p > 0 && error("division by zero")) {
          return B;
        }
        return A;
    "#]],
    );
    // A known false left operand never evaluates the right one.
    let text = "machine M { states A, B; input d: num; param p = 1;
        transition {
          if (d != 0 && 10 / d > p) { return B; }
          return A;
        } }";
    check(
        text,
        r#"{"t":0,"state":"A","inputs":{"d":0}}"#,
        expect![[r#"
        return A;
    "#]],
    );
    check(
        text,
        r#"{"t":0,"state":"A","inputs":{"d":4}}"#,
        expect![[r#"
        if (2.5 > p) {
          return B;
        }
        return A;
    "#]],
    );
}

#[test]
fn unguarded_errors_fail_the_residual() {
    let text = "machine M { states A, B; input d: num; param p = 1;
        transition {
          let r = 1 / d;
          if (r > p) { return B; }
          return A;
        } }";
    check(
        text,
        r#"{"t":0,"state":"A","inputs":{"d":0}}"#,
        expect![[r#"error: division by zero"#]],
    );
}

#[test]
fn vectors_lets_and_piecewise_functions_stay_symbolic() {
    let text = "machine M { states A, B, C; input v: vec2; input x: num; param k = 2; param m = 1;
        transition {
          let w = k * v + vec2(m, 0);
          let ok = abs(w.x - x) < max(m, 0.5);
          if (ok || dot(w, v) >= 3) {
            if (!(x > k)) { return B; } else if (x == m) { return C; }
          }
          return A;
        } }";
    check(
        text,
        r#"{"t":0,"state":"A","inputs":{"v":[1, -2],"x":3}}"#,
        expect![[r#"
        if (abs(k + m - 3) < max(m, 0.5) || k + m + -2 * k * -2 >= 3) {
          if (!(3 > k)) {
            return B;
          } else if (3 == m) {
            return C;
          }
        }
        return A;
    "#]],
    );
}
