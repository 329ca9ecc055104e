"""ROS 2 recordings (rosbag2) written by libraries independent of srtr, and
the trace srtr must read from them (SPEC 5.1), computed here from the values
written, never by reading the recording back.

    ros2_bags.py write DIR --writer {rosbags-mcap,rosbags-sqlite3,mcap-ros2}
                 [--split] [--no-tick] [--drop-schema] [--bag-version {8,9}]
                 [--humble-db3] [--compression {message,file}]
                 [--variant {plain,late-initial,field-max-age,stamp-seconds,stamp-unix}]
    ros2_bags.py info DIR            print DIR/expected_info.json
    ros2_bags.py verify DIR          read DIR's recording back and compare
    ros2_bags.py msgs PREFIX         PREFIX/share/PKG/msg/NAME.msg of every type used
    ros2_bags.py truncate FILE N     keep the first N bytes of FILE

`write` creates DIR (which must not exist, or be empty) holding:

- the recording: `run/` for the rosbags writers, a rosbag2 folder
  (`metadata.yaml` and `run.mcap` or `run.db3`; with --split `run_0.*` and
  `run_1.*`), or `run.mcap` for mcap-ros2, one MCAP file;
- `m.rsm`, the machine, and `srtr.toml`, which maps the recording to it as
  SPEC 5.1 says, with three corrections (two given by `time`, one by `t`);
- `expected.jsonl`, the SPEC 5 elements srtr must produce: complete ones
  only, `t` counting every tick; keys in the order t, state, inputs, vars,
  stamp, inputs in the machine's order;
- `expected_info.json`, per topic: type, count, first and last log time in
  seconds since the recording's first message, and rate_hz =
  (count - 1) / (last - first) (null below two messages);
- `expected_corrections.json`: each correction of srtr.toml with the t it
  resolves to and the state the machine returns there with the current
  parameters (`before`).

The recording (6 s, log times from 1_700_000_000.123456789 s since the
epoch; every message with a header has a header stamp a little before its
log time, so a reader that takes header stamps for log times fails):

| topic | type | rate | mapped as |
| --- | --- | --- | --- |
| /odom | nav_msgs/msg/Odometry | 50 Hz from 0 s (one at every tick's log time exactly, written before the tick) | pos = .pose.pose.position, heading = yaw of .pose.pose.orientation |
| /m/state | std_msgs/msg/String | 10 Hz from 0.02 s | the tick; state = .data |
| /m/count | std_msgs/msg/Int32 | 5 Hz from 0.02 s (at every other tick's log time exactly, written after the tick) | var count = .data |
| /vision/ball | geometry_msgs/msg/PointStamped | 30 Hz from 0.005 s, none in [3 s, 4 s) | ball = .point |
| /m/target | std_msgs/msg/Float64 | 7 Hz from 0.01 s | target = .data |
| /m/goal | geometry_msgs/msg/PoseStamped | 2 Hz from 0.015 s | goal = .pose.position |
| /m/flag | std_msgs/msg/Bool | 3 Hz from 0.5 s | enabled = .data |

A message at a tick's log time counts (log time <= tau) wherever the file
holds it. Roll and pitch are small but not 0, so the yaw needs the whole
formula. `max_age_ms = 600`. Of the 60 ticks, t = 0..4 are incomplete (no
/m/flag message yet) and t = 36..39 (the ball is 648 ms to 948 ms old); no
field is ever exactly 600 ms old. Every number is written as the float64 (or int32)
that `expected.jsonl` holds, so inputs compare exactly, with two
exceptions: `heading` is atan2(2 (w z + x y), 1 - 2 (y^2 + z^2)) of the
stored quaternion evaluated in that order (another order may differ in the
last bits: compare it within 1e-12), and `stamp` (and `time`) is
(tau - first) / 1e9 with the difference taken in integer nanoseconds.

--split (rosbags writers) writes two storage files split at 3 s. rosbags'
Writer cannot split, so each half is written by its own rosbags Writer with
every topic registered (as rosbag2 does in every file of a split bag) and
this script writes the bag's metadata.yaml from theirs. --no-tick writes no
message on /m/state (its topic is still registered). --drop-schema writes
every message definition as empty text (MCAP schemas with empty data, empty
`encoded_message_definition` rows in SQLite), as a recorder without the
definitions would; the definitions are then only in `msgs PREFIX`.
--humble-db3 (rosbags-sqlite3) rewrites the .db3 files as rosbag2 in
Humble writes them (schema version 3: no message_definitions table, no
type_description_hash column) and metadata.yaml as its version 5, so the
definitions again come only from .msg files. --compression (rosbags
writers) compresses as `ros2 bag record --compression-mode message|file
--compression-format zstd` does, through rosbags' Writer.set_compression:
each message's data one zstd frame, or each storage file one zstd stream
(`run.mcap.zstd`, `run.db3.zstd`); the elements are the same.
--variant maps the same topics another way (VARIANTS: an `initial` for the
late /m/flag, per-field `max_age_ms` under a small global one, `time` from
the ball's header stamp `as` seconds or unix_seconds), and expected.jsonl
follows it.

Run by srtr's Rust integration tests; scripts/test installs rosbags and
mcap-ros2-support into $SRTR_PYTHON_TARGET and puts it on PYTHONPATH.
"""

import argparse
import json
import math
import random
import shutil
import sys
from io import StringIO
from pathlib import Path

# ---------------------------------------------------------------------------
# The recording, as plain data.

FIRST_NS = 1_700_000_000_123_456_789
DURATION_NS = 6_000_000_000
MAX_AGE_MS = 600
SPLIT_NS = 3_000_000_000  # relative to FIRST_NS: where --split cuts
SEED = 20231114
MS = 1_000_000


