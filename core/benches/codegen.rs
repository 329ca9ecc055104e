//! Benchmarks of code generation (issue 28 targets: `srtr codegen` of a
//! 10,000-line machine ≤ 200 ms median; the generated C++ runs a step of
//! the fig3 machine in ≤ 100 ns).
//!
//! `cargo bench -p srtr-core --bench codegen` prints, for the generated
//! 10,000-line machine of the other benchmarks, the front end (parse +
//! lower + check) and each generator alone, and the two together as
//! `srtr codegen` runs them. It then generates the fig3 header, writes a
//! C++ driver that times 10^7 calls of `Attacker::transition` with
//! `std::chrono` over the elements of `samples/fig3/traces/run1.jsonl`,
//! builds it with `g++ -std=c++17 -O2` and runs it. The driver also prints
//! the state each element gives, which must be the evaluator's: a fast
//! wrong answer is not a measurement. Without g++ that part is skipped
//! with a note.

use std::fmt::Write as _;
use std::hint::black_box;
use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

use srtr_core::codegen::{self, Source};
use srtr_core::eval;
use srtr_core::machine::Machine;
use srtr_core::trace::{TraceElement, TraceValue};
use srtr_core::types::Type;

mod fixtures;

use fixtures::{generated_machine, report};

const FIG3: &str = include_str!("../../samples/fig3/attacker.rsm");
const RUN1: &str = include_str!("../../samples/fig3/traces/run1.jsonl");

/// The calls of `transition` the driver times.
const STEPS: u64 = 10_000_000;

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

fn main() {
    let big = generated_machine(10_000);
    let lines = big.lines().count();
    let analysis = srtr_core::analyze(&big);
    let machine = analysis
        .runnable()
        .expect("the generated machine checks clean");
    let source = Source {
        file: "big.rsm",
        text: &big,
        ros_names: Default::default(),
    };
    let target = Duration::from_millis(200);
    report(
        &format!("analyze: parse + lower + check, {lines} lines"),
        samples(30, || {
            black_box(srtr_core::analyze(black_box(&big)));
        }),
        target,
    );
    for (name, lang) in [
        ("cpp", codegen::Lang::Cpp),
        ("python", codegen::Lang::Python),
    ] {
        let code = codegen::generate(lang, machine, &source).expect("generates");
        println!(
            "codegen::{name} writes {} lines, {} bytes",
            code.lines().count(),
            code.len()
        );
        report(
            &format!("codegen::{name} alone, {lines} lines"),
            samples(30, || {
                black_box(codegen::generate(lang, black_box(machine), &source).ok());
            }),
            target,
        );
        report(
            // What `srtr codegen` does between reading and writing.
            &format!("analyze + codegen::{name}, {lines} lines"),
            samples(30, || {
                let analysis = srtr_core::analyze(black_box(&big));
                let machine = analysis.runnable().expect("checks clean");
                black_box(codegen::generate(lang, machine, &source).ok());
            }),
            target,
        );
    }

    if let Err(why) = fig3_step() {
        println!("generated C++, fig3 step: skipped: {why}");
    }
}

/// Builds and runs the C++ driver; `Err` says why it could not.
fn fig3_step() -> Result<(), String> {
    let analysis = srtr_core::analyze(FIG3);
    let machine = analysis.runnable().expect("fig3 checks clean");
    let elements: Vec<TraceElement> = RUN1
        .lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| serde_json::from_str(l).expect("run1.jsonl is a valid trace"))
        .collect();
    let params = machine.param_values();
    let expected: Vec<String> = elements
        .iter()
        .map(|e| match eval::step(machine, &params, e) {
            Ok(s) => machine.state(s).name.clone(),
            Err(_) => format!("{} (error)", e.state),
        })
        .collect();

    let dir = std::env::temp_dir().join(format!("srtr-bench-codegen-{}", std::process::id()));
    std::fs::create_dir_all(&dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    let header =
        codegen::cpp(machine, &Source::of("attacker.rsm", FIG3, None)).expect("fig3 generates");
    let write = |name: &str, text: &str| {
        std::fs::write(dir.join(name), text)
            .map_err(|e| format!("cannot write {}: {e}", dir.join(name).display()))
    };
    write("attacker.hpp", &header)?;
    write("driver.cpp", &driver(machine, &elements))?;
    let result = build_and_run(&dir, &expected);
    let _ = std::fs::remove_dir_all(&dir);
    result
}

