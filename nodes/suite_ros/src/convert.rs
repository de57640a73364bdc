//! Conversions between messages and the core's types, with the validation every input needs.

use manipulator_core::Frame;
use manipulator_msgs::geometry_msgs::{Point, Pose, Quaternion, Twist, Vector3, Wrench};
use nalgebra::{Matrix3, UnitQuaternion};

/// Rotation from a quaternion message; rejects non-finite, zero and non-unit (|‖q‖ − 1| > 1e-3)
/// quaternions instead of silently normalising them.
pub fn rotation_from_msg(q: &Quaternion) -> Result<Matrix3<f64>, String> {
    let v = [q.x, q.y, q.z, q.w];
    if !v.iter().all(|c| c.is_finite()) {
        return Err("orientation has a non-finite component".into());
    }
    let n = v.iter().map(|c| c * c).sum::<f64>().sqrt();
    if n < 1e-9 {
        return Err("orientation quaternion is zero".into());
    }
    if (n - 1.0).abs() > 1e-3 {
        return Err(format!("orientation quaternion is not unit (norm {n:.6})"));
    }
    let uq = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(q.w, q.x, q.y, q.z));
    Ok(uq.to_rotation_matrix().into_inner())
}

pub fn quaternion_to_msg(r: &Matrix3<f64>) -> Quaternion {
    let q = UnitQuaternion::from_rotation_matrix(&nalgebra::Rotation3::from_matrix_unchecked(*r));
    Quaternion { x: q.i, y: q.j, z: q.k, w: q.w }
}

pub fn frame_from_pose(p: &Pose) -> Result<Frame, String> {
    let pos = nalgebra::Vector3::new(p.position.x, p.position.y, p.position.z);
    if !pos.iter().all(|c| c.is_finite()) {
        return Err("position has a non-finite component".into());
    }
    Ok(Frame { rot: rotation_from_msg(&p.orientation)?, pos })
}

pub fn pose_from_frame(f: &Frame) -> Pose {
    Pose { position: Point { x: f.pos.x, y: f.pos.y, z: f.pos.z }, orientation: quaternion_to_msg(&f.rot) }
}

/// A geometry_msgs/Twist as `[v; ω]`: the one conversion from the message.
pub fn twist_from_msg(t: &Twist) -> manipulator_core::Twist {
    manipulator_core::Twist::new(t.linear.x, t.linear.y, t.linear.z, t.angular.x, t.angular.y, t.angular.z)
}

/// `[v; ω]` as a geometry_msgs/Twist.
pub fn twist_to_msg(a: &manipulator_core::Twist) -> Twist {
    Twist { linear: Vector3 { x: a[0], y: a[1], z: a[2] }, angular: Vector3 { x: a[3], y: a[4], z: a[5] } }
}

/// A geometry_msgs/Wrench as `[f; m]`: the one conversion from the message.
pub fn wrench_from_msg(w: &Wrench) -> manipulator_core::Wrench {
    manipulator_core::Wrench::new(w.force.x, w.force.y, w.force.z, w.torque.x, w.torque.y, w.torque.z)
}

/// `[f; m]` as a geometry_msgs/Wrench.
pub fn wrench_to_msg(a: &manipulator_core::Wrench) -> Wrench {
    Wrench { force: Vector3 { x: a[0], y: a[1], z: a[2] }, torque: Vector3 { x: a[3], y: a[4], z: a[5] } }
}

/// Positions of `model`'s joints picked by name from a (name, value) message; every joint must
/// be present exactly once, no unknown names, all values finite.
pub fn by_joint_name(model_joints: &[&str], names: &[String], values: &[f64], what: &str) -> Result<Vec<f64>, String> {
    if names.len() != values.len() {
        return Err(format!("{what}: {} names but {} values", names.len(), values.len()));
    }
    if let Some(u) = names.iter().find(|n| !model_joints.contains(&n.as_str())) {
        return Err(format!("{what}: unknown joint '{u}'"));
    }
    model_joints
        .iter()
        .map(|j| {
            let mut hits = names.iter().zip(values).filter(|(n, _)| n.as_str() == *j);
            match (hits.next(), hits.next()) {
                (Some((_, v)), None) if v.is_finite() => Ok(*v),
                (Some(_), None) => Err(format!("{what}: joint '{j}' is not finite")),
                (None, _) => Err(format!("{what}: joint '{j}' is missing")),
                _ => Err(format!("{what}: joint '{j}' appears twice")),
            }
        })
        .collect()
}

