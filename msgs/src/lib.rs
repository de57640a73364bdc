//! Rust mirrors of the ROS 2 messages the suite speaks, field by field in the order of their
//! `.msg` definitions (CDR serialises fields in declaration order, so the order is the wire
//! format). `manipulator_msgs::*` mirror `msg/*.msg` in this folder; the standard ones mirror
//! Jazzy's `builtin_interfaces`, `std_msgs`, `geometry_msgs`, `sensor_msgs`, `trajectory_msgs`.

use serde::{Deserialize, Serialize};

pub mod definitions;

/// A message with its ROS 2 type name (`package/msg/Name`).
pub trait RosMessage: ros2_client::Message + Clone + Send + 'static {
    const PACKAGE: &'static str;
    const NAME: &'static str;
    fn type_name() -> ros2_client::MessageTypeName {
        ros2_client::MessageTypeName::new(Self::PACKAGE, Self::NAME)
    }
}

macro_rules! ros_message {
    ($pkg:literal, $ty:ident) => {
        impl ros2_client::Message for $ty {}
        impl RosMessage for $ty {
            const PACKAGE: &'static str = $pkg;
            const NAME: &'static str = stringify!($ty);
        }
    };
}

pub mod builtin_interfaces {
    use super::*;

    #[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Default, Serialize, Deserialize)]
    pub struct Time {
        pub sec: i32,
        pub nanosec: u32,
    }
    ros_message!("builtin_interfaces", Time);

    impl Time {
        pub fn now() -> Time {
            let d = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).unwrap_or_default();
            Time { sec: d.as_secs() as i32, nanosec: d.subsec_nanos() }
        }
        pub fn seconds(&self) -> f64 {
            self.sec as f64 + self.nanosec as f64 * 1e-9
        }
        pub fn from_seconds(s: f64) -> Time {
            let sec = s.floor();
            Time { sec: sec as i32, nanosec: ((s - sec) * 1e9).round().min(999_999_999.0) as u32 }
        }
    }

    #[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
    pub struct Duration {
        pub sec: i32,
        pub nanosec: u32,
    }
    ros_message!("builtin_interfaces", Duration);
}

pub mod std_msgs {
    use super::builtin_interfaces::Time;
    use super::*;

    #[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
    pub struct Header {
        pub stamp: Time,
        pub frame_id: String,
    }
    ros_message!("std_msgs", Header);

    #[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
    pub struct Float64 {
        pub data: f64,
    }
    ros_message!("std_msgs", Float64);

    #[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
    #[serde(rename = "String")]
    pub struct StringMsg {
        pub data: String,
    }
    impl ros2_client::Message for StringMsg {}
    impl RosMessage for StringMsg {
        const PACKAGE: &'static str = "std_msgs";
        const NAME: &'static str = "String";
    }

    #[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
    pub struct MultiArrayDimension {
        pub label: String,
        pub size: u32,
        pub stride: u32,
    }
    ros_message!("std_msgs", MultiArrayDimension);

    #[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
    pub struct MultiArrayLayout {
        pub dim: Vec<MultiArrayDimension>,
        pub data_offset: u32,
    }
    ros_message!("std_msgs", MultiArrayLayout);

    #[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
    pub struct Float64MultiArray {
        pub layout: MultiArrayLayout,
        pub data: Vec<f64>,
    }
    ros_message!("std_msgs", Float64MultiArray);

    #[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
    pub struct ColorRGBA {
        pub r: f32,
        pub g: f32,
        pub b: f32,
        pub a: f32,
    }
    ros_message!("std_msgs", ColorRGBA);
}

pub mod geometry_msgs {
    use super::std_msgs::Header;
    use super::*;

    #[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
    pub struct Point {
        pub x: f64,
        pub y: f64,
        pub z: f64,
    }
    ros_message!("geometry_msgs", Point);

    #[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
    pub struct Vector3 {
        pub x: f64,
        pub y: f64,
        pub z: f64,
    }
    ros_message!("geometry_msgs", Vector3);

    #[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
    pub struct Quaternion {
        pub x: f64,
        pub y: f64,
        pub z: f64,
        pub w: f64,
    }
    ros_message!("geometry_msgs", Quaternion);

    impl Default for Quaternion {
        /// The message default is the identity rotation (w = 1), as in the .msg definition.
        fn default() -> Self {
            Quaternion { x: 0.0, y: 0.0, z: 0.0, w: 1.0 }
        }
    }

    #[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
    pub struct Pose {
        pub position: Point,
        pub orientation: Quaternion,
    }
    ros_message!("geometry_msgs", Pose);

    #[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
    pub struct PoseStamped {
        pub header: Header,
        pub pose: Pose,
    }
    ros_message!("geometry_msgs", PoseStamped);

    #[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
    pub struct Twist {
        pub linear: Vector3,
        pub angular: Vector3,
    }
    ros_message!("geometry_msgs", Twist);

    #[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
    pub struct TwistStamped {
        pub header: Header,
        pub twist: Twist,
    }
    ros_message!("geometry_msgs", TwistStamped);

