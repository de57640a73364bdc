#!/usr/bin/env python3
"""Jazzy peer test: real rclpy of ROS 2 Jazzy on Fast DDS (rmw_fastrtps_cpp, the Jazzy default
middleware; the ros-jazzy-* wheels of tests/requirements.txt, no ROS install) beside the running
suite, as a Jazzy user's tools would be: the graph, the topics with their Jazzy types and QoS,
the latched URDF, the parameter services, /rosout, goals, jogging and a push on the tool from
rclpy with the wrist sensor's /wrench, every motion judged from the measured /joint_states with this file's own kinematics."""
import math, os, re, sys, tempfile, threading, time

import numpy as np
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from geometry_msgs.msg import PoseStamped, Twist, WrenchStamped
from rcl_interfaces.msg import Log, Parameter, ParameterEvent, ParameterType, ParameterValue
from rcl_interfaces.srv import DescribeParameters, GetParameters, ListParameters, SetParameters, SetParametersAtomically
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, String
from visualization_msgs.msg import Marker

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from peer_suite import ROOT, running_suite, tip, w_planar_position  # noqa: E402

DOMAIN = int(os.environ.get("RCLPY_PEER_DOMAIN", "91"))  # no other test uses 91
NODES = ["joint_servo", "kinematic_controller", "trajectory_generator", "manipulability_monitor"]
Q0 = [math.radians(20), math.radians(30), math.radians(20)]  # config/planar3r.yaml
with open(os.path.join(ROOT, "robots", "planar3r.urdf")) as _f:
    _limits = re.findall(r'<limit lower="([^"]+)" upper="([^"]+)" velocity="([^"]+)"', _f.read())
VMAX = min(float(v) for _, _, v in _limits)  # the URDF's velocity limit (rad/s)
QMAX = min(float(u) for _, u, _ in _limits)  # and position limit (rad), symmetric here

results = []


def check(name, ok, detail):
    results.append(bool(ok))
    print(f"{'PASS' if ok else 'FAIL'} {name}: {detail}", flush=True)


class Probe(Node):
    """Records what a Jazzy user's tools would see."""

    def __init__(self):
        super().__init__("rclpy_probe")
        self.lock = threading.Lock()
        self.states, self.best_effort, self.w, self.markers, self.rosout, self.description = [], 0, [], [], [], None
        self.incompatible = []
        events = SubscriptionEventCallbacks(incompatible_qos=lambda e: self.incompatible.append(("sub", e.last_policy_kind)))
        pevents = PublisherEventCallbacks(incompatible_qos=lambda e: self.incompatible.append(("pub", e.last_policy_kind)))
        self.create_subscription(JointState, "/joint_states", self.on_state, 1000, event_callbacks=events)
        self.create_subscription(JointState, "/joint_states", self.on_best_effort, qos_profile_sensor_data, event_callbacks=events)
        self.create_subscription(Float64, "/manipulability", lambda m: self.w.append(m.data), 100, event_callbacks=events)
        self.create_subscription(Marker, "/manipulability/ellipsoid", lambda m: self.markers.append(m), 10, event_callbacks=events)
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.create_subscription(String, "/robot_description", self.on_description, latched, event_callbacks=events)
        self.create_subscription(Log, "/rosout", lambda m: self.rosout.append(m), 1000, event_callbacks=events)
        self.param_events = []
        self.create_subscription(ParameterEvent, "/parameter_events", lambda m: self.param_events.append(m), 100)
        self.goal_pose = self.create_publisher(PoseStamped, "/goal_pose", 10, event_callbacks=pevents)
        self.goal_joints = self.create_publisher(JointState, "/goal_joints", 10, event_callbacks=pevents)
        self.cmd_vel = self.create_publisher(Twist, "/cmd_vel", 10, event_callbacks=pevents)
        self.push = self.create_publisher(WrenchStamped, "/external_wrench", 10, event_callbacks=pevents)
        self.wrenches = []
        self.create_subscription(WrenchStamped, "/wrench", lambda m: self.wrenches.append((time.monotonic(), m)), 1000,
                                 event_callbacks=events)

    def on_state(self, m):
        with self.lock:
            self.states.append((time.monotonic(), list(m.name), list(m.position), list(m.velocity)))

    def on_best_effort(self, _m):
        self.best_effort += 1

    def on_description(self, m):
        self.description = m.data

    def q(self):
        with self.lock:
            return np.array(self.states[-1][2]) if self.states else None

    def wait_still(self, timeout, moving_from=None):
        """Waits until the measured joints are at rest (|q̇| < 1e-3 for 0.2 s); returns q. With
        `moving_from`, first until they have left that configuration (a goal that was sent must
        have started: on a loaded machine the samples can lag the goal)."""
        end, still_since = time.monotonic() + timeout, None
        while moving_from is not None and time.monotonic() < end:
            q = self.q()
            if q is not None and np.abs(q - moving_from).max() > 1e-3:
                break
            time.sleep(0.01)
        while time.monotonic() < end:
            with self.lock:
                last = self.states[-1] if self.states else None
            if last and max(abs(v) for v in last[3]) < 1e-3:
                still_since = still_since or time.monotonic()
                if time.monotonic() - still_since > 0.2:
                    return np.array(last[2])
            else:
                still_since = None
            time.sleep(0.01)
        return self.q()


