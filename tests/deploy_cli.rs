//! Deployed parameters end to end (SPEC §6.1), on the binary: `srtr check`
//! reports drift between the `.rsm` and the ROS 2 parameters file at both
//! places, `srtr repair --write` rewrites both (and nothing else of either),
//! `--diff` shows both, and `srtr params --format ros2` prints such a file.
//!
//! Every test works on its own copy of `tests/fixtures/deploy` (the fig3
//! attacker bound to `config/attacker.yaml`).

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use serde_json::Value;

const YAML: &str = "config/attacker.yaml";

/// A fresh copy of the fixture project under the target's scratch folder.
fn project(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("deploy_cli_{name}"));
    let _ = std::fs::remove_dir_all(&dir);
    common::copy_dir(&common::root().join("tests/fixtures/deploy"), &dir);
    dir
}

/// `srtr ARGS…` run in `dir`, so that paths show relative to it.
fn srtr_in(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_srtr"))
        .args(args)
        .current_dir(dir)
        .env("NO_COLOR", "1")
        .output()
        .expect("the srtr binary runs")
}

fn both(output: &Output) -> String {
    format!(
        "status {:?}\n--- stdout\n{}--- stderr\n{}",
        output.status.code(),
        common::stdout(output),
        common::stderr(output)
    )
}

fn read(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap_or_else(|e| panic!("read {}: {e}", path.display()))
}

/// The fixture's `file` with `from` replaced by `to` (once, and it must be
/// there).
fn edit(dir: &Path, file: &str, from: &str, to: &str) {
    let path = dir.join(file);
    let text = read(&path);
    assert!(text.contains(from), "{from:?} in {file}");
    std::fs::write(&path, text.replacen(from, to, 1)).expect("writes");
}

#[test]
fn check_reports_drift_at_the_yaml_value_and_at_the_rsm_parameter() {
    let dir = project("check_human");
    edit(&dir, YAML, "max_dist: 80.0", "max_dist: 79.5");
    let output = srtr_in(&dir, &["check", "."]);
    assert_eq!(output.status.code(), Some(1), "{}", both(&output));
    let out = common::stdout(&output);
    let at_yaml = "error[param-drift]: deployed `kick.max_dist` is 79.5, but `maxDist` is 80 in attacker.rsm:18:19\n  \
                   ┌─ config/attacker.yaml:8:22\n  \
                   │\n\
                   8 │     kick: {max_dist: 79.5, timeout: 2.0}   # metres, seconds\n  \
                   │                      ^^^^ the machine has 80\n";
    assert!(out.contains(at_yaml), "{out}");
    let at_rsm = "error[param-drift]: `maxDist` is 80, but the deployed `kick.max_dist` is 79.5 in config/attacker.yaml:8:22\n   \
                  ┌─ attacker.rsm:18:19\n   \
                  │\n\
                  18 │   param maxDist = 80 in [0, 500];     // optional physical bounds\n   \
                  │                   ^^ the robot loads 79.5\n";
    assert!(out.contains(at_rsm), "{out}");
    // The correction of the fixture is violated too: three errors.
    assert!(
        out.contains("checked 1 file and 1 project (1 correction): 3 errors"),
        "{out}"
    );
}

#[test]
fn check_json_has_one_drift_diagnostic_per_place() {
    let dir = project("check_json");
    edit(
        &dir,
        YAML,
        "aimMargin: 0.06283185307179587",
        "aimMargin: 0.07",
    );
    let output = srtr_in(&dir, &["check", "srtr.toml", "--format", "json"]);
    assert_eq!(output.status.code(), Some(1), "{}", both(&output));
    let all: Vec<Value> = serde_json::from_slice(&output.stdout).expect("JSON");
    let drift: Vec<&Value> = all.iter().filter(|d| d["code"] == "param-drift").collect();
    assert_eq!(
        drift,
        [
            &serde_json::json!({
                "file": "attacker.rsm",
                "line": 17,
                "column": 21,
                "end_line": 17,
                "end_column": 28,
                "severity": "error",
                "code": "param-drift",
                "message": "`aimMargin` is 0.06283185307179587, but the deployed `aimMargin` is 0.07 in config/attacker.yaml:9:16"
            }),
            &serde_json::json!({
                "file": "config/attacker.yaml",
                "line": 9,
                "column": 16,
                "end_line": 9,
                "end_column": 20,
                "severity": "error",
                "code": "param-drift",
                "message": "deployed `aimMargin` is 0.07, but `aimMargin` is 0.06283185307179587 in attacker.rsm:17:21"
            }),
        ]
    );
}

