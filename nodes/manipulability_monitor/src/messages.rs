//! The monitor's RViz marker.

use manipulator_msgs::builtin_interfaces::{Duration, Time};
use manipulator_msgs::geometry_msgs::Vector3;
use manipulator_msgs::std_msgs::{ColorRGBA, Header};
use manipulator_msgs::visualization_msgs::Marker;
use node_logic::manipulability_monitor::Measured;
use suite_ros::convert::{pose_from_frame, quaternion_to_msg};

/// RViz draws a sphere of diameters `scale` in the frame of `pose`: the frame's axes on the Ui
/// and the diameters at 2σi (a floor keeps a degenerate axis visible).
pub fn ellipsoid_marker(m: &Measured, base_link: &str, stamp: Time) -> Marker {
    let mut pose = pose_from_frame(&m.tip);
    pose.orientation = quaternion_to_msg(&m.axes);
    let d = |s: f64| (2.0 * s).max(1e-3);
    Marker {
        header: Header { stamp, frame_id: base_link.to_string() },
        ns: "velocity_ellipsoid".into(),
        id: 0,
        r#type: Marker::SPHERE,
        action: Marker::ADD,
        pose,
        scale: Vector3 { x: d(m.sigma[0]), y: d(m.sigma[1]), z: d(m.sigma[2]) },
        color: ColorRGBA { r: 0.1, g: 0.6, b: 1.0, a: 0.4 },
        lifetime: Duration { sec: 0, nanosec: 500_000_000 },
        ..Default::default()
    }
}
