//! The servo's task-space laws of seed 000 §5.4 on the VP6242's DC-motor plant (`common::table`):
//! stiffness control pressing its reference into a table, and the full impedance law yielding to
//! a push as M*, D*, K* prescribe. Judged from the plant's joints and wrist sensor.

use manipulator_core::force::{ImpedanceGains, ImpedanceLaw};
use manipulator_core::joint_control::{CartesianGains, ControlLaw};
use manipulator_core::plant::DcMotorConfig;
use manipulator_core::redundancy::CartesianReference;
use manipulator_core::task::{TaskKind, TaskSpace};
use node_logic::kinematic_controller::StampedReference;

mod common;

use common::table::{tip, Rig, GAP};

const K_STAR: f64 = 1000.0;

fn law(law: ControlLaw, mass: [f64; 6], damping: [f64; 6], stiffness: [f64; 6]) -> impl FnOnce(&mut DcMotorConfig) {
    with_force_gain(law, ImpedanceLaw::Full, mass, damping, stiffness, [1.0; 6])
}

fn with_force_gain(
    law: ControlLaw,
    impedance: ImpedanceLaw,
    mass: [f64; 6],
    damping: [f64; 6],
    stiffness: [f64; 6],
    force_gain: [f64; 6],
) -> impl FnOnce(&mut DcMotorConfig) {
    move |c| {
        c.law = law;
        let gains = ImpedanceGains::diagonal(&mass, &damping, &stiffness, &force_gain).unwrap();
        c.cartesian = Some(CartesianGains { task: TaskSpace::of_kind(TaskKind::Pose), gains, impedance });
    }
}

/// Pushes the tool with `push` N along +y of the base for `seconds` from rest; returns the
/// samples (t, Δy) from the push's start.
fn push_y(rig: &mut Rig, push: f64, seconds: f64) -> Vec<(f64, f64)> {
    use node_logic::joint_servo::ExternalWrench;
    for _ in 0..300 {
        rig.step(None, None);
    }
    let p0 = tip(&rig.model, &rig.q).pos;
    let t0 = rig.t;
    let mut ys = Vec::new();
    while rig.t < t0 + seconds {
        let w = ExternalWrench { wrench: [0.0, push, 0.0, 0.0, 0.0, 0.0].into(), in_tool_frame: false };
        rig.servo.push_external_wrench(rig.t, w).unwrap();
        rig.step(None, None);
        ys.push((rig.t - t0, tip(&rig.model, &rig.q).pos.y - p0.y));
    }
    ys
}

#[test]
fn stiffness_control_presses_its_reference_into_a_wall_with_k_star_times_the_penetration() {
    // K* 1000 N/m on the translations (50 N·m/rad on the rotations), D* 100 N·s/m; the table
    // 2e5 N/m, 5 mm under the tool.
    let k_table = 2e5;
    let stiffness = law(
        ControlLaw::Stiffness,
        [1.0; 6],
        [100.0, 100.0, 100.0, 2.0, 2.0, 2.0],
        [K_STAR, K_STAR, K_STAR, 50.0, 50.0, 50.0],
    );
    let mut rig = Rig::new(stiffness, Some(k_table));
    for _ in 0..300 {
        rig.step(None, None);
    }
    let start = tip(&rig.model, &rig.q);
    let free_error = (start.pos - tip(&rig.model, &common::table::Q0).pos).norm();
    // The reference goes down 15 mm in 1.5 s (a quintic): 10 mm into the table.
    let depth = 0.01;
    let t0 = rig.t;
    while rig.t < t0 + 4.0 {
        let s = ((rig.t - t0) / 1.5).clamp(0.0, 1.0);
        let mut pose = start;
        pose.pos.z -= (GAP + depth) * (10.0 * s.powi(3) - 15.0 * s.powi(4) + 6.0 * s.powi(5));
        let v = -(GAP + depth) * (30.0 * s.powi(2) - 60.0 * s.powi(3) + 30.0 * s.powi(4)) / 1.5;
        let r = CartesianReference { pose, twist: [0.0, 0.0, v, 0.0, 0.0, 0.0].into() };
        rig.step(
            Some(StampedReference {
                reference: r,
                stamp: (1, 0),
                goal_id: 1,
                accel: nalgebra::Vector6::zeros(),
                age: 0.0,
            }),
            None,
        );
    }
    let f = rig.pressing();
    let series = K_STAR * k_table / (K_STAR + k_table) * depth;
    let at = tip(&rig.model, &rig.q);
    println!(
        "at rest before: {:.3} mm from the start; pressing {f:.4} N: K*·d = {:.4} N ({:+.2} %), K*·k/(K* + k)·d = {series:.4} N ({:+.3} %); tool {:.4} mm into the table",
        free_error * 1e3,
        K_STAR * depth,
        100.0 * (f / (K_STAR * depth) - 1.0),
        100.0 * (f / series - 1.0),
        (start.pos.z - GAP - at.pos.z) * 1e3
    );
    // The issue: K*·(the reference's penetration) within 2 %; the springs in series exactly.
    assert!((f - K_STAR * depth).abs() < 0.02 * K_STAR * depth, "pressing {f} N");
    assert!((f - series).abs() < 1e-3 * series, "pressing {f} N against {series} N in series");
}

