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
use crate::spatial::Frame;
use crate::task::TaskSpace;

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
    pub twist: [f64; 6],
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

/// Scratch space of the saturation in the null space.
#[derive(Debug, Clone)]
struct SnsData {
    /// Per-joint bounds of q̇ this step.
    lo: DVector<f64>,
    hi: DVector<f64>,
    /// Which bound limits each side: 0 velocity, 1 acceleration, 2 position.
    lo_kind: Vec<u8>,
    hi_kind: Vec<u8>,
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
                lo_kind: vec![0; n],
                hi_kind: vec![0; n],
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
        // dq = s·dq_last: the change (1 − s)|dq_last,i| may not exceed a_i·dt for any joint, so
        // the fastest stop is s = max_i(1 − a_i·dt/|dq_last,i|), floored at 0.
        let mut s: f64 = 0.0;
        for (&a, &v) in self.config.max_acceleration.iter().zip(self.dq_last.iter()) {
            if v.abs() > 0.0 {
                s = s.max(1.0 - a * dt / v.abs());
            }
        }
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
        let n = model.nq();
        let r = reference;
        let finite = q.iter().all(|v| v.is_finite())
            && r.twist.iter().all(|v| v.is_finite())
            && r.pose.pos.iter().all(|v| v.is_finite())
            && r.pose.rot.iter().all(|v| v.is_finite());
        let orthonormal = (r.pose.rot.transpose() * r.pose.rot - nalgebra::Matrix3::identity()).norm() < 1e-6
            && r.pose.rot.determinant() > 0.0;
        let dt_ok = dt.is_finite() && dt > 0.0;
        if q.len() != n || !finite || !orthonormal || !dt_ok {
            return self.reject(q);
        }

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

        // Closed-loop primary reference V1 = V* + Kp (X* − X), on the task rows (in the task's
        // frame: a tool-axis task's angular rows are about the tool's own x and y).
        let task = self.config.task;
        let err = task.error(&r.pose, &self.kin.tip);
        let twist = task.in_task_frame(&r.twist, &self.kin.tip.rot);
        for (i, &row) in task.rows().iter().enumerate() {
            self.v1[i] = twist[row] + self.config.pose_gain * err[row];
        }
        let (position_error, orientation_error) = task.error_norms(&err);

        // Criterion K = Kp·ξ.
        self.criterion.fill(0.0);
        if gains.manipulability != 0.0 {
            self.criterion.axpy(gains.manipulability, &self.manip.gradient, 0.0);
        }
        if gains.joint_limits != 0.0 {
            joint_limit_distance_gradient(model, q, self.tmp_n.as_mut_slice());
            self.criterion.axpy(gains.joint_limits, &self.tmp_n, 1.0);
        }

        // Singularity slow-down of the primary reference, unless the motion raises w.
        let mut sscale = 1.0;
        let sing = self.config.singularity;
        if sing.lower > 0.0 && w < sing.lower {
            if gains.manipulability == 0.0 {
                compute_hessian(model, &mut self.kin);
                manipulability_gradient(model, &self.kin, &mut self.manip);
            }
            let sns = &mut self.sns;
            sns.w.fill(true);
            sns.rhs.copy_from(&self.v1);
            weighted_solve(&self.manip.jt, &sns.w, delta, &mut sns.jw, &mut sns.gram, &mut sns.rhs, &mut sns.a);
            let leaving = self.manip.gradient.dot(&sns.a) > 0.0;
            sscale = sing.scale(w, leaving);
            self.v1 *= sscale;
        }

        if self.secondary.is_empty() {
            self.solve_efficient(delta);
        } else {
            self.solve_task_priority(model, q, delta);
        }

