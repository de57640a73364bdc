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
use crate::spatial::{pose_error, Frame};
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
    /// Scale the whole joint velocity when a joint would exceed its velocity limit.
    pub limit_velocity: bool,
    /// Scale the step so no joint position passes its limit.
    pub limit_position: bool,
    /// Per joint |q̈*| bound (rad/s² or m/s²) on the change of dq* between steps; empty: none.
    /// Applied as one factor on the change, so the change keeps its direction.
    pub max_acceleration: Vec<f64>,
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
    /// Joint velocity (or its change, for an acceleration limit) scaled down, direction kept.
    VelocityLimited,
    /// Step shortened so no joint passes its position limit.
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
    /// Factor applied for velocity limits (1 = none).
    pub velocity_scale: f64,
    /// Factor applied to the change of dq* for acceleration limits (1 = none).
    pub acceleration_scale: f64,
    /// Factor applied for position limits (1 = none).
    pub position_scale: f64,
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
            velocity_scale: 0.0,
            acceleration_scale: 0.0,
            position_scale: 0.0,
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

        // Closed-loop primary reference V1 = V* + Kp (X* − X), on the task rows.
        let err = pose_error(&r.pose, &self.kin.tip);
        let task = self.config.task;
        for (i, &row) in task.rows().iter().enumerate() {
            self.v1[i] = r.twist[row] + self.config.pose_gain * err[row];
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

        if self.secondary.is_empty() {
            self.solve_efficient(delta);
        } else {
            self.solve_task_priority(model, q, delta);
        }

        // Velocity limits: one common factor keeps the Cartesian direction of J·dq.
        let mut vscale: f64 = 1.0;
        if self.config.limit_velocity {
            for (j, &v) in model.joints.iter().zip(self.dq.iter()) {
                if v.abs() > j.max_velocity {
                    vscale = vscale.min(j.max_velocity / v.abs());
                }
            }
            self.dq *= vscale;
        }
        // Acceleration limits: dq* = dq_last + s·(dq − dq_last) with one s for all joints.
        // Scaling the change (not dq itself) keeps a decelerating arm decelerating.
        let mut ascale: f64 = 1.0;
        if !self.config.max_acceleration.is_empty() {
            for ((&a, &v), &v0) in self.config.max_acceleration.iter().zip(self.dq.iter()).zip(self.dq_last.iter()) {
                let change = (v - v0).abs();
                if change > a * dt {
                    ascale = ascale.min(a * dt / change);
                }
            }
            if ascale < 1.0 {
                for i in 0..n {
                    self.dq[i] = self.dq_last[i] + ascale * (self.dq[i] - self.dq_last[i]);
                }
            }
        }
        // Position limits: shorten the step so no joint passes its bound.
        let mut pscale: f64 = 1.0;
        if self.config.limit_position {
            for ((j, &v), &qi) in model.joints.iter().zip(self.dq.iter()).zip(q) {
                let next = qi + v * dt;
                if v > 0.0 && next > j.upper {
                    pscale = pscale.min(((j.upper - qi) / (v * dt)).max(0.0));
                } else if v < 0.0 && next < j.lower {
                    pscale = pscale.min(((j.lower - qi) / (v * dt)).max(0.0));
                }
            }
            self.dq *= pscale;
        }
        for i in 0..n {
            self.q_next[i] = q[i] + self.dq[i] * dt;
        }
        self.dq_last.copy_from_slice(self.dq.as_slice());
        // A singularity is reported ahead of the velocity and acceleration limits it causes.
        let status = if pscale < 1.0 {
            ResolverStatus::PositionLimited
        } else if delta > 0.0 {
            ResolverStatus::NearSingularity
        } else if vscale < 1.0 || ascale < 1.0 {
            ResolverStatus::VelocityLimited
        } else {
            ResolverStatus::Ok
        };
        StepReport {
            status,
            manipulability: w,
            delta,
            velocity_scale: vscale,
            acceleration_scale: ascale,
            position_scale: pscale,
            position_error,
            orientation_error,
        }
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
            self.dq.gemv(1.0, &slot.pinv, &slot.vk, 1.0);
            gemm_into(&mut self.tmp_nn, 1.0, &slot.pinv, &slot.jtilde, 0.0);
            self.projector -= &self.tmp_nn;
        }
        self.dq.gemv(1.0, &self.projector, &self.criterion, 1.0);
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
