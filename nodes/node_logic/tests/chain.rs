//! The chain generator → controller → servo on the DC-motor plant in one process (each hop one
//! cycle late, as over DDS): the seed's obstacle example judged from the plant's measured state,
//! with and without the controller stalling (the processes' tests judge the real ones).

use manipulator_core::actuator::actuator_limits;
use manipulator_core::kinematics::KinematicsData;
use manipulator_core::planning::MotionLimits;
use manipulator_core::redundancy::{RedundancyResolver, Regularisation, ResolverConfig, SecondaryTask};
use manipulator_core::robots::embedded;
use manipulator_core::seed_examples::{
    deg, obstacle_geometry, OBSTACLE_NULL_TARGET_DEG, OBSTACLE_START_DEG, PENETRATION_TOLERANCE,
};
use manipulator_core::spatial::Frame;
use manipulator_core::task::{TaskKind, TaskSpace};
use nalgebra::Vector3;
use node_logic::kinematic_controller::AccelerationLaw;
use node_logic::trajectory_generator::{GoalRequest, GoalTarget};
use node_logic::types::GoalState;

mod common;
use common::chain::{dc_motor_plant, planar3r_motor, run_goal, ChainOptions, Pauses};

/// The seed's vertical line x = x0 of the obstacle example (the start's tip x).
const LINE_X: f64 = 1.685086;

/// The controller of the scenarios, with the acceleration bound the motors can keep (the
/// configured 50 rad/s² where they can keep more).
fn obstacle_config(null_space: bool) -> ResolverConfig {
    let model = embedded("planar3r").unwrap();
    let limits = actuator_limits(&model, &[planar3r_motor(); 3]);
    let mut c = ResolverConfig::new(TaskSpace::of_kind(TaskKind::PlanarPosition));
    c.pose_gain = 20.0;
    c.regularisation = Regularisation { delta0: 0.001, w0: 0.05 };
    c.max_acceleration = limits.iter().map(|l| l.acceleration.min(50.0)).collect();
    if null_space {
        c.secondary = vec![SecondaryTask::JointPosition { gain: vec![10.0; 3] }];
    }
    c
}

/// A pose goal for the planar 3R's tip at `pos`, in `duration` s (0: from the limits).
fn planar_goal(pos: Vector3<f64>, duration: f64) -> GoalRequest {
    GoalRequest {
        stamp: (0, 0),
        tag: 0,
        target: GoalTarget::Pose {
            frame_id: String::new(),
            pose: Ok(Frame { pos, ..Frame::identity() }),
            joint_space: false,
        },
        duration,
        reachability: None,
    }
}

/// config/scenarios/seed_obstacle_{nullspace,minnorm}.yaml through the chain.
fn obstacle_run(null_space: bool, options: ChainOptions) -> (common::chain::Run, f64, usize) {
    let model = embedded("planar3r").unwrap();
    let plant = dc_motor_plant(3, planar3r_motor());
    let limits = MotionLimits { max_linear_speed: 3.0, max_linear_acceleration: 10.0, ..Default::default() };
    let goal = planar_goal(Vector3::new(LINE_X, 0.0, 0.0), 1.0);
    let mut r = RedundancyResolver::new(&model, obstacle_config(null_space)).unwrap();
    if null_space {
        r.set_secondary_target(0, &deg(OBSTACLE_NULL_TARGET_DEG), &[0.0; 3]).unwrap();
    }
    let run = run_goal(&model, r, limits, &plant, &deg(OBSTACLE_START_DEG), goal, options);
    let deviation = run.samples.iter().map(|s| (s.tip[0] - LINE_X).abs()).fold(0.0, f64::max);
    let mut kin = KinematicsData::new(&model);
    let inside =
        run.samples.iter().filter(|s| obstacle_geometry(&model, &mut kin, &s.q).0 > PENETRATION_TOLERANCE).count();
    (run, deviation, inside)
}

#[test]
fn the_obstacle_example_keeps_the_tip_on_its_line_with_every_joint_within_its_speed() {
    let model = embedded("planar3r").unwrap();
    for stall_every in [None, Some(101), Some(37)] {
        let options = ChainOptions {
            controller_stall_every: stall_every,
            controller_pauses: None,
            time_limit: 6.0,
            ..Default::default()
        };
        for null_space in [true, false] {
            let (run, deviation, inside) = obstacle_run(null_space, options);
            let speed = run.worst_speed_ratio(&model);
            println!(
                "null space {null_space}, controller stalls every {stall_every:?} cycles: {:?} at {:.3} s, tip within {:.2} mm of the line, fastest joint at {:.3} of its limit, {inside} samples in the obstacle",
                run.end,
                run.end_time,
                deviation * 1e3,
                speed
            );
            assert_eq!(run.end, GoalState::Reached, "{}", run.reason);
            // Measured 0.64–1.0 mm (the servo's lag on the DC-motor plant; q* itself stays
            // within 0.55 mm): 2 mm is the bound.
            assert!(deviation < 2e-3, "tip {:.2} mm off its line", deviation * 1e3);
            // The reference keeps 97 % of the URDF speed (TRACKING_MARGIN): measured at most 0.991.
            assert!(speed <= 1.0, "a joint at {speed:.3} of its URDF speed limit");
            if null_space {
                assert_eq!(inside, 0, "a link entered the obstacle");
            } else {
                assert!(inside > 100, "the seed's contrast: without the null-space task the arm enters it");
            }
        }
    }
}

