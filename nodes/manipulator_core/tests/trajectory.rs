//! Quintic boundary conditions, continuity at segment joins, joint and Cartesian trajectories.

mod common;
use common::Rng;

use manipulator_core::kinematics::{axis_angle_matrix, orientation_error, Frame};
use manipulator_core::seed_examples::seed_line;
use manipulator_core::trajectory::*;
use nalgebra::{Matrix3, Vector3, Vector6};

fn sample(rng: &mut Rng) -> Sample {
    Sample { p: rng.range(-2.0, 2.0), v: rng.range(-1.0, 1.0), a: rng.range(-3.0, 3.0) }
}

#[test]
fn quintic_meets_all_six_boundary_conditions() {
    let mut rng = Rng::new(51);
    for _ in 0..1000 {
        let (s, e, t) = (sample(&mut rng), sample(&mut rng), rng.range(0.2, 5.0));
        let q = Quintic::new(t, s, e).unwrap();
        let (a, b) = (q.sample(0.0), q.sample(t));
        // 1e-12 relative to the natural scale |Δ|/T^k of the k-th derivative (the terms that
        // cancel at t = T are of that size; for T ≥ 1 and |Δ| ≤ 1 this is 1e-12 absolute).
        let d = (e.p - s.p).abs();
        let scale = [1.0f64.max(d), 1.0f64.max(d / t), 1.0f64.max(d / (t * t))];
        for (k, (got, want)) in
            [(a.p, s.p), (a.v, s.v), (a.a, s.a), (b.p, e.p), (b.v, e.v), (b.a, e.a)].into_iter().enumerate()
        {
            assert!((got - want).abs() < 1e-12 * scale[k % 3], "{got} vs {want} (T = {t})");
        }
        // Velocity and acceleration are the derivatives of position.
        let (tm, h) = (0.37 * t, 1e-6);
        let (p1, p0, p2) = (q.sample(tm), q.sample(tm - h), q.sample(tm + h));
        assert!(((p2.p - p0.p) / (2.0 * h) - p1.v).abs() < 1e-6);
        assert!(((p2.v - p0.v) / (2.0 * h) - p1.a).abs() < 1e-6);
    }
    assert!(Quintic::new(0.0, Sample::default(), Sample::default()).is_err());
    assert!(Quintic::new(-1.0, Sample::default(), Sample::default()).is_err());
    assert!(Quintic::new(1.0, Sample { p: f64::NAN, ..Default::default() }, Sample::default()).is_err());
}

#[test]
fn the_seeds_cubic_line_is_a_quintic_with_end_accelerations() {
    // y0 (1 − 3t² + 2t³) is the quintic with a(0) = −6 y0, a(T) = 6 y0: a4 = a5 = 0.
    let q = seed_line(1.39, 0.0, 1.0);
    assert!(q.a[4].abs() < 1e-12 && q.a[5].abs() < 1e-12, "{:?}", q.a);
    for k in 0..=10 {
        let t = k as f64 / 10.0;
        assert!((q.sample(t).p - 1.39 * (1.0 - 3.0 * t * t + 2.0 * t * t * t)).abs() < 1e-12);
    }
}

#[test]
fn spline_segments_join_with_continuous_position_velocity_and_acceleration() {
    let mut rng = Rng::new(52);
    let knots: Vec<Sample> = (0..6).map(|_| sample(&mut rng)).collect();
    let durs: Vec<f64> = (0..5).map(|_| rng.range(0.3, 2.0)).collect();
    let s = QuinticSpline::through(&knots, &durs).unwrap();
    let mut t = 0.0;
    for (i, d) in durs.iter().enumerate() {
        t += d;
        if i == durs.len() - 1 {
            break;
        }
        let (before, after) = (s.sample(t - 1e-9), s.sample(t + 1e-9));
        assert!(
            (before.p - after.p).abs() < 1e-7 && (before.v - after.v).abs() < 1e-7 && (before.a - after.a).abs() < 1e-6
        );
        let at = s.sample(t);
        let k = &knots[i + 1];
        assert!((at.p - k.p).abs() < 1e-12 && (at.v - k.v).abs() < 1e-12 && (at.a - k.a).abs() < 1e-12);
    }
    assert!((s.duration() - durs.iter().sum::<f64>()).abs() < 1e-12);
    assert!(QuinticSpline::through(&knots, &durs[..3]).is_err());
}

