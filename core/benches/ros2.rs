//! Benchmarks of a ROS 2 recording as a trace (issue targets, on a
//! generated 10-minute rosbag2 MCAP recording of 20 topics at 10–100 Hz,
//! about 1,000,000 CDR messages in zstd chunks of 768 KiB as `ros2 bag
//! record` writes them, the fig3 attacker mapped onto 6 of the topics):
//! opening it ≤ 1 s; one element at a random `t` ≤ 5 ms after opening; the
//! residual at a random `t` (what the server's hover computes) ≤ 10 ms;
//! exporting every element ≥ 200,000 recorded messages a second.
//! The same recording compressed as `ros2 bag record --compression-mode
//! message` writes it (each message a zstd frame, chunks uncompressed)
//! keeps the open and element targets; as `--compression-mode file`
//! (`run.mcap.zstd`) its first open decompresses it into the cache and
//! later opens cost as the uncompressed one.
//!
//! `cargo bench -p srtr-core --bench ros2` writes the recording to a
//! temporary folder (or to `$SRTR_BENCH_DIR`, kept for `srtr check`
//! timings), then prints the median, minimum and maximum of each. The file
//! was just written, so reads come from the page cache.

use std::collections::BTreeMap;
use std::hint::black_box;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use mcap::records::MessageHeader;
use mcap::{Compression, WriteOptions, Writer};
use srtr_core::trace::{Recording, TraceFile};

mod fixtures;

use fixtures::{Random, report};

const FIG3: &str = include_str!("../../samples/fig3/attacker.rsm");
const SECONDS: u64 = 600;

const STRING: &str = include_str!("../src/trace/ros2/testdata/std_msgs_String.ros2msg");
const FLOAT64: &str = include_str!("../src/trace/ros2/testdata/std_msgs_Float64.ros2msg");
const POINT_STAMPED: &str =
    include_str!("../src/trace/ros2/testdata/geometry_msgs_PointStamped.ros2msg");
const ODOMETRY: &str = include_str!("../src/trace/ros2/testdata/nav_msgs_Odometry.ros2msg");

#[derive(Clone, Copy)]
enum Kind {
    State,
    Float64,
    PointStamped,
    Odometry,
}

/// The topics: name, type, rate in Hz. 20 topics, 1,660 messages a second.
fn topics() -> Vec<(String, Kind, u64)> {
    let mut topics = vec![
        ("/attacker/state".to_owned(), Kind::State, 10),
        ("/vision/ball".to_owned(), Kind::PointStamped, 100),
        ("/odom".to_owned(), Kind::Odometry, 100),
        ("/planner/target_angle".to_owned(), Kind::Float64, 50),
        ("/attacker/last_kick".to_owned(), Kind::Float64, 10),
        ("/attacker/time_in_kick".to_owned(), Kind::Float64, 10),
    ];
    let fillers = [
        (Kind::Odometry, 100),
        (Kind::PointStamped, 100),
        (Kind::Float64, 100),
        (Kind::Odometry, 100),
        (Kind::PointStamped, 100),
        (Kind::Float64, 100),
        (Kind::Float64, 100),
        (Kind::PointStamped, 100),
        (Kind::Float64, 100),
        (Kind::Odometry, 100),
        (Kind::Float64, 100),
        (Kind::PointStamped, 100),
        (Kind::Float64, 90),
        (Kind::Float64, 90),
    ];
    for (i, (kind, rate)) in fillers.into_iter().enumerate() {
        topics.push((format!("/robot/sensor_{i}"), kind, rate));
    }
    topics
}

/// CDR little-endian, aligned from the byte after the 4-byte header.
struct Cdr(Vec<u8>);

