//! The generated code behaves as `srtr eval`, bit for bit (SPEC §9).
//!
//! Machines (every sample, and 3,000 random ones from the
//! evaluator's generator: lets, nested branches, every builtin, run-time
//! errors) are generated as C++ and as Python; the C++ is compiled with the
//! real g++ in parts of 300 machines side by side (and the first part again
//! with FMA contraction allowed, and with clang++ when there is one) and
//! the Python run with the real python3, and each is fed the same rows: a state, the inputs and
//! vars and the parameters, every double as its bits. Each answers the
//! next state and whether it failed, which must be what the evaluator
//! answers. The rows are the samples' trace elements (which `srtr eval`
//! also runs, checked against the evaluator), random elements, and
//! elements moved onto and next to every threshold: for each number of a
//! row, the two adjacent doubles between which the evaluator's answer
//! changes, found by bisection, and their neighbours.
//!
//! A missing compiler or interpreter fails the test: scripts/test installs
//! both.

mod common;

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use proptest::prelude::*;
use proptest::strategy::ValueTree;
use proptest::test_runner::TestRunner;
use srtr_core::codegen;
use srtr_core::eval::{self, Env, Value};
use srtr_core::machine::{Machine, StateId};
use srtr_core::types::Type;

/// One machine under test, renamed so that many share a program.
struct Case {
    /// Where it came from, for failure messages.
    origin: String,
    text: String,
    machine: Machine,
    rows: Vec<Row>,
}

#[derive(Clone, Debug)]
struct Row {
    env: Env,
    params: Vec<f64>,
}

/// `text` with its machine renamed to `name` (at the name's span), checked.
fn renamed(text: &str, name: &str) -> Option<(String, Machine)> {
    let analysis = srtr_core::analyze(text);
    let machine = analysis.runnable()?;
    let span = machine.name_span;
    let text = format!("{}{name}{}", &text[..span.start], &text[span.end..]);
    let analysis = srtr_core::analyze(&text);
    let machine = analysis.runnable()?.clone();
    Some((text, machine))
}

/// What the evaluator says: `next 1`, or `given 0` on an error.
fn expected(machine: &Machine, row: &Row) -> String {
    match eval::next_state(machine, &row.params, &row.env) {
        Ok(next) => format!("{} 1", next.0),
        Err(_) => format!("{} 0", row.env.state.0),
    }
}

fn outcome(machine: &Machine, row: &Row) -> Option<StateId> {
    eval::next_state(machine, &row.params, &row.env).ok()
}

/// A row as the drivers read it: the case's index, the state's, then every
/// input, var and parameter in declaration order, a double as the decimal
/// of its bits, a vec2 as two, a bool as 0 or 1.
fn encode(index: usize, row: &Row) -> String {
    let mut line = format!("{index} {}", row.env.state.0);
    for value in row.env.inputs.iter().chain(&row.env.vars) {
        match value {
            Value::Num(x) => {
                let _ = write!(line, " {}", x.to_bits());
            }
            Value::Vec2(v) => {
                let _ = write!(line, " {} {}", v.x.to_bits(), v.y.to_bits());
            }
            Value::Bool(b) => {
                let _ = write!(line, " {}", u8::from(*b));
            }
            Value::State(s) => {
                let _ = write!(line, " {}", s.0);
            }
        }
    }
    for p in &row.params {
        let _ = write!(line, " {}", p.to_bits());
    }
    line
}

// ---------------------------------------------------------------------------
// Thresholds.

/// The doubles in order, as unsigned integers: adjacent doubles are
/// adjacent integers (-0.0 and 0.0 too).
fn key(x: f64) -> u64 {
    let bits = x.to_bits();
    if bits >> 63 == 1 {
        !bits
    } else {
        bits | 1 << 63
    }
}

fn unkey(k: u64) -> f64 {
    f64::from_bits(if k >> 63 == 1 { k & !(1 << 63) } else { !k })
}

/// A number of a row that can move: a parameter, or a coordinate of a
/// numeric input or var.
#[derive(Clone, Copy)]
enum Coord {
    Param(usize),
    Slot { var: bool, index: usize, y: bool },
}

