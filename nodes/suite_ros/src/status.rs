//! A node's health on its `<node>_status` topic (manipulator_msgs/NodeStatus), so a user can
//! `ros2 topic echo` it. The node logic keeps the worst report of each period
//! ([`node_logic::StatusLatch`]); this publishes what it hands out, the one place where the
//! suite's [`StatusCode`] becomes the message's code.

use manipulator_msgs::builtin_interfaces::Time;
use manipulator_msgs::manipulator_msgs::NodeStatus;
use manipulator_msgs::std_msgs::Header;
use node_logic::{Status, StatusCode};
use ros2_client::Publisher;

use crate::node::SuiteNode;
use crate::qos::reliable_qos;

/// The NodeStatus code of a status code.
pub fn node_status_code(code: StatusCode) -> u8 {
    match code {
        StatusCode::Ok => NodeStatus::OK,
        StatusCode::NearSingularity => NodeStatus::NEAR_SINGULARITY,
        StatusCode::VelocityLimited => NodeStatus::VELOCITY_LIMITED,
        StatusCode::JointLimit => NodeStatus::JOINT_LIMIT,
        StatusCode::StaleInput => NodeStatus::STALE_INPUT,
        StatusCode::Fault => NodeStatus::FAULT,
    }
}

/// Publishes [`Status`] values on a NodeStatus topic and logs each change of code once.
pub struct StatusPublisher {
    publisher: Publisher<NodeStatus>,
}

impl StatusPublisher {
    pub fn new(node: &mut SuiteNode, topic: &str) -> Result<StatusPublisher, String> {
        Ok(StatusPublisher { publisher: node.publisher(topic, reliable_qos())? })
    }

    /// Publishes `status` stamped `stamp` (the cycle's, see [`crate::clock::Tick`]).
    pub fn publish(&self, status: Status, stamp: Time) {
        if status.changed {
            let text = if status.message.is_empty() { String::new() } else { format!(": {}", status.message) };
            if status.code == StatusCode::Ok {
                log::info!("status {}", status.code.name());
            } else {
                log::warn!("status {}{text}", status.code.name());
            }
        }
        let msg = NodeStatus {
            header: Header { stamp, frame_id: String::new() },
            code: node_status_code(status.code),
            message: status.message,
            manipulability: status.measures.manipulability,
            time_scale: status.measures.time_scale,
            tracking_error: status.measures.tracking_error,
            saturation: status.measures.saturation,
        };
        let _ = self.publisher.publish(msg);
    }
}
