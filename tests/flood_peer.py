#!/usr/bin/env python3
"""Malformed-traffic test (issue 31): the running suite (planar 3R, simulated plant, each node
under an address-space limit) receives FLOOD_DATAGRAMS (default 105 000) malformed RTPS datagrams
over FLOOD_SECONDS (default 32 s) on its own UDP ports on 127.0.0.1. They are the suite's own
traffic, captured on the loopback interface for 4 s and then mutated as a broken or hostile
peer would: bits flipped, datagrams cut short, submessage lengths and ids changed, 4-byte words
set to huge values (CDR lengths, counts, sequence numbers), submessages repeated and spliced
from other datagrams. No identity is needed: without DDS Security any of these reaches a node.

Checks afterwards: every node runs with the same PID; no node's RSS grew by more than
FLOOD_RSS_MIB (32 MiB); a fresh rclpy reader (Fast DDS, another implementation than the
suite's) gets /joint_states at 1 kHz (at least 900 samples) in a one-second window that starts
within a second of the flood's end; a joint goal sent with send_goal is reached, judged from
/joint_states. Reported: the RSS growth per node, how far the resting arm moved during the
flood (q from /joint_states) and each node's longest cycle interval of the whole run (from its
exit line). Needs root (AF_PACKET capture on lo). Prints one "flood_peer: N passed, N failed"."""
import math, os, random, re, socket, struct, subprocess, sys, threading, time

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from sensor_msgs.msg import JointState

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from peer_suite import NODES, ROOT, node_pids, running_suite  # noqa: E402

DOMAIN = int(os.environ.get("FLOOD_DOMAIN", "93"))  # no other test uses 93
TOTAL = int(os.environ.get("FLOOD_DATAGRAMS", "105000"))
SECONDS = float(os.environ.get("FLOOD_SECONDS", "32"))
RSS_MIB = float(os.environ.get("FLOOD_RSS_MIB", "32"))
AS_LIMIT_MB = os.environ.get("FLOOD_AS_LIMIT_MB", "1024")  # each node's address space (VSZ ~ 220-290 MB)
SEED = int(os.environ.get("FLOOD_SEED", "31"))
GOAL = [0.5, 0.4, 0.2]
GOAL_TOL = 2e-3  # rad: the generator's joint tolerance of config/planar3r.yaml is 1e-3
SUBMESSAGE_IDS = [0x01, 0x06, 0x07, 0x08, 0x09, 0x0C, 0x0D, 0x0E, 0x12, 0x13, 0x15, 0x16, 0x30, 0x31, 0x32, 0x33, 0x34]

results = []


def check(name, ok, detail):
    results.append(bool(ok))
    print(f"{'PASS' if ok else 'FAIL'} {name}: {detail}", flush=True)


def udp_ports(pids):
    """The local UDP ports of the sockets these processes hold (from /proc)."""
    inodes = set()
    for pid in pids:
        fd_dir = f"/proc/{pid}/fd"
        for fd in os.listdir(fd_dir):
            try:
                link = os.readlink(os.path.join(fd_dir, fd))
            except OSError:
                continue
            if link.startswith("socket:["):
                inodes.add(link[8:-1])
    ports = set()
    for table in ("/proc/net/udp", "/proc/net/udp6"):
        with open(table) as f:
            for line in f.readlines()[1:]:
                cols = line.split()
                if cols[9] in inodes:
                    ports.add(int(cols[1].split(":")[1], 16))
    return ports


def capture(ports, seconds):
    """RTPS datagrams sent to `ports` on lo during `seconds`: [(dst port, payload)]."""
    s = socket.socket(socket.AF_PACKET, socket.SOCK_RAW, socket.ntohs(0x0003))
    s.bind(("lo", 0))
    s.settimeout(0.1)
    got, end = [], time.monotonic() + seconds
    while time.monotonic() < end:
        try:
            frame = s.recv(70000)
        except socket.timeout:
            continue
        if len(frame) < 14 + 20 + 8 or frame[12:14] != b"\x08\x00" or frame[14 + 9] != 17:
            continue
        ihl = (frame[14] & 0x0F) * 4
        udp = 14 + ihl
        dport = struct.unpack(">H", frame[udp + 2:udp + 4])[0]
        payload = frame[udp + 8:]
        if dport in ports and payload[:4] == b"RTPS":
            got.append((dport, bytes(payload)))
    s.close()
    return got


