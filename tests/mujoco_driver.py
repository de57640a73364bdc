#!/usr/bin/env python3
"""The VP6242 in MuJoCo driven as a ros2_control position interface would drive it (issue 35
item 2): a physics engine nobody here wrote, in place of joint_servo.

The arm is robots/vp6242.urdf as MuJoCo reads it, each joint with the rotor inertia reflected
through its gear (Im/K² = 0.6 kg·m², config/vp6242.yaml's motors) and a stiff position servo
(a PD of natural frequency OMEGA on the joint's own inertia at the start, with gravity and
Coriolis compensated, as an industrial drive holds its joints). A sphere of radius 5 mm at the
tool point (tool0) and a table 5 mm under it at the start pose (friction 0.2) are the only
geometry; MuJoCo's soft contact sets the table's stiffness (--stiffness, N/m) and damping.

Every driver period (1/--rate s of the host's clock, as a real driver's update loop runs) it
does what ros2_control's loop does: reads the state and publishes /joint_states and /wrench
(the contact's force and moment on the tool at tool0, in the tool0 frame, as a wrist sensor's
broadcaster does), takes the newest forward_position command (std_msgs/Float64MultiArray on
/forward_position_controller/commands, Cyclone DDS) as the servos' targets, and steps the
physics through the period. It records one row per period into OUT.csv:
`t,commands,fx,fy,fz,normal,tool_x,tool_y,tool_z,answered` (host time, how many commands
arrived in the period before, the wrench in the base frame, the table's normal force, the tool
point, and how long after the period before's state the newest command was sent, by its source
timestamp), until its standard input closes, and prints `mujoco_driver: running` once started.
The drives move their setpoint to each new target linearly across the period, as an industrial
drive's fine interpolator does (a target that came late holds the arm for a period, and the next
moves it twice as far); with --step they take it at once.
  mujoco_driver.py DOMAIN OUT.csv [--rate HZ] [--stiffness N_PER_M] [--damping NS_PER_M] [--step]"""
import argparse, csv, gc, os, sys, threading, time

import mujoco
import numpy as np
from cyclonedds.domain import DomainParticipant
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from peer_suite import ROOT, reliable  # noqa: E402
from ros_types import Float64MultiArray, Header, JointState, Time, Vector3, Wrench, WrenchStamped  # noqa: E402

# The start of config/scenarios/seed_hybrid_polish.yaml: the tool straight down.
Q0 = np.array([0.0, 0.3, 1.6, 0.0, 1.2415926536, 0.0])
ARMATURE = 0.00006 / 0.01**2  # Im / K² of config/vp6242.yaml's motors (kg·m²)
OMEGA = 150.0  # the position servos' natural frequency (rad/s)
RADIUS, GAP = 0.005, 0.005  # the tool's sphere and its height over the table at Q0 (m)
TIMESTEP = 0.0005  # physics step (s)
IMPEDANCE = 0.9  # MuJoCo's constraint impedance d of the contact (its default)
NAMES = [f"joint{i}" for i in range(1, 7)]


def build(stiffness, damping):
    """The model: the URDF's arm, the servos, the tool's sphere and the table; and the sphere's
    geom id."""
    spec = mujoco.MjSpec.from_file(os.path.join(ROOT, "robots", "vp6242.urdf"))
    spec.option.timestep = TIMESTEP
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    # The elliptic friction cone: with the pyramidal one the normal force chattered between 10
    # and 12 N pressed at rest and the table came out 34 times stiffer than with this one.
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    for j in spec.joints:
        j.armature = ARMATURE
    link6 = spec.body("link6")
    link6.add_site(name="tool", pos=[0, 0, 0])
    probe = spec.compile()
    data = mujoco.MjData(probe)
    data.qpos[:] = Q0
    mujoco.mj_forward(probe, data)
    tool = data.site("tool").xpos.copy()
    inertia = np.zeros((probe.nv, probe.nv))
    mujoco.mj_fullM(probe, data, inertia)
    jac = np.zeros((3, probe.nv))
    mujoco.mj_jacSite(probe, data, jac, None, probe.site("tool").id)
    # MuJoCo's negative solref is a stiffness and damping of the contact's reference
    # acceleration; at rest its impedance d (solimp) leaves a penetration of (1 − d)·a/k, so per
    # unit of the arm's effective mass along the normal at the tool, 1/(J·M⁻¹·Jᵀ)_zz, this
    # gives N/m and N·s/m at the start pose (measured: 2.78e4 N/m for 2e4 asked, at 0.07 mm in).
    mass = 1.0 / (jac @ np.linalg.solve(inertia, jac.T))[2, 2]
    scale = (1.0 - IMPEDANCE) / mass
    contact = dict(contype=1, conaffinity=1, friction=[0.2, 0.005, 0.0001],
                   solref=[-stiffness * scale, -damping * scale], solimp=[IMPEDANCE, IMPEDANCE, 0.001, 0.5, 2])
    link6.add_geom(name="tip", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[RADIUS, 0, 0], mass=0.0, **contact)
    spec.worldbody.add_geom(name="table", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.3, 0.3, 0.01],
                            pos=[tool[0], tool[1], tool[2] - GAP - RADIUS - 0.01], **contact)
    for j in range(6):
        kp, kv = inertia[j, j] * OMEGA**2, 2.0 * inertia[j, j] * OMEGA
        a = spec.add_actuator(name=f"servo{j + 1}", target=NAMES[j], trntype=mujoco.mjtTrn.mjTRN_JOINT)
        a.gaintype, a.biastype = mujoco.mjtGain.mjGAIN_FIXED, mujoco.mjtBias.mjBIAS_AFFINE
        a.gainprm[0] = kp
        a.biasprm[0:3] = [0.0, -kp, -kv]
    model = spec.compile()
    return model, model.geom("tip").id


