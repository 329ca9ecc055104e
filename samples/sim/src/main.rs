//! The `srtr-sim` binary: the paper's experiments as subcommands.

use srtr_sim::attacker::Attacker;
use srtr_sim::rng::Rng;
use srtr_sim::runner::{Behavior, Gap, Runner};
use srtr_sim::{oracle, repair};

fn main() {
    let runner = Runner::new(Attacker).expect("machine");
    let n: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(200);
    let k: usize = std::env::args()
        .nth(2)
        .and_then(|s| s.parse().ok())
        .unwrap_or(2);
    let tests: Vec<_> = (0..n)
        .map(|i| runner.behavior.scenario(&mut Rng::derive(1, i as u64)))
        .collect();
    let params = runner.baseline();
    let options =
        repair::options_from_project("attacker", include_str!("../../attacker/srtr.toml"))
            .expect("opts");
    if std::env::var("ORACLE").is_ok() {
        let mut hist = std::collections::BTreeMap::new();
        for s in tests.iter().take(150) {
            let f = oracle::find(&runner, &params, s, Gap::Test, &options).expect("o");
            let key = match f {
                None => "none".to_owned(),
                Some(f) => format!(
                    "{}->{}",
                    runner.state_name(f.actual),
                    runner.state_name(f.expected)
                ),
            };
            *hist.entry(key).or_insert(0) += 1;
        }
        println!("{hist:?}");
        return;
    }
    if let Ok(which) = std::env::var("SERIES") {
        use srtr_sim::runner::Record;
        let which: usize = which.parse().expect("n");
        let mut count = 0;
        for s in &tests {
            let e = runner
                .run(
                    &params,
                    s,
                    Gap::Test,
                    Record {
                        steps: true,
                        worlds: true,
                    },
                )
                .expect("run");
            if e.success() || e.ticks < 599 {
                continue;
            }
            count += 1;
            if count != which {
                continue;
            }
            println!("{s:?}");
            for (st, w) in e.steps.iter().zip(&e.worlds).step_by(6) {
                let sc = &w.soccer;
                let seen = sc.perceived();
                let to_goal = srtr_sim::soccer::Soccer::goal() - seen.ball.pos;
                let aim = srtr_core::eval::angle_mod(to_goal.y.atan2(to_goal.x) - seen.robot.angle);
                let rel = seen.robot.local(seen.ball.pos);
                println!(
                    "t={:3} {:9} held={} aim={:+.3} turn={:+.3} lat={:+.3} dist={:.3} ballspd={:.2} robot=({:.2},{:.2})",
                    st.t,
                    runner.state_name(st.next),
                    sc.held,
                    aim,
                    seen.robot.turn_rate,
                    rel.y,
                    (seen.ball.pos - seen.robot.pos).norm(),
                    seen.ball.vel.norm(),
                    sc.robot.pos.x,
                    sc.robot.pos.y
                );
            }
            return;
        }
        return;
    }
    if std::env::var("PROBE").is_ok() {
        use srtr_sim::runner::Record;
        let mut hist = std::collections::BTreeMap::new();
        for s in &tests {
            let e = runner
                .run(
                    &params,
                    s,
                    Gap::Test,
                    Record {
                        steps: true,
                        worlds: true,
                    },
                )
                .expect("run");
            if e.success() {
                continue;
            }
            let w = e.worlds.last().expect("w");
            let states: Vec<String> = {
                let mut v: Vec<String> = Vec::new();
                for st in &e.steps {
                    let n = runner.state_name(st.next).to_owned();
                    if v.last() != Some(&n) {
                        v.push(n);
                    }
                }
                v
            };
            let key = format!(
                "{} held={} kicked={} out={} timeout={}",
                states.join(">"),
                w.soccer.held,
                w.soccer.kicked,
                w.soccer.out,
                e.ticks >= 599
            );
            *hist.entry(key).or_insert(0) += 1;
        }
        for (k, v) in hist {
            println!("{v:4} {k}");
        }
        return;
    }
    let mut corrections = Vec::new();
    let t0 = std::time::Instant::now();
    for i in 0..200u64 {
        if corrections.len() >= k {
            break;
        }
        let s = runner.behavior.scenario(&mut Rng::derive(2, i));
        if let Some(found) =
            oracle::find(&runner, &params, &s, Gap::Test, &options).expect("oracle")
        {
            println!(
                "train {i}: {:?} t={} {} -> {} (replays {})",
                s,
                found.t,
                runner.state_name(found.actual),
                runner.state_name(found.expected),
                found.replays
            );
            corrections.push(repair::Correction {
                trace: format!("train{i}"),
                found,
            });
        }
    }
    println!("oracle {:?}", t0.elapsed());
    let mut options = options;
    if let Ok(h) = std::env::var("H") {
        options.penalty = h.parse().expect("h");
    }
    let r = repair::repair(&runner, &params, &corrections, &options).expect("repair");
    println!(
        "{:?} {:?} solve {} ms",
        r.status,
        r.changes
            .iter()
            .map(|c| (runner.machine.param(c.param).name.clone(), c.old, c.new))
            .collect::<Vec<_>>(),
        r.solve_ms
    );
    for (name, p) in [("baseline", &params), ("repaired", &r.values)] {
        println!(
            "{name}: tuning {:.3} test {:.3}",
            runner.success_rate(p, &tests, Gap::Tuning).expect("x"),
            runner.success_rate(p, &tests, Gap::Test).expect("x")
        );
    }
}
