//! ROS 2 recordings built to hurt: definitions that expand exponentially,
//! storage files that are FIFOs or lie outside the recording, SQLite
//! databases that would write or allocate, topics listed twice. Each gives
//! a clear error naming the file and the entry, within the bounds.

use std::path::{Path, PathBuf};

use crate::common::{self, arg};
use crate::fixtures;
use crate::{bounded, expect, mkfifo};

/// `srtr trace export` of trace `run` of the project in `dir` to `out`.
fn export_run(dir: &Path, out: &Path) -> std::process::Output {
    bounded(&[
        "trace",
        "export",
        arg(dir),
        "--trace",
        "run",
        "--output",
        arg(out),
    ])
}

/// A fresh folder for case `name`.
pub fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("hostile_ros2_{name}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("creates the scratch folder");
    dir
}

/// A `.db3` at `path` with `topics` (id, name, type), `definitions` (type,
/// encoding, text) and `messages` (topic id, timestamp, data).
fn db3(
    path: &Path,
    topics: &[(i64, &str, &str)],
    definitions: &[(&str, &str, &str)],
    messages: &[(i64, i64, &[u8])],
) -> rusqlite::Connection {
    let _ = std::fs::remove_file(path);
    let connection = rusqlite::Connection::open(path).expect("creates the database");
    connection
        .execute_batch(fixtures::ROSBAG2_SCHEMA)
        .expect("creates the tables");
    for (id, name, type_name) in topics {
        connection
            .execute(
                "INSERT INTO topics VALUES (?1, ?2, ?3, 'cdr', '', '')",
                rusqlite::params![id, name, type_name],
            )
            .expect("inserts a topic");
    }
    for (type_name, encoding, text) in definitions {
        connection
            .execute(
                "INSERT INTO message_definitions (topic_type, encoding, \
                 encoded_message_definition, type_description_hash) VALUES (?1, ?2, ?3, '')",
                rusqlite::params![type_name, encoding, text],
            )
            .expect("inserts a definition");
    }
    for (topic, timestamp, data) in messages {
        connection
            .execute(
                "INSERT INTO messages (topic_id, timestamp, data) VALUES (?1, ?2, ?3)",
                rusqlite::params![topic, timestamp, data],
            )
            .expect("inserts a message");
    }
    connection
}

/// `deep/msg/T0` … `T{levels}`: each type two fields of the next, the
/// last `float64 x`, `float64 y` and a string (so that no layout is fixed),
/// and `T0` also a `string s`. Its `.msg` texts, top first.
fn deep_types(levels: usize) -> Vec<(String, String)> {
    let mut types = Vec::new();
    for level in 0..levels {
        let next = level + 1;
        let mut text = format!("T{next} a\nT{next} b\n");
        if level == 0 {
            text.push_str("string s\n");
        }
        types.push((format!("deep/msg/T{level}"), text));
    }
    types.push((
        format!("deep/msg/T{levels}"),
        "float64 x\nfloat64 y\nstring z\n".to_owned(),
    ));
    types
}

/// [`deep_types`] as one `ros2msg` schema.
pub fn deep_ros2msg(levels: usize) -> String {
    let types = deep_types(levels);
    let mut text = types[0].1.clone();
    for (name, body) in &types[1..] {
        text.push_str(&format!("{}\nMSG: {name}\n{body}", "=".repeat(80)));
    }
    text
}

/// [`deep_types`] as one `ros2idl` schema.
fn deep_ros2idl(levels: usize) -> String {
    let types = deep_types(levels);
    let mut text = String::new();
    for (index, (name, body)) in types.iter().enumerate() {
        if index > 0 {
            text.push_str(&format!("{}\nIDL: {name}\n", "=".repeat(80)));
        }
        let short = name.rsplit('/').next().unwrap_or_default();
        text.push_str(&format!("module deep {{ module msg {{ struct {short} {{\n"));
        for line in body.lines() {
            let (ty, field) = line.split_once(' ').expect("two words");
            let ty = match ty {
                "float64" => "double".to_owned(),
                "string" => "string".to_owned(),
                other => format!("deep::msg::{other}"),
            };
            text.push_str(&format!("  {ty} {field};\n"));
        }
        text.push_str("}; }; };\n");
    }
    text
}

