//! From goals to trajectories within the limits: the closed-form peaks of a rest-to-rest
//! quintic, stretching a re-plan until its scanned peaks are within, rejecting a fixed duration
//! that needs more, and reachability inside the joint limits.

use manipulator_core::kinematics::{forward_kinematics, KinematicsData};
use manipulator_core::planning::*;
use manipulator_core::robots::embedded;
use manipulator_core::task::{TaskKind, TaskSpace};
use manipulator_core::trajectory::{Quintic, Sample};
use manipulator_core::Frame;
use manipulator_core::PlanError;
use nalgebra::{Vector3, Vector6};

fn limits() -> MotionLimits {
    MotionLimits { max_linear_speed: 0.5, max_linear_acceleration: 2.0, ..MotionLimits::default() }
}

#[test]
fn rest_to_rest_quintic_peaks_are_the_closed_forms() {
    let q = Quintic::rest_to_rest(2.0, 0.0, 1.0).unwrap();
    let (v, a) = q.peaks();
    assert!((v - QUINTIC_PEAK_RATIO * 1.0 / 2.0).abs() < 1e-12, "peak speed {v}");
    // The scan samples 201 points; the true peak lies within O(1/200²) of the closed form.
    assert!((a - QUINTIC_PEAK_ACCEL_RATIO * 1.0 / 4.0).abs() < 1e-4, "peak acceleration {a}");
}

#[test]
fn derived_durations_meet_the_limits_exactly_and_fixed_ones_that_need_more_are_rejected() {
    let start = Frame { rot: nalgebra::Matrix3::identity(), pos: Vector3::new(0.3, 0.0, 0.4) };
    let l = limits();
    // Acceleration binds below 5.77·v²/(1.875²·a) = 0.205 m, the minimum duration below 0.087 m.
    for (d, bound) in [(0.05, "min duration"), (0.15, "acceleration"), (0.4, "speed"), (3.0, "speed")] {
        let goal = Frame { pos: start.pos + Vector3::new(d, 0.0, 0.0), ..start };
        let traj = plan_cartesian(&l, &start, &Vector6::zeros(), &Vector6::zeros(), &goal).unwrap();
        let p = cartesian_peaks(&traj);
        println!(
            "{d} m ({bound} bound): T {:.4} s, peak {:.4} m/s, {:.4} m/s²",
            traj.duration(),
            p.linear_speed,
            p.linear_acceleration
        );
        assert!(
            p.linear_speed <= l.max_linear_speed * 1.001 && p.linear_acceleration <= l.max_linear_acceleration * 1.001
        );
        // Tight on the binding limit: a shorter duration would break it.
        match bound {
            "speed" => assert!(p.linear_speed > 0.999 * l.max_linear_speed),
            "acceleration" => assert!(p.linear_acceleration > 0.99 * l.max_linear_acceleration),
            _ => assert_eq!(traj.duration(), l.min_duration),
        }
        // The same goal with a duration half as long is rejected, naming the limit it breaks.
        if bound != "min duration" {
            let fixed = MotionLimits { duration: traj.duration() * 0.5, ..l };
            let e = plan_cartesian(&fixed, &start, &Vector6::zeros(), &Vector6::zeros(), &goal).unwrap_err();
            assert!(matches!(&e, PlanError::TooFast { needed, .. } if *needed > fixed.duration), "{e:?}");
            let e = e.to_string();
            assert!(
                e.contains("too fast") && e.contains(if bound == "speed" { "linear speed" } else { "linear" }),
                "{e}"
            );
            let ok = MotionLimits { duration: traj.duration() * 1.01, ..l };
            assert!(plan_cartesian(&ok, &start, &Vector6::zeros(), &Vector6::zeros(), &goal).is_ok());
        }
    }
}

