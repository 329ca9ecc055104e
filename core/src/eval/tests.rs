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
fn a_step_that_reads_no_changed_parameter_says_so() {
    let machine = when("x > 0 && x < k");
    let element = element(r#"{"t": 0, "state": "A", "inputs": {"x": -1, "p": [3, 4]}}"#);
    let env = bind(&machine, &element).expect("binds");
    let watched = [true];
    // `x > 0` is false: `k` is never read.
    let (state, read) = next_state_watching(&machine, &[2.0], &env, &watched);
    assert_eq!((state, read), (Ok(StateId(0)), false));
    let element = element_with_x(1.0);
    let env = bind(&machine, &element).expect("binds");
    let (state, read) = next_state_watching(&machine, &[2.0], &env, &watched);
    assert_eq!((state, read), (Ok(StateId(1)), true));
    let (_, read) = next_state_watching(&machine, &[2.0], &env, &[false]);
    assert!(!read);
}

fn element_with_x(x: f64) -> TraceElement {
    element(&format!(
        r#"{{"t": 0, "state": "A", "inputs": {{"x": {x}, "p": [3, 4]}}}}"#
    ))
}
