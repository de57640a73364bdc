//! Redundancy resolution (seed 000 section 5.2, seed 001 2.4.3): computed velocity and
//! acceleration through the (regularised) pseudo-inverse, null-space criteria, secondary
//! trajectories with strict task priority, closed-loop correction and limit handling.
//!
//! [`RedundancyResolver::step`] is the one entry point of the 1 kHz loop: joint state and
//! Cartesian reference in, joint velocity, next joint position and a status out.

use nalgebra::{DMatrix, DVector, Vector3};
use serde::{Deserialize, Serialize};

use crate::error::ConfigError;
use crate::kinematics::{compute_hessian, fk_and_jacobian, frame_jacobian, jacobian_derivative, KinematicsData};
use crate::linalg::{cholesky_in_place, cholesky_solve_in_place, gemm_into, gram_rows, JacobiSvd, PINV_RTOL};
use crate::manipulability::{joint_limit_distance_gradient, manipulability_gradient, ManipulabilityWorkspace};
use crate::model::RobotModel;
use crate::spatial::{Frame, Twist};
use crate::task::TaskSpace;
use crate::trajectory::path_stop_scale;

mod bounds;
mod saturation;
mod solve;

use solve::weighted_solve;

/// δ = δ0 (1 − w/w0)² for w < w0, 0 otherwise (seed 000, figure 5.9).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Regularisation {
    pub delta0: f64,
    pub w0: f64,
}

impl Regularisation {
    pub const NONE: Regularisation = Regularisation { delta0: 0.0, w0: 0.0 };

    pub fn delta(&self, w: f64) -> f64 {
        if self.w0 > 0.0 && w < self.w0 {
            self.delta0 * (1.0 - w / self.w0).powi(2)
        } else {
            0.0
        }
    }
}

/// Slow-down near a singularity by Yoshikawa's w of the primary task (after MoveIt Servo's
/// scheme): full speed above `lower`, the primary reference scaled by (w − hard)/(lower − hard)
/// between the two, halted at `hard`; a motion that raises w (leaving the singularity, judged
/// by ∇w·q̇ of the primary velocity) is not slowed. `lower` = 0 switches it off.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct SingularityScaling {
    pub lower: f64,
    pub hard: f64,
}

impl SingularityScaling {
    pub const OFF: SingularityScaling = SingularityScaling { lower: 0.0, hard: 0.0 };

    /// The scale at w, approaching (`leaving` false) or leaving the singularity.
    pub fn scale(&self, w: f64, leaving: bool) -> f64 {
        if self.lower <= 0.0 || w >= self.lower || leaving {
            1.0
        } else if w <= self.hard {
            0.0
        } else {
            (w - self.hard) / (self.lower - self.hard)
        }
    }
}

/// Gains of the criterion gradient K = Kp·ξ projected into the null space; ξ is the weighted sum
/// of the gradients of the criteria that are switched on.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct CriterionGains {
    /// Gain on ∂w/∂q, Yoshikawa manipulability of the primary task.
    pub manipulability: f64,
    /// Gain on the gradient of the joint-limit distance (seed 001 eq. 2.62).
    pub joint_limits: f64,
}

/// A lower-priority task given by a trajectory X2*(t), tracked with V2** = V2* + H (X2* − X2).
#[derive(Debug, Clone, PartialEq)]
pub enum SecondaryTask {
    /// X2 = q (J2 = I), with diagonal gain H.
    JointPosition { gain: Vec<f64> },
    /// Position of a point fixed to the body of joint `joint` (coordinates in that joint frame),
    /// on the selected axes of the base frame, with scalar gain.
    PointPosition { joint: usize, point: Vector3<f64>, axes: [bool; 3], gain: f64 },
}

