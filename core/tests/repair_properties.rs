//! Properties of the repair over generated small machines, trace elements
//! and corrections (issue: "every correction the report calls satisfied
//! holds on concrete re-evaluation, bounds hold, and the objective is no
//! worse than leaving parameters unchanged").
//!
//! The machines mix threshold atoms (the exact solver's case), atoms with two
//! parameters and piecewise-linear functions (Z3's optimizer) and, rarely, a
//! product of parameters (bisection), so every engine is exercised.

use proptest::prelude::*;
use srtr_core::eval;
use srtr_core::machine::Machine;
use srtr_core::repair::{self, CorrectionInput, CostMode, Options};
use srtr_core::repairability;
use srtr_core::trace::{TraceElement, TraceValue};

#[derive(Clone, Debug)]
struct Case {
    ops: [&'static str; 3],
    join: &'static str,
    third: usize,
    values: [i32; 3],
    bounds: Option<(i32, i32)>,
    elements: Vec<(i32, i32, usize)>,
    penalty: f64,
    cost: CostMode,
}

const STATES: [&str; 3] = ["A", "B", "C"];

fn source(case: &Case) -> String {
    let bounds = match case.bounds {
        Some((lo, hi)) => format!(
            " in [{}, {}]",
            lo.min(case.values[0]),
            hi.max(case.values[0])
        ),
        None => String::new(),
    };
    let third = match case.third {
        0 => format!("x + y {} p2", case.ops[2]),
        1 => format!("x {} p1 + p2", case.ops[2]),
        2 => format!("abs(x - p2) {} 2", case.ops[2]),
        _ => format!("x {} p1 * p2", case.ops[2]),
    };
    format!(
        "machine P {{
  states A, B, C;
  input x: num;
  input y: num;
  param p0 = {}{bounds};
  param p1 = {};
  param p2 = {};
  transition {{
    if (x {} p0 {} y {} p1) {{
      return B;
    }} else if ({third}) {{
      return C;
    }}
    return A;
  }}
}}
",
        case.values[0], case.values[1], case.values[2], case.ops[0], case.join, case.ops[1]
    )
}

fn case() -> impl Strategy<Value = Case> {
    let op = prop::sample::select(vec!["<", "<=", ">", ">="]);
    (
        [op.clone(), op.clone(), op],
        prop::sample::select(vec!["&&", "||"]),
        prop::sample::select(vec![0usize, 0, 1, 2, 3]),
        [-5i32..5, -5i32..5, -5i32..5],
        prop::option::of((-8i32..0, 0i32..8)),
        prop::collection::vec((-8i32..8, -8i32..8, 0usize..3), 1..7),
        prop::sample::select(vec![0.5, 1.0, 4.0]),
        prop::sample::select(CostMode::ALL.to_vec()),
    )
        .prop_map(
            |(ops, join, third, values, bounds, elements, penalty, cost)| Case {
                ops,
                join,
                third,
                values,
                bounds,
                elements,
                penalty,
                cost,
            },
        )
}

fn corrections(machine: &Machine, case: &Case) -> Vec<CorrectionInput> {
    case.elements
        .iter()
        .enumerate()
        .map(|(t, &(x, y, expected))| {
            let element = TraceElement {
                t: t as u64,
                state: "A".into(),
                inputs: [
                    ("x".to_owned(), TraceValue::Num(f64::from(x) * 0.5)),
                    ("y".to_owned(), TraceValue::Num(f64::from(y) * 0.5)),
                ]
                .into_iter()
                .collect(),
                vars: Default::default(),
                stamp: None,
            };
            CorrectionInput {
                trace: "generated".into(),
                t: t as u64,
                env: eval::bind(machine, &element).expect("binds"),
                expected: machine
                    .state_named(STATES[expected])
                    .expect("a state")
                    .into(),
            }
        })
        .collect()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 96, .. ProptestConfig::default() })]

    #[test]
    fn reported_repairs_hold(case in case()) {
        let text = source(&case);
        let analysis = srtr_core::analyze(&text);
        prop_assert!(!analysis.has_errors(), "{text}\n{:?}", analysis.diagnostics);
        let machine = analysis.machine.as_ref().expect("a machine");
        let rep = repairability::analyze(machine);
        let inputs = corrections(machine, &case);
        let options = Options { penalty: case.penalty, cost: case.cost, timeout_ms: 10_000, ..Options::default() };
        let result = repair::repair(machine, &rep, &inputs, &options).expect("repair runs");

        // Every correction called satisfied holds when the machine is
        // evaluated concretely with the reported values; the others do not.
        for (outcome, input) in result.corrections.iter().zip(&inputs) {
            let after = eval::next_state(machine, &result.values, &input.env).expect("evaluates");
            prop_assert_eq!(after, outcome.after);
            prop_assert_eq!(outcome.satisfied, input.expected.accepts(after), "{}", text);
        }
        // Bounds hold.
        for (param, value) in machine.params.iter().zip(&result.values) {
            if let Some(b) = param.bounds {
                prop_assert!(b.lo <= *value && *value <= b.hi, "{} = {value} outside [{}, {}]", param.name, b.lo, b.hi);
            }
        }
        // Never worse than changing nothing.
        prop_assert!(
            result.objective <= result.objective_unchanged + 1e-9,
            "objective {} > unchanged {}\n{text}\n{:?}", result.objective, result.objective_unchanged, result
        );
        // Only parameters that differ are reported as changes.
        for change in &result.changes {
            prop_assert!(change.old != change.new);
            prop_assert_eq!(result.values[change.param.index()], change.new);
        }
    }
}
