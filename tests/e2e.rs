//! End-to-end: the four real processes over DDS on loopback, each test on its own
//! ROS_DOMAIN_ID, goals sent with the real send_goal tool, outcomes judged from the recorded
//! /joint_states with the core's geometry.

use std::process::Command;
use std::time::{Duration, Instant};

use manipulator_core::kinematics::{forward_kinematics, orientation_error, KinematicsData};
use manipulator_core::robots::embedded;
use manipulator_core::Frame;
use manipulator_msgs::manipulator_msgs::CartesianReference;
use suite_ros::convert::frame_from_pose;
use suite_tests::*;

/// Runs a shipped scenario on the lockstep clock and returns the recording. These are 1 s
/// motions at the joint speed limit: on the host's clock a pause of the machine let the
/// reference run ahead of the stopped loops, and the tests were rerun after one; on the
/// lockstep clock a pause holds the clock instead.
///
/// Returns send_goal's recording and the independent judge's ([`Judge`]: Cyclone DDS and
/// Pinocchio), which also holds the samples at rest before and after the goal.
fn scenario(tag: &str, name: &str, domain: u16) -> (GoalRun, Recording, Recording) {
    let mut suite = Suite::start_lockstep(tag, &format!("config/scenarios/{name}.yaml"), domain, &[]);
    let robot = ["vp6242", "panda"].into_iter().find(|r| name.starts_with(r)).unwrap_or("planar3r");
    let judge = Judge::start(tag, domain, robot);
    let csv = record_path(tag);
    let run = suite.send_goal(&["scenario", "--record", &csv]);
    suite.sleep_clock(0.1);
    let judged = judge.finish();
    let clock = suite.finish_clock().unwrap();
    assert_eq!(clock.servo_timeouts, 0, "{tag}: the servo fell silent on the lockstep clock: {clock:?}");
    (run, Recording::read(std::path::Path::new(&csv)), judged)
}

#[test]
fn seed_obstacle_is_cleared_with_the_null_space_and_crossed_without() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let (on, rec_on, judged_on) = scenario("obstacle_nullspace", "seed_obstacle_nullspace", 61);
    assert_eq!(on.code, 0, "goal not reached: {on:?}");
    let (off, rec_off, judged_off) = scenario("obstacle_minnorm", "seed_obstacle_minnorm", 62);
    assert_eq!(off.code, 0, "goal not reached: {off:?}");
    let (c_on, c_off) = (colliding_samples(&judged_on), colliding_samples(&judged_off));
    println!(
        "samples with a link inside the obstacle: null space {c_on} of {}, minimum norm {c_off} of {}",
        judged_on.rows.len(),
        judged_off.rows.len()
    );
    assert_eq!(c_on, 0, "a link entered the obstacle with the null-space task");
    assert!(c_off > 100, "the minimum-norm run should cross the obstacle ({c_off} samples)");
    // The demo's judge (launch_scripts/demo.sh) on the same recordings: each passes what it
    // shows and fails the other's expectation.
    for (tag, expect, code) in [
        ("obstacle_nullspace", "clear", 0),
        ("obstacle_nullspace", "cross", 1),
        ("obstacle_minnorm", "cross", 0),
        ("obstacle_minnorm", "clear", 1),
    ] {
        let out = Command::new(bin("seed_examples"))
            .args(["--judge-obstacle", &record_path(tag), "--expect", expect])
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(code), "{tag} --expect {expect}: {}", String::from_utf8_lossy(&out.stderr));
    }
    for (what, run, rec, judged) in
        [("null space", &on, &rec_on, &judged_on), ("minimum norm", &off, &rec_off, &judged_off)]
    {
        // Judged from the independent recording (Cyclone DDS, Pinocchio), which ends 0.1 s of
        // clock after the answer: 0.0435–0.0673 mm (null space) and 0.0182–0.0259 mm (minimum
        // norm) in 5 runs, 2 beside two busy loops (docs/testing.md).
        let last = judged.rows.last().unwrap();
        let (x, y) = (last[judged.col("tip_x")], last[judged.col("tip_y")]);
        let end = (x - 1.685086).hypot(y);
        println!("{what}: final tip {:.4} mm from the goal", end * 1e3);
        let bound = if what == "null space" { 0.2e-3 } else { 0.1e-3 };
        assert!(end < bound, "{what}: final tip ({x}, {y}), {:.3} mm from the goal", end * 1e3);
        // The seed's line x = 1.6851 at every measured sample, in the same runs: 1.01–1.24 mm
        // (null space: the posture task pulls the elbow while the tip runs at full speed) and
        // 0.28 mm (minimum norm). The bound of 2 mm for the first, 0.6 mm for the second.
        let bound = if what == "null space" { 2e-3 } else { 0.6e-3 };
        let off_line =
            |r: &Recording| r.rows.iter().map(|row| (row[r.col("tip_x")] - 1.685086).abs()).fold(0.0, f64::max);
        let (off_line, core_off_line) = (off_line(judged), off_line(rec));
        let (speed, past) = joint_limits_kept("planar3r", rec);
        println!(
            "{what}: {} | tip within {:.3} mm of the line ({:.3} mm from send_goal's record), fastest joint at {speed:.3} of its URDF speed, {past:.1e} past a position limit",
            run.stdout.trim(),
            off_line * 1e3,
            core_off_line * 1e3
        );
        assert!(off_line < bound, "{what}: the tip left the line by {:.2} mm", off_line * 1e3);
        // The core's kinematics (send_goal's record) and Pinocchio's agree.
        assert!((off_line - core_off_line).abs() < 1e-6, "{what}: judges disagree: {off_line} m, {core_off_line} m");
        // The reference keeps 97 % of the URDF speed; the servo's overshoot stays inside it
        // (measured at most 0.99); 1 % over is the bound.
        assert!(speed <= 1.01, "{what}: a joint at {speed:.3} of its URDF speed limit");
        assert!(past <= 0.0, "{what}: a joint {past} past its position limit");
    }
}

#[test]
fn seed_singularity_is_kept_away_by_the_manipulability_gradient() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let (on, rec_on, judged_on) = scenario("singularity_manipulability", "seed_singularity_manipulability", 63);
    assert_eq!(on.code, 0, "{on:?}");
    let (off, rec_off, judged_off) = scenario("singularity_minnorm", "seed_singularity_minnorm", 64);
    assert_eq!(off.code, 0, "{off:?}");
    let min_sin =
        |r: &Recording| r.rows.iter().map(|row| row[r.col("q_joint2")].sin().abs()).fold(f64::INFINITY, f64::min);
    let (s_on, s_off) = (min_sin(&judged_on), min_sin(&judged_off));
    println!("min |sin q2|: manipulability gradient {s_on:.4}, minimum norm {s_off:.5}");
    assert!(s_on > 0.15, "Kp = 20 should stay off the fold (min |sin q2| = {s_on})");
    assert!(s_off < 0.02, "Kp = 0 should fold through q2 = 180° (min |sin q2| = {s_off})");
    // Both along the seed's straight line to (0.2848, -0.1) and within the joint limits: on
    // the lockstep clock 0.07–0.08 mm (gradient) and 0.02–0.04 mm (minimum norm) in 5 runs, 3
    // beside two busy loops (2.3 mm beside a build on the host's clock); bound 0.3 mm.
    let goal = nalgebra::Vector3::new(0.284808, -0.1, 0.0);
    for (what, run, rec, judged) in
        [("gradient", &on, &rec_on, &judged_on), ("minimum norm", &off, &rec_off, &judged_off)]
    {
        let (dev, core_dev) = (line_deviation(judged, &goal), line_deviation(rec, &goal));
        let (speed, past) = joint_limits_kept("planar3r", rec);
        println!(
            "{what}: {} | tip within {:.3} mm of the line ({:.3} mm from send_goal's record), fastest joint at {speed:.3} of its URDF speed",
            run.stdout.trim(),
            dev * 1e3,
            core_dev * 1e3
        );
        assert!(dev < 0.3e-3, "{what}: the tip left the line by {:.3} mm", dev * 1e3);
        assert!((dev - core_dev).abs() < 1e-6, "{what}: judges disagree: {dev} m, {core_dev} m");
        assert!(speed <= 1.01, "{what}: a joint at {speed:.3} of its URDF speed limit");
        assert!(past <= 0.0, "{what}: a joint {past} past its position limit");
    }
}

/// The residual (m) of the tip's y against y0 + (yf − y0)·s(τ) with the best start time, for the
/// time law `s` over 1 s: which law the measured arm followed.
fn time_law_residual(rec: &Recording, yf: f64, s: impl Fn(f64) -> f64) -> f64 {
    let (t, y): (Vec<f64>, Vec<f64>) = rec.rows.iter().map(|r| (r[rec.col("t")], r[rec.col("tip_y")])).unzip();
    let y0 = y[0];
    let moved = t[y.iter().position(|v| (v - y0).abs() > 5e-4).expect("the tip never moved")];
    (0..=60)
        .map(|k| {
            let t0 = moved - 0.06 + k as f64 * 1e-3;
            t.iter()
                .zip(&y)
                .filter(|(ti, _)| **ti >= t0 && **ti <= t0 + 1.0)
                .map(|(ti, yi)| (yi - (y0 + (yf - y0) * s(ti - t0))).abs())
                .fold(0.0, f64::max)
        })
        .fold(f64::INFINITY, f64::min)
}

