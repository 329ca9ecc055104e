//! ROS 2 recordings as traces (SPEC §5.1), read from bags that srtr did not
//! write: `tests/interop/ros2_bags.py` writes them with the PyPI libraries
//! `rosbags` (rosbag2 MCAP and SQLite3) and `mcap-ros2-support`, and
//! computes the elements srtr must produce by zero-order hold from the
//! values it wrote, not by reading the bag back. Every bad input gets an
//! error naming where, never a panic.

use std::path::{Path, PathBuf};
use std::process::Output;

mod common;

use common::{arg, run};

const SCRIPT: &str = "tests/interop/ros2_bags.py";
const SRTR: &str = env!("CARGO_BIN_EXE_srtr");

/// A fresh folder for one test.
fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("ros2_{name}"));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

/// Writes a recording with `ros2_bags.py write DIR ARGS…` into a fresh
/// folder and returns it.
fn write_bag(name: &str, args: &[&str]) -> PathBuf {
    let dir = scratch(name);
    common::write_ros2_bag(&dir, args);
    dir
}

fn srtr(args: &[&str]) -> Output {
    run(SRTR, args)
}

fn text(output: &Output) -> String {
    format!("{}{}", common::stdout(output), common::stderr(output))
}

fn ok(output: &Output) -> String {
    assert_eq!(output.status.code(), Some(0), "{}", text(output));
    text(output)
}

fn lines(path: &Path) -> Vec<serde_json::Value> {
    std::fs::read_to_string(path)
        .expect("read")
        .lines()
        .map(|line| serde_json::from_str(line).expect("JSON"))
        .collect()
}

/// Whether two JSON values are the same, numbers by value (an `Int32`
/// written as `2` is the number srtr writes as `2.0`).
fn same(a: &serde_json::Value, b: &serde_json::Value) -> bool {
    use serde_json::Value;
    match (a, b) {
        (Value::Number(x), Value::Number(y)) => x.as_f64() == y.as_f64(),
        (Value::Array(x), Value::Array(y)) => {
            x.len() == y.len() && x.iter().zip(y).all(|(x, y)| same(x, y))
        }
        (Value::Object(x), Value::Object(y)) => {
            x.len() == y.len() && x.iter().all(|(k, v)| y.get(k).is_some_and(|w| same(v, w)))
        }
        _ => a == b,
    }
}

/// The exported trace equals `expected.jsonl`: every number exactly, but
/// the heading (a yaw computed from the quaternion) within 1e-12.
fn assert_elements_equal(got: &[serde_json::Value], expected: &[serde_json::Value]) {
    assert_eq!(got.len(), expected.len(), "element count");
    for (got, expected) in got.iter().zip(expected) {
        let t = &expected["t"];
        for key in ["t", "state", "vars", "stamp"] {
            assert!(
                same(&got[key], &expected[key]),
                "{key} at t={t}: {} vs {}",
                got[key],
                expected[key]
            );
        }
        let (got_inputs, inputs) = (
            got["inputs"].as_object().expect("inputs"),
            expected["inputs"].as_object().expect("inputs"),
        );
        assert_eq!(
            got_inputs.keys().collect::<Vec<_>>().len(),
            inputs.len(),
            "inputs at t={t}"
        );
        for (name, value) in inputs {
            if name == "heading" {
                let (a, b) = (
                    got_inputs[name].as_f64().expect("a number"),
                    value.as_f64().expect("a number"),
                );
                assert!((a - b).abs() < 1e-12, "heading at t={t}: {a} vs {b}");
            } else {
                assert!(
                    same(&got_inputs[name], value),
                    "{name} at t={t}: {} vs {value}",
                    got_inputs[name]
                );
            }
        }
    }
}

/// `srtr trace export` of the bag's project.
fn export(dir: &Path) -> Vec<serde_json::Value> {
    export_with(dir, &srtr)
}

/// `srtr trace export` of the bag's project, srtr run by `srtr`.
fn export_with(dir: &Path, srtr: &dyn Fn(&[&str]) -> Output) -> Vec<serde_json::Value> {
    let out = dir.join("export.jsonl");
    let _ = std::fs::remove_file(&out);
    ok(&srtr(&[
        "trace",
        "export",
        arg(&dir.join("srtr.toml")),
        "--trace",
        "run",
        "-o",
        arg(&out),
    ]));
    lines(&out)
}

/// `srtr ARGS…` with `cache` as its XDG cache folder (never the user's).
fn srtr_cached(cache: &Path, args: &[&str]) -> Output {
    std::process::Command::new(SRTR)
        .args(args)
        .current_dir(common::root())
        .env("XDG_CACHE_HOME", cache)
        .output()
        .expect("srtr runs")
}

