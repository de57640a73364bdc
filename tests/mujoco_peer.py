#!/usr/bin/env python3
"""The polishing press through the real-driver path, on a physics engine nobody here wrote
(issue 35 item 2): kinematic_controller (`output: forward_position`) and trajectory_generator
drive the VP6242 in MuJoCo (tests/mujoco_driver.py, a ros2_control position interface whose
update loop runs at its own rate on the host's clock, not in phase with the controller's), no
joint_servo. `send_goal press --force 10 --along -z --slide -0.1 0 0 --duration 5` with
config/scenarios/seed_hybrid_polish.yaml's controller. Judged from what MuJoCo measured: the
table's normal force on the tool from 0.5 s after the touch to the end of the slide, and the
driver periods that received no command or more than one.

  mujoco_peer.py [--runs N] [--rate HZ] [--interface position|velocity|trajectory]
                 [--stiffness N_PER_M] [--from-desired] [--late-every N] [-p name:=value ...]

--interface picks the driver's command interface and the controller's output with it
(forward_position, forward_velocity, joint_trajectory); --from-desired and --late-every go to
the driver (tests/mujoco_driver.py).

The -p arguments go to the controller (for example `-p sync_to_joint_states:=true -p
realtime_priority:=80`, as docs/testing.md's runs)."""
import argparse, csv, os, signal, subprocess, sys, time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from peer_suite import ROOT  # noqa: E402

DOMAIN = int(os.environ.get("MUJOCO_PEER_DOMAIN", "206"))  # no other test uses 206
CONFIG = os.path.join(ROOT, "config", "scenarios", "seed_hybrid_polish.yaml")
BIN = os.path.join(ROOT, "target", "release")


def start(name, args, log):
    env = dict(os.environ, ROS_DOMAIN_ID=str(DOMAIN))
    return subprocess.Popen([os.path.join(BIN, name), "--ros-args", "--params-file", CONFIG, *args], env=env,
                            stdout=log, stderr=subprocess.STDOUT, start_new_session=True)


OUTPUTS = {"position": "forward_position", "velocity": "forward_velocity", "trajectory": "joint_trajectory"}


def one_run(k, rate, interface, stiffness, extra, driver_args):
    """One press; (exit code of send_goal, worst |F − 10| N, held periods, doubled periods, line)."""
    out = os.path.join(ROOT, "target", f"mujoco_peer-{k}.csv")
    if os.path.exists(out):
        os.remove(out)  # a driver that wrote nothing must not be judged by an older run's rows
    logs = open(os.path.join(ROOT, "target", f"mujoco_peer-{k}.log"), "w")
    # The driver's loop at a real-time priority, as a real driver's runs (without it the
    # Python process was now and then descheduled for 36 ms on this 2-core machine).
    rt = ["chrt", "-f", "50"] if os.geteuid() == 0 else []
    driver = subprocess.Popen([*rt, sys.executable, os.path.join(ROOT, "tests", "mujoco_driver.py"), str(DOMAIN), out,
                               "--rate", str(rate), "--interface", interface, "--stiffness", str(stiffness),
                               *driver_args],
                              stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, env=dict(os.environ))
    assert driver.stdout.readline().startswith("mujoco_driver: running")
    rate_args = ["-p", f"output:={OUTPUTS[interface]}", "-p", f"rate_hz:={rate}", *extra]
    nodes = [start("kinematic_controller", rate_args, logs), start("trajectory_generator", [], logs)]
    try:
        time.sleep(2.0)
        env = dict(os.environ, ROS_DOMAIN_ID=str(DOMAIN))
        press = ["press", "--force", "10", "--along", "-z", "--slide", "-0.1", "0", "0", "--duration", "5"]
        cmd = [os.path.join(BIN, "send_goal"), *press, "--quiet", "--ros-args", "--params-file", CONFIG]
        try:
            run = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=60)
        except subprocess.TimeoutExpired as e:  # the run went wrong: judged from what was recorded
            run = subprocess.CompletedProcess(cmd, -1, stdout=f"timed out after {e.timeout} s", stderr="")
        time.sleep(0.3)
    finally:
        driver.stdin.close()
        driver.wait(timeout=30)
        for n in nodes:
            os.killpg(n.pid, signal.SIGTERM)
        for n in nodes:
            n.wait(timeout=10)
    rows = [[float(v) for v in r] for r in list(csv.reader(open(out)))[1:]]
    t, cmds, normal, x = ([r[i] for r in rows] for i in (0, 1, 5, 6))
    touch = next((t[i] for i in range(len(t)) if normal[i] > 0.0), None)
    if touch is None:
        return run.returncode, float("inf"), 0, 0, f"never touched; send_goal: {run.stdout.strip()} {run.stderr.strip()[-300:]}"
    x_end = x[-1]
    end = next(t[i] for i in range(len(t)) if t[i] > touch + 1.0 and abs(x[i] - x_end) < 1e-5)
    window = [i for i in range(len(t)) if touch + 0.5 <= t[i] <= end]
    worst = max(abs(normal[i] - 10.0) for i in window)
    held = sum(1 for i in window if cmds[i] == 0)
    doubled = sum(1 for i in window if cmds[i] > 1)
    line = (f"run {k}: touch at {touch - t[0]:.3f} s, slide end {end - touch:.3f} s after; |F − 10| ≤ {worst:.3f} N over "
            f"{len(window)} periods, {held} held, {doubled} doubled; send_goal {run.returncode}: {run.stdout.strip()}")
    return run.returncode, worst, held, doubled, line


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--rate", type=float, default=250.0)
    ap.add_argument("--interface", choices=sorted(OUTPUTS), default="position")
    ap.add_argument("--stiffness", type=float, default=2e4)
    ap.add_argument("--from-desired", action="store_true")
    ap.add_argument("--late-every", type=int, default=0)
    ap.add_argument("-p", action="append", default=[])
    a = ap.parse_args()
    extra = [x for p in a.p for x in ("-p", p)]
    driver_args = (["--from-desired"] if a.from_desired else []) + (["--late-every", str(a.late_every)] if a.late_every else [])
    results = []
    for k in range(a.runs):
        code, worst, held, doubled, line = one_run(k, a.rate, a.interface, a.stiffness, extra, driver_args)
        print(line, flush=True)
        results.append((code, worst, held, doubled))
    worst = max(r[1] for r in results)
    print(f"mujoco_peer: worst |F − 10| {worst:.3f} N in {a.runs} runs", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
