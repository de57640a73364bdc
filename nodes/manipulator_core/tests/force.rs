//! Force control of seed 000 §5.4 against the arm's own dynamics: each law's torque is applied
//! to the forward dynamics of the shipped URDF models together with the external wrench, and the
//! tool's resulting acceleration (Ẍ = J·q̈ + J̇·q̇) must satisfy the closed loop the law claims;
//! simulated contacts settle where the seed's equations put them.

mod common;

use common::{robots, Rng};
use manipulator_core::dynamics::{forward_dynamics, gravity_torque, DynamicsData, Friction};
use manipulator_core::force::*;
use manipulator_core::kinematics::{compute_hessian, fk_and_jacobian, jacobian_derivative, Frame};
use manipulator_core::spatial::pose_error;
use manipulator_core::task::{TaskKind, TaskSpace};
use manipulator_core::{ConfigError, RobotModel};
use nalgebra::{DMatrix, DVector, Matrix3, Matrix6, Vector3};

// Bounds (relative, deterministic seeds): five to fifteen times the worst figure measured on
// the shipped models (3.7e-12, 7.6e-13, 2.0e-11), printed by each test (docs/testing.md).
const FULL_BOUND: f64 = 5e-11;
const SIMPLIFIED_BOUND: f64 = 5e-12;
const HYBRID_BOUND: f64 = 1e-10;

fn cases() -> Vec<(&'static str, RobotModel, TaskSpace)> {
    let mut out = Vec::new();
    for (name, model) in robots() {
        let tasks: &[TaskKind] = match name {
            "planar3r" => &[TaskKind::PlanarPosition, TaskKind::Planar],
            "panda" => &[TaskKind::Position, TaskKind::Pose],
            _ => &[TaskKind::Pose, TaskKind::Position],
        };
        for &k in tasks {
            out.push((name, model.clone(), TaskSpace::of_kind(k)));
        }
    }
    out
}

/// A random symmetric positive definite m x m matrix with eigenvalues in [lo, hi].
fn spd(rng: &mut Rng, m: usize, lo: f64, hi: f64) -> DMatrix<f64> {
    let a = DMatrix::from_fn(m, m, |_, _| rng.range(-1.0, 1.0));
    let q = a.qr().q();
    let d = DMatrix::from_diagonal(&DVector::from_fn(m, |_, _| rng.range(lo, hi)));
    let s = &q * d * q.transpose();
    (&s + s.transpose()) * 0.5
}

fn vec(rng: &mut Rng, n: usize, a: f64) -> Vec<f64> {
    (0..n).map(|_| rng.range(-a, a)).collect()
}

/// The task rows of J and J̇ at (q, q̇), and of J̇·q̇.
fn task_jacobians(model: &RobotModel, task: &TaskSpace, q: &[f64], qd: &[f64]) -> (DMatrix<f64>, DVector<f64>) {
    let mut dd = DynamicsData::new(model);
    fk_and_jacobian(model, &mut dd.kin, q);
    compute_hessian(model, &mut dd.kin);
    jacobian_derivative(model, &mut dd.kin, qd);
    let mut j = DMatrix::zeros(task.dim(), model.nq());
    let mut jd = DMatrix::zeros(task.dim(), model.nq());
    task.select_rows(&dd.kin.jacobian, &mut j);
    task.select_rows(&dd.kin.jacobian_dot, &mut jd);
    let jdqd = &jd * DVector::from_column_slice(qd);
    (j, jdqd)
}

/// The tool's acceleration in the task rows when `tau` and the external wrench `f` act.
fn tool_acceleration(
    model: &RobotModel,
    task: &TaskSpace,
    q: &[f64],
    qd: &[f64],
    tau: &[f64],
    f: &[f64],
) -> DVector<f64> {
    let n = model.nq();
    let (j, jdqd) = task_jacobians(model, task, q, qd);
    let total = DVector::from_column_slice(tau) + j.transpose() * DVector::from_column_slice(f);
    let mut dd = DynamicsData::new(model);
    assert!(forward_dynamics(model, &mut dd, q, qd, total.as_slice(), &Friction::none(n), &vec![0.0; n]));
    &j * &dd.qdd + jdqd
}