def probe_q_at(states, t):
    """The measured joints of the sample nearest to time t."""
    return min(states, key=lambda s: abs(s[0] - t))[2]


def call(node, srv_type, name, request, timeout=5.0):
    client = node.create_client(srv_type, name)
    if not client.wait_for_service(timeout_sec=timeout):
        return None
    future = client.call_async(request)
    end = time.monotonic() + timeout
    while not future.done() and time.monotonic() < end:
        time.sleep(0.01)
    return future.result() if future.done() else None


def capture_native_output():
    """Points this process's file descriptors 1 and 2 at a temporary file, so that what rcl,
    rclpy and Fast DDS print themselves (warnings on discovery, type or QoS mismatches) can be
    checked; Python's own output goes on to the original stdout. Returns the file."""
    sys.stdout.flush()
    original = os.dup(1)
    captured = tempfile.TemporaryFile(mode="w+b")
    os.dup2(captured.fileno(), 1)
    os.dup2(captured.fileno(), 2)
    sys.stdout = os.fdopen(original, "w", buffering=1)
    sys.stderr = sys.stdout
    return captured


def main():
    os.environ["ROS_DOMAIN_ID"] = str(DOMAIN)  # read by rclpy.init
    native = capture_native_output()
    rclpy.init(args=["--ros-args", "--log-level", "warn"])
    try:
        with running_suite(DOMAIN, "rclpy_peer_suite.log") as (suite, _):
            # rclpy joins the running suite, as a user's tools do. Known defect, not fixed: when
            # rclpy's participant starts within the same second as the suite's, some suite nodes
            # may stay missing from rclpy's graph and send it nothing (2 of 3 simultaneous starts
            # here); RCLPY_PEER_DELAY=0 shows it.
            time.sleep(float(os.environ.get("RCLPY_PEER_DELAY", "3")))
            run(time.monotonic())
    finally:
        rclpy.try_shutdown()
    native.seek(0)
    lines = [l for l in native.read().decode(errors="replace").splitlines() if l.strip()]
    noisy = [l for l in lines if re.search(r"warn|error|incompatib|mismatch", l, re.IGNORECASE)]
    check("rcl, rclpy and Fast DDS printed no warning or error about the suite's endpoints", not noisy,
          f"{len(lines)} lines, none of them a warning" if not noisy else noisy[:5])
    failed = results.count(False)
    print(f"rclpy_peer: {len(results) - failed} passed, {failed} failed")
    return 1 if failed or not results else 0


