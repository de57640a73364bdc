#!/usr/bin/env python3
"""Judges the runs of launch_scripts/seed001_study.sh from their joint_states recordings, with
kinematics of its own read from the URDF (not the suite's): the table of the line runs and the
k0 sweep, written to OUT/study.md; exits 1 when the sweep contradicts the range derived below.

The k0 sweep. With the tip held still, the null-space term q̇0 = k0·∇w of eq. 2.59 on the
joint-limit distance w of eq. 2.61 moves the arm along its self-motion q(φ), φ the tool's angle.
The projection onto the tangent q' gives φ̇ = k0·w'(φ)/|q'|², so near the best posture φ_opt
the error σ = φ − φ_opt decays at the rate r = −k0·w''(φ_opt)/|q'(φ_opt)|² (the second
derivative along the self-motion, curvature included; with the straight-line estimate
λ = n̂ᵀDn̂, D = diag(1/(n·Δi²)), it is r ≈ k0·λ, 25-35 % too fast here). Two bounds on k0:
- the step: the controller integrates q* every dt, σ_{k+1} = (1 − a)·σ_k with a = r·dt:
  monotone for a < 1, alternating for 1 < a < 2, diverging beyond;
- the acceleration: the controller bounds each joint's acceleration (A_i, its log's "accelerations
  the motors can keep", at most max_joint_acceleration) and speed, so along the self-motion
  φ̈ ≤ A_φ = min_i A_i/|dq_i/dφ|. A first-order law
  whose velocity is rate limited follows e^(−rt) only while the change it asks per period,
  r·|σ̇|·dt, stays within A_φ·dt; past a gain that depends on A_φ and on the start σ0 it
  overshoots into a limit cycle, the seed's "oscillations around the maximum". The one-joint
  model below (velocity −rσ, rate limited by A_φ, clipped at the speed limit) gives that gain,
  and is checked against the runs.
"""
import math
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

DT = 1e-3  # the controller's period (config/planar3r.yaml rate_hz 1000)


def read_urdf(path):
    """Link lengths (the x offsets after each joint, the tool's last) and the joint limits."""
    root = ET.parse(path).getroot()
    joints = root.findall("joint")
    offsets = [float(j.find("origin").get("xyz").split()[0]) for j in joints]
    limits = [(float(j.find("limit").get("lower")), float(j.find("limit").get("upper")))
              for j in joints if j.get("type") == "revolute"]
    # Joint i's origin is the offset of link i−1: lengths are the offsets of joints 2.., the tool.
    return np.array(offsets[1:]), np.array(limits)


class Arm:
    def __init__(self, urdf):
        self.lengths, self.limits = read_urdf(urdf)
        self.mid = self.limits.mean(axis=1)
        self.span = self.limits[:, 1] - self.limits[:, 0]
        self.n = len(self.lengths)

    def tip(self, q):
        phi = np.cumsum(q)
        return np.array([np.dot(self.lengths, np.cos(phi)), np.dot(self.lengths, np.sin(phi))])

    def jacobian(self, q):
        phi = np.cumsum(q)
        j = np.zeros((2, self.n))
        for k in range(self.n):
            j[0, k] = -np.dot(self.lengths[k:], np.sin(phi[k:]))
            j[1, k] = np.dot(self.lengths[k:], np.cos(phi[k:]))
        return j

    def w(self, q):
        j = self.jacobian(q)
        return math.sqrt(max(np.linalg.det(j @ j.T), 0.0))

    def w_limits(self, q):
        """Eq. 2.61."""
        return -np.sum(((q - self.mid) / self.span) ** 2) / (2 * self.n)

    def limit_distance(self, q):
        return float(np.min(np.minimum(q - self.limits[:, 0], self.limits[:, 1] - q)))

    def ik(self, p, phi, elbow):
        """The configuration with the tool at angle phi (3R, two equal inner links)."""
        l1, l2, l3 = self.lengths
        pw = p - l3 * np.array([math.cos(phi), math.sin(phi)])
        c2 = (pw @ pw - l1 * l1 - l2 * l2) / (2 * l1 * l2)
        if abs(c2) > 1:
            return None
        q2 = elbow * math.acos(c2)
        q1 = math.atan2(pw[1], pw[0]) - math.atan2(l2 * math.sin(q2), l1 + l2 * math.cos(q2))
        return np.array([q1, q2, phi - q1 - q2])

    def best_posture(self, p, phi0, elbow):
        """The tool angle near phi0 that maximises eq. 2.61 on the self-motion at tip p."""
        grid = phi0 + np.linspace(-1.5, 1.5, 3001)
        vals = [(self.w_limits(q), f) for f in grid if (q := self.ik(p, f, elbow)) is not None]
        lo, hi = max(vals)[1] - 2e-3, max(vals)[1] + 2e-3
        for _ in range(100):  # golden section on the bracket around the grid's best
            m1, m2 = hi - 0.618 * (hi - lo), lo + 0.618 * (hi - lo)
            if self.w_limits(self.ik(p, m1, elbow)) < self.w_limits(self.ik(p, m2, elbow)):
                lo = m1
            else:
                hi = m2
        return 0.5 * (lo + hi)

    def null_rate(self, q):
        """λ = n̂ᵀDn̂ at q."""
        _, _, vt = np.linalg.svd(self.jacobian(q))
        nhat = vt[-1]
        return float(nhat @ np.diag(1.0 / (self.n * self.span ** 2)) @ nhat)