/// A configuration away from singularities of the task rows (σ_min(J) > 0.1).
fn regular_config(rng: &mut Rng, model: &RobotModel, task: &TaskSpace) -> Vec<f64> {
    loop {
        let q = rng.config(model);
        let (j, _) = task_jacobians(model, task, &q, &vec![0.0; model.nq()]);
        if j.svd(false, false).singular_values.min() > 0.1 {
            return q;
        }
    }
}

/// A random regular state with a random error, error rate, reference acceleration and
/// external wrench in the task rows.
struct Case {
    q: Vec<f64>,
    qd: Vec<f64>,
    e: Vec<f64>,
    ed: Vec<f64>,
    xdd_ref: Vec<f64>,
    f: Vec<f64>,
}

fn random_case(rng: &mut Rng, model: &RobotModel, task: &TaskSpace) -> Case {
    let (n, m) = (model.nq(), task.dim());
    let q = regular_config(rng, model, task);
    let qd = vec(rng, n, 1.0);
    let (e, ed, xdd_ref, f) = (vec(rng, m, 0.05), vec(rng, m, 0.3), vec(rng, m, 2.0), vec(rng, m, 20.0));
    Case { q, qd, e, ed, xdd_ref, f }
}

fn norm(v: &DVector<f64>) -> f64 {
    v.amax()
}

#[test]
fn full_impedance_imposes_the_desired_mass_damping_and_stiffness() {
    let mut rng = Rng::new(13);
    let (mut worst, mut worst_null): (f64, f64) = (0.0, 0.0);
    for (name, model, task) in cases() {
        let (n, m) = (model.nq(), task.dim());
        let mut dd = DynamicsData::new(&model);
        let mut fd = ForceData::new(&model, &task);
        for trial in 0..20 {
            let Case { q, qd, e, ed, xdd_ref, f } = random_case(&mut rng, &model, &task);
            let null = vec(&mut rng, n, 5.0);
            let gains = ImpedanceGains::new(
                spd(&mut rng, m, 0.5, 5.0),
                spd(&mut rng, m, 10.0, 80.0),
                spd(&mut rng, m, 100.0, 2000.0),
                DVector::from_element(m, 1.0),
                0.0,
            )
            .unwrap();
            let redundant = n > m;
            let input = ForceInput {
                q: &q,
                qd: &qd,
                error: &e,
                error_rate: &ed,
                reference_acceleration: &xdd_ref,
                wrench: &f,
                null_torque: redundant.then_some(null.as_slice()),
            };
            impedance_torque(&model, &mut dd, &mut fd, &task, &gains, ImpedanceLaw::Full, &input).unwrap();
            let xdd = tool_acceleration(&model, &task, &q, &qd, fd.tau.as_slice(), &f);
            let v = |s: &[f64]| DVector::from_column_slice(s);
            // M*·(Ẍ − Ẍ*) = D*·ė + K*·e + F.
            let lhs = &gains.mass * (&xdd - v(&xdd_ref));
            let rhs = &gains.damping * v(&ed) + &gains.stiffness * v(&e) + v(&f);
            let residual = norm(&(lhs - &rhs)) / norm(&rhs).max(1.0);
            assert!(residual < FULL_BOUND, "{name} m={m} trial {trial}: closed-loop residual {residual:.2e}");
            worst = worst.max(residual);
            if redundant {
                // The null-space torque moves the joints, not the tool.
                let tau_task = fd.tau.clone();
                let without = ForceInput { null_torque: None, ..input };
                impedance_torque(&model, &mut dd, &mut fd, &task, &gains, ImpedanceLaw::Full, &without).unwrap();
                assert!((&tau_task - &fd.tau).amax() > 0.1, "{name}: τ₀ did not enter the torque");
                let xdd0 = tool_acceleration(&model, &task, &q, &qd, fd.tau.as_slice(), &f);
                let moved = norm(&(&xdd0 - &xdd)) / norm(&xdd).max(1.0);
                worst_null = worst_null.max(moved);
                assert!(moved < 1e-12, "{name}: τ₀ changed the tool's acceleration by {moved:.2e}");
            }
        }
    }
    println!("full impedance: worst relative closed-loop residual {worst:.2e}, change of Ẍ by τ₀ {worst_null:.2e}");
}

