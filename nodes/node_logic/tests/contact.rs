//! The servo's contact world and wrist sensor on a fake clock, with the core's DC-motor plant of
//! the planar 3R: a wall the held tool is pressed into, an external push on the tool in free
//! space, and what the sensor reports of both.

use manipulator_core::contact::{ContactBox, ContactPlane, ContactWorld};
use manipulator_core::kinematics::{fk_and_jacobian, KinematicsData};
use manipulator_core::plant::PlantConfig;
use manipulator_core::robots::embedded;
use manipulator_core::spatial::{angular, linear};
use manipulator_core::{RobotModel, Wrench};
use nalgebra::{Matrix3, Vector3};
use node_logic::joint_servo::{ExternalWrench, JointCommand, JointServo};

mod common;

const DT: f64 = 1e-3;
const Q0: [f64; 3] = [0.3, 0.9, 0.6];

fn servo(contact: ContactWorld) -> (RobotModel, JointServo) {
    let model = embedded("planar3r").unwrap();
    let mut plant = common::chain::dc_motor_plant(3, common::chain::planar3r_motor());
    if let PlantConfig::DcMotor(c) = &mut plant {
        c.contact = contact;
    }
    let (s, _) = JointServo::new(&model, common::chain::servo_params(), &plant, &Q0).unwrap();
    (model, s)
}

fn hold() -> Option<Result<JointCommand, String>> {
    Some(Ok(JointCommand { position: Q0.to_vec(), velocity: vec![0.0; 3], acceleration: vec![0.0; 3], age: 0.0 }))
}

fn tip(model: &RobotModel, q: &[f64]) -> (Vector3<f64>, Matrix3<f64>, KinematicsData) {
    let mut k = KinematicsData::new(model);
    fk_and_jacobian(model, &mut k, q);
    (k.tip.pos, k.tip.rot, k)
}

/// The sensor's tool-frame reading back in the base frame.
fn in_base(rot: &Matrix3<f64>, w: &Wrench) -> ([f64; 3], [f64; 3]) {
    let (f, m) = (rot * linear(w), rot * angular(w));
    ([f.x, f.y, f.z], [m.x, m.y, m.z])
}

#[test]
fn a_held_tool_pressed_into_a_wall_is_balanced_by_the_drives_through_the_jacobian() {
    let model = embedded("planar3r").unwrap();
    let (p0, _, _) = tip(&model, &Q0);
    // The wall's solid lies beyond x = p0.x − 5 mm: the held tool starts 5 mm inside it.
    let k = 2e4;
    let wall =
        ContactPlane::new(p0 - Vector3::new(0.005, 0.0, 0.0), Vector3::new(-1.0, 0.0, 0.0), k, 200.0, 0.0).unwrap();
    let (model, mut s) = servo(ContactWorld { planes: vec![wall], ..Default::default() });
    let mut last = None;
    for c in 0..1500 {
        let out = s.step(c as f64 * DT, hold());
        last = Some((out.position.to_vec(), out.velocity.to_vec(), out.effort.to_vec(), out.wrench.unwrap()));
    }
    let (q, qd, effort, w) = last.unwrap();
    assert!(qd.iter().all(|v| v.abs() < 1e-4), "not at rest: q̇ {qd:?}");
    let (p, rot, kin) = tip(&model, &q);
    let depth = wall.penetration(&p);
    let (f, m) = in_base(&rot, &w);
    println!("wall: penetration {:.3} mm, sensed force ({:.3}, {:.3}, {:.3}) N", depth * 1e3, f[0], f[1], f[2]);
    // The position loop gave way a little, not all: the tool stays in the wall.
    assert!(depth > 0.0 && depth < 0.005, "penetration {depth}");
    // The sensor reads the spring: k·d along the normal, nothing else.
    assert!((f[0] + k * depth).abs() < 1e-6 * k * depth && f[1].abs() < 1e-9 && m.iter().all(|v| v.abs() < 1e-12));
    // At rest the drives' torques hold the wall's push: τ_drive + Jᵀ·F = g(q) = 0 (the planar
    // arm's gravity is along its joint axes and does no work).
    for (c, e) in effort.iter().enumerate() {
        let jtf: f64 = (0..3).map(|r| kin.jacobian[(r, c)] * f[r]).sum();
        assert!((e + jtf).abs() < 1e-3 * jtf.abs().max(1.0), "joint {c}: drive {e:.4} N·m against Jᵀ·F {jtf:.4}");
    }
}

