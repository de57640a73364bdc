//! The two redundant-arm examples of seed 000 section 5.2, at 1 kHz in the library, judged by
//! geometry: link–obstacle intersection, tip distance from the line, distance from the fold.

use manipulator_core::kinematics::{forward_kinematics, KinematicsData};
use manipulator_core::robots::embedded;
use manipulator_core::seed_examples::*;

const RATE: f64 = 1000.0;
const POSE_GAIN: f64 = 20.0;

#[test]
fn obstacle_is_crossed_without_the_null_space_task_and_cleared_with_it() {
    let model = embedded("planar3r").unwrap();
    let off = obstacle_example(&model, 0.0, POSE_GAIN, RATE);
    assert!(
        off.colliding_steps > 100,
        "min-norm solution should run a link through the obstacle ({} steps)",
        off.colliding_steps
    );
    assert!(off.max_link_penetration > 0.3);
    // The seed's H = 0.2·I does not clear the obstacle in SI units at 1 kHz: shown, not hidden.
    let seed_gain = obstacle_example(&model, 0.2, POSE_GAIN, RATE);
    assert!(seed_gain.colliding_steps > 100);
    // H = 10·I does (the project's choice for this scenario).
    let on = obstacle_example(&model, 10.0, POSE_GAIN, RATE);
    assert_eq!(on.colliding_steps, 0, "a link entered the obstacle");
    assert!(on.min_clearance > 0.1, "clearance {}", on.min_clearance);
    for o in [&off, &on] {
        // The tip stays on the vertical line and reaches y = 0.
        assert!(o.run.max_line_deviation < 1e-3, "tip left the line by {}", o.run.max_line_deviation);
        assert!(o.run.final_error < 1e-3, "final tip error {}", o.run.final_error);
        let tip = o.run.tip.last().unwrap();
        assert!(tip[1].abs() < 1e-3);
    }
    // The start is the seed's (x0, y0) ≈ (1.69, 1.39).
    assert!((off.run.tip[0][0] - 1.685).abs() < 1e-3 && (off.run.tip[0][1] - 1.390).abs() < 1e-3);
    // Joint speeds stay within the URDF limit (6 rad/s) even when the null space works hard.
    assert!(on.run.max_joint_speed <= 6.0 + 1e-9);
}

#[test]
fn singularity_is_crossed_by_min_norm_and_kept_away_by_the_manipulability_gradient() {
    let model = embedded("planar3r").unwrap();
    // Start point from the angles: FK of [180°, −170°, −10°] is (0.285, 0.174), not the seed's (0.28, 0.27).
    let mut kin = KinematicsData::new(&model);
    forward_kinematics(&model, &mut kin, &deg(SINGULARITY_START_DEG));
    assert!((kin.tip.pos.x - 0.2849).abs() < 1e-3 && (kin.tip.pos.y - 0.1736).abs() < 1e-3, "{:?}", kin.tip.pos);

    let off = singularity_example(&model, 0.0, POSE_GAIN, RATE);
    assert!(off.crossed_fold, "Kp = 0 should fold the arm through q2 = ±180°");
    assert!(off.min_abs_sin_q2 < 0.01, "min |sin q2| = {}", off.min_abs_sin_q2);
    let on = singularity_example(&model, 20.0, POSE_GAIN, RATE);
    assert!(!on.crossed_fold, "Kp = 20 must keep the arm off the fold");
    assert!(on.min_abs_sin_q2 > 0.15, "min |sin q2| = {}", on.min_abs_sin_q2);
    assert!(on.min_w > 1.5 * off.min_w, "w kept higher: {} vs {}", on.min_w, off.min_w);
    for s in [&off, &on] {
        assert!(s.run.max_line_deviation < 1e-3, "tip left the line by {}", s.run.max_line_deviation);
        assert!(s.run.final_error < 1e-3);
    }
}

#[test]
fn open_loop_seed_law_drifts_and_closed_loop_removes_it() {
    let model = embedded("planar3r").unwrap();
    let open = obstacle_example(&model, 0.0, 0.0, RATE);
    let closed = obstacle_example(&model, 0.0, POSE_GAIN, RATE);
    assert!(
        open.run.max_line_deviation > 5.0 * closed.run.max_line_deviation,
        "{} vs {}",
        open.run.max_line_deviation,
        closed.run.max_line_deviation
    );
}

#[test]
fn as_printed_the_seeds_h_clears_the_obstacle_only_when_read_on_degrees() {
    // Seed 000's own law: open loop (no Kp on the tip error), its cubic, H = 0.2·I. In radians
    // (683 of 1001 steps colliding, as with H = 0: 685) it is too weak; applied to the error in
    // degrees with q̇ in rad/s (H = 0.2·180/π = 11.46/s) it clears the obstacle (0 steps, 0.171 m),
    // with the tip off its line by 3.2 mm (the joints at their 5 rad/s limit, open loop).
    let model = embedded("planar3r").unwrap();
    let radians = obstacle_example(&model, 0.2, 0.0, RATE);
    let degrees = obstacle_example(&model, 0.2f64.to_degrees(), 0.0, RATE);
    let none = obstacle_example(&model, 0.0, 0.0, RATE);
    println!(
        "colliding steps: H = 0 {}, 0.2 {}, 0.2 on degrees {}; clearance {:.3} m; off the line {:.2} mm",
        none.colliding_steps,
        radians.colliding_steps,
        degrees.colliding_steps,
        degrees.min_clearance,
        degrees.run.max_line_deviation * 1e3
    );
    assert!(radians.colliding_steps > 600 && none.colliding_steps > 600);
    assert_eq!(degrees.colliding_steps, 0, "H = 0.2 on degrees should clear the obstacle");
    assert!(degrees.min_clearance > 0.1);
    // Open loop, the saturated joints leave the line: 3.2 mm, against 0.34 mm closed loop.
    assert!(degrees.run.max_line_deviation > 1e-3 && degrees.run.max_line_deviation < 1e-2);
    // Example B as printed (open loop, K_P = 20 on ∂w/∂q) keeps the arm off the fold.
    let b = singularity_example(&model, 20.0, 0.0, RATE);
    assert!(!b.crossed_fold && b.min_abs_sin_q2 > 0.15, "min |sin q2| {}", b.min_abs_sin_q2);
    assert!(singularity_example(&model, 0.0, 0.0, RATE).crossed_fold);
}
