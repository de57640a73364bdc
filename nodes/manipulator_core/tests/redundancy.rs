//! Pseudo-inverse, null-space projection, the efficient regularised solve, task priority and
//! limit handling.

mod common;
use common::{robots, Rng};

use manipulator_core::kinematics::*;
use manipulator_core::linalg::{pseudo_inverse, JacobiSvd};
use manipulator_core::redundancy::*;
use manipulator_core::robots::embedded;
use manipulator_core::task::{TaskKind, TaskSpace};
use manipulator_core::{Frame, Twist};
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

fn random_matrix(rng: &mut Rng, r: usize, c: usize, rank: usize) -> DMatrix<f64> {
    if rank == r.min(c) {
        return DMatrix::from_fn(r, c, |_, _| rng.range(-1.0, 1.0));
    }
    let a = DMatrix::from_fn(r, rank, |_, _| rng.range(-1.0, 1.0));
    let b = DMatrix::from_fn(rank, c, |_, _| rng.range(-1.0, 1.0));
    a * b
}

#[test]
fn pseudo_inverse_satisfies_the_four_moore_penrose_conditions() {
    let mut rng = Rng::new(1);
    for (r, c, rank) in [(3, 7, 3), (6, 7, 6), (6, 7, 4), (7, 3, 3), (5, 5, 2), (2, 3, 2), (6, 30, 6), (6, 6, 6)] {
        for _ in 0..10 {
            let a = random_matrix(&mut rng, r, c, rank);
            let p = pseudo_inverse(&a);
            let tol = 1e-10 * (1.0 + a.amax());
            assert!((&a * &p * &a - &a).amax() < tol, "A A+ A = A ({r}x{c} rank {rank})");
            assert!((&p * &a * &p - &p).amax() < tol * (1.0 + p.amax()), "A+ A A+ = A+");
            let ap = &a * &p;
            let pa = &p * &a;
            assert!((ap.transpose() - &ap).amax() < tol, "(A A+)ᵀ = A A+");
            assert!((pa.transpose() - &pa).amax() < tol, "(A+ A)ᵀ = A+ A");
            // Full rank: the seed's properties vi/vii give A⁺ = Aᵀ(AAᵀ)⁻¹ or (AᵀA)⁻¹Aᵀ.
            if rank == r.min(c) {
                let closed = if r <= c {
                    a.transpose() * (&a * a.transpose()).try_inverse().unwrap()
                } else {
                    (a.transpose() * &a).try_inverse().unwrap() * a.transpose()
                };
                assert!(
                    (&p - &closed).amax() < 1e-8 * (1.0 + closed.amax()),
                    "{r}x{c}: SVD and closed form differ by {}",
                    (&p - &closed).amax()
                );
            }
        }
    }
}

#[test]
fn seed_example_pseudo_inverse_and_singular_values() {
    // Seed 000: A = [[1,1],[1,1],[0,0]] has σ = (2, 0) and A⁺ = [[1/4,1/4,0],[1/4,1/4,0]].
    let a = DMatrix::from_row_slice(3, 2, &[1.0, 1.0, 1.0, 1.0, 0.0, 0.0]);
    let mut svd = JacobiSvd::new(3, 2);
    svd.compute(&a);
    assert!((svd.s[0] - 2.0).abs() < 1e-15 && svd.s[1].abs() < 1e-15, "σ = {:?}", svd.s);
    let expect = DMatrix::from_row_slice(2, 3, &[0.25, 0.25, 0.0, 0.25, 0.25, 0.0]);
    assert!((pseudo_inverse(&a) - expect).amax() < 1e-15);
    // V1 = [1 1]/√2 up to sign, as the seed derives.
    let v1 = svd.v.column(0);
    assert!((v1[0].abs() - 0.5f64.sqrt()).abs() < 1e-15 && (v1[0] - v1[1]).abs() < 1e-15);
}

#[test]
fn null_space_projector_annihilates_the_jacobian() {
    let mut rng = Rng::new(2);
    for (name, model) in robots() {
        let mut d = KinematicsData::new(&model);
        let task = if name == "planar3r" { TaskSpace::of_kind(TaskKind::PlanarPosition) } else { TaskSpace::full() };
        for _ in 0..20 {
            fk_and_jacobian(&model, &mut d, &rng.config(&model));
            let mut j = DMatrix::zeros(task.dim(), model.nq());
            task.select_rows(&d.jacobian, &mut j);
            let p = pseudo_inverse(&j);
            let proj = DMatrix::identity(model.nq(), model.nq()) - &p * &j;
            assert!((&j * proj).amax() < 1e-10, "{name}: J (I − J⁺J) ≠ 0");
        }
    }
}

