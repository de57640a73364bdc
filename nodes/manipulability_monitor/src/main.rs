//! manipulability_monitor: from `joint_states`, publishes the manipulability measures of the
//! task Jacobian (seed 000 "Medidas de Manipulabilidade") as std_msgs/msg/Float64 and warns
//! when Yoshikawa's w falls below `warn_threshold`.
//!
//! Topics: sub `joint_states`; pub `manipulability` (w), `manipulability/sigma_ratio`
//! (σmin/σmax), `manipulability/sigma_min`, `manipulability/geometric_mean`, and
//! `monitor_status` (manipulator_msgs/NodeStatus: near singularity below the threshold, stale
//! input without joint_states for `state_timeout`).

use manipulator_core::kinematics::{fk_and_jacobian, KinematicsData};
use manipulator_core::manipulability::ManipulabilityWorkspace;
use manipulator_msgs::manipulator_msgs::NodeStatus;
use manipulator_msgs::sensor_msgs::JointState;
use suite_ros::status::StatusReporter;
use manipulator_msgs::std_msgs::Float64;
use suite_ros::convert::by_joint_name;
use suite_ros::node::{stream_qos, take_latest, NodeSetup, Throttle};
use suite_ros::{fail, robot};

fn main() {
    let mut setup = NodeSetup::from_env("manipulability_monitor").unwrap_or_else(|e| fail(e));
    let p = &mut setup.params;
    let model = robot::load_model(p).unwrap_or_else(|e| fail(e));
    let cfg = (|| -> Result<_, suite_ros::ParamError> {
        let (_, task) = robot::load_task(p)?;
        let threshold = p.f64_where("warn_threshold", 0.01, ">= 0", |v| v >= 0.0)?;
        let rate = p.f64_where("rate_hz", 100.0, "in (0, 10000]", |v| v > 0.0 && v <= 10000.0)?;
        let state_timeout = p.f64_where("state_timeout", 0.5, "> 0 (s)", |v| v > 0.0)?;
        Ok((task, threshold, rate, state_timeout))
    })();
    let (task, threshold, rate, state_timeout) = cfg.unwrap_or_else(|e| fail(e));
    let mut node = setup.create_node().unwrap_or_else(|e| fail(e));
    let js_sub = node.subscription::<JointState>("joint_states", stream_qos()).unwrap_or_else(|e| fail(e));
    let qos = ros2_client::QosProfile::publisher_default().history(ros2_client::qos::History::KeepLast { depth: 10 });
    let pubs: Vec<_> = ["manipulability", "manipulability/sigma_ratio", "manipulability/sigma_min", "manipulability/geometric_mean"]
        .iter()
        .map(|t| node.publisher::<Float64>(t, qos.clone()).unwrap_or_else(|e| fail(e)))
        .collect();
    let mut health = StatusReporter::new(&mut node, "monitor_status", 10.0).unwrap_or_else(|e| fail(e));
    let mut last_state: Option<std::time::Instant> = None;
    let names: Vec<&str> = model.joint_names().collect();
    let mut kin = KinematicsData::new(&model);
    let mut ws = ManipulabilityWorkspace::new(&model, task);
    let (mut warn, mut bad) = (Throttle::new(1.0), Throttle::new(1.0));
    let mut below = false;
    log::info!("task rows {:?}, warning below w = {threshold}, {rate} Hz", task.rows());
    node.run_at(rate, |now| {
        if last_state.is_none_or(|t| now.duration_since(t).as_secs_f64() > state_timeout) {
            health.report(NodeStatus::STALE_INPUT, || format!("no joint_states for {state_timeout} s"));
        }
        health.tick(now);
        let Some(js) = take_latest(&js_sub) else { return true };
        let q = match by_joint_name(&names, &js.name, &js.position, "joint_states") {
            Ok(q) => q,
            Err(e) => {
                health.report(NodeStatus::FAULT, || e.clone());
                if bad.ready() {
                    log::error!("{e}");
                }
                return true;
            }
        };
        last_state = Some(now);
        fk_and_jacobian(&model, &mut kin, &q);
        ws.load_task_jacobian(&kin);
        let m = ws.measures();
        for (pb, v) in pubs.iter().zip([m.w, m.sigma_ratio, m.sigma_min, m.geometric_mean]) {
            let _ = pb.publish(Float64 { data: v });
        }
        health.set_manipulability(m.w);
        if m.w < threshold {
            health.report(NodeStatus::NEAR_SINGULARITY, || format!("w = {:.5} below {threshold} (σmin {:.5})", m.w, m.sigma_min));
            if !below || warn.ready() {
                log::warn!("manipulability w = {:.5} below {threshold} (σmin {:.5}): near a singularity", m.w, m.sigma_min);
            }
            below = true;
        } else if below {
            log::info!("manipulability back to w = {:.5}", m.w);
            below = false;
        }
        true
    });
}