#[test]
fn a_file_that_agrees_has_no_drift_and_deploy_problems_are_reported_where_they_are() {
    let dir = project("check_clean");
    let output = srtr_in(&dir, &["check", ".", "--format", "json"]);
    let all: Vec<Value> = serde_json::from_slice(&output.stdout).expect("JSON");
    assert!(
        all.iter()
            .all(|d| d["code"] != "param-drift" && d["code"] != "invalid-project"),
        "{all:?}"
    );
    edit(&dir, "srtr.toml", "\"kick.timeout\"", "\"kick.time_out\"");
    // Not bound: `[deploy.names]` gives kickTimeout another name.
    edit(
        &dir,
        YAML,
        "speed: 1.5",
        "speed: 1.5\n    kickTimeout: soon",
    );
    let output = srtr_in(&dir, &["check", ".", "--format", "json"]);
    assert_eq!(output.status.code(), Some(1), "{}", both(&output));
    let all: Vec<Value> = serde_json::from_slice(&output.stdout).expect("JSON");
    let invalid: Vec<String> = all
        .iter()
        .filter(|d| d["code"] == "invalid-project")
        .map(|d| {
            format!(
                "{}:{}:{}: {}",
                d["file"].as_str().unwrap_or(""),
                d["line"],
                d["column"],
                d["message"].as_str().unwrap_or("")
            )
        })
        .collect();
    assert_eq!(
        invalid,
        [
            "srtr.toml:18:15: `kick.time_out` is not a parameter of node `attacker` in config/attacker.yaml; did you mean `kick.timeout`?"
        ]
    );
}

#[test]
fn repair_write_rewrites_the_rsm_and_only_the_bound_yaml_scalar() {
    let dir = project("write");
    let rsm_before = read(&dir.join("attacker.rsm"));
    let yaml_before = read(&dir.join(YAML));
    let output = srtr_in(&dir, &["repair", ".", "--write", "--format", "json"]);
    assert_eq!(output.status.code(), Some(0), "{}", both(&output));
    let report: Value = serde_json::from_slice(&output.stdout).expect("JSON");
    assert_eq!(report["written"], true);
    assert_eq!(
        report["deployed"],
        serde_json::json!({
            "file": "config/attacker.yaml",
            "written": true,
            "values": [{
                "param": "maxDist", "name": "kick.max_dist", "old": "80.0", "new": "80.01",
                "line": 8, "column": 22,
            }],
        })
    );
    assert_eq!(
        read(&dir.join("attacker.rsm")),
        rsm_before.replacen("maxDist = 80 in", "maxDist = 80.01 in", 1)
    );
    assert_eq!(
        read(&dir.join(YAML)),
        yaml_before.replacen("max_dist: 80.0,", "max_dist: 80.01,", 1)
    );
    // The gate passes and nothing drifts.
    let output = srtr_in(&dir, &["check", "."]);
    assert_eq!(output.status.code(), Some(0), "{}", both(&output));
}

#[test]
fn repair_write_keeps_crlf_tags_and_comments_of_the_yaml() {
    let dir = project("write_crlf");
    // maxDist tagged, on a line of its own, with a comment; CRLF endings.
    let yaml = "# tuned on field B\r\n\
                attacker:\r\n\
                \x20 ros__parameters:\r\n\
                \x20   kick:\r\n\
                \x20     max_dist: !!float 80.0  # metres\r\n\
                \x20     timeout: 2.0\r\n";
    std::fs::write(dir.join(YAML), yaml).expect("writes");
    let output = srtr_in(&dir, &["repair", ".", "--write"]);
    assert_eq!(output.status.code(), Some(0), "{}", both(&output));
    assert!(
        common::stdout(&output).contains("wrote config/attacker.yaml and attacker.rsm"),
        "{}",
        both(&output)
    );
    assert_eq!(
        std::fs::read(dir.join(YAML)).expect("reads"),
        yaml.replacen("!!float 80.0", "!!float 80.01", 1)
            .into_bytes()
    );
}

#[test]
fn repair_diff_shows_both_files_and_writes_nothing() {
    let dir = project("diff");
    let yaml_before = read(&dir.join(YAML));
    let output = srtr_in(&dir, &["repair", ".", "--diff"]);
    assert_eq!(output.status.code(), Some(0), "{}", both(&output));
    let diff = common::stdout(&output);
    assert!(
        diff.contains("--- a/attacker.rsm\n+++ b/attacker.rsm\n"),
        "{diff}"
    );
    assert!(
        diff.contains(
            "--- a/config/attacker.yaml\n+++ b/config/attacker.yaml\n@@ -5,7 +5,7 @@\n \n attacker:\n   ros__parameters:\n-    kick: {max_dist: 80.0, timeout: 2.0}   # metres, seconds\n+    kick: {max_dist: 80.01, timeout: 2.0}   # metres, seconds\n"
        ),
        "{diff}"
    );
    assert_eq!(read(&dir.join(YAML)), yaml_before);
}

