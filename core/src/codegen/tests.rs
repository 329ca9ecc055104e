//! Generator tests: what the generated code says and refuses. That it
//! behaves as the evaluator is the differential test's job
//! (`tests/codegen_diff.rs`), which compiles and runs it.

use super::*;

const FIG3: &str = include_str!("../../../samples/fig3/attacker.rsm");

fn fig3() -> Machine {
    let analysis = crate::analyze(FIG3);
    analysis.runnable().expect("fig3 runs").clone()
}

fn source() -> Source<'static> {
    Source {
        file: "attacker.rsm",
        text: FIG3,
        ros_names: [("maxDist".to_owned(), "kick.max_dist".to_owned())].into(),
    }
}

#[test]
fn the_header_names_the_file_and_the_hash_of_its_text() {
    let machine = fig3();
    let hash = format!("{:016x}", fnv1a64(FIG3));
    for lang in [Lang::Cpp, Lang::Python] {
        let code = generate(lang, &machine, &source()).expect("generates");
        let first = code.lines().next().unwrap_or_default();
        assert!(
            first.contains("attacker.rsm") && first.contains(&hash),
            "{first}"
        );
    }
}

#[test]
fn fnv1a64_is_the_standard_one() {
    assert_eq!(fnv1a64(""), 0xcbf2_9ce4_8422_2325);
    assert_eq!(fnv1a64("a"), 0xaf63_dc4c_8601_ec8c);
}

#[test]
fn cpp_has_the_api_of_the_spec() {
    let code = cpp(&fig3(), &source()).expect("generates");
    for piece in [
        "namespace Attacker {",
        "enum class State { START, GOTO, KICK, END };",
        "  double maxDist = 80.0;  // in [0.0, 500.0]",
        "  /// Largest aim error at which the robot may kick.",
        "static const char* ros_name(const char* name) {",
        "if (std::strcmp(name, \"maxDist\") == 0) return \"kick.max_dist\";",
        "inline Result transition(State state, const Inputs& in, const Vars& var, const Params& param) {",
        "inline std::optional<State> parse(const char* name) {",
        "inline const char* name(State s) {",
        "[[maybe_unused]] const srtr::Vec2 relLoc = machine.vec(detail::sub(in.ballLoc, in.robotLoc));",
        "} else if (state == State::GOTO) {",
    ] {
        assert!(code.contains(piece), "missing {piece:?} in\n{code}");
    }
}

#[test]
fn python_has_the_api_of_the_spec() {
    let code = python(&fig3(), &source()).expect("generates");
    for piece in [
        "class Attacker:",
        "    class Params:",
        "def __init__(self, *, aimMargin=0.06283185307179587, maxDist=80.0, viewAng=0.5235987755982988, kickTimeout=2.0):",
        "            #: Largest aim error at which the robot may kick.",
        "_ROS_NAMES = {\"maxDist\": \"kick.max_dist\"}",
        "def from_node(cls, node):",
        "def transition(state, inputs=None, vars=None, params=None):",
        "relLoc = _vsub(ballLoc, robotLoc)",
        "elif (state == \"GOTO\"):",
    ] {
        assert!(code.contains(piece), "missing {piece:?} in\n{code}");
    }
}

#[test]
fn reserved_names_are_refused_with_what_they_name() {
    let text = "machine M {\n  states A;\n  input new: num;\n  param lambda = 1;\n  transition {\n    if (new > lambda) { return A; }\n  }\n}\n";
    let analysis = crate::analyze(text);
    let machine = analysis.runnable().expect("runs");
    let error = cpp(machine, &Source::default()).expect_err("refused");
    assert_eq!(
        error.to_string(),
        "C++ reserves the name of input `new`; rename it in the machine"
    );
    let error = python(machine, &Source::default()).expect_err("refused");
    assert_eq!(
        error.to_string(),
        "Python reserves the name of parameter `lambda`; rename it in the machine"
    );
}

#[test]
fn comments_cannot_end_in_code() {
    // A lone carriage return ends a line in both languages, and a trailing
    // backslash continues a C++ comment onto the next line.
    // (A machine cannot hold a lone carriage return: `line-endings`.)
    let text = "/// Ends in a backslash \\\nmachine M {\n  states A;\n  /// back\\slash \"\"\" \\\n  param k = 1;\n  transition {\n    if (k > 0) { return A; }\n  }\n}\n";
    let analysis = crate::analyze(text);
    let machine = analysis.runnable().expect("runs");
    let source = Source {
        file: "odd\\\rname\"\"\".rsm\\",
        text,
        ros_names: Default::default(),
    };
    let code = cpp(machine, &source).expect("generates");
    for line in code.lines().filter(|l| l.trim_start().starts_with("//")) {
        assert!(!line.ends_with('\\') && !line.contains('\r'), "{line:?}");
    }
    assert!(code.contains("  /// back\\slash \"\"\"\n"), "{code}");
    let code = python(machine, &source).expect("generates");
    assert!(!code.contains('\r'));
    // The module docstring closes where it should: after its last line.
    let docstring = code.split("\"\"\"").nth(1).unwrap_or_default();
    assert!(
        docstring.ends_with("(raised as EvalError).\n"),
        "{docstring}"
    );
    assert!(docstring.contains("Ends in a backslash"), "{docstring}");
}
