//! Benchmarks of the repair (issue targets, fig3 attacker with generated
//! traces): end to end — residuals, encoding, solving, verification and
//! rounding — with 40 corrections ≤ 5 ms median; the curve for 1, 10, 100,
//! 1,000, 10,000 and 100,000 corrections (issue 14: 10,000 ≤ 300 ms and
//! 100,000 ≤ 5 s, growing as the corrections do); one residual ≤ 50 µs;
//! the impact count (every other step of the trace re-evaluated with the new
//! values) linear in steps + corrections: 25,000 and 200,000 corrections in a
//! trace of twice as many steps.
//!
//! Issue 31's conflicting threshold family (`-- conflicting`): fig3
//! corrections with random expected states, 10,000 ≤ 300 ms and 100,000 ≤
//! 5 s end to end.
//!
//! Then issue 14's linear families (two parameters in the distance atom,
//! two in the aim atom through `abs`, a generated machine of 12
//! parameters): time, status and the gap still open.
//!
//! `cargo bench -p srtr-core --bench repair`.
//!
//! The generated corrections are what a roboticist would give: timesteps of
//! a GOTO approach with the ball at random places, each labelled with the
//! state a better-tuned machine (aimMargin 0.09, maxDist 95, kickTimeout 1.5)
//! returns there. Most say "keep going" (the current behaviour), some say
//! "kick" where the current parameters do not, a few say "don't kick" where
//! they do. The seed is fixed, so every run solves the same problems.

use std::hint::black_box;
use std::time::{Duration, Instant};

use srtr_core::eval::{self, Env};
use srtr_core::machine::Machine;
use srtr_core::repair::{self, CorrectionInput, ImpactCount, KeepInput, Options, Status};
use srtr_core::repairability;
use srtr_core::residual;
use srtr_core::trace::{TraceElement, TraceValue};

const FIG3: &str = include_str!("../../samples/fig3/attacker.rsm");
const SLACK: &str = include_str!("../../tests/fixtures/repair/attacker_slack.rsm");
const AIM_BIAS: &str = include_str!("../../tests/fixtures/repair/attacker_aim_bias.rsm");
/// Twelve parameters whose atoms each take two or three of them.
const TWELVE: &str = include_str!("../../tests/fixtures/repair/twelve.rsm");

/// xorshift64*: a fixed, dependency-free stream of numbers.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64
    }

    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }
}

fn element(rng: &mut Rng, t: u64) -> TraceElement {
    let distance = rng.range(10.0, 130.0);
    let bearing = rng.range(-0.6, 0.6);
    let robot_ang = rng.range(-3.0, 3.0);
    let time = t as f64 * 0.1;
    let num = TraceValue::Num;
    TraceElement {
        t,
        state: "GOTO".into(),
        inputs: [
            (
                "ballLoc".to_owned(),
                TraceValue::Vec2([
                    distance * (robot_ang + bearing).cos(),
                    distance * (robot_ang + bearing).sin(),
                ]),
            ),
            ("robotLoc".to_owned(), TraceValue::Vec2([0.0, 0.0])),
            ("robotAng".to_owned(), num(robot_ang)),
            (
                "targetAng".to_owned(),
                num(robot_ang + rng.range(-0.15, 0.15)),
            ),
            ("time".to_owned(), num(time)),
        ]
        .into_iter()
        .collect(),
        vars: [
            ("lastKick".to_owned(), num(time - rng.range(0.5, 4.0))),
            ("timeInKick".to_owned(), num(0.0)),
        ]
        .into_iter()
        .collect(),
        stamp: None,
    }
}

fn corrections(machine: &Machine, n: usize) -> Vec<CorrectionInput> {
    let mut rng = Rng(0x5eed_1234_abcd_9876);
    let mut better = machine.param_values();
    // The aim family's machine also has a bias, which the better machine
    // corrects; the others have none.
    let tuned = [
        ("aimMargin", 0.09),
        ("maxDist", 95.0),
        ("kickTimeout", 1.5),
        ("aimBias", 0.03),
    ];
    for (name, value) in tuned {
        if let Some(id) = machine.param_named(name) {
            better[id.index()] = value;
        }
    }
    (0..n as u64)
        .map(|t| labelled(machine, &better, t, &element(&mut rng, t)))
        .collect()
}

