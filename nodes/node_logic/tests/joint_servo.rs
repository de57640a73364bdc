//! The joint servo's hold / brake / resume state machine on a fake clock (time passed in), with
//! the real ideal second-order plant of the core: what only process tests covered before.

use manipulator_core::linalg::max_abs_difference;
use manipulator_core::plant::{JointPlant, PlantConfig, SecondOrderServo};
use manipulator_core::robots::embedded;
use manipulator_core::RobotModel;
use node_logic::joint_servo::{HoldCause, JointCommand, JointServo, ServoMode, ServoParams};

/// The servo's hold of these tests (cycles), as config/planar3r.yaml's default hold_time.
const HOLD_PERIODS: usize = 25;
use node_logic::StatusCode;

mod common;

const RATE: f64 = 1000.0;
const DT: f64 = 1.0 / RATE;

fn params() -> ServoParams {
    common::chain::servo_params()
}

fn servo(q0: &[f64]) -> (RobotModel, JointServo) {
    servo_with(params(), q0)
}

/// The planar 3R's servo with these parameters, on a second-order plant.
fn servo_with(p: ServoParams, q0: &[f64]) -> (RobotModel, JointServo) {
    let model = embedded("planar3r").unwrap();
    let plant = PlantConfig::SecondOrder {
        natural_frequency: 60.0,
        damping_ratio: 1.0,
        contact: Default::default(),
        sensor: Default::default(),
    };
    let (s, design) = JointServo::new(&model, p, &plant, q0).unwrap();
    assert!(design.is_empty());
    (model, s)
}

fn cmd(q: &[f64], qd: &[f64]) -> Option<Result<JointCommand, String>> {
    Some(Ok(JointCommand { position: q.to_vec(), velocity: qd.to_vec(), acceleration: vec![0.0; q.len()], age: 0.0 }))
}

/// Steps the servo with no command for `cycles` cycles from cycle `k`; returns the statuses seen.
fn idle(s: &mut JointServo, k: &mut u64, cycles: u64) -> Vec<(StatusCode, String)> {
    let mut seen = Vec::new();
    for _ in 0..cycles {
        *k += 1;
        if let Some(st) = s.step(*k as f64 * DT, None).status {
            seen.push((st.code, st.message));
        }
    }
    seen
}

#[test]
fn holds_at_start_until_a_command_near_the_held_position() {
    let q0 = [0.3, 0.5, 0.3];
    let (_, mut s) = servo(&q0);
    let out = s.step(0.0, None);
    let st = out.status.expect("the first status is due at once");
    assert_eq!((st.code, st.message.as_str()), (StatusCode::StaleInput, "waiting for joint_command: holding"));
    assert!(matches!(s.mode(), ServoMode::Holding(HoldCause::Waiting)));
    // Within resume_tolerance (0.1): taken at once, and joined without a step in q̇* (within
    // stop_deceleration, 10 rad/s²: 0.05 rad in about 2·√(0.05/10) = 141 ms).
    let target = [0.35, 0.5, 0.3];
    let mut k = 1;
    s.step(DT, cmd(&target, &[0.0; 3]));
    assert!(matches!(s.mode(), ServoMode::Rejoining { .. }));
    let mut prev = s.reference().1[0];
    while s.reference().0 != target {
        k += 1;
        assert!(k < 400, "not joined after {k} periods: {:?}", s.reference());
        s.step(k as f64 * DT, cmd(&target, &[0.0; 3]));
        let v = s.reference().1[0];
        // The joining period may step q̇* by 0.05 of the URDF speed (5 rad/s), the others by
        // stop_deceleration·dt.
        let bound = if s.reference().0 == target { 0.05 * 5.0 } else { 10.0 * DT + 1e-9 };
        assert!((v - prev).abs() <= bound, "q̇* changed by {} in period {k}", v - prev);
        prev = v;
    }
    println!("joined after {k} periods");
    assert!((100..200).contains(&k), "joined after {k} periods");
    assert!(matches!(s.mode(), ServoMode::Tracking));
}

