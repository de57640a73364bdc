#!/usr/bin/env python3
"""Sim time with real rclpy of Jazzy on Fast DDS: the suite started with `use_sim_time:=true`
and a /clock (rosgraph_msgs/msg/Clock) published here at half real speed, as a simulator would.
Judged from the measured /joint_states: the loops wait for the first /clock, their stamps are
/clock's, a 1 s MoveTo goal takes 1 s of clock time and about 2 s of wall time, and a paused
clock holds the arm with no watchdog firing; /rosout keeps the host's time, as rcl's logging does."""
import os, sys, threading, time

import numpy as np
import rclpy
from rclpy.action import ActionClient
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rcl_interfaces.msg import Log, Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import GetParameters, SetParameters
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from action_msgs.msg import GoalStatus as ActionGoalStatus
from manipulator_msgs.action import MoveTo
from manipulator_msgs.msg import NodeStatus

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from peer_suite import call, running_suite  # noqa: E402

DOMAIN = int(os.environ.get("RCLPY_SIM_DOMAIN", "83"))  # no other test uses 83
NODES = ["joint_servo", "kinematic_controller", "trajectory_generator", "manipulability_monitor"]
SIM_START = 1000.0  # the clock starts here (s), far from the host's time
STEP, PERIOD = 0.001, 0.002  # 1 ms of clock every 2 ms of wall time: half real speed

results = []
STARTED = time.time()  # host time at the start of the run


def check(name, ok, detail):
    results.append(bool(ok))
    print(f"{'PASS' if ok else 'FAIL'} {name}: {detail}", flush=True)


class SimClock(threading.Thread):
    """Publishes /clock in steps of STEP every PERIOD of wall time (absolute deadlines), from
    SIM_START; `paused` holds it. A late step moves the schedule on instead of catching up, so
    the clock runs at half real speed or slower, never faster."""

    def __init__(self, node):
        super().__init__(daemon=True)
        self.pub = node.create_publisher(Clock, "/clock", 10)
        # Integer nanoseconds: a float's rounding near a whole second would step the clock back.
        self.ns, self.paused, self.running = int(SIM_START * 1e9), False, True
        self.lock = threading.Lock()

    def now(self):
        with self.lock:
            return self.ns * 1e-9

    def run(self):
        deadline = time.monotonic()
        while self.running:
            deadline = max(deadline + PERIOD, time.monotonic())
            time.sleep(max(0.0, deadline - time.monotonic()))
            if self.paused:
                continue
            with self.lock:
                self.ns += int(STEP * 1e9)
                ns = self.ns
            m = Clock()
            m.clock.sec, m.clock.nanosec = ns // 1_000_000_000, ns % 1_000_000_000
            try:
                self.pub.publish(m)
            except Exception:  # rclpy shut down under us: the test is over
                return


class Probe(Node):
    def __init__(self):
        super().__init__("rclpy_sim_probe")
        self.lock = threading.Lock()
        self.states, self.status = [], []
        self.create_subscription(JointState, "/joint_states", self.on_state, 1000)
        for topic in ("servo_status", "controller_status", "generator_status", "monitor_status"):
            self.create_subscription(NodeStatus, "/" + topic, lambda m, t=topic: self.status.append((t, m)), 100)
        self.move_to = ActionClient(self, MoveTo, "/move_to")
        # /rosout: (host time at arrival, the message's stamp, the logger's name).
        self.logs = []
        self.create_subscription(Log, "/rosout", self.on_log, 1000)

    def on_log(self, m):
        with self.lock:
            self.logs.append((time.time(), m.stamp.sec + m.stamp.nanosec * 1e-9, m.name))

    def on_state(self, m):
        stamp = m.header.stamp.sec + m.header.stamp.nanosec * 1e-9
        with self.lock:
            self.states.append((time.monotonic(), stamp, np.array(m.position), np.array(m.velocity)))

    def since(self, t):
        with self.lock:
            return [s for s in self.states if s[0] >= t]

    def last_q(self, t):
        """The last measured joints that arrived after t (NaN when none did)."""
        after = self.since(t)
        return after[-1][2] if after else np.full(3, np.nan)


def wait_future(future, timeout):
    end = time.monotonic() + timeout
    while not future.done() and time.monotonic() < end:
        time.sleep(0.005)
    return future.result() if future.done() else None