#[test]
fn joint_trajectory_samples_every_joint() {
    let start = [Sample { p: 0.1, v: 0.0, a: 0.0 }, Sample { p: -1.0, v: 0.2, a: 0.0 }];
    let goal = [Sample { p: 0.5, v: 0.0, a: 0.0 }, Sample { p: 1.0, v: 0.0, a: 0.0 }];
    let tr = JointTrajectory::new(2.0, &start, &goal).unwrap();
    let (mut q, mut qd, mut qdd) = ([0.0; 2], [0.0; 2], [0.0; 2]);
    tr.sample_into(2.0, &mut q, &mut qd, &mut qdd);
    assert!((q[0] - 0.5).abs() < 1e-12 && (q[1] - 1.0).abs() < 1e-12);
    tr.sample_into(0.0, &mut q, &mut qd, &mut qdd);
    assert!((qd[1] - 0.2).abs() < 1e-15);
    assert!(JointTrajectory::new(1.0, &start, &goal[..1]).is_err());
}

#[test]
fn cartesian_orientation_stays_a_rotation_and_reaches_the_goal() {
    let mut rng = Rng::new(53);
    for _ in 0..50 {
        let r0 = axis_angle_matrix(
            &Vector3::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), rng.range(-1.0, 1.0)).normalize(),
            rng.range(-3.0, 3.0),
        );
        let rf = axis_angle_matrix(
            &Vector3::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), rng.range(-1.0, 1.0)).normalize(),
            rng.range(-3.0, 3.0),
        );
        let start = Frame { rot: r0, pos: Vector3::new(0.3, -0.2, 0.5) };
        let goal = Frame { rot: rf, pos: Vector3::new(-0.1, 0.4, 0.2) };
        let tr = CartesianTrajectory::new(1.5, &start, &goal).unwrap();
        let mut worst: f64 = 0.0;
        for k in 0..=300 {
            let t = 1.5 * k as f64 / 300.0;
            let s = tr.sample(t);
            let r = s.pose.rot;
            worst = worst.max((r.transpose() * r - Matrix3::identity()).amax()).max((r.determinant() - 1.0).abs());
            // Straight line: the position stays on the segment start–goal.
            let d = goal.pos - start.pos;
            let off = (s.pose.pos - start.pos) - d * ((s.pose.pos - start.pos).dot(&d) / d.norm_squared());
            assert!(off.norm() < 1e-12);
            // ω from the sample equals the finite difference of R(t): dR/dt Rᵀ = [ω]x.
            if k > 0 && k < 300 {
                let h = 1e-6;
                let dr = (tr.sample(t + h).pose.rot - tr.sample(t - h).pose.rot) / (2.0 * h) * r.transpose();
                let w = Vector3::new(dr[(2, 1)], dr[(0, 2)], dr[(1, 0)]);
                assert!((w - Vector3::new(s.twist[3], s.twist[4], s.twist[5])).norm() < 1e-6);
            }
        }
        assert!(worst < 1e-12, "interpolated orientation not orthonormal: {worst}");
        assert!(orientation_error(&rf, &tr.sample(1.5).pose.rot).norm() < 1e-9);
        assert!((tr.sample(1.5).pose.pos - goal.pos).norm() < 1e-12);
    }
}

