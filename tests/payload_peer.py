#!/usr/bin/env python3
"""The wrist sensor's payload identification and tare driven as a Jazzy user would (issue 35
item 1): real rclpy on Fast DDS calls the controller's std_srvs/Trigger services and reads its
parameters, send_goal moves the Panda between static poses, and the arm is judged from
/joint_states with Pinocchio's kinematics of robots/panda.urdf (none of the suite's code).

config/scenarios/panda_payload.yaml: a 1.2 kg tool at (0.01, -0.02, 0.06) m on a biased, drifting,
noisy sensor, under an admittance of 500 N/m. Checked: three poses identify the payload (mass
and centre of mass against the simulated ones), payload.mass reads back the estimate, a tare
answers, and at a fourth pose the tool stays where the goal put it; with payload.mass set to 0
at run time the same pose sags by about the weight over the stiffness (the compensation is what
holds it)."""
import math, os, re, subprocess, sys, threading, time

import numpy as np
import pinocchio as pin
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import GetParameters, SetParameters
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from peer_suite import ROOT, call, running_suite  # noqa: E402

DOMAIN = int(os.environ.get("PAYLOAD_PEER_DOMAIN", "207"))  # no other test uses 207
CONFIG = "config/scenarios/panda_payload.yaml"
MASS, COM = 1.2, np.array([0.01, -0.02, 0.06])  # the scenario's simulated payload
STIFFNESS = 500.0  # its admittance K* (N/m)
# Static poses: the ready pose, then the wrist turned so gravity crosses the tool frame
# differently; the fourth is the judged one.
POSES = [
    [0.0, -0.785398, 0.0, -2.356194, 0.0, 1.570796, 0.785398],
    [0.0, -0.785398, 0.0, -2.356194, 1.2, 1.9, 0.785398],
    [0.0, -0.785398, 0.0, -2.356194, -1.0, 2.6, -0.3],
    [0.3, -0.5, 0.2, -2.0, 0.6, 1.3, 0.2],
]
# Measured in 5 runs (docs/testing.md): mass within 0.0009 kg, centre of mass within 1.37 mm,
# the tool within 0.040 mm of the goal compensated, 23.6 mm off uncompensated. The bounds are
# two to four times that.
MASS_BOUND, COM_BOUND, HOLD_BOUND, SAG_MIN = 0.004, 3e-3, 0.1e-3, 15e-3
results = []

MODEL = pin.buildModelFromUrdf(os.path.join(ROOT, "robots", "panda.urdf"))
DATA = MODEL.createData()
TIP = MODEL.getFrameId("panda_link8")  # the suite's tip link of the Panda


def check(name, ok, detail=""):
    results.append(bool(ok))
    print(f"{'PASS' if ok else 'FAIL'} {name}{': ' + str(detail) if detail != '' else ''}", flush=True)


def tip(q):
    pin.framesForwardKinematics(MODEL, DATA, np.array(q))
    return DATA.oMf[TIP].translation.copy()


class Peer(Node):
    def __init__(self):
        super().__init__("payload_peer")
        self.lock = threading.Lock()
        self.states = []
        self.create_subscription(JointState, "/joint_states", self.on_state, 100)

    def on_state(self, m):
        with self.lock:
            self.states.append((time.monotonic(), list(m.position)))

    def mean_q_since(self, t0):
        with self.lock:
            qs = [q for t, q in self.states if t >= t0]
        return np.mean(qs, axis=0) if qs else None


def send_joints(q):
    env = dict(os.environ, ROS_DOMAIN_ID=str(DOMAIN))
    args = [os.path.join(ROOT, "target", "release", "send_goal"), "--quiet", "joints", *[f"{v}" for v in q], "--ros-args", "-p", "robot:=panda"]
    return subprocess.run(args, env=env, capture_output=True, text=True, timeout=60)


def trigger(node, name, timeout=15.0):
    """Calls `name` until it succeeds (the controller refuses while too few readings at rest)."""
    end, last = time.monotonic() + timeout, None
    while time.monotonic() < end:
        r = call(node, Trigger, name, Trigger.Request())
        if r is not None and r.success:
            return r
        last = r
        time.sleep(0.3)
    return last