fn coords(row: &Row) -> Vec<Coord> {
    let mut out: Vec<Coord> = (0..row.params.len()).map(Coord::Param).collect();
    for (var, values) in [(false, &row.env.inputs), (true, &row.env.vars)] {
        for (index, value) in values.iter().enumerate() {
            match value {
                Value::Num(_) => out.push(Coord::Slot {
                    var,
                    index,
                    y: false,
                }),
                Value::Vec2(_) => {
                    out.push(Coord::Slot {
                        var,
                        index,
                        y: false,
                    });
                    out.push(Coord::Slot {
                        var,
                        index,
                        y: true,
                    });
                }
                Value::Bool(_) | Value::State(_) => {}
            }
        }
    }
    out
}

fn get(row: &Row, c: Coord) -> f64 {
    match c {
        Coord::Param(i) => row.params[i],
        Coord::Slot { var, index, y } => {
            let values = if var { &row.env.vars } else { &row.env.inputs };
            match values[index] {
                Value::Num(x) => x,
                Value::Vec2(v) if y => v.y,
                Value::Vec2(v) => v.x,
                Value::Bool(_) | Value::State(_) => 0.0,
            }
        }
    }
}

fn set(row: &Row, c: Coord, x: f64) -> Row {
    let mut row = row.clone();
    match c {
        Coord::Param(i) => row.params[i] = x,
        Coord::Slot { var, index, y } => {
            let values = if var {
                &mut row.env.vars
            } else {
                &mut row.env.inputs
            };
            match &mut values[index] {
                Value::Num(v) => *v = x,
                Value::Vec2(v) if y => v.y = x,
                Value::Vec2(v) => v.x = x,
                Value::Bool(_) | Value::State(_) => {}
            }
        }
    }
    row
}

