#!/usr/bin/env python3
"""The secured suite beside a secured Fast DDS participant (issue 34): tests/fastdds_secure_peer.cpp,
built here against Debian's libfastrtps 2.9 (the test command installs it), set up from an SROS2
enclave of a fresh keystore (launch_scripts/keystore.sh) as rmw_fastrtps sets one up. On the
suite of `suite.sh --secure` (config/planar3r.yaml):
- in /operator it authenticates with all four nodes, reads /joint_states and its /goal_pose
  (1.2, 1.0) moves the arm there, judged from the joint_states it read, with the planar 3R's
  kinematics written out in peer_suite.py;
- with the monitor's identity Fast DDS itself refuses its goal_pose writer (the permissions);
- unsecured it hears nothing;
- its own log: warnings and errors counted by kind; none may be about fragments from an
  unknown writer (RustDDS sent its SPDP and first handshake messages fragmented, which Fast DDS
  drops) or undecodable submessages;
- the same peer beside a second Fast DDS participant and no suite (domain FASTDDS_DOMAIN + 1) is
  the baseline: against the suite's four participants its log may hold no kind of security or
  decode warning that Fast DDS does not log beside itself, and at most KEY_MATERIAL_RATIO times
  its count of "No key material yet" (Fast DDS's note about its own readers not yet paired,
  docs/security.md); other kinds are counted and printed.
Prints one "fastdds_peer: N passed, N failed" line."""
import collections, os, re, subprocess, sys, tempfile, time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from peer_suite import ROOT, running_suite, tip  # noqa: E402

DOMAIN = int(os.environ.get("FASTDDS_DOMAIN", "123"))
GOAL = (1.2, 1.0)
TIP_BOUND_MM = 0.05  # measured 0.013-0.016 mm (docs/security.md)
KEY_MATERIAL = "SECURITY_CRYPTO Warning: No key material yet"
KEY_MATERIAL_RATIO = 2.0  # measured 43-71 against the suite, 68 beside Fast DDS (docs/security.md)
PEER = os.path.join(ROOT, "target", "fastdds_secure_peer")
results = []


def check(name, ok, detail):
    results.append(bool(ok))
    print(f"{'PASS' if ok else 'FAIL'} {name}: {detail}", flush=True)


def build():
    src = os.path.join(ROOT, "tests", "fastdds_secure_peer.cpp")
    if os.path.exists(PEER) and os.path.getmtime(PEER) > os.path.getmtime(src):
        return True
    r = subprocess.run(["g++", "-O1", "-std=c++17", "-Wall", "-Wextra", "-Werror", src, "-o", PEER,
                        "-lfastrtps", "-lfastcdr"], capture_output=True, text=True)
    check("the Fast DDS peer builds against libfastrtps", r.returncode == 0, r.stderr.strip()[-500:] or "g++ ok")
    return r.returncode == 0


def peer(args, seconds, domain=DOMAIN):
    """Runs the peer; (its 'peer:' lines, its Fast DDS warnings and errors by kind)."""
    with tempfile.NamedTemporaryFile("r", suffix=".report") as report:
        r = subprocess.run([PEER, str(domain), *args[:2], str(seconds), *args[2:]], capture_output=True, text=True,
                           timeout=seconds + 30, env=dict(os.environ, PEER_REPORT=report.name))
        lines = report.read().splitlines()
    text = re.sub(r"\x1b\[[0-9;]*m", "", r.stdout + r.stderr)
    kinds = collections.Counter()
    for l in text.splitlines():
        m = re.search(r"\[(\w+) (Warning|Error)\] (.*?)(?: -> Function|$)", l)
        if m:
            what = re.sub(r"\(ID:\d+\)|[0-9a-f]{2}(\.[0-9a-f]{2}){11}\|[0-9a-f.]+|\d+", "#", m.group(3))
            kinds[f"{m.group(1)} {m.group(2)}: {what.strip()[:80]}"] += 1
    return lines, kinds


def heard(lines):
    for l in lines:
        if l.startswith("peer: joint_states "):
            f = l.split()[2:]
            return int(f[0]), [float(v) for v in f[1:]]
    return 0, []


