"""What the peers of the tests share: starting the suite (launch_scripts/suite.sh on
config/planar3r.yaml) in its own process group and stopping it however the peer ends, the planar
3R's kinematics written out independently, the reliable XCDR1 QoS the Cyclone DDS peers read
and write with, and the rclpy peers' service call."""
import contextlib, math, os, signal, subprocess, sys, time

import numpy as np
from cyclonedds.core import Policy, Qos

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


L = (1.0, 1.0, 0.3)  # link lengths of robots/planar3r.urdf


def tip(q):
    """Tip (x, y) of the planar 3R, written out here, independent of the suite's kinematics."""
    a = np.cumsum(q)
    return np.array([sum(l * math.cos(x) for l, x in zip(L, a)), sum(l * math.sin(x) for l, x in zip(L, a))])


def w_planar_position(q):
    """Yoshikawa w of the (vx, vy) Jacobian of the planar 3R, written out independently."""
    a = np.cumsum(q)
    j = np.zeros((2, 3))
    for c in range(3):
        j[0, c] = -sum(L[k] * math.sin(a[k]) for k in range(c, 3))
        j[1, c] = sum(L[k] * math.cos(a[k]) for k in range(c, 3))
    return math.sqrt(np.linalg.det(j @ j.T))


def reliable(depth, max_blocking_ns=1_000_000_000):
    """Reliable, keep last `depth`, CDR version 1 (what RustDDS and rmw_cyclonedds_cpp speak)."""
    return Qos(Policy.Reliability.Reliable(max_blocking_time=max_blocking_ns), Policy.History.KeepLast(depth),
               Policy.DataRepresentation(use_cdrv0_representation=True))


@contextlib.contextmanager
def running_suite(domain, log_name, extra_args=(), keystore=None, config="config/planar3r.yaml"):
    """Yields (suite process, log path); the suite is stopped on leaving, also after SIGTERM.
    `extra_args` go to every node's --ros-args (for example `-p use_sim_time:=true`); with a
    `keystore` (launch_scripts/keystore.sh) the suite runs secured, `suite.sh --secure`;
    `config` is the parameter file, relative to the repository."""
    # SIGTERM (from `timeout`) must still run the clean-up below, or the suite outlives us.
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain))
    log_path = os.path.join(ROOT, "target", log_name)
    with open(log_path, "w") as log:
        secure = ["--secure", keystore] if keystore else []
        suite = subprocess.Popen(["bash", os.path.join(ROOT, "launch_scripts", "suite.sh"), *secure, os.path.join(ROOT, config), *extra_args],
                                 env=env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
    try:
        yield suite, log_path
    finally:
        os.killpg(suite.pid, signal.SIGTERM)
        try:
            suite.wait(timeout=10)
        except subprocess.TimeoutExpired:
            os.killpg(suite.pid, signal.SIGKILL)


NODES = ["joint_servo", "kinematic_controller", "trajectory_generator", "manipulability_monitor"]


def node_pids(suite_pid):
    """{node name: pid} of the suite's node processes, the children of suite.sh's `suite_pid`."""
    out = subprocess.run(["pgrep", "-P", str(suite_pid), "-a"], capture_output=True, text=True).stdout
    pids = {}
    for line in out.splitlines():
        pid, cmd = line.split(" ", 1)
        for n in NODES:
            if cmd.split()[0].endswith("/" + n):
                pids[n] = int(pid)
    return pids


def call(node, srv_type, name, request, timeout=5.0):
    """An rclpy service call from a node spun by another thread: the response, or None when the
    service is not there or does not answer within `timeout` s."""
    client = node.create_client(srv_type, name)
    if not client.wait_for_service(timeout_sec=timeout):
        return None
    future = client.call_async(request)
    end = time.monotonic() + timeout
    while not future.done() and time.monotonic() < end:
        time.sleep(0.01)
    return future.result() if future.done() else None
