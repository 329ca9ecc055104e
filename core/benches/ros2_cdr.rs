//! The cost of pulling fields out of CDR messages with
//! `trace::Extractor` (target: well under 1 µs a message for a typical
//! nav_msgs/msg/Odometry, so that exporting a bag reaches 200,000 messages
//! a second with zstd on top).
//!
//! `cargo bench -p srtr-core --bench ros2_cdr` decodes the Odometry fixture
//! of `core/src/trace/ros2/testdata` (724 bytes, rosbags-encoded) many
//! times for a few sets of paths and prints the median time per message
//! over 15 runs of 200,000 messages each (`SRTR_BENCH_MESSAGES=N` for
//! another number, e.g. a few thousand under `valgrind --tool=callgrind`,
//! which counts instructions where the machine is too busy to time;
//! `SRTR_BENCH_CASE=TEXT` for only the cases whose label contains TEXT).

use std::hint::black_box;
use std::time::{Duration, Instant};

use srtr_core::trace::{Definitions, Extractor, parse_field_path};

const SCHEMA: &str = include_str!("../src/trace/ros2/testdata/nav_msgs_Odometry.ros2msg");
const MESSAGE: &[u8] = include_bytes!("../src/trace/ros2/testdata/odometry_le.cdr");

fn main() {
    let messages: u32 = std::env::var("SRTR_BENCH_MESSAGES")
        .ok()
        .and_then(|text| text.parse().ok())
        .unwrap_or(200_000);
    let mut definitions = Definitions::new();
    definitions
        .add_schema("nav_msgs/msg/Odometry", "ros2msg", SCHEMA)
        .expect("reads");
    let odometry = definitions
        .resolve("nav_msgs/msg/Odometry")
        .expect("resolves");
    let cases: [(&str, &[&str]); 4] = [
        (
            "position x, y and yaw quaternion z, w",
            &[
                "pose.pose.position.x",
                "pose.pose.position.y",
                "pose.pose.orientation.z",
                "pose.pose.orientation.w",
            ],
        ),
        (
            "stamp, frame ids, pose and twist (10 paths)",
            &[
                "header.stamp.sec",
                "header.stamp.nanosec",
                "header.frame_id",
                "child_frame_id",
                "pose.pose.position.x",
                "pose.pose.position.y",
                "pose.pose.orientation.z",
                "pose.pose.orientation.w",
                "twist.twist.linear.x",
                "twist.twist.angular.z",
            ],
        ),
        ("the last covariance entry", &["twist.covariance[35]"]),
        (
            "the stamp only (stops early)",
            &["header.stamp.sec", "header.stamp.nanosec"],
        ),
    ];
    let only = std::env::var("SRTR_BENCH_CASE").unwrap_or_default();
    for (label, paths) in cases {
        if !label.contains(&only) {
            continue;
        }
        let paths: Vec<_> = paths
            .iter()
            .map(|path| parse_field_path(path).expect("parses"))
            .collect();
        let extractor = Extractor::new(&odometry, &paths).expect("compiles");
        let mut runs: Vec<Duration> = (0..15)
            .map(|_| {
                let start = Instant::now();
                for _ in 0..messages {
                    black_box(extractor.extract(black_box(MESSAGE)).expect("decodes"));
                }
                start.elapsed()
            })
            .collect();
        runs.sort();
        let per_message = |run: Duration| run.as_secs_f64() * 1e9 / f64::from(messages);
        println!(
            "{label}: median {:.0} ns a message (min {:.0}, max {:.0}), {:.1} M messages/s",
            per_message(runs[runs.len() / 2]),
            per_message(runs[0]),
            per_message(runs[runs.len() - 1]),
            1e3 / per_message(runs[runs.len() / 2]),
        );
    }
}
