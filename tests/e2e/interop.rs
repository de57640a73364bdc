//! Next to ROS tools: ros2_control's controllers fed by the controller, the monitor's latched
//! URDF and marker, an MCAP recording read by rosbags, a recording without joint_states.

use super::*;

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
    extra: &[&str],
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
    let out_arg = format!("output:={output}");
    let ctl_args: Vec<&str> =
        ["-p", out_arg.as_str(), "-p", task.as_str()].into_iter().chain(extra.iter().copied()).collect();
    let mut ctl = spawn("kinematic_controller", &ctl_args);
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
    // Final errors measured on the lockstep clock (docs/testing.md): 0.718-0.733 µm and
    // 2.52-2.95e-9 rad for every output and task (forward_velocity's speeds integrated over the
    // same 1 ms steps as the controller's q*, its position fed back). On the host's clock, a
    // drive keeping 97 % of the speed and the controller paused 60 ms mid-line: 18.7-20.3 µm and
    // 5.95-6.67e-7 rad. Off the straight line: 2.182 µm on the lockstep clock (the goal's six
    // digits), 87 µm with the pause. The tool-axis task (issue 37 item 2) is judged on the position and the
    // tool axis, its roll left free; the position-only task on the position. Synchronised with
    // the stand-in's joint_states: 1.84-1.94 µm, 5.69-5.99 µm off the line.
    let pause = Some(Duration::from_millis(60));
    let outputs = [
        ("forward_position", "pose", domain::FORWARD_POSITION, None, 1.0, [3e-6, 1.2e-8, 10e-6], false),
        ("forward_velocity", "pose", domain::FORWARD_VELOCITY, None, 1.0, [3e-6, 1.2e-8, 10e-6], false),
        ("forward_velocity", "pose", domain::FORWARD_VELOCITY_PAUSED, pause, 0.97, [0.06e-3, 2e-6, 0.3e-3], false),
        ("joint_trajectory", "pose", domain::JOINT_TRAJECTORY, None, 1.0, [3e-6, 1.2e-8, 10e-6], false),
        ("forward_position", "tool_axis", domain::FORWARD_POSITION_TOOL_AXIS, None, 1.0, [3e-6, 1.2e-8, 10e-6], false),
        (
            "forward_position",
            "position",
            domain::FORWARD_POSITION_POSITION,
            None,
            1.0,
            [3e-6, f64::INFINITY, 10e-6],
            false,
        ),
        // Cycling on the stand-in driver's joint_states (sync_to_joint_states).
        ("forward_position", "pose", domain::FORWARD_POSITION_SYNCED, None, 1.0, [3e-6, 1.2e-8, 10e-6], true),
    ];
    for (output, task, domain, pause, scale, [position_bound, orientation_bound, line_bound], synced) in outputs {
        let extra: &[&str] = if synced { &["-p", "sync_to_joint_states:=true"] } else { &[] };
        let (path, commands, first, out) = through_ros2_control(output, domain, task, pause, scale, extra);
        let output = if synced { "forward_position (synced)" } else { output };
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
    let suite = Suite::start("marker", "config/vp6242.yaml", domain::MARKER, &[]);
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
    // (measured 1.6e-16 to 1.9e-16 and 0; bound 8e-16).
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
    // Measured 2.2e-16 to 1.1e-15; bound 4e-15.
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
    let suite = Suite::start("bag", "config/planar3r.yaml", domain::BAG, &[]);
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
    let domain = domain::RECORD_WITHOUT_STATES.to_string();
    let config = root().join("config/planar3r.yaml");
    let log = std::fs::File::create(log_dir().join("record_no_states-trajectory_generator.log")).unwrap();
    let mut generator = Command::new(bin("trajectory_generator"))
        .args(["--ros-args", "--params-file"])
        .arg(&config)
        .env("ROS_DOMAIN_ID", &domain)
        .stderr(log)
        .spawn()
        .unwrap();
    let out = Command::new(bin("send_goal"))
        .args(["joints", "0.2", "0.6", "0.3", "--record"])
        .arg(record_path("record_no_states"))
        .args(["--timeout", "3", "--quiet", "--ros-args", "--params-file"])
        .arg(&config)
        .env("ROS_DOMAIN_ID", &domain)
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
