//! Benchmarks of the front end and the evaluator (issue targets: parse +
//! lower + check of a 10,000-line machine ≤ 20 ms median; one trace element
//! of the fig3 machine ≤ 2 µs median).
//!
//! `cargo bench -p srtr-core --bench frontend` prints the median, minimum and
//! maximum of each. A plain harness keeps the dependency list short; the
//! numbers are medians over many runs, which is what the targets state.

use std::hint::black_box;
use std::time::{Duration, Instant};

use srtr_core::eval;
use srtr_core::trace::TraceElement;

mod fixtures;

use fixtures::generated_machine;

const FIG3: &str = include_str!("../../samples/fig3/attacker.rsm");
const TAU5: &str = r#"{"t": 5, "state": "GOTO", "inputs": {"ballLoc": [30, 40], "robotLoc": [0, 0], "robotAng": 0, "targetAng": 0.05235987755982988, "time": 5}, "vars": {"lastKick": 2, "timeInKick": 0}}"#;

fn measure(name: &str, iterations: usize, mut f: impl FnMut()) {
    // Warm up caches and the allocator.
    for _ in 0..iterations.div_ceil(10) {
        f();
    }
    let mut samples: Vec<Duration> = (0..iterations)
        .map(|_| {
            let start = Instant::now();
            f();
            start.elapsed()
        })
        .collect();
    samples.sort();
    let median = samples[samples.len() / 2];
    println!(
        "{name:<44} median {:>12?}   min {:>12?}   max {:>12?}   ({iterations} runs)",
        median,
        samples[0],
        samples[samples.len() - 1]
    );
}

fn main() {
    let big = generated_machine(10_000);
    let line_count = big.lines().count();
    println!(
        "generated machine: {line_count} lines, {} bytes ({:.0} bytes a line; fig3: {:.0})",
        big.len(),
        big.len() as f64 / line_count as f64,
        FIG3.len() as f64 / FIG3.lines().count() as f64
    );
    let analysis = srtr_core::analyze(&big);
    assert!(
        !analysis.has_errors(),
        "the generated machine must check clean: {:?}",
        &analysis.diagnostics[..1]
    );
    let mut parser = srtr_core::syntax::parser();
    measure(
        &format!("tree-sitter parse alone, {line_count} lines"),
        60,
        || {
            black_box(srtr_core::syntax::parse_tree(
                &mut parser,
                black_box(&big),
                None,
            ));
        },
    );
    measure(
        &format!("syntax::parse: parse + lower, {line_count} lines"),
        60,
        || {
            black_box(srtr_core::syntax::parse(black_box(&big)));
        },
    );
    measure(
        &format!("analyze: parse + lower + check, {line_count} lines"),
        60,
        || {
            black_box(srtr_core::analyze(black_box(&big)));
        },
    );

    let analysis = srtr_core::analyze(FIG3);
    let machine = analysis.runnable().expect("fig3 checks clean");
    let params = machine.param_values();
    let element: TraceElement = serde_json::from_str(TAU5).expect("valid element");
    let env = eval::bind(machine, &element).expect("binds");
    measure("eval::next_state, fig3 at τ5 (bound)", 200_000, || {
        black_box(eval::next_state(machine, black_box(&params), black_box(&env)).ok());
    });
    measure("eval::step, fig3 at τ5 (bind + evaluate)", 200_000, || {
        black_box(eval::step(machine, black_box(&params), black_box(&element)).ok());
    });
}
