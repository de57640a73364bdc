//! trajectory_generator: plans a quintic from the current state to each goal (straight line and
//! angle-axis orientation for poses, per joint for configurations) and streams the reference at
//! a fixed rate; a goal during motion re-plans from the current reference state. Every goal
//! gets exactly one end: reached, aborted (with the reason) or rejected (with the reason).
//!
//! Goals are checked before they move anything: finite values, unit quaternion, base frame,
//! inside the workspace, reachable with every joint inside its limits, and a trajectory within
//! the speed and acceleration limits (a fixed duration that needs more is rejected). A goal in
//! motion is aborted when the joint states or the kinematic controller go silent.
//!
//! Topics: sub `goal` (manipulator_msgs/Goal), `goal_pose` (geometry_msgs/PoseStamped),
//! `goal_joints` (sensor_msgs/JointState), `joint_states`, `controller_status`; pub
//! `reference/cartesian`, `reference/joint`, `goal_status` (manipulator_msgs/GoalStatus),
//! `generator_status` (manipulator_msgs/NodeStatus).

use std::time::Instant;

use manipulator_core::kinematics::{forward_kinematics, orientation_error, Frame, KinematicsData};
use manipulator_core::linalg::max_abs_difference;
use manipulator_core::planning::{
    check_cartesian_goal, effective_goal, plan_cartesian, plan_joint, reachable_within_limits, MotionLimits,
};
use manipulator_core::task::TaskSpace;
use manipulator_core::trajectory::{CartesianTrajectory, JointTrajectory, Sample};
use manipulator_core::RobotModel;
use manipulator_msgs::builtin_interfaces::Time;
use manipulator_msgs::geometry_msgs::{Accel, PoseStamped, Vector3};
use manipulator_msgs::manipulator_msgs::{CartesianReference, Goal, GoalStatus, JointReference, NodeStatus};
use manipulator_msgs::sensor_msgs::JointState;
use manipulator_msgs::std_msgs::Header;
use suite_ros::convert::{array_to_twist, by_joint_name, frame_from_pose, plausible, pose_from_frame};
use suite_ros::node::{answer_qos, goal_qos, reliable_qos, stream_qos, take_all, take_latest, NodeSetup, Throttle};
use suite_ros::status::StatusReporter;
use suite_ros::{fail, robot};

enum Motion {
    // Boxed: a Cartesian plan is several times the size of a joint one.
    Cartesian { traj: Box<CartesianTrajectory>, goal: Frame },
    Joint { traj: JointTrajectory, goal: Vec<f64> },
}

struct Active {
    id: u32,
    stamp: Time,
    motion: Motion,
    t0: Instant,
    last_status: Instant,
}

struct Tolerances {
    position: f64,
    orientation: f64,
    joint: f64,
    settle: f64,
}

/// Task-row errors of the measured tip against a goal pose: (position m, orientation rad).
fn pose_error(task: &TaskSpace, actual: &Frame, goal: &Frame) -> (f64, f64) {
    let ep = goal.pos - actual.pos;
    let eo = orientation_error(&goal.rot, &actual.rot);
    let (mut p2, mut o2) = (0.0, 0.0);
    for &r in task.rows() {
        if r < 3 {
            p2 += ep[r] * ep[r];
        } else {
            o2 += eo[r - 3] * eo[r - 3];
        }
    }
    (p2.sqrt(), o2.sqrt())
}

struct Generator {
    model: RobotModel,
    task: TaskSpace,
    limits: MotionLimits,
    kin: KinematicsData,
    next_id: u32,
    /// Reject Cartesian goals no configuration inside the joint limits reaches.
    check_reach: bool,
    reach_tolerance: f64,
}

