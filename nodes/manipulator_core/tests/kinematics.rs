//! Jacobian, its derivative and the Hessian against finite differences; closed forms of the
//! seeds; the VP6242 URDF against the DH table of the thesis author's code.

mod common;
use common::{robots, Rng};

use manipulator_core::kinematics::*;
use manipulator_core::robots::embedded;
use manipulator_core::{Frame, RobotModel};
use nalgebra::{Matrix3, Matrix4, Vector3};

fn fk(model: &RobotModel, q: &[f64]) -> Frame {
    let mut d = KinematicsData::new(model);
    forward_kinematics(model, &mut d, q);
    d.tip
}

fn jac(model: &RobotModel, q: &[f64]) -> nalgebra::Matrix6xX<f64> {
    let mut d = KinematicsData::new(model);
    fk_and_jacobian(model, &mut d, q);
    d.jacobian.clone()
}

#[test]
fn jacobian_matches_central_differences_of_fk() {
    let h = 1e-6;
    let mut rng = Rng::new(7);
    for (name, model) in robots() {
        for _ in 0..50 {
            let q = rng.config(&model);
            let j = jac(&model, &q);
            let f0 = fk(&model, &q);
            for k in 0..model.nq() {
                let (mut qp, mut qm) = (q.clone(), q.clone());
                qp[k] += h;
                qm[k] -= h;
                let (fp, fm) = (fk(&model, &qp), fk(&model, &qm));
                let dp = (fp.pos - fm.pos) / (2.0 * h);
                // Angular velocity from dR/dq Rᵀ = [w]x.
                let dr = (fp.rot - fm.rot) / (2.0 * h) * f0.rot.transpose();
                let w = Vector3::new(dr[(2, 1)] - dr[(1, 2)], dr[(0, 2)] - dr[(2, 0)], dr[(1, 0)] - dr[(0, 1)]) * 0.5;
                for r in 0..3 {
                    assert!(
                        (j[(r, k)] - dp[r]).abs() < 1e-7,
                        "{name}: linear J[{r},{k}] {} vs fd {}",
                        j[(r, k)],
                        dp[r]
                    );
                    assert!(
                        (j[(r + 3, k)] - w[r]).abs() < 1e-7,
                        "{name}: angular J[{},{k}] {} vs fd {}",
                        r + 3,
                        j[(r + 3, k)],
                        w[r]
                    );
                }
            }
        }
    }
}

#[test]
fn hessian_and_jacobian_derivative_match_finite_differences() {
    let h = 1e-6;
    let mut rng = Rng::new(11);
    for (name, model) in robots() {
        let n = model.nq();
        let mut d = KinematicsData::new(&model);
        for _ in 0..30 {
            let q = rng.config(&model);
            let qd: Vec<f64> = (0..n).map(|_| rng.range(-1.0, 1.0)).collect();
            fk_and_jacobian(&model, &mut d, &q);
            compute_hessian(&model, &mut d);
            jacobian_derivative(&model, &mut d, &qd);
            for k in 0..n {
                let (mut qp, mut qm) = (q.clone(), q.clone());
                qp[k] += h;
                qm[k] -= h;
                let fd = (jac(&model, &qp) - jac(&model, &qm)) / (2.0 * h);
                for i in 0..n {
                    for r in 0..6 {
                        let a = d.hessian[(r, k * n + i)];
                        assert!((a - fd[(r, i)]).abs() < 1e-6, "{name}: H[{r}, dJ{i}/dq{k}] {a} vs fd {}", fd[(r, i)]);
                    }
                }
            }
            // J̇ = d/dt J(q + t q̇) at t = 0.
            let qp: Vec<f64> = q.iter().zip(&qd).map(|(a, b)| a + h * b).collect();
            let qm: Vec<f64> = q.iter().zip(&qd).map(|(a, b)| a - h * b).collect();
            let fd = (jac(&model, &qp) - jac(&model, &qm)) / (2.0 * h);
            assert!((&d.jacobian_dot - fd).amax() < 1e-6, "{name}: J̇ mismatch");
        }
    }
}

