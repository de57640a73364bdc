//! Force control through the real processes over DDS (seed 000 §5.4, issue 13): a push on the
//! tool of the simulated planar 3R published on `external_wrench`, read back on the servo's
//! wrist sensor `wrench`, and the controller's admittance yielding to it. What the arm did is
//! judged from joint_states recorded by the independent judge (Cyclone DDS, Pinocchio); the
//! controller's references (joint_command) through the project's own kinematics.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

use manipulator_core::kinematics::{forward_kinematics, KinematicsData};
use manipulator_core::robots::embedded;
use manipulator_msgs::geometry_msgs::WrenchStamped;
use manipulator_msgs::RosMessage;
use suite_tests::*;

fn tip_y(q: &[f64]) -> (f64, f64) {
    let model = embedded("planar3r").unwrap();
    let mut kin = KinematicsData::new(&model);
    forward_kinematics(&model, &mut kin, q);
    (kin.tip.pos.x, kin.tip.pos.y)
}

#[test]
fn a_push_on_the_tool_is_sensed_and_the_admittance_yields_as_its_impedance_predicts() {
    // On the lockstep clock, the push streamed by `send_goal push` on the same clock: on the
    // host's clock a machine pause starved the servo of commands and stretched the settling
    // time (docs/testing.md).
    use manipulator_msgs::manipulator_msgs::JointReference;
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let domain = domain::IMPEDANCE_PUSH;
    let mut suite = Suite::start_lockstep("impedance_push", "config/scenarios/seed_admittance_push.yaml", domain, &[]);
    let stop = Arc::new(AtomicBool::new(false));
    let judge = Judge::start("impedance_push", domain, "planar3r");
    let (commands, h_cmd) = topic_recorder::<JointReference>(domain, "joint_command", stop.clone());
    let (wrenches, h_w) = topic_recorder::<WrenchStamped>(domain, "wrench", stop.clone());
    std::thread::sleep(Duration::from_millis(1500));
    let run = suite.send_goal(&["push", "--wrench", "0", "5", "0", "0", "0", "0", "--duration", "3", "--settle", "3"]);
    let judged = judge.finish();
    stop.store(true, Ordering::SeqCst);
    let _ = (h_cmd.join(), h_w.join());
    let clock = suite.finish_clock().unwrap();
    assert_eq!(run.code, 0, "{run:?}");
    assert_eq!(clock.servo_timeouts, 0, "{clock:?}");
    // (stamp, tip x, tip y): the measured tip from the judge, the reference's from joint_command.
    let stamp = judged.col("stamp");
    let states: Vec<(f64, (f64, f64))> = judged
        .rows
        .iter()
        .map(|r| {
            let p = judged.tip(r);
            (r[stamp], (p.x, p.y))
        })
        .collect();
    let commands: Vec<(f64, (f64, f64))> =
        commands.lock().unwrap().iter().map(|(_, m)| (m.header.stamp.seconds(), tip_y(&m.position))).collect();
    let readings: Vec<(f64, [f64; 3])> = wrenches
        .lock()
        .unwrap()
        .iter()
        .map(|(_, m)| (m.header.stamp.seconds(), [m.wrench.force.x, m.wrench.force.y, m.wrench.force.z]))
        .collect();
    assert!(states.len() > 1000 && commands.len() > 1000, "{} states, {} commands", states.len(), commands.len());
    let t_push = readings.iter().find(|(_, f)| f[0].hypot(f[1]) > 1e-9).map(|r| r.0).expect("the push never sensed");

    // Rest before the push: where the arm is held.
    let before = |s: &[(f64, (f64, f64))]| s.iter().rev().find(|(t, _)| *t < t_push).map(|(_, p)| *p).unwrap();
    let (x0, y0) = before(&states);
    let (cx0, cy0) = before(&commands);
    // The sensor read the push (5 N along +y, rotated into the tool frame: its norm) while it lasted.
    let pushed: Vec<_> = readings.iter().filter(|(_, f)| (f[0] * f[0] + f[1] * f[1]).sqrt() > 1e-9).collect();
    let norm_err = pushed.iter().map(|(_, f)| ((f[0] * f[0] + f[1] * f[1]).sqrt() - 5.0).abs()).fold(0.0, f64::max);
    let push_end = pushed.last().map(|p| p.0).unwrap_or(t_push);
    println!("sensor: {} readings with the push, |f| within {norm_err:.2e} N of 5 N", pushed.len());
    assert!(pushed.len() > 1000 && norm_err < 1e-6, "{} readings, norm error {norm_err}", pushed.len());

    // Steady state over the last 0.5 s of the push (the admittance's time constant is
    // 1/√(K*/M*) = 63 ms: settled to 1e-6 after 1.5 s).
    let window = |s: &[(f64, (f64, f64))]| -> (f64, f64, f64) {
        let w: Vec<(f64, f64)> =
            s.iter().filter(|(t, _)| *t > push_end - 0.5 && *t < push_end - 0.05).map(|(_, p)| *p).collect();
        let n = w.len() as f64;
        let (mx, my) = (w.iter().map(|p| p.0).sum::<f64>() / n, w.iter().map(|p| p.1).sum::<f64>() / n);
        (mx, my, n)
    };
    let (cx, cy, nc) = window(&commands);
    let (mx, my, ns) = window(&states);
    let expected = 5.0 / 500.0;
    let (dc, dm) = (cy - cy0, my - y0);
    let peak_c = commands.iter().filter(|(t, _)| *t > t_push).map(|(_, p)| p.1 - cy0).fold(f64::MIN, f64::max);
    println!(
        "admittance: reference moved {:.3} mm along the push ({nc} samples; x {:.3} mm), peak {:.3} mm; measured tip {:.3} mm ({ns} samples; x {:.3} mm); F/K* = {:.1} mm",
        dc * 1e3,
        (cx - cx0) * 1e3,
        peak_c * 1e3,
        dm * 1e3,
        (mx - x0) * 1e3,
        expected * 1e3
    );
    // The controller's reference yields by F/K* (2 %), without overshoot (critically damped).
    assert!((dc - expected).abs() < 0.02 * expected, "reference moved {dc:.5} m, F/K* {expected}");
    assert!(peak_c < expected * 1.02, "reference overshoot: {peak_c:.5} m");
    // The measured tip yields the same (the servo's PID leaves no steady error of its own):
    // measured 10.000 mm.
    assert!(
        (dm - expected).abs() < 0.02 * expected && (mx - x0).abs() < 0.02 * expected,
        "measured tip moved {dm:.5} m"
    );
    // Its 2 % settling time against the critically damped M*, D*, K*: 1 − e^(−ωt)(1 + ωt) = 0.98
    // at ω·t = 5.8335, ω = √(K*/M*), counted from the first sensor reading of the push.
    let t_sensed = pushed.first().unwrap().0;
    let settling = |s: &[(f64, (f64, f64))], final_y: f64| {
        let last_out = s
            .iter()
            .filter(|(t, _)| *t > t_sensed && *t < push_end - 0.05)
            .filter(|(_, p)| (p.1 - final_y).abs() > 0.02 * expected)
            .map(|(t, _)| *t)
            .fold(t_sensed, f64::max);
        last_out - t_sensed
    };
    let predicted = 5.8335 / (500.0f64 / 2.0).sqrt();
    let (settle_c, settle_m) = (settling(&commands, cy), settling(&states, my));
    let peak_m = states.iter().filter(|(t, _)| *t > t_push).map(|(_, p)| p.1 - y0).fold(f64::MIN, f64::max);
    println!(
        "settling (2 %): reference {settle_c:.4} s, measured tip {settle_m:.4} s, predicted {predicted:.4} s; measured peak {:.3} mm",
        peak_m * 1e3
    );
    // The reference is the admittance's own response (measured −0.24 to −0.51 % at 1 ms
    // resolution; bound 2 %); the measured tip also yields through the position loop's
    // compliance at once, before the admittance acts, so it settles a little sooner (−3.8 to
    // −4.0 %; bound 15 %). docs/testing.md has the runs.
    assert!(
        (settle_c - predicted).abs() < 0.02 * predicted,
        "reference settling {settle_c:.4} s, predicted {predicted:.4} s"
    );
    assert!(
        (settle_m - predicted).abs() < 0.15 * predicted,
        "measured settling {settle_m:.4} s, predicted {predicted:.4} s"
    );
    assert!(peak_m < expected * 1.02, "measured overshoot: {peak_m:.5} m");
    // Once the push is over the tool returns where it was held.
    let (_, (xe, ye)) = *states.last().unwrap();
    let back = ((xe - x0).powi(2) + (ye - y0).powi(2)).sqrt();
    println!("after the push: back within {:.4} mm", back * 1e3);
    // Measured under 0.05 µm; bound 0.01 mm.
    assert!(back < 1e-5, "not back after the push: {back:.7} m");
}