    #[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
    pub struct Accel {
        pub linear: Vector3,
        pub angular: Vector3,
    }
    ros_message!("geometry_msgs", Accel);

    #[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
    pub struct Wrench {
        pub force: Vector3,
        pub torque: Vector3,
    }
    ros_message!("geometry_msgs", Wrench);

    #[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
    pub struct WrenchStamped {
        pub header: Header,
        pub wrench: Wrench,
    }
    ros_message!("geometry_msgs", WrenchStamped);
}

pub mod sensor_msgs {
    use super::std_msgs::Header;
    use super::*;

    #[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
    pub struct JointState {
        pub header: Header,
        pub name: Vec<String>,
        pub position: Vec<f64>,
        pub velocity: Vec<f64>,
        pub effort: Vec<f64>,
    }
    ros_message!("sensor_msgs", JointState);

    #[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
    pub struct CompressedImage {
        pub header: Header,
        pub format: String,
        pub data: Vec<u8>,
    }
    ros_message!("sensor_msgs", CompressedImage);
}

/// visualization_msgs as in ROS 2 Jazzy (Marker with the texture and mesh_file fields).
pub mod visualization_msgs {
    use super::builtin_interfaces::Duration;
    use super::geometry_msgs::{Point, Pose, Vector3};
    use super::sensor_msgs::CompressedImage;
    use super::std_msgs::{ColorRGBA, Header};
    use super::*;

    #[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
    pub struct UVCoordinate {
        pub u: f32,
        pub v: f32,
    }
    ros_message!("visualization_msgs", UVCoordinate);

    #[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
    pub struct MeshFile {
        pub filename: String,
        pub data: Vec<u8>,
    }
    ros_message!("visualization_msgs", MeshFile);

    #[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
    pub struct Marker {
        pub header: Header,
        pub ns: String,
        pub id: i32,
        pub r#type: i32,
        pub action: i32,
        pub pose: Pose,
        pub scale: Vector3,
        pub color: ColorRGBA,
        pub lifetime: Duration,
        pub frame_locked: bool,
        pub points: Vec<Point>,
        pub colors: Vec<ColorRGBA>,
        pub texture_resource: String,
        pub texture: CompressedImage,
        pub uv_coordinates: Vec<UVCoordinate>,
        pub text: String,
        pub mesh_resource: String,
        pub mesh_file: MeshFile,
        pub mesh_use_embedded_materials: bool,
    }
    ros_message!("visualization_msgs", Marker);

    impl Marker {
        pub const SPHERE: i32 = 2;
        pub const ADD: i32 = 0;
    }
}

pub mod trajectory_msgs {
    use super::builtin_interfaces::Duration;
    use super::std_msgs::Header;
    use super::*;

    #[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
    pub struct JointTrajectoryPoint {
        pub positions: Vec<f64>,
        pub velocities: Vec<f64>,
        pub accelerations: Vec<f64>,
        pub effort: Vec<f64>,
        pub time_from_start: Duration,
    }
    ros_message!("trajectory_msgs", JointTrajectoryPoint);

    #[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
    pub struct JointTrajectory {
        pub header: Header,
        pub joint_names: Vec<String>,
        pub points: Vec<JointTrajectoryPoint>,
    }
    ros_message!("trajectory_msgs", JointTrajectory);
}

/// The standard services the suite serves.
pub mod std_srvs {
    use super::*;

    /// `std_srvs/srv/Trigger`'s request: empty, which rosidl makes one `uint8` on the wire.
    #[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
    pub struct TriggerRequest {
        pub structure_needs_at_least_one_member: u8,
    }
    impl ros2_client::Message for TriggerRequest {}

    #[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
    pub struct TriggerResponse {
        pub success: bool,
        pub message: String,
    }
    impl ros2_client::Message for TriggerResponse {}

    /// `std_srvs/srv/Trigger`.
    pub fn trigger_type() -> ros2_client::ServiceTypeName {
        ros2_client::ServiceTypeName::new("std_srvs", "Trigger")
    }
}

/// The suite's own messages: `msg/*.msg` in this folder.
pub mod manipulator_msgs {
    use super::builtin_interfaces::Time;
    use super::geometry_msgs::{Accel, Pose, Quaternion, Twist, Wrench};
    use super::std_msgs::Header;
    use super::*;

    #[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
    pub struct CartesianReference {
        pub header: Header,
        pub pose: Pose,
        pub twist: Twist,
        pub accel: Accel,
        pub goal_id: u32,
    }
    ros_message!("manipulator_msgs", CartesianReference);

    #[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
    pub struct JointReference {
        pub header: Header,
        pub name: Vec<String>,
        pub position: Vec<f64>,
        pub velocity: Vec<f64>,
        pub acceleration: Vec<f64>,
        pub goal_id: u32,
        pub reference_stamp: Time,
    }
    ros_message!("manipulator_msgs", JointReference);

    #[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
    pub struct GoalStatus {
        pub header: Header,
        pub goal_stamp: Time,
        pub goal_id: u32,
        pub state: u8,
        pub progress: f64,
        pub position_error: f64,
        pub orientation_error: f64,
        pub time_scale: f64,
        pub reason: String,
    }
    ros_message!("manipulator_msgs", GoalStatus);