#[test]
fn stale_commands_brake_within_the_deceleration_bound_then_hold() {
    let q0 = [0.3, 0.5, 0.3];
    let (model, mut s) = servo(&q0);
    // Track a ramp at 0.5 rad/s on joint 1 for 0.2 s.
    let v = 0.5;
    let mut k = 0u64;
    let mut q = q0;
    for _ in 0..200 {
        k += 1;
        q[0] += v * DT;
        s.step(k as f64 * DT, cmd(&q, &[v, 0.0, 0.0]));
    }
    let last_cmd = k;
    // Silence: the reference goes on at its velocity for HOLD_PERIODS cycles (a late
    // command continues the motion), then decelerates at the bound; stale after 50 ms.
    let mut prev_v = s.reference().1[0];
    let mut held_travel = Vec::new();
    let mut brake_start = None;
    let mut statuses = Vec::new();
    for _ in 0..200 {
        k += 1;
        let out = s.step(k as f64 * DT, None);
        if let Some(st) = out.status {
            statuses.push((st.code, st.message));
        }
        let vr = s.reference().1[0];
        // The reference never speeds up, and never slows faster than the bound.
        assert!(vr <= prev_v + 1e-12, "speeded up: {prev_v} -> {vr}");
        assert!(prev_v - vr <= 10.0 * DT + 1e-12, "decelerated faster than 10 rad/s²: {prev_v} -> {vr}");
        if vr < prev_v && brake_start.is_none() {
            brake_start = Some(k);
        }
        if brake_start.is_none() {
            held_travel.push(s.reference().0[0] - q[0]);
        }
        prev_v = vr;
    }
    let start = brake_start.expect("it braked");
    assert_eq!(start - last_cmd, HOLD_PERIODS as u64 + 1, "cycles from the last command to braking");
    for (i, d) in held_travel.iter().enumerate() {
        assert!((d - v * DT * (i + 1) as f64).abs() < 1e-12, "held cycle {i}: {d} past the last command");
    }
    assert!(matches!(s.mode(), ServoMode::Holding(HoldCause::Stale)));
    assert_eq!(s.reference().1, &[0.0; 3], "at rest");
    assert_eq!(s.reference().2, &[0.0; 3], "no feedforward while holding");
    // 10 held cycles (0.005 rad) and v²/(2a) = 0.0125 rad of braking past the last commanded
    // position (to one cycle).
    let travel = s.reference().0[0] - q[0];
    let expected = v * DT * HOLD_PERIODS as f64 + v * v / 20.0;
    assert!((travel - expected).abs() < v * DT, "braking distance {travel}, expected {expected}");
    assert!(model.within_limits(s.reference().0, 0.0));
    let codes: Vec<_> = statuses.iter().map(|s| s.0).collect();
    assert!(codes.contains(&StatusCode::StaleInput), "{statuses:?}");
    assert!(statuses.iter().any(|s| s.1.contains("braking at 10")), "{statuses:?}");
    // Held, the status says so; and the plant itself comes to rest at the held reference.
    let later = idle(&mut s, &mut k, 1000);
    assert!(later.iter().all(|s| s.0 == StatusCode::StaleInput && s.1.contains("holding")), "{later:?}");
    let plant = s.plant();
    assert!(plant.velocities().iter().all(|v| v.abs() < 1e-6), "{:?}", plant.velocities());
    assert!((plant.positions()[0] - s.reference().0[0]).abs() < 1e-6);
}

/// Three joints at 0.6, −0.3 and 0.15 rad/s go silent: the brake keeps their ratio in every
/// cycle, all reach rest in the same cycle, and the held position lies on the line the joints
/// were moving along (a brake at one deceleration per joint stops the slow joints first).
#[test]
fn a_stale_command_is_braked_along_the_joint_path() {
    let q0 = [0.3, 0.5, 0.3];
    let v = [0.6, -0.3, 0.15];
    let (model, mut s) = servo(&q0);
    let mut q = q0;
    let mut k = 0u64;
    for _ in 0..500 {
        k += 1;
        for j in 0..3 {
            q[j] += v[j] * DT;
        }
        s.step(k as f64 * DT, cmd(&q, &v));
    }
    // The rejoin from the start's hold has ended: the reference is the command itself (a
    // pursuit that settled one period ahead of it never ended, and held the reference off it).
    assert_eq!(s.reference().0, &q, "still rejoining after 0.5 s");
    let mut stopped = [None; 3];
    for _ in 0..300 {
        k += 1;
        s.step(k as f64 * DT, None);
        let r = s.reference().1.to_vec();
        for j in 1..3 {
            // The joints' speeds keep the commanded ratio to rounding.
            assert!((r[j] * v[0] - r[0] * v[j]).abs() < 1e-12, "cycle {k}: speeds {r:?} left the ratio of {v:?}");
        }
        for j in 0..3 {
            if r[j] == 0.0 && stopped[j].is_none() {
                stopped[j] = Some(k);
            }
        }
    }
    assert!(stopped[0].is_some() && stopped.iter().all(|c| *c == stopped[0]), "stopped in cycles {stopped:?}");
    // Held on the line q + v·s through the last command: the same s for every joint.
    let held = s.reference().0;
    let along: Vec<f64> = (0..3).map(|j| (held[j] - q[j]) / v[j]).collect();
    assert!(along[0] > 0.0, "{along:?}");
    assert!(along.iter().all(|a| (a - along[0]).abs() < 1e-9), "off the joint path: s = {along:?}");
    // The fastest joint braked at stop_deceleration (10 rad/s²): HOLD_PERIODS·v·dt + v²/2a past
    // the last command, to one cycle.
    let expected = v[0] * DT * HOLD_PERIODS as f64 + v[0] * v[0] / 20.0;
    assert!((held[0] - q[0] - expected).abs() < v[0] * DT, "joint 1 travelled {}, expected {expected}", held[0] - q[0]);
    assert!(model.within_limits(held, 0.0));
}