/// Margin (rad or m) by which a measured joint may be outside its URDF limits before the
/// measurement is taken for a fault (a driver reporting a joint past its stop is broken). Small:
/// the controller restarts from measurements, so whatever passes here can become a reference
/// (with a 0.05 margin, fuzzed states 0.01 past a limit became the controller's restart point).
pub const MEASUREMENT_LIMIT_MARGIN: f64 = 0.005;

/// `q` if it is a plausible measurement of `model` (inside the limits up to the margin).
pub fn plausible(model: &manipulator_core::RobotModel, q: Vec<f64>) -> Result<Vec<f64>, String> {
    if model.within_limits(&q, MEASUREMENT_LIMIT_MARGIN) {
        Ok(q)
    } else {
        Err(format!("joint_states {q:?} outside the joint limits by more than {MEASUREMENT_LIMIT_MARGIN}: ignored"))
    }
}

/// Where a force/torque sensor sits on the tool: its frame's name, orientation and origin in the
/// tip link's frame (a real sensor reports in its own frame, at its own origin).
#[derive(Debug, Clone, PartialEq)]
pub struct SensorMount {
    pub frame: String,
    pub rotation: nalgebra::Matrix3<f64>,
    pub offset: nalgebra::Vector3<f64>,
}

impl SensorMount {
    /// The wrench `[f; m]` the sensor reports (its frame, about its origin) as the same wrench
    /// in the tip link's frame about the tool point: f_t = R·f_s, m_t = R·m_s + p × f_t.
    pub fn to_tool(&self, w: &manipulator_core::Wrench) -> manipulator_core::Wrench {
        use manipulator_core::spatial::{angular, linear, stack};
        let f = self.rotation * linear(w);
        let m = self.rotation * angular(w) + self.offset.cross(&f);
        stack(&f, &m)
    }
}