    impl GoalStatus {
        pub const ACCEPTED: u8 = 1;
        pub const EXECUTING: u8 = 2;
        pub const REACHED: u8 = 3;
        pub const ABORTED: u8 = 4;
        pub const REJECTED: u8 = 5;
        pub const CANCELED: u8 = 6;

        pub fn state_name(state: u8) -> &'static str {
            match state {
                Self::ACCEPTED => "accepted",
                Self::EXECUTING => "executing",
                Self::REACHED => "reached",
                Self::ABORTED => "aborted",
                Self::REJECTED => "rejected",
                Self::CANCELED => "canceled",
                _ => "unknown",
            }
        }
    }

    #[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
    pub struct Goal {
        pub header: Header,
        pub kind: u8,
        pub pose: Pose,
        pub joint_names: Vec<String>,
        pub joint_positions: Vec<f64>,
        pub duration: f64,
    }
    ros_message!("manipulator_msgs", Goal);

    impl Goal {
        pub const POSE: u8 = 0;
        pub const JOINTS: u8 = 1;
        pub const POSE_JOINT_SPACE: u8 = 2;
    }

    #[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
    pub struct NodeStatus {
        pub header: Header,
        pub code: u8,
        pub message: String,
        pub manipulability: f64,
        pub time_scale: f64,
        pub tracking_error: f64,
        pub saturation: f64,
    }
    ros_message!("manipulator_msgs", NodeStatus);

    impl NodeStatus {
        pub const OK: u8 = 0;
        pub const NEAR_SINGULARITY: u8 = 1;
        pub const VELOCITY_LIMITED: u8 = 2;
        pub const JOINT_LIMIT: u8 = 3;
        pub const STALE_INPUT: u8 = 4;
        pub const FAULT: u8 = 5;
    }

    #[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
    pub struct ForceGoal {
        pub header: Header,
        pub command: u8,
        pub frame_orientation: Quaternion,
        pub position_axes: Vec<bool>,
        pub wrench: Wrench,
        pub contact_timeout: f64,
        pub approach_distance: f64,
    }
    ros_message!("manipulator_msgs", ForceGoal);

    impl ForceGoal {
        pub const PRESS: u8 = 0;
        pub const RELEASE: u8 = 1;
    }

    #[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
    pub struct ForceStatus {
        pub header: Header,
        pub goal_stamp: Time,
        pub state: u8,
        pub wrench: Wrench,
        pub force_error: f64,
        pub reason: String,
        pub frame_orientation: Quaternion,
        pub position_axes: Vec<bool>,
        pub reference_pose: super::geometry_msgs::Pose,
    }
    ros_message!("manipulator_msgs", ForceStatus);

    impl ForceStatus {
        pub const SEEKING: u8 = 1;
        pub const IN_CONTACT: u8 = 2;
        pub const RELEASED: u8 = 3;
        pub const ABORTED: u8 = 4;
        pub const REJECTED: u8 = 5;

        pub fn state_name(state: u8) -> &'static str {
            match state {
                Self::SEEKING => "seeking contact",
                Self::IN_CONTACT => "in contact",
                Self::RELEASED => "released",
                Self::ABORTED => "aborted",
                Self::REJECTED => "rejected",
                _ => "unknown",
            }
        }
    }

    /// The goal part of `action/MoveTo.action`.
    #[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
    pub struct MoveToGoal {
        pub kind: u8,
        pub pose: super::geometry_msgs::PoseStamped,
        pub joint_names: Vec<String>,
        pub joint_positions: Vec<f64>,
        pub duration: f64,
    }
    impl ros2_client::Message for MoveToGoal {}

    impl MoveToGoal {
        pub const POSE: u8 = 0;
        pub const JOINTS: u8 = 1;
        pub const POSE_JOINT_SPACE: u8 = 2;
    }

    /// The result part of `action/MoveTo.action`.
    #[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
    pub struct MoveToResult {
        pub outcome: u8,
        pub goal_id: u32,
        pub position_error: f64,
        pub orientation_error: f64,
        pub elapsed: f64,
        pub reason: String,
    }
    impl ros2_client::Message for MoveToResult {}

    impl MoveToResult {
        pub const REACHED: u8 = 3;
        pub const ABORTED: u8 = 4;
        pub const REJECTED: u8 = 5;
        pub const CANCELED: u8 = 6;
    }

    /// The feedback part of `action/MoveTo.action`.
    #[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
    pub struct MoveToFeedback {
        pub progress: f64,
        pub time_scale: f64,
        pub position_error: f64,
        pub orientation_error: f64,
        pub manipulability: f64,
    }
    impl ros2_client::Message for MoveToFeedback {}

    /// `manipulator_msgs/action/MoveTo`.
    pub fn move_to_type() -> ros2_client::ActionTypeName {
        ros2_client::ActionTypeName::new("manipulator_msgs", "MoveTo")
    }
}