/// The same three joints, silent for 40 ms (past the hold: braked), then the stream comes back
/// on its timeline: the rejoin moves every joint by one factor, so the reference stays on the
/// joint-space line the stream follows while it closes the gap, and ends on the command.
#[test]
fn a_rejoin_after_a_stall_keeps_to_the_joint_path() {
    let q0 = [0.3, 0.5, 0.3];
    let v = [0.6, -0.3, 0.15];
    let (_, mut s) = servo(&q0);
    let at = |k: u64| -> [f64; 3] { std::array::from_fn(|j| q0[j] + v[j] * k as f64 * DT) };
    let vv: f64 = v.iter().map(|x| x * x).sum();
    let off_line = |r: &[f64]| -> f64 {
        let d: Vec<f64> = (0..3).map(|j| r[j] - q0[j]).collect();
        let along = d.iter().zip(&v).map(|(a, b)| a * b).sum::<f64>() / vv;
        (0..3).map(|j| (d[j] - along * v[j]).powi(2)).sum::<f64>().sqrt()
    };
    let mut k = 0u64;
    for _ in 0..500 {
        k += 1;
        s.step(k as f64 * DT, cmd(&at(k), &v));
    }
    k += 40;
    s.step(k as f64 * DT, None);
    let (mut worst, mut joined) = (0.0_f64, None);
    for _ in 0..1000 {
        k += 1;
        s.step(k as f64 * DT, cmd(&at(k), &v));
        worst = worst.max(off_line(s.reference().0));
        if joined.is_none() && s.reference().0 == at(k) {
            joined = Some(k);
        }
    }
    println!(
        "rejoined after {:?} cycles, the reference within {worst:.2e} rad of the joint path",
        joined.map(|j| j - 541)
    );
    assert!(joined.is_some(), "never rejoined");
    assert!(worst < 1e-9, "the reference left the joint path by {worst:.2e} rad");
}

#[test]
fn braking_stops_at_a_position_limit() {
    let model = embedded("planar3r").unwrap();
    let upper = model.joints[0].upper;
    let q0 = [upper - 0.01, 0.5, 0.3];
    let (_, mut s) = servo(&q0);
    s.step(0.0, cmd(&q0, &[2.0, 0.0, 0.0]));
    let mut k = 0;
    idle(&mut s, &mut k, 500);
    assert_eq!(s.reference().0[0], upper, "clamped at the limit");
    assert_eq!(s.reference().1[0], 0.0);
    assert!(matches!(s.mode(), ServoMode::Holding(HoldCause::Stale)));
}

#[test]
fn a_far_command_after_a_hold_is_approached_at_resume_speed_without_a_jump() {
    let q0 = [0.3, 0.5, 0.3];
    let (_, mut s) = servo(&q0);
    let far = [0.8, 0.5, 0.0]; // 0.5 from the held position, more than resume_tolerance 0.1
    let mut k = 0u64;
    let mut prev = s.reference().0.to_vec();
    let mut steps = 0;
    let mut fault_seen = false;
    while !matches!(s.mode(), ServoMode::Tracking) {
        k += 1;
        assert!(k < 2000, "never resumed");
        let out = s.step(k as f64 * DT, cmd(&far, &[0.0; 3]));
        fault_seen |= out.status.is_some_and(|st| st.code == StatusCode::Fault && st.message.contains("approaching"));
        let r = s.reference().0;
        let jump = r.iter().zip(&prev).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        if !matches!(s.mode(), ServoMode::Tracking) {
            // One factor for all joints: the largest step is resume_speed·dt exactly.
            assert!((jump - 1.0 * DT).abs() < 1e-12, "step {jump} at cycle {k}");
            steps += 1;
        } else {
            // The approach goes on until the command is one step away: the last step is at
            // most resume_speed·dt, not the tolerance (a 0.1 rad jump at the end before).
            assert!(jump <= 1.0 * DT + 1e-12, "jump {jump} when taken");
        }
        prev = r.to_vec();
    }
    // (0.5 − 0.001) / (1 rad/s · 1 ms) = 499 approach steps, then the command is taken.
    assert_eq!(steps, 499);
    assert_eq!(s.reference().0, &far);
    assert!(fault_seen, "the approach is reported");
}

#[test]
fn bad_commands_move_nothing_and_are_reported() {
    let q0 = [0.3, 0.5, 0.3];
    let (model, mut s) = servo(&q0);
    s.step(0.0, cmd(&q0, &[0.0; 3]));
    let held = s.reference().0.to_vec();
    // Outside the joint limits.
    let mut out_of_limits = held.clone();
    out_of_limits[1] = model.joints[1].upper + 0.05;
    s.step(0.001, cmd(&out_of_limits, &[0.0; 3]));
    assert_eq!(s.reference().0, held.as_slice());
    s.step(0.05, cmd(&held, &[0.0; 3]));
    let st = s.step(0.1, cmd(&held, &[0.0; 3])).status.unwrap();
    assert_eq!(
        (st.code, st.message.as_str()),
        (StatusCode::JointLimit, "joint_command outside the joint limits: ignored")
    );
    // Undecodable (the wiring could not map the names).
    s.step(0.101, Some(Err("joint_command position: unknown joint 'x'".into())));
    assert_eq!(s.reference().0, held.as_slice());
    s.step(0.15, cmd(&held, &[0.0; 3]));
    let st = s.step(0.2, cmd(&held, &[0.0; 3])).status.unwrap();
    assert_eq!(
        (st.code, st.message.as_str()),
        (StatusCode::Fault, "joint_command position: unknown joint 'x': ignored")
    );
}

