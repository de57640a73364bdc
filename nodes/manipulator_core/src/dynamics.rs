//! Rigid-body dynamics from the URDF inertials (seed 000 §5.3): recursive Newton–Euler inverse
//! dynamics τ = M(q) q̈ + C(q, q̇) q̇ + g(q), the joint-space inertia matrix by the composite
//! rigid body algorithm, gravity and Coriolis/centrifugal terms apart, forward dynamics by a
//! Cholesky solve of M, joint friction, and the mechanical energy. All in the base frame, in a
//! preallocated workspace.

use nalgebra::{DMatrix, DVector, Matrix3, Vector3, Vector6};

use crate::kinematics::{forward_kinematics, KinematicsData};
use crate::linalg::{cholesky_in_place, cholesky_solve_in_place};
use crate::model::RobotModel;

/// Viscous and Coulomb friction per joint: τ_f = b q̇ + c sign(q̇).
#[derive(Debug, Clone, PartialEq)]
pub struct Friction {
    pub viscous: Vec<f64>,
    pub coulomb: Vec<f64>,
}

impl Friction {
    pub fn none(n: usize) -> Friction {
        Friction { viscous: vec![0.0; n], coulomb: vec![0.0; n] }
    }

    /// The URDF `<dynamics damping friction>` of each joint.
    pub fn from_urdf(model: &RobotModel) -> Friction {
        Friction {
            viscous: model.joints.iter().map(|j| j.damping).collect(),
            coulomb: model.joints.iter().map(|j| j.friction).collect(),
        }
    }

    pub fn torque(&self, i: usize, qd: f64) -> f64 {
        // A smooth sign (tanh over 1e-4 rad/s) keeps the integrators well posed at rest.
        self.viscous[i] * qd + self.coulomb[i] * (qd / 1e-4).tanh()
    }
}

/// Standard gravity in the base frame (m/s², z up), the default of every workspace.
pub const GRAVITY: Vector3<f64> = Vector3::new(0.0, 0.0, -9.81);

/// Workspace of the dynamics algorithms for one model.
#[derive(Debug, Clone)]
pub struct DynamicsData {
    pub kin: KinematicsData,
    /// Gravity vector in the base frame (m/s²).
    pub gravity: Vector3<f64>,
    w: Vec<Vector3<f64>>,
    wd: Vec<Vector3<f64>>,
    a: Vec<Vector3<f64>>,
    f: Vec<Vector3<f64>>,
    n: Vec<Vector3<f64>>,
    /// The composite body of bodies i…n−1 moved by joint i's motion S_i (a spatial force).
    composite_force: Vec<Vector6<f64>>,
    /// Joint motion subspaces [ω; v at the base origin].
    s: Vec<Vector6<f64>>,
    /// Output of [`rnea`].
    pub tau: DVector<f64>,
    /// Output of [`crba`].
    pub mass_matrix: DMatrix<f64>,
    /// Output of [`forward_dynamics`].
    pub qdd: DVector<f64>,
    chol: DMatrix<f64>,
    h: DVector<f64>,
}

impl DynamicsData {
    pub fn new(model: &RobotModel) -> Self {
        let n = model.nq();
        DynamicsData {
            kin: KinematicsData::new(model),
            gravity: GRAVITY,
            w: vec![Vector3::zeros(); n],
            wd: vec![Vector3::zeros(); n],
            a: vec![Vector3::zeros(); n],
            f: vec![Vector3::zeros(); n],
            n: vec![Vector3::zeros(); n],
            composite_force: vec![Vector6::zeros(); n],
            s: vec![Vector6::zeros(); n],
            tau: DVector::zeros(n),
            mass_matrix: DMatrix::zeros(n, n),
            qdd: DVector::zeros(n),
            chol: DMatrix::zeros(n, n),
            h: DVector::zeros(n),
        }
    }
}

/// Body inertia (about its COM) and COM, in the base frame, for the current kinematics.
#[inline]
fn body_in_base(model: &RobotModel, data: &KinematicsData, i: usize) -> (f64, Vector3<f64>, Matrix3<f64>) {
    let b = &model.joints[i].inertial;
    let f = &data.frames[i];
    (b.mass, f.transform_point(&b.com), f.rot * b.inertia * f.rot.transpose())
}

