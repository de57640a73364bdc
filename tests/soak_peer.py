#!/usr/bin/env python3
"""Soak (issue 5): runs the suite and sends goals back to back for SOAK_MINUTES (default 10) from
one long-lived Cyclone DDS participant, alternating joint goals and Cartesian goals on the
planar 3R. Every goal must be reached; each node's resident memory is sampled every 10 s and
must not grow by more than SOAK_RSS_GROWTH (default 10 %) from the first minute to the end.
Not part of the default test run (launch_scripts/soak.sh starts it)."""
import os, subprocess, sys, time
from collections import Counter

from cyclonedds.domain import DomainParticipant
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from peer_suite import reliable, running_suite  # noqa: E402
from ros_types import GoalStatus, Header, JointState, Point, Pose, PoseStamped, Quaternion, Time  # noqa: E402

DOMAIN = int(os.environ.get("SOAK_DOMAIN", "77"))
MINUTES = float(os.environ.get("SOAK_MINUTES", "10"))
GROWTH = float(os.environ.get("SOAK_RSS_GROWTH", "0.10"))
NODES = ["joint_servo", "kinematic_controller", "trajectory_generator", "manipulability_monitor"]
POSES = [(1.2, 1.0), (1.6, 0.4), (0.9, 1.5), (1.8, 0.9)]
JOINTS = [[0.3, 0.6, 0.2], [1.0, -0.5, 0.8], [-0.2, 1.2, -0.6]]


def rss_kib(pid):
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    return 0


def node_pids(suite_pid):
    out = subprocess.run(["pgrep", "-P", str(suite_pid), "-a"], capture_output=True, text=True).stdout
    pids = {}
    for line in out.splitlines():
        pid, cmd = line.split(" ", 1)
        for n in NODES:
            if cmd.split()[0].endswith("/" + n):
                pids[n] = int(pid)
    return pids


def main():
    with running_suite(DOMAIN, "soak_suite.log") as (suite, _):
        return run(suite)


def run(suite):
    dp = DomainParticipant(DOMAIN)
    qos = reliable(10_000)
    poses = DataWriter(dp, Topic(dp, "rt/goal_pose", PoseStamped), qos=qos)
    joints = DataWriter(dp, Topic(dp, "rt/goal_joints", JointState), qos=qos)
    status = DataReader(dp, Topic(dp, "rt/goal_status", GoalStatus), qos=qos)
    end = time.time() + 20
    while time.time() < end and not (poses.get_matched_subscriptions() and joints.get_matched_subscriptions()):
        time.sleep(0.1)
    time.sleep(1.0)
    pids = node_pids(suite.pid)
    if len(pids) != len(NODES):
        print(f"error: found node processes {pids}", file=sys.stderr)
        return 2
    t0 = time.time()
    outcomes, reasons, samples = Counter(), Counter(), []
    next_sample, i = t0, 0
    while time.time() - t0 < MINUTES * 60:
        if time.time() >= next_sample:
            samples.append((time.time() - t0, {n: rss_kib(p) for n, p in pids.items()}))
            next_sample += 10
        stamp = Time(sec=3_000_000 + i, nanosec=0)
        hdr = Header(stamp=stamp, frame_id="base_link")
        if i % 2 == 0:
            x, y = POSES[(i // 2) % len(POSES)]
            poses.write(PoseStamped(header=hdr, pose=Pose(position=Point(x=x, y=y, z=0.0), orientation=Quaternion(x=0.0, y=0.0, z=0.0, w=1.0))))
        else:
            joints.write(JointState(header=hdr, name=["joint1", "joint2", "joint3"], position=JOINTS[(i // 2) % len(JOINTS)], velocity=[], effort=[]))
        answer, deadline = None, time.time() + 30
        while answer is None and time.time() < deadline:
            for s in status.take(N=1000):
                if s.goal_stamp.sec == stamp.sec and s.state in (3, 4, 5):
                    answer = s
            time.sleep(0.005)
        state = {3: "reached", 4: "aborted", 5: "rejected", None: "no answer"}[answer.state if answer else None]
        outcomes[state] += 1
        if state != "reached":
            reasons[answer.reason if answer else "timeout"] += 1
            print(f"goal {i}: {state} {answer.reason if answer else ''}", flush=True)
        if suite.poll() is not None:
            print(f"error: suite exited with {suite.returncode}", file=sys.stderr)
            break
        i += 1
    samples.append((time.time() - t0, {n: rss_kib(p) for n, p in pids.items() if os.path.exists(f"/proc/{p}")}))
    print(f"{i} goals in {(time.time() - t0) / 60:.1f} min: {dict(outcomes)}")
    print("RSS (KiB) every 10 s:", "  ".join(NODES))
    for t, r in samples:
        print(f"  {t:6.0f} s  " + "  ".join(f"{r.get(n, 0):8d}" for n in NODES))
    ok = outcomes["reached"] == i and i > 0 and suite.poll() is None
    base = next((r for t, r in samples if t >= 60), samples[0][1])
    last = samples[-1][1]
    for n in NODES:
        g = (last.get(n, 0) - base[n]) / base[n]
        print(f"{n}: {base[n]} KiB after the first minute, {last.get(n, 0)} KiB at the end ({100 * g:+.1f} %)")
        ok &= g <= GROWTH
    print("soak:", "PASS" if ok else "FAIL", f"(every goal reached and RSS growth <= {100 * GROWTH:.0f} %)")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
