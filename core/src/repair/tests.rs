use super::*;
use crate::repairability;
use crate::trace::TraceElement;

const FIG3: &str = include_str!("../../../samples/fig3/attacker.rsm");

/// Three states and three parameters, every atom a threshold on one of
/// them: small enough for Z3, rich enough to conflict.
const THREE_THRESHOLDS: &str = "machine P { states A, B, C; input x: num; input y: num;
  param p0 = 1 in [-4, 4]; param p1 = -1; param p2 = 2;
  transition {
    if (x <= p0 && y < p1) { return B; }
    else if (x > p2 || y >= p0 + 1) { return C; }
    return A;
  } }";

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
        expected: m.state_named(expected).expect("a state").into(),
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
    let problem = problem_of(
        &m,
        &[formula::returns_any(&r, &|s| c.expected.accepts(s))],
        1.0,
    );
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
        penalties: vec![penalty; formulas.len()],
        corrections: formulas.to_vec(),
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
    let m = machine(THREE_THRESHOLDS);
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
            formulas.push(formula::returns_any(&r, &|s| c.expected.accepts(s)));
        }
        let penalty = [0.5, 1.0, 3.0][next(3) as usize];
        let mut problem = problem_of(&m, &formulas, penalty);
        // Every other case weighs its evidence unevenly, as kept timesteps
        // do beside corrections.
        if case % 2 == 1 {
            for h in &mut problem.penalties {
                *h *= [0.1, 1.0, 2.5][next(3) as usize];
            }
        }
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

// Kept timesteps, `expect_not` and the placements (SPEC §4.2).

/// A kept timestep of `run2` at `json`.
fn keep(m: &Machine, t: u64, json: &str) -> KeepInput {
    let element: TraceElement = serde_json::from_str(json).expect("element parses");
    KeepInput {
        trace: "run2".into(),
        t,
        env: eval::bind(m, &element).expect("element binds"),
    }
}

fn run_keeping(
    m: &Machine,
    corrections: &[CorrectionInput],
    keeps: &[KeepInput],
    options: Options,
) -> Repair {
    let rep = repairability::analyze(m);
    repair_keeping(m, &rep, corrections, keeps, &options, None).expect("repair runs")
}

/// The ball straight ahead at `d` (on the target's bearing), with the kick
/// timeout long past: only `maxDist` decides between GOTO and KICK.
fn ahead(d: f64) -> String {
    let bearing: f64 = 0.05235987755982988;
    tau([d * bearing.cos(), d * bearing.sin()], 5.0, 2.0)
}

#[test]
fn expect_not_moves_the_machine_off_a_state() {
    let m = machine(FIG3);
    // At 50 the machine kicks; "not KICK" is satisfied by anything else.
    let kick = m.state_named("KICK").expect("a state");
    let mut c = correction(&m, 5, &ahead(50.0), "KICK");
    c.expected = Expect::Not(vec![kick]);
    let r = run(&m, &[c], Options::default());
    assert_eq!(r.status, Status::Repaired, "{r:?}");
    let outcome = &r.corrections[0];
    assert_eq!(outcome.before, kick);
    assert_ne!(outcome.after, kick);
    assert!(outcome.satisfied);
    assert_eq!(outcome.expected, Expect::Not(vec![kick]));
}

#[test]
fn a_kept_timestep_weighs_against_a_correction() {
    let m = machine(FIG3);
    // Kicking at 86 needs maxDist > 86, which makes the kept GOTO at 85 a
    // kick too.
    let c = correction(&m, 5, &ahead(86.0), "KICK");
    let k = keep(&m, 7, &ahead(85.0));
    let heavy = Options {
        keep_weight: KeepWeight::Fixed(2.0),
        penalty: 20.0,
        ..Options::default()
    };
    let r = run_keeping(
        &m,
        std::slice::from_ref(&c),
        std::slice::from_ref(&k),
        heavy,
    );
    assert_eq!(r.status, Status::Unchanged, "{r:?}");
    assert!(!r.corrections[0].satisfied);
    assert_eq!(r.keeps.len(), 1);
    assert_eq!((r.keeps[0].kept, r.keeps[0].changed.clone()), (1, vec![]));
    assert_eq!(r.keep_weight, 2.0);
    let light = Options {
        keep_weight: KeepWeight::Fixed(0.5),
        penalty: 20.0,
        ..Options::default()
    };
    let r = run_keeping(&m, &[c], &[k], light);
    assert_eq!(r.status, Status::Repaired, "{r:?}");
    assert!(r.corrections[0].satisfied);
    assert_eq!(r.keeps[0].changed, vec![7]);
    // H·0.5 for the kept timestep it changes, plus the change: the
    // objective says so.
    let max_dist = value(&m, &r, "maxDist");
    assert!(
        (r.objective - (10.0 + (max_dist - 80.0))).abs() < 1e-9,
        "{}",
        r.objective
    );
}