#[test]
fn planar_3r_jacobian_is_the_closed_form_of_the_seeds() {
    let model = embedded("planar3r").unwrap();
    let (a1, a2, a3) = (1.0, 1.0, 0.3);
    let mut rng = Rng::new(3);
    for _ in 0..100 {
        let q: Vec<f64> = (0..3).map(|_| rng.range(-3.1, 3.1)).collect();
        let j = jac(&model, &q);
        let (s1, s12, s123) = (q[0].sin(), (q[0] + q[1]).sin(), (q[0] + q[1] + q[2]).sin());
        let (c1, c12, c123) = (q[0].cos(), (q[0] + q[1]).cos(), (q[0] + q[1] + q[2]).cos());
        // Seed 001 eq. 2.50: rows vx, vy, wz.
        let closed = [
            [-a1 * s1 - a2 * s12 - a3 * s123, -a2 * s12 - a3 * s123, -a3 * s123],
            [a1 * c1 + a2 * c12 + a3 * c123, a2 * c12 + a3 * c123, a3 * c123],
            [1.0, 1.0, 1.0],
        ];
        for (r, row) in [0usize, 1, 5].iter().zip(closed) {
            for c in 0..3 {
                assert!(
                    (j[(*r, c)] - row[c]).abs() < 1e-12,
                    "J[{r},{c}] = {} but eq. 2.50 gives {}",
                    j[(*r, c)],
                    row[c]
                );
            }
        }
        for r in [2usize, 3, 4] {
            assert!(j.row(r).amax() < 1e-12, "row {r} of a planar arm's Jacobian must vanish");
        }
        // Tip position: seed 000's x = L1 c1 + L2 c12 + L3 c123, y likewise.
        let tip = fk(&model, &q);
        assert!((tip.pos.x - (a1 * c1 + a2 * c12 + a3 * c123)).abs() < 1e-12);
        assert!((tip.pos.y - (a1 * s1 + a2 * s12 + a3 * s123)).abs() < 1e-12);
    }
}

fn dh(d: f64, a: f64, alpha: f64, theta: f64) -> Matrix4<f64> {
    let (st, ct, sa, ca) = (theta.sin(), theta.cos(), alpha.sin(), alpha.cos());
    Matrix4::new(ct, -st * ca, st * sa, a * ct, st, ct * ca, -ct * sa, a * st, 0.0, sa, ca, d, 0.0, 0.0, 0.0, 1.0)
}

#[test]
fn vp6242_urdf_agrees_with_the_dh_table() {
    let model = embedded("vp6242").unwrap();
    // Standard DH of the thesis author's snakesim, with d1 = 0.125 + 0.155 (shared/robot-data.md).
    let table = [
        (0.125 + 0.155, 0.0, std::f64::consts::FRAC_PI_2, 0.0),
        (0.0, 0.210, 0.0, std::f64::consts::FRAC_PI_2),
        (0.0, -0.075, -std::f64::consts::FRAC_PI_2, -std::f64::consts::PI),
        (0.210, 0.0, std::f64::consts::FRAC_PI_2, 0.0),
        (0.0, 0.0, -std::f64::consts::FRAC_PI_2, 0.0),
        (0.070, 0.0, 0.0, 0.0),
    ];
    let mut rng = Rng::new(5);
    let zero = fk(&model, &[0.0; 6]);
    assert!((zero.pos - Vector3::new(-0.075, 0.0, 0.77)).norm() < 1e-12, "zero pose flange at {:?}", zero.pos);
    let mut worst: f64 = 0.0;
    for _ in 0..500 {
        let qd: Vec<f64> = (0..6).map(|_| rng.range(-3.0, 3.0)).collect();
        let mut t = Matrix4::identity();
        for (i, (d, a, alpha, off)) in table.iter().enumerate() {
            t *= dh(*d, *a, *alpha, qd[i] + off);
        }
        let qu = [qd[0], -qd[1], std::f64::consts::FRAC_PI_2 - qd[2], qd[3], -qd[4], qd[5]];
        let f = fk(&model, &qu);
        let rot: Matrix3<f64> = t.fixed_view::<3, 3>(0, 0).into();
        let pos: Vector3<f64> = t.fixed_view::<3, 1>(0, 3).into();
        worst = worst.max((f.pos - pos).norm()).max((f.rot - rot).amax());
    }
    assert!(worst < 1e-12, "URDF and DH disagree by {worst}");
}

