//! Force control of seed 000 §5.4 as plain functions of model, data, state, reference and the
//! measured wrench: passive compliance, stiffness control, active impedance control on the
//! Cartesian dynamic model (full, M* = M_X, low speed), hybrid force/position control with a
//! selection matrix in the task frame, and admittance (the same M*, D*, K* turning the measured
//! wrench into a correction of a position reference, for position-controlled arms).
//!
//! Conventions. `F` is the external wrench on the tool (the seed's "esforço externo sobre a
//! garra"), in the rows of the [`TaskSpace`] (base frame, `[f; τ]`); e = X* − X and ė = Ẋ* − Ẋ.
//! With that e, the seed's printed laws τ = −Jᵀ·K*·J·Δq and τ = Jᵀ·[… − M_X·M*⁻¹·(D*·ė + K*·e)
//! …] push the tool *away* from X* (closed loop M*·ë + … with negative stiffness); the restoring
//! sign is +, as the seed's own words ("esforço restaurador") ask, and that is what is built.
//! The closed loop the full law imposes is then M*·(Ẍ − Ẍ*) + D*·(Ẋ − Ẋ*) + K*·(X − X*) = F.
//!
//! Redundant arms and m < n: M_X = (J·M⁻¹·Jᵀ)⁻¹ (equal to J⁻ᵀ·M·J⁻¹ for a square J), J⁻ᵀ is the
//! dynamically consistent J̄ᵀ = M_X·J·M⁻¹, and a joint torque τ₀ for the posture or
//! manipulability task enters through (I − Jᵀ·J̄ᵀ), which leaves the task dynamics untouched.
//! Every buffer is in [`ForceData`], sized once: the laws do not allocate.

use std::fmt;

use nalgebra::{DMatrix, DVector, Matrix2, Matrix3};

use crate::dynamics::{bias_torque_at_frames, crba_at_frames, gravity_torque, DynamicsData};
use crate::kinematics::{compute_jacobian, fk_and_jacobian, forward_kinematics, jacobian_dot_times_velocity};
use crate::linalg::{cholesky_in_place, cholesky_solve_many_in_place};
use crate::{ConfigError, RobotModel, TaskSpace};

/// Relative size of the smallest Cholesky pivot² of J·M⁻¹·Jᵀ below which it counts as singular.
const SINGULAR_PIVOT: f64 = 1e-12;

/// Why a force law could not be evaluated at this state.
#[derive(Debug, Clone, PartialEq)]
pub enum ForceError {
    /// M(q) is not numerically positive definite.
    MassMatrix,
    /// J·M⁻¹·Jᵀ (+ the regularisation) is not positive definite: a singular configuration.
    Singular,
    /// An input slice has the wrong length.
    Length { what: &'static str, expected: usize, got: usize },
}

impl fmt::Display for ForceError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ForceError::MassMatrix => write!(f, "the joint-space inertia M(q) is not positive definite"),
            ForceError::Singular => write!(
                f,
                "J·M⁻¹·Jᵀ is singular at this configuration: raise the regularisation or leave the singularity"
            ),
            ForceError::Length { what, expected, got } => write!(f, "{what} needs {expected} values, got {got}"),
        }
    }
}

impl std::error::Error for ForceError {}

/// Checks that `a` (m x m) is symmetric and positive definite (`definite`) or semidefinite.
pub fn check_gain_matrix(what: &str, a: &DMatrix<f64>, m: usize, definite: bool) -> Result<(), ConfigError> {
    if a.nrows() != m || a.ncols() != m {
        return Err(ConfigError::WrongLength {
            what: format!("{what} (rows x columns)"),
            expected: m * m,
            got: a.len(),
        });
    }
    if a.iter().any(|v| !v.is_finite()) {
        return Err(ConfigError::range(what, "finite", a.as_slice()));
    }
    let scale = a.amax().max(1.0);
    if (a - a.transpose()).amax() > 1e-9 * scale {
        return Err(ConfigError::range(what, "symmetric", a.as_slice()));
    }
    let eig = a.clone().symmetric_eigen().eigenvalues;
    let low = eig.min();
    let tol = 1e-12 * scale;
    if definite && low <= tol {
        return Err(ConfigError::range(what, "positive definite (every eigenvalue > 0)", eig.as_slice()));
    }
    if low < -tol {
        return Err(ConfigError::range(what, "positive semidefinite (no eigenvalue < 0)", eig.as_slice()));
    }
    Ok(())
}