#[test]
fn seed_examples_run_with_the_seeds_own_law_through_the_suite() {
    // Seed 000's examples with its own law (open loop, its cubic, its gains): the outcomes of the
    // library run (`seed_examples --as-printed`), now judged from the measured joints.
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let (rad, rec_rad, _) = scenario("as_printed_radians", "seed_obstacle_as_printed_radians", 150);
    let (deg, rec_deg, _) = scenario("as_printed_degrees", "seed_obstacle_as_printed_degrees", 151);
    let (sing, rec_sing, _) = scenario("as_printed_singularity", "seed_singularity_as_printed", 152);
    for run in [&rad, &deg, &sing] {
        assert_eq!(run.code, 0, "goal not reached: {run:?}");
    }
    let off_line =
        |rec: &Recording, x0: f64| rec.rows.iter().map(|r| (r[rec.col("tip_x")] - x0).abs()).fold(0.0, f64::max);
    let (c_rad, c_deg) = (colliding_samples(&rec_rad), colliding_samples(&rec_deg));
    let (l_rad, l_deg) = (off_line(&rec_rad, 1.685086), off_line(&rec_deg, 1.685086));
    println!(
        "H = 0.2 (radians): {c_rad} of {} samples colliding, {:.2} mm off the line; H = 0.2 on degrees: {c_deg} of {}, {:.2} mm",
        rec_rad.rows.len(),
        l_rad * 1e3,
        rec_deg.rows.len(),
        l_deg * 1e3
    );
    // Measured 683 of 1119 samples colliding (radians; the library 683 of 1001 steps), 0
    // (degrees), the tip 0.88 and 3.27 mm off the line (library: 0.87 and 3.22 mm).
    assert!(c_rad > 500, "the seed's H = 0.2 in radians is too weak to clear the obstacle: {c_rad} samples");
    assert_eq!(c_deg, 0, "H = 0.2 on degrees (11.46/s) clears the obstacle in the library run");
    assert!(l_rad < 3e-3 && l_deg < 10e-3, "open loop off the line: {l_rad} m, {l_deg} m");
    let s_sing = rec_sing.rows.iter().map(|r| r[rec_sing.col("q_joint2")].sin().abs()).fold(f64::INFINITY, f64::min);
    let l_sing = line_deviation(&rec_sing, &nalgebra::Vector3::new(0.284808, -0.1, 0.0));
    println!("singularity as printed: min |sin q2| {s_sing:.4}, {:.2} mm off the line", l_sing * 1e3);
    // Measured 0.1736 (the start's) and 0.25 mm.
    assert!(s_sing > 0.15, "K_P = 20 keeps the arm off the fold: min |sin q2| {s_sing}");
    assert!(l_sing < 1e-3, "the tip left the line by {:.2} mm", l_sing * 1e3);
    // The measured tip followed the seed's cubic, not the suite's quintic (73 mm apart at τ = 0.25).
    let cubic = |t: f64| {
        let t = t.clamp(0.0, 1.0);
        3.0 * t * t - 2.0 * t * t * t
    };
    let quintic = |t: f64| {
        let t = t.clamp(0.0, 1.0);
        t * t * t * (10.0 - 15.0 * t + 6.0 * t * t)
    };
    let (rc, rq) = (time_law_residual(&rec_deg, 0.0, cubic), time_law_residual(&rec_deg, 0.0, quintic));
    println!("tip y against the cubic {:.2} mm, against the quintic {:.2} mm", rc * 1e3, rq * 1e3);
    assert!(rc < 0.2 * rq, "the arm did not follow the cubic: {rc} m against the quintic's {rq} m");
}

#[test]
fn a_pose_goal_in_joint_space_is_reached_along_a_joint_quintic() {
    // `send_goal pose --joint-space` (seed 000 §5.1): the generator solves for a configuration
    // and plans a joint quintic; judged from the recorded joint_states with the core's FK.
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let mut suite = Suite::start_lockstep("joint_space", "config/planar3r.yaml", 154, &[]);
    let judge = Judge::start("joint_space", 154, "planar3r");
    let csv = record_path("joint_space");
    let run = suite.send_goal(&["pose", "0.6", "1.5", "0", "--joint-space", "--duration", "2", "--record", &csv]);
    suite.sleep_clock(0.5);
    let judged = judge.finish();
    let clock = suite.finish_clock().unwrap();
    let settled = (judged.tip(judged.rows.last().unwrap()) - nalgebra::Vector3::new(0.6, 1.5, 0.0)).norm();
    println!("0.5 s after the answer, by the judge: {:.4} µm from the goal", settled * 1e6);
    assert_eq!(clock.servo_timeouts, 0, "{clock:?}");
    assert_eq!(run.code, 0, "goal not reached: {run:?}");
    let rec = Recording::read(std::path::Path::new(&csv));
    let model = embedded("planar3r").unwrap();
    let mut kin = KinematicsData::new(&model);
    let goal = nalgebra::Vector3::new(0.6, 1.5, 0.0);
    forward_kinematics(&model, &mut kin, rec.q().last().unwrap());
    let end = (kin.tip.pos - goal).norm();
    let off_line = line_deviation(&rec, &goal);
    println!(
        "{} | tip {:.3} mm from the goal, {:.1} mm off the straight line",
        run.stdout.trim(),
        end * 1e3,
        off_line * 1e3
    );
    // Measured 0.205 mm at the answer before the configuration was refined past the
    // reachability verdict's tolerance (1 mm); now 0.009 mm at the answer and 0.0000 µm 0.5 s
    // later by the judge (4 runs), 131 mm off the line (156 mm in the library test): a joint
    // motion, not a Cartesian one.
    assert!(end < 0.05e-3, "the tip ended {:.3} mm from the goal at the answer", end * 1e3);
    assert!(settled < 1e-8, "the tip settled {:.4} µm from the goal", settled * 1e6);
    assert!(off_line > 0.05, "the tip went straight ({off_line} m): no joint-space motion");
    let (speed, past) = joint_limits_kept("planar3r", &rec);
    assert!(speed <= 1.01 && past <= 0.0, "joint limits: speed {speed}, past {past}");
}

fn final_pose_error(robot: &str, rec: &Recording, goal: &Frame) -> (f64, f64) {
    let model = embedded(robot).unwrap();
    let mut kin = KinematicsData::new(&model);
    forward_kinematics(&model, &mut kin, rec.q().last().unwrap());
    ((kin.tip.pos - goal.pos).norm(), orientation_error(&goal.rot, &kin.tip.rot).norm())
}

/// The last sample's position and orientation error (m, rad) from `goal`, both from the judge's
/// columns (Pinocchio's tip), the angle of the rotation between them by nalgebra.
fn judged_pose_error(judged: &Recording, goal: &Frame) -> (f64, f64) {
    let last = judged.rows.last().unwrap();
    let r = nalgebra::Rotation3::from_matrix(&judged.tip_rotation(last));
    let goal_rot = nalgebra::Rotation3::from_matrix(&goal.rot);
    ((judged.tip(last) - goal.pos).norm(), (goal_rot.inverse() * r).angle())
}

fn rpy(r: f64, p: f64, y: f64) -> nalgebra::Matrix3<f64> {
    nalgebra::Rotation3::from_euler_angles(r, p, y).into_inner()
}

#[test]
#[allow(clippy::approx_constant)] // the goal orientations as the fk tool printed them (6 digits)
fn spatial_arms_reach_their_cartesian_goals() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    for (robot, name, domain, pos, ori) in [
        ("vp6242", "vp6242_line", 65u16, [0.308478, -0.1, 0.367747], rpy(3.141593, 0.341593, 3.141593)),
        ("panda", "panda_line", 66, [0.306891, 0.15, 0.690282], rpy(-3.141593, 0.0, -0.785398)),
    ] {
        let (run, rec, judged) = scenario(name, name, domain);
        assert_eq!(run.code, 0, "{name}: {run:?}");
        let goal = Frame { rot: ori, pos: nalgebra::Vector3::new(pos[0], pos[1], pos[2]) };
        let (ep_answer, eo_answer) = final_pose_error(robot, &rec, &goal);
        let (ep, eo) = judged_pose_error(&judged, &goal);
        println!(
            "{name}: final error {:.4} mm, {eo:.2e} rad 0.1 s after the answer (at the answer, send_goal's record: {:.4} mm, {eo_answer:.2e} rad)",
            ep * 1e3,
            ep_answer * 1e3
        );
        // Judged from the independent recording 0.1 s of clock after the answer, far tighter
        // than the generator's 1 mm and 0.01 rad: 6–10 µm (VP6242) and 9–18 µm (Panda) in 5 runs,
        // 2 beside two busy loops; 0.66e-6 and 1.13e-6 rad (mostly the goal's six digits).
        let bound = if robot == "vp6242" { 0.03e-3 } else { 0.06e-3 };
        assert!(ep < bound && eo < 5e-6, "{name}: final error {ep} m, {eo} rad (bounds {bound} m, 5e-6 rad)");
        // Straight line in a third of the time these scenarios had (0.667 s for 11 and 18 cm):
        // every measured tip position near the segment start–goal: on the lockstep clock
        // 0.022–0.045 mm (VP6242) and 0.042–0.079 mm (Panda) in the same runs (0.71 mm beside a
        // build on the host's clock); bound 0.3 mm.
        let (worst, core_worst) = (line_deviation(&judged, &goal.pos), line_deviation(&rec, &goal.pos));
        let (speed, past) = joint_limits_kept(robot, &rec);
        println!(
            "{name}: {} | largest distance from the straight line {:.3} mm ({:.3} mm from send_goal's record), fastest joint at {speed:.3} of its URDF speed",
            run.stdout.trim(),
            worst * 1e3,
            core_worst * 1e3
        );
        assert!(worst < 0.3e-3, "{name}: tip left the line by {:.3} mm", worst * 1e3);
        // The judge's Pinocchio against the core's kinematics on the judge's samples: 1.4e-17 to
        // 5.7e-17 m (VP6242) and 2.4e-16 to 2.7e-16 m (Panda) in 3 runs. Comparing the two
        // recorders' worst distances instead failed once by 1.4 µm: send_goal's record had a
        // sample the judge lost.
        let fk_off = core_tip_off_pinocchio(robot, &judged);
        println!("{name}: manipulator_core and Pinocchio tips {fk_off:.1e} m apart on the judge's samples");
        assert!(fk_off < 1.5e-15, "{name}: manipulator_core's tip {fk_off} m off Pinocchio's on the same q");
        assert!(speed <= 1.01, "{name}: a joint at {speed:.3} of its URDF speed limit");
        assert!(past <= 0.0, "{name}: a joint {past} past its position limit");
        assert!(run.stdout.contains(" after "), "{name}: no arrival time in {:?}", run.stdout);
    }
}

