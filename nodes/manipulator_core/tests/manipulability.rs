//! Manipulability measures, the analytic gradient against central differences, ellipsoid axes,
//! and the joint-limit distance index of seed 001.

mod common;
use common::{robots, Rng};

use manipulator_core::kinematics::*;
use manipulator_core::linalg::JacobiSvd;
use manipulator_core::manipulability::*;
use manipulator_core::robots::embedded;
use manipulator_core::task::{TaskKind, TaskSpace};
use manipulator_core::RobotModel;
use nalgebra::DMatrix;

fn task_for(name: &str) -> Vec<TaskSpace> {
    if name == "planar3r" {
        vec![TaskSpace::of_kind(TaskKind::PlanarPosition), TaskSpace::of_kind(TaskKind::Planar)]
    } else {
        vec![TaskSpace::full(), TaskSpace::of_kind(TaskKind::Position), TaskSpace::of_kind(TaskKind::ToolAxis)]
    }
}

fn w_at(model: &RobotModel, task: TaskSpace, q: &[f64]) -> f64 {
    let mut d = KinematicsData::new(model);
    let mut ws = ManipulabilityWorkspace::new(model, task);
    fk_and_jacobian(model, &mut d, q);
    ws.load_task_jacobian(&d);
    ws.yoshikawa()
}

#[test]
fn analytic_gradient_matches_central_differences() {
    let mut rng = Rng::new(21);
    let mut worst: f64 = 0.0;
    for (name, model) in robots() {
        for task in task_for(name) {
            let mut d = KinematicsData::new(&model);
            let mut ws = ManipulabilityWorkspace::new(&model, task);
            for _ in 0..40 {
                let q = rng.config(&model);
                fk_and_jacobian(&model, &mut d, &q);
                compute_hessian(&model, &mut d);
                ws.load_task_jacobian(&d);
                let w = manipulability_gradient(&model, &d, &mut ws);
                assert!((w - w_at(&model, task, &q)).abs() < 1e-12);
                let g = ws.gradient.clone();
                let h = 1e-5;
                let mut fd = vec![0.0; model.nq()];
                for k in 0..model.nq() {
                    let (mut qp, mut qm) = (q.clone(), q.clone());
                    qp[k] += h;
                    qm[k] -= h;
                    fd[k] = (w_at(&model, task, &qp) - w_at(&model, task, &qm)) / (2.0 * h);
                }
                let norm = fd.iter().map(|v| v * v).sum::<f64>().sqrt();
                if norm < 1e-6 {
                    continue;
                }
                let err = g.iter().zip(&fd).map(|(a, b)| (a - b).powi(2)).sum::<f64>().sqrt() / norm;
                worst = worst.max(err);
                assert!(err < 1e-6, "{name} m={}: relative gradient error {err}", task.dim());
            }
        }
    }
    println!("worst relative gradient error {worst:e}");
}

#[test]
fn gradient_stays_exact_next_to_a_singularity() {
    // Planar 3R, (vx, vy, wz) task: |det J| = L1 L2 |sin q2| vanishes at q2 = 0; at q2 = 1e-7 the
    // Cholesky route is ill-conditioned and the SVD route must take over.
    let model = embedded("planar3r").unwrap();
    let task = TaskSpace::of_kind(TaskKind::Planar);
    let mut d = KinematicsData::new(&model);
    let mut ws = ManipulabilityWorkspace::new(&model, task);
    for q2 in [1e-7, -1e-9, 0.0] {
        let q = [0.4, q2, -0.3];
        fk_and_jacobian(&model, &mut d, &q);
        compute_hessian(&model, &mut d);
        ws.load_task_jacobian(&d);
        let w = manipulability_gradient(&model, &d, &mut ws);
        // For this task w = L1 L2 |sin q2| exactly (the L3 column is removed by the wz row).
        assert!((w - q2.sin().abs()).abs() < 1e-15, "w {w} at q2 {q2}");
        // ∂w/∂q2 = ± cos q2 (one-sided at 0 where w has a kink: any subgradient in [-1, 1]).
        let g = ws.gradient[1];
        if q2 != 0.0 {
            assert!((g - q2.signum() * q2.cos()).abs() < 1e-9, "∂w/∂q2 = {g} at q2 = {q2}");
        }
        assert!(ws.gradient[0].abs() < 1e-9 && ws.gradient[2].abs() < 1e-9);
    }
}