fn build_and_run(dir: &Path, expected: &[String]) -> Result<(), String> {
    let exe = dir.join("driver");
    let built = Command::new("g++")
        .args(["-std=c++17", "-O2", "-Wall", "-Wextra", "-Werror", "-o"])
        .arg(&exe)
        .arg(dir.join("driver.cpp"))
        .output()
        .map_err(|e| format!("g++ not found ({e})"))?;
    if !built.status.success() {
        return Err(format!(
            "g++ failed:\n{}",
            String::from_utf8_lossy(&built.stderr)
        ));
    }
    let ran = Command::new(&exe)
        .output()
        .map_err(|e| format!("cannot run the driver: {e}"))?;
    let out = String::from_utf8_lossy(&ran.stdout);
    if !ran.status.success() {
        return Err(format!("the driver failed: {out}"));
    }
    let mut lines = out.lines();
    let ns = lines.next().unwrap_or_default();
    let states: Vec<&str> = lines.collect();
    assert_eq!(
        states, expected,
        "the generated C++ must return the evaluator's states"
    );
    let ns: f64 = ns
        .trim()
        .parse()
        .map_err(|_| format!("the driver printed {ns:?}, not ns a step"))?;
    let verdict = if ns <= 100.0 { "ok" } else { "OVER TARGET" };
    println!(
        "generated C++ (g++ -O2), fig3 step over run1.jsonl   {ns:>8.1} ns a step   ({STEPS} steps, {} elements; target 100 ns: {verdict})",
        expected.len()
    );
    Ok(())
}

/// The C++ driver: the elements as `Inputs`/`Vars`/`State` arrays, then
/// `STEPS` calls cycling over them, timed with `std::chrono`. A compiler
/// barrier in the loop keeps g++ from hoisting the calls out of it. It
/// prints ns a step, then the state of each element.
fn driver(machine: &Machine, elements: &[TraceElement]) -> String {
    let m = &machine.name;
    let n = elements.len();
    let mut fill = String::new();
    for (k, e) in elements.iter().enumerate() {
        let _ = writeln!(fill, "  states[{k}] = *{m}::parse(\"{}\");", e.state);
        for (field, slots, values) in [
            ("inputs", &machine.inputs, &e.inputs),
            ("vars", &machine.vars, &e.vars),
        ] {
            for slot in slots {
                let value = match (values.get(&slot.name), &slot.ty) {
                    (Some(TraceValue::Num(x)), _) => format!("{x:?}"),
                    (Some(TraceValue::Bool(b)), _) => b.to_string(),
                    (Some(TraceValue::Vec2([x, y])), _) => format!("srtr::Vec2{{{x:?}, {y:?}}}"),
                    (_, Type::Vec2) => "srtr::Vec2{0.0, 0.0}".to_owned(),
                    _ => "{}".to_owned(),
                };
                let _ = writeln!(fill, "  {field}[{k}].{} = {value};", slot.name);
            }
        }
    }
    format!(
        r#"#include <chrono>
#include <cstdio>
#include "attacker.hpp"

static {m}::Inputs inputs[{n}];
static {m}::Vars vars[{n}];
static {m}::State states[{n}];

int main() {{
{fill}  const {m}::Params params;
  unsigned long sum = 0;
  const auto start = std::chrono::steady_clock::now();
  for (unsigned long i = 0; i < {STEPS}UL; ++i) {{
    const unsigned long k = i % {n}UL;
    const {m}::Result r = {m}::transition(states[k], inputs[k], vars[k], params);
    sum += static_cast<unsigned long>(r.state) + (r.ok ? 0UL : 100UL);
    asm volatile("" ::: "memory");
  }}
  const auto end = std::chrono::steady_clock::now();
  const double ns = std::chrono::duration<double, std::nano>(end - start).count();
  std::printf("%.2f\n", ns / {STEPS}.0);
  for (unsigned long k = 0; k < {n}UL; ++k) {{
    const {m}::Result r = {m}::transition(states[k], inputs[k], vars[k], params);
    std::printf(r.ok ? "%s\n" : "%s (error)\n", {m}::name(r.state));
  }}
  return sum == 0 ? 0 : 0;
}}
"#
    )
}
