//! Forward kinematics, the geometric Jacobian, its time derivative and the kinematic Hessian.
//!
//! All functions are `f(model, data, ...)` and write only into the preallocated `data`.

use nalgebra::{Matrix6xX, Vector3};

use crate::model::{JointKind, RobotModel};
// The spatial types and maps moved below the model; re-exported where they were.
pub use crate::spatial::{axis_angle_matrix, orientation_error, rotation_log, Frame};

/// Per-call workspace for one model: every buffer is sized once, in [`KinematicsData::new`].
#[derive(Debug, Clone)]
pub struct KinematicsData {
    /// Pose of each joint frame (the frame of the link the joint moves), in the base frame.
    pub frames: Vec<Frame>,
    /// Pose of the tip link in the base frame.
    pub tip: Frame,
    /// Joint axes in the base frame.
    pub axes: Vec<Vector3<f64>>,
    /// Geometric Jacobian at the tip, base frame, rows `[v; w]`.
    pub jacobian: Matrix6xX<f64>,
    /// Kinematic Hessian: column `k * n + i` is dJ_i/dq_k.
    pub hessian: Matrix6xX<f64>,
    /// Time derivative of the Jacobian for the q̇ given to [`jacobian_derivative`].
    pub jacobian_dot: Matrix6xX<f64>,
    /// Jacobian of an intermediate frame (see [`frame_jacobian`]).
    pub frame_jacobian: Matrix6xX<f64>,
}

impl KinematicsData {
    pub fn new(model: &RobotModel) -> Self {
        let n = model.nq();
        KinematicsData {
            frames: vec![Frame::identity(); n],
            tip: Frame::identity(),
            axes: vec![Vector3::zeros(); n],
            jacobian: Matrix6xX::zeros(n),
            hessian: Matrix6xX::zeros(n * n),
            jacobian_dot: Matrix6xX::zeros(n),
            frame_jacobian: Matrix6xX::zeros(n),
        }
    }
}

/// Pose of every joint frame and of the tip for joint positions `q`.
pub fn forward_kinematics(model: &RobotModel, data: &mut KinematicsData, q: &[f64]) {
    debug_assert_eq!(q.len(), model.nq());
    let mut parent = Frame::identity();
    for (i, j) in model.joints.iter().enumerate() {
        let at_zero = parent.compose(&j.origin);
        let f = match j.kind {
            JointKind::Revolute | JointKind::Continuous => {
                Frame { rot: at_zero.rot * axis_angle_matrix(&j.axis, q[i]), pos: at_zero.pos }
            }
            JointKind::Prismatic => Frame { rot: at_zero.rot, pos: at_zero.pos + at_zero.rot * (j.axis * q[i]) },
        };
        data.axes[i] = at_zero.rot * j.axis;
        data.frames[i] = f;
        parent = f;
    }
    data.tip = parent.compose(&model.tip_offset);
}

/// Geometric Jacobian at the tip (needs [`forward_kinematics`] first).
pub fn compute_jacobian(model: &RobotModel, data: &mut KinematicsData) {
    let pe = data.tip.pos;
    for (i, j) in model.joints.iter().enumerate() {
        let z = data.axes[i];
        let (lin, ang) =
            if j.kind.is_rotational() { (z.cross(&(pe - data.frames[i].pos)), z) } else { (z, Vector3::zeros()) };
        let mut c = data.jacobian.column_mut(i);
        c.fixed_rows_mut::<3>(0).copy_from(&lin);
        c.fixed_rows_mut::<3>(3).copy_from(&ang);
    }
}

/// Forward kinematics followed by the tip Jacobian.
pub fn fk_and_jacobian(model: &RobotModel, data: &mut KinematicsData, q: &[f64]) {
    forward_kinematics(model, data, q);
    compute_jacobian(model, data);
}

/// Geometric Jacobian of a point `point` (base frame) carried by the body of joint `frame`, into
/// `data.frame_jacobian`; columns of joints after `frame` are zero.
pub fn frame_jacobian(model: &RobotModel, data: &mut KinematicsData, frame: usize, point: &Vector3<f64>) {
    data.frame_jacobian.fill(0.0);
    for (i, j) in model.joints.iter().enumerate().take(frame + 1) {
        let z = data.axes[i];
        let (lin, ang) =
            if j.kind.is_rotational() { (z.cross(&(point - data.frames[i].pos)), z) } else { (z, Vector3::zeros()) };
        let mut c = data.frame_jacobian.column_mut(i);
        c.fixed_rows_mut::<3>(0).copy_from(&lin);
        c.fixed_rows_mut::<3>(3).copy_from(&ang);
    }
}