#[test]
fn admittance_gains_changed_in_a_push_carry_the_offset_over_and_follow_the_new_law() {
    // seed_admittance_push (M* 2 kg, K* 500 N/m, critically damped) pushed by 5 N; in the push
    // rclpy sets K* 1000 N/m and D* 2·√(K*·M*) = 89.4427 N·s/m in one request. The tool then
    // goes from F/K* = 10 mm to 5 mm as the new critically damped law does from rest at 10 mm:
    // no step. Before that, two refused sets (five values; a negative damping) move nothing.
    // On the lockstep clock; the judge (Cyclone DDS, Pinocchio) records joint_states and /wrench.
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let domain = domain::ADMITTANCE_LIVE;
    let mut suite = Suite::start_lockstep("admittance_live", "config/scenarios/seed_admittance_push.yaml", domain, &[]);
    let judge = Judge::start_with_wrench("admittance_live", domain, "planar3r");
    std::thread::sleep(Duration::from_millis(1500));
    let t_launch = suite.clock().now();
    let push = ["push", "--wrench", "0", "5", "0", "0", "0", "0", "--duration", "6", "--settle", "1"];
    let push = suite.send_goal_background(&push);
    let mut setter = ParameterSetter::start(domain, "kinematic_controller");
    suite.clock().wait_until(t_launch + 3.0);
    let refused = setter.set(&[
        "admittance.stiffness:=[1000.0, 1000.0, 1000.0, 5.0, 5.0]",
        "admittance.damping:=[-1.0, 63.2456, 63.2456, 1.0, 1.0, 1.0]",
    ]);
    suite.sleep_clock(0.3);
    let t_asked = suite.clock().now();
    let set = setter.set(&[
        "admittance.stiffness:=[1000.0, 1000.0, 1000.0, 5.0, 5.0, 5.0]",
        "admittance.damping:=[89.4427, 89.4427, 89.4427, 1.0, 1.0, 1.0]",
    ]);
    let t_answered = suite.clock().now();
    let out = push.join().unwrap();
    let (judged, wrenches) = judge.finish_with_wrench();
    let clock = suite.finish_clock().unwrap();
    drop(suite);
    println!("refused: {refused:?}; set: {set:?}, asked at {t_asked:.3} s, answered by {t_answered:.3} s");
    assert_eq!(out.status.code(), Some(0), "send_goal push: {out:?}");
    assert_eq!(clock.servo_timeouts, 0, "{clock:?}");
    assert!(
        refused.0 == 1 && refused.1.contains("stiffness: refused: parameter 'admittance.stiffness' needs 6 values"),
        "{refused:?}"
    );
    assert!(refused.1.contains("damping: refused: parameter 'admittance.damping' must be >= 0"), "{refused:?}");
    assert_eq!(set.0, 0, "{set:?}");

    // The push as the judge heard the sensor: from its first reading to its last.
    let (ws, wx, wy) = (wrenches.col("stamp"), wrenches.col("fx"), wrenches.col("fy"));
    let pushed: Vec<f64> = wrenches.rows.iter().filter(|r| r[wx].hypot(r[wy]) > 1e-9).map(|r| r[ws]).collect();
    let (t_push, push_end) = (*pushed.first().expect("the push never sensed"), *pushed.last().unwrap());
    let (stamp, ty) = (judged.col("stamp"), judged.col("tip_y"));
    let y0 = judged.rows.iter().rev().find(|r| r[stamp] < t_push).expect("no state before the push")[ty];
    let d: Vec<(f64, f64)> = judged.rows.iter().map(|r| (r[stamp], r[ty] - y0)).collect();
    let within = |a: f64, b: f64| d.iter().filter(move |(t, _)| *t >= a && *t <= b).map(|s| s.1);
    let (f, m, k1, k2): (f64, f64, f64, f64) = (5.0, 2.0, 500.0, 1000.0);
    println!("push sensed {t_push:.3}..{push_end:.3} s (clock time)");
    assert!(t_asked > t_push + 1.5 && push_end > t_answered + 1.5, "the change is not inside the push");
    // Settled at F/K* before the change, through the refused sets.
    let before: Vec<f64> = within(t_push + 1.0, t_asked).collect();
    let d1 = before.iter().sum::<f64>() / before.len() as f64;
    let spread = before.iter().fold(0.0f64, |a, v| a.max((v - d1).abs()));
    println!(
        "before the change: {:.4} mm (F/K* {:.1} mm), within {:.3} µm over {} samples",
        d1 * 1e3,
        f / k1 * 1e3,
        spread * 1e6,
        before.len()
    );
    assert!((d1 - f / k1).abs() < 0.02 * f / k1, "deflection {d1} m before the change");
    // Measured 0.01 µm in 6 runs (docs/testing.md); bound 0.05 µm.
    assert!(spread < 5e-8, "the tool moved {spread} m while the refused sets came in");
    // After it, the critically damped law of K*₂ from rest at d1 to F/K*₂, from the cycle the
    // change was taken (searched between the request and its answer, at 0.5 ms).
    let w = (k2 / m).sqrt();
    let law = |tc: f64, t: f64| {
        let s = (t - tc).max(0.0);
        f / k2 + (d1 - f / k2) * (1.0 + w * s) * (-w * s).exp()
    };
    let departure = |tc: f64| {
        let span = d.iter().filter(|(t, _)| *t >= t_asked && *t <= t_answered + 1.0);
        span.map(|(t, v)| (v - law(tc, *t)).abs()).fold(0.0f64, f64::max)
    };
    let (tc, worst) = (0..=((t_answered - t_asked + 0.01) / 5e-4) as usize)
        .map(|i| t_asked + i as f64 * 5e-4)
        .map(|tc| (tc, departure(tc)))
        .fold((t_asked, f64::INFINITY), |a, b| if b.1 < a.1 { b } else { a });
    let after: Vec<f64> = within(push_end - 0.5, push_end - 0.05).collect();
    let d2 = after.iter().sum::<f64>() / after.len() as f64;
    println!(
        "after the change (taken at {tc:.4} s): within {:.4} mm of the new law over 1 s; at the end {:.4} mm (F/K* {:.1} mm)",
        worst * 1e3,
        d2 * 1e3,
        f / k2 * 1e3
    );
    // The measured tip lags the admittance's reference through the position loop: measured
    // 0.1065-0.1085 mm in 6 runs; bound 0.3 mm. Zeroing the offset at the change: 3.1 mm.
    assert!(worst < 0.3e-3, "the tool departs from the new law by {worst} m");
    assert!((d2 - f / k2).abs() < 0.02 * f / k2, "deflection {d2} m after the change");
}

