//! The constant robot model: a serial chain read from a URDF between two named links.

use nalgebra::{Matrix3, Rotation3, Vector3};
use std::fmt;

use crate::spatial::Frame;

/// Why a model could not be built. Each variant names the offending item so a start-up error
/// message can say exactly what is wrong with the file.
#[derive(Debug, Clone, PartialEq)]
pub enum ModelError {
    Io(String),
    Parse(String),
    UnknownLink(String),
    NoChain { base: String, tip: String },
    UnsupportedJoint { joint: String, kind: String },
    BadAxis(String),
    BadLimits { joint: String, reason: String },
    NotFinite(String),
    NoJoints,
}

impl fmt::Display for ModelError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ModelError::Io(e) => write!(f, "cannot read URDF: {e}"),
            ModelError::Parse(e) => write!(f, "URDF does not parse: {e}"),
            ModelError::UnknownLink(l) => write!(f, "link '{l}' is not in the URDF"),
            ModelError::NoChain { base, tip } => {
                write!(f, "no kinematic chain from base link '{base}' to tip link '{tip}'")
            }
            ModelError::UnsupportedJoint { joint, kind } => {
                write!(
                    f,
                    "joint '{joint}' has type '{kind}'; only revolute, continuous, prismatic and fixed are supported"
                )
            }
            ModelError::BadAxis(j) => write!(f, "joint '{j}' has a zero or non-finite axis"),
            ModelError::BadLimits { joint, reason } => write!(f, "joint '{joint}': {reason}"),
            ModelError::NotFinite(what) => write!(f, "non-finite number in {what}"),
            ModelError::NoJoints => write!(f, "the chain has no movable joint"),
        }
    }
}

impl std::error::Error for ModelError {}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JointKind {
    Revolute,
    /// Revolute without position limits.
    Continuous,
    Prismatic,
}

impl JointKind {
    pub fn is_rotational(self) -> bool {
        !matches!(self, JointKind::Prismatic)
    }
}

/// Mass, centre of mass and rotational inertia about the COM, all in the body (joint) frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Inertial {
    pub mass: f64,
    pub com: Vector3<f64>,
    pub inertia: Matrix3<f64>,
}

impl Inertial {
    pub const ZERO: Inertial = Inertial {
        mass: 0.0,
        com: Vector3::new(0.0, 0.0, 0.0),
        inertia: Matrix3::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
    };

    /// This inertial seen from a frame in which the inertial's own frame sits at `pose`.
    pub fn transformed(&self, pose: &Frame) -> Inertial {
        Inertial {
            mass: self.mass,
            com: pose.rot * self.com + pose.pos,
            inertia: pose.rot * self.inertia * pose.rot.transpose(),
        }
    }

    /// Sum of two rigid bodies expressed in the same frame (parallel-axis theorem).
    pub fn combined(&self, other: &Inertial) -> Inertial {
        let m = self.mass + other.mass;
        if m <= 0.0 {
            return Inertial::ZERO;
        }
        let com = (self.com * self.mass + other.com * other.mass) / m;
        let shift = |mass: f64, d: Vector3<f64>| mass * (Matrix3::identity() * d.dot(&d) - d * d.transpose());
        let inertia =
            self.inertia + shift(self.mass, self.com - com) + other.inertia + shift(other.mass, other.com - com);
        Inertial { mass: m, com, inertia }
    }
}

/// One movable joint of the chain.
#[derive(Debug, Clone, PartialEq)]
pub struct JointModel {
    pub name: String,
    /// Name of the link the joint moves (its child).
    pub child_link: String,
    pub kind: JointKind,
    /// Fixed transform from the previous joint frame (or the base) to this joint frame at q = 0;
    /// fixed joints in between are folded in.
    pub origin: Frame,
    /// Unit axis in the joint frame.
    pub axis: Vector3<f64>,
    pub lower: f64,
    pub upper: f64,
    pub max_velocity: f64,
    pub max_effort: f64,
    /// Viscous damping and Coulomb friction from the URDF `<dynamics>` tag (0 when absent).
    pub damping: f64,
    pub friction: f64,
    /// Inertial of the moving body (the child link and every link fixed to it), in this joint frame.
    pub inertial: Inertial,
}