/// Rows on and next to every threshold of `row`'s numbers: for each, the
/// adjacent doubles between which the evaluator's answer changes (at most
/// `per_coord` of them), and the doubles beside those.
fn threshold_rows(machine: &Machine, row: &Row, per_coord: usize) -> Vec<Row> {
    let mut out = Vec::new();
    for c in coords(row) {
        let here = get(row, c);
        let mut candidates: Vec<f64> = vec![
            -1e6, -1000.0, -100.0, -10.0, -3.0, -1.0, -0.5, -0.1, -0.0, 0.0, 0.1, 0.5, 1.0, 3.0,
            10.0, 100.0, 1000.0, 1e6, here,
        ];
        for factor in [0.5, 0.9, 0.99, 0.999, 1.001, 1.01, 1.1, 2.0] {
            candidates.push(here * factor);
        }
        candidates.retain(|x| x.is_finite());
        candidates.sort_by_key(|x| key(*x));
        candidates.dedup_by_key(|x| key(*x));
        let outcomes: Vec<Option<StateId>> = candidates
            .iter()
            .map(|x| outcome(machine, &set(row, c, *x)))
            .collect();
        let mut found = 0;
        for i in 1..candidates.len() {
            if outcomes[i] == outcomes[i - 1] || found == per_coord {
                continue;
            }
            found += 1;
            let (mut lo, mut hi) = (key(candidates[i - 1]), key(candidates[i]));
            let low_outcome = outcomes[i - 1];
            while hi - lo > 1 {
                let mid = lo + (hi - lo) / 2;
                if outcome(machine, &set(row, c, unkey(mid))) == low_outcome {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            for k in [lo - 1, lo, hi, hi + 1] {
                let x = unkey(k);
                if x.is_finite() {
                    out.push(set(row, c, x));
                }
            }
        }
    }
    out
}

// ---------------------------------------------------------------------------
// The samples.

/// Every sample project's machine and the elements of all its traces,
/// checked against `srtr eval --format json` on the way.
fn sample_cases() -> Vec<Case> {
    let root = common::root();
    let mut projects: Vec<PathBuf> = std::fs::read_dir(root.join("samples"))
        .expect("samples/")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.join("srtr.toml").is_file())
        .collect();
    projects.sort();
    assert!(projects.len() >= 5, "samples: {projects:?}");
    let mut cases = Vec::new();
    for project in projects {
        let opened = srtr_core::session::open(&project)
            .unwrap_or_else(|e| panic!("open {}: {e}", project.display()));
        let machine = opened.machine().expect("the sample runs");
        let values = machine.param_values();
        let mut rows = Vec::new();
        let names: Vec<String> = opened.session.trace_names().map(str::to_owned).collect();
        assert!(!names.is_empty(), "{} has traces", project.display());
        for name in names {
            let mut trace_rows = Vec::new();
            let mut lines = Vec::new();
            opened
                .session
                .walk(&name, &mut |element| {
                    let env = eval::bind(machine, element).expect("sample elements bind");
                    let row = Row {
                        env,
                        params: values.clone(),
                    };
                    let line = match eval::next_state(machine, &values, &row.env) {
                        Ok(next) => serde_json::json!({
                            "t": element.t, "state": element.state,
                            "next": machine.state(next).name,
                        }),
                        Err(_) => serde_json::json!({"t": element.t, "state": element.state}),
                    };
                    lines.push(line);
                    trace_rows.push(row);
                    Ok(())
                })
                .expect("walk the sample trace");
            assert!(!trace_rows.is_empty(), "{name} has elements");
            // `srtr eval` answers what the evaluator answers.
            let project_arg = project.to_str().expect("UTF-8 path");
            let output = common::srtr(&["eval", project_arg, "--trace", &name, "--format", "json"]);
            let json: serde_json::Value =
                serde_json::from_slice(&output.stdout).expect("srtr eval's JSON");
            let got = json.as_array().expect("a list");
            assert_eq!(got.len(), lines.len(), "{project_arg} {name}");
            for (got, want) in got.iter().zip(&lines) {
                if want.get("next").is_some() {
                    assert_eq!(got, want, "{project_arg} {name}");
                } else {
                    assert_eq!(got["t"], want["t"]);
                    assert!(got.get("error").is_some(), "{got}");
                }
            }
            for (i, row) in trace_rows.iter().enumerate() {
                rows.push(row.clone());
                if i % 25 == 0 {
                    rows.extend(threshold_rows(machine, row, 3));
                }
            }
        }
        cases.push(Case {
            origin: project.display().to_string(),
            text: opened.source.clone(),
            machine: machine.clone(),
            rows,
        });
    }
    cases
}

// ---------------------------------------------------------------------------
// Random machines: the evaluator's generator (core/src/eval/tests.rs).

fn leaf_num(lets: bool) -> impl Strategy<Value = String> {
    let mut names = vec![
        "x", "y", "k", "j", "0", "1", "2.5", "1e308", "pi", "v.x", "w.y",
    ];
    if lets {
        names.extend(["a", "a", "a"]);
    }
    prop::sample::select(names).prop_map(str::to_owned)
}

fn leaf_vec(lets: bool) -> impl Strategy<Value = String> {
    let mut names = vec!["v", "w", "vec2(x, k)"];
    if lets {
        names.extend(["u", "u"]);
    }
    prop::sample::select(names).prop_map(str::to_owned)
}

fn leaf_bool() -> impl Strategy<Value = String> {
    prop::sample::select(vec!["on", "true", "state == A", "state != B", "x < k"])
        .prop_map(str::to_owned)
}

type Typed = (
    BoxedStrategy<String>,
    BoxedStrategy<String>,
    BoxedStrategy<String>,
);

/// Well-typed expressions of each type, `depth` deep at most.
fn typed(depth: u32, lets: bool) -> Typed {
    if depth == 0 {
        return (
            leaf_num(lets).boxed(),
            leaf_vec(lets).boxed(),
            leaf_bool().boxed(),
        );
    }
    let (n, v, b) = typed(depth - 1, lets);
    let unary = [
        "abs",
        "sin",
        "cos",
        "tan",
        "exp",
        "atan",
        "floor",
        "ceil",
        "angle_mod",
        "sqrt",
        "ln",
        "asin",
        "acos",
    ];
    let num = prop_oneof![
        2 => n.clone(),
        1 => n.clone().prop_map(|a| format!("-({a})")),
        3 => (n.clone(), prop::sample::select(vec!["+", "-", "*", "/"]), n.clone())
            .prop_map(|(a, op, b)| format!("({a} {op} {b})")),
        2 => (prop::sample::select(unary.to_vec()), n.clone())
            .prop_map(|(f, a)| format!("{f}({a})")),
        1 => (prop::sample::select(vec!["min", "max", "atan2"]), n.clone(), n.clone())
            .prop_map(|(f, a, b)| format!("{f}({a}, {b})")),
        1 => (n.clone(), n.clone(), n.clone())
            .prop_map(|(a, b, c)| format!("clamp({a}, {b}, {c})")),
        1 => v.clone().prop_map(|a| format!("norm({a})")),
        1 => (prop::sample::select(vec!["dot", "cross", "dist"]), v.clone(), v.clone())
            .prop_map(|(f, a, b)| format!("{f}({a}, {b})")),
        1 => (v.clone(), prop::sample::select(vec!["x", "y"]))
            .prop_map(|(a, axis)| format!("({a}).{axis}")),
    ]
    .boxed();
    let vec = prop_oneof![
        2 => v.clone(),
        1 => v.clone().prop_map(|a| format!("-({a})")),
        2 => (v.clone(), prop::sample::select(vec!["+", "-"]), v.clone())
            .prop_map(|(a, op, b)| format!("({a} {op} {b})")),
        1 => (n.clone(), v.clone()).prop_map(|(a, b)| format!("({a} * {b})")),
        1 => (v.clone(), n.clone()).prop_map(|(a, b)| format!("({a} * {b})")),
        1 => (v.clone(), n.clone()).prop_map(|(a, b)| format!("({a} / {b})")),
        1 => (n.clone(), n.clone()).prop_map(|(a, b)| format!("vec2({a}, {b})")),
    ]
    .boxed();
    let boolean = prop_oneof![
        2 => b.clone(),
        1 => b.clone().prop_map(|a| format!("!({a})")),
        2 => (b.clone(), prop::sample::select(vec!["&&", "||"]), b.clone())
            .prop_map(|(a, op, c)| format!("({a} {op} {c})")),
        3 => (n.clone(), prop::sample::select(vec!["<", "<=", ">", ">=", "==", "!="]), n)
            .prop_map(|(a, op, c)| format!("({a} {op} {c})")),
        1 => (b.clone(), prop::sample::select(vec!["==", "!="]), b)
            .prop_map(|(a, op, c)| format!("(({a}) {op} ({c}))")),
    ]
    .boxed();
    (num, vec, boolean)
}

fn program() -> impl Strategy<Value = String> {
    let (a, u, _) = typed(3, false);
    let (num, vec, boolean) = typed(3, true);
    (a, u, boolean.clone(), boolean, num, vec).prop_map(|(a, u, c, d, e, f)| {
        format!(
            "/// A random machine.\nmachine M {{\n  states A, B, C;\n  input x: num;\n  input y: num;\n  input v: vec2;\n  input w: vec2;\n  var on: bool;\n  param k = 2;\n  param j = -1;\n  transition {{\n    let a = {a};\n    let u = {u};\n    if ({c}) {{\n      let s = state;\n      if ({d}) {{ return s; }}\n      return B;\n    }}\n    if ({e} > 1 && norm({f}) >= 0) {{ return C; }}\n    if (on || y + j + k + a + u.x + v.y + w.x + x < 0) {{ return A; }}\n  }}\n}}\n"
        )
    })
}

fn number() -> impl Strategy<Value = f64> {
    prop_oneof![
        prop::sample::select(vec![0.0, -0.0, 1.0, -1.0, 0.5, 2.0, 1e300, -1e300, 1e-310]),
        -10.0f64..10.0,
    ]
}

/// As many as the evaluator's reference test draws (core/src/eval/tests.rs).
const RANDOM_MACHINES: usize = 3000;
const ROWS_PER_MACHINE: usize = 24;
const THRESHOLD_ROWS_FROM: usize = 4;

fn random_cases() -> Vec<Case> {
    let mut runner = TestRunner::deterministic();
    let programs = program();
    let row = (0u32..3, prop::array::uniform8(number()), any::<bool>());
    let mut cases = Vec::new();
    let mut draws = 0;
    while cases.len() < RANDOM_MACHINES {
        draws += 1;
        assert!(
            draws < RANDOM_MACHINES * 20,
            "the generator gives runnable machines"
        );
        let text = programs.new_tree(&mut runner).expect("a draw").current();
        let Some((text, machine)) = renamed(&text, "M") else {
            continue;
        };
        let mut rows = Vec::new();
        for i in 0..ROWS_PER_MACHINE {
            let (state, [x, y, vx, vy, wx, wy, k, j], on) =
                row.new_tree(&mut runner).expect("a row").current();
            let row = Row {
                env: Env {
                    state: StateId(state),
                    inputs: vec![
                        Value::Num(x),
                        Value::Num(y),
                        Value::Vec2(nalgebra::Vector2::new(vx, vy)),
                        Value::Vec2(nalgebra::Vector2::new(wx, wy)),
                    ],
                    vars: vec![Value::Bool(on)],
                },
                params: vec![k, j],
            };
            if i < THRESHOLD_ROWS_FROM {
                rows.extend(threshold_rows(&machine, &row, 2));
            }
            rows.push(row);
        }
        cases.push(Case {
            origin: format!("random machine {}", cases.len()),
            text,
            machine,
            rows,
        });
    }
    cases
}

// ---------------------------------------------------------------------------
// The drivers.

/// How many machines one C++ translation unit includes: the parts compile
/// side by side, and the compilers that check only the first part (see
/// [`differential`]) compile this many.
const CASES_PER_PART: usize = 300;

/// The C++ driver as translation units: `part{k}.cpp` includes the headers
/// of its cases and defines `run_part{k}`, which answers one row; `main.cpp`
/// reads the rows on stdin and answers each with `next ok`, calling the
/// first `SRTR_PARTS` parts. A header included by several units must link,
/// as it does in a robot's program of several files.
fn cpp_driver(cases: &[Case], names: &[String]) -> Vec<(String, String)> {
    const PRELUDE: &str = "#include <cstdint>\n#include <cstdio>\n#include <cstring>\n#include <istream>\n\n\
         [[maybe_unused]] static double num(std::istream& s) {\n  unsigned long long bits = 0;\n  s >> bits;\n  double x;\n  std::memcpy(&x, &bits, sizeof x);\n  return x;\n}\n\
         [[maybe_unused]] static bool boolean(std::istream& s) {\n  int b = 0;\n  s >> b;\n  return b != 0;\n}\n\
         [[maybe_unused]] static srtr::Vec2 vec(std::istream& s) {\n  const double x = num(s);\n  const double y = num(s);\n  return srtr::Vec2{x, y};\n}\n\n";
    let mut files = Vec::new();
    let parts = cases.len().div_ceil(CASES_PER_PART).max(1);
    for part in 0..parts {
        let range = part * CASES_PER_PART..((part + 1) * CASES_PER_PART).min(cases.len());
        let mut out = String::new();
        for name in &names[range.clone()] {
            let _ = writeln!(out, "#include \"{name}.hpp\"");
        }
        out.push_str(PRELUDE);
        for (case, name) in cases[range.clone()].iter().zip(&names[range.clone()]) {
            let m = &case.machine;
            let _ = writeln!(out, "static void run_{name}(std::istream& s, int state) {{");
            let _ = writeln!(
                out,
                "  {name}::Inputs in;\n  {name}::Vars var;\n  {name}::Params param;"
            );
            for (what, slots) in [("in", &m.inputs), ("var", &m.vars)] {
                for slot in slots {
                    let reader = match slot.ty {
                        Type::Vec2 => "vec",
                        Type::Bool => "boolean",
                        Type::Num | Type::State | Type::Error => "num",
                    };
                    let _ = writeln!(out, "  {what}.{} = {reader}(s);", slot.name);
                }
            }
            for param in &m.params {
                let _ = writeln!(out, "  param.{} = num(s);", param.name);
            }
            let _ = writeln!(
                out,
                "  const {name}::Result r = {name}::transition(static_cast<{name}::State>(state), in, var, param);\n  \
                 std::printf(\"%d %d\\n\", static_cast<int>(r.state), r.ok ? 1 : 0);\n}}\n"
            );
        }
        let _ = writeln!(
            out,
            "bool run_part{part}(int machine, std::istream& s, int state);\n\
             bool run_part{part}(int machine, std::istream& s, int state) {{\n  switch (machine) {{"
        );
        for (i, name) in range.clone().zip(&names[range.clone()]) {
            let _ = writeln!(out, "    case {i}: run_{name}(s, state); return true;");
        }
        out.push_str("    default: return false;\n  }\n}\n");
        files.push((format!("part{part}.cpp"), out));
    }
    let mut main = String::from(
        "#include <cstdio>\n#include <iostream>\n#include <sstream>\n#include <string>\n\n",
    );
    for part in 0..parts {
        let _ = writeln!(
            main,
            "#if SRTR_PARTS > {part}\nbool run_part{part}(int machine, std::istream& s, int state);\n#endif"
        );
    }
    main.push_str(
        "\nint main() {\n  std::string line;\n  while (std::getline(std::cin, line)) {\n    std::istringstream s(line);\n    int machine = 0, state = 0;\n    s >> machine >> state;\n    bool answered = false;\n",
    );
    for part in 0..parts {
        let _ = writeln!(
            main,
            "#if SRTR_PARTS > {part}\n    answered = answered || run_part{part}(machine, s, state);\n#endif"
        );
    }
    main.push_str("    if (!answered) std::printf(\"? 0\\n\");\n  }\n  return 0;\n}\n");
    files.push(("main.cpp".to_owned(), main));
    files
}

/// A Python program that imports every case's module and answers each row
/// on stdin with `next ok`.
fn python_driver(cases: &[Case], names: &[String]) -> String {
    let mut out = String::from(
        "import struct\nimport sys\n\nsys.path.insert(0, sys.argv[1])\n\n\
         def num(it):\n    return struct.unpack('<d', struct.pack('<Q', int(next(it))))[0]\n\n\
         def vec(it):\n    x = num(it)\n    return [x, num(it)]\n\n\
         def boolean(it):\n    return next(it) == '1'\n\nCASES = []\n",
    );
    for (case, name) in cases.iter().zip(names) {
        let m = &case.machine;
        let slots = |slots: &[srtr_core::machine::Slot]| -> String {
            slots
                .iter()
                .map(|s| {
                    let reader = match s.ty {
                        Type::Vec2 => "vec",
                        Type::Bool => "boolean",
                        Type::Num | Type::State | Type::Error => "num",
                    };
                    format!("({:?}, {reader}), ", s.name)
                })
                .collect()
        };
        let params: String = m.params.iter().map(|p| format!("{:?}, ", p.name)).collect();
        let _ = writeln!(
            out,
            "import {name}\nCASES.append(({name}.{name}, [{}], [{}], [{params}]))",
            slots(&m.inputs),
            slots(&m.vars)
        );
    }
    out.push_str(
        "\nout = []\nfor line in sys.stdin:\n    tokens = line.split()\n    machine, state = int(tokens[0]), int(tokens[1])\n    \
         it = iter(tokens[2:])\n    cls, inputs, vars_, params = CASES[machine]\n    \
         i = {name: read(it) for name, read in inputs}\n    v = {name: read(it) for name, read in vars_}\n    \
         p = cls.Params()\n    for name in params:\n        setattr(p, name, num(it))\n    \
         try:\n        nxt = cls.transition(cls.STATES[state], inputs=i, vars=v, params=p)\n        \
         out.append('%d 1' % cls.STATES.index(nxt))\n    except cls.EvalError:\n        out.append('%d 0' % state)\n\
         sys.stdout.write('\\n'.join(out) + ('\\n' if out else ''))\n",
    );
    out
}

fn run_with_input(mut command: Command, input: &str, what: &str) -> String {
    let mut child = command
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| panic!("run {what} (scripts/test installs it): {e}"));
    let mut stdin = child.stdin.take().expect("stdin");
    let input = input.to_owned();
    let writer = std::thread::spawn(move || {
        use std::io::Write;
        stdin.write_all(input.as_bytes()).expect("write the rows");
    });
    let output = child.wait_with_output().expect("wait");
    writer.join().expect("the writer");
    assert!(
        output.status.success(),
        "{what} failed: {}",
        String::from_utf8_lossy(&output.stderr)
    );
    String::from_utf8(output.stdout).expect("UTF-8 answers")
}