def contact_wrench(model, data, tip):
    """The table's force and moment on the tool (about the tool point), base frame."""
    force, moment, f6 = np.zeros(3), np.zeros(3), np.zeros(6)
    tool = data.site("tool").xpos
    for i in range(data.ncon):
        c = data.contact[i]
        if tip not in (c.geom1, c.geom2):
            continue
        mujoco.mj_contactForce(model, data, i, f6)
        frame = c.frame.reshape(3, 3)  # rows: the normal (from geom1 to geom2), two tangents
        f = frame.T @ f6[:3]
        f = -f if c.geom1 == tip else f  # on the tool
        force += f
        moment += np.cross(c.pos - tool, f)
    return force, moment


def take_commands(reader):
    return [m for m in reader.take(N=100) if len(m.data) == 6 and all(np.isfinite(m.data))]


def stamp_now():
    t = time.time()
    return Time(sec=int(t), nanosec=int((t % 1.0) * 1e9))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("domain", type=int)
    ap.add_argument("out")
    ap.add_argument("--rate", type=float, default=250.0)
    ap.add_argument("--stiffness", type=float, default=2e4)
    ap.add_argument("--damping", type=float, default=100.0)
    ap.add_argument("--step", action="store_true")
    a = ap.parse_args()
    model, tip = build(a.stiffness, a.damping)
    data = mujoco.MjData(model)
    data.qpos[:] = Q0
    data.ctrl[:] = Q0
    target = Q0.copy()
    mujoco.mj_forward(model, data)
    dp = DomainParticipant(a.domain)
    commands = DataReader(dp, Topic(dp, "rt/forward_position_controller/commands", Float64MultiArray), qos=reliable(100))
    states = DataWriter(dp, Topic(dp, "rt/joint_states", JointState), qos=reliable(10))
    wrenches = DataWriter(dp, Topic(dp, "rt/wrench", WrenchStamped), qos=reliable(10))
    closed = threading.Event()
    threading.Thread(target=lambda: (sys.stdin.read(), closed.set()), daemon=True).start()
    period = 1.0 / a.rate
    substeps = max(1, round(period / TIMESTEP))
    rows, deadline, last_published = [], time.monotonic(), time.time()
    print("mujoco_driver: running", flush=True)
    gc.disable()  # a collection in the loop stalled it for tens of milliseconds
    while not closed.is_set():
        # As ros2_control's loop: read (the state at the period's start, published at once, as
        # joint_state_broadcaster does), take the newest command, write it; the period then runs.
        force, moment = contact_wrench(model, data, tip)
        rot = data.site("tool").xmat.reshape(3, 3)
        f_t, m_t = rot.T @ force, rot.T @ moment
        header = Header(stamp=stamp_now(), frame_id="")
        states.write(JointState(header=header, name=NAMES, position=list(data.qpos), velocity=list(data.qvel), effort=[]))
        wrenches.write(WrenchStamped(header=Header(stamp=header.stamp, frame_id="tool0"),
                                     wrench=Wrench(force=Vector3(*f_t), torque=Vector3(*m_t))))
        published = time.time()
        got = take_commands(commands)
        sent = [m.sample_info.source_timestamp * 1e-9 - last_published for m in got]
        rows.append([published, len(got), *force, force[2], *data.site("tool").xpos, max(sent) if sent else float("nan")])
        last_published = published
        start = target.copy()
        if got:
            target[:] = got[-1].data
        for k in range(substeps):
            # The drives move their setpoint to the new target across the period (an
            # industrial drive's fine interpolator); with --step, at once.
            data.ctrl[:] = target if a.step else start + (target - start) * (k + 1) / substeps
            data.qfrc_applied[:] = data.qfrc_bias  # the drives hold gravity and Coriolis
            mujoco.mj_step(model, data)
        deadline += period
        pause = deadline - time.monotonic()
        if pause > 0:
            time.sleep(pause)
        elif pause < -0.5 * period:
            deadline = time.monotonic()  # late: the next period starts now, none is run twice
    with open(a.out, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["t", "commands", "fx", "fy", "fz", "normal", "tool_x", "tool_y", "tool_z", "answered"])
        w.writerows([[repr(float(v)) for v in r] for r in rows])
    print(f"mujoco_driver: {len(rows)} periods written to {a.out}", file=sys.stderr, flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