/// A serial chain, immutable once built.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotModel {
    pub name: String,
    pub base_link: String,
    pub tip_link: String,
    pub joints: Vec<JointModel>,
    /// Fixed transform from the last joint frame to the tip link frame.
    pub tip_offset: Frame,
    /// Inertial of the base link (does not move; kept for completeness).
    pub base_inertial: Inertial,
    /// The URDF text the model was built from (published on /robot_description by the nodes).
    pub urdf: String,
}

fn frame_from_pose(p: &urdf_rs::Pose, what: &str) -> Result<Frame, ModelError> {
    let [x, y, z] = p.xyz.0;
    let [r, pi, ya] = p.rpy.0;
    if ![x, y, z, r, pi, ya].iter().all(|v| v.is_finite()) {
        return Err(ModelError::NotFinite(what.to_string()));
    }
    // URDF rpy: fixed-axis roll about x, then pitch about y, then yaw about z: R = Rz Ry Rx.
    let rot = Rotation3::from_euler_angles(r, pi, ya).into_inner();
    Ok(Frame { rot, pos: Vector3::new(x, y, z) })
}

fn inertial_of(link: &urdf_rs::Link) -> Result<Inertial, ModelError> {
    let i = &link.inertial;
    let m = i.mass.value;
    let t = &i.inertia;
    let vals = [m, t.ixx, t.ixy, t.ixz, t.iyy, t.iyz, t.izz];
    if !vals.iter().all(|v| v.is_finite()) {
        return Err(ModelError::NotFinite(format!("inertial of link '{}'", link.name)));
    }
    if m < 0.0 {
        return Err(ModelError::NotFinite(format!("negative mass of link '{}'", link.name)));
    }
    let local = Inertial {
        mass: m,
        com: Vector3::zeros(),
        inertia: Matrix3::new(t.ixx, t.ixy, t.ixz, t.ixy, t.iyy, t.iyz, t.ixz, t.iyz, t.izz),
    };
    Ok(local.transformed(&frame_from_pose(&i.origin, &format!("inertial origin of link '{}'", link.name))?))
}

impl RobotModel {
    pub fn from_urdf_file(path: &std::path::Path, base: &str, tip: &str) -> Result<Self, ModelError> {
        let text = std::fs::read_to_string(path).map_err(|e| ModelError::Io(format!("{}: {e}", path.display())))?;
        Self::from_urdf_str(&text, base, tip)
    }

