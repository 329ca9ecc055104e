use super::*;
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

fn correction(m: &Machine, t: u64, json: &str, expected: &str) -> CorrectionInput {
    let element: TraceElement = serde_json::from_str(json).expect("element parses");
    CorrectionInput {
        trace: "run1".into(),
        t,
        env: eval::bind(m, &element).expect("element binds"),
        expected: m.state_named(expected).expect("a state"),
    }
}

fn run(m: &Machine, corrections: &[CorrectionInput], options: Options) -> Repair {
    let rep = repairability::analyze(m);
    repair(m, &rep, corrections, &options).expect("repair runs")
}

fn value(m: &Machine, r: &Repair, name: &str) -> f64 {
    r.values[m.param_named(name).expect("a parameter").index()]
}

fn tau(ball: [f64; 2], time: f64, last_kick: f64) -> String {
    format!(
        r#"{{"t": 5, "state": "GOTO", "inputs": {{"ballLoc": [{}, {}], "robotLoc": [0, 0], "robotAng": 0, "targetAng": 0.05235987755982988, "time": {time}}}, "vars": {{"lastKick": {last_kick}, "timeInKick": 0}}}}"#,
        ball[0], ball[1]
    )
}

#[test]
fn the_papers_example_changes_only_max_dist() {
    let m = machine(FIG3);
    let c = correction(&m, 5, &tau([30.0, 40.0], 5.0, 2.0), "KICK");
    let r = run(&m, &[c], Options::default());
    assert_eq!(r.status, Status::Repaired);
    assert_eq!(r.engine, Engine::Thresholds);
    assert!(r.proven_optimal);
    assert_eq!(r.changes.len(), 1, "{:?}", r.changes);
    let change = r.changes[0];
    assert_eq!(m.param(change.param).name, "maxDist");
    assert!(change.new > 80.0 && change.new <= 80.08, "{}", change.new);
    assert_eq!(change.new, 80.01);
    assert!(r.corrections[0].satisfied);
    assert_eq!(m.state(r.corrections[0].before).name, "GOTO");
    assert_eq!(m.state(r.corrections[0].after).name, "KICK");
    assert!(r.objective < r.objective_unchanged);
}

#[test]
fn the_thresholds_solver_agrees_with_z3_on_the_paper_example() {
    let m = machine(FIG3);
    let rep = repairability::analyze(&m);
    let c = correction(&m, 5, &tau([30.0, 40.0], 5.0, 2.0), "KICK");
    let r = residual::residual(&m, &m.param_values(), &|id| rep.is_repairable(id), &c.env)
        .expect("residual");
    let problem = problem_of(&m, &[formula::returns(&r, c.expected)], 1.0);
    let boxes = boxes::boxes_of(&problem).expect("thresholds");
    let far = Budget::new(Duration::from_secs(10), None);
    let exact = boxes::solve(&problem, &boxes, far).expect("solves");
    let z3 = smt::solve(&problem, false, far).expect("z3 solves");
    assert!(
        (exact.objective - z3.objective).abs() < 1e-6,
        "{exact:?} vs {z3:?}"
    );
    assert_eq!(exact.satisfied, z3.satisfied);
}

fn problem_of(m: &Machine, formulas: &[Formula], penalty: f64) -> Problem {
    let mut ids: Vec<ParamId> = formulas.iter().flat_map(Formula::params).collect();
    ids.sort();
    ids.dedup();
    Problem {
        params: ids
            .iter()
            .map(|&id| {
                let p = m.param(id);
                ProblemParam {
                    id,
                    value: p.value,
                    lo: p.bounds.map_or(f64::NEG_INFINITY, |b| b.lo),
                    hi: p.bounds.map_or(f64::INFINITY, |b| b.hi),
                    weight: 1.0,
                }
            })
            .collect(),
        corrections: formulas.to_vec(),
        penalty,
    }
}

#[test]
fn a_correction_equal_to_current_behaviour_is_kept() {
    let m = machine(FIG3);
    // Kick at (30, 40), but keep going to the ball at distance 90.
    let kick = correction(&m, 5, &tau([30.0, 40.0], 5.0, 2.0), "KICK");
    let keep = correction(&m, 6, &tau([54.0, 72.0], 5.0, 2.0), "GOTO");
    let r = run(&m, &[kick, keep], Options::default());
    assert!(r.corrections.iter().all(|c| c.satisfied));
    let max_dist = value(&m, &r, "maxDist");
    assert!(max_dist > 80.0 && max_dist <= 90.0);
}