fn reference_from(model: &manipulator_core::RobotModel, q: &[f64], twist: [f64; 6]) -> CartesianReference {
    let mut d = KinematicsData::new(model);
    forward_kinematics(model, &mut d, q);
    CartesianReference { pose: d.tip, twist: twist.into() }
}

#[test]
fn efficient_solve_equals_the_svd_form_away_from_singularities() {
    let mut rng = Rng::new(4);
    for (name, model) in robots() {
        let n = model.nq();
        let task = if name == "planar3r" { TaskSpace::of_kind(TaskKind::PlanarPosition) } else { TaskSpace::full() };
        let mut cfg = ResolverConfig::new(task);
        cfg.criterion = CriterionGains { manipulability: 0.0, joint_limits: 3.0 };
        cfg.limit_velocity = false;
        cfg.limit_position = false;
        let mut res = RedundancyResolver::new(&model, cfg).unwrap();
        for _ in 0..30 {
            let q = rng.config(&model);
            let twist: [f64; 6] = std::array::from_fn(|_| rng.range(-0.2, 0.2));
            let r = reference_from(&model, &q, twist);
            let rep = res.step(&model, &q, &r, 1e-3);
            if rep.manipulability < 1e-3 {
                continue;
            }
            // dq = J⁺V + (I − J⁺J) K with the SVD pseudo-inverse.
            let j = res.manip.jt.clone();
            let p = pseudo_inverse(&j);
            let v = DVector::from_iterator(task.dim(), task.select(&twist.into()));
            let k = res.criterion.clone();
            let expect = &p * &v + (DMatrix::identity(n, n) - &p * &j) * &k;
            assert!((&res.dq - &expect).amax() < 1e-9, "{name}: efficient {} vs svd {}", res.dq, expect);
            // The primary task is met exactly: J dq = V.
            assert!((&j * &res.dq - &v).amax() < 1e-9);
        }
    }
}

#[test]
fn regularisation_bounds_joint_speed_through_an_exact_singularity() {
    // Planar 3R, full planar task (vx, vy, wz): square J, singular whenever sin q2 = 0 and the
    // tip moves along the stretched arm. Sweep q2 through exactly 0.
    let model = embedded("planar3r").unwrap();
    let task = TaskSpace::of_kind(TaskKind::Planar);
    let reg = Regularisation { delta0: 0.01, w0: 0.05 };
    let mut worst_reg: f64 = 0.0;
    let mut worst_plain: f64 = 0.0;
    for reg_on in [true, false] {
        let mut cfg = ResolverConfig::new(task);
        cfg.regularisation = if reg_on { reg } else { Regularisation::NONE };
        cfg.limit_velocity = false;
        let mut res = RedundancyResolver::new(&model, cfg).unwrap();
        for k in -50..=50 {
            let q = [0.3, k as f64 * 1e-4, 0.2];
            // A tip velocity along the arm: unreachable at the singularity.
            let twist = [0.1 * 0.3f64.cos(), 0.1 * 0.3f64.sin(), 0.0, 0.0, 0.0, 0.0];
            let r = reference_from(&model, &q, twist);
            let rep = res.step(&model, &q, &r, 1e-3);
            let speed = res.dq.norm();
            assert!(speed.is_finite());
            if reg_on {
                assert!(rep.delta > 0.0 && rep.status == ResolverStatus::NearSingularity);
                worst_reg = worst_reg.max(speed);
            } else {
                worst_plain = worst_plain.max(speed);
            }
        }
    }
    // With δ ≥ δ0 (1 − w/w0)² the solve (JJᵀ + δI) keeps ‖dq‖ ≤ ‖V‖ ‖J‖ / δ-ish: small.
    assert!(worst_reg < 5.0, "regularised ‖dq‖ reached {worst_reg}");
    assert!(worst_plain > 50.0 * worst_reg, "unregularised ‖dq‖ {worst_plain} should blow up next to {worst_reg}");
}

#[test]
fn regularisation_function_is_the_seeds() {
    let r = Regularisation { delta0: 0.2, w0: 0.1 };
    assert_eq!(r.delta(0.0), 0.2);
    assert!((r.delta(0.05) - 0.2 * 0.25).abs() < 1e-15);
    assert_eq!(r.delta(0.1), 0.0);
    assert_eq!(r.delta(3.0), 0.0);
}