/// The seed's desired impedance M*, D*, K* (m x m, symmetric; M* definite, D*, K* semidefinite)
/// and the force gain K_fd of the simplified laws (diagonal, positive).
#[derive(Debug, Clone, PartialEq)]
pub struct ImpedanceGains {
    pub mass: DMatrix<f64>,
    pub damping: DMatrix<f64>,
    pub stiffness: DMatrix<f64>,
    pub force_gain: DVector<f64>,
    /// Added to J·M⁻¹·Jᵀ before it is inverted (damped inverse near singularities; 0 = exact).
    pub regularization: f64,
    mass_inv: DMatrix<f64>,
}

impl ImpedanceGains {
    pub fn new(
        mass: DMatrix<f64>,
        damping: DMatrix<f64>,
        stiffness: DMatrix<f64>,
        force_gain: DVector<f64>,
        regularization: f64,
    ) -> Result<Self, ConfigError> {
        let m = mass.nrows();
        check_gain_matrix("impedance mass M*", &mass, m, true)?;
        check_gain_matrix("impedance damping D*", &damping, m, false)?;
        check_gain_matrix("impedance stiffness K*", &stiffness, m, false)?;
        if force_gain.len() != m {
            return Err(ConfigError::WrongLength {
                what: "force gain K_fd".into(),
                expected: m,
                got: force_gain.len(),
            });
        }
        if force_gain.iter().any(|k| !(k.is_finite() && *k > 0.0)) {
            return Err(ConfigError::range("force gain K_fd", "finite and > 0 on every axis", force_gain.as_slice()));
        }
        if !(regularization.is_finite() && regularization >= 0.0) {
            return Err(ConfigError::range("regularization", "finite and >= 0", regularization));
        }
        let mass_inv = mass
            .clone()
            .try_inverse()
            .ok_or_else(|| ConfigError::range("impedance mass M*", "invertible", mass.as_slice()))?;
        Ok(ImpedanceGains { mass, damping, stiffness, force_gain, regularization, mass_inv })
    }

    /// Diagonal gains, one value per task row.
    pub fn diagonal(mass: &[f64], damping: &[f64], stiffness: &[f64], force_gain: &[f64]) -> Result<Self, ConfigError> {
        let d = |v: &[f64]| DMatrix::from_diagonal(&DVector::from_column_slice(v));
        ImpedanceGains::new(d(mass), d(damping), d(stiffness), DVector::from_column_slice(force_gain), 0.0)
    }

    pub fn dim(&self) -> usize {
        self.mass.nrows()
    }
}

/// Which of the seed's impedance laws.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ImpedanceLaw {
    /// τ = Jᵀ·[τ_RX + M_X·Ẍ* + M_X·M*⁻¹·(D*·ė + K*·e) + (M_X·M*⁻¹ − I)·F]: imposes M*, D*, K*.
    Full,
    /// M* = M_X(q): τ = Jᵀ·[τ_RX + M_X·Ẍ* + D*·ė + K*·e + (K_fd − I)·F], closed loop
    /// M_X·(Ẍ − Ẍ*) + D*·(Ẋ − Ẋ*) + K*·(X − X*) = K_fd·F.
    Simplified,
    /// Low speed, velocity terms dropped: τ = Jᵀ·[D*·ė + K*·e + (K_fd − I)·F] + g(q).
    LowSpeed,
}

/// State, reference and measured wrench of one cycle, in the task's rows (m values each but
/// `q`, `qd`, `null_torque`: n values).
#[derive(Debug, Clone, Copy)]
pub struct ForceInput<'a> {
    pub q: &'a [f64],
    pub qd: &'a [f64],
    /// e = X* − X (orientation rows: the angle-axis error, as the kinematic controller's).
    pub error: &'a [f64],
    /// ė = Ẋ* − Ẋ (twist rows).
    pub error_rate: &'a [f64],
    /// Ẍ* (zeros for a fixed reference).
    pub reference_acceleration: &'a [f64],
    /// F, the external wrench on the tool.
    pub wrench: &'a [f64],
    /// τ₀ for the null space of the task (posture, manipulability), or none.
    pub null_torque: Option<&'a [f64]>,
}

