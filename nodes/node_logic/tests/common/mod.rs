//! Shared by the logic tests: the planar 3R controller as the suite configures it.
#![allow(dead_code)]

use manipulator_core::redundancy::{RedundancyResolver, ResolverConfig};
use manipulator_core::robots::embedded;
use manipulator_core::task::{TaskKind, TaskSpace};
use manipulator_core::RobotModel;
use node_logic::kinematic_controller::KinematicController;

/// The controller's acceleration bound in these tests (rad/s²).
pub const A_MAX: f64 = 50.0;

/// The planar 3R controller of config/planar3r.yaml: (x, y) task, pose gain 20/s, 1 kHz.
pub fn controller() -> (RobotModel, KinematicController) {
    controller_with(chain::controller_params())
}

/// As [`controller`], with these parameters.
pub fn controller_with(p: node_logic::kinematic_controller::ControllerParams) -> (RobotModel, KinematicController) {
    let model = embedded("planar3r").unwrap();
    let mut c = ResolverConfig::new(TaskSpace::of_kind(TaskKind::PlanarPosition));
    c.pose_gain = 20.0;
    c.max_acceleration = vec![A_MAX; 3];
    let resolver = RedundancyResolver::new(&model, c).unwrap();
    let k = KinematicController::new(&model, p, resolver);
    (model, k)
}
pub mod chain;
pub mod table;