#[test]
fn task_priority_meets_the_primary_task_and_the_secondary_as_far_as_it_can() {
    // Panda, primary: tip position (3 rows); secondary: x and y of the elbow (joint 4 origin; the
    // elbow lives on a sphere about the shoulder, so only 2 of its 3 coordinates are free);
    // third: a joint configuration, which gets the 7 − 3 − 2 = 2 DOF left.
    let model = embedded("panda").unwrap();
    let n = model.nq();
    let mut cfg = ResolverConfig::new(TaskSpace::of_kind(TaskKind::Position));
    cfg.secondary.push(SecondaryTask::PointPosition {
        joint: 3,
        point: Vector3::zeros(),
        axes: [true, true, false],
        gain: 0.0,
    });
    cfg.secondary.push(SecondaryTask::JointPosition { gain: vec![1.0; n] });
    cfg.limit_velocity = false;
    cfg.limit_position = false;
    let mut res = RedundancyResolver::new(&model, cfg).unwrap();
    let q = [0.1, -0.4, 0.2, -2.0, 0.3, 1.6, 0.5];
    let v1 = [0.05, -0.02, 0.03, 0.0, 0.0, 0.0];
    let v2 = [0.01, 0.02];
    res.set_secondary_target(0, &[0.0; 2], &v2).unwrap(); // gain 0: V2** = V2*
    res.set_secondary_target(1, &[0.0; 7], &[0.0; 7]).unwrap();
    let r = reference_from(&model, &q, v1);
    res.step(&model, &q, &r, 1e-3);
    let mut d = KinematicsData::new(&model);
    fk_and_jacobian(&model, &mut d, &q);
    let tip_v = &d.jacobian * &res.dq;
    for i in 0..3 {
        assert!((tip_v[i] - v1[i]).abs() < 1e-9, "primary task met");
    }
    let p = d.frames[3].pos;
    frame_jacobian(&model, &mut d, 3, &p);
    let elbow_v = &d.frame_jacobian * &res.dq;
    // Enough DOF remain after the tip: the elbow task is met exactly.
    for i in 0..2 {
        assert!((elbow_v[i] - v2[i]).abs() < 1e-8, "secondary task met: {} vs {}", elbow_v[i], v2[i]);
    }
    // The third task moves only inside the null space of both: the achieved dq minimises
    // ‖dq − dq3‖ there, so dq is the exact two-task solution plus a null-space part.
    let mut two = RedundancyResolver::new(
        &model,
        ResolverConfig { secondary: res.config.secondary[..1].to_vec(), ..res.config.clone() },
    )
    .unwrap();
    two.set_secondary_target(0, &[0.0; 2], &v2).unwrap();
    two.step(&model, &q, &r, 1e-3);
    let diff = &res.dq - &two.dq;
    let j1 = DMatrix::from_fn(3, n, |r, c| d.jacobian[(r, c)]);
    let j2 = DMatrix::from_fn(2, n, |r, c| d.frame_jacobian[(r, c)]);
    assert!((&j1 * &diff).amax() < 1e-9 && (&j2 * &diff).amax() < 1e-9, "third task leaks into higher priorities");
    assert!(diff.amax() > 1e-3, "third task had no effect");
    // Removing the secondary tasks changes the solution (they are really used).
    let mut plain =
        RedundancyResolver::new(&model, ResolverConfig { secondary: vec![], ..res.config.clone() }).unwrap();
    plain.step(&model, &q, &r, 1e-3);
    assert!((&plain.dq - &res.dq).amax() > 1e-3);
}