#[test]
fn an_external_push_moves_the_tool_along_it_for_its_duration_and_the_sensor_reads_it() {
    let (model, mut s) = servo(ContactWorld::default());
    let (p0, rot0, _) = tip(&model, &Q0);
    for c in 0..50 {
        s.step(c as f64 * DT, hold());
    }
    let push = Wrench::new(0.0, 5.0, 0.0, 0.0, 0.0, 0.0);
    s.push_external_wrench(0.05, ExternalWrench { wrench: push, in_tool_frame: false }).unwrap();
    let mut peak = Vector3::zeros();
    let mut sensed_during = None;
    let mut sensed_after = None;
    for c in 50..1500 {
        let out = s.step(c as f64 * DT, hold());
        let w = out.wrench.unwrap();
        let q = out.position.to_vec();
        let (p, rot, _) = tip(&model, &q);
        if (p - p0).norm() > peak.norm() {
            peak = p - p0;
        }
        if c == 100 {
            sensed_during = Some(in_base(&rot, &w));
        }
        if c == 200 {
            sensed_after = Some(w);
        }
    }
    let (f, _) = sensed_during.unwrap();
    assert!((f[1] - 5.0).abs() < 1e-12 && f[0].abs() < 1e-12, "during the push the sensor read {f:?}");
    assert_eq!(sensed_after.unwrap(), Wrench::zeros(), "the push lasts external_wrench_duration (0.1 s)");
    println!("push: largest tip displacement ({:.3}, {:.3}) mm", peak.x * 1e3, peak.y * 1e3);
    // A position loop is stiffer in some directions than in others (its compliance is
    // (J·M⁻¹·Jᵀ)/KP, not isotropic), so the tool yields with positive work F·Δp, not parallel.
    assert!(peak.y * 5.0 > 5.0 * 1e-4, "the tool did not yield to the push: {peak:?}");
    // The position loop brings it back once the push is over.
    let q = s.plant().positions().to_vec();
    let (p, _, _) = tip(&model, &q);
    assert!((p - p0).norm() < 1e-5, "not back after the push: {:.2e} m", (p - p0).norm());
    // A push given in the tool frame is the same push.
    let (_, mut s2) = servo(ContactWorld::default());
    s2.step(0.0, hold());
    let f_tool = rot0.transpose() * Vector3::new(0.0, 5.0, 0.0);
    s2.push_external_wrench(
        0.0,
        ExternalWrench { wrench: [f_tool.x, f_tool.y, f_tool.z, 0.0, 0.0, 0.0].into(), in_tool_frame: true },
    )
    .unwrap();
    let out = s2.step(DT, hold());
    let w = out.wrench.unwrap();
    let q = out.position.to_vec();
    let (_, rot, _) = tip(&model, &q);
    let (f, _) = in_base(&rot, &w);
    assert!((f[1] - 5.0).abs() < 1e-6 && f[0].abs() < 1e-6, "tool-frame push sensed as {f:?}");
}

#[test]
fn a_non_finite_push_is_refused_and_moves_nothing() {
    let (_, mut s) = servo(ContactWorld::default());
    for c in 0..20 {
        s.step(c as f64 * DT, hold());
    }
    let before = s.plant().positions().to_vec();
    let err = s.push_external_wrench(
        0.02,
        ExternalWrench { wrench: [f64::NAN, 0.0, 0.0, 0.0, 0.0, 0.0].into(), in_tool_frame: false },
    );
    assert!(err.unwrap_err().contains("not finite"));
    for c in 20..200 {
        let out = s.step(c as f64 * DT, hold());
        assert_eq!(out.wrench.unwrap(), Wrench::zeros());
    }
    let after = s.plant().positions().to_vec();
    let moved = before.iter().zip(&after).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    assert!(moved < 1e-9, "moved {moved:.2e} rad");
}

