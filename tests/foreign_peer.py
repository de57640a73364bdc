#!/usr/bin/env python3
"""Foreign-peer test: Eclipse Cyclone DDS (the DDS under rmw_cyclonedds_cpp, a Jazzy RMW) through
its Python binding stands in for rclpy. With the ROS 2 type names and rt/ topic prefixes it
reads /joint_states and /manipulability from the running suite, sends PoseStamped goals on
/goal_pose, and checks the values against its own forward kinematics and manipulability."""
import math, os, sys, time

import numpy as np
from cyclonedds.domain import DomainParticipant
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from peer_suite import reliable, running_suite, tip, w_planar_position  # noqa: E402
from ros_types import Float64, Float64MultiArray, GoalStatus, Header, JointState, Log, Point, Pose, PoseStamped, Quaternion, Time  # noqa: E402

DOMAIN = int(os.environ.get("FOREIGN_PEER_DOMAIN", "69"))


results = []


def check(name, ok, detail):
    results.append(ok)
    print(f"{'PASS' if ok else 'FAIL'} {name}: {detail}", flush=True)


def latest(reader, timeout=5.0):
    end, last = time.time() + timeout, None
    while time.time() < end:
        got = reader.take(N=1000)
        if got:
            last = got[-1]
            return last
        time.sleep(0.01)
    return last


def main():
    with running_suite(DOMAIN, "foreign_peer_suite.log") as (suite, _):
        run(suite)
    failed = results.count(False)
    print(f"foreign_peer: {len(results) - failed} passed, {failed} failed")
    return 1 if failed or not results else 0


def run(suite):
    dp = DomainParticipant(DOMAIN)
    rel = reliable(1000, max_blocking_ns=100_000_000)
    js = DataReader(dp, Topic(dp, "rt/joint_states", JointState), qos=rel)
    w_reader = DataReader(dp, Topic(dp, "rt/manipulability", Float64), qos=rel)
    status = DataReader(dp, Topic(dp, "rt/goal_status", GoalStatus), qos=rel)
    goals = DataWriter(dp, Topic(dp, "rt/goal_pose", PoseStamped), qos=rel)
    rosout = DataReader(dp, Topic(dp, "rt/rosout", Log), qos=rel)
    volts = DataReader(dp, Topic(dp, "rt/motor/voltage", Float64MultiArray), qos=rel)
    amps = DataReader(dp, Topic(dp, "rt/motor/current", Float64MultiArray), qos=rel)

    first = latest(js, timeout=15.0)
    check("joint_states received from the Rust servo", first is not None, "none within 15 s" if first is None else f"names {list(first.name)}")
    if first is None:
        return
    check("joint names from the URDF", list(first.name) == ["joint1", "joint2", "joint3"], list(first.name))
    q0 = np.array(first.position)
    expect = np.array([0.3490658504, 0.5235987756, 0.3490658504])
    check("initial configuration of config/planar3r.yaml", np.abs(q0 - expect).max() < 1e-6, q0.round(6).tolist())
    w = latest(w_reader)
    check("/manipulability equals w of the (x, y) Jacobian", w is not None and abs(w.data - w_planar_position(q0)) < 1e-9,
          f"{None if w is None else w.data:.12f} vs {w_planar_position(q0):.12f}")

    # Wait until the generator reads our goals (discovery), then send one.
    end = time.time() + 10
    while not goals.get_matched_subscriptions() and time.time() < end:
        time.sleep(0.05)
    time.sleep(0.3)

    def send(x, y, frame):
        now = time.time()
        stamp = Time(sec=int(now), nanosec=int((now % 1) * 1e9))
        goals.write(PoseStamped(header=Header(stamp=stamp, frame_id=frame),
                                pose=Pose(position=Point(x=x, y=y, z=0.0), orientation=Quaternion(x=0.0, y=0.0, z=0.0, w=1.0))))
        end = time.time() + 20
        while time.time() < end:
            for s in status.take(N=1000):
                if s.goal_stamp.sec == stamp.sec and s.goal_stamp.nanosec == stamp.nanosec and s.state in (3, 4, 5):
                    return s
            time.sleep(0.01)
        return None

    s = send(1.2, 1.0, "base_link")
    check("PoseStamped goal from Cyclone DDS reached", s is not None and s.state == 3,
          "no answer" if s is None else f"state {s.state}, error {s.position_error:.5f} m, reason '{s.reason}'")
    time.sleep(0.2)
    last = latest(js)
    qf = np.array(last.position)
    err = np.linalg.norm(tip(qf) - np.array([1.2, 1.0]))
    check("tip at the goal by Cyclone-side forward kinematics", err < 1e-3, f"{err:.6f} m")
    w = latest(w_reader)
    time.sleep(0.05)
    check("/manipulability at the goal equals w(q)", w is not None and abs(w.data - w_planar_position(qf)) < 1e-6,
          f"{None if w is None else w.data:.9f} vs {w_planar_position(qf):.9f}")
    v, a = latest(volts), latest(amps)
    check("motor voltage and current per joint on motor/voltage, motor/current",
          v is not None and a is not None and len(v.data) == 3 and len(a.data) == 3 and all(abs(x) <= 48.0 for x in v.data)
          and v.layout.dim[0].label == "joint1,joint2,joint3",
          "missing" if v is None or a is None else f"V {[round(x, 4) for x in v.data]}, A {[round(x, 4) for x in a.data]}")
    check("joint_states effort is the drive's joint torque (3 values)", len(last.effort) == 3, list(last.effort))
    s = send(1.2, 1.0, "world")
    check("goal in a foreign frame rejected with its reason", s is not None and s.state == 5 and "frame_id" in s.reason,
          "no answer" if s is None else f"state {s.state}, reason '{s.reason}'")
    time.sleep(0.3)
    logs = rosout.take(N=10000)
    hit = [l for l in logs if "trajectory_generator" in l.name and "rejected" in l.msg and l.level == 30]
    check("the rejection is logged on /rosout at WARN by trajectory_generator", bool(hit),
          hit[0].msg if hit else f"{len(logs)} log messages, none matching")


if __name__ == "__main__":
    sys.exit(main())