#[test]
fn a_line_too_fast_for_the_joints_is_slowed_in_time_and_stays_on_its_path() {
    // The seed's 1.39 m line in 0.2 s: a peak tip speed of 13 m/s (1.875·d/T) needs joint
    // speeds far over the 5 rad/s limits; the generator follows the controller's time scale.
    let model = embedded("planar3r").unwrap();
    let plant = dc_motor_plant(3, planar3r_motor());
    let limits = MotionLimits { max_linear_speed: 20.0, max_linear_acceleration: 500.0, ..Default::default() };
    let goal = planar_goal(Vector3::new(LINE_X, 0.0, 0.0), 0.2);
    let r = RedundancyResolver::new(&model, obstacle_config(false)).unwrap();
    let options =
        ChainOptions { controller_stall_every: None, controller_pauses: None, time_limit: 8.0, ..Default::default() };
    let run = run_goal(&model, r, limits, &plant, &deg(OBSTACLE_START_DEG), goal, options);
    let deviation = run.samples.iter().map(|s| (s.tip[0] - LINE_X).abs()).fold(0.0, f64::max);
    let speed = run.worst_speed_ratio(&model);
    let dev_ref = run.samples.iter().map(|s| (s.tip_ref[0] - LINE_X).abs()).fold(0.0, f64::max);
    let saturated = run.saturated_samples(48.0);
    println!("q* within {:.2} mm of the line, {saturated} samples at the voltage limit", dev_ref * 1e3);
    println!(
        "0.2 s line: {:?} after {:.3} s, slowest time scale {:.3}, tip within {:.2} mm of the line, fastest joint at {speed:.3} of its limit",
        run.end,
        run.end_time,
        run.slowest,
        deviation * 1e3
    );
    assert_eq!(run.end, GoalState::Reached, "{}", run.reason);
    // Measured: slowed to 0.012 (the reference waits for the arm while it accelerates at the
    // 9.3 rad/s² joint 1's motor allows), arrival 0.54 s against the planned 0.2 s.
    assert!(run.slowest < 0.5 && run.end_time > 0.4, "the motion was not slowed: {} {}", run.slowest, run.end_time);
    assert!(deviation < 2e-3, "tip {:.2} mm off its line", deviation * 1e3);
    assert!(speed <= 1.0, "a joint at {speed:.3} of its URDF speed limit");
    // Within the motors' acceleration the servo is almost never at its voltage limit (2
    // samples measured; 180 when the acceleration bound was dropped on every infeasible cycle).
    assert!(saturated < 20, "{saturated} samples at the voltage limit");
}

/// tests/e2e/faults.rs's line of config/planar3r.yaml, (1.2, 1.2) in 1.5 s from the seed's start,
/// with the controller paused three times for `cycles` cycles from cycle `first`: the largest
/// distance of the measured tip from the segment between its first and last sample, and the run.
fn line_with_controller_pauses(cycles: u64, first: u64) -> (f64, common::chain::Run) {
    let model = embedded("planar3r").unwrap();
    let plant = dc_motor_plant(3, planar3r_motor());
    let limits = MotionLimits { max_linear_speed: 1.0, max_linear_acceleration: 3.0, ..Default::default() };
    let goal = planar_goal(Vector3::new(1.2, 1.2, 0.0), 1.5);
    let r = RedundancyResolver::new(&model, obstacle_config(false)).unwrap();
    let pauses = Pauses { first, every: 350 + cycles, count: 3, cycles };
    let options = ChainOptions {
        controller_stall_every: None,
        controller_pauses: Some(pauses),
        time_limit: 6.0,
        ..Default::default()
    };
    let run = run_goal(&model, r, limits, &plant, &deg(OBSTACLE_START_DEG), goal, options);
    let (a, b) = (run.samples[0].tip, run.samples.last().unwrap().tip);
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let off = |s: &common::chain::Sample| (((s.tip[0] - a[0]) * dy - (s.tip[1] - a[1]) * dx) / dx.hypot(dy)).abs();
    (run.samples.iter().map(off).fold(0.0, f64::max), run)
}

