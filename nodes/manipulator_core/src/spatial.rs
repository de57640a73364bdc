//! Rigid transforms and rotations, below the model and the kinematics (both use them): the
//! transform, Rodrigues' formula, the rotation logarithm, and the pose error of a tip against a
//! goal in the `[vx, vy, vz, wx, wy, wz]` row order of the task space.

use nalgebra::{Matrix3, Vector3, Vector6};

/// A twist `[v; ω]` (m/s, rad/s): the linear velocity first, then the angular one, in the task
/// space's row order.
pub type Twist = Vector6<f64>;

/// A wrench `[f; m]` (N, N·m): the force first, then the moment.
pub type Wrench = Vector6<f64>;

/// A twist or a wrench from its two parts.
pub fn stack(linear: &Vector3<f64>, angular: &Vector3<f64>) -> Vector6<f64> {
    Vector6::new(linear.x, linear.y, linear.z, angular.x, angular.y, angular.z)
}

/// The linear (force) part of a twist (wrench).
pub fn linear(v: &Vector6<f64>) -> Vector3<f64> {
    Vector3::new(v[0], v[1], v[2])
}

/// The angular (moment) part of a twist (wrench).
pub fn angular(v: &Vector6<f64>) -> Vector3<f64> {
    Vector3::new(v[3], v[4], v[5])
}

/// A twist or a wrench with both parts rotated by `r` (a change of the frame it is expressed
/// in, about the same point).
pub fn rotate(r: &Matrix3<f64>, v: &Vector6<f64>) -> Vector6<f64> {
    stack(&(r * linear(v)), &(r * angular(v)))
}

/// A rigid transform (rotation matrix and translation): maps child coordinates to parent ones.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame {
    pub rot: Matrix3<f64>,
    pub pos: Vector3<f64>,
}

impl Frame {
    pub fn identity() -> Frame {
        Frame { rot: Matrix3::identity(), pos: Vector3::zeros() }
    }

    /// `self * other`: first `other`, then `self`.
    #[inline]
    pub fn compose(&self, other: &Frame) -> Frame {
        Frame { rot: self.rot * other.rot, pos: self.rot * other.pos + self.pos }
    }

    pub fn inverse(&self) -> Frame {
        let rt = self.rot.transpose();
        Frame { rot: rt, pos: -(rt * self.pos) }
    }

    #[inline]
    pub fn transform_point(&self, p: &Vector3<f64>) -> Vector3<f64> {
        self.rot * p + self.pos
    }
}

/// Rotation by `angle` about the unit `axis` (Rodrigues' formula).
#[inline]
pub fn axis_angle_matrix(axis: &Vector3<f64>, angle: f64) -> Matrix3<f64> {
    let (s, c) = angle.sin_cos();
    let t = 1.0 - c;
    let (x, y, z) = (axis.x, axis.y, axis.z);
    Matrix3::new(
        t * x * x + c,
        t * x * y - s * z,
        t * x * z + s * y,
        t * x * y + s * z,
        t * y * y + c,
        t * y * z - s * x,
        t * x * z - s * y,
        t * y * z + s * x,
        t * z * z + c,
    )
}

/// Rotation of the rotation vector θ·k (the exp map, inverse of [`rotation_log`]); the identity
/// for the zero vector.
#[inline]
/// The rotation vector (angle times unit axis) of the smallest rotation that turns unit vector
/// `a` onto unit vector `b`; for opposite vectors, π about an axis perpendicular to `a`.
pub fn turn_between(a: &Vector3<f64>, b: &Vector3<f64>) -> Vector3<f64> {
    let c = a.cross(b);
    let angle = c.norm().atan2(a.dot(b));
    let axis = if c.norm() > 1e-12 {
        c / c.norm()
    } else {
        a.cross(&Vector3::x()).try_normalize(1e-6).unwrap_or_else(|| a.cross(&Vector3::y()).normalize())
    };
    axis * angle
}

pub fn rotation_exp(v: &Vector3<f64>) -> Matrix3<f64> {
    let angle = v.norm();
    if angle > 0.0 {
        axis_angle_matrix(&(v / angle), angle)
    } else {
        Matrix3::identity()
    }
}

/// Rotation vector θ·k of a rotation matrix (the log map), accurate over the whole range
/// 0 ≤ θ ≤ π: the angle from atan2 of the skew and symmetric parts, and near θ = π the axis from
/// the symmetric part R + Rᵀ = 2 cos θ I + 2 (1 − cos θ) k kᵀ, where the skew part vanishes.
pub fn rotation_log(r: &Matrix3<f64>) -> Vector3<f64> {
    if !r.iter().all(|v| v.is_finite()) {
        // The clamp below would turn an infinite trace into a plausible angle.
        return Vector3::repeat(f64::NAN);
    }
    let skew = Vector3::new(r[(2, 1)] - r[(1, 2)], r[(0, 2)] - r[(2, 0)], r[(1, 0)] - r[(0, 1)]) * 0.5; // sin θ · k
    let c = ((r.trace() - 1.0) * 0.5).clamp(-1.0, 1.0);
    let s = skew.norm();
    let theta = s.atan2(c);
    if theta < 1e-6 {
        // θ k = skew (1 + θ²/6 + …)
        return skew * (1.0 + theta * theta / 6.0);
    }
    if c > -0.5 {
        return skew * (theta / s);
    }
    // Near π: k kᵀ = (R + Rᵀ − 2c I) / (2 (1 − c)); take the largest diagonal for accuracy.
    let sym = (r + r.transpose() - Matrix3::identity() * (2.0 * c)) / (2.0 * (1.0 - c));
    let i = (0..3).max_by(|&a, &b| sym[(a, a)].total_cmp(&sym[(b, b)])).unwrap_or(0);
    let mut k: Vector3<f64> = sym.column(i).into();
    k /= k.norm();
    if k.dot(&skew) < 0.0 {
        k = -k;
    }
    k * theta
}

/// Orientation error of `actual` relative to `desired` as a rotation vector in the base frame:
/// log(R_d R_a^T). Unlike the difference of rotation-matrix elements, it is a true rotation and
/// its magnitude is the angle still to turn.
pub fn orientation_error(desired: &Matrix3<f64>, actual: &Matrix3<f64>) -> Vector3<f64> {
    rotation_log(&(desired * actual.transpose()))
}

/// Pose error of `actual` against `goal`, rows `[x, y, z, rx, ry, rz]`: the position difference
/// and the orientation error ([`orientation_error`]), both in the base frame.
pub fn pose_error(goal: &Frame, actual: &Frame) -> [f64; 6] {
    let ep = goal.pos - actual.pos;
    let eo = orientation_error(&goal.rot, &actual.rot);
    [ep.x, ep.y, ep.z, eo.x, eo.y, eo.z]
}
