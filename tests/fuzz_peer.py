#!/usr/bin/env python3
"""Fuzz test of the suite's inputs from an independent DDS implementation (Eclipse Cyclone DDS).

Starts the suite (planar 3R, simulated plant), then sends FUZZ_MESSAGES (default 12 000) random
and adversarial messages at about FUZZ_RATE (default 4000) per second on /goal, /goal_pose,
/goal_joints, /joint_states and /cmd_vel, among them undecodable bytes under the Goal type name.
Goals are identified by a unique header stamp. Checks: no process dies; every goal message that
decodes gets exactly one final answer on /goal_status, every bad one "rejected" with a reason and
every well-formed one not rejected; the servo's /joint_states stay inside the URDF limits and
keep coming; after the flood a well-formed goal is reached. Before the flood, with the arm at
rest, AT_REST_MESSAGES of only what must move nothing (malformed states, non-finite twists,
undecodable bytes, bad goals, states 6 mrad past a limit): the servo's q and the controller's q*
on /joint_command unchanged (1e-9), every bad goal rejected. The flood starts once a probe goal
is reached (the generator rejects goals until it has heard the controller); on a failure of that
or of a well-formed goal, the suite log's start and status lines are printed. Prints the counts."""
import math, os, random, re, subprocess, sys, time
from collections import Counter

from cyclonedds.domain import DomainParticipant
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from peer_suite import ROOT, reliable, running_suite  # noqa: E402
from ros_types import Goal, GoalGarbage, GoalStatus, Header, JointReference, JointState, Point, Pose, PoseStamped, Quaternion, Time, Twist, Vector3  # noqa: E402

DOMAIN = int(os.environ.get("FUZZ_DOMAIN", "71"))
TOTAL = int(os.environ.get("FUZZ_MESSAGES", "12000"))
RATE = float(os.environ.get("FUZZ_RATE", "4000"))
AT_REST = int(os.environ.get("AT_REST_MESSAGES", "4000"))
JOINTS = ["joint1", "joint2", "joint3"]
LIMIT = 6.283185307  # robots/planar3r.urdf, every joint
L = (1.0, 1.0, 0.3)
FINAL = (3, 4, 5)  # reached, aborted, rejected

# The reason each defect must produce (a part of the generator's text): the fuzzer's own
# labels mapped to the checks the suite makes, so a goal rejected for another reason fails.
REASONS = {
    "nan position": ["position has a non-finite component"],
    "inf position": ["position has a non-finite component"],
    "outside workspace": ["outside the workspace", "not reachable with every joint inside its limits"],
    "zero quaternion": ["orientation quaternion is zero"],
    "non-unit quaternion": ["orientation quaternion is not unit"],
    "nan quaternion": ["orientation has a non-finite component"],
    "frame": ["is not the base link"],
    "negative duration": ["duration must be finite and >= 0"],
    "nan duration": ["duration must be finite and >= 0"],
    "inf duration": ["duration must be finite and >= 0"],
    "too fast": ["too fast for the limits"],
    "unknown kind": ["unknown goal kind"],
    "joints missing joint": ["is missing"],
    "joints unknown joint": ["unknown joint '"],
    "joints duplicate joint": ["appears twice"],
    "joints length mismatch": ["names but"],
    "joints nan position": ["is not finite"],
    "joints inf position": ["is not finite"],
    "joints outside limits": ["is outside its limits"],
    "joints empty": ["is missing"],
    "joints many names": ["unknown joint '"],
    "joints duration": ["duration must be finite and >= 0"],
}

results = []


def check(name, ok, detail):
    results.append(ok)
    print(f"{'PASS' if ok else 'FAIL'} {name}: {detail}", flush=True)


def tip(q):
    a = [q[0], q[0] + q[1], q[0] + q[1] + q[2]]
    return sum(l * math.cos(x) for l, x in zip(L, a)), sum(l * math.sin(x) for l, x in zip(L, a))


