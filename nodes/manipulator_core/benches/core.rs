//! Criterion benchmarks of the hot path, ids `<group>/<robot>`: fk, jacobian, manipulability
//! (w and its analytic gradient), controller_step (FK + Jacobian + Hessian + ∂w/∂q + regularised
//! null-space solve, one 1 kHz cycle), force/impedance_step and force/hybrid_step (seed §5.4's force laws on
//! the Cartesian dynamic model, one cycle). `chain30` is a synthetic 30-joint spatial chain to show
//! how each grows with the number of joints.

use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;

use manipulator_core::dynamics::{crba, forward_dynamics, rnea, DynamicsData, Friction};
use manipulator_core::force::{
    impedance_torque, operational_space, ForceData, ForceInput, HybridForcePosition, HybridGains, ImpedanceGains,
    ImpedanceLaw, Selection,
};
use manipulator_core::kinematics::*;
use manipulator_core::manipulability::{manipulability_gradient, ManipulabilityWorkspace};
use manipulator_core::motor::{DcMotorArm, MotorParams};
use manipulator_core::redundancy::*;
use manipulator_core::robots::embedded;
use manipulator_core::task::{TaskKind, TaskSpace};
use manipulator_core::RobotModel;

/// 30 revolute joints with alternating z/y/x axes and 0.1 m offsets.
fn chain30() -> RobotModel {
    let mut s = String::from(r#"<robot name="chain30"><link name="l0"/>"#);
    for i in 1..=30 {
        let axis = ["0 0 1", "0 1 0", "1 0 0"][i % 3];
        s += &format!(
            r#"<link name="l{i}"/><joint name="j{i}" type="revolute"><parent link="l{p}"/><child link="l{i}"/><origin xyz="0.05 0 0.1" rpy="0.1 0 0"/><axis xyz="{axis}"/><limit lower="-3" upper="3" velocity="2" effort="10"/></joint>"#,
            p = i - 1
        );
    }
    s += "</robot>";
    RobotModel::from_urdf_str(&s, "l0", "l30").unwrap()
}

fn robots() -> Vec<(&'static str, RobotModel, TaskSpace)> {
    vec![
        ("planar3r", embedded("planar3r").unwrap(), TaskSpace::of_kind(TaskKind::PlanarPosition)),
        ("vp6242", embedded("vp6242").unwrap(), TaskSpace::full()),
        ("panda", embedded("panda").unwrap(), TaskSpace::full()),
        ("chain30", chain30(), TaskSpace::full()),
    ]
}

fn config(model: &RobotModel) -> Vec<f64> {
    model
        .joints
        .iter()
        .enumerate()
        .map(|(i, j)| {
            let mid = if j.lower.is_finite() { 0.5 * (j.lower + j.upper) } else { 0.0 };
            mid + 0.1 * ((i as f64) * 1.7).sin()
        })
        .collect()
}

fn benches(c: &mut Criterion) {
    let robots = robots();
    let mut g = c.benchmark_group("fk");
    for (name, model, _) in &robots {
        let (q, mut d) = (config(model), KinematicsData::new(model));
        g.bench_function(*name, |b| b.iter(|| forward_kinematics(model, &mut d, black_box(&q))));
    }
    g.finish();
    let mut g = c.benchmark_group("jacobian");
    for (name, model, _) in &robots {
        let (q, mut d) = (config(model), KinematicsData::new(model));
        g.bench_function(*name, |b| b.iter(|| fk_and_jacobian(model, &mut d, black_box(&q))));
    }
    g.finish();
    let mut g = c.benchmark_group("manipulability");
    for (name, model, task) in &robots {
        let (q, mut d) = (config(model), KinematicsData::new(model));
        let mut ws = ManipulabilityWorkspace::new(model, *task);
        g.bench_function(*name, |b| {
            b.iter(|| {
                fk_and_jacobian(model, &mut d, black_box(&q));
                compute_hessian(model, &mut d);
                ws.load_task_jacobian(&d);
                black_box(manipulability_gradient(model, &d, &mut ws))
            })
        });
    }
    g.finish();
    let mut g = c.benchmark_group("controller_step");
    for (name, model, task) in &robots {
        let (q, mut d) = (config(model), KinematicsData::new(model));
        let mut cfg = ResolverConfig::new(*task);
        cfg.pose_gain = 10.0;
        cfg.regularisation = Regularisation { delta0: 0.01, w0: 0.01 };
        cfg.criterion = CriterionGains { manipulability: 1.0, joint_limits: 0.0 };
        let mut res = RedundancyResolver::new(model, cfg).unwrap();
        forward_kinematics(model, &mut d, &q);
        let r = CartesianReference { pose: d.tip, twist: [0.01, 0.02, -0.01, 0.0, 0.05, 0.0].into() };
        g.bench_function(*name, |b| b.iter(|| black_box(res.step(model, black_box(&q), &r, 1e-3))));
    }
    g.finish();
    // The same cycle when the bounds act every time: a twist ten times beyond the joints' speed
    // and a posture task in the null space, so the saturation in the null space and the task
    // scaling run on every call (the planar arm and the Panda on the pose: the one-degree
    // programme; the Panda on its position: the joint-by-joint search).
    let mut g = c.benchmark_group("controller_step_bounded");
    let mut bounded = robots.iter().map(|(n, m, t)| (n.to_string(), m.clone(), *t)).collect::<Vec<_>>();
    bounded.push(("panda_position".into(), embedded("panda").unwrap(), TaskSpace::of_kind(TaskKind::Position)));
    for (name, model, task) in &bounded {
        let n = model.nq();
        let (q, mut d) = (config(model), KinematicsData::new(model));
        let mut cfg = ResolverConfig::new(*task);
        cfg.pose_gain = 10.0;
        cfg.max_acceleration = vec![50.0; n];
        cfg.secondary = vec![SecondaryTask::JointPosition { gain: vec![50.0; n] }];
        let mut res = RedundancyResolver::new(model, cfg).unwrap();
        res.set_secondary_target(0, &vec![0.0; n], &vec![0.0; n]).unwrap();
        forward_kinematics(model, &mut d, &q);
        let r = CartesianReference { pose: d.tip, twist: [20.0, -10.0, 15.0, 8.0, -6.0, 9.0].into() };
        let rep = res.step(model, &q, &r, 1e-3);
        assert!(rep.task_scale < 1.0, "{name}: the bounds must act");
        g.bench_function(name.as_str(), |b| {
            b.iter(|| {
                // From rest each time, so every call meets the same box.
                res.reset_motion();
                black_box(res.step(model, black_box(&q), &r, 1e-3))
            })
        });
    }
    g.finish();
    for algo in ["rnea", "crba", "forward"] {
        let mut g = c.benchmark_group(format!("dynamics/{algo}"));
        for (name, model, _) in &robots {
            let n = model.nq();
            let q = config(model);
            let qd: Vec<f64> = (0..n).map(|i| 0.3 * (i as f64).cos()).collect();
            let qdd: Vec<f64> = (0..n).map(|i| 0.5 * (i as f64).sin()).collect();
            let mut d = DynamicsData::new(model);
            let fr = Friction::none(n);
            let zeros = vec![0.0; n];
            match algo {
                "rnea" => g.bench_function(*name, |b| b.iter(|| rnea(model, &mut d, black_box(&q), &qd, &qdd))),
                "crba" => g.bench_function(*name, |b| b.iter(|| crba(model, &mut d, black_box(&q)))),
                _ => g.bench_function(*name, |b| {
                    b.iter(|| forward_dynamics(model, &mut d, black_box(&q), &qd, &zeros, &fr, &zeros))
                }),
            };
        }
        g.finish();
    }
    // Seed §5.4: the full impedance law (Cartesian dynamic model: RNEA, CRBA, J, J̇, M_X, J̄ᵀ)
    // and the hybrid force/position law, one 1 kHz cycle each.
    let mut g = c.benchmark_group("force");
    for (name, model, task) in robots.iter().take(3) {
        let (n, m) = (model.nq(), task.dim());
        let (q, qd) = (config(model), vec![0.2; model.nq()]);
        let (mut dd, mut fd) = (DynamicsData::new(model), ForceData::new(model, task));
        let gains = ImpedanceGains::diagonal(&vec![2.0; m], &vec![40.0; m], &vec![500.0; m], &vec![1.0; m]).unwrap();
        let (e, tau0) = (vec![0.01; m], vec![0.1; n]);
        let input = ForceInput {
            q: &q,
            qd: &qd,
            error: &e,
            error_rate: &e,
            reference_acceleration: &e,
            wrench: &e,
            null_torque: (n > m).then_some(tau0.as_slice()),
        };
        g.bench_function(format!("operational_space/{name}"), |b| {
            b.iter(|| operational_space(model, &mut dd, &mut fd, task, black_box(&q), &qd, 0.0))
        });
        g.bench_function(format!("impedance_step/{name}"), |b| {
            b.iter(|| impedance_torque(model, &mut dd, &mut fd, task, &gains, ImpedanceLaw::Full, black_box(&input)))
        });
    }
    for (name, model, _) in robots.iter().skip(1).take(2) {
        let task = TaskSpace::full();
        let (q, qd) = (config(model), vec![0.2; model.nq()]);
        let (mut dd, mut fd) = (DynamicsData::new(model), ForceData::new(model, &task));
        let sel = Selection::new([true, true, false, true, true, true], nalgebra::Matrix3::identity()).unwrap();
        let hg = HybridGains::uniform(400.0, 40.0, 1.0, 5.0, 30.0, 1.5);
        let mut law = HybridForcePosition::new(sel, hg).unwrap();
        let six = [0.01; 6];
        let input = ForceInput {
            q: &q,
            qd: &qd,
            error: &six,
            error_rate: &six,
            reference_acceleration: &six,
            wrench: &six,
            null_torque: None,
        };
        g.bench_function(format!("hybrid_step/{name}"), |b| {
            b.iter(|| law.step(model, &mut dd, &mut fd, black_box(&input), &six, &six, 1e-3))
        });
    }
    g.finish();
    // One 10 kHz step of the DC-motor plant coupled to the arm's dynamics.
    let mut g = c.benchmark_group("plant_step");
    for (name, model, _) in robots.iter().take(3) {
        let n = model.nq();
        let motor = MotorParams {
            ra: 1.2,
            la: 0.6e-3,
            kt: 0.07,
            ke: 0.07,
            im: 6e-5,
            kam: 1e-5,
            gear: 0.01,
            kal: 0.2,
            v_max: 48.0,
            i_max: f64::INFINITY,
            k_dur: 0.0,
        };
        let mut arm = DcMotorArm::new(model, vec![motor; n], Friction::none(n), &config(model)).unwrap();
        let va: Vec<f64> = (0..n).map(|i| 0.5 * (i as f64).sin()).collect();
        g.bench_function(*name, |b| b.iter(|| arm.step(model, black_box(&va), 1e-4)));
    }
    g.finish();
}

criterion_group! {
    name = core;
    config = Criterion::default().sample_size(50).measurement_time(std::time::Duration::from_secs(2)).warm_up_time(std::time::Duration::from_millis(500));
    targets = benches
}
criterion_main!(core);