/// What `srtr trace info --format json` and `srtr check --format json`
/// say of the bag in `dir` (its folder's name replaced by `DIR`), srtr run
/// by `srtr`.
fn info_and_check(dir: &Path, srtr: &dyn Fn(&[&str]) -> Output) -> (serde_json::Value, String) {
    let info = ok(&srtr(&[
        "trace",
        "info",
        arg(&dir.join("run")),
        "--format",
        "json",
    ]));
    let info: serde_json::Value = serde_json::from_str(info.trim()).expect("JSON");
    let check = srtr(&["check", arg(dir), "--format", "json"]);
    assert_eq!(check.status.code(), Some(1), "{}", text(&check));
    let name = dir.file_name().and_then(|n| n.to_str()).expect("a name");
    (
        info["topics"].clone(),
        common::stdout(&check).replace(name, "DIR"),
    )
}

#[test]
fn compressed_bags_read_as_the_uncompressed_ones() {
    // `ros2 bag record --compression-mode message|file
    // --compression-format zstd`, as rosbags writes it, for both storages:
    // the same topics, check and elements as the bag written without.
    for (writer, extension) in [("rosbags-mcap", "mcap"), ("rosbags-sqlite3", "db3")] {
        let plain = write_bag(&format!("plain_{extension}"), &["--writer", writer]);
        let expected = info_and_check(&plain, &srtr);
        for compression in ["message", "file"] {
            let dir = write_bag(
                &format!("{compression}_{extension}"),
                &["--writer", writer, "--compression", compression],
            );
            let metadata =
                std::fs::read_to_string(dir.join("run/metadata.yaml")).expect("metadata");
            assert!(
                metadata.contains(&format!("compression_mode: {compression}")),
                "{metadata}"
            );
            let cache = dir.join("cache");
            let srtr = |args: &[&str]| srtr_cached(&cache, args);
            assert_eq!(
                info_and_check(&dir, &srtr),
                expected,
                "{compression} {writer}"
            );
            assert_elements_equal(
                &export_with(&dir, &srtr),
                &lines(&dir.join("expected.jsonl")),
            );
            let copies = |cache: &Path| -> Vec<PathBuf> {
                match std::fs::read_dir(cache.join("srtr/rosbag2")) {
                    Ok(entries) => entries.map(|e| e.expect("an entry").path()).collect(),
                    Err(_) => Vec::new(),
                }
            };
            if compression == "message" {
                assert!(copies(&cache).is_empty(), "message mode caches nothing");
                continue;
            }
            // File mode: one decompressed copy, made once and reused.
            let made = copies(&cache);
            assert_eq!(made.len(), 1, "{made:?}");
            assert_eq!(
                made[0].extension().and_then(|e| e.to_str()),
                Some(extension)
            );
            let modified = || {
                std::fs::metadata(&made[0])
                    .expect("the copy")
                    .modified()
                    .ok()
            };
            let before = modified();
            let human = ok(&srtr(&["trace", "info", arg(&dir.join("run"))]));
            let copy_name = made[0]
                .file_name()
                .and_then(|n| n.to_str())
                .expect("a name");
            let line = human
                .lines()
                .find(|line| line.starts_with("  cached    "))
                .unwrap_or_else(|| panic!("no cached line in:\n{human}"));
            assert!(
                line.contains(&format!(
                    "/run/run.{extension}.zstd (zstd) decompressed once into "
                )) && line.ends_with(&format!("cache/srtr/rosbag2/{copy_name}")),
                "{human}"
            );
            assert_eq!(modified(), before, "the copy is reused");
            assert_eq!(copies(&cache), made);
            // Without a cache folder, the error says what to set.
            let nowhere = std::process::Command::new(SRTR)
                .args(["trace", "info", arg(&dir.join("run"))])
                .env_remove("XDG_CACHE_HOME")
                .env_remove("HOME")
                .output()
                .expect("srtr runs");
            let said = text(&nowhere);
            assert_eq!(nowhere.status.code(), Some(2), "{said}");
            assert!(
                said.contains(&format!(
                    "run.{extension}.zstd: it is file-compressed (zstd)"
                )) && said.contains("set XDG_CACHE_HOME or HOME"),
                "{said}"
            );
        }
    }
}

#[test]
fn a_split_file_compressed_bag_reads_every_file() {
    let dir = write_bag(
        "split_file",
        &[
            "--writer",
            "rosbags-mcap",
            "--split",
            "--compression",
            "file",
        ],
    );
    let cache = dir.join("cache");
    let srtr = |args: &[&str]| srtr_cached(&cache, args);
    assert_elements_equal(
        &export_with(&dir, &srtr),
        &lines(&dir.join("expected.jsonl")),
    );
    let copies = std::fs::read_dir(cache.join("srtr/rosbag2"))
        .expect("the cache")
        .count();
    assert_eq!(copies, 2);
}

