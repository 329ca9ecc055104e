//! `srtr check` as the pre-commit and CI gate: recorded corrections
//! evaluated with the current parameters, in every output format.

mod common;

use common::{arg, root, srtr, stdout};

fn scratch(name: &str) -> std::path::PathBuf {
    common::fig3_copy(&format!("check_gate_{name}"))
}

#[test]
fn the_unrepaired_sample_violates_its_correction() {
    let output = srtr(&["check", "samples/fig3"]);
    assert_eq!(output.status.code(), Some(1));
    let out = stdout(&output);
    assert!(
        out.contains("error[violated-correction]: correction violated: at run1 t=5 the machine returns `GOTO`, not `KICK`"),
        "{out}"
    );
    assert!(out.contains("samples/fig3/srtr.toml:15:10"), "{out}");
    assert!(
        out.contains("the correction says: should have kicked"),
        "{out}"
    );
    assert!(
        out.contains("checked 1 file and 1 project (1 correction): 1 error"),
        "{out}"
    );
    // --exit-zero reports the same and exits 0.
    let output = srtr(&["check", "samples/fig3", "--exit-zero"]);
    assert_eq!(output.status.code(), Some(0));
    assert!(stdout(&output).contains("violated-correction"));
}

#[test]
fn after_the_repair_the_gate_passes_and_a_later_change_fails_it() {
    let dir = scratch("repaired");
    let output = srtr(&["repair", arg(&dir), "--write"]);
    assert_eq!(output.status.code(), Some(0), "{}", stdout(&output));
    let output = srtr(&["check", arg(&dir)]);
    assert_eq!(output.status.code(), Some(0), "{}", stdout(&output));
    assert!(stdout(&output).contains("(1 correction): no problems found"));

    // Someone lowers maxDist again: the recorded correction breaks.
    let machine = dir.join("attacker.rsm");
    let text = std::fs::read_to_string(&machine).expect("read");
    std::fs::write(&machine, text.replace("maxDist = 80.01", "maxDist = 79")).expect("write");
    let output = srtr(&["check", arg(&dir.join("srtr.toml")), "--format", "json"]);
    assert_eq!(output.status.code(), Some(1));
    let json: Vec<serde_json::Value> = serde_json::from_slice(&output.stdout).expect("JSON");
    let errors: Vec<_> = json.iter().filter(|d| d["severity"] == "error").collect();
    assert_eq!(errors.len(), 1, "{json:?}");
    assert_eq!(errors[0]["code"], "violated-correction");
    assert_eq!(errors[0]["line"], 15);
    assert_eq!(errors[0]["column"], 10);
    assert!(
        errors[0]["file"]
            .as_str()
            .expect("file")
            .ends_with("srtr.toml")
    );
}

#[test]
fn github_annotations_point_at_the_correction() {
    let output = srtr(&["check", "samples/fig3", "--format", "github"]);
    assert_eq!(output.status.code(), Some(1));
    let out = stdout(&output);
    assert!(
        out.lines().any(|l| l
            == "::error file=samples/fig3/srtr.toml,line=15,col=10,endLine=15,endColumn=16,title=srtr violated-correction::correction violated: at run1 t=5 the machine returns `GOTO`, not `KICK`"),
        "{out}"
    );
    assert!(
        out.lines()
            .any(|l| l.starts_with("::notice file=samples/fig3/attacker.rsm,line=19")),
        "{out}"
    );
}

#[test]
fn sarif_has_stable_rule_ids_and_locations() {
    let output = srtr(&["check", "samples/fig3", "--format", "sarif"]);
    assert_eq!(output.status.code(), Some(1));
    let sarif: serde_json::Value = serde_json::from_slice(&output.stdout).expect("JSON");
    assert_eq!(sarif["version"], "2.1.0");
    let run = &sarif["runs"][0];
    assert_eq!(run["tool"]["driver"]["name"], "srtr");
    let rules = run["tool"]["driver"]["rules"].as_array().expect("rules");
    let results = run["results"].as_array().expect("results");
    let violated = results
        .iter()
        .find(|r| r["ruleId"] == "violated-correction")
        .expect("the violated correction");
    assert_eq!(violated["level"], "error");
    let index = violated["ruleIndex"].as_u64().expect("index") as usize;
    assert_eq!(rules[index]["id"], "violated-correction");
    let location = &violated["locations"][0]["physicalLocation"];
    assert_eq!(
        location["artifactLocation"]["uri"],
        "samples/fig3/srtr.toml"
    );
    assert_eq!(location["region"]["startLine"], 15);
    assert_eq!(location["region"]["startColumn"], 10);
    let note = results
        .iter()
        .find(|r| r["ruleId"] == "unrepairable-parameter")
        .expect("the note");
    assert_eq!(note["level"], "note");
}

