#!/usr/bin/env python3
"""Benchmark report: criterion medians of the core beside Pinocchio's Python binding, measured
in the same run on the same URDF (robots/panda.urdf). Prints one table; ratios are what to
compare on a shared, noisy machine."""
import json, os, platform, sys, timeit

root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
crit = os.path.join(root, "target", "criterion")


def median_ns(group, robot):
    # criterion stores group "a/b" as directory "a_b"
    path = os.path.join(crit, group.replace("/", "_"), robot, "new", "estimates.json")
    with open(path) as f:
        return json.load(f)["median"]["point_estimate"]


def pinocchio_ns():
    import numpy as np
    import pinocchio as pin
    model = pin.buildModelFromUrdf(os.path.join(root, "robots", "panda.urdf"))
    data = model.createData()
    q = np.array([0.05, -0.2, 0.1, -1.9, 0.05, 1.9, 0.6])
    v = np.zeros(model.nv)
    tip = model.getFrameId("panda_link8")
    jid = model.frames[tip].parentJoint

    def jac():
        pin.computeJointJacobians(model, data, q)
        return pin.getJointJacobian(model, data, jid, pin.LOCAL_WORLD_ALIGNED)

    out = {}
    for name, fn in [("jacobian", jac), ("fk", lambda: pin.forwardKinematics(model, data, q)),
                     ("rnea", lambda: pin.rnea(model, data, q, v, v)), ("crba", lambda: pin.crba(model, data, q))]:
        n = 20000
        runs = sorted(timeit.repeat(fn, number=n, repeat=7))
        out[name] = runs[len(runs) // 2] / n * 1e9
    return out, pin.__version__


def main():
    cpu = "unknown"
    try:
        with open("/proc/cpuinfo") as f:
            cpu = next(l.split(":", 1)[1].strip() for l in f if l.startswith("model name"))
    except (OSError, StopIteration):
        pass
    print(f"machine: {cpu}, {os.cpu_count()} cores, {platform.system()} {platform.release()}")
    robots = ["planar3r", "vp6242", "panda", "chain30"]
    groups = ["fk", "jacobian", "manipulability", "controller_step"]
    print("\ncriterion medians (ns)")
    print(f"{'group':<16}" + "".join(f"{r:>12}" for r in robots))
    for g in groups:
        print(f"{g:<16}" + "".join(f"{median_ns(g, r):>12.1f}" for r in robots))
    print("\ngrowth with joints (chain30 / panda, 30 vs 7 joints):")
    for g in groups:
        print(f"  {g:<16} x{median_ns(g, 'chain30') / median_ns(g, 'panda'):.1f}")
    try:
        pin_ns, ver = pinocchio_ns()
    except ImportError:
        print("\npinocchio not installed (pip install pin): no side-by-side comparison")
        return
    print("\ndynamics medians (ns)")
    print(f"{'group':<18}" + "".join(f"{r:>12}" for r in robots))
    for g in ["rnea", "crba", "forward"]:
        print(f"{g:<18}" + "".join(f"{median_ns('dynamics_' + g, r):>12.1f}" for r in robots))
    ours = median_ns("jacobian", "panda")
    print(f"\nPanda, same URDF, pinocchio {ver} through Python (median of 7 x 20000 calls):")
    print(f"  pinocchio computeJointJacobians + getJointJacobian: {pin_ns['jacobian']:.1f} ns")
    print(f"  pinocchio forwardKinematics: {pin_ns['fk']:.1f} ns")
    print(f"  ours fk+jacobian: {ours:.1f} ns  -> ratio pinocchio/ours = {pin_ns['jacobian'] / ours:.2f}")
    print(f"  pinocchio rnea {pin_ns['rnea']:.1f} ns, crba {pin_ns['crba']:.1f} ns; ours rnea {median_ns('dynamics_rnea', 'panda'):.1f} ns, crba {median_ns('dynamics_crba', 'panda'):.1f} ns")
    print(f"  ours controller_step: {median_ns('controller_step', 'panda'):.1f} ns (target < 2000 ns)")


if __name__ == "__main__":
    sys.exit(main())