/// Generates, compiles and runs every case in both languages and compares
/// each row's answers with the evaluator's.
fn differential(label: &str, cases: &[Case]) {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("codegen-diff-{label}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch folder");
    let names: Vec<String> = (0..cases.len()).map(|i| format!("{label}{i}")).collect();
    let mut renamed_cases = Vec::new();
    for (case, name) in cases.iter().zip(&names) {
        let (text, machine) = renamed(&case.text, name).expect("renames");
        let source = codegen::Source {
            file: "case.rsm",
            text: &text,
            ros_names: Default::default(),
        };
        let cpp =
            codegen::cpp(&machine, &source).unwrap_or_else(|e| panic!("{}: {e}", case.origin));
        let python =
            codegen::python(&machine, &source).unwrap_or_else(|e| panic!("{}: {e}", case.origin));
        std::fs::write(dir.join(format!("{name}.hpp")), cpp).expect("write the header");
        std::fs::write(dir.join(format!("{name}.py")), python).expect("write the module");
        renamed_cases.push(Case {
            origin: case.origin.clone(),
            text,
            machine,
            rows: Vec::new(),
        });
    }
    let mut input = String::new();
    let mut want = Vec::new();
    let mut whose = Vec::new();
    for (i, case) in cases.iter().enumerate() {
        for row in &case.rows {
            input.push_str(&encode(i, row));
            input.push('\n');
            want.push(expected(&renamed_cases[i].machine, row));
            whose.push((i, row));
        }
    }
    let units = cpp_driver(&renamed_cases, &names);
    for (file, text) in &units {
        std::fs::write(dir.join(file), text).expect("driver");
    }
    std::fs::write(dir.join("driver.py"), python_driver(&renamed_cases, &names)).expect("driver");

    // Python, which takes as long as the compilers, answers meanwhile.
    let python = std::thread::spawn({
        let dir = dir.clone();
        let input = input.clone();
        move || {
            let mut python = common::python3();
            python.arg(dir.join("driver.py")).arg(&dir);
            run_with_input(python, &input, "python3")
        }
    });

    // (compiler, flags, every part or only the first): the first checks
    // every case; the others, the first part's cases.
    let mut compilers = vec![("g++", vec!["-O1", "-ffp-contract=off"], true)];
    // The header must keep its own arithmetic unfused whatever the build
    // says: the same program with contraction allowed, on a CPU with FMA.
    if cfg!(target_arch = "x86_64") {
        compilers.push(("g++", vec!["-O2", "-ffp-contract=fast", "-mfma"], false));
    }
    if Command::new("clang++").arg("--version").output().is_ok() {
        compilers.push(("clang++", vec!["-O1"], false));
    }
    let parts = units.len() - 1;
    for (n, (compiler, flags, all)) in compilers.iter().enumerate() {
        let used = if *all { parts } else { 1 };
        let sources: Vec<String> = (0..used)
            .map(|k| format!("part{k}.cpp"))
            .chain(["main.cpp".to_owned()])
            .collect();
        let objects = compile_side_by_side(&dir, compiler, flags, used, &sources, n);
        let binary = dir.join(format!("driver{n}"));
        let output = Command::new(compiler)
            .arg("-o")
            .arg(&binary)
            .args(&objects)
            .output()
            .unwrap_or_else(|e| panic!("run {compiler}: {e}"));
        assert!(
            output.status.success(),
            "{compiler} cannot link the generated code:\n{}",
            String::from_utf8_lossy(&output.stderr)
        );
        // The rows of the parts compiled: a prefix, as rows go by case.
        let rows = if *all {
            want.len()
        } else {
            whose
                .iter()
                .take_while(|(case, _)| *case < CASES_PER_PART)
                .count()
        };
        let input: String = input.lines().take(rows).flat_map(|l| [l, "\n"]).collect();
        let got = run_with_input(Command::new(&binary), &input, "the C++ driver");
        compare(
            &format!("{compiler} {flags:?}"),
            &got,
            &want[..rows],
            &whose[..rows],
            &renamed_cases,
        );
    }
    let got = python.join().expect("the Python run");
    compare("python3", &got, &want, &whose, &renamed_cases);
}