impl Generator {
    /// Plans `goal` from the current state; Err is the rejection reason.
    fn plan(
        &mut self,
        goal: &Goal,
        active: Option<&Active>,
        q_meas: Option<&[f64]>,
        now: Instant,
    ) -> Result<Motion, String> {
        let d = goal.duration;
        if !(d.is_finite() && d >= 0.0) {
            return Err(format!("duration must be finite and >= 0 (0: from the speed limits), got {d}"));
        }
        let limits = MotionLimits { duration: d, ..self.limits };
        match goal.kind {
            Goal::POSE => {
                let frame = &goal.header.frame_id;
                let base = self.model.base_link.as_str();
                if !(frame.is_empty() || frame == base || frame.strip_prefix('/') == Some(base)) {
                    return Err(format!("frame_id '{frame}' is not the base link '{base}' (or empty)"));
                }
                let target = frame_from_pose(&goal.pose).map_err(|e| format!("goal pose: {e}"))?;
                let q = q_meas.ok_or("no joint_states received yet: the start state is unknown")?;
                let (start, twist, accel) = match active {
                    Some(Active { motion: Motion::Cartesian { traj, .. }, t0, .. }) => {
                        let s = traj.sample(now.duration_since(*t0).as_secs_f64());
                        (s.pose, s.twist, s.accel)
                    }
                    _ => {
                        forward_kinematics(&self.model, &mut self.kin, q);
                        (self.kin.tip, [0.0; 6], [0.0; 6])
                    }
                };
                let target = effective_goal(&self.task, &start, &target);
                check_cartesian_goal(&self.model, &target)?;
                if self.check_reach {
                    reachable_within_limits(&self.model, &self.task, q, &target, self.reach_tolerance).map_err(
                        |e| {
                            format!(
                                "not reachable with every joint inside its limits (closest {e:.4} on the task rows)"
                            )
                        },
                    )?;
                }
                let traj = plan_cartesian(&limits, &start, &twist, &accel, &target)?;
                Ok(Motion::Cartesian { traj: Box::new(traj), goal: target })
            }
            Goal::JOINTS => {
                let names: Vec<&str> = self.model.joint_names().collect();
                let qf = by_joint_name(&names, &goal.joint_names, &goal.joint_positions, "joint goal")?;
                let start: Vec<Sample> = match active {
                    Some(Active { motion: Motion::Joint { traj, .. }, t0, .. }) => {
                        let t = now.duration_since(*t0).as_secs_f64();
                        traj.joints.iter().map(|j| j.sample(t)).collect()
                    }
                    _ => q_meas
                        .ok_or("no joint_states received yet: the start state is unknown")?
                        .iter()
                        .map(|&p| Sample { p, v: 0.0, a: 0.0 })
                        .collect(),
                };
                let traj = plan_joint(&self.model, &limits, &start, &qf)?;
                Ok(Motion::Joint { traj, goal: qf })
            }
            k => Err(format!("unknown goal kind {k}")),
        }
    }
}

