//! Evaluator tests: the paper's τ5, the semantics of every operator that can
//! surprise, and one test per run-time error.

use super::*;
use crate::trace::TraceElement;

const FIG3: &str = include_str!("../../../samples/fig3/attacker.rsm");
const TAU5: &str = r#"{"t": 5, "state": "GOTO", "inputs": {"ballLoc": [30, 40], "robotLoc": [0, 0], "robotAng": 0, "targetAng": 0.05235987755982988, "time": 5}, "vars": {"lastKick": 2, "timeInKick": 0}}"#;

fn machine(text: &str) -> Machine {
    let analysis = crate::analyze(text);
    assert!(!analysis.has_errors(), "{:#?}", analysis.diagnostics);
    analysis.machine.expect("a machine")
}

fn element(json: &str) -> TraceElement {
    serde_json::from_str(json).expect("a valid element")
}

/// A machine with one input `x: num` whose transition returns B when `cond`
/// holds and A otherwise.
fn when(cond: &str) -> Machine {
    machine(&format!(
        "machine M {{\n  states A, B;\n  input x: num;\n  input p: vec2;\n  param k = 2;\n  transition {{\n    if ({cond}) {{ return B; }}\n    return A;\n  }}\n}}\n"
    ))
}

fn run(machine: &Machine, x: f64) -> Result<&str, EvalError> {
    let element = element(&format!(
        r#"{{"t": 0, "state": "A", "inputs": {{"x": {x}, "p": [3, 4]}}}}"#
    ));
    let state = step(machine, &machine.param_values(), &element)?;
    Ok(machine.state(state).name.as_str())
}

#[test]
fn paper_tau5_stays_in_goto() {
    let machine = machine(FIG3);
    let state = step(&machine, &machine.param_values(), &element(TAU5)).expect("evaluates");
    assert_eq!(machine.state(state).name, "GOTO");
}

#[test]
fn paper_tau5_kicks_once_max_dist_is_above_80() {
    let machine = machine(FIG3);
    let mut params = machine.param_values();
    let max_dist = machine.param_named("maxDist").expect("maxDist");
    params[max_dist.index()] = 80.01;
    let state = step(&machine, &params, &element(TAU5)).expect("evaluates");
    assert_eq!(machine.state(state).name, "KICK");
}

#[test]
fn sample_trace_evaluates_everywhere() {
    let machine = machine(FIG3);
    let trace = include_str!("../../../samples/fig3/traces/run1.jsonl");
    for line in trace.lines() {
        let element = element(line);
        let next = step(&machine, &machine.param_values(), &element).expect("evaluates");
        // Every element of run1 is START or GOTO with the kick not yet allowed.
        let expected = "GOTO";
        assert_eq!(machine.state(next).name, expected, "t={}", element.t);
    }
}