#[test]
fn simplified_impedance_keeps_the_arm_inertia_and_scales_the_force() {
    let mut rng = Rng::new(7);
    let mut worst: f64 = 0.0;
    for (name, model, task) in cases() {
        let m = task.dim();
        let mut dd = DynamicsData::new(&model);
        let mut fd = ForceData::new(&model, &task);
        for _ in 0..10 {
            let Case { q, qd, e, ed, xdd_ref, f } = random_case(&mut rng, &model, &task);
            let kfd: Vec<f64> = (0..m).map(|_| rng.range(0.2, 3.0)).collect();
            let gains = ImpedanceGains::new(
                DMatrix::identity(m, m),
                spd(&mut rng, m, 10.0, 80.0),
                spd(&mut rng, m, 100.0, 2000.0),
                DVector::from_column_slice(&kfd),
                0.0,
            )
            .unwrap();
            let input = ForceInput {
                q: &q,
                qd: &qd,
                error: &e,
                error_rate: &ed,
                reference_acceleration: &xdd_ref,
                wrench: &f,
                null_torque: None,
            };
            impedance_torque(&model, &mut dd, &mut fd, &task, &gains, ImpedanceLaw::Simplified, &input).unwrap();
            let xdd = tool_acceleration(&model, &task, &q, &qd, fd.tau.as_slice(), &f);
            let v = |s: &[f64]| DVector::from_column_slice(s);
            // M_X·(Ẍ − Ẍ*) = D*·ė + K*·e + K_fd·F.
            let lhs = &fd.task_inertia * (&xdd - v(&xdd_ref));
            let kf = DVector::from_iterator(m, (0..m).map(|i| kfd[i] * f[i]));
            let rhs = &gains.damping * v(&ed) + &gains.stiffness * v(&e) + kf;
            let residual = norm(&(lhs - &rhs)) / norm(&rhs).max(1.0);
            assert!(residual < SIMPLIFIED_BOUND, "{name} m={m}: closed-loop residual {residual:.2e}");
            worst = worst.max(residual);
        }
    }
    println!("simplified impedance: worst relative closed-loop residual {worst:.2e}");
}

#[test]
fn operational_space_inertia_is_the_inverse_jacobian_form_on_square_arms() {
    // Seed: M_X = J⁻ᵀ·M·J⁻¹ for a non-redundant arm; the built (J·M⁻¹·Jᵀ)⁻¹ must agree.
    let mut rng = Rng::new(3);
    for (name, model, task) in cases().into_iter().filter(|(_, m, t)| m.nq() == t.dim()) {
        let mut dd = DynamicsData::new(&model);
        let mut fd = ForceData::new(&model, &task);
        let q = regular_config(&mut rng, &model, &task);
        operational_space(&model, &mut dd, &mut fd, &task, &q, &vec![0.0; model.nq()], 0.0).unwrap();
        let jinv = fd.jacobian.clone().try_inverse().unwrap();
        let seed = jinv.transpose() * &dd.mass_matrix * &jinv;
        let d = (&seed - &fd.task_inertia).amax() / seed.amax();
        assert!(d < 1e-9, "{name}: M_X differs from J⁻ᵀ·M·J⁻¹ by {d:.2e}");
    }
}

#[test]
fn stiffness_control_is_the_transposed_jacobian_spring_and_restores() {
    let mut rng = Rng::new(5);
    for (name, model, task) in cases() {
        let (n, m) = (model.nq(), task.dim());
        let mut dd = DynamicsData::new(&model);
        let mut fd = ForceData::new(&model, &task);
        for _ in 0..10 {
            let q = rng.config(&model);
            let dq = vec(&mut rng, n, 0.02);
            let k = spd(&mut rng, m, 100.0, 2000.0);
            stiffness_torque(&model, &mut dd, &mut fd, &task, &k, &q, &dq).unwrap();
            let tau = fd.tau.clone();
            let (j, _) = task_jacobians(&model, &task, &q, &vec![0.0; n]);
            gravity_torque(&model, &mut dd, &q);
            let spring = j.transpose() * &k * &j * DVector::from_column_slice(&dq);
            let expected = &spring + &dd.tau;
            assert!((&tau - &expected).amax() < 1e-9 * expected.amax().max(1.0), "{name}: τ ≠ Jᵀ·K*·J·Δq + g");
            // Restoring: the spring's torque does positive work towards q* = q + Δq.
            let work: f64 = spring.iter().zip(&dq).map(|(t, d)| t * d).sum();
            assert!(work > 0.0, "{name}: the stiffness torque pushes away from q* (work {work:.3e})");
        }
    }
}