#[test]
fn project_problems_are_diagnostics_at_their_line() {
    let dir = scratch("broken");
    let toml = std::fs::read_to_string(dir.join("srtr.toml")).expect("read");
    std::fs::write(dir.join("srtr.toml"), toml.replace("t = 5", "t = 42")).expect("write");
    let output = srtr(&["check", arg(&dir), "--format", "json"]);
    assert_eq!(output.status.code(), Some(1));
    let json: Vec<serde_json::Value> = serde_json::from_slice(&output.stdout).expect("JSON");
    let errors: Vec<_> = json.iter().filter(|d| d["severity"] == "error").collect();
    assert_eq!(errors.len(), 1, "{json:?}");
    assert_eq!(errors[0]["code"], "invalid-project");
    assert_eq!(errors[0]["line"], 14);
    let message = errors[0]["message"].as_str().expect("message");
    assert!(message.contains("has no t 42"), "{message}");

    // An unreadable trace is reported on its [traces] entry.
    std::fs::write(dir.join("srtr.toml"), &toml).expect("write");
    std::fs::write(
        dir.join("traces/run1.jsonl"),
        "{\"t\": 0, \"state\": \"START\"}\nnot json\n",
    )
    .expect("write");
    let output = srtr(&["check", arg(&dir), "--format", "json"]);
    assert_eq!(output.status.code(), Some(1));
    let json: Vec<serde_json::Value> = serde_json::from_slice(&output.stdout).expect("JSON");
    let errors: Vec<_> = json.iter().filter(|d| d["severity"] == "error").collect();
    assert_eq!(errors.len(), 1, "{json:?}");
    assert_eq!(errors[0]["line"], 10);
    let message = errors[0]["message"].as_str().expect("message");
    assert!(message.contains("cannot read trace `run1`"), "{message}");
    assert!(message.contains("run1.jsonl:2:"), "{message}");
}

/// The codes of the errors in a JSON report.
fn error_codes(output: &std::process::Output) -> Vec<String> {
    let json: Vec<serde_json::Value> = serde_json::from_slice(&output.stdout).expect("JSON");
    json.iter()
        .filter(|d| d["severity"] == "error")
        .map(|d| d["code"].as_str().expect("code").to_owned())
        .collect()
}

#[test]
fn a_machine_with_errors_is_reported_once_and_its_corrections_wait() {
    let dir = scratch("machine_errors");
    let machine = dir.join("attacker.rsm");
    let text = std::fs::read_to_string(&machine).expect("read");
    std::fs::write(&machine, text.replace("return KICK;", "return KIKC;")).expect("write");
    let output = srtr(&["check", arg(&dir), "--format", "json"]);
    assert_eq!(output.status.code(), Some(1));
    assert_eq!(
        error_codes(&output),
        ["unknown-name", "unchecked-corrections"]
    );
}

/// The gate never passes a machine it could not check: named by its
/// srtr.toml alone, the project's broken machine is reported and fails it.
#[test]
fn a_project_named_by_its_file_checks_its_machine_too() {
    let dir = scratch("named_by_file");
    let machine = dir.join("attacker.rsm");
    let text = std::fs::read_to_string(&machine).expect("read");
    let broken = text.replace("param kickTimeout = 2;", "param kickTimeout = ;");
    assert_ne!(broken, text);
    std::fs::write(&machine, broken).expect("write");

    let output = srtr(&["check", arg(&dir.join("srtr.toml"))]);
    let out = stdout(&output);
    assert_eq!(output.status.code(), Some(1), "{out}");
    assert!(out.contains("error[syntax-error]"), "{out}");
    assert!(out.contains("attacker.rsm:"), "{out}");
    assert!(
        out.contains(
            "error[unchecked-corrections]: the 1 correction was not checked: \
             the machine `attacker.rsm` has errors"
        ),
        "{out}"
    );
    assert!(
        out.contains("checked 1 file and 1 project (0 corrections): 2 errors"),
        "{out}"
    );

    // The intact machine, named the same way, is checked with it, once.
    std::fs::write(&machine, &text).expect("write");
    let output = srtr(&["check", arg(&dir.join("srtr.toml")), arg(&machine)]);
    let out = stdout(&output);
    assert_eq!(output.status.code(), Some(1), "{out}");
    assert!(
        out.contains("checked 1 file and 1 project (1 correction): 1 error"),
        "{out}"
    );
}

#[test]
fn a_machine_outside_the_checked_folder_is_checked_with_its_project() {
    let dir = scratch("outside");
    std::fs::create_dir_all(dir.join("machines")).expect("mkdir");
    std::fs::create_dir_all(dir.join("project")).expect("mkdir");
    let text = std::fs::read_to_string(dir.join("attacker.rsm")).expect("read");
    std::fs::write(
        dir.join("machines/attacker.rsm"),
        text.replace("param kickTimeout = 2;", "param kickTimeout = ;"),
    )
    .expect("write");
    std::fs::remove_file(dir.join("attacker.rsm")).expect("rm");
    std::fs::rename(dir.join("traces"), dir.join("project/traces")).expect("mv");
    let project = std::fs::read_to_string(dir.join("srtr.toml")).expect("read");
    std::fs::write(
        dir.join("project/srtr.toml"),
        project.replace(
            "machine = \"attacker.rsm\"",
            "machine = \"../machines/attacker.rsm\"",
        ),
    )
    .expect("write");
    std::fs::remove_file(dir.join("srtr.toml")).expect("rm");

    let output = srtr(&["check", arg(&dir.join("project")), "--format", "json"]);
    assert_eq!(output.status.code(), Some(1), "{}", stdout(&output));
    assert_eq!(
        error_codes(&output),
        ["syntax-error", "unchecked-corrections"]
    );
}

