#!/usr/bin/env python3
"""Soak (issues 5 and 17): runs the suite and sends goals back to back for SOAK_MINUTES (default
10) from one long-lived Cyclone DDS participant, alternating joint goals and Cartesian goals on
the planar 3R, while SOAK_PARTICIPANTS other participants (default 5 a minute) join and leave:
each a process of its own, by turns a Cyclone DDS and an rclpy (Fast DDS) participant that reads
/joint_states for a second, as `ros2 topic echo` does. Every goal must be answered and reached.
Each node's resident memory is read once a minute; after SOAK_WARMUP_MIN minutes (default 5) a
least-squares line through those samples gives each node's growth in KiB a minute, printed with
the residual, and must stay under SOAK_MAX_SLOPE (default 5 KiB a minute, issue 17's bound).
SOAK_BIN runs another build's binaries (an A/B on two domains). Not part of the default test run
(launch_scripts/soak.sh starts it)."""
import os, subprocess, sys, time
from collections import Counter

from cyclonedds.domain import DomainParticipant
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from peer_suite import NODES, node_pids, reliable, running_suite  # noqa: E402
from ros_types import GoalStatus, Header, JointState, Point, Pose, PoseStamped, Quaternion, Time  # noqa: E402

DOMAIN = int(os.environ.get("SOAK_DOMAIN", "77"))
MINUTES = float(os.environ.get("SOAK_MINUTES", "10"))
WARMUP = float(os.environ.get("SOAK_WARMUP_MIN", "5"))
MAX_SLOPE = float(os.environ.get("SOAK_MAX_SLOPE", "5"))
PARTICIPANTS = int(os.environ.get("SOAK_PARTICIPANTS", str(round(5 * MINUTES))))
# Goals close to each other (moves of 0.1-0.2 m or rad), so that a goal with its answer lasts
# under a second and an hour holds more than 3600 of them.
POSES = [(1.5, 1.0), (1.6, 0.9), (1.5, 0.85), (1.6, 1.0)]
JOINTS = [[0.4, 0.5, 0.35], [0.5, 0.4, 0.45], [0.35, 0.55, 0.3]]

CYCLONE_PROBE = """
import sys, time
sys.path.insert(0, sys.argv[1])
from cyclonedds.domain import DomainParticipant
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from peer_suite import reliable
from ros_types import JointState
dp = DomainParticipant(int(sys.argv[2]))
r = DataReader(dp, Topic(dp, "rt/joint_states", JointState), qos=reliable(10))
n, end = 0, time.time() + 1.0
while time.time() < end:
    n += len(r.take(N=100)); time.sleep(0.01)
sys.exit(0 if n > 0 else 1)
"""
RCLPY_PROBE = """
import time, rclpy
from sensor_msgs.msg import JointState
rclpy.init()
node = rclpy.create_node("soak_probe")
got = []
node.create_subscription(JointState, "/joint_states", got.append, 10)
end = time.monotonic() + 1.0
while time.monotonic() < end:
    rclpy.spin_once(node, timeout_sec=0.05)
node.destroy_node()
rclpy.shutdown()
raise SystemExit(0 if got else 1)
"""


def rss_kib(pid):
    """VmRSS, the judged figure, and its parts RssAnon (heap, stacks) and RssFile (the binary's
    pages read in as code runs for the first time), in KiB."""
    got = {"VmRSS": 0, "RssAnon": 0, "RssFile": 0}
    try:
        with open(f"/proc/{pid}/status") as f:
            for line in f:
                key = line.split(":")[0]
                if key in got:
                    got[key] = int(line.split()[1])
    except FileNotFoundError:
        pass
    return got


def fit(points):
    """Least-squares line through (minute, KiB): (slope KiB/min, RMS residual KiB)."""
    n = len(points)
    mt = sum(t for t, _ in points) / n
    mr = sum(r for _, r in points) / n
    sxx = sum((t - mt) ** 2 for t, _ in points)
    slope = sum((t - mt) * (r - mr) for t, r in points) / sxx
    res = (sum((r - mr - slope * (t - mt)) ** 2 for t, r in points) / n) ** 0.5
    return slope, res