#[test]
fn element_wise_interpolation_would_not_be_a_rotation() {
    // The seed's warning, shown: halfway between R0 = I and a half turn about z, the average of
    // the elements has determinant 0.
    let rf = axis_angle_matrix(&Vector3::z(), std::f64::consts::PI);
    let mid = (Matrix3::identity() + rf) * 0.5;
    assert!(mid.determinant().abs() < 1e-12);
    let tr = CartesianTrajectory::new(1.0, &Frame::identity(), &Frame { rot: rf, pos: Vector3::zeros() }).unwrap();
    assert!((tr.sample(0.5).pose.rot.determinant() - 1.0).abs() < 1e-12);
}

#[test]
fn rotation_log_is_accurate_up_to_a_half_turn() {
    use manipulator_core::kinematics::rotation_log;
    let mut rng = Rng::new(54);
    for _ in 0..2000 {
        let k = Vector3::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), rng.range(-1.0, 1.0)).normalize();
        for theta in [rng.range(0.0, std::f64::consts::PI), std::f64::consts::PI - 1e-9, 1e-9, 0.0] {
            let v = rotation_log(&axis_angle_matrix(&k, theta));
            assert!(
                (v - k * theta).norm() < 1e-9 || (theta > std::f64::consts::PI - 1e-6 && (v + k * theta).norm() < 1e-9),
                "θ = {theta}: {v:?} vs {:?}",
                k * theta
            );
        }
    }
}

#[test]
fn rotation_log_of_a_non_finite_matrix_is_non_finite_not_a_panic() {
    // A diverged simulated plant feeds NaN poses to the task-space laws; the servo must report
    // it, not abort in a sort.
    use manipulator_core::kinematics::rotation_log;
    for bad in [f64::NAN, f64::INFINITY] {
        let mut r = axis_angle_matrix(&Vector3::new(0.0, 0.6, -0.8), 3.0);
        r[(1, 1)] = bad;
        assert!(!rotation_log(&r).iter().all(|v| v.is_finite()), "{bad}");
    }
}

#[test]
fn from_rest_the_rotation_axis_is_fixed_as_in_the_seed() {
    // r(t) = k θ(t): the relative rotation R0ᵀ R(t) keeps one axis along the whole motion.
    let r0 = axis_angle_matrix(&Vector3::new(1.0, 0.0, 0.0), 0.4);
    let k = Vector3::new(0.0, 0.6, -0.8);
    let goal = Frame { rot: r0 * axis_angle_matrix(&k, 2.0), pos: Vector3::zeros() };
    let tr = CartesianTrajectory::new(2.0, &Frame { rot: r0, pos: Vector3::zeros() }, &goal).unwrap();
    for i in 1..20 {
        let rel = manipulator_core::kinematics::rotation_log(&(r0.transpose() * tr.sample(0.1 * i as f64).pose.rot));
        assert!((rel.normalize() - k).norm() < 1e-9);
    }
}

#[test]
fn replanning_from_a_moving_state_is_continuous() {
    let mut rng = Rng::new(55);
    for _ in 0..20 {
        let start = Frame {
            rot: axis_angle_matrix(&Vector3::new(0.3, 0.4, 0.5).normalize(), 0.7),
            pos: Vector3::new(0.4, 0.1, 0.3),
        };
        let g1 = Frame {
            rot: axis_angle_matrix(&Vector3::new(rng.range(-1.0, 1.0), 1.0, 0.2).normalize(), 1.5),
            pos: Vector3::new(0.1, 0.5, 0.2),
        };
        let g2 = Frame {
            rot: axis_angle_matrix(&Vector3::new(1.0, rng.range(-1.0, 1.0), 0.0).normalize(), -1.0),
            pos: Vector3::new(-0.2, 0.3, 0.6),
        };
        let first = CartesianTrajectory::new(2.0, &start, &g1).unwrap();
        let mid = first.sample(rng.range(0.3, 1.5));
        let second =
            CartesianTrajectory::from_state(1.7, &mid.pose, &mid.twist, &mid.accel, &g2, Profile::Quintic).unwrap();
        let s0 = second.sample(0.0);
        assert!((s0.pose.pos - mid.pose.pos).norm() < 1e-12 && (s0.pose.rot - mid.pose.rot).amax() < 1e-12);
        for i in 0..6 {
            assert!((s0.twist[i] - mid.twist[i]).abs() < 1e-9, "twist {i}: {} vs {}", s0.twist[i], mid.twist[i]);
            assert!((s0.accel[i] - mid.accel[i]).abs() < 1e-4, "accel {i}: {} vs {}", s0.accel[i], mid.accel[i]);
        }
        let end = second.sample(1.7);
        assert!(orientation_error(&g2.rot, &end.pose.rot).norm() < 1e-9 && (end.pose.pos - g2.pos).norm() < 1e-12);
        assert!(end.twist.iter().all(|v| v.abs() < 1e-9));
    }
}