def main():
    os.environ["ROS_DOMAIN_ID"] = str(DOMAIN)
    rclpy.init(args=["--ros-args", "--log-level", "warn"])
    try:
        with running_suite(DOMAIN, "rclpy_sim_time_suite.log", ["-p", "use_sim_time:=true"]) as (_, log_path):
            # rclpy joins the running suite, as in tests/rclpy_peer.py: started within the same
            # second as the suite, Fast DDS may never learn some of its nodes (the known defect
            # of docs/testing.md: a node can be missing from rclpy's graph for tens of seconds).
            time.sleep(float(os.environ.get("RCLPY_PEER_DELAY", "3")))
            run(log_path)
    finally:
        rclpy.try_shutdown()
    failed = results.count(False)
    print(f"rclpy_sim_time: {len(results) - failed} passed, {failed} failed")
    return 1 if failed or not results else 0


def run(log_path):
    probe = Probe()
    clock = SimClock(probe)
    executor = SingleThreadedExecutor()
    executor.add_node(probe)
    threading.Thread(target=executor.spin, daemon=True).start()

    # Before any /clock: the nodes are up and answer parameters, but their loops wait.
    start, seen = time.monotonic(), set()
    while time.monotonic() - start < 20 and not all(n in seen for n in NODES):
        seen = {n for n, ns in probe.get_node_names_and_namespaces() if ns == "/"}
        time.sleep(0.05)
    time.sleep(3.0)
    got = call(probe, GetParameters, "/joint_servo/get_parameters", GetParameters.Request(names=["use_sim_time"]))
    with open(log_path) as f:
        waiting = sum("no /clock received yet" in line for line in f)
    check("before the first /clock: every node in the graph, use_sim_time true, no joint_states, each node says it waits",
          all(n in seen for n in NODES) and got is not None and got.values[0].bool_value and not probe.states and waiting == 4,
          f"nodes {sorted(seen)}, use_sim_time {got.values[0].bool_value if got else None}, "
          f"{len(probe.states)} joint_states, {waiting} 'no /clock received yet' lines")

    # The suite's /clock readers have the Jazzy type (ros2-client's was builtin_interfaces/Time).
    # (ros2-client creates the reader on the participant, outside its node's graph entry, so
    # rclpy names it _NODE_NAME_UNKNOWN_: the readers are counted, one per node.)
    infos = probe.get_subscriptions_info_by_topic("/clock")
    types = sorted({i.topic_type for i in infos})
    check("the suite's four nodes read /clock, as rosgraph_msgs/msg/Clock (the only type on /clock)",
          types == ["rosgraph_msgs/msg/Clock"] and len(infos) == len(NODES), f"types {types}, {len(infos)} readers")

    clock.start()
    time.sleep(2.0)
    with probe.lock:
        recent = [s for s in probe.states if s[0] >= time.monotonic() - 1.0]
    stamps = np.array([s[1] for s in recent] or [0.0])
    steps = np.diff(stamps) if len(stamps) > 1 else np.array([0.0])
    now = clock.now()
    # At 1 ms of clock every 2 ms the 1 kHz servo publishes about 500 a wall second, each stamped
    # with the clock time of its cycle, 1 ms apart.
    check("joint_states follow /clock: stamped in clock time, 1 ms of clock apart, about 500 per wall second",
          len(recent) > 250 and SIM_START < stamps.min() and stamps.max() <= now + 1e-9 and abs(np.median(steps) - 1e-3) < 1e-6,
          f"{len(recent)} in the last wall second, stamps {stamps.min():.3f}..{stamps.max():.3f} s (clock {now:.3f} s), "
          f"median step {np.median(steps) * 1e3:.3f} ms")

    found = probe.move_to.wait_for_server(timeout_sec=5.0)
    target = [0.3, 0.7, 0.2]

    def send(q, duration):
        g = MoveTo.Goal(kind=MoveTo.Goal.JOINTS, joint_names=["joint1", "joint2", "joint3"], joint_positions=q,
                        duration=duration)
        handle = wait_future(probe.move_to.send_goal_async(g), 5.0)
        return handle, (handle.get_result_async() if handle is not None else None)

    # A 1 s goal: 1 s of clock, about 2 s of wall time.
    t_send, c_send = time.monotonic(), clock.now()
    handle, result = send(target, 1.0)
    res = wait_future(result, 15.0) if result else None
    wall, c_done = time.monotonic() - t_send, clock.now()
    time.sleep(0.5)
    moving = [s for s in probe.since(t_send) if np.abs(s[3]).max() > 1e-3]
    span_clock = moving[-1][1] - moving[0][1] if moving else 0.0
    q = probe.last_q(t_send)
    ok = found and res is not None
    # The generator plans the goal to take 1.0 s; the measured motion (|q̇| > 1e-3, by the samples'
    # stamps) spans about that on the clock. The clock runs at half speed or slower, so on the wall
    # the goal takes 2 s or more (on the host clock it would take 1 s).
    check("a 1 s MoveTo goal: SUCCEEDED at its joints, elapsed 1 s of clock, the measured motion 1 s of clock, 2 s or more of wall",
          ok and res.status == ActionGoalStatus.STATUS_SUCCEEDED and abs(res.result.elapsed - 1.0) < 0.05
          and np.abs(q - target).max() < 1e-3 and 0.9 < span_clock < 1.1 and 1.8 < wall < 10.0,
          f"status {res.status}, elapsed {res.result.elapsed:.3f} s, motion {span_clock:.3f} s of clock, goal answered "
          f"after {wall:.2f} s of wall ({c_done - c_send:.3f} s of clock), joints {np.round(q, 5).tolist()}"
          if ok else "no answer")

    # A paused clock mid-motion holds everything; no watchdog fires; the goal ends when it resumes.
    n_status = len(probe.status)
    handle, result = send([-0.2, 0.9, 0.4], 2.0)
    time.sleep(1.5)
    clock.paused = True
    time.sleep(0.2)
    t_pause, c_pause = time.monotonic(), clock.now()
    time.sleep(1.5)
    # Nothing stamped after the clock stopped: no cycle ran.
    during = [s for s in probe.since(t_pause) if s[1] > c_pause + 1e-9]
    clock.paused = False
    res = wait_future(result, 15.0) if result else None
    time.sleep(0.5)
    q = probe.last_q(t_pause)
    bad = sorted({f"{t}: {m.message}" for t, m in probe.status[n_status:] if m.code in (NodeStatus.STALE_INPUT, NodeStatus.FAULT)})
    ok = res is not None
    check("a clock paused 1.5 s mid-motion: no joint_states stamped after the pause, no STALE_INPUT or FAULT status, then "
          "the goal SUCCEEDED with 2 s of clock elapsed",
          ok and not during and not bad and res.status == ActionGoalStatus.STATUS_SUCCEEDED
          and abs(res.result.elapsed - 2.0) < 0.05 and np.abs(q - [-0.2, 0.9, 0.4]).max() < 1e-3,
          f"{len(during)} joint_states stamped after the pause at {c_pause:.3f} s, stale or fault statuses {bad or 'none'}, "
          f"status {res.status}, elapsed {res.result.elapsed:.3f} s" if ok else "no answer")

    # /rosout under sim time: stamped with the host's time (rcl's logging does not follow
    # /clock), so a log line lines up with the machine's other logs; a clock-time stamp would be
    # near SIM_START.
    # (/rosout is transient local: lines logged before this probe joined arrive late, so a stamp
    # is judged against the run's host-time span, not against its arrival.)
    with probe.lock:
        suite_logs = [(t, stamp, name) for t, stamp, name in probe.logs if name in NODES]
    stamps = [stamp for _, stamp, _ in suite_logs]
    ok = bool(stamps) and STARTED - 1.0 <= min(stamps) and max(stamps) <= time.time() + 1.0
    check("/rosout of the suite's nodes under sim time: stamped in host time (within the run's), not clock time",
          ok, f"{len(suite_logs)} log messages from {sorted({n for _, _, n in suite_logs})}, stamps "
          f"{min(stamps) - STARTED:.3f}..{max(stamps) - STARTED:.3f} s after the run started (host time), clock now {clock.now():.3f} s"
          if stamps else "none")

    # use_sim_time is taken at start-up only.
    req = SetParameters.Request(parameters=[Parameter(name="use_sim_time",
                                                      value=ParameterValue(type=ParameterType.PARAMETER_BOOL, bool_value=False))])
    r = call(probe, SetParameters, "/kinematic_controller/set_parameters", req)
    check("use_sim_time cannot be switched at run time (a refused set, with the reason)",
          r is not None and not r.results[0].successful and "read-only" in r.results[0].reason,
          f"{r.results[0].successful} '{r.results[0].reason}'" if r else "no answer")
    clock.running = False
    executor.shutdown(timeout_sec=2.0)


if __name__ == "__main__":
    sys.exit(main())