#[test]
fn falling_off_the_end_stays() {
    let machine = machine(
        "machine M {\n  states A, B;\n  start B;\n  transition {\n    if (false) { return A; }\n  }\n}\n",
    );
    let element = element(r#"{"t": 0, "state": "B"}"#);
    assert_eq!(
        step(&machine, &[], &element).map(|s| machine.state(s).name.clone()),
        Ok("B".to_owned())
    );
}

#[test]
fn and_or_short_circuit() {
    // The right operands would divide by zero.
    assert_eq!(run(&when("x > 0 && 1 / x > 0"), 0.0), Ok("A"));
    assert_eq!(run(&when("x == 0 || 1 / x > 0"), 0.0), Ok("B"));
    assert!(run(&when("x == 0 && 1 / x > 0"), 0.0).is_err());
}

#[test]
fn arithmetic_and_builtins() {
    let cases = [
        ("abs(-x) == x", 3.0),
        ("min(x, k) == 2 && max(x, k) == 3", 3.0),
        ("clamp(x, 0, 1) == 1 && clamp(-x, 0, 1) == 0", 3.0),
        ("dot(p, p) == 25 && cross(p, vec2(1, 0)) == -4", 0.0),
        ("norm(p) == 5 && dist(p, vec2(0, 0)) == 5", 0.0),
        ("(2 * p - p / 2).x == 4.5 && (-p).y == -4", 0.0),
        ("sqrt(x) == 3 && exp(0) == 1 && ln(1) == 0", 9.0),
        ("atan2(1, 1) == pi / 4 && atan(1) == pi / 4", 0.0),
        ("floor(x) == 2 && ceil(x) == 3", 2.5),
        ("sin(0) == 0 && cos(0) == 1 && tan(0) == 0", 0.0),
        ("asin(1) == pi / 2 && acos(1) == 0", 0.0),
        ("!(x > 1) && x != 2", 0.0),
        ("state == A && state != B", 0.0),
    ];
    for (cond, x) in cases {
        assert_eq!(run(&when(cond), x), Ok("B"), "{cond}");
    }
}

#[test]
fn angle_mod_maps_into_minus_pi_to_pi() {
    use std::f64::consts::PI;
    assert_eq!(angle_mod(PI), PI);
    assert_eq!(angle_mod(-PI), PI);
    assert!((angle_mod(3.0 * PI / 2.0) + PI / 2.0).abs() < 1e-12);
    assert!((angle_mod(-5.0 * PI / 2.0) + PI / 2.0).abs() < 1e-12);
    assert_eq!(angle_mod(0.5), 0.5);
}

fn error_kind(cond: &str, x: f64) -> EvalErrorKind {
    run(&when(cond), x).expect_err("a run-time error").kind
}

#[test]
fn division_by_zero() {
    let machine = when("1 / x > 0");
    let error = run(&machine, 0.0).expect_err("fails");
    assert_eq!(error.kind, EvalErrorKind::DivisionByZero);
    assert_eq!(error.to_string(), "division by zero");
    assert_eq!(
        error_kind("(p / x).x > 0", 0.0),
        EvalErrorKind::DivisionByZero
    );
}

#[test]
fn domain_errors() {
    let domain = |function, argument| EvalErrorKind::Domain { function, argument };
    assert_eq!(error_kind("sqrt(x) > 0", -1.0), domain(Builtin::Sqrt, -1.0));
    assert_eq!(error_kind("ln(x) > 0", 0.0), domain(Builtin::Ln, 0.0));
    assert_eq!(error_kind("asin(x) > 0", 2.0), domain(Builtin::Asin, 2.0));
    assert_eq!(error_kind("acos(x) > 0", -2.0), domain(Builtin::Acos, -2.0));
    assert_eq!(
        error_kind("clamp(0, x, 0) > 0", 1.0),
        domain(Builtin::Clamp, 1.0)
    );
}

#[test]
fn not_a_number() {
    assert_eq!(
        error_kind("exp(x) - exp(x) > 0", 1000.0),
        EvalErrorKind::NotANumber
    );
}

#[test]
fn error_spans_point_at_the_failing_expression() {
    let text = "machine M {\n  states A;\n  input x: num;\n  transition {\n    if (sqrt(x) > 1) { return A; }\n  }\n}\n";
    let machine = machine(text);
    let error = step(
        &machine,
        &[],
        &element(r#"{"t": 0, "state": "A", "inputs": {"x": -4}}"#),
    )
    .expect_err("fails");
    assert_eq!(&text[error.span.range()], "sqrt(x)");
    assert_eq!(error.to_string(), "`sqrt` is undefined for -4");
}

#[test]
fn missing_input_or_var() {
    let machine = machine(FIG3);
    let without =
        |json: &str| step(&machine, &machine.param_values(), &element(json)).expect_err("fails");
    let error = without(
        r#"{"t": 5, "state": "GOTO", "inputs": {"robotLoc": [0, 0], "robotAng": 0, "targetAng": 0, "time": 5}, "vars": {"lastKick": 2, "timeInKick": 0}}"#,
    );
    assert_eq!(
        error.kind,
        EvalErrorKind::MissingValue {
            slot: SlotKind::Input,
            name: "ballLoc".into()
        }
    );
    assert_eq!(&FIG3[error.span.range()], "ballLoc");
    assert_eq!(
        error.to_string(),
        "the trace element has no input `ballLoc`"
    );
    let error = without(
        r#"{"t": 5, "state": "GOTO", "inputs": {"ballLoc": [30, 40], "robotLoc": [0, 0], "robotAng": 0, "targetAng": 0, "time": 5}, "vars": {"lastKick": 2}}"#,
    );
    assert_eq!(
        error.kind,
        EvalErrorKind::MissingValue {
            slot: SlotKind::Var,
            name: "timeInKick".into()
        }
    );
}

#[test]
fn ill_typed_input() {
    let machine = machine(FIG3);
    let error = step(
        &machine,
        &machine.param_values(),
        &element(r#"{"t": 5, "state": "GOTO", "inputs": {"ballLoc": 30, "robotLoc": [0, 0], "robotAng": 0, "targetAng": 0, "time": 5}, "vars": {"lastKick": 2, "timeInKick": 0}}"#),
    )
    .expect_err("fails");
    assert_eq!(
        error.kind,
        EvalErrorKind::IllTyped {
            slot: SlotKind::Input,
            name: "ballLoc".into(),
            expected: Type::Vec2,
            found: "a number"
        }
    );
    assert_eq!(
        error.to_string(),
        "input `ballLoc` should be a `vec2`, but the trace element has a number"
    );
    let error = step(
        &machine,
        &machine.param_values(),
        &element(r#"{"t": 5, "state": "GOTO", "inputs": {"ballLoc": [1, 2, 3], "robotLoc": [0, 0], "robotAng": "0", "targetAng": 0, "time": 5}, "vars": {"lastKick": 2, "timeInKick": 0}}"#),
    )
    .expect_err("fails");
    assert!(matches!(
        error.kind,
        EvalErrorKind::IllTyped {
            found: "an array that is not two numbers",
            ..
        }
    ));
}

#[test]
fn unknown_state_in_element() {
    let machine = machine(FIG3);
    let error = step(
        &machine,
        &machine.param_values(),
        &element(r#"{"t": 0, "state": "DANCE"}"#),
    )
    .expect_err("fails");
    assert_eq!(
        error.kind,
        EvalErrorKind::UnknownState {
            name: "DANCE".into()
        }
    );
}

#[test]
fn wrong_param_count() {
    let machine = machine(FIG3);
    let error = step(&machine, &[1.0], &element(TAU5)).expect_err("fails");
    assert_eq!(
        error.kind,
        EvalErrorKind::WrongParamCount {
            expected: 4,
            found: 1
        }
    );
}

#[test]
fn machines_with_errors_do_not_run() {
    let analysis = crate::analyze(
        "machine M {\n  states A;\n  transition { if (nope > 1) { return A; } }\n}\n",
    );
    let machine = analysis.machine.expect("a machine, with errors");
    let error = step(&machine, &[], &element(r#"{"t": 0, "state": "A"}"#)).expect_err("fails");
    assert_eq!(error.kind, EvalErrorKind::NotRunnable);
}

#[test]
fn the_decoder_reads_what_bind_reads_and_declines_the_rest() {
    let machine = machine(
        "machine M {\n  states A, B;\n  input x: num;\n  input p: vec2;\n  var on: bool;\n  param k = 2;\n  transition { return A; }\n}\n",
    );
    let mut decoder = Decoder::new(&machine);
    let elements = [
        // Clean: integers as numbers, keys in any order, extra keys, a stamp.
        r#"{"t": 3, "state": "B", "inputs": {"x": 1, "p": [3, -4.5]}, "vars": {"on": true}}"#,
        r#"{"vars": {"on": false, "extra": {"a": [1]}}, "stamp": 2.5, "inputs": {"p": [0, 0], "x": -7e-3, "y": "z"}, "state": "A", "t": 18446744073709551615, "other": null}"#,
        // A key given twice inside `inputs` keeps the last value, as parsed.
        r#"{"t": 1, "state": "A", "inputs": {"x": 1, "x": 2, "p": [0, 0]}, "vars": {"on": true}}"#,
        // Declined: bind fails on each.
        r#"{"t": 1, "state": "A", "inputs": {"p": [0, 0]}, "vars": {"on": true}}"#,
        r#"{"t": 1, "state": "A", "inputs": {"x": true, "p": [0, 0]}, "vars": {"on": true}}"#,
        r#"{"t": 1, "state": "A", "inputs": {"x": 1, "p": [0, 0, 1]}, "vars": {"on": true}}"#,
        r#"{"t": 1, "state": "C", "inputs": {"x": 1, "p": [0, 0]}, "vars": {"on": true}}"#,
        r#"{"t": 1, "state": "A", "inputs": {"x": 1, "p": [0, 0]}, "vars": {"on": 1}}"#,
        r#"{"t": 1, "state": "A", "inputs": {"x": 1, "p": [0, 0]}}"#,
        // Declined, and read the slow way: an escaped name, which binds.
        r#"{"t": 1, "state": "\u0041", "inputs": {"x": 1, "p": [0, 0]}, "vars": {"on": true}}"#,
    ];
    for json in elements {
        let bound = bind(&machine, &element(json));
        let mut env = decoder.env();
        match decoder.decode(json.as_bytes(), &mut env) {
            Some(t) => {
                assert_eq!(t, element(json).t, "{json}");
                assert_eq!(Ok(env), bound, "{json}");
            }
            None => assert!(bound.is_err() || json.contains("\\u"), "{json}"),
        }
    }
    // Not elements at all, or not only one.
    for json in [
        r#"{"t": 1, "t": 2, "state": "A", "inputs": {"x": 1, "p": [0, 0]}, "vars": {"on": true}}"#,
        r#"{"t": -1, "state": "A", "inputs": {"x": 1, "p": [0, 0]}, "vars": {"on": true}}"#,
        r#"{"t": 1, "state": "A", "inputs": {"x": 1, "p": [0, 0]}, "vars": {"on": true}} {}"#,
        r#"{"t": 1, "state": "A", "inputs": {"x": 1, "p": [0, 0]}, "vars": {"on": true}"#,
        r#"{"t": 1, "state": "A", "inputs": {"x": 1, "p": [0, 0]}, "vars": {"on": true}, "stamp": "x"}"#,
        "[]",
        "",
    ] {
        let mut env = decoder.env();
        assert_eq!(decoder.decode(json.as_bytes(), &mut env), None, "{json}");
        assert!(
            serde_json::from_str::<TraceElement>(json).is_err(),
            "{json}"
        );
    }
}

#[test]
fn a_comparison_gives_what_two_evaluations_give() {
    // `a` reads no parameter and is taken from the first evaluation; `b`
    // reads `k` and `c` reads `b`, so both are evaluated again; `d` divides
    // by `k`, which fails with the new values only.
    let machine = machine(
        "machine M {\n  states A, B, C;\n  input x: num;\n  param k = 2;\n  param j = 1;\n  transition {\n    let a = x * 2;\n    if (x > 5) { return C; }\n    let b = a + k;\n    let c = b * j;\n    let d = x / k;\n    if (c > 4 && d < 100) { return B; }\n    return A;\n  }\n}\n",
    );
    for (old, new) in [
        ([2.0, 1.0], [2.0, 1.0]),
        ([2.0, 1.0], [0.5, 1.0]),
        ([2.0, 1.0], [2.0, 3.0]),
        ([2.0, 1.0], [0.0, 1.0]),
    ] {
        let mut comparison = Comparison::new(&machine, &old, &new);
        for x in [-3.0, 0.0, 0.5, 1.0, 1.5, 2.0, 6.0, 300.0] {
            let env = bind(&machine, &element_with_x(x)).expect("binds");
            assert_eq!(
                comparison.next_states(&env),
                (
                    next_state(&machine, &old, &env),
                    next_state(&machine, &new, &env)
                ),
                "x = {x}, {old:?} to {new:?}"
            );
        }
    }
    // With the wrong number of values, both say so.
    let mut comparison = Comparison::new(&machine, &[2.0], &[2.0, 1.0]);
    let env = bind(&machine, &element_with_x(1.0)).expect("binds");
    let (before, after) = comparison.next_states(&env);
    assert!(matches!(
        before.map_err(|e| e.kind),
        Err(EvalErrorKind::WrongParamCount { .. })
    ));
    assert!(after.is_ok());
}

fn element_with_x(x: f64) -> TraceElement {
    element(&format!(
        r#"{{"t": 0, "state": "A", "inputs": {{"x": {x}, "p": [3, 4]}}}}"#
    ))
}

/// The evaluator as it was before its typed paths: one tagged `Value` per
/// step, a NaN check after every one. The typed evaluator must agree with it
/// on every well-typed machine, errors and their spans included.
mod reference {
    use super::*;

    pub fn next_state(machine: &Machine, params: &[f64], env: &Env) -> Result<StateId, EvalError> {
        let mut lets = vec![None; machine.lets.len()];
        Ok(block(&machine.transition, params, env, &mut lets)?.unwrap_or(env.state))
    }

    type Lets = Vec<Option<Value>>;

    fn block(
        stmts: &[Stmt],
        params: &[f64],
        env: &Env,
        lets: &mut Lets,
    ) -> Result<Option<StateId>, EvalError> {
        for stmt in stmts {
            match stmt {
                Stmt::Let { id, value, .. } => {
                    let value = expr(value, params, env, lets)?;
                    lets[id.index()] = Some(value);
                }
                Stmt::If {
                    condition,
                    then,
                    otherwise,
                    ..
                } => {
                    let Value::Bool(taken) = expr(condition, params, env, lets)? else {
                        return Err(not_runnable(condition.span));
                    };
                    let branch = if taken { then } else { otherwise };
                    if let Some(state) = block(branch, params, env, lets)? {
                        return Ok(Some(state));
                    }
                }
                Stmt::Return { value, .. } => match expr(value, params, env, lets)? {
                    Value::State(state) => return Ok(Some(state)),
                    _ => return Err(not_runnable(value.span)),
                },
            }
        }
        Ok(None)
    }

    fn expr(e: &Expr, params: &[f64], env: &Env, lets: &mut Lets) -> Result<Value, EvalError> {
        let span = e.span;
        let boolean = |e: &Expr, lets: &mut Lets| match expr(e, params, env, lets)? {
            Value::Bool(b) => Ok(b),
            _ => Err(not_runnable(e.span)),
        };
        let value = match &e.kind {
            ExprKind::Num(x) => Value::Num(*x),
            ExprKind::Bool(b) => Value::Bool(*b),
            ExprKind::State(id) => Value::State(*id),
            ExprKind::CurrentState => Value::State(env.state),
            ExprKind::Input(id) => env.inputs[id.index()],
            ExprKind::Var(id) => env.vars[id.index()],
            ExprKind::Param(id) => Value::Num(params[id.index()]),
            ExprKind::Let(id) => lets[id.index()].ok_or_else(|| not_runnable(span))?,
            ExprKind::Unary(UnaryOp::Not, operand) => Value::Bool(!boolean(operand, lets)?),
            ExprKind::Unary(UnaryOp::Neg, operand) => match expr(operand, params, env, lets)? {
                Value::Num(x) => Value::Num(-x),
                Value::Vec2(v) => Value::Vec2(-v),
                _ => return Err(not_runnable(span)),
            },
            ExprKind::Binary(BinaryOp::And, l, r) => {
                Value::Bool(boolean(l, lets)? && boolean(r, lets)?)
            }
            ExprKind::Binary(BinaryOp::Or, l, r) => {
                Value::Bool(boolean(l, lets)? || boolean(r, lets)?)
            }
            ExprKind::Binary(op, l, r) => {
                let a = expr(l, params, env, lets)?;
                let b = expr(r, params, env, lets)?;
                binary_values(*op, a, b, span, r.span)?
            }
            ExprKind::Field(v, axis) => match expr(v, params, env, lets)? {
                Value::Vec2(v) => Value::Num(if *axis == Axis::X { v.x } else { v.y }),
                _ => return Err(not_runnable(span)),
            },
            ExprKind::Call(builtin, args) => {
                let values = args
                    .iter()
                    .map(|arg| expr(arg, params, env, lets))
                    .collect::<Result<Vec<_>, _>>()?;
                apply_builtin(*builtin, &values, span)?
            }
            ExprKind::Error => return Err(not_runnable(span)),
        };
        check_number(value, span)
    }
}

mod generated {
    use proptest::prelude::*;

    use super::*;

    /// The names in scope: after the `let`s, `a` and `u` too.
    fn leaf_num(lets: bool) -> impl Strategy<Value = String> {
        let mut names = vec![
            "x", "y", "k", "j", "0", "1", "2.5", "1e308", "pi", "v.x", "w.y",
        ];
        if lets {
            names.extend(["a", "a", "a"]);
        }
        prop::sample::select(names).prop_map(str::to_owned)
    }

    fn leaf_vec(lets: bool) -> impl Strategy<Value = String> {
        let mut names = vec!["v", "w", "vec2(x, k)"];
        if lets {
            names.extend(["u", "u"]);
        }
        prop::sample::select(names).prop_map(str::to_owned)
    }

    fn leaf_bool() -> impl Strategy<Value = String> {
        prop::sample::select(vec!["on", "true", "state == A", "state != B", "x < k"])
            .prop_map(str::to_owned)
    }

    /// Well-typed expressions of each type, `depth` deep at most.
    fn typed(
        depth: u32,
        lets: bool,
    ) -> (
        BoxedStrategy<String>,
        BoxedStrategy<String>,
        BoxedStrategy<String>,
    ) {
        if depth == 0 {
            return (
                leaf_num(lets).boxed(),
                leaf_vec(lets).boxed(),
                leaf_bool().boxed(),
            );
        }
        let (n, v, b) = typed(depth - 1, lets);
        let unary = [
            "abs",
            "sin",
            "cos",
            "tan",
            "exp",
            "atan",
            "floor",
            "ceil",
            "angle_mod",
            "sqrt",
            "ln",
            "asin",
            "acos",
        ];
        let num = prop_oneof![
            2 => n.clone(),
            1 => n.clone().prop_map(|a| format!("-({a})")),
            3 => (n.clone(), prop::sample::select(vec!["+", "-", "*", "/"]), n.clone())
                .prop_map(|(a, op, b)| format!("({a} {op} {b})")),
            2 => (prop::sample::select(unary.to_vec()), n.clone())
                .prop_map(|(f, a)| format!("{f}({a})")),
            1 => (prop::sample::select(vec!["min", "max", "atan2"]), n.clone(), n.clone())
                .prop_map(|(f, a, b)| format!("{f}({a}, {b})")),
            1 => (n.clone(), n.clone(), n.clone())
                .prop_map(|(a, b, c)| format!("clamp({a}, {b}, {c})")),
            1 => v.clone().prop_map(|a| format!("norm({a})")),
            1 => (prop::sample::select(vec!["dot", "cross", "dist"]), v.clone(), v.clone())
                .prop_map(|(f, a, b)| format!("{f}({a}, {b})")),
            1 => (v.clone(), prop::sample::select(vec!["x", "y"]))
                .prop_map(|(a, axis)| format!("({a}).{axis}")),
        ]
        .boxed();
        let vec = prop_oneof![
            2 => v.clone(),
            1 => v.clone().prop_map(|a| format!("-({a})")),
            2 => (v.clone(), prop::sample::select(vec!["+", "-"]), v.clone())
                .prop_map(|(a, op, b)| format!("({a} {op} {b})")),
            1 => (n.clone(), v.clone()).prop_map(|(a, b)| format!("({a} * {b})")),
            1 => (v.clone(), n.clone()).prop_map(|(a, b)| format!("({a} * {b})")),
            1 => (v.clone(), n.clone()).prop_map(|(a, b)| format!("({a} / {b})")),
            1 => (n.clone(), n.clone()).prop_map(|(a, b)| format!("vec2({a}, {b})")),
        ]
        .boxed();
        let boolean = prop_oneof![
            2 => b.clone(),
            1 => b.clone().prop_map(|a| format!("!({a})")),
            2 => (b.clone(), prop::sample::select(vec!["&&", "||"]), b.clone())
                .prop_map(|(a, op, c)| format!("({a} {op} {c})")),
            3 => (n.clone(), prop::sample::select(vec!["<", "<=", ">", ">=", "==", "!="]), n)
                .prop_map(|(a, op, c)| format!("({a} {op} {c})")),
            1 => (b.clone(), prop::sample::select(vec!["==", "!="]), b)
                .prop_map(|(a, op, c)| format!("(({a}) {op} ({c}))")),
        ]
        .boxed();
        (num, vec, boolean)
    }

    /// A machine that reads every input, var and parameter (so that the
    /// checker does not refuse it for an unused one) through generated
    /// expressions, `let`s of each kind and nested branches.
    fn program() -> impl Strategy<Value = String> {
        let (a, u, _) = typed(3, false);
        let (num, vec, boolean) = typed(3, true);
        (a, u, boolean.clone(), boolean, num, vec).prop_map(|(a, u, c, d, e, f)| {
            format!(
                "machine M {{\n  states A, B, C;\n  input x: num;\n  input y: num;\n  input v: vec2;\n  input w: vec2;\n  var on: bool;\n  param k = 2;\n  param j = -1;\n  transition {{\n    let a = {a};\n    let u = {u};\n    if ({c}) {{\n      let s = state;\n      if ({d}) {{ return s; }}\n      return B;\n    }}\n    if ({e} > 1 && norm({f}) >= 0) {{ return C; }}\n    if (on || y + j + k + a + u.x + v.y + w.x + x < 0) {{ return A; }}\n  }}\n}}\n"
            )
        })
    }

    fn number() -> impl Strategy<Value = f64> {
        prop_oneof![
            prop::sample::select(vec![0.0, -0.0, 1.0, -1.0, 0.5, 2.0, 1e300, -1e300, 1e-310]),
            -10.0f64..10.0,
        ]
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(3000))]

        #[test]
        fn the_evaluator_agrees_with_the_reference(
            text in program(),
            state in 0u32..3,
            [x, y, vx, vy, wx, wy, k, j] in prop::array::uniform8(number()),
            on: bool,
        ) {
            let analysis = crate::analyze(&text);
            let Some(machine) = analysis.runnable() else {
                // A draw the checker refuses (it says why); nothing to run.
                return Ok(());
            };
            let env = Env {
                state: StateId(state),
                inputs: vec![
                    Value::Num(x),
                    Value::Num(y),
                    Value::Vec2(Vector2::new(vx, vy)),
                    Value::Vec2(Vector2::new(wx, wy)),
                ],
                vars: vec![Value::Bool(on)],
            };
            let params = [k, j];
            let expected = reference::next_state(machine, &params, &env);
            prop_assert_eq!(next_state(machine, &params, &env), expected.clone(), "{}", text);
            // A comparison with other values for `k` agrees as well.
            let new = [k + 1.0, j];
            let mut comparison = Comparison::new(machine, &params, &new);
            prop_assert_eq!(
                comparison.next_states(&env),
                (expected, reference::next_state(machine, &new, &env)),
                "{}", text
            );
        }
    }
}