/// The table's normal force on the tool at each of the judge's /wrench samples (stamp, N): the
/// sensor's force turned into the base frame at the pose Pinocchio gives for its stamp.
fn normal_forces(judged: &Recording, wrenches: &Recording) -> Vec<(f64, f64)> {
    let force = |r: &[f64]| nalgebra::Vector3::new(r[1], r[2], r[3]);
    wrenches.rows.iter().map(|r| (r[0], (judged.tip_rotation(judged.row_at_stamp(r[0])) * force(r)).z)).collect()
}

#[test]
fn force_gains_changed_in_contact_move_the_force_by_less_than_half_a_newton() {
    // seed_hybrid_polish's press (10 N, 20 kN/m, sliding 10 cm towards the base in 5 s) on the
    // table tilted by 0.02 rad so that it rises 2 mm under the slide: the force axis must climb
    // at up to 0.75 mm/s, which the integral term carries (force.integral_gain 0.002; without it
    // the force would be off by v/K_f = 1.5 N). Near the slide's top speed rclpy doubles
    // force.gain and force.integral_gain, and half a second later sets them back: a term that
    // kept ∫e across a change of K_i would step the climbing speed by as much. The normal force
    // from the judge's /wrench (Cyclone DDS), turned into the base frame at the pose Pinocchio
    // gives for the stamp's joint_states.
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let domain = domain::FORCE_GAINS_LIVE;
    let tilted = ["-p", "contact.normals:=[0.02, 0.0, 1.0]", "-p", "force.integral_gain:=0.002"];
    let mut suite =
        Suite::start_lockstep("force_gains_live", "config/scenarios/seed_hybrid_polish.yaml", domain, &tilted);
    let judge = Judge::start_with_wrench("force_gains_live", domain, "vp6242");
    std::thread::sleep(Duration::from_millis(1000));
    let t_launch = suite.clock().now();
    let press = ["press", "--force", "10", "--along", "-z", "--slide", "-0.1", "0", "0", "--duration", "5"];
    let press = suite.send_goal_background(&press);
    let mut setter = ParameterSetter::start(domain, "kinematic_controller");
    suite.clock().wait_until(t_launch + 3.2);
    let t1 = suite.clock().now();
    let raised = setter.set(&["force.gain:=0.001", "force.integral_gain:=0.008"]);
    suite.sleep_clock(0.5);
    let t2 = suite.clock().now();
    let lowered = setter.set(&["force.gain:=0.0005", "force.integral_gain:=0.002"]);
    let t3 = suite.clock().now();
    let out = press.join().unwrap();
    suite.sleep_clock(0.3);
    let (judged, wrenches) = judge.finish_with_wrench();
    let clock = suite.finish_clock().unwrap();
    drop(suite);
    let said = String::from_utf8_lossy(&out.stdout);
    println!("send_goal press: {}; raised at {t1:.3} s, lowered at {t2:.3}..{t3:.3} s", said.trim());
    assert_eq!(out.status.code(), Some(0), "send_goal press: {out:?}");
    assert_eq!(clock.servo_timeouts, 0, "{clock:?}");
    assert_eq!((raised.0, lowered.0), (0, 0), "{raised:?} {lowered:?}");

    let normal = normal_forces(&judged, &wrenches);
    let contact = normal.iter().find(|(_, f)| *f > 0.0).expect("never in contact").0;
    // The slide: while the tool moves along x (the judge's tip), after the contact.
    let (stamp, tx) = (judged.col("stamp"), judged.col("tip_x"));
    let x_contact = judged.row_at_stamp(contact)[tx];
    let slide_start = judged.rows.iter().find(|r| r[stamp] > contact && (r[tx] - x_contact).abs() > 1e-4);
    let slide_start = slide_start.expect("no slide")[stamp];
    let x_end = judged.rows.last().unwrap()[tx];
    let slide_end = judged.rows.iter().find(|r| r[stamp] > slide_start && (r[tx] - x_end).abs() < 1e-5);
    let slide_end = slide_end.unwrap()[stamp];
    println!("contact at {contact:.3} s, slide {slide_start:.3}..{slide_end:.3} s (clock time)");
    assert!(
        t1 > slide_start + 1.0 && t3 + 0.5 < slide_end,
        "the changes ({t1:.3}..{t3:.3} s) are not inside the slide"
    );
    let worst_in = |a: f64, b: f64| {
        normal.iter().filter(|(t, _)| *t >= a && *t <= b).map(|(_, f)| (f - 10.0).abs()).fold(0.0f64, f64::max)
    };
    let (before, around) = (worst_in(t1 - 0.5, t1), worst_in(t1, t3 + 0.5));
    println!(
        "normal force: |F − 10 N| ≤ {before:.3} N in the 0.5 s before the first change, ≤ {around:.3} N from it to 0.5 s after the second; ≤ {:.3} N over the slide",
        worst_in(slide_start, slide_end)
    );
    // Measured 0.220-0.221 N in 4 runs (the slide's own tracking error, 0.230 N in the 0.5 s
    // before; 0.162-0.169 N when the approach wound the integral up and touched earlier);
    // bound 0.5 N, the issue's. Keeping ∫e across the change of K_i: 1.34 N.
    assert!(around < 0.5, "a change of the force loop's gains moved the force by {around} N");
}