/// Pose of the tool (position, rotation) at q.
fn tool(model: &RobotModel, dd: &mut DynamicsData, q: &[f64]) -> Frame {
    fk_and_jacobian(model, &mut dd.kin, q);
    dd.kin.tip
}

/// Simulates the VP6242 under `law` every `dt` s (semi-implicit Euler on the rigid-body dynamics)
/// with the pose reference fixed at the start and a constant external wrench; returns the pose
/// error X* − X after `seconds` and its history of the x row.
fn simulate_contact(
    law: ImpedanceLaw,
    gains: &ImpedanceGains,
    wrench: &[f64; 6],
    seconds: f64,
    dt: f64,
) -> ([f64; 6], Vec<f64>) {
    let model = manipulator_core::robots::embedded("vp6242").unwrap();
    let task = TaskSpace::full();
    let n = model.nq();
    let mut dd = DynamicsData::new(&model);
    let mut fd = ForceData::new(&model, &task);
    let mut q = vec![0.2, 0.3, 1.2, 0.1, 0.8, -0.4];
    let goal = tool(&model, &mut dd, &q);
    let mut qd = vec![0.0; n];
    let mut history = Vec::new();
    let mut e = [0.0; 6];
    for _ in 0..(seconds / dt).round() as usize {
        let actual = tool(&model, &mut dd, &q);
        e = pose_error(&goal, &actual);
        let twist = dd.kin.jacobian.clone() * DVector::from_column_slice(&qd);
        let ed: Vec<f64> = twist.iter().map(|v| -v).collect();
        history.push(e[0]);
        let input = ForceInput {
            q: &q,
            qd: &qd,
            error: &e,
            error_rate: &ed,
            reference_acceleration: &[0.0; 6],
            wrench,
            null_torque: None,
        };
        impedance_torque(&model, &mut dd, &mut fd, &task, gains, law, &input).unwrap();
        fk_and_jacobian(&model, &mut dd.kin, &q);
        let total = fd.tau.clone() + dd.kin.jacobian.transpose() * DVector::from_column_slice(wrench);
        assert!(forward_dynamics(&model, &mut dd, &q, &qd, total.as_slice(), &Friction::none(n), &vec![0.0; n]));
        for i in 0..n {
            qd[i] += dd.qdd[i] * dt;
            q[i] += qd[i] * dt;
        }
    }
    (e, history)
}

#[test]
fn a_constant_wrench_deflects_the_impedance_by_the_compliance() {
    let wrench = [6.0, -4.0, 5.0, 0.3, -0.2, 0.25];
    let k: [f64; 6] = [600.0, 600.0, 600.0, 30.0, 30.0, 30.0];
    let mass: [f64; 6] = [2.0, 2.0, 2.0, 0.02, 0.02, 0.02];
    let damping: Vec<f64> = (0..6).map(|i| 2.0 * (k[i] * mass[i]).sqrt()).collect();
    let gains = ImpedanceGains::diagonal(&mass, &damping, &k, &[1.0; 6]).unwrap();
    let (e, hist) = simulate_contact(ImpedanceLaw::Full, &gains, &wrench, 2.0, 1e-3);
    // At rest: K*·(X − X*) = F, that is e = −K*⁻¹·F.
    let settled = (0..6).map(|i| ((e[i] + wrench[i] / k[i]) / (wrench[i] / k[i])).abs()).fold(0.0, f64::max);
    println!("full impedance: steady deflection within {settled:.2e} of K*⁻¹·F (relative)");
    assert!(settled < 1e-12, "the steady deflection is {settled:.2e} off K*⁻¹·F: {e:?}");
    // The x row follows the critically damped step of M*, D*, K* (ω = √(K/M)).
    let w = (k[0] / mass[0]).sqrt();
    let mut worst: f64 = 0.0; // measured 5.4e-5 m (0.54 %), the 1 kHz Euler integration
    for (s, ex) in hist.iter().enumerate() {
        let t = s as f64 * 1e-3;
        let model = -wrench[0] / k[0] * (1.0 - (-w * t).exp() * (1.0 + w * t));
        worst = worst.max((ex - model).abs());
    }
    let scale = wrench[0] / k[0];
    println!("full impedance step: largest departure from the second-order model {:.2e} m of {scale:.4} m", worst);
    assert!(worst < 0.02 * scale, "the x row departs from M*·ẍ + D*·ẋ + K*·x = F by {worst:.2e} m");
}