/// A correction at `element`: what the machine returns with `better`.
fn labelled(machine: &Machine, better: &[f64], t: u64, element: &TraceElement) -> CorrectionInput {
    let env = eval::bind(machine, element).expect("binds");
    let expected = eval::next_state(machine, better, &env).expect("evaluates");
    CorrectionInput {
        trace: "generated".into(),
        t,
        env,
        expected: expected.into(),
    }
}

/// Issue 31's conflicting threshold family: fig3 corrections at uniform
/// random inputs, each expecting a state drawn uniformly from those its
/// residual can return, so that about half of them pull against the other
/// half. Every atom still bounds one parameter: the threshold solver's.
fn conflicting(
    machine: &Machine,
    rep: &repairability::Repairabilities,
    n: usize,
) -> Vec<CorrectionInput> {
    let mut rng = Rng(0xc0f1_1c75_0000_0031);
    let values = machine.param_values();
    let symbolic = |id| rep.is_repairable(id);
    (0..n as u64)
        .map(|t| {
            let element = element(&mut rng, t);
            let env = eval::bind(machine, &element).expect("binds");
            let residual =
                residual::residual(machine, &values, &symbolic, &env).expect("a residual");
            let states = residual.returnable_states();
            let pick = ((rng.next() * states.len() as f64) as usize).min(states.len() - 1);
            CorrectionInput {
                trace: "generated".into(),
                t,
                env,
                expected: states[pick].into(),
            }
        })
        .collect()
}

/// Issue 14's families, which the threshold solver cannot take: the fig3
/// attacker with a second parameter in the distance atom (`norm(relLoc) <
/// maxDist + slack`), the same with one in the aim atom (`abs(aimErr -
/// aimBias) < aimMargin`), and a generated machine of 12 parameters whose
/// atoms each take 2 or 3 of them. The time, the status and the gap still
/// open (objective − lower bound) for 40 to 40,000 corrections, with the
/// default 10 s timeout.
fn linear_families(only: Option<&str>) {
    let picked = |family: &str, n: usize| picked(only, family, n);
    for (family, text) in [("maxDist + slack", SLACK), ("aim bias", AIM_BIAS)] {
        let analysis = srtr_core::analyze(text);
        let machine = analysis.runnable().expect("the machine checks clean");
        let rep = repairability::analyze(machine);
        for (n, runs) in [(40, 20), (400, 5), (4_000, 3), (40_000, 1)] {
            if !picked(family, n) {
                continue;
            }
            let inputs = corrections(machine, n);
            let (time, r) = time_repair(machine, &rep, &inputs, runs);
            print_linear(family, n, runs, time, &r);
        }
    }
    // Issue 32: 400 corrections of each family with 10,000 kept timesteps
    // (what the machine does now at generated elements), auto weight.
    for (family, text) in [("maxDist + slack", SLACK), ("aim bias", AIM_BIAS)] {
        let label = format!("{family} + 10000 kept");
        if !picked(&label, 400) {
            continue;
        }
        let analysis = srtr_core::analyze(text);
        let machine = analysis.runnable().expect("the machine checks clean");
        let rep = repairability::analyze(machine);
        let inputs = corrections(machine, 400);
        let keeps = generated_keeps(machine, 0x6b65_6570_0000_0002, 10_000);
        repair_kept(&label, machine, &rep, &inputs, &keeps);
    }
    let analysis = srtr_core::analyze(TWELVE);
    let machine = analysis
        .runnable()
        .expect("the 12-parameter machine checks clean");
    let rep = repairability::analyze(machine);
    for (n, runs) in [(40, 20), (400, 5), (4_000, 3), (40_000, 1)] {
        if !picked("12 parameters", n) {
            continue;
        }
        let inputs = twelve_corrections(machine, n);
        let (time, r) = time_repair(machine, &rep, &inputs, runs);
        print_linear("12 parameters", n, runs, time, &r);
    }
}

