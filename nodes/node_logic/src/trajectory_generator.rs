//! The trajectory generator's behaviour: plan a quintic from the current state to each goal
//! (straight line and angle-axis orientation for poses, per joint for configurations), stream
//! the reference, and give every goal exactly one end — reached, aborted (with the reason) or
//! rejected (with the reason).
//!
//! - Goals are checked before they move anything: finite duration, base frame, a decodable
//!   pose or joint list, inside the workspace, reachable with every joint inside its limits, and
//!   a trajectory within the speed and acceleration limits (a fixed duration that needs more is
//!   rejected).
//! - A goal during motion re-plans from the current reference state; the running goal is
//!   aborted as preempted.
//! - A goal in motion is aborted when the joint states or the kinematic controller go silent,
//!   and no goal is accepted then. It is reached when the planned time is over and the measured
//!   arm is within tolerance, aborted when it is not `settle_timeout` later.
//! - A cancel (the MoveTo action's) ramps the time scale to 0 at `time_scale_rate`: the arm slows
//!   to rest on its planned path, the goal ends canceled, and the last reference (at rest) holds.

use manipulator_core::kinematics::{compute_jacobian, forward_kinematics, KinematicsData};
use manipulator_core::linalg::max_abs_difference;
use manipulator_core::manipulability::ManipulabilityWorkspace;
use manipulator_core::planning::{
    check_cartesian_goal, effective_goal, plan_cartesian, plan_joint, reachable_within_limits, MotionLimits,
};
use manipulator_core::spatial::Frame;
use manipulator_core::task::TaskSpace;
use manipulator_core::trajectory::{CartesianSample, CartesianTrajectory, JointTrajectory, Sample};
use manipulator_core::{RobotModel, Twist};
use nalgebra::Vector6;

use crate::status::{LogThrottle, Status, StatusCode, StatusLatch};
use crate::types::{GoalAnswer, GoalState, Stamp};

#[derive(Debug, Clone, PartialEq)]
pub struct GeneratorParams {
    pub task: TaskSpace,
    pub limits: MotionLimits,
    /// Reached when the tip is within these of the goal on the task rows (m, rad) ...
    pub position_tolerance: f64,
    pub orientation_tolerance: f64,
    /// ... or every joint within this of a joint goal (rad or m).
    pub joint_tolerance: f64,
    /// Aborted when not within tolerance this long (s) after the planned end.
    pub settle_timeout: f64,
    pub state_timeout: f64,
    /// Abort and reject when the controller's status is older than this (s); 0: not watched.
    pub controller_timeout: f64,
    /// Reject Cartesian goals that no configuration inside the joint limits reaches.
    pub check_reachability: bool,
    pub status_rate_hz: f64,
    /// Interval between two progress answers of the running goal (s).
    pub feedback_period: f64,
    /// Largest rate of change of the time scale (1/s): how fast the motion may slow down to
    /// follow the controller's time scale, and speed up again after.
    pub time_scale_rate: f64,
}

/// What a goal asks for, decoded by the node (a part it could not decode is `Err(reason)`).
#[derive(Debug, Clone, PartialEq)]
pub enum GoalTarget {
    /// A tip pose in frame `frame_id` (empty, the base link, or "/" + the base link); with
    /// `joint_space` reached by a joint quintic to a configuration solved for it (seed 000
    /// §5.1), not along a straight line.
    Pose { frame_id: String, pose: Result<Frame, String>, joint_space: bool },
    /// A configuration in the model's joint order.
    Joints(Result<Vec<f64>, String>),
    /// A kind the node does not know.
    Unknown(u8),
}

#[derive(Debug, Clone, PartialEq)]
pub struct GoalRequest {
    pub stamp: Stamp,
    /// The sender's own key, echoed in every answer (0 for the goal topics; the action server
    /// numbers its goals with it).
    pub tag: u64,
    pub target: GoalTarget,
    /// Seconds; 0 derives the duration from the limits.
    pub duration: f64,
    /// The reachability check's verdict when it ran off the loop ([`check_reachability`] on a
    /// worker thread), with the configuration that reaches the pose; `None`: the generator runs
    /// the check itself when it plans the goal.
    pub reachability: Option<Result<Vec<f64>, String>>,
}