#[test]
fn a_paused_controller_takes_the_sample_that_waited_by_its_stamp_and_the_tip_stays_on_its_line() {
    // After a pause the controller's first cycle can find the sample that reached its reader
    // just before the stop, as old as the pause; the newest comes a cycle later. Measured over
    // pauses at 10 phases of the motion: 15 ms 0.019–0.021 mm, 40 ms 0.056–0.072 mm (slowest
    // time scale 0.973); with a 40 ms sample counted as fresh (its age believed only up to 25
    // ms) 0.24–0.34 mm and 0.89, as in the process test. Bounds about three times the largest.
    for (cycles, bound) in [(15, 0.06e-3), (40, 0.2e-3)] {
        for first in (100..500).step_by(40) {
            let (off, run) = line_with_controller_pauses(cycles, first);
            println!("{cycles} ms pauses from cycle {first}: {:?}, slowest time scale {:.3}, tip within {:.3} mm of the line", run.end, run.slowest, off * 1e3);
            assert_eq!(run.end, GoalState::Reached, "{}", run.reason);
            assert!(
                off < bound,
                "{cycles} ms pauses from cycle {first}: the tip {:.3} mm off its line (bound {} mm)",
                off * 1e3,
                bound * 1e3
            );
        }
    }
}

#[test]
fn the_computed_acceleration_against_the_difference_of_dq_on_a_fast_line() {
    // Issue 37 item 5: the servo takes q̈* as feedforward; the controller makes it as the change
    // of q̇* over the cycle, or by seed 000's computed acceleration J⁺·(V̇ − J̇·q̇*). The seed's
    // line (1.39 m in 1 s, minimum norm) and the same in 0.85 s, on the DC-motor plant.
    let model = embedded("planar3r").unwrap();
    let plant = dc_motor_plant(3, planar3r_motor());
    let limits = MotionLimits { max_linear_speed: 5.0, max_linear_acceleration: 20.0, ..Default::default() };
    for duration in [1.0, 0.85] {
        let mut result = Vec::new();
        for acceleration in [AccelerationLaw::Difference, AccelerationLaw::Computed] {
            let r = RedundancyResolver::new(&model, obstacle_config(false)).unwrap();
            let goal = planar_goal(Vector3::new(LINE_X, 0.0, 0.0), duration);
            let options = ChainOptions { time_limit: 6.0, acceleration, ..Default::default() };
            let run = run_goal(&model, r, limits, &plant, &deg(OBSTACLE_START_DEG), goal, options);
            assert_eq!(run.end, GoalState::Reached, "{acceleration:?}: {}", run.reason);
            let off_line = run.samples.iter().map(|s| (s.tip[0] - LINE_X).abs()).fold(0.0, f64::max);
            let lag = run
                .samples
                .iter()
                .map(|s| s.tip.iter().zip(&s.tip_ref).map(|(a, b)| (a - b).powi(2)).sum::<f64>().sqrt())
                .fold(0.0, f64::max);
            println!(
                "{duration} s line, {acceleration:?}: tip within {:.3} mm of the line, at most {:.3} mm from q*'s tip, slowest {:.3}",
                off_line * 1e3,
                lag * 1e3,
                run.slowest
            );
            result.push((off_line, lag));
        }
        let ((d_line, d_lag), (c_line, c_lag)) = (result[0], result[1]);
        println!(
            "{duration} s: computed against difference: off the line x{:.2}, behind q* x{:.2}",
            c_line / d_line,
            c_lag / d_lag
        );
        // Measured (deterministic, fake clock): off the line 0.249 against 0.276 mm (1 s) and
        // 0.336 against 0.375 mm (0.85 s), x0.90 both; behind q* x1.00 and x0.99. The
        // difference is a backward one, half a cycle late; the computed law is the instant's.
        assert!(c_line < 0.95 * d_line, "{duration} s: computed {c_line} against difference {d_line} off the line");
        assert!((c_lag / d_lag - 1.0).abs() < 0.03, "{duration} s: behind q* x{}", c_lag / d_lag);
    }
}

#[test]
fn a_controller_paused_past_the_servos_timeout_restarts_where_the_arm_rests_on_its_line() {
    // Past the servo's command_timeout (50 ms) the servo has braked along the path. The
    // controller (late_restart 50 ms) sends nothing until the arm is at rest, restarts q* there
    // and the pose error brings the tip on along the line. Measured over 10 phases: 55, 60 and
    // 90 ms 0.337–0.342 mm, 150 ms 0.847 mm. Before, q* resumed where it had got to and the servo
    // pursued it in joint space: 1.37, 2.14, 9.35 and 32.5 mm. Bounds about three times those
    // measured.
    for (cycles, bound) in [(55, 1.0e-3), (60, 1.0e-3), (90, 1.0e-3), (150, 2.5e-3)] {
        let (mut best, mut worst) = (f64::INFINITY, 0.0f64);
        for first in (100..500).step_by(40) {
            let (off, run) = line_with_controller_pauses(cycles, first);
            assert_eq!(run.end, GoalState::Reached, "{cycles} ms pauses from cycle {first}: {}", run.reason);
            (best, worst) = (best.min(off), worst.max(off));
        }
        println!("{cycles} ms pauses: the tip within {:.3}–{:.3} mm of the line", best * 1e3, worst * 1e3);
        assert!(
            worst < bound,
            "{cycles} ms pauses: the tip {:.3} mm off its line (bound {} mm)",
            worst * 1e3,
            bound * 1e3
        );
    }
}