#[test]
fn planar_2r_manipulability_is_l1_l2_sin_q2() {
    // Seed 000 example: w = L1 L2 |sin θ2|, maximal at θ2 = ±90°, zero at 0 and 180°.
    let urdf = r#"<robot name="planar2r"><link name="b"/><link name="l1"/><link name="l2"/><link name="tip"/>
      <joint name="j1" type="revolute"><parent link="b"/><child link="l1"/><axis xyz="0 0 1"/><limit lower="-4" upper="4" velocity="1" effort="1"/></joint>
      <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/><origin xyz="0.7 0 0"/><axis xyz="0 0 1"/><limit lower="-4" upper="4" velocity="1" effort="1"/></joint>
      <joint name="t" type="fixed"><parent link="l2"/><child link="tip"/><origin xyz="0.4 0 0"/></joint></robot>"#;
    let model = RobotModel::from_urdf_str(urdf, "b", "tip").unwrap();
    let task = TaskSpace::of_kind(TaskKind::PlanarPosition);
    let mut rng = Rng::new(8);
    for _ in 0..200 {
        let q = [rng.range(-3.0, 3.0), rng.range(-3.0, 3.0)];
        let w = w_at(&model, task, &q);
        assert!((w - 0.7 * 0.4 * q[1].sin().abs()).abs() < 1e-12, "w {w} vs {}", 0.7 * 0.4 * q[1].sin().abs());
    }
    assert!(w_at(&model, task, &[0.3, std::f64::consts::PI]) < 1e-15);
}

#[test]
fn measures_and_ellipsoid_axes_come_from_the_svd() {
    let mut rng = Rng::new(31);
    for (name, model) in robots() {
        for task in task_for(name) {
            let m = task.dim();
            let mut d = KinematicsData::new(&model);
            let mut ws = ManipulabilityWorkspace::new(&model, task);
            let q = rng.config(&model);
            fk_and_jacobian(&model, &mut d, &q);
            ws.load_task_jacobian(&d);
            let j = ws.jt.clone();
            let meas = ws.measures();
            let det = (&j * j.transpose()).determinant();
            assert!((meas.w - det.sqrt()).abs() < 1e-12 * (1.0 + meas.w), "{name}: w vs sqrt(det(J Jᵀ))");
            let mut svd = JacobiSvd::new(m, model.nq());
            svd.compute(&j);
            let s = &svd.s;
            assert!((meas.sigma_min - s[m - 1]).abs() < 1e-14);
            assert!((meas.sigma_ratio - s[m - 1] / s[0]).abs() < 1e-14);
            assert!((meas.geometric_mean - meas.w.powf(1.0 / m as f64)).abs() < 1e-14);
            assert!((meas.volume - ellipsoid_volume_constant(m) * meas.w).abs() < 1e-14);
            // The force ellipsoid Fᵀ·(J·Jᵀ)·F ≤ 1 has the volume c(m)/sqrt(det(J·Jᵀ)) (the seed's
            // c(m)/w), from the determinant here, not the SVD.
            let force = ellipsoid_volume_constant(m) / det.sqrt();
            assert!((meas.force_volume - force).abs() <= 1e-9 * force, "{name}: force volume");
            // Axis σi Ui: J Jᵀ (σi Ui) = σi² (σi Ui), and the axes are mutually orthogonal.
            let jjt = &j * j.transpose();
            let axes: Vec<DMatrix<f64>> = (0..m).map(|i| DMatrix::from_iterator(m, 1, ws.velocity_axis(i))).collect();
            for i in 0..m {
                let a = &axes[i];
                assert!((a.norm() - s[i]).abs() < 1e-12);
                assert!((&jjt * a - a * s[i] * s[i]).amax() < 1e-10);
                let f = DMatrix::from_iterator(m, 1, ws.force_axis(i));
                assert!((f.norm() * s[i] - 1.0).abs() < 1e-10, "force axis length 1/σ");
                for k in 0..i {
                    assert!((a.transpose() * &axes[k])[(0, 0)].abs() < 1e-10);
                }
            }
        }
    }
    // c(m): unit-ball volumes 2, π, 4π/3, π²/2, 8π²/15, π³/6.
    let pi = std::f64::consts::PI;
    for (m, v) in
        [(1, 2.0), (2, pi), (3, 4.0 * pi / 3.0), (4, pi * pi / 2.0), (5, 8.0 * pi * pi / 15.0), (6, pi.powi(3) / 6.0)]
    {
        assert!((ellipsoid_volume_constant(m) - v).abs() < 1e-12, "c({m})");
    }
}