/// Buffers of the force laws for one model and task dimension m.
#[derive(Debug, Clone)]
pub struct ForceData {
    m: usize,
    /// Task rows of J (m x n).
    pub jacobian: DMatrix<f64>,
    chol_m: DMatrix<f64>,
    minv_jt: DMatrix<f64>,
    chol_x: DMatrix<f64>,
    /// M_X = (J·M⁻¹·Jᵀ)⁻¹ (m x m).
    pub task_inertia: DMatrix<f64>,
    /// The dynamically consistent inverse J̄ = M⁻¹·Jᵀ·M_X (n x m; J̄ᵀ maps joint to task forces).
    pub jbar: DMatrix<f64>,
    /// Jᵀ (n x m), the task rows as contiguous columns.
    jt: DMatrix<f64>,
    /// μ = J̄ᵀ·τ_R − M_X·J̇·q̇, the seed's τ_RX (m).
    pub task_bias: DVector<f64>,
    h: DVector<f64>,
    vm: DVector<f64>,
    wm: DVector<f64>,
    /// The commanded task force (m) and the joint torque (n) of the last law evaluated.
    pub force: DVector<f64>,
    pub tau: DVector<f64>,
    /// Added to M's diagonal and as a viscous torque to τ_R (n each; zero unless set): the
    /// drives' reflected rotor inertias and viscous friction, which a joint controller driving
    /// geared motors has to include in the arm's dynamics.
    pub drive_inertia: DVector<f64>,
    pub drive_viscous: DVector<f64>,
}

impl ForceData {
    pub fn new(model: &RobotModel, task: &TaskSpace) -> ForceData {
        let (n, m) = (model.nq(), task.dim());
        ForceData {
            m,
            jacobian: DMatrix::zeros(m, n),
            chol_m: DMatrix::zeros(n, n),
            minv_jt: DMatrix::zeros(n, m),
            chol_x: DMatrix::zeros(m, m),
            task_inertia: DMatrix::zeros(m, m),
            jbar: DMatrix::zeros(n, m),
            jt: DMatrix::zeros(n, m),
            task_bias: DVector::zeros(m),
            h: DVector::zeros(n),
            vm: DVector::zeros(m),
            wm: DVector::zeros(m),
            force: DVector::zeros(m),
            tau: DVector::zeros(n),
            drive_inertia: DVector::zeros(n),
            drive_viscous: DVector::zeros(n),
        }
    }
}

