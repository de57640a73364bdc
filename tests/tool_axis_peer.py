"""The VP6242 with an axisymmetric tool (task tool_axis, config/scenarios/vp6242_tool_axis.yaml)
and with a position-only task (config/scenarios/vp6242_position.yaml)
judged from outside: goals drawn here (seeded) as the pose of a random configuration turned by a
random roll about its own tool axis, sent as PoseStamped from Cyclone DDS, and the arm judged
from /joint_states with Pinocchio's forward kinematics of robots/vp6242.urdf (none of the
suite's code): the position within 2 mm and the tool axis within 0.01 rad of the goal's after
each goal, no joint past its URDF limit, and the joint-limit criterion's run (seed 001 eq. 2.61)
compared with minimum norm (criterion.joint_limits 0) on the same goals."""
import math, os, sys, time

import numpy as np
import pinocchio as pin
from cyclonedds.domain import DomainParticipant
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from peer_suite import ROOT, reliable, running_suite  # noqa: E402
from ros_types import GoalStatus, Header, JointState, Point, Pose, PoseStamped, Quaternion, Time  # noqa: E402

DOMAIN = int(os.environ.get("TOOL_AXIS_DOMAIN", "143"))
CONFIG = "config/scenarios/vp6242_tool_axis.yaml"
POSITION_CONFIG = "config/scenarios/vp6242_position.yaml"
GOALS = 6
# Measured 0.017-0.035 mm and 3e-5-4e-5 rad (docs/testing.md); the bounds are
# about 6 and 12 times that, well inside the 2 mm and 0.01 rad (37 item 2).
POSITION_BOUND, AXIS_BOUND = 0.2e-3, 5e-4
results = []


def check(name, ok, detail=""):
    results.append(bool(ok))
    print(f"{'PASS' if ok else 'FAIL'} {name}{': ' + str(detail) if detail != '' else ''}", flush=True)


MODEL = pin.buildModelFromUrdf(os.path.join(ROOT, "robots", "vp6242.urdf"))
DATA = MODEL.createData()
TIP = MODEL.getFrameId("tool0")


def tool_pose(q):
    pin.framesForwardKinematics(MODEL, DATA, np.asarray(q))
    m = DATA.oMf[TIP]
    return m.translation.copy(), m.rotation.copy()


def w_tool_axis(q):
    """Yoshikawa w of the 5-row task: the linear rows and the angular rows about the tool's x and y."""
    j = pin.computeFrameJacobian(MODEL, DATA, np.asarray(q), TIP, pin.LOCAL_WORLD_ALIGNED)
    _, r = tool_pose(q)
    jt = np.vstack([j[:3], r[:, :2].T @ j[3:]])
    return math.sqrt(max(np.linalg.det(jt @ jt.T), 0.0))


def w_position(q):
    """Yoshikawa w of the 3 linear rows (the position-only task)."""
    j = pin.computeFrameJacobian(MODEL, DATA, np.asarray(q), TIP, pin.LOCAL_WORLD_ALIGNED)[:3]
    return math.sqrt(max(np.linalg.det(j @ j.T), 0.0))


def limit_distance(q):
    """Seed 001 eq. 2.61, H(q) = −1/(2n) Σ ((q_i − q̄_i)/(q_iM − q_im))², 0 at the middle of every range."""
    lo, hi = MODEL.lowerPositionLimit, MODEL.upperPositionLimit
    return float(-np.sum(((np.asarray(q) - 0.5 * (lo + hi)) / (hi - lo)) ** 2) / (2 * len(lo)))


def goals():
    """(position, quaternion xyzw) of random configurations near the start, each turned by a
    random roll about its own tool z axis; seeded, so both runs get the same goals."""
    rng = np.random.default_rng(37)
    q0 = np.array([0.0, 0.3, 1.6, 0.0, 0.9, 2.0])  # the scenario's start
    lo, hi = MODEL.lowerPositionLimit + 0.2, MODEL.upperPositionLimit - 0.2
    out = []
    for _ in range(GOALS):
        q = np.clip(q0 + rng.uniform(-0.4, 0.4, 6), lo, hi)
        p, r = tool_pose(q)
        r = r @ pin.rpy.rpyToMatrix(0.0, 0.0, rng.uniform(-math.pi, math.pi))
        out.append((p, pin.Quaternion(r).coeffs()))
    return out


