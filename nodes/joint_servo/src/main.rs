//! joint_servo: tracks the joint reference with the configured plant and publishes the measured
//! state on `joint_states` (sensor_msgs/msg/JointState, names from the URDF).
//!
//! Topics: sub `joint_command` (manipulator_msgs/msg/JointReference); pub `joint_states`.
//! A stale command (older than `command_timeout`) is replaced by "hold the last commanded
//! position at rest", so a vanished controller never leaves the arm moving.

use std::time::Instant;

use manipulator_core::servo::{JointPlant, SecondOrderServo};
use manipulator_msgs::builtin_interfaces::Time;
use manipulator_msgs::manipulator_msgs::JointReference;
use manipulator_msgs::sensor_msgs::JointState;
use manipulator_msgs::std_msgs::Header;
use suite_ros::convert::by_joint_name;
use suite_ros::node::{stream_qos, take_latest, NodeSetup, Throttle};
use suite_ros::{fail, robot};

fn main() {
    let mut setup = NodeSetup::from_env("joint_servo").unwrap_or_else(|e| fail(e));
    let p = &mut setup.params;
    let model = robot::load_model(p).unwrap_or_else(|e| fail(e));
    let n = model.nq();
    let mid: Vec<f64> = model.joints.iter().map(|j| if j.lower.is_finite() { 0.5 * (j.lower + j.upper) } else { 0.0 }).collect();
    let cfg = (|| -> Result<_, suite_ros::ParamError> {
        let rate = p.f64_where("rate_hz", 1000.0, "in (0, 10000]", |v| v > 0.0 && v <= 10000.0)?;
        let plant_rate = p.f64_where("plant_rate_hz", 10000.0, "a multiple of rate_hz up to 100 kHz", |v| v > 0.0 && v <= 1e5)?;
        let q0 = p.f64_array("initial_positions", &mid)?;
        let wn = p.f64_where("natural_frequency", 60.0, "> 0 (rad/s)", |v| v > 0.0)?;
        let zeta = p.f64_where("damping_ratio", 1.0, "> 0", |v| v > 0.0)?;
        let timeout = p.f64_where("command_timeout", 0.05, "> 0 (s)", |v| v > 0.0)?;
        let plant = p.choice("plant", "second_order", &["second_order"])?;
        Ok((rate, plant_rate, q0, wn, zeta, timeout, plant))
    })();
    let (rate, plant_rate, q0, wn, zeta, timeout, _plant) = cfg.unwrap_or_else(|e| fail(e));
    let substeps = (plant_rate / rate).round().max(1.0) as usize;
    if ((plant_rate / rate) - substeps as f64).abs() > 1e-9 {
        fail(format!("parameter 'plant_rate_hz' ({plant_rate}) must be an integer multiple of rate_hz ({rate})"));
    }
    let mut plant: Box<dyn JointPlant> = Box::new(SecondOrderServo::new(&model, &q0, wn, zeta).unwrap_or_else(|e| fail(format!("parameter 'initial_positions': {e}"))));
    let names: Vec<String> = model.joint_names().map(String::from).collect();
    let name_refs: Vec<&str> = model.joint_names().collect();

    let mut node = setup.create_node().unwrap_or_else(|e| fail(e));
    let cmd_sub = node.subscription::<JointReference>("joint_command", stream_qos()).unwrap_or_else(|e| fail(e));
    let state_pub = node.publisher::<JointState>("joint_states", ros2_qos()).unwrap_or_else(|e| fail(e));
    log::info!("{} joints, {rate} Hz out, plant {} Hz ({substeps} substeps), ωn {wn} rad/s, ξ {zeta}", n, rate * substeps as f64);

    let dt = 1.0 / (rate * substeps as f64);
    let mut last_cmd: Option<Instant> = None;
    let mut hold = q0.clone();
    let zeros = vec![0.0; n];
    let mut stale_logged = false;
    let mut bad_input = Throttle::new(1.0);
    let mut max_gap: f64 = 0.0;
    let (cycles, missed) = node.run_at(rate, |now| {
        if let Some(cmd) = take_latest(&cmd_sub) {
            let parsed = by_joint_name(&name_refs, &cmd.name, &cmd.position, "joint_command position").and_then(|q| {
                let qd = by_joint_name(&name_refs, &cmd.name, &cmd.velocity, "joint_command velocity")?;
                // Acceleration is optional (empty): feed-forward zero then.
                let qdd = if cmd.acceleration.is_empty() { zeros.clone() } else { by_joint_name(&name_refs, &cmd.name, &cmd.acceleration, "joint_command acceleration")? };
                Ok((q, qd, qdd))
            });
            match parsed {
                Ok((q, qd, qdd)) if model.within_limits(&q, 1e-9) => {
                    plant.set_reference(&q, &qd, &qdd);
                    hold.copy_from_slice(&q);
                    if let Some(t) = last_cmd {
                        max_gap = max_gap.max(now.duration_since(t).as_secs_f64());
                    }
                    last_cmd = Some(now);
                    stale_logged = false;
                }
                Ok(_) if bad_input.ready() => log::error!("joint_command outside the joint limits: ignored"),
                Err(e) if bad_input.ready() => log::error!("{e}: ignored"),
                _ => {}
            }
        }
        if last_cmd.is_some_and(|t| now.duration_since(t).as_secs_f64() > timeout) {
            if !stale_logged {
                log::warn!("joint_command stale for {timeout} s: holding position");
                stale_logged = true;
            }
            plant.set_reference(&hold, &zeros, &zeros);
            last_cmd = None;
        }
        for _ in 0..substeps {
            plant.step(dt);
        }
        let msg = JointState {
            header: Header { stamp: Time::now(), frame_id: String::new() },
            name: names.clone(),
            position: plant.positions().to_vec(),
            velocity: plant.velocities().to_vec(),
            effort: plant.efforts().to_vec(),
        };
        if let Err(e) = state_pub.publish(msg) {
            log::warn!("joint_states not published: {e:?}");
        }
        true
    });
    log::info!("stopped after {cycles} cycles, {missed} missed, longest cycle interval {:.1} ms; longest gap between joint commands {:.1} ms", node.longest_interval_us() as f64 / 1e3, max_gap * 1e3);
}

/// joint_states is read by rclpy tools with the default (reliable) QoS: publish reliably.
fn ros2_qos() -> ros2_client::QosProfile {
    ros2_client::QosProfile::publisher_default().history(ros2_client::qos::History::KeepLast { depth: 10 })
}