#[test]
fn kept_timesteps_hold_a_threshold_where_the_correction_leaves_room() {
    let m = machine(FIG3);
    // KICK at 85; a good run went on to the ball at 84.5, 86, 90 and 120:
    // only 84.5 cannot be kept (it lies below what the correction needs).
    let c = correction(&m, 5, &ahead(85.0), "KICK");
    let keeps: Vec<KeepInput> = [84.5, 86.0, 90.0, 120.0]
        .iter()
        .enumerate()
        .map(|(i, d)| keep(&m, i as u64, &ahead(*d)))
        .collect();
    let ten = Options {
        penalty: 10.0,
        ..Options::default()
    };
    let r = run_keeping(&m, &[c], &keeps, ten);
    assert!(r.corrections[0].satisfied, "{r:?}");
    let max_dist = value(&m, &r, "maxDist");
    assert!(max_dist > 85.0 && max_dist <= 86.0, "{max_dist}");
    assert_eq!(r.keeps[0].kept, 4);
    assert_eq!(r.keeps[0].changed, vec![0]);
    // auto: the kept timesteps together weigh AUTO_KEEP_SHARE of the
    // corrections together.
    assert!((r.keep_weight - AUTO_KEEP_SHARE / 4.0).abs() < 1e-15);
}

#[test]
fn a_correction_replaces_the_keep_at_its_timestep() {
    let m = machine(FIG3);
    let mut c = correction(&m, 5, &ahead(85.0), "KICK");
    c.trace = "run2".into();
    let keeps = [keep(&m, 5, &ahead(85.0)), keep(&m, 6, &ahead(100.0))];
    let ten = Options {
        penalty: 10.0,
        ..Options::default()
    };
    let r = run_keeping(&m, &[c], &keeps, ten);
    assert!(r.corrections[0].satisfied);
    assert_eq!(r.keeps[0].kept, 1);
    assert!(r.keeps[0].changed.is_empty());
}

#[test]
fn the_center_placement_takes_the_middle_of_the_evidence() {
    let m = machine(FIG3);
    // KICK at 85 and GOTO (what it does now) at 95: maxDist in (85, 95].
    let corrections = [
        correction(&m, 5, &ahead(85.0), "KICK"),
        correction(&m, 6, &ahead(95.0), "GOTO"),
    ];
    let ten = Options {
        penalty: 10.0,
        ..Options::default()
    };
    let edge = run(&m, &corrections, ten);
    assert_eq!(value(&m, &edge, "maxDist"), 85.01);
    let center = Options {
        placement: Placement::Center,
        ..ten
    };
    let r = run(&m, &corrections, center);
    assert!(r.corrections.iter().all(|c| c.satisfied), "{r:?}");
    let max_dist = value(&m, &r, "maxDist");
    assert!((max_dist - 90.0).abs() < 0.06, "{max_dist}");
    // Only maxDist moves. The GOTO at 95 is 5 from its edge; the KICK at
    // 85 is 5 from its edge in maxDist but nearer in aimMargin, which a
    // change of 0.0105 would take below the ball's aim error.
    assert_eq!(r.changes.len(), 1);
    let margins: Vec<f64> = r
        .corrections
        .iter()
        .map(|c| c.margin.expect("a threshold problem has margins"))
        .collect();
    let aim_room = std::f64::consts::PI / 50.0 - 0.05235987755982988;
    assert!((margins[0] - aim_room).abs() < 1e-6, "{margins:?}");
    assert!((margins[1] - 5.0).abs() < 0.06, "{margins:?}");
    // A side no evidence closes is cut at the edge plus the edge's change.
    let lone = run(&m, &[correction(&m, 5, &ahead(85.0), "KICK")], center);
    let max_dist = value(&m, &lone, "maxDist");
    let edge = 85.01;
    let expected = edge + (edge - 80.0) / 2.0;
    assert!(
        (max_dist - expected).abs() < 0.03,
        "{max_dist} vs {expected}"
    );
}