#[test]
fn low_speed_impedance_settles_at_the_force_gain_over_the_stiffness() {
    // The law leaves the arm's own inertia in the loop: the wrist's is small, so its gains are
    // kept low and the simulation runs at 10 kHz (at 1 kHz, D*·dt/I > 2 on the wrist diverges).
    let wrench = [6.0, -4.0, 5.0, 0.05, -0.04, 0.03];
    let k = [600.0, 800.0, 500.0, 5.0, 4.0, 3.0];
    let damping = [80.0, 80.0, 80.0, 0.3, 0.3, 0.3];
    let kfd = [0.5, 1.0, 2.0, 0.5, 1.0, 2.0];
    let gains = ImpedanceGains::diagonal(&[1.0; 6], &damping, &k, &kfd).unwrap();
    let (e, _) = simulate_contact(ImpedanceLaw::LowSpeed, &gains, &wrench, 4.0, 1e-4);
    let settled =
        (0..6).map(|i| ((e[i] + kfd[i] * wrench[i] / k[i]) / (kfd[i] * wrench[i] / k[i])).abs()).fold(0.0, f64::max);
    println!("low-speed impedance: steady deflection within {settled:.2e} of K*⁻¹·K_fd·F (relative)");
    // Measured 2.6e-5 after 4 s (the wrist's slow mode is still settling).
    assert!(settled < 1e-4, "the steady deflection is {settled:.2e} off K*⁻¹·K_fd·F: {e:?}");
}

#[test]
fn hybrid_control_decouples_position_and_force_axes_of_the_task_frame() {
    let mut rng = Rng::new(11);
    let mut worst: f64 = 0.0;
    for (name, model) in robots().into_iter().filter(|(n, _)| *n != "planar3r") {
        let n = model.nq();
        let task = TaskSpace::full();
        let mut dd = DynamicsData::new(&model);
        let mut fd = ForceData::new(&model, &task);
        for _ in 0..10 {
            let q = regular_config(&mut rng, &model, &task);
            let qd = vec(&mut rng, n, 1.0);
            let axis = Vector3::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), rng.range(-1.0, 1.0)).normalize();
            let frame = manipulator_core::kinematics::axis_angle_matrix(&axis, rng.range(-3.0, 3.0));
            let axes = [rng.uniform() < 0.5, rng.uniform() < 0.5, false, true, rng.uniform() < 0.5, true];
            let gains = HybridGains::uniform(400.0, 40.0, 1.0, 5.0, 30.0, 1.5);
            let mut law = HybridForcePosition::new(Selection::new(axes, frame).unwrap(), gains).unwrap();
            let (e, ed, xdd_ref, f) =
                (vec(&mut rng, 6, 0.05), vec(&mut rng, 6, 0.3), vec(&mut rng, 6, 2.0), vec(&mut rng, 6, 20.0));
            let (vel, fdes, null) = (vec(&mut rng, 6, 0.3), vec(&mut rng, 6, 15.0), vec(&mut rng, n, 3.0));
            let input = ForceInput {
                q: &q,
                qd: &qd,
                error: &e,
                error_rate: &ed,
                reference_acceleration: &xdd_ref,
                wrench: &f,
                null_torque: (n > 6).then_some(null.as_slice()),
            };
            let acc_t = law.clone().task_frame_acceleration(&input, &vel, &fdes, 1e-3);
            law.step(&model, &mut dd, &mut fd, &input, &vel, &fdes, 1e-3).unwrap();
            let xdd = tool_acceleration(&model, &task, &q, &qd, fd.tau.as_slice(), &f);
            // Back into {T}: each axis has exactly its own law's acceleration.
            for i in 0..6 {
                let b = 3 * (i / 3);
                let along: f64 = (0..3).map(|k| frame[(k, i % 3)] * xdd[b + k]).sum();
                let d = (along - acc_t[i]).abs() / acc_t[i].abs().max(1.0);
                worst = worst.max(d);
                assert!(
                    d < HYBRID_BOUND,
                    "{name} axis {i} (position: {}): Ẍ {along:.6} vs law {:.6}",
                    axes[i],
                    acc_t[i]
                );
            }
        }
    }
    println!("hybrid: worst relative departure of an axis from its own law {worst:.2e}");
}