class Fuzzer:
    """Builds one message per call; `well_formed` says whether it should be accepted."""

    def __init__(self, seed):
        self.r = random.Random(seed)

    def weird(self):
        return self.r.choice([math.nan, math.inf, -math.inf, 1e308, -1e308, 5e-324, -0.0, 1e9])

    def text(self):
        return self.r.choice(["world", "map", "tool0", "x" * 5000, "base_link/", "ベース", "base link", "//base_link", "joint1"])

    def q_inside(self):
        return [self.r.uniform(-3.0, 3.0) for _ in JOINTS]

    def pose_of(self, q):
        x, y = tip(q)
        return Pose(position=Point(x=x, y=y, z=0.0), orientation=Quaternion(x=0.0, y=0.0, z=0.0, w=1.0))

    def bad_pose(self):
        """A pose with one defect; returns (pose, frame, duration, what)."""
        q = self.q_inside()
        pose, frame, dur = self.pose_of(q), self.r.choice(["base_link", ""]), 0.0
        what = self.r.choice(["nan position", "inf position", "outside workspace", "zero quaternion", "non-unit quaternion",
                              "nan quaternion", "frame", "negative duration", "nan duration", "inf duration", "too fast"])
        p, o = pose.position, pose.orientation
        if what == "nan position":
            p.x = math.nan
        elif what == "inf position":
            p.y = self.r.choice([math.inf, -math.inf])
        elif what == "outside workspace":
            p.x, p.y = self.r.choice([(5.0, 0.0), (1e6, -1e6), (0.0, -2.4), (1e308, 1e308)])
        elif what == "zero quaternion":
            o.w = 0.0
        elif what == "non-unit quaternion":
            o.w = self.r.choice([0.5, 2.0, 0.9, 1e9])
        elif what == "nan quaternion":
            o.z = math.nan
        elif what == "frame":
            frame = self.text()
        elif what == "negative duration":
            dur = -self.r.uniform(1e-9, 100.0)
        elif what == "nan duration":
            dur = math.nan
        elif what == "inf duration":
            dur = self.r.choice([math.inf, -math.inf])
        else:
            # 5 cm or more in 10 µs: far beyond 1 m/s.
            p.x, p.y, dur = 0.3 + self.r.uniform(0.0, 0.5), 0.05 + self.r.uniform(0.0, 0.5), 1e-5
        return pose, frame, dur, what

    def bad_joints(self):
        """(names, positions, what) with one defect."""
        q = self.q_inside()
        names = list(JOINTS)
        what = self.r.choice(["missing joint", "unknown joint", "duplicate joint", "length mismatch", "nan position",
                              "inf position", "outside limits", "empty", "many names"])
        if what == "missing joint":
            i = self.r.randrange(3)
            del names[i]
            del q[i]
        elif what == "unknown joint":
            name = self.text()
            names[self.r.randrange(3)] = name if name not in JOINTS else "joint4"
        elif what == "duplicate joint":
            names[2] = names[0]
        elif what == "length mismatch":
            q = q[: self.r.randrange(3)] if self.r.random() < 0.5 else q + [0.0] * self.r.randrange(1, 50)
        elif what == "nan position":
            q[self.r.randrange(3)] = math.nan
        elif what == "inf position":
            q[self.r.randrange(3)] = math.inf
        elif what == "outside limits":
            q[self.r.randrange(3)] = self.r.choice([LIMIT + 0.01, -LIMIT - 1.0, 1e300])
        elif what == "empty":
            names, q = [], []
        else:
            names = [f"j{k}" for k in range(2000)]
            q = [0.0] * 2000
        return names, q, what

    def message(self, i):
        """(topic key, message, kind) with kind 'good', 'bad' or 'noise' (no answer expected)."""
        stamp = Time(sec=1_000_000 + i, nanosec=i % 1_000_000_000)
        hdr = Header(stamp=stamp, frame_id="base_link")
        roll = self.r.random()
        if roll < 0.06:  # well-formed Cartesian goal, both topics
            pose = self.pose_of(self.q_inside())
            if self.r.random() < 0.5:
                return "goal", Goal(header=hdr, kind=0, pose=pose, joint_names=[], joint_positions=[], duration=0.0), "good"
            return "goal_pose", PoseStamped(header=hdr, pose=pose), "good"
        if roll < 0.10:  # well-formed joint goal, names shuffled
            names, q = list(JOINTS), self.q_inside()
            order = self.r.sample(range(3), 3)
            names, q = [names[k] for k in order], [q[k] for k in order]
            if self.r.random() < 0.5:
                return "goal", Goal(header=hdr, kind=1, pose=Pose(position=Point(x=0.0, y=0.0, z=0.0), orientation=Quaternion(x=0.0, y=0.0, z=0.0, w=1.0)),
                                    joint_names=names, joint_positions=q, duration=0.0), "good"
            return "goal_joints", JointState(header=hdr, name=names, position=q, velocity=[], effort=[]), "good"
        if roll < 0.35:
            pose, frame, dur, what = self.bad_pose()
            hdr.frame_id = frame
            if self.r.random() < 0.6:
                # 0 POSE, 1 JOINTS, 2 POSE_JOINT_SPACE: the rest is no kind.
                kind = 0 if self.r.random() < 0.9 else self.r.randrange(3, 256)
                # The generator checks the duration first, then the kind.
                if kind != 0 and what not in ("negative duration", "nan duration", "inf duration"):
                    what = "unknown kind"
                return "goal", Goal(header=hdr, kind=kind, pose=pose, joint_names=[], joint_positions=[], duration=dur), "bad:" + what
            if what in ("negative duration", "nan duration", "inf duration", "too fast"):
                what = "frame"
                hdr.frame_id = self.text()
            return "goal_pose", PoseStamped(header=hdr, pose=pose), "bad:" + what
        if roll < 0.55:
            names, q, what = self.bad_joints()
            if self.r.random() < 0.5:
                dur = self.r.choice([0.0, 0.0, -1.0, math.nan]) if what != "empty" else 0.0
                if dur != 0.0:
                    what = "duration"  # checked before the joints
                return "goal", Goal(header=hdr, kind=1, pose=Pose(position=Point(x=0.0, y=0.0, z=0.0), orientation=Quaternion(x=0.0, y=0.0, z=0.0, w=1.0)),
                                    joint_names=names, joint_positions=q, duration=dur), "bad:joints " + what
            return "goal_joints", JointState(header=hdr, name=names, position=q, velocity=[], effort=[]), "bad:joints " + what
        if roll < 0.80:
            # Malformed measurements on /joint_states, marked so the arm's own can be told apart.
            names, q, what = self.bad_joints()
            return "joint_states", JointState(header=Header(stamp=stamp, frame_id="fuzz"), name=names, position=q,
                                              velocity=[self.weird()] * len(q), effort=[]), "noise:state " + what
        if roll < 0.90:
            v = [self.r.uniform(-1, 1) for _ in range(6)]
            v[self.r.randrange(6)] = self.r.choice([math.nan, math.inf, -math.inf])
            return "cmd_vel", Twist(linear=Vector3(x=v[0], y=v[1], z=v[2]), angular=Vector3(x=v[3], y=v[4], z=v[5])), "noise:twist non-finite"
        return "garbage", GoalGarbage(junk=[self.r.randrange(256) for _ in range(self.r.randrange(0, 300))]), "noise:undecodable"