/// The expensive part of accepting a Cartesian goal, as a pure function for a worker thread:
/// whether some configuration inside the joint limits reaches the goal on the task rows (damped
/// least squares, up to hundreds of iterations: milliseconds on a 7-joint arm), from the
/// measured `q`. `None` when the goal has no such check (a joint goal, a malformed or foreign
/// pose, the check switched off, no measured state yet): the generator's own checks then decide.
/// The rows outside the task do not enter the check, so its verdict holds for whichever start
/// state the goal is planned from.
pub fn check_reachability(
    model: &RobotModel,
    params: &GeneratorParams,
    q: Option<&[f64]>,
    goal: &GoalRequest,
) -> Option<Result<Vec<f64>, String>> {
    // A joint-space goal needs the configuration whether or not the check is on.
    let (GoalTarget::Pose { pose: Ok(target), joint_space, .. }, Some(q)) = (&goal.target, q) else {
        return None;
    };
    if !(params.check_reachability || *joint_space) {
        return None;
    }
    let mut kin = KinematicsData::new(model);
    forward_kinematics(model, &mut kin, q);
    let target = effective_goal(&params.task, &kin.tip, target);
    check_cartesian_goal(model, &target).ok()?;
    Some(reachability_verdict(model, params, q, &target))
}

fn reachability_verdict(
    model: &RobotModel,
    params: &GeneratorParams,
    q: &[f64],
    target: &Frame,
) -> Result<Vec<f64>, String> {
    let tol = params.position_tolerance.min(params.orientation_tolerance);
    reachable_within_limits(model, &params.task, q, target, tol)
        .map_err(|e| format!("not reachable with every joint inside its limits (closest {e:.4} on the task rows)"))
}

/// This cycle's reference sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Reference<'a> {
    Cartesian(&'a CartesianSample),
    Joint { position: &'a [f64], velocity: &'a [f64], acceleration: &'a [f64] },
}

#[derive(Debug)]
pub struct GeneratorOutput<'a> {
    /// Answers in the order they happened; the node publishes each.
    pub answers: &'a [GoalAnswer],
    /// The reference of the running goal and its id.
    pub reference: Option<(Reference<'a>, u32)>,
    /// The running motion's time scale (1 without one).
    pub time_scale: f64,
    pub status: Option<Status>,
    /// No goal runs: nothing is streamed until a goal arrives, so the node may cycle at its
    /// idle rate (the watchdogs and the status are in seconds, not cycles).
    pub idle: bool,
}

#[derive(Debug, Default)]
pub struct GeneratorInput {
    pub joint_state: Option<Result<Vec<f64>, String>>,
    /// A controller_status message arrived since the last cycle.
    pub controller_heard: bool,
    /// The newest servo_status since the last cycle: whether it says stale input, and its text
    /// (none from a real driver, which publishes no servo_status).
    pub servo_status: Option<(bool, String)>,
    /// Goals in arrival order.
    pub goals: Vec<GoalRequest>,
    /// The controller's time scale, when one arrived since the last cycle.
    pub time_scale: Option<f64>,
    /// The controller's force goal, when a force_status arrived since the last cycle.
    pub force_axes: Option<ForceAxes>,
    /// Cancel this goal (an id of [`GoalAnswer`]) if it is the running one.
    pub cancel: Option<u32>,
}

/// What the controller's force_status says of its force goal: while one runs, a Cartesian goal
/// is judged on the position-controlled axes of its task frame only (the force loop moves the
/// tool along the others, off the planned path by design).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ForceAxes {
    /// The task frame {T} in the base frame.
    pub frame: nalgebra::Matrix3<f64>,
    /// x, y, z, rx, ry, rz of {T}: true = position controlled.
    pub position_axes: [bool; 6],
    /// Whether a force goal runs (seeking contact or in contact).
    pub running: bool,
}

enum Motion {
    // Boxed: a Cartesian plan is several times the size of a joint one.
    Cartesian {
        traj: Box<CartesianTrajectory>,
        goal: Frame,
    },
    /// `pose`: a Cartesian goal reached in joint space, judged on the task rows.
    Joint {
        traj: JointTrajectory,
        goal: Vec<f64>,
        pose: Option<Frame>,
    },
}