#[test]
fn pre_commit_hook_is_declared() {
    let hooks =
        std::fs::read_to_string(root().join(".pre-commit-hooks.yaml")).expect("the hook file");
    assert!(hooks.contains("id: srtr-check"), "{hooks}");
    assert!(hooks.contains("entry: srtr check"), "{hooks}");
    assert!(hooks.contains("pass_filenames: false"), "{hooks}");
    // The default hook installs the wheel (pyproject.toml depends on it);
    // the other runs the srtr on PATH. scripts/release-test runs both.
    let hook = |id: &str| {
        hooks
            .split("\n- ")
            .find(|block| block.starts_with(&format!("id: {id}\n")))
            .unwrap_or_else(|| panic!("no hook {id}: {hooks}"))
            .to_owned()
    };
    assert!(hook("srtr-check").contains("language: python"), "{hooks}");
    assert!(
        hook("srtr-check-system").contains("language: system"),
        "{hooks}"
    );
    let pyproject = std::fs::read_to_string(root().join("pyproject.toml")).expect("pyproject.toml");
    assert!(
        pyproject.contains(&format!("\"srtr=={}\"", env!("CARGO_PKG_VERSION"))),
        "{pyproject}"
    );
    // `files` is an alternation of literal suffixes: it matches every file a
    // project reads, so that a commit changing one runs the gate.
    let pattern = hooks
        .lines()
        .find_map(|line| line.trim().strip_prefix("files: ("))
        .and_then(|rest| rest.strip_suffix(")$"))
        .expect("a `files: (…)$` pattern");
    let suffixes: Vec<String> = pattern.split('|').map(|s| s.replace("\\.", ".")).collect();
    for file in [
        "attacker.rsm",
        "srtr.toml",
        "traces/run1.jsonl",
        "traces/run1.mcap",
        "bags/run1/run1_0.mcap",
        "bags/run1/run1_0.db3",
        "bags/run1/run1_0.mcap.zstd",
        "bags/run1/run1_0.db3.zstd",
        "bags/run1/metadata.yaml",
        "config/attacker.yaml",
        "config/attacker.yml",
    ] {
        assert!(
            suffixes
                .iter()
                .any(|suffix| file.ends_with(suffix.as_str())),
            "the hook does not run for {file}: {pattern}"
        );
    }
}

/// A colcon workspace: the package's machine under `src/`, and the copies
/// that `colcon build --symlink-install` and a user's scratch folder make
/// of it. Each machine is reported once, from `src/`.
#[test]
fn a_colcon_workspace_reports_each_machine_once() {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("check_gate_colcon");
    let _ = std::fs::remove_dir_all(&dir);
    let broken = "machine M { states A; start A; transition { return Z; } }\n";
    let package = dir.join("src/striker/config");
    for folder in [
        package.clone(),
        dir.join("build/striker/config"),
        dir.join("install/striker/share/striker/config"),
        dir.join("log/latest_build/striker"),
        dir.join("scratch"),
        dir.join("src/vendored/old"),
        dir.join("src/striker/.cache"),
    ] {
        std::fs::create_dir_all(&folder).expect("mkdir");
        std::fs::write(folder.join("striker.rsm"), broken).expect("write");
    }
    // colcon marks its own output; `install/` is left unmarked here, as an
    // older colcon or a hand-made install leaves it.
    std::fs::write(dir.join("build/COLCON_IGNORE"), "").expect("write");
    std::fs::write(dir.join("log/COLCON_IGNORE"), "").expect("write");
    std::fs::write(dir.join("src/vendored/COLCON_IGNORE"), "").expect("write");
    // Not a Git repository: the .gitignore still counts.
    std::fs::write(dir.join(".gitignore"), "/scratch/\n[broken-glob\n").expect("write");

    let output = srtr(&["check", "--format", "json", arg(&dir)]);
    assert_eq!(output.status.code(), Some(1), "{}", stdout(&output));
    let json: Vec<serde_json::Value> = serde_json::from_slice(&output.stdout).expect("JSON");
    let mut files: Vec<&str> = json
        .iter()
        .filter(|d| d["severity"] == "error")
        .map(|d| d["file"].as_str().expect("file"))
        .collect();
    files.dedup();
    assert_eq!(files.len(), 1, "{json:?}");
    assert!(
        files[0].ends_with("src/striker/config/striker.rsm"),
        "{files:?}"
    );

    // Named on the command line, an ignored file is checked all the same.
    let copy = dir.join("scratch/striker.rsm");
    let output = srtr(&["check", "--format", "json", arg(&copy)]);
    assert_eq!(output.status.code(), Some(1), "{}", stdout(&output));
}