#[test]
fn a_far_command_while_braking_is_not_approached() {
    let q0 = [0.3, 0.5, 0.3];
    let (_, mut s) = servo(&q0);
    s.step(0.0, cmd(&q0, &[1.0, 0.0, 0.0]));
    let mut k = 0;
    idle(&mut s, &mut k, 51);
    assert!(matches!(s.mode(), ServoMode::Braking));
    let v0 = s.reference().1[0];
    k += 1;
    s.step(k as f64 * DT, cmd(&[1.0, 0.5, 0.3], &[0.0; 3]));
    assert!(matches!(s.mode(), ServoMode::Braking));
    assert!((v0 - s.reference().1[0] - 10.0 * DT).abs() < 1e-12, "still braking at the bound");
}

#[test]
fn a_diverging_plant_is_reported() {
    struct Nan(Vec<f64>);
    impl JointPlant for Nan {
        fn nq(&self) -> usize {
            self.0.len()
        }
        fn set_reference(&mut self, _: &[f64], _: &[f64], _: &[f64]) {}
        fn step(&mut self, _: f64) {
            self.0[0] = f64::NAN;
        }
        fn positions(&self) -> &[f64] {
            &self.0
        }
        fn velocities(&self) -> &[f64] {
            &self.0
        }
        fn efforts(&self) -> &[f64] {
            &[]
        }
    }
    let model = embedded("planar3r").unwrap();
    let mut s = JointServo::with_plant(&model, params(), Box::new(Nan(vec![0.0; 3])), &[0.0; 3]).unwrap();
    let out = s.step(0.0, None);
    assert!(out.diverged);
    assert_eq!(out.status.unwrap().code, StatusCode::Fault);
}

#[test]
fn bad_configuration_is_refused() {
    let model = embedded("planar3r").unwrap();
    let plant = || Box::new(SecondOrderServo::new(&model, &[0.0; 3], 60.0, 1.0).unwrap());
    assert!(JointServo::with_plant(&model, params(), plant(), &[0.0; 2]).err().unwrap().contains("initial_positions"));
    let outside = [model.joints[0].upper + 0.1, 0.0, 0.0];
    assert!(JointServo::with_plant(&model, params(), plant(), &outside)
        .err()
        .unwrap()
        .contains("inside the joint limits"));
    let ideal = PlantConfig::SecondOrder {
        natural_frequency: -1.0,
        damping_ratio: 1.0,
        contact: Default::default(),
        sensor: Default::default(),
    };
    assert!(JointServo::new(&model, params(), &ideal, &[0.0; 3]).err().unwrap().contains("natural frequency"));
}

/// Log records of this test binary with the thread that logged them (tests run in parallel),
/// for the warnings a behaviour promises.
struct Captured(std::sync::Mutex<Vec<(std::thread::ThreadId, log::Level, String)>>);

impl log::Log for Captured {
    fn enabled(&self, _: &log::Metadata) -> bool {
        true
    }
    fn log(&self, r: &log::Record) {
        self.0.lock().unwrap().push((std::thread::current().id(), r.level(), r.args().to_string()));
    }
    fn flush(&self) {}
}

static CAPTURED: Captured = Captured(std::sync::Mutex::new(Vec::new()));

/// Installs the capturing logger (once per binary); the records this thread logged so far.
fn captured() -> Vec<(log::Level, String)> {
    if log::set_logger(&CAPTURED).is_ok() {
        log::set_max_level(log::LevelFilter::Trace);
    }
    let me = std::thread::current().id();
    CAPTURED.0.lock().unwrap().iter().filter(|(t, _, _)| *t == me).map(|(_, l, m)| (*l, m.clone())).collect()
}

#[test]
fn tracking_error_and_drive_saturation_are_reported() {
    captured();
    // A 0.09 rad step (inside resume_tolerance) on the DC-motor plant: the computed-torque law
    // asks for more voltage than the 48 V supply, the status says so with the share of the last
    // second, then the arm settles and both measures return to (almost) zero.
    let model = embedded("planar3r").unwrap();
    let q0 = [0.3, 0.5, 0.3];
    let plant = common::chain::dc_motor_plant(3, common::chain::planar3r_motor());
    let (mut s, _) = JointServo::new(&model, params(), &plant, &q0).unwrap();
    let target = [0.39, 0.5, 0.3];
    let (mut first, mut last, mut most) = (None, None, 0.0f64);
    // Tracking first (a command at the held position), so the step is taken as it is.
    s.step(0.0, cmd(&q0, &[0.0; 3]));
    for k in 1..=3000u64 {
        if let Some(st) = s.step(k as f64 * DT, cmd(&target, &[0.0; 3])).status {
            most = most.max(st.measures.saturation);
            if first.is_none() && st.code == StatusCode::VelocityLimited {
                first = Some(st.clone());
            }
            last = Some(st);
        }
    }
    let first = first.expect("saturation reported");
    let m = first.measures;
    println!(
        "first report: {:?} {}, tracking {:.4}, saturation {:.3}",
        first.code, first.message, m.tracking_error, m.saturation
    );
    assert!(first.message.contains("voltage or current limit"));
    // The log says it too, as a warning (at most every 5 s: once in this 3 s run).
    let warned: Vec<String> = captured()
        .into_iter()
        .filter(|(l, m)| *l == log::Level::Warn && m.starts_with("a drive is at its voltage or current limit"))
        .map(|(_, m)| m)
        .collect();
    println!("warned: {warned:?}");
    assert_eq!(warned.len(), 1, "the saturation warning: {warned:?}");
    println!("largest share reported: {most:.3}");
    assert!(m.saturation > 0.0 && most > 0.005 && most < 0.2, "share {} then {most}", m.saturation);
    assert!(m.tracking_error > 0.05, "the step's error: {}", m.tracking_error);
    let last = last.unwrap().measures;
    println!("after 3 s: tracking {:.2e}, saturation {:.3}", last.tracking_error, last.saturation);
    assert_eq!(last.saturation, 0.0);
    assert!(last.tracking_error < 1e-4, "settled error {}", last.tracking_error);
}