#[test]
fn exported_elements_are_the_zero_order_hold_for_every_writer() {
    for (name, args) in [
        ("rosbags_mcap", &["--writer", "rosbags-mcap"][..]),
        ("rosbags_sqlite3", &["--writer", "rosbags-sqlite3"]),
        ("mcap_ros2", &["--writer", "mcap-ros2"]),
        ("split_mcap", &["--writer", "rosbags-mcap", "--split"]),
        ("split_sqlite3", &["--writer", "rosbags-sqlite3", "--split"]),
    ] {
        let dir = write_bag(name, args);
        let expected = lines(&dir.join("expected.jsonl"));
        assert_elements_equal(&export(&dir), &expected);
    }
}

#[test]
fn definitions_come_from_msg_files_when_the_recording_has_none() {
    // Humble's .db3 has no message_definitions table: the types come from
    // `.msg` files under `msg_path` (an install prefix with share/PKG/msg).
    let dir = write_bag("humble", &["--writer", "rosbags-sqlite3", "--humble-db3"]);
    let toml = std::fs::read_to_string(dir.join("srtr.toml")).expect("read");
    // Without msg_path: an error naming the type and where srtr looked.
    let check = srtr(&["check", arg(&dir)]);
    let said = text(&check);
    assert_eq!(check.status.code(), Some(1), "{said}");
    assert!(said.contains("std_msgs/msg/String"), "{said}");
    assert!(said.contains("msg_path"), "{said}");
    // `trace info` lists the topics and says how to give the definitions;
    // `trace map` says the same in its comments.
    let without_ros = |args: &[&str]| {
        std::process::Command::new(SRTR)
            .args(args)
            .current_dir(common::root())
            .env_remove("AMENT_PREFIX_PATH")
            .output()
            .expect("srtr runs")
    };
    let info = without_ros(&["trace", "info", arg(&dir.join("run"))]);
    let said = text(&info);
    assert_eq!(info.status.code(), Some(0), "{said}");
    assert!(
        common::stdout(&info).contains("/m/state")
            && common::stderr(&info).contains("No definition of")
            && common::stderr(&info).contains("std_msgs/msg/String")
            && common::stderr(&info).contains("msg_path = ["),
        "{said}"
    );
    let json = without_ros(&["trace", "info", arg(&dir.join("run")), "--format", "json"]);
    let json: serde_json::Value = serde_json::from_str(&common::stdout(&json)).expect("JSON");
    assert!(
        json["undefined_types"]
            .as_array()
            .is_some_and(|types| types.iter().any(|t| t == "std_msgs/msg/String")),
        "{json}"
    );
    let map = |dir: &Path| {
        let out = without_ros(&[
            "trace",
            "map",
            arg(&dir.join("m.rsm")),
            "--bag",
            arg(&dir.join("run")),
        ]);
        ok(&out);
        common::stdout(&out)
    };
    let unmapped = map(&dir);
    assert!(
        unmapped.contains("# No definition of")
            && unmapped.contains("source /opt/ros/")
            && unmapped.contains("# tick = "),
        "{unmapped}"
    );
    let prefix = dir.join("install");
    let made = common::python3()
        .args([SCRIPT, "msgs", arg(&prefix)])
        .output()
        .expect("python3 runs");
    assert!(made.status.success(), "{}", text(&made));
    std::fs::write(
        dir.join("srtr.toml"),
        toml.replace(
            "max_age_ms = 600",
            "max_age_ms = 600\nmsg_path = [\"install\"]",
        ),
    )
    .expect("write");
    let expected = lines(&dir.join("expected.jsonl"));
    assert_elements_equal(&export(&dir), &expected);
    // The project's msg_path serves `trace map` too.
    let mapped = map(&dir);
    assert!(
        !mapped.contains("No definition") && mapped.contains("\ntick = \"/m/state\""),
        "{mapped}"
    );
}

#[test]
fn trace_info_lists_the_topics() {
    let dir = write_bag("info", &["--writer", "rosbags-mcap"]);
    let expected: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.join("expected_info.json")).expect("read"),
    )
    .expect("JSON");
    let out = ok(&srtr(&[
        "trace",
        "info",
        arg(&dir.join("run")),
        "--format",
        "json",
    ]));
    let info: serde_json::Value = serde_json::from_str(out.trim()).expect("JSON");
    let topics = info["topics"].as_array().expect("topics");
    let expected = expected["topics"].as_object().expect("topics");
    assert_eq!(topics.len(), expected.len(), "{out}");
    for topic in topics {
        let name = topic["name"].as_str().expect("a name");
        let want = &expected[name];
        assert_eq!(topic["type"], want["type"], "{name}");
        assert_eq!(topic["count"], want["count"], "{name}");
        for (ours, theirs) in [
            ("first_s", "first"),
            ("last_s", "last"),
            ("rate_hz", "rate_hz"),
        ] {
            let (a, b) = (topic[ours].as_f64(), want[theirs].as_f64());
            match (a, b) {
                (Some(a), Some(b)) => assert!((a - b).abs() < 1e-9, "{name} {ours}: {a} vs {b}"),
                _ => assert_eq!(a, b, "{name} {ours}"),
            }
        }
    }
    let human = ok(&srtr(&["trace", "info", arg(&dir.join("run"))]));
    assert!(human.contains("(ROS 2 recording)"), "{human}");
    assert!(human.contains("/vision/ball"), "{human}");
    assert!(human.contains("geometry_msgs/msg/PointStamped"), "{human}");
}