/// Column `c` of a column-major matrix as a slice (nalgebra's generic views cost more than the
/// arithmetic at these sizes).
fn col(a: &DMatrix<f64>, c: usize) -> &[f64] {
    let r = a.nrows();
    &a.as_slice()[c * r..(c + 1) * r]
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

fn axpy(y: &mut [f64], a: f64, x: &[f64]) {
    for (yi, xi) in y.iter_mut().zip(x) {
        *yi += a * xi;
    }
}

fn check_len(what: &'static str, v: &[f64], expected: usize) -> Result<(), ForceError> {
    if v.len() == expected {
        Ok(())
    } else {
        Err(ForceError::Length { what, expected, got: v.len() })
    }
}

fn check_input(model: &RobotModel, fd: &ForceData, x: &ForceInput) -> Result<(), ForceError> {
    let (n, m) = (model.nq(), fd.m);
    check_len("q", x.q, n)?;
    check_len("q̇", x.qd, n)?;
    check_len("error X* − X", x.error, m)?;
    check_len("error rate Ẋ* − Ẋ", x.error_rate, m)?;
    check_len("reference acceleration Ẍ*", x.reference_acceleration, m)?;
    check_len("wrench F", x.wrench, m)?;
    if let Some(t) = x.null_torque {
        check_len("null-space torque τ₀", t, n)?;
    }
    Ok(())
}

/// The Cartesian dynamic model at (q, q̇) into `fd`: the task rows of J, M_X, J̄ᵀ and
/// μ = J̄ᵀ·(C·q̇ + g) − M_X·J̇·q̇. `regularization` is added to the diagonal of J·M⁻¹·Jᵀ.
pub fn operational_space(
    model: &RobotModel,
    dd: &mut DynamicsData,
    fd: &mut ForceData,
    task: &TaskSpace,
    q: &[f64],
    qd: &[f64],
    regularization: f64,
) -> Result<(), ForceError> {
    joint_space_terms(model, dd, fd, task, q, qd);
    task_inertia(fd, &dd.mass_matrix, regularization)?;
    consistent_inverse_and_bias(fd);
    Ok(())
}

/// h = C·q̇ + g (plus the drives' viscous torque), M(q), the task rows of J (and Jᵀ) and of
/// J̇·q̇ (in `fd.vm`), from one forward kinematics (O(n), no Hessian).
fn joint_space_terms(
    model: &RobotModel,
    dd: &mut DynamicsData,
    fd: &mut ForceData,
    task: &TaskSpace,
    q: &[f64],
    qd: &[f64],
) {
    forward_kinematics(model, &mut dd.kin, q);
    bias_torque_at_frames(model, dd, qd);
    fd.h.copy_from(&dd.tau);
    for i in 0..model.nq() {
        fd.h[i] += fd.drive_viscous[i] * qd[i];
    }
    crba_at_frames(model, dd);
    compute_jacobian(model, &mut dd.kin);
    let jdqd = jacobian_dot_times_velocity(model, &dd.kin, qd);
    task.select_rows(&dd.kin.jacobian, &mut fd.jacobian);
    for (r, &row) in task.rows().iter().enumerate() {
        fd.vm[r] = jdqd[row];
    }
    // Column-major buffers, so every product that follows is a dot or axpy of contiguous columns.
    fd.jacobian.transpose_to(&mut fd.jt);
}

/// M⁻¹·Jᵀ and M_X = (J·M⁻¹·Jᵀ + regularisation·I)⁻¹ from M (plus the drives' inertia).
fn task_inertia(fd: &mut ForceData, mass_matrix: &DMatrix<f64>, regularization: f64) -> Result<(), ForceError> {
    let (n, m) = (mass_matrix.nrows(), fd.m);
    fd.chol_m.copy_from(mass_matrix);
    for i in 0..n {
        fd.chol_m[(i, i)] += fd.drive_inertia[i];
    }
    if !cholesky_in_place(&mut fd.chol_m, n) {
        return Err(ForceError::MassMatrix);
    }
    // M⁻¹·Jᵀ, one column (task row) at a time.
    fd.minv_jt.copy_from(&fd.jt);
    cholesky_solve_many_in_place(&fd.chol_m, n, fd.minv_jt.as_mut_slice(), n, m);
    // J·M⁻¹·Jᵀ (+ regularisation), factored, inverted column by column into M_X.
    for i in 0..m {
        for k in 0..=i {
            let s = dot(col(&fd.jt, i), col(&fd.minv_jt, k));
            fd.chol_x[(i, k)] = s;
            fd.chol_x[(k, i)] = s;
        }
        fd.chol_x[(i, i)] += regularization;
    }
    let largest = (0..m).map(|i| fd.chol_x[(i, i)]).fold(0.0, f64::max);
    // A pivot that is rounding noise against the largest diagonal is a singularity, not a
    // direction of huge but finite task inertia.
    if !cholesky_in_place(&mut fd.chol_x, m) || (0..m).any(|j| fd.chol_x[(j, j)].powi(2) <= SINGULAR_PIVOT * largest) {
        return Err(ForceError::Singular);
    }
    fd.task_inertia.fill_with_identity();
    cholesky_solve_many_in_place(&fd.chol_x, m, fd.task_inertia.as_mut_slice(), m, m);
    Ok(())
}

/// J̄ = M⁻¹·Jᵀ·M_X and μ = J̄ᵀ·h − M_X·J̇·q̇ (J̇·q̇ in `fd.vm`).
fn consistent_inverse_and_bias(fd: &mut ForceData) {
    let (n, m) = (fd.jbar.nrows(), fd.m);
    // Column i of J̄ = Σ_k column k of M⁻¹·Jᵀ times M_X[k, i].
    fd.jbar.fill(0.0);
    for i in 0..m {
        for k in 0..m {
            let w = fd.task_inertia[(k, i)];
            axpy(&mut fd.jbar.as_mut_slice()[i * n..(i + 1) * n], w, col(&fd.minv_jt, k));
        }
    }
    for i in 0..m {
        let mut s = dot(col(&fd.jbar, i), fd.h.as_slice());
        for k in 0..m {
            s -= fd.task_inertia[(i, k)] * fd.vm[k];
        }
        fd.task_bias[i] = s;
    }
}

/// τ = Jᵀ·force + (I − Jᵀ·J̄ᵀ)·τ₀ into `fd.tau` (`fd.jt` and, with τ₀, `fd.jbar` current).
fn joint_torque(fd: &mut ForceData, null_torque: Option<&[f64]>) {
    let m = fd.m;
    fd.tau.fill(0.0);
    for r in 0..m {
        axpy(fd.tau.as_mut_slice(), fd.force[r], col(&fd.jt, r));
    }
    if let Some(t0) = null_torque {
        for r in 0..m {
            fd.vm[r] = dot(col(&fd.jbar, r), t0);
        }
        for (t, &t0c) in fd.tau.iter_mut().zip(t0) {
            *t += t0c;
        }
        for r in 0..m {
            axpy(fd.tau.as_mut_slice(), -fd.vm[r], col(&fd.jt, r));
        }
    }
}

/// vm = D*·ė + K*·e.
fn spring_damper(fd: &mut ForceData, g: &ImpedanceGains, x: &ForceInput) {
    for i in 0..fd.m {
        let mut s = 0.0;
        for k in 0..fd.m {
            s += g.damping[(i, k)] * x.error_rate[k] + g.stiffness[(i, k)] * x.error[k];
        }
        fd.vm[i] = s;
    }
}

/// The law's task force into `fd.force` (`fd.vm` = D*·ė + K*·e, the model terms current).
fn task_force(fd: &mut ForceData, gains: &ImpedanceGains, law: ImpedanceLaw, x: &ForceInput) {
    let m = fd.m;
    match law {
        ImpedanceLaw::Full => {
            // wm = Ẍ* + M*⁻¹·(D*·ė + K*·e + F); force = μ + M_X·wm − F.
            for i in 0..m {
                let mut s = x.reference_acceleration[i];
                for k in 0..m {
                    s += gains.mass_inv[(i, k)] * (fd.vm[k] + x.wrench[k]);
                }
                fd.wm[i] = s;
            }
            for i in 0..m {
                let mut s = fd.task_bias[i] - x.wrench[i];
                for k in 0..m {
                    s += fd.task_inertia[(i, k)] * fd.wm[k];
                }
                fd.force[i] = s;
            }
        }
        ImpedanceLaw::Simplified => {
            for i in 0..m {
                let mut s = fd.task_bias[i] + fd.vm[i] + (gains.force_gain[i] - 1.0) * x.wrench[i];
                for k in 0..m {
                    s += fd.task_inertia[(i, k)] * x.reference_acceleration[k];
                }
                fd.force[i] = s;
            }
        }
        ImpedanceLaw::LowSpeed => {
            for i in 0..m {
                fd.force[i] = fd.vm[i] + (gains.force_gain[i] - 1.0) * x.wrench[i];
            }
        }
    }
}

/// One of the seed's impedance laws into `fd.tau` (and the task force into `fd.force`).
pub fn impedance_torque(
    model: &RobotModel,
    dd: &mut DynamicsData,
    fd: &mut ForceData,
    task: &TaskSpace,
    gains: &ImpedanceGains,
    law: ImpedanceLaw,
    x: &ForceInput,
) -> Result<(), ForceError> {
    check_input(model, fd, x)?;
    if gains.dim() != fd.m {
        return Err(ForceError::Length { what: "impedance gains (task rows)", expected: fd.m, got: gains.dim() });
    }
    if law == ImpedanceLaw::LowSpeed && x.null_torque.is_none() {
        // Only J and g(q): no inertia, no velocity terms.
        fk_and_jacobian(model, &mut dd.kin, x.q);
        task.select_rows(&dd.kin.jacobian, &mut fd.jacobian);
        fd.jacobian.transpose_to(&mut fd.jt);
    } else {
        operational_space(model, dd, fd, task, x.q, x.qd, gains.regularization)?;
    }
    spring_damper(fd, gains, x);
    task_force(fd, gains, law, x);
    joint_torque(fd, x.null_torque);
    if law == ImpedanceLaw::LowSpeed {
        gravity_torque(model, dd, x.q);
        for c in 0..fd.tau.len() {
            fd.tau[c] += dd.tau[c];
        }
    }
    Ok(())
}

/// The seed's stiffness (compliance) control with gravity compensation:
/// τ = Jᵀ·K*·J·Δq + g(q), Δq = q* − q (restoring sign, see the module notes), into `fd.tau`.
pub fn stiffness_torque(
    model: &RobotModel,
    dd: &mut DynamicsData,
    fd: &mut ForceData,
    task: &TaskSpace,
    stiffness: &DMatrix<f64>,
    q: &[f64],
    dq: &[f64],
) -> Result<(), ForceError> {
    let (n, m) = (model.nq(), fd.m);
    check_len("q", q, n)?;
    check_len("Δq", dq, n)?;
    if stiffness.nrows() != m || stiffness.ncols() != m {
        return Err(ForceError::Length {
            what: "stiffness K* (rows x columns)",
            expected: m * m,
            got: stiffness.len(),
        });
    }
    fk_and_jacobian(model, &mut dd.kin, q);
    task.select_rows(&dd.kin.jacobian, &mut fd.jacobian);
    fd.jacobian.transpose_to(&mut fd.jt);
    for r in 0..m {
        let mut s = 0.0;
        for c in 0..n {
            s += fd.jacobian[(r, c)] * dq[c];
        }
        fd.wm[r] = s;
    }
    for i in 0..m {
        let mut s = 0.0;
        for k in 0..m {
            s += stiffness[(i, k)] * fd.wm[k];
        }
        fd.force[i] = s;
    }
    joint_torque(fd, None);
    gravity_torque(model, dd, q);
    for c in 0..n {
        fd.tau[c] += dd.tau[c];
    }
    Ok(())
}

/// Passive compliance: the deflection X − X* = C·F of a tool on springs of compliance C under
/// the external wrench F (the seed writes ΔX = X* − X = K·F with K the compliance; a tool
/// yields along the force, hence this sign).
pub fn passive_deflection(compliance: &[f64], wrench: &[f64], out: &mut [f64]) {
    for ((o, c), f) in out.iter_mut().zip(compliance).zip(wrench) {
        *o = c * f;
    }
}

/// The selection of seed §5.4's hybrid control in a task frame {T}: per axis of {T}
/// (`[x, y, z, rx, ry, rz]`), 1 = position controlled (an artificial constraint on the motion),
/// 0 = force controlled; S = R₆·diag(s)·R₆ᵀ in the base frame, R₆ = blockdiag(R_T, R_T).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Selection {
    pub axes: [bool; 6],
    /// Orientation of {T} in the base frame.
    pub frame: Matrix3<f64>,
}