#[test]
fn a_replan_against_the_motion_is_stretched_until_its_scanned_peaks_are_within() {
    let l = limits();
    let start = Frame { rot: nalgebra::Matrix3::identity(), pos: Vector3::new(0.3, 0.0, 0.4) };
    // Moving at 0.45 m/s in +x, decelerating; the new goal is 0.1 m behind.
    let twist = Vector6::new(0.45, 0.0, 0.0, 0.0, 0.0, 0.0);
    let accel = Vector6::new(-1.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    let goal = Frame { pos: start.pos - Vector3::new(0.1, 0.0, 0.0), ..start };
    let traj = plan_cartesian(&l, &start, &twist, &accel, &goal).unwrap();
    let p = cartesian_peaks(&traj);
    // The closed-form guess from the distance alone would be sqrt(5.77·0.1/2) = 0.54 s.
    println!("re-plan: T {:.3} s, peaks {:.3} m/s, {:.3} m/s²", traj.duration(), p.linear_speed, p.linear_acceleration);
    assert!(traj.duration() > 0.6);
    assert!(p.linear_speed <= 0.5 * 1.001 && p.linear_acceleration <= 2.0 * 1.001, "{p:?}");
    let s0 = traj.sample(0.0);
    assert!((s0.twist[0] - 0.45).abs() < 1e-12, "starts with the current velocity");
}

#[test]
fn joint_goals_within_velocity_and_acceleration_limits_or_rejected() {
    let model = embedded("vp6242").unwrap();
    let l = MotionLimits { max_joint_acceleration: 4.0, ..MotionLimits::default() };
    let start: Vec<Sample> = [0.0, 0.3, 1.6, 0.0, 0.9, 0.0].iter().map(|&p| Sample { p, v: 0.0, a: 0.0 }).collect();
    let qf = [1.0, 0.5, 1.2, 0.5, 0.3, -1.0];
    let traj = plan_joint(&model, &l, &start, &qf).unwrap();
    for (j, q) in model.joints.iter().zip(&traj.joints) {
        let (v, a) = q.peaks();
        assert!(v <= j.max_velocity * l.joint_speed_fraction * 1.001, "{}: {v}", j.name);
        assert!(a <= 4.0 * 1.001, "{}: {a}", j.name);
    }
    let e = plan_joint(&model, &MotionLimits { duration: 0.2, ..l }, &start, &qf).unwrap_err().to_string();
    assert!(e.contains("too fast") && e.contains("joint"), "{e}");
    let mut outside = qf;
    outside[1] = model.joints[1].upper + 0.1;
    let e = plan_joint(&model, &l, &start, &outside).unwrap_err();
    assert!(matches!(&e, PlanError::OutsideJointLimits { joint, .. } if joint == &model.joints[1].name), "{e:?}");
    assert!(e.to_string().contains("outside its limits"), "{e}");
}

#[test]
fn reachability_inside_the_joint_limits() {
    let model = embedded("planar3r").unwrap();
    let task = TaskSpace::of_kind(TaskKind::PlanarPosition);
    let q0 = [20f64.to_radians(), 30f64.to_radians(), 20f64.to_radians()];
    let mut kin = KinematicsData::new(&model);
    // Points reached by configurations inside the limits are found, and the configuration is
    // refined past the verdict's tolerance (a joint-space goal plans to it).
    for q in [[0.1, 0.5, -0.3], [1.2, -1.0, 0.8], [-0.5, 1.5, 1.0]] {
        forward_kinematics(&model, &mut kin, &q);
        let goal = kin.tip;
        let found =
            reachable_within_limits(&model, &task, &q0, &goal, 1e-3).unwrap_or_else(|e| panic!("{q:?}: closest {e}"));
        assert!(model.within_limits(&found, 0.0));
        forward_kinematics(&model, &mut kin, &found);
        let off = (kin.tip.pos - goal.pos).norm();
        assert!(off < 1e-9, "{q:?}: the configuration puts the tip {off} m from the goal");
    }
    // A point inside the reach circle that only a joint beyond its limit reaches: with joint 2
    // in [-0.2, 0.2] the arm cannot fold enough to bring the tip 0.8 m from the base.
    let base = Frame { rot: nalgebra::Matrix3::identity(), pos: Vector3::new(0.0, 0.0, 0.0) };
    let mut narrow = model.clone();
    narrow.joints[1].lower = -0.2;
    narrow.joints[1].upper = 0.2;
    let near = Frame { pos: Vector3::new(0.8, 0.0, 0.0), ..base };
    let e = reachable_within_limits(&narrow, &task, &[0.0, 0.0, 0.0], &near, 1e-3).unwrap_err();
    println!("0.8 m with |q2| <= 0.2: closest {e:.4} m");
    assert!(e > 0.05, "should not be reachable: {e}");
    assert!(reachable_within_limits(&model, &task, &q0, &near, 1e-3).is_ok(), "reachable with the URDF limits");
}
