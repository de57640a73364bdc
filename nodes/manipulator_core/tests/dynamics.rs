//! Rigid-body dynamics: RNEA against CRBA, forward against inverse dynamics, M symmetric
//! positive definite, energy conservation of the free Panda, and Pinocchio on the same URDF.

mod common;
use common::{robots, Rng};

use manipulator_core::dynamics::*;
use manipulator_core::robots::embedded;
use nalgebra::{DMatrix, DVector};

#[test]
fn rnea_equals_mass_matrix_times_acceleration_plus_bias() {
    let mut rng = Rng::new(61);
    for (name, model) in robots() {
        let n = model.nq();
        let mut d = DynamicsData::new(&model);
        for _ in 0..50 {
            let q = rng.config(&model);
            let qd: Vec<f64> = (0..n).map(|_| rng.range(-2.0, 2.0)).collect();
            let qdd: Vec<f64> = (0..n).map(|_| rng.range(-5.0, 5.0)).collect();
            rnea(&model, &mut d, &q, &qd, &qdd);
            let tau = d.tau.clone();
            rnea(&model, &mut d, &q, &qd, &vec![0.0; n]);
            let h = d.tau.clone();
            crba(&model, &mut d, &q);
            let m = d.mass_matrix.clone();
            let pred = &m * DVector::from_column_slice(&qdd) + &h;
            assert!((&tau - &pred).amax() < 1e-10 * (1.0 + tau.amax()), "{name}: RNEA {tau} vs M q̈ + h {pred}");
            assert!((&m - m.transpose()).amax() < 1e-14, "{name}: M not symmetric");
            let eig = m.clone().symmetric_eigen().eigenvalues;
            assert!(eig.min() > 0.0, "{name}: M not positive definite: {eig}");
            // C q̇ + g split: gravity alone, then the velocity part.
            gravity_torque(&model, &mut d, &q);
            let g = d.tau.clone();
            let mut c = vec![0.0; n];
            coriolis_torque(&model, &mut d, &q, &qd, &mut c);
            assert!((&h - &g - DVector::from_column_slice(&c)).amax() < 1e-10 * (1.0 + h.amax()));
            // C q̇ is quadratic in q̇.
            let qd2: Vec<f64> = qd.iter().map(|v| 2.0 * v).collect();
            let mut c2 = vec![0.0; n];
            coriolis_torque(&model, &mut d, &q, &qd2, &mut c2);
            for i in 0..n {
                assert!((c2[i] - 4.0 * c[i]).abs() < 1e-9 * (1.0 + c[i].abs()));
            }
        }
    }
}

#[test]
fn forward_dynamics_inverts_inverse_dynamics() {
    let mut rng = Rng::new(62);
    for (name, model) in robots() {
        let n = model.nq();
        let mut d = DynamicsData::new(&model);
        let friction = Friction { viscous: vec![0.3; n], coulomb: vec![0.2; n] };
        for _ in 0..50 {
            let q = rng.config(&model);
            let qd: Vec<f64> = (0..n).map(|_| rng.range(-2.0, 2.0)).collect();
            let qdd: Vec<f64> = (0..n).map(|_| rng.range(-5.0, 5.0)).collect();
            rnea(&model, &mut d, &q, &qd, &qdd);
            let tau: Vec<f64> = (0..n).map(|i| d.tau[i] + friction.torque(i, qd[i])).collect();
            assert!(forward_dynamics(&model, &mut d, &q, &qd, &tau, &friction, &vec![0.0; n]));
            for i in 0..n {
                assert!((d.qdd[i] - qdd[i]).abs() < 1e-9, "{name}: q̈[{i}] {} vs {}", d.qdd[i], qdd[i]);
            }
        }
    }
}

#[test]
fn free_panda_conserves_energy_for_two_seconds() {
    let model = embedded("panda").unwrap();
    let n = model.nq();
    let mut d = DynamicsData::new(&model);
    let none = Friction::none(n);
    let zeros = vec![0.0; n];
    let mut q = vec![0.3, -0.4, 0.2, -2.0, 0.5, 1.6, 0.4];
    let mut qd = vec![0.5, -0.3, 0.8, 0.2, -0.6, 0.4, 1.0];
    let energy_at = |d: &mut DynamicsData, q: &[f64], qd: &[f64]| {
        crba(&model, d, q);
        let (k, p) = energy(&model, d, qd);
        k + p
    };
    let e0 = energy_at(&mut d, &q, &qd);
    // Classical RK4 at 0.1 ms.
    let dt = 1e-4;
    let deriv = |d: &mut DynamicsData, q: &[f64], qd: &[f64]| {
        assert!(forward_dynamics(&model, d, q, qd, &zeros, &none, &zeros));
        d.qdd.as_slice().to_vec()
    };
    let mut worst: f64 = 0.0;
    for step in 0..20_000 {
        let k1v = qd.clone();
        let k1a = deriv(&mut d, &q, &qd);
        let q2: Vec<f64> = (0..n).map(|i| q[i] + 0.5 * dt * k1v[i]).collect();
        let v2: Vec<f64> = (0..n).map(|i| qd[i] + 0.5 * dt * k1a[i]).collect();
        let k2a = deriv(&mut d, &q2, &v2);
        let q3: Vec<f64> = (0..n).map(|i| q[i] + 0.5 * dt * v2[i]).collect();
        let v3: Vec<f64> = (0..n).map(|i| qd[i] + 0.5 * dt * k2a[i]).collect();
        let k3a = deriv(&mut d, &q3, &v3);
        let q4: Vec<f64> = (0..n).map(|i| q[i] + dt * v3[i]).collect();
        let v4: Vec<f64> = (0..n).map(|i| qd[i] + dt * k3a[i]).collect();
        let k4a = deriv(&mut d, &q4, &v4);
        for i in 0..n {
            q[i] += dt / 6.0 * (k1v[i] + 2.0 * v2[i] + 2.0 * v3[i] + v4[i]);
            qd[i] += dt / 6.0 * (k1a[i] + 2.0 * k2a[i] + 2.0 * k3a[i] + k4a[i]);
        }
        if step % 1000 == 999 {
            let e = energy_at(&mut d, &q, &qd);
            worst = worst.max(((e - e0) / e0).abs());
        }
    }
    println!("free Panda, 2 s RK4 at 0.1 ms: worst relative energy drift {worst:e} (E0 = {e0:.6} J)");
    assert!(worst < 1e-6, "energy drift {worst}");
}

