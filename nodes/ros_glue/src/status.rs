//! A node's health on its `<node>_status` topic (manipulator_msgs/NodeStatus), so a user can
//! `ros2 topic echo` it. The control loop reports every cycle; the worst report since the last
//! message is what gets published (10 Hz by default), so a short event is not lost between two
//! messages.

use std::time::Instant;

use manipulator_msgs::builtin_interfaces::Time;
use manipulator_msgs::manipulator_msgs::NodeStatus;
use manipulator_msgs::std_msgs::Header;
use ros2_client::Publisher;

use crate::node::{reliable_qos, SuiteNode};

/// Order of concern, lowest first: a singularity is worse news than a velocity limit it causes.
pub fn severity(code: u8) -> u8 {
    match code {
        NodeStatus::OK => 0,
        NodeStatus::VELOCITY_LIMITED => 1,
        NodeStatus::NEAR_SINGULARITY => 2,
        NodeStatus::JOINT_LIMIT => 3,
        NodeStatus::STALE_INPUT => 4,
        _ => 5,
    }
}

pub fn code_name(code: u8) -> &'static str {
    match code {
        NodeStatus::OK => "ok",
        NodeStatus::NEAR_SINGULARITY => "near singularity",
        NodeStatus::VELOCITY_LIMITED => "velocity limited",
        NodeStatus::JOINT_LIMIT => "halted at joint limit",
        NodeStatus::STALE_INPUT => "stale input",
        _ => "fault",
    }
}

pub struct StatusReporter {
    publisher: Publisher<NodeStatus>,
    period: f64,
    last_sent: Option<Instant>,
    code: u8,
    message: String,
    manipulability: f64,
    /// Code of the last message, to log changes once.
    last_code: u8,
}

impl StatusReporter {
    pub fn new(node: &mut SuiteNode, topic: &str, rate_hz: f64) -> Result<StatusReporter, String> {
        Ok(StatusReporter {
            publisher: node.publisher(topic, reliable_qos())?,
            period: 1.0 / rate_hz,
            last_sent: None,
            code: NodeStatus::OK,
            message: String::new(),
            manipulability: f64::NAN,
            last_code: NodeStatus::OK,
        })
    }

    /// Reports this cycle's state; `message` is built only when the report is kept.
    pub fn report(&mut self, code: u8, message: impl FnOnce() -> String) {
        if severity(code) > severity(self.code) || (code != NodeStatus::OK && self.message.is_empty()) {
            self.code = code;
            self.message = message();
        }
    }

    pub fn set_manipulability(&mut self, w: f64) {
        self.manipulability = w;
    }

    /// Publishes the worst report since the last message when a period has passed.
    pub fn tick(&mut self, now: Instant) {
        if self.last_sent.is_some_and(|t| now.duration_since(t).as_secs_f64() < self.period) {
            return;
        }
        self.last_sent = Some(now);
        if self.code != self.last_code {
            let text = if self.message.is_empty() { String::new() } else { format!(": {}", self.message) };
            if self.code == NodeStatus::OK {
                log::info!("status {}", code_name(self.code));
            } else {
                log::warn!("status {}{text}", code_name(self.code));
            }
            self.last_code = self.code;
        }
        let msg = NodeStatus {
            header: Header { stamp: Time::now(), frame_id: String::new() },
            code: self.code,
            message: std::mem::take(&mut self.message),
            manipulability: self.manipulability,
        };
        let _ = self.publisher.publish(msg);
        self.code = NodeStatus::OK;
    }
}