impl SecondaryTask {
    fn dim(&self, n: usize) -> usize {
        match self {
            SecondaryTask::JointPosition { .. } => n,
            SecondaryTask::PointPosition { axes, .. } => axes.iter().filter(|&&a| a).count(),
        }
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct ResolverConfig {
    pub task: TaskSpace,
    /// Kp of the closed-loop correction V = V* + Kp (X* − X); 0 integrates open loop.
    pub pose_gain: f64,
    pub regularisation: Regularisation,
    pub criterion: CriterionGains,
    /// In decreasing priority, after the primary task.
    pub secondary: Vec<SecondaryTask>,
    /// Keep every joint within its velocity limit (saturation in the null space, then task
    /// scaling; see [`RedundancyResolver::step`]).
    pub limit_velocity: bool,
    /// Keep every joint inside its position limits, braking in time when an acceleration bound
    /// is given.
    pub limit_position: bool,
    /// Per joint |q̈*| bound (rad/s² or m/s²) on the change of dq* between steps; empty: none.
    pub max_acceleration: Vec<f64>,
    /// The share of `max_acceleration` that brakes q* before a position limit, in (0, 1]: the
    /// rest is the servo's headroom, so that the arm itself stops at the limit, not past it.
    pub limit_braking_share: f64,
    pub singularity: SingularityScaling,
}

impl ResolverConfig {
    pub fn new(task: TaskSpace) -> Self {
        ResolverConfig {
            task,
            pose_gain: 0.0,
            regularisation: Regularisation::NONE,
            criterion: CriterionGains::default(),
            secondary: Vec::new(),
            limit_velocity: true,
            limit_position: true,
            max_acceleration: Vec::new(),
            limit_braking_share: 1.0,
            singularity: SingularityScaling::OFF,
        }
    }
}

/// Desired tip pose X* and twist V* (base frame, `[v; w]`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CartesianReference {
    pub pose: Frame,
    pub twist: Twist,
}

/// What the last step did, worst first.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ResolverStatus {
    Ok,
    /// Inside the regularisation region (δ > 0): the tip follows the reference approximately.
    NearSingularity,
    /// A joint at its velocity or acceleration bound: taken out of the null space, or the
    /// primary task scaled with its direction kept.
    VelocityLimited,
    /// A joint at a bound that keeps it inside its position limits.
    PositionLimited,
    /// Non-finite or malformed input: nothing moved.
    InvalidInput,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepReport {
    pub status: ResolverStatus,
    /// Yoshikawa w of the primary task Jacobian at q.
    pub manipulability: f64,
    pub delta: f64,
    /// The share s ∈ [0, 1] of the primary reference V1 that was met: J·q̇ = s·V1 (1 = all).
    /// It includes `singularity_scale`; below 1 the reference should slow its time by it.
    pub task_scale: f64,
    /// The singularity slow-down's factor (1 = none).
    pub singularity_scale: f64,
    /// Joints at a bound this step (taken out of the null space).
    pub saturated: usize,
    /// No scaled solution met every bound: the joints were clamped into them (the task's
    /// direction is then not kept).
    pub clamped: bool,
    /// The acceleration bound could not be kept with the task on its path and was left out
    /// this cycle.
    pub acceleration_relaxed: bool,
    /// ‖X* − X‖ of the primary task's position rows (m).
    pub position_error: f64,
    /// Rotation angle between X* and X (rad).
    pub orientation_error: f64,
}

#[derive(Debug, Clone)]
struct SecondarySlot {
    jk: DMatrix<f64>,
    vk: DVector<f64>,
    jtilde: DMatrix<f64>,
    svd: JacobiSvd,
    pinv: DMatrix<f64>,
    /// X2* and V2* (set by the caller each cycle).
    target: DVector<f64>,
    target_velocity: DVector<f64>,
}

/// The resolver and all its scratch space; built once per model and task.
#[derive(Debug, Clone)]
pub struct RedundancyResolver {
    pub config: ResolverConfig,
    pub kin: KinematicsData,
    pub manip: ManipulabilityWorkspace,
    /// Output: joint velocity dq* of the last step.
    pub dq: DVector<f64>,
    /// Output: q + dq*·dt of the last step (Euler, seed 001 eq. 2.48).
    pub q_next: DVector<f64>,
    /// Output: computed acceleration of [`Self::computed_acceleration`].
    pub ddq: DVector<f64>,
    /// Criterion vector K of the last step (before projection).
    pub criterion: DVector<f64>,
    /// dq* of the previous step, for the acceleration bound; [`Self::reset_motion`] zeroes it.
    dq_last: DVector<f64>,
    v1: DVector<f64>,
    x: DVector<f64>,
    a: DMatrix<f64>,
    j1_pinv: DMatrix<f64>,
    projector: DMatrix<f64>,
    tmp_nn: DMatrix<f64>,
    tmp_n: DVector<f64>,
    svd1: JacobiSvd,
    secondary: Vec<SecondarySlot>,
    sns: SnsData,
}

/// Which of a joint's limits sets one side of its q̇ box this step.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Bound {
    Velocity,
    Acceleration,
    Position,
}