def show_log(log_path):
    """The suite log's start and status lines: what a failure here needs first."""
    lines = [ln for ln in open(log_path, errors="replace") if "status" in ln or "first joint_states" in ln or "started" in ln]
    print("suite log, its start and status lines:\n  " + "  ".join(lines[:40]), flush=True)


def at_rest(writers, status, arm, commands):
    """Noise and bad goals only, the arm at rest: nothing may move, every bad goal is rejected."""
    fz = Fuzzer(seed=int(os.environ.get("FUZZ_SEED", "5")) + 1000)
    time.sleep(0.5)
    q0 = [m for m in arm.take(N=100_000) if m.header.frame_id != "fuzz"]
    c0 = commands.take(N=100_000)
    if not q0 or not c0:
        check("at rest: the servo's joint_states and the controller's joint_command heard", False, f"{len(q0)} states, {len(c0)} commands")
        return
    q_ref, c_ref = list(q0[-1].position), list(c0[-1].position)
    sent, bad = Counter(), {}
    seen = {"q": [0, 0.0], "c": [0, 0.0]}  # samples and the largest change, servo's q and q*

    def watch():
        for key, reader, ref in (("q", arm, q_ref), ("c", commands, c_ref)):
            for m in reader.take(N=100_000):
                if getattr(m.header, "frame_id", "") != "fuzz":
                    seen[key][0] += 1
                    seen[key][1] = max(seen[key][1], max(abs(a - b) for a, b in zip(m.position, ref)))
    t0, i = time.time(), 0
    while i < AT_REST:
        key, msg, kind = fz.message(2_000_000 + i)
        if kind == "good":
            continue  # at rest: nothing that should move
        if kind.startswith("noise:state") and fz.r.random() < 0.2:
            # A well-formed state 6 mrad past a limit: past the plausibility margin (5 mrad).
            q = list(q_ref)
            q[fz.r.randrange(3)] = fz.r.choice([1, -1]) * (LIMIT + 0.006)
            msg = JointState(header=Header(stamp=msg.header.stamp, frame_id="fuzz"), name=JOINTS, position=q, velocity=[], effort=[])
            kind = "noise:state 6 mrad past a limit"
        writers[key].write(msg)
        sent[kind.split(" ")[0] if kind.startswith("bad") else kind] += 1
        if kind.startswith("bad"):
            bad[(msg.header.stamp.sec, msg.header.stamp.nanosec)] = kind
        i += 1
        if i % 200 == 0:
            watch()
        lag = t0 + i / RATE - time.time()
        if lag > 0:
            time.sleep(lag)
    answers, end = {}, time.time() + 10
    while time.time() < end and not all(k in answers for k in bad):
        for st in status.take(N=100_000):
            if st.state in FINAL:
                answers[(st.goal_stamp.sec, st.goal_stamp.nanosec)] = st.state
        time.sleep(0.05)
    watch()
    n_q, q_moved, n_c, c_moved = seen["q"][0], seen["q"][1], seen["c"][0], seen["c"][1]
    print(f"at rest: sent {AT_REST} in {time.time() - t0:.1f} s:", ", ".join(f"{k} {n}" for k, n in sorted(sent.items())), flush=True)
    check("at rest: the servo's q unchanged under noise and bad goals", n_q > 500 and q_moved <= 1e-9,
          f"{n_q} joint_states, largest change {q_moved:.1e} rad (bound 1e-9)")
    check("at rest: the controller's q* unchanged", n_c > 50 and c_moved <= 1e-9,
          f"{n_c} joint_command messages, largest change {c_moved:.1e} rad (bound 1e-9)")
    rejected = sum(1 for k in bad if answers.get(k) == 5)
    check("at rest: every bad goal rejected", rejected == len(bad), f"{rejected} of {len(bad)}")
    return sent["noise:undecodable"]


