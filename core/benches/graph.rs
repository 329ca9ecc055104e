//! Benchmarks of the state graph (issue 34 targets: the SVG of the attacker
//! ≤ 5 ms; of a 2,000-branch else-if chain ≤ 1 s; of 500 states with five
//! transitions each ≤ 1 s; every output's size linear in the machine's).
//!
//! `cargo bench -p srtr-core --bench graph` prints, for each machine, the
//! graph's edges found (`state_graph`) and its SVG (the layered layout and
//! the writing), the median of several runs, and the bytes of the source,
//! the SVG, the DOT and the Mermaid. The two generated machines are also
//! measured at half their size, so that the ratios show how time and size
//! grow.

use std::hint::black_box;
use std::time::{Duration, Instant};

use srtr_core::graph::state_graph;

mod fixtures;

use fixtures::{Random, report};

const ATTACKER: &str = include_str!("../../samples/attacker/attacker.rsm");

fn samples(runs: usize, mut f: impl FnMut()) -> Vec<Duration> {
    for _ in 0..runs.div_ceil(10) {
        f();
    }
    (0..runs)
        .map(|_| {
            let start = Instant::now();
            f();
            start.elapsed()
        })
        .collect()
}

/// A dispatcher: from `Idle`, a chain of `branches` else-if branches on a
/// command code, each to a state of its own, and every other state back to
/// `Idle`.
fn else_if_chain(branches: usize) -> String {
    let states: Vec<String> = (0..branches).map(|i| format!("S{i}")).collect();
    let mut text = format!(
        "machine Chain {{\n  states Idle, {};\n  input code: num;\n  transition {{\n    if (state == Idle) {{\n      ",
        states.join(", ")
    );
    for i in 0..branches {
        text += &format!("if (code == {i}) {{ return S{i}; }}\n      else ");
    }
    text += "{ return Idle; }\n    }\n    return Idle;\n  }\n}\n";
    text
}

/// `states` states, each with `per_state` guarded transitions to states
/// drawn at random (half of them near it, as machines are written).
fn dense(states: usize, per_state: usize) -> String {
    let names: Vec<String> = (0..states).map(|i| format!("S{i}")).collect();
    let mut random = Random(0x5eed_1234_abcd_0001);
    let mut text = format!(
        "machine Dense {{\n  states {};\n  input x: num;\n  input y: num;\n  param p = 1;\n  transition {{\n",
        names.join(", ")
    );
    for i in 0..states {
        text += &format!("    if (state == S{i}) {{\n");
        for k in 0..per_state {
            let to = if k % 2 == 0 {
                (i + 1 + random.below(3) as usize) % states
            } else {
                random.below(states as u64) as usize
            };
            text += &format!("      if (x > p * {k} && y < {i}) {{ return S{to}; }}\n");
        }
        text += "    }\n";
    }
    text += "    return state;\n  }\n}\n";
    text
}

fn measure(name: &str, source: &str, runs: usize, target: Duration) {
    let analysis = srtr_core::analyze(source);
    let machine = analysis
        .runnable()
        .unwrap_or_else(|| panic!("{name} checks clean"));
    let graph = state_graph(machine, source);
    report(
        &format!("{name}: edges (state_graph)"),
        samples(runs, || {
            black_box(state_graph(machine, black_box(source)));
        }),
        target,
    );
    report(
        &format!("{name}: SVG (layout + writing)"),
        samples(runs, || {
            black_box(black_box(&graph).to_svg());
        }),
        target,
    );
    println!(
        "{name}: {} states, {} edges; bytes: source {}, SVG {}, DOT {}, Mermaid {}",
        graph.states.len(),
        graph.edges.len(),
        source.len(),
        graph.to_svg().len(),
        graph.to_dot().len(),
        graph.to_mermaid().len(),
    );
}

fn main() {
    measure("attacker", ATTACKER, 200, Duration::from_millis(5));
    measure(
        "else-if chain, 1,000 branches",
        &else_if_chain(1000),
        10,
        Duration::from_secs(1),
    );
    measure(
        "else-if chain, 2,000 branches",
        &else_if_chain(2000),
        10,
        Duration::from_secs(1),
    );
    measure(
        "250 states x 5 transitions",
        &dense(250, 5),
        10,
        Duration::from_secs(1),
    );
    measure(
        "500 states x 5 transitions",
        &dense(500, 5),
        10,
        Duration::from_secs(1),
    );
}