#[test]
fn every_link_frame_is_a_rigid_transform() {
    let mut rng = Rng::new(9);
    for (name, model) in robots() {
        let mut d = KinematicsData::new(&model);
        for _ in 0..20 {
            forward_kinematics(&model, &mut d, &rng.config(&model));
            for f in d.frames.iter().chain(std::iter::once(&d.tip)) {
                assert!((f.rot.transpose() * f.rot - Matrix3::identity()).amax() < 1e-12, "{name}");
                assert!((f.rot.determinant() - 1.0).abs() < 1e-12, "{name}");
            }
        }
    }
}

#[test]
fn loader_handles_prismatic_fixed_and_continuous_joints_and_names_errors() {
    let urdf = r#"<robot name="mixed">
      <link name="world"/><link name="base"/><link name="a"/><link name="b"/><link name="tip"/>
      <joint name="mount" type="fixed"><parent link="world"/><child link="base"/><origin xyz="0 0 0.5" rpy="0 0 1.0"/></joint>
      <joint name="slide" type="prismatic"><parent link="base"/><child link="a"/><origin xyz="0.1 0 0"/><axis xyz="1 0 0"/>
        <limit lower="-0.2" upper="0.4" velocity="1" effort="100"/></joint>
      <joint name="spin" type="continuous"><parent link="a"/><child link="b"/><origin xyz="0 0.2 0" rpy="0.3 0 0"/><axis xyz="0 1 1"/></joint>
      <joint name="flange" type="fixed"><parent link="b"/><child link="tip"/><origin xyz="0 0 0.1"/></joint>
    </robot>"#;
    let model = RobotModel::from_urdf_str(urdf, "world", "tip").unwrap();
    assert_eq!(model.nq(), 2);
    assert_eq!(model.joint_names().collect::<Vec<_>>(), ["slide", "spin"]);
    assert_eq!((model.joints[0].lower, model.joints[0].upper, model.joints[0].max_velocity), (-0.2, 0.4, 1.0));
    assert!(model.joints[1].lower.is_infinite() && model.joints[1].upper.is_infinite());
    // The Jacobian of this mixed chain still matches finite differences.
    let q = [0.13, 0.7];
    let j = jac(&model, &q);
    let h = 1e-6;
    for k in 0..2 {
        let (mut qp, mut qm) = (q, q);
        qp[k] += h;
        qm[k] -= h;
        let dp = (fk(&model, &qp).pos - fk(&model, &qm).pos) / (2.0 * h);
        for r in 0..3 {
            assert!((j[(r, k)] - dp[r]).abs() < 1e-8);
        }
    }
    // Prismatic displacement moves the tip along the mounted x axis.
    let d = fk(&model, &[0.3, 0.0]).pos - fk(&model, &[0.0, 0.0]).pos;
    assert!((d - Vector3::new(1.0f64.cos(), 1.0f64.sin(), 0.0) * 0.3).norm() < 1e-12);

    let e = RobotModel::from_urdf_str(urdf, "world", "nosuch").unwrap_err();
    assert_eq!(e.to_string(), "link 'nosuch' is not in the URDF");
    let e = RobotModel::from_urdf_str(urdf, "tip", "world").unwrap_err();
    assert!(e.to_string().contains("no kinematic chain"), "{e}");
    let e = RobotModel::from_urdf_str("<robot", "a", "b").unwrap_err();
    assert!(e.to_string().starts_with("URDF does not parse"), "{e}");
    let e = RobotModel::from_urdf_file(std::path::Path::new("/nonexistent.urdf"), "a", "b").unwrap_err();
    assert!(e.to_string().contains("/nonexistent.urdf"), "{e}");
}