#[test]
fn contact_surfaces_are_checked_and_push_only() {
    assert!(ContactPlane::new(Vector3::zeros(), Vector3::zeros(), 1e4, 0.0, 0.0).is_err());
    assert!(ContactPlane::new(Vector3::zeros(), Vector3::z(), 0.0, 0.0, 0.0).is_err());
    assert!(ContactPlane::new(Vector3::zeros(), Vector3::z(), 1e4, -1.0, 0.0).is_err());
    assert!(ContactPlane::new(Vector3::zeros(), Vector3::z(), 1e4, 0.0, -0.1).is_err());
    assert!(ContactPlane::new(Vector3::new(f64::NAN, 0.0, 0.0), Vector3::z(), 1e4, 0.0, 0.0).is_err());
    let table = ContactPlane::new(Vector3::zeros(), Vector3::new(0.0, 0.0, 2.0), 1e4, 100.0, 0.5).unwrap();
    assert_eq!(table.normal, Vector3::z());
    // Above the table: nothing. 2 mm in, at rest: k·d up.
    assert_eq!(table.force(&Vector3::new(0.0, 0.0, 0.001), &Vector3::zeros()), Vector3::zeros());
    let f = table.force(&Vector3::new(0.0, 0.0, -0.002), &Vector3::zeros());
    assert!((f - Vector3::new(0.0, 0.0, 20.0)).norm() < 1e-12);
    // Leaving fast: the damper would pull, the surface does not.
    assert_eq!(table.force(&Vector3::new(0.0, 0.0, -0.002), &Vector3::new(0.0, 0.0, 1.0)).z, 0.0);
    // Sliding at 0.1 m/s along x: friction μ·f_n against the slip (to the regularisation).
    let f = table.force(&Vector3::new(0.0, 0.0, -0.002), &Vector3::new(0.1, 0.0, 0.0));
    assert!((f.x + 0.5 * 20.0).abs() < 0.5 * 20.0 * 1e-4 && (f.z - 20.0).abs() < 1e-12, "{f:?}");
    let world = ContactWorld { planes: vec![table], ..Default::default() };
    assert_eq!(
        world.wrench(&Vector3::new(0.0, 0.0, -0.002), &Vector3::zeros()),
        Wrench::new(0.0, 0.0, 20.0, 0.0, 0.0, 0.0)
    );
}

#[test]
fn a_box_pushes_out_through_its_nearest_face_and_a_turned_box_makes_a_slope() {
    let bad = |c: Vector3<f64>, r: Matrix3<f64>, size: Vector3<f64>, k: f64| ContactBox::new(c, r, size, k, 0.0, 0.0);
    assert!(bad(Vector3::zeros(), Matrix3::identity(), Vector3::new(0.1, 0.0, 0.1), 1e4).is_err());
    assert!(bad(Vector3::zeros(), Matrix3::identity() * 2.0, Vector3::repeat(0.1), 1e4).is_err());
    assert!(bad(Vector3::zeros(), Matrix3::identity(), Vector3::repeat(0.1), 0.0).is_err());
    assert!(bad(Vector3::new(f64::NAN, 0.0, 0.0), Matrix3::identity(), Vector3::repeat(0.1), 1e4).is_err());
    // A 10 cm cube at the origin, 1e4 N/m: 2 mm under its top face, up by k·d; 2 mm inside its
    // +x face near that face, out along +x; outside, nothing.
    let cube = ContactBox::new(Vector3::zeros(), Matrix3::identity(), Vector3::repeat(0.1), 1e4, 0.0, 0.0).unwrap();
    let f = cube.force(&Vector3::new(0.01, -0.02, 0.048), &Vector3::zeros());
    assert!((f - Vector3::new(0.0, 0.0, 20.0)).norm() < 1e-9, "{f:?}");
    let f = cube.force(&Vector3::new(0.048, 0.01, 0.0), &Vector3::zeros());
    assert!((f - Vector3::new(20.0, 0.0, 0.0)).norm() < 1e-9, "{f:?}");
    assert_eq!(cube.force(&Vector3::new(0.0, 0.0, 0.051), &Vector3::zeros()), Vector3::zeros());
    // Turned −45° about y: its top face is a slope, normal R·z = (−1, 0, 1)/√2.
    let r = nalgebra::Rotation3::from_euler_angles(0.0, -std::f64::consts::FRAC_PI_4, 0.0).into_inner();
    let slope = ContactBox::new(Vector3::zeros(), r, Vector3::repeat(0.1), 1e4, 0.0, 0.0).unwrap();
    let n = r.column(2).into_owned();
    let f = slope.force(&(n * 0.048), &Vector3::zeros());
    let expected_n = Vector3::new(-1.0, 0.0, 1.0) / 2f64.sqrt();
    assert!((f - n * 20.0).norm() < 1e-9 && (n - expected_n).norm() < 1e-12, "{f:?} along {n:?}");
    let world = ContactWorld { boxes: vec![cube], ..Default::default() };
    let w = world.wrench(&Vector3::new(0.0, 0.0, 0.048), &Vector3::zeros());
    assert!((w[2] - 20.0).abs() < 1e-9 && w.iter().enumerate().all(|(i, v)| i == 2 || *v == 0.0), "{w:?}");
}