/// `inputs` with each correction expecting a state drawn uniformly from
/// those its residual can return (issue 31's conflicting families).
fn at_random(
    machine: &Machine,
    rep: &repairability::Repairabilities,
    mut inputs: Vec<CorrectionInput>,
    seed: u64,
) -> Vec<CorrectionInput> {
    let mut rng = Rng(seed);
    let values = machine.param_values();
    let symbolic = |id| rep.is_repairable(id);
    for c in &mut inputs {
        let residual = residual::residual(machine, &values, &symbolic, &c.env).expect("a residual");
        let states = residual.returnable_states();
        let pick = ((rng.next() * states.len() as f64) as usize).min(states.len() - 1);
        c.expected = states[pick].into();
    }
    inputs
}

/// Issue 31: the linear families with conflicting corrections. Each size
/// is solved with the default 10 s timeout (40,000 with 60 s), then again
/// with 300 ms (the anytime answer) up to 4,000: its objective against the
/// first's.
fn conflicting_linear(only: Option<&str>) {
    let picked = |family: &str, n: usize| picked(only, family, n);
    for (family, text) in [
        ("conflicting maxDist + slack", SLACK),
        ("conflicting aim bias", AIM_BIAS),
        ("conflicting 12 parameters", TWELVE),
    ] {
        let analysis = srtr_core::analyze(text);
        let machine = analysis.runnable().expect("the machine checks clean");
        let rep = repairability::analyze(machine);
        for (n, runs) in [(40, 10), (400, 3), (4_000, 1), (40_000, 1)] {
            if !picked(family, n) {
                continue;
            }
            let inputs = if family.contains("12") {
                twelve_corrections(machine, n)
            } else {
                corrections(machine, n)
            };
            let inputs = at_random(machine, &rep, inputs, 0xc0f1_1c75_0000_0131);
            let (time, r) = if n == 40_000 {
                // Issue 31 asks for the best values and bound at 60 s.
                let options = Options {
                    timeout_ms: 60_000,
                    ..Options::default()
                };
                let start = Instant::now();
                let r = repair::repair(machine, &rep, &inputs, &options).expect("repair runs");
                (start.elapsed(), r)
            } else {
                time_repair(machine, &rep, &inputs, runs)
            };
            print_linear(family, n, runs, time, &r);
            if n <= 4_000 {
                let options = Options {
                    timeout_ms: 300,
                    ..Options::default()
                };
                let start = Instant::now();
                let quick = repair::repair(machine, &rep, &inputs, &options).expect("repair runs");
                let elapsed = start.elapsed();
                println!(
                    "{:<44} answered in {elapsed:>9?}   (objective {:.4}, {:+.2} % of the 10 s answer's {:.4}; {:?})",
                    format!("  the same in 300 ms"),
                    quick.objective,
                    100.0 * (quick.objective - r.objective) / r.objective.max(1e-9),
                    r.objective,
                    quick.status
                );
            }
        }
    }
}

/// Issue 31 with issue 32's kept timesteps: 400 conflicting corrections of
/// the fig3 attacker and of the slack family, with 10,000 kept timesteps
/// (what the machine does now at generated elements), auto weight.
fn conflicting_kept(only: Option<&str>) {
    for (family, text) in [
        ("conflicting fig3", FIG3),
        ("conflicting maxDist + slack", SLACK),
    ] {
        let label = format!("{family} + 10000 kept");
        if only.is_some_and(|o| !label.contains(o)) {
            continue;
        }
        let analysis = srtr_core::analyze(text);
        let machine = analysis.runnable().expect("the machine checks clean");
        let rep = repairability::analyze(machine);
        let inputs = at_random(
            machine,
            &rep,
            corrections(machine, 400),
            0xc0f1_1c75_0000_0132,
        );
        let keeps = generated_keeps(machine, 0x6b65_6570_0000_0031, 10_000);
        repair_kept(&label, machine, &rep, &inputs, &keeps);
    }
}

/// Whether `-- linear ONLY` (or `-- hard ONLY`) asks for this family and
/// size: ONLY is a family's name or part of it, with `, SIZE` for one size.
fn picked(only: Option<&str>, family: &str, n: usize) -> bool {
    match only.map(|o| o.split_once(", ").unwrap_or((o, ""))) {
        None => true,
        Some((name, "")) => family.contains(name),
        Some((name, size)) => family.contains(name) && size == n.to_string(),
    }
}