#[test]
fn velocity_limits_scale_the_whole_vector_and_position_limits_are_never_passed() {
    let model = embedded("vp6242").unwrap();
    let mut res = RedundancyResolver::new(&model, ResolverConfig::new(TaskSpace::full())).unwrap();
    let q = [0.2, 0.3, 1.4, 0.1, 0.8, 0.0];
    let twist = [2.0, -1.0, 1.5, 0.5, 0.0, 3.0]; // far beyond the joint speed limits
    let r = reference_from(&model, &q, twist);
    let rep = res.step(&model, &q, &r, 1e-3);
    assert_eq!(rep.status, ResolverStatus::VelocityLimited);
    assert!(rep.task_scale < 1.0);
    let mut d = KinematicsData::new(&model);
    fk_and_jacobian(&model, &mut d, &q);
    let v = &d.jacobian * &res.dq;
    for (i, j) in model.joints.iter().enumerate() {
        assert!(res.dq[i].abs() <= j.max_velocity * (1.0 + 1e-12));
    }
    // Direction kept: the achieved twist is the commanded one times the scale.
    for i in 0..6 {
        assert!((v[i] - rep.task_scale * twist[i]).abs() < 1e-9, "row {i}: {} vs {}", v[i], rep.task_scale * twist[i]);
    }
    // A joint 1e-5 rad from its upper limit, pushed outward: the step stops at the limit.
    let upper = model.joints[2].upper;
    let q = [0.2, 0.3, upper - 1e-5, 0.1, 0.8, 0.0];
    let mut lim = RedundancyResolver::new(&model, ResolverConfig::new(TaskSpace::full())).unwrap();
    let r = reference_from(&model, &q, [0.0; 6]);
    // Ask for joint 3 to move up fast through the twist it produces.
    let twist: [f64; 6] = std::array::from_fn(|i| d.jacobian[(i, 2)] * 0.0);
    let _ = twist;
    let mut q_next = q;
    for _ in 0..200 {
        let mut d2 = KinematicsData::new(&model);
        fk_and_jacobian(&model, &mut d2, &q_next);
        let tw: [f64; 6] = std::array::from_fn(|i| d2.jacobian[(i, 2)] * 1.0);
        let r2 = CartesianReference { pose: r.pose, twist: tw.into() };
        let mut rr = r2;
        // Feed-forward only: the reference pose follows the actual one.
        forward_kinematics(&model, &mut d2, &q_next);
        rr.pose = d2.tip;
        lim.step(&model, &q_next, &rr, 1e-3);
        q_next.copy_from_slice(lim.q_next.as_slice());
        assert!(model.within_limits(&q_next, 0.0), "joint left its limits: {q_next:?}");
    }
    assert!((q_next[2] - upper).abs() < 1e-12, "joint 3 should rest at its limit, is at {}", q_next[2]);
}

#[test]
fn bad_input_moves_nothing() {
    let model = embedded("panda").unwrap();
    let mut res = RedundancyResolver::new(&model, ResolverConfig::new(TaskSpace::full())).unwrap();
    let q = [0.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.7];
    let good = reference_from(&model, &q, [0.0; 6]);
    let mut nan = good;
    nan.twist[2] = f64::NAN;
    let mut skew = good;
    skew.pose.rot = Matrix3::new(1.0, 0.1, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0);
    let mut inf = good;
    inf.pose.pos.x = f64::INFINITY;
    for (what, r, qq, dt) in [
        ("nan twist", nan, q.to_vec(), 1e-3),
        ("non-rotation", skew, q.to_vec(), 1e-3),
        ("inf pose", inf, q.to_vec(), 1e-3),
        ("short q", good, q[..6].to_vec(), 1e-3),
        ("nan q", good, vec![0.0, -0.3, f64::NAN, -2.0, 0.0, 1.8, 0.7], 1e-3),
        ("dt 0", good, q.to_vec(), 0.0),
    ] {
        let rep = res.step(&model, &qq, &r, dt);
        assert_eq!(rep.status, ResolverStatus::InvalidInput, "{what}");
        assert!(res.dq.iter().all(|&v| v == 0.0), "{what}: dq must be zero");
    }
    let mut cfg = ResolverConfig::new(TaskSpace::full());
    cfg.pose_gain = -1.0;
    assert!(RedundancyResolver::new(&model, cfg).unwrap_err().to_string().contains("pose_gain"));
}

#[test]
fn closed_loop_correction_removes_drift_and_handles_orientation() {
    // Hold a pose 0.02 m and 0.3 rad away with zero feed-forward twist: the error decays like e^{-Kp t}.
    let model = embedded("panda").unwrap();
    let mut cfg = ResolverConfig::new(TaskSpace::full());
    cfg.pose_gain = 10.0;
    let mut res = RedundancyResolver::new(&model, cfg).unwrap();
    let mut q = [0.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.7];
    let mut d = KinematicsData::new(&model);
    forward_kinematics(&model, &mut d, &q);
    let goal = Frame {
        rot: d.tip.rot * axis_angle_matrix(&Vector3::new(0.0, 0.6, 0.8), 0.3),
        pos: d.tip.pos + Vector3::new(0.02, -0.01, 0.01),
    };
    let r = CartesianReference { pose: goal, twist: Twist::zeros() };
    let first = res.step(&model, &q, &r, 1e-3);
    for _ in 0..1000 {
        res.step(&model, &q, &r, 1e-3);
        q.copy_from_slice(res.q_next.as_slice());
    }
    let last = res.step(&model, &q, &r, 1e-3);
    assert!((first.orientation_error - 0.3).abs() < 1e-9);
    // After 1 s at Kp = 10 the error is e^-10 ≈ 4.5e-5 of the start.
    assert!(
        last.position_error < 1e-4 * first.position_error + 1e-9,
        "{} -> {}",
        first.position_error,
        last.position_error
    );
    assert!(
        last.orientation_error < 1e-4 * first.orientation_error,
        "{} -> {}",
        first.orientation_error,
        last.orientation_error
    );
}