/// Kinematic Hessian dJ/dq (needs [`compute_jacobian`] first). With w_k, v_k the angular and
/// linear parts of column k: for revolute i, dJw_i/dq_k = w_k x w_i (k < i) and
/// dJv_i/dq_k = w_min(i,k) x v_max(i,k); prismatic columns have dJv_i/dq_k = w_k x z_i (k < i).
pub fn compute_hessian(model: &RobotModel, data: &mut KinematicsData) {
    let n = model.nq();
    let jac = &data.jacobian;
    for k in 0..n {
        let wk: Vector3<f64> = jac.fixed_view::<3, 1>(3, k).into();
        let vk: Vector3<f64> = jac.fixed_view::<3, 1>(0, k).into();
        for i in 0..n {
            let wi: Vector3<f64> = jac.fixed_view::<3, 1>(3, i).into();
            let vi: Vector3<f64> = jac.fixed_view::<3, 1>(0, i).into();
            let (lin, ang) = if model.joints[i].kind.is_rotational() {
                let ang = if k < i { wk.cross(&wi) } else { Vector3::zeros() };
                let lin = if k < i { wk.cross(&vi) } else { wi.cross(&vk) };
                (lin, ang)
            } else {
                // Prismatic column [z_i; 0]: only the rotation of earlier joints turns z_i.
                (if k < i { wk.cross(&vi) } else { Vector3::zeros() }, Vector3::zeros())
            };
            let mut c = data.hessian.column_mut(k * n + i);
            c.fixed_rows_mut::<3>(0).copy_from(&lin);
            c.fixed_rows_mut::<3>(3).copy_from(&ang);
        }
    }
}

/// J̇·q̇ (the tip's acceleration at q̈ = 0, rows `[v; w]`) in O(n), without the Hessian (needs
/// [`compute_jacobian`] first). Summing the Hessian terms of [`compute_hessian`] over q̇:
/// column i contributes q̇_i·[ω_<i × v_i + w_i × V_≥i; ω_<i × w_i] (revolute) or
/// q̇_i·[ω_<i × v_i; 0] (prismatic), with ω_<i = Σ_{k<i} q̇_k·w_k and V_≥i = Σ_{k≥i} q̇_k·v_k.
pub fn jacobian_dot_times_velocity(model: &RobotModel, data: &KinematicsData, qd: &[f64]) -> [f64; 6] {
    let n = model.nq();
    let jac = &data.jacobian;
    let col = |i: usize| -> (Vector3<f64>, Vector3<f64>) {
        (jac.fixed_view::<3, 1>(0, i).into(), jac.fixed_view::<3, 1>(3, i).into())
    };
    let mut v_suffix = Vector3::zeros();
    for (i, &qdi) in qd.iter().enumerate().take(n) {
        v_suffix += col(i).0 * qdi;
    }
    let (mut w_prefix, mut lin, mut ang) = (Vector3::zeros(), Vector3::zeros(), Vector3::zeros());
    for (i, &qdi) in qd.iter().enumerate().take(n) {
        let (vi, wi) = col(i);
        if model.joints[i].kind.is_rotational() {
            lin += (w_prefix.cross(&vi) + wi.cross(&v_suffix)) * qdi;
            ang += w_prefix.cross(&wi) * qdi;
        } else {
            lin += w_prefix.cross(&vi) * qdi;
        }
        v_suffix -= vi * qdi;
        w_prefix += wi * qdi;
    }
    [lin.x, lin.y, lin.z, ang.x, ang.y, ang.z]
}

/// dJ/dt = sum_k dJ/dq_k q̇_k (needs [`compute_hessian`] first).
pub fn jacobian_derivative(model: &RobotModel, data: &mut KinematicsData, qd: &[f64]) {
    let n = model.nq();
    data.jacobian_dot.fill(0.0);
    for (k, &qdk) in qd.iter().enumerate().take(n) {
        if qdk != 0.0 {
            for i in 0..n {
                data.jacobian_dot.column_mut(i).axpy(qdk, &data.hessian.column(k * n + i), 1.0);
            }
        }
    }
}