/// A project over the recording at `bag` (relative to `dir`) whose every
/// slot reads `/deep` of [`deep_types`] `levels` deep.
pub fn deep_project(dir: &Path, bag: &str, levels: usize, msg_path: Option<&str>) {
    std::fs::copy(
        common::root().join("samples/ros2/attacker.rsm"),
        dir.join("attacker.rsm"),
    )
    .expect("copies the machine");
    let inner = vec!["a"; levels].join(".");
    let msg_path = msg_path.map_or(String::new(), |p| format!("msg_path = [\"{p}\"]\n"));
    std::fs::write(
        dir.join("srtr.toml"),
        format!(
            "machine = \"attacker.rsm\"\n\n[traces.deep]\npath = \"{bag}\"\ntick = \"/deep\"\n\
             state = \"/deep.s\"\n{msg_path}\n[traces.deep.inputs]\nballLoc = \"/deep.{inner}\"\n\
             robotLoc = \"/deep.{inner}\"\nrobotAng = \"/deep.{inner}.x\"\n\
             targetAng = \"/deep.{inner}.y\"\ntime = \"stamp\"\n\n[traces.deep.vars]\n\
             lastKick = \"/deep.{inner}.x\"\ntimeInKick = \"/deep.{inner}.x\"\n"
        ),
    )
    .expect("writes srtr.toml");
}

/// An MCAP recording at `path` of one `/deep` message, its schema
/// `encoding` and `text`.
pub fn deep_mcap(path: &Path, encoding: &str, text: &str) {
    let file = std::io::BufWriter::new(std::fs::File::create(path).expect("creates the file"));
    let mut writer = mcap::Writer::new(file).expect("starts the MCAP file");
    let schema = writer
        .add_schema("deep/msg/T0", encoding, text.as_bytes())
        .expect("adds the schema");
    let channel = writer
        .add_channel(schema, "/deep", "cdr", &Default::default())
        .expect("adds the channel");
    writer
        .write_to_known_channel(
            &mcap::records::MessageHeader {
                channel_id: channel,
                sequence: 0,
                log_time: 1000,
                publish_time: 1000,
            },
            &[0, 1, 0, 0, 0, 0, 0, 0],
        )
        .expect("writes a message");
    writer.finish().expect("finishes the MCAP file");
}

/// Runs `check`, `trace info` and `trace map` (from the project and from a
/// machine outside it) on the deep recording at `bag` of project `dir`,
/// expecting the limit's error from the ones that resolve the type.
fn expect_too_many_fields(dir: &Path, bag: &Path) {
    let limit = "expands to more than 200000 fields";
    let output = bounded(&["check", arg(dir)]);
    expect(&output, 1, &["srtr.toml", "deep/msg/T0", limit]);
    let output = bounded(&["trace", "info", arg(bag)]);
    expect(&output, 0, &["/deep", "deep/msg/T0"]);
    // trace map does not open the project's traces: it maps the bag and
    // says why its one topic cannot be mapped.
    let output = bounded(&["trace", "map", arg(dir), "--bag", arg(bag)]);
    expect(&output, 0, &["/deep", "deep/msg/T0", limit]);
    let alone = dir.join("alone");
    std::fs::create_dir_all(&alone).expect("creates a folder");
    std::fs::copy(dir.join("attacker.rsm"), alone.join("attacker.rsm")).expect("copies");
    let output = bounded(&[
        "trace",
        "map",
        arg(&alone.join("attacker.rsm")),
        "--bag",
        arg(bag),
    ]);
    expect(&output, 0, &["/deep", "deep/msg/T0", limit]);
}

#[test]
fn a_definition_that_doubles_per_level_is_refused_from_every_source() {
    let levels = 24;
    // A `.db3` `message_definitions` row.
    let dir = scratch("deep_db3");
    let bag = dir.join("deep.db3");
    let text = deep_ros2msg(levels);
    assert!(text.len() < 4096, "{} bytes", text.len());
    db3(
        &bag,
        &[(1, "/deep", "deep/msg/T0")],
        &[("deep/msg/T0", "ros2msg", &text)],
        &[(1, 1000, &[0, 1, 0, 0, 0, 0, 0, 0])],
    );
    deep_project(&dir, "deep.db3", levels, None);
    expect_too_many_fields(&dir, &bag);

    // MCAP schemas in both encodings.
    for (encoding, text) in [
        ("ros2msg", deep_ros2msg(levels)),
        ("ros2idl", deep_ros2idl(levels)),
    ] {
        let dir = scratch(&format!("deep_{encoding}"));
        let bag = dir.join("deep.mcap");
        deep_mcap(&bag, encoding, &text);
        deep_project(&dir, "deep.mcap", levels, None);
        expect_too_many_fields(&dir, &bag);
    }

    // `.msg` files under `msg_path`, for a `.db3` without definitions.
    let dir = scratch("deep_msg_path");
    let bag = dir.join("deep.db3");
    db3(
        &bag,
        &[(1, "/deep", "deep/msg/T0")],
        &[],
        &[(1, 1000, &[0, 1, 0, 0, 0, 0, 0, 0])],
    );
    let msg = dir.join("install/share/deep/msg");
    std::fs::create_dir_all(&msg).expect("creates the msg folder");
    for (name, body) in deep_types(levels) {
        let short = name.rsplit('/').next().unwrap_or_default();
        std::fs::write(msg.join(format!("{short}.msg")), body).expect("writes a .msg");
    }
    deep_project(&dir, "deep.db3", levels, Some("install"));
    let output = bounded(&["check", arg(&dir)]);
    expect(
        &output,
        1,
        &[
            "srtr.toml",
            "deep/msg/T0",
            "expands to more than 200000 fields",
        ],
    );
}