#[test]
fn joint_limit_distance_is_eq_2_61_and_its_gradient_eq_2_62() {
    let model = embedded("vp6242").unwrap();
    let mut rng = Rng::new(41);
    let n = model.nq() as f64;
    for _ in 0..50 {
        let q = rng.config(&model);
        let w = joint_limit_distance(&model, &q);
        let by_hand: f64 = model
            .joints
            .iter()
            .zip(&q)
            .map(|(j, &qi)| ((qi - (j.lower + j.upper) / 2.0) / (j.upper - j.lower)).powi(2))
            .sum::<f64>()
            * (-1.0 / (2.0 * n));
        assert!((w - by_hand).abs() < 1e-15);
        let mut g = vec![0.0; 6];
        joint_limit_distance_gradient(&model, &q, &mut g);
        for k in 0..6 {
            let (mut qp, mut qm) = (q.clone(), q.clone());
            qp[k] += 1e-6;
            qm[k] -= 1e-6;
            let fd = (joint_limit_distance(&model, &qp) - joint_limit_distance(&model, &qm)) / 2e-6;
            assert!((g[k] - fd).abs() < 1e-9);
        }
    }
    let mid: Vec<f64> = model.joints.iter().map(|j| (j.lower + j.upper) / 2.0).collect();
    assert_eq!(joint_limit_distance(&model, &mid), 0.0);
}

#[test]
fn linear_velocity_ellipsoid_axes_are_sigma_u_of_the_position_rows() {
    use manipulator_core::manipulability::linear_velocity_ellipsoid;
    let model = manipulator_core::robots::embedded("vp6242").unwrap();
    let mut rng = common::Rng::new(21);
    let mut kin = KinematicsData::new(&model);
    let mut ws = ManipulabilityWorkspace::new(&model, TaskSpace::of_kind(TaskKind::Position));
    for _ in 0..50 {
        let q: Vec<f64> = model.joints.iter().map(|j| rng.range(j.lower, j.upper)).collect();
        fk_and_jacobian(&model, &mut kin, &q);
        ws.load_task_jacobian(&kin);
        ws.measures();
        let (s, u) = linear_velocity_ellipsoid(&kin);
        assert!(
            (u.determinant() - 1.0).abs() < 1e-9 && (u.transpose() * u - nalgebra::Matrix3::identity()).norm() < 1e-9
        );
        for i in 0..3 {
            let a: Vec<f64> = ws.velocity_axis(i).collect();
            let b = u.column(i) * s[i];
            // Same axis up to its sign (an ellipsoid axis has no direction).
            let d = (0..3)
                .map(|r| (a[r] - b[r]).abs())
                .fold(0.0, f64::max)
                .min((0..3).map(|r| (a[r] + b[r]).abs()).fold(0.0, f64::max));
            assert!(d < 1e-9, "axis {i}: {a:?} vs {b:?}");
        }
    }
}

