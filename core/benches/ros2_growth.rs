//! Benchmarks of how reading a ROS 2 recording grows with its size
//! (issue 33 targets): a `.db3` whose one message type has 80,000 fields,
//! opened as a mapped trace (what `srtr check` does) ≤ 0.5 s and guessed a
//! mapping for (what `srtr trace map` does) ≤ 0.5 s; a `.db3` of 40,000
//! topics, each of its own type, opened and summarised (what `srtr trace
//! info` does) ≤ 1 s, and opened as a mapped trace ≤ 1 s.
//!
//! `cargo bench -p srtr-core --bench ros2_growth` writes both recordings to
//! a temporary folder (or to `$SRTR_BENCH_DIR`, kept for timing the
//! commands), then prints the median, minimum and maximum of each.

use std::hint::black_box;
use std::path::Path;
use std::time::{Duration, Instant};

use srtr_core::trace::{Recording, TraceFile, guess_mapping};

mod fixtures;

use fixtures::report;

const FIELDS: usize = 80_000;
const TOPICS: usize = 40_000;

/// A machine of two `num` inputs, whose names match no field.
const MACHINE: &str = "machine M {
  states A, B;
  input x: num;
  input y: num;
  transition {
    if (x > y) {
      return B;
    }
    return A;
  }
}
";

/// A `string` holding `text`, then `padding` zero bytes, little-endian CDR.
fn message(text: &str, padding: usize) -> Vec<u8> {
    let mut data = vec![0, 1, 0, 0];
    data.extend_from_slice(&(text.len() as u32 + 1).to_le_bytes());
    data.extend_from_slice(text.as_bytes());
    data.push(0);
    data.resize(data.len() + padding, 0);
    data
}

/// `/big`, of `big/msg/Big`: `string data`, then `float64 f0` … `f79999`;
/// three messages.
fn write_wide(path: &Path) {
    let mut connection = rusqlite::Connection::open(path).expect("creates the database");
    connection
        .execute_batch(fixtures::ROSBAG2_SCHEMA)
        .expect("creates the tables");
    let mut text = String::from("string data\n");
    for field in 0..FIELDS {
        text.push_str(&format!("float64 f{field}\n"));
    }
    let transaction = connection.transaction().expect("begins");
    transaction
        .execute(
            "INSERT INTO topics VALUES (1, '/big', 'big/msg/Big', 'cdr', '', '')",
            [],
        )
        .expect("inserts");
    transaction
        .execute(
            "INSERT INTO message_definitions VALUES (1, 'big/msg/Big', 'ros2msg', ?1, '')",
            [&text],
        )
        .expect("inserts");
    for k in 1..=3i64 {
        transaction
            .execute(
                "INSERT INTO messages VALUES (?1, 1, ?2, ?3)",
                rusqlite::params![k, k * 1_000_000_000, message("A", 4 + 8 * FIELDS)],
            )
            .expect("inserts");
    }
    transaction.commit().expect("commits");
}

/// `/t0` … `/t39999`, each of its own type `p/msg/Ti` (`string data`),
/// one message each.
fn write_topics(path: &Path) {
    let mut connection = rusqlite::Connection::open(path).expect("creates the database");
    connection
        .execute_batch(fixtures::ROSBAG2_SCHEMA)
        .expect("creates the tables");
    let transaction = connection.transaction().expect("begins");
    let data = message("A", 0);
    for topic in 0..TOPICS as i64 {
        let type_name = format!("p/msg/T{topic}");
        transaction
            .execute(
                "INSERT INTO topics VALUES (?1, ?2, ?3, 'cdr', '', '')",
                rusqlite::params![topic + 1, format!("/t{topic}"), type_name],
            )
            .expect("inserts");
        transaction
            .execute(
                "INSERT INTO message_definitions VALUES (?1, ?2, 'ros2msg', 'string data\n', '')",
                rusqlite::params![topic + 1, type_name],
            )
            .expect("inserts");
        transaction
            .execute(
                "INSERT INTO messages VALUES (?1, ?1, ?2, ?3)",
                rusqlite::params![topic + 1, (topic + 1) * 1000, data],
            )
            .expect("inserts");
    }
    transaction.commit().expect("commits");
}

/// The mapping of `path`'s trace `run` in a project written to `dir`.
fn mapping(dir: &Path, bag: &str, tick: &str, x: &str, y: &str) -> srtr_core::project::RosMapping {
    std::fs::write(dir.join("m.rsm"), MACHINE).expect("writes");
    let project = dir.join(format!("{bag}.toml"));
    std::fs::write(
        &project,
        format!(
            "machine = \"m.rsm\"\n\n[traces.run]\npath = \"{bag}\"\ntick = \"{tick}\"\n\
             state = \"{tick}.data\"\n\n[traces.run.inputs]\nx = \"{x}\"\ny = \"{y}\"\n"
        ),
    )
    .expect("writes");
    let parsed = srtr_core::project::load(&project).expect("the project parses");
    parsed.traces[0].ros.clone().expect("a mapping")
}

fn time(runs: usize, mut run: impl FnMut()) -> Vec<Duration> {
    (0..runs)
        .map(|_| {
            let started = Instant::now();
            run();
            started.elapsed()
        })
        .collect()
}

fn main() {
    let temp = tempfile::tempdir().expect("a temporary directory");
    let dir = std::env::var_os("SRTR_BENCH_DIR")
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|| temp.path().to_owned());
    std::fs::create_dir_all(&dir).expect("a folder");
    let wide = dir.join("wide.db3");
    let topics = dir.join("topics.db3");
    for path in [&wide, &topics] {
        let _ = std::fs::remove_file(path);
    }
    write_wide(&wide);
    write_topics(&topics);
    let machine = srtr_core::analyze(MACHINE)
        .machine
        .expect("the machine parses");

    let wide_mapping = mapping(&dir, "wide.db3", "/big", "/big.f79999", "/big.f40000");
    report(
        &format!("open a type of {FIELDS} fields as a trace"),
        time(7, || {
            black_box(TraceFile::open_ros(&wide, &wide_mapping, &[]).expect("opens"));
        }),
        Duration::from_millis(500),
    );
    report(
        &format!("guess a mapping for a type of {FIELDS} fields"),
        time(7, || {
            let mut recording = Recording::open(&wide).expect("opens");
            black_box(
                guess_mapping(&machine, &mut recording, "run", "wide.db3", None, &[])
                    .expect("guesses"),
            );
        }),
        Duration::from_millis(500),
    );
    report(
        &format!("open and summarise {TOPICS} topics"),
        time(7, || {
            let mut recording = Recording::open(&topics).expect("opens");
            black_box(recording.summaries().expect("summarises"));
        }),
        Duration::from_secs(1),
    );
    let topics_mapping = mapping(&dir, "topics.db3", "/t39999", "stamp", "stamp");
    report(
        &format!("open {TOPICS} topics as a trace"),
        time(7, || {
            black_box(TraceFile::open_ros(&topics, &topics_mapping, &[]).expect("opens"));
        }),
        Duration::from_secs(1),
    );
    report(
        &format!("guess a mapping for {TOPICS} topics"),
        time(3, || {
            let mut recording = Recording::open(&topics).expect("opens");
            black_box(
                guess_mapping(&machine, &mut recording, "run", "topics.db3", None, &[])
                    .expect("guesses"),
            );
        }),
        Duration::from_secs(1),
    );
}
