"""Writes bags/run1/, a ROS 2 recording (rosbag2 folder, MCAP storage) of the
attacker run in ../fig3/traces/run1.jsonl, as the robot would have recorded
it with `ros2 bag record`: one topic per input and program variable, at
their own rates, and the state machine's state as the tick topic.

| topic | type | rate | holds |
| --- | --- | --- | --- |
| /attacker/state | std_msgs/msg/String | 1 Hz, one per element, at its `stamp` | the state (the tick) |
| /vision/ball | geometry_msgs/msg/PointStamped | 10 Hz | ballLoc (the same point, repeated) |
| /odom | nav_msgs/msg/Odometry | 5 Hz | robotLoc (position, moving linearly between the elements' values) and robotAng (the yaw of the orientation) |
| /planner/target_angle | std_msgs/msg/Float64 | 2 Hz | targetAng |
| /attacker/last_kick | std_msgs/msg/Float64 | 1 Hz, with the state | the var lastKick |
| /attacker/time_in_kick | std_msgs/msg/Float64 | 1 Hz, with the state | the var timeInKick |

The element at tick k is what srtr reads there (SPEC 5.1: each field the
newest message at or before the tick's log time), and it equals line k of
run1.jsonl: every topic publishes at each tick's log time (the sensors and
the vars just before the state in the file) and holds its value until the
next. The first message is at 1_700_000_000 s since the epoch and the tick
k at `stamp` seconds after it, so `time = "stamp"` gives back `time`.
After writing, this script reads the recording back with rosbags and checks
exactly that, and that the correction `time = 5.0` names the tick t = 5.

Re-run it from the repository root (it replaces bags/run1/):

    PYTHONPATH=~/.cache/srtr-python python3 samples/ros2/record.py

It needs rosbags 0.11.9 from PyPI, which scripts/test installs into
~/.cache/srtr-python (or: pip install rosbags==0.11.9). The output is the
same on every run.
"""

import json
import math
import shutil
from pathlib import Path

import numpy as np

from rosbags.rosbag2 import Reader, StoragePlugin, Writer
from rosbags.rosbag2.enums import CompressionFormat, CompressionMode
from rosbags.typesys import Stores, get_typestore

HERE = Path(__file__).resolve().parent
TRACE = HERE.parent / "fig3" / "traces" / "run1.jsonl"
BAG = HERE / "bags" / "run1"
START_NS = 1_700_000_000 * 10**9

ts = get_typestore(Stores.ROS2_HUMBLE)
String = ts.types["std_msgs/msg/String"]
Float64 = ts.types["std_msgs/msg/Float64"]
Header = ts.types["std_msgs/msg/Header"]
Time = ts.types["builtin_interfaces/msg/Time"]
Point = ts.types["geometry_msgs/msg/Point"]
PointStamped = ts.types["geometry_msgs/msg/PointStamped"]
Quaternion = ts.types["geometry_msgs/msg/Quaternion"]
Pose = ts.types["geometry_msgs/msg/Pose"]
PoseWithCovariance = ts.types["geometry_msgs/msg/PoseWithCovariance"]
Twist = ts.types["geometry_msgs/msg/Twist"]
TwistWithCovariance = ts.types["geometry_msgs/msg/TwistWithCovariance"]
Vector3 = ts.types["geometry_msgs/msg/Vector3"]
Odometry = ts.types["nav_msgs/msg/Odometry"]

# (topic, type, messages per second); the order is the order in the file of
# messages with equal log times: sensors, the vars, then the state.
TOPICS = [
    ("/vision/ball", "geometry_msgs/msg/PointStamped", 10),
    ("/odom", "nav_msgs/msg/Odometry", 5),
    ("/planner/target_angle", "std_msgs/msg/Float64", 2),
    ("/attacker/last_kick", "std_msgs/msg/Float64", 1),
    ("/attacker/time_in_kick", "std_msgs/msg/Float64", 1),
    ("/attacker/state", "std_msgs/msg/String", 1),
]


def ns(seconds):
    return round(seconds * 1e9)


def header(log_ns, frame):
    return Header(stamp=Time(sec=log_ns // 10**9, nanosec=log_ns % 10**9), frame_id=frame)


def at(elements, rel_ns):
    """The element in force rel_ns after the start (the last with its stamp
    at or before) and the next one."""
    k = max(i for i, e in enumerate(elements) if ns(e["stamp"]) <= rel_ns)
    return elements[k], elements[min(k + 1, len(elements) - 1)]


def robot_loc(elements, rel_ns):
    """robotLoc: the elements' values at their stamps, linear between."""
    e, nxt = at(elements, rel_ns)
    a, b = e["inputs"]["robotLoc"], nxt["inputs"]["robotLoc"]
    since, span = rel_ns - ns(e["stamp"]), ns(nxt["stamp"]) - ns(e["stamp"])
    if since == 0 or span == 0:
        return float(a[0]), float(a[1])
    f = since / span
    return a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1])


def quaternion(yaw):
    return Quaternion(x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2))


