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
how many it wrote. With --fastdds it records through a secured Fast DDS participant of the
SROS2 enclave in ENCLAVE_DIR instead (tests/fastdds_secure_peer.cpp, built when missing): the
judge of the secured suite, which Cyclone's wheel cannot join. With --wrench it also records
/wrench (geometry_msgs/WrenchStamped, through Cyclone) into OUT-wrench.csv, one row per sample:
`stamp,fx,fy,fz,tx,ty,tz` as the sensor sent them (N, N·m, in the message's frame).
  judge_peer.py DOMAIN URDF OUT.csv [TIP_FRAME] [--fastdds ENCLAVE_DIR ENCLAVE] [--wrench]"""
import contextlib, csv, os, subprocess, sys, tempfile, threading, time
from types import SimpleNamespace

import numpy as np
import pinocchio as pin
from cyclonedds.domain import DomainParticipant
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from peer_suite import reliable  # noqa: E402
from ros_types import JointState, WrenchStamped  # noqa: E402


def cyclone_samples(domain, closed, wrenches=None):
    """Every /joint_states sample through Cyclone DDS until `closed`; None if none came in 30 s.
    With a list `wrenches`, every /wrench sample goes into it as (stamp, fx, fy, fz, tx, ty, tz)."""
    dp = DomainParticipant(domain)
    reader = DataReader(dp, Topic(dp, "rt/joint_states", JointState), qos=reliable(5000))
    w_reader = DataReader(dp, Topic(dp, "rt/wrench", WrenchStamped), qos=reliable(5000)) if wrenches is not None else None
    samples, end = [], time.time() + 30

    def take():
        samples.extend(reader.take(N=5000))
        for m in w_reader.take(N=5000) if w_reader else []:
            f, tq = m.wrench.force, m.wrench.torque
            wrenches.append((m.header.stamp.sec + m.header.stamp.nanosec * 1e-9, f.x, f.y, f.z, tq.x, tq.y, tq.z))

    while not samples and time.time() < end:
        take()
        time.sleep(0.005)
    if not samples:
        return None
    print("judge_peer: recording", flush=True)
    while not closed.is_set():
        take()
        time.sleep(0.005)
    take()
    return [SimpleNamespace(stamp=m.header.stamp.sec + m.header.stamp.nanosec * 1e-9, name=list(m.name),
                            position=list(m.position), velocity=list(m.velocity)) for m in samples]


def parse_record_line(line):
    """One sample of fastdds_secure_peer's PEER_RECORD file, or None for a malformed line."""
    f = line.split()
    try:
        n = int(f[2])
        names, k = f[3:3 + n], 3 + n
        p = int(f[k])
        position, k = [float(v) for v in f[k + 1:k + 1 + p]], k + 1 + p
        v = int(f[k])
        velocity = [float(x) for x in f[k + 1:k + 1 + v]]
    except (IndexError, ValueError):
        return None
    if len(names) != n or len(position) != p or len(velocity) != v:
        return None
    return SimpleNamespace(stamp=int(f[0]) + int(f[1]) * 1e-9, name=names, position=position, velocity=velocity)


def fastdds_samples(domain, enclave_dir, enclave, closed):
    """Every /joint_states sample through a secured Fast DDS participant until `closed`."""
    from fastdds_peer import PEER, build
    with contextlib.redirect_stdout(sys.stderr):  # the first line of stdout is the judge's own
        if not build():
            return None
    with tempfile.NamedTemporaryFile("r", suffix=".samples") as record:
        # A secured Fast DDS participant's handshake with the suite stalls now and then (issue
        # 34); the judge is not what is under test, so a second participant gets another 15 s.
        for attempt in (1, 2):
            peer = subprocess.Popen([PEER, str(domain), enclave_dir, enclave, "0"], stdin=subprocess.PIPE,
                                    stdout=subprocess.PIPE, text=True, env=dict(os.environ, PEER_RECORD=record.name))
            first = threading.Event()
            threading.Thread(target=lambda p=peer, f=first: [f.set() for l in p.stdout if l.startswith("peer: recording")],
                             daemon=True).start()
            if first.wait(15):
                break
            peer.kill()
            peer.wait()
            print(f"judge_peer: the Fast DDS participant (attempt {attempt}) heard no joint_states in 15 s",
                  file=sys.stderr, flush=True)
        else:
            return None
        print("judge_peer: recording", flush=True)
        closed.wait()
        peer.stdin.close()
        peer.wait(30)
        samples = [parse_record_line(l) for l in record.read().splitlines()]
    return [m for m in samples if m is not None]


def main():
    args = sys.argv[1:]
    fastdds = None
    if "--fastdds" in args:
        i = args.index("--fastdds")
        fastdds, args = args[i + 1:i + 3], args[:i] + args[i + 3:]
    wrenches = [] if "--wrench" in args else None
    args = [a for a in args if a != "--wrench"]
    domain, urdf, out = int(args[0]), args[1], args[2]
    model = pin.buildModelFromUrdf(urdf)
    data = model.createData()
    frame = args[3] if len(args) > 3 else model.frames[len(model.frames) - 1].name
    if not model.existFrame(frame):
        print(f"judge_peer: no frame '{frame}' in {urdf}", file=sys.stderr)
        return 2
    tip = model.getFrameId(frame)
    names = [model.names[i] for i in range(1, model.njoints)]
    lower, upper, v_max = model.lowerPositionLimit, model.upperPositionLimit, model.velocityLimit
    closed = threading.Event()
    threading.Thread(target=lambda: (sys.stdin.read(), closed.set()), daemon=True).start()
    samples = fastdds_samples(domain, *fastdds, closed) if fastdds else cyclone_samples(domain, closed, wrenches)
    if not samples:
        print("judge_peer: no /joint_states in 30 s", file=sys.stderr)
        return 1
    rows = []
    for m in samples:
        by_name = dict(zip(m.name, m.position))
        if not all(n in by_name for n in names):
            continue  # not this arm's state
        q = np.array([by_name[n] for n in names])
        speeds = dict(zip(m.name, m.velocity)) if len(m.velocity) == len(m.name) else {}
        qd = np.array([speeds.get(n, np.nan) for n in names])
        pin.framesForwardKinematics(model, data, q)
        stamp = m.stamp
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
    if wrenches is not None:
        wrench_out = out[:-4] + "-wrench.csv" if out.endswith(".csv") else out + "-wrench.csv"
        wrenches.sort()
        with open(wrench_out, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["stamp", "fx", "fy", "fz", "tx", "ty", "tz"])
            w.writerows([[repr(float(v)) for v in r] for r in wrenches])
        print(f"judge_peer: {len(wrenches)} wrenches written to {wrench_out}", file=sys.stderr, flush=True)
        if not wrenches:
            return 1
    return 0 if rows else 1


if __name__ == "__main__":
    sys.exit(main())