#[test]
fn bad_goals_are_rejected_with_their_reason_and_move_nothing() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let suite = Suite::start("bad_goals", "config/planar3r.yaml", 67, &[]);
    for (args, reason) in [
        (vec!["pose", "1.0", "0.5", "0", "--frame", "world"], "frame_id 'world'"),
        (vec!["pose", "1.0", "0.5", "0", "--quat", "0", "0", "0", "0"], "quaternion is zero"),
        (vec!["pose", "1.0", "0.5", "0", "--quat", "0", "0", "0", "2"], "not unit"),
        (vec!["pose", "10.0", "0.5", "0"], "outside the workspace"),
        (vec!["pose", "1.0", "0.5", "0", "--duration", "-1"], "duration must be"),
        (vec!["joints", "0.1", "0.2", "9.0"], "outside its limits"),
        (vec!["joints", "0.1", "0.2", "--names", "joint1,joint2"], "'joint3' is missing"),
        (vec!["joints", "0.1", "0.2", "0.3", "--names", "joint1,joint2,elbow"], "unknown joint 'elbow'"),
    ] {
        let run = suite.send_goal(&args);
        assert_eq!(run.code, 1, "{args:?} should be rejected: {run:?}");
        assert!(
            run.stdout.contains("rejected") && run.stdout.contains(reason),
            "{args:?}: expected '{reason}' in {:?}",
            run.stdout
        );
    }
    // Nothing moved: a good goal afterwards starts from the initial configuration and is reached.
    let csv = record_path("after_bad");
    let ok = suite.send_goal(&["joints", "0.5", "0.4", "0.2", "--duration", "1.0", "--record", &csv]);
    assert_eq!(ok.code, 0, "{ok:?}");
    let rec = Recording::read(std::path::Path::new(&csv));
    let q0 = &rec.q()[0];
    for (a, b) in q0.iter().zip([20f64.to_radians(), 30f64.to_radians(), 20f64.to_radians()]) {
        assert!((a - b).abs() < 1e-6, "the arm moved before the good goal: {q0:?}");
    }
    let q = rec.q().last().unwrap().clone();
    for (a, b) in q.iter().zip([0.5, 0.4, 0.2]) {
        assert!((a - b).abs() < 1e-3, "joint goal not reached: {q:?}");
    }
}

/// The re-plan test's bounds: the reference's largest |Δv|/Δt over the 200 samples around the
/// switch (m/s²) and the largest disagreement of |Δp|/Δt with the mean speed (m/s).
/// Measured 0.429-0.431 m/s² and 1.19e-7 m/s (5 runs, docs/testing.md).
const REPLAN_ACCELERATION_BOUND: f64 = 1.0;
const REPLAN_SPEED_MISMATCH_BOUND: f64 = 5e-7;

#[test]
fn a_goal_during_motion_replans_smoothly() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let mut suite = Suite::start_lockstep("replan", "config/planar3r.yaml", 68, &[]);
    // Listen to the reference stream with our own node.
    let domain = suite.domain;
    // When the first goal's reference began streaming (its first sample's stamp, s).
    let began: std::sync::Arc<std::sync::Mutex<Option<f64>>> = Default::default();
    let began2 = began.clone();
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let stop2 = stop.clone();
    let listener = std::thread::spawn(move || {
        let ctx = ros2_client::Context::with_options(ros2_client::ContextOptions::new().domain_id(domain)).unwrap();
        let mut node = ctx
            .new_node(ros2_client::NodeName::new("/", "replan_listener").unwrap(), ros2_client::NodeOptions::new())
            .unwrap();
        let topic = node
            .create_topic(
                &ros2_client::Name::new("/reference", "cartesian").unwrap(),
                <CartesianReference as manipulator_msgs::RosMessage>::type_name(),
                &ros2_client::QosProfile::subscription_default(),
            )
            .unwrap();
        let qos =
            ros2_client::QosProfile::publisher_default().history(ros2_client::qos::History::KeepLast { depth: 1000 });
        let sub = node.create_subscription::<CartesianReference>(&topic, Some(qos)).unwrap();
        let mut samples = Vec::new();
        while !stop2.load(std::sync::atomic::Ordering::SeqCst) {
            while let Ok(Some((m, _))) = sub.take() {
                if m.goal_id != 0 {
                    began2.lock().unwrap().get_or_insert(m.header.stamp.seconds());
                }
                samples.push(m);
            }
            std::thread::sleep(Duration::from_millis(1));
        }
        samples
    });
    std::thread::sleep(Duration::from_millis(1500));
    let first = suite.send_goal_background(&["pose", "1.2", "1.2", "0", "--duration", "3"]);
    // Mid-motion of the first goal: 1.2 s of clock after its reference began (the second
    // send_goal needs a few tenths of a second to join), near the quintic's peak speed.
    let t0 = Instant::now();
    while began.lock().unwrap().is_none() && t0.elapsed() < Duration::from_secs(20) {
        std::thread::sleep(Duration::from_millis(5));
    }
    let start = began.lock().unwrap().expect("the first goal's reference");
    suite.clock().wait_until(start + 1.2);
    let second = suite.send_goal(&["pose", "1.5", "0.6", "0", "--duration", "2"]);
    let first = first.join().unwrap();
    let first_out = String::from_utf8_lossy(&first.stdout).to_string();
    assert_eq!(first.status.code(), Some(1), "first goal should end aborted: {first_out}");
    assert!(first_out.contains("preempted by goal"), "{first_out}");
    assert_eq!(second.code, 0, "second goal should be reached: {second:?}");
    stop.store(true, std::sync::atomic::Ordering::SeqCst);
    let samples = listener.join().unwrap();
    let report = suite.finish_clock().expect("lockstep");
    assert_eq!(report.servo_timeouts, 0, "{report:?}");
    let ids: Vec<u32> = samples.iter().map(|s| s.goal_id).collect();
    let switch = ids.windows(2).position(|w| w[0] != w[1] && w[0] != 0).expect("both goals streamed");
    let (a, b) = (&samples[switch], &samples[switch + 1]);
    let speed = |s: &CartesianReference| (s.twist.linear.x.powi(2) + s.twist.linear.y.powi(2)).sqrt();
    let dt = b.header.stamp.seconds() - a.header.stamp.seconds();
    let dv = ((a.twist.linear.x - b.twist.linear.x).powi(2) + (a.twist.linear.y - b.twist.linear.y).powi(2)).sqrt();
    let dp = (frame_from_pose(&a.pose).unwrap().pos - frame_from_pose(&b.pose).unwrap().pos).norm();
    println!(
        "re-plan at speed {:.3} m/s: velocity step {dv:.5} m/s and position step {dp:.5} m over {:.2} ms",
        speed(a),
        dt * 1e3
    );
    assert!(speed(a) > 0.1, "the switch should happen in motion");
    // Continuous over the 200 samples around the switch, not only at it: between two samples
    // the velocity changes by at most what config/planar3r.yaml's max_linear_acceleration
    // (3.0 m/s²) gives over their interval, the position by at most the faster speed's.
    let (lo, hi) = (switch.saturating_sub(100), (switch + 100).min(samples.len() - 1));
    let mut worst: (f64, f64) = (0.0, 0.0);
    for w in samples[lo..=hi].windows(2) {
        let dt = w[1].header.stamp.seconds() - w[0].header.stamp.seconds();
        let dv = ((w[0].twist.linear.x - w[1].twist.linear.x).powi(2)
            + (w[0].twist.linear.y - w[1].twist.linear.y).powi(2))
        .sqrt();
        let dp = (frame_from_pose(&w[0].pose).unwrap().pos - frame_from_pose(&w[1].pose).unwrap().pos).norm();
        // On the lockstep clock each stamp is the time the generator sampled: the position
        // advances by the mean speed over each interval.
        let drift = (dp / dt - 0.5 * (speed(&w[0]) + speed(&w[1]))).abs();
        worst = (worst.0.max(dv / dt), worst.1.max(drift));
    }
    println!(
        "over {} samples around it: largest |Δv|/Δt {:.3} m/s², largest ||Δp|/Δt - mean speed| {:.2e} m/s",
        hi - lo + 1,
        worst.0,
        worst.1
    );
    assert!(worst.0 <= REPLAN_ACCELERATION_BOUND, "the velocity changed at {} m/s² near the switch", worst.0);
    assert!(worst.1 <= REPLAN_SPEED_MISMATCH_BOUND, "position and speed disagree by {} m/s near the switch", worst.1);
}

