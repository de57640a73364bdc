#!/usr/bin/env python3
"""Ten arms on one domain (issue 17): FLEET_ARMS (default 10) planar 3R suites, each in its own
namespace /armK (`-r __ns:=/armK` on every node), on one DDS domain, judged by one outside Cyclone
DDS participant:
- discovery: seconds from the start until the peer has the arm's servo_status, the arm's
  generator has matched the peer's goal writer and the peer's answer reader has matched the
  generator's goal_status writer;
- idle cost: each node's CPU (utime + stime from /proc over FLEET_IDLE_S seconds, default 20) and
  resident memory, with nothing outside reading the 1 kHz streams;
- goals: one joint goal to every arm at once, each arm its own target; every goal must end
  reached and every arm's measured joint_states must end at its own target (within 5 mrad);
- cross-talk: zero goal_status samples on one arm's topic that answer another arm's goal, and
  zero samples on the un-namespaced /joint_states.
FLEET_NETNS=1 runs the fleet across two network namespaces joined by a veth pair (198.18.0.0/24,
the addresses of the fault test), the first half of the arms and the judge in one, the rest in
the other, so that half the arms reach the judge only over the link. FLEET_BEFORE_BIN=DIR first
measures one idle arm of that build and one of this build, by turns, twice (an A/B of the idle
cost in one run). FLEET_BIN=DIR runs the fleet on another build's binaries (default
target/release); FLEET_ARGS adds ROS arguments to every node (e.g. `--log-level rustdds:=info`).
tests/run.sh runs three arms (FLEET_ARMS=3 FLEET_IDLE_S=5, about 15 s)."""
import os, signal, subprocess, sys, time

from cyclonedds.core import Policy, Qos
from cyclonedds.domain import DomainParticipant
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from peer_suite import NODES, ROOT, node_pids, reliable  # noqa: E402
from ros_types import GoalStatus, Header, JointState, NodeStatus, Time  # noqa: E402

DOMAIN = int(os.environ.get("FLEET_DOMAIN", "79"))
ARMS = int(os.environ.get("FLEET_ARMS", "10"))
IDLE_S = float(os.environ.get("FLEET_IDLE_S", "20"))
TICK = os.sysconf("SC_CLK_TCK")


NETNS = ("fleet_a", "fleet_b") if os.environ.get("FLEET_NETNS") == "1" else None


def ip(*args):
    out = subprocess.run(["ip", *args], capture_output=True, text=True)
    if out.returncode != 0:
        raise SystemExit(f"error: ip {' '.join(args)}: {out.stderr.strip()}")


def make_netns():
    """Two namespaces whose only link is a veth pair, with the multicast route discovery needs."""
    for ns in NETNS:
        subprocess.run(["ip", "netns", "del", ns], capture_output=True)
        ip("netns", "add", ns)
    ip("link", "add", "fl_va", "netns", NETNS[0], "type", "veth", "peer", "name", "fl_vb", "netns", NETNS[1])
    for ns, dev, addr in ((NETNS[0], "fl_va", "198.18.0.1/24"), (NETNS[1], "fl_vb", "198.18.0.2/24")):
        ip("-n", ns, "link", "set", "lo", "up")
        ip("-n", ns, "addr", "add", addr, "dev", dev)
        ip("-n", ns, "link", "set", dev, "up")
        ip("-n", ns, "route", "replace", "224.0.0.0/4", "dev", dev)


def arm_netns(k):
    """The network namespace of arm k, or None."""
    return None if NETNS is None else NETNS[0 if k < ARMS // 2 else 1]


def start_arm(ns, bin_dir, domain, log_name, netns=None):
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), SUITE_BIN=bin_dir)
    # `ip netns exec` execs bash, so the child's pid is still the suite script's.
    prefix = ["ip", "netns", "exec", netns] if netns else []
    with open(os.path.join(ROOT, "target", log_name), "w") as log:
        return subprocess.Popen(prefix + ["bash", os.path.join(ROOT, "launch_scripts", "suite.sh"),
                                 os.path.join(ROOT, "config", "planar3r.yaml"), "-r", f"__ns:={ns}", *os.environ.get("FLEET_ARGS", "").split()],
                                env=env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)


def stop(suites):
    for s in suites:
        try:
            os.killpg(s.pid, signal.SIGTERM)
        except ProcessLookupError:
            pass
    for s in suites:
        try:
            s.wait(timeout=10)
        except subprocess.TimeoutExpired:
            os.killpg(s.pid, signal.SIGKILL)


def cpu_ticks(pid):
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return int(fields[11]) + int(fields[12])  # utime, stime


def rss_kib(pid):
    with open(f"/proc/{pid}/status") as f:
        return next(int(l.split()[1]) for l in f if l.startswith("VmRSS:"))