def read_csv(path):
    rows = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    head = Path(path).read_text().split("\n", 1)[0].split(",")
    col = {c: i for i, c in enumerate(head)}
    return rows[:, col["t"]], rows[:, [col[f"q_joint{k}"] for k in (1, 2, 3)]]


def outcome(name, out):
    lines = (out / f"{name}.out").read_text().strip().splitlines()
    text, code = (lines[0] if len(lines) > 1 else ""), int(lines[-1])
    after = text.split(" after ")[1].split(" s")[0] if " after " in text else "–"
    return code, text, after


def line_table(arm, out):
    rows = ["| line, goal | criterion | outcome | time (s) | smallest w | smallest distance to a limit (rad) | largest path error (mm) | final error (mm) |",
            "|---|---|---|---|---|---|---|---|"]
    goals = {"A": (-1.587, -0.435), "B": (0.3, 0.9), "C": (2.0, -0.8)}
    results = {}
    for line, goal in goals.items():
        for crit in ["minnorm", "manipulability", "joint_limits", "both"]:
            name = f"line{line}_{crit}"
            if not (out / f"{name}.csv").exists():
                continue
            code, text, after = outcome(name, out)
            t, q = read_csv(out / f"{name}.csv")
            p0, g = arm.tip(q[0]), np.array(goal)
            d = (g - p0) / np.linalg.norm(g - p0)
            tips = np.array([arm.tip(x) for x in q])
            rel = tips - p0
            path = np.abs(rel[:, 0] * d[1] - rel[:, 1] * d[0]).max()
            w_min = min(arm.w(x) for x in q)
            lim = min(arm.limit_distance(x) for x in q)
            final = np.linalg.norm(tips[-1] - g)
            verdict = "reached" if code == 0 else text.split(":")[0][:60]
            results[name] = dict(code=code, w_min=w_min, lim=lim, path=path, final=final)
            rows.append(f"| {line} ({goal[0]}, {goal[1]}) | {crit} | {verdict} | {after} | {w_min:.4f} | {lim:.4f} | "
                        f"{path * 1e3:.3f} | {final * 1e3:.4f} |")
    return rows, results


def accelerations(log):
    """The controller's joint acceleration bounds, from its start-up log (min with 50 rad/s²,
    max_joint_acceleration's default)."""
    for line in Path(log).read_text().splitlines():
        if "kinematic_controller" in line and "accelerations the motors can keep" in line:
            values = line.rsplit("[", 1)[1].rstrip("]").split(",")
            return np.minimum(np.array([float(v) for v in values]), 50.0)
    raise SystemExit(f"{log}: no acceleration bounds logged")


def rate_limited(r, s0, a_max, v_max, steps):
    """The one-joint model: σ̇ asked −r·σ, changed by at most a_max·dt a period, |σ̇| ≤ v_max."""
    s, v, hist = s0, 0.0, []
    for _ in range(steps):
        v = float(np.clip(v + np.clip(-r * s - v, -a_max * DT, a_max * DT), -v_max, v_max))
        s += v * DT
        hist.append(s)
    return np.array(hist)


def model_verdict(s, t=None):
    """converges (within 1 % of its start), slow (one-signed, shrinking), or limit cycle."""
    if abs(s[-1]) < 0.01 * abs(s[0]):
        return "converges"
    tail = s[-500:]
    crossings = int(np.sum(np.diff(np.sign(tail)) != 0))
    return "slow" if crossings == 0 and abs(tail[-1]) < abs(tail[0]) else "limit cycle"


def onset(r_per_k0, s0, a_phi, v_phi, steps):
    """The smallest k0 at which the model's hold ends in a limit cycle (bisection)."""
    lo, hi = 1.0, 1e6
    for _ in range(40):
        mid = math.sqrt(lo * hi)
        if model_verdict(rate_limited(r_per_k0 * mid, s0, a_phi, v_phi, steps)) == "limit cycle":
            hi = mid
        else:
            lo = mid
    return hi