/// One threshold `x < p` with random corrections (expect, or expect_not)
/// and random kept timesteps: the edge placement's objective is the
/// minimum of a brute-force scan of p, and the center placement sits in
/// the middle of the stretch of p around the edge's value where the same
/// evidence holds.
#[test]
fn placements_match_a_brute_force_scan_of_one_threshold() {
    let text = "machine T { states A, B, C; input x: num; param p = 0;
  transition { if (x < p) { return B; } return A; } }";
    let m = machine(text);
    let (a, b) = (
        m.state_named("A").expect("A"),
        m.state_named("B").expect("B"),
    );
    let element = |x: f64| format!(r#"{{"t":0,"state":"A","inputs":{{"x":{x}}}}}"#);
    let mut rng = TestRng(0x0b7e_f0ce_0000_0032);
    for case in 0..60 {
        let corrections: Vec<CorrectionInput> = (0..1 + rng.below(4))
            .map(|t| {
                let x = rng.int(-10, 10) + 0.5;
                let mut c = correction(&m, t, &element(x), "A");
                c.expected = match rng.below(3) {
                    0 => Expect::State(a),
                    1 => Expect::State(b),
                    _ => Expect::Not(vec![if rng.below(2) == 0 { a } else { b }]),
                };
                c
            })
            .collect();
        let keeps: Vec<KeepInput> = (0..rng.below(6))
            .map(|t| keep(&m, t, &element(rng.int(-10, 10) + 0.25)))
            .collect();
        let weight = [
            KeepWeight::Auto,
            KeepWeight::Fixed(0.3),
            KeepWeight::Fixed(2.0),
        ][rng.below(3) as usize];
        let edge_options = Options {
            keep_weight: weight,
            penalty: [0.5, 3.0][rng.below(2) as usize],
            ..Options::default()
        };
        let edge = run_keeping(&m, &corrections, &keeps, edge_options);
        let center = run_keeping(
            &m,
            &corrections,
            &keeps,
            Options {
                placement: Placement::Center,
                ..edge_options
            },
        );
        // The objective at p, by evaluation.
        let kept_state: Vec<StateId> = keeps
            .iter()
            .map(|k| eval::next_state(&m, &[0.0], &k.env).expect("evaluates"))
            .collect();
        let h = edge_options.penalty;
        let w = edge.keep_weight;
        let satisfied = |p: f64| -> Vec<bool> {
            corrections
                .iter()
                .map(|c| {
                    c.expected
                        .accepts(eval::next_state(&m, &[p], &c.env).expect("evaluates"))
                })
                .chain(
                    keeps
                        .iter()
                        .zip(&kept_state)
                        .map(|(k, s)| eval::next_state(&m, &[p], &k.env).ok() == Some(*s)),
                )
                .collect()
        };
        let objective = |p: f64| -> f64 {
            let held = satisfied(p);
            let (c, k) = held.split_at(corrections.len());
            h * c.iter().filter(|s| !**s).count() as f64
                + h * w * k.iter().filter(|s| !**s).count() as f64
                + p.abs()
        };
        let step = 0.001;
        let grid: Vec<f64> = (-12_000..=12_000).map(|i| i as f64 * step).collect();
        let best = grid
            .iter()
            .map(|&p| objective(p))
            .fold(f64::INFINITY, f64::min);
        assert!(
            edge.objective <= best + 0.02,
            "case {case}: edge {} vs brute force {best}",
            edge.objective
        );
        assert!(edge.objective >= best - 0.02, "case {case}");
        let p_edge = edge.values[0];
        if p_edge == 0.0 {
            assert_eq!(center.values[0], 0.0, "case {case}");
            continue;
        }
        // The stretch around the edge's value where all its evidence holds.
        let held = satisfied(p_edge);
        let keeps_all = |p: f64| {
            satisfied(p)
                .iter()
                .zip(&held)
                .all(|(now, then)| !then || *now)
        };
        // The evidence lies in [-10.5, 10.5] and the edge's change is at
        // most that, so a scan to ±30 meets every side some evidence closes.
        let mut lo = p_edge;
        while lo - step >= -30.0 && keeps_all(lo - step) {
            lo -= step;
        }
        let mut hi = p_edge;
        while hi + step <= 30.0 && keeps_all(hi + step) {
            hi += step;
        }
        // A side that nothing closes is cut at the edge plus the edge's own
        // change.
        let reach = p_edge.abs();
        let lo = if lo - step < -30.0 {
            p_edge - reach
        } else {
            lo
        };
        let hi = if hi + step > 30.0 { p_edge + reach } else { hi };
        let middle = (lo + hi) / 2.0;
        let p_center = center.values[0];
        assert!(
            (p_center - middle).abs() <= 0.02 * (hi - lo) + 2.0 * step,
            "case {case}: center {p_center}, stretch [{lo}, {hi}] around the edge {p_edge}"
        );
        assert!(
            keeps_all(p_center),
            "case {case}: the center breaks evidence"
        );
    }
}