#[test]
fn a_definition_just_under_the_limit_is_read() {
    // 14 levels: 2^14 leaves of three fields, under the limit.
    let levels = 14;
    let dir = scratch("deep_under");
    let bag = dir.join("deep.db3");
    db3(
        &bag,
        &[(1, "/deep", "deep/msg/T0")],
        &[("deep/msg/T0", "ros2msg", &deep_ros2msg(levels))],
        &[(1, 1000, &[0, 1, 0, 0, 0, 0, 0, 0])],
    );
    deep_project(&dir, "deep.db3", levels, None);
    let output = bounded(&["check", arg(&dir)]);
    expect(&output, 0, &["no problems found"]);
}

/// A project of machine `m.rsm` (one `num` input fed by `stamp`) reading
/// `/state` of the recording at `bag`, with `extra` lines in its trace table.
fn state_project(dir: &Path, bag: &str, extra: &str) {
    std::fs::write(
        dir.join("m.rsm"),
        "machine M {\n  states A, B;\n  input x: num;\n  transition {\n    if (x > 1) {\n      \
         return B;\n    }\n    return A;\n  }\n}\n",
    )
    .expect("writes the machine");
    std::fs::write(
        dir.join("srtr.toml"),
        format!(
            "machine = \"m.rsm\"\n\n[traces.run]\npath = \"{bag}\"\ntick = \"/state\"\n\
             state = \"/state.data\"\n{extra}\n[traces.run.inputs]\nx = \"stamp\"\n"
        ),
    )
    .expect("writes srtr.toml");
}

/// A `std_msgs/msg/String` message holding `text`, little-endian CDR.
fn string_message(text: &str) -> Vec<u8> {
    let mut data = vec![0, 1, 0, 0];
    data.extend_from_slice(&(text.len() as u32 + 1).to_le_bytes());
    data.extend_from_slice(text.as_bytes());
    data.push(0);
    data
}

/// A `.db3` at `path` of `/state` (`std_msgs/msg/String`, its definition
/// included unless `bare`) with two messages.
fn state_db3(path: &Path, bare: bool) -> rusqlite::Connection {
    let definitions: &[(&str, &str, &str)] = if bare {
        &[]
    } else {
        &[("std_msgs/msg/String", "ros2msg", "string data\n")]
    };
    db3(
        path,
        &[(1, "/state", "std_msgs/msg/String")],
        definitions,
        &[
            (1, 1_000_000_000, &string_message("A")),
            (1, 2_000_000_000, &string_message("B")),
        ],
    )
}

#[test]
fn a_fifo_named_like_a_recording_or_a_msg_file_is_refused_not_waited_on() {
    let dir = scratch("fifo_db3");
    mkfifo(&dir.join("x.db3"));
    state_project(&dir, "x.db3", "");
    let fifo = "it is a FIFO (named pipe), not a regular file";
    expect(&bounded(&["check", arg(&dir)]), 1, &["x.db3", fifo]);
    expect(
        &bounded(&["trace", "info", arg(&dir.join("x.db3"))]),
        2,
        &["x.db3", fifo],
    );
    let alone = scratch("fifo_db3_machine");
    state_project(&alone, "unused", "");
    std::fs::remove_file(alone.join("srtr.toml")).expect("removes");
    expect(
        &bounded(&[
            "trace",
            "map",
            arg(&alone.join("m.rsm")),
            "--bag",
            arg(&dir.join("x.db3")),
        ]),
        2,
        &["x.db3", fifo],
    );

    // A `.msg` under `msg_path`, for a recording without definitions.
    let dir = scratch("fifo_msg");
    state_db3(&dir.join("run.db3"), true);
    let msg = dir.join("install/share/std_msgs/msg");
    std::fs::create_dir_all(&msg).expect("creates the msg folder");
    mkfifo(&msg.join("String.msg"));
    state_project(&dir, "run.db3", "msg_path = [\"install\"]\n");
    expect(
        &bounded(&["check", arg(&dir)]),
        1,
        &["String.msg", fifo, "std_msgs/msg/String"],
    );
}

