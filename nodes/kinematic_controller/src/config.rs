//! The controller's parameters, read and checked into the resolver's and the logic's types.

use manipulator_core::redundancy::{CriterionGains, Regularisation, ResolverConfig, SecondaryTask};
use manipulator_core::RobotModel;
use node_logic::kinematic_controller::ControllerParams;
use suite_ros::{robot, ParamError, Params};

/// Where the joint reference goes (`output`): our servo, or a ros2_controllers controller.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OutputKind {
    JointReference,
    ForwardPosition,
    ForwardVelocity,
    JointTrajectory,
}

pub struct Config {
    pub resolver: ResolverConfig,
    /// The posture target of the joint-position null-space task (empty: none).
    pub joint_target: Vec<f64>,
    pub controller: ControllerParams,
    pub reference_sync_wait: f64,
    pub output: OutputKind,
    pub output_topic: String,
}

pub fn read(p: &mut Params, model: &RobotModel) -> Result<Config, ParamError> {
    let n = model.nq();
    let (_, task) = robot::load_task(p)?;
    let mut c = ResolverConfig::new(task);
    let nonneg = |v: f64| v >= 0.0;
    c.pose_gain = p.f64_where("pose_gain", 20.0, ">= 0 (1/s)", nonneg)?;
    c.regularisation = Regularisation {
        delta0: p.f64_where("regularisation.delta0", 0.0, ">= 0", nonneg)?,
        w0: p.f64_where("regularisation.w0", 0.0, ">= 0", nonneg)?,
    };
    c.criterion = CriterionGains {
        manipulability: p.f64_where("criterion.manipulability", 0.0, ">= 0", nonneg)?,
        joint_limits: p.f64_where("criterion.joint_limits", 0.0, ">= 0", nonneg)?,
    };
    c.limit_velocity = p.bool("limit_velocity", true)?;
    let acc = p.per_joint("max_joint_acceleration", 50.0, n, ">= 0 (rad/s²; 0: unbounded)", |v| v >= 0.0)?;
    c.max_acceleration = if acc.iter().all(|&a| a > 0.0) {
        acc
    } else if acc.iter().all(|&a| a == 0.0) {
        Vec::new()
    } else {
        return Err(ParamError("parameter 'max_joint_acceleration' must be > 0 for every joint, or 0 for all".into()));
    };
    let joint_target = p.f64_array("null_space.joint_target", &[])?;
    let gain = p.f64_where("null_space.joint_gain", 0.0, ">= 0 (1/s)", nonneg)?;
    if !joint_target.is_empty() {
        if joint_target.len() != n {
            return Err(ParamError(format!(
                "parameter 'null_space.joint_target' needs {n} values, got {}",
                joint_target.len()
            )));
        }
        c.secondary.push(SecondaryTask::JointPosition { gain: vec![gain; n] });
    }
    let rate = p.f64_where("rate_hz", 1000.0, "in (0, 10000]", |v| v > 0.0 && v <= 10000.0)?;
    let controller = ControllerParams {
        rate_hz: rate,
        reference_timeout: p.f64_where("reference_timeout", 0.05, "> 0 (s)", |v| v > 0.0)?,
        jog_timeout: p.f64_where("jog_timeout", 0.1, "> 0 (s)", |v| v > 0.0)?,
        state_timeout: p.f64_where("state_timeout", 0.5, "> 0 (s)", |v| v > 0.0)?,
        max_tracking_error: p.f64_where("max_tracking_error", 0.2, "> 0 (rad or m)", |v| v > 0.0)?,
        status_rate_hz: 10.0,
    };
    let reference_sync_wait =
        p.f64_where("reference_sync_wait", 0.0008, "in [0, 0.9/rate_hz] (s)", |v| v >= 0.0 && v <= 0.9 / rate)?;
    let outputs = ["joint_reference", "forward_position", "forward_velocity", "joint_trajectory"];
    let (output, default_topic) = match p.choice("output", "joint_reference", &outputs)?.as_str() {
        "forward_position" => (OutputKind::ForwardPosition, "/forward_position_controller/commands"),
        "forward_velocity" => (OutputKind::ForwardVelocity, "/forward_velocity_controller/commands"),
        "joint_trajectory" => (OutputKind::JointTrajectory, "/joint_trajectory_controller/joint_trajectory"),
        _ => (OutputKind::JointReference, "joint_command"),
    };
    let output_topic = p.string("output_topic", default_topic)?;
    Ok(Config { resolver: c, joint_target, controller, reference_sync_wait, output, output_topic })
}