impl Selection {
    /// From the axes and the task frame's rotation (checked orthonormal, det +1).
    pub fn new(axes: [bool; 6], frame: Matrix3<f64>) -> Result<Selection, ConfigError> {
        let err = (frame.transpose() * frame - Matrix3::identity()).amax();
        if !(err < 1e-9 && (frame.determinant() - 1.0).abs() < 1e-9) {
            return Err(ConfigError::range(
                "task frame orientation",
                "a rotation matrix (RᵀR = I, det R = 1)",
                frame.as_slice(),
            ));
        }
        Ok(Selection { axes, frame })
    }

    /// From a 6 x 6 matrix given in the task frame: it must be diagonal with entries 0 or 1.
    pub fn from_matrix(s: &DMatrix<f64>, frame: Matrix3<f64>) -> Result<Selection, ConfigError> {
        if s.nrows() != 6 || s.ncols() != 6 {
            return Err(ConfigError::WrongLength { what: "selection matrix S".into(), expected: 36, got: s.len() });
        }
        let mut axes = [false; 6];
        for i in 0..6 {
            for j in 0..6 {
                let v = s[(i, j)];
                let ok = if i == j { v == 0.0 || v == 1.0 } else { v == 0.0 };
                if !ok {
                    return Err(ConfigError::range(
                        "selection matrix S",
                        "diagonal in the task frame with entries 0 (force) or 1 (position)",
                        s.as_slice(),
                    ));
                }
            }
            axes[i] = s[(i, i)] == 1.0;
        }
        Selection::new(axes, frame)
    }