/// A project over the export of `dir`'s bag, with the corrections by `t`
/// that the bag's resolve to.
fn exported_project(dir: &Path) -> PathBuf {
    export(dir);
    let corrections: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.join("expected_corrections.json")).expect("read"),
    )
    .expect("JSON");
    let mut toml = "machine = \"m.rsm\"\n\n[traces]\nrun = \"export.jsonl\"\n".to_owned();
    for c in corrections.as_array().expect("corrections") {
        toml += &format!(
            "\n[[corrections]]\ntrace = \"run\"\nt = {}\nexpect = \"{}\"\n",
            c["t"],
            c["expect"].as_str().expect("a state")
        );
    }
    // Beside the bag's project, not below it: `srtr check DIR` checks every
    // project below DIR.
    let exported = dir.with_extension("exported");
    let _ = std::fs::remove_dir_all(&exported);
    std::fs::create_dir_all(&exported).expect("mkdir");
    std::fs::write(exported.join("srtr.toml"), toml).expect("write");
    std::fs::copy(dir.join("m.rsm"), exported.join("m.rsm")).expect("copy");
    std::fs::copy(dir.join("export.jsonl"), exported.join("export.jsonl")).expect("copy");
    exported
}

#[test]
fn check_residual_and_repair_answer_the_same_from_the_bag_and_its_export() {
    let dir = write_bag("same", &["--writer", "rosbags-mcap"]);
    let exported = exported_project(&dir);
    // check: the same violated correction (t = 44), exit 1 both.
    let from_bag = srtr(&["check", arg(&dir), "--format", "json"]);
    let from_export = srtr(&["check", arg(&exported), "--format", "json"]);
    assert_eq!(from_bag.status.code(), Some(1), "{}", text(&from_bag));
    assert_eq!(from_export.status.code(), Some(1), "{}", text(&from_export));
    let messages = |output: &Output| -> Vec<String> {
        let json: serde_json::Value =
            serde_json::from_str(common::stdout(output).trim()).expect("JSON");
        json.as_array()
            .expect("diagnostics")
            .iter()
            .map(|d| format!("{} {}", d["code"], d["severity"]))
            .collect()
    };
    assert_eq!(messages(&from_bag), messages(&from_export));
    let bag_json = common::stdout(&from_bag);
    assert!(bag_json.contains("t=44"), "{bag_json}");
    // residual at t = 44.
    let residual = |path: &Path, trace: &str| {
        let out = srtr(&[
            "residual",
            arg(path),
            "--trace",
            trace,
            "--at",
            "44",
            "--format",
            "json",
        ]);
        let json: serde_json::Value = serde_json::from_str(ok(&out).trim()).expect("JSON");
        (json["state"].clone(), json["residual"].clone())
    };
    assert_eq!(residual(&dir, "run"), residual(&exported, "run"));
    // repair: the same changes and objective.
    let repair = |path: &Path| {
        let out = srtr(&["repair", arg(path), "--format", "json"]);
        let json: serde_json::Value =
            serde_json::from_str(common::stdout(&out).trim()).expect("JSON");
        (
            json["status"].clone(),
            json["changes"].clone(),
            json["objective"].clone(),
        )
    };
    let (status, changes, objective) = repair(&dir);
    assert_eq!(status, "repaired", "{changes}");
    assert_eq!((status, changes, objective), repair(&exported));
}

#[test]
fn corrections_by_time_on_the_command_line() {
    let dir = write_bag("by_time", &["--writer", "rosbags-mcap"]);
    let out = srtr(&[
        "repair",
        arg(&dir),
        "--correct",
        "run@4.45=HOLD",
        "--format",
        "json",
    ]);
    let json: serde_json::Value = serde_json::from_str(common::stdout(&out).trim()).expect("JSON");
    let corrections = json["corrections"].as_array().expect("corrections");
    assert!(
        corrections
            .iter()
            .any(|c| c["t"] == 44 && c["expect"] == "HOLD"),
        "{json}"
    );
    let past = srtr(&["repair", arg(&dir), "--correct", "run@99=HOLD"]);
    let said = text(&past);
    assert_eq!(past.status.code(), Some(2), "{said}");
    assert!(said.contains("after the end of the recording"), "{said}");
}