def judge_log(who, kinds, baseline):
    """The warnings a fixed defect made must stay away; the others Fast DDS logs beside itself too."""
    fixed = {k: n for k, n in kinds.items() if "DATA_FRAG from unknown writer" in k or "decode" in k.lower()}
    check(f"{who}: no fragment or decode warning about the suite in Fast DDS's log", not fixed,
          dict(kinds) if kinds else "no warning or error at all")
    # Security and decode warnings (the scope); the others are counted and printed: a
    # start can log Fast DDS's "Data received when NO readers are listening".
    new = {k: n for k, n in kinds.items() if k not in baseline and ("SECURITY" in k or "decode" in k.lower())}
    other = {k: n for k, n in kinds.items() if k not in baseline and k not in new}
    check(f"{who}: no kind of security or decode warning that Fast DDS does not log beside Fast DDS", not new,
          new or f"{sum(kinds.values())} warnings; other kinds, not in the baseline: {other or 'none'}")
    n, n0 = kinds.get(KEY_MATERIAL, 0), baseline.get(KEY_MATERIAL, 0)
    check(f"{who}: 'No key material yet' at most {KEY_MATERIAL_RATIO}x the baseline's",
          n <= KEY_MATERIAL_RATIO * max(n0, 1), f"{n} against the suite's four participants, {n0} beside one Fast DDS")


def baseline(enclaves):
    """The /operator peer's warnings beside a second Fast DDS participant, with no suite."""
    other = subprocess.Popen([PEER, str(DOMAIN + 1), os.path.join(enclaves, "manipulability_monitor"),
                              "/manipulability_monitor", "8"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        time.sleep(0.3)
        lines, kinds = peer([os.path.join(enclaves, "operator"), "/operator"], 5, DOMAIN + 1)
    finally:
        other.wait(timeout=30)
    check("baseline: /operator authenticates with a second Fast DDS participant",
          "peer: authorized" in lines, lines[:2])
    print(f"baseline: Fast DDS beside Fast DDS logs {dict(kinds)}", flush=True)
    return kinds


def main():
    if not build():
        return
    keystore = tempfile.mkdtemp(prefix="fastdds_peer_ks_")
    os.rmdir(keystore)
    subprocess.run(["bash", os.path.join(ROOT, "launch_scripts", "keystore.sh"), keystore, "30"], check=True,
                   capture_output=True)
    enclaves = os.path.join(keystore, "enclaves")
    base = baseline(enclaves)
    with running_suite(DOMAIN, "fastdds_peer_suite.log", keystore=keystore):
        time.sleep(1.0)
        lines, kinds = peer([os.path.join(enclaves, "operator"), "/operator", f"{GOAL[0]}", f"{GOAL[1]}", "5"], 10)
        n, q = heard(lines)
        authorized = sum(l == "peer: authorized" for l in lines)
        check("/operator: authenticated with all four nodes", authorized == 4, f"{authorized} authorized, {lines[:2]}")
        check("/operator: reads joint_states", n > 2000, f"{n} samples in 10 s")
        err = 1e3 * float(((tip(q) - GOAL) ** 2).sum() ** 0.5) if len(q) == 3 else float("inf")
        check("/operator: its goal_pose moves the arm there (measured joint_states, own kinematics)",
              "peer: goal sent" in lines and err <= TIP_BOUND_MM, f"tip {err:.4f} mm from {GOAL} (bound {TIP_BOUND_MM})")
        judge_log("/operator", kinds, base)

        lines, kinds = peer([os.path.join(enclaves, "manipulability_monitor"), "/manipulability_monitor",
                             "0.5", "0.5", "1"], 5)
        check("the monitor's identity: Fast DDS refuses its goal_pose writer", "peer: goal writer refused" in lines,
              lines)
        _, q_after = heard(lines)
        moved = 1e3 * float(((tip(q_after) - GOAL) ** 2).sum() ** 0.5) if len(q_after) == 3 else float("inf")
        check("the monitor's identity: the arm stays at the operator's goal", moved <= TIP_BOUND_MM,
              f"tip {moved:.4f} mm from {GOAL}")

        lines, kinds = peer(["-", "/", "0.5", "0.5", "1"], 5)
        n, _ = heard(lines)
        check("unsecured: hears nothing", n == 0, f"{n} joint_states")


if __name__ == "__main__":
    try:
        main()
    finally:
        print(f"fastdds_peer: {sum(results)} passed, {len(results) - sum(results)} failed", flush=True)
    sys.exit(0 if results and all(results) else 1)
