//! `srtr codegen` and `[codegen]` of srtr.toml from the built binary: what
//! it refuses, `codegen-stale` in `srtr check`, and `srtr repair --write`
//! regenerating the files. That the code behaves as the machine is
//! tests/codegen_diff.rs's.

mod common;

use std::path::Path;

use common::{fig3_copy, srtr, stderr, stdout};

fn path(p: &Path) -> &str {
    p.to_str().expect("a UTF-8 path")
}

fn with_codegen(name: &str) -> std::path::PathBuf {
    let dir = fig3_copy(name);
    let toml = dir.join("srtr.toml");
    let mut text = std::fs::read_to_string(&toml).expect("srtr.toml");
    text.push_str("\n[codegen]\ncpp = \"include/attacker.hpp\"\npython = \"attacker.py\"\n");
    std::fs::write(&toml, text).expect("write srtr.toml");
    dir
}

fn codes(dir: &Path) -> Vec<String> {
    let output = srtr(&["check", path(dir), "--format", "json"]);
    let json: serde_json::Value = serde_json::from_slice(&output.stdout).expect("JSON");
    json.as_array()
        .expect("a list")
        .iter()
        .filter(|d| d["severity"] == "error")
        .map(|d| {
            let file = d["file"].as_str().unwrap_or_default();
            let name = Path::new(file).file_name().unwrap_or_default();
            format!("{}:{} {}", name.to_string_lossy(), d["line"], d["code"]).replace('"', "")
        })
        .collect()
}

#[test]
fn ros_names_come_from_deploy_names() {
    let output = srtr(&["codegen", "samples/ros2", "--lang", "cpp"]);
    assert_eq!(output.status.code(), Some(0), "{}", stderr(&output));
    let code = stdout(&output);
    assert!(
        code.contains("if (std::strcmp(name, \"maxDist\") == 0) return \"kick.max_dist\";"),
        "{code}"
    );
    assert!(
        !code.contains("\"viewAng\") == 0"),
        "viewAng keeps its name"
    );
    let output = srtr(&["codegen", "samples/ros2", "--lang", "python"]);
    assert!(stdout(&output).contains("\"maxDist\": \"kick.max_dist\""));
}

/// The generated `Params.from_node` against a node with rclpy's parameter
/// API (`has_parameter`, `declare_parameter`, `get_parameter(..).value`):
/// a parameter the node already has (from a launch file's YAML, by its ROS
/// name) is read, every other one is declared with the machine's value.
#[test]
fn python_params_come_from_an_rclpy_node() {
    let dir = tempfile::tempdir().expect("a temporary folder");
    let module = dir.path().join("attacker.py");
    let output = srtr(&[
        "codegen",
        "samples/ros2",
        "--lang",
        "python",
        "-o",
        path(&module),
    ]);
    assert_eq!(output.status.code(), Some(0), "{}", stderr(&output));
    let script = r#"
import sys
sys.path.insert(0, sys.argv[1])
import attacker

class Parameter:
    def __init__(self, value):
        self.value = value

class Node:
    """rclpy.node.Node's parameter calls: declaring one twice raises."""
    def __init__(self, given):
        self.values = dict(given)
        self.declared = []
    def has_parameter(self, name):
        return name in self.values
    def declare_parameter(self, name, value):
        if name in self.values:
            raise RuntimeError("ParameterAlreadyDeclaredException: " + name)
        self.values[name] = value
        self.declared.append(name)
        return Parameter(value)
    def get_parameter(self, name):
        return Parameter(self.values[name])

node = Node({"kick.max_dist": 95})
params = attacker.Attacker.Params.from_node(node)
defaults = attacker.Attacker.Params()
print(params.maxDist, type(params.maxDist).__name__)
print(sorted(node.declared))
print(params.aimMargin == defaults.aimMargin, params.viewAng == defaults.viewAng)
again = attacker.Attacker.Params.from_node(node)
print(again.maxDist)
"#;
    let run = common::python3()
        .args(["-c", script, path(dir.path())])
        .output()
        .expect("python3 runs");
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let printed = String::from_utf8_lossy(&run.stdout);
    let lines: Vec<&str> = printed.lines().collect();
    assert_eq!(lines[0], "95.0 float", "{printed}");
    assert!(
        lines[1].contains("'kick.aim_margin'")
            && lines[1].contains("'kick.timeout'")
            && lines[1].contains("'viewAng'")
            && !lines[1].contains("max_dist"),
        "{printed}"
    );
    assert_eq!(lines[2], "True True", "{printed}");
    assert_eq!(lines[3], "95.0", "declared once, read again: {printed}");
}

