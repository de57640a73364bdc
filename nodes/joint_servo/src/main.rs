//! joint_servo: the joint level (seed 000 §5.3). Tracks the joint reference with the configured
//! plant (`dc_motor`: a DC motor and gearbox per joint on the arm's rigid-body dynamics with the
//! law `control.law`; `second_order`: an ideal joint loop) and publishes the measured state.
//! Behaviour (hold, brake, resume) is `node_logic::joint_servo`; this file is wiring.
//!
//! Topics: sub `joint_command` (manipulator_msgs/JointReference); pub `joint_states` (names from
//! the URDF, effort = the joint torque the drive delivers), `motor/voltage` and `motor/current`
//! (std_msgs/Float64MultiArray, joint order), `servo_status` (manipulator_msgs/NodeStatus),
//! `wrench` (geometry_msgs/WrenchStamped, the wrist F/T sensor of the DC-motor plant: the world's
//! wrench on the tool in the tip link's frame); sub `external_wrench` (WrenchStamped in the base or
//! the tip link's frame: a push on the simulated tool for `external_wrench_duration`).
//! `joint_servo --design --ros-args --params-file F` prints the gain design and exits.

mod config;

use manipulator_msgs::geometry_msgs::WrenchStamped;
use manipulator_msgs::manipulator_msgs::JointReference;
use manipulator_msgs::sensor_msgs::JointState;
use manipulator_msgs::std_msgs::{Float64MultiArray, Header, MultiArrayDimension, MultiArrayLayout};
use node_logic::joint_servo::{JointCommand, JointServo};
use suite_ros::convert::{by_joint_name, frame_wrench, wrench_to_msg};
use suite_ros::fail;
use suite_ros::io::{take_latest, OnDemandPublisher};
use suite_ros::node::NodeSetup;
use suite_ros::qos::{stream_pub_qos, stream_qos};
use suite_ros::status::StatusPublisher;

fn main() {
    let mut setup = NodeSetup::from_env("joint_servo").unwrap_or_else(|e| fail(e));
    let design_only = setup.app_args.iter().any(|a| a == "--design");
    let model = setup.common.load_model().unwrap_or_else(|e| fail(e));
    let cfg = config::read(&mut setup, &model).unwrap_or_else(|e| fail(e));
    let (rate, substeps) = (cfg.servo.rate_hz, cfg.servo.substeps);
    let (mut servo, design) =
        JointServo::new(&model, cfg.servo, &cfg.plant, &cfg.initial_positions).unwrap_or_else(|e| fail(e));
    let names: Vec<String> = model.joint_names().map(String::from).collect();
    config::log_design(&names, &design, &cfg.limits, design_only);

    let mut node = setup.create_node().unwrap_or_else(|e| fail(e));
    let cmd_sub = node.subscription::<JointReference>("joint_command", stream_qos()).unwrap_or_else(|e| fail(e));
    let state_pub = node.publisher::<JointState>("joint_states", stream_pub_qos()).unwrap_or_else(|e| fail(e));
    // Diagnostics, mostly unread: sent only while something subscribes.
    let mut volt_pub =
        OnDemandPublisher::new(node.publisher("motor/voltage", stream_pub_qos()).unwrap_or_else(|e| fail(e)), rate);
    let mut curr_pub =
        OnDemandPublisher::new(node.publisher("motor/current", stream_pub_qos()).unwrap_or_else(|e| fail(e)), rate);
    let status_pub = StatusPublisher::new(&mut node, "servo_status").unwrap_or_else(|e| fail(e));
    let wrench_pub = node.publisher::<WrenchStamped>("wrench", stream_pub_qos()).unwrap_or_else(|e| fail(e));
    let push_sub = node.subscription::<WrenchStamped>("external_wrench", stream_qos()).unwrap_or_else(|e| fail(e));
    let (base, tip) = (model.base_link.clone(), model.tip_link.clone());
    log::info!("{} joints, {rate} Hz out, plant {} Hz ({substeps} substeps)", names.len(), rate * substeps as f64);

    let name_refs: Vec<&str> = model.joint_names().collect();
    let labels = names.join(",");
    let (cycles, missed) = node.run_at(rate, |tick| {
        let command = take_latest(&cmd_sub).map(|c| decode(&name_refs, c, tick.stamp.seconds()));
        let t = tick.t;
        if let Some(push) = take_latest(&push_sub) {
            let push = frame_wrench(&base, &tip, None, &push, "external_wrench");
            if let Err(e) = push.and_then(|p| servo.push_external_wrench(t, p)) {
                log::error!("{e}");
            }
        }
        let out = servo.step(t, command);
        let header = Header { stamp: tick.stamp, frame_id: String::new() };
        let (position, velocity, effort) = (out.position.to_vec(), out.velocity.to_vec(), out.effort.to_vec());
        if let Err(e) = state_pub.publish(JointState { header, name: names.clone(), position, velocity, effort }) {
            log::warn!("joint_states not published: {e:?}");
        }
        if let (Some(v), Some(c)) = (out.voltage, out.current) {
            volt_pub.publish(&node, || array(&labels, v));
            curr_pub.publish(&node, || array(&labels, c));
        }
        if let Some(w) = out.wrench {
            let header = Header { stamp: tick.stamp, frame_id: tip.clone() };
            let _ = wrench_pub.publish(WrenchStamped { header, wrench: wrench_to_msg(&w) });
        }
        if let Some(s) = out.status {
            status_pub.publish(s, tick.stamp);
        }
        !out.diverged
    });
    log::info!(
        "stopped after {cycles} cycles, {missed} missed, longest cycle interval {:.1} ms; longest gap between joint commands {:.1} ms; plant periods caught up {}, time not caught up {:.3} s",
        node.longest_interval_us() as f64 / 1e3,
        servo.longest_command_gap * 1e3,
        servo.caught_up_periods,
        servo.dropped_time
    );
}

/// A JointReference in the model's joint order, with its age at the cycle stamped `now` (s);
/// q̈* is optional (empty: feedforward zero).
fn decode(names: &[&str], c: JointReference, now: f64) -> Result<JointCommand, String> {
    let position = by_joint_name(names, &c.name, &c.position, "joint_command position")?;
    let velocity = by_joint_name(names, &c.name, &c.velocity, "joint_command velocity")?;
    let acceleration = if c.acceleration.is_empty() {
        vec![0.0; names.len()]
    } else {
        by_joint_name(names, &c.name, &c.acceleration, "joint_command acceleration")?
    };
    Ok(JointCommand { position, velocity, acceleration, age: now - c.header.stamp.seconds() })
}

fn array(labels: &str, data: &[f64]) -> Float64MultiArray {
    let dim = MultiArrayDimension { label: labels.to_string(), size: data.len() as u32, stride: data.len() as u32 };
    Float64MultiArray { layout: MultiArrayLayout { dim: vec![dim], data_offset: 0 }, data: data.to_vec() }
}