#[test]
fn the_selection_and_its_complement_split_the_base_frame() {
    let mut rng = Rng::new(17);
    for _ in 0..20 {
        let axis = Vector3::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), rng.range(-1.0, 1.0)).normalize();
        let frame = manipulator_core::kinematics::axis_angle_matrix(&axis, rng.range(-3.0, 3.0));
        let axes: [bool; 6] = std::array::from_fn(|_| rng.uniform() < 0.5);
        let sel = Selection::new(axes, frame).unwrap();
        let (mut s, mut c) = (Matrix6::zeros(), Matrix6::zeros());
        sel.base_matrix(false, &mut s);
        sel.base_matrix(true, &mut c);
        assert!((s + c - Matrix6::identity()).amax() < 1e-12, "S + (I − S) ≠ I");
        assert!((s * s - s).amax() < 1e-12, "S is not a projector");
        assert!((s * c).amax() < 1e-12, "S·(I − S) ≠ 0");
        assert!((s - s.transpose()).amax() < 1e-12, "S is not symmetric");
        let rank = axes.iter().filter(|a| **a).count() as f64;
        assert!((s.trace() - rank).abs() < 1e-12, "trace S {} ≠ {rank} position axes", s.trace());
    }
}

/// Critically, under- and over-damped and spring-free closed forms of M·ẍ + D·ẋ + K·x = F from
/// rest.
fn second_order_step(m: f64, d: f64, k: f64, f: f64, t: f64) -> f64 {
    if k == 0.0 {
        return f / d * (t - m / d * (1.0 - (-d * t / m).exp()));
    }
    let w = (k / m).sqrt();
    let z = d / (2.0 * (k * m).sqrt());
    let s = f / k;
    if (z - 1.0).abs() < 1e-12 {
        s * (1.0 - (-w * t).exp() * (1.0 + w * t))
    } else if z < 1.0 {
        let wd = w * (1.0 - z * z).sqrt();
        s * (1.0 - (-z * w * t).exp() * ((wd * t).cos() + z * w / wd * (wd * t).sin()))
    } else {
        let r = w * (z * z - 1.0).sqrt();
        let (r1, r2) = (-z * w + r, -z * w - r);
        s * (1.0 + (r2 * (r1 * t).exp() - r1 * (r2 * t).exp()) / (r1 - r2))
    }
}

#[test]
fn admittance_follows_the_continuous_step_response_exactly() {
    // Rows: underdamped, critically damped, overdamped, no spring (a pure mass-damper).
    let mass = [2.0, 1.0, 0.5, 3.0];
    let damping = [40.0, 2.0 * (400.0f64 * 1.0).sqrt(), 40.0, 60.0];
    let stiffness = [800.0, 400.0, 300.0, 0.0];
    let wrench = [5.0, -3.0, 8.0, 2.0];
    let dt = 1e-3;
    let mut adm = Admittance::new(&mass, &damping, &stiffness, dt).unwrap();
    let mut worst = [0.0f64; 4];
    for s in 1..=2000 {
        let x = adm.step(&wrench).to_vec();
        let t = s as f64 * dt;
        for i in 0..4 {
            let exact = second_order_step(mass[i], damping[i], stiffness[i], wrench[i], t);
            worst[i] = worst[i].max((x[i] - exact).abs());
        }
    }
    println!("admittance: largest departures from the closed forms {:?}", worst.map(|w| format!("{w:.2e}")));
    for (i, w) in worst.iter().enumerate() {
        assert!(*w < 1e-14, "row {i}: departs from the continuous response by {w:.2e}");
    }
    // After 2 s the spring rows sit at F/K.
    for i in 0..3 {
        assert!((adm.offset[i] - wrench[i] / stiffness[i]).abs() < 1e-3 * (wrench[i] / stiffness[i]).abs());
    }
}