def margin():
    """The plausibility margin through the process (issue 32 item 7): the controller alone on a
    robot with limits (robots/planar3r_limited.urdf, +-2.6 rad). joint_states 6 mrad past a limit
    are ignored (no joint_command, the reason logged); 4 mrad past are a measurement (the
    controller starts from them and its q* stays inside the limits)."""
    domain, upper = DOMAIN + 1, 2.6
    log_path = os.path.join(ROOT, "target", "fuzz_peer_margin.log")
    with open(log_path, "w") as log:
        proc = subprocess.Popen([os.path.join(ROOT, "target", "release", "kinematic_controller"), "--ros-args", "--params-file",
                                 "config/scenarios/planar3r_joint_limits.yaml"], cwd=ROOT, env=dict(os.environ, ROS_DOMAIN_ID=str(domain)),
                                stdout=log, stderr=subprocess.STDOUT)
    try:
        dp = DomainParticipant(domain)
        states = DataWriter(dp, Topic(dp, "rt/joint_states", JointState), qos=reliable(100))
        commands = DataReader(dp, Topic(dp, "rt/joint_command", JointReference), qos=reliable(100_000))
        end = time.time() + 15
        while not states.get_matched_subscriptions() and time.time() < end:
            time.sleep(0.05)

        def publish(past, seconds):
            q = [upper + past, 0.5, 0.3]
            end = time.time() + seconds
            while time.time() < end:
                states.write(JointState(header=Header(stamp=Time(sec=0, nanosec=0), frame_id=""), name=JOINTS, position=q, velocity=[], effort=[]))
                time.sleep(0.01)
            return [list(m.position) for m in commands.take(N=100_000)]
        outside = publish(0.006, 1.5)
        inside = publish(0.004, 1.5)
    finally:
        proc.terminate()
        proc.wait(timeout=10)
    text = open(log_path, errors="replace").read()
    check("margin: joint_states 6 mrad past a limit ignored by the controller", not outside and "outside the joint limits by more than 0.005" in text,
          f"{len(outside)} joint_command messages; reason logged: {'outside the joint limits' in text}")
    worst = max((c[0] for c in inside), default=math.nan)
    check("margin: joint_states 4 mrad past a limit taken, q* inside the limits", len(inside) > 10 and worst <= upper,
          f"{len(inside)} joint_command messages, largest q*1 {worst:.6f} (limit {upper})")


