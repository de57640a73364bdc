//! Manipulability measures (seed 000 "Manipulabilidade", seed 001 2.4.2) and the criterion
//! functions whose gradients drive the null space (seed 001 2.4.3).

use nalgebra::{DMatrix, DVector};

use crate::kinematics::KinematicsData;
use crate::linalg::{cholesky_in_place, cholesky_solve_in_place, gram_rows, JacobiSvd};
use crate::model::RobotModel;
use crate::task::TaskSpace;

/// The measures the seed reads off the manipulability ellipsoid.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Measures {
    /// Yoshikawa's w = σ1…σm = sqrt(det(J Jᵀ)).
    pub w: f64,
    /// w_m/M = σmin / σmax (ellipsoid roundness).
    pub sigma_ratio: f64,
    /// w_m = σmin (lower bound of the reachable tip speed).
    pub sigma_min: f64,
    /// w_e = (σ1…σm)^(1/m) (radius of the sphere of equal volume).
    pub geometric_mean: f64,
    /// Ellipsoid volume c(m)·w.
    pub volume: f64,
    /// Volume c(m)/w of the force ellipsoid Fᵀ·J·Jᵀ·F ≤ 1 (axes σi⁻¹·Ui; infinite at a singularity).
    pub force_volume: f64,
}

/// c(m) of the ellipsoid volume Vol = c(m)·w: the volume of the unit ball in m dimensions,
/// written as the seed writes it for even and odd m.
pub fn ellipsoid_volume_constant(m: usize) -> f64 {
    let two_pi = 2.0 * std::f64::consts::PI;
    if m % 2 == 0 {
        let den: f64 = (1..=m / 2).map(|k| (2 * k) as f64).product();
        two_pi.powf(m as f64 / 2.0) / den
    } else {
        let den: f64 = (0..=(m - 1) / 2).map(|k| (2 * k + 1) as f64).product();
        2.0 * two_pi.powf((m as f64 - 1.0) / 2.0) / den
    }
}

/// Preallocated workspace for manipulability of one task on one model.
#[derive(Debug, Clone)]
pub struct ManipulabilityWorkspace {
    pub task: TaskSpace,
    /// Task Jacobian (m x n), filled by [`ManipulabilityWorkspace::load_task_jacobian`].
    pub jt: DMatrix<f64>,
    /// Cholesky factor of J Jᵀ (m x m).
    chol: DMatrix<f64>,
    /// (J Jᵀ)⁻¹ J (m x n).
    b: DMatrix<f64>,
    col: Vec<f64>,
    pub svd: JacobiSvd,
    /// ∂w/∂q after [`manipulability_gradient`].
    pub gradient: DVector<f64>,
}

impl ManipulabilityWorkspace {
    pub fn new(model: &RobotModel, task: TaskSpace) -> Self {
        let (m, n) = (task.dim(), model.nq());
        ManipulabilityWorkspace {
            task,
            jt: DMatrix::zeros(m, n),
            chol: DMatrix::zeros(m, m),
            b: DMatrix::zeros(m, n),
            col: vec![0.0; m],
            svd: JacobiSvd::new(m, n),
            gradient: DVector::zeros(n),
        }
    }

    /// Copies the task rows of `data.jacobian`, in the task's frame (call after computing the
    /// Jacobian).
    pub fn load_task_jacobian(&mut self, data: &KinematicsData) {
        self.task.select_jacobian(data, &mut self.jt);
    }

    /// Cholesky of J Jᵀ; returns w = prod(L_ii) when J Jᵀ is comfortably positive definite.
    fn factor(&mut self) -> Option<f64> {
        let (m, n) = (self.jt.nrows(), self.jt.ncols());
        if m > n {
            return None;
        }
        gram_rows(&self.jt, &mut self.chol);
        let scale = (0..m).map(|i| self.chol[(i, i)]).fold(0.0, f64::max);
        if !cholesky_in_place(&mut self.chol, m) {
            return None;
        }
        let mut w = 1.0;
        let mut dmin = f64::INFINITY;
        for i in 0..m {
            w *= self.chol[(i, i)];
            dmin = dmin.min(self.chol[(i, i)]);
        }
        // Near a singularity (J Jᵀ)⁻¹ loses accuracy; the SVD route is exact there.
        (dmin * dmin > 1e-10 * scale).then_some(w)
    }

    /// Yoshikawa w of the loaded task Jacobian (0 when m > n: J Jᵀ is then singular).
    pub fn yoshikawa(&mut self) -> f64 {
        if self.jt.nrows() > self.jt.ncols() {
            return 0.0;
        }
        match self.factor() {
            Some(w) => w,
            None => {
                self.svd.compute(&self.jt);
                self.svd.s.iter().product()
            }
        }
    }

