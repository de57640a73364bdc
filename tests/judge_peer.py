#!/usr/bin/env python3
"""An independent judge for the Rust process tests (issue 32 item 3): it records /joint_states
through Eclipse Cyclone DDS (not RustDDS) and computes the tip of every sample with Pinocchio
from the robot's URDF (not manipulator_core). It records until its standard input closes, then
writes OUT.csv with one row per sample, `stamp,q_<joint>...,tip_x,tip_y,tip_z` (as `send_goal
--record` names them), the tip's orientation `tip_qx,tip_qy,tip_qz,tip_qw`, the reported
velocities `qd_<joint>...` (NaN where the message has none), and against the URDF's limits as
Pinocchio reads them `past_limit` (the largest distance of a joint past its position limit, 0
inside) and `speed_ratio` (the largest |q̇|/velocity limit); the joints in the URDF's order (by
name). The tip is TIP_FRAME, by default the URDF's last link. It prints
`judge_peer: recording` once the first sample arrived (at most 30 s), and at the end, on stderr,
how many it wrote.
  judge_peer.py DOMAIN URDF OUT.csv [TIP_FRAME]"""
import csv, os, sys, threading, time

import numpy as np
import pinocchio as pin
from cyclonedds.domain import DomainParticipant
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from peer_suite import reliable  # noqa: E402
from ros_types import JointState  # noqa: E402


def main():
    domain, urdf, out = int(sys.argv[1]), sys.argv[2], sys.argv[3]
    model = pin.buildModelFromUrdf(urdf)
    data = model.createData()
    frame = sys.argv[4] if len(sys.argv) > 4 else model.frames[len(model.frames) - 1].name
    if not model.existFrame(frame):
        print(f"judge_peer: no frame '{frame}' in {urdf}", file=sys.stderr)
        return 2
    tip = model.getFrameId(frame)
    names = [model.names[i] for i in range(1, model.njoints)]
    lower, upper, v_max = model.lowerPositionLimit, model.upperPositionLimit, model.velocityLimit
    dp = DomainParticipant(domain)
    reader = DataReader(dp, Topic(dp, "rt/joint_states", JointState), qos=reliable(5000))
    closed = threading.Event()
    threading.Thread(target=lambda: (sys.stdin.read(), closed.set()), daemon=True).start()
    samples, end = [], time.time() + 30
    while not samples and time.time() < end:
        samples.extend(reader.take(N=5000))
        time.sleep(0.005)
    if not samples:
        print("judge_peer: no /joint_states in 30 s", file=sys.stderr)
        return 1
    print("judge_peer: recording", flush=True)
    while not closed.is_set():
        samples.extend(reader.take(N=5000))
        time.sleep(0.005)
    samples.extend(reader.take(N=5000))
    rows = []
    for m in samples:
        by_name = dict(zip(m.name, m.position))
        if not all(n in by_name for n in names):
            continue  # not this arm's state
        q = np.array([by_name[n] for n in names])
        speeds = dict(zip(m.name, m.velocity)) if len(m.velocity) == len(m.name) else {}
        qd = np.array([speeds.get(n, np.nan) for n in names])
        pin.framesForwardKinematics(model, data, q)
        stamp = m.header.stamp.sec + m.header.stamp.nanosec * 1e-9
        m_tip = data.oMf[tip]
        past = max(0.0, float(np.max(np.maximum(q - upper, lower - q))))
        ratio = float(np.max(np.abs(qd) / v_max)) if speeds else np.nan
        values = [*q, *m_tip.translation, *pin.Quaternion(m_tip.rotation).coeffs(), *qd, past, ratio]
        rows.append([repr(stamp), *(repr(float(v)) for v in values)])
    rows.sort(key=lambda r: float(r[0]))
    with open(out, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["stamp", *("q_" + n for n in names), "tip_x", "tip_y", "tip_z", "tip_qx", "tip_qy", "tip_qz", "tip_qw",
                    *("qd_" + n for n in names), "past_limit", "speed_ratio"])
        w.writerows(rows)
    # On stderr: the test reads only the first line of stdout and closes it.
    print(f"judge_peer: {len(rows)} samples of {len(samples)} written to {out}", file=sys.stderr, flush=True)
    return 0 if rows else 1


if __name__ == "__main__":
    sys.exit(main())