#[test]
fn admittance_gains_change_without_a_step_and_then_follow_the_new_law() {
    // Two rows pushed by 6 N to their steady deflection under K* = 600 N/m, then K* doubled and
    // D* halved on row 0 while the push goes on; row 1 keeps its gains.
    let (mass, damping, k0) = ([2.0, 2.0], [80.0, 80.0], [600.0, 600.0]);
    let wrench = [6.0, 6.0];
    let mut adm = Admittance::new(&mass, &damping, &k0, 1e-3).unwrap();
    for _ in 0..3000 {
        adm.step(&wrench);
    }
    let (before, rate) = (adm.offset.clone(), adm.rate.clone());
    adm.set_gains(&mass, &[40.0, 80.0], &[1200.0, 600.0]).unwrap();
    assert_eq!((adm.offset.clone(), adm.rate.clone()), (before.clone(), rate), "a change of gains moved the state");
    // The first period after it moves the offset as the new law's acceleration from rest does,
    // ½·|F − K*·x|/M*·dt² (1.5 µm), not by the step to the new equilibrium (5 mm).
    let first = adm.step(&wrench).to_vec();
    let jump = (first[0] - before[0]).abs();
    let from_rest = 0.5 * (wrench[0] - 1200.0 * before[0]).abs() / mass[0] * 1e-6;
    assert!(
        jump < 1.01 * from_rest,
        "the offset stepped by {jump:.2e} m in the period after the change ({from_rest:.2e} from rest)"
    );
    // Then the new law: the continuous response from the old equilibrium to F/K*_new.
    let (m, d, k) = (mass[0], 40.0, 1200.0);
    let mut worst = 0.0f64;
    for s in 2..=4000 {
        let x = adm.step(&wrench)[0];
        let t = s as f64 * 1e-3;
        let exact = wrench[0] / k + (before[0] - wrench[0] / k) * (1.0 - second_order_step(m, d, k, k, t));
        worst = worst.max((x - exact).abs());
    }
    println!("admittance after a change of gains: largest departure from the closed form {worst:.2e} m");
    assert!(worst < 1e-12, "departs from the new law's response by {worst:.2e} m");
    assert!((adm.offset[1] - before[1]).abs() < 1e-12, "the unchanged row moved");
    // A refused change (wrong length, negative, zero mass) leaves every gain as it was.
    assert!(adm.set_gains(&mass, &[40.0], &[1200.0, 600.0]).is_err());
    assert!(adm.set_gains(&mass, &[40.0, 80.0], &[-1.0, 600.0]).is_err());
    assert!(adm.set_gains(&[0.0, 2.0], &[40.0, 80.0], &[1200.0, 600.0]).is_err());
    let x = adm.step(&wrench)[0];
    assert!((x - wrench[0] / k).abs() < 1e-9, "a refused change altered the law: {x} against {}", wrench[0] / k);
}