    /// Every measure, from the SVD of the loaded task Jacobian.
    pub fn measures(&mut self) -> Measures {
        let m = self.jt.nrows();
        self.svd.compute(&self.jt);
        let s = &self.svd.s;
        let k = s.len();
        let w = if m > self.jt.ncols() { 0.0 } else { s.iter().product() };
        let (smax, smin) = (s[0], s[k - 1]);
        Measures {
            w,
            sigma_ratio: if smax > 0.0 { smin / smax } else { 0.0 },
            sigma_min: smin,
            geometric_mean: w.powf(1.0 / m as f64),
            volume: ellipsoid_volume_constant(m) * w,
            force_volume: ellipsoid_volume_constant(m) / w,
        }
    }

    /// Principal axes σi·Ui of the velocity ellipsoid (after [`measures`](Self::measures));
    /// axis i is an m-vector in task coordinates.
    pub fn velocity_axis(&self, i: usize) -> impl Iterator<Item = f64> + '_ {
        let s = self.svd.s[i];
        self.svd.u.column(i).into_iter().map(move |u| s * u)
    }

    /// Principal axes σi⁻¹·Ui of the force ellipsoid (infinite along a singular direction).
    pub fn force_axis(&self, i: usize) -> impl Iterator<Item = f64> + '_ {
        let s = self.svd.s[i];
        self.svd.u.column(i).into_iter().map(move |u| u / s)
    }
}

/// Analytic ∂w/∂q into `ws.gradient`; returns w. Needs the task Jacobian loaded and
/// `data.hessian` computed.
///
/// ∂w/∂q_k = w · tr((J Jᵀ)⁻¹ J H_kᵀ) with H_k = ∂J/∂q_k (Jacobi's formula for the derivative of
/// a determinant). Near a singularity, where (J Jᵀ)⁻¹ is ill-conditioned, the same quantity is
/// taken from the SVD as Σ_i (Π_{j≠i} σ_j) u_iᵀ H_k v_i, which stays finite at w = 0.
pub fn manipulability_gradient(model: &RobotModel, data: &KinematicsData, ws: &mut ManipulabilityWorkspace) -> f64 {
    let (m, n) = (ws.jt.nrows(), model.nq());
    ws.gradient.fill(0.0);
    if m > n {
        return 0.0;
    }
    let rows = ws.task;
    if let Some(w) = ws.factor() {
        for c in 0..n {
            for r in 0..m {
                ws.col[r] = ws.jt[(r, c)];
            }
            cholesky_solve_in_place(&ws.chol, m, &mut ws.col);
            for r in 0..m {
                ws.b[(r, c)] = ws.col[r];
            }
        }
        for k in 0..n {
            let mut acc = 0.0;
            for i in 0..n {
                for (r, &src) in rows.rows().iter().enumerate() {
                    acc += ws.b[(r, i)] * task_row_derivative(&rows, data, src, k, i);
                }
            }
            ws.gradient[k] = w * acc;
        }
        return w;
    }
    ws.svd.compute(&ws.jt);
    let s = &ws.svd.s;
    let w: f64 = s.iter().product();
    for i in 0..m {
        let others: f64 = (0..m).filter(|&j| j != i).map(|j| s[j]).product();
        if others == 0.0 {
            continue;
        }
        for k in 0..n {
            // u_iᵀ H_k v_i
            let mut acc = 0.0;
            for c in 0..n {
                let mut uh = 0.0;
                for (r, &src) in rows.rows().iter().enumerate() {
                    uh += ws.svd.u[(r, i)] * task_row_derivative(&rows, data, src, k, c);
                }
                acc += uh * ws.svd.v[(c, i)];
            }
            ws.gradient[k] += others * acc;
        }
    }
    w
}

/// ∂J_task[row, i]/∂q_k: the Hessian's entry, and for a tool-axis task's angular rows (about
/// the tool's axis s = R·e_a, which turns with the tip: ∂s/∂q_k = ω_k × s) also (ω_k × s)·J_ω,i.
fn task_row_derivative(task: &TaskSpace, data: &KinematicsData, src: usize, k: usize, i: usize) -> f64 {
    let n = data.jacobian.ncols();
    let h = data.hessian.column(k * n + i);
    if !task.is_tool_axis() || src < 3 {
        return h[src];
    }
    let s = data.tip.rot.column(src - 3);
    let j = &data.jacobian;
    let wk = nalgebra::Vector3::new(j[(3, k)], j[(4, k)], j[(5, k)]);
    let wi = nalgebra::Vector3::new(j[(3, i)], j[(4, i)], j[(5, i)]);
    let hw = nalgebra::Vector3::new(h[3], h[4], h[5]);
    s.dot(&hw) + wk.cross(&s).dot(&wi)
}