def idle_cost(pid_sets, seconds):
    """% of one core per node over `seconds`, for each {node: pid} in pid_sets."""
    before = [{n: cpu_ticks(p) for n, p in pids.items()} for pids in pid_sets]
    time.sleep(seconds)
    after = [{n: cpu_ticks(p) for n, p in pids.items()} for pids in pid_sets]
    return [{n: 100.0 * (a[n] - b[n]) / TICK / seconds for n in a} for a, b in zip(after, before)]


def wait_for_nodes(suite, timeout=20):
    end = time.time() + timeout
    while time.time() < end:
        pids = node_pids(suite.pid)
        if len(pids) == len(NODES):
            return pids
        time.sleep(0.1)
    return node_pids(suite.pid)


def ab_idle(before_bin, after_bin):
    """One idle arm of each build by turns, twice: % of a core per arm."""
    rows = []
    for rnd in range(2):
        for label, b in (("before", before_bin), ("after", after_bin)):
            s = start_arm("/ab", b, DOMAIN + 1, f"fleet_ab_{label}.log")
            try:
                pids = wait_for_nodes(s)
                time.sleep(5)
                cost = idle_cost([pids], IDLE_S)[0]
                rows.append((label, rnd, cost))
                print(f"  idle arm, {label} build, round {rnd + 1}: " + "  ".join(f"{n} {cost[n]:.1f} %" for n in NODES)
                      + f"  total {sum(cost.values()):.1f} % of a core", flush=True)
            finally:
                stop([s])
    for label in ("before", "after"):
        tot = sorted(sum(c.values()) for l, _, c in rows if l == label)
        print(f"A/B idle arm: {label} {', '.join(f'{t:.1f}' for t in tot)} % of a core")
    return rows


def main():
    if NETNS and os.environ.get("FLEET_IN_NETNS") != "1":
        # The judge runs in the first namespace: this script again, inside it.
        make_netns()
        try:
            env = dict(os.environ, FLEET_IN_NETNS="1")
            return subprocess.run(["ip", "netns", "exec", NETNS[0], sys.executable, os.path.abspath(__file__)], env=env).returncode
        finally:
            for ns in NETNS:
                subprocess.run(["ip", "netns", "del", ns], capture_output=True)
    here_bin = os.environ.get("FLEET_BIN", os.path.join(ROOT, "target", "release"))
    if os.environ.get("FLEET_BEFORE_BIN"):
        ab_idle(os.environ["FLEET_BEFORE_BIN"], here_bin)
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))
    t0 = time.time()
    suites = [start_arm(f"/arm{k}", here_bin, DOMAIN, f"fleet_arm{k}.log", arm_netns(k)) for k in range(ARMS)]
    if NETNS:
        print(f"arms 0-{ARMS // 2 - 1} and the judge in netns {NETNS[0]}, arms {ARMS // 2}-{ARMS - 1} in {NETNS[1]}, joined by a veth pair")
    try:
        return run(suites, t0)
    finally:
        stop(suites)