class Topic:
    def __init__(self, name, msgtype, rate_hz, start_ms, gap_ms=None, latency_ms=0, qos="reliable"):
        self.name = name
        self.msgtype = msgtype
        self.rate_hz = rate_hz
        self.start_ns = start_ms * MS
        self.gap_ns = None if gap_ms is None else (gap_ms[0] * MS, gap_ms[1] * MS)
        self.latency_ns = latency_ms * MS
        self.qos = qos

    def times(self):
        """Log times in ns relative to FIRST_NS, start + k / rate rounded."""
        out = []
        k = 0
        while True:
            t = self.start_ns + (2 * k * 10**9 + self.rate_hz) // (2 * self.rate_hz)
            if t >= DURATION_NS:
                return out
            if self.gap_ns is None or not self.gap_ns[0] <= t < self.gap_ns[1]:
                out.append(t)
            k += 1


# In this order: connections are registered in it, and messages with equal
# log times are written in it (/odom before the tick, the tick before
# /m/count at the same time).
TOPICS = [
    Topic("/odom", "nav_msgs/msg/Odometry", 50, 0, latency_ms=1),
    Topic("/m/state", "std_msgs/msg/String", 10, 20),
    Topic("/m/count", "std_msgs/msg/Int32", 5, 20),
    Topic("/vision/ball", "geometry_msgs/msg/PointStamped", 30, 5, gap_ms=(3000, 4000), latency_ms=12, qos="best_effort"),
    Topic("/m/target", "std_msgs/msg/Float64", 7, 10),
    Topic("/m/goal", "geometry_msgs/msg/PoseStamped", 2, 15, latency_ms=3),
    Topic("/m/flag", "std_msgs/msg/Bool", 3, 500),
]
TICK = "/m/state"
BY_NAME = {t.name: t for t in TOPICS}

MACHINE = """\
/// The machine of the ROS 2 recording tests (tests/interop/ros2_bags.py):
/// every input and the var come from a topic of the recording.
machine Follower {
  states WAIT, FOLLOW, HOLD;
  start WAIT;

  input ball: vec2;      // /vision/ball.point
  input goal: vec2;      // /m/goal.pose.position
  input pos: vec2;       // /odom.pose.pose.position
  input heading: num;    // the yaw of /odom.pose.pose.orientation
  input target: num;     // /m/target.data
  input enabled: bool;   // /m/flag.data
  input time: num;       // the tick's stamp

  var count: num;        // /m/count.data

  /// Distance to the ball below which the robot holds it.
  param holdDist = 1 in [0, 10];
  /// Largest heading error at which the robot holds the ball.
  param aimTol = 0.3;

  transition {
    if (!enabled) {
      return WAIT;
    }
    if (norm(ball - pos) < holdDist && abs(target - heading) < aimTol && count >= 3) {
      return HOLD;
    }
    if (time > 1 && dist(goal, pos) > 0.5) {
      return FOLLOW;
    }
    return state;
  }
}
"""
PARAMS = {"holdDist": 1.0, "aimTol": 0.3}
INPUTS = ["ball", "goal", "pos", "heading", "target", "enabled", "time"]
VARS = ["count"]

# input or var -> (topic, field path, kind); kind "vec2" takes x and y.
MAPPING = {
    "ball": ("/vision/ball", ["point"], "vec2"),
    "goal": ("/m/goal", ["pose", "position"], "vec2"),
    "pos": ("/odom", ["pose", "pose", "position"], "vec2"),
    "heading": ("/odom", ["pose", "pose", "orientation"], "yaw"),
    "target": ("/m/target", ["data"], "num"),
    "enabled": ("/m/flag", ["data"], "bool"),
    "count": ("/m/count", ["data"], "num"),
}

# Corrections: (key, value, expect). `time` is seconds since the first
# message: the last tick at or before it.
CORRECTIONS = [
    ("time", 1.02, "FOLLOW", "a tick's exact time: t = 10, the machine already follows (keep it)"),
    ("time", 4.45, "HOLD", "the ball is 1.097 away, aimed, count 22: should hold"),
    ("t", 55, "HOLD", "holding, as the machine does"),
]