#[test]
fn computed_acceleration_reproduces_the_tip_acceleration() {
    // V' = J q̈ + J̇ q̇ must hold for q̈ = J⁺(V'* − J̇ q̇) on a square (6-DOF) arm.
    let model = embedded("vp6242").unwrap();
    let mut res = RedundancyResolver::new(&model, ResolverConfig::new(TaskSpace::full())).unwrap();
    let q = [0.2, 0.3, 1.4, 0.1, 0.8, 0.0];
    let qd = [0.3, -0.2, 0.1, 0.5, -0.4, 0.2];
    let acc = [0.1, -0.2, 0.3, 0.5, 0.2, -0.1];
    res.computed_acceleration(&model, &q, &qd, &acc.into()).unwrap();
    let mut d = KinematicsData::new(&model);
    fk_and_jacobian(&model, &mut d, &q);
    compute_hessian(&model, &mut d);
    jacobian_derivative(&model, &mut d, &qd);
    let qd_v = DVector::from_column_slice(&qd);
    let got = &d.jacobian * &res.ddq + &d.jacobian_dot * qd_v;
    for i in 0..6 {
        assert!((got[i] - acc[i]).abs() < 1e-9);
    }
}

#[test]
fn acceleration_bound_ramps_a_velocity_step_and_keeps_its_direction() {
    let model = embedded("vp6242").unwrap();
    let n = model.nq();
    let a_max = vec![20.0; n];
    let mut cfg = ResolverConfig::new(TaskSpace::full());
    cfg.max_acceleration = a_max.clone();
    let mut res = RedundancyResolver::new(&model, cfg).unwrap();
    let mut q = vec![0.2, 0.3, 1.4, 0.1, 0.8, 0.0];
    let twist = [0.05, -0.03, 0.02, 0.0, 0.1, 0.0];
    let dt = 1e-3;
    // Unbounded, the first step jumps straight to J⁺V; bounded, it may change by a·dt only.
    let mut free = RedundancyResolver::new(&model, ResolverConfig::new(TaskSpace::full())).unwrap();
    free.step(&model, &q, &reference_from(&model, &q, twist), dt);
    let target = free.dq.clone();
    let (mut prev, mut steps_limited) = (DVector::zeros(n), 0);
    for k in 0..400 {
        let r = reference_from(&model, &q, twist);
        let rep = res.step(&model, &q, &r, dt);
        let change = &res.dq - &prev;
        for i in 0..n {
            assert!(
                change[i].abs() <= a_max[i] * dt * (1.0 + 1e-9),
                "step {k} joint {i}: |Δdq| {} > a·dt",
                change[i].abs()
            );
        }
        if k == 0 {
            // Direction kept: the first change is parallel to the unbounded dq.
            let s = res.dq.dot(&target) / target.norm_squared();
            assert!(
                s > 0.0 && s < 1.0 && (&res.dq - &target * s).norm() < 1e-12 * target.norm().max(1.0),
                "first step not along J⁺V: scale {s}"
            );
        }
        if rep.task_scale < 1.0 {
            steps_limited += 1;
            assert_eq!(rep.status, ResolverStatus::VelocityLimited);
        }
        prev = res.dq.clone();
        q.copy_from_slice(res.q_next.as_slice());
    }
    let peak = target.amax();
    println!("velocity step to |dq| {peak:.3} rad/s ramped over {steps_limited} cycles at 20 rad/s²");
    assert!(steps_limited >= (peak / (20.0 * dt)) as usize - 1, "the ramp should take about peak/(a·dt) cycles");
    // Without a reference it comes to rest within the bound and then stays, in the number of
    // cycles the bound allows: the fastest joint's speed over a·dt (one factor for all joints).
    let v0 = prev.amax();
    let mut cycles = 0;
    while res.decelerate(&model, &q, dt) {
        let change = &res.dq - &prev;
        assert!(change.iter().zip(&a_max).all(|(c, a)| c.abs() <= a * dt * (1.0 + 1e-9)));
        prev = res.dq.clone();
        q.copy_from_slice(res.q_next.as_slice());
        cycles += 1;
        assert!(cycles < 10_000);
    }
    assert!(res.dq.iter().all(|v| *v == 0.0));
    let need = (v0 / (20.0 * dt)).ceil();
    println!("from |dq| {v0:.3} rad/s to rest in {cycles} cycles; v0/(a·dt) rounded up: {need}");
    assert!(v0 > 0.05, "the deceleration starts from the ramped speed, {v0}");
    assert!((cycles as f64 - need).abs() <= 1.0, "{cycles} cycles to rest, {need} at 20 rad/s²");
    // Bad configuration is refused at construction.
    let mut bad = ResolverConfig::new(TaskSpace::full());
    bad.max_acceleration = vec![1.0; n - 1];
    assert!(RedundancyResolver::new(&model, bad).is_err());
}

