//! Benchmark of the correction gate (issue target: `srtr check` over 100
//! projects with 10 corrections each ≤ 1 s): 100 copies of the fig3 project,
//! each with a 100-element trace and 10 corrections, checked with
//! `gate::check_project` plus the analysis of each machine, as `srtr check`
//! does.
//!
//! `cargo bench -p srtr-core --bench gate`.

use std::fmt::Write as _;
use std::time::{Duration, Instant};

const FIG3: &str = include_str!("../../samples/fig3/attacker.rsm");

fn main() {
    let root = std::env::temp_dir().join(format!("srtr-gate-bench-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    let mut projects = Vec::new();
    for p in 0..100 {
        let dir = root.join(format!("project{p:03}"));
        std::fs::create_dir_all(dir.join("traces")).expect("create project folder");
        std::fs::write(dir.join("attacker.rsm"), FIG3).expect("write machine");
        let mut trace = String::new();
        for t in 0..100 {
            let _ = writeln!(
                trace,
                r#"{{"t": {t}, "state": "GOTO", "inputs": {{"ballLoc": [{}, 40], "robotLoc": [0, 0], "robotAng": 0, "targetAng": 0.05235987755982988, "time": {t}}}, "vars": {{"lastKick": 2, "timeInKick": 0}}}}"#,
                20 + (t * 7 + p) % 60
            );
        }
        std::fs::write(dir.join("traces/run1.jsonl"), trace).expect("write trace");
        let mut toml =
            String::from("machine = \"attacker.rsm\"\n\n[traces]\nrun1 = \"traces/run1.jsonl\"\n");
        for c in 0..10 {
            let _ = write!(
                toml,
                "\n[[corrections]]\ntrace = \"run1\"\nt = {}\nexpect = \"{}\"\n",
                c * 9 + 5,
                if c % 2 == 0 { "GOTO" } else { "KICK" }
            );
        }
        std::fs::write(dir.join("srtr.toml"), toml).expect("write project");
        projects.push(dir);
    }
    let mut samples: Vec<Duration> = (0..15)
        .map(|_| {
            let start = Instant::now();
            let mut found = 0;
            for dir in &projects {
                let source = std::fs::read_to_string(dir.join("attacker.rsm")).expect("read");
                std::hint::black_box(srtr_core::analyze(&source));
                let check = srtr_core::gate::check_project(&dir.join("srtr.toml"));
                assert_eq!(check.corrections, 10);
                found += check.diagnostics.len();
            }
            std::hint::black_box(found);
            start.elapsed()
        })
        .collect();
    samples.sort();
    println!(
        "{:<44} median {:>12?}   min {:>12?}   (15 runs)",
        "check 100 projects × 10 corrections",
        samples[samples.len() / 2],
        samples[0]
    );
    let _ = std::fs::remove_dir_all(&root);
}