#[test]
fn jacobian_dot_times_velocity_is_the_tip_acceleration_bias_in_linear_time() {
    // A chain mixing revolute and prismatic joints, beside the shipped arms.
    let urdf = r#"<robot name="rprpr"><link name="l0"/><link name="l1"/><link name="l2"/><link name="l3"/><link name="l4"/><link name="l5"/>
      <joint name="j1" type="revolute"><parent link="l0"/><child link="l1"/><origin xyz="0 0 0.3"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" velocity="2" effort="10"/></joint>
      <joint name="j2" type="prismatic"><parent link="l1"/><child link="l2"/><origin xyz="0.1 0 0" rpy="0.4 0 0"/><axis xyz="1 0 0"/><limit lower="-0.5" upper="0.5" velocity="1" effort="10"/></joint>
      <joint name="j3" type="revolute"><parent link="l2"/><child link="l3"/><origin xyz="0.2 0.1 0"/><axis xyz="0 1 0"/><limit lower="-3" upper="3" velocity="2" effort="10"/></joint>
      <joint name="j4" type="prismatic"><parent link="l3"/><child link="l4"/><origin xyz="0 0 0.2" rpy="0 0.3 0.2"/><axis xyz="0 0.6 0.8"/><limit lower="-0.5" upper="0.5" velocity="1" effort="10"/></joint>
      <joint name="j5" type="revolute"><parent link="l4"/><child link="l5"/><origin xyz="0.1 0 0.1"/><axis xyz="1 0 0"/><limit lower="-3" upper="3" velocity="2" effort="10"/></joint>
    </robot>"#;
    let mut models: Vec<(&str, RobotModel)> = robots();
    models.push(("rprpr", RobotModel::from_urdf_str(urdf, "l0", "l5").unwrap()));
    let mut rng = Rng::new(29);
    let h = 1e-6;
    let mut worst: f64 = 0.0;
    for (name, model) in models {
        let n = model.nq();
        let mut d = KinematicsData::new(&model);
        for _ in 0..30 {
            let q = rng.config(&model);
            let qd: Vec<f64> = (0..n).map(|_| rng.range(-1.5, 1.5)).collect();
            fk_and_jacobian(&model, &mut d, &q);
            compute_hessian(&model, &mut d);
            jacobian_derivative(&model, &mut d, &qd);
            let fast = jacobian_dot_times_velocity(&model, &d, &qd);
            let slow = &d.jacobian_dot * nalgebra::DVector::from_column_slice(&qd);
            // And independently: d/dt (J(q + t q̇)·q̇) at t = 0 by central differences.
            let qp: Vec<f64> = q.iter().zip(&qd).map(|(a, b)| a + h * b).collect();
            let qm: Vec<f64> = q.iter().zip(&qd).map(|(a, b)| a - h * b).collect();
            let v = nalgebra::DVector::from_column_slice(&qd);
            let numeric = (jac(&model, &qp) * &v - jac(&model, &qm) * &v) / (2.0 * h);
            for r in 0..6 {
                worst = worst.max((fast[r] - slow[r]).abs());
                assert!((fast[r] - slow[r]).abs() < 1e-12, "{name} row {r}: {} vs J̇·q̇ {}", fast[r], slow[r]);
                assert!(
                    (fast[r] - numeric[r]).abs() < 1e-6,
                    "{name} row {r}: {} vs finite differences {}",
                    fast[r],
                    numeric[r]
                );
            }
        }
    }
    println!("J̇·q̇ in O(n) against the Hessian's J̇·q̇: largest difference {worst:.2e}");
}