#[test]
fn a_late_topic_takes_its_initial_value() {
    // /m/flag starts at 0.5 s: without `initial` t = 0..4 are incomplete
    // (they are not exported), with `initial = false` they are complete
    // and hold it until the first message.
    let plain = export(&write_bag("late_plain", &["--writer", "rosbags-mcap"]));
    assert_eq!(plain.first().map(|e| e["t"].clone()), Some(5.into()));
    let dir = write_bag(
        "late_initial",
        &["--writer", "rosbags-mcap", "--variant", "late-initial"],
    );
    let toml = std::fs::read_to_string(dir.join("srtr.toml")).expect("read");
    assert!(toml.contains("initial = false"), "{toml}");
    let expected = lines(&dir.join("expected.jsonl"));
    let got = export(&dir);
    assert_elements_equal(&got, &expected);
    let early: Vec<(u64, bool)> = got
        .iter()
        .take(5)
        .map(|e| {
            (
                e["t"].as_u64().expect("t"),
                e["inputs"]["enabled"].as_bool().expect("a bool"),
            )
        })
        .collect();
    assert_eq!(
        early,
        [(0, false), (1, false), (2, false), (3, false), (4, false)]
    );
    assert_eq!(got.len(), plain.len() + 5);
}

#[test]
fn an_initial_of_the_wrong_type_names_its_line() {
    let variant = ["--writer", "rosbags-mcap", "--variant", "late-initial"];
    check_says(
        "initial_vec2_for_bool",
        &variant,
        &|t| t.replace("initial = false", "initial = [0, 0]"),
        &[
            "srtr.toml:17",
            "`initial` of `enabled` is the vec2 [0, 0], but `/m/flag.data` gives bool values: \
             write `true` or `false`",
        ],
    );
    check_says(
        "initial_not_a_value",
        &variant,
        &|t| t.replace("initial = false", "initial = { x = 1 }"),
        &[
            "srtr.toml:17",
            "`initial` of `enabled` in `inputs` of trace `run` must be",
        ],
    );
    check_says(
        "initial_state_unknown",
        &variant,
        &|t| {
            t.replace(
                "state = \"/m/state.data\"",
                "state = { field = \"/m/state.data\", initial = \"WAT\" }",
            )
        },
        &[
            "srtr.toml:8",
            "the `initial` state `WAT` is not a state of the machine (its states are WAIT, FOLLOW, HOLD); \
             did you mean `WAIT`?",
        ],
    );
    check_says(
        "initial_state_of_a_bool",
        &variant,
        &|t| {
            t.replace(
                "state = \"/m/state.data\"",
                "state = { field = \"/m/state.data\", initial = true }",
            )
        },
        &[
            "srtr.toml:8",
            "gives a state: write a state's name (or its index in `states`)",
        ],
    );
    check_says(
        "initial_of_a_stamp",
        &["--writer", "rosbags-mcap"],
        &|t| {
            t.replace(
                "time = \"stamp\"",
                "time = { field = \"stamp\", initial = 0 }",
            )
        },
        &["srtr.toml:18", "takes no `initial`"],
    );
}

#[test]
fn a_field_s_own_max_age_keeps_a_slow_topic_under_a_small_global_one() {
    // `max_age_ms = 200` for the trace, 600 for the ball (a 1 s gap), the
    // 2 Hz goal and the 3 Hz flag: the elements are those of 600 for all.
    let dir = write_bag(
        "field_max_age",
        &["--writer", "rosbags-mcap", "--variant", "field-max-age"],
    );
    let expected = lines(&dir.join("expected.jsonl"));
    assert_elements_equal(&export(&dir), &expected);
    let plain = lines(
        &write_bag("field_max_age_plain", &["--writer", "rosbags-mcap"]).join("expected.jsonl"),
    );
    assert_elements_equal(&expected, &plain);
    // Without the fields' own, the 2 Hz goal is too old at most ticks.
    let toml = std::fs::read_to_string(dir.join("srtr.toml")).expect("read");
    std::fs::write(
        dir.join("srtr.toml"),
        toml.replace(", max_age_ms = 600", ""),
    )
    .expect("write");
    let global = export(&dir);
    assert!(
        global.len() < expected.len() / 2,
        "{} elements",
        global.len()
    );
    let out = srtr(&["residual", arg(&dir), "--trace", "run", "--at", "8"]);
    let said = text(&out);
    assert!(
        said.contains("older than `max_age_ms` (200 ms)") && said.contains("`/m/goal`"),
        "{said}"
    );
}