/// Inverse dynamics τ = M q̈ + C q̇ + g (no friction) into `data.tau`, Newton–Euler in the base
/// frame: velocities and accelerations outward, forces and moments inward.
pub fn rnea(model: &RobotModel, data: &mut DynamicsData, q: &[f64], qd: &[f64], qdd: &[f64]) {
    newton_euler(model, data, q, Some(qd), Some(qdd));
}

/// The bias h = C(q, q̇) q̇ + g(q) into `data.tau` (RNEA with q̈ = 0).
pub fn bias_torque(model: &RobotModel, data: &mut DynamicsData, q: &[f64], qd: &[f64]) {
    newton_euler(model, data, q, Some(qd), None);
}

/// RNEA with `None` standing for a zero q̇ or q̈, so no caller needs a buffer of zeros.
fn newton_euler(model: &RobotModel, data: &mut DynamicsData, q: &[f64], qd: Option<&[f64]>, qdd: Option<&[f64]>) {
    forward_kinematics(model, &mut data.kin, q);
    newton_euler_at_frames(model, data, qd, qdd);
}

/// The bias C(q, q̇)·q̇ + g(q) into `data.tau` at the frames already in `data.kin` (computed by
/// [`forward_kinematics`] for this q): for callers that need several algorithms at one q.
pub fn bias_torque_at_frames(model: &RobotModel, data: &mut DynamicsData, qd: &[f64]) {
    newton_euler_at_frames(model, data, Some(qd), None);
}

fn newton_euler_at_frames(model: &RobotModel, data: &mut DynamicsData, qd: Option<&[f64]>, qdd: Option<&[f64]>) {
    let nq = model.nq();
    let qd_at = |i: usize| qd.map_or(0.0, |v| v[i]);
    let qdd_at = |i: usize| qdd.map_or(0.0, |v| v[i]);
    let k = &data.kin;
    let (mut w, mut wd, mut a) = (Vector3::zeros(), Vector3::zeros(), -data.gravity); // gravity as base acceleration
    let mut o_prev = Vector3::zeros();
    for i in 0..nq {
        let z = k.axes[i];
        let o = k.frames[i].pos;
        let r = o - o_prev;
        // Acceleration of this joint's origin, a point of the previous body.
        a += wd.cross(&r) + w.cross(&w.cross(&r));
        let (v, acc) = (qd_at(i), qdd_at(i));
        if model.joints[i].kind.is_rotational() {
            wd += z * acc + w.cross(&(z * v));
            w += z * v;
        } else {
            a += z * acc + 2.0 * w.cross(&(z * v));
        }
        data.w[i] = w;
        data.wd[i] = wd;
        data.a[i] = a;
        o_prev = o;
    }
    let (mut f_next, mut n_next, mut o_next) = (Vector3::zeros(), Vector3::zeros(), Vector3::zeros());
    for i in (0..nq).rev() {
        let (m, c, ic) = body_in_base(model, k, i);
        let o = k.frames[i].pos;
        let rc = c - o;
        let (w, wd) = (data.w[i], data.wd[i]);
        let ac = data.a[i] + wd.cross(&rc) + w.cross(&w.cross(&rc));
        let fi = ac * m;
        let ni = ic * wd + w.cross(&(ic * w));
        // Wrench about this joint's origin from this body and everything beyond it.
        let f = fi + f_next;
        let n = ni + rc.cross(&fi) + n_next + (o_next - o).cross(&f_next);
        data.f[i] = f;
        data.n[i] = n;
        data.tau[i] = if model.joints[i].kind.is_rotational() { k.axes[i].dot(&n) } else { k.axes[i].dot(&f) };
        f_next = f;
        n_next = n;
        o_next = o;
    }
}

/// Joint-space inertia matrix M(q) into `data.mass_matrix` by the composite rigid body
/// algorithm: M_ij = S_jᵀ (I^c_i S_i) for j ≤ i, with I^c_i the spatial inertia of bodies
/// i…n−1 and S the joint motion vectors, all about the base origin.
pub fn crba(model: &RobotModel, data: &mut DynamicsData, q: &[f64]) {
    forward_kinematics(model, &mut data.kin, q);
    crba_at_frames(model, data);
}