def run(suites, t0):
    dp = DomainParticipant(DOMAIN)
    rel = reliable(50)
    fast = Qos(Policy.Reliability.BestEffort, Policy.History.KeepLast(1),
               Policy.DataRepresentation(use_cdrv0_representation=True))
    status = [DataReader(dp, Topic(dp, f"rt/arm{k}/servo_status", NodeStatus), qos=rel) for k in range(ARMS)]
    goals = [DataWriter(dp, Topic(dp, f"rt/arm{k}/goal_joints", JointState), qos=reliable(100)) for k in range(ARMS)]
    answers = [DataReader(dp, Topic(dp, f"rt/arm{k}/goal_status", GoalStatus), qos=reliable(1000)) for k in range(ARMS)]
    found = [None] * ARMS
    end = time.time() + 60
    while time.time() < end and None in found:
        for k in range(ARMS):
            # Discovered: the arm's status arrives, its generator reads the goals and the judge
            # reads its answers (written before that match, a volatile answer is lost).
            if found[k] is None and status[k].take(N=100) and goals[k].get_matched_subscriptions() and answers[k].get_matched_publications():
                found[k] = time.time() - t0
        time.sleep(0.02)
    for k in range(ARMS):
        where = f" (netns {arm_netns(k)})" if NETNS else ""
        print(f"arm{k}{where}: discovered in {found[k]:.2f} s" if found[k] is not None else f"arm{k}{where}: NOT discovered in 60 s")
    pids = [node_pids(s.pid) for s in suites]
    time.sleep(3)
    cost = idle_cost(pids, IDLE_S)
    rss = [{n: rss_kib(p) for n, p in ps.items()} for ps in pids]
    print(f"idle cost over {IDLE_S:g} s (% of one core; RSS MiB):")
    for k in range(ARMS):
        print(f"  arm{k}: " + "  ".join(f"{n} {cost[k].get(n, 0):.1f}" for n in NODES)
              + f"  total {sum(cost[k].values()):.1f} %  RSS {sum(rss[k].values()) / 1024:.1f} MiB")
    per_arm = [sum(c.values()) for c in cost]
    print(f"idle: {sum(per_arm):.1f} % of one core for {ARMS} arms, {sum(per_arm) / ARMS:.1f} % an arm "
          f"(min {min(per_arm):.1f}, max {max(per_arm):.1f}); machine has {os.cpu_count()} cores")
    # The judge needs each arm's last state only: it asks for one sample per 100 ms
    # (TIME_BASED_FILTER), which the servos' writers honour, as a fleet dashboard would. At
    # 1 kHz, ten arms would send this process 10 000 datagrams a second.
    sampled = Qos(Policy.Reliability.BestEffort, Policy.History.KeepLast(1), Policy.TimeBasedFilter(filter_time=duration(milliseconds=100)),
                  Policy.DataRepresentation(use_cdrv0_representation=True))
    states = [DataReader(dp, Topic(dp, f"rt/arm{k}/joint_states", JointState), qos=sampled) for k in range(ARMS)]
    stray = DataReader(dp, Topic(dp, "rt/joint_states", JointState), qos=fast)
    time.sleep(2)
    targets = [[0.3 + 0.08 * k, 0.6 - 0.05 * k, 0.2 + 0.03 * k] for k in range(ARMS)]
    sent = time.time()
    for k in range(ARMS):
        hdr = Header(stamp=Time(sec=5_000_000 + k, nanosec=0), frame_id="")
        goals[k].write(JointState(header=hdr, name=["joint1", "joint2", "joint3"], position=targets[k], velocity=[], effort=[]))
    result, cross, ok = [None] * ARMS, 0, True
    track = [[] for _ in range(ARMS)]  # (s since the goals, q) at 10 Hz: how an arm that fails moved
    # Diagnosis only (the arm still fails): an arm that answers nothing in 10 s is sent the
    # same target again with another stamp. If that one is answered, the two participants had
    # matched and the first sample alone was lost; if not, the generator's reader never matched
    # the judge's writer although the writer had matched the reader.
    resent, second = [False] * ARMS, [None] * ARMS
    end = time.time() + 60
    while time.time() < end and (None in result or any(r and s is None for r, s in zip(resent, second))):
        for k in range(ARMS):
            track[k] += [(time.time() - sent, list(m.position)) for m in states[k].take(N=100)]
            for s in answers[k].take(N=1000):
                if s.goal_stamp.sec == 6_000_000 + k:
                    second[k] = second[k] or (s.state, time.time() - sent)
                elif s.goal_stamp.sec != 5_000_000 + k:
                    cross += 1
                elif s.state in (3, 4, 5) and result[k] is None:
                    result[k] = ({3: "reached", 4: "aborted", 5: "rejected"}[s.state], s.reason, time.time() - sent)
            if result[k] is None and not resent[k] and time.time() - sent > 10:
                resent[k] = True
                hdr = Header(stamp=Time(sec=6_000_000 + k, nanosec=0), frame_id="")
                goals[k].write(JointState(header=hdr, name=["joint1", "joint2", "joint3"], position=targets[k], velocity=[], effort=[]))
        time.sleep(0.01)
    for k in range(ARMS):
        if resent[k]:
            print(f"arm{k}: no answer in 10 s; the same goal sent again with another stamp: "
                  + (f"answered (state {second[k][0]}) {second[k][1]:.2f} s after the first" if second[k] else "no answer either"))
            for h in goals[k].get_matched_subscriptions():
                d = goals[k].get_matched_subscription_data(h)
                print(f"arm{k}: the judge's goal writer {goals[k].guid} is matched with reader {d.key} (participant {d.participant_key})")
    time.sleep(0.5)
    for k in range(ARMS):
        last = states[k].take(N=100)
        q = list(last[-1].position) if last else None
        err = max(abs(a - b) for a, b in zip(q, targets[k])) if q else float("inf")
        r = result[k] or ("no answer", "", 0.0)
        print(f"arm{k}: goal {r[0]} {r[1]} after {r[2]:.2f} s; measured q {['%.4f' % v for v in q] if q else None}, "
              f"largest error to its own target {err * 1e3:.2f} mrad")
        ok &= r[0] == "reached" and err < 5e-3 and found[k] is not None
        if r[0] != "reached" or err >= 5e-3:
            print(f"  arm{k} measured at 10 Hz: " + ", ".join(f"{t:.1f} s {['%.3f' % v for v in q]}" for t, q in track[k][:40]))
    n_stray = len(stray.take(N=1000))
    print(f"cross-talk: {cross} goal_status samples answering another arm's goal, {n_stray} samples on /joint_states")
    ok &= cross == 0 and n_stray == 0 and all(s.poll() is None for s in suites)
    print("fleet:", "PASS" if ok else "FAIL", f"({ARMS} arms: every arm discovered and its goal reached at its own target, no cross-talk)")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