#[test]
fn a_fast_approach_touches_a_steel_table_at_the_touch_speed_and_holds_10_n() {
    // Issue 35 item 2 through the processes: seed_hybrid_polish's VP6242 over a table of 1e6 N/m
    // (steel) 20 mm under the tool. `send_goal press --force 10 --along -z --approach 0.018`
    // with force.max_speed 0.05, force.touch_speed 0.0025 and force.bandwidth 20: the tool comes
    // down at up to 5 cm/s for 18 mm, then touches at 2.5 mm/s. Judged from the judge's /wrench
    // (Cyclone DDS) turned into the base frame at Pinocchio's pose, and its tips.
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let domain = domain::FAST_APPROACH;
    let steel = [
        "-p",
        "contact.points:=[0.285, 0.0, 0.39370]",
        "-p",
        "contact.stiffness:=[1000000.0]",
        "-p",
        "force.max_speed:=0.05",
        "-p",
        "force.touch_speed:=0.0025",
        "-p",
        "force.bandwidth:=20.0",
    ];
    let mut suite = Suite::start_lockstep("fast_approach", "config/scenarios/seed_hybrid_polish.yaml", domain, &steel);
    let judge = Judge::start_with_wrench("fast_approach", domain, "vp6242");
    std::thread::sleep(Duration::from_millis(1000));
    let run = suite.send_goal(&["press", "--force", "10", "--along", "-z", "--approach", "0.018", "--settle", "1.5"]);
    suite.sleep_clock(0.3);
    let (judged, wrenches) = judge.finish_with_wrench();
    let clock = suite.finish_clock().unwrap();
    drop(suite);
    println!("send_goal press: {}", run.stdout.trim());
    assert_eq!(run.code, 0, "{run:?}");
    assert_eq!(clock.servo_timeouts, 0, "{clock:?}");
    let normal = normal_forces(&judged, &wrenches);
    let touch = normal.iter().find(|(_, f)| *f > 0.0).expect("never in contact").0;
    let after = normal.iter().filter(|(t, _)| *t >= touch);
    let peak = after.clone().map(|(_, f)| *f).fold(0.0f64, f64::max);
    let lost = after.clone().filter(|(_, f)| *f <= 0.0).count();
    let settled = after.filter(|(t, _)| *t >= touch + 0.5).map(|(_, f)| (f - 10.0).abs()).fold(0.0f64, f64::max);
    // The tip's descent speed over 5 ms windows: the fastest before the touch and at the touch.
    let stamp = judged.col("stamp");
    let tips: Vec<(f64, f64)> = judged.rows.iter().map(|r| (r[stamp], judged.tip(r).z)).collect();
    let speed_at = |t: f64| {
        let z = |t: f64| tips.iter().min_by(|a, b| (a.0 - t).abs().total_cmp(&(b.0 - t).abs())).unwrap().1;
        (z(t - 0.005) - z(t)) / 0.005
    };
    let fastest = tips.iter().filter(|(t, _)| *t < touch).map(|(t, _)| speed_at(*t)).fold(0.0f64, f64::max);
    let at_touch = speed_at(touch);
    println!(
        "fastest {:.1} mm/s, touching at {:.2} mm/s, peak {peak:.2} N, |F − 10| ≤ {settled:.3} N from 0.5 s after the touch, {lost} samples without contact",
        fastest * 1e3,
        at_touch * 1e3
    );
    // Measured in 3 runs: fastest 54.6 mm/s, touching at 2.50 mm/s, peaks 12.36-12.93 N,
    // 0.038-0.111 N off from 0.5 s after the touch, never lost. Bounds: the 1.5 × 10 N
    // and ±0.5 N, the speeds a tenth from what was asked. Touching at 50 mm/s (an approach
    // distance past the table): 107 N and 43 samples without contact.
    assert!(fastest > 0.045, "the approach reached only {fastest} m/s");
    assert!(at_touch < 1.2 * 0.0025, "touched at {at_touch} m/s");
    assert!(peak < 15.0 && settled < 0.5, "peak {peak} N, {settled} N off after 0.5 s");
    assert_eq!(lost, 0, "the contact was lost after the touch");
}

/// Runs `send_goal ARGS` on the VP6242 of `scenario` on the lockstep clock, the independent
/// judge (Cyclone DDS, Pinocchio) recording the arm and every wrist-sensor sample; the goal's
/// run, the judge's recording and the wrenches (checked: no servo timeout).
fn vp6242_run_with_wrenches(
    tag: &str,
    scenario: &str,
    domain: u16,
    args: &[&str],
) -> (GoalRun, Recording, Vec<WrenchStamped>) {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let mut suite = Suite::start_lockstep(tag, scenario, domain, &[]);
    // The tool's poses matched to each wrench by its stamp: matching by arrival times put the
    // touch 0.02 mm off under load.
    let judge = Judge::start_with_wrench(tag, domain, "vp6242");
    std::thread::sleep(Duration::from_millis(1000));
    let run = suite.send_goal(args);
    suite.sleep_clock(0.3);
    let (judged, heard) = judge.finish_with_wrench();
    let clock = suite.finish_clock().unwrap();
    assert_eq!(clock.servo_timeouts, 0, "{clock:?}");
    (run, judged, wrench_messages(&heard))
}

/// The judge's /wrench rows (stamp, fx, fy, fz, tx, ty, tz) as the messages they were.
fn wrench_messages(heard: &Recording) -> Vec<WrenchStamped> {
    use manipulator_msgs::builtin_interfaces::Time;
    use manipulator_msgs::geometry_msgs::{Vector3, Wrench};
    let v = |r: &[f64], i: usize| Vector3 { x: r[i], y: r[i + 1], z: r[i + 2] };
    heard
        .rows
        .iter()
        .map(|r| WrenchStamped {
            header: manipulator_msgs::std_msgs::Header { stamp: Time::from_seconds(r[0]), frame_id: String::new() },
            wrench: Wrench { force: v(r, 1), torque: v(r, 4) },
        })
        .collect()
}

/// (time on [`epoch`], message) of every sample of a topic.
type Timed<M> = Arc<std::sync::Mutex<Vec<(f64, M)>>>;

/// Records every sample on `topic` until `stop`.
fn topic_recorder<M: RosMessage>(
    domain: u16,
    topic: &'static str,
    stop: Arc<AtomicBool>,
) -> (Timed<M>, std::thread::JoinHandle<()>) {
    let out: Timed<M> = Default::default();
    let o2 = out.clone();
    let h = std::thread::spawn(move || {
        let ctx = ros2_client::Context::with_options(ros2_client::ContextOptions::new().domain_id(domain)).unwrap();
        let name = format!("test_rec_{}", topic.replace('/', "_"));
        let mut node =
            ctx.new_node(ros2_client::NodeName::new("/", &name).unwrap(), ros2_client::NodeOptions::new()).unwrap();
        let qos =
            ros2_client::QosProfile::publisher_default().history(ros2_client::qos::History::KeepLast { depth: 5000 });
        let t =
            node.create_topic(&ros2_client::Name::parse(&format!("/{topic}")).unwrap(), M::type_name(), &qos).unwrap();
        let sub = node.create_subscription::<M>(&t, Some(qos)).unwrap();
        while !stop.load(Ordering::SeqCst) {
            while let Ok(Some((m, _))) = sub.take() {
                o2.lock().unwrap().push((epoch().elapsed().as_secs_f64(), m));
            }
            std::thread::sleep(Duration::from_millis(1));
        }
    });
    (out, h)
}

#[test]
fn the_vp6242_presses_10_n_on_a_table_while_sliding_10_cm_and_holds_force_and_path() {
    // On the host's clock a pause of the machine over 10 ms starved the servo of commands and
    // the contact force dipped (0.6–3.6 N for some 30 ms, 1 run in 3 on a busy hour); on the
    // lockstep clock a pause only holds the clock, so no rerun.
    polish_once();
}