#[test]
fn reserved_names_and_broken_machines_are_refused() {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("codegen-refused");
    std::fs::create_dir_all(&dir).expect("scratch folder");
    let machine = dir.join("m.rsm");
    std::fs::write(
        &machine,
        "machine M {\n  states A;\n  input new: num;\n  transition {\n    if (new > 1) { return A; }\n  }\n}\n",
    )
    .expect("write");
    let output = srtr(&["codegen", path(&machine), "--lang", "cpp"]);
    assert_eq!(output.status.code(), Some(1));
    assert!(
        stderr(&output).contains("C++ reserves the name of input `new`; rename it in the machine"),
        "{}",
        stderr(&output)
    );
    // Python takes it: inputs are keys of a dict there.
    let output = srtr(&["codegen", path(&machine), "--lang", "python"]);
    assert_eq!(output.status.code(), Some(0), "{}", stderr(&output));

    std::fs::write(
        &machine,
        "machine M {\n  states A;\n  transition { return B; }\n}\n",
    )
    .expect("write");
    let output = srtr(&["codegen", path(&machine), "--lang", "cpp"]);
    assert_eq!(output.status.code(), Some(1));
    assert!(
        stderr(&output).contains("unknown state `B`"),
        "{}",
        stderr(&output)
    );

    let output = srtr(&["codegen", "samples/fig3", "--lang", "rust"]);
    assert_eq!(output.status.code(), Some(2));
    let output = srtr(&[
        "codegen",
        "samples/fig3",
        "--lang",
        "cpp",
        "-o",
        path(&dir.join("no/such/folder/a.hpp")),
    ]);
    assert_eq!(output.status.code(), Some(2));
    assert!(
        stderr(&output).contains("cannot write the code"),
        "{}",
        stderr(&output)
    );
}

#[test]
fn check_reports_stale_code_and_repair_write_regenerates_it() {
    let dir = with_codegen("codegen-stale");
    // Neither file exists yet.
    assert_eq!(
        codes(&dir),
        [
            "srtr.toml:15 violated-correction",
            "srtr.toml:19 codegen-stale",
            "srtr.toml:20 codegen-stale"
        ]
    );
    std::fs::create_dir_all(dir.join("include")).expect("include/");
    let header = dir.join("include/attacker.hpp");
    let module = dir.join("attacker.py");
    for (lang, file) in [("cpp", &header), ("python", &module)] {
        let output = srtr(&["codegen", path(&dir), "--lang", lang, "-o", path(file)]);
        assert_eq!(output.status.code(), Some(0), "{}", stderr(&output));
    }
    assert_eq!(codes(&dir), ["srtr.toml:15 violated-correction"]);
    // An edit by hand is drift from the machine.
    let mut edited = std::fs::read_to_string(&module).expect("module");
    edited.push_str("# tuned on the robot\n");
    std::fs::write(&module, edited).expect("write");
    let output = srtr(&["check", path(&dir)]);
    assert_eq!(output.status.code(), Some(1));
    assert!(
        stdout(&output).contains(
            "error[codegen-stale]: `attacker.py` is not what `srtr codegen` writes for attacker.rsm now"
        ),
        "{}",
        stdout(&output)
    );
    // The repair writes the machine and both files; then all is clean.
    std::fs::remove_file(&header).expect("remove the header");
    let output = srtr(&["repair", path(&dir), "--write"]);
    assert_eq!(output.status.code(), Some(0), "{}", stderr(&output));
    let report = stdout(&output);
    assert!(report.contains("regenerated"), "{report}");
    assert!(codes(&dir).is_empty(), "{:?}", codes(&dir));
    let rsm = std::fs::read_to_string(dir.join("attacker.rsm")).expect("machine");
    assert!(rsm.contains("param maxDist = 80.0"), "{rsm}");
    for (lang, file) in [("cpp", &header), ("python", &module)] {
        let output = srtr(&["codegen", path(&dir), "--lang", lang]);
        assert_eq!(output.stdout, std::fs::read(file).expect("regenerated"));
    }
}

#[test]
fn codegen_entries_are_checked_like_every_project_path() {
    let dir = fig3_copy("codegen-keys");
    let toml = dir.join("srtr.toml");
    let base = std::fs::read_to_string(&toml).expect("srtr.toml");
    std::fs::write(&toml, format!("{base}\n[codegen]\nrust = \"a.rs\"\n")).expect("write");
    let output = srtr(&["check", path(&dir)]);
    assert_eq!(output.status.code(), Some(1));
    assert!(
        stdout(&output)
            .contains("unknown key `rust` in `[codegen]`; expected one of `cpp`, `python`"),
        "{}",
        stdout(&output)
    );
    std::fs::write(&toml, format!("{base}\n[codegen]\ncpp = \"\"\n")).expect("write");
    let output = srtr(&["check", path(&dir)]);
    assert_eq!(output.status.code(), Some(1));
    assert!(
        stdout(&output).contains("`cpp` of `[codegen]`"),
        "{}",
        stdout(&output)
    );
    std::fs::write(
        &toml,
        format!("{base}\n[codegen]\ncpp = \"../../../../../../../../tmp/x.hpp\"\n"),
    )
    .expect("write");
    let output = srtr(&["check", path(&dir)]);
    assert_eq!(output.status.code(), Some(1));
    assert!(
        stdout(&output).contains("is outside"),
        "{}",
        stdout(&output)
    );
}