#[test]
fn a_cubic_from_a_moving_start_meets_its_four_conditions_and_has_no_quartic_terms() {
    let mut rng = Rng::new(77);
    for _ in 0..50 {
        let (t, p0, v0, pf) = (rng.range(0.2, 3.0), rng.range(-1.0, 1.0), rng.range(-2.0, 2.0), rng.range(-1.0, 1.0));
        let q = Quintic::cubic(t, p0, v0, pf).unwrap();
        let (s0, sf) = (q.sample(0.0), q.sample(t));
        assert!((s0.p - p0).abs() < 1e-12 && (s0.v - v0).abs() < 1e-12, "start {s0:?}");
        assert!((sf.p - pf).abs() < 1e-12 && sf.v.abs() < 1e-11, "end {sf:?}");
        let scale = 1.0 + q.a.iter().take(4).map(|a| a.abs()).fold(0.0, f64::max);
        assert!(q.a[4].abs() < 1e-10 * scale && q.a[5].abs() < 1e-10 * scale, "not a cubic: {:?}", q.a);
    }
    // A Cartesian cubic from rest: every coordinate is the seed's 3τ² − 2τ³.
    let start = Frame { rot: Matrix3::identity(), pos: Vector3::new(1.69, 1.39, 0.0) };
    let goal = Frame { rot: Matrix3::identity(), pos: Vector3::new(1.69, 0.0, 0.0) };
    let tr = CartesianTrajectory::from_state(1.0, &start, &Vector6::zeros(), &Vector6::zeros(), &goal, Profile::Cubic)
        .unwrap();
    for k in 0..=20 {
        let t = k as f64 / 20.0;
        let y = tr.sample(t).pose.pos.y;
        assert!((y - 1.39 * (1.0 - 3.0 * t * t + 2.0 * t * t * t)).abs() < 1e-12, "y({t}) = {y}");
    }
    assert!((tr.sample(0.0).accel[1] + 6.0 * 1.39).abs() < 1e-9, "the cubic starts with its acceleration jump");
}

#[test]
fn a_path_maintaining_stop_scales_every_joint_by_the_factor_the_slowest_bound_allows() {
    use manipulator_core::trajectory::path_stop_scale;
    // One deceleration: the fastest joint sets it (1 rad/s, 10 rad/s² over 10 ms: 0.9).
    assert!((path_stop_scale(&[1.0, -0.5, 0.0], |_| 10.0, 0.01) - 0.9).abs() < 1e-15);
    // A joint per bound: the one that can shed the least sets it (0.5 rad/s at 1 rad/s²: 0.98).
    let bounds = [10.0, 1.0];
    assert!((path_stop_scale(&[1.0, 0.5], |i| bounds[i], 0.01) - 0.98).abs() < 1e-15);
    // Slow enough to stop in this step, or at rest: 0.
    assert_eq!(path_stop_scale(&[0.05, -0.02], |_| 10.0, 0.01), 0.0);
    assert_eq!(path_stop_scale(&[0.0, 0.0], |_| 10.0, 0.01), 0.0);
    // No bound: at once.
    assert_eq!(path_stop_scale(&[1.0], |_| f64::INFINITY, 0.01), 0.0);
}