def main():
    margin()
    with running_suite(DOMAIN, "fuzz_peer_suite.log") as (suite, log_path):
        undecodable = run(suite, log_path)
    if undecodable is not None:
        # The generator (the only reader of /goal) logs its exact tally when it stops.
        text = open(log_path, errors="replace").read()
        tally = re.findall(r"\[trajectory_generator\]: dropped (\d+) malformed messages in all", text)
        check("every undecodable goal counted by the generator", tally == [str(undecodable)],
              f"sent {undecodable}, its final tally {tally[0] if tally else 'not logged'}")
    failed = results.count(False)
    print(f"fuzz_peer: {len(results) - failed} passed, {failed} failed")
    return 1 if failed or not results else 0


def run(suite, log_path):
    dp = DomainParticipant(DOMAIN)
    qos = reliable(200_000)
    topics = {
        "goal": Topic(dp, "rt/goal", Goal),
        "garbage": None,
        "goal_pose": Topic(dp, "rt/goal_pose", PoseStamped),
        "goal_joints": Topic(dp, "rt/goal_joints", JointState),
        "joint_states": Topic(dp, "rt/joint_states", JointState),
        "cmd_vel": Topic(dp, "rt/cmd_vel", Twist),
    }
    writers = {k: DataWriter(dp, t, qos=qos) for k, t in topics.items() if t is not None}
    # A second participant carries the undecodable type under the Goal type name (one
    # participant cannot hold two types for one topic name).
    dp2 = DomainParticipant(DOMAIN)
    writers["garbage"] = DataWriter(dp2, Topic(dp2, "rt/goal", GoalGarbage), qos=qos)
    status = DataReader(dp, Topic(dp, "rt/goal_status", GoalStatus), qos=qos)
    arm = DataReader(dp, topics["joint_states"], qos=qos)

    end = time.time() + 15
    while not arm.take(N=100) and time.time() < end:
        time.sleep(0.05)
    end = time.time() + 10
    while time.time() < end and not all(w.get_matched_subscriptions() for k, w in writers.items() if k not in ("cmd_vel",)):
        time.sleep(0.05)
    # Ready means a well-formed goal is reached, not rejected for a node still missing (the
    # generator rejects goals while it has not heard the controller): the flood starts then.
    # A probe goal to the arm's start (no motion), again 0.5 s after each rejection, for 30 s.
    t_ready, probe_answer, k = time.time(), None, 0
    while time.time() < t_ready + 30:
        stamp = Time(sec=1_999_000 + k, nanosec=0)
        k += 1
        writers["goal_joints"].write(JointState(header=Header(stamp=stamp, frame_id="base_link"), name=JOINTS,
                                                position=[0.3490658504, 0.5235987756, 0.3490658504], velocity=[], effort=[]))
        probe_answer, end = None, time.time() + 5
        while probe_answer is None and time.time() < end:
            probe_answer = next((s for s in status.take(N=1000) if (s.goal_stamp.sec, s.goal_stamp.nanosec) == (stamp.sec, 0) and s.state in FINAL), None)
            time.sleep(0.01)
        if probe_answer is not None and probe_answer.state == 3:
            break
        time.sleep(0.5)
    waited = time.time() - t_ready
    ready = probe_answer is not None and probe_answer.state == 3
    check("the suite answers a well-formed goal before the flood", ready,
          f"after {waited:.2f} s ({k} probe goals)" if ready else f"not within {waited:.0f} s: last answer "
          + ("none" if probe_answer is None else f"state {probe_answer.state}, '{probe_answer.reason}'"))
    if not ready:
        show_log(log_path)
        return
    time.sleep(0.2)
    status.take(N=100_000)
    undecodable = at_rest(writers, status, arm, DataReader(dp, Topic(dp, "rt/joint_command", JointReference), qos=qos))
    status.take(N=100_000)

    fz = Fuzzer(seed=int(os.environ.get("FUZZ_SEED", "5")))
    sent, kinds = Counter(), {}
    answers = {}
    arm_samples = []

    def drain():
        for s in status.take(N=100_000):
            if s.state in FINAL:
                answers.setdefault((s.goal_stamp.sec, s.goal_stamp.nanosec), []).append((s.state, s.reason))
        for m in arm.take(N=100_000):
            if m.header.frame_id != "fuzz":
                arm_samples.append((time.time(), list(m.position), m.header.frame_id, list(m.name)))

    t0 = time.time()
    for i in range(TOTAL):
        key, msg, kind = fz.message(i)
        writers[key].write(msg)
        sent[(key, kind.split(":")[0])] += 1
        if hasattr(msg, "header") and key in ("goal", "goal_pose", "goal_joints"):
            kinds[(msg.header.stamp.sec, msg.header.stamp.nanosec)] = (key, kind)
        if i % 200 == 0:
            drain()
        lag = t0 + i / RATE - time.time()
        if lag > 0:
            time.sleep(lag)
    elapsed = time.time() - t0
    print(f"sent {TOTAL} messages in {elapsed:.1f} s ({TOTAL / elapsed:.0f}/s):", flush=True)
    for (key, k), n in sorted(sent.items()):
        print(f"  {key:12s} {k:5s} {n}")

    # Wait for every goal's answer (the last well-formed one may still be moving).
    end = time.time() + 20
    while time.time() < end:
        drain()
        if all(s in answers for s in kinds):
            break
        time.sleep(0.05)
    alive = suite.poll() is None
    check("no process died during the flood", alive, "suite running" if alive else f"suite.sh exited {suite.returncode}; see {log_path}")

    missing = [s for s in kinds if s not in answers]
    twice = [s for s in kinds if len(answers.get(s, [])) > 1]
    bad = [s for s in kinds if kinds[s][1].startswith("bad")]
    good = [s for s in kinds if kinds[s][1] == "good"]
    check("every goal that decodes got an answer", not missing, f"{len(kinds) - len(missing)} of {len(kinds)}" + (f"; first missing {kinds[missing[0]]}" if missing else ""))
    check("exactly one final answer per goal", not twice, f"{len(twice)} goals answered more than once")
    not_rejected = [s for s in bad if s in answers and answers[s][0][0] != 5]
    wrong_reason = [(kinds[s][1][4:], answers[s][0][1]) for s in bad if s in answers and answers[s][0][0] == 5
                    and not any(r in answers[s][0][1] for r in REASONS[kinds[s][1][4:]])]
    check("every bad goal rejected with its defect's reason", not not_rejected and not wrong_reason,
          f"{len(bad)} bad goals; not rejected: {[kinds[s] for s in not_rejected[:5]]}, with another reason: {len(wrong_reason)}"
          + (f", e.g. {wrong_reason[0]}" if wrong_reason else ""))
    states = Counter(answers[s][0][0] for s in good if s in answers)
    rejected_good = [(kinds[s], answers[s][0][1]) for s in good if s in answers and answers[s][0][0] == 5]
    check("no well-formed goal rejected", not rejected_good,
          f"{len(good)} well-formed: reached {states[3]}, aborted {states[4]} (preempted by the next), rejected {states[5]}"
          + (f"; e.g. {rejected_good[0]}" if rejected_good else ""))
    if rejected_good:
        show_log(log_path)
    # A well-formed goal may end aborted only because the next goal preempted it.
    aborted_good = [answers[s][0][1] for s in good if s in answers and answers[s][0][0] == 4]
    other = [r for r in aborted_good if not r.startswith("preempted by goal")]
    check("well-formed goals aborted only as preempted", not other,
          f"{len(aborted_good)} aborted, {len(other)} for another reason" + (f", e.g. {other[0]!r}" if other else ""))
    reasons = Counter(kinds[s][1] for s in bad)
    print("bad goals by defect:", ", ".join(f"{k[4:]} {n}" for k, n in sorted(reasons.items())), flush=True)

    # The arm: inside its limits all along, and the servo still publishing.
    drain()
    worst = max((abs(v) for _, q, _, _ in arm_samples for v in q), default=math.nan)
    beyond = [(q, f, n) for _, q, f, n in arm_samples if max(abs(v) for v in q) > LIMIT + 1e-9]
    check("the arm never left its joint limits", arm_samples and not beyond, f"{len(arm_samples)} joint_states samples, largest |q| {worst:.4f} (limit {LIMIT})"
          + (f"; {len(beyond)} beyond, first {beyond[0]}" if beyond else ""))
    time.sleep(1.0)
    drain()
    recent = [t for t, *_ in arm_samples if t > time.time() - 1.0]
    check("joint_states still at about 1 kHz after the flood", len(recent) > 500, f"{len(recent)} samples in the last second")

    # The suite still works: a well-formed goal after the flood is reached.
    stamp = Time(sec=1_999_999, nanosec=1)
    writers["goal_pose"].write(PoseStamped(header=Header(stamp=stamp, frame_id="base_link"),
                                           pose=Pose(position=Point(x=1.2, y=1.0, z=0.0), orientation=Quaternion(x=0.0, y=0.0, z=0.0, w=1.0))))
    end = time.time() + 20
    final = None
    while time.time() < end and final is None:
        drain()
        final = answers.get((stamp.sec, stamp.nanosec))
        time.sleep(0.02)
    check("a goal after the flood is reached", final is not None and final[0][0] == 3, f"{final}")
    text = open(log_path, errors="replace").read()
    dropped = [int(n) for n in re.findall(r"dropped a malformed message \((\d+) so far\)", text)]
    print(f"undecodable messages dropped by the nodes (their last logged count): {max(dropped) if dropped else 0}", flush=True)
    check("every node still running at the end", suite.poll() is None, "suite running" if suite.poll() is None else f"exited {suite.returncode}")
    return (undecodable or 0) + sum(n for (key, _), n in sent.items() if key == "garbage")


if __name__ == "__main__":
    sys.exit(main())
