"""Ten cold starts of the suite next to real rclpy of Jazzy on Fast DDS (issue 16): each time the
suite and a fresh rclpy participant start together, as `ros2 launch` and a user's tools do, and
every suite node must be in rclpy's graph, with /joint_states arriving, within 5 s. Prints the
time until all four are visible for each start and their median.

It was the reproduction of a defect (RustDDS and Fast DDS discovering each other when they
start together; its history is in CHANGELOG.md) until vendor/rustdds's discovery writers
stopped pushing to readers that are behind (vendor/README.md); now part of tests/run.sh. Run it alone in the tests' environment:
`. tests/python_env.sh && python3 tests/graph_peer.py`."""
import os, signal, statistics, subprocess, sys, time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
NODES = {"joint_servo", "kinematic_controller", "trajectory_generator", "manipulability_monitor"}
STARTS, LIMIT = 10, 5.0

# One start per child process: each is a new rclpy participant starting with the suite.
CHILD = r"""
import os, signal, subprocess, sys, time
import rclpy
from rclpy.node import Node
from sensor_msgs.msg import JointState
t0 = time.monotonic()
suite = subprocess.Popen(["bash", sys.argv[1], sys.argv[2]], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                         start_new_session=True)
try:
    rclpy.init()
    node = Node("graph_probe")
    states = []
    node.create_subscription(JointState, "/joint_states", states.append, 10)
    seen = None
    while time.monotonic() - t0 < float(sys.argv[3]) and (seen is None or not states):
        rclpy.spin_once(node, timeout_sec=0.02)
        if seen is None and NODES <= {n for n, _ in node.get_node_names_and_namespaces()}:
            seen = time.monotonic() - t0
    missing = sorted(NODES - {n for n, _ in node.get_node_names_and_namespaces()})
    print(f"{seen if seen is not None else -1} {len(states)} {','.join(missing) or '-'}")
finally:
    os.killpg(suite.pid, signal.SIGTERM)
    suite.wait()
""".replace("NODES", repr(NODES))


def main():
    env = dict(os.environ, ROS_DOMAIN_ID=os.environ.get("GRAPH_PEER_DOMAIN", "63"))
    times, failed = [], 0
    for k in range(STARTS):
        out = subprocess.run([sys.executable, "-c", CHILD, os.path.join(ROOT, "launch_scripts", "suite.sh"),
                              os.path.join(ROOT, "config", "planar3r.yaml"), str(LIMIT + 1.0)],
                             env=env, capture_output=True, text=True, timeout=60)
        words = (out.stdout.strip().splitlines() or ["-1 0 ?"])[-1].split()
        seen, states, missing = float(words[0]), int(words[1]), words[2]
        ok = 0 <= seen <= LIMIT and states > 0
        failed += not ok
        if seen >= 0:
            times.append(seen)
        print(f"{'PASS' if ok else 'FAIL'} start {k + 1}: every node in rclpy's graph after {seen:.2f} s, "
              f"{states} joint_states by then; missing: {missing}", flush=True)
        time.sleep(1.0)  # the stopped participants leave the graph
    if times:
        print(f"graph: all four nodes visible after {min(times):.2f}-{max(times):.2f} s, median "
              f"{statistics.median(times):.2f} s, over {len(times)} starts (bound {LIMIT} s)")
    print(f"graph_peer: {STARTS - failed} passed, {failed} failed")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