def run(label, config):
    """Sends every goal; returns [(reached, position error, axis error, w at the end)], the
    smallest w along the way and the largest distance past a joint limit."""
    with running_suite(DOMAIN, f"tool_axis_peer_{label}.log", config=config):
        dp = DomainParticipant(DOMAIN)
        rel = reliable(2000, max_blocking_ns=100_000_000)
        js = DataReader(dp, Topic(dp, "rt/joint_states", JointState), qos=rel)
        status = DataReader(dp, Topic(dp, "rt/goal_status", GoalStatus), qos=rel)
        writer = DataWriter(dp, Topic(dp, "rt/goal_pose", PoseStamped), qos=rel)
        end = time.time() + 20
        while not writer.get_matched_subscriptions() and time.time() < end:
            time.sleep(0.05)
        time.sleep(1.0)
        outcome, w_min, past = [], math.inf, 0.0
        for p, quat in goals():
            now = time.time()
            stamp = Time(sec=int(now), nanosec=int((now % 1) * 1e9))
            writer.write(PoseStamped(header=Header(stamp=stamp, frame_id="base_link"),
                                     pose=Pose(position=Point(x=p[0], y=p[1], z=p[2]),
                                               orientation=Quaternion(x=quat[0], y=quat[1], z=quat[2], w=quat[3]))))
            answer, end = None, time.time() + 20
            while answer is None and time.time() < end:
                for s in status.take(N=1000):
                    if (s.goal_stamp.sec, s.goal_stamp.nanosec) == (stamp.sec, stamp.nanosec) and s.state in (3, 4, 5):
                        answer = s
                for m in js.take(N=2000):
                    q = np.array(m.position)
                    past = max(past, float(np.max(q - MODEL.upperPositionLimit)), float(np.max(MODEL.lowerPositionLimit - q)))
                    w_min = min(w_min, w_tool_axis(q))
                time.sleep(0.01)
            time.sleep(0.3)
            last = js.take(N=2000)
            q = np.array(last[-1].position) if last else None
            if q is None:
                outcome.append((False, math.inf, math.inf, 0.0, "no joint_states"))
                continue
            pos, rot = tool_pose(q)
            goal_z = pin.Quaternion(quat[3], quat[0], quat[1], quat[2]).toRotationMatrix()[:, 2]
            axis = math.acos(max(-1.0, min(1.0, float(rot[:, 2] @ goal_z))))
            reason = "no answer" if answer is None else f"state {answer.state} {answer.reason}"
            outcome.append((answer is not None and answer.state == 3, float(np.linalg.norm(pos - p)), axis, limit_distance(q), reason,
                            w_tool_axis(q), w_position(q)))
        return outcome, w_min, past


def minimum_norm(config, criterion):
    """A copy of scenario `config` (in target/) with the null-space `criterion` line's gain 0."""
    with open(os.path.join(ROOT, config)) as f:
        text = f.read()
    assert criterion in text, f"{config}: the criterion gain moved ({criterion})"
    out = os.path.join("target", os.path.basename(config).replace(".yaml", "_minnorm.yaml"))
    with open(os.path.join(ROOT, out), "w") as f:
        f.write(text.replace(criterion, criterion.split(":")[0] + ": 0.0"))
    return out


def main():
    minnorm = minimum_norm(CONFIG, "joint_limits: 1000.0")
    # The position-only task (config/scenarios/vp6242_position.yaml: 3 rows, 3 joints of
    # freedom) with the manipulability gradient and without: there the null space can raise w.
    position_minnorm = minimum_norm(POSITION_CONFIG, "manipulability: 200.0")
    runs = {}
    for label, config in [("criterion", CONFIG), ("minnorm", minnorm), ("position_gradient", POSITION_CONFIG),
                          ("position_minnorm", position_minnorm)]:
        outcome, w_min, past = run(label, config)
        runs[label] = outcome
        reached = sum(o[0] for o in outcome)
        ep, ea = max(o[1] for o in outcome), max(o[2] for o in outcome)
        print(f"{label}: {reached} of {len(outcome)} reached, position within {ep * 1e3:.3f} mm, axis within {ea:.5f} rad, "
              f"H at the goals {[round(o[3], 4) for o in outcome]}, w at the goals {[round(o[5], 5) for o in outcome]} "
              f"(position rows {[round(o[6], 4) for o in outcome]}), smallest w on the way {w_min:.5f}, "
              f"past a limit {past:.2e} rad")
        check(f"{label}: every goal reached", reached == len(outcome), [o[4] for o in outcome if not o[0]])
        if label.startswith("position"):
            check(f"{label}: position within {POSITION_BOUND * 1e3} mm (Pinocchio)", ep < POSITION_BOUND, f"{ep * 1e3:.3f} mm")
        else:
            check(f"{label}: position within {POSITION_BOUND * 1e3} mm and axis within {AXIS_BOUND} rad (Pinocchio)",
                  ep < POSITION_BOUND and ea < AXIS_BOUND, f"{ep * 1e3:.3f} mm, {ea:.5f} rad")
        check(f"{label}: no joint past its URDF limit", past <= 0.0, f"{past:.2e} rad")
    g, m = [o[3] for o in runs["criterion"]], [o[3] for o in runs["minnorm"]]
    better = sum(a > b for a, b in zip(g, m))
    ratio = float(np.mean(g) / np.mean(m))
    print(f"the joint-limit distance H at the goals against minimum norm: mean {np.mean(g):.5f} vs {np.mean(m):.5f} "
          f"(the criterion's H is x{ratio:.2f} of minimum norm's; 0 is the middle of every range), closer to 0 at {better} of {len(g)}")
    check("the joint-limit criterion ends nearer the middle of the ranges than minimum norm, on average", ratio < 1.0, f"x{ratio:.3f}")
    g, m = [o[6] for o in runs["position_gradient"]], [o[6] for o in runs["position_minnorm"]]
    ratio = float(np.mean(g) / np.mean(m))
    print(f"position task: w at the goals with the manipulability gradient {np.mean(g):.5f} against {np.mean(m):.5f} with minimum norm "
          f"(x{ratio:.2f}), higher at {sum(a > b for a, b in zip(g, m))} of {len(g)}")
    # Measured x1.039, higher at 6 of 6 (gain 200; x1.003 with gain 5): the position rows' w
    # depends mostly on joints 2 and 3, which the null space hardly moves.
    check("the manipulability gradient ends with a w at least 1 % higher than minimum norm's on average (position task)",
          ratio > 1.01, f"x{ratio:.3f}")
    failed = results.count(False)
    print(f"tool_axis_peer: {len(results) - failed} passed, {failed} failed")
    return 1 if failed or not results else 0


if __name__ == "__main__":
    sys.exit(main())
