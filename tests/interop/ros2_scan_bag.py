#!/usr/bin/env python3
"""Write a rosbag2 bag of a laser scanner's robot with the `rosbags`
library: a sequence field that is sometimes shorter than the index
srtr.toml maps, and a state topic that only its values tell apart.

    ros2_scan_bag.py DIR

DIR/run is a rosbag2 folder (MCAP storage) of three topics over 2 s:
/mode (std_msgs/String, the machine's state, the tick, 10 Hz from 20 ms),
/health/state (std_msgs/String, "OK": a name that says state, values that
are no state of the machine) and /scan (sensor_msgs/LaserScan, 10 Hz from
5 ms) whose `ranges` has 720 readings, except every fourth scan from the
second (a driver that sent half a sweep), which has 360. srtr.toml maps
`front = "/scan.ranges[400]"`: the ticks whose newest scan is a short one
are incomplete (SPEC 5.1), never an error of the whole trace.
DIR/expected.json lists the complete ticks and the `front` each has, for
the tick /mode and for the tick /scan (where the first scan, before any
/mode message, is incomplete too). `srtr trace map` must take /mode as the
tick, by its values.

Run by srtr's Rust integration tests (tests/ros2_bags.rs); scripts/test
installs rosbags into $SRTR_PYTHON_TARGET and puts it on PYTHONPATH.
"""

import json
import sys
from pathlib import Path

FIRST_NS = 1_700_000_000_000_000_000
MS = 1_000_000
TICKS = 20
INDEX = 400

MACHINE = """\
machine Scanner {
  states GO, STOP;
  start GO;

  input front: num;   // /scan.ranges[400]

  param stopDist = 0.5;

  transition {
    if (front < stopDist) {
      return STOP;
    }
    return GO;
  }
}
"""

TOML = f"""\
machine = "m.rsm"

[traces.run]
path = "run"
tick = "/mode"
state = "/mode.data"

[traces.run.inputs]
front = "/scan.ranges[{INDEX}]"
"""


def is_short(k):
    return k % 4 == 1


def reading(k):
    """The reading at INDEX of scan k: exact in float32."""
    return 0.25 * (k + 1)


def main():
    import numpy as np
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.rosbag2.enums import CompressionFormat, CompressionMode
    from rosbags.typesys import Stores, get_typestore

    out = Path(sys.argv[1])
    out.mkdir(parents=True, exist_ok=False)
    ts = get_typestore(Stores.ROS2_HUMBLE)
    String = ts.types["std_msgs/msg/String"]
    LaserScan = ts.types["sensor_msgs/msg/LaserScan"]
    Header = ts.types["std_msgs/msg/Header"]
    Time = ts.types["builtin_interfaces/msg/Time"]

    writer = Writer(out / "run", version=9, storage_plugin=StoragePlugin.MCAP)
    writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
    writer.open()
    state = writer.add_connection("/mode", "std_msgs/msg/String", typestore=ts)
    health = writer.add_connection("/health/state", "std_msgs/msg/String", typestore=ts)
    scan = writer.add_connection("/scan", "sensor_msgs/msg/LaserScan", typestore=ts)
    messages = []
    for k in range(TICKS):
        at = FIRST_NS + (5 + 100 * k) * MS
        n = 360 if is_short(k) else 720
        ranges = np.full(n, 9.0, dtype=np.float32)
        if n > INDEX:
            ranges[INDEX] = reading(k)
        msg = LaserScan(
            header=Header(stamp=Time(sec=at // 10**9, nanosec=at % 10**9), frame_id="laser"),
            angle_min=0.0, angle_max=6.25, angle_increment=6.25 / n, time_increment=0.0,
            scan_time=0.1, range_min=0.05, range_max=30.0,
            ranges=ranges, intensities=np.array([], dtype=np.float32))
        messages.append((at, scan, ts.serialize_cdr(msg, "sensor_msgs/msg/LaserScan")))
        at = FIRST_NS + (20 + 100 * k) * MS
        messages.append((at, state, ts.serialize_cdr(String(data="GO"), "std_msgs/msg/String")))
        messages.append((at + MS, health, ts.serialize_cdr(String(data="OK"), "std_msgs/msg/String")))
    for at, connection, data in sorted(messages, key=lambda m: m[0]):
        writer.write(connection, at, bytes(data))
    writer.close()
    (out / "m.rsm").write_text(MACHINE)
    (out / "srtr.toml").write_text(TOML)
    # Tick /mode: tick k's newest scan is scan k. Tick /scan: tick k is
    # scan k, and /mode has no message before scan 0.
    expected = {
        "state": [{"t": k, "front": reading(k)} for k in range(TICKS) if not is_short(k)],
        "scan": [{"t": k, "front": reading(k)} for k in range(1, TICKS) if not is_short(k)],
        "short": [k for k in range(TICKS) if is_short(k)],
    }
    (out / "expected.json").write_text(json.dumps(expected, indent=2) + "\n")


if __name__ == "__main__":
    main()