/// A rosbag2 folder `bag` in `dir` holding `run.db3`, its metadata listing
/// `entries`.
fn listing_bag(dir: &Path, entries: &[&str]) -> PathBuf {
    let bag = dir.join("bag");
    std::fs::create_dir_all(&bag).expect("creates the bag folder");
    state_db3(&bag.join("run.db3"), false);
    let mut text =
        String::from("rosbag2_bagfile_information:\n  version: 5\n  relative_file_paths:\n");
    for entry in entries {
        text.push_str(&format!("  - {entry}\n"));
    }
    std::fs::write(bag.join("metadata.yaml"), text).expect("writes metadata.yaml");
    bag
}

#[test]
fn storage_files_must_be_regular_files_inside_the_recording_each_once() {
    let dir = scratch("listing");
    state_db3(&dir.join("outside.db3"), false);
    let outside = dir.join("outside.db3");
    let cases: Vec<(Vec<String>, Vec<&str>)> = vec![
        (
            vec!["../outside.db3".into()],
            vec![
                "`../outside.db3`",
                "leaves the recording's folder through `..`",
            ],
        ),
        (
            vec![arg(&outside).into()],
            vec![
                "outside.db3`",
                "not a file name; expected a storage file relative to",
            ],
        ),
        (
            vec!["link.db3".into()],
            vec![
                "`link.db3`",
                "through a symbolic link, outside the recording",
            ],
        ),
        (
            vec!["fifo.db3".into()],
            vec![
                "`fifo.db3`",
                "it is a FIFO (named pipe), not a regular file",
            ],
        ),
        (
            vec!["loop.db3".into()],
            vec!["`loop.db3`", "it is a symbolic link loop"],
        ),
        (
            vec!["run.db3".into(), "run.db3".into()],
            vec!["metadata.yaml:5", "`run.db3`, which line 4 lists already"],
        ),
        (
            vec!["run.db3".into(), "./run.db3".into()],
            vec!["metadata.yaml:5", "`./run.db3`, which line 4 lists already"],
        ),
        (
            std::iter::repeat_n("run.db3".to_owned(), 20_000).collect(),
            vec!["metadata.yaml:5", "which line 4 lists already"],
        ),
    ];
    for (number, (entries, needles)) in cases.iter().enumerate() {
        let case = dir.join(format!("case{number}"));
        let entries: Vec<&str> = entries.iter().map(String::as_str).collect();
        let bag = listing_bag(&case, &entries);
        std::os::unix::fs::symlink(&outside, bag.join("link.db3")).expect("links");
        mkfifo(&bag.join("fifo.db3"));
        std::os::unix::fs::symlink("loop.db3", bag.join("loop.db3")).expect("links");
        let mut wanted = vec!["metadata.yaml"];
        wanted.extend(needles);
        expect(&bounded(&["trace", "info", arg(&bag)]), 2, &wanted);
        state_project(&case, "bag", "");
        expect(&bounded(&["check", arg(&case)]), 1, &wanted);
    }
    // The folder itself a symbolic link loop.
    let looped = dir.join("looped");
    std::os::unix::fs::symlink("looped", &looped).expect("links");
    expect(
        &bounded(&["trace", "info", arg(&looped)]),
        2,
        &["looped", "it is a symbolic link loop"],
    );
    // And a good listing still reads.
    let bag = listing_bag(&dir.join("good"), &["run.db3"]);
    expect(
        &bounded(&["trace", "info", arg(&bag)]),
        0,
        &["/state", "std_msgs/msg/String"],
    );
}