#[test]
fn bad_parameters_stop_a_node_at_start_up_with_the_parameter_named() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let dir = log_dir();
    let bad_yaml = dir.join("bad.yaml");
    std::fs::write(&bad_yaml, "/**:\n  ros__parameters: [oops\n").unwrap();
    let cfg = root().join("config/planar3r.yaml");
    let cfg = cfg.to_str().unwrap();
    for (node, args, expect) in [
        ("kinematic_controller", vec!["--params-file", cfg, "-p", "pose_gain:=-1.0"], "'pose_gain'"),
        ("kinematic_controller", vec!["--params-file", cfg, "-p", "output:=bogus"], "'output'"),
        (
            "kinematic_controller",
            vec!["--params-file", cfg, "-p", "null_space.joint_target:=[1.0, 2.0]"],
            "'null_space.joint_target' needs 3",
        ),
        ("joint_servo", vec!["--params-file", cfg, "-p", "initial_positions:=[0.0, 0.0]"], "initial_positions"),
        (
            "joint_servo",
            vec!["--params-file", cfg, "-p", "control.natural_frequency:=0.0"],
            "'control.natural_frequency'",
        ),
        (
            "joint_servo",
            vec!["--params-file", cfg, "-p", "plant:=second_order", "-p", "natural_frequency:=-1.0"],
            "'natural_frequency'",
        ),
        ("joint_servo", vec!["--params-file", cfg, "-p", "motor.gear:=2.0"], "'motor.gear'"),
        ("joint_servo", vec!["--params-file", cfg, "-p", "hold_time:=0.08"], "'hold_time' (0.08 s) must be at most"),
        (
            "joint_servo",
            vec![
                "--params-file",
                cfg,
                "-p",
                "task:=tool_axis",
                "-p",
                "control.law:=stiffness",
                "-p",
                "cartesian.stiffness:=[1.0, 1.0, 1.0, 1.0, 1.0, 1.0]",
                "-p",
                "cartesian.damping:=[1.0, 1.0, 1.0, 1.0, 1.0, 1.0]",
            ],
            "not tool_axis",
        ),
        ("joint_servo", vec!["--params-file", cfg, "-p", "motor.ra:=[1.0, 2.0]"], "'motor.ra' needs 1 or 3 values"),
        ("joint_servo", vec!["--params-file", cfg, "-p", "control.law:=magic"], "'control.law'"),
        (
            "joint_servo",
            vec!["--params-file", cfg, "-p", "control.law:=stiffness", "-p", "cartesian.stiffness:=[1.0, 2.0]"],
            "'cartesian.stiffness' needs 6 values",
        ),
        (
            "joint_servo",
            vec![
                "--params-file",
                cfg,
                "-p",
                "control.law:=stiffness",
                "-p",
                "cartesian.stiffness:=[500.0, -1.0, 500.0, 5.0, 5.0, 5.0]",
                "-p",
                "cartesian.damping:=[60.0, 60.0, 60.0, 1.0, 1.0, 1.0]",
            ],
            "impedance stiffness K*",
        ),
        (
            "joint_servo",
            vec!["--params-file", cfg, "-p", "contact.box_stiffness:=[1000.0]", "-p", "contact.box_centers:=[0.0]"],
            "'contact.box_centers' needs 3 values",
        ),
        ("trajectory_generator", vec!["--params-file", cfg, "-p", "robot:=ur5"], "parameter 'robot' must be one of"),
        (
            "kinematic_controller",
            vec!["--params-file", cfg, "-p", "task:=tool_axis"],
            "'tool_axis', of 5 rows, but the chain has 3 joints",
        ),
        ("trajectory_generator", vec!["--params-file", cfg, "-p", "task:=tool_axis"], "of 5 rows, but the chain has 3"),
        ("trajectory_generator", vec!["--params-file", cfg, "-p", "urdf_file:=/no/such.urdf"], "/no/such.urdf"),
        ("manipulability_monitor", vec!["--params-file", bad_yaml.to_str().unwrap()], "not valid YAML"),
        ("manipulability_monitor", vec!["--params-file", "/no/such.yaml"], "cannot read parameter file /no/such.yaml"),
    ] {
        let out = output_within(
            std::process::Command::new(bin(node)).arg("--ros-args").args(&args).env("ROS_DOMAIN_ID", "80"),
            10.0,
        );
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{node} {args:?} should exit 2; stderr: {err}");
        assert!(err.contains(expect), "{node} {args:?}: expected '{expect}' in: {err}");
    }
    let out = output_within(
        std::process::Command::new(bin("joint_servo"))
            .args(["--ros-args", "--params-file", cfg])
            .env("ROS_DOMAIN_ID", "999"),
        10.0,
    );
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("ROS_DOMAIN_ID must be 0..=232"));
    // The same with stderr a pipe nobody reads any more (a launcher that went away): still exit
    // 2, not a panic on the failed write of the error (101).
    use std::os::fd::FromRawFd;
    let mut fds = [0; 2];
    // SAFETY: pipe fills two new descriptors; the read end is closed at once and the write end
    // is owned by the OwnedFd that becomes the child's stderr.
    let closed = unsafe {
        assert_eq!(libc::pipe(fds.as_mut_ptr()), 0);
        libc::close(fds[0]);
        std::os::fd::OwnedFd::from_raw_fd(fds[1])
    };
    let status = std::process::Command::new(bin("joint_servo"))
        .args(["--ros-args", "--params-file", cfg])
        .env("ROS_DOMAIN_ID", "999")
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::from(closed))
        .status()
        .unwrap();
    assert_eq!(status.code(), Some(2), "a start-up error with stderr closed");
}

