//! Benchmark of a large ROS 2 parameters file (issue target: `[deploy]`
//! YAML of 200,000 keys checked in ≤ 1 s): the fig3 project bound to a
//! parameters file whose node holds 200,000 parameters besides the
//! machine's, checked with `gate::check_project` as `srtr check` does
//! (read, parse, bind, drift).
//!
//! `cargo bench -p srtr-core --bench deploy`.

use std::fmt::Write as _;
use std::time::{Duration, Instant};

const FIG3: &str = include_str!("../../samples/fig3/attacker.rsm");
const TRACE: &str = include_str!("../../samples/fig3/traces/run1.jsonl");
const KEYS: usize = 200_000;

fn main() {
    let dir = std::env::temp_dir().join(format!("srtr-deploy-bench-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.join("traces")).expect("create project folder");
    std::fs::write(dir.join("attacker.rsm"), FIG3).expect("write machine");
    std::fs::write(dir.join("traces/run1.jsonl"), TRACE).expect("write trace");
    let mut yaml = String::from("attacker:\n  ros__parameters:\n    maxDist: 80.0\n");
    for key in 0..KEYS {
        let _ = writeln!(yaml, "    k{key}: {}.5", key % 100);
    }
    std::fs::write(dir.join("params.yaml"), &yaml).expect("write parameters");
    std::fs::write(
        dir.join("srtr.toml"),
        "machine = \"attacker.rsm\"\n\n[traces]\nrun1 = \"traces/run1.jsonl\"\n\n\
         [deploy]\nfile = \"params.yaml\"\nnode = \"attacker\"\n",
    )
    .expect("write project");
    let mut samples: Vec<Duration> = (0..7)
        .map(|_| {
            let start = Instant::now();
            let check = srtr_core::gate::check_project(&dir.join("srtr.toml"));
            let deployed = check.deployed.as_ref().expect("a parameters file");
            assert!(
                deployed.diagnostics.is_empty() && check.diagnostics.iter().all(|d| !d.is_error()),
                "the parameters file is read and bound: {:?}",
                check.diagnostics
            );
            std::hint::black_box(check);
            start.elapsed()
        })
        .collect();
    samples.sort();
    let median = samples[samples.len() / 2];
    println!(
        "{:<44} median {:>12?}   min {:>12?}   (7 runs; target ≤ 1 s{})",
        format!(
            "check a {} KiB parameters file of {KEYS} keys",
            yaml.len() >> 10
        ),
        median,
        samples[0],
        if median > Duration::from_secs(1) {
            ", OVER TARGET"
        } else {
            ""
        }
    );
    let _ = std::fs::remove_dir_all(&dir);
}
