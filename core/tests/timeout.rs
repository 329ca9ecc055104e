//! A repair that runs out of time, or is cancelled, answers within 100 ms
//! of its budget with verified values, never worse than changing nothing,
//! and a lower bound (SPEC §4.1). Its own test binary, so that no other test
//! competes for the cores while the clock is read; one test, for the same
//! reason.

use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

use srtr_core::eval;
use srtr_core::machine::Machine;
use srtr_core::repair::{self, CorrectionInput, Options, Repair, Status};
use srtr_core::repairability;
use srtr_core::trace::TraceElement;

/// The fig3 attacker with a second parameter in the distance atom
/// (`norm(relLoc) < maxDist + slack`), which the threshold solver cannot
/// take and the linear engine does.
const SLACK: &str = include_str!("../../tests/fixtures/repair/attacker_slack.rsm");

/// The slack machine with `slack` in the timeout atom too (two forms over
/// two parameters each, which no change of coordinates turns back into
/// thresholds: the linear engine's box search, which is slow enough here
/// to run out of time), and `n` corrections at scattered ball positions,
/// half of them expecting a kick.
fn slack_problem(n: usize) -> (Machine, Vec<CorrectionInput>) {
    let text = SLACK.replace(
        "time > lastKick + kickTimeout",
        "time > lastKick + kickTimeout - slack",
    );
    assert_ne!(text, SLACK, "the fixture has the timeout atom");
    let analysis = srtr_core::analyze(&text);
    let machine = analysis
        .runnable()
        .expect("the machine has no errors")
        .clone();
    let mut seed = 0x2545_f491_4f6c_dd1d_u64;
    let mut next = || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed % 10_000) as f64 / 10_000.0
    };
    let corrections = (0..n)
        .map(|i| {
            let distance = 40.0 + 80.0 * next();
            let angle = 0.4 * next() - 0.2;
            let expected = if next() < 0.5 { "KICK" } else { "GOTO" };
            let json = format!(
                r#"{{"t": {i}, "state": "GOTO", "inputs": {{"ballLoc": [{}, {}], "robotLoc": [0, 0], "robotAng": 0, "targetAng": 0.05235987755982988, "time": 5}}, "vars": {{"lastKick": 2, "timeInKick": 0}}}}"#,
                distance * angle.cos(),
                distance * angle.sin()
            );
            let element: TraceElement = serde_json::from_str(&json).expect("an element");
            CorrectionInput {
                trace: "run".into(),
                t: i as u64,
                env: eval::bind(&machine, &element).expect("binds"),
                expected: machine.state_named(expected).expect("a state").into(),
            }
        })
        .collect();
    (machine, corrections)
}

/// What every answer cut short must be: verified, no worse than no change,
/// with a bound below it.
fn check_incumbent(machine: &Machine, corrections: &[CorrectionInput], r: &Repair) {
    assert_eq!(r.status, Status::Timeout, "{:?}", r.engine);
    assert!(!r.proven_optimal);
    assert!(r.objective <= r.objective_unchanged);
    assert!(r.lower_bound >= 0.0 && r.lower_bound <= r.objective);
    for (c, outcome) in corrections.iter().zip(&r.corrections) {
        let state = eval::next_state(machine, &r.values, &c.env).ok();
        assert_eq!(
            outcome.satisfied,
            state.is_some_and(|s| c.expected.accepts(s))
        );
    }
}

#[test]
fn a_timeout_or_a_cancel_answers_in_time_with_verified_values_and_a_bound() {
    // 1,500 with labels at random: the linear engine proves the optimum of
    // 400 within the 300 ms in a debug build (it did not before it searched
    // the forms), of 1,500 in 1.4 s; with more, encoding and verifying take
    // much of the 100 ms beyond the timeout.
    let (machine, corrections) = slack_problem(1_500);
    let repairability = repairability::analyze(&machine);

    // What encoding and verifying alone take here and now (a repair
    // cancelled before it starts searches nothing): the time allowed
    // beyond the timeout, measured under the same load as the run it
    // bounds, so that a busy machine does not fail the test and a search
    // that overruns its budget still does.
    let cancel = AtomicBool::new(true);
    let started = Instant::now();
    repair::repair_cancellable(
        &machine,
        &repairability,
        &corrections,
        &Options::default(),
        Some(&cancel),
    )
    .expect("runs");
    let overhead = started.elapsed();

    let options = Options {
        timeout_ms: 300,
        ..Options::default()
    };
    let started = Instant::now();
    let r = repair::repair(&machine, &repairability, &corrections, &options).expect("runs");
    let took = started.elapsed();
    let allowed = Duration::from_millis(300 + 50) + overhead * 2;
    assert!(
        took <= allowed,
        "the answer took {took:?} for a 300 ms timeout (encoding and verifying alone: \
         {overhead:?}; allowed {allowed:?})"
    );
    check_incumbent(&machine, &corrections, &r);

    // A search cut short leaves nothing behind: the next solve runs as
    // ever, to its proven optimum.
    let few = &corrections[..3];
    let r = repair::repair(&machine, &repairability, few, &Options::default()).expect("runs");
    assert_eq!(r.engine, repair::Engine::Linear);
    assert!(r.proven_optimal, "{:?}", r.status);

    // Cancelled before it starts: what is left is encoding and verifying
    // (not cancelled; 1,500 corrections take about 100 ms here, in a debug
    // build), so 400 of them.
    let some = &corrections[..400];
    let started = Instant::now();
    let r = repair::repair_cancellable(
        &machine,
        &repairability,
        some,
        &Options::default(),
        Some(&cancel),
    )
    .expect("runs");
    let cancelled = started.elapsed();
    // A fraction of the 1,500 (which searched nothing either), and far
    // from the timeout's search.
    assert!(
        cancelled <= overhead + Duration::from_millis(20) && cancelled < took / 2,
        "a cancelled repair of 400 took {cancelled:?} (1,500 cancelled: {overhead:?}; \
         the timed-out search: {took:?})"
    );
    check_incumbent(&machine, some, &r);
}
