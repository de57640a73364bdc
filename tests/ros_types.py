"""ROS 2 message types for Eclipse Cyclone DDS's Python binding, written from the .msg
definitions (ROS 2 maps pkg/msg/Name to the DDS type pkg::msg::dds_::Name_ and topic /t to rt/t).
Shared by the Cyclone DDS peers of the tests."""
from dataclasses import dataclass

from cyclonedds.idl import IdlStruct
import cyclonedds.idl.types as t


@dataclass
class Time(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
    sec: t.int32
    nanosec: t.uint32


@dataclass
class Header(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
    stamp: Time
    frame_id: str


@dataclass
class Point(IdlStruct, typename="geometry_msgs::msg::dds_::Point_"):
    x: t.float64
    y: t.float64
    z: t.float64


@dataclass
class Quaternion(IdlStruct, typename="geometry_msgs::msg::dds_::Quaternion_"):
    x: t.float64
    y: t.float64
    z: t.float64
    w: t.float64


@dataclass
class Pose(IdlStruct, typename="geometry_msgs::msg::dds_::Pose_"):
    position: Point
    orientation: Quaternion


@dataclass
class PoseStamped(IdlStruct, typename="geometry_msgs::msg::dds_::PoseStamped_"):
    header: Header
    pose: Pose


@dataclass
class JointState(IdlStruct, typename="sensor_msgs::msg::dds_::JointState_"):
    header: Header
    name: t.sequence[str]
    position: t.sequence[t.float64]
    velocity: t.sequence[t.float64]
    effort: t.sequence[t.float64]


@dataclass
class Float64(IdlStruct, typename="std_msgs::msg::dds_::Float64_"):
    data: t.float64


@dataclass
class MultiArrayDimension(IdlStruct, typename="std_msgs::msg::dds_::MultiArrayDimension_"):
    label: str
    size: t.uint32
    stride: t.uint32


@dataclass
class MultiArrayLayout(IdlStruct, typename="std_msgs::msg::dds_::MultiArrayLayout_"):
    dim: t.sequence[MultiArrayDimension]
    data_offset: t.uint32


@dataclass
class Float64MultiArray(IdlStruct, typename="std_msgs::msg::dds_::Float64MultiArray_"):
    layout: MultiArrayLayout
    data: t.sequence[t.float64]


@dataclass
class Duration(IdlStruct, typename="builtin_interfaces::msg::dds_::Duration_"):
    sec: t.int32
    nanosec: t.uint32


@dataclass
class JointTrajectoryPoint(IdlStruct, typename="trajectory_msgs::msg::dds_::JointTrajectoryPoint_"):
    positions: t.sequence[t.float64]
    velocities: t.sequence[t.float64]
    accelerations: t.sequence[t.float64]
    effort: t.sequence[t.float64]
    time_from_start: Duration


@dataclass
class JointTrajectory(IdlStruct, typename="trajectory_msgs::msg::dds_::JointTrajectory_"):
    header: Header
    joint_names: t.sequence[str]
    points: t.sequence[JointTrajectoryPoint]


@dataclass
class GoalStatus(IdlStruct, typename="manipulator_msgs::msg::dds_::GoalStatus_"):
    header: Header
    goal_stamp: Time
    goal_id: t.uint32
    state: t.uint8
    progress: t.float64
    position_error: t.float64
    orientation_error: t.float64
    time_scale: t.float64
    reason: str


@dataclass
class Log(IdlStruct, typename="rcl_interfaces::msg::dds_::Log_"):
    stamp: Time
    level: t.uint8
    name: str
    msg: str
    file: str
    function: str
    line: t.uint32


@dataclass
class Vector3(IdlStruct, typename="geometry_msgs::msg::dds_::Vector3_"):
    x: t.float64
    y: t.float64
    z: t.float64


@dataclass
class Twist(IdlStruct, typename="geometry_msgs::msg::dds_::Twist_"):
    linear: Vector3
    angular: Vector3


@dataclass
class Wrench(IdlStruct, typename="geometry_msgs::msg::dds_::Wrench_"):
    force: Vector3
    torque: Vector3


@dataclass
class WrenchStamped(IdlStruct, typename="geometry_msgs::msg::dds_::WrenchStamped_"):
    header: Header
    wrench: Wrench


@dataclass
class Goal(IdlStruct, typename="manipulator_msgs::msg::dds_::Goal_"):
    header: Header
    kind: t.uint8
    pose: Pose
    joint_names: t.sequence[str]
    joint_positions: t.sequence[t.float64]
    duration: t.float64


@dataclass
class GoalGarbage(IdlStruct, typename="manipulator_msgs::msg::dds_::Goal_"):
    """Same type name as Goal, other layout: what arrives is bytes that do not decode as a Goal."""
    junk: t.sequence[t.uint8]


@dataclass
class NodeStatus(IdlStruct, typename="manipulator_msgs::msg::dds_::NodeStatus_"):
    header: Header
    code: t.uint8
    message: str
    manipulability: t.float64
    time_scale: t.float64
    tracking_error: t.float64
    saturation: t.float64


@dataclass
class JointReference(IdlStruct, typename="manipulator_msgs::msg::dds_::JointReference_"):
    header: Header
    name: t.sequence[str]
    position: t.sequence[t.float64]
    velocity: t.sequence[t.float64]
    acceleration: t.sequence[t.float64]
    goal_id: t.uint32
    reference_stamp: Time