/// [`crba`] at the frames already in `data.kin` (computed by [`forward_kinematics`] for this q).
///
/// The composite body is kept as mass m, first moment h = Σ m·c and rotational inertia I_o about
/// the base origin (13 numbers, not a 6 x 6 matrix); a motion S = [ω; v] (v of the point at the
/// origin) meets it as the force [I_o·ω + h × v; m·v + ω × h], and M_ij = S_jᵀ of that force.
pub fn crba_at_frames(model: &RobotModel, data: &mut DynamicsData) {
    let nq = model.nq();
    let k = &data.kin;
    let (mut m_c, mut h_c, mut i_c) = (0.0, Vector3::zeros(), Matrix3::zeros());
    for i in (0..nq).rev() {
        let (m, c, ic) = body_in_base(model, k, i);
        // Parallel axis: I_o = I_c + m·(|c|²·I − c·cᵀ).
        let cc = c.norm_squared();
        let mut io = ic - c * c.transpose() * m;
        for d in 0..3 {
            io[(d, d)] += m * cc;
        }
        m_c += m;
        h_c += c * m;
        i_c += io;
        let z = k.axes[i];
        let (w, v) =
            if model.joints[i].kind.is_rotational() { (z, k.frames[i].pos.cross(&z)) } else { (Vector3::zeros(), z) };
        data.s[i] = Vector6::new(w.x, w.y, w.z, v.x, v.y, v.z);
        let ang = i_c * w + h_c.cross(&v);
        let lin = v * m_c + w.cross(&h_c);
        data.composite_force[i] = Vector6::new(ang.x, ang.y, ang.z, lin.x, lin.y, lin.z);
    }
    for i in 0..nq {
        let fi = data.composite_force[i];
        for j in 0..=i {
            let mij = data.s[j].dot(&fi);
            data.mass_matrix[(i, j)] = mij;
            data.mass_matrix[(j, i)] = mij;
        }
    }
}

/// g(q) into `data.tau`.
pub fn gravity_torque(model: &RobotModel, data: &mut DynamicsData, q: &[f64]) {
    newton_euler(model, data, q, None, None);
}

/// C(q, q̇) q̇ into `out` (the bias minus gravity).
pub fn coriolis_torque(model: &RobotModel, data: &mut DynamicsData, q: &[f64], qd: &[f64], out: &mut [f64]) {
    bias_torque(model, data, q, qd);
    out.copy_from_slice(data.tau.as_slice());
    gravity_torque(model, data, q);
    for (o, g) in out.iter_mut().zip(data.tau.iter()) {
        *o -= g;
    }
}

/// Forward dynamics q̈ = M⁻¹ (τ − C q̇ − g − τ_f) into `data.qdd`; `extra_inertia` is added to
/// the diagonal of M (reflected rotor inertias of the drives). Returns false if M is not
/// positive definite.
pub fn forward_dynamics(
    model: &RobotModel,
    data: &mut DynamicsData,
    q: &[f64],
    qd: &[f64],
    tau: &[f64],
    friction: &Friction,
    extra_inertia: &[f64],
) -> bool {
    let n = model.nq();
    bias_torque(model, data, q, qd);
    for i in 0..n {
        data.h[i] = data.tau[i] + friction.torque(i, qd[i]);
    }
    crba(model, data, q);
    data.chol.copy_from(&data.mass_matrix);
    for (i, e) in extra_inertia.iter().enumerate().take(n) {
        data.chol[(i, i)] += e;
    }
    if !cholesky_in_place(&mut data.chol, n) {
        return false;
    }
    for i in 0..n {
        data.qdd[i] = tau[i] - data.h[i];
    }
    cholesky_solve_in_place(&data.chol, n, data.qdd.as_mut_slice());
    true
}

/// Kinetic ½ q̇ᵀ M q̇ and potential −Σ m gᵀ c energies (J); needs [`crba`] at q first.
pub fn energy(model: &RobotModel, data: &DynamicsData, qd: &[f64]) -> (f64, f64) {
    let n = model.nq();
    let mut kinetic = 0.0;
    for i in 0..n {
        for j in 0..n {
            kinetic += 0.5 * qd[i] * data.mass_matrix[(i, j)] * qd[j];
        }
    }
    let potential: f64 = (0..n)
        .map(|i| {
            let (m, c, _) = body_in_base(model, &data.kin, i);
            -m * data.gravity.dot(&c)
        })
        .sum();
    (kinetic, potential)
}
