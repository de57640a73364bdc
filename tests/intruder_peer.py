#!/usr/bin/env python3
"""An unsecured participant on a secured suite's domain (issue 14): Eclipse Cyclone DDS without
DDS Security, as anyone on the network could run it. For SECONDS it publishes, at 100 Hz, a
well-formed goal on /goal_pose, a joint command far from the arm on /joint_command and a
plausible /joint_states, and it listens on the suite's streams. It prints one line per topic it
listened on, `heard TOPIC N` (N samples not its own), and what it sent; tests/e2e/security.rs judges the arm's motion from
a secured reader of /joint_states.
  intruder_peer.py DOMAIN [SECONDS]"""
import os, sys, time

from cyclonedds.domain import DomainParticipant
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from peer_suite import reliable  # noqa: E402
from ros_types import (Float64, Header, JointReference, JointState, Log, Point, Pose, PoseStamped,  # noqa: E402
                       Quaternion, Time)


FAKE = [0.65, 0.82, 0.65]  # the joint_states this peer fakes (0.3 rad off the arm)


def main():
    domain = int(sys.argv[1])
    seconds = float(sys.argv[2]) if len(sys.argv) > 2 else 3.0
    dp = DomainParticipant(domain)
    qos = reliable(100, max_blocking_ns=10_000_000)
    listen = {name: DataReader(dp, Topic(dp, "rt/" + name, typ), qos=qos)
              for name, typ in [("joint_states", JointState), ("manipulability", Float64), ("rosout", Log)]}
    goal = DataWriter(dp, Topic(dp, "rt/goal_pose", PoseStamped), qos=qos)
    command = DataWriter(dp, Topic(dp, "rt/joint_command", JointReference), qos=qos)
    state = DataWriter(dp, Topic(dp, "rt/joint_states", JointState), qos=qos)
    names = ["joint1", "joint2", "joint3"]
    heard = {n: 0 for n in listen}
    sent = 0
    end = time.time() + seconds
    while time.time() < end:
        now = time.time()
        stamp = Time(sec=int(now), nanosec=int((now % 1) * 1e9))
        # A goal the suite would accept (tests/rclpy_peer.py reaches it), a command 0.05 rad from
        # the initial configuration (inside resume_tolerance), and a state 0.3 rad off.
        goal.write(PoseStamped(header=Header(stamp=stamp, frame_id="base_link"),
                               pose=Pose(position=Point(x=1.2, y=1.0, z=0.0), orientation=Quaternion(x=0.0, y=0.0, z=0.0, w=1.0))))
        command.write(JointReference(header=Header(stamp=stamp, frame_id=""), name=names, position=[0.399, 0.5736, 0.399],
                                     velocity=[0.0] * 3, acceleration=[0.0] * 3, goal_id=0, reference_stamp=stamp))
        state.write(JointState(header=Header(stamp=stamp, frame_id=""), name=names, position=FAKE,
                               velocity=[0.0] * 3, effort=[0.0] * 3))
        sent += 1
        for n, r in listen.items():
            # Cyclone hands this participant's own joint_states to its reader: not heard.
            heard[n] += sum(1 for m in r.take(N=1000) if not (n == "joint_states" and list(m.position) == FAKE))
        time.sleep(0.01)
    for n, count in heard.items():
        print(f"heard {n} {count}")
    print(f"sent {sent} of each: goal_pose, joint_command, joint_states")
    return 0


if __name__ == "__main__":
    sys.exit(main())