#[test]
fn conflicting_corrections_follow_the_penalty() {
    let m = machine(FIG3);
    // Two corrections want maxDist above 86 and one wants it at most 85.
    // With H = 10 the two win (the change costs about 6, each correction
    // is worth 10); with the default H = 1 nothing is worth changing.
    let a = correction(&m, 1, &tau([85.0, 0.0], 5.0, 2.0), "KICK");
    let b = correction(&m, 2, &tau([86.0, 0.0], 5.0, 2.0), "KICK");
    let c = correction(&m, 3, &tau([85.0, 0.0], 5.0, 2.0), "GOTO");
    let large = Options {
        penalty: 10.0,
        ..Options::default()
    };
    let r = run(&m, &[a.clone(), b.clone(), c.clone()], large);
    assert_eq!(r.status, Status::Repaired);
    let max_dist = value(&m, &r, "maxDist");
    assert!(max_dist > 86.0 && max_dist < 86.1, "{max_dist}");
    assert!(r.corrections[0].satisfied && r.corrections[1].satisfied);
    assert!(!r.corrections[2].satisfied);
    assert!(matches!(
        r.corrections[2].unsatisfied,
        Some(Unsatisfied::CostsMoreThanPenalty { .. } | Unsatisfied::Conflicts { .. })
    ));

    let r = run(&m, &[a, b, c], Options::default());
    assert_eq!(r.status, Status::Unchanged);
    assert!(r.changes.is_empty());
    assert_eq!(r.objective, r.objective_unchanged);
}

#[test]
fn bounds_can_make_a_correction_infeasible() {
    let text = FIG3.replace(
        "param maxDist = 80 in [0, 500];",
        "param maxDist = 80 in [0, 85];",
    );
    let m = machine(&text);
    let far = correction(&m, 5, &tau([60.0, 80.0], 5.0, 2.0), "KICK"); // distance 100
    let r = run(&m, &[far], Options::default());
    assert_eq!(r.status, Status::Infeasible);
    assert_eq!(
        r.corrections[0].unsatisfied,
        Some(Unsatisfied::OutsideBounds)
    );
}

#[test]
fn an_impossible_correction_names_the_states_it_can_return() {
    let m = machine(FIG3);
    let c = correction(&m, 5, &tau([30.0, 40.0], 5.0, 2.0), "END");
    let r = run(&m, &[c], Options::default());
    assert_eq!(r.status, Status::Infeasible);
    let Some(Unsatisfied::Impossible { can_return }) = &r.corrections[0].unsatisfied else {
        panic!("expected impossible: {:?}", r.corrections[0].unsatisfied);
    };
    let names: Vec<&str> = can_return
        .iter()
        .map(|s| m.state(*s).name.as_str())
        .collect();
    assert_eq!(names, ["GOTO", "KICK"]);
}

#[test]
fn a_nonlinear_machine_is_repaired_by_bisection() {
    let text = "machine M { states A, B; input x: num; param gain = 2; param offset = 1;
        transition { if (gain * offset > x) { return B; } return A; } }";
    let m = machine(text);
    let c = correction(&m, 0, r#"{"t":0,"state":"A","inputs":{"x":3}}"#, "B");
    let r = run(&m, &[c], Options::default());
    assert!(r.nonlinear);
    assert_eq!(r.engine, Engine::Z3Bisection);
    assert!(!r.proven_optimal);
    assert_eq!(r.status, Status::Repaired);
    assert!(r.corrections[0].satisfied);
    let (g, o) = (value(&m, &r, "gain"), value(&m, &r, "offset"));
    assert!(g * o > 3.0);
    // The optimum changes the pair by about 0.33 (gain·offset from 2 to 3);
    // bisection stops close to it.
    let change = (g - 2.0).abs() + (o - 1.0).abs();
    assert!(change < 0.6, "{g} {o}");
}

#[test]
fn multi_parameter_atoms_take_the_linear_engine() {
    let text = "machine M { states A, B; input x: num; param lo = 1; param width = 1;
        transition { if (x < lo + width) { return B; } return A; } }";
    let m = machine(text);
    let c = correction(&m, 0, r#"{"t":0,"state":"A","inputs":{"x":2.5}}"#, "B");
    let r = run(&m, &[c], Options::default());
    assert_eq!(r.engine, Engine::Linear);
    assert!(r.proven_optimal);
    assert_eq!(r.status, Status::Repaired);
    assert!(r.corrections[0].satisfied);
    let sum = value(&m, &r, "lo") + value(&m, &r, "width");
    assert!(sum > 2.5 && sum <= 2.51, "{sum}");
}