fn polish_once() {
    // On the lockstep clock: the times below are the messages' stamps (clock seconds).
    // Measured (docs/testing.md): |F − 10 N| ≤ 0.057-0.058 N, lowest 9.942 N, |x − x*| ≤
    // 0.076 mm; bounds 0.2 N and 0.3 mm. Sliding away from
    // the base instead (+x) ends near the stretched-arm singularity (w 0.001), where the force
    // wavered by 0.33-0.41 N: the scenario slides towards the base.
    use manipulator_msgs::manipulator_msgs::{CartesianReference, ForceStatus};
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let domain = domain::HYBRID_POLISH;
    let mut suite = Suite::start_lockstep("hybrid_polish", "config/scenarios/seed_hybrid_polish.yaml", domain, &[]);
    let stop = Arc::new(AtomicBool::new(false));
    let judge = Judge::start("hybrid_polish", domain, "vp6242");
    let (wrenches, h_w) = topic_recorder::<WrenchStamped>(domain, "wrench", stop.clone());
    let (refs, h_r) = topic_recorder::<CartesianReference>(domain, "reference/cartesian", stop.clone());
    let (force_statuses, h_f) = topic_recorder::<ForceStatus>(domain, "force_status", stop.clone());
    std::thread::sleep(Duration::from_millis(1000));
    let run =
        suite.send_goal(&["press", "--force", "10", "--along", "-z", "--slide", "-0.1", "0", "0", "--duration", "5"]);
    suite.sleep_clock(0.3);
    let judged = judge.finish();
    stop.store(true, Ordering::SeqCst);
    let _ = (h_w.join(), h_r.join(), h_f.join());
    let clock = suite.finish_clock().unwrap();
    drop(suite);
    println!("send_goal press: {} {}", run.stdout.trim(), run.stderr.trim());
    assert_eq!(run.code, 0, "{run:?}");
    assert_eq!(clock.servo_timeouts, 0, "{clock:?}");
    let wrenches: Vec<(f64, WrenchStamped)> =
        wrenches.lock().unwrap().iter().map(|(_, m)| (m.header.stamp.seconds(), m.clone())).collect();
    let refs: Vec<(f64, CartesianReference)> =
        refs.lock().unwrap().iter().map(|(_, m)| (m.header.stamp.seconds(), m.clone())).collect();
    assert!(
        judged.rows.len() > 5000 && wrenches.len() > 5000 && refs.len() > 4000,
        "{} {} {}",
        judged.rows.len(),
        wrenches.len(),
        refs.len()
    );

    // The measured pose at a stamp (the judge's newest joint state not after it): position and
    // orientation of the tool.
    let pos = |t: f64| judged.tip(judged.row_at_stamp(t));
    let rot_at = |t: f64| judged.tip_rotation(judged.row_at_stamp(t));
    // The normal force the tool exerts on the table: the sensor's force on the tool, turned into
    // the base frame at the measured pose, z (the table pushes back up).
    let normal: Vec<(f64, f64)> = wrenches
        .iter()
        .map(|(t, w)| {
            let r = rot_at(*t);
            let f = &w.wrench.force;
            (*t, (r * nalgebra::Vector3::new(f.x, f.y, f.z)).z)
        })
        .collect();
    let contact = normal.iter().find(|(_, f)| *f > 0.0).expect("never in contact").0;
    let (slide_start, slide_end) = (refs.first().unwrap().0, refs.last().unwrap().0);
    println!("contact at {:.3} s, slide {:.3}..{:.3} s (clock time)", contact, slide_start, slide_end);
    assert!(slide_start > contact + 0.5, "the slide started before the force settled");
    // From 0.5 s after contact to the end of the slide: 10 N ± 5 %, never losing contact.
    let window: Vec<f64> = normal.iter().filter(|(t, _)| *t > contact + 0.5 && *t <= slide_end).map(|s| s.1).collect();
    let worst = window.iter().map(|f| (f - 10.0).abs()).fold(0.0, f64::max);

    let lowest = window.iter().cloned().fold(f64::INFINITY, f64::min);
    println!("normal force from contact + 0.5 s to the slide's end: {} samples, |F − 10| ≤ {worst:.3} N, lowest {lowest:.3} N", window.len());
    assert!(window.len() > 4000 && worst < 0.2, "normal force off by {worst} N");
    assert!(lowest > 9.8, "contact weakened to {lowest} N");
    // The tangential position against the reference at the same time (a reference sample
    // reaches the measured state about two periods later: at most 3.75 cm/s · 3 ms = 0.11 mm).
    let mut worst_x: f64 = 0.0;
    let mut worst_y: f64 = 0.0;
    for (t, r) in refs.iter() {
        let p = pos(*t);
        worst_x = worst_x.max((p.x - r.pose.position.x).abs());
        worst_y = worst_y.max((p.y - r.pose.position.y).abs());
    }
    let (p0, p1) = (pos(slide_start), pos(slide_end + 0.2));
    println!(
        "tangential: |x − x*| ≤ {:.3} mm, |y − y*| ≤ {:.3} mm; moved {:.2} mm along x, z {:.3} mm (sinking into the table)",
        worst_x * 1e3,
        worst_y * 1e3,
        (p1.x - p0.x) * 1e3,
        (p1.z - p0.z) * 1e3
    );
    assert!(worst_x < 0.3e-3 && worst_y < 0.3e-3, "off the path: x {worst_x} m, y {worst_y} m");
    assert!((p1.x - p0.x + 0.1).abs() < 1e-3, "slid {} m", p1.x - p0.x);
    // The slide ends in the orientation the press held (the controller's reference pose in its
    // last force_status before the slide), not in the servo's tilt under the load.
    let rot = |o: &manipulator_msgs::geometry_msgs::Quaternion| {
        *nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(o.w, o.x, o.y, o.z))
            .to_rotation_matrix()
            .matrix()
    };
    let statuses: Vec<(f64, ForceStatus)> =
        force_statuses.lock().unwrap().iter().map(|(_, m)| (m.header.stamp.seconds(), m.clone())).collect();
    let held = statuses.iter().rev().find(|(t, _)| *t < slide_start).map(|(_, s)| rot(&s.reference_pose.orientation));
    let held = held.expect("no force_status before the slide");
    let angle = |r: &nalgebra::Matrix3<f64>| {
        nalgebra::UnitQuaternion::from_rotation_matrix(&nalgebra::Rotation3::from_matrix_unchecked(
            held.transpose() * r,
        ))
        .angle()
    };
    let initial = angle(&judged.tip_rotation(&judged.rows[0]));
    let goal_off = angle(&rot(&refs.last().unwrap().1.pose.orientation));
    let tilt = angle(&rot_at(slide_start));
    println!(
        "orientation: the slide's end {:.3} µrad from the held one; the measured one {:.3} µrad at its start; the first recorded pose {:.3} µrad",
        goal_off * 1e6,
        tilt * 1e6,
        initial * 1e6
    );
    // Measured: 0 (the held pose is copied) against a tilt of 1.2-1.4 µrad on this plant.
    assert!(goal_off < 1e-7, "the slide ends {goal_off} rad from the held orientation (measured tilt {tilt} rad)");
}