/// The task rows of J at q (the primary task's Jacobian).
fn task_jacobian(model: &manipulator_core::RobotModel, task: &TaskSpace, q: &[f64]) -> DMatrix<f64> {
    let mut d = KinematicsData::new(model);
    fk_and_jacobian(model, &mut d, q);
    DMatrix::from_fn(task.dim(), model.nq(), |r, c| d.jacobian[(task.rows()[r], c)])
}

/// The planar 3R on (x, y) (one redundant joint: the exact programme), the Panda on its position
/// (four: the joint-by-joint search) and on its pose (one), and the VP6242 on its pose (none).
fn bounded_cases() -> Vec<(&'static str, TaskSpace, Vec<f64>)> {
    vec![
        ("planar3r", TaskSpace::of_kind(TaskKind::PlanarPosition), vec![0.4, 0.9, -0.6]),
        ("panda", TaskSpace::of_kind(TaskKind::Position), vec![0.2, -0.5, 0.3, -2.0, 0.2, 1.6, 0.5]),
        ("panda", TaskSpace::full(), vec![0.2, -0.5, 0.3, -2.0, 0.2, 1.6, 0.5]),
        ("vp6242", TaskSpace::full(), vec![0.2, 0.3, 1.4, 0.1, 0.8, 0.0]),
    ]
}

#[test]
fn saturation_in_the_null_space_keeps_the_primary_task_exact_when_it_fits() {
    // A slow primary twist and a posture task far away with a high gain: the secondary
    // contribution alone would drive joints past their speed limits. The bounded q̇ meets
    // J·q̇ = V exactly (task scale 1), every joint within its limit, and differs from the
    // unbounded solution only inside the null space (J·Δq̇ = 0): only the secondary gave way.
    for (name, task, q) in bounded_cases().into_iter().filter(|c| c.0 != "vp6242") {
        let model = embedded(name).unwrap();
        let n = model.nq();
        let mut cfg = ResolverConfig::new(task);
        cfg.secondary = vec![SecondaryTask::JointPosition { gain: vec![300.0; n] }];
        let twist = [0.05, -0.03, 0.02, 0.1, -0.05, 0.08];
        let r = reference_from(&model, &q, twist);
        let target: Vec<f64> = q.iter().enumerate().map(|(i, v)| v + if i % 2 == 0 { 0.6 } else { -0.5 }).collect();
        let mut free_cfg = cfg.clone();
        free_cfg.limit_velocity = false;
        free_cfg.limit_position = false;
        let mut free = RedundancyResolver::new(&model, free_cfg).unwrap();
        free.set_secondary_target(0, &target, &vec![0.0; n]).unwrap();
        free.step(&model, &q, &r, 1e-3);
        let over = model.joints.iter().zip(free.dq.iter()).filter(|(j, v)| v.abs() > j.max_velocity).count();
        assert!(over > 0, "{name} {task:?}: the case must need the bound ({:?})", free.dq.as_slice());
        let mut res = RedundancyResolver::new(&model, cfg).unwrap();
        res.set_secondary_target(0, &target, &vec![0.0; n]).unwrap();
        let rep = res.step(&model, &q, &r, 1e-3);
        let j = task_jacobian(&model, &task, &q);
        let v: Vec<f64> = task.rows().iter().map(|&row| twist[row]).collect();
        let achieved = &j * &res.dq;
        let err = (0..v.len()).map(|i| (achieved[i] - v[i]).abs()).fold(0.0, f64::max);
        let leak = (&j * (&res.dq - &free.dq)).amax();
        println!(
            "{name} {:?}: {over} joints over their limit unbounded; bounded: scale {}, {} saturated, |J q̇ − V| {err:.1e}, |J Δq̇| {leak:.1e}",
            task.rows(),
            rep.task_scale,
            rep.saturated
        );
        assert_eq!(rep.task_scale, 1.0, "{name}: the primary task fits and must not be scaled");
        assert!(rep.saturated > 0 && rep.status == ResolverStatus::VelocityLimited);
        assert!(err < 1e-9, "{name}: primary task not exact: {err}");
        assert!(leak < 1e-9, "{name}: the bound changed more than the null-space part: {leak}");
        for (jm, v) in model.joints.iter().zip(res.dq.iter()) {
            assert!(v.abs() <= jm.max_velocity * (1.0 + 1e-12), "{name}: {v} over {}", jm.max_velocity);
        }
    }
}

