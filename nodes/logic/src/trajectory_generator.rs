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

use manipulator_core::kinematics::{forward_kinematics, KinematicsData};
use manipulator_core::linalg::max_abs_difference;
use manipulator_core::planning::{
    check_cartesian_goal, effective_goal, plan_cartesian, plan_joint, reachable_within_limits, MotionLimits,
};
use manipulator_core::spatial::{pose_error, Frame};
use manipulator_core::task::TaskSpace;
use manipulator_core::trajectory::{CartesianSample, CartesianTrajectory, JointTrajectory, Sample};
use manipulator_core::RobotModel;

use crate::kinematic_controller::Stamp;
use crate::status::{LogThrottle, Status, StatusCode, StatusLatch};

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
}

/// What a goal asks for, decoded by the node (a part it could not decode is `Err(reason)`).
#[derive(Debug, Clone, PartialEq)]
pub enum GoalTarget {
    /// A tip pose in frame `frame_id` (empty, the base link, or "/" + the base link).
    Pose { frame_id: String, pose: Result<Frame, String> },
    /// A configuration in the model's joint order.
    Joints(Result<Vec<f64>, String>),
    /// A kind the node does not know.
    Unknown(u8),
}

#[derive(Debug, Clone, PartialEq)]
pub struct GoalRequest {
    pub stamp: Stamp,
    pub target: GoalTarget,
    /// Seconds; 0 derives the duration from the limits.
    pub duration: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GoalState {
    Accepted,
    Executing,
    Reached,
    Aborted,
    Rejected,
}

impl GoalState {
    pub fn name(self) -> &'static str {
        match self {
            GoalState::Accepted => "accepted",
            GoalState::Executing => "executing",
            GoalState::Reached => "reached",
            GoalState::Aborted => "aborted",
            GoalState::Rejected => "rejected",
        }
    }
}

/// One answer about a goal: its id (given by the generator, in arrival order), the request's
/// stamp, the state, progress in [0, 1], the measured error (m and rad for poses; rad or m and
/// 0 for joints; NaN when unknown) and the reason of an abort or rejection.
#[derive(Debug, Clone, PartialEq)]
pub struct GoalAnswer {
    pub id: u32,
    pub stamp: Stamp,
    pub state: GoalState,
    pub progress: f64,
    pub error: (f64, f64),
    pub reason: String,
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
    pub status: Option<Status>,
}

#[derive(Debug, Default)]
pub struct GeneratorInput {
    pub joint_state: Option<Result<Vec<f64>, String>>,
    /// A controller_status message arrived since the last cycle.
    pub controller_heard: bool,
    /// Goals in arrival order.
    pub goals: Vec<GoalRequest>,
}

enum Motion {
    // Boxed: a Cartesian plan is several times the size of a joint one.
    Cartesian { traj: Box<CartesianTrajectory>, goal: Frame },
    Joint { traj: JointTrajectory, goal: Vec<f64> },
}

struct Active {
    id: u32,
    stamp: Stamp,
    motion: Motion,
    t0: f64,
    last_feedback: f64,
}

pub struct TrajectoryGenerator {
    params: GeneratorParams,
    model: RobotModel,
    kin: KinematicsData,
    next_id: u32,
    active: Option<Active>,
    q_meas: Option<Vec<f64>>,
    last_state: Option<f64>,
    last_controller: f64,
    answers: Vec<GoalAnswer>,
    cart_sample: CartesianSample,
    joint_sample: [Vec<f64>; 3],
    bad_input: LogThrottle,
    answer_log: LogThrottle,
    status: StatusLatch,
}

const NO_ERROR: (f64, f64) = (f64::NAN, f64::NAN);