def main():
    env_bin = os.environ.get("SOAK_BIN")
    if env_bin:
        os.environ["SUITE_BIN"] = env_bin
    with running_suite(DOMAIN, f"soak_suite.{DOMAIN}.log") as (suite, _):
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
    here = os.path.dirname(os.path.abspath(__file__))
    env = dict(os.environ, ROS_DOMAIN_ID=str(DOMAIN))
    t0 = time.time()
    outcomes, samples, probes = Counter(), [], Counter()
    next_sample, next_probe, i, k, running = t0, t0 + 5, 0, 0, []
    probe_every = MINUTES * 60 / max(PARTICIPANTS, 1)
    while time.time() - t0 < MINUTES * 60:
        now = time.time()
        if now >= next_sample:
            samples.append(((now - t0) / 60, {n: rss_kib(p) for n, p in pids.items()}))
            print(f"  {(now - t0) / 60:5.1f} min  goals {i}  participants {k}  RSS KiB "
                  + " ".join(f"{samples[-1][1][n]['VmRSS']}" for n in NODES)
                  + "  (anon " + " ".join(f"{samples[-1][1][n]['RssAnon']}" for n in NODES) + ")", flush=True)
            next_sample += 60
        if now >= next_probe and k < PARTICIPANTS:
            code = CYCLONE_PROBE if k % 2 == 0 else RCLPY_PROBE
            args = [sys.executable, "-c", code, here, str(DOMAIN)] if k % 2 == 0 else [sys.executable, "-c", code]
            running.append((k % 2, subprocess.Popen(args, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)))
            k += 1
            next_probe += probe_every
        for kind, p in [r for r in running if r[1].poll() is not None]:
            probes[("cyclone", "rclpy")[kind] + (" saw joint_states" if p.returncode == 0 else " saw nothing")] += 1
            running.remove((kind, p))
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
            time.sleep(0.002)
        state = {3: "reached", 4: "aborted", 5: "rejected", None: "no answer"}[answer.state if answer else None]
        outcomes[state] += 1
        if state != "reached":
            print(f"goal {i}: {state} {answer.reason if answer else ''}", flush=True)
        if suite.poll() is not None:
            print(f"error: suite exited with {suite.returncode}", file=sys.stderr)
            break
        i += 1
    for kind, p in running:
        p.wait(timeout=30)
        probes[("cyclone", "rclpy")[kind] + (" saw joint_states" if p.returncode == 0 else " saw nothing")] += 1
    samples.append(((time.time() - t0) / 60, {n: rss_kib(p) for n, p in pids.items()}))
    print(f"{i} goals in {(time.time() - t0) / 60:.1f} min: {dict(outcomes)}; {k} participants joined and left: {dict(probes)}")
    ok = outcomes["reached"] == i and i > 0 and suite.poll() is None
    after = [(t, r) for t, r in samples if t >= WARMUP]
    if len(after) < 3:
        print(f"soak: too short for a slope after the {WARMUP:g}-minute warm-up ({len(after)} samples)")
        return 1
    for n in NODES:
        slope, res = fit([(t, r[n]["VmRSS"]) for t, r in after])
        parts = [fit([(t, r[n][k]) for t, r in after]) for k in ("RssAnon", "RssFile")]
        print(f"{n}: {after[0][1][n]['VmRSS']} KiB at {after[0][0]:.1f} min, {after[-1][1][n]['VmRSS']} KiB at {after[-1][0]:.1f} min; "
              f"slope {slope:+.2f} KiB/min over {len(after)} samples, residual {res:.1f} KiB "
              f"(of it RssAnon {parts[0][0]:+.2f}, RssFile {parts[1][0]:+.2f})")
        ok &= slope < MAX_SLOPE
    print("soak:", "PASS" if ok else "FAIL",
          f"(every goal reached; after {WARMUP:g} min every node's RSS slope < {MAX_SLOPE:g} KiB/min)")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