/// The objective with kept timesteps and `expect_not`, as the encoder
/// builds it, solved by the threshold solver and by Z3: the same optimum.
#[test]
fn keeps_and_expect_not_reach_the_same_optimum_as_z3() {
    let m = machine(THREE_THRESHOLDS);
    let rep = repairability::analyze(&m);
    let states = ["A", "B", "C"].map(|s| m.state_named(s).expect("a state"));
    let element = |x: f64, y: f64| format!(r#"{{"t":0,"state":"A","inputs":{{"x":{x},"y":{y}}}}}"#);
    let mut rng = TestRng(0x2e11_ca5e_0000_0032);
    for case in 0..40 {
        let mut point = || (rng.int(-8, 8) * 0.5, rng.int(-8, 8) * 0.5);
        let corrections: Vec<CorrectionInput> = (0..1 + case % 5)
            .map(|t| {
                let (x, y) = point();
                let mut c = correction(&m, t, &element(x, y), "A");
                c.expected = if t % 2 == 0 {
                    Expect::State(states[(t as usize + case as usize) % 3])
                } else {
                    Expect::Not(vec![states[case as usize % 3]])
                };
                c
            })
            .collect();
        let keeps: Vec<KeepInput> = (0..case % 7)
            .map(|t| {
                let (x, y) = point();
                keep(&m, t, &element(x, y))
            })
            .collect();
        let options = Options {
            keep_weight: [KeepWeight::Auto, KeepWeight::Fixed(0.4)][case as usize % 2],
            penalty: [0.5, 1.0, 3.0][case as usize % 3],
            ..Options::default()
        };
        let far = Budget::new(Duration::from_secs(30), None);
        let encoded = encode(&m, &rep, &corrections, &keeps, &options, far).expect("encodes");
        let problem = &encoded.problem;
        if problem.params.is_empty() {
            continue;
        }
        let boxes = boxes::boxes_of(problem).expect("threshold atoms");
        let far = Budget::new(Duration::from_secs(30), None);
        let within = boxes::within_reach(problem, &boxes, encoded.objective_unchanged);
        let exact = boxes::solve(problem, &within, far).expect("solves");
        let z3 = smt::solve(problem, false, far).expect("z3 solves");
        assert!(
            (exact.objective - z3.objective).abs() < 1e-5,
            "case {case}: thresholds {} vs z3 {}\n{problem:?}",
            exact.objective,
            z3.objective
        );
        // The whole repair reports what it verified: no worse than the
        // optimum by more than the rounding's tolerance.
        let r = repair_keeping(&m, &rep, &corrections, &keeps, &options, None).expect("runs");
        assert!(r.objective <= z3.objective + 0.05, "case {case}");
        assert!(r.objective <= r.objective_unchanged + 1e-12, "case {case}");
    }
}

/// Corrections of the fig3 attacker at `n` approaches, a third of them
/// asking for a kick: enough to spread over every core's chunk.
fn many_corrections(m: &Machine, n: u64) -> Vec<CorrectionInput> {
    (0..n)
        .map(|t| {
            let ball = [20.0 + (t % 97) as f64, (t % 13) as f64 * 4.0];
            let expected = if t % 3 == 0 { "KICK" } else { "GOTO" };
            correction(m, t, &tau(ball, 5.0 + (t % 7) as f64, 2.0), expected)
        })
        .collect()
}

/// Encoding looks at the budget every [`ENCODE_LOOK`] residuals and forms
/// none once a look finds it spent, while still learning what the machine
/// does now at every correction (what the report needs).
#[test]
fn encoding_stops_at_the_look_that_finds_the_budget_spent() {
    let m = machine(FIG3);
    let rep = repairability::analyze(&m);
    let corrections = many_corrections(&m, 5_000);
    let keeps: Vec<KeepInput> = (0..3_000)
        .map(|t| {
            keep(
                &m,
                10_000 + t,
                &tau([30.0 + (t % 50) as f64, 0.0], 5.0, 2.0),
            )
        })
        .collect();
    let options = Options::default();
    let unlimited = budget::Looks {
        limit: u64::MAX,
        ..Default::default()
    };
    let whole = encode(
        &m,
        &rep,
        &corrections,
        &keeps,
        &options,
        Budget::after_looks(&unlimited),
    )
    .expect("encodes");
    assert!(whole.complete);
    assert_eq!(whole.formed, corrections.len() + keeps.len());
    for limit in [1, 2, 10, 60, 120] {
        let looks = budget::Looks {
            limit,
            ..Default::default()
        };
        let cut = encode(
            &m,
            &rep,
            &corrections,
            &keeps,
            &options,
            Budget::after_looks(&looks),
        )
        .expect("encodes");
        assert!(!cut.complete, "limit {limit}");
        // Every look that found budget left let one stretch be formed.
        let most = (limit as usize - 1) * ENCODE_LOOK;
        assert!(
            cut.formed <= most,
            "limit {limit}: {} formed, at most {most}",
            cut.formed
        );
        let formed = cut.residuals.iter().filter(|r| r.is_some()).count();
        assert!(formed <= cut.formed, "limit {limit}");
        assert_eq!(cut.before, whole.before, "limit {limit}");
        assert_eq!(
            cut.holds_now[..corrections.len()],
            whole.holds_now[..corrections.len()]
        );
        assert_eq!(
            cut.objective_unchanged, whole.objective_unchanged,
            "limit {limit}"
        );
        assert_eq!(cut.kept, whole.kept, "limit {limit}: every keep counted");
    }
}

/// Cancelled before it starts, a repair of thousands of corrections answers
/// at once with the current values and says that nothing explains the
/// violated ones.
#[test]
fn a_repair_cancelled_before_it_starts_changes_nothing_and_says_so() {
    let m = machine(FIG3);
    let rep = repairability::analyze(&m);
    let corrections = many_corrections(&m, 5_000);
    let cancel = AtomicBool::new(true);
    let r = repair_cancellable(&m, &rep, &corrections, &Options::default(), Some(&cancel))
        .expect("repair runs");
    assert_eq!(r.status, Status::Timeout);
    assert!(r.changes.is_empty());
    assert_eq!(r.values, m.param_values());
    assert_eq!(r.objective, r.objective_unchanged);
    assert_eq!(r.lower_bound, 0.0);
    assert!(r.corrections.iter().any(|o| !o.satisfied));
    for o in &r.corrections {
        assert!(o.residual.is_none(), "t={}: no residual was formed", o.t);
        assert_eq!(o.before, o.after);
        assert_eq!(o.satisfied, o.expected.accepts(o.before));
        if !o.satisfied {
            assert_eq!(o.unsatisfied, Some(Unsatisfied::Unexplained), "t={}", o.t);
        }
    }
}

/// Issue 31's conflicting families, small enough for Z3: corrections of
/// the fig3 attacker (thresholds), the same with `slack` and with an aim
/// bias (two parameters in one atom), and the 12-parameter machine, at
/// random inputs, each expecting a state drawn from those its residual can
/// return. srtr's engine and Z3 reach the same optimum, both proven.
#[test]
fn conflicting_families_reach_the_same_optimum_as_z3() {
    const SLACK: &str = include_str!("../../../tests/fixtures/repair/attacker_slack.rsm");
    const AIM_BIAS: &str = include_str!("../../../tests/fixtures/repair/attacker_aim_bias.rsm");
    const TWELVE: &str = include_str!("../../../tests/fixtures/repair/twelve.rsm");
    let mut rng = TestRng(0xc0f1_1c75_0000_0231);
    let mut engines = Vec::new();
    for (family, text) in [
        ("fig3", FIG3),
        ("slack", SLACK),
        ("aim bias", AIM_BIAS),
        ("twelve", TWELVE),
    ] {
        let m = machine(text);
        let rep = repairability::analyze(&m);
        let values = m.param_values();
        for case in 0..6 {
            let n = 4 + 4 * (case % 3);
            let corrections: Vec<CorrectionInput> = (0..n)
                .map(|t| {
                    let json = if family == "twelve" {
                        let x: Vec<f64> = (0..6).map(|_| rng.int(-8, 20) * 0.5).collect();
                        format!(
                            r#"{{"t":{t},"state":"A","inputs":{{"x0":{},"x1":{},"x2":{},"x3":{},"x4":{},"x5":{}}}}}"#,
                            x[0], x[1], x[2], x[3], x[4], x[5]
                        )
                    } else {
                        let distance = rng.int(20, 130);
                        let bearing = rng.int(-30, 30) * 0.01;
                        let ball = [distance * bearing.cos(), distance * bearing.sin()];
                        let angle = rng.int(-10, 10) * 0.01;
                        format!(
                            r#"{{"t":{t},"state":"GOTO","inputs":{{"ballLoc":[{},{}],"robotLoc":[0,0],"robotAng":{angle},"targetAng":0.05,"time":{}}},"vars":{{"lastKick":2,"timeInKick":0}}}}"#,
                            ball[0],
                            ball[1],
                            rng.int(30, 60) * 0.1
                        )
                    };
                    let mut c = correction(&m, t, &json, m.state(StateId(0)).name.as_str());
                    let r = residual::residual(&m, &values, &|id| rep.is_repairable(id), &c.env)
                        .expect("a residual");
                    let states = r.returnable_states();
                    c.expected = states[rng.below(states.len() as u64) as usize].into();
                    c
                })
                .collect();
            let options = Options {
                penalty: [0.5, 1.0, 3.0][case as usize % 3],
                ..Options::default()
            };
            let far = Budget::new(Duration::from_secs(60), None);
            let encoded = encode(&m, &rep, &corrections, &[], &options, far).expect("encodes");
            if encoded.problem.params.is_empty() {
                continue;
            }
            let ours = solve(&encoded, far);
            let found = ours.solution.expect("an answer");
            assert!(found.proven_optimal, "{family} case {case}");
            let z3 = smt::solve(&encoded.problem, false, far).expect("Z3 solves");
            assert!(z3.proven_optimal, "{family} case {case}");
            let tolerance = 1e-5 * z3.objective.abs().max(1.0);
            assert!(
                (found.objective - z3.objective).abs() <= tolerance,
                "{family} case {case}: {:?} {} vs Z3 {}\n{:?}",
                ours.engine,
                found.objective,
                z3.objective,
                encoded.problem
            );
            engines.push((family, ours.engine));
        }
    }
    for (family, engine) in [
        ("fig3", Engine::Thresholds),
        ("slack", Engine::Linear),
        ("aim bias", Engine::Linear),
        ("twelve", Engine::Linear),
    ] {
        assert!(
            engines.contains(&(family, engine)),
            "{family} never took the {engine:?} engine: {engines:?}"
        );
    }
}