/// Joint-limit distance index of seed 001 eq. 2.61,
/// w(q) = −1/(2n) Σ ((q_i − q̄_i)/(q_iM − q_im))², maximal (0) at the middle of every range.
/// Joints without finite limits contribute nothing.
pub fn joint_limit_distance(model: &RobotModel, q: &[f64]) -> f64 {
    let n = model.nq() as f64;
    let sum: f64 = model
        .joints
        .iter()
        .zip(q)
        .filter(|(j, _)| j.lower.is_finite() && j.upper.is_finite() && j.upper > j.lower)
        .map(|(j, &qi)| ((qi - 0.5 * (j.lower + j.upper)) / (j.upper - j.lower)).powi(2))
        .sum();
    -sum / (2.0 * n)
}

/// Its gradient, seed 001 eq. 2.62: ∂w/∂q_i = −(1/n)(q_i − q̄_i)/(q_iM − q_im)².
pub fn joint_limit_distance_gradient(model: &RobotModel, q: &[f64], out: &mut [f64]) {
    let n = model.nq() as f64;
    for ((j, &qi), g) in model.joints.iter().zip(q).zip(out.iter_mut()) {
        *g = if j.lower.is_finite() && j.upper.is_finite() && j.upper > j.lower {
            -(qi - 0.5 * (j.lower + j.upper)) / (n * (j.upper - j.lower).powi(2))
        } else {
            0.0
        };
    }
}

/// The velocity ellipsoid of the tip's linear velocity, {J_v q̇ : ‖q̇‖ ≤ 1} with J_v the three
/// position rows of the Jacobian in `data` (base frame): semi-axis lengths σ1 ≥ σ2 ≥ σ3 and the
/// unit axes Ui as the columns of a rotation (det +1), so axis i is σi·Ui. From the eigenvalues
/// σi² of J_v J_vᵀ (3×3, on the stack: no allocation).
pub fn linear_velocity_ellipsoid(data: &crate::kinematics::KinematicsData) -> ([f64; 3], nalgebra::Matrix3<f64>) {
    let j = &data.jacobian;
    let a = nalgebra::Matrix3::from_fn(|r, c| (0..j.ncols()).map(|k| j[(r, k)] * j[(c, k)]).sum::<f64>());
    let eig = nalgebra::SymmetricEigen::new(a);
    let mut order = [0usize, 1, 2];
    order.sort_by(|&i, &j| eig.eigenvalues[j].total_cmp(&eig.eigenvalues[i]));
    let mut u = nalgebra::Matrix3::zeros();
    let mut s = [0.0; 3];
    for (k, &i) in order.iter().enumerate() {
        s[k] = eig.eigenvalues[i].max(0.0).sqrt();
        u.set_column(k, &eig.eigenvectors.column(i));
    }
    if u.determinant() < 0.0 {
        u.set_column(2, &(-u.column(2)));
    }
    (s, u)
}

/// An ellipse in a plane: semi-axis lengths (larger first) and their unit directions.
pub type Ellipse2 = ([f64; 2], [[f64; 2]; 2]);

/// The shadow of the linear-velocity ellipsoid on the plane of base axes `plane` (e.g. [0, 1]
/// for x–y, [0, 2] for x–z): for E = {v : vᵀ(J_v J_vᵀ)⁺ v ≤ 1} and P the 2×3 selection, the
/// projection is the ellipse of P J_v J_vᵀ Pᵀ (seed 001, figure 2.3, for a planar arm the
/// ellipse itself). Returns semi-axis lengths (larger first) and their unit directions.
pub fn projected_velocity_ellipse(data: &crate::kinematics::KinematicsData, plane: [usize; 2]) -> Ellipse2 {
    let j = &data.jacobian;
    let a = nalgebra::Matrix2::from_fn(|r, c| (0..j.ncols()).map(|k| j[(plane[r], k)] * j[(plane[c], k)]).sum::<f64>());
    let eig = nalgebra::SymmetricEigen::new(a);
    let (i, k) = if eig.eigenvalues[0] >= eig.eigenvalues[1] { (0, 1) } else { (1, 0) };
    let dir = |c: usize| [eig.eigenvectors[(0, c)], eig.eigenvectors[(1, c)]];
    ([eig.eigenvalues[i].max(0.0).sqrt(), eig.eigenvalues[k].max(0.0).sqrt()], [dir(i), dir(k)])
}

/// The tip forces in the plane of base axes `plane` that joint efforts ‖τ‖ ≤ 1 balance: the
/// section {F : ‖J_vᵀ F‖ ≤ 1} of the force ellipsoid by that plane (seed 000, "Elipsóide de
/// Esforços de Manipulação", figure 5.2 b), dual to [`projected_velocity_ellipse`]: semi-axes
/// 1/σi along the same directions. Larger first; `None` at a singularity in the plane (an
/// infinite axis).
pub fn planar_force_ellipse(
    data: &crate::kinematics::KinematicsData,
    plane: [usize; 2],
) -> Option<([f64; 2], [[f64; 2]; 2])> {
    let (s, d) = projected_velocity_ellipse(data, plane);
    (s[1] > 1e-12 * s[0].max(1.0)).then(|| ([1.0 / s[1], 1.0 / s[0]], [d[1], d[0]]))
}