fn main() {
    let mut setup = NodeSetup::from_env("trajectory_generator").unwrap_or_else(|e| fail(e));
    let p = &mut setup.params;
    let model = robot::load_model(p).unwrap_or_else(|e| fail(e));
    let cfg = (|| -> Result<_, suite_ros::ParamError> {
        let (_, task) = robot::load_task(p)?;
        let pos = |v: f64| v > 0.0;
        let limits = MotionLimits {
            duration: p.f64_where("duration", 0.0, ">= 0 (s; 0 derives it from the speed limits)", |v| v >= 0.0)?,
            min_duration: p.f64_where("min_duration", 0.5, "> 0 (s)", pos)?,
            max_linear_speed: p.f64_where("max_linear_speed", 0.25, "> 0 (m/s)", pos)?,
            max_angular_speed: p.f64_where("max_angular_speed", 1.0, "> 0 (rad/s)", pos)?,
            max_linear_acceleration: p.f64_where("max_linear_acceleration", 1.0, "> 0 (m/s²)", pos)?,
            max_angular_acceleration: p.f64_where("max_angular_acceleration", 4.0, "> 0 (rad/s²)", pos)?,
            joint_speed_fraction: p.f64_where("joint_speed_fraction", 0.5, "in (0, 1]", |v| v > 0.0 && v <= 1.0)?,
            max_joint_acceleration: p.f64_where("max_joint_acceleration", 5.0, "> 0 (rad/s²)", pos)?,
        };
        let tol = Tolerances {
            position: p.f64_where("position_tolerance", 0.001, "> 0 (m)", pos)?,
            orientation: p.f64_where("orientation_tolerance", 0.01, "> 0 (rad)", pos)?,
            joint: p.f64_where("joint_tolerance", 0.001, "> 0 (rad)", pos)?,
            settle: p.f64_where("settle_timeout", 3.0, "> 0 (s)", pos)?,
        };
        let rate = p.f64_where("rate_hz", 1000.0, "in (0, 10000]", |v| v > 0.0 && v <= 10000.0)?;
        let state_timeout = p.f64_where("state_timeout", 0.5, "> 0 (s)", pos)?;
        let controller_timeout =
            p.f64_where("controller_timeout", 0.5, ">= 0 (s; 0: do not watch the controller)", |v| v >= 0.0)?;
        let check_reach = p.bool("check_reachability", true)?;
        Ok((task, limits, tol, rate, state_timeout, controller_timeout, check_reach))
    })();
    let (task, limits, tol, rate, state_timeout, controller_timeout, check_reach) = cfg.unwrap_or_else(|e| fail(e));
    let names: Vec<String> = model.joint_names().map(String::from).collect();
    let mut node = setup.create_node().unwrap_or_else(|e| fail(e));
    let goal_sub = node.subscription::<Goal>("goal", goal_qos()).unwrap_or_else(|e| fail(e));
    let pose_sub = node.subscription::<PoseStamped>("goal_pose", goal_qos()).unwrap_or_else(|e| fail(e));
    let joints_sub = node.subscription::<JointState>("goal_joints", goal_qos()).unwrap_or_else(|e| fail(e));
    let js_sub = node.subscription::<JointState>("joint_states", stream_qos()).unwrap_or_else(|e| fail(e));
    let cart_pub =
        node.publisher::<CartesianReference>("reference/cartesian", reliable_qos()).unwrap_or_else(|e| fail(e));
    let joint_pub = node.publisher::<JointReference>("reference/joint", reliable_qos()).unwrap_or_else(|e| fail(e));
    let status_pub = node.publisher::<GoalStatus>("goal_status", answer_qos()).unwrap_or_else(|e| fail(e));
    let controller_sub =
        node.subscription::<NodeStatus>("controller_status", reliable_qos()).unwrap_or_else(|e| fail(e));
    let mut health = StatusReporter::new(&mut node, "generator_status", 10.0).unwrap_or_else(|e| fail(e));
    log::info!("{} joints, {rate} Hz, task rows {:?}", model.nq(), task.rows());

    let name_refs: Vec<&str> = names.iter().map(String::as_str).collect();
    let reach_tolerance = tol.position.min(tol.orientation);
    let mut gen =
        Generator { kin: KinematicsData::new(&model), model, task, limits, next_id: 1, check_reach, reach_tolerance };
    // The controller counts as heard at start-up, so goals sent before its first status pass.
    let mut last_controller = Instant::now();
    let mut active: Option<Active> = None;
    let mut q_meas: Option<Vec<f64>> = None;
    let mut last_state: Option<Instant> = None;
    let mut incoming: Vec<Goal> = Vec::new();
    let (mut pose_in, mut joints_in) = (Vec::new(), Vec::new());
    let mut bad_input = Throttle::new(1.0);

    // Every answer carries its reason on goal_status; the log takes at most 20 a second, so a
    // flood of bad goals cannot flood /rosout.
    let mut answer_log = Throttle::new(0.05);
    let mut status = |id: u32, stamp: Time, state: u8, progress: f64, err: (f64, f64), reason: &str| {
        if state == GoalStatus::REJECTED || state == GoalStatus::ABORTED {
            if answer_log.ready() {
                let held = std::mem::take(&mut answer_log.suppressed);
                let more = if held > 0 { format!(" ({held} earlier answers not logged)") } else { String::new() };
                log::warn!("goal {id} {}: {reason}{more}", GoalStatus::state_name(state));
            }
        } else if state != GoalStatus::EXECUTING {
            log::info!("goal {id} {}", GoalStatus::state_name(state));
        }
        let _ = status_pub.publish(GoalStatus {
            header: Header { stamp: Time::now(), frame_id: String::new() },
            goal_stamp: stamp,
            goal_id: id,
            state,
            progress,
            position_error: err.0,
            orientation_error: err.1,
            reason: reason.to_string(),
        });
    };

    let (cycles, missed) = node.run_at(rate, |now| {
        if let Some(js) = take_latest(&js_sub) {
            match by_joint_name(&name_refs, &js.name, &js.position, "joint_states").and_then(|q| plausible(&gen.model, q)) {
                Ok(q) => {
                    q_meas = Some(q);
                    last_state = Some(now);
                }
                Err(e) if bad_input.ready() => log::error!("{e}"),
                Err(_) => {}
            }
        }
        let state_fresh = last_state.is_some_and(|t| now.duration_since(t).as_secs_f64() <= state_timeout);
        if take_latest(&controller_sub).is_some() {
            last_controller = now;
        }
        let controller_silent = controller_timeout > 0.0 && now.duration_since(last_controller).as_secs_f64() > controller_timeout;
        if !state_fresh {
            health.report(NodeStatus::STALE_INPUT, || format!("no joint_states for {state_timeout} s"));
        } else if controller_silent {
            health.report(NodeStatus::STALE_INPUT, || format!("no controller_status for {controller_timeout} s"));
        }
        health.tick(now);
        // Goals, in arrival order per topic; bounded per cycle so a flood cannot stall the loop.
        incoming.clear();
        take_all(&goal_sub, &mut incoming, 200);
        pose_in.clear();
        take_all(&pose_sub, &mut pose_in, 200);
        incoming.extend(pose_in.drain(..).map(|p: PoseStamped| Goal { header: p.header, kind: Goal::POSE, pose: p.pose, ..Default::default() }));
        joints_in.clear();
        take_all(&joints_sub, &mut joints_in, 200);
        incoming.extend(joints_in.drain(..).map(|j: JointState| Goal { header: j.header, kind: Goal::JOINTS, joint_names: j.name, joint_positions: j.position, ..Default::default() }));
        for goal in incoming.drain(..) {
            let id = gen.next_id;
            gen.next_id = gen.next_id.wrapping_add(1).max(1);
            let q = if state_fresh { q_meas.as_deref() } else { None };
            let planned = if controller_silent { Err(format!("kinematic_controller silent for {controller_timeout} s (no controller_status): not started or gone")) } else { gen.plan(&goal, active.as_ref(), q, now) };
            match planned {
                Ok(motion) => {
                    if let Some(old) = active.take() {
                        status(old.id, old.stamp, GoalStatus::ABORTED, 0.0, (f64::NAN, f64::NAN), &format!("preempted by goal {id}"));
                    }
                    status(id, goal.header.stamp, GoalStatus::ACCEPTED, 0.0, (f64::NAN, f64::NAN), "");
                    active = Some(Active { id, stamp: goal.header.stamp, motion, t0: now, last_status: now });
                }
                Err(reason) => status(id, goal.header.stamp, GoalStatus::REJECTED, 0.0, (f64::NAN, f64::NAN), &reason),
            }
        }
        let Some(a) = active.as_mut() else { return true };
        let t = now.duration_since(a.t0).as_secs_f64();
        let header = Header { stamp: Time::now(), frame_id: gen.model.base_link.clone() };
        let (duration, err) = match &a.motion {
            Motion::Cartesian { traj, goal } => {
                let s = traj.sample(t);
                let _ = cart_pub.publish(CartesianReference {
                    header,
                    pose: pose_from_frame(&s.pose),
                    twist: array_to_twist(&s.twist),
                    accel: Accel { linear: Vector3 { x: s.accel[0], y: s.accel[1], z: s.accel[2] }, angular: Vector3 { x: s.accel[3], y: s.accel[4], z: s.accel[5] } },
                    goal_id: a.id,
                });
                let err = q_meas.as_ref().map_or((f64::NAN, f64::NAN), |q| {
                    forward_kinematics(&gen.model, &mut gen.kin, q);
                    pose_error(&gen.task, &gen.kin.tip, goal)
                });
                (traj.duration(), err)
            }
            Motion::Joint { traj, goal } => {
                let n = goal.len();
                let (mut qr, mut qd, mut qdd) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
                traj.sample_into(t, &mut qr, &mut qd, &mut qdd);
                let _ = joint_pub.publish(JointReference { header, name: names.clone(), position: qr, velocity: qd, acceleration: qdd, goal_id: a.id, reference_stamp: Time::default() });
                let err = q_meas.as_ref().map_or(f64::NAN, |q| max_abs_difference(q, goal));
                (traj.duration(), (err, 0.0))
            }
        };
        let progress = (t / duration).min(1.0);
        let within = match a.motion {
            Motion::Cartesian { .. } => err.0 <= tol.position && err.1 <= tol.orientation,
            Motion::Joint { .. } => err.0 <= tol.joint,
        };
        if !state_fresh {
            status(a.id, a.stamp, GoalStatus::ABORTED, progress, err, &format!("no joint_states for {state_timeout} s: servo, driver or network gone"));
            active = None;
        } else if controller_silent {
            status(a.id, a.stamp, GoalStatus::ABORTED, progress, err, &format!("kinematic_controller silent for {controller_timeout} s (no controller_status): controller or network gone"));
            active = None;
        } else if t >= duration && within {
            status(a.id, a.stamp, GoalStatus::REACHED, 1.0, err, "");
            active = None;
        } else if t >= duration + tol.settle {
            status(a.id, a.stamp, GoalStatus::ABORTED, 1.0, err, &format!("not within tolerance {} s after the planned end (error {:.4} m, {:.4} rad)", tol.settle, err.0, err.1));
            active = None;
        } else if now.duration_since(a.last_status).as_secs_f64() >= 0.05 {
            a.last_status = now;
            status(a.id, a.stamp, GoalStatus::EXECUTING, progress, err, "");
        }
        true
    });
    log::info!(
        "stopped after {cycles} cycles, {missed} missed, longest cycle interval {:.1} ms",
        node.longest_interval_us() as f64 / 1e3
    );
}