def set_param(node, name, value):
    """Sets a double, or a double array for a list: (set, the refusal's reason)."""
    if isinstance(value, list):
        v = ParameterValue(type=ParameterType.PARAMETER_DOUBLE_ARRAY, double_array_value=value)
    else:
        v = ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=value)
    r = call(node, SetParameters, "/kinematic_controller/set_parameters", SetParameters.Request(parameters=[Parameter(name=name, value=v)]))
    return (r is not None and r.results[0].successful, r.results[0].reason if r else "no answer")


def held_off(node, q_goal, settle=2.0, window=0.5):
    """The tool's distance from where q_goal puts it, over `window` s after `settle` s of rest."""
    time.sleep(settle)
    t0 = time.monotonic()
    time.sleep(window)
    q = node.mean_q_since(t0)
    return float(np.linalg.norm(tip(q) - tip(q_goal)))


def main():
    rclpy.init(domain_id=DOMAIN)
    node = Peer()
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    threading.Thread(target=executor.spin, daemon=True).start()
    with running_suite(DOMAIN, "payload_peer.log", config=CONFIG):
        end = time.monotonic() + 20
        while not node.states and time.monotonic() < end:
            time.sleep(0.1)
        check("joint_states arrive", node.states)
        answers = []
        for k, q in enumerate(POSES[:3]):
            if k > 0:
                run = send_joints(q)
                check(f"joint goal {k} reached", run.returncode == 0, run.stdout.strip()[-200:] + run.stderr.strip()[-300:])
            t = time.monotonic()
            r = trigger(node, "/kinematic_controller/capture_payload_pose")
            answers.append(r.message if r else "no answer")
            print(f"pose {k + 1}: {answers[-1]} ({time.monotonic() - t:.2f} s)", flush=True)
        found = re.search(r"mass ([-0-9.e]+) kg, centre of mass \[([^\]]+)\]", answers[-1])
        check("two poses do not identify the payload", all("not yet identified" in a for a in answers[:2]), answers[:2])
        check("three poses identify it", found, answers[-1])
        if found:
            mass, com = float(found.group(1)), np.array([float(v) for v in found.group(2).split(",")])
            check(f"mass within {MASS_BOUND} kg", abs(mass - MASS) < MASS_BOUND, f"{mass:.4f} kg against {MASS}")
            off = float(np.linalg.norm(com - COM))
            check(f"centre of mass within {COM_BOUND * 1e3} mm", off < COM_BOUND, f"{com} m, {off * 1e3:.2f} mm off")
            got = call(node, GetParameters, "/kinematic_controller/get_parameters", GetParameters.Request(names=["payload.mass"]))
            value = got.values[0].double_value if got else None
            check("payload.mass reads the estimate", value is not None and abs(value - mass) < 1e-4, value)
        r = trigger(node, "/kinematic_controller/tare_sensor")
        check("a tare at rest answers", r is not None and r.success and r.message.startswith("tared"), r.message if r else None)
        run = send_joints(POSES[3])
        check("joint goal 4 reached", run.returncode == 0, run.stderr.strip()[-300:])
        held = held_off(node, POSES[3])
        check(f"compensated, the tool holds within {HOLD_BOUND * 1e3} mm", held < HOLD_BOUND, f"{held * 1e3:.3f} mm")
        refused = set_param(node, "payload.com", [0.01, -0.02])
        check("payload.com with two values is refused with the reason", not refused[0] and "needs 3 finite values" in refused[1], refused)
        check("payload.mass set to 0 at run time", set_param(node, "payload.mass", 0.0)[0])
        sag = held_off(node, POSES[3])
        weight = MASS * 9.81 / STIFFNESS
        check(f"uncompensated, it sags (more than {SAG_MIN * 1e3} mm)", sag > SAG_MIN, f"{sag * 1e3:.2f} mm, weight/K* {weight * 1e3:.1f} mm")
    print(f"payload_peer: {sum(results)} passed, {len(results) - sum(results)} failed", flush=True)
    # Not rclpy.shutdown() under the spinning thread: it aborts the process ("terminate called").
    os._exit(0 if results and all(results) else 1)


if __name__ == "__main__":
    main()
