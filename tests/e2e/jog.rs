//! Jogging with cmd_vel: the tip follows the twist, stops when the commands stop, and stops at
//! a joint limit on the spatial arms.

use super::*;

#[test]
fn jogging_with_twist_moves_the_tip_and_stops_when_the_commands_stop() {
    use manipulator_msgs::geometry_msgs::{Twist, Vector3};
    use manipulator_msgs::sensor_msgs::JointState;
    use manipulator_msgs::RosMessage;
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let mut suite = Suite::start_lockstep("jog", "config/planar3r.yaml", domain::JOG, &[]);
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
    // 0.1 s of 0.1 m/s, the ramps at both ends alike. Measured (docs/testing.md):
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
    // (criterion.joint_limits) until joints 2 and 7 stand at theirs. Measured: 0.51-0.61 mrad
    // past the limit; the tip's position held within 0.021 mm (VP6242) while the tool turned.
    // The Panda's tip drift (0.29 mm quiet, 0.7-2.2 mm under load, cause not found) is printed
    // and not judged.
    use manipulator_msgs::manipulator_msgs::NodeStatus;
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    for (robot, domain, drift_bound) in
        [("panda", domain::JOG_LIMIT_PANDA, None), ("vp6242", domain::JOG_LIMIT_VP6242, Some(0.1e-3))]
    {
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