        self.joint_bounds(model, q, dt, true);
        self.sns.dq_free.copy_from(&self.dq);
        let (mut tscale, mut saturated, mut clamped) = self.saturate_in_null_space(delta);
        let mut relaxed = false;
        if clamped && !self.config.max_acceleration.is_empty() {
            // No q̇ meets the task (at any scale) within the acceleration bound from the last
            // q̇: the motion is committed (a joint at its speed limit, another braking at its
            // acceleration bound). Velocity and position limits are hard, the acceleration
            // bound is not: solve again without it for this cycle, so the tip stays on its
            // path and the next cycles start from a q̇ that meets the task.
            self.dq.copy_from(&self.sns.dq_free);
            self.joint_bounds(model, q, dt, false);
            (tscale, saturated, clamped) = self.saturate_in_null_space(delta);
            relaxed = true;
        }
        for (i, jm) in model.joints.iter().enumerate() {
            self.q_next[i] = q[i] + self.dq[i] * dt;
            if self.config.limit_position {
                // The bound (upper − q)/dt can land a rounding error past the limit.
                self.q_next[i] = self.q_next[i].clamp(jm.lower.min(q[i]), jm.upper.max(q[i]));
            }
        }
        self.dq_last.copy_from_slice(self.dq.as_slice());
        // Which bound the saturated joints sit at: position first, then velocity/acceleration.
        let mut at_position = false;
        for i in 0..n {
            let v = self.dq[i];
            let sns = &self.sns;
            at_position |= (v >= sns.hi[i] - 1e-12 && sns.hi_kind[i] == 2 && saturated > 0)
                || (v <= sns.lo[i] + 1e-12 && sns.lo_kind[i] == 2 && saturated > 0);
        }
        // A singularity is reported ahead of the velocity and acceleration limits it causes.
        let status = if at_position {
            ResolverStatus::PositionLimited
        } else if delta > 0.0 || sscale < 1.0 {
            ResolverStatus::NearSingularity
        } else if saturated > 0 || tscale < 1.0 {
            ResolverStatus::VelocityLimited
        } else {
            ResolverStatus::Ok
        };
        StepReport {
            status,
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

    /// The bounded solution when the primary task leaves at most one degree of freedom (the
    /// planar 3R on (x, y), a 7-joint arm on the full pose, or none): every q̇ with J·q̇ = s·J·a
    /// is s·a + t·n̂ with n̂ spanning the null space, so the problem of the saturation in the
    /// null space (the largest s, then the secondary motion closest to what it asked for) is a
    /// linear programme in (s, t), solved exactly here: s by bisection on the interval where
    /// the t-range allowed by the joint boxes is not empty, then t = the desired t clamped into
    /// that range. It takes the place of Flacco et al.'s joint-by-joint search, which for one
    /// degree of freedom can saturate the wrong joint when the box is set by the acceleration
    /// bound. `sns.a0` = J#·V1 and `sns.n0` = the null-space contribution on entry.
    fn saturate_one_dof(&mut self, delta: f64) -> (f64, usize, bool) {
        let n = self.dq.len();
        let m = self.v1.len();
        let j = &self.manip.jt;
        let sns = &mut self.sns;
        // n̂: the first of q̇_N0, q̇_last and the unit vectors whose null-space part is not zero.
        sns.b.fill(0.0);
        if n > m {
            for k in 0..n + 2 {
                match k {
                    0 => sns.a.copy_from(&sns.n0),
                    1 => sns.a.copy_from(&self.dq_last),
                    _ => {
                        sns.a.fill(0.0);
                        sns.a[k - 2] = 1.0;
                    }
                }
                let norm = sns.a.norm();
                if norm == 0.0 {
                    continue;
                }
                sns.rhs.gemv(1.0, j, &sns.a, 0.0);
                if !weighted_solve(j, &sns.w_all, 0.0, &mut sns.jw, &mut sns.gram, &mut sns.rhs, &mut sns.b) {
                    sns.rhs.gemv(1.0, j, &sns.a, 0.0);
                    weighted_solve(
                        j,
                        &sns.w_all,
                        delta.max(1e-9),
                        &mut sns.jw,
                        &mut sns.gram,
                        &mut sns.rhs,
                        &mut sns.b,
                    );
                }
                sns.b.axpy(1.0, &sns.a, -1.0);
                let pn = sns.b.norm();
                if pn > 1e-6 * norm {
                    sns.b /= pn;
                    break;
                }
                sns.b.fill(0.0);
            }
        }
        let (a, nh) = (&sns.a0, &sns.b);
        // At scale s: the t-range the boxes allow and the feasibility margin, the smallest slack
        // of any constraint (negative when none fits). The margin is a minimum of functions
        // linear in s minus a maximum of such, so it is concave in s.
        let range = |s: f64| {
            let (mut lo_t, mut hi_t, mut margin) = (f64::NEG_INFINITY, f64::INFINITY, f64::INFINITY);
            for i in 0..n {
                let (l, h) = (sns.lo[i] - s * a[i], sns.hi[i] - s * a[i]);
                if nh[i].abs() > 1e-12 {
                    let (mut x, mut y) = (l / nh[i], h / nh[i]);
                    if x > y {
                        std::mem::swap(&mut x, &mut y);
                    }
                    lo_t = lo_t.max(x);
                    hi_t = hi_t.min(y);
                } else {
                    margin = margin.min(-l).min(h);
                }
            }
            // The t-range's width in joint-speed units of the steepest joint, so it compares
            // with the s-only slacks.
            let scale = nh.amax().max(1e-12);
            (lo_t, hi_t, margin.min((hi_t - lo_t) * scale))
        };
        let tol = 1e-12 * sns.hi.amax().max(sns.lo.amax()).max(1.0);
        // The feasible s, exactly: every pair of a lower bound t ≥ p_i + q_i·s and an upper
        // bound t ≤ r_k + u_k·s must hold together, (r_k − p_i) + (u_k − q_i)·s ≥ 0, and the
        // joints n̂ does not move need lo ≤ s·a ≤ hi; each such line bounds s on one side.
        let (mut s_lo, mut s_hi) = (0.0f64, 1.0f64);
        let mut bound = |c: f64, d: f64| {
            if d > 1e-15 {
                s_lo = s_lo.max(-c / d);
            } else if d < -1e-15 {
                s_hi = s_hi.min(c / -d);
            } else if c < -tol {
                s_hi = f64::NEG_INFINITY;
            }
        };
        // t-line of joint i's bound `b` at slope: t = (b − s·a_i)/n_i.
        let line = |i: usize, b: f64| (b / nh[i], -a[i] / nh[i]);
        for i in 0..n {
            if nh[i].abs() <= 1e-12 {
                bound(-sns.lo[i], a[i]);
                bound(sns.hi[i], -a[i]);
                continue;
            }
            let (lower_i, _) = if nh[i] > 0.0 { (sns.lo[i], sns.hi[i]) } else { (sns.hi[i], sns.lo[i]) };
            let (p, q) = line(i, lower_i);
            for k in 0..n {
                if nh[k].abs() <= 1e-12 {
                    continue;
                }
                let upper_k = if nh[k] > 0.0 { sns.hi[k] } else { sns.lo[k] };
                let (r, u) = line(k, upper_k);
                bound(r - p, u - q);
            }
        }
        let mut s = s_hi;
        if s_lo > s_hi + 1e-12 || range(s_hi).2 < -tol {
            // Nothing fits: the scale with the largest margin (it is concave in s), by a
            // ternary search; the joints are clamped below.
            let (mut x0, mut x1) = (0.0, 1.0);
            for _ in 0..60 {
                let (m0, m1) = (x0 + (x1 - x0) / 3.0, x1 - (x1 - x0) / 3.0);
                if range(m0).2 < range(m1).2 {
                    x0 = m0;
                } else {
                    x1 = m1;
                }
            }
            s = 0.5 * (x0 + x1);
        }
        let (l, h, margin) = range(s);
        let clamped = margin < -tol;
        let t_des = nh.dot(&sns.n0);
        let t = if l <= h { t_des.clamp(l, h) } else { 0.5 * (l + h) };
        self.dq.copy_from(a);
        self.dq *= s;
        self.dq.axpy(t, nh, 1.0);
        let mut saturated = 0;
        for i in 0..n {
            let tol = 1e-9 * sns.hi[i].abs().max(sns.lo[i].abs()).max(1.0);
            // Into the box: rounding (within tol) or, when clamped, no scale fitted.
            self.dq[i] = self.dq[i].clamp(sns.lo[i], sns.hi[i]);
            if self.dq[i] >= sns.hi[i] - tol || self.dq[i] <= sns.lo[i] + tol {
                saturated += 1;
            }
        }
        (s, saturated, clamped)
    }

    /// The box every joint's q̇ must stay in this step: its velocity limit, the change the
    /// acceleration bound allows from the last q̇ (`with_acceleration`), and what keeps it inside
    /// its position limits (this step, and the braking distance v²/2a whenever an acceleration
    /// bound is configured).
    fn joint_bounds(&mut self, model: &RobotModel, q: &[f64], dt: f64, with_acceleration: bool) {
        let cfg = &self.config;
        let sns = &mut self.sns;
        for (i, j) in model.joints.iter().enumerate() {
            let (mut lo, mut hi, mut lk, mut hk) = (f64::NEG_INFINITY, f64::INFINITY, 0u8, 0u8);
            if cfg.limit_velocity {
                (lo, hi) = (-j.max_velocity, j.max_velocity);
            }
            let acc = cfg.max_acceleration.get(i).copied().filter(|_| with_acceleration);
            if cfg.limit_position {
                let (up, down) = ((j.upper - q[i]).max(0.0), (q[i] - j.lower).max(0.0));
                let (mut ph, mut pl) = (up / dt, -down / dt);
                // The braking distance is part of the position limit: it stays when the
                // acceleration bound is relaxed for a cycle (else q* ran into the limit at speed).
                let braking = cfg.max_acceleration.get(i).copied();
                if let Some(a) = braking.map(|a| a * cfg.limit_braking_share) {
                    ph = ph.min((2.0 * a * up).sqrt());
                    pl = pl.max(-(2.0 * a * down).sqrt());
                }
                if ph < hi {
                    (hi, hk) = (ph, 2);
                }
                if pl > lo {
                    (lo, lk) = (pl, 2);
                }
            }
            if let Some(a) = acc {
                let (al, ah) = (self.dq_last[i] - a * dt, self.dq_last[i] + a * dt);
                if lo > ah || hi < al {
                    // The other bounds cannot be met within the acceleration bound this step:
                    // as close to them as it allows.
                    let v = if lo > ah { ah } else { al };
                    (lo, hi, lk, hk) = (v, v, 1, 1);
                } else {
                    if ah < hi {
                        (hi, hk) = (ah, 1);
                    }
                    if al > lo {
                        (lo, lk) = (al, 1);
                    }
                }
            }
            sns.lo[i] = lo;
            sns.hi[i] = hi;
            sns.lo_kind[i] = lk;
            sns.hi_kind[i] = hk;
        }
    }

    /// Saturation in the null space (Flacco, De Luca, Khatib, IEEE T-RO 31(3), 2015, Algorithm
    /// 1): while a joint of q̇ = q̇_N + (JW)#(s·V1 − J·q̇_N) leaves its box, the most critical
    /// joint is taken out of the task (W_jj = 0) and held at its bound in q̇_N, so the null-space
    /// contribution gives way first and the primary task stays exact (s = 1) while the remaining
    /// joints can carry it. When they cannot, the largest task scale s found on the way is used:
    /// J·q̇ = s·V1, the direction kept. `self.dq` holds the unbounded solution on entry and the
    /// bounded one on return. Returns (s, saturated joints, clamped).
    fn saturate_in_null_space(&mut self, delta: f64) -> (f64, usize, bool) {
        let n = self.dq.len();
        let m = self.v1.len();
        let sns = &mut self.sns;
        let tol = |b: f64| 1e-12 * b.abs().max(1.0);
        let outside = |dq: &DVector<f64>, sns: &SnsData| {
            (0..n).any(|i| dq[i] > sns.hi[i] + tol(sns.hi[i]) || dq[i] < sns.lo[i] - tol(sns.lo[i]))
        };
        if !outside(&self.dq, sns) {
            return (1.0, 0, false);
        }
        let j = &self.manip.jt;
        // q̇_N = q̇ − J#·V1: what the secondary tasks and criteria added.
        sns.w.fill(true);
        sns.rhs.copy_from(&self.v1);
        weighted_solve(j, &sns.w, delta, &mut sns.jw, &mut sns.gram, &mut sns.rhs, &mut sns.a);
        sns.dq_n.copy_from(&self.dq);
        sns.dq_n -= &sns.a;
        sns.a0.copy_from(&sns.a);
        sns.n0.copy_from(&sns.dq_n);
        if self.secondary.is_empty() {
            // One lower level: the projected criterion (solve_efficient does not split it out).
            sns.levels.column_mut(0).copy_from(&sns.n0);
        }
        if n <= m + 1 {
            return self.saturate_one_dof(delta);
        }
        let s = 1.0;
        let mut saturated = 0;
        let mut scale = 1.0;
        let mut s_best: f64 = -1.0;
        loop {
            // q̇ = q̇_N + (JW)#(s·V1 − J·q̇_N)
            sns.rhs.copy_from(&self.v1);
            sns.rhs *= s;
            sns.rhs.gemv(-1.0, j, &sns.dq_n, 1.0);
            let ok = weighted_solve(j, &sns.w, delta, &mut sns.jw, &mut sns.gram, &mut sns.rhs, &mut self.dq);
            self.dq += &sns.dq_n;
            if ok && !outside(&self.dq, sns) {
                break;
            }
            let free = sns.w.iter().filter(|&&x| x).count();
            // The joint to take out: the one whose bound limits the task scale most, or, when
            // the task alone fits (a joint of the null-space contribution is outside), the
            // farthest outside.
            let mut critical = None;
            if ok {
                sns.rhs.copy_from(&self.v1);
                weighted_solve(j, &sns.w, delta, &mut sns.jw, &mut sns.gram, &mut sns.rhs, &mut sns.a);
                sns.b.copy_from(&self.dq);
                sns.b.axpy(-s, &sns.a, 1.0);
                let (sc, joint) = task_scaling_factor(&sns.a, &sns.b, &sns.lo, &sns.hi);
                // A scale of 0 is also what an infeasible box returns: only a positive one counts.
                if sc > s_best.max(0.0) {
                    s_best = sc;
                    sns.w_best.copy_from_slice(&sns.w);
                    sns.dq_n_best.copy_from(&sns.dq_n);
                }
                if sc < s {
                    critical = joint;
                }
                if critical.is_none() {
                    let mut worst = 0.0;
                    for i in (0..n).filter(|&i| sns.w[i]) {
                        let over = (self.dq[i] - sns.hi[i]).max(sns.lo[i] - self.dq[i]);
                        if over > worst {
                            worst = over;
                            critical = Some(i);
                        }
                    }
                }
            }
            match critical {
                Some(c) if free > m => {
                    // Held at the bound it meets: the one it is past, else the one a moves it to.
                    let up = if self.dq[c] > sns.hi[c] {
                        true
                    } else if self.dq[c] < sns.lo[c] {
                        false
                    } else {
                        sns.a[c] > 0.0
                    };
                    sns.w[c] = false;
                    sns.dq_n[c] = if up { sns.hi[c] } else { sns.lo[c] };
                    saturated += 1;
                }
                _ => {
                    // No joint left to give way. Start from the last q̇ moved onto the task,
                    // p = s·J#V1 + (I − J#J)·q̇_last (inside the box for a smooth reference: the
                    // acceleration bound is centred on q̇_last), with s = 1 if that fits, else
                    // the largest that does; then go from p toward the unbounded solution
                    // q̇_d = J#V1 + q̇_N0 as far as the box allows. Both meet J·q̇ = s·V1, so
                    // every point between does.
                    sns.rhs.gemv(1.0, j, &self.dq_last, 0.0);
                    weighted_solve(j, &sns.w_all, delta, &mut sns.jw, &mut sns.gram, &mut sns.rhs, &mut sns.b);
                    sns.b.axpy(1.0, &self.dq_last, -1.0);
                    let scale_from = |b: &DVector<f64>, sns: &SnsData| {
                        if within(&sns.a0, 1.0, b, sns) {
                            1.0
                        } else {
                            let s = task_scaling_factor(&sns.a0, b, &sns.lo, &sns.hi).0;
                            if within(&sns.a0, s, b, sns) {
                                s
                            } else {
                                -1.0
                            }
                        }
                    };
                    let mut s1 = scale_from(&sns.b, sns);
                    // Without an acceleration bound the last q̇'s null-space part can itself be
                    // outside the box: then from zero null motion.
                    let s0 = scale_from(&sns.z, sns);
                    if s0 > s1 {
                        sns.b.fill(0.0);
                        s1 = s0;
                    }
                    let s1 = s1.max(0.0);
                    sns.b.axpy(s1, &sns.a0, 1.0);
                    if s1 >= 1.0 {
                        // The secondary levels in priority order: from p toward J#V1 plus the
                        // first level's contribution as far as the box allows, then, only if
                        // that level was met in full, toward the next one's, and so on.
                        sns.dq_n.copy_from(&sns.a0);
                        for l in 0..sns.levels.ncols() {
                            sns.dq_n += &sns.levels.column(l);
                            sns.a.copy_from(&sns.dq_n);
                            sns.a -= &sns.b;
                            if within(&sns.a, 1.0, &sns.b, sns) {
                                sns.b.copy_from(&sns.dq_n);
                            } else {
                                let k = task_scaling_factor(&sns.a, &sns.b, &sns.lo, &sns.hi).0;
                                sns.b.axpy(k, &sns.a, 1.0);
                                break;
                            }
                        }
                    }
                    self.dq.copy_from(&sns.b);
                    scale = s1;
                    if s_best > s1 || (s_best >= 0.0 && !within(&self.dq, 1.0, &sns.z, sns)) {
                        // Flacco's answer: the W and q̇_N of the largest task scale seen.
                        scale = s_best.max(0.0);
                        sns.w.copy_from_slice(&sns.w_best);
                        sns.dq_n.copy_from(&sns.dq_n_best);
                        sns.rhs.copy_from(&self.v1);
                        sns.rhs *= scale;
                        sns.rhs.gemv(-1.0, j, &sns.dq_n, 1.0);
                        weighted_solve(j, &sns.w, delta, &mut sns.jw, &mut sns.gram, &mut sns.rhs, &mut self.dq);
                        self.dq += &sns.dq_n;
                    }
                    saturated = (0..n)
                        .filter(|&i| {
                            self.dq[i] >= sns.hi[i] - tol(sns.hi[i]) || self.dq[i] <= sns.lo[i] + tol(sns.lo[i])
                        })
                        .count();
                    break;
                }
            }
        }
        let s = scale;
        // Rounding, or a box the task cannot be scaled into (it must slow down faster than the
        // acceleration bound allows): clamp, the bounds are physical.
        let clamped = outside(&self.dq, sns);
        for i in 0..n {
            self.dq[i] = self.dq[i].clamp(sns.lo[i], sns.hi[i]);
        }
        (s, saturated, clamped)
    }

    /// dq = J⁺ V + (I − J⁺J) K without forming J⁺ (seed 000 "Considerações Computacionais"):
    /// solve (J Jᵀ + δI) x = V − J K, then dq = Jᵀ x + K.
    ///
    /// The seed prints the right-hand side as V* + J·K; expanding J⁺V + (I − J⁺J)K with
    /// J⁺ = Jᵀ(JJᵀ)⁻¹ gives Jᵀ(JJᵀ)⁻¹(V − JK) + K, so the sign of J·K must be minus.
    fn solve_efficient(&mut self, delta: f64) {
        let m = self.v1.len();
        let j = &self.manip.jt;
        self.x.copy_from(&self.v1);
        self.x.gemv(-1.0, j, &self.criterion, 1.0);
        gram_rows(j, &mut self.a);
        for i in 0..m {
            self.a[(i, i)] += delta;
        }
        if cholesky_in_place(&mut self.a, m) {
            cholesky_solve_in_place(&self.a, m, self.x.as_mut_slice());
            self.dq.copy_from(&self.criterion);
            self.dq.gemv_tr(1.0, j, &self.x, 1.0);
        } else {
            // Exactly singular with δ = 0: fall back to the SVD pseudo-inverse.
            self.svd1.compute(j);
            self.svd1.pseudo_inverse_into(PINV_RTOL, &mut self.j1_pinv);
            self.dq.copy_from(&self.criterion);
            self.dq.gemv(1.0, &self.j1_pinv, &self.x, 1.0);
        }
    }

    /// J1# = Jᵀ(J Jᵀ + δI)⁻¹, or the SVD pseudo-inverse if that system is singular.
    fn primary_inverse(&mut self, delta: f64) {
        let m = self.v1.len();
        let j = &self.manip.jt;
        gram_rows(j, &mut self.a);
        for i in 0..m {
            self.a[(i, i)] += delta;
        }
        if cholesky_in_place(&mut self.a, m) {
            // Column c of J1# is Jᵀ (A⁻¹ e_c).
            for c in 0..m {
                self.x.fill(0.0);
                self.x[c] = 1.0;
                cholesky_solve_in_place(&self.a, m, self.x.as_mut_slice());
                let mut col = self.j1_pinv.column_mut(c);
                col.gemv_tr(1.0, j, &self.x, 0.0);
            }
        } else {
            self.svd1.compute(j);
            self.svd1.pseudo_inverse_into(PINV_RTOL, &mut self.j1_pinv);
        }
    }

    /// Strict task priority (seed 000, "sub-tarefa menos prioritária por uma trajetória"):
    /// dq = J1⁺V1; P = I − J1⁺J1; then for each lower task k, J̃ = J_k P,
    /// dq += J̃⁺(V_k** − J_k dq), P −= J̃⁺J̃; finally dq += P K. For two tasks this is the seed's
    /// dq = J1⁺V1 + J̃⁺(V2 − J2 J1⁺ V1) + (I − J1⁺J1 − J̃⁺J̃) K2.
    fn solve_task_priority(&mut self, model: &RobotModel, q: &[f64], delta: f64) {
        let n = model.nq();
        self.primary_inverse(delta);
        self.dq.gemv(1.0, &self.j1_pinv, &self.v1, 0.0);
        self.projector.fill_with_identity();
        gemm_into(&mut self.projector, -1.0, &self.j1_pinv, &self.manip.jt, 1.0);
        // Each level's contribution is kept (`sns.levels`, the criterion last) so that the
        // bounds can give way level by level, the lowest first.
        let mut level = 0;
        for (task, slot) in self.config.secondary.iter().zip(self.secondary.iter_mut()) {
            match task {
                SecondaryTask::JointPosition { gain } => {
                    slot.jk.fill_with_identity();
                    for i in 0..n {
                        slot.vk[i] = slot.target_velocity[i] + gain[i] * (slot.target[i] - q[i]);
                    }
                }
                SecondaryTask::PointPosition { joint, point, axes, gain } => {
                    let p = self.kin.frames[*joint].transform_point(point);
                    frame_jacobian(model, &mut self.kin, *joint, &p);
                    let mut r = 0;
                    for (a, &on) in axes.iter().enumerate() {
                        if on {
                            slot.jk.row_mut(r).copy_from(&self.kin.frame_jacobian.row(a));
                            slot.vk[r] = slot.target_velocity[r] + gain * (slot.target[r] - p[a]);
                            r += 1;
                        }
                    }
                }
            }
            gemm_into(&mut slot.jtilde, 1.0, &slot.jk, &self.projector, 0.0);
            slot.vk.gemv(-1.0, &slot.jk, &self.dq, 1.0);
            slot.svd.compute(&slot.jtilde);
            slot.svd.pseudo_inverse_into(PINV_RTOL, &mut slot.pinv);
            self.tmp_n.gemv(1.0, &slot.pinv, &slot.vk, 0.0);
            self.dq += &self.tmp_n;
            self.sns.levels.column_mut(level).copy_from(&self.tmp_n);
            level += 1;
            gemm_into(&mut self.tmp_nn, 1.0, &slot.pinv, &slot.jtilde, 0.0);
            self.projector -= &self.tmp_nn;
        }
        self.tmp_n.gemv(1.0, &self.projector, &self.criterion, 0.0);
        self.dq += &self.tmp_n;
        self.sns.levels.column_mut(level).copy_from(&self.tmp_n);
    }

    /// Computed acceleration (seed 000): d²q* = J⁺ [V'* − J̇ q̇] on the task rows, with the same
    /// regularised inverse as the velocity law. Result in `self.ddq`.
    pub fn computed_acceleration(
        &mut self,
        model: &RobotModel,
        q: &[f64],
        qd: &[f64],
        accel: &[f64; 6],
    ) -> Result<(), ConfigError> {
        let n = model.nq();
        if self.config.task.is_tool_axis() {
            // Its rows turn with the tool: J̇ would need the rotation's term too.
            return Err(ConfigError::range("computed_acceleration: the task", "not tool_axis", "tool_axis"));
        }
        if q.len() != n || qd.len() != n {
            return Err(ConfigError::WrongLength {
                what: "computed_acceleration: q and q̇".into(),
                expected: n,
                got: q.len().min(qd.len()),
            });
        }
        if !q.iter().chain(qd).chain(accel).all(|v| v.is_finite()) {
            return Err(ConfigError::range(
                "computed_acceleration: q, q̇ and the acceleration",
                "finite",
                (q, qd, accel),
            ));
        }
        fk_and_jacobian(model, &mut self.kin, q);
        compute_hessian(model, &mut self.kin);
        jacobian_derivative(model, &mut self.kin, qd);
        self.manip.load_task_jacobian(&self.kin);
        let w = self.manip.yoshikawa();
        let delta = self.config.regularisation.delta(w);
        let rows = self.config.task;
        for (i, &row) in rows.rows().iter().enumerate() {
            let jdq: f64 = (0..n).map(|c| self.kin.jacobian_dot[(row, c)] * qd[c]).sum();
            self.v1[i] = accel[row] - jdq;
        }
        self.primary_inverse(delta);
        self.ddq.gemv(1.0, &self.j1_pinv, &self.v1, 0.0);
        Ok(())
    }
}

/// out = (JW)#·rhs with W = diag(w), (JW)# = W·Jᵀ(J·W·Jᵀ + δI)⁻¹ (W² = W). `rhs` is overwritten.
/// False when J·W·Jᵀ + δI is not positive definite (JW lost rank with δ = 0); `out` is then zero.
fn weighted_solve(
    j: &DMatrix<f64>,
    w: &[bool],
    delta: f64,
    jw: &mut DMatrix<f64>,
    gram: &mut DMatrix<f64>,
    rhs: &mut DVector<f64>,
    out: &mut DVector<f64>,
) -> bool {
    let m = j.nrows();
    jw.copy_from(j);
    for (c, &on) in w.iter().enumerate() {
        if !on {
            jw.column_mut(c).fill(0.0);
        }
    }
    gram_rows(jw, gram);
    let scale = (0..m).map(|i| gram[(i, i)]).fold(0.0, f64::max);
    for i in 0..m {
        gram[(i, i)] += delta;
    }
    let pd = cholesky_in_place(gram, m) && (0..m).all(|i| gram[(i, i)] * gram[(i, i)] > 1e-12 * scale);
    if !pd {
        out.fill(0.0);
        return false;
    }
    cholesky_solve_in_place(gram, m, rhs.as_mut_slice());
    out.gemv_tr(1.0, jw, rhs, 0.0);
    true
}

/// Whether s·a + b is inside the bounds for every joint.
fn within(a: &DVector<f64>, s: f64, b: &DVector<f64>, sns: &SnsData) -> bool {
    (0..a.len()).all(|i| {
        let v = s * a[i] + b[i];
        v <= sns.hi[i] + 1e-12 * sns.hi[i].abs().max(1.0) && v >= sns.lo[i] - 1e-12 * sns.lo[i].abs().max(1.0)
    })
}

/// Flacco et al.'s task scaling factor: the largest s ∈ [0, 1] with lo ≤ s·a + b ≤ hi for every
/// joint, and the joint whose bound gives it (the most critical one). 0 when no s ≥ 0 fits.
fn task_scaling_factor(
    a: &DVector<f64>,
    b: &DVector<f64>,
    lo: &DVector<f64>,
    hi: &DVector<f64>,
) -> (f64, Option<usize>) {
    let (mut smax, mut smin, mut joint) = (f64::INFINITY, f64::NEG_INFINITY, None);
    let mut stuck = false;
    for i in 0..a.len() {
        if a[i].abs() < 1e-12 {
            // s does not move this joint: it fits at every s or at none.
            stuck |= b[i] > hi[i] + 1e-12 * hi[i].abs().max(1.0) || b[i] < lo[i] - 1e-12 * lo[i].abs().max(1.0);
            continue;
        }
        let (mut l, mut h) = ((lo[i] - b[i]) / a[i], (hi[i] - b[i]) / a[i]);
        if l > h {
            std::mem::swap(&mut l, &mut h);
        }
        if h < smax {
            smax = h;
            joint = Some(i);
        }
        smin = smin.max(l);
    }
    if stuck || smin > smax || smax < 0.0 || smin > 1.0 {
        (0.0, joint)
    } else {
        (smax.min(1.0), joint)
    }
}