#[test]
fn a_topic_listed_twice_keeps_every_message_or_is_refused() {
    let dir = scratch("topic_twice");
    let bag = dir.join("run.db3");
    db3(
        &bag,
        &[
            (1, "/state", "std_msgs/msg/String"),
            (2, "/state", "std_msgs/msg/String"),
        ],
        &[("std_msgs/msg/String", "ros2msg", "string data\n")],
        &[
            (1, 1_000_000_000, &string_message("A")),
            (2, 2_000_000_000, &string_message("B")),
            (1, 3_000_000_000, &string_message("A")),
        ],
    );
    let output = bounded(&["trace", "info", "--format", "json", arg(&bag)]);
    expect(&output, 0, &["\"count\": 3"]);
    // The elements in log-time order, from both rows.
    state_project(&dir, "run.db3", "");
    let export = dir.join("run.jsonl");
    let output = export_run(&dir, &export);
    expect(&output, 0, &[]);
    let states: Vec<String> = std::fs::read_to_string(&export)
        .expect("reads the export")
        .lines()
        .map(|line| {
            let element: serde_json::Value = serde_json::from_str(line).expect("JSON");
            element["state"].as_str().unwrap_or_default().to_owned()
        })
        .collect();
    assert_eq!(states, ["A", "B", "A"]);

    // Two types for one topic name: refused, naming the topic.
    db3(
        &bag,
        &[
            (1, "/state", "std_msgs/msg/String"),
            (2, "/state", "std_msgs/msg/Float64"),
        ],
        &[("std_msgs/msg/String", "ros2msg", "string data\n")],
        &[(1, 1_000_000_000, &string_message("A"))],
    );
    let output = bounded(&["trace", "info", arg(&bag)]);
    expect(
        &output,
        2,
        &[
            "run.db3",
            "topic `/state` is listed with type `std_msgs/msg/Float64` here but `std_msgs/msg/String` here too",
        ],
    );

    // Two MCAP channels of one topic.
    let path = dir.join("run.mcap");
    let file = std::io::BufWriter::new(std::fs::File::create(&path).expect("creates the file"));
    let mut writer = mcap::Writer::new(file).expect("starts the MCAP file");
    let schema = writer
        .add_schema("std_msgs/msg/String", "ros2msg", b"string data\n")
        .expect("adds the schema");
    let channels = [
        writer
            .add_channel(schema, "/state", "cdr", &Default::default())
            .expect("adds a channel"),
        writer
            .add_channel(schema, "/state", "cdr", &Default::default())
            .expect("adds a channel"),
    ];
    for (sequence, (channel, text)) in [(0, "A"), (1, "B"), (0, "A")].into_iter().enumerate() {
        let time = (sequence as u64 + 1) * 1_000_000_000;
        writer
            .write_to_known_channel(
                &mcap::records::MessageHeader {
                    channel_id: channels[channel],
                    sequence: sequence as u32,
                    log_time: time,
                    publish_time: time,
                },
                &string_message(text),
            )
            .expect("writes a message");
    }
    writer.finish().expect("finishes the MCAP file");
    let output = bounded(&["trace", "info", "--format", "json", arg(&path)]);
    expect(&output, 0, &["\"count\": 3"]);
}

/// The files in `dir`, sorted.
fn listing(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .expect("lists the folder")
        .map(|entry| {
            entry
                .expect("an entry")
                .file_name()
                .to_string_lossy()
                .into_owned()
        })
        .collect();
    names.sort();
    names
}

#[test]
fn a_wal_database_or_a_hot_journal_is_read_without_writing() {
    // WAL mode: a read-only open would create `run.db3-shm` (and `-wal`)
    // inside the recording.
    let dir = scratch("wal");
    let bag = dir.join("bag");
    std::fs::create_dir_all(&bag).expect("creates the bag folder");
    let connection = state_db3(&bag.join("run.db3"), false);
    let mode: String = connection
        .query_row("PRAGMA journal_mode=WAL", [], |row| row.get(0))
        .expect("sets WAL mode");
    assert_eq!(mode, "wal");
    drop(connection);
    let before = listing(&bag);
    assert_eq!(before, ["run.db3"]);
    expect(
        &bounded(&["trace", "info", arg(&bag)]),
        0,
        &["/state", "std_msgs/msg/String"],
    );
    state_project(&dir, "bag", "");
    expect(&bounded(&["check", arg(&dir)]), 0, &["no problems found"]);
    assert_eq!(listing(&bag), before, "srtr wrote into the recording");

    // A hot journal: a copy taken while a transaction was under way.
    let dir = scratch("hot_journal");
    let source = dir.join("source");
    std::fs::create_dir_all(&source).expect("creates a folder");
    let mut connection = state_db3(&source.join("run.db3"), false);
    connection
        .pragma_update(None, "cache_size", 1)
        .expect("a tiny cache, so that pages spill");
    let transaction = connection.transaction().expect("begins");
    for _ in 0..200 {
        transaction
            .execute(
                "INSERT INTO messages (topic_id, timestamp, data) VALUES (1, 3000000000, zeroblob(4000))",
                [],
            )
            .expect("inserts");
    }
    let bag = dir.join("bag");
    std::fs::create_dir_all(&bag).expect("creates the bag folder");
    for name in ["run.db3", "run.db3-journal"] {
        std::fs::copy(source.join(name), bag.join(name)).expect("copies mid-transaction");
    }
    transaction.rollback().expect("rolls back");
    let before = listing(&bag);
    // Read as it stands, the file would count the 200 rolled-back
    // messages: it is refused, with the fix.
    let output = bounded(&["trace", "info", arg(&bag)]);
    let text = format!("{}{}", common::stdout(&output), common::stderr(&output));
    assert!(!text.contains("readonly"), "{text}");
    expect(
        &output,
        2,
        &[
            "run.db3",
            "a hot journal, `run.db3-journal`",
            "PRAGMA integrity_check",
        ],
    );
    assert_eq!(listing(&bag), before, "srtr wrote into the recording");

    // A write-ahead log with frames not yet folded in: a bag copied while
    // it was being recorded. Its messages are not in `run.db3` alone.
    let dir = scratch("live_wal");
    let source = dir.join("source");
    std::fs::create_dir_all(&source).expect("creates a folder");
    let connection = state_db3(&source.join("run.db3"), false);
    let mode: String = connection
        .query_row("PRAGMA journal_mode=WAL", [], |row| row.get(0))
        .expect("sets WAL mode");
    assert_eq!(mode, "wal");
    connection
        .pragma_update(None, "wal_autocheckpoint", 0)
        .expect("no checkpoint");
    connection
        .execute(
            "INSERT INTO messages (topic_id, timestamp, data) VALUES (1, 3000000000, zeroblob(40))",
            [],
        )
        .expect("inserts");
    let bag = dir.join("bag");
    std::fs::create_dir_all(&bag).expect("creates the bag folder");
    for name in ["run.db3", "run.db3-wal"] {
        std::fs::copy(source.join(name), bag.join(name)).expect("copies while recording");
    }
    drop(connection);
    let before = listing(&bag);
    expect(
        &bounded(&["trace", "info", arg(&bag)]),
        2,
        &[
            "its write-ahead log `run.db3-wal` holds messages",
            "wal_checkpoint(TRUNCATE)",
        ],
    );
    assert_eq!(listing(&bag), before, "srtr wrote into the recording");
}