/// Where a running goal is on its way (no goal: the generator's `active` is `None`).
#[derive(Debug, Clone, Copy, PartialEq)]
enum Phase {
    /// Along its plan, τ before the planned duration.
    Moving,
    /// A cancel came: the time scale ramps to 0 at `rate` (1/s) and the goal ends canceled at
    /// rest on its path.
    Canceling { rate: f64 },
    /// τ reached the planned duration at node time `since`: reached once within tolerance,
    /// aborted if not within `settle_timeout`.
    Settling { since: f64 },
}

struct Active {
    id: u32,
    stamp: Stamp,
    tag: u64,
    phase: Phase,
    /// The smallest time scale since the last executing answer (which reports it, so a short
    /// slow-down between two answers is not missed).
    slowest: f64,
    motion: Motion,
    last_feedback: f64,
    /// The motion's own time τ (s): it advances by scale·dt, so a slowed motion stays on its
    /// path and arrives late.
    tau: f64,
    scale: f64,
    /// dscale/dt of the last step, for the reference's acceleration.
    scale_rate: f64,
    last_step: f64,
    /// Since when the time scale has been (almost) zero.
    halted_since: Option<f64>,
}

/// What servo_status has said of the servo's commands.
enum ServoFeed {
    /// Not yet had one: a servo that has not (a secured start's handshakes take seconds) has
    /// lost none.
    Unfed,
    Fed,
    /// Stale input since `since`, after it had been fed, with the servo's text.
    Stale {
        since: f64,
        text: String,
    },
}

impl ServoFeed {
    /// (since, text) once the servo has been stale for at least `timeout` s.
    fn stale_for(&self, now: f64, timeout: f64) -> Option<(f64, &str)> {
        match self {
            ServoFeed::Stale { since, text } if now - since >= timeout => Some((*since, text)),
            _ => None,
        }
    }
}

/// What this cycle's inputs say of the suite around the generator.
#[derive(Debug, Clone, Copy)]
struct Health {
    state_fresh: bool,
    /// No controller_status for `controller_timeout`.
    controller_silent: bool,
    /// The controller's running force goal, while it reports one.
    force: Option<ForceAxes>,
}

/// 1/s: how fast the time scale approaches the controller's (within `time_scale_rate`).
const TIME_SCALE_GAIN: f64 = 50.0;
/// The time scale below which a motion counts as halted.
const HALTED: f64 = 1e-3;
/// A controller time scale older than this (s) is not followed (the motion speeds up again).
const SCALE_TIMEOUT: f64 = 0.05;

pub struct TrajectoryGenerator {
    params: GeneratorParams,
    model: RobotModel,
    kin: KinematicsData,
    manip: ManipulabilityWorkspace,
    next_id: u32,
    active: Option<Active>,
    q_meas: Option<Vec<f64>>,
    last_state: Option<f64>,
    last_controller: f64,
    servo: ServoFeed,
    /// The controller's last time scale and when it arrived.
    controller_scale: (f64, f64),
    /// The controller's last force_status and when it came.
    force_axes: Option<(f64, ForceAxes)>,
    answers: Vec<GoalAnswer>,
    cart_sample: CartesianSample,
    joint_sample: [Vec<f64>; 3],
    bad_input: LogThrottle,
    answer_log: LogThrottle,
    status: StatusLatch,
}

const NO_ERROR: (f64, f64) = (f64::NAN, f64::NAN);

const UNKNOWN_START: &str = "no joint_states received yet: the start state is unknown (the servo or driver not \
                             started, or a secured suite's handshakes still running: send_goal waits for this node's status)";

impl TrajectoryGenerator {
    /// `now` is the node time at start-up: the controller counts as heard then, so goals sent
    /// before its first status pass. The parameters are the declared ones, already checked.
    pub fn new(model: &RobotModel, params: GeneratorParams, now: f64) -> Self {
        let n = model.nq();
        TrajectoryGenerator {
            status: StatusLatch::new(params.status_rate_hz),
            manip: ManipulabilityWorkspace::new(model, params.task),
            params,
            model: model.clone(),
            kin: KinematicsData::new(model),
            next_id: 1,
            active: None,
            q_meas: None,
            last_state: None,
            last_controller: now,
            servo: ServoFeed::Unfed,
            controller_scale: (1.0, f64::NEG_INFINITY),
            force_axes: None,
            answers: Vec::new(),
            cart_sample: CartesianSample { pose: Frame::identity(), twist: Twist::zeros(), accel: Vector6::zeros() },
            joint_sample: [vec![0.0; n], vec![0.0; n], vec![0.0; n]],
            bad_input: LogThrottle::new(1.0),
            // Every answer carries its reason; the log takes at most 20 a second, so a flood of
            // bad goals cannot flood /rosout.
            answer_log: LogThrottle::new(0.05),
        }
    }