    /// S in the base frame (6 x 6) into `out`; with `complement`, I − S.
    pub fn base_matrix(&self, complement: bool, out: &mut nalgebra::Matrix6<f64>) {
        out.fill(0.0);
        for b in 0..2 {
            for i in 0..3 {
                for j in 0..3 {
                    let mut s = 0.0;
                    for k in 0..3 {
                        if self.axes[3 * b + k] != complement {
                            s += self.frame[(i, k)] * self.frame[(j, k)];
                        }
                    }
                    out[(3 * b + i, 3 * b + j)] = s;
                }
            }
        }
    }
}

/// Gains of the hybrid law (diagonal, per axis of {T}).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HybridGains {
    /// Position loop on the position axes: Kp (1/s²), Kd (1/s).
    pub kp: [f64; 6],
    pub kd: [f64; 6],
    /// Force loop on the force axes: proportional (1), integral (1/s), damping of the motion
    /// along them (N·s/m or N·m·s/rad; a force loop needs it against the contact's stiffness),
    /// and the virtual inertia the tool has along them (kg or kg·m²; > 0 on force axes).
    pub kf: [f64; 6],
    pub ki: [f64; 6],
    pub damping: [f64; 6],
    pub mass: [f64; 6],
}

impl HybridGains {
    /// The same gains on every axis of {T}.
    pub fn uniform(kp: f64, kd: f64, kf: f64, ki: f64, damping: f64, mass: f64) -> HybridGains {
        HybridGains { kp: [kp; 6], kd: [kd; 6], kf: [kf; 6], ki: [ki; 6], damping: [damping; 6], mass: [mass; 6] }
    }
}