impl Cdr {
    fn new() -> Cdr {
        Cdr(vec![0, 1, 0, 0])
    }
    fn align(&mut self, n: usize) {
        while !(self.0.len() - 4).is_multiple_of(n) {
            self.0.push(0);
        }
    }
    fn u32(&mut self, v: u32) {
        self.align(4);
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn f64(&mut self, v: f64) {
        self.align(8);
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn string(&mut self, s: &str) {
        self.u32(s.len() as u32 + 1);
        self.0.extend_from_slice(s.as_bytes());
        self.0.push(0);
    }
    fn header(&mut self, ns: u64) {
        self.u32((ns / 1_000_000_000) as u32);
        self.u32((ns % 1_000_000_000) as u32);
        self.string("map");
    }
}

fn message(kind: Kind, ns: u64, k: u64) -> Vec<u8> {
    let x = (k % 1000) as f64 * 0.01;
    let mut c = Cdr::new();
    match kind {
        Kind::State => c.string(["START", "GOTO", "KICK"][(k / 7 % 3) as usize]),
        Kind::Float64 => c.f64(x * 0.5),
        Kind::PointStamped => {
            c.header(ns);
            for v in [x, 40.0 - x, 0.0] {
                c.f64(v);
            }
        }
        Kind::Odometry => {
            c.header(ns);
            c.string("base_link");
            for v in [
                x - 50.0,
                x * 0.1,
                0.0,
                0.0,
                0.0,
                (x * 0.05).sin(),
                (x * 0.05).cos(),
            ] {
                c.f64(v);
            }
            for _ in 0..36 {
                c.f64(0.01);
            }
            for _ in 0..6 {
                c.f64(0.1);
            }
            for _ in 0..36 {
                c.f64(0.01);
            }
        }
    }
    c.0
}

/// Writes the recording; the number of messages. `per_message`: each
/// message's data one zstd frame (rosbag2's message compression, level 1
/// as its default) in uncompressed chunks, instead of zstd chunks.
fn write_recording(path: &Path, per_message: bool) -> u64 {
    let file = std::io::BufWriter::new(std::fs::File::create(path).expect("creates"));
    let mut writer = Writer::with_options(
        file,
        WriteOptions::new()
            .profile("ros2")
            .compression((!per_message).then_some(Compression::Zstd))
            .chunk_size(Some(768 * 1024)),
    )
    .expect("a writer");
    let mut channels = Vec::new();
    for (name, kind, rate) in topics() {
        let (type_name, text) = match kind {
            Kind::State => ("std_msgs/msg/String", STRING),
            Kind::Float64 => ("std_msgs/msg/Float64", FLOAT64),
            Kind::PointStamped => ("geometry_msgs/msg/PointStamped", POINT_STAMPED),
            Kind::Odometry => ("nav_msgs/msg/Odometry", ODOMETRY),
        };
        let schema = writer
            .add_schema(type_name, "ros2msg", text.as_bytes())
            .expect("a schema");
        let channel = writer
            .add_channel(schema, &name, "cdr", &BTreeMap::new())
            .expect("a channel");
        channels.push((channel, kind, rate));
    }
    // Every topic's messages in order of log time, offset a little per topic.
    let start = 1_700_000_000_000_000_000u64;
    let mut events: Vec<(u64, usize, u64)> = Vec::new();
    for (index, &(_, _, rate)) in channels.iter().enumerate() {
        let period = 1_000_000_000 / rate;
        for k in 0..SECONDS * rate {
            events.push((start + k * period + index as u64 * 1_000, index, k));
        }
    }
    events.sort_unstable();
    for &(ns, index, k) in &events {
        let (channel, kind, _) = channels[index];
        let data = message(kind, ns, k);
        let data = if per_message {
            zstd::bulk::compress(&data, 1).expect("compresses")
        } else {
            data
        };
        writer
            .write_to_known_channel(
                &MessageHeader {
                    channel_id: channel,
                    sequence: k as u32,
                    log_time: ns,
                    publish_time: ns,
                },
                &data,
            )
            .expect("writes");
    }
    writer.finish().expect("finishes");
    events.len() as u64
}

const PROJECT: &str = r#"machine = "attacker.rsm"

[traces.run]
path = "run.mcap"
tick = "/attacker/state"
state = "/attacker/state.data"

[traces.run.inputs]
ballLoc = "/vision/ball.point"
robotLoc = "/odom.pose.pose.position"
robotAng = { field = "/odom.pose.pose.orientation", as = "yaw" }
targetAng = "/planner/target_angle.data"
time = "stamp"

[traces.run.vars]
lastKick = "/attacker/last_kick.data"
timeInKick = "/attacker/time_in_kick.data"
"#;

/// The open and element-at-a-random-t timings of the recording at `path`.
fn open_and_element(label: &str, path: &Path, mapping: &srtr_core::trace::RosMapping) {
    let open = || TraceFile::open_ros(path, mapping, &[]).expect("opens");
    let samples: Vec<Duration> = (0..15)
        .map(|_| {
            let started = Instant::now();
            black_box(open());
            started.elapsed()
        })
        .collect();
    report(&format!("{label}: open"), samples, Duration::from_secs(1));
    let mut trace = open();
    let steps = trace.timesteps().expect("lists");
    let mut random = Random(7);
    let samples: Vec<Duration> = (0..200)
        .map(|_| {
            let t = steps[random.below(steps.len() as u64) as usize];
            let started = Instant::now();
            black_box(trace.get(t).expect("reads"));
            started.elapsed()
        })
        .collect();
    report(
        &format!("{label}: element at a random t"),
        samples,
        Duration::from_millis(5),
    );
}

/// The recording compressed as rosbag2's two modes do it, in folders of
/// `dir` with their `metadata.yaml`: the open and element timings of each,
/// and the first (decompressing) open of the file-compressed one.
fn compressed(dir: &Path, plain: &Path, mapping: &srtr_core::trace::RosMapping) {
    let metadata = |file: &str, mode: &str| {
        format!(
            "rosbag2_bagfile_information:\n  version: 9\n  storage_identifier: mcap\n  \
             relative_file_paths:\n    - {file}\n  compression_mode: {mode}\n  \
             compression_format: zstd\n"
        )
    };
    let message = dir.join("message");
    std::fs::create_dir_all(&message).expect("a folder");
    write_recording(&message.join("run.mcap"), true);
    std::fs::write(
        message.join("metadata.yaml"),
        metadata("run.mcap", "message"),
    )
    .expect("writes");
    open_and_element("message-compressed (zstd per message)", &message, mapping);

    let file = dir.join("file");
    std::fs::create_dir_all(&file).expect("a folder");
    let compressed = zstd::encode_all(
        std::io::BufReader::new(std::fs::File::open(plain).expect("opens")),
        3,
    )
    .expect("compresses");
    std::fs::write(file.join("run.mcap.zstd"), compressed).expect("writes");
    std::fs::write(
        file.join("metadata.yaml"),
        metadata("run.mcap.zstd", "file"),
    )
    .expect("writes");
    // The recording layer, with a cache in the bench's folder (never the
    // user's): what file compression changes; the trace above it is the
    // uncompressed one's.
    let cache = dir.join("cache");
    let _ = std::fs::remove_dir_all(&cache);
    let started = Instant::now();
    black_box(Recording::open_with_cache(&file, Some(&cache)).expect("opens"));
    report(
        "file-compressed (.mcap.zstd): first open, decompressing",
        vec![started.elapsed()],
        Duration::from_secs(10),
    );
    let opens = |path: &Path| -> Vec<Duration> {
        (0..15)
            .map(|_| {
                let started = Instant::now();
                black_box(Recording::open_with_cache(path, Some(&cache)).expect("opens"));
                started.elapsed()
            })
            .collect()
    };
    report(
        "uncompressed: the recording's open",
        opens(plain),
        Duration::from_secs(1),
    );
    report(
        "file-compressed (.mcap.zstd): later opens, from the cache",
        opens(&file),
        Duration::from_secs(1),
    );
}

fn main() {
    let temp = tempfile::tempdir().expect("a temporary directory");
    let dir = std::env::var_os("SRTR_BENCH_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| temp.path().to_owned());
    std::fs::create_dir_all(&dir).expect("a folder");
    let path = dir.join("run.mcap");
    let begun = Instant::now();
    let messages = write_recording(&path, false);
    let size = std::fs::metadata(&path).expect("written").len();
    println!(
        "wrote {messages} messages on 20 topics in {:.2?}: {:.1} MB",
        begun.elapsed(),
        size as f64 / 1e6
    );
    // A project around it, with corrections spread over the recording, for
    // timing `srtr check` as a whole process.
    std::fs::write(dir.join("attacker.rsm"), FIG3).expect("writes");
    let mut project = PROJECT.to_owned();
    for i in 0..10u64 {
        project += &format!(
            "\n[[corrections]]\ntrace = \"run\"\ntime = {}.05\nexpect = \"KICK\"\n",
            30 + i * 55
        );
    }
    std::fs::write(dir.join("srtr.toml"), project).expect("writes");
    let parsed = srtr_core::project::load(&dir.join("srtr.toml")).expect("the project parses");
    let mapping = parsed.traces[0].ros.clone().expect("a mapping");

    let open = || TraceFile::open_ros(&path, &mapping, &[]).expect("opens");
    let samples: Vec<Duration> = (0..15)
        .map(|_| {
            let started = Instant::now();
            black_box(open());
            started.elapsed()
        })
        .collect();
    report(
        "open (indexes of 6 topics)",
        samples,
        Duration::from_secs(1),
    );

    let mut trace = open();
    let steps = trace.timesteps().expect("lists");
    let ticks = steps.len() as u64;
    let mut random = Random(7);
    let samples: Vec<Duration> = (0..200)
        .map(|_| {
            let t = steps[random.below(ticks) as usize];
            let started = Instant::now();
            black_box(trace.get(t).expect("reads"));
            started.elapsed()
        })
        .collect();
    report("element at a random t", samples, Duration::from_millis(5));

    let analysis = srtr_core::analyze(FIG3);
    let machine = analysis.runnable().expect("fig3 checks clean");
    let repairability = srtr_core::repairability::analyze(machine);
    let params = machine.param_values();
    let samples: Vec<Duration> = (0..200)
        .map(|_| {
            let t = steps[random.below(ticks) as usize];
            let started = Instant::now();
            let element = trace.get(t).expect("reads").expect("complete");
            let env = srtr_core::eval::bind(machine, &element).expect("binds");
            let symbolic = |id| repairability.is_repairable(id);
            black_box(
                srtr_core::residual::residual(machine, &params, &symbolic, &env)
                    .expect("a residual"),
            );
            started.elapsed()
        })
        .collect();
    report("residual at a random t", samples, Duration::from_millis(10));

    let samples: Vec<Duration> = (0..5)
        .map(|_| {
            let mut trace = open();
            let started = Instant::now();
            let sink = std::io::sink();
            let mut out = std::io::BufWriter::new(sink);
            for position in 0..trace.len() {
                let element = trace
                    .element_at(position)
                    .expect("reads")
                    .expect("an element");
                serde_json::to_writer(&mut out, &element).expect("writes");
            }
            started.elapsed()
        })
        .collect();
    let mut sorted = samples.clone();
    // 200,000 messages a second.
    let target = Duration::from_secs_f64(messages as f64 / 200_000.0);
    report("export every element (as JSON Lines)", samples, target);
    sorted.sort();
    let median = sorted[sorted.len() / 2];
    println!(
        "  = {:.0} recorded messages a second",
        messages as f64 / median.as_secs_f64()
    );
    compressed(&dir, &path, &mapping);
    if std::env::var_os("SRTR_BENCH_DIR").is_some() {
        println!("kept the recording and its project in {}", dir.display());
    }
}