#[test]
fn a_late_cycle_keeps_the_simulated_arm_on_the_clock() {
    let q0 = [0.3, 0.5, 0.3];
    let (_, mut every) = servo(&q0);
    let (_, mut late) = servo(&q0);
    // A ramp at 0.5 rad/s on joint 1; one servo is stepped every cycle, the other only every
    // fifth (a starved process) and given the newest command each time.
    let v = 0.5;
    for k in 1..=400u64 {
        let q = [q0[0] + v * DT * k as f64, 0.5, 0.3];
        let t = k as f64 * DT;
        every.step(t, cmd(&q, &[v, 0.0, 0.0]));
        if k % 5 == 0 {
            late.step(t, cmd(&q, &[v, 0.0, 0.0]));
        }
    }
    let (a, b) = (every.plant().positions()[0], late.plant().positions()[0]);
    println!("after 0.4 s: every cycle {a:.6}, every fifth {b:.6} (commanded {:.6})", q0[0] + 0.2);
    // The four periods in between are run (held at first order, then the newest command): the
    // late servo's arm is where the punctual one's is, not 4/5 of the ramp behind.
    assert_eq!(late.caught_up_periods, 4 * 79, "periods caught up");
    assert!((a - b).abs() < 1e-4, "the late servo's arm is {:.2e} rad off", (a - b).abs());
    // A pause longer than CATCH_UP_PERIODS is not replayed: the rest of it is dropped, counted.
    late.step(1.4, cmd(&[q0[0] + 0.2, 0.5, 0.3], &[0.0; 3]));
    let dropped = late.dropped_time;
    assert!((dropped - (1.0 - 0.05)).abs() < 1e-9, "dropped {dropped} s");
}

#[test]
fn a_pacer_that_re_phases_gets_one_period_per_call() {
    let q0 = [0.3, 0.5, 0.3];
    let (_, mut s) = servo(&q0);
    for k in 0..100 {
        s.step(k as f64 * DT, cmd(&q0, &[0.0; 3]));
    }
    // After a missed deadline the calls come half a period off the old grid (plus jitter of
    // ±0.1 period): one period per call, not alternately none and two.
    for k in 0..100 {
        let jitter = if k % 2 == 0 { 0.1 } else { -0.1 } * DT;
        s.step((100.5 + k as f64) * DT + jitter, cmd(&q0, &[0.0; 3]));
    }
    assert!(s.caught_up_periods <= 1, "{} periods caught up on punctual calls", s.caught_up_periods);
}

#[test]
fn a_held_reference_stays_on_the_commanded_curve_and_is_not_sped_up_at_the_limit() {
    let q0 = [0.3, 0.5, 0.3];
    let (model, mut s) = servo(&q0);
    // Joint 1 on a parabola q = q0 + ½·a·t², joint 2 at 0.96 of its URDF speed and still
    // accelerating (the controller's q̈* at a speed bound can say so for a cycle).
    let (a, k_cmd) = (20.0, 100u64);
    let v2 = 0.96 * model.joints[1].max_velocity;
    let mut k = 0u64;
    let at = |k: u64| {
        let t = k as f64 * DT;
        ([q0[0] + 0.5 * a * t * t, q0[1] + v2 * t, q0[2]], [a * t, v2, 0.0])
    };
    s.step(0.0, cmd(&q0, &[0.0; 3]));
    while k < k_cmd {
        k += 1;
        let (q, v) = at(k);
        s.step(
            k as f64 * DT,
            Some(Ok(JointCommand {
                position: q.to_vec(),
                velocity: v.to_vec(),
                acceleration: vec![a, 5.0, 0.0],
                age: 0.0,
            })),
        );
    }
    let (q_last, _) = at(k_cmd);
    for h in 1..=HOLD_PERIODS as u64 {
        k += 1;
        s.step(k as f64 * DT, None);
        let (q_curve, _) = at(k_cmd + h);
        let r = s.reference();
        assert!((r.0[0] - q_curve[0]).abs() < 1e-12, "held cycle {h}: {} off the parabola {}", r.0[0], q_curve[0]);
        assert!((r.1[0] - a * (k_cmd + h) as f64 * DT).abs() < 1e-12, "held cycle {h}: velocity {}", r.1[0]);
        // At 0.96 of its speed limit the held joint goes on at its speed, not faster.
        assert_eq!(r.1[1], v2, "held cycle {h}: joint 2 sped up to {}", r.1[1]);
        assert!((r.0[1] - (q_last[1] + v2 * h as f64 * DT)).abs() < 1e-12);
    }
}