#[test]
fn header_stamps_read_as_seconds() {
    // `time` is the ball's header stamp, a builtin_interfaces/Time: since
    // the recording's first message (negative before it: the camera's
    // latency), or since the epoch.
    for (name, variant) in [
        ("stamp_seconds", "stamp-seconds"),
        ("stamp_unix", "stamp-unix"),
    ] {
        let dir = write_bag(name, &["--writer", "rosbags-mcap", "--variant", variant]);
        let expected = lines(&dir.join("expected.jsonl"));
        let got = export(&dir);
        assert_elements_equal(&got, &expected);
        let time = got[0]["inputs"]["time"].as_f64().expect("a number");
        if variant == "stamp-unix" {
            assert!(time > 1.7e9, "{time}");
        } else {
            assert!(time < 1.0, "{time}");
        }
    }
    let sqlite = write_bag(
        "stamp_seconds_sqlite3",
        &["--writer", "rosbags-sqlite3", "--variant", "stamp-seconds"],
    );
    assert_elements_equal(&export(&sqlite), &lines(&sqlite.join("expected.jsonl")));
    let seconds = ["--writer", "rosbags-mcap", "--variant", "stamp-seconds"];
    check_says(
        "seconds_of_a_point",
        &seconds,
        &|t| t.replace("/vision/ball.header.stamp", "/vision/ball.point"),
        &[
            "srtr.toml:18",
            "`as = \"seconds\"` takes a time",
            "geometry_msgs/msg/Point",
        ],
    );
    check_says(
        "stamp_without_as",
        &seconds,
        &|t| t.replace(", as = \"seconds\"", ""),
        &["srtr.toml:18", "as = \"seconds\""],
    );
    check_says(
        "unknown_as",
        &seconds,
        &|t| t.replace("as = \"seconds\"", "as = \"secs\""),
        &["srtr.toml:18", "\"unix_seconds\"", "found \"secs\""],
    );
}

/// `srtr check` of the bag's project after `edit` of its srtr.toml: exit
/// 1 with a message containing each of `wanted`, and the srtr.toml line.
fn check_says(name: &str, writer_args: &[&str], edit: &dyn Fn(&str) -> String, wanted: &[&str]) {
    let dir = write_bag(name, writer_args);
    let toml = std::fs::read_to_string(dir.join("srtr.toml")).expect("read");
    std::fs::write(dir.join("srtr.toml"), edit(&toml)).expect("write");
    let out = srtr(&["check", arg(&dir)]);
    let said = text(&out);
    assert_eq!(out.status.code(), Some(1), "{name}: {said}");
    assert!(!said.contains("panicked"), "{name}: {said}");
    for want in wanted {
        assert!(said.contains(want), "{name}: wanted {want:?} in:\n{said}");
    }
}

#[test]
fn mapping_errors_name_the_line_and_what_the_recording_has() {
    let mcap = ["--writer", "rosbags-mcap"];
    check_says(
        "unknown_topic",
        &mcap,
        &|t| t.replace("\"/vision/ball.point\"", "\"/vision/bal.point\""),
        &[
            "srtr.toml:12",
            "no topic `/vision/bal`",
            "did you mean `/vision/ball`",
        ],
    );
    check_says(
        "unknown_field",
        &mcap,
        &|t| t.replace("\"/vision/ball.point\"", "\"/vision/ball.pont\""),
        &["srtr.toml:12", "pont", "point"],
    );
    check_says(
        "wrong_shape",
        &mcap,
        &|t| t.replace("\"/m/goal.pose.position\"", "\"/m/goal.header\""),
        &["srtr.toml:13", "std_msgs/msg/Header"],
    );
    check_says(
        "wrong_type",
        &mcap,
        &|t| t.replace("\"/vision/ball.point\"", "\"/vision/ball.point.x\""),
        &[
            "srtr.toml:12",
            "input `ball` of the machine is a vec2, but this field gives num values",
        ],
    );
    check_says(
        "unmapped_input",
        &mcap,
        &|t| t.replace("target = \"/m/target.data\"\n", ""),
        &["srtr.toml:5", "maps no field to input `target` (num)"],
    );
    check_says(
        "time_past_the_end",
        &mcap,
        &|t| t.replace("time = 4.45", "time = 99.5"),
        &["srtr.toml:", "after the end of the recording"],
    );
    check_says(
        "no_ticks",
        &["--writer", "rosbags-mcap", "--no-tick"],
        &|t| t.to_owned(),
        &["srtr.toml:7", "no message on `/m/state`"],
    );
    check_says(
        "incomplete_correction",
        &mcap,
        &|t| t.replace("t = 55", "t = 2"),
        &["t=2", "incomplete", "`/m/flag`"],
    );
}