#[test]
fn each_cost_mode_weighs_the_parameters() {
    // x > a && y > b: with a = 100 and b = 1, absolute cost moves both by
    // the same amount; relative cost prefers... both must move, so compare
    // a case with a choice: x > a || y > b.
    let text = "machine M { states A, B; input x: num; input y: num;
        param a = 100 in [0, 1000]; param b = 1 in [0, 2];
        transition { if (x > a || y > b) { return B; } return A; } }";
    let m = machine(text);
    // Needs a < 99.5 (Δ 0.5) or b < 0.8 (Δ 0.2).
    let c = correction(
        &m,
        0,
        r#"{"t":0,"state":"A","inputs":{"x":99.5,"y":0.8}}"#,
        "B",
    );
    let changed = |cost| {
        let r = run(
            &m,
            std::slice::from_ref(&c),
            Options {
                cost,
                ..Options::default()
            },
        );
        assert!(r.corrections[0].satisfied, "{cost}");
        r.changes
            .iter()
            .map(|ch| m.param(ch.param).name.clone())
            .collect::<Vec<_>>()
    };
    // absolute: 0.2 < 0.5, change b.
    assert_eq!(changed(CostMode::Absolute), ["b"]);
    // relative: 0.5/100 = 0.005 < 0.2/1, change a.
    assert_eq!(changed(CostMode::Relative), ["a"]);
    // range: 0.5/1000 < 0.2/2, change a.
    assert_eq!(changed(CostMode::Range), ["a"]);
}

#[test]
fn the_report_counts_changed_timesteps() {
    let m = machine(FIG3);
    let c = correction(&m, 5, &tau([30.0, 40.0], 5.0, 2.0), "KICK");
    let other = |t: u64, ball: [f64; 2]| {
        let element: TraceElement = serde_json::from_str(&tau(ball, 5.0, 2.0)).expect("parses");
        (t, eval::bind(&m, &element).expect("binds"))
    };
    let rep = repairability::analyze(&m);
    let r = repair(&m, &rep, &[c], &Options::default()).expect("runs");
    // (30, 40) again at t=6 changes too; (3, 4) kicks either way; t=5 is
    // the correction.
    let old = m.param_values();
    let mut count = ImpactCount::new(&m, &old, &r.values, "run1", [5]);
    assert!(!count.wants(5));
    for (t, ball) in [(4, [3.0, 4.0]), (5, [30.0, 40.0]), (6, [30.0, 40.0])] {
        let (t, env) = other(t, ball);
        count.visit(t, &env);
    }
    let impact = count.finish();
    assert_eq!(impact.trace, "run1");
    assert_eq!(impact.examined, 2);
    assert_eq!(impact.changed, vec![6]);
}

#[test]
fn the_thresholds_solver_and_z3_find_the_same_optimum() {
    // Random threshold corrections of a three-parameter machine: both
    // engines must reach the same objective (up to their margins).
    let text = "machine P { states A, B, C; input x: num; input y: num;
  param p0 = 1 in [-4, 4]; param p1 = -1; param p2 = 2;
  transition {
    if (x <= p0 && y < p1) { return B; }
    else if (x > p2 || y >= p0 + 1) { return C; }
    return A;
  } }";
    let m = machine(text);
    let rep = repairability::analyze(&m);
    let mut seed = 0x9e37_79b9_7f4a_7c15_u64;
    let mut next = |n: u64| {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        seed % n
    };
    for case in 0..40 {
        let mut formulas = Vec::new();
        for _ in 0..1 + next(6) {
            let (x, y) = (next(17) as f64 * 0.5 - 4.0, next(17) as f64 * 0.5 - 4.0);
            let expected = ["A", "B", "C"][next(3) as usize];
            let c = correction(
                &m,
                0,
                &format!(r#"{{"t":0,"state":"A","inputs":{{"x":{x},"y":{y}}}}}"#),
                expected,
            );
            let r = residual::residual(&m, &m.param_values(), &|id| rep.is_repairable(id), &c.env)
                .expect("residual");
            formulas.push(formula::returns(&r, c.expected));
        }
        let penalty = [0.5, 1.0, 3.0][next(3) as usize];
        let problem = problem_of(&m, &formulas, penalty);
        if problem.params.is_empty() {
            continue;
        }
        let boxes = boxes::boxes_of(&problem).expect("threshold atoms");
        let far = Budget::new(Duration::from_secs(30), None);
        let exact = boxes::solve(&problem, &boxes, far).expect("solves");
        let z3 = smt::solve(&problem, false, far).expect("z3 solves");
        assert!(
            (exact.objective - z3.objective).abs() < 1e-5,
            "case {case}: thresholds {} vs z3 {}\n{problem:?}",
            exact.objective,
            z3.objective
        );
        assert!(z3.proven_optimal, "case {case}");
        // A proven bound never exceeds what the other engine found.
        assert!(exact.lower_bound <= z3.objective + 1e-5, "case {case}");
        assert!(z3.lower_bound <= exact.objective + 1e-5, "case {case}");
        assert!(
            (exact.lower_bound - exact.objective).abs() < 1e-9,
            "case {case}"
        );
    }
}