#[test]
fn agrees_with_pinocchio_on_the_panda() {
    // Pinocchio's Python binding (PyPI `pin`, installed by tests/run.sh) on the same URDF.
    let model = embedded("panda").unwrap();
    let n = model.nq();
    let mut d = DynamicsData::new(&model);
    let mut rng = Rng::new(63);
    let mut cases = String::from("[");
    let mut ours = Vec::new();
    for k in 0..20 {
        let q = rng.config(&model);
        let qd: Vec<f64> = (0..n).map(|_| rng.range(-2.0, 2.0)).collect();
        let qdd: Vec<f64> = (0..n).map(|_| rng.range(-5.0, 5.0)).collect();
        let torque: Vec<f64> = (0..n).map(|_| rng.range(-20.0, 20.0)).collect();
        rnea(&model, &mut d, &q, &qd, &qdd);
        let tau = d.tau.clone();
        crba(&model, &mut d, &q);
        let m = d.mass_matrix.clone();
        assert!(forward_dynamics(&model, &mut d, &q, &qd, &torque, &Friction::none(n), &vec![0.0; n]));
        ours.push((tau, m, d.qdd.clone()));
        cases +=
            &format!("{}{{\"q\":{q:?},\"v\":{qd:?},\"a\":{qdd:?},\"t\":{torque:?}}}", if k > 0 { "," } else { "" });
    }
    cases += "]";
    let urdf = format!("{}/../../robots/panda.urdf", env!("CARGO_MANIFEST_DIR"));
    let script = r#"
import json, sys
import numpy as np, pinocchio as pin
m = pin.buildModelFromUrdf(sys.argv[1]); d = m.createData()
out = []
for c in json.loads(sys.stdin.read()):
    q, v, a, t = (np.array(c[k]) for k in ("q", "v", "a", "t"))
    tau = pin.rnea(m, d, q, v, a).tolist()
    M = pin.crba(m, d, q); M = np.triu(M) + np.triu(M, 1).T
    # The articulated-body algorithm: forward dynamics by another method than ours (RNEA for
    # the bias, CRBA and a Cholesky solve).
    qdd = pin.aba(m, d, q, v, t).tolist()
    out.append({"tau": tau, "M": M.tolist(), "qdd": qdd})
print(json.dumps(out))
"#;
    let mut child = std::process::Command::new(common::python())
        .args(["-c", script, &urdf])
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("python3");
    use std::io::Write;
    child.stdin.take().unwrap().write_all(cases.as_bytes()).unwrap();
    let out = child.wait_with_output().unwrap();
    assert!(
        out.status.success(),
        "pinocchio script failed (tests/requirements.txt pins `pin`): {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    // Minimal JSON number extraction: the script prints only numbers inside its structure.
    let nums: Vec<f64> = text
        .split(|c: char| !(c.is_ascii_digit() || c == '.' || c == '-' || c == 'e' || c == 'E' || c == '+'))
        .filter(|s| !s.is_empty())
        .map(|s| s.parse().unwrap())
        .collect();
    let per = 2 * n + n * n;
    assert_eq!(nums.len(), 20 * per);
    let (mut worst_tau, mut worst_m, mut worst_qdd): (f64, f64, f64) = (0.0, 0.0, 0.0);
    for (k, (tau, m, qdd)) in ours.iter().enumerate() {
        let base = k * per;
        for i in 0..n {
            worst_tau = worst_tau.max((tau[i] - nums[base + i]).abs());
            worst_qdd = worst_qdd.max((qdd[i] - nums[base + n + n * n + i]).abs());
        }
        let pm = DMatrix::from_row_slice(n, n, &nums[base + n..base + n + n * n]);
        worst_m = worst_m.max((m - pm).amax());
    }
    println!(
        "Pinocchio vs ours on the Panda, 20 random states: |Δτ| ≤ {worst_tau:e} N·m, |ΔM| ≤ {worst_m:e}, forward dynamics against ABA |Δq̈| ≤ {worst_qdd:e} rad/s²"
    );
    // Measured 1.8e-14 N·m (τ), 2.7e-15 (M) and 3.6e-11 rad/s² (q̈, through M⁻¹); bounds 1e-13,
    // 1e-14 and 1e-10.
    assert!(worst_tau < 1e-13 && worst_m < 1e-14, "τ differs by {worst_tau}, M by {worst_m}");
    assert!(worst_qdd < 1e-10, "forward dynamics differs from Pinocchio's ABA by {worst_qdd}");
}