#[test]
fn the_ideal_plant_feels_a_wall_as_an_arm_under_computed_torque_would() {
    // The planar 3R on the ideal plant (ωn 60, ξ 1), held at Q0 with the wall 5 mm inside the
    // tool, as in the DC-motor test above: at rest the wrench balances the loop's stiffness,
    // Jᵀ·F = M(q)·ωn²·(q − q*) (the ideal loop is an arm under perfect computed torque).
    use manipulator_core::dynamics::{crba, DynamicsData};
    let model = embedded("planar3r").unwrap();
    let (p0, _, _) = tip(&model, &Q0);
    let k = 2e4;
    let wall =
        ContactPlane::new(p0 - Vector3::new(0.005, 0.0, 0.0), Vector3::new(-1.0, 0.0, 0.0), k, 200.0, 0.0).unwrap();
    let world = ContactWorld { planes: vec![wall], ..Default::default() };
    let plant = PlantConfig::SecondOrder {
        natural_frequency: 60.0,
        damping_ratio: 1.0,
        contact: world,
        sensor: Default::default(),
    };
    let (mut s, _) = JointServo::new(&model, common::chain::servo_params(), &plant, &Q0).unwrap();
    let mut last = None;
    for c in 0..1500 {
        let out = s.step(c as f64 * DT, hold());
        last = Some((out.position.to_vec(), out.velocity.to_vec(), out.wrench.expect("a wrist sensor")));
    }
    let (q, qd, w) = last.unwrap();
    assert!(qd.iter().all(|v| v.abs() < 1e-6), "not at rest: {qd:?}");
    let (p, rot, kin) = tip(&model, &q);
    let depth = wall.penetration(&p);
    let (f, _) = in_base(&rot, &w);
    let mut dd = DynamicsData::new(&model);
    crba(&model, &mut dd, &q);
    let mut worst: f64 = 0.0;
    for c in 0..3 {
        let jtf: f64 = (0..3).map(|r| kin.jacobian[(r, c)] * f[r]).sum();
        let spring: f64 = (0..3).map(|k| dd.mass_matrix[(c, k)] * 3600.0 * (q[k] - Q0[k])).sum();
        worst = worst.max((jtf - spring).abs());
    }
    println!(
        "ideal plant at the wall: penetration {:.3} mm, force {:.3} N, |Jᵀ·F − M·ωn²·Δq| ≤ {worst:.2e} N·m",
        depth * 1e3,
        f[0]
    );
    assert!(depth > 0.0 && depth < 0.005 && (f[0] + k * depth).abs() < 1e-6 * k * depth, "depth {depth}, force {f:?}");
    // Measured 7.6e-11 N·m (the loop at rest to the integration's precision).
    assert!(worst < 1e-9, "{worst}");
    // Without a surface it reports no sensor, as before.
    let free = PlantConfig::SecondOrder {
        natural_frequency: 60.0,
        damping_ratio: 1.0,
        contact: Default::default(),
        sensor: Default::default(),
    };
    let (mut s, _) = JointServo::new(&model, common::chain::servo_params(), &free, &Q0).unwrap();
    assert!(s.step(0.0, hold()).wrench.is_none());
}