/// Scratch space of the saturation in the null space.
#[derive(Debug, Clone)]
struct SnsData {
    /// Per-joint bounds of q̇ this step.
    lo: DVector<f64>,
    hi: DVector<f64>,
    /// Which limit sets each side.
    lo_kind: Vec<Bound>,
    hi_kind: Vec<Bound>,
    /// 1 for joints still in the task, 0 for saturated ones (W of Flacco et al.).
    w: Vec<bool>,
    /// All true (W = I).
    w_all: Vec<bool>,
    /// q̇_N: the null-space contribution, with saturated joints at their bound.
    dq_n: DVector<f64>,
    /// W and q̇_N of the largest task scale seen.
    w_best: Vec<bool>,
    dq_n_best: DVector<f64>,
    /// a = (JW)#·V1 and b, with q̇ = s·a + b.
    a: DVector<f64>,
    b: DVector<f64>,
    /// J#·V1 and the null-space contribution before any saturation.
    a0: DVector<f64>,
    n0: DVector<f64>,
    /// Zeros.
    z: DVector<f64>,
    /// The unbounded solution, kept for a second pass.
    dq_free: DVector<f64>,
    /// What each lower level added to q̇ (columns in priority order, the criterion last); with
    /// no secondary task one column, the projected criterion.
    levels: DMatrix<f64>,
    jw: DMatrix<f64>,
    gram: DMatrix<f64>,
    rhs: DVector<f64>,
}