#[test]
fn stiffness_control_presses_a_reference_10_mm_into_a_wall_with_k_star_times_the_depth() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let domain = domain::STIFFNESS_WALL;
    let config = "config/scenarios/seed_stiffness_wall.yaml";
    let mut suite = Suite::start_lockstep("stiffness_wall", config, domain, &[]);
    let stop = Arc::new(AtomicBool::new(false));
    let judge = Judge::start("stiffness_wall", domain, "vp6242");
    let (commands, h_cmd) = command_recorder(domain, None, stop.clone());
    let (wrenches, h_w) = topic_recorder::<WrenchStamped>(domain, "wrench", stop.clone());
    std::thread::sleep(Duration::from_millis(1000));
    let run = suite.send_goal(&["scenario"]);
    suite.sleep_clock(2.5);
    let judged = judge.finish();
    stop.store(true, Ordering::SeqCst);
    let _ = (h_cmd.join(), h_w.join());
    let clock = suite.finish_clock().unwrap();
    assert_eq!(clock.servo_timeouts, 0, "{clock:?}");
    println!("send_goal scenario: {}", run.stdout.trim());
    assert_eq!(run.code, 0, "{run:?}");
    let (commands, wrenches) = (commands.lock().unwrap().clone(), wrenches.lock().unwrap());
    let model = embedded("vp6242").unwrap();
    let mut kin = KinematicsData::new(&model);
    let mut tip = |q: &[f64]| {
        forward_kinematics(&model, &mut kin, q);
        kin.tip
    };
    // The wall (the scenario's table): its surface z, stiffness k; K* along z.
    let (surface, k, k_star) = (0.40870, 2e5, 1000.0);
    // The reference at rest: where the last q* puts the tool.
    let z_ref = tip(&commands.last().unwrap().1).pos.z;
    let depth = surface - z_ref;
    // The force over the last 0.5 s of clock (the sensor's, turned into the base frame at the
    // pose the judge measured at its stamp).
    let stamp_end = wrenches.last().unwrap().1.header.stamp.seconds();
    let window: Vec<f64> = wrenches
        .iter()
        .filter(|(_, w)| w.header.stamp.seconds() > stamp_end - 0.5)
        .map(|(_, w)| {
            let r = judged.tip_rotation(judged.row_at_stamp(w.header.stamp.seconds()));
            let f = &w.wrench.force;
            (r * nalgebra::Vector3::new(f.x, f.y, f.z)).z
        })
        .collect();
    let f = window.iter().sum::<f64>() / window.len() as f64;
    let spread = window.iter().map(|v| (v - f).abs()).fold(0.0, f64::max);
    let (ideal, series) = (k_star * depth, k_star * k / (k_star + k) * depth);
    let z_tool = judged.tip(judged.rows.last().unwrap()).z;
    println!(
        "reference {:.3} mm into the wall, tool {:.4} mm; force {f:.4} N (±{spread:.4} over {} samples): K*·d {ideal:.4} N ({:+.2} %), in series with the wall {series:.4} N ({:+.3} %)",
        depth * 1e3,
        (surface - z_tool) * 1e3,
        window.len(),
        100.0 * (f / ideal - 1.0),
        100.0 * (f / series - 1.0)
    );
    // Measured on the lockstep clock (docs/testing.md): 9.998 mm, the force 0.39 % under K*·d
    // and 0.105-0.106 % over the series value.
    assert!((depth - 0.01).abs() < 1e-5, "the reference went {depth} m into the wall");
    // The bound: K*·(the reference's penetration) within 2 %.
    assert!(window.len() > 400 && (f - ideal).abs() < 0.02 * ideal, "pressing {f} N, K*·d {ideal} N");
    assert!((f - series).abs() < 0.005 * series, "pressing {f} N, in series {series} N");
}

#[test]
fn the_peg_finds_its_hole_from_2_mm_off_its_axis_complying_across_it() {
    let (run, judged, wrenches) = vp6242_run_with_wrenches(
        "peg_in_hole",
        "config/scenarios/seed_peg_in_hole.yaml",
        domain::PEG_IN_HOLE,
        &["scenario"],
    );
    println!("send_goal scenario: {}", run.stdout.trim());
    assert_eq!(run.code, 0, "{run:?}");
    // The scenario's hole: axis (x, y), the plate's top, the chamfer's depth, the clearance.
    let (xh, yh, top, chamfer, clearance) = (0.287029, 0.0, 0.408702, 0.003, 0.0005);
    let samples: Vec<(f64, nalgebra::Vector3<f64>, nalgebra::Vector3<f64>)> = wrenches
        .iter()
        .map(|w| {
            let t = w.header.stamp.seconds();
            let row = judged.row_at_stamp(t);
            let f = &w.wrench.force;
            (t, judged.tip(row), judged.tip_rotation(row) * nalgebra::Vector3::new(f.x, f.y, f.z))
        })
        .collect();
    let lateral = |f: &nalgebra::Vector3<f64>| (f.x * f.x + f.y * f.y).sqrt();
    let worst = samples.iter().map(|s| lateral(&s.2)).fold(0.0, f64::max);
    let touched = samples.iter().find(|s| s.2.norm() > 0.0).map(|s| s.1).expect("the peg never touched the plate");
    let in_hole: Vec<&(f64, nalgebra::Vector3<f64>, nalgebra::Vector3<f64>)> =
        samples.iter().filter(|s| s.1.z < top - chamfer - 0.001).collect();
    let worst_in_hole = in_hole.iter().map(|s| lateral(&s.2)).fold(0.0, f64::max);
    let end = judged.tip(judged.rows.last().unwrap());
    println!(
        "touched at ({:.4}, {:.4}) mm from the axis, {:.3} mm under the top; lateral force ≤ {worst:.2} N, in the hole ≤ {worst_in_hole:.3} N; end {:.3} mm into the hole, {:.3} mm off its axis",
        (touched.x - xh) * 1e3,
        (touched.y - yh) * 1e3,
        (top - touched.z) * 1e3,
        (top - chamfer - end.z) * 1e3,
        ((end.x - xh).powi(2) + (end.y - yh).powi(2)).sqrt() * 1e3
    );
    // It landed on the chamfer (1.5 mm down it, 2 mm off the axis) and went in: 10 mm deep,
    // within the clearance.
    // The measured figures and the bound's reason are in docs/testing.md: the lockstep's order
    // within a step varies, so the touch point varies by a few µm.
    assert!((touched.x - xh + 0.002).abs() < 6e-6 && top - touched.z > 0.001, "touched at {touched:?}");
    assert!(top - chamfer - end.z > 0.009, "only {} m into the hole", top - chamfer - end.z);
    assert!((end.x - xh).abs() <= clearance && (end.y - yh).abs() <= clearance, "end {end:?}");
    // Across the chamfer the loop moves the peg at the descent speed, v/K_f = 2.8 mm/s / 5e-4
    // = 5.6 N at the quintic's peak speed; measured 8.06-8.24 N with the loop's transient at the
    // chamfer's ends (bound 15 N; the servo's max_contact_force is 30 N).
    assert!(worst < 15.0, "lateral force {worst} N");
    // In the hole it complies: no force across it (1 mN, the smallest force worth a figure).
    assert!(in_hole.len() > 2000 && worst_in_hole < 1e-3, "{} samples, {worst_in_hole} N", in_hole.len());
}

