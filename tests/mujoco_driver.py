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
broadcaster does), takes the newest command of its --interface (Cyclone DDS) and steps the
physics through the period:
- position: std_msgs/Float64MultiArray on /forward_position_controller/commands, the servos'
  targets; the drives move their setpoint to each new target linearly across the period, as an
  industrial drive's fine interpolator does (a target that came late holds the arm for a period,
  and the next moves it twice as far); with --step they take it at once.
- velocity: the same type on /forward_velocity_controller/commands, joint speeds the drives
  hold until the next command (as forward_command_controller does) and integrate into their
  setpoint, their damping acting on the speed error.
- trajectory: trajectory_msgs/JointTrajectory on /joint_trajectory_controller/joint_trajectory,
  taken as joint_trajectory_controller (open_loop_control false) takes a new trajectory: at its
  first update, a cubic in position and speed from the measured state then to the first point
  at the header stamp (now if zero) + time_from_start, that point held after (a point already
  past is taken at once); on position interfaces.
It records one row per period into OUT.csv:
`t,commands,fx,fy,fz,normal,tool_x,tool_y,tool_z,answered,step` (host time, how many commands
arrived in the period before, the wrench in the base frame, the table's normal force, the tool
point, how long after the period before's state the newest command was sent, by its source
timestamp, and the largest joint step of the drives' target over the period, rad), until its standard input closes, and prints `mujoco_driver: running` once started.
With --late-every N the state of every Nth period is published --late-by s late (stamped at its
read as always, before the next period's): as a stalled writer or delivery, its command then
misses the driver's next period.
  mujoco_driver.py DOMAIN OUT.csv [--rate HZ] [--interface position|velocity|trajectory]
                   [--stiffness N_PER_M] [--damping NS_PER_M] [--step] [--from-desired]
                   [--late-every N] [--late-by S]"""
import argparse, csv, gc, os, sys, threading, time

import mujoco
import numpy as np
from cyclonedds.domain import DomainParticipant
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from peer_suite import ROOT, reliable  # noqa: E402
from ros_types import (Float64MultiArray, Header, JointState, JointTrajectory, Time, Vector3, Wrench,  # noqa: E402
                       WrenchStamped)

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
    kv = np.array([2.0 * inertia[j, j] * OMEGA for j in range(6)])
    return model, model.geom("tip").id, kv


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


def finite6(v):
    return len(v) == 6 and all(np.isfinite(v))


class PositionDrive:
    """forward_position: each period's target, reached across the period (or at once)."""
    topic, kind = "rt/forward_position_controller/commands", Float64MultiArray

    def __init__(self, q0, a):
        self.start, self.target, self.step = q0.copy(), q0.copy(), a.step

    def valid(self, m):
        return finite6(m.data)

    def period(self, newest, now, _q, _dq):
        self.start = self.target.copy()
        if newest is not None:
            self.target[:] = newest.data

    def setpoint_now(self):
        return self.target.copy()

    def target_end(self):
        return self.target

    def setpoint(self, k, substeps, t):
        if self.step:
            return self.target, 0.0
        return self.start + (self.target - self.start) * (k + 1) / substeps, 0.0


class VelocityDrive:
    """forward_velocity: the last speeds held and integrated into the setpoint."""
    topic, kind = "rt/forward_velocity_controller/commands", Float64MultiArray

    def __init__(self, q0, a):
        self.position, self.speed, self.seconds = q0.copy(), np.zeros(6), 1.0 / a.rate

    def valid(self, m):
        return finite6(m.data)

    def period(self, newest, now, _q, _dq):
        if newest is not None:
            self.speed[:] = newest.data

    def setpoint_now(self):
        return self.position.copy()

    def target_end(self):
        return self.position + self.speed * TIMESTEP * round(self.seconds / TIMESTEP)

    def setpoint(self, k, substeps, t):
        self.position += self.speed * TIMESTEP
        return self.position, self.speed


class TrajectoryDrive:
    """joint_trajectory: a cubic from the measured state at the first update to the first point."""
    topic, kind = "rt/joint_trajectory_controller/joint_trajectory", JointTrajectory

    def __init__(self, q0, a):
        self.p0, self.v0, self.p1, self.v1 = q0.copy(), np.zeros(6), q0.copy(), np.zeros(6)
        self.t0, self.t1, self.from_desired = 0.0, 0.0, a.from_desired

    def valid(self, m):
        if list(m.joint_names) != NAMES or not m.points:
            return False
        p = m.points[0]
        return finite6(p.positions) and (not p.velocities or finite6(p.velocities))

    def sample(self, t):
        if t >= self.t1:
            return self.p1.copy(), self.v1.copy()  # the last point, held
        h = self.t1 - self.t0
        s = (max(t, self.t0) - self.t0) / h
        h00, h10, h01, h11 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s, -2 * s**3 + 3 * s**2, s**3 - s**2
        pos = h00 * self.p0 + h10 * h * self.v0 + h01 * self.p1 + h11 * h * self.v1
        d00, d10, d01, d11 = 6 * s**2 - 6 * s, 3 * s**2 - 4 * s + 1, -6 * s**2 + 6 * s, 3 * s**2 - 2 * s
        return pos, (d00 * self.p0 + d10 * h * self.v0 + d01 * self.p1 + d11 * h * self.v1) / h

    def period(self, newest, now, q, dq):
        if newest is None:
            return
        self.p0, self.v0 = self.sample(now) if self.from_desired else (q.copy(), dq.copy())
        stamp = newest.header.stamp.sec + newest.header.stamp.nanosec * 1e-9
        point = newest.points[0]
        self.t0 = now
        self.t1 = (stamp if stamp > 0.0 else now) + point.time_from_start.sec + point.time_from_start.nanosec * 1e-9
        self.p1 = np.array(point.positions)
        self.v1 = np.array(point.velocities) if point.velocities else np.zeros(6)

    def setpoint(self, k, substeps, t):
        return self.sample(t)[0], 0.0

    def setpoint_now(self):
        return self.p1.copy()

    def target_end(self):
        return self.p1


DRIVES = {"position": PositionDrive, "velocity": VelocityDrive, "trajectory": TrajectoryDrive}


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
    ap.add_argument("--interface", choices=sorted(DRIVES), default="position")
    ap.add_argument("--from-desired", action="store_true")
    ap.add_argument("--late-every", type=int, default=0)
    ap.add_argument("--late-by", type=float, default=0.0039)
    a = ap.parse_args()
    model, tip, kv = build(a.stiffness, a.damping)
    data = mujoco.MjData(model)
    data.qpos[:] = Q0
    data.ctrl[:] = Q0
    drive = DRIVES[a.interface](Q0, a)
    mujoco.mj_forward(model, data)
    dp = DomainParticipant(a.domain)
    commands = DataReader(dp, Topic(dp, drive.topic, drive.kind), qos=reliable(100))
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
        state = JointState(header=header, name=NAMES, position=list(data.qpos), velocity=list(data.qvel), effort=[])
        wrench = WrenchStamped(header=Header(stamp=header.stamp, frame_id="tool0"),
                               wrench=Wrench(force=Vector3(*f_t), torque=Vector3(*m_t)))
        late = a.late_every and len(rows) % a.late_every == a.late_every - 1
        if not late:
            states.write(state)
            wrenches.write(wrench)
        published = time.time()
        got = [m for m in commands.take(N=100) if drive.valid(m)]
        sent = [m.sample_info.source_timestamp * 1e-9 - last_published for m in got]
        was = drive.setpoint_now()
        drive.period(got[-1] if got else None, published, np.array(data.qpos), np.array(data.qvel))
        step = float(np.max(np.abs(drive.target_end() - was)))
        rows.append([published, len(got), *force, force[2], *data.site("tool").xpos, max(sent) if sent else float("nan"), step])
        last_published = published
        for k in range(substeps):
            target, speed = drive.setpoint(k, substeps, published + (k + 1) * TIMESTEP)
            data.ctrl[:] = target
            # The drives hold gravity and Coriolis; a speed setpoint moves their damping's zero.
            data.qfrc_applied[:] = data.qfrc_bias + kv * speed
            mujoco.mj_step(model, data)
        if late:
            # Delivered late within the period (before the next one's, as a stalled writer's).
            time.sleep(max(0.0, deadline + a.late_by - time.monotonic()))
            states.write(state)
            wrenches.write(wrench)
        deadline += period
        pause = deadline - time.monotonic()
        if pause > 0:
            time.sleep(pause)
        elif pause < -0.5 * period:
            deadline = time.monotonic()  # late: the next period starts now, none is run twice
    with open(a.out, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["t", "commands", "fx", "fy", "fz", "normal", "tool_x", "tool_y", "tool_z", "answered", "step"])
        w.writerows([[repr(float(v)) for v in r] for r in rows])
    print(f"mujoco_driver: {len(rows)} periods written to {a.out}", file=sys.stderr, flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
