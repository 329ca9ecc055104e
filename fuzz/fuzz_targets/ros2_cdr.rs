//! Any bytes as a CDR message of a few standard ROS 2 types, through an
//! extractor of fields spread over each type: values or an error, never a
//! panic.
#![no_main]

use std::sync::{Arc, OnceLock};

use libfuzzer_sys::fuzz_target;
use srtr_core::trace::{Definitions, Extractor, MessageType, parse_field_path};

const ODOMETRY: &str = include_str!("../../core/src/trace/ros2/testdata/nav_msgs_Odometry.ros2msg");
const POSE_STAMPED: &str =
    include_str!("../../core/src/trace/ros2/testdata/geometry_msgs_PoseStamped.ros2msg");
/// Sequences of primitives, strings and messages, and a wide string.
const MIXED: &str = "bool flag\nint8 small\nuint16 medium\nfloat64[] values\nstring[] names\n\
    string<=8 short_name\ngeometry_msgs/Point[] points\nint32[3] triple\nuint8[] bytes\n\
    wstring wide\nint64 big\nfloat32 last\n\
    ===\nMSG: geometry_msgs/Point\nfloat64 x\nfloat64 y\nfloat64 z\n";

fn extractors() -> &'static Vec<Extractor> {
    static EXTRACTORS: OnceLock<Vec<Extractor>> = OnceLock::new();
    EXTRACTORS.get_or_init(|| {
        let resolve = |name: &str, schema: &str| -> Arc<MessageType> {
            let mut definitions = Definitions::new();
            definitions
                .add_schema(name, "ros2msg", schema)
                .expect("reads");
            definitions.resolve(name).expect("resolves")
        };
        let build = |ty: &Arc<MessageType>, paths: &[&str]| {
            let paths: Vec<_> = paths
                .iter()
                .map(|p| parse_field_path(p).expect("parses"))
                .collect();
            Extractor::new(ty, &paths).expect("compiles")
        };
        let odometry = resolve("nav_msgs/msg/Odometry", ODOMETRY);
        let pose_stamped = resolve("geometry_msgs/msg/PoseStamped", POSE_STAMPED);
        let mixed = resolve("srtr_test/msg/Mixed", MIXED);
        vec![
            build(
                &odometry,
                &[
                    "header.frame_id",
                    "pose.covariance[35]",
                    "twist.twist.angular.z",
                ],
            ),
            build(&odometry, &["child_frame_id"]),
            build(&pose_stamped, &["header.stamp.sec", "pose.orientation.w"]),
            build(
                &mixed,
                &["names[1]", "points[3].z", "bytes[2]", "wide", "last"],
            ),
            build(&mixed, &["short_name"]),
        ]
    })
}

fuzz_target!(|data: &[u8]| {
    for extractor in extractors() {
        let _ = extractor.extract(data);
    }
});