#[test]
fn a_message_larger_than_the_cap_is_an_error_not_an_allocation() {
    let dir = scratch("zeroblob");
    let bag = dir.join("run.db3");
    let connection = rusqlite::Connection::open(&bag).expect("creates the database");
    connection
        .execute_batch(
            "CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT NOT NULL, type TEXT NOT NULL,
               serialization_format TEXT NOT NULL, offered_qos_profiles TEXT NOT NULL,
               type_description_hash TEXT NOT NULL);
             CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER NOT NULL,
               timestamp INTEGER NOT NULL,
               data BLOB GENERATED ALWAYS AS (zeroblob(900000000)) VIRTUAL);
             CREATE TABLE message_definitions(id INTEGER PRIMARY KEY, topic_type TEXT NOT NULL,
               encoding TEXT NOT NULL, encoded_message_definition TEXT NOT NULL,
               type_description_hash TEXT NOT NULL);
             INSERT INTO topics VALUES (1, '/state', 'std_msgs/msg/String', 'cdr', '', '');
             INSERT INTO message_definitions VALUES
               (1, 'std_msgs/msg/String', 'ros2msg', 'string data', '');
             INSERT INTO messages (id, topic_id, timestamp) VALUES (1, 1, 1000000000);",
        )
        .expect("builds the database");
    drop(connection);
    assert!(std::fs::metadata(&bag).expect("exists").len() < 64 << 10);
    state_project(&dir, "run.db3", "");
    let export = dir.join("run.jsonl");
    let output = export_run(&dir, &export);
    expect(
        &output,
        2,
        &[
            "run.db3",
            "message row 1 of the `messages` table is larger than the 256 MiB srtr reads in one message",
        ],
    );
}

#[test]
fn a_type_of_many_fields_and_a_recording_of_many_topics_are_read_in_linear_time() {
    // 80,000 fields in one type: `check` took 73 s (debug) through a
    // quadratic duplicate check, `trace map` 67 s through words found per
    // candidate per slot.
    let dir = scratch("wide");
    let mut text = String::from("string data\n");
    for field in 0..80_000 {
        text.push_str(&format!("float64 f{field}\n"));
    }
    let mut data = string_message("A");
    data.resize(data.len() + 4 + 8 * 80_000, 0);
    db3(
        &dir.join("run.db3"),
        &[(1, "/state", "big/msg/Big")],
        &[("big/msg/Big", "ros2msg", &text)],
        &[(1, 1_000_000_000, &data)],
    );
    state_project(&dir, "run.db3", "");
    rewrite_inputs(&dir, "x = \"/state.f79999\"\n");
    expect(&bounded(&["check", arg(&dir)]), 0, &["no problems found"]);
    let alone = scratch("wide_machine");
    std::fs::copy(dir.join("m.rsm"), alone.join("m.rsm")).expect("copies");
    expect(
        &bounded(&[
            "trace",
            "map",
            arg(&alone.join("m.rsm")),
            "--bag",
            arg(&dir.join("run.db3")),
        ]),
        0,
        &["tick = \"/state\""],
    );

    // 40,000 topics: `trace info` looked each definition up in an
    // unindexed table and scanned `messages` once per topic (minutes).
    let dir = scratch("topics");
    let bag = dir.join("run.db3");
    let mut connection = db3(&bag, &[], &[], &[]);
    let transaction = connection.transaction().expect("begins");
    let message = string_message("A");
    for topic in 0..40_000i64 {
        let type_name = format!("p/msg/T{topic}");
        transaction
            .execute(
                "INSERT INTO topics VALUES (?1, ?2, ?3, 'cdr', '', '')",
                rusqlite::params![topic + 1, format!("/t{topic}"), type_name],
            )
            .expect("inserts");
        transaction
            .execute(
                "INSERT INTO message_definitions (topic_type, encoding, \
                 encoded_message_definition, type_description_hash) \
                 VALUES (?1, 'ros2msg', 'string data\n', '')",
                rusqlite::params![type_name],
            )
            .expect("inserts");
        transaction
            .execute(
                "INSERT INTO messages (topic_id, timestamp, data) VALUES (?1, ?2, ?3)",
                rusqlite::params![topic + 1, (topic + 1) * 1000, message],
            )
            .expect("inserts");
    }
    transaction.commit().expect("commits");
    drop(connection);
    expect(
        &bounded(&["trace", "info", arg(&bag)]),
        0,
        &["40000 on 40000 topics", "/t39999"],
    );
}