#[test]
fn projected_ellipse_of_a_planar_arm_is_its_velocity_ellipse() {
    use manipulator_core::manipulability::projected_velocity_ellipse;
    let model = manipulator_core::robots::embedded("planar3r").unwrap();
    let mut kin = KinematicsData::new(&model);
    let mut ws = ManipulabilityWorkspace::new(&model, TaskSpace::of_kind(TaskKind::PlanarPosition));
    let mut rng = common::Rng::new(5);
    for _ in 0..30 {
        let q: Vec<f64> = (0..3).map(|_| rng.range(-3.0, 3.0)).collect();
        fk_and_jacobian(&model, &mut kin, &q);
        ws.load_task_jacobian(&kin);
        let m = ws.measures();
        let (s, d) = projected_velocity_ellipse(&kin, [0, 1]);
        // σ1·σ2 is Yoshikawa's w of the (x, y) rows, and each axis is σi·Ui of the SVD.
        assert!((s[0] * s[1] - m.w).abs() < 1e-9 * m.w.max(1.0), "{} vs {}", s[0] * s[1], m.w);
        for i in 0..2 {
            let a: Vec<f64> = ws.velocity_axis(i).collect();
            let b = [d[i][0] * s[i], d[i][1] * s[i]];
            let e = ((a[0] - b[0]).abs().max((a[1] - b[1]).abs())).min((a[0] + b[0]).abs().max((a[1] + b[1]).abs()));
            assert!(e < 1e-9, "axis {i}: {a:?} vs {b:?}");
        }
    }
}

#[test]
fn the_planar_force_ellipse_holds_exactly_the_forces_unit_efforts_balance() {
    // Along each in-plane direction u the largest force r·u with ‖J_vᵀ r u‖ ≤ 1 is
    // r = 1/‖J_vᵀ u‖; the ellipse's radius along u must be that, on every arm and plane.
    let mut rng = Rng::new(21);
    for (name, model) in robots() {
        let mut kin = KinematicsData::new(&model);
        let planes: &[[usize; 2]] = if name == "planar3r" { &[[0, 1]] } else { &[[0, 1], [0, 2], [1, 2]] };
        for _ in 0..50 {
            let q: Vec<f64> = model.joints.iter().map(|j| rng.range(j.lower.max(-3.0), j.upper.min(3.0))).collect();
            fk_and_jacobian(&model, &mut kin, &q);
            for &plane in planes {
                let Some((a, d)) = planar_force_ellipse(&kin, plane) else { continue };
                assert!(a[0] >= a[1]);
                for k in 0..36 {
                    let th = k as f64 * std::f64::consts::PI / 36.0;
                    let u = [th.cos(), th.sin()];
                    let jt_u: f64 = (0..model.nq())
                        .map(|c| (u[0] * kin.jacobian[(plane[0], c)] + u[1] * kin.jacobian[(plane[1], c)]).powi(2))
                        .sum::<f64>()
                        .sqrt();
                    let inv_r2: f64 = (0..2).map(|i| (u[0] * d[i][0] + u[1] * d[i][1]).powi(2) / (a[i] * a[i])).sum();
                    let (r, want) = (1.0 / inv_r2.sqrt(), 1.0 / jt_u);
                    assert!((r - want).abs() <= 1e-9 * want, "{name} {plane:?} q {q:?}: radius {r} against {want}");
                }
            }
        }
    }
    // Every joint and the tip on one line: a force along it needs no effort.
    let planar = embedded("planar3r").unwrap();
    let mut kin = KinematicsData::new(&planar);
    fk_and_jacobian(&planar, &mut kin, &[0.0, std::f64::consts::PI, 0.0]);
    assert!(planar_force_ellipse(&kin, [0, 1]).is_none(), "folded onto one line: an infinite force axis");
}
