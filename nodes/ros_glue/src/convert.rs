//! Conversions between messages and the core's types, with the validation every input needs.

use manipulator_core::Frame;
use manipulator_msgs::geometry_msgs::{Point, Pose, Quaternion, Twist, Vector3};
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

pub fn twist_to_array(t: &Twist) -> [f64; 6] {
    [t.linear.x, t.linear.y, t.linear.z, t.angular.x, t.angular.y, t.angular.z]
}

pub fn array_to_twist(a: &[f64; 6]) -> Twist {
    Twist { linear: Vector3 { x: a[0], y: a[1], z: a[2] }, angular: Vector3 { x: a[3], y: a[4], z: a[5] } }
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

/// A WrenchStamped as a wrench in the base frame (frame_id '' or the base link) or the tool's
/// (the tip link); another frame is refused with the reason, naming the topic.
pub fn frame_wrench(
    base: &str,
    tip: &str,
    m: &manipulator_msgs::geometry_msgs::WrenchStamped,
    topic: &str,
) -> Result<node_logic::wrench::FrameWrench, String> {
    let (f, t) = (m.wrench.force, m.wrench.torque);
    let wrench = [f.x, f.y, f.z, t.x, t.y, t.z];
    let in_tool_frame = match m.header.frame_id.as_str() {
        "" => false,
        id if id == base => false,
        id if id == tip => true,
        id => {
            return Err(format!(
                "{topic} in frame '{id}': only the base link '{base}' or the tip link '{tip}' (ignored)"
            ))
        }
    };
    Ok(node_logic::wrench::FrameWrench { wrench, in_tool_frame })
}

#[cfg(test)]
mod tests {
    use super::*;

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