def message(topic, elements, rel_ns):
    e, _ = at(elements, rel_ns)
    log_ns = START_NS + rel_ns
    if topic == "/vision/ball":
        x, y = e["inputs"]["ballLoc"]
        return PointStamped(header=header(log_ns, "map"), point=Point(x=float(x), y=float(y), z=0.0))
    if topic == "/odom":
        x, y = robot_loc(elements, rel_ns)
        cov = np.zeros(36, dtype=np.float64)
        return Odometry(
            header=header(log_ns, "odom"),
            child_frame_id="base_link",
            pose=PoseWithCovariance(
                pose=Pose(position=Point(x=x, y=y, z=0.0),
                          orientation=quaternion(float(e["inputs"]["robotAng"]))),
                covariance=cov),
            twist=TwistWithCovariance(
                twist=Twist(linear=Vector3(x=0.0, y=0.0, z=0.0), angular=Vector3(x=0.0, y=0.0, z=0.0)),
                covariance=cov),
        )
    if topic == "/planner/target_angle":
        return Float64(data=float(e["inputs"]["targetAng"]))
    if topic == "/attacker/last_kick":
        return Float64(data=float(e["vars"]["lastKick"]))
    if topic == "/attacker/time_in_kick":
        return Float64(data=float(e["vars"]["timeInKick"]))
    if topic == "/attacker/state":
        return String(data=e["state"])
    raise AssertionError(topic)


def write(elements):
    end = ns(elements[-1]["stamp"])
    ticks = [ns(e["stamp"]) for e in elements]
    messages = []
    for order, (topic, msgtype, rate) in enumerate(TOPICS):
        if rate == 1:
            times = ticks
        else:
            times = [round(k * 1e9 / rate) for k in range(int(end * rate / 1e9) + 1)]
            # Every topic also publishes at every tick, so that each element
            # takes exactly the trace's values.
            times = sorted(set(times) | set(ticks))
        for rel in times:
            messages.append((rel, order, topic, msgtype))
    messages.sort()
    if BAG.exists():
        shutil.rmtree(BAG)
    BAG.parent.mkdir(parents=True, exist_ok=True)
    writer = Writer(BAG, version=9, storage_plugin=StoragePlugin.MCAP)
    # Chunks compressed with zstd, as ros2 bag record's MCAP writer does.
    writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
    writer.open()
    # No offered QoS profiles: they would triple the size of this small
    # recording (metadata.yaml, the MCAP's copy of it, and every channel).
    conns = {topic: writer.add_connection(topic, msgtype, typestore=ts) for topic, msgtype, _ in TOPICS}
    for rel, _, topic, msgtype in messages:
        data = ts.serialize_cdr(message(topic, elements, rel), msgtype)
        writer.write(conns[topic], START_NS + rel, bytes(data))
    writer.close()
    return len(messages)


def read_back(elements):
    """The SPEC 5.1 elements of the recording, by zero-order hold, compared
    with the trace."""
    newest = {}
    ticks = []
    with Reader(BAG) as reader:
        first = reader.start_time
        for conn, log_ns, raw in reader.messages():
            newest[conn.topic] = ts.deserialize_cdr(raw, conn.msgtype)
            if conn.topic == "/attacker/state":
                ticks.append((log_ns, dict(newest)))
    # Messages at a tick's log time come before it in this file, so the
    # snapshot taken at the tick holds them.
    assert len(ticks) == len(elements), (len(ticks), len(elements))
    for k, ((log_ns, m), want) in enumerate(zip(ticks, elements)):
        q = m["/odom"].pose.pose.orientation
        stamp = (log_ns - first) / 1e9
        got = {
            "t": k,
            "state": m["/attacker/state"].data,
            "inputs": {
                "ballLoc": [m["/vision/ball"].point.x, m["/vision/ball"].point.y],
                "robotLoc": [m["/odom"].pose.pose.position.x, m["/odom"].pose.pose.position.y],
                "robotAng": math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z)),
                "targetAng": m["/planner/target_angle"].data,
                "time": stamp,
            },
            "vars": {"lastKick": m["/attacker/last_kick"].data,
                     "timeInKick": m["/attacker/time_in_kick"].data},
            "stamp": stamp,
        }
        assert got == want, f"t={k}: the recording gives\n  {got}\nthe trace has\n  {want}"
    # The correction `time = 5.0`: the last tick at or before 5 s.
    t = max(k for k, (log_ns, _) in enumerate(ticks) if log_ns - first <= ns(5.0))
    assert t == 5, t


def main():
    elements = [json.loads(line) for line in TRACE.read_text().splitlines() if line.strip()]
    count = write(elements)
    read_back(elements)
    files = sorted(p.name for p in BAG.iterdir())
    size = sum(p.stat().st_size for p in BAG.iterdir())
    print(f"wrote {BAG.relative_to(HERE.parent.parent)}/ ({', '.join(files)}; {size} bytes): "
          f"{count} messages on {len(TOPICS)} topics; its {len(elements)} ticks give run1.jsonl's elements")


if __name__ == "__main__":
    main()