/// `n` kept timesteps at generated elements (what the machine does now
/// there), from the stream `seed`.
fn generated_keeps(machine: &Machine, seed: u64, n: u64) -> Vec<KeepInput> {
    let mut rng = Rng(seed);
    (0..n)
        .map(|t| KeepInput {
            trace: "good".into(),
            t,
            env: eval::bind(machine, &element(&mut rng, t)).expect("binds"),
        })
        .collect()
}

/// One repair with kept timesteps, auto weight, printed as the linear
/// families are.
fn repair_kept(
    label: &str,
    machine: &Machine,
    rep: &repairability::Repairabilities,
    inputs: &[CorrectionInput],
    keeps: &[KeepInput],
) {
    let start = Instant::now();
    let r = repair::repair_keeping(machine, rep, inputs, keeps, &Options::default(), None)
        .expect("repair runs");
    print_linear(label, inputs.len(), 1, start.elapsed(), &r);
}

fn print_linear(family: &str, n: usize, runs: usize, time: Duration, r: &repair::Repair) {
    println!(
        "{:<44} median {:>12?}   ({runs} runs; {:?} {:?}{}, objective {:.4}, lower bound {:.4}, unchanged {:.4})",
        format!("repair, {family}, {n} corrections"),
        time,
        r.engine,
        r.status,
        if r.proven_optimal { " optimal" } else { "" },
        r.objective,
        r.lower_bound,
        r.objective_unchanged
    );
}

/// Corrections for the 12-parameter machine: random inputs, each labelled
/// with what the machine returns with every parameter moved by up to ±1.
fn twelve_corrections(machine: &Machine, n: usize) -> Vec<CorrectionInput> {
    let mut rng = Rng(0x12_0000_5eed_0012);
    let better: Vec<f64> = machine
        .param_values()
        .iter()
        .map(|v| v + rng.range(-1.0, 1.0))
        .collect();
    (0..n as u64)
        .map(|t| {
            let inputs = (0..6)
                .map(|i| (format!("x{i}"), TraceValue::Num(rng.range(-4.0, 10.0))))
                .collect();
            let element = TraceElement {
                t,
                state: "A".into(),
                inputs,
                vars: Default::default(),
                stamp: None,
            };
            labelled(machine, &better, t, &element)
        })
        .collect()
}

/// The median time of `runs` repairs from `inputs`, and the last result.
fn time_repair(
    machine: &Machine,
    rep: &repairability::Repairabilities,
    inputs: &[CorrectionInput],
    runs: usize,
) -> (Duration, repair::Repair) {
    let mut last = None;
    let mut samples: Vec<Duration> = (0..runs)
        .map(|_| {
            let start = Instant::now();
            let r = repair::repair(machine, rep, black_box(inputs), &Options::default())
                .expect("repair runs");
            let elapsed = start.elapsed();
            last = Some(r);
            elapsed
        })
        .collect();
    (median(&mut samples), last.expect("at least one run"))
}

fn median(samples: &mut [Duration]) -> Duration {
    samples.sort();
    samples[samples.len() / 2]
}