impl TrajectoryGenerator {
    /// `now` is the node time at start-up: the controller counts as heard then, so goals sent
    /// before its first status pass. The parameters are the declared ones, already checked.
    pub fn new(model: &RobotModel, params: GeneratorParams, now: f64) -> Self {
        let n = model.nq();
        TrajectoryGenerator {
            status: StatusLatch::new(params.status_rate_hz),
            params,
            model: model.clone(),
            kin: KinematicsData::new(model),
            next_id: 1,
            active: None,
            q_meas: None,
            last_state: None,
            last_controller: now,
            answers: Vec::new(),
            cart_sample: CartesianSample { pose: Frame::identity(), twist: [0.0; 6], accel: [0.0; 6] },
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
    pub fn step(&mut self, now: f64, input: GeneratorInput) -> GeneratorOutput<'_> {
        self.answers.clear();
        let p = self.params.clone();
        match input.joint_state {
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
        let controller_silent = p.controller_timeout > 0.0 && now - self.last_controller > p.controller_timeout;
        if !state_fresh {
            self.status.report(StatusCode::StaleInput, || format!("no joint_states for {} s", p.state_timeout));
        } else if controller_silent {
            self.status
                .report(StatusCode::StaleInput, || format!("no controller_status for {} s", p.controller_timeout));
        }
        let status = self.status.due(now);
        for goal in input.goals {
            let id = self.next_id;
            self.next_id = self.next_id.wrapping_add(1).max(1);
            let planned = if controller_silent {
                Err(format!(
                    "kinematic_controller silent for {} s (no controller_status): not started or gone",
                    p.controller_timeout
                ))
            } else {
                let q = if state_fresh { self.q_meas.clone() } else { None };
                self.plan(&goal, q.as_deref(), now)
            };
            match planned {
                Ok(motion) => {
                    if let Some(old) = self.active.take() {
                        self.answer(
                            now,
                            GoalAnswer {
                                id: old.id,
                                stamp: old.stamp,
                                state: GoalState::Aborted,
                                progress: 0.0,
                                error: NO_ERROR,
                                reason: format!("preempted by goal {id}"),
                            },
                        );
                    }
                    self.answer(
                        now,
                        GoalAnswer {
                            id,
                            stamp: goal.stamp,
                            state: GoalState::Accepted,
                            progress: 0.0,
                            error: NO_ERROR,
                            reason: String::new(),
                        },
                    );
                    self.active = Some(Active { id, stamp: goal.stamp, motion, t0: now, last_feedback: now });
                }
                Err(reason) => self.answer(
                    now,
                    GoalAnswer {
                        id,
                        stamp: goal.stamp,
                        state: GoalState::Rejected,
                        progress: 0.0,
                        error: NO_ERROR,
                        reason,
                    },
                ),
            }
        }
        let Some(mut a) = self.active.take() else {
            return GeneratorOutput { answers: &self.answers, reference: None, status };
        };
        let t = now - a.t0;
        let (duration, err) = match &a.motion {
            Motion::Cartesian { traj, goal } => {
                self.cart_sample = traj.sample(t);
                let err = self.q_meas.as_ref().map_or(NO_ERROR, |q| {
                    forward_kinematics(&self.model, &mut self.kin, q);
                    p.task.error_norms(&pose_error(goal, &self.kin.tip))
                });
                (traj.duration(), err)
            }
            Motion::Joint { traj, goal } => {
                let [q, qd, qdd] = &mut self.joint_sample;
                traj.sample_into(t, q, qd, qdd);
                let err = self.q_meas.as_ref().map_or(f64::NAN, |q| max_abs_difference(q, goal));
                (traj.duration(), (err, 0.0))
            }
        };
        let progress = (t / duration).min(1.0);
        let within = match a.motion {
            Motion::Cartesian { .. } => err.0 <= p.position_tolerance && err.1 <= p.orientation_tolerance,
            Motion::Joint { .. } => err.0 <= p.joint_tolerance,
        };
        let (id, stamp) = (a.id, a.stamp);
        let end = if !state_fresh {
            Some((
                GoalState::Aborted,
                progress,
                format!("no joint_states for {} s: servo, driver or network gone", p.state_timeout),
            ))
        } else if controller_silent {
            Some((
                GoalState::Aborted,
                progress,
                format!(
                    "kinematic_controller silent for {} s (no controller_status): controller or network gone",
                    p.controller_timeout
                ),
            ))
        } else if t >= duration && within {
            Some((GoalState::Reached, 1.0, String::new()))
        } else if t >= duration + p.settle_timeout {
            let reason = format!(
                "not within tolerance {} s after the planned end (error {:.4} m, {:.4} rad)",
                p.settle_timeout, err.0, err.1
            );
            Some((GoalState::Aborted, 1.0, reason))
        } else {
            None
        };
        let is_cartesian = matches!(a.motion, Motion::Cartesian { .. });
        match end {
            Some((state, progress, reason)) => {
                self.answer(now, GoalAnswer { id, stamp, state, progress, error: err, reason })
            }
            None => {
                if now - a.last_feedback >= p.feedback_period {
                    a.last_feedback = now;
                    self.answer(
                        now,
                        GoalAnswer {
                            id,
                            stamp,
                            state: GoalState::Executing,
                            progress,
                            error: err,
                            reason: String::new(),
                        },
                    );
                }
                self.active = Some(a);
            }
        }
        // The reference of this cycle goes out even on the cycle the goal ends (as before the
        // split: the last sample is the goal itself).
        let reference = if is_cartesian {
            Reference::Cartesian(&self.cart_sample)
        } else {
            let [q, qd, qdd] = &self.joint_sample;
            Reference::Joint { position: q, velocity: qd, acceleration: qdd }
        };
        GeneratorOutput { answers: &self.answers, reference: Some((reference, id)), status }
    }

    /// Plans `goal` from the current state; `Err` is the rejection reason.
    fn plan(&mut self, goal: &GoalRequest, q_meas: Option<&[f64]>, now: f64) -> Result<Motion, String> {
        let d = goal.duration;
        if !(d.is_finite() && d >= 0.0) {
            return Err(format!("duration must be finite and >= 0 (0: from the speed limits), got {d}"));
        }
        let limits = MotionLimits { duration: d, ..self.params.limits };
        let unknown_start = "no joint_states received yet: the start state is unknown";
        match &goal.target {
            GoalTarget::Pose { frame_id, pose } => {
                let base = self.model.base_link.as_str();
                if !(frame_id.is_empty() || frame_id == base || frame_id.strip_prefix('/') == Some(base)) {
                    return Err(format!("frame_id '{frame_id}' is not the base link '{base}' (or empty)"));
                }
                let target = pose.as_ref().map_err(|e| format!("goal pose: {e}"))?;
                let q = q_meas.ok_or(unknown_start)?;
                let (start, twist, accel) = match &self.active {
                    Some(Active { motion: Motion::Cartesian { traj, .. }, t0, .. }) => {
                        let s = traj.sample(now - t0);
                        (s.pose, s.twist, s.accel)
                    }
                    _ => {
                        forward_kinematics(&self.model, &mut self.kin, q);
                        (self.kin.tip, [0.0; 6], [0.0; 6])
                    }
                };
                let task = self.params.task;
                let target = effective_goal(&task, &start, target);
                check_cartesian_goal(&self.model, &target).map_err(|e| e.to_string())?;
                if self.params.check_reachability {
                    let tol = self.params.position_tolerance.min(self.params.orientation_tolerance);
                    reachable_within_limits(&self.model, &task, q, &target, tol).map_err(|e| {
                        format!("not reachable with every joint inside its limits (closest {e:.4} on the task rows)")
                    })?;
                }
                let traj = plan_cartesian(&limits, &start, &twist, &accel, &target).map_err(|e| e.to_string())?;
                Ok(Motion::Cartesian { traj: Box::new(traj), goal: target })
            }
            GoalTarget::Joints(qf) => {
                let qf = qf.clone()?;
                let start: Vec<Sample> = match &self.active {
                    Some(Active { motion: Motion::Joint { traj, .. }, t0, .. }) => {
                        traj.joints.iter().map(|j| j.sample(now - t0)).collect()
                    }
                    _ => q_meas.ok_or(unknown_start)?.iter().map(|&p| Sample { p, v: 0.0, a: 0.0 }).collect(),
                };
                let traj = plan_joint(&self.model, &limits, &start, &qf).map_err(|e| e.to_string())?;
                Ok(Motion::Joint { traj, goal: qf })
            }
            GoalTarget::Unknown(k) => Err(format!("unknown goal kind {k}")),
        }
    }
}