def submessages(d):
    """(start, end) of each submessage of an RTPS datagram, as far as its lengths hold."""
    out, off = [], 20
    while off + 4 <= len(d):
        le = d[off + 1] & 1
        n = struct.unpack("<H" if le else ">H", d[off + 2:off + 4])[0]
        end = len(d) if n == 0 else min(len(d), off + 4 + n)
        out.append((off, end))
        off = end
    return out


class Mutator:
    """One malformed datagram per call, from the captured ones."""

    HUGE = [0xFFFFFFFF, 0x7FFFFFFF, 0x80000000, 0x10000000, 0xFFFFFFF0, 0x00010000, 0x40000000]

    def __init__(self, captured, seed):
        self.r = random.Random(seed)
        self.captured = captured

    def flip(self, d):
        for _ in range(self.r.randint(1, 8)):
            i = self.r.randrange(len(d))
            d[i] ^= 1 << self.r.randrange(8)

    def cut(self, d):
        del d[self.r.randint(1, len(d) - 1):]

    def length(self, d):
        subs = submessages(d)
        if subs:
            off, end = self.r.choice(subs)
            n = self.r.choice([0, 1, 3, 0xFFFF, 0x8000, end - off - 4 + self.r.randint(-8, 8), self.r.randrange(0x10000)])
            le = d[off + 1] & 1
            d[off + 2:off + 4] = struct.pack("<H" if le else ">H", max(0, min(0xFFFF, n)))

    def huge(self, d):
        for _ in range(self.r.randint(1, 3)):
            i = self.r.randrange(20, max(21, len(d) - 3)) & ~3
            if i + 4 <= len(d):
                d[i:i + 4] = struct.pack(self.r.choice(["<I", ">I"]), self.r.choice(self.HUGE))

    def repeat(self, d):
        subs = submessages(d)
        if subs:
            off, end = self.r.choice(subs)
            part = bytes(d[off:end])
            times = self.r.randint(2, max(2, min(200, 60000 // max(1, len(part)))))
            d[end:end] = part * times

    def splice(self, d):
        other = bytearray(self.r.choice(self.captured)[1])
        subs = submessages(other)
        if subs:
            off, end = self.r.choice(subs)
            at = self.r.choice([20] + [e for _, e in submessages(d)])
            d[at:at] = other[off:end]

    def kind(self, d):
        subs = submessages(d)
        if subs:
            off, _ = self.r.choice(subs)
            d[off] = self.r.choice(SUBMESSAGE_IDS + [self.r.randrange(256)])

    def __call__(self):
        port, payload = self.r.choice(self.captured)
        d = bytearray(payload)
        ops = [self.flip, self.cut, self.length, self.huge, self.repeat, self.splice, self.kind]
        for op in self.r.sample(ops, self.r.randint(1, 3)):
            if len(d) > 21:
                op(d)
        if bytes(d) == payload:
            d[-1] ^= 0xFF
        return port, bytes(d[:65507])


def save_corpus(captured, folder, per_kind=2):
    """Up to `per_kind` datagrams of each combination of submessage ids, as files."""
    os.makedirs(folder, exist_ok=True)
    kinds = {}
    for _, d in captured:
        subs = submessages(d)
        # The submessage ids, and the writers of its DATA: each topic's samples are kept.
        writers = {bytes(d[o + 12:o + 16]) for o, e in subs if d[o] in (0x15, 0x16) and e - o >= 16}
        key = (tuple(sorted({d[o] for o, _ in subs})), tuple(sorted(writers)))
        if len(kinds.setdefault(key, [])) < per_kind and d not in kinds[key]:
            kinds[key].append(d)
    n = 0
    for key, ds in sorted(kinds.items()):
        for i, d in enumerate(ds):
            name = "-".join(f"{k:02x}" for k in key[0]) + "".join("-w" + w.hex() for w in key[1])[:60] + f"-{i}.rtps"
            with open(os.path.join(folder, name), "wb") as f:
                f.write(d)
            n += 1
    check("corpus saved", n > 0, f"{n} datagrams of {len(kinds)} submessage combinations in {folder}")


def rss_kib(pid):
    with open(f"/proc/{pid}/status") as f:
        return int(re.search(r"VmRSS:\s+(\d+) kB", f.read()).group(1))


class Probe(Node):
    def __init__(self):
        super().__init__("flood_probe")
        self.lock = threading.Lock()
        self.states = []  # (monotonic time, q)
        self.create_subscription(JointState, "/joint_states", self.on_state, 1000)

    def on_state(self, m):
        with self.lock:
            self.states.append((time.monotonic(), list(m.position)))

    def between(self, t0, t1):
        with self.lock:
            return [q for t, q in self.states if t0 <= t < t1]


def flood(captured, ports, total, seconds):
    """Sends `total` malformed datagrams over `seconds`; returns (sent, elapsed)."""
    mutate = Mutator(captured, SEED)
    out = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    ports = sorted(ports)
    start, sent = time.monotonic(), 0
    while sent < total:
        port, d = mutate()
        if mutate.r.random() < 0.2:
            port = mutate.r.choice(ports)  # another node's port: a datagram meant for someone else
        try:
            out.sendto(d, ("127.0.0.1", port))
        except OSError:
            pass  # a full socket buffer: the datagram is lost, as on a real network
        sent += 1
        ahead = start + seconds * sent / total - time.monotonic()
        if ahead > 0:
            time.sleep(ahead)
    return sent, time.monotonic() - start


def send_goal(env):
    cmd = [os.path.join(ROOT, "target", "release", "send_goal"), "joints", *map(str, GOAL), "--timeout", "30", "--quiet"]
    return subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=60)


def flood_only(pids):
    """FLOOD_PIDS=p1,p2,...: floods the ports of those processes (a suite another test started,
    tests/e2e/security.rs for the secured one) and checks nothing itself."""
    ports = udp_ports(pids)
    captured = capture(ports, 4.0)
    check("traffic captured", len(captured) > 1000, f"{len(captured)} RTPS datagrams to {len(ports)} ports in 4 s")
    if captured:
        sent, took = flood(captured, ports, TOTAL, SECONDS)
        print(f"flood: {sent} malformed datagrams in {took:.1f} s ({sent / took:.0f}/s)", flush=True)


def main():
    if os.environ.get("FLOOD_PIDS"):
        return flood_only([int(p) for p in os.environ["FLOOD_PIDS"].split(",")])
    env = dict(os.environ, ROS_DOMAIN_ID=str(DOMAIN), SUITE_AS_LIMIT_MB=AS_LIMIT_MB)
    os.environ.update(SUITE_AS_LIMIT_MB=AS_LIMIT_MB)
    startup = None
    if os.environ.get("FLOOD_SAVE_CORPUS"):
        # Discovery traffic is sent at start-up: captured from before the suite starts, on the
        # domain's RTPS port range (7400 + 250 * domain, 250 ports).
        base = 7400 + 250 * DOMAIN
        startup = threading.Thread(target=lambda: setattr(startup, "got", capture(set(range(base, base + 250)), 5.0)))
        startup.start()
    # FLOOD_ARGS: ROS arguments for every node, e.g. "--log-level rustdds:=warn".
    with running_suite(DOMAIN, "flood_peer_suite.log", os.environ.get("FLOOD_ARGS", "").split()) as (suite, log_path):
        time.sleep(3.0)
        pids = node_pids(suite.pid)
        check("nodes started", len(pids) == len(NODES), f"{sorted(pids)} under a {AS_LIMIT_MB} MB address-space limit each")
        if len(pids) != len(NODES):
            return
        ports = udp_ports(pids.values())
        os.environ["ROS_DOMAIN_ID"] = str(DOMAIN)
        rclpy.init()
        probe = Probe()
        ex = SingleThreadedExecutor()
        ex.add_node(probe)
        threading.Thread(target=ex.spin, daemon=True).start()
        captured = capture(ports, 4.0)
        check("suite traffic captured", len(captured) > 1000, f"{len(captured)} RTPS datagrams to {len(ports)} ports in 4 s")
        if not captured:
            return
        if startup is not None:  # the fuzz targets' seed corpus (docs/fuzzing.md)
            startup.join()
            save_corpus(startup.got + captured, os.environ["FLOOD_SAVE_CORPUS"])
            return
        rss0 = {n: rss_kib(p) for n, p in pids.items()}
        t0 = time.monotonic()
        sent, took = flood(captured, ports, TOTAL, SECONDS)
        t1 = time.monotonic()
        print(f"flood: {sent} malformed datagrams in {took:.1f} s ({sent / took:.0f}/s)", flush=True)
        time.sleep(1.0)  # the window for the rate check starts within a second of the end
        after = node_pids(suite.pid)
        check("every node alive with the same PID", after == pids and suite.poll() is None, f"before {pids}, after {after}")
        grown = {n: (rss_kib(p) - rss0[n]) / 1024 for n, p in pids.items() if n in after}
        check(f"RSS growth at most {RSS_MIB:.0f} MiB per node", len(grown) == len(NODES) and max(grown.values()) <= RSS_MIB,
              ", ".join(f"{n} {g:+.1f} MiB" for n, g in grown.items()))
        t2 = time.monotonic()
        time.sleep(1.0)
        rate = len(probe.between(t2, t2 + 1.0))
        check("rclpy reader gets /joint_states at 1 kHz within a second", rate >= 900, f"{rate} samples in [end + 1 s, end + 2 s]")
        during = probe.between(t0, t1)
        if during:
            q0 = probe.between(t0 - 2.0, t0)[-1:] or during[:1]
            moved = max(max(abs(a - b) for a, b in zip(q, q0[0])) for q in during)
            print(f"resting arm during the flood: largest |q - q_rest| {moved:.3g} rad over {len(during)} samples "
                  f"(q_rest {[round(x, 4) for x in q0[0]]})", flush=True)
        r = send_goal(env)
        for _ in range(int(os.environ.get("FLOOD_GOAL_RETRIES", "0"))):  # diagnosis: how long recovery takes
            if r.returncode == 0:
                break
            print(f"{time.monotonic() - t1:.1f} s after the flood: send_goal exit {r.returncode}", flush=True)
            time.sleep(1.0)
            r = send_goal(env)
        time.sleep(0.5)
        last = probe.between(time.monotonic() - 0.5, time.monotonic())
        err = max(abs(a - b) for a, b in zip(last[-1], GOAL)) if last else math.inf
        check("a joint goal is reached after the flood", r.returncode == 0 and err <= GOAL_TOL,
              f"send_goal exit {r.returncode}, |q - goal| {err:.2g} rad (bound {GOAL_TOL}) {r.stderr.strip()[-200:]}")
        ex.shutdown()
        probe.destroy_node()
        rclpy.try_shutdown()
    # running_suite stopped the nodes; each wrote its longest cycle interval as it exited.
    with open(log_path) as f:
        for line in f:
            m = re.search(r"\[(\w+)\]: stopped after .*?longest cycle interval ([\d.]+) ms", line)
            if m:
                print(f"longest cycle interval of the run: {m.group(1)} {m.group(2)} ms", flush=True)


if __name__ == "__main__":
    try:
        main()
    finally:
        print(f"flood_peer: {sum(results)} passed, {len(results) - sum(results)} failed", flush=True)
    sys.exit(0 if results and all(results) else 1)