    /// New limits, tolerances and timeouts at run time: the next goal is planned with them and
    /// the running one judged by them from the next step.
    pub fn set_params(&mut self, params: GeneratorParams) {
        self.params = params;
    }

    /// The last measured configuration (for [`check_reachability`] off the loop).
    pub fn measured(&self) -> Option<&[f64]> {
        self.q_meas.as_deref()
    }

    /// Is a goal running?
    pub fn active_goal(&self) -> Option<u32> {
        self.active.as_ref().map(|a| a.id)
    }

    fn answer(&mut self, now: f64, a: GoalAnswer) {
        match a.state {
            GoalState::Rejected | GoalState::Aborted => {
                if self.answer_log.ready(now) {
                    let held = std::mem::take(&mut self.answer_log.suppressed);
                    let more = if held > 0 { format!(" ({held} earlier answers not logged)") } else { String::new() };
                    log::warn!("goal {} {}: {}{more}", a.id, a.state.name(), a.reason);
                }
            }
            GoalState::Executing => {}
            _ => log::info!("goal {} {}", a.id, a.state.name()),
        }
        self.answers.push(a);
    }

    /// One cycle at node time `now` (s).
    pub fn step(&mut self, now: f64, mut input: GeneratorInput) -> GeneratorOutput<'_> {
        self.answers.clear();
        let health = self.take_inputs(now, &mut input);
        let status = self.status.due(now);
        self.start_goals(now, std::mem::take(&mut input.goals), health);
        let Some(mut a) = self.active.take() else {
            return GeneratorOutput { answers: &self.answers, reference: None, time_scale: 1.0, status, idle: true };
        };
        if input.cancel == Some(a.id) {
            self.cancel(&mut a);
        }
        self.advance_time(&mut a, now);
        let (duration, err) = self.sample(&a, health.force);
        if a.phase == Phase::Moving && a.tau >= duration {
            a.phase = Phase::Settling { since: now };
        }
        a.halted_since = if a.scale < HALTED { a.halted_since.or(Some(now)) } else { None };
        a.slowest = a.slowest.min(a.scale);
        let progress = (a.tau / duration).min(1.0);
        let (id, scale, is_cartesian) = (a.id, a.scale, matches!(a.motion, Motion::Cartesian { .. }));
        match self.verdict(now, &a, health, duration, err) {
            Some((state, progress, reason)) => {
                let manipulability = self.measured_manipulability();
                let (stamp, tag) = (a.stamp, a.tag);
                let answer = GoalAnswer {
                    id,
                    stamp,
                    tag,
                    state,
                    progress,
                    error: err,
                    time_scale: scale,
                    reason,
                    manipulability,
                };
                self.answer(now, answer);
            }
            None => {
                self.feed_back(now, &mut a, progress, err);
                self.active = Some(a);
            }
        }
        // The reference of this cycle goes out even on the cycle the goal ends (the last sample
        // is the goal itself).
        let reference = if is_cartesian {
            Reference::Cartesian(&self.cart_sample)
        } else {
            let [q, qd, qdd] = &self.joint_sample;
            Reference::Joint { position: q, velocity: qd, acceleration: qdd }
        };
        GeneratorOutput {
            answers: &self.answers,
            reference: Some((reference, id)),
            time_scale: scale,
            status,
            idle: false,
        }
    }

    /// Takes this cycle's measurements and the other nodes' reports (all but the goals and the
    /// cancel) and says whether the suite around the generator can carry a goal.
    fn take_inputs(&mut self, now: f64, input: &mut GeneratorInput) -> Health {
        let p = &self.params;
        match input.joint_state.take() {
            Some(Ok(q)) => {
                self.q_meas = Some(q);
                self.last_state = Some(now);
            }
            Some(Err(e)) if self.bad_input.ready(now) => log::error!("{e}"),
            _ => {}
        }
        let state_fresh = self.last_state.is_some_and(|t| now - t <= p.state_timeout);
        if input.controller_heard {
            self.last_controller = now;
        }
        match (input.servo_status.take(), &self.servo) {
            (Some((false, _)), _) => self.servo = ServoFeed::Fed,
            (Some((true, text)), ServoFeed::Fed) => self.servo = ServoFeed::Stale { since: now, text },
            _ => {}
        }
        if let Some(sc) = input.time_scale.filter(|v| v.is_finite()) {
            self.controller_scale = (sc.clamp(0.0, 1.0), now);
        }
        if let Some(f) = input.force_axes {
            self.force_axes = Some((now, f));
        }
        // The controller reports a running force goal every 50 ms: silent for state_timeout, it
        // is not counted on.
        let force = self.force_axes.filter(|(t, f)| f.running && now - t <= p.state_timeout).map(|f| f.1);
        let controller_silent = p.controller_timeout > 0.0 && now - self.last_controller > p.controller_timeout;
        if !state_fresh {
            self.status.report(StatusCode::StaleInput, || format!("no joint_states for {} s", p.state_timeout));
        } else if controller_silent {
            self.status
                .report(StatusCode::StaleInput, || format!("no controller_status for {} s", p.controller_timeout));
        }
        Health { state_fresh, controller_silent, force }
    }

    /// Plans each new goal in arrival order: accepted (preempting the running one) or rejected.
    fn start_goals(&mut self, now: f64, goals: Vec<GoalRequest>, health: Health) {
        // A goal arriving mid-motion is planned from the running reference at this step's time,
        // not the last step's: else the first sample repeats the last pose at full speed.
        if !goals.is_empty() {
            if let Some(mut a) = self.active.take() {
                self.advance_time(&mut a, now);
                self.active = Some(a);
            }
        }
        for goal in goals {
            let id = self.next_id;
            self.next_id = self.next_id.wrapping_add(1).max(1);
            let planned = if health.controller_silent {
                Err(format!(
                    "kinematic_controller silent for {} s (no controller_status): not started or gone",
                    self.params.controller_timeout
                ))
            } else {
                let q = if health.state_fresh { self.q_meas.clone() } else { None };
                self.plan(&goal, q.as_deref())
            };
            match planned {
                Ok(motion) => self.start(now, id, &goal, motion),
                Err(reason) => {
                    let answer = GoalAnswer::at_start(id, goal.stamp, goal.tag, GoalState::Rejected, 1.0, reason);
                    self.answer(now, answer);
                }
            }
        }
    }

    /// Goal `id` becomes the running one; a goal still running is aborted as preempted.
    fn start(&mut self, now: f64, id: u32, goal: &GoalRequest, motion: Motion) {
        if let Some(old) = self.active.take() {
            let reason = format!("preempted by goal {id}");
            self.answer(now, GoalAnswer::at_start(old.id, old.stamp, old.tag, GoalState::Aborted, old.scale, reason));
        }
        self.answer(now, GoalAnswer::at_start(id, goal.stamp, goal.tag, GoalState::Accepted, 1.0, String::new()));
        self.active = Some(Active {
            id,
            stamp: goal.stamp,
            tag: goal.tag,
            phase: Phase::Moving,
            slowest: 1.0,
            motion,
            last_feedback: now,
            tau: 0.0,
            scale: 1.0,
            scale_rate: 0.0,
            last_step: now,
            halted_since: None,
        });
    }

    /// This cycle's reference sample at the motion's time (into `cart_sample` or
    /// `joint_sample`), and the goal's duration and measured error (on the position-controlled
    /// axes only while a force goal runs).
    fn sample(&mut self, a: &Active, force: Option<ForceAxes>) -> (f64, (f64, f64)) {
        let (t, scale, rate) = (a.tau, a.scale, a.scale_rate);
        let task = self.params.task;
        match &a.motion {
            Motion::Cartesian { traj, goal } => {
                self.cart_sample = scaled(traj.sample(t), scale, rate);
                let err = self.q_meas.as_ref().map_or(NO_ERROR, |q| {
                    forward_kinematics(&self.model, &mut self.kin, q);
                    let mut e = task.error(goal, &self.kin.tip);
                    if let Some(f) = &force {
                        position_axes_only(&mut e, f);
                    }
                    task.error_norms(&e)
                });
                (traj.duration(), err)
            }
            Motion::Joint { traj, goal, pose } => {
                let [q, qd, qdd] = &mut self.joint_sample;
                traj.sample_into(t, q, qd, qdd);
                for i in 0..qd.len() {
                    qdd[i] = qdd[i] * scale * scale + qd[i] * rate;
                    qd[i] *= scale;
                }
                let err = match (self.q_meas.as_ref(), pose) {
                    (None, _) => NO_ERROR,
                    (Some(q), None) => (max_abs_difference(q, goal), 0.0),
                    (Some(q), Some(pose)) => {
                        forward_kinematics(&self.model, &mut self.kin, q);
                        task.error_norms(&task.error(pose, &self.kin.tip))
                    }
                };
                (traj.duration(), err)
            }
        }
    }

    /// How the running goal ends this cycle, if it does: its state, progress and reason. The
    /// suite's failures come first, then reaching the goal, a cancel at rest, a halt and the
    /// settle timeout.
    fn verdict(
        &self,
        now: f64,
        a: &Active,
        health: Health,
        duration: f64,
        err: (f64, f64),
    ) -> Option<(GoalState, f64, String)> {
        let p = &self.params;
        let progress = (a.tau / duration).min(1.0);
        let within = match a.motion {
            Motion::Joint { pose: None, .. } => err.0 <= p.joint_tolerance,
            _ => err.0 <= p.position_tolerance && err.1 <= p.orientation_tolerance,
        };
        let aborted = |reason: String| Some((GoalState::Aborted, progress, reason));
        if !health.state_fresh {
            return aborted(format!("no joint_states for {} s: servo, driver or network gone", p.state_timeout));
        }
        if health.controller_silent {
            return aborted(format!(
                "kinematic_controller silent for {} s (no controller_status): controller or network gone",
                p.controller_timeout
            ));
        }
        if let Some((since, text)) = self.servo.stale_for(now, p.state_timeout) {
            // Commands lost on their way to the servo while its joint_states still arrive: said
            // at once, instead of as the arm falling behind seconds later.
            return aborted(format!(
                "joint_servo without joint_command for {:.1} s ('{text}'): the controller's output or the link to the servo is gone",
                now - since
            ));
        }
        if a.tau >= duration && within {
            return Some((GoalState::Reached, 1.0, String::new()));
        }
        let canceling = matches!(a.phase, Phase::Canceling { .. });
        if canceling && a.scale == 0.0 {
            return Some((GoalState::Canceled, progress, format!("at rest on the path at progress {progress:.3}")));
        }
        if let Some(since) = a.halted_since.filter(|s| !canceling && now - s >= p.settle_timeout) {
            return aborted(format!(
                "halted: the controller's time scale has been 0 for {:.1} s (joint limits or a singularity in the way)",
                now - since
            ));
        }
        if matches!(a.phase, Phase::Settling { since } if now - since >= p.settle_timeout) {
            let reason = format!(
                "not within tolerance {} s after the planned end (error {:.4} m, {:.4} rad)",
                p.settle_timeout, err.0, err.1
            );
            return Some((GoalState::Aborted, 1.0, reason));
        }
        None
    }

    /// An executing answer every `feedback_period`, with the slowest time scale since the last.
    fn feed_back(&mut self, now: f64, a: &mut Active, progress: f64, err: (f64, f64)) {
        if now - a.last_feedback < self.params.feedback_period {
            return;
        }
        a.last_feedback = now;
        let slowest = std::mem::replace(&mut a.slowest, a.scale);
        let manipulability = self.measured_manipulability();
        let (id, stamp, tag) = (a.id, a.stamp, a.tag);
        let answer = GoalAnswer {
            id,
            stamp,
            tag,
            state: GoalState::Executing,
            progress,
            error: err,
            time_scale: slowest,
            reason: String::new(),
            manipulability,
        };
        self.answer(now, answer);
    }

    /// Advances the motion's time: the scale follows the controller's (slowed to scale ×
    /// the controller's share while the controller cannot follow all of the reference, back
    /// toward 1 when it can), changing by at most `time_scale_rate`·dt per step.
    fn advance_time(&self, a: &mut Active, now: f64) {
        let dt = (now - a.last_step).max(0.0);
        if dt == 0.0 {
            return; // already advanced to now (a goal arrived this step): keep the rate
        }
        a.last_step = now;
        let (sc, at) = self.controller_scale;
        let target = if now - at <= SCALE_TIMEOUT && sc < 1.0 - 1e-9 { a.scale * sc } else { 1.0 };
        // First order toward the target (time constant 1/TIME_SCALE_GAIN), rate-bounded: the
        // change follows the size of the controller's shortfall instead of always the bound.
        let step = self.params.time_scale_rate * dt;
        let change = if let Phase::Canceling { rate } = a.phase {
            // A cancel ramps straight down, so the arm is at rest within scale / rate seconds.
            -rate * dt
        } else {
            ((target - a.scale) * (TIME_SCALE_GAIN * dt).min(1.0)).clamp(-step, step)
        };
        let next = (a.scale + change).clamp(0.0, 1.0);
        a.scale_rate = (next - a.scale) / dt;
        a.scale = next;
        a.tau += next * dt;
    }

    /// A cancel of the running goal (again while canceling: nothing changes): the time scale
    /// ramps to rest on the path, also after the planned end.
    fn cancel(&self, a: &mut Active) {
        if matches!(a.phase, Phase::Canceling { .. }) {
            return;
        }
        let rate = self.cancel_rate(a);
        log::info!("goal {} canceling: slowing to rest on its path in {:.3} s", a.id, a.scale / rate);
        a.phase = Phase::Canceling { rate };
    }

    /// The cancel's ramp rate of the time scale: `time_scale_rate`, or slower where the stop's
    /// added deceleration ṡ·(planned speed) would pass the motion's acceleration limit (per joint
    /// for joint motions, linear and angular for Cartesian ones), from this cycle's speeds. The
    /// reference's acceleration during the stop is then at most the plan's own plus that limit.
    fn cancel_rate(&self, a: &Active) -> f64 {
        let l = &self.params.limits;
        let s = a.scale.max(1e-3);
        let need = match a.motion {
            Motion::Joint { .. } => {
                self.joint_sample[1].iter().map(|v| v.abs() / s).fold(0.0, f64::max) / l.max_joint_acceleration
            }
            Motion::Cartesian { .. } => {
                let t = &self.cart_sample.twist;
                let (v, w) =
                    (nalgebra::Vector3::new(t[0], t[1], t[2]).norm(), nalgebra::Vector3::new(t[3], t[4], t[5]).norm());
                (v / s / l.max_linear_acceleration).max(w / s / l.max_angular_acceleration)
            }
        };
        // need: seconds the stop takes at the limit from a scale of 1.
        if need * self.params.time_scale_rate > 1.0 {
            1.0 / need
        } else {
            self.params.time_scale_rate
        }
    }

    /// w at the measured configuration (NaN before any joint state).
    fn measured_manipulability(&mut self) -> f64 {
        let Some(q) = &self.q_meas else { return f64::NAN };
        forward_kinematics(&self.model, &mut self.kin, q);
        compute_jacobian(&self.model, &mut self.kin);
        self.manip.load_task_jacobian(&self.kin);
        self.manip.yoshikawa()
    }

    /// Plans `goal` from the current state; `Err` is the rejection reason.
    /// A joint quintic to `qf` from the running joint motion's state, or from the measured
    /// state at rest.
    fn plan_joint_from_now(
        &self,
        limits: &MotionLimits,
        q_meas: Option<&[f64]>,
        qf: &[f64],
    ) -> Result<JointTrajectory, String> {
        let start: Vec<Sample> = match &self.active {
            Some(a @ Active { motion: Motion::Joint { traj, .. }, .. }) => traj
                .joints
                .iter()
                .map(|j| {
                    let s = j.sample(a.tau);
                    Sample { p: s.p, v: s.v * a.scale, a: s.a * a.scale * a.scale + s.v * a.scale_rate }
                })
                .collect(),
            _ => q_meas.ok_or(UNKNOWN_START)?.iter().map(|&p| Sample { p, v: 0.0, a: 0.0 }).collect(),
        };
        plan_joint(&self.model, limits, &start, qf).map_err(|e| e.to_string())
    }

    fn plan(&mut self, goal: &GoalRequest, q_meas: Option<&[f64]>) -> Result<Motion, String> {
        let d = goal.duration;
        if !(d.is_finite() && d >= 0.0) {
            return Err(format!("duration must be finite and >= 0 (0: from the speed limits), got {d}"));
        }
        let limits = MotionLimits { duration: d, ..self.params.limits };
        match &goal.target {
            GoalTarget::Pose { frame_id, pose, joint_space } => {
                let base = self.model.base_link.as_str();
                if !(frame_id.is_empty() || frame_id == base || frame_id.strip_prefix('/') == Some(base)) {
                    return Err(format!("frame_id '{frame_id}' is not the base link '{base}' (or empty)"));
                }
                let target = pose.as_ref().map_err(|e| format!("goal pose: {e}"))?;
                let q = q_meas.ok_or(UNKNOWN_START)?;
                let from_active = match &self.active {
                    Some(a @ Active { motion: Motion::Cartesian { traj, .. }, .. }) => {
                        let s = scaled(traj.sample(a.tau), a.scale, a.scale_rate);
                        let finite = s.twist.iter().chain(&s.accel).chain(s.pose.pos.iter()).all(|v| v.is_finite());
                        if !finite {
                            // Seen twice in the fuzz test's goal floods, not reproduced since:
                            // plan from the measured state instead of rejecting a good goal.
                            log::error!(
                                "the running motion's state is not finite at τ = {} (scale {}, rate {}): {s:?}; planning from the measured state",
                                a.tau,
                                a.scale,
                                a.scale_rate
                            );
                        }
                        finite.then_some((s.pose, s.twist, s.accel))
                    }
                    _ => None,
                };
                let (start, twist, accel) = from_active.unwrap_or_else(|| {
                    forward_kinematics(&self.model, &mut self.kin, q);
                    (self.kin.tip, Twist::zeros(), Vector6::zeros())
                });
                let task = self.params.task;
                let target = effective_goal(&task, &start, target);
                check_cartesian_goal(&self.model, &target).map_err(|e| e.to_string())?;
                let configuration = if self.params.check_reachability || *joint_space {
                    match &goal.reachability {
                        Some(verdict) => Some(verdict.clone()?),
                        None => Some(reachability_verdict(&self.model, &self.params, q, &target)?),
                    }
                } else {
                    None
                };
                if let (true, Some(qf)) = (*joint_space, configuration) {
                    let traj = self.plan_joint_from_now(&limits, q_meas, &qf)?;
                    return Ok(Motion::Joint { traj, goal: qf, pose: Some(target) });
                }
                let traj = plan_cartesian(&limits, &start, &twist, &accel, &target).map_err(|e| e.to_string())?;
                Ok(Motion::Cartesian { traj: Box::new(traj), goal: target })
            }
            GoalTarget::Joints(qf) => {
                let qf = qf.clone()?;
                let traj = self.plan_joint_from_now(&limits, q_meas, &qf)?;
                Ok(Motion::Joint { traj, goal: qf, pose: None })
            }
            GoalTarget::Unknown(k) => Err(format!("unknown goal kind {k}")),
        }
    }
}

/// The sample of a motion run at time scale s with ds/dt = r: the same pose, twist·s and
/// acceleration·s² + twist·r (the chain rule on x(τ(t)) with dτ/dt = s).
/// The pose error `e` (base frame) without its components along the force-controlled axes of
/// the force goal's task frame.
fn position_axes_only(e: &mut [f64; 6], f: &ForceAxes) {
    for b in 0..2 {
        let v = nalgebra::Vector3::new(e[3 * b], e[3 * b + 1], e[3 * b + 2]);
        let mut local = f.frame.transpose() * v;
        for i in 0..3 {
            if !f.position_axes[3 * b + i] {
                local[i] = 0.0;
            }
        }
        let v = f.frame * local;
        e[3 * b..3 * b + 3].copy_from_slice(v.as_slice());
    }
}

fn scaled(mut c: CartesianSample, s: f64, r: f64) -> CartesianSample {
    for i in 0..6 {
        c.accel[i] = c.accel[i] * s * s + c.twist[i] * r;
        c.twist[i] *= s;
    }
    c
}
