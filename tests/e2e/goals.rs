//! Goals through send_goal and the action: Cartesian and joint-space goals on the three arms,
//! bad goals refused, re-planning during motion, a path into a joint limit, Ctrl-C.

use super::*;

#[test]
fn a_pose_goal_in_joint_space_is_reached_along_a_joint_quintic() {
    // `send_goal pose --joint-space` (seed 000 §5.1): the generator solves for a configuration
    // and plans a joint quintic; judged from the recorded joint_states with the core's FK.
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let mut suite = Suite::start_lockstep("joint_space", "config/planar3r.yaml", domain::JOINT_SPACE, &[]);
    let judge = Judge::start("joint_space", suite.domain, "planar3r");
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
    // The configuration is refined past the reachability verdict's tolerance (1 mm): measured
    // 0.009 mm at the answer and 0.0000 µm 0.5 s later by the judge, 131 mm off the line (a
    // joint motion, not a Cartesian one).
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

#[test]
#[allow(clippy::approx_constant)] // the goal orientations as the fk tool printed them (6 digits)
fn spatial_arms_reach_their_cartesian_goals() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    for (robot, name, domain, pos, ori) in [
        ("vp6242", "vp6242_line", domain::VP6242_LINE, [0.308478, -0.1, 0.367747], rpy(3.141593, 0.341593, 3.141593)),
        ("panda", "panda_line", domain::PANDA_LINE, [0.306891, 0.15, 0.690282], rpy(-3.141593, 0.0, -0.785398)),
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
        // than the generator's 1 mm and 0.01 rad: measured 6–10 µm (VP6242) and 9–18 µm (Panda),
        // 0.66e-6 and 1.13e-6 rad (mostly the goal's six digits).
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
        // 5.7e-17 m (VP6242) and 2.4e-16 to 2.7e-16 m (Panda). Comparing the two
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
    let suite = Suite::start("bad_goals", "config/planar3r.yaml", domain::BAD_GOALS, &[]);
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
/// Measured 0.429-0.431 m/s² and 1.19e-7 m/s (docs/testing.md).
const REPLAN_ACCELERATION_BOUND: f64 = 1.0;
const REPLAN_SPEED_MISMATCH_BOUND: f64 = 5e-7;

#[test]
fn a_goal_during_motion_replans_smoothly() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let mut suite = Suite::start_lockstep("replan", "config/planar3r.yaml", domain::REPLAN, &[]);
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
fn a_path_into_a_joint_limit_brakes_there_and_keeps_the_tip_on_its_line() {
    // The planar 3R with ±2.6 rad limits (config/scenarios/planar3r_joint_limits.yaml). The line
    // from the start (1.685, 1.390) to (-1.587, -0.435) passes 0.4 m from the base: the fold
    // needs q2 past 2.6 rad unless q3 takes its share, which the null space gives it. Measured
    // on the lockstep clock (docs/testing.md): q2 past its limit by 0.29-0.31 mrad, the tip
    // 0.153-0.164 mm off its line, 0.6-1.4 µm from the goal at the answer; 4 joint-limit
    // statuses. Judged from the independent recording (Cyclone DDS).
    use manipulator_msgs::manipulator_msgs::NodeStatus;
    use std::sync::atomic::{AtomicBool, Ordering};
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let (config, domain) = ("config/scenarios/planar3r_joint_limits.yaml", domain::JOINT_LIMIT);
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
    // 1.5 s of clock after the answer: measured 0.29-0.39 µm.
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

#[test]
fn ctrl_c_on_send_goal_cancels_the_goal_and_the_arm_comes_to_rest_on_its_line() {
    // Issue 32 item 8: "Ctrl-C cancels the goal (the arm slows to rest on its path) and waits
    // for the canceled result". SIGINT to send_goal 1 s into a 4 s line of the planar 3R.
    use std::sync::atomic::{AtomicBool, Ordering};
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let suite = Suite::start("ctrl_c", "config/planar3r.yaml", domain::CTRL_C, &[]);
    let stop = std::sync::Arc::new(AtomicBool::new(false));
    let (arm, _codes, h) = recorder(suite.domain, "controller_status", None, stop.clone());
    std::thread::sleep(Duration::from_millis(1000));
    let child = Command::new(bin("send_goal"))
        .args(["pose", "1.2", "1.2", "0", "--duration", "4", "--quiet", "--ros-args", "--params-file"])
        .arg(root().join("config/planar3r.yaml"))
        .env("ROS_DOMAIN_ID", domain::CTRL_C.to_string())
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
    // At rest the plant's speed sits at its floating-point floor: 2.3e-13 rad/s in every run,
    // quiet and beside two busy loops (docs/testing.md).
    assert!(rest < 1e-12, "the arm still moves at {rest} rad/s 1.5 s after the cancel");
    assert!(short > 0.05, "the arm went on to the goal ({} mm short)", short * 1e3);
    // Measured: answered in 0.22-0.23 s, at rest at progress 0.312, 0.005 mm off the line.
    assert!(off_line < 0.025e-3, "the tip left its line by {:.3} mm while stopping", off_line * 1e3);
}