#[test]
fn repair_write_refuses_when_the_yaml_cannot_be_bound() {
    let dir = project("unbound");
    edit(&dir, YAML, "max_dist: 80.0", "max_dist: far");
    let rsm_before = read(&dir.join("attacker.rsm"));
    let output = srtr_in(&dir, &["repair", ".", "--write"]);
    assert_eq!(output.status.code(), Some(2), "{}", both(&output));
    assert!(
        common::stderr(&output)
            .contains("config/attacker.yaml:8:22: `kick.max_dist` is `far`, not a finite number"),
        "{}",
        both(&output)
    );
    assert_eq!(read(&dir.join("attacker.rsm")), rsm_before);
    // The report alone still comes, with a warning.
    let output = srtr_in(&dir, &["repair", "."]);
    assert_eq!(output.status.code(), Some(0), "{}", both(&output));
    assert!(
        common::stderr(&output).starts_with("warning: "),
        "{}",
        both(&output)
    );
}

#[test]
fn check_warns_of_values_only_under_a_wildcard_and_of_quoted_numbers() {
    let dir = project("warnings");
    // kick.timeout only under `/**`; kick.max_dist quoted.
    edit(
        &dir,
        YAML,
        "use_sim_time: false",
        "use_sim_time: false\n    kick.timeout: 2.0",
    );
    edit(
        &dir,
        YAML,
        "kick: {max_dist: 80.0, timeout: 2.0}",
        "kick: {max_dist: \"80.0\"}",
    );
    let output = srtr_in(&dir, &["check", ".", "--format", "json"]);
    let all: Vec<Value> = serde_json::from_slice(&output.stdout).expect("JSON");
    let warnings: Vec<String> = all
        .iter()
        .filter(|d| d["severity"] == "warning")
        .map(|d| {
            format!(
                "{}:{}:{} {}: {}",
                d["file"].as_str().unwrap_or("?"),
                d["line"],
                d["column"],
                d["code"].as_str().unwrap_or("?"),
                d["message"].as_str().unwrap_or("?")
            )
        })
        .collect();
    assert_eq!(
        warnings,
        [
            "config/attacker.yaml:9:22 param-quoted: `kick.max_dist` is the string \"80.0\" (quoted), \
             which ROS loads as a string, not a number: it is not bound to the parameter `maxDist` of \
             `Attacker`, and repairs do not rewrite it",
            "config/attacker.yaml:5:19 param-wildcard: `kick.timeout` of node `attacker` is found only \
             under `/**`, which applies to every node it matches: `srtr repair --write` rewrites it for \
             all of them",
        ],
        "{}",
        both(&output)
    );
    // The quoted value is never rewritten as a number: the repair writes
    // the .rsm's maxDist, and the YAML keeps its string.
    let yaml_before = read(&dir.join(YAML));
    let output = srtr_in(&dir, &["repair", ".", "--write"]);
    assert_eq!(output.status.code(), Some(0), "{}", both(&output));
    assert!(
        read(&dir.join("attacker.rsm")).contains("maxDist = 80.01 in"),
        "{}",
        both(&output)
    );
    assert_eq!(read(&dir.join(YAML)), yaml_before);
    // Written plain, it is bound again: drift, and no param-quoted.
    edit(&dir, YAML, "max_dist: \"80.0\"", "max_dist: 80.0");
    let text = both(&srtr_in(&dir, &["check", "."]));
    assert!(text.contains("error[param-drift]"), "{text}");
    assert!(!text.contains("param-quoted"), "{text}");
}

#[test]
fn a_node_in_a_namespace_is_suggested_for_the_plain_name() {
    // The fixture's file has `/**` too, which applies to `attacker`: the
    // node's own section is what is missing.
    let dir = project("namespaced");
    edit(&dir, YAML, "\nattacker:\n", "\n/robot1/attacker:\n");
    let output = srtr_in(&dir, &["check", "."]);
    assert_eq!(output.status.code(), Some(1), "{}", both(&output));
    let text = both(&output);
    assert!(
        text.contains(
            "config/attacker.yaml has no section of node `attacker` (/attacker) of its own, only \
             `/**` for every node; did you mean `node = \"/robot1/attacker\"`?"
        ),
        "{text}"
    );
    assert!(text.contains("srtr.toml:14:8"), "{text}");
}

#[test]
fn params_prints_a_ros2_parameters_file_for_the_node() {
    let dir = project("params");
    let output = srtr_in(&dir, &["params", ".", "--format", "ros2"]);
    assert_eq!(output.status.code(), Some(0), "{}", both(&output));
    assert_eq!(
        common::stdout(&output),
        "# The parameters of Attacker (attacker.rsm), as `srtr params --format ros2` prints them.\n\
         attacker:\n  \
         ros__parameters:\n    \
         aimMargin: 0.06283185307179587\n    \
         kick:\n      \
         max_dist: 80.0\n      \
         timeout: 2.0\n    \
         viewAng: 0.5235987755982988\n"
    );
    // Without `[deploy]`: every node, under the RSM names.
    let output = common::srtr(&["params", "samples/fig3", "--format", "ros2"]);
    let out = common::stdout(&output);
    assert!(
        out.contains(
            "\n/**:\n  ros__parameters:\n    aimMargin: 0.06283185307179587\n    maxDist: 80.0\n"
        ),
        "{out}"
    );
}
