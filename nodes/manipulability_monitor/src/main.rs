//! manipulability_monitor: from `joint_states`, publishes the manipulability measures of the
//! task Jacobian (seed 000 "Medidas de Manipulabilidade") as std_msgs/msg/Float64 and warns
//! when Yoshikawa's w falls below `warn_threshold`.
//!
//! Topics: sub `joint_states`; pub `manipulability` (w), `manipulability/sigma_ratio`
//! (σmin/σmax), `manipulability/sigma_min`, `manipulability/geometric_mean`, and
//! `monitor_status` (manipulator_msgs/NodeStatus: near singularity below the threshold, stale
//! input without joint_states for `state_timeout`), `manipulability/ellipsoid`
//! (visualization_msgs/Marker: the velocity ellipsoid of the tip's linear velocity, a sphere
//! scaled to the axes σi·Ui in the base frame, for RViz) and `/robot_description`
//! (std_msgs/String, the URDF, reliable and transient local as robot_state_publisher does, so
//! robot_state_publisher and RViz can draw the arm from /joint_states). Behaviour is
//! `node_logic::manipulability_monitor`; this file is wiring.

use manipulator_msgs::sensor_msgs::JointState;
use manipulator_msgs::std_msgs::{Float64, StringMsg};
use manipulator_msgs::visualization_msgs::Marker;
use node_logic::manipulability_monitor::{ManipulabilityMonitor, MonitorParams};
use node_logic::status::STATUS_RATE_HZ;
use suite_ros::convert::{by_joint_name, plausible};
use suite_ros::declare::Declared;
use suite_ros::fail;
use suite_ros::io::{take_latest, OnDemandPublisher};
use suite_ros::node::NodeSetup;
use suite_ros::qos::{latched_qos, stream_pub_qos, stream_qos};
use suite_ros::status::StatusPublisher;

mod config;
mod messages;

fn main() {
    let mut setup = NodeSetup::from_env("manipulability_monitor").unwrap_or_else(|e| fail(e));
    setup.not_mine::<suite_ros::actuator::ActuatorParameters>();
    let model = setup.common.load_task_model().unwrap_or_else(|e| fail(e));
    let urdf = setup.common.urdf_text().unwrap_or_else(|e| fail(e));
    let mut declared: config::MonitorParameters = setup.parameters().unwrap_or_else(|e| fail(e));
    let (task, warn_threshold, state_timeout) =
        (setup.common.task_space(), declared.warn_threshold.0, declared.state_timeout);
    let params = MonitorParams { task, warn_threshold, state_timeout, status_rate_hz: STATUS_RATE_HZ };
    let rate = declared.rate_hz;
    log::info!("task rows {:?}, warning below w = {}, {rate} Hz", params.task.rows(), params.warn_threshold);
    let mut monitor = ManipulabilityMonitor::new(&model, params);
    let mut node = setup.create_node().unwrap_or_else(|e| fail(e));
    let js_sub = node
        .subscription_sampled::<JointState>("joint_states", stream_qos(), declared.state_sample_period)
        .unwrap_or_else(|e| fail(e));
    let topics = [
        "manipulability",
        "manipulability/sigma_ratio",
        "manipulability/sigma_min",
        "manipulability/geometric_mean",
        "manipulability/volume",
        "manipulability/force_volume",
    ];
    // Sent only while read: unread, the five streams were most of an idle monitor's CPU (its
    // DDS thread woke 500 times a second for them).
    let mut pubs: Vec<_> = topics
        .iter()
        .map(|t| {
            OnDemandPublisher::new(node.publisher::<Float64>(t, stream_pub_qos()).unwrap_or_else(|e| fail(e)), rate)
        })
        .collect();
    let description_pub = node.publisher::<StringMsg>("/robot_description", latched_qos()).unwrap_or_else(|e| fail(e));
    if let Err(e) = description_pub.publish(StringMsg { data: urdf }) {
        log::warn!("robot_description not published: {e:?}");
    }
    let mut marker_pub = OnDemandPublisher::new(
        node.publisher::<Marker>("manipulability/ellipsoid", stream_pub_qos()).unwrap_or_else(|e| fail(e)),
        rate,
    );
    let status_pub = StatusPublisher::new(&mut node, "monitor_status").unwrap_or_else(|e| fail(e));
    let names: Vec<&str> = model.joint_names().collect();
    node.run_at(rate, |tick| {
        if declared.apply_changes(node.parameter_changes()) {
            monitor.set_warn_threshold(declared.warn_threshold.0);
        }
        let state = take_latest(&js_sub)
            .map(|js| by_joint_name(&names, &js.name, &js.position, "joint_states").and_then(|q| plausible(&model, q)));
        let out = monitor.step(tick.t, state);
        if let Some(s) = out.status {
            status_pub.publish(s, tick.stamp);
        }
        if let Some(m) = out.measured {
            let v = &m.measures;
            for (pb, v) in
                pubs.iter_mut().zip([v.w, v.sigma_ratio, v.sigma_min, v.geometric_mean, v.volume, v.force_volume])
            {
                pb.publish(&node, || Float64 { data: v });
            }
            marker_pub.publish(&node, || messages::ellipsoid_marker(&m, &model.base_link, tick.stamp));
        }
        true
    });
}
