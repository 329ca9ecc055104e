//! Whole-process benchmarks of the CLI on large MCAP traces (issue 16
//! targets): `srtr residual` at a random `t` of a 300,000-element trace
//! ≤ 200 ms median, and `srtr repair` of a project whose 10 corrections sit
//! in a 1,000,000-element trace ≤ 1 s median, the impact count (every other
//! element evaluated with the old and the new values) included.
//!
//! `cargo bench --bench cli` writes the fig3 attacker's traces into a
//! temporary folder with srtr's own `TraceWriter` (zstd chunks), then runs
//! the release binary as a user would and prints the median, minimum and
//! maximum wall time of each. The files were just written, so reads come
//! from the page cache: these are CPU costs, not disk latencies. With
//! `SRTR_BENCH_DIR=FOLDER` the projects are written there and kept, for
//! profiling a run (`perf record target/release/srtr repair FOLDER/repair`).

use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

use srtr_core::trace::{TraceElement, TraceFormat, TraceValue, TraceWriter};

#[path = "../core/benches/fixtures/mod.rs"]
mod fixtures;

use fixtures::{Random, report};

const FIG3: &str = include_str!("../samples/fig3/attacker.rsm");
const SRTR: &str = env!("CARGO_BIN_EXE_srtr");

/// The paper's τ5 at `t`: the robot in GOTO with the ball just out of
/// reach, where the correction says it should kick.
fn near_miss(t: u64) -> TraceElement {
    let mut element = fixtures::element(t);
    let time = t as f64 / 60.0;
    element.state = "GOTO".to_owned();
    for (name, value) in [
        ("ballLoc", TraceValue::Vec2([30.0, 40.0])),
        ("robotLoc", TraceValue::Vec2([0.0, 0.0])),
        ("robotAng", TraceValue::Num(0.0)),
        ("targetAng", TraceValue::Num(0.052_359_877_559_829_88)),
    ] {
        element.inputs.insert(name.to_owned(), value);
    }
    element
        .vars
        .insert("lastKick".to_owned(), TraceValue::Num(time - 3.0));
    element
}

/// A project folder with the fig3 attacker, one MCAP trace of `elements`
/// elements, and a correction at each of `corrections`.
fn project(dir: &Path, elements: u64, corrections: &[u64]) {
    std::fs::create_dir_all(dir).expect("create the project folder");
    std::fs::write(dir.join("attacker.rsm"), FIG3).expect("write the machine");
    let trace = dir.join("run.mcap");
    let mut writer =
        TraceWriter::create(&trace, TraceFormat::Mcap, None, None).expect("create the trace");
    for t in 0..elements {
        let element = if corrections.contains(&t) {
            near_miss(t)
        } else {
            fixtures::element(t)
        };
        writer.write(&element).expect("write an element");
    }
    writer.finish().expect("finish the trace");
    let mut toml = "machine = \"attacker.rsm\"\n\n[traces]\nrun = \"run.mcap\"\n".to_owned();
    for t in corrections {
        toml += &format!("\n[[corrections]]\ntrace = \"run\"\nt = {t}\nexpect = \"KICK\"\n");
    }
    std::fs::write(dir.join("srtr.toml"), toml).expect("write the project file");
}

/// Runs `srtr ARGS`, which must exit with one of `codes`; its wall time.
fn run(args: &[&str], codes: &[i32]) -> Duration {
    let start = Instant::now();
    let output = Command::new(SRTR).args(args).output().expect("srtr runs");
    let elapsed = start.elapsed();
    let code = output.status.code().unwrap_or(-1);
    assert!(
        codes.contains(&code),
        "srtr {args:?} exited {code}: {}",
        String::from_utf8_lossy(&output.stderr)
    );
    elapsed
}

fn main() {
    // SRTR_BENCH_DIR=FOLDER keeps the projects there, for profiling.
    let temporary = tempfile::tempdir().expect("a temporary folder");
    let kept = std::env::var_os("SRTR_BENCH_DIR").map(std::path::PathBuf::from);
    let dir = kept.as_deref().unwrap_or(temporary.path());

    let residual = dir.join("residual");
    project(&residual, 300_000, &[]);
    let path = residual.to_str().expect("a UTF-8 path");
    let mut random = Random(0x2545_f491_4f6c_dd1d);
    let samples: Vec<Duration> = (0..25)
        .map(|_| {
            let at = random.below(300_000).to_string();
            run(&["residual", path, "--at", &at], &[0])
        })
        .collect();
    report(
        "srtr residual, random t of 300,000 (MCAP)",
        samples,
        Duration::from_millis(200),
    );

    let repair = dir.join("repair");
    let corrections: Vec<u64> = (0..10).map(|i| 50_000 + i * 100_000).collect();
    project(&repair, 1_000_000, &corrections);
    let path = repair.to_str().expect("a UTF-8 path");
    // Exit 1 is a repair that leaves a correction violated: still a run.
    let samples: Vec<Duration> = (0..7)
        .map(|_| run(&["repair", path, "--format", "json"], &[0, 1]))
        .collect();
    let output = Command::new(SRTR)
        .args(["repair", path, "--format", "json"])
        .output()
        .expect("srtr runs");
    let json: serde_json::Value = serde_json::from_slice(&output.stdout).expect("JSON");
    assert_eq!(json["status"], "repaired", "{json}");
    assert_eq!(json["impact"][0]["examined"], 1_000_000 - 10, "{json}");
    report(
        "srtr repair, 10 corrections in 1,000,000 (MCAP)",
        samples,
        Duration::from_secs(1),
    );
}