/// Hybrid force/position control on the full pose (6 task rows) with the Cartesian dynamic
/// model, decoupled per axis of {T}: force = μ − F + M_X·(S·a_p + (I − S)·a_f), so that the
/// tool's acceleration is exactly Ẍ = S·a_p + (I − S)·a_f, with
/// a_p = Ẍ* + Kd·ė + Kp·e on the position axes and, on the force axes,
/// m·a_f = F_d + Kf·(F_d − F_c) + Ki·∫(F_d − F_c) − D·Ẋ − F_c, F_c = −F the wrench the tool
/// exerts, F_d the one it should: the tool is a mass pushed by the force error, and the contact
/// force settles at F_d. All gains act in {T}; the struct holds the force loop's integral.
#[derive(Debug, Clone)]
pub struct HybridForcePosition {
    pub selection: Selection,
    pub gains: HybridGains,
    integral: [f64; 6],
}

impl HybridForcePosition {
    pub fn new(selection: Selection, gains: HybridGains) -> Result<Self, ConfigError> {
        let all = gains.kp.iter().chain(&gains.kd).chain(&gains.kf).chain(&gains.ki).chain(&gains.damping);
        if all.clone().any(|g| !(g.is_finite() && *g >= 0.0)) {
            return Err(ConfigError::range("hybrid gains", "finite and >= 0", all.copied().collect::<Vec<_>>()));
        }
        for i in 0..6 {
            let (m, force_axis) = (gains.mass[i], !selection.axes[i]);
            let positive = m.is_finite() && m > 0.0;
            if force_axis && !positive {
                return Err(ConfigError::range("hybrid virtual mass on a force axis", "finite and > 0", gains.mass));
            }
        }
        Ok(HybridForcePosition { selection, gains, integral: [0.0; 6] })
    }

    pub fn reset(&mut self) {
        self.integral = [0.0; 6];
    }

    /// The accelerations a_p (position axes) and a_f (force axes) of {T} this cycle, in {T}
    /// (the integral advanced by `dt`): what the law makes the tool do.
    pub fn task_frame_acceleration(
        &mut self,
        x: &ForceInput,
        velocity: &[f64],
        desired_wrench: &[f64],
        dt: f64,
    ) -> [f64; 6] {
        let r = &self.selection.frame;
        let g = &self.gains;
        let to_t = |v: &[f64], i: usize| {
            let b = 3 * (i / 3);
            (0..3).map(|k| r[(k, i % 3)] * v[b + k]).sum::<f64>()
        };
        let mut acc = [0.0; 6];
        for (i, a) in acc.iter_mut().enumerate() {
            if self.selection.axes[i] {
                *a = to_t(x.reference_acceleration, i) + g.kd[i] * to_t(x.error_rate, i) + g.kp[i] * to_t(x.error, i);
            } else {
                let (fd, fc) = (to_t(desired_wrench, i), -to_t(x.wrench, i));
                self.integral[i] += (fd - fc) * dt;
                let push = fd + g.kf[i] * (fd - fc) + g.ki[i] * self.integral[i] - g.damping[i] * to_t(velocity, i);
                *a = (push - fc) / g.mass[i];
            }
        }
        acc
    }

    /// One cycle of `dt` s into `fd.tau` (and the task force into `fd.force`);
    /// `desired_wrench` is F_d and `velocity` the tool twist Ẋ, base frame, 6 values each.
    #[allow(clippy::too_many_arguments)]
    pub fn step(
        &mut self,
        model: &RobotModel,
        dd: &mut DynamicsData,
        fd: &mut ForceData,
        x: &ForceInput,
        velocity: &[f64],
        desired_wrench: &[f64],
        dt: f64,
    ) -> Result<(), ForceError> {
        if fd.m != 6 {
            return Err(ForceError::Length {
                what: "task rows of the hybrid law (the full pose)",
                expected: 6,
                got: fd.m,
            });
        }
        check_input(model, fd, x)?;
        check_len("tool twist Ẋ", velocity, 6)?;
        check_len("desired wrench F_d", desired_wrench, 6)?;
        operational_space(model, dd, fd, &TaskSpace::full(), x.q, x.qd, 0.0)?;
        let acc_t = self.task_frame_acceleration(x, velocity, desired_wrench, dt);
        let r = &self.selection.frame;
        for i in 0..6 {
            let b = 3 * (i / 3);
            fd.wm[i] = (0..3).map(|k| r[(i % 3, k)] * acc_t[b + k]).sum::<f64>();
        }
        for i in 0..6 {
            let mut s = fd.task_bias[i] - x.wrench[i];
            for k in 0..6 {
                s += fd.task_inertia[(i, k)] * fd.wm[k];
            }
            fd.force[i] = s;
        }
        joint_torque(fd, x.null_torque);
        Ok(())
    }
}