/// Compiles `sources` of `dir` to objects, as many at a time as there are
/// cores, and returns the objects' paths. Warnings are errors.
fn compile_side_by_side(
    dir: &Path,
    compiler: &str,
    flags: &[&str],
    parts: usize,
    sources: &[String],
    n: usize,
) -> Vec<PathBuf> {
    let objects: Vec<PathBuf> = sources
        .iter()
        .map(|source| dir.join(format!("{source}.{n}.o")))
        .collect();
    let next = std::sync::atomic::AtomicUsize::new(0);
    let workers = std::thread::available_parallelism().map_or(2, |n| n.get());
    std::thread::scope(|scope| {
        for _ in 0..workers.min(sources.len()) {
            scope.spawn(|| {
                loop {
                    let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                    let Some(source) = sources.get(i) else { break };
                    let output = Command::new(compiler)
                        .args(["-std=c++17", "-Wall", "-Wextra", "-Werror"])
                        .args(flags)
                        .arg(format!("-DSRTR_PARTS={parts}"))
                        .arg("-c")
                        .arg("-o")
                        .arg(&objects[i])
                        .arg(dir.join(source))
                        .output()
                        .unwrap_or_else(|e| {
                            panic!("run {compiler} (scripts/test installs g++): {e}")
                        });
                    assert!(
                        output.status.success(),
                        "{compiler} {flags:?} refuses the generated code ({source}):\n{}",
                        String::from_utf8_lossy(&output.stderr)
                    );
                }
            });
        }
    });
    objects
}