#[test]
fn a_zero_moment_goal_lets_the_tool_turn_with_a_pushed_moment_and_holds_the_rest() {
    // Seed 000 §5.4's artificial constraint of zero moments, through the processes: the VP6242
    // of the polishing scenario, a force goal with rx and ry at 0 N·m (send_goal press --comply
    // rx,ry), then 0.2 N·m about the base's x pushed on the tool for 1 s. The tool turns about
    // x through the tool point at K_m·τ (force.moment_gain 0.1 × 0.2 = 0.02 rad/s) for the 1 s
    // and the servo's 0.1 s hold of the last push (external_wrench_duration): 22 mrad; z and rz
    // are position controlled and hold. Judged from joint_states by the independent judge.
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let domain = domain::ZERO_MOMENT;
    let mut suite = Suite::start_lockstep("zero_moment", "config/scenarios/seed_hybrid_polish.yaml", domain, &[]);
    let judge = Judge::start("zero_moment", domain, "vp6242");
    std::thread::sleep(Duration::from_millis(1500));
    let press = suite.send_goal(&["press", "--comply", "rx,ry"]);
    let push =
        suite.send_goal(&["push", "--wrench", "0", "0", "0", "0.2", "0", "0", "--duration", "1", "--settle", "1"]);
    let judged = judge.finish();
    let clock = suite.finish_clock().unwrap();
    assert_eq!(press.code, 0, "{press:?}");
    assert_eq!(push.code, 0, "{push:?}");
    assert_eq!(clock.servo_timeouts, 0, "{clock:?}");
    // From 0.5 s into the recording: the DC-motor drives settle under gravity first (0.46 mrad
    // about y, 0.12 mm, within 0.3 s), before any goal.
    let stamp = judged.col("stamp");
    let first = judged.row_at_stamp(judged.rows[0][stamp] + 0.5);
    let last = judged.rows.last().unwrap();
    let turn =
        manipulator_core::spatial::rotation_log(&(judged.tip_rotation(last) * judged.tip_rotation(first).transpose()));
    let moved = (judged.tip(last) - judged.tip(first)).norm();
    println!(
        "zero moment: turned ({:.3}, {:.5}, {:.5}) mrad about the base's x, y, z (K_m·τ·1.1 s = 22 mrad); the tool point moved {:.3} µm",
        turn[0] * 1e3,
        turn[1] * 1e3,
        turn[2] * 1e3,
        moved * 1e6
    );
    // Measured (4 runs): 21.80-21.92 mrad (the push's end varies by a lockstep step or two),
    // at most 0.11 µrad about y and z, 0.025 µm at the tool point.
    assert!((turn[0] - 0.022).abs() < 0.02 * 0.022, "turned {turn:?} rad");
    assert!(turn[1].abs().max(turn[2].abs()) < 5e-7 && moved < 1e-7, "turned {turn:?} rad, moved {moved} m");
}

/// What a push on the tool did under one of the servo's impedance laws, judged from the
/// independent judge's joint_states: the tool's steady deflection along the push and across it
/// (m), its 2 % settling time about the law's deflection from the first sensed sample of the
/// push (s), and its peak (m).
struct Yield {
    along: f64,
    across: f64,
    settling: f64,
    peak: f64,
    /// (time from the push's first sensed sample, deflection along it) while it lasted.
    samples: Vec<(f64, f64)>,
}

impl Yield {
    /// The figures against the law's deflection, its closed form's settling time and peak.
    fn describe(&self, expected: f64, settling: f64, peak: f64) -> String {
        let pct = |a: f64, b: f64| 100.0 * (a / b - 1.0);
        format!(
            "yielded {:.4} mm along the push ({:.1} mm, {:+.2} %), {:.4} mm across; 2 % settled after {:.4} s (closed form {settling:.4} s, {:+.1} %); peak {:.4} mm (closed form {:.4} mm, {:+.2} %)",
            self.along * 1e3,
            expected * 1e3,
            pct(self.along, expected),
            self.across * 1e3,
            self.settling,
            pct(self.settling, settling),
            self.peak * 1e3,
            peak * 1e3,
            pct(self.peak, peak)
        )
    }
}

/// Pushes the VP6242 of `scenario` with `push` N along +y of the base for `seconds` on the
/// lockstep clock; `expected` is the law's deflection, for the settling band.
fn impedance_push(tag: &str, scenario: &str, domain: u16, push: f64, seconds: f64, expected: f64) -> Yield {
    let (f, d) = (format!("{push}"), format!("{seconds}"));
    let args = ["push", "--wrench", "0", &f, "0", "0", "0", "0", "--duration", &d, "--settle", "1"];
    let (run, judged, wrenches) = vp6242_run_with_wrenches(tag, scenario, domain, &args);
    assert_eq!(run.code, 0, "{run:?}");
    let stamp = judged.col("stamp");
    let tips: Vec<(f64, nalgebra::Vector3<f64>)> = judged.rows.iter().map(|r| (r[stamp], judged.tip(r))).collect();
    // The push's first and last sample on the wrist sensor (its stamps are the servo's clock).
    let pushed: Vec<f64> = wrenches
        .iter()
        .filter(|m| m.wrench.force.x.hypot(m.wrench.force.y).hypot(m.wrench.force.z) > 1e-9)
        .map(|m| m.header.stamp.seconds())
        .collect();
    let (start, end) = (pushed[0], *pushed.last().unwrap());
    assert!(end - start > 0.9 * seconds, "pushed from {start} to {end}");
    let p0 = tips.iter().rev().find(|(t, _)| *t < start).unwrap().1;
    let window: Vec<nalgebra::Vector3<f64>> =
        tips.iter().filter(|(t, _)| *t > end - 0.5 && *t < end - 0.05).map(|(_, p)| p - p0).collect();
    let mean = window.iter().sum::<nalgebra::Vector3<f64>>() / window.len() as f64;
    let last_out = tips
        .iter()
        .filter(|(t, p)| *t > start && *t < end - 0.05 && ((p - p0).y - expected).abs() > 0.02 * expected)
        .map(|(t, _)| *t)
        .fold(start, f64::max);
    let peak = tips.iter().filter(|(t, _)| *t > start && *t < end).map(|(_, p)| (p - p0).y).fold(f64::MIN, f64::max);
    let samples = tips.iter().filter(|(t, _)| *t >= start && *t <= end).map(|(t, p)| (t - start, (p - p0).y)).collect();
    Yield { along: mean.y, across: mean.x.hypot(mean.z), settling: last_out - start, peak, samples }
}

/// The time after which `samples` (time, deflection) stay within `band` of `expected`.
fn settled_in(samples: &[(f64, f64)], expected: f64, band: f64) -> f64 {
    samples.iter().filter(|(_, d)| (d - expected).abs() > band * expected).map(|s| s.0).fold(0.0, f64::max)
}

#[test]
fn the_servos_full_impedance_law_yields_to_a_push_as_m_d_k_star_prescribe() {
    // config/scenarios/seed_impedance_full.yaml: M* 2 kg, K* 500 N/m, critically damped; 5 N.
    let (m, k, push) = (2.0f64, 500.0f64, 5.0);
    let expected = push / k;
    let y = impedance_push(
        "impedance_full",
        "config/scenarios/seed_impedance_full.yaml",
        domain::IMPEDANCE_FULL,
        push,
        2.0,
        expected,
    );
    let predicted = 5.8335 / (k / m).sqrt();
    println!("full impedance law: {}", y.describe(expected, predicted, expected));
    let w = (k / m).sqrt();
    let departure = y
        .samples
        .iter()
        .map(|(t, d)| (d - expected * (1.0 - (-w * t).exp() * (1.0 + w * t))).abs())
        .fold(0.0, f64::max);
    println!("full impedance law: largest departure from the closed form {:.4} mm", departure * 1e3);
    assert!((y.along - expected).abs() < 0.02 * expected, "yielded {} m", y.along);
    assert!((y.settling - predicted).abs() < 0.1 * predicted, "settled after {} s", y.settling);
    // Measured 0.032 mm; 10 mm at −0.00 %, settled −1.3 % from the closed form.
    assert!(departure < 0.01 * expected, "{departure} m from the closed form");
    assert!(y.peak < 1.02 * expected && y.across < 0.02 * expected, "peak {} m, across {} m", y.peak, y.across);
}