/// The reference at each cycle when joint 1's commands (q0 + v·t at 2 rad/s, computed at
/// `t_k − age`) arrive with ages alternating between 0.1 and 1.1 ms, as when two 1 kHz loops
/// run nearly in phase on a loaded machine; `stamped` says whether the servo is told the age.
fn jittered_reference(stamped: bool) -> Vec<(f64, f64)> {
    let q0 = [0.3, 0.5, 0.3];
    let v = 2.0;
    let (_, mut s) = servo(&q0);
    s.step(0.0, cmd(&q0, &[0.0; 3]));
    let mut out = Vec::new();
    let mut seed = 12345u32;
    for k in 1..300u32 {
        seed = seed.wrapping_mul(1_103_515_245).wrapping_add(12345);
        let age = if (seed >> 16) & 1 == 0 { 0.1e-3 } else { 1.1e-3 };
        let now = k as f64 * DT;
        let tc = now - age;
        let c = JointCommand {
            position: vec![q0[0] + v * tc, q0[1], q0[2]],
            velocity: vec![v, 0.0, 0.0],
            acceleration: vec![0.0; 3],
            age: if stamped { age } else { 0.0 },
        };
        s.step(now, Some(Ok(c)));
        out.push((now, s.reference().0[0] - (q0[0] + v * now)));
    }
    out
}

#[test]
fn a_command_is_moved_on_by_its_age_so_loop_phase_jitter_leaves_the_reference_smooth() {
    let worst = |r: &[(f64, f64)]| r.iter().map(|e| e.1.abs()).fold(0.0, f64::max);
    // Told the age, the reference is where the commanded trajectory is at each cycle.
    let stamped = worst(&jittered_reference(true));
    assert!(stamped < 1e-12, "reference off the command's trajectory by {stamped:e} rad");
    // Without it, the reference jumps back and forth by v·T = 2 mrad: the jitter this removes.
    let unstamped = jittered_reference(false);
    let jumps = unstamped.windows(2).map(|w| (w[1].1 - w[0].1).abs()).fold(0.0, f64::max);
    assert!(jumps > 1.9e-3, "the premise: unstamped jitter {jumps:e} rad");
}

#[test]
fn a_command_with_an_implausible_age_is_taken_as_it_is() {
    let q0 = [0.3, 0.5, 0.3];
    let (_, mut s) = servo(&q0);
    s.step(0.0, cmd(&q0, &[0.0; 3]));
    // A zero stamp from a tool (an age of decades), a stamp from the future, a NaN.
    for (k, age) in [(1, 1.8e9), (2, -0.5), (3, f64::NAN), (4, 0.051)] {
        let c = JointCommand { position: q0.to_vec(), velocity: vec![1.0, 0.0, 0.0], acceleration: vec![0.0; 3], age };
        s.step(k as f64 * DT, Some(Ok(c)));
        assert_eq!(s.reference().0, &q0, "age {age}");
    }
    // Within the bound (command_timeout, 50 ms): moved on.
    let c =
        JointCommand { position: q0.to_vec(), velocity: vec![1.0, 0.0, 0.0], acceleration: vec![0.0; 3], age: 0.04 };
    s.step(5.0 * DT, Some(Ok(c)));
    assert!((s.reference().0[0] - (q0[0] + 0.04)).abs() < 1e-12);
}

/// The command of joint 1 of the planar 3R at `t`: from rest up to 0.98 of its URDF speed (5
/// rad/s) in 0.2 s, on at that speed to 0.5 s, down to rest at 0.7 s, held.
fn fast_command(t: f64) -> (f64, f64, f64) {
    let (v, ta) = (0.98 * 5.0, 0.2);
    let a = v / ta;
    match t {
        t if t < ta => (0.5 * a * t * t, a * t, a),
        t if t < 0.5 => (0.5 * v * ta + v * (t - ta), v, 0.0),
        t if t < 0.5 + ta => {
            let d = t - 0.5;
            (0.5 * v * ta + v * 0.3 + v * d - 0.5 * a * d * d, v - a * d, -a)
        }
        _ => (v * ta + v * 0.3, 0.0, 0.0),
    }
}

