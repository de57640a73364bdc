//! From a goal to a trajectory: validation against the model, and the duration from the
//! speed limits when the caller does not fix it (a rest-to-rest quintic peaks at 15/8 of the
//! mean speed, so T = 1.875·Δ/v_max keeps the peak at v_max).

use crate::kinematics::{orientation_error, Frame};
use crate::model::RobotModel;
use crate::task::TaskSpace;

/// Peak speed of a rest-to-rest quintic over its mean speed.
pub const QUINTIC_PEAK_RATIO: f64 = 1.875;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotionLimits {
    /// Fixed duration (s); 0 derives it from the speeds below.
    pub duration: f64,
    pub min_duration: f64,
    pub max_linear_speed: f64,
    pub max_angular_speed: f64,
    /// Fraction of each joint's URDF velocity limit a joint-space motion may use at its peak.
    pub joint_speed_fraction: f64,
}

impl Default for MotionLimits {
    fn default() -> Self {
        MotionLimits { duration: 0.0, min_duration: 0.5, max_linear_speed: 0.25, max_angular_speed: 1.0, joint_speed_fraction: 0.5 }
    }
}

/// The goal pose with the components the task does not control taken from `start`, so the
/// trajectory never asks for motion the controller will not make.
pub fn effective_goal(task: &TaskSpace, start: &Frame, goal: &Frame) -> Frame {
    let rows = task.rows();
    let mut g = *goal;
    for axis in 0..3 {
        if !rows.contains(&axis) {
            g.pos[axis] = start.pos[axis];
        }
    }
    if !rows.iter().any(|&r| r >= 3) {
        g.rot = start.rot;
    }
    g
}

/// Crude reach bound: the sum of every joint offset and the tip offset.
pub fn reach(model: &RobotModel) -> f64 {
    model.joints.iter().map(|j| j.origin.pos.norm()).sum::<f64>() + model.tip_offset.pos.norm()
}

pub fn cartesian_duration(limits: &MotionLimits, start: &Frame, goal: &Frame) -> Result<f64, String> {
    if limits.duration > 0.0 {
        return Ok(limits.duration);
    }
    let dp = (goal.pos - start.pos).norm();
    let dth = orientation_error(&goal.rot, &start.rot).norm();
    Ok((QUINTIC_PEAK_RATIO * dp / limits.max_linear_speed).max(QUINTIC_PEAK_RATIO * dth / limits.max_angular_speed).max(limits.min_duration))
}

/// Checks a Cartesian goal: the base origin distance against the reach bound.
pub fn check_cartesian_goal(model: &RobotModel, goal: &Frame) -> Result<(), String> {
    let base_of_first = model.joints[0].origin.pos;
    let d = (goal.pos - base_of_first).norm();
    let r = reach(model) - base_of_first.norm();
    if d > r + 1e-9 {
        return Err(format!("goal is outside the workspace: {d:.3} m from the first joint, reach {r:.3} m"));
    }
    Ok(())
}

/// Checks a joint goal against the position limits and derives the duration.
pub fn joint_goal_duration(model: &RobotModel, limits: &MotionLimits, q0: &[f64], qf: &[f64]) -> Result<f64, String> {
    for (j, &v) in model.joints.iter().zip(qf) {
        if !(v >= j.lower && v <= j.upper) {
            return Err(format!("joint '{}' goal {v:.4} is outside its limits [{:.4}, {:.4}]", j.name, j.lower, j.upper));
        }
    }
    let mut t = limits.min_duration;
    for ((j, a), b) in model.joints.iter().zip(q0).zip(qf) {
        let vmax = j.max_velocity * limits.joint_speed_fraction;
        if vmax.is_finite() && vmax > 0.0 {
            t = t.max(QUINTIC_PEAK_RATIO * (b - a).abs() / vmax);
        }
    }
    if limits.duration > 0.0 {
        for ((j, a), b) in model.joints.iter().zip(q0).zip(qf) {
            let peak = QUINTIC_PEAK_RATIO * (b - a).abs() / limits.duration;
            if peak > j.max_velocity {
                return Err(format!("joint '{}' would need {peak:.3} rad/s in {} s; its limit is {:.3}", j.name, limits.duration, j.max_velocity));
            }
        }
        return Ok(limits.duration);
    }
    Ok(t)
}
