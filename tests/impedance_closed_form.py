#!/usr/bin/env python3
"""The closed form of seed 000's simplified impedance law, M_X·ë + D*·ė + K*·e = K_fd·F, for a
step push on the tool, written here with Pinocchio and numpy (none of the suite's code): M_X =
(J·M⁻¹·Jᵀ)⁻¹ at q from robots/<robot>.urdf, with each joint's rotor inertia Im/K² (the drives'
gearing) added to M's diagonal, J the tool frame's Jacobian (linear part at the tool point, base
axes). The low-speed law leaves the joints' viscous friction B uncompensated, which adds
J⁻ᵀ·B·J⁻¹ to D* (a square J). The linear system's response is taken from the eigenvectors of its
state matrix.

Usage: impedance_closed_form.py ROBOT ARMATURE VISCOUS 'q1 .. qn' 'K*(6)' 'D*(6)' 'K_fd(6)' 'F(6)'
(VISCOUS: the joints' uncompensated viscous friction, N·m·s/rad; 0 for a law that compensates it)
Prints: the steady deflection (6 values); the 2 % settling time of the component along F's
largest entry (s) and its peak (m); then that component every millisecond for 10 s."""
import os, sys

import numpy as np
import pinocchio as pin

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def main():
    robot, armature, viscous = sys.argv[1], float(sys.argv[2]), float(sys.argv[3])
    q, k, d, kfd, f = (np.array([float(v) for v in a.split()]) for a in sys.argv[4:9])
    model = pin.buildModelFromUrdf(os.path.join(ROOT, "robots", f"{robot}.urdf"))
    data = model.createData()
    tip = model.nframes - 1
    m = pin.crba(model, data, q)
    m = np.triu(m) + np.triu(m, 1).T + np.eye(model.nv) * armature
    pin.computeJointJacobians(model, data, q)
    pin.framesForwardKinematics(model, data, q)
    j = pin.getFrameJacobian(model, data, tip, pin.LOCAL_WORLD_ALIGNED)
    mx = np.linalg.inv(j @ np.linalg.solve(m, j.T))
    ji = np.linalg.inv(j)
    damping = np.diag(d) + ji.T @ (np.eye(model.nv) * viscous) @ ji
    # x' = A x + b with x = [e, ė]: ë = M_X⁻¹·(K_fd·F − D*·ė − K*·e).
    mi = np.linalg.inv(mx)
    a = np.block([[np.zeros((6, 6)), np.eye(6)], [-mi @ np.diag(k), -mi @ damping]])
    steady = np.linalg.solve(np.diag(k), kfd * f)
    x_ss = np.concatenate([steady, np.zeros(6)])
    lam, v = np.linalg.eig(a)
    c = np.linalg.solve(v, -x_ss)  # from rest at e = 0
    axis = int(np.argmax(np.abs(f)))
    t = np.arange(0.0, 20.0, 1e-4)
    y = np.real((v[axis] * c) @ np.exp(np.outer(lam, t))) + steady[axis]
    band = 0.02 * abs(steady[axis])
    out = np.nonzero(np.abs(y - steady[axis]) > band)[0]
    settling = t[out[-1]] if len(out) else 0.0
    print(" ".join(repr(float(s)) for s in steady))
    print(repr(float(settling)), repr(float(np.max(y) if steady[axis] > 0 else np.min(y))))
    print(" ".join(repr(float(v)) for v in y[: 100_000 : 10]))


if __name__ == "__main__":
    main()