impl RedundancyResolver {
    pub fn new(model: &RobotModel, config: ResolverConfig) -> Result<Self, ConfigError> {
        let n = model.nq();
        let m = config.task.dim();
        let g = &config;
        for (what, v) in [
            ("pose_gain", g.pose_gain),
            ("regularisation.delta0", g.regularisation.delta0),
            ("regularisation.w0", g.regularisation.w0),
            ("criterion.manipulability", g.criterion.manipulability),
            ("criterion.joint_limits", g.criterion.joint_limits),
            ("singularity.lower", g.singularity.lower),
            ("singularity.hard", g.singularity.hard),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(ConfigError::range(what, "finite and >= 0", v));
            }
        }
        if !(g.max_acceleration.is_empty()
            || (g.max_acceleration.len() == n && g.max_acceleration.iter().all(|a| a.is_finite() && *a > 0.0)))
        {
            return Err(ConfigError::range(
                format!("max_acceleration (one per joint, {n})"),
                "finite and > 0, or empty",
                &g.max_acceleration,
            ));
        }
        if !(g.limit_braking_share > 0.0 && g.limit_braking_share <= 1.0) {
            return Err(ConfigError::range("limit_braking_share", "in (0, 1]", g.limit_braking_share));
        }
        if g.singularity.lower > 0.0 && g.singularity.hard >= g.singularity.lower {
            return Err(ConfigError::range(
                "singularity.hard",
                "below singularity.lower",
                (g.singularity.hard, g.singularity.lower),
            ));
        }
        let mut secondary = Vec::new();
        for (i, t) in config.secondary.iter().enumerate() {
            match t {
                SecondaryTask::JointPosition { gain } => {
                    if gain.len() != n || gain.iter().any(|h| !(h.is_finite() && *h >= 0.0)) {
                        return Err(ConfigError::range(
                            format!("secondary task {i}: the joint gain ({n} values)"),
                            "finite and >= 0",
                            gain,
                        ));
                    }
                }
                SecondaryTask::PointPosition { joint, point, axes, gain } => {
                    if *joint >= n
                        || !point.iter().all(|v| v.is_finite())
                        || !axes.iter().any(|&a| a)
                        || gain.is_nan()
                        || *gain < 0.0
                        || gain.is_infinite()
                    {
                        return Err(ConfigError::range(
                            format!("secondary task {i} (a point task)"),
                            "on a joint of the chain, finite, with an axis and a gain >= 0",
                            t,
                        ));
                    }
                }
            }
            let mk = t.dim(n);
            secondary.push(SecondarySlot {
                jk: DMatrix::zeros(mk, n),
                vk: DVector::zeros(mk),
                jtilde: DMatrix::zeros(mk, n),
                svd: JacobiSvd::new(mk, n),
                pinv: DMatrix::zeros(n, mk),
                target: DVector::zeros(mk),
                target_velocity: DVector::zeros(mk),
            });
        }
        let levels = config.secondary.len() + 1;
        Ok(RedundancyResolver {
            kin: KinematicsData::new(model),
            manip: ManipulabilityWorkspace::new(model, config.task),
            config,
            dq: DVector::zeros(n),
            q_next: DVector::zeros(n),
            ddq: DVector::zeros(n),
            criterion: DVector::zeros(n),
            dq_last: DVector::zeros(n),
            v1: DVector::zeros(m),
            x: DVector::zeros(m),
            a: DMatrix::zeros(m, m),
            j1_pinv: DMatrix::zeros(n, m),
            projector: DMatrix::zeros(n, n),
            tmp_nn: DMatrix::zeros(n, n),
            tmp_n: DVector::zeros(n),
            svd1: JacobiSvd::new(m, n),
            secondary,
            sns: SnsData {
                lo: DVector::zeros(n),
                hi: DVector::zeros(n),
                lo_kind: vec![Bound::Velocity; n],
                hi_kind: vec![Bound::Velocity; n],
                w: vec![true; n],
                w_all: vec![true; n],
                dq_n: DVector::zeros(n),
                w_best: vec![true; n],
                dq_n_best: DVector::zeros(n),
                a: DVector::zeros(n),
                b: DVector::zeros(n),
                a0: DVector::zeros(n),
                n0: DVector::zeros(n),
                z: DVector::zeros(n),
                dq_free: DVector::zeros(n),
                levels: DMatrix::zeros(n, levels),
                jw: DMatrix::zeros(m, n),
                gram: DMatrix::zeros(m, m),
                rhs: DVector::zeros(m),
            },
        })
    }

    /// Sets X2* and V2* of secondary task `index` (lengths must match the task's dimension).
    pub fn set_secondary_target(&mut self, index: usize, target: &[f64], velocity: &[f64]) -> Result<(), ConfigError> {
        let slot = self.secondary.get_mut(index).ok_or(ConfigError::NoSuch { what: "secondary task", index })?;
        if target.len() != slot.target.len() || velocity.len() != slot.target.len() {
            let what = format!("secondary task {index}");
            return Err(ConfigError::WrongLength {
                what,
                expected: slot.target.len(),
                got: target.len().min(velocity.len()),
            });
        }
        if !target.iter().chain(velocity).all(|v| v.is_finite()) {
            return Err(ConfigError::range(format!("secondary task {index}: the target"), "finite", target));
        }
        slot.target.copy_from_slice(target);
        slot.target_velocity.copy_from_slice(velocity);
        Ok(())
    }

    /// Forgets the last joint velocity: the next step starts from rest (after a hold, or when
    /// the arm was re-synchronised to its measured state).
    pub fn reset_motion(&mut self) {
        self.dq_last.fill(0.0);
    }

    /// Tells the resolver the joint velocity the arm was last commanded outside of
    /// [`Self::step`] (a joint-space reference), so the acceleration bound starts from it.
    pub fn set_last_velocity(&mut self, dq: &[f64]) {
        if dq.len() == self.dq_last.len() && dq.iter().all(|v| v.is_finite()) {
            self.dq_last.copy_from_slice(dq);
        }
    }

    /// One cycle without a reference: brings the last joint velocity to rest within the
    /// acceleration bound (at once when there is none), never past a position limit; writes
    /// `dq` and `q_next`. Returns whether the arm is still moving.
    pub fn decelerate(&mut self, model: &RobotModel, q: &[f64], dt: f64) -> bool {
        let n = model.nq();
        if q.len() != n || !(dt.is_finite() && dt > 0.0) {
            self.reject(q);
            return false;
        }
        // dq = s·dq_last, each joint within its acceleration bound (none configured: at once).
        let bound = &self.config.max_acceleration;
        let s = path_stop_scale(self.dq_last.as_slice(), |i| bound.get(i).copied().unwrap_or(f64::INFINITY), dt);
        let mut moving = false;
        for (i, j) in model.joints.iter().enumerate() {
            let v = s * self.dq_last[i];
            let next = q[i] + v * dt;
            let (v, next) =
                if next > j.upper || next < j.lower { (0.0, q[i].clamp(j.lower, j.upper)) } else { (v, next) };
            self.dq[i] = v;
            self.q_next[i] = next;
            moving |= v != 0.0;
        }
        self.dq_last.copy_from_slice(self.dq.as_slice());
        moving
    }

    fn reject(&mut self, q: &[f64]) -> StepReport {
        self.dq.fill(0.0);
        self.dq_last.fill(0.0);
        if q.len() == self.q_next.len() {
            self.q_next.copy_from_slice(q);
        }
        StepReport {
            status: ResolverStatus::InvalidInput,
            manipulability: 0.0,
            delta: 0.0,
            task_scale: 0.0,
            singularity_scale: 0.0,
            saturated: 0,
            clamped: false,
            acceleration_relaxed: false,
            position_error: f64::NAN,
            orientation_error: f64::NAN,
        }
    }

    /// One cycle of kinematic control at joint position `q` toward `reference`, for period `dt`.
    pub fn step(&mut self, model: &RobotModel, q: &[f64], reference: &CartesianReference, dt: f64) -> StepReport {
        let q_ok = q.len() == model.nq() && q.iter().all(|v| v.is_finite());
        if !(q_ok && valid_reference(reference) && dt.is_finite() && dt > 0.0) {
            return self.reject(q);
        }
        let (w, delta, (position_error, orientation_error)) = self.primary_reference(model, q, reference);
        self.load_criterion(model, q);
        let sscale = self.singularity_slow_down(model, w, delta);
        if self.secondary.is_empty() {
            self.solve_efficient(delta);
        } else {
            self.solve_task_priority(model, q, delta);
        }
        let (tscale, saturated, clamped, relaxed) = self.bounded(model, q, dt, delta);
        self.integrate(model, q, dt);
        StepReport {
            status: self.status(saturated, delta, sscale, tscale),
            manipulability: w,
            delta,
            task_scale: tscale * sscale,
            singularity_scale: sscale,
            saturated,
            clamped,
            acceleration_relaxed: relaxed,
            position_error,
            orientation_error,
        }
    }

    /// FK, the task Jacobian and w at q, then the closed-loop primary reference
    /// V1 = V* + Kp (X* − X) on the task rows (in the task's frame: a tool-axis task's angular
    /// rows are about the tool's own x and y). Returns (w, δ, the error norms).
    fn primary_reference(&mut self, model: &RobotModel, q: &[f64], r: &CartesianReference) -> (f64, f64, (f64, f64)) {
        fk_and_jacobian(model, &mut self.kin, q);
        let gains = self.config.criterion;
        if gains.manipulability != 0.0 {
            compute_hessian(model, &mut self.kin);
        }
        self.manip.load_task_jacobian(&self.kin);
        let w = if gains.manipulability != 0.0 {
            manipulability_gradient(model, &self.kin, &mut self.manip)
        } else {
            self.manip.yoshikawa()
        };
        let delta = self.config.regularisation.delta(w);
        let task = self.config.task;
        let err = task.error(&r.pose, &self.kin.tip);
        let twist = task.in_task_frame(&r.twist, &self.kin.tip.rot);
        for (i, &row) in task.rows().iter().enumerate() {
            self.v1[i] = twist[row] + self.config.pose_gain * err[row];
        }
        (w, delta, task.error_norms(&err))
    }

    /// The criterion vector K = Kp·ξ at q (∂w/∂q from [`Self::primary_reference`]).
    fn load_criterion(&mut self, model: &RobotModel, q: &[f64]) {
        let gains = self.config.criterion;
        self.criterion.fill(0.0);
        if gains.manipulability != 0.0 {
            self.criterion.axpy(gains.manipulability, &self.manip.gradient, 0.0);
        }
        if gains.joint_limits != 0.0 {
            joint_limit_distance_gradient(model, q, self.tmp_n.as_mut_slice());
            self.criterion.axpy(gains.joint_limits, &self.tmp_n, 1.0);
        }
    }

    /// Scales V1 down near a singularity, unless the motion raises w; returns the scale.
    fn singularity_slow_down(&mut self, model: &RobotModel, w: f64, delta: f64) -> f64 {
        let sing = self.config.singularity;
        if !(sing.lower > 0.0 && w < sing.lower) {
            return 1.0;
        }
        if self.config.criterion.manipulability == 0.0 {
            compute_hessian(model, &mut self.kin);
            manipulability_gradient(model, &self.kin, &mut self.manip);
        }
        let sns = &mut self.sns;
        sns.w.fill(true);
        sns.rhs.copy_from(&self.v1);
        weighted_solve(&self.manip.jt, &sns.w, delta, &mut sns.jw, &mut sns.gram, &mut sns.rhs, &mut sns.a);
        let leaving = self.manip.gradient.dot(&sns.a) > 0.0;
        let sscale = sing.scale(w, leaving);
        self.v1 *= sscale;
        sscale
    }

    /// The unbounded `self.dq` into the joint boxes. No q̇ may meet the task (at any scale)
    /// within the acceleration bound from the last q̇ when the motion is committed (a joint at
    /// its speed limit, another braking at its acceleration bound). Velocity and position
    /// limits are hard, the acceleration bound is not: then it is solved again without it for
    /// this cycle, so the tip stays on its path and the next cycles start from a q̇ that meets
    /// the task. Returns (task scale, saturated joints, clamped, acceleration relaxed).
    fn bounded(&mut self, model: &RobotModel, q: &[f64], dt: f64, delta: f64) -> (f64, usize, bool, bool) {
        self.joint_bounds(model, q, dt, true);
        self.sns.dq_free.copy_from(&self.dq);
        let (tscale, saturated, clamped) = self.saturate_in_null_space(delta);
        if !clamped || self.config.max_acceleration.is_empty() {
            return (tscale, saturated, clamped, false);
        }
        self.dq.copy_from(&self.sns.dq_free);
        self.joint_bounds(model, q, dt, false);
        let (tscale, saturated, clamped) = self.saturate_in_null_space(delta);
        (tscale, saturated, clamped, true)
    }

    /// q_next = q + q̇·dt (seed 001 eq. 2.48), kept inside the position limits; q̇ remembered.
    fn integrate(&mut self, model: &RobotModel, q: &[f64], dt: f64) {
        for (i, jm) in model.joints.iter().enumerate() {
            self.q_next[i] = q[i] + self.dq[i] * dt;
            if self.config.limit_position {
                // The bound (upper − q)/dt can land a rounding error past the limit.
                self.q_next[i] = self.q_next[i].clamp(jm.lower.min(q[i]), jm.upper.max(q[i]));
            }
        }
        self.dq_last.copy_from_slice(self.dq.as_slice());
    }

    /// Worst first: a saturated joint at a position bound, then a singularity (ahead of the
    /// velocity and acceleration limits it causes), then those limits.
    fn status(&self, saturated: usize, delta: f64, sscale: f64, tscale: f64) -> ResolverStatus {
        let sns = &self.sns;
        let at_position = saturated > 0
            && (0..self.dq.len()).any(|i| {
                (self.dq[i] >= sns.hi[i] - 1e-12 && sns.hi_kind[i] == Bound::Position)
                    || (self.dq[i] <= sns.lo[i] + 1e-12 && sns.lo_kind[i] == Bound::Position)
            });
        if at_position {
            ResolverStatus::PositionLimited
        } else if delta > 0.0 || sscale < 1.0 {
            ResolverStatus::NearSingularity
        } else if saturated > 0 || tscale < 1.0 {
            ResolverStatus::VelocityLimited
        } else {
            ResolverStatus::Ok
        }
    }
}

/// A finite reference whose rotation is orthonormal and proper.
fn valid_reference(r: &CartesianReference) -> bool {
    let finite = r.twist.iter().all(|v| v.is_finite())
        && r.pose.pos.iter().all(|v| v.is_finite())
        && r.pose.rot.iter().all(|v| v.is_finite());
    finite
        && (r.pose.rot.transpose() * r.pose.rot - nalgebra::Matrix3::identity()).norm() < 1e-6
        && r.pose.rot.determinant() > 0.0
}