#[test]
fn past_max_contact_force_the_servo_backs_off_holds_and_takes_only_commands_away_from_the_contact() {
    use node_logic::joint_servo::{HoldCause, ServoMode};
    use node_logic::StatusCode;
    let model = embedded("planar3r").unwrap();
    let (p0, _, kin0) = tip(&model, &Q0);
    // A wall 2 mm ahead of the tool along +x (its solid beyond), 20 kN/m.
    let wall =
        ContactPlane::new(p0 + Vector3::new(0.002, 0.0, 0.0), Vector3::new(-1.0, 0.0, 0.0), 2e4, 200.0, 0.0).unwrap();
    let mut params = common::chain::servo_params();
    params.max_contact_force = 20.0;
    let mut plant = common::chain::dc_motor_plant(3, common::chain::planar3r_motor());
    if let PlantConfig::DcMotor(c) = &mut plant {
        c.contact = ContactWorld { planes: vec![wall], ..Default::default() };
    }
    let (mut s, _) = JointServo::new(&model, params, &plant, &Q0).unwrap();
    // The joint direction that moves the tip along +x (minimum norm, at Q0), at 2 cm/s.
    let j = kin0.jacobian.rows(0, 2).into_owned();
    let dir = j.pseudo_inverse(1e-12).unwrap() * nalgebra::Vector2::new(1.0, 0.0);
    let at = |k: i64| -> Vec<f64> { (0..3).map(|i| Q0[i] + dir[i] * 0.02 * k as f64 * DT).collect() };
    let command = |q: Vec<f64>| {
        Some(Ok(JointCommand { position: q, velocity: vec![0.0; 3], acceleration: vec![0.0; 3], age: 0.0 }))
    };
    let (mut peak, mut faults, mut backed_at) = (0.0f64, 0, None);
    let mut k = 0i64;
    while k < 1500 {
        k += 1;
        let out = s.step(k as f64 * DT, command(at(k)));
        let w = out.wrench.unwrap();
        let f = (w[0] * w[0] + w[1] * w[1]).sqrt();
        peak = peak.max(f);
        if let Some(st) = out.status {
            if st.code == StatusCode::Fault && st.message.contains("max_contact_force") {
                faults += 1;
                backed_at.get_or_insert(k);
            }
        }
    }
    let f_end = {
        let w = s.step((k + 1) as f64 * DT, command(at(k + 1))).wrench.unwrap();
        (w[0] * w[0] + w[1] * w[1]).sqrt()
    };
    k += 1;
    println!("max_contact_force 20 N: peak {peak:.2} N, backed off at cycle {backed_at:?}, {f_end:.2} N after holding");
    assert!(backed_at.is_some() && faults > 3, "no back-off reported ({faults} fault statuses)");
    // It acted within a cycle of passing the bound: the peak is the bound plus at most one
    // cycle's rise.
    assert!(peak < 20.1, "peak contact force {peak:.2} N (measured 20.01)");
    // Held where the force had been below half of it; commands still pressing in are ignored.
    assert!(f_end < 10.5, "still {f_end:.2} N after backing off (measured 10.05)");
    assert!(matches!(s.mode(), ServoMode::Holding(HoldCause::BackedOff { .. })), "{:?}", s.mode());
    // The commands stop past command_timeout: the hold stays a back-off, and a command that
    // presses further in is still refused.
    let held = s.reference().0.to_vec();
    for n in 1..=100 {
        s.step((k + n) as f64 * DT, None);
    }
    k += 100;
    assert!(matches!(s.mode(), ServoMode::Holding(HoldCause::BackedOff { .. })), "after a timeout: {:?}", s.mode());
    k += 1;
    s.step(k as f64 * DT, command(at(1500)));
    assert_eq!(s.reference().0, &held[..], "a command pressing in after the timeout was taken");
    // A command backing away from the wall is taken (pursued from the hold, within the speed
    // limit and stop_deceleration, then tracked: measured in 13 periods).
    let held = s.reference().0.to_vec();
    let away: Vec<f64> = (0..3).map(|i| held[i] - dir[i] * 0.001).collect();
    let on = (1..=50).find(|n| {
        s.step((k + n) as f64 * DT, command(away.clone()));
        s.reference().0 == &away[..]
    });
    println!("the command away from the contact taken after {on:?} periods");
    assert!(on.is_some(), "the command away from the contact was not taken: {:?}", s.reference().0);
    assert!(matches!(s.mode(), ServoMode::Tracking), "{:?}", s.mode());
}