#[test]
fn a_primary_task_beyond_the_limits_is_scaled_with_its_direction_kept() {
    // Ten times more than the joints can do: J·q̇ = s·V with s < 1 (direction kept), every joint
    // within its bound, with and without a secondary task, and with an acceleration bound that
    // makes the box small around the last q̇.
    for (name, task, q) in bounded_cases() {
        let model = embedded(name).unwrap();
        let n = model.nq();
        for (secondary, accel) in [(false, false), (true, false), (true, true)] {
            let mut cfg = ResolverConfig::new(task);
            if secondary {
                cfg.secondary = vec![SecondaryTask::JointPosition { gain: vec![10.0; n] }];
            }
            if accel {
                cfg.max_acceleration = vec![30.0; n];
            }
            let mut res = RedundancyResolver::new(&model, cfg).unwrap();
            if secondary {
                res.set_secondary_target(0, &vec![0.0; n], &vec![0.0; n]).unwrap();
            }
            let twist = [20.0, -10.0, 15.0, 8.0, -6.0, 9.0];
            let mut qk = q.clone();
            let mut prev: DVector<f64> = DVector::zeros(n);
            for k in 0..50 {
                let r = reference_from(&model, &qk, twist);
                let rep = res.step(&model, &qk, &r, 1e-3);
                let j = task_jacobian(&model, &task, &qk);
                let achieved = &j * &res.dq;
                let v: Vec<f64> = task.rows().iter().map(|&row| twist[row]).collect();
                let err = (0..v.len()).map(|i| (achieved[i] - rep.task_scale * v[i]).abs()).fold(0.0, f64::max);
                assert!(
                    rep.task_scale < 1.0 && rep.task_scale > 0.0,
                    "{name} {task:?} secondary {secondary} accel {accel} step {k}: {rep:?}"
                );
                assert!(!rep.clamped && !rep.acceleration_relaxed, "{name} step {k}: {rep:?}");
                assert!(err < 1e-9 * (1.0 + rep.task_scale * 20.0), "{name} step {k}: direction lost by {err}");
                for (i, jm) in model.joints.iter().enumerate() {
                    assert!(res.dq[i].abs() <= jm.max_velocity * (1.0 + 1e-12));
                    if accel {
                        assert!(
                            (res.dq[i] - prev[i]).abs() <= 30.0 * 1e-3 * (1.0 + 1e-9),
                            "{name}: acceleration bound"
                        );
                    }
                }
                prev = res.dq.clone();
                qk.copy_from_slice(res.q_next.as_slice());
            }
        }
    }
}

#[test]
fn the_singularity_scale_is_monotone_in_w_and_one_when_leaving() {
    let s = SingularityScaling { lower: 0.1, hard: 0.02 };
    let mut last = 0.0;
    for k in 0..=200 {
        let w = k as f64 * 1e-3;
        let v = s.scale(w, false);
        assert!(v >= last && (0.0..=1.0).contains(&v), "not monotone at w = {w}: {v} after {last}");
        assert_eq!(s.scale(w, true), 1.0, "leaving is never slowed");
        last = v;
    }
    assert_eq!((s.scale(0.01, false), s.scale(0.2, false)), (0.0, 1.0));
    assert!((s.scale(0.06, false) - 0.5).abs() < 1e-12, "halfway between hard and lower");
    // In the resolver: the planar 3R near its outstretched singularity (w = 0.02), once pulled
    // outward (toward w = 0: slowed) and once inward (w grows: not slowed).
    let model = embedded("planar3r").unwrap();
    let task = TaskSpace::of_kind(TaskKind::PlanarPosition);
    let q = [0.3, 0.08, 0.08];
    let mut cfg = ResolverConfig::new(task);
    cfg.singularity = SingularityScaling { lower: 0.5, hard: 0.01 };
    let mut d = KinematicsData::new(&model);
    forward_kinematics(&model, &mut d, &q);
    let out = d.tip.pos.normalize() * 0.1;
    let mut scales = Vec::new();
    for sign in [1.0, -1.0] {
        let mut res = RedundancyResolver::new(&model, cfg.clone()).unwrap();
        let r = reference_from(&model, &q, [sign * out.x, sign * out.y, 0.0, 0.0, 0.0, 0.0]);
        let rep = res.step(&model, &q, &r, 1e-3);
        let j = task_jacobian(&model, &task, &q);
        let a = &j * &res.dq;
        assert!((a[0] - rep.task_scale * sign * out.x).abs() < 1e-9, "direction kept");
        scales.push((rep.manipulability, rep.singularity_scale));
    }
    println!("w {:.4}: outward scale {:.3}, inward {:.3}", scales[0].0, scales[0].1, scales[1].1);
    let expect = cfg.singularity.scale(scales[0].0, false);
    assert!(scales[0].1 < 1.0 && (scales[0].1 - expect).abs() < 1e-12, "outward: {:?}", scales[0]);
    assert_eq!(scales[1].1, 1.0, "inward raises w: not slowed");
}

