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
//! robot_state_publisher and RViz can draw the arm from /joint_states).

use manipulator_core::kinematics::{fk_and_jacobian, KinematicsData};
use manipulator_core::manipulability::{linear_velocity_ellipsoid, ManipulabilityWorkspace};
use manipulator_msgs::builtin_interfaces::{Duration, Time};
use manipulator_msgs::geometry_msgs::Vector3;
use manipulator_msgs::manipulator_msgs::NodeStatus;
use manipulator_msgs::sensor_msgs::JointState;
use manipulator_msgs::std_msgs::Float64;
use manipulator_msgs::std_msgs::{ColorRGBA, Header, StringMsg};
use manipulator_msgs::visualization_msgs::Marker;
use suite_ros::convert::by_joint_name;
use suite_ros::convert::{pose_from_frame, quaternion_to_msg};
use suite_ros::node::{stream_qos, take_latest, NodeSetup, Throttle};
use suite_ros::status::StatusReporter;
use suite_ros::{fail, robot};

fn main() {
    let mut setup = NodeSetup::from_env("manipulability_monitor").unwrap_or_else(|e| fail(e));
    let p = &mut setup.params;
    let model = robot::load_model(p).unwrap_or_else(|e| fail(e));
    let urdf = robot::urdf_text(p).unwrap_or_else(|e| fail(e));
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
    let pubs: Vec<_> =
        ["manipulability", "manipulability/sigma_ratio", "manipulability/sigma_min", "manipulability/geometric_mean"]
            .iter()
            .map(|t| node.publisher::<Float64>(t, qos.clone()).unwrap_or_else(|e| fail(e)))
            .collect();
    let latched = ros2_client::QosProfile::publisher_default()
        .durability(ros2_client::qos::Durability::TransientLocal)
        .history(ros2_client::qos::History::KeepLast { depth: 1 });
    let description_pub = node.publisher::<StringMsg>("/robot_description", latched).unwrap_or_else(|e| fail(e));
    if let Err(e) = description_pub.publish(StringMsg { data: urdf }) {
        log::warn!("robot_description not published: {e:?}");
    }
    let marker_pub = node.publisher::<Marker>("manipulability/ellipsoid", qos.clone()).unwrap_or_else(|e| fail(e));
    let base_link = model.base_link.clone();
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
        // RViz draws a sphere of diameters `scale` in the frame of `pose`: put the frame's axes
        // on the Ui and the diameters at 2σi (a floor keeps a degenerate axis visible).
        let (sigma, axes) = linear_velocity_ellipsoid(&kin);
        let mut pose = pose_from_frame(&kin.tip);
        pose.orientation = quaternion_to_msg(&axes);
        let _ = marker_pub.publish(Marker {
            header: Header { stamp: Time::now(), frame_id: base_link.clone() },
            ns: "velocity_ellipsoid".into(),
            id: 0,
            r#type: Marker::SPHERE,
            action: Marker::ADD,
            pose,
            scale: Vector3 {
                x: (2.0 * sigma[0]).max(1e-3),
                y: (2.0 * sigma[1]).max(1e-3),
                z: (2.0 * sigma[2]).max(1e-3),
            },
            color: ColorRGBA { r: 0.1, g: 0.6, b: 1.0, a: 0.4 },
            lifetime: Duration { sec: 0, nanosec: 500_000_000 },
            ..Default::default()
        });
        if m.w < threshold {
            health.report(NodeStatus::NEAR_SINGULARITY, || {
                format!("w = {:.5} below {threshold} (σmin {:.5})", m.w, m.sigma_min)
            });
            if !below || warn.ready() {
                log::warn!(
                    "manipulability w = {:.5} below {threshold} (σmin {:.5}): near a singularity",
                    m.w,
                    m.sigma_min
                );
            }
            below = true;
        } else if below {
            log::info!("manipulability back to w = {:.5}", m.w);
            below = false;
        }
        true
    });
}
