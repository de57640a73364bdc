//! The controller's output, chosen by the `output` parameter: our JointReference, or the command
//! topics of ros2_controllers' forward_command_controller (position or velocity interface) and
//! joint_trajectory_controller, so the suite drives a ros2_control hardware stack unchanged.

use manipulator_msgs::builtin_interfaces::{Duration, Time};
use manipulator_msgs::manipulator_msgs::JointReference;
use manipulator_msgs::std_msgs::{Float64MultiArray, Header};
use manipulator_msgs::trajectory_msgs::{JointTrajectory, JointTrajectoryPoint};
use node_logic::kinematic_controller::ControllerOutput;
use ros2_client::Publisher;
use suite_ros::node::SuiteNode;
use suite_ros::qos::stream_pub_qos;

use crate::config::OutputKind;
use crate::sync::StepBound;

enum Sink {
    Reference(Publisher<JointReference>),
    Forward(Publisher<Float64MultiArray>, bool),
    Trajectory(Publisher<JointTrajectory>),
}

pub struct Output {
    sink: Sink,
    names: Vec<String>,
    period: f64,
    /// On a driver's joint_states, for the position outputs: the step after a held period.
    bound: Option<StepBound>,
    position: Vec<f64>,
}

impl Output {
    pub fn new(
        node: &mut SuiteNode,
        kind: OutputKind,
        topic: &str,
        names: Vec<String>,
        rate: f64,
        synced: bool,
    ) -> Result<Output, String> {
        let sink = match kind {
            OutputKind::JointReference => Sink::Reference(node.publisher(topic, stream_pub_qos())?),
            OutputKind::JointTrajectory => Sink::Trajectory(node.publisher(topic, stream_pub_qos())?),
            OutputKind::ForwardPosition => Sink::Forward(node.publisher(topic, stream_pub_qos())?, false),
            OutputKind::ForwardVelocity => Sink::Forward(node.publisher(topic, stream_pub_qos())?, true),
        };
        let positions = matches!(kind, OutputKind::ForwardPosition | OutputKind::JointTrajectory);
        let bound = (synced && positions).then(|| StepBound::new(rate, names.len()));
        Ok(Output { sink, position: vec![0.0; names.len()], names, period: 1.0 / rate, bound })
    }

    /// Publishes one cycle's joint reference stamped `stamp` (when it leaves: the latency
    /// benchmark measures to it), answering the driver's state stamped `state` (s) if this
    /// cycle took one; false if the middleware refused it.
    pub fn publish(&mut self, o: &ControllerOutput<'_>, stamp: Time, state: Option<f64>) -> bool {
        let header = Header { stamp, frame_id: String::new() };
        let q = match &mut self.bound {
            Some(b) => {
                b.command(o.position, o.velocity, state, &mut self.position);
                b.sent(&self.position, stamp.seconds());
                self.position.clone()
            }
            None => o.position.to_vec(),
        };
        let (dq, ddq) = (o.velocity.to_vec(), o.acceleration.to_vec());
        match &self.sink {
            Sink::Reference(p) => {
                let ((sec, nanosec), goal_id) = o.reference.unwrap_or(((0, 0), 0));
                let reference_stamp = Time { sec, nanosec };
                let msg = JointReference {
                    header,
                    name: self.names.clone(),
                    position: q,
                    velocity: dq,
                    acceleration: ddq,
                    goal_id,
                    reference_stamp,
                };
                p.publish(msg).is_ok()
            }
            Sink::Forward(p, velocity) => p
                .publish(Float64MultiArray {
                    data: if *velocity { o.velocity_command.to_vec() } else { q },
                    ..Default::default()
                })
                .is_ok(),
            Sink::Trajectory(p) => {
                // Stamped zero, joint_trajectory_controller starts the trajectory at its next
                // update and spends the period reaching the point; stamped now, the point's time
                // has mostly passed by then (the next update comes a period after the state this
                // cycle answers), and the controller steps to it and holds.
                let header = Header { stamp: Time { sec: 0, nanosec: 0 }, frame_id: String::new() };
                let point = JointTrajectoryPoint {
                    positions: q,
                    velocities: dq,
                    accelerations: ddq,
                    time_from_start: Duration { sec: 0, nanosec: (self.period * 1e9) as u32 },
                    ..Default::default()
                };
                p.publish(JointTrajectory { header, joint_names: self.names.clone(), points: vec![point] }).is_ok()
            }
        }
    }
}