#[test]
fn the_sensor_has_its_noise_and_bias_in_the_tool_frame_and_a_tare_removes_the_bias() {
    use manipulator_core::contact::SensorModel;
    let model = embedded("planar3r").unwrap();
    let (sigma, bias) = (0.5, Wrench::new(1.0, -2.0, 0.5, 0.1, 0.0, -0.05));
    let run = |tare: usize| -> (Vec<Wrench>, Vec<f64>) {
        let mut plant = common::chain::dc_motor_plant(3, common::chain::planar3r_motor());
        if let PlantConfig::DcMotor(c) = &mut plant {
            c.sensor = SensorModel::new(sigma, bias).unwrap();
        }
        let mut params = common::chain::servo_params();
        params.wrench_tare_samples = tare;
        let (mut s, _) = JointServo::new(&model, params, &plant, &Q0).unwrap();
        let readings: Vec<Wrench> = (0..3000).map(|c| s.step(c as f64 * DT, hold()).wrench.unwrap()).collect();
        (readings, s.plant().positions().to_vec())
    };
    let stats = |r: &[Wrench], i: usize| {
        let n = r.len() as f64;
        let mean = r.iter().map(|w| w[i]).sum::<f64>() / n;
        let sd = (r.iter().map(|w| (w[i] - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
        (mean, sd)
    };
    let (raw, q_after) = run(0);
    let raw = &raw[500..];
    let worst_mean = (0..6).map(|i| (stats(raw, i).0 - bias[i]).abs()).fold(0.0, f64::max);
    let worst_sd = (0..6).map(|i| (stats(raw, i).1 / sigma - 1.0).abs()).fold(0.0, f64::max);
    println!("sensor: mean within {worst_mean:.4} of the bias, σ within {:.2} % of {sigma}", worst_sd * 100.0);
    // 2500 readings: the mean's standard error is σ/50 = 0.01, the σ estimate's about 1.4 %.
    assert!(worst_mean < 0.04 && worst_sd < 0.06, "mean off by {worst_mean}, σ off by {worst_sd}");
    // A noisy reading moves nothing: the arm held still (no force acts on it).
    let moved = q_after.iter().zip(&Q0).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    assert!(moved < 1e-9, "moved {moved:.2e} rad");
    // Tared over its first 500 readings: what remains is the noise about zero.
    let (tared, _) = run(500);
    let tared = &tared[500..];
    let worst = (0..6).map(|i| stats(tared, i).0.abs()).fold(0.0, f64::max);
    println!("tared: mean within {worst:.4} of zero");
    // The tare's own error is σ/√500 = 0.022 and the mean's 0.01: bound about 3 of both.
    assert!(worst < 0.08, "tared mean {worst}");
    assert!(
        SensorModel::new(-0.1, nalgebra::Vector6::zeros()).is_err()
            && SensorModel::new(0.1, [f64::NAN, 0.0, 0.0, 0.0, 0.0, 0.0].into()).is_err()
    );
}
