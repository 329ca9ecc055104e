"""Writes the CDR fixtures of the ros2 tests with an independent encoder.

    pip install rosbags==0.11.9
    python3 make_fixtures.py      # in this folder

rosbags serialises as rosbag2 stores messages (CDR, encapsulation header
00 01 little-endian or 00 00 big-endian). Each fixture is written once per
byte order: NAME_le.cdr and NAME_be.cdr.
"""

import numpy as np
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

store = get_typestore(Stores.ROS2_HUMBLE)

# A type that exercises every alignment rule: 1-, 2-, 4- and 8-byte
# primitives after each other, sequences of primitives, strings and messages,
# bounded strings, a fixed array and a trailing field after variable parts.
MIXED = """
bool flag
int8 small
uint16 medium
float64[] values
string[] names
string<=8 short_name
geometry_msgs/Point[] points
int32[3] triple
uint8[] bytes
int64 big
float32 last
"""
store.register(get_types_from_msg(MIXED, "srtr_test/msg/Mixed"))

T = store.types
Time = T["builtin_interfaces/msg/Time"]
Header = T["std_msgs/msg/Header"]
Point = T["geometry_msgs/msg/Point"]
Quaternion = T["geometry_msgs/msg/Quaternion"]
Pose = T["geometry_msgs/msg/Pose"]
Vector3 = T["geometry_msgs/msg/Vector3"]
Twist = T["geometry_msgs/msg/Twist"]


def header(frame):
    return Header(stamp=Time(sec=1700000000, nanosec=123456789), frame_id=frame)


odometry = T["nav_msgs/msg/Odometry"](
    header=header("odom"),
    child_frame_id="base_link",
    pose=T["geometry_msgs/msg/PoseWithCovariance"](
        pose=Pose(
            position=Point(x=1.5, y=-2.25, z=0.125),
            orientation=Quaternion(x=0.0, y=0.0, z=0.38268343236508984, w=0.9238795325112867),
        ),
        covariance=np.arange(36, dtype=np.float64) / 10.0,
    ),
    twist=T["geometry_msgs/msg/TwistWithCovariance"](
        twist=Twist(
            linear=Vector3(x=0.5, y=0.0, z=0.0),
            angular=Vector3(x=0.0, y=0.0, z=-0.75),
        ),
        covariance=np.arange(36, dtype=np.float64) / -100.0,
    ),
)

fixtures = {
    "string": (T["std_msgs/msg/String"](data="hello, world"), "std_msgs/msg/String"),
    "float64": (T["std_msgs/msg/Float64"](data=-1.0e-300), "std_msgs/msg/Float64"),
    "bool": (T["std_msgs/msg/Bool"](data=True), "std_msgs/msg/Bool"),
    "int32": (T["std_msgs/msg/Int32"](data=-123456), "std_msgs/msg/Int32"),
    "point_stamped": (
        T["geometry_msgs/msg/PointStamped"](header=header("map"), point=Point(x=1.0, y=2.0, z=3.0)),
        "geometry_msgs/msg/PointStamped",
    ),
    "pose_stamped": (
        T["geometry_msgs/msg/PoseStamped"](
            header=header(""),
            pose=Pose(
                position=Point(x=-4.0, y=5.5, z=6.0),
                orientation=Quaternion(x=0.0, y=0.0, z=0.0, w=1.0),
            ),
        ),
        "geometry_msgs/msg/PoseStamped",
    ),
    "odometry": (odometry, "nav_msgs/msg/Odometry"),
    "mixed": (
        T["srtr_test/msg/Mixed"](
            flag=True,
            small=-5,
            medium=65535,
            values=np.array([0.5, -1.5, 2.5], dtype=np.float64),
            names=["a", "", "robot"],
            short_name="abc",
            points=[Point(x=1.0, y=2.0, z=3.0), Point(x=4.0, y=5.0, z=6.0)],
            triple=np.array([7, -8, 9], dtype=np.int32),
            bytes=np.array([1, 2, 3, 4, 5], dtype=np.uint8),
            big=-9007199254740993,
            last=0.25,
        ),
        "srtr_test/msg/Mixed",
    ),
}

for name, (message, typename) in fixtures.items():
    for suffix, little in (("le", True), ("be", False)):
        data = store.serialize_cdr(message, typename, little_endian=little)
        with open(f"{name}_{suffix}.cdr", "wb") as out:
            out.write(bytes(data))
        # Check the round trip with the same library.
        assert store.deserialize_cdr(data, typename) is not None