/// Replaces the `[traces.run.inputs]` of `dir`'s srtr.toml with `inputs`.
fn rewrite_inputs(dir: &Path, inputs: &str) {
    crate::rewrite(&dir.join("srtr.toml"), |text| {
        let head = text
            .split("[traces.run.inputs]")
            .next()
            .unwrap_or_default()
            .to_owned();
        format!("{head}[traces.run.inputs]\n{inputs}")
    });
}

/// A recording copied without its metadata.yaml is read by listing its
/// folder: a link there may not lead out of it either.
#[test]
fn a_folder_without_metadata_keeps_its_links_inside() {
    let dir = scratch("no_metadata_link");
    state_db3(&dir.join("outside.db3"), false);
    let bag = dir.join("bag");
    std::fs::create_dir_all(&bag).expect("mkdir");
    std::os::unix::fs::symlink(dir.join("outside.db3"), bag.join("run_0.db3")).expect("links");
    let output = bounded(&["trace", "info", arg(&bag)]);
    expect(
        &output,
        2,
        &[
            "run_0.db3",
            "through a symbolic link, outside the recording",
        ],
    );
    // The same file inside is read.
    std::fs::remove_file(bag.join("run_0.db3")).expect("removes");
    std::fs::rename(dir.join("outside.db3"), bag.join("run_0.db3")).expect("moves");
    let output = bounded(&["trace", "info", arg(&bag)]);
    assert_eq!(output.status.code(), Some(0), "{}", common::stderr(&output));
}

/// A rosbag2 folder `bag` in `dir` whose `metadata.yaml` says
/// `compression_mode`/`compression_format` `compression` and whose
/// `run.db3` holds `/state` messages `A` (one zstd frame, when message
/// compressed) and `second`.
fn compressed_bag(dir: &Path, compression: Option<&str>, second: &[u8]) -> PathBuf {
    let bag = dir.join("bag");
    std::fs::create_dir_all(&bag).expect("mkdir");
    let first = match compression {
        Some("message") => zstd::bulk::compress(&string_message("A"), 3).expect("compresses"),
        _ => string_message("A"),
    };
    db3(
        &bag.join("run.db3"),
        &[(1, "/state", "std_msgs/msg/String")],
        &[("std_msgs/msg/String", "ros2msg", "string data\n")],
        &[(1, 1_000_000_000, &first), (1, 2_000_000_000, second)],
    );
    let mut metadata =
        "rosbag2_bagfile_information:\n  relative_file_paths: [run.db3]\n".to_owned();
    if let Some(mode) = compression {
        metadata += &format!("  compression_mode: {mode}\n  compression_format: zstd\n");
    }
    std::fs::write(bag.join("metadata.yaml"), metadata).expect("writes the metadata");
    state_project(dir, "bag", "");
    bag
}