/// The angle between the tool z axes of two rotations.
fn axis_angle_between(a: &Matrix3<f64>, b: &Matrix3<f64>) -> f64 {
    a.column(2).dot(&b.column(2)).clamp(-1.0, 1.0).acos()
}

#[test]
fn a_tool_axis_task_reaches_the_position_and_the_axis_and_leaves_the_roll_free() {
    // Goals of the VP6242 and the Panda as a tool pose turned 1 rad about its own z axis: the
    // full pose is another configuration's, the position and the axis are the same. From a
    // nearby start, closed loop on a static reference at 1 kHz, pose gain 20, for 2 s.
    for (robot, q0, qg) in [
        ("vp6242", vec![0.1, 0.3, 1.4, 0.2, 1.0, 0.3], vec![0.3, 0.5, 1.2, -0.1, 0.9, 0.0]),
        ("panda", vec![0.1, -0.4, 0.2, -2.0, 0.3, 1.6, 0.5], vec![0.3, -0.2, 0.0, -1.8, 0.1, 1.8, 0.2]),
    ] {
        let model = embedded(robot).unwrap();
        let mut d = KinematicsData::new(&model);
        forward_kinematics(&model, &mut d, &qg);
        let roll = manipulator_core::spatial::axis_angle_matrix(&Vector3::z(), 1.0);
        let goal = Frame { rot: d.tip.rot * roll, pos: d.tip.pos };
        let task = TaskSpace::of_kind(TaskKind::ToolAxis);
        let mut cfg = ResolverConfig::new(task);
        cfg.pose_gain = 20.0;
        let mut res = RedundancyResolver::new(&model, cfg).unwrap();
        let r = CartesianReference { pose: goal, twist: Twist::zeros() };
        let mut q = q0.clone();
        for _ in 0..2000 {
            res.step(&model, &q, &r, 1e-3);
            q.copy_from_slice(res.q_next.as_slice());
        }
        forward_kinematics(&model, &mut d, &q);
        let (ep, ea) = ((goal.pos - d.tip.pos).norm(), axis_angle_between(&goal.rot, &d.tip.rot));
        let full = manipulator_core::kinematics::orientation_error(&goal.rot, &d.tip.rot).norm();
        println!("{robot}: position {ep:.2e} m, axis {ea:.2e} rad off; the full orientation {full:.3} rad off");
        assert!(ep < 1e-6 && ea < 1e-6, "{robot}: {ep:e} m, {ea:e} rad");
        // The roll was left where the arm had it: the full pose is not reached.
        assert!(full > 0.1, "{robot}: the roll was driven too ({full} rad)");
        // A rotation about the tool axis alone is no error: nothing moves.
        forward_kinematics(&model, &mut d, &q);
        let rolled =
            CartesianReference { pose: Frame { rot: d.tip.rot * roll, pos: d.tip.pos }, twist: Twist::zeros() };
        res.step(&model, &q, &rolled, 1e-3);
        assert!(res.dq.amax() < 1e-9, "{robot}: a roll moved the arm: {}", res.dq.amax());
    }
}

#[test]
fn a_tool_axis_pointing_the_opposite_way_is_an_error_of_pi() {
    // The tool's z axis exactly opposite the goal's: no cross product to turn about, but the
    // axis is as far off as it can be (an error of 0 would call the goal reached).
    let task = TaskSpace::of_kind(TaskKind::ToolAxis);
    let actual = Frame::identity();
    let flipped = manipulator_core::spatial::axis_angle_matrix(&Vector3::x(), std::f64::consts::PI);
    let goal = Frame { rot: flipped, pos: actual.pos };
    let e = task.error(&goal, &actual);
    let angular = Vector3::new(e[3], e[4], e[5]);
    println!("opposite axis: angular error {angular:?}");
    assert!((angular.norm() - std::f64::consts::PI).abs() < 1e-12, "{angular:?}");
    assert!(angular.z.abs() < 1e-12, "about an axis across the tool's z: {angular:?}");
}