#[test]
fn damaged_recordings_name_the_file() {
    let dir = write_bag("truncated", &["--writer", "mcap-ros2"]);
    let mcap = dir.join("run.mcap");
    let len = std::fs::metadata(&mcap).expect("stat").len();
    let cut = common::python3()
        .args([SCRIPT, "truncate", arg(&mcap), &(len / 2).to_string()])
        .output()
        .expect("python3 runs");
    assert!(cut.status.success(), "{}", text(&cut));
    let out = srtr(&["check", arg(&dir)]);
    let said = text(&out);
    assert_eq!(out.status.code(), Some(1), "{said}");
    assert!(said.contains("run.mcap"), "{said}");
    assert!(said.contains("truncated"), "{said}");
    assert!(!said.contains("panicked"), "{said}");
    let info = srtr(&["trace", "info", arg(&mcap)]);
    assert_eq!(info.status.code(), Some(2), "{}", text(&info));
}

/// The `key = value` lines of a TOML text (comments cut), by key.
fn assignments(text: &str) -> Vec<(String, String)> {
    text.lines()
        .filter(|line| !line.trim_start().starts_with('#') && line.contains(" = "))
        .map(|line| {
            let (key, value) = line.split_once(" = ").expect("an assignment");
            let value = match value.find("  #") {
                Some(at) => &value[..at],
                None => value,
            };
            (key.trim().to_owned(), value.trim().to_owned())
        })
        .collect()
}

#[test]
fn trace_map_guesses_the_mapping_of_the_sample() {
    // samples/ros2's srtr.toml was written by hand; `trace map` finds the
    // same fields from the names and types alone.
    let out = ok(&srtr(&[
        "trace",
        "map",
        "samples/ros2",
        "--bag",
        "samples/ros2/bags/run1",
        "--name",
        "run1",
    ]));
    let sample =
        std::fs::read_to_string(common::root().join("samples/ros2/srtr.toml")).expect("read");
    let from = sample.find("[traces.run1]").expect("a mapping");
    let to = sample.find("[[corrections]]").expect("a correction");
    let wanted = assignments(&sample[from..to]);
    let guessed = assignments(&out);
    assert_eq!(wanted.len(), 10, "{wanted:?}");
    for assignment in &wanted {
        assert!(
            guessed.contains(assignment),
            "{assignment:?} not guessed in:\n{out}"
        );
    }
    assert!(out.contains("# "), "every guess says why: {out}");
}

#[test]
fn trace_map_without_a_project_prints_a_srtr_toml_that_works_beside_the_machine() {
    // A machine alone in its package, the bag elsewhere, srtr run from
    // another folder (the repository's root): the text names the machine
    // and the bag as a srtr.toml beside the machine will.
    let dir = scratch("map_new_project");
    let project = dir.join("pkg");
    let bag = dir.join("bags/run1");
    std::fs::create_dir_all(&project).expect("creates the package");
    std::fs::create_dir_all(&bag).expect("creates the bag folder");
    std::fs::copy(
        common::root().join("samples/ros2/attacker.rsm"),
        project.join("attacker.rsm"),
    )
    .expect("copies the machine");
    for entry in std::fs::read_dir(common::root().join("samples/ros2/bags/run1")).expect("lists") {
        let entry = entry.expect("an entry");
        std::fs::copy(entry.path(), bag.join(entry.file_name())).expect("copies the bag");
    }
    let out = srtr(&[
        "trace",
        "map",
        arg(&project.join("attacker.rsm")),
        "--bag",
        arg(&bag),
    ]);
    let mapping = common::stdout(&out);
    ok(&out);
    assert!(
        mapping.contains("\nmachine = \"attacker.rsm\""),
        "{mapping}"
    );
    assert!(mapping.contains("\npath = \"../bags/run1\"\n"), "{mapping}");
    std::fs::write(project.join("srtr.toml"), &mapping).expect("writes srtr.toml");
    let check = srtr(&["check", arg(&project)]);
    assert_eq!(check.status.code(), Some(0), "{}\n{mapping}", text(&check));
    // With a srtr.toml, the machine is already named there.
    let again = common::stdout(&srtr(&["trace", "map", arg(&project), "--bag", arg(&bag)]));
    assert!(!again.contains("machine ="), "{again}");
    assert!(again.contains("\npath = \"../bags/run1\"\n"), "{again}");
}

