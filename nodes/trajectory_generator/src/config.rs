//! The generator's parameters, read and checked into the logic's types.

use manipulator_core::planning::MotionLimits;
use node_logic::trajectory_generator::GeneratorParams;
use suite_ros::{robot, ParamError, Params};

/// The logic's parameters and the loop rate (Hz).
pub fn read(p: &mut Params) -> Result<(GeneratorParams, f64), ParamError> {
    let (_, task) = robot::load_task(p)?;
    let pos = |v: f64| v > 0.0;
    let limits = MotionLimits {
        duration: p.f64_where("duration", 0.0, ">= 0 (s; 0 derives it from the speed limits)", |v| v >= 0.0)?,
        min_duration: p.f64_where("min_duration", 0.5, "> 0 (s)", pos)?,
        max_linear_speed: p.f64_where("max_linear_speed", 0.25, "> 0 (m/s)", pos)?,
        max_angular_speed: p.f64_where("max_angular_speed", 1.0, "> 0 (rad/s)", pos)?,
        max_linear_acceleration: p.f64_where("max_linear_acceleration", 1.0, "> 0 (m/s²)", pos)?,
        max_angular_acceleration: p.f64_where("max_angular_acceleration", 4.0, "> 0 (rad/s²)", pos)?,
        joint_speed_fraction: p.f64_where("joint_speed_fraction", 0.5, "in (0, 1]", |v| v > 0.0 && v <= 1.0)?,
        max_joint_acceleration: p.f64_where("max_joint_acceleration", 5.0, "> 0 (rad/s²)", pos)?,
    };
    let params = GeneratorParams {
        task,
        limits,
        position_tolerance: p.f64_where("position_tolerance", 0.001, "> 0 (m)", pos)?,
        orientation_tolerance: p.f64_where("orientation_tolerance", 0.01, "> 0 (rad)", pos)?,
        joint_tolerance: p.f64_where("joint_tolerance", 0.001, "> 0 (rad)", pos)?,
        settle_timeout: p.f64_where("settle_timeout", 3.0, "> 0 (s)", pos)?,
        state_timeout: p.f64_where("state_timeout", 0.5, "> 0 (s)", pos)?,
        controller_timeout: p.f64_where(
            "controller_timeout",
            0.5,
            ">= 0 (s; 0: do not watch the controller)",
            |v| v >= 0.0,
        )?,
        check_reachability: p.bool("check_reachability", true)?,
        status_rate_hz: 10.0,
        feedback_period: 0.05,
    };
    let rate = p.f64_where("rate_hz", 1000.0, "in (0, 10000]", |v| v > 0.0 && v <= 10000.0)?;
    Ok((params, rate))
}