fn main() {
    // `cargo bench -p srtr-core --bench repair -- NAME` runs the sections
    // whose name contains NAME: residual, thresholds, conflicting, keep,
    // budget, hard (the conflicting linear families), linear, impact.
    let only: Option<String> = std::env::args().skip(1).find(|a| !a.starts_with('-'));
    let run = |section: &str| only.as_deref().is_none_or(|o| section.contains(o));
    let analysis = srtr_core::analyze(FIG3);
    let machine = analysis.runnable().expect("fig3 checks clean");
    let rep = repairability::analyze(machine);

    if run("residual") {
        // One residual.
        let env: Env = corrections(machine, 1)[0].env.clone();
        let values = machine.param_values();
        let symbolic = |id| rep.is_repairable(id);
        let mut samples: Vec<Duration> = (0..20_000)
            .map(|_| {
                let start = Instant::now();
                black_box(residual::residual(machine, &values, &symbolic, black_box(&env)).ok());
                start.elapsed()
            })
            .collect();
        println!(
            "{:<44} median {:>12?}",
            "one residual (fig3, GOTO)",
            median(&mut samples)
        );
    }
    if run("thresholds") {
        for n in [1, 10, 40, 100, 1_000, 10_000, 100_000] {
            let inputs = corrections(machine, n);
            let kicks = inputs
                .iter()
                .filter(|c| {
                    c.expected
                        .state()
                        .is_some_and(|s| machine.state(s).name == "KICK")
                })
                .count();
            let runs = match n {
                0..=100 => 200,
                101..=1_000 => 20,
                1_001..=10_000 => 5,
                _ => 1,
            };
            let (time, r) = time_repair(machine, &rep, &inputs, runs);
            assert_ne!(r.status, Status::Timeout, "{n} corrections timed out");
            let satisfied = r.corrections.iter().filter(|c| c.satisfied).count();
            let changes: Vec<String> = r
                .changes
                .iter()
                .map(|c| format!("{} {}→{}", machine.param(c.param).name, c.old, c.new))
                .collect();
            println!(
                "{:<44} median {:>12?}   ({runs} runs; {kicks} kick, {satisfied}/{n} hold after; {:?} {})",
                format!("repair end to end, {n} corrections"),
                time,
                r.engine,
                changes.join(", ")
            );
        }
    }
    if run("conflicting") {
        // Issue 31: the threshold path when corrections conflict (random
        // expected states), whole process. `-- conflicting 10000` runs one
        // size.
        let sizes: Vec<usize> = match std::env::args()
            .skip(1)
            .filter(|a| !a.starts_with('-'))
            .nth(1)
        {
            Some(n) => vec![n.parse().expect("a number of corrections")],
            None => vec![1_000, 10_000, 100_000],
        };
        for n in sizes {
            let inputs = conflicting(machine, &rep, n);
            let runs = match n {
                0..=1_000 => 20,
                1_001..=10_000 => 5,
                _ => 1,
            };
            let (time, r) = time_repair(machine, &rep, &inputs, runs);
            let satisfied = r.corrections.iter().filter(|c| c.satisfied).count();
            println!(
                "{:<44} median {:>12?}   ({runs} runs; {satisfied}/{n} hold; {:?} {:?}{}, objective {:.4}, lower bound {:.4}, unchanged {:.4})",
                format!("repair, conflicting, {n} corrections"),
                time,
                r.engine,
                r.status,
                if r.proven_optimal { " optimal" } else { "" },
                r.objective,
                r.lower_bound,
                r.objective_unchanged
            );
        }
    }
    if run("keep") {
        // Issue 32: 40 corrections and a run that went right, kept whole
        // (10,000 and 100,000 timesteps); "auto" weight, proven optimal.
        // `-- keep 10000` runs one size.
        let sizes: Vec<u64> = match std::env::args()
            .skip(1)
            .filter(|a| !a.starts_with('-'))
            .nth(1)
        {
            Some(n) => vec![n.parse().expect("a number of kept timesteps")],
            None => vec![10_000, 100_000],
        };
        let inputs = corrections(machine, 40);
        for n in sizes {
            let keeps = generated_keeps(machine, 0x6b65_6570_0000_0001, n);
            let runs = if n <= 10_000 { 10 } else { 3 };
            let mut last = None;
            let mut samples: Vec<Duration> = (0..runs)
                .map(|_| {
                    let start = Instant::now();
                    let r = repair::repair_keeping(
                        machine,
                        &rep,
                        black_box(&inputs),
                        black_box(&keeps),
                        &Options::default(),
                        None,
                    )
                    .expect("repair runs");
                    let elapsed = start.elapsed();
                    last = Some(r);
                    elapsed
                })
                .collect();
            let r = last.expect("at least one run");
            assert!(r.proven_optimal, "{n} kept: not proven optimal");
            let changed: usize = r.keeps.iter().map(|k| k.changed.len()).sum();
            let satisfied = r.corrections.iter().filter(|c| c.satisfied).count();
            println!(
                "{:<44} median {:>12?}   ({runs} runs; {satisfied}/40 hold, {changed} kept change; {:?})",
                format!("repair, 40 corrections + {n} kept"),
                median(&mut samples),
                r.engine,
            );
        }
    }
    if run("budget") {
        // Issue 31: a repair answers within 100 ms of its timeout and of a
        // cancel, whatever its size: 100,000 corrections with a short
        // timeout, and cancelled before it starts.
        let inputs = corrections(machine, 100_000);
        let conflicting = conflicting(machine, &rep, 100_000);
        for (label, inputs) in [("agreeing", &inputs), ("conflicting", &conflicting)] {
            for timeout_ms in [0, 10, 300, 2_000] {
                let options = Options {
                    timeout_ms,
                    ..Options::default()
                };
                let start = Instant::now();
                let r = repair::repair(machine, &rep, black_box(inputs), &options)
                    .expect("repair runs");
                println!(
                    "{:<44} answered in {:>12?}   ({:?}, objective {:.1}, unchanged {:.1})",
                    format!("100000 {label} corrections, timeout {timeout_ms} ms"),
                    start.elapsed(),
                    r.status,
                    r.objective,
                    r.objective_unchanged
                );
            }
            let cancel = std::sync::atomic::AtomicBool::new(true);
            let start = Instant::now();
            let r = repair::repair_cancellable(
                machine,
                &rep,
                black_box(inputs),
                &Options::default(),
                Some(&cancel),
            )
            .expect("repair runs");
            println!(
                "{:<44} answered in {:>12?}   ({:?})",
                format!("100000 {label} corrections, cancelled"),
                start.elapsed(),
                r.status
            );
        }
    }
    if run("hard") {
        // Issue 31's conflicting linear families: `-- hard slack` runs one
        // family, `-- hard "slack, 400"` one size.
        let family: Option<String> = std::env::args()
            .skip(1)
            .filter(|a| !a.starts_with('-'))
            .nth(1);
        conflicting_linear(family.as_deref());
        conflicting_kept(family.as_deref());
    }
    if run("linear") {
        // A second word picks families and sizes: `-- linear 12` runs the
        // 12-parameter family, `-- linear "aim bias, 4000"` one repair.
        let family: Option<String> = std::env::args()
            .skip(1)
            .filter(|a| !a.starts_with('-'))
            .nth(1);
        linear_families(family.as_deref());
    }
    if run("impact") {
        // The impact count: a trace of 2n steps whose even steps are the n
        // corrections. One run each: it is the growth that matters here.
        for n in [25_000, 200_000] {
            let inputs = corrections(machine, n);
            let mut rng = Rng(0x1a2b_3c4d_5e6f_7788);
            let steps: Vec<(u64, Env)> = (0..2 * n as u64)
                .map(|t| {
                    let env = if t % 2 == 0 {
                        inputs[(t / 2) as usize].env.clone()
                    } else {
                        eval::bind(machine, &element(&mut rng, t)).expect("binds")
                    };
                    (t, env)
                })
                .collect();
            let inputs: Vec<CorrectionInput> = inputs
                .into_iter()
                .enumerate()
                .map(|(i, c)| CorrectionInput {
                    t: 2 * i as u64,
                    ..c
                })
                .collect();
            // No timeout: the count needs the optimum's values.
            let options = Options {
                timeout_ms: 3_600_000,
                ..Options::default()
            };
            let start = Instant::now();
            let r = repair::repair(machine, &rep, &inputs, &options).expect("repair runs");
            let solve = start.elapsed();
            assert_ne!(r.status, Status::Timeout, "{n} corrections timed out");
            let start = Instant::now();
            let old = machine.param_values();
            let mut count = ImpactCount::new(
                machine,
                &old,
                &r.values,
                "generated",
                inputs.iter().map(|c| c.t),
            );
            for (t, env) in &steps {
                count.visit(*t, env);
            }
            let impact = count.finish();
            let counted = start.elapsed();
            println!(
                "{:<44} {:>12?}   (the solve before it {:?}; {} of {} other steps change)",
                format!("impact count, {n} corrections, {} steps", 2 * n),
                counted,
                solve,
                impact.changed.len(),
                impact.examined
            );
        }
    }
}