def run(start):
    probe = Probe()
    # One executor thread: rclpy's multi-threaded executor cannot keep up with 1 kHz here.
    executor = SingleThreadedExecutor()
    executor.add_node(probe)
    spinner = threading.Thread(target=executor.spin, daemon=True)
    spinner.start()

    # The graph: every node of the suite visible, as `ros2 node list` shows it.
    seen, t_all = set(), None
    while time.monotonic() - start < 30:
        seen = {n for n, ns in probe.get_node_names_and_namespaces() if ns == "/"}
        if all(n in seen for n in NODES):
            t_all = time.monotonic() - start
            break
        time.sleep(0.05)
    check("every suite node in the ROS graph within 1 s of rclpy joining",
          t_all is not None and t_all < 1.0, f"after {t_all:.2f} s" if t_all else f"only {sorted(seen)} after 30 s")

    # Topics with the types a Jazzy user's tools look up.
    want = {"/joint_states": "sensor_msgs/msg/JointState", "/manipulability": "std_msgs/msg/Float64",
            "/robot_description": "std_msgs/msg/String", "/manipulability/ellipsoid": "visualization_msgs/msg/Marker",
            "/goal_pose": "geometry_msgs/msg/PoseStamped", "/cmd_vel": "geometry_msgs/msg/Twist",
            "/goal_joints": "sensor_msgs/msg/JointState", "/wrench": "geometry_msgs/msg/WrenchStamped",
            "/external_wrench": "geometry_msgs/msg/WrenchStamped"}
    types = {}
    end = time.monotonic() + 10
    while time.monotonic() < end:
        types = dict(probe.get_topic_names_and_types())
        if all(t in types for t in want):
            break
        time.sleep(0.1)
    wrong = {t: types.get(t) for t, ty in want.items() if ty not in (types.get(t) or [])}
    check("topic types as Jazzy names them (ros2 topic list -t)", not wrong, wrong or f"{len(want)} topics")

    # /joint_states: names, start state, rate, with rclpy's default (reliable) QoS and best effort.
    time.sleep(2.0)
    with probe.lock:
        states = list(probe.states)
    check("joint_states received by a reliable rclpy subscription", len(states) > 100, f"{len(states)} samples")
    if not states:
        return
    check("joint names from the URDF", states[-1][1] == ["joint1", "joint2", "joint3"], states[-1][1])
    q0 = np.array(states[-1][2])
    check("initial configuration of config/planar3r.yaml", np.abs(q0 - Q0).max() < 1e-6, q0.round(6).tolist())
    recent = [s for s in states if s[0] > states[-1][0] - 1.0]
    check("joint_states at 1 kHz (samples in the last second)", 900 <= len(recent) <= 1100, len(recent))
    check("joint_states also reach a best-effort (sensor data QoS) subscription", probe.best_effort > 100, probe.best_effort)
    w = probe.w[-1] if probe.w else None
    check("/manipulability equals w of the (x, y) Jacobian at the measured q", w is not None and abs(w - w_planar_position(q0)) < 1e-9,
          f"{w} vs {w_planar_position(q0):.12f}")
    with open(os.path.join(ROOT, "robots", "planar3r.urdf")) as f:
        urdf = f.read()
    check("latched /robot_description equals robots/planar3r.urdf", probe.description == urdf,
          "none" if probe.description is None else f"{len(probe.description)} characters")
    m = probe.markers[-1] if probe.markers else None
    check("velocity ellipsoid Marker at the tip in base_link", m is not None and m.type == Marker.SPHERE and m.header.frame_id == "base_link"
          and abs(m.pose.position.x - tip(q0)[0]) < 1e-6, "none" if m is None else f"{m.header.frame_id}, x {m.pose.position.x:.6f}")

    # Parameter services, as `ros2 param list / get` use them.
    lst = call(probe, ListParameters, "/kinematic_controller/list_parameters", ListParameters.Request())
    names = list(lst.result.names) if lst else []
    check("list_parameters of /kinematic_controller", {"pose_gain", "regularisation.delta0", "task"} <= set(names),
          f"{len(names)} names" if names else "no answer")
    got = call(probe, GetParameters, "/kinematic_controller/get_parameters", GetParameters.Request(names=["pose_gain", "task"]))
    vals = [(v.type, v.double_value, v.string_value) for v in got.values] if got else []
    check("get_parameters: pose_gain 20.0 and task planar_position from config/planar3r.yaml",
          len(vals) == 2 and vals[0][1] == 20.0 and vals[1][2] == "planar_position", vals or "no answer")

    desc = call(probe, DescribeParameters, "/kinematic_controller/describe_parameters",
                DescribeParameters.Request(names=["pose_gain", "rate_hz"]))
    d = list(desc.descriptors) if desc else []
    check("describe_parameters: each parameter's declared description, range and access",
          len(d) == 2 and d[0].description.startswith("Kp of the closed loop") and d[0].additional_constraints == ">= 0 (1/s)"
          and not d[0].read_only and d[0].type == ParameterType.PARAMETER_DOUBLE and d[1].read_only,
          [(x.name, x.description[:30], x.additional_constraints, x.read_only, x.type) for x in d] or "no answer")

    # /rosout: every node logs there, as rqt_console shows.
    time.sleep(0.5)
    loggers = {l.name for l in probe.rosout}
    check("/rosout records from every suite node", all(n in loggers for n in NODES), sorted(loggers))

    # A pose goal from rclpy, judged from the measured joint states.
    goal = PoseStamped()
    goal.header.frame_id = "base_link"
    goal.header.stamp = probe.get_clock().now().to_msg()
    goal.pose.position.x, goal.pose.position.y = 1.2, 1.0
    goal.pose.orientation.w = 1.0
    n_before = len(probe.states)
    probe.goal_pose.publish(goal)
    q = probe.wait_still(10.0, moving_from=probe.q())
    err = np.linalg.norm(tip(q) - [1.2, 1.0])
    check("PoseStamped goal from rclpy reached (measured tip)", err < 1e-3, f"{err * 1e3:.3f} mm from (1.2, 1.0)")

    # A joint goal on /goal_joints.
    j = JointState()
    j.header.stamp = probe.get_clock().now().to_msg()
    j.name, j.position = ["joint1", "joint2", "joint3"], [0.5, 0.4, 0.2]
    probe.goal_joints.publish(j)
    q = probe.wait_still(10.0, moving_from=probe.q())
    check("JointState goal on /goal_joints reached (measured joints)", np.abs(q - [0.5, 0.4, 0.2]).max() < 1e-3, q.round(5).tolist())

    # A foreign frame: rejected, nothing moves.
    bad = PoseStamped()
    bad.header.frame_id = "world"
    bad.pose.position.x, bad.pose.position.y = 0.9, 0.9
    bad.pose.orientation.w = 1.0
    probe.goal_pose.publish(bad)
    time.sleep(1.0)
    moved = np.abs(probe.q() - q).max()
    # The DC-motor plant still settles by a few µrad after a goal; an accepted goal would move 0.4 rad.
    check("a goal in a foreign frame moves nothing", moved < 1e-4, f"largest change {moved:.2e} rad")
    hit = [l.msg for l in probe.rosout if l.name == "trajectory_generator" and "frame_id 'world'" in l.msg]
    check("its rejection reason on /rosout", bool(hit), hit[0] if hit else "not logged")

    # Jogging with geometry_msgs/Twist on /cmd_vel at 50 Hz for 1 s: the tip moves along +y by
    # the speed times the time the twists were sent plus the controller's jog_timeout (0.1 s),
    # within 20 %: the acceleration ramps take about 2 %, and a gap of more than jog_timeout
    # between two twists from this Python loop on a loaded machine pauses the jog (seen: 12 %).
    p0 = tip(probe.q())
    t0 = time.monotonic()
    while time.monotonic() - t0 < 1.0:
        t = Twist()
        t.linear.y = 0.05
        probe.cmd_vel.publish(t)
        time.sleep(0.02)
    sent = time.monotonic() - t0
    q = probe.wait_still(5.0)
    d = tip(q) - p0
    want = 0.05 * (sent + 0.1)
    check("Twist on /cmd_vel jogs the tip along +y", abs(d[1] - want) < 0.2 * want and abs(d[0]) < 0.05 * want,
          f"moved ({d[0] * 1e3:.2f}, {d[1] * 1e3:.2f}) mm, expected (0, {want * 1e3:.1f}) mm")

    # The wrist sensor and a push on the tool: geometry_msgs/WrenchStamped at 50 Hz for 0.5 s,
    # 5 N along the base +y. The servo's /wrench (tool frame, frame_id the tip link) reads the
    # push, rotated by the tool's angle q1 + q2 + q3 (this file's kinematics); the measured tip
    # yields to it (positive work) and returns when it ends.
    def push_for(seconds, fy, frame):
        t0 = time.monotonic()
        while time.monotonic() - t0 < seconds:
            m = WrenchStamped()
            m.header.frame_id = frame
            m.wrench.force.y = fy
            probe.push.publish(m)
            time.sleep(0.02)

    q_rest = probe.wait_still(5.0)
    p_rest = tip(q_rest)
    with probe.lock:
        n_push = len(probe.states)
    t_push = time.monotonic()
    push_for(0.5, 5.0, "base_link")
    t_end = time.monotonic()
    q_back = probe.wait_still(5.0)
    time.sleep(0.3)
    with probe.lock:
        pushed = probe.states[n_push:]
    during = [(t, m) for t, m in probe.wrenches if t_push + 0.1 < t < t_end - 0.05]
    after = [m for t, m in probe.wrenches if t > t_end + 0.3]

    def base_force(m, q):
        a = float(np.sum(q))
        fx, fy = m.wrench.force.x, m.wrench.force.y
        return np.array([math.cos(a) * fx - math.sin(a) * fy, math.sin(a) * fx + math.cos(a) * fy, m.wrench.force.z])

    errs = [np.abs(base_force(m, np.array(probe_q_at(pushed, t))) - [0, 5, 0]).max() for t, m in during[::10]]
    check("/wrench reads the push in the tool frame (frame_id tool)", during and all(m.header.frame_id == "tool" for _, m in during)
          and max(errs) < 0.05, f"{len(during)} readings, largest error in the base frame {max(errs) if errs else float('nan'):.4f} N")
    work = max(5.0 * (tip(np.array(s[2])) - p_rest)[1] for s in pushed) if pushed else 0.0
    check("the measured tip yields to the push (F·Δp > 0) and returns after it", work > 5.0 * 1e-4 and
          np.linalg.norm(tip(q_back) - p_rest) < 5e-4,
          f"largest F·Δp {work * 1e3:.3f} mJ, back within {np.linalg.norm(tip(q_back) - p_rest) * 1e3:.3f} mm")
    check("/wrench is zero once the push stops", after and all(m.wrench.force.y == 0.0 and m.wrench.force.x == 0.0 for m in after),
          f"{len(after)} readings after")
    q_before = probe.q()
    push_for(0.3, 5.0, "world")
    time.sleep(0.3)
    moved = np.abs(probe.q() - q_before).max()
    hit = [m.msg for m in probe.rosout if "external_wrench in frame 'world'" in m.msg]
    check("a push in a foreign frame is refused with the reason and moves nothing", moved < 1e-5 and bool(hit),
          f"largest change {moved:.2e} rad; {hit[0] if hit else 'not logged'}")

    # Live parameters: set, refused values, read-only ones, and a change of behaviour.
    def set_double(name, value):
        req = SetParameters.Request(parameters=[Parameter(name=name, value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=value))])
        res = call(probe, SetParameters, "/kinematic_controller/set_parameters", req)
        return (res.results[0].successful, res.results[0].reason) if res else (None, "no answer")

    def get_double(name):
        got = call(probe, GetParameters, "/kinematic_controller/get_parameters", GetParameters.Request(names=[name]))
        return got.values[0].double_value if got else None

    ok, reason = set_double("pose_gain", 5.0)
    check("set_parameters pose_gain 5.0 accepted and read back", ok and get_double("pose_gain") == 5.0, f"{ok} '{reason}', now {get_double('pose_gain')}")
    time.sleep(0.3)
    events = [e for e in probe.param_events if e.node == "/kinematic_controller" and any(p.name == "pose_gain" for p in e.changed_parameters)]
    check("the change on /parameter_events", bool(events), f"{len(probe.param_events)} events")
    ok, reason = set_double("pose_gain", -1.0)
    check("a value outside the range refused with the reason, nothing changed", ok is False and "must be >= 0" in reason and get_double("pose_gain") == 5.0,
          f"{ok} '{reason}'")
    ok, reason = set_double("rate_hz", 500.0)
    check("a read-only parameter refused", ok is False and "read-only" in reason, f"{ok} '{reason}'")
    dbl = lambda name, v: Parameter(name=name, value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=v))
    res = call(probe, SetParametersAtomically, "/kinematic_controller/set_parameters_atomically",
               SetParametersAtomically.Request(parameters=[dbl("pose_gain", 6.0), dbl("regularisation.w0", -1.0)]))
    check("set_parameters_atomically with one bad value sets none of them", res is not None and not res.result.successful
          and get_double("pose_gain") == 5.0, (res.result.successful, res.result.reason, get_double("pose_gain")) if res else "no answer")

    # The same Cartesian goal from the same start, without and then with the manipulability
    # gradient in the null space (criterion.manipulability set live): the redundant joint ends
    # elsewhere and w is higher.
    def pose_goal(x, y):
        g = PoseStamped()
        g.header.stamp = probe.get_clock().now().to_msg()
        g.pose.position.x, g.pose.position.y = x, y
        g.pose.orientation.w = 1.0
        start = probe.q()
        probe.goal_pose.publish(g)
        return probe.wait_still(10.0, moving_from=start)

    def from_start(gain):
        j = JointState()
        j.name, j.position = ["joint1", "joint2", "joint3"], [0.5, 0.4, 0.2]
        start = probe.q()
        probe.goal_joints.publish(j)
        probe.wait_still(10.0, moving_from=start if np.abs(start - j.position).max() > 1e-3 else None)
        set_double("criterion.manipulability", gain)
        return pose_goal(0.6, 1.6)

    qa, qb = from_start(0.0), from_start(3.0)
    set_double("criterion.manipulability", 0.0)
    wa, wb = w_planar_position(qa), w_planar_position(qb)
    ea, eb = (np.linalg.norm(tip(q) - [0.6, 1.6]) for q in (qa, qb))
    check("criterion.manipulability set live changes the motion: same tip, other posture, higher w",
          ea < 1e-3 and eb < 1e-3 and np.abs(qa - qb).max() > 0.05 and wb > wa,
          f"w {wa:.4f} -> {wb:.4f}, joints differ by {np.abs(qa - qb).max():.3f} rad, tip errors {ea * 1e3:.2f}, {eb * 1e3:.2f} mm")

    # Everything the arm did, from every measured sample since the first goal.
    with probe.lock:
        motion = probe.states[n_before:]
    vpeak = max(max(abs(v) for v in s[3]) for s in motion)
    qpeak = max(max(abs(x) for x in s[2]) for s in motion)
    check(f"measured joint speeds within the URDF limit ({VMAX} rad/s, 1 %) throughout", vpeak <= VMAX * 1.01, f"peak {vpeak:.3f} rad/s")
    check("no joint past its position limit", qpeak <= QMAX, f"largest |q| {qpeak:.4f}")
    check("no QoS incompatibility reported to rclpy", not probe.incompatible, probe.incompatible or "none")
    executor.shutdown(timeout_sec=2.0)
    spinner.join(timeout=2.0)
    probe.destroy_node()


if __name__ == "__main__":
    sys.exit(main())