#[test]
fn the_servos_simplified_and_low_speed_laws_yield_as_their_closed_forms() {
    // config/scenarios/seed_impedance_mx.yaml (M* = M_X) and seed_impedance_low_speed.yaml:
    // K* 500 N/m, D* 60 N·s/m, K_fd 0.5; 5 N for 6 s. Their closed form M_X·ë + D·ė + K*·e =
    // K_fd·F from tests/impedance_closed_form.py (Pinocchio): the scenarios' drives put
    // Im/K² = 6e-5/0.01² = 0.6 kg·m² of rotor on each joint, and the low-speed law leaves the
    // joints' viscous friction KaL + Kam/K² = 0.2 + 1e-5/0.01² = 0.3 N·m·s/rad to the damping.
    let expected = 0.5 * 5.0 / 500.0;
    for (tag, file, domain, viscous) in [
        ("impedance_mx", "config/scenarios/seed_impedance_mx.yaml", domain::IMPEDANCE_MX, "0"),
        ("impedance_low_speed", "config/scenarios/seed_impedance_low_speed.yaml", domain::IMPEDANCE_LOW_SPEED, "0.3"),
    ] {
        let out = std::process::Command::new(python())
            .arg(root().join("tests/impedance_closed_form.py"))
            .args(["vp6242", "0.6", viscous, "0.0 0.3 1.6 0.0 1.2415926536 0.0", "500 500 500 50 50 50"])
            .args(["60 60 60 2 2 2", "0.5 0.5 0.5 1 1 1", "0 5 0 0 0 0"])
            .output()
            .unwrap();
        assert!(out.status.success(), "closed form: {}", String::from_utf8_lossy(&out.stderr));
        let text = String::from_utf8_lossy(&out.stdout);
        let numbers: Vec<f64> = text.split_whitespace().map(|v| v.parse().unwrap()).collect();
        let (steady, settling, peak, curve) = (numbers[1], numbers[6], numbers[7], &numbers[8..]);
        assert!((steady - expected).abs() < 1e-12, "closed form {text}");
        let y = impedance_push(tag, file, domain, 5.0, 6.0, expected);
        println!("{tag}: {}", y.describe(expected, settling, peak));
        let departure = y
            .samples
            .iter()
            .map(|(t, d)| (d - curve[((t * 1e3).round() as usize).min(curve.len() - 1)]).abs())
            .fold(0.0, f64::max);
        println!("{tag}: largest departure from the closed form {:.4} mm", departure * 1e3);
        // Settling times in the 1 % and 5 % bands too, measured and closed form.
        let closed: Vec<(f64, f64)> = curve.iter().enumerate().map(|(i, d)| (i as f64 * 1e-3, *d)).collect();
        let bands: Vec<(f64, f64, f64)> = [0.01, 0.05]
            .iter()
            .map(|&b| (b, settled_in(&y.samples, expected, b), settled_in(&closed, expected, b)))
            .collect();
        for (b, meas, cf) in &bands {
            println!(
                "{tag}: {:.0} % settled after {meas:.4} s (closed form {cf:.4} s, {:+.1} %)",
                b * 100.0,
                100.0 * (meas / cf - 1.0)
            );
        }
        assert!((y.along - expected).abs() < 0.02 * expected, "{tag}: yielded {} m", y.along);
        assert!(y.across < 0.02 * expected, "{tag}: across {} m", y.across);
        assert!((y.peak - peak).abs() < 0.02 * peak, "{tag}: peak {} m", y.peak);
        // Measured 0.065 mm (M_X) and 0.051 mm (low speed) of 5 mm; peaks +0.30 and +0.31 %.
        assert!(departure < 0.03 * expected, "{tag}: {departure} m from the closed form");
        // The settling times within 10 % of the closed form's (the issue's): measured +2.7 and
        // +1.6 % (M_X, 1 and 5 %), +1.5 and +1.3 % (low speed). In the 2 % band M_X's is +3.1 %;
        // the low-speed response grazes that band's edge (2.8 s: 4.896 mm measured, 4.902 closed
        // form, edge 4.900), so there 0.006 mm moves the time from 2.39 to 2.92 s: not judged.
        for (b, meas, cf) in &bands {
            assert!((meas - cf).abs() < 0.1 * cf, "{tag}: {b} band settled after {meas} s, closed form {cf} s");
        }
        if tag == "impedance_mx" {
            assert!((y.settling - settling).abs() < 0.1 * settling, "{tag}: settled after {} s", y.settling);
        }
    }
}

#[test]
fn the_peg_goes_in_on_a_compliant_wrist_with_no_force_loop() {
    // Seed 000 §5.4's passive compliance (config/scenarios/seed_peg_in_hole_passive.yaml): the
    // peg scenario's plate and hole, a remote-centre-compliance wrist (400 N/m across the tool's
    // axis, 1e5 along it) and a plain pose goal straight down 18 mm in 12 s. The peg's tip is
    // the arm's tool point (the judge's, from joint_states) plus the wrist's deflection K⁻¹·f
    // (the wrist sensor's force, tool frame).
    let file = "config/scenarios/seed_peg_in_hole_passive.yaml";
    let (run, judged, wrenches) = vp6242_run_with_wrenches("peg_passive", file, domain::PEG_PASSIVE, &["scenario"]);
    let (xh, yh, top, chamfer, clearance) = (0.287029, 0.0, 0.408702, 0.003, 0.0005);
    let wrist = nalgebra::Vector3::new(400.0, 400.0, 1e5);
    // (stamp, the peg's tip, the force on it in the base frame).
    let samples: Vec<(f64, nalgebra::Vector3<f64>, nalgebra::Vector3<f64>)> = wrenches
        .iter()
        .map(|w| {
            let t = w.header.stamp.seconds();
            let row = judged.row_at_stamp(t);
            let (r, f) = (judged.tip_rotation(row), &w.wrench.force);
            let f_tool = nalgebra::Vector3::new(f.x, f.y, f.z);
            (t, judged.tip(row) + r * f_tool.component_div(&wrist), r * f_tool)
        })
        .collect();
    let lateral = |f: &nalgebra::Vector3<f64>| f.x.hypot(f.y);
    let (t_touch, touched, _) = *samples.iter().find(|s| s.2.norm() > 0.0).expect("the peg never touched the plate");
    let worst = samples.iter().map(|s| lateral(&s.2)).fold(0.0, f64::max);
    let depth = |p: &nalgebra::Vector3<f64>| top - chamfer - p.z;
    let t_in = samples.iter().find(|s| depth(&s.1) > 0.009).map(|s| s.0);
    let (_, end, f_end) = *samples.last().unwrap();
    let off = (end.x - xh).hypot(end.y - yh);
    println!(
        "passive: touched {:.4} mm from the axis; lateral force <= {worst:.3} N, {:.3} N at the end; 9 mm in {:.3} s after the touch; end {:.3} mm into the hole, {:.3} mm off its axis (the flange's tool point {:.3} mm off)",
        (touched.x - xh).hypot(touched.y - yh) * 1e3,
        lateral(&f_end),
        t_in.map_or(f64::NAN, |t| t - t_touch),
        depth(&end) * 1e3,
        off * 1e3,
        (judged.tip(judged.rows.last().unwrap()).x - xh).abs() * 1e3
    );
    assert_eq!(run.code, 0, "{run:?}");
    // Measured: in 10.000 mm, the tip against the bore's wall 0.503 mm off the axis (the wall's
    // 3 µm under 0.6 N), the lateral force at most 0.655 N (the active run's: 8.3 N).
    assert!(depth(&end) > 0.009, "only {} m into the hole", depth(&end));
    assert!(
        (end.x - xh).abs() <= clearance + 1e-5 && (end.y - yh).abs() <= clearance,
        "end {end:?}: {off} m off the axis"
    );
    assert!(worst < 2.0, "lateral force {worst} N");
}