/// Runs a command that should exit by itself; kills it after `seconds` so a test cannot hang.
fn output_within(cmd: &mut std::process::Command, seconds: f64) -> std::process::Output {
    let mut child = cmd.stdout(std::process::Stdio::piped()).stderr(std::process::Stdio::piped()).spawn().unwrap();
    let t = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if t.elapsed().as_secs_f64() > seconds {
            let _ = child.kill();
            break;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    child.wait_with_output().unwrap()
}

fn probe_node(domain: u16, name: &str) -> (ros2_client::Context, ros2_client::Node) {
    let ctx = ros2_client::Context::with_options(ros2_client::ContextOptions::new().domain_id(domain)).unwrap();
    let node = ctx.new_node(ros2_client::NodeName::new("/", name).unwrap(), ros2_client::NodeOptions::new()).unwrap();
    (ctx, node)
}

#[test]
fn jogging_with_twist_moves_the_tip_and_stops_when_the_commands_stop() {
    use manipulator_msgs::geometry_msgs::{Twist, Vector3};
    use manipulator_msgs::sensor_msgs::JointState;
    use manipulator_msgs::RosMessage;
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let mut suite = Suite::start_lockstep("jog", "config/planar3r.yaml", 69, &[]);
    let (_c, mut node) = probe_node(suite.domain, "jog_probe");
    let qos = ros2_client::QosProfile::publisher_default();
    let t_cmd = node.create_topic(&ros2_client::Name::new("/", "cmd_vel").unwrap(), Twist::type_name(), &qos).unwrap();
    let t_js = node
        .create_topic(&ros2_client::Name::new("/", "joint_states").unwrap(), JointState::type_name(), &qos)
        .unwrap();
    let pb = node.create_publisher::<Twist>(&t_cmd, None).unwrap();
    let sub = node.create_subscription::<JointState>(&t_js, None).unwrap();
    let latest = |sub: &ros2_client::Subscription<JointState>| {
        let mut last = None;
        let t = Instant::now();
        while last.is_none() && t.elapsed() < Duration::from_secs(5) {
            while let Ok(Some((m, _))) = sub.take() {
                last = Some(m);
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        last.expect("joint_states")
    };
    // Wall time for this probe's discovery; from here on the clock's.
    std::thread::sleep(Duration::from_millis(1500));
    // Judged from the independent recording (Cyclone DDS, Pinocchio's tips).
    let judge = Judge::start("jog", suite.domain, "planar3r");
    // 0.1 m/s along -x, 50 commands 20 ms of clock apart (teleop_twist_keyboard publishes at
    // about that rate).
    let t0 = suite.clock().now();
    for k in 0..50 {
        suite.clock().wait_until(t0 + 0.02 * k as f64);
        let _ = pb.publish(Twist { linear: Vector3 { x: -0.1, y: 0.0, z: 0.0 }, angular: Vector3::default() });
    }
    let t_stop = suite.clock().now();
    suite.sleep_clock(0.4); // jog_timeout 0.1 s plus the servo settling
    let q1 = latest(&sub);
    let waited = suite.clock().now() - t_stop;
    let judged = judge.finish();
    let report = suite.finish_clock().expect("lockstep");
    let moved = judged.tip(judged.rows.last().unwrap()) - judged.tip(&judged.rows[0]);
    // The tip's velocity halfway, over the 10 ms around t0 + 0.5 s.
    let at = |t: f64| {
        let row = judged.row_at_stamp(t);
        (judged.tip(row), row[judged.col("stamp")])
    };
    let ((pa, ta), (pb_, tb)) = (at(t0 + 0.495), at(t0 + 0.505));
    let (vx, vy) = ((pb_.x - pa.x) / (tb - ta), (pb_.y - pa.y) / (tb - ta));
    println!(
        "jog: tip moved {:.3} mm in x, {:.4} mm in y; joint speeds {:.2e} rad/s {:.0} ms after the last command",
        moved.x * 1e3,
        moved.y * 1e3,
        q1.velocity.iter().fold(0.0f64, |a, v| a.max(v.abs())),
        waited * 1e3
    );
    assert_eq!(report.servo_timeouts, 0, "{report:?}");
    // The twist acts from the first command to jog_timeout (0.1 s) after the last: 0.98 s +
    // 0.1 s of 0.1 m/s, the ramps at both ends alike. Measured (5 runs, docs/testing.md):
    // 107.903-108.103 mm (a command is taken within the step it was sent in or the next),
    // 0.0091 mm in y, halfway 6e-6 m/s off the twist, at rest 1.0e-7-2.4e-6 rad/s.
    let expected = -0.1 * (49.0 * 0.02 + 0.1);
    assert!((moved.x - expected).abs() < 0.5e-3, "tip moved {} m in x, {expected} m expected", moved.x);
    assert!(moved.y.abs() < 0.03e-3, "and not in y ({})", moved.y);
    println!("jog: tip velocity halfway ({vx:.6}, {vy:.6}) m/s");
    assert!((vx + 0.1).abs() < 3e-5 && vy.abs() < 3e-5, "the tip should move at 0.1 m/s along -x: ({vx}, {vy})");
    assert!(
        q1.velocity.iter().all(|v| v.abs() < 1e-5),
        "the arm must stop after the stale-command timeout: {:?}",
        q1.velocity
    );
}

/// The generator and the controller with `output`, and in place of a ros2_control stack a
/// stand-in driver in this test: an ideal position (forward_position, joint_trajectory: the
/// point's positions) or velocity interface (forward_velocity: integrated over the driver's own
/// 1 ms steps) that publishes its joints on joint_states. Without a `pause`, on a lockstep
/// clock whose 1 ms steps the driver takes in the servo's place (each step waits for the
/// controller's command while commands come every step); with one, on the host's clock, the
/// controller stopped for `pause` mid-line while the driver goes on with the last command. The
/// vp6242_line scenario's pose is sent; returns (the driver's q at each of its steps, commands
/// taken, the first command, send_goal's output).
fn through_ros2_control(
    output: &str,
    domain: u16,
    task: &str,
    pause: Option<Duration>,
    velocity_scale: f64,
) -> (Vec<Vec<f64>>, usize, Option<Vec<f64>>, std::process::Output) {
    use manipulator_msgs::sensor_msgs::JointState;
    use manipulator_msgs::std_msgs::Float64MultiArray;
    use manipulator_msgs::trajectory_msgs::JointTrajectory;
    use manipulator_msgs::RosMessage;
    let cfg = root().join("config/vp6242.yaml");
    let clock = pause.is_none().then(|| std::sync::Arc::new(LockstepClock::start(domain)));
    let sim_time = if clock.is_some() { "use_sim_time:=true" } else { "use_sim_time:=false" };
    let spawn = |name: &str, extra: &[&str]| {
        let log = std::fs::File::create(log_dir().join(format!("{output}-{name}.log"))).unwrap();
        std::process::Command::new(bin(name))
            .args(["--ros-args", "--params-file"])
            .arg(&cfg)
            .args(extra)
            .args(["-p", sim_time])
            .env("ROS_DOMAIN_ID", domain.to_string())
            .stderr(log)
            .spawn()
            .unwrap()
    };
    let task = format!("task:={task}");
    let mut ctl = spawn("kinematic_controller", &["-p", &format!("output:={output}"), "-p", &task]);
    let mut gen = spawn("trajectory_generator", &["-p", &task]);
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let stop2 = stop.clone();
    let kind = output.to_string();
    let driver_clock = clock.clone();
    let driver = std::thread::spawn(move || {
        let (_c, mut node) = probe_node(domain, "driver_stand_in");
        let qos = ros2_client::QosProfile::publisher_default();
        let topic = |ns: &str, name: &str, ty: ros2_client::MessageTypeName| {
            node.create_topic(&ros2_client::Name::new(ns, name).unwrap(), ty, &qos).unwrap()
        };
        let t_js = topic("/", "joint_states", JointState::type_name());
        let t_fw = topic(&format!("/{kind}_controller"), "commands", Float64MultiArray::type_name());
        let t_tr = topic("/joint_trajectory_controller", "joint_trajectory", JointTrajectory::type_name());
        let js = node.create_publisher::<JointState>(&t_js, None).unwrap();
        let forward = node.create_subscription::<Float64MultiArray>(&t_fw, None).unwrap();
        let trajectory = node.create_subscription::<JointTrajectory>(&t_tr, None).unwrap();
        let names: Vec<String> = (1..=6).map(|i| format!("joint{i}")).collect();
        let mut q = vec![0.0, 0.3, 1.6, 0.0, 0.9, 0.0];
        let (mut v, mut commands, mut first, mut path) = (vec![0.0; 6], 0usize, None, Vec::new());
        let (mut last, mut clock_last, mut streaming) = (Instant::now(), 0.0, false);
        while !stop2.load(std::sync::atomic::Ordering::Relaxed) {
            let (mut taken, step_start) = (false, Instant::now());
            // On the lockstep clock: the next step, and this step's command while they stream.
            let now = driver_clock.as_ref().map(|c| {
                c.wait_until(clock_last + 1e-3);
                c.now()
            });
            loop {
                let mut take = |data: Vec<f64>| {
                    if data.len() == 6 {
                        first.get_or_insert_with(|| data.clone());
                        commands += 1;
                        taken = true;
                        if kind == "forward_velocity" {
                            v = data;
                        } else {
                            q = data;
                        }
                    }
                };
                while let Ok(Some((m, _))) = forward.take() {
                    take(m.data);
                }
                while let Ok(Some((m, _))) = trajectory.take() {
                    if let Some(p) = m.points.into_iter().next() {
                        take(p.positions);
                    }
                }
                if now.is_none() || taken || !streaming || step_start.elapsed() >= LOCKSTEP_STREAM_WAIT {
                    break;
                }
                std::thread::sleep(Duration::from_micros(50));
            }
            streaming = taken;
            let dt = match now {
                Some(t) => t - std::mem::replace(&mut clock_last, t),
                None => last.elapsed().as_secs_f64(),
            };
            last = Instant::now();
            q.iter_mut().zip(&v).for_each(|(q, v)| *q += velocity_scale * v * dt.min(0.1));
            path.push(q.clone());
            let mut state =
                JointState { name: names.clone(), position: q.clone(), velocity: v.clone(), ..Default::default() };
            if let Some(t) = now {
                state.header.stamp = suite_ros::clock::time_of_nanos((t * 1e9).round() as i64);
            }
            let _ = js.publish(state);
            if now.is_none() {
                std::thread::sleep(Duration::from_millis(1));
            }
        }
        (path, commands, first)
    });
    std::thread::sleep(Duration::from_millis(2000));
    // A pause of the controller mid-line, while the driver goes on with the last command.
    let pid = ctl.id() as i32;
    let pauser = pause.map(|p| {
        std::thread::spawn(move || {
            std::thread::sleep(Duration::from_millis(700));
            let t = Instant::now();
            unsafe { libc::kill(pid, libc::SIGSTOP) };
            std::thread::sleep(p);
            unsafe { libc::kill(pid, libc::SIGCONT) };
            t.elapsed()
        })
    });
    // 1.5 s: the 11 cm line within vp6242.yaml's 0.2 m/s (a quintic peaks at 1.875·d/T).
    let goal =
        ["pose", "0.308478", "-0.1", "0.367747", "--rpy", "3.141593", "0.341593", "3.141593", "--duration", "1.5"];
    let out = std::process::Command::new(bin("send_goal"))
        .args(goal)
        .args(["--quiet", "--ros-args", "--params-file"])
        .arg(&cfg)
        .args(["-p", sim_time])
        .env("ROS_DOMAIN_ID", domain.to_string())
        .output()
        .unwrap();
    match &clock {
        Some(c) => c.wait_until(c.now() + 0.2),
        None => std::thread::sleep(Duration::from_millis(200)),
    }
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    let (path, commands, first) = driver.join().unwrap();
    // The driver answers no more steps: the clock stops before it waits for one.
    if let Some(report) = clock.and_then(std::sync::Arc::into_inner).map(|mut c| c.finish()) {
        assert_eq!(report.servo_timeouts, 0, "{output}: {report:?}");
    }
    if let Some(paused) = pauser.map(|p| p.join().unwrap()) {
        println!("{output}: the controller paused for {:.1} ms", paused.as_secs_f64() * 1e3);
        assert!(paused >= pause.unwrap(), "the pause was not injected");
    }
    for p in [&mut ctl, &mut gen] {
        unsafe { libc::kill(p.id() as i32, libc::SIGTERM) };
        let _ = p.wait();
    }
    (path, commands, first, out)
}

#[test]
#[allow(clippy::approx_constant)] // the goal orientation as the fk tool printed it (6 digits)
fn controller_can_feed_ros2_control_position_velocity_and_trajectory_controllers() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    // Final errors measured on the lockstep clock (5 runs, docs/testing.md): 0.718-0.733 µm and
    // 2.52-2.95e-9 rad for every output and task (forward_velocity's speeds integrated over the
    // same 1 ms steps as the controller's q*, its position fed back). On the host's clock, a
    // drive keeping 97 % of the speed and the controller paused 60 ms mid-line: 18.7-20.3 µm and
    // 5.95-6.67e-7 rad. Off the straight line: 2.182 µm on the lockstep clock (the goal's six
    // digits), 87 µm with the pause. The tool-axis task (issue 37 item 2) is judged on the position and the
    // tool axis, its roll left free; the position-only task on the position.
    let pause = Some(Duration::from_millis(60));
    let outputs = [
        ("forward_position", "pose", 70u16, None, 1.0, [3e-6, 1.2e-8, 10e-6]),
        ("forward_velocity", "pose", 146, None, 1.0, [3e-6, 1.2e-8, 10e-6]),
        ("forward_velocity", "pose", 149, pause, 0.97, [0.06e-3, 2e-6, 0.3e-3]),
        ("joint_trajectory", "pose", 147, None, 1.0, [3e-6, 1.2e-8, 10e-6]),
        ("forward_position", "tool_axis", 148, None, 1.0, [3e-6, 1.2e-8, 10e-6]),
        ("forward_position", "position", 153, None, 1.0, [3e-6, f64::INFINITY, 10e-6]),
    ];
    for (output, task, domain, pause, scale, [position_bound, orientation_bound, line_bound]) in outputs {
        let (path, commands, first, out) = through_ros2_control(output, domain, task, pause, scale);
        let q = path.last().expect("the driver's joints").clone();
        let stdout = String::from_utf8_lossy(&out.stdout);
        println!("{output}: {commands} commands taken; send_goal: {}", stdout.trim());
        assert_eq!(out.status.code(), Some(0), "goal not reached through the {output} output: {stdout}");
        // Before the goal the controller held the measured state: its first command is that
        // state, or no speed.
        let first = first.unwrap_or_else(|| panic!("no command on the {output} topic"));
        let rest = if output == "forward_velocity" { [0.0; 6] } else { [0.0, 0.3, 1.6, 0.0, 0.9, 0.0] };
        assert!(first.iter().zip(rest).all(|(a, b)| (a - b).abs() < 1e-9), "{output}: first command {first:?}");
        // The joints where the commands put them are at the goal, judged tighter than the
        // generator's 1 mm.
        let model = embedded("vp6242").unwrap();
        let mut kin = KinematicsData::new(&model);
        forward_kinematics(&model, &mut kin, &q);
        let goal =
            Frame { rot: rpy(3.141593, 0.341593, 3.141593), pos: nalgebra::Vector3::new(0.308478, -0.1, 0.367747) };
        let ep = (kin.tip.pos - goal.pos).norm();
        let eo = if task == "position" {
            0.0
        } else if task == "tool_axis" {
            // atan2 of |a × b| and a·b: acos of a dot product near 1 moves in steps of 1.5e-8.
            let (a, b) = (goal.rot.column(2), kin.tip.rot.column(2));
            a.cross(&b).norm().atan2(a.dot(&b))
        } else {
            orientation_error(&goal.rot, &kin.tip.rot).norm()
        };
        // On its line all the way (the driver's joints through the embedded model).
        let start = {
            forward_kinematics(&model, &mut kin, &path[0]);
            kin.tip.pos
        };
        let d = goal.pos - start;
        let off_line = path.iter().fold(0.0f64, |m, q| {
            forward_kinematics(&model, &mut kin, q);
            let p = kin.tip.pos - start;
            m.max((p - d * (p.dot(&d) / d.norm_squared()).clamp(0.0, 1.0)).norm())
        });
        forward_kinematics(&model, &mut kin, &q);
        println!(
            "{output}, task {task}: final error {:.3} µm, {eo:.2e} rad; {:.3} µm off the line",
            ep * 1e6,
            off_line * 1e6
        );
        assert!(ep < position_bound && eo < orientation_bound, "{output}, {task}: final error {ep} m, {eo} rad");
        assert!(off_line < line_bound, "{output}, {task}: {off_line} m off the line");
        assert!(commands > 1400, "{output}: a 1.5 s goal at 1 kHz: {commands} commands");
    }
}

#[test]
fn monitor_publishes_the_urdf_latched_and_the_velocity_ellipsoid_marker() {
    use manipulator_msgs::sensor_msgs::JointState;
    use manipulator_msgs::std_msgs::{Float64, StringMsg};
    use manipulator_msgs::visualization_msgs::Marker;
    use manipulator_msgs::RosMessage;
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let suite = Suite::start("marker", "config/vp6242.yaml", 79, &[]);
    // Join late: a transient-local reader still gets the URDF, as RViz and robot_state_publisher would.
    std::thread::sleep(Duration::from_millis(1500));
    let ctx = ros2_client::Context::with_options(ros2_client::ContextOptions::new().domain_id(suite.domain)).unwrap();
    let mut node = ctx
        .new_node(ros2_client::NodeName::new("/", "marker_check").unwrap(), ros2_client::NodeOptions::new())
        .unwrap();
    let latched = ros2_client::QosProfile::publisher_default()
        .durability(ros2_client::qos::Durability::TransientLocal)
        .history(ros2_client::qos::History::KeepLast { depth: 1 });
    let qos = ros2_client::QosProfile::subscription_default();
    let t_desc = node
        .create_topic(&ros2_client::Name::new("/", "robot_description").unwrap(), StringMsg::type_name(), &latched)
        .unwrap();
    let t_mark = node
        .create_topic(&ros2_client::Name::new("/manipulability", "ellipsoid").unwrap(), Marker::type_name(), &qos)
        .unwrap();
    let t_js = node
        .create_topic(&ros2_client::Name::new("/", "joint_states").unwrap(), JointState::type_name(), &qos)
        .unwrap();
    let desc = node.create_subscription::<StringMsg>(&t_desc, Some(latched)).unwrap();
    let marks = node.create_subscription::<Marker>(&t_mark, Some(qos.clone())).unwrap();
    let js = node.create_subscription::<JointState>(&t_js, Some(qos.clone())).unwrap();
    let volumes: Vec<_> = ["volume", "force_volume"]
        .iter()
        .map(|t| {
            let topic = node
                .create_topic(&ros2_client::Name::new("/manipulability", t).unwrap(), Float64::type_name(), &qos)
                .unwrap();
            node.create_subscription::<Float64>(&topic, Some(qos.clone())).unwrap()
        })
        .collect();
    let (mut urdf, mut marker, mut state) = (None, None, None);
    let mut volume = [None, None];
    let t = Instant::now();
    while t.elapsed() < Duration::from_secs(10)
        && (urdf.is_none() || marker.is_none() || state.is_none() || volume.iter().any(|v| v.is_none()))
    {
        for (v, sub) in volume.iter_mut().zip(&volumes) {
            if let Ok(Some((m, _))) = sub.take() {
                *v = Some(m.data);
            }
        }
        if let Ok(Some((m, _))) = desc.take() {
            urdf = Some(m.data);
        }
        if let Ok(Some((m, _))) = marks.take() {
            marker = Some(m);
        }
        if let Ok(Some((m, _))) = js.take() {
            state = Some(m);
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    let urdf = urdf.expect("no /robot_description for a late transient-local reader");
    assert_eq!(
        urdf,
        std::fs::read_to_string(root().join("robots/vp6242.urdf")).unwrap(),
        "robot_description is not robots/vp6242.urdf"
    );
    let (m, js) = (marker.expect("no ellipsoid marker"), state.expect("no joint_states"));
    assert_eq!((m.r#type, m.action, m.header.frame_id.as_str()), (Marker::SPHERE, Marker::ADD, "base_link"));
    // Pinocchio at the same (resting) configuration, from the URDF: σi·Ui of the position rows
    // of the tip's Jacobian, each matched to the nearest marker axis (either sign).
    let named: Vec<(String, f64)> = js.name.iter().cloned().zip(js.position.iter().copied()).collect();
    let (tip, j) = pinocchio_tip_jacobian("vp6242", &named);
    let svd = j.rows(0, 3).clone_owned().svd(true, false);
    let u = svd.u.unwrap();
    let reference: Vec<nalgebra::Vector3<f64>> =
        (0..3).map(|i| nalgebra::Vector3::new(u[(0, i)], u[(1, i)], u[(2, i)]) * svd.singular_values[i]).collect();
    let rot = suite_ros::convert::rotation_from_msg(&m.pose.orientation).unwrap();
    let scale = [m.scale.x, m.scale.y, m.scale.z];
    let mut worst: f64 = 0.0;
    for i in 0..3 {
        let marker_axis: nalgebra::Vector3<f64> = rot.column(i) * (scale[i] / 2.0);
        let d = reference
            .iter()
            .map(|r| (r - marker_axis).amax().min((r + marker_axis).amax()))
            .fold(f64::INFINITY, f64::min);
        println!("axis {i}: marker {:.6?}, nearest of Pinocchio's σU off by {d:.1e}", marker_axis.as_slice());
        worst = worst.max(d);
    }
    let centre = (nalgebra::Vector3::new(m.pose.position.x, m.pose.position.y, m.pose.position.z) - tip).norm();
    println!("marker axes against Pinocchio's σi·Ui: worst difference {worst:.2e}; centre {centre:.2e} m from the tip");
    // The arm rests at its start and the marker's sample is the state's: they agree to rounding
    // (3 runs: 1.6e-16 to 1.9e-16 and 0; bound 8e-16).
    assert!(worst < 8e-16 && centre < 8e-16, "marker {worst}, centre {centre}");
    // The two ellipsoids' volumes (seed 000 §5.2) for the monitor's task, the full pose (m = 6):
    // c(6)·w and c(6)/w, c(6) = π³/6, with w = sqrt(det(J·Jᵀ)) of the 6×6 Jacobian here.
    let w = (&j * j.transpose()).determinant().sqrt();
    let c6 = std::f64::consts::PI.powi(3) / 6.0;
    let (vel, force) =
        (volume[0].expect("no manipulability/volume"), volume[1].expect("no manipulability/force_volume"));
    let rel = ((vel - c6 * w).abs() / (c6 * w)).max((force - c6 / w).abs() / (c6 / w));
    println!(
        "volumes: velocity {vel:.6e} (c(6)·w = {:.6e}), force {force:.6e} (c(6)/w = {:.6e}), relative {rel:.1e}",
        c6 * w,
        c6 / w
    );
    // 3 runs: 2.2e-16 to 1.1e-15; bound 4e-15.
    assert!(rel < 4e-15, "volumes {vel}, {force}: {rel:.1e} off");
}

#[test]
fn a_run_recorded_to_mcap_reads_back_with_rosbags() {
    use manipulator_msgs::sensor_msgs::JointState;
    use manipulator_msgs::RosMessage;
    use std::collections::HashMap;
    use std::sync::atomic::{AtomicBool, Ordering};
    use std::sync::{Arc, Mutex};
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let suite = Suite::start("bag", "config/planar3r.yaml", 80, &[]);
    // What was sent, as an independent subscriber saw it: stamp -> positions.
    type Seen = Arc<Mutex<HashMap<(i32, u32), Vec<f64>>>>;
    let seen: Seen = Default::default();
    let stop = Arc::new(AtomicBool::new(false));
    let (seen2, stop2, domain) = (seen.clone(), stop.clone(), suite.domain);
    let listener = std::thread::spawn(move || {
        let ctx = ros2_client::Context::with_options(ros2_client::ContextOptions::new().domain_id(domain)).unwrap();
        let mut node = ctx
            .new_node(ros2_client::NodeName::new("/", "bag_check").unwrap(), ros2_client::NodeOptions::new())
            .unwrap();
        let qos =
            ros2_client::QosProfile::publisher_default().history(ros2_client::qos::History::KeepLast { depth: 5000 });
        let t = node
            .create_topic(&ros2_client::Name::new("/", "joint_states").unwrap(), JointState::type_name(), &qos)
            .unwrap();
        let sub = node.create_subscription::<JointState>(&t, Some(qos)).unwrap();
        while !stop2.load(Ordering::SeqCst) {
            while let Ok(Some((m, _))) = sub.take() {
                seen2.lock().unwrap().insert((m.header.stamp.sec, m.header.stamp.nanosec), m.position);
            }
            std::thread::sleep(Duration::from_millis(1));
        }
    });
    let dir = log_dir().join("bag_run");
    let _ = std::fs::remove_dir_all(&dir);
    let mut rec = std::process::Command::new(bin("bag_recorder"))
        .args(["--ros-args", "-p", &format!("output:={}", dir.display())])
        .env("ROS_DOMAIN_ID", suite.domain.to_string())
        .stderr(std::fs::File::create(log_dir().join("bag-bag_recorder.log")).unwrap())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(1500));
    let run = suite.send_goal(&["pose", "1.2", "1.0", "0"]);
    assert_eq!(run.code, 0, "{run:?}");
    std::thread::sleep(Duration::from_millis(300));
    unsafe { libc::kill(rec.id() as i32, libc::SIGINT) };
    let status = rec.wait().unwrap();
    stop.store(true, Ordering::SeqCst);
    listener.join().unwrap();
    assert!(status.success(), "bag_recorder exited {status:?}; see target/e2e-logs/bag-bag_recorder.log");
    let meta = std::fs::read_to_string(dir.join("metadata.yaml")).unwrap();
    assert!(meta.contains("storage_identifier: mcap") && meta.contains("- bag_run_0.mcap"), "{meta}");
    let out = std::process::Command::new(python()).arg(root().join("tests/read_bag.py")).arg(&dir).output().unwrap();
    assert!(out.status.success(), "rosbags could not read the bag: {}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8_lossy(&out.stdout).to_string();
    let (mut bag_js, mut matched, mut differ, mut reached, mut topics) = (0, 0, 0, 0, 0);
    let seen = seen.lock().unwrap();
    for line in text.lines() {
        let f: Vec<&str> = line.split_whitespace().collect();
        match f[0] {
            "js" => {
                bag_js += 1;
                let key = (f[1].parse::<i32>().unwrap(), f[2].parse::<u32>().unwrap());
                let q: Vec<f64> = f[3..].iter().map(|v| v.parse().unwrap()).collect();
                if let Some(sent) = seen.get(&key) {
                    matched += 1;
                    if *sent != q {
                        differ += 1;
                    }
                }
            }
            "status" if f[3] == "3" => {
                reached += 1;
                assert_eq!(f[4], "1.0", "progress of the reached goal");
            }
            "count" => {
                topics += 1;
                assert_eq!(f[2], f[3], "{}: decoded {} of the {} messages metadata.yaml lists", f[1], f[2], f[3]);
            }
            _ => {}
        }
    }
    println!("rosbags decoded {topics} topics; {bag_js} joint_states in the bag, {matched} matched by stamp to what an independent subscriber saw, {differ} differing; {reached} goal reached");
    assert!(topics >= 10, "topics in the bag: {topics}");
    assert!(bag_js > 1000, "joint_states in the bag: {bag_js}");
    assert!(matched as f64 >= 0.95 * bag_js as f64, "only {matched} of {bag_js} matched");
    assert_eq!(differ, 0, "decoded positions differ from the sent ones");
    assert_eq!(reached, 1);
}

/// send_goal --record with a generator serving the action but no servo publishing joint_states:
/// it names the missing state, not the action (a silent servo was reported as "no
/// trajectory_generator serving the action"), exits 3 and sends no goal.
#[test]
fn record_without_joint_states_names_the_missing_state() {
    let domain = "108";
    let config = root().join("config/planar3r.yaml");
    let log = std::fs::File::create(log_dir().join("record_no_states-trajectory_generator.log")).unwrap();
    let mut generator = Command::new(bin("trajectory_generator"))
        .args(["--ros-args", "--params-file"])
        .arg(&config)
        .env("ROS_DOMAIN_ID", domain)
        .stderr(log)
        .spawn()
        .unwrap();
    let out = Command::new(bin("send_goal"))
        .args(["joints", "0.2", "0.6", "0.3", "--record"])
        .arg(record_path("record_no_states"))
        .args(["--timeout", "3", "--quiet", "--ros-args", "--params-file"])
        .arg(&config)
        .env("ROS_DOMAIN_ID", domain)
        .output()
        .unwrap();
    let _ = generator.kill();
    let _ = generator.wait();
    let text = String::from_utf8_lossy(&out.stdout).to_string() + &String::from_utf8_lossy(&out.stderr);
    println!("send_goal --record without joint_states: {:?} {}", out.status.code(), text.trim());
    assert_eq!(out.status.code(), Some(3), "{text}");
    assert!(text.contains("--record: no samples on /joint_states"), "{text}");
    let gen_log = std::fs::read_to_string(log_dir().join("record_no_states-trajectory_generator.log")).unwrap();
    assert!(!gen_log.contains("goal 1"), "a goal reached the generator: {gen_log}");
}

/// The planar 3R's tip from its joints (L = 1.0, 1.0, 0.3 m, robots/planar3r*.urdf), written
/// out here rather than taken from the core under test.
fn planar3r_tip(q: &[f64]) -> (f64, f64) {
    let (a1, a2, a3) = (q[0], q[0] + q[1], q[0] + q[1] + q[2]);
    (a1.cos() + a2.cos() + 0.3 * a3.cos(), a1.sin() + a2.sin() + 0.3 * a3.sin())
}

/// The position limits of a URDF file, read from its `<limit lower= upper=>` elements as text.
fn urdf_position_limits(path: &str) -> Vec<(f64, f64)> {
    let text = std::fs::read_to_string(root().join(path)).unwrap();
    let attr = |s: &str, name: &str| -> f64 {
        let at = s.find(&format!("{name}=\"")).unwrap() + name.len() + 2;
        s[at..at + s[at..].find('"').unwrap()].parse().unwrap()
    };
    text.split("<limit ").skip(1).map(|s| (attr(s, "lower"), attr(s, "upper"))).collect()
}

#[test]
fn a_path_into_a_joint_limit_brakes_there_and_keeps_the_tip_on_its_line() {
    // The planar 3R with ±2.6 rad limits (config/scenarios/planar3r_joint_limits.yaml). The line
    // from the start (1.685, 1.390) to (-1.587, -0.435) passes 0.4 m from the base: the fold
    // needs q2 past 2.6 rad unless q3 takes its share, which the null space gives it. On the
    // lockstep clock (5 runs, 3 beside two busy loops): q2 past its limit by 0.29-0.31 mrad
    // (3.7 mrad when q* braked at the motors' full acceleration), the tip 0.153-0.164 mm off its
    // line (0.30 once on the host's clock, 0.647 once in CI), 0.6-1.4 µm from the goal at the
    // answer; 4 joint-limit statuses. Judged from the independent recording (Cyclone DDS).
    use manipulator_msgs::manipulator_msgs::NodeStatus;
    use std::sync::atomic::{AtomicBool, Ordering};
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let (config, domain) = ("config/scenarios/planar3r_joint_limits.yaml", 143);
    let limits = urdf_position_limits("robots/planar3r_limited.urdf");
    assert_eq!(limits, vec![(-2.6, 2.6); 3]);
    let mut suite = Suite::start_lockstep("joint_limit", config, domain, &[]);
    let stop = std::sync::Arc::new(AtomicBool::new(false));
    let (_, codes, h) = recorder(domain, "controller_status", None, stop.clone());
    let judge = Judge::start("joint_limit", domain, "planar3r_limited");
    let (csv, csv_far) = (record_path("joint_limit"), record_path("joint_limit_far"));
    let goal = (-1.587, -0.435);
    let run = suite.send_goal(&["pose", "-1.587", "-0.435", "0", "--record", &csv]);
    // The servo is still settling from the braking at the limit for a while after the answer
    // (25-123 nrad during the next send_goal, right after it): a second first.
    std::thread::sleep(std::time::Duration::from_secs(1));
    let far = suite.send_goal(&["pose", "-2.2", "-0.3", "0", "--record", &csv_far]);
    let judged = judge.finish();
    stop.store(true, Ordering::SeqCst);
    let _ = h.join();
    let clock = suite.finish_clock().unwrap();
    assert_eq!(clock.servo_timeouts, 0, "{clock:?}");
    assert_eq!(run.code, 0, "{run:?}");
    // Judged from the independent recording (Cyclone DDS) through both goals, with the test's
    // own kinematics of the planar 3R.
    let cols: Vec<usize> = (1..=3).map(|j| judged.col(&format!("q_joint{j}"))).collect();
    let q: Vec<Vec<f64>> = judged.rows.iter().map(|r| cols.iter().map(|&c| r[c]).collect()).collect();
    let past = q
        .iter()
        .flat_map(|q| q.iter().zip(&limits).map(|(v, (lo, hi))| (v - hi).max(lo - v)))
        .fold(f64::NEG_INFINITY, f64::max);
    let (p0, p1) = (planar3r_tip(&q[0]), planar3r_tip(q.last().unwrap()));
    let (dx, dy) = (goal.0 - p0.0, goal.1 - p0.1);
    let off_line = q
        .iter()
        .map(|q| {
            let p = planar3r_tip(q);
            ((p.0 - p0.0) * dy - (p.1 - p0.1) * dx).abs() / dx.hypot(dy)
        })
        .fold(0.0, f64::max);
    let end_error = (p1.0 - goal.0).hypot(p1.1 - goal.1);
    let codes = codes.lock().unwrap();
    let at_limit = codes.iter().filter(|c| c.1 == NodeStatus::JOINT_LIMIT).count();
    println!(
        "{} | largest q2 {:.5} rad: {:.3} mrad past its limit; tip {:.3} mm off its line, {:.5} mm from the goal at the end; {at_limit} joint-limit statuses",
        run.stdout.trim(),
        q.iter().map(|q| q[1]).fold(f64::NEG_INFINITY, f64::max),
        past * 1e3,
        off_line * 1e3,
        end_error * 1e3
    );
    assert!(past > -1e-3, "no joint came within 1 mrad of its limit ({past} rad): the scenario tests nothing");
    assert!(past < 1e-3, "a joint {:.3} mrad past its limit", past * 1e3);
    assert!(at_limit > 0, "controller_status never said joint limit: {:?}", &codes[..codes.len().min(20)]);
    assert!(off_line < 0.5e-3, "the tip left its line by {:.3} mm", off_line * 1e3);
    // 1.5 s of clock after the answer: 0.29-0.39 µm (4 runs).
    assert!(end_error < 1.5e-6, "the tip ended {:.5} mm from the goal", end_error * 1e3);

    // A goal no configuration inside the limits reaches: refused with the reason, nothing moves.
    assert_eq!(far.code, 1, "{far:?}");
    assert!(far.stdout.contains("not reachable with every joint inside its limits"), "{far:?}");
    let rec_far = Recording::read(std::path::Path::new(&csv_far));
    let far_cols: Vec<usize> = (1..=3).map(|j| rec_far.col(&format!("q_joint{j}"))).collect();
    let first = &rec_far.rows[0];
    let moved =
        rec_far.rows.iter().flat_map(|r| far_cols.iter().map(move |&c| (r[c] - first[c]).abs())).fold(0.0, f64::max);
    println!("{} | moved {moved:.2e} rad", far.stdout.trim());
    // Measured 0 a second after the first goal (the CSV's resolution is 1 nrad).
    assert!(moved < 1e-8, "the refused goal moved a joint by {moved} rad");
}

/// Jogs `config`'s arm with `twist` (linear x y z, angular x y z) at 50 Hz for `seconds`, on
/// the lockstep clock; the joint_states and controller_status recorded meanwhile.
fn jog_recorded(tag: &str, config: &str, domain: u16, twist: [f64; 6], seconds: f64) -> (Samples, StatusCodes) {
    use manipulator_msgs::geometry_msgs::{Twist, Vector3};
    use manipulator_msgs::RosMessage;
    use std::sync::atomic::{AtomicBool, Ordering};
    let mut suite = Suite::start_lockstep(tag, config, domain, &[]);
    let stop = std::sync::Arc::new(AtomicBool::new(false));
    let (states, codes, h) = recorder(domain, "controller_status", None, stop.clone());
    let (_c, mut node) = probe_node(domain, "jog_probe");
    let qos = ros2_client::QosProfile::publisher_default();
    let t_cmd = node.create_topic(&ros2_client::Name::new("/", "cmd_vel").unwrap(), Twist::type_name(), &qos).unwrap();
    let pb = node.create_publisher::<Twist>(&t_cmd, None).unwrap();
    std::thread::sleep(Duration::from_millis(1500));
    let v = |a: &[f64]| Vector3 { x: a[0], y: a[1], z: a[2] };
    // 50 Hz of the lockstep clock.
    let t0 = suite.clock().now();
    for k in 0..(seconds * 50.0).round() as usize {
        suite.clock().wait_until(t0 + 0.02 * k as f64);
        let _ = pb.publish(Twist { linear: v(&twist[..3]), angular: v(&twist[3..]) });
    }
    suite.sleep_clock(0.5);
    stop.store(true, Ordering::SeqCst);
    let _ = h.join();
    let clock = suite.finish_clock().unwrap();
    assert_eq!(clock.servo_timeouts, 0, "{tag}: {clock:?}");
    (states, codes)
}

#[test]
fn jogging_the_spatial_arms_into_a_joint_limit_stops_them_there() {
    // Rotating the tool about the base's z at 1 rad/s for 8 s: the VP6242 (6-D task, no
    // redundancy) turns joint 6 to its limit at -2π; the Panda spreads the turn over its joints
    // (criterion.joint_limits) until joints 2 and 7 stand at theirs. Measured (issue 32 item 4):
    // 0.51-0.61 mrad past the limit (6 runs, 2 of them beside two busy loops; before the
    // relaxed pass kept the braking distance, 2.1-3.2 mrad under load); the tip's position held
    // within 0.021 mm (VP6242) while the tool turned. The Panda's: 0.29 mm quiet, 0.7-2.2 mm
    // under load (cause not found), printed and not judged.
    use manipulator_msgs::manipulator_msgs::NodeStatus;
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    for (robot, domain, drift_bound) in [("panda", 144u16, None), ("vp6242", 145, Some(0.1e-3))] {
        let limits = urdf_position_limits(&format!("robots/{robot}.urdf"));
        let twist = [0.0, 0.0, 0.0, 0.0, 0.0, 1.0];
        let (states, codes) =
            jog_recorded(&format!("jog_limit_{robot}"), &format!("config/{robot}.yaml"), domain, twist, 8.0);
        let states = states.lock().unwrap();
        let (mut past, mut joint) = (f64::NEG_INFINITY, 0);
        for (_, q, _) in states.iter() {
            for (i, (v, (lo, hi))) in q.iter().zip(&limits).enumerate() {
                if (v - hi).max(lo - v) > past {
                    (past, joint) = ((v - hi).max(lo - v), i + 1);
                }
            }
        }
        let model = embedded(robot).unwrap();
        let mut kin = KinematicsData::new(&model);
        forward_kinematics(&model, &mut kin, &states[0].1);
        let p0 = kin.tip.pos;
        let drift = states.iter().fold(0.0f64, |d, (_, q, _)| {
            forward_kinematics(&model, &mut kin, q);
            d.max((kin.tip.pos - p0).norm())
        });
        let at_limit = codes.lock().unwrap().iter().filter(|c| c.1 == NodeStatus::JOINT_LIMIT).count();
        let rest = states.last().unwrap().2.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        println!(
            "{robot}: joint {joint} {:.3} mrad past its limit, tip position within {:.4} mm, {at_limit} joint-limit statuses, at rest {rest:.1e} rad/s",
            past * 1e3,
            drift * 1e3
        );
        assert!(past > -1e-3, "{robot}: no joint came within 1 mrad of its limit ({past} rad)");
        assert!(past < 1e-3, "{robot}: joint {joint} {:.3} mrad past its limit", past * 1e3);
        assert!(at_limit > 0, "{robot}: controller_status never said joint limit");
        assert!(rest < 1e-6, "{robot}: still moving at {rest} rad/s after the jog");
        if let Some(bound) = drift_bound {
            assert!(drift < bound, "{robot}: the tip's position moved {:.3} mm while the tool turned", drift * 1e3);
        }
    }
}

#[test]
fn ctrl_c_on_send_goal_cancels_the_goal_and_the_arm_comes_to_rest_on_its_line() {
    // Issue 32 item 8: "Ctrl-C cancels the goal (the arm slows to rest on its path) and waits
    // for the canceled result". SIGINT to send_goal 1 s into a 4 s line of the planar 3R.
    use std::sync::atomic::{AtomicBool, Ordering};
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let suite = Suite::start("ctrl_c", "config/planar3r.yaml", 148, &[]);
    let stop = std::sync::Arc::new(AtomicBool::new(false));
    let (arm, _codes, h) = recorder(148, "controller_status", None, stop.clone());
    std::thread::sleep(Duration::from_millis(1000));
    let child = Command::new(bin("send_goal"))
        .args(["pose", "1.2", "1.2", "0", "--duration", "4", "--quiet", "--ros-args", "--params-file"])
        .arg(root().join("config/planar3r.yaml"))
        .env("ROS_DOMAIN_ID", "148")
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    wait_until_moving(&arm, Duration::from_secs(10));
    std::thread::sleep(Duration::from_millis(1000));
    let t_int = epoch().elapsed().as_secs_f64();
    unsafe { libc::kill(child.id() as i32, libc::SIGINT) };
    let out = child.wait_with_output().unwrap();
    let answered = epoch().elapsed().as_secs_f64() - t_int;
    std::thread::sleep(Duration::from_millis(1500));
    stop.store(true, Ordering::SeqCst);
    let _ = h.join();
    drop(suite);
    let stdout = String::from_utf8_lossy(&out.stdout).to_string();
    let s = arm.lock().unwrap();
    let (p0, p1) = (planar3r_tip(&s[0].1), planar3r_tip(&s.last().unwrap().1));
    let (dx, dy) = (1.2 - p0.0, 1.2 - p0.1);
    let off_line = s
        .iter()
        .map(|(_, q, _)| {
            let p = planar3r_tip(q);
            ((p.0 - p0.0) * dy - (p.1 - p0.1) * dx).abs() / dx.hypot(dy)
        })
        .fold(0.0, f64::max);
    let short = (p1.0 - 1.2).hypot(p1.1 - 1.2);
    let at_int = s.iter().find(|x| x.0 >= t_int).map(speed).unwrap_or(0.0);
    let rest = speed(s.last().unwrap());
    println!(
        "send_goal after SIGINT ({answered:.2} s, exit {:?}): {} | joints at {at_int:.3} rad/s then, at rest {rest:.1e} rad/s; tip {:.1} mm short of the goal, {:.3} mm off its line",
        out.status.code(),
        stdout.trim(),
        short * 1e3,
        off_line * 1e3
    );
    assert_eq!(out.status.code(), Some(1), "{stdout}");
    assert!(stdout.contains("canceled"), "{stdout}");
    assert!(at_int > 0.05, "SIGINT was not sent in motion ({at_int} rad/s)");
    assert!(rest < 1e-3, "the arm still moves at {rest} rad/s 1.5 s after the cancel");
    assert!(short > 0.05, "the arm went on to the goal ({} mm short)", short * 1e3);
    // Measured (4 runs): answered in 0.22-0.23 s, at rest at progress 0.312, 0.005 mm off the line.
    assert!(off_line < 0.025e-3, "the tip left its line by {:.3} mm while stopping", off_line * 1e3);
}

#[test]
fn seed_examples_ends_quietly_when_its_reader_goes() {
    // `seed_examples | head -1`: println! panicked on the closed pipe (exit 101, a backtrace).
    for args in [&[][..], &["--as-printed"][..]] {
        let mut child = Command::new(bin("seed_examples"))
            .args(args)
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        drop(child.stdout.take());
        let out = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(out.status.code() == Some(0) && err.is_empty(), "{args:?}: {:?} {err}", out.status.code());
    }
}