def sweep(arm, out):
    rows = ["| k0 (1/s) | r (1/s) | a = r·dt | step law | A_φ (rad/s²) | model | measured | time constant 1/r (s) | measured (s) | σ left after 2 s: model | measured | range of φ over the last 0.5 s (mrad) |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    runs = []
    for f in sorted(out.glob("hold_k0_*.csv"), key=lambda p: int(p.stem.split("_")[-1])):
        k0 = float(f.stem.split("_")[-1])
        t, q = read_csv(f)
        keep = t >= 0.0
        t, q = t[keep], q[keep]
        p = arm.tip(q[0])
        phi = q.sum(axis=1)
        elbow = 1.0 if q[0, 1] >= 0 else -1.0
        phi_opt = arm.best_posture(p, phi[0], elbow)
        h = 1e-4
        wq = [arm.w_limits(arm.ik(p, phi_opt + d, elbow)) for d in (-h, 0.0, h)]
        dq = (arm.ik(p, phi_opt + h, elbow) - arm.ik(p, phi_opt - h, elbow)) / (2 * h)
        r = -k0 * (wq[0] - 2 * wq[1] + wq[2]) / h**2 / float(dq @ dq)
        a = r * DT
        a_phi = float(np.min(accelerations(out / f"{f.stem}.log") / np.abs(dq)))
        v_phi = float(np.min(5.0 / np.abs(dq)))  # the URDF's 5 rad/s
        s = phi - phi_opt
        s0 = s[0]
        model = rate_limited(r, s0, a_phi, v_phi, len(t))
        tail = t > t[-1] - 0.5
        left, left_model = abs(s[-1] / s0), abs(model[-1] / s0)
        rng = float(np.ptp(phi[tail]))
        rng_model = float(np.ptp(model[-int(0.5 / DT):]))
        m = (np.abs(s) / abs(s0) < 0.9) & (np.abs(s) / abs(s0) > 1e-3)
        tau = -1.0 / np.polyfit(t[m], np.log(np.abs(s[m])), 1)[0] if m.sum() > 10 else float("nan")
        step = "monotone" if a < 1 else ("alternating" if a < 2 else "diverging")
        verdict = model_verdict(model)
        runs.append(dict(k0=k0, r=r, a=a, tau=tau, left=left, left_model=left_model, rng=rng,
                         rng_model=rng_model, verdict=verdict, s0=s0, a_phi=a_phi, v_phi=v_phi,
                         measured=model_verdict(s, t)))
        rows.append(f"| {k0:g} | {r:.2f} | {a:.4f} | {step} | {a_phi:.2f} | {verdict} | {runs[-1]['measured']} | "
                    f"{1 / r:.4f} | {tau:.4f} | {left_model:.3g} | {left:.3g} | {rng * 1e3:.3f} |")
    return rows, runs


def checks(runs):
    """The derived behaviour against the measured runs; (name, ok, detail)."""
    out = []
    for r in runs:
        if 1 / r["r"] > 0.05:
            # Far from both bounds the continuous law holds: 10 % for the servo's lag.
            out.append((f"k0 = {r['k0']:g}: time constant 1/r", abs(r["tau"] * r["r"] - 1) < 0.10,
                        f"{r['tau']:.4f} s against {1 / r['r']:.4f} s"))
        if r["verdict"] == "slow":
            out.append((f"k0 = {r['k0']:g}: slow, as the model", r["measured"] == "slow"
                        and abs(r["left"] - r["left_model"]) < 0.1,
                        f"σ left {r['left']:.3f} of its start (model {r['left_model']:.3f})"))
    # The onset of the limit cycle: the model's gain against the interval the runs bracket.
    converging = [r["k0"] for r in runs if r["measured"] == "converges"]
    cycling = [r["k0"] for r in runs if r["measured"] == "limit cycle"]
    if converging and cycling and runs:
        r0 = runs[0]
        k_model = onset(r0["r"] / r0["k0"], r0["s0"], r0["a_phi"], r0["v_phi"], 2000)
        lo, hi = max(converging), min(cycling)
        ok = lo < hi and lo / 2 < k_model < 2 * hi
        out.append(("the limit cycle's onset: the model's k0 within a factor 2 of the runs' bracket", ok,
                    f"model {k_model:.0f}/s; runs converge up to {lo:g}/s and cycle from {hi:g}/s"))
        # Every measured cycle lasts and is as wide as the model's (a factor 2).
        for r in runs:
            if r["measured"] == "limit cycle" and r["verdict"] == "limit cycle":
                out.append((f"k0 = {r['k0']:g}: the cycle as wide as the model's", 0.5 < r["rng"] / r["rng_model"] < 2.0,
                            f"φ over {r['rng'] * 1e3:.1f} mrad (model {r['rng_model'] * 1e3:.1f}) in the last 0.5 s"))
    else:
        out.append(("the sweep brackets the onset of the limit cycle", False, f"converging {converging}, cycling {cycling}"))
    return out


def main():
    out, urdf = Path(sys.argv[1]), sys.argv[2]
    arm = Arm(urdf)
    table, _ = line_table(arm, out)
    sweep_rows, runs = sweep(arm, out)
    results = checks(runs)
    text = ["# Seed 001's study, as measured", "", f"Robot {urdf}: lengths {arm.lengths.tolist()} m, "
            f"limits {arm.limits.tolist()} rad.", "", *table, "", *sweep_rows, ""]
    text += [f"- {'PASS' if ok else 'FAIL'} {name}: {detail}" for name, ok, detail in results]
    (out / "study.md").write_text("\n".join(text) + "\n")
    print("\n".join(text))
    return 0 if all(ok for _, ok, _ in results) and results else 1


if __name__ == "__main__":
    sys.exit(main())