def stamp_of(rel_ns):
    """sec, nanosec of a header stamp at rel_ns since FIRST_NS."""
    ns = FIRST_NS + rel_ns
    return {"sec": ns // 10**9, "nanosec": ns % 10**9}


def quaternion(roll, pitch, yaw):
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return {
        "x": sr * cp * cy - cr * sp * sy,
        "y": cr * sp * cy + sr * cp * sy,
        "z": cr * cp * sy - sr * sp * cy,
        "w": cr * cp * cy + sr * sp * sy,
    }


def yaw_of(q):
    x, y, z, w = q["x"], q["y"], q["z"], q["w"]
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def robot(s):
    return 0.5 * s, 0.25 * s + 0.1 * math.sin(0.8 * s)


def ball_at(s):
    return 3.0 + 0.2 * math.sin(0.4 * s), 1.6 + 0.1 * math.cos(0.5 * s)


def header(rel_ns, topic, frame):
    return {"stamp": stamp_of(rel_ns - topic.latency_ns), "frame_id": frame}


def values(topic, rng, states):
    """[(rel_ns, message as nested dicts)] of one topic, in time order."""
    out = []
    for k, rel in enumerate(topic.times()):
        s = rel / 1e9
        if topic.name == "/odom":
            x, y = robot(s)
            q = quaternion(0.01 * math.sin(1.3 * s), 0.008 * math.cos(0.9 * s), 0.35 + 0.1 * math.sin(0.6 * s))
            cov = [0.0] * 36
            for i, v in enumerate([0.01, 0.01, 1e6, 1e6, 1e6, 0.02]):
                cov[7 * i] = v
            msg = {
                "header": header(rel, topic, "odom"),
                "child_frame_id": "base_link",
                "pose": {
                    "pose": {
                        "position": {"x": round(x + rng.uniform(-0.002, 0.002), 4),
                                     "y": round(y + rng.uniform(-0.002, 0.002), 4), "z": 0.0},
                        "orientation": q,
                    },
                    "covariance": cov,
                },
                "twist": {
                    "twist": {
                        "linear": {"x": 0.5, "y": round(0.25 + 0.08 * math.cos(0.8 * s), 6), "z": 0.0},
                        "angular": {"x": 0.0, "y": 0.0, "z": round(0.06 * math.cos(0.6 * s), 6)},
                    },
                    "covariance": list(cov),
                },
            }
        elif topic.name == TICK:
            msg = {"data": states[k]}
        elif topic.name == "/m/count":
            msg = {"data": k}
        elif topic.name == "/vision/ball":
            bx, by = ball_at(s)
            msg = {
                "header": header(rel, topic, "camera_link"),
                "point": {"x": round(bx + rng.uniform(-0.005, 0.005), 4),
                          "y": round(by + rng.uniform(-0.005, 0.005), 4), "z": 0.11},
            }
        elif topic.name == "/m/target":
            bx, by = ball_at(s)
            x, y = robot(s)
            msg = {"data": round(math.atan2(by - y, bx - x), 4)}
        elif topic.name == "/m/goal":
            msg = {
                "header": header(rel, topic, "map"),
                "pose": {
                    "position": {"x": 5.0, "y": round(1.5 + 0.05 * k, 2), "z": 0.0},
                    "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0},
                },
            }
        elif topic.name == "/m/flag":
            msg = {"data": not 2_200_000_000 <= rel < 2_900_000_000}
        else:
            raise AssertionError(topic.name)
        out.append((rel, msg))
    return out


def field(msg, path, kind):
    for name in path:
        msg = msg[name]
    if kind == "vec2":
        return [msg["x"], msg["y"]]
    if kind == "yaw":
        return yaw_of(msg)
    return msg


def transition(state, e):
    """m.rsm's transition function, in Python."""
    i = e["inputs"]
    if not i["enabled"]:
        return "WAIT"
    dx, dy = i["ball"][0] - i["pos"][0], i["ball"][1] - i["pos"][1]
    gx, gy = i["goal"][0] - i["pos"][0], i["goal"][1] - i["pos"][1]
    if (math.sqrt(dx * dx + dy * dy) < PARAMS["holdDist"]
            and abs(i["target"] - i["heading"]) < PARAMS["aimTol"]
            and e["vars"]["count"] >= 3):
        return "HOLD"
    if i["time"] > 1 and math.sqrt(gx * gx + gy * gy) > 0.5:
        return "FOLLOW"
    return state


def held(series, tau):
    """The newest (rel_ns, msg) of series with rel_ns <= tau, or None."""
    best = None
    for rel, msg in series:
        if rel <= tau:
            best = (rel, msg)
        else:
            break
    return best


# --variant: how srtr.toml maps the same recording (SPEC 5.1, second part).
# "plain" is the mapping above; each other one changes a few fields:
# max_age_ms (the trace's), and per input an `initial` and its own
# `max_age_ms`; `time` is "stamp" or a header stamp `as` seconds.
VARIANTS = {
    "plain": {"max_age_ms": MAX_AGE_MS, "fields": {}, "time": "stamp"},
    # /m/flag starts at 0.5 s: with `initial` t = 0..4 are complete.
    "late-initial": {"max_age_ms": MAX_AGE_MS, "fields": {"enabled": {"initial": False}},
                     "time": "stamp"},
    # A small max_age_ms for the trace, the slow topics their own.
    "field-max-age": {"max_age_ms": 200, "time": "stamp",
                      "fields": {name: {"max_age_ms": MAX_AGE_MS} for name in ["ball", "goal", "enabled"]}},
    # time is the ball's header stamp, since the first message or the epoch.
    "stamp-seconds": {"max_age_ms": MAX_AGE_MS, "fields": {}, "time": "seconds"},
    "stamp-unix": {"max_age_ms": MAX_AGE_MS, "fields": {}, "time": "unix_seconds"},
}
TIME_TOPIC = "/vision/ball"


def element_at(k, tau, series, state, variant=VARIANTS["plain"]):
    """The SPEC 5 element at tick k (log time tau), or (None, why)."""
    fields = {}
    for name, (topic, path, kind) in MAPPING.items():
        own = variant["fields"].get(name, {})
        limit = own.get("max_age_ms", variant["max_age_ms"])
        found = held(series[topic], tau)
        if found is None:
            if "initial" in own:
                fields[name] = own["initial"]
                continue
            return None, f"{name}: no {topic} message yet"
        age = tau - found[0]
        assert age != limit * MS, f"t={k}: {name} exactly max_age_ms old"
        if age > limit * MS:
            return None, f"{name}: {topic} is {age / MS:g} ms old"
        fields[name] = field(found[1], path, kind)
    stamp = tau / 1e9  # tau is an int of ns since the first message
    if variant["time"] == "stamp":
        fields["time"] = stamp
    else:
        # The ball's header stamp: the same topic as `ball`, so as old.
        rel, msg = held(series[TIME_TOPIC], tau)
        ns = msg["header"]["stamp"]["sec"] * 10**9 + msg["header"]["stamp"]["nanosec"]
        fields["time"] = (ns - FIRST_NS if variant["time"] == "seconds" else ns) / 1e9
    return {
        "t": k,
        "state": state,
        "inputs": {name: fields[name] for name in INPUTS},
        "vars": {name: fields[name] for name in VARS},
        "stamp": stamp,
    }, None


def build(no_tick=False, variant=VARIANTS["plain"]):
    """Every topic's messages and the expected elements."""
    ticks = BY_NAME[TICK].times()
    series = {}
    for topic in TOPICS:
        if topic.name != TICK:
            series[topic.name] = values(topic, random.Random(f"{SEED}:{topic.name}"), None)
    # The robot's state at each tick: m.rsm run over the elements (an
    # incomplete element keeps the state).
    states, elements, incomplete = [], [], []
    state = "WAIT"
    for k, tau in enumerate(ticks):
        states.append(state)
        element, why = element_at(k, tau, series, state, variant)
        if element is None:
            incomplete.append((k, why))
        else:
            elements.append(element)
            state = transition(state, element)
    series[TICK] = values(BY_NAME[TICK], None, states)
    if no_tick:
        series[TICK] = []
        elements, incomplete = [], []
    first = min(s[0][0] for s in series.values() if s)
    assert first == 0, first
    return series, elements, incomplete


def messages_in_order(series):
    order = {t.name: i for i, t in enumerate(TOPICS)}
    out = [(rel, order[name], name, msg) for name, s in series.items() for rel, msg in s]
    out.sort(key=lambda m: (m[0], m[1]))
    return [(rel, name, msg) for rel, _, name, msg in out]


# ---------------------------------------------------------------------------
# Message definitions, written here (ROS 2 Humble's fields, same-package
# names unqualified as in the real files, Quaternion's defaults) for
# mcap-ros2 and `msgs`. rosbags uses its own Humble typestore instead.

MSG_FILES = {
    "std_msgs/msg/String": "# A string.\nstring data\n",
    "std_msgs/msg/Float64": "float64 data\n",
    "std_msgs/msg/Bool": "bool data\n",
    "std_msgs/msg/Int32": "int32 data\n",
    "std_msgs/msg/Header": (
        "# Standard metadata for higher-level stamped data types.\n"
        "\n"
        "# Two-integer timestamp that is expressed as seconds and nanoseconds.\n"
        "builtin_interfaces/Time stamp\n"
        "\n"
        "# Transform frame with which this data is associated.\n"
        "string frame_id\n"
    ),
    "builtin_interfaces/msg/Time": (
        "# This message communicates ROS Time.\n"
        "\n"
        "# The seconds component, valid over all int32 values.\n"
        "int32 sec\n"
        "\n"
        "# The nanoseconds component, valid in the range [0, 10e9).\n"
        "uint32 nanosec\n"
    ),
    "geometry_msgs/msg/Point": "# This contains the position of a point in free space\nfloat64 x\nfloat64 y\nfloat64 z\n",
    "geometry_msgs/msg/PointStamped": (
        "# This represents a Point with reference coordinate frame and timestamp\n"
        "\n"
        "std_msgs/Header header\n"
        "Point point\n"
    ),
    "geometry_msgs/msg/Quaternion": (
        "# This represents an orientation in free space in quaternion form.\n"
        "\n"
        "float64 x 0\n"
        "float64 y 0\n"
        "float64 z 0\n"
        "float64 w 1\n"
    ),
    "geometry_msgs/msg/Pose": (
        "# A representation of pose in free space, composed of position and orientation.\n"
        "\n"
        "Point position\n"
        "Quaternion orientation\n"
    ),
    "geometry_msgs/msg/PoseStamped": (
        "# A Pose with reference coordinate frame and timestamp\n"
        "\n"
        "std_msgs/Header header\n"
        "Pose pose\n"
    ),
    "geometry_msgs/msg/PoseWithCovariance": (
        "# This represents a pose in free space with uncertainty.\n"
        "\n"
        "Pose pose\n"
        "\n"
        "# Row-major representation of the 6x6 covariance matrix\n"
        "float64[36] covariance\n"
    ),
    "geometry_msgs/msg/Vector3": "float64 x\nfloat64 y\nfloat64 z\n",
    "geometry_msgs/msg/Twist": "# This expresses velocity in free space broken into its linear and angular parts.\n\nVector3  linear\nVector3  angular\n",
    "geometry_msgs/msg/TwistWithCovariance": (
        "# This expresses velocity in free space with uncertainty.\n"
        "\n"
        "Twist twist\n"
        "\n"
        "# Row-major representation of the 6x6 covariance matrix\n"
        "float64[36] covariance\n"
    ),
    "nav_msgs/msg/Odometry": (
        "# This represents an estimate of a position and velocity in free space.\n"
        "\n"
        "# Includes the frame id of the pose parent.\n"
        "std_msgs/Header header\n"
        "\n"
        "# Frame id the pose points to. The twist is in this coordinate frame.\n"
        "string child_frame_id\n"
        "\n"
        "# Estimated pose that is typically relative to a fixed world frame.\n"
        "geometry_msgs/PoseWithCovariance pose\n"
        "\n"
        "# Estimated linear and angular velocity relative to child_frame_id.\n"
        "geometry_msgs/TwistWithCovariance twist\n"
    ),
}
PRIMITIVES = {"bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16",
              "int32", "uint32", "int64", "uint64", "string", "wstring"}


def dependencies(msgtype):
    pkg = msgtype.split("/")[0]
    out = []
    for line in MSG_FILES[msgtype].splitlines():
        line = line.split("#")[0].strip()
        if not line:
            continue
        base = line.split()[0].split("[")[0]
        if base in PRIMITIVES:
            continue
        dep = f"{base.split('/')[0]}/msg/{base.split('/')[1]}" if "/" in base else f"{pkg}/msg/{base}"
        out.append(dep)
    return out


def full_text(msgtype):
    """The ros2msg schema text as rosbag2 writes it: the type's definition,
    then each dependency once after a delimiter, `MSG: pkg/msg/Name`."""
    seen, order = {msgtype}, []
    stack = list(reversed(dependencies(msgtype)))
    while stack:
        dep = stack.pop()
        if dep in seen:
            continue
        seen.add(dep)
        order.append(dep)
        stack.extend(reversed(dependencies(dep)))
    text = MSG_FILES[msgtype]
    for dep in order:
        text += "=" * 80 + "\nMSG: " + dep + "\n" + MSG_FILES[dep]
    return text


def used_types():
    out, stack = [], [t.msgtype for t in TOPICS]
    while stack:
        t = stack.pop()
        if t not in out:
            out.append(t)
            stack.extend(dependencies(t))
    return sorted(out)


# ---------------------------------------------------------------------------
# Writers.


def qos_profiles(topic):
    from rosbags.interfaces import (Qos, QosDurability, QosHistory, QosLiveliness,
                                    QosReliability, QosTime)

    reliability = QosReliability.BEST_EFFORT if topic.qos == "best_effort" else QosReliability.RELIABLE
    return [Qos(QosHistory.KEEP_LAST, 10 if topic.qos == "best_effort" else 1, reliability,
                QosDurability.VOLATILE, QosTime(2147483647, 4294967295), QosTime(2147483647, 4294967295),
                QosLiveliness.AUTOMATIC, QosTime(2147483647, 4294967295), False)]


def to_rosbags(ts, msgtype, value):
    import numpy as np
    from rosbags.interfaces import Nodetype

    kwargs = {}
    for name, (nodetype, desc) in ts.fielddefs[msgtype][1]:
        v = value[name]
        if nodetype == Nodetype.NAME:
            kwargs[name] = to_rosbags(ts, desc, v)
        elif nodetype in (Nodetype.ARRAY, Nodetype.SEQUENCE):
            assert desc[0] == (Nodetype.BASE, ("float64", 0)), desc
            kwargs[name] = np.array(v, dtype=np.float64)
        else:
            kwargs[name] = v
    return ts.types[msgtype](**kwargs)


def write_rosbags_bag(path, storage, messages, version, drop_schema, compression=None):
    """One rosbag2 folder with one storage file, by rosbags' Writer."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.rosbag2.enums import CompressionFormat, CompressionMode
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_HUMBLE)
    plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
    writer = Writer(path, version=version, storage_plugin=plugin)
    if compression is not None:
        # rosbag2's own compression, named in metadata.yaml (zstd is the one
        # format rosbag2 and rosbags offer).
        mode = CompressionMode.MESSAGE if compression == "message" else CompressionMode.FILE
        writer.set_compression(mode, CompressionFormat.ZSTD)
    elif storage == "mcap":
        # Chunk compression with zstd, as ros2 bag record's MCAP writer does by
        # default (rosbags calls it storage compression; metadata.yaml then
        # names no compression, the chunks do).
        writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
    writer.open()
    connections = {}
    for topic in TOPICS:
        extra = {"msgdef": "", "rihs01": ts.hash_rihs01(topic.msgtype)} if drop_schema else {"typestore": ts}
        connections[topic.name] = writer.add_connection(
            topic.name, topic.msgtype, offered_qos_profiles=qos_profiles(topic), **extra)
    for rel, name, msg in messages:
        msgtype = BY_NAME[name].msgtype
        data = ts.serialize_cdr(to_rosbags(ts, msgtype, msg), msgtype)
        writer.write(connections[name], FIRST_NS + rel, bytes(data))
    writer.close()


def write_rosbags(out, storage, series, split, version, drop_schema, compression=None):
    from ruamel.yaml import YAML

    messages = messages_in_order(series)
    bag = out / "run"
    if not split:
        write_rosbags_bag(bag, storage, messages, version, drop_schema, compression)
        suffix = ".zstd" if compression == "file" else ""
        return ["run/run." + ("mcap" if storage == "mcap" else "db3") + suffix]
    # A split bag: each half by its own Writer, then one metadata.yaml.
    halves = [[m for m in messages if m[0] < SPLIT_NS], [m for m in messages if m[0] >= SPLIT_NS]]
    bag.mkdir()
    yaml = YAML(typ="safe")
    yaml.default_flow_style = False
    infos = []
    for i, half in enumerate(halves):
        part = out / f"run_{i}"
        write_rosbags_bag(part, storage, half, version, drop_schema, compression)
        info = yaml.load((part / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
        for f in info["relative_file_paths"]:
            shutil.move(str(part / f), str(bag / f))
        shutil.rmtree(part)
        infos.append(info)
    merged = dict(infos[0])
    start = min(i["starting_time"]["nanoseconds_since_epoch"] for i in infos)
    end = max(i["starting_time"]["nanoseconds_since_epoch"] + i["duration"]["nanoseconds"] for i in infos)
    merged["relative_file_paths"] = [f for i in infos for f in i["relative_file_paths"]]
    merged["files"] = [f for i in infos for f in i["files"]]
    merged["starting_time"] = {"nanoseconds_since_epoch": start}
    merged["duration"] = {"nanoseconds": end - start}
    merged["message_count"] = sum(i["message_count"] for i in infos)
    merged["topics_with_message_count"] = [
        dict(t, message_count=t["message_count"] + u["message_count"])
        for t, u in zip(infos[0]["topics_with_message_count"], infos[1]["topics_with_message_count"])
    ]
    text = StringIO()
    yaml.dump({"rosbag2_bagfile_information": merged}, text)
    (bag / "metadata.yaml").write_text(text.getvalue())
    return ["run/" + f for f in merged["relative_file_paths"]]


def write_mcap_ros2(out, series, drop_schema):
    from mcap.writer import CompressionType
    from mcap_ros2._dynamic import serialize_dynamic
    from mcap_ros2.writer import Writer

    path = out / "run.mcap"
    with open(path, "wb") as f:
        # 8 KiB chunks: the recording spans many chunks, each with its
        # message indexes, zstd-compressed with CRCs.
        writer = Writer(f, chunk_size=8192, compression=CompressionType.ZSTD)
        schemas, encoders = {}, {}
        for topic in TOPICS:
            if topic.msgtype in schemas:
                continue
            if drop_schema:
                schema_id = writer._writer.register_schema(topic.msgtype, "ros2msg", b"")
            else:
                schema_id = writer.register_msgdef(topic.msgtype, full_text(topic.msgtype)).id
            schemas[topic.msgtype] = schema_id
            encoders[topic.msgtype] = serialize_dynamic(topic.msgtype, full_text(topic.msgtype))[topic.msgtype]
        # Every channel up front, so that a topic without messages (--no-tick)
        # still has its channel; write_message registers them lazily.
        channels = {}
        for topic in TOPICS:
            channels[topic.name] = writer._writer.register_channel(
                topic=topic.name, message_encoding="cdr", schema_id=schemas[topic.msgtype])
            writer._channel_ids[topic.name] = channels[topic.name]
        for seq, (rel, name, msg) in enumerate(messages_in_order(series)):
            msgtype = BY_NAME[name].msgtype
            log_time = FIRST_NS + rel
            if drop_schema:
                writer._writer.add_message(channel_id=channels[name], log_time=log_time,
                                           publish_time=log_time, sequence=seq,
                                           data=encoders[msgtype](msg))
            else:
                schema = _Schema(schemas[msgtype], msgtype, full_text(msgtype))
                writer.write_message(name, schema, msg, log_time=log_time, publish_time=log_time, sequence=seq)
        writer.finish()
    return ["run.mcap"]


def humble_db3(out, files):
    """Turn rosbags' .db3 files (schema version 4) into what rosbag2 in
    Humble writes (schema version 3: no message_definitions table, no
    type_description_hash column, an empty metadata table) and the bag's
    metadata.yaml into Humble's version 5."""
    import sqlite3

    from ruamel.yaml import YAML

    for f in files:
        db = sqlite3.connect(out / f)
        db.executescript("""
            DROP TABLE message_definitions;
            DELETE FROM metadata;
            CREATE TABLE topics_v3(
              id INTEGER PRIMARY KEY,
              name TEXT NOT NULL,
              type TEXT NOT NULL,
              serialization_format TEXT NOT NULL,
              offered_qos_profiles TEXT NOT NULL
            );
            INSERT INTO topics_v3 SELECT id, name, type, serialization_format, offered_qos_profiles FROM topics;
            DROP TABLE topics;
            ALTER TABLE topics_v3 RENAME TO topics;
            UPDATE schema SET schema_version = 3, ros_distro = 'humble';
        """)
        db.commit()
        db.execute("VACUUM")
        db.close()
    yaml = YAML(typ="safe")
    yaml.default_flow_style = False
    path = out / "run" / "metadata.yaml"
    meta = yaml.load(path.read_text())
    info = meta["rosbag2_bagfile_information"]
    info["version"] = 5
    for key in ("custom_data", "ros_distro"):
        info.pop(key, None)
    for t in info["topics_with_message_count"]:
        t["topic_metadata"].pop("type_description_hash", None)
    text = StringIO()
    yaml.dump(meta, text)
    path.write_text(text.getvalue())


class _Schema:
    """What mcap_ros2's write_message reads of a schema."""

    def __init__(self, id, name, text):
        self.id, self.name, self.encoding, self.data = id, name, "ros2msg", text.encode()


# ---------------------------------------------------------------------------
# Outputs beside the recording.


def toml_string(s):
    return json.dumps(s)


def srtr_toml(path, writer, variant=VARIANTS["plain"]):
    lines = [
        f"# Written by tests/interop/ros2_bags.py (--writer {writer}): the machine",
        "# m.rsm over the ROS 2 recording beside it (SPEC 5.1).",
        'machine = "m.rsm"',
        "",
        "[traces.run]",
        f"path = {toml_string(path)}",
        f'tick = "{TICK}"',
        f'state = "{TICK}.data"',
        f"max_age_ms = {variant['max_age_ms']}",
        "",
        "[traces.run.inputs]",
    ]
    for name in INPUTS:
        if name == "time":
            if variant["time"] == "stamp":
                lines.append('time = "stamp"')
            else:
                lines.append(f'time = {{ field = "{TIME_TOPIC}.header.stamp", as = "{variant["time"]}" }}')
            continue
        topic, fields, kind = MAPPING[name]
        spec = topic + "." + ".".join(fields)
        extra = [f"as = \"{kind}\""] if kind == "yaw" else []
        for key, value in variant["fields"].get(name, {}).items():
            extra.append(f"{key} = {json.dumps(value)}")
        if extra:
            lines.append(f'{name} = {{ field = "{spec}", {", ".join(extra)} }}')
        else:
            lines.append(f'{name} = "{spec}"')
    lines += ["", "[traces.run.vars]"]
    for name in VARS:
        topic, fields, _ = MAPPING[name]
        lines.append(f'{name} = "{topic}.{".".join(fields)}"')
    for key, value, expect, note in CORRECTIONS:
        lines += ["", "[[corrections]]", 'trace = "run"', f"{key} = {value!r}",
                  f'expect = "{expect}"', f"note = {toml_string(note)}"]
    return "\n".join(lines) + "\n"


def info(series, files):
    topics = {}
    for topic in TOPICS:
        s = series[topic.name]
        times = [rel / 1e9 for rel, _ in s]
        topics[topic.name] = {
            "type": topic.msgtype,
            "count": len(s),
            "first": times[0] if times else None,
            "last": times[-1] if times else None,
            "rate_hz": (len(s) - 1) / (times[-1] - times[0]) if len(s) > 1 else None,
            "nominal_hz": topic.rate_hz,
        }
    all_rel = [rel for s in series.values() for rel, _ in s]
    return {
        "start_ns": FIRST_NS + min(all_rel),
        "end_ns": FIRST_NS + max(all_rel),
        "duration": (max(all_rel) - min(all_rel)) / 1e9,
        "message_count": len(all_rel),
        "files": files,
        "topics": topics,
    }


def resolve(key, value):
    """The t a correction names: `t` itself, or the last tick at or before
    `time` seconds since the first message."""
    if key == "t":
        return value
    limit = round(value * 1e9)
    return max(k for k, tau in enumerate(BY_NAME[TICK].times()) if tau <= limit)


def write(args):
    out = Path(args.dir)
    if out.exists() and any(out.iterdir()):
        sys.exit(f"ros2_bags.py: {out} exists and is not empty")
    out.mkdir(parents=True, exist_ok=True)
    if args.split and args.writer == "mcap-ros2":
        sys.exit("ros2_bags.py: --split needs a rosbags writer (a rosbag2 folder)")
    if args.humble_db3 and args.writer != "rosbags-sqlite3":
        sys.exit("ros2_bags.py: --humble-db3 needs --writer rosbags-sqlite3")
    if args.compression and args.writer == "mcap-ros2":
        sys.exit("ros2_bags.py: --compression needs a rosbags writer (a rosbag2 folder)")
    if args.compression and args.humble_db3:
        sys.exit("ros2_bags.py: --compression and --humble-db3 do not go together")
    variant = VARIANTS[args.variant]
    series, elements, incomplete = build(no_tick=args.no_tick, variant=variant)
    if args.writer == "mcap-ros2":
        files = write_mcap_ros2(out, series, args.drop_schema)
        path = "run.mcap"
    else:
        storage = "mcap" if args.writer == "rosbags-mcap" else "sqlite3"
        version = 8 if args.humble_db3 else args.bag_version
        files = write_rosbags(out, storage, series, args.split, version, args.drop_schema,
                              args.compression)
        path = "run"
        if args.humble_db3:
            humble_db3(out, files)
    (out / "m.rsm").write_text(MACHINE)
    (out / "srtr.toml").write_text(srtr_toml(path, args.writer, variant))
    with open(out / "expected.jsonl", "w") as f:
        for e in elements:
            f.write(json.dumps(e) + "\n")
    summary = info(series, files)
    summary["incomplete"] = [{"t": k, "why": why} for k, why in incomplete]
    (out / "expected_info.json").write_text(json.dumps(summary, indent=2) + "\n")
    by_t = {e["t"]: e for e in elements}
    corrections = []
    if not args.no_tick:
        for key, value, expect, _ in CORRECTIONS:
            t = resolve(key, value)
            e = by_t[t]
            corrections.append({"trace": "run", key: value, "t": t, "expect": expect,
                                "before": transition(e["state"], e)})
    (out / "expected_corrections.json").write_text(json.dumps(corrections, indent=2) + "\n")
    print(f"ok: wrote {', '.join(files)}: {summary['message_count']} messages, "
          f"{len(elements)} complete elements, {len(incomplete)} incomplete")


def cmd_info(args):
    sys.stdout.write((Path(args.dir) / "expected_info.json").read_text())


def cmd_msgs(args):
    prefix = Path(args.prefix)
    for msgtype in used_types():
        pkg, _, name = msgtype.split("/")
        target = prefix / "share" / pkg / "msg" / f"{name}.msg"
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_text(MSG_FILES[msgtype])
    print(f"ok: wrote {len(used_types())} .msg files under {prefix / 'share'}")


def cmd_truncate(args):
    path = Path(args.file)
    data = path.read_bytes()
    path.write_bytes(data[: args.n])
    print(f"ok: kept {min(args.n, len(data))} of {len(data)} bytes")


# ---------------------------------------------------------------------------
# verify: read the recording back with the libraries (rosbags' Reader; for
# MCAP also mcap's reader with mcap_ros2's decoder), rebuild the elements by
# zero-order hold from what was read, and compare with the expected files.


def plain(obj):
    """A decoded message (either library's) as nested dicts and lists."""
    if isinstance(obj, (bool, int, float, str)):
        return obj
    if hasattr(obj, "tolist"):
        return obj.tolist()
    if isinstance(obj, (list, tuple)):
        return [plain(v) for v in obj]
    if hasattr(obj, "__slots__"):
        return {k: plain(getattr(obj, k)) for k in obj.__slots__ if not k.startswith("_")}
    if hasattr(obj, "__dataclass_fields__"):
        return {k: plain(getattr(obj, k)) for k in obj.__dataclass_fields__ if not k.startswith("_")}
    if hasattr(obj, "__dict__"):
        return {k: plain(v) for k, v in vars(obj).items() if not k.startswith("_")}
    raise TypeError(type(obj))


def read_rosbags(path):
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_HUMBLE)
    series = {t.name: [] for t in TOPICS}
    with Reader(path) as reader:
        for conn, log_time, raw in reader.messages():
            series[conn.topic].append((log_time, plain(ts.deserialize_cdr(raw, conn.msgtype))))
        meta = {"types": {c.topic: c.msgtype for c in reader.connections},
                "msgdefs": {c.msgtype: c.msgdef.data for c in reader.connections},
                "start_ns": reader.start_time, "message_count": reader.message_count}
    return series, meta