fn compare(what: &str, got: &str, want: &[String], whose: &[(usize, &Row)], cases: &[Case]) {
    let got: Vec<&str> = got.lines().collect();
    assert_eq!(got.len(), want.len(), "{what}: one answer per row");
    let wrong: Vec<usize> = (0..want.len()).filter(|&i| got[i] != want[i]).collect();
    if let Some(&first) = wrong.first() {
        let (case, row) = whose[first];
        panic!(
            "{what}: {} of {} rows differ from the evaluator; the first, of {}:\n{}\nrow {row:?}\nevaluator: {}, generated code: {}",
            wrong.len(),
            want.len(),
            cases[case].origin,
            cases[case].text,
            want[first],
            got[first]
        );
    }
}

#[test]
fn the_samples_generate_code_that_runs_as_srtr_eval() {
    let cases = sample_cases();
    let rows: usize = cases.iter().map(|c| c.rows.len()).sum();
    assert!(rows > 1000, "{rows} rows");
    differential("S", &cases);
}

#[test]
fn random_machines_generate_code_that_runs_as_the_evaluator() {
    let cases = random_cases();
    differential("R", &cases);
}

#[test]
fn generated_code_has_no_warning_and_behaves_on_fig3_by_hand() {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("codegen-fig3");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch folder");
    let header = dir.join("attacker.hpp");
    let module = dir.join("attacker.py");
    for (lang, file) in [("cpp", &header), ("python", &module)] {
        let output = common::srtr(&[
            "codegen",
            "samples/fig3",
            "--lang",
            lang,
            "-o",
            file.to_str().expect("UTF-8"),
        ]);
        assert_eq!(output.status.code(), Some(0), "{}", common::stderr(&output));
        let printed = common::srtr(&["codegen", "samples/fig3", "--lang", lang]);
        assert_eq!(
            printed.stdout,
            std::fs::read(file).expect("written"),
            "-o writes what stdout shows"
        );
    }
    std::fs::write(
        dir.join("main.cpp"),
        r#"#include "attacker.hpp"
#include <cstdio>
int main() {
  Attacker::Params p;
  Attacker::Inputs in;
  in.ballLoc = {30, 40};
  in.robotLoc = {0, 0};
  in.robotAng = 0;
  in.targetAng = 0.05235987755982988;
  in.time = 5;
  Attacker::Vars v;
  v.lastKick = 2;
  v.timeInKick = 0;
  Attacker::Result r = Attacker::transition(Attacker::State::GOTO, in, v, p);
  std::printf("%s %d\n", Attacker::name(r.state), r.ok ? 1 : 0);
  p.maxDist = 80.01;
  r = Attacker::transition(Attacker::State::GOTO, in, v, p);
  std::printf("%s %d\n", Attacker::name(r.state), r.ok ? 1 : 0);
  in.time = std::nan("");
  r = Attacker::transition(Attacker::State::GOTO, in, v, p);
  std::printf("%s %d\n", Attacker::name(r.state), r.ok ? 1 : 0);
  std::printf("%s %s\n", Attacker::Params::ros_name("maxDist"), Attacker::parse("KICK") == Attacker::State::KICK ? "parsed" : "not parsed");
  std::printf("%s\n", Attacker::parse("DANCE").has_value() ? "parsed" : "not parsed");
}
"#,
    )
    .expect("main.cpp");
    let binary = dir.join("main");
    let output = Command::new("g++")
        .args([
            "-std=c++17",
            "-Wall",
            "-Wextra",
            "-Werror",
            "-Wpedantic",
            "-Wshadow",
            "-O2",
            "-o",
        ])
        .arg(&binary)
        .arg(dir.join("main.cpp"))
        .output()
        .expect("run g++ (scripts/test installs it)");
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let output = Command::new(&binary).output().expect("run");
    assert_eq!(
        String::from_utf8_lossy(&output.stdout),
        "GOTO 1\nKICK 1\nGOTO 0\nmaxDist parsed\nnot parsed\n"
    );
    let output = common::python3()
        .arg("-c")
        .arg(
            "import sys\nsys.path.insert(0, sys.argv[1])\nfrom attacker import Attacker\n\
             p = Attacker.Params()\n\
             i = {'ballLoc': [30, 40], 'robotLoc': (0, 0), 'robotAng': 0, 'targetAng': 0.05235987755982988, 'time': 5}\n\
             v = {'lastKick': 2, 'timeInKick': 0}\n\
             print(Attacker.transition('GOTO', inputs=i, vars=v, params=p))\n\
             print(Attacker.transition('GOTO', inputs=i, vars=v, params=Attacker.Params(maxDist=80.01)))\n\
             try:\n    Attacker.transition('GOTO', inputs={}, vars=v)\nexcept Attacker.EvalError as e:\n    print(e)\n\
             print(Attacker.Params.ros_name('maxDist'))\n",
        )
        .arg(&dir)
        .output()
        .expect("run python3 (scripts/test installs it)");
    assert_eq!(
        String::from_utf8_lossy(&output.stdout),
        "GOTO\nKICK\nthe trace element has no input `ballLoc`\nmaxDist\n",
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
}