#[test]
fn bad_gains_and_inputs_are_refused_with_the_reason() {
    let m = 3;
    let i3 = || DMatrix::<f64>::identity(m, m);
    let ones = || DVector::from_element(m, 1.0);
    let reason = |r: Result<ImpedanceGains, ConfigError>| r.unwrap_err().to_string();
    let mut skew = i3();
    skew[(0, 1)] = 0.5;
    assert!(reason(ImpedanceGains::new(skew, i3(), i3(), ones(), 0.0)).contains("symmetric"));
    assert!(reason(ImpedanceGains::new(i3() * 0.0, i3(), i3(), ones(), 0.0)).contains("positive definite"));
    assert!(reason(ImpedanceGains::new(i3(), i3(), -i3(), ones(), 0.0)).contains("semidefinite"));
    assert!(reason(ImpedanceGains::new(i3(), i3(), i3(), DVector::zeros(m), 0.0)).contains("K_fd"));
    assert!(reason(ImpedanceGains::new(i3(), i3(), i3(), ones(), -1.0)).contains("regularization"));
    assert!(ImpedanceGains::new(i3(), DMatrix::identity(2, 2), i3(), ones(), 0.0).is_err());
    let nan = DMatrix::from_element(m, m, f64::NAN);
    assert!(reason(ImpedanceGains::new(i3(), nan, i3(), ones(), 0.0)).contains("finite"));

    let mut half = DMatrix::<f64>::identity(6, 6);
    half[(2, 2)] = 0.5;
    assert!(Selection::from_matrix(&half, Matrix3::identity()).unwrap_err().to_string().contains("0 (force) or 1"));
    let mut off = DMatrix::<f64>::identity(6, 6);
    off[(0, 1)] = 1.0;
    assert!(Selection::from_matrix(&off, Matrix3::identity()).is_err());
    assert!(Selection::new([true; 6], Matrix3::identity() * 2.0).unwrap_err().to_string().contains("rotation"));
    let mirror = Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, -1.0));
    assert!(Selection::new([true; 6], mirror).is_err());
    let s = DMatrix::from_diagonal(&DVector::from_column_slice(&[1.0, 1.0, 0.0, 1.0, 1.0, 1.0]));
    assert_eq!(Selection::from_matrix(&s, Matrix3::identity()).unwrap().axes, [true, true, false, true, true, true]);

    let sel = Selection::new([true, true, false, true, true, true], Matrix3::identity()).unwrap();
    let good = HybridGains::uniform(1.0, 1.0, 1.0, 0.0, 1.0, 1.0);
    assert!(HybridForcePosition::new(sel, HybridGains { mass: [1.0, 1.0, 0.0, 1.0, 1.0, 1.0], ..good }).is_err());
    assert!(HybridForcePosition::new(sel, HybridGains { kp: [-1.0; 6], ..good }).is_err());
    assert!(Admittance::new(&[1.0], &[-1.0], &[1.0], 1e-3).is_err());
    assert!(Admittance::new(&[0.0], &[1.0], &[1.0], 1e-3).is_err());
    assert!(Admittance::new(&[1.0], &[1.0], &[1.0], 0.0).is_err());

    // A short input slice is an error, not a panic, and leaves the last torque alone.
    let model = manipulator_core::robots::embedded("vp6242").unwrap();
    let task = TaskSpace::full();
    let mut dd = DynamicsData::new(&model);
    let mut fd = ForceData::new(&model, &task);
    fd.tau.fill(7.0);
    let gains = ImpedanceGains::diagonal(&[1.0; 6], &[1.0; 6], &[1.0; 6], &[1.0; 6]).unwrap();
    let z = [0.0; 6];
    let input = ForceInput {
        q: &z,
        qd: &z,
        error: &z,
        error_rate: &z,
        reference_acceleration: &z,
        wrench: &z[..5],
        null_torque: None,
    };
    let err = impedance_torque(&model, &mut dd, &mut fd, &task, &gains, ImpedanceLaw::Full, &input).unwrap_err();
    assert_eq!(err, ForceError::Length { what: "wrench F", expected: 6, got: 5 });
    assert!(fd.tau.iter().all(|t| *t == 7.0));
}

#[test]
fn a_singular_configuration_is_reported_not_inverted() {
    // The planar 3R stretched out has a rank-2 Jacobian of (vx, vy, wz).
    let model = manipulator_core::robots::embedded("planar3r").unwrap();
    let task = TaskSpace::of_kind(TaskKind::Planar);
    let mut dd = DynamicsData::new(&model);
    let mut fd = ForceData::new(&model, &task);
    let q = [0.3, 0.0, 0.0];
    let err = operational_space(&model, &mut dd, &mut fd, &task, &q, &[0.0; 3], 0.0).unwrap_err();
    assert_eq!(err, ForceError::Singular);
    // Damped, it is defined.
    operational_space(&model, &mut dd, &mut fd, &task, &q, &[0.0; 3], 1e-3).unwrap();
    assert!(fd.task_inertia.iter().all(|v| v.is_finite()));
}
