#!/usr/bin/env python3
"""Reads a rosbag2 bag with the independent `rosbags` package (types built from the bag's own
ros2msg schemas) and prints, one line each: `count TOPIC DECODED METADATA` per topic, then
`js SEC NANOSEC P1 P2 ...` per /joint_states message and `status SEC NANOSEC STATE PROGRESS` per
/goal_status message, floats in repr form so a reader can compare them exactly."""
import sys
from collections import Counter
from pathlib import Path

from rosbags.highlevel import AnyReader


def main(path):
    decoded = Counter()
    with AnyReader([Path(path)]) as reader:
        expected = {c.topic: c.msgcount for c in reader.connections}
        for conn, _, raw in reader.messages():
            m = reader.deserialize(raw, conn.msgtype)
            decoded[conn.topic] += 1
            if conn.topic == "/joint_states":
                print("js", m.header.stamp.sec, m.header.stamp.nanosec, *[repr(float(v)) for v in m.position])
            elif conn.topic == "/goal_status":
                print("status", m.goal_stamp.sec, m.goal_stamp.nanosec, m.state, repr(float(m.progress)))
    for topic, n in sorted(expected.items()):
        print("count", topic, decoded[topic], n)


if __name__ == "__main__":
    main(sys.argv[1])