#[test]
fn a_stall_near_the_speed_limit_is_rejoined_without_passing_it() {
    // Commands stop for `gap` ms at 0.3 s, while joint 1 moves at 0.98 of its speed limit on
    // the DC-motor plant. Before the reference pursued the command after a hold or braking,
    // taking it at once stepped q̇* and the drive's PD overshot: measured 1.014, 1.022, 1.051
    // and 1.189 of the limit after 45, 49, 60 and 100 ms.
    let model = embedded("planar3r").unwrap();
    let plant = common::chain::dc_motor_plant(3, common::chain::planar3r_motor());
    for gap in [0u64, 12, 30, 45, 49, 60, 100, 200] {
        let (mut s, _) = JointServo::new(&model, params(), &plant, &[0.0; 3]).unwrap();
        let (mut fastest, mut q_end, mut q_cmd) = (0.0f64, 0.0, 0.0);
        for k in 0..1500u64 {
            let t = k as f64 * DT;
            let (q, qd, qdd) = fast_command(t);
            let c = JointCommand {
                position: vec![q, 0.0, 0.0],
                velocity: vec![qd, 0.0, 0.0],
                acceleration: vec![qdd, 0.0, 0.0],
                age: 0.0,
            };
            let out = s.step(t, (!(300..300 + gap).contains(&k)).then_some(Ok(c)));
            fastest = fastest.max(out.velocity[0].abs() / 5.0);
            (q_end, q_cmd) = (out.position[0], q);
        }
        println!(
            "stall of {gap} ms: fastest joint at {fastest:.3} of its limit, {:.1e} rad from the command at 1.5 s",
            (q_end - q_cmd).abs()
        );
        assert!(fastest <= 1.0, "stall of {gap} ms: a joint at {fastest:.3} of its speed limit");
        assert!((q_end - q_cmd).abs() < 1e-3, "stall of {gap} ms: {} rad off the command at rest", q_end - q_cmd);
        assert!(matches!(s.mode(), ServoMode::Tracking));
    }
}

// The controller at rest sends its command at idle_command_rate_hz (100 Hz), not every period:
// between them the servo keeps the reference where it is, and it neither brakes, nor holds, nor
// reports anything, nor moves the arm.
#[test]
fn a_rest_command_every_ten_periods_keeps_the_servo_tracking_without_motion() {
    let q0 = [0.3, 0.5, 0.3];
    let (_, mut s) = servo(&q0);
    let mut k = 0;
    s.step(0.0, cmd(&q0, &[0.0; 3]));
    assert!(matches!(s.mode(), ServoMode::Tracking));
    let mut seen = Vec::new();
    for _ in 0..3000 {
        k += 1;
        let c = if k % 10 == 0 { cmd(&q0, &[0.0; 3]) } else { None };
        let out = s.step(k as f64 * DT, c);
        if let Some(st) = out.status {
            seen.push((st.code, st.message));
        }
        assert!(matches!(s.mode(), ServoMode::Tracking), "period {k}");
        assert_eq!(s.reference().0, &q0, "period {k}");
        assert!(s.reference().1.iter().all(|v| *v == 0.0), "period {k}");
    }
    let off = s.plant().positions().iter().zip(&q0).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    assert!(off < 1e-12, "the arm moved by {off}");
    assert!(seen.iter().all(|(c, _)| *c == StatusCode::Ok), "{seen:?}");
}

/// The farthest the plant gets from `rest` in 1 s after this: a command stream at 2 rad/s on
/// joint 1 for 0.1 s, 0.1 s without commands (braking), then five commands at `rest` that carry
/// an acceleration spike of 2000 rad/s² (what the controller sent after a restart), then none.
fn excursion_after_an_acceleration_spike(max_acceleration: Vec<f64>) -> f64 {
    let q0 = [0.3, 0.5, 0.3];
    let (_, mut s) = servo_with(ServoParams { max_acceleration, ..params() }, &q0);
    let mut q = q0;
    let mut k = 0u64;
    for _ in 0..100 {
        k += 1;
        q[0] += 2.0 * DT;
        s.step(k as f64 * DT, cmd(&q, &[2.0, 0.0, 0.0]));
    }
    idle(&mut s, &mut k, 100);
    let rest = q;
    for _ in 0..5 {
        k += 1;
        let spike = JointCommand {
            position: rest.to_vec(),
            velocity: vec![2.0, 0.0, 0.0],
            acceleration: vec![2000.0, 0.0, 0.0],
            age: 0.0,
        };
        s.step(k as f64 * DT, Some(Ok(spike)));
    }
    let mut worst: f64 = 0.0;
    for _ in 0..1000 {
        k += 1;
        let out = s.step(k as f64 * DT, None);
        worst = worst.max(max_abs_difference(out.position, &rest));
    }
    worst
}

#[test]
fn a_command_acceleration_spike_is_bounded_by_what_the_motors_keep() {
    // Bounded at 10 rad/s² (the planar 3R's motors keep 9.3-66): the command's own 2 rad/s then
    // braked at 10 rad/s² are 0.2 rad (v²/2a), and the spike adds at most a·t² over the 5 ms.
    let bounded = excursion_after_an_acceleration_spike(vec![10.0; 3]);
    let unbounded = excursion_after_an_acceleration_spike(Vec::new());
    println!("excursion after the spike: {bounded:.3} rad bounded, {unbounded:.3} rad without a bound");
    assert!(bounded <= 0.3, "{bounded:.3} rad from where the commands stopped");
}

