//! The impact count's inner loop, stage by stage, per element of the fig3
//! attacker's trace (what `srtr repair` spends on a 1,000,000-element MCAP
//! once the chunks are decompressed; the whole process is `cargo bench
//! --bench cli`): reading an element's JSON into an `Env`, one evaluation,
//! and the count's visit, which compares the old and the new values.
//!
//! `cargo bench -p srtr-core --bench impact` prints nanoseconds per element,
//! single-threaded, the median of 9 passes over 200,000 elements.

use std::hint::black_box;
use std::time::{Duration, Instant};

use srtr_core::eval::{self, Decoder};
use srtr_core::repair::ImpactCount;

#[path = "fixtures/mod.rs"]
mod fixtures;

const FIG3: &str = include_str!("../../samples/fig3/attacker.rsm");
const ELEMENTS: u64 = 200_000;

fn per_element(name: &str, mut pass: impl FnMut()) {
    let mut samples: Vec<Duration> = (0..9)
        .map(|_| {
            let start = Instant::now();
            pass();
            start.elapsed()
        })
        .collect();
    samples.sort();
    let ns = |d: Duration| d.as_secs_f64() * 1e9 / ELEMENTS as f64;
    println!(
        "{name:<44} median {:>7.1} ns/element   min {:>7.1}   max {:>7.1}",
        ns(samples[4]),
        ns(samples[0]),
        ns(samples[8]),
    );
}

fn main() {
    let analysis = srtr_core::analyze(FIG3);
    let machine = analysis.runnable().expect("fig3 checks clean");
    let json: Vec<Vec<u8>> = (0..ELEMENTS)
        .map(|t| serde_json::to_vec(&fixtures::element(t)).expect("serialises"))
        .collect();
    let mut decoder = Decoder::new(machine);
    let envs: Vec<_> = json
        .iter()
        .map(|bytes| {
            let mut env = decoder.env();
            decoder.decode(bytes, &mut env).expect("decodes");
            env
        })
        .collect();
    let old: Vec<f64> = machine.params.iter().map(|p| p.value).collect();
    // The repair of the cli bench: maxDist up, so that every GOTO step
    // reads a changed parameter.
    let mut new = old.clone();
    let max_dist = machine.param_named("maxDist").expect("fig3 has maxDist");
    new[max_dist.index()] = 96.5;

    per_element("decode JSON into an Env", || {
        let mut env = decoder.env();
        for bytes in &json {
            black_box(decoder.decode(black_box(bytes), &mut env));
        }
    });
    per_element("next_state, old values", || {
        for env in &envs {
            black_box(eval::next_state(machine, &old, black_box(env)).ok());
        }
    });
    per_element("ImpactCount::visit, old against new", || {
        let mut count = ImpactCount::new(machine, &old, &new, "run", []);
        for (t, env) in envs.iter().enumerate() {
            count.visit(t as u64, black_box(env));
        }
        black_box(count.finish());
    });
}