/// Admittance (position-based impedance): per task row, M*·ẍ_c + D*·ẋ_c + K*·x_c = F turns the
/// measured wrench into the offset x_c added to the position reference, for arms whose driver
/// takes positions. Diagonal gains (the seed's "simple choice"); discretised exactly for a wrench
/// held over each period (zero-order hold), so the step response is the continuous one.
#[derive(Debug, Clone)]
pub struct Admittance {
    phi: Vec<Matrix2<f64>>,
    gamma: Vec<[f64; 2]>,
    /// Offset x_c and its rate ẋ_c per row.
    pub offset: Vec<f64>,
    pub rate: Vec<f64>,
    dt: f64,
}

impl Admittance {
    pub fn new(mass: &[f64], damping: &[f64], stiffness: &[f64], dt: f64) -> Result<Admittance, ConfigError> {
        let m = mass.len();
        if !(dt.is_finite() && dt > 0.0) {
            return Err(ConfigError::range("admittance period", "> 0 (s)", dt));
        }
        let mut a = Admittance {
            phi: vec![Matrix2::zeros(); m],
            gamma: vec![[0.0; 2]; m],
            offset: vec![0.0; m],
            rate: vec![0.0; m],
            dt,
        };
        a.set_gains(mass, damping, stiffness)?;
        Ok(a)
    }

    /// New gains, the offset x_c and its rate kept: the reference does not step when the gains
    /// change (bumpless), and from there the offset follows the new law. In place, allocation
    /// free; on an error nothing changes.
    pub fn set_gains(&mut self, mass: &[f64], damping: &[f64], stiffness: &[f64]) -> Result<(), ConfigError> {
        let m = self.phi.len();
        for (what, v) in
            [("admittance mass M*", mass), ("admittance damping D*", damping), ("admittance stiffness K*", stiffness)]
        {
            if v.len() != m {
                return Err(ConfigError::WrongLength { what: what.into(), expected: m, got: v.len() });
            }
        }
        for (what, v) in [("admittance damping D*", damping), ("admittance stiffness K*", stiffness)] {
            if v.iter().any(|x| !(x.is_finite() && *x >= 0.0)) {
                return Err(ConfigError::range(what, "finite and >= 0 on every axis", v));
            }
        }
        if mass.iter().any(|x| !(x.is_finite() && *x > 0.0)) {
            return Err(ConfigError::range("admittance mass M*", "finite and > 0 on every axis", mass));
        }
        for i in 0..m {
            // exp of [[A, B], [0, 0]]·dt gives Φ = e^{A·dt} and Γ = ∫e^{A·s}ds·B at once.
            let a = Matrix3::new(
                0.0,
                1.0,
                0.0,
                -stiffness[i] / mass[i],
                -damping[i] / mass[i],
                1.0 / mass[i],
                0.0,
                0.0,
                0.0,
            );
            let e = expm3(&(a * self.dt));
            self.phi[i] = Matrix2::new(e[(0, 0)], e[(0, 1)], e[(1, 0)], e[(1, 1)]);
            self.gamma[i] = [e[(0, 2)], e[(1, 2)]];
        }
        Ok(())
    }

    pub fn period(&self) -> f64 {
        self.dt
    }

    /// Advances one period with the wrench held at `wrench`; returns the offsets.
    pub fn step(&mut self, wrench: &[f64]) -> &[f64] {
        for i in 0..self.phi.len() {
            let (x, v) = (self.offset[i], self.rate[i]);
            let (p, g) = (&self.phi[i], &self.gamma[i]);
            self.offset[i] = p[(0, 0)] * x + p[(0, 1)] * v + g[0] * wrench[i];
            self.rate[i] = p[(1, 0)] * x + p[(1, 1)] * v + g[1] * wrench[i];
        }
        &self.offset
    }
}

/// e^A for a 3 x 3 matrix: scaling and squaring on a Taylor series (used at construction only).
fn expm3(a: &Matrix3<f64>) -> Matrix3<f64> {
    let norm = a.abs().column_sum().max();
    let s = if norm > 0.5 { (norm / 0.5).log2().ceil() as i32 } else { 0 };
    let b = a / 2f64.powi(s);
    let mut term = Matrix3::identity();
    let mut sum = Matrix3::identity();
    for k in 1..=20 {
        term = term * b / k as f64;
        sum += term;
    }
    for _ in 0..s {
        sum = sum * sum;
    }
    sum
}