/// The largest step of the servo's reference q* in one period while a 2 rad/s command stream
/// on joint 1 jumps `jump` ahead once (its source stalled and resumed further on its timeline)
/// and goes on.
fn largest_reference_step_after_a_jump(jump: f64) -> f64 {
    let q0 = [0.3, 0.5, 0.3];
    let (_, mut s) = servo(&q0);
    let (mut q, mut v) = (q0, 0.0);
    let mut largest: f64 = 0.0;
    let mut last = q0.to_vec();
    for k in 1..=800u64 {
        // Up to 2 rad/s at 10 rad/s², as a planned trajectory starts: the servo is on it
        // before the jump (checked below).
        v = f64::min(v + 10.0 * DT, 2.0);
        q[0] += v * DT + if k == 400 { jump } else { 0.0 };
        s.step(k as f64 * DT, cmd(&q, &[v, 0.0, 0.0]));
        let now = s.reference().0.to_vec();
        if k == 399 {
            assert!(max_abs_difference(&now, &q) < 1e-9, "on the stream before the jump: q* {now:?}, command {q:?}");
        }
        if k > 300 {
            largest = largest.max(max_abs_difference(&now, &last));
        }
        last = now;
    }
    largest
}

#[test]
fn a_stream_that_jumps_is_rejoined_within_the_speed_limit() {
    // planar3r.urdf: 5 rad/s on every joint, 5 mrad a period. A jump of 0.3 rad was taken at
    // once, a step of q* into the drive's PD (measured 0.302 rad in one period); rejoined, q*
    // catches up within the limit (measured 3.6 mrad a period). A jump of 20 mrad (within
    // resume_tolerance, 0.1) is taken at once as before (22 mrad).
    let step_max = 5.0 * DT;
    let jumped = largest_reference_step_after_a_jump(0.3);
    let small = largest_reference_step_after_a_jump(0.02);
    println!("largest step of q* in a period: {jumped:.4} rad after a 0.3 rad jump, {small:.4} after 0.02");
    assert!(jumped <= step_max + 1e-9, "{jumped:.4} rad in one period, over 5 rad/s");
    assert!(small > 0.02, "a small jump is taken at once: {small:.4} rad");
}

/// Every transition of the servo's state in one run: start-up hold, an approach given up when
/// its command leaves the limits, an approach that ends on its command, a jump in the stream
/// rejoined, a timeout in motion braked, a command within tolerance while braking rejoined,
/// and the hold a timeout leaves.
#[test]
fn every_transition_of_the_servo_state() {
    let q0 = [0.3, 0.5, 0.3];
    let (_, mut s) = servo(&q0);
    let mut k = 0u64;
    let mut at = |s: &mut JointServo, c: Option<Result<JointCommand, String>>| {
        k += 1;
        s.step(k as f64 * DT, c);
        k
    };
    assert!(matches!(s.mode(), ServoMode::Holding(HoldCause::Waiting)));
    let far = [0.8, 0.5, 0.3];
    at(&mut s, cmd(&far, &[0.0; 3]));
    assert!(matches!(s.mode(), ServoMode::Approaching));
    at(&mut s, cmd(&[100.0, 0.5, 0.3], &[0.0; 3]));
    assert!(matches!(s.mode(), ServoMode::Holding(HoldCause::Waiting)), "an approach to a command past the limits");
    while !matches!(s.mode(), ServoMode::Tracking) {
        assert!(at(&mut s, cmd(&far, &[0.0; 3])) < 2000, "the approach never ended: {:?}", s.mode());
    }
    assert_eq!(s.reference().0, &far, "ended on its command");
    // A stream at 2 rad/s on joint 1 that jumps by 0.15 rad (over resume_tolerance 0.1).
    let mut q = far;
    for i in 0..700 {
        q[0] += 2.0 * DT + if i == 100 { 0.15 } else { 0.0 };
        at(&mut s, cmd(&q, &[2.0, 0.0, 0.0]));
        if i == 100 {
            assert!(matches!(s.mode(), ServoMode::Rejoining { .. }), "a jump in the stream");
        }
    }
    assert!(matches!(s.mode(), ServoMode::Tracking), "rejoined the stream");
    for _ in 0..51 {
        at(&mut s, None);
    }
    assert!(matches!(s.mode(), ServoMode::Braking), "a timeout in motion");
    let near = s.reference().0.to_vec();
    at(&mut s, cmd(&near, &[0.0; 3]));
    assert!(matches!(s.mode(), ServoMode::Rejoining { .. }), "a command within tolerance while braking");
    for _ in 0..500 {
        at(&mut s, None);
    }
    assert!(matches!(s.mode(), ServoMode::Holding(HoldCause::Stale)), "the hold a timeout leaves");
}

#[test]
fn the_longest_command_gap_counts_a_gap_past_the_timeout() {
    // The closing log line's figure: a controller paused past command_timeout (50 ms) left a
    // gap the servo did not count, as the timeout forgot the last command's time.
    let q0 = [0.3, 0.5, 0.3];
    let (_, mut s) = servo(&q0);
    let mut k = 0u64;
    for _ in 0..100 {
        k += 1;
        s.step(k as f64 * DT, cmd(&q0, &[0.0; 3]));
    }
    assert!(s.longest_command_gap < 1.5 * DT, "every cycle had a command: {}", s.longest_command_gap);
    idle(&mut s, &mut k, 79);
    for _ in 0..100 {
        k += 1;
        s.step(k as f64 * DT, cmd(&q0, &[0.0; 3]));
    }
    assert!((s.longest_command_gap - 0.080).abs() < 1e-9, "an 80 ms gap, counted {} s", s.longest_command_gap);
}