#[test]
fn the_impedance_law_yields_to_a_push_as_m_d_k_star_prescribe() {
    // M* 2 kg, K* 500 N/m, critically damped (D* = 2·√(K*·M*)) on the translations; stiff
    // rotations. A 5 N push along +y in free space for 2 s: the tool gives F/K* = 10 mm along
    // the critically damped step, 2 % settled at ω·t = 5.8335, ω = √(K*/M*).
    let (m, k): (f64, f64) = (2.0, 500.0);
    let d = 2.0 * (k * m).sqrt();
    let impedance =
        law(ControlLaw::Impedance, [m, m, m, 0.05, 0.05, 0.05], [d, d, d, 2.0, 2.0, 2.0], [k, k, k, 50.0, 50.0, 50.0]);
    let mut rig = Rig::new(impedance, None);
    let push = 5.0;
    let ys: Vec<(f64, f64, f64)> = push_y(&mut rig, push, 2.0).into_iter().map(|(t, y)| (t, y, 0.0)).collect();
    let expected = push / k;
    let (_, y_end, _) = *ys.last().unwrap();
    let peak = ys.iter().map(|s| s.1).fold(f64::MIN, f64::max);
    let last_out = ys.iter().filter(|s| (s.1 - y_end).abs() > 0.02 * expected).map(|s| s.0).fold(0.0, f64::max);
    let predicted = 5.8335 / (k / m).sqrt();
    // The closed form of the critically damped step, against every sample.
    let w = (k / m).sqrt();
    let worst =
        ys.iter().map(|s| (s.1 - expected * (1.0 - (-w * s.0).exp() * (1.0 + w * s.0))).abs()).fold(0.0, f64::max);
    println!(
        "impedance: y {:.4} mm (F/K* {:.1} mm, {:+.2} %), peak {:.4} mm, 2 % settled after {last_out:.4} s (predicted {predicted:.4} s, {:+.1} %), largest departure from the closed form {:.4} mm",
        y_end * 1e3,
        expected * 1e3,
        100.0 * (y_end / expected - 1.0),
        peak * 1e3,
        100.0 * (last_out / predicted - 1.0),
        worst * 1e3
    );
    assert!((y_end - expected).abs() < 0.02 * expected, "yielded {y_end} m");
    assert!(peak < 1.02 * expected, "overshoot {peak}");
    assert!((last_out - predicted).abs() < 0.05 * predicted, "settled after {last_out} s");
    // Measured 0.05 mm (the push reaches the plant a cycle after the law's sample, and La).
    assert!(worst < 2e-4, "{worst} m from the closed form");
}

#[test]
fn the_simplified_and_low_speed_laws_yield_k_fd_times_f_over_k_star() {
    // Without M* the impedance law is the seed's simplified law M_X·ë + D*·ė + K*·e = K_fd·F,
    // and the stiffness law with K_fd is the low-speed law: at rest both give K_fd·F/K*. M_X
    // here carries the drives' rotor inertias (tens of kg at the tool), so D* is large.
    let (k, kfd, push): (f64, f64, f64) = (500.0, 0.5, 5.0);
    for (law, imp) in [(ControlLaw::Impedance, ImpedanceLaw::Simplified), (ControlLaw::Stiffness, ImpedanceLaw::Full)] {
        let l = with_force_gain(
            law,
            imp,
            [1.0; 6],
            [60.0, 60.0, 60.0, 2.0, 2.0, 2.0],
            [k, k, k, 50.0, 50.0, 50.0],
            [kfd; 6],
        );
        let mut rig = Rig::new(l, None);
        let ys = push_y(&mut rig, push, 4.0);
        let y = ys.last().unwrap().1;
        let expected = kfd * push / k;
        println!(
            "{law:?}: yielded {:.4} mm, K_fd·F/K* = {:.4} mm ({:+.2} %)",
            y * 1e3,
            expected * 1e3,
            100.0 * (y / expected - 1.0)
        );
        assert!((y - expected).abs() < 0.02 * expected, "{law:?}: yielded {y} m");
    }
}