#[test]
fn export_refuses_to_overwrite_and_names_the_traces_it_has() {
    let dir = write_bag("export_errors", &["--writer", "mcap-ros2"]);
    let out = dir.join("export.jsonl");
    export(&dir);
    let before = std::fs::read(&out).expect("exported");
    let again = srtr(&[
        "trace",
        "export",
        arg(&dir),
        "--trace",
        "run",
        "-o",
        arg(&out),
    ]);
    assert_eq!(again.status.code(), Some(2), "{}", text(&again));
    assert!(
        text(&again).contains("exists; pass --force"),
        "{}",
        text(&again)
    );
    assert_eq!(std::fs::read(&out).expect("kept"), before);
    let unknown = srtr(&[
        "trace",
        "export",
        arg(&dir),
        "--trace",
        "nope",
        "-o",
        arg(&dir.join("n.jsonl")),
    ]);
    assert_eq!(unknown.status.code(), Some(2), "{}", text(&unknown));
    assert!(
        text(&unknown).contains("the project has no trace `nope` (it has `run`)"),
        "{}",
        text(&unknown)
    );
    assert!(!dir.join("n.jsonl").exists());
    // To MCAP too, read back as srtr's own trace.
    let mcap = dir.join("export.mcap");
    ok(&srtr(&[
        "trace",
        "export",
        arg(&dir),
        "--trace",
        "run",
        "-o",
        arg(&mcap),
    ]));
    let info = ok(&srtr(&["trace", "info", arg(&mcap)]));
    assert!(info.contains("elements  51"), "{info}");
}

/// A fresh `tests/interop/ros2_scan_bag.py` project.
fn scan_bag(name: &str) -> PathBuf {
    let dir = scratch(name);
    let made = common::python3()
        .args(["tests/interop/ros2_scan_bag.py", arg(&dir)])
        .output()
        .expect("python3 runs");
    assert!(made.status.success(), "{}", text(&made));
    dir
}

#[test]
fn trace_map_finds_the_state_topic_by_its_values_not_its_name() {
    // `/mode` carries the machine's state names; `/health/state` says
    // state in its name but carries "OK". Beside a srtr.toml whose trace
    // is broken (its bag is gone), `trace map` still maps the new bag.
    let dir = scan_bag("map_by_values");
    let toml = dir.join("srtr.toml");
    let text_of = std::fs::read_to_string(&toml).expect("read");
    std::fs::write(&toml, text_of.replace("path = \"run\"", "path = \"gone\"")).expect("write");
    let broken = srtr(&["check", arg(&dir)]);
    assert_eq!(broken.status.code(), Some(1), "{}", text(&broken));
    let out = ok(&srtr(&[
        "trace",
        "map",
        arg(&dir.join("m.rsm")),
        "--bag",
        arg(&dir.join("run")),
    ]));
    let guessed = assignments(&out);
    assert!(
        guessed.contains(&("tick".to_owned(), "\"/mode\"".to_owned()))
            && guessed.contains(&("state".to_owned(), "\"/mode.data\"".to_owned())),
        "{out}"
    );
    assert!(
        out.contains("all 20 of the messages read hold one of GO, STOP"),
        "{out}"
    );
    assert!(
        guessed.contains(&("path".to_owned(), "\"run\"".to_owned())),
        "{out}"
    );
    assert!(!out.contains("machine ="), "the project names it: {out}");
}

/// `(t, front)` of each exported element.
fn fronts(elements: &[serde_json::Value]) -> Vec<(u64, f64)> {
    elements
        .iter()
        .map(|e| {
            (
                e["t"].as_u64().expect("t"),
                e["inputs"]["front"].as_f64().expect("front"),
            )
        })
        .collect()
}

#[test]
fn an_index_past_a_sequence_s_end_makes_the_element_incomplete() {
    // Every fourth scan has 360 readings, `front` maps ranges[400]: those
    // ticks are incomplete (not exported, not an error of the whole
    // trace), and asking for one names the field and the path. With
    // /scan as the tick, its own short messages are incomplete too.
    let dir = scan_bag("short_sequence");
    let expected: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("expected.json")).expect("read"))
            .expect("JSON");
    let wanted = |key: &str| -> Vec<(u64, f64)> {
        expected[key]
            .as_array()
            .expect("a list")
            .iter()
            .map(|e| {
                (
                    e["t"].as_u64().expect("t"),
                    e["front"].as_f64().expect("front"),
                )
            })
            .collect()
    };
    assert_eq!(fronts(&export(&dir)), wanted("state"));
    let said = ok(&srtr(&["check", arg(&dir)]));
    assert!(said.contains("no problems found"), "{said}");
    for short in expected["short"].as_array().expect("a list") {
        let t = short.as_u64().expect("t").to_string();
        let out = srtr(&["residual", "--at", &t, arg(&dir)]);
        let said = text(&out);
        assert_eq!(out.status.code(), Some(2), "{said}");
        assert!(
            said.contains(&format!("the element at t={t} "))
                && said.contains("is incomplete")
                && said.contains("`/scan` for input `front` has no element `ranges[400]`"),
            "{said}"
        );
    }
    let toml = dir.join("srtr.toml");
    let text_of = std::fs::read_to_string(&toml).expect("read");
    std::fs::write(
        &toml,
        text_of.replace("tick = \"/mode\"", "tick = \"/scan\""),
    )
    .expect("write");
    assert_eq!(fronts(&export(&dir)), wanted("scan"));
}
