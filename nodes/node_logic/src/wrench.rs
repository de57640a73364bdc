//! Wrenches `[f; m]` at the tool point as they arrive, in the base frame or the tool's (the tip
//! link's, as a wrist force/torque sensor reports them), and their rotation between the two at
//! a measured configuration.

use manipulator_core::kinematics::{forward_kinematics, KinematicsData};
use manipulator_core::spatial;
use manipulator_core::RobotModel;
use manipulator_core::Wrench;

/// A wrench `[f; m]` (N, N·m) at the tool point and the frame it is expressed in.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameWrench {
    pub wrench: Wrench,
    /// In the tool (tip link) frame; otherwise the base frame.
    pub in_tool_frame: bool,
}

impl FrameWrench {
    /// Refuses a wrench with a non-finite value, naming `what`.
    pub fn check(&self, what: &str) -> Result<(), String> {
        if self.wrench.iter().all(|v| v.is_finite()) {
            Ok(())
        } else {
            Err(format!("{what} {:?} is not finite: ignored", self.wrench))
        }
    }

    /// In the base frame at joint positions `q`.
    pub fn in_base(&self, model: &RobotModel, kin: &mut KinematicsData, q: &[f64]) -> Wrench {
        if self.in_tool_frame {
            rotate(model, kin, q, &self.wrench, false)
        } else {
            self.wrench
        }
    }
}

/// Rotates a wrench between the base and the tool frame at `q`: `to_tool` applies Rᵀ (base →
/// tool), otherwise R (tool → base), R the tool's orientation.
pub fn rotate(model: &RobotModel, kin: &mut KinematicsData, q: &[f64], w: &Wrench, to_tool: bool) -> Wrench {
    forward_kinematics(model, kin, q);
    let r = if to_tool { kin.tip.rot.transpose() } else { kin.tip.rot };
    spatial::rotate(&r, w)
}