    /// Builds the chain from `base` to `tip`. Every link fixed to a moving body contributes its
    /// inertial to that body; fixed joints are folded into the next joint's origin or the tip.
    pub fn from_urdf_str(text: &str, base: &str, tip: &str) -> Result<Self, ModelError> {
        let robot = urdf_rs::read_from_string(text).map_err(|e| ModelError::Parse(e.to_string()))?;
        let link = |name: &str| robot.links.iter().find(|l| l.name == name);
        if link(base).is_none() {
            return Err(ModelError::UnknownLink(base.to_string()));
        }
        if link(tip).is_none() {
            return Err(ModelError::UnknownLink(tip.to_string()));
        }
        // Walk from the tip up to the base through parent links.
        let mut chain = Vec::new();
        let mut cur = tip.to_string();
        while cur != base {
            let j = robot
                .joints
                .iter()
                .find(|j| j.child.link == cur)
                .ok_or_else(|| ModelError::NoChain { base: base.to_string(), tip: tip.to_string() })?;
            if chain.len() > robot.joints.len() {
                return Err(ModelError::NoChain { base: base.to_string(), tip: tip.to_string() });
            }
            chain.push(j);
            cur = j.parent.link.clone();
        }
        chain.reverse();

        let mut joints: Vec<JointModel> = Vec::new();
        let mut pending = Frame::identity(); // fixed transform accumulated since the last joint frame
        let base_link = link(base).unwrap();
        let mut base_inertial = inertial_of(base_link)?;
        for j in &chain {
            let origin = frame_from_pose(&j.origin, &format!("origin of joint '{}'", j.name))?;
            let child = link(&j.child.link).ok_or_else(|| ModelError::UnknownLink(j.child.link.clone()))?;
            let kind = match j.joint_type {
                urdf_rs::JointType::Revolute => Some(JointKind::Revolute),
                urdf_rs::JointType::Continuous => Some(JointKind::Continuous),
                urdf_rs::JointType::Prismatic => Some(JointKind::Prismatic),
                urdf_rs::JointType::Fixed => None,
                ref other => {
                    return Err(ModelError::UnsupportedJoint {
                        joint: j.name.clone(),
                        kind: format!("{other:?}").to_lowercase(),
                    })
                }
            };
            match kind {
                None => {
                    pending = pending.compose(&origin);
                    // A link fixed to the current body moves with it.
                    let inert = inertial_of(child)?.transformed(&pending);
                    match joints.last_mut() {
                        Some(last) => last.inertial = last.inertial.combined(&inert),
                        None => base_inertial = base_inertial.combined(&inert),
                    }
                }
                Some(kind) => {
                    let a = Vector3::from(j.axis.xyz.0);
                    let norm = a.norm();
                    if !(norm.is_finite() && norm > 1e-12) {
                        return Err(ModelError::BadAxis(j.name.clone()));
                    }
                    let l = &j.limit;
                    let (lower, upper) = if kind == JointKind::Continuous {
                        (f64::NEG_INFINITY, f64::INFINITY)
                    } else {
                        (l.lower, l.upper)
                    };
                    if lower.is_nan() || upper.is_nan() || lower > upper {
                        return Err(ModelError::BadLimits {
                            joint: j.name.clone(),
                            reason: format!("lower {lower} > upper {upper}"),
                        });
                    }
                    // URDF 1.0: velocity/effort 0 would forbid motion; treat non-positive as "no limit given".
                    let max_velocity = if l.velocity > 0.0 { l.velocity } else { f64::INFINITY };
                    let max_effort = if l.effort > 0.0 { l.effort } else { f64::INFINITY };
                    let (damping, friction) =
                        j.dynamics.as_ref().map(|d| (d.damping, d.friction)).unwrap_or((0.0, 0.0));
                    joints.push(JointModel {
                        name: j.name.clone(),
                        child_link: j.child.link.clone(),
                        kind,
                        origin: pending.compose(&origin),
                        axis: a / norm,
                        lower,
                        upper,
                        max_velocity,
                        max_effort,
                        damping,
                        friction,
                        inertial: inertial_of(child)?,
                    });
                    pending = Frame::identity();
                }
            }
        }
        if joints.is_empty() {
            return Err(ModelError::NoJoints);
        }
        Ok(RobotModel {
            name: robot.name.clone(),
            base_link: base.to_string(),
            tip_link: tip.to_string(),
            joints,
            tip_offset: pending,
            base_inertial,
            urdf: text.to_string(),
        })
    }

    /// Number of movable joints.
    pub fn nq(&self) -> usize {
        self.joints.len()
    }

    pub fn joint_names(&self) -> impl Iterator<Item = &str> {
        self.joints.iter().map(|j| j.name.as_str())
    }

    pub fn joint_index(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }

    /// True when every q is finite and inside [lower, upper] (with `margin` of slack).
    pub fn within_limits(&self, q: &[f64], margin: f64) -> bool {
        q.len() == self.nq()
            && self.joints.iter().zip(q).all(|(j, &v)| v.is_finite() && v >= j.lower - margin && v <= j.upper + margin)
    }
}