def read_mcap(path):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    series = {t.name: [] for t in TOPICS}
    with open(path, "rb") as f:
        reader = make_reader(f, validate_crcs=True, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        assert summary is not None and summary.chunk_indexes, "no summary with chunk indexes"
        if all(s.data for s in summary.schemas.values()):
            for _, channel, message, decoded in reader.iter_decoded_messages():
                series[channel.topic].append((message.log_time, plain(decoded)))
        meta = {"profile": reader.get_header().profile, "library": reader.get_header().library,
                "schemas": sorted({(s.name, s.encoding, len(s.data)) for s in summary.schemas.values()}),
                "chunks": len(summary.chunk_indexes),
                "compression": sorted({c.compression for c in summary.chunk_indexes}),
                "message_indexes": all(c.message_index_offsets for c in summary.chunk_indexes
                                       if c.message_end_time >= c.message_start_time)}
    return series, meta


def compare_series(got, want, label):
    for name in want:
        g = [(FIRST_NS + rel, msg) for rel, msg in want[name]]
        assert len(got[name]) == len(g), (label, name, len(got[name]), len(g))
        for (gt, gm), (wt, wm) in zip(sorted(got[name], key=lambda m: m[0]), g):
            assert gt == wt, (label, name, gt, wt)
            assert subset(wm, gm), (label, name, wt, wm, gm)


def subset(want, got):
    """got holds every field of want with an equal value (floats exactly)."""
    if isinstance(want, dict):
        return isinstance(got, dict) and all(k in got and subset(v, got[k]) for k, v in want.items())
    if isinstance(want, list):
        return len(want) == len(got) and all(subset(a, b) for a, b in zip(want, got))
    return type(want) is type(got) and want == got


def rebuild(series_abs):
    """Elements by zero-order hold over what was read (log times absolute)."""
    first = min(s[0][0] for s in series_abs.values() if s)
    rel = {k: [(t - first, m) for t, m in sorted(v, key=lambda m: m[0])] for k, v in series_abs.items()}
    out = []
    for k, (tau, tick) in enumerate(rel[TICK]):
        element, _ = element_at(k, tau, rel, tick["data"])
        if element is not None:
            out.append(element)
    return out


def verify(args):
    out = Path(args.dir)
    want_series, _, _ = build()
    expected = [json.loads(line) for line in (out / "expected.jsonl").read_text().splitlines()]
    summary = json.loads((out / "expected_info.json").read_text())
    no_tick = summary["topics"][TICK]["count"] == 0
    if no_tick:
        want_series[TICK] = []
    recording = out / ("run.mcap" if (out / "run.mcap").exists() else "run")
    reports = []
    series, meta = read_rosbags(recording)
    drop_schema = not any(meta["msgdefs"].values())
    compare_series(series, want_series, "rosbags")
    assert meta["start_ns"] == summary["start_ns"], meta
    assert meta["message_count"] == summary["message_count"], meta
    assert meta["types"] == {t: v["type"] for t, v in summary["topics"].items()}, meta["types"]
    assert rebuild(series) == expected, "rosbags read-back gives other elements"
    reports.append(f"rosbags: {meta['message_count']} messages")
    mcaps = [out / f for f in summary["files"] if f.endswith(".mcap")]
    for path in mcaps:
        series, meta = read_mcap(path)
        if not drop_schema:
            if len(mcaps) == 1:
                compare_series(series, want_series, "mcap")
                assert rebuild(series) == expected, "mcap read-back gives other elements"
            else:
                total = sum(len(v) for v in series.values())
                assert total > 0, path
        reports.append(f"mcap {path.name}: {meta}")
    for path in (out / f for f in summary["files"] if f.endswith(".db3")):
        import sqlite3

        db = sqlite3.connect(path)
        tables = sorted(r[0] for r in db.execute("SELECT name FROM sqlite_master WHERE type='table'"))
        version = db.execute("SELECT schema_version FROM schema").fetchone()[0]
        defs = []
        if "message_definitions" in tables:
            defs = db.execute("SELECT topic_type, encoding, length(encoded_message_definition) "
                              "FROM message_definitions").fetchall()
        reports.append(f"db3 {path.name}: tables {tables}, schema_version {version}, "
                       f"{len(defs)} definitions ({sorted({d[1] for d in defs})})")
    for r in reports:
        print("ok:", r)
    print(f"ok: {len(expected)} elements read back as expected")


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("write", help="write a recording and what srtr must read from it")
    p.add_argument("dir")
    p.add_argument("--writer", required=True, choices=["rosbags-mcap", "rosbags-sqlite3", "mcap-ros2"])
    p.add_argument("--split", action="store_true", help="two storage files (rosbags writers)")
    p.add_argument("--variant", choices=sorted(VARIANTS), default="plain",
                   help="how srtr.toml maps the recording (see VARIANTS)")
    p.add_argument("--no-tick", action="store_true", help="no message on the tick topic")
    p.add_argument("--drop-schema", action="store_true", help="empty message definitions")
    p.add_argument("--bag-version", type=int, choices=[8, 9], default=9,
                   help="rosbag2 metadata version (rosbags writers; default 9)")
    p.add_argument("--humble-db3", action="store_true",
                   help="rosbags-sqlite3: the .db3 layout of Humble (no message definitions)")
    p.add_argument("--compression", choices=["message", "file"],
                   help="rosbags writers: rosbag2's zstd compression of each message or file")
    p.set_defaults(run=write)
    p = sub.add_parser("info", help="print DIR/expected_info.json")
    p.add_argument("dir")
    p.set_defaults(run=cmd_info)
    p = sub.add_parser("verify", help="read DIR's recording back with the libraries and compare")
    p.add_argument("dir")
    p.set_defaults(run=verify)
    p = sub.add_parser("msgs", help="write the .msg files of every type used under PREFIX/share")
    p.add_argument("prefix")
    p.set_defaults(run=cmd_msgs)
    p = sub.add_parser("truncate", help="keep the first N bytes of FILE")
    p.add_argument("file")
    p.add_argument("n", type=int)
    p.set_defaults(run=cmd_truncate)
    args = parser.parse_args()
    args.run(args)


if __name__ == "__main__":
    main()