#[test]
fn a_zstd_bomb_or_a_corrupt_frame_in_a_message_is_a_bounded_error() {
    // 256 frames of 64 MiB of zeros each, a few hundred KiB in all: 16 GiB
    // decompressed, four times the memory srtr may have here.
    let frame = zstd::bulk::compress(&vec![0u8; 64 << 20], 1).expect("compresses");
    let bomb = frame.repeat(256);
    assert!(bomb.len() < 4 << 20, "{}", bomb.len());
    let dir = scratch("zstd_bomb");
    compressed_bag(&dir, Some("message"), &bomb);
    expect(
        &export_run(&dir, &dir.join("run.jsonl")),
        2,
        &[
            "run.db3",
            "topic `/state`, the message at log time 2000000000",
            "it decompresses to more than 256 MiB, the most srtr reads in one message",
        ],
    );

    // A frame cut short, found by its magic in a bag whose metadata says
    // nothing of compression.
    let whole = zstd::bulk::compress(&string_message("B"), 3).expect("compresses");
    let dir = scratch("zstd_corrupt");
    compressed_bag(&dir, None, &whole[..whole.len() - 3]);
    expect(
        &export_run(&dir, &dir.join("run.jsonl")),
        2,
        &[
            "run.db3",
            "topic `/state`",
            "its zstd frame cannot be decompressed",
        ],
    );
    // Without the magic, where metadata.yaml promises compressed messages.
    let dir = scratch("zstd_missing");
    compressed_bag(&dir, Some("message"), &string_message("B"));
    expect(
        &export_run(&dir, &dir.join("run.jsonl")),
        2,
        &[
            "run.db3",
            "topic `/state`",
            "its data is not a zstd frame, but `metadata.yaml` says `compression_mode: message`",
        ],
    );
}

#[test]
fn a_file_compressed_storage_file_that_is_not_zstd_is_refused() {
    let dir = scratch("zstd_file");
    let bag = compressed_bag(&dir, Some("file"), &string_message("B"));
    let db3 = std::fs::read(bag.join("run.db3")).expect("reads");
    std::fs::remove_file(bag.join("run.db3")).expect("removes");
    let metadata = std::fs::read_to_string(bag.join("metadata.yaml")).expect("reads");
    std::fs::write(
        bag.join("metadata.yaml"),
        metadata.replace("run.db3", "run.db3.zstd"),
    )
    .expect("writes");
    let cache = dir.join("cache");
    let cache_env = [("XDG_CACHE_HOME", Some(cache.to_str().expect("UTF-8")))];
    let info = || crate::bounded_with(&common::root(), &["trace", "info", arg(&bag)], &cache_env);
    // Not compressed at all, then cut short: the file and what it is not.
    std::fs::write(bag.join("run.db3.zstd"), &db3).expect("writes");
    expect(
        &info(),
        2,
        &["run.db3.zstd", "it is not a whole zstd stream"],
    );
    let whole = zstd::encode_all(&db3[..], 3).expect("compresses");
    std::fs::write(bag.join("run.db3.zstd"), &whole[..whole.len() / 2]).expect("writes");
    expect(
        &info(),
        2,
        &["run.db3.zstd", "it is not a whole zstd stream"],
    );
    // Nothing is left in the cache of a copy that failed; the whole file
    // reads.
    let copies = || {
        std::fs::read_dir(cache.join("srtr/rosbag2"))
            .map(|entries| entries.count())
            .unwrap_or(0)
    };
    assert_eq!(copies(), 0);
    std::fs::write(bag.join("run.db3.zstd"), &whole).expect("writes");
    expect(&info(), 0, &["/state", "decompressed once into"]);
    assert_eq!(copies(), 1);
}

#[test]
fn a_recording_of_many_storage_files_is_read_with_few_handles() {
    // 300 split files, read by a process that may open 100: every file is
    // read, the least recently used closed and opened again when needed.
    let dir = scratch("many_files");
    let bag = dir.join("bag");
    std::fs::create_dir_all(&bag).expect("creates the bag folder");
    const FILES: i64 = 300;
    for i in 0..FILES {
        let state = if i % 2 == 0 { "A" } else { "B" };
        db3(
            &bag.join(format!("run_{i}.db3")),
            &[(1, "/state", "std_msgs/msg/String")],
            &[("std_msgs/msg/String", "ros2msg", "string data\n")],
            &[(1, (i + 1) * 1_000_000_000, &string_message(state))],
        );
    }
    state_project(&dir, "bag", "");
    let limited = |args: &[&str]| {
        std::process::Command::new("prlimit")
            .arg("--nofile=100")
            .arg("--")
            .arg(env!("CARGO_BIN_EXE_srtr"))
            .args(args)
            .stdin(std::process::Stdio::null())
            .output()
            .expect("prlimit runs")
    };
    let output = limited(&["trace", "info", arg(&bag)]);
    expect(&output, 0, &["/state", "300"]);
    let out = dir.join("all.jsonl");
    let output = limited(&[
        "trace",
        "export",
        arg(&dir),
        "--trace",
        "run",
        "-o",
        arg(&out),
    ]);
    expect(&output, 0, &["300 elements"]);
    let text = std::fs::read_to_string(&out).expect("exported");
    assert_eq!(text.lines().count(), 300);
    assert!(
        text.lines().last().is_some_and(|l| l.contains("\"B\"")),
        "{text}"
    );
    expect(&limited(&["check", arg(&dir)]), 0, &[]);
}