/// A WrenchStamped as a wrench in the base frame (frame_id '' or the base link) or the tool's
/// (the tip link, or a `sensor` mounted on it, turned into the tip link's frame); another frame
/// is refused with the reason, naming the topic.
pub fn frame_wrench(
    base: &str,
    tip: &str,
    sensor: Option<&SensorMount>,
    m: &manipulator_msgs::geometry_msgs::WrenchStamped,
    topic: &str,
) -> Result<node_logic::wrench::FrameWrench, String> {
    let mut wrench = wrench_from_msg(&m.wrench);
    let in_tool_frame = match m.header.frame_id.trim_start_matches('/') {
        "" => false,
        id if id == base => false,
        id if id == tip => true,
        id if sensor.is_some_and(|s| s.frame == id) => {
            wrench = sensor.map_or(wrench, |s| s.to_tool(&wrench));
            true
        }
        id => {
            let also = sensor.map_or(String::new(), |s| format!(" or the sensor frame '{}'", s.frame));
            return Err(format!(
                "{topic} in frame '{id}': only the base link '{base}', the tip link '{tip}'{also} (ignored)"
            ));
        }
    };
    Ok(node_logic::wrench::FrameWrench { wrench, in_tool_frame })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The plausibility margin (issue 32 item 7): 4 mrad past a limit is a measurement, 6 mrad a
    /// fault, on either side of every joint of every embedded robot; NaN never.
    #[test]
    fn a_measurement_past_a_limit_is_plausible_within_the_margin_only() {
        for (name, ..) in manipulator_core::robots::ROBOTS {
            let model = manipulator_core::robots::embedded(name).unwrap();
            let mid: Vec<f64> = model.joints.iter().map(|j| 0.5 * (j.lower + j.upper)).collect();
            assert!(plausible(&model, mid.clone()).is_ok(), "{name}: the middle of the ranges");
            for (i, j) in model.joints.iter().enumerate() {
                for (at, ok) in [
                    (j.upper + 0.004, true),
                    (j.upper + 0.006, false),
                    (j.lower - 0.004, true),
                    (j.lower - 0.006, false),
                    (f64::NAN, false),
                ] {
                    let mut q = mid.clone();
                    q[i] = at;
                    assert_eq!(plausible(&model, q).is_ok(), ok, "{name} joint {i} at {at}");
                }
            }
        }
    }

    #[test]
    fn quaternion_validation_and_round_trip() {
        let r = manipulator_core::kinematics::axis_angle_matrix(&nalgebra::Vector3::new(0.0, 0.6, 0.8), 1.1);
        let q = quaternion_to_msg(&r);
        assert!((rotation_from_msg(&q).unwrap() - r).amax() < 1e-12);
        assert!(rotation_from_msg(&Quaternion { x: 0.0, y: 0.0, z: 0.0, w: 0.0 }).unwrap_err().contains("zero"));
        assert!(rotation_from_msg(&Quaternion { x: 0.0, y: 0.0, z: 0.0, w: 2.0 }).unwrap_err().contains("not unit"));
        assert!(rotation_from_msg(&Quaternion { x: f64::NAN, y: 0.0, z: 0.0, w: 1.0 }).is_err());
    }

    #[test]
    fn a_wrench_in_a_mounted_sensors_frame_is_the_same_wrench_at_the_tool() {
        use manipulator_msgs::geometry_msgs::{Vector3 as V, Wrench, WrenchStamped};
        // The sensor turned 90° about the tool's z, its origin 5 cm behind the tool point along
        // the tool's z: 10 N along its x is 10 N along the tool's y, and about the tool point
        // it has the moment p × f = (0, 0, −0.05) × (0, 10, 0) = (0.5, 0, 0) N·m.
        let mount = SensorMount {
            frame: "ft_sensor".into(),
            rotation: nalgebra::Rotation3::from_euler_angles(0.0, 0.0, std::f64::consts::FRAC_PI_2).into_inner(),
            offset: nalgebra::Vector3::new(0.0, 0.0, -0.05),
        };
        let mut m = WrenchStamped {
            wrench: Wrench { force: V { x: 10.0, y: 0.0, z: 0.0 }, torque: V { x: 0.0, y: 0.0, z: 0.2 } },
            ..Default::default()
        };
        m.header.frame_id = "ft_sensor".into();
        let w = frame_wrench("base_link", "tool0", Some(&mount), &m, "wrench").unwrap();
        let expected = [0.0, 10.0, 0.0, 0.5, 0.0, 0.2];
        assert!(w.in_tool_frame && w.wrench.iter().zip(&expected).all(|(a, b)| (a - b).abs() < 1e-12), "{w:?}");
        m.header.frame_id = "world".into();
        let e = frame_wrench("base_link", "tool0", Some(&mount), &m, "wrench").unwrap_err();
        assert!(e.contains("'world'") && e.contains("'ft_sensor'"), "{e}");
        m.header.frame_id = "ft_sensor".into();
        assert!(frame_wrench("base_link", "tool0", None, &m, "wrench").is_err());
    }

    #[test]
    fn joints_by_name() {
        let j = ["a", "b"];
        assert_eq!(by_joint_name(&j, &["b".into(), "a".into()], &[2.0, 1.0], "g").unwrap(), vec![1.0, 2.0]);
        assert!(by_joint_name(&j, &["a".into()], &[1.0], "g").unwrap_err().contains("'b' is missing"));
        assert!(by_joint_name(&j, &["a".into(), "c".into()], &[1.0, 2.0], "g")
            .unwrap_err()
            .contains("unknown joint 'c'"));
        assert!(by_joint_name(&j, &["a".into(), "b".into()], &[1.0], "g").unwrap_err().contains("2 names but 1"));
    }
}
