//! The robot descriptions shipped in `robots/`, embedded so a binary runs without the tree.

use crate::model::{ModelError, RobotModel};

/// (name, URDF text, base link, tip link) of each shipped robot.
pub const ROBOTS: [(&str, &str, &str, &str); 3] = [
    ("planar3r", include_str!("../../../robots/planar3r.urdf"), "base_link", "tool"),
    ("vp6242", include_str!("../../../robots/vp6242.urdf"), "base_link", "tool0"),
    ("panda", include_str!("../../../robots/panda.urdf"), "panda_link0", "panda_link8"),
];

/// The embedded model of a shipped robot by name.
pub fn embedded(name: &str) -> Result<RobotModel, ModelError> {
    let (_, urdf, base, tip) = ROBOTS
        .iter()
        .find(|r| r.0 == name)
        .ok_or_else(|| ModelError::Io(format!("no embedded robot named '{name}'")))?;
    RobotModel::from_urdf_str(urdf, base, tip)
}
