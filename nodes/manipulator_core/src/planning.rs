//! From a goal to a trajectory: validation against the model, and the duration from the speed
//! and acceleration limits when the caller does not fix it. A rest-to-rest quintic over Δ in T
//! peaks at 1.875·Δ/T in speed and 10/√3·Δ/T² in acceleration, which gives the first guess;
//! the planned trajectory is then scanned (a re-plan starts moving, so the closed forms do not
//! hold) and stretched until its peaks are within the limits. A goal with a fixed duration
//! whose trajectory needs more is rejected with the reason.

use crate::error::PlanError;
use crate::model::RobotModel;
use crate::spatial::{angular, linear, orientation_error, Frame, Twist};
use crate::task::TaskSpace;
use crate::trajectory::{CartesianTrajectory, JointTrajectory, Profile, Sample};
use nalgebra::Vector6;

/// Peak speed of a rest-to-rest quintic over its mean speed.
pub const QUINTIC_PEAK_RATIO: f64 = 1.875;
/// Peak |acceleration| of a rest-to-rest quintic over Δ/T²: s''(τ) = 60τ − 180τ² + 120τ³ is
/// largest at τ = (3 − √3)/6, where it is 10/√3.
pub const QUINTIC_PEAK_ACCEL_RATIO: f64 = 5.773502691896258;
/// Samples of the peak scan; the true peak of a quintic exceeds the scanned one by O(1/N²).
const SCAN_SAMPLES: usize = 400;
/// Relative slack of a limit check (the scan and the re-plan's start sample).
const LIMIT_SLACK: f64 = 1e-3;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotionLimits {
    /// Fixed duration (s); 0 derives it from the speeds below.
    pub duration: f64,
    pub min_duration: f64,
    pub max_linear_speed: f64,
    pub max_angular_speed: f64,
    pub max_linear_acceleration: f64,
    pub max_angular_acceleration: f64,
    /// Fraction of each joint's URDF velocity limit a derived joint-space motion uses at its
    /// peak; a fixed duration may use the whole limit.
    pub joint_speed_fraction: f64,
    /// |q̈| bound of joint-space motions (URDF has no acceleration limits).
    pub max_joint_acceleration: f64,
    /// The time law of Cartesian motions.
    pub profile: Profile,
}

impl Default for MotionLimits {
    fn default() -> Self {
        MotionLimits {
            duration: 0.0,
            min_duration: 0.5,
            max_linear_speed: 0.25,
            max_angular_speed: 1.0,
            max_linear_acceleration: 1.0,
            max_angular_acceleration: 4.0,
            joint_speed_fraction: 0.5,
            max_joint_acceleration: 5.0,
            profile: Profile::Quintic,
        }
    }
}

/// Largest speeds and accelerations along a Cartesian trajectory (dense scan).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CartesianPeaks {
    pub linear_speed: f64,
    pub angular_speed: f64,
    pub linear_acceleration: f64,
    pub angular_acceleration: f64,
}

pub fn cartesian_peaks(traj: &CartesianTrajectory) -> CartesianPeaks {
    let mut p = CartesianPeaks::default();
    for k in 0..=SCAN_SAMPLES {
        let s = traj.sample(traj.duration() * k as f64 / SCAN_SAMPLES as f64);
        p.linear_speed = p.linear_speed.max(linear(&s.twist).norm());
        p.angular_speed = p.angular_speed.max(angular(&s.twist).norm());
        p.linear_acceleration = p.linear_acceleration.max(linear(&s.accel).norm());
        p.angular_acceleration = p.angular_acceleration.max(angular(&s.accel).norm());
    }
    p
}

/// How far a trajectory is beyond its limits: max over the speed ratios and the square roots of
/// the acceleration ratios, i.e. the factor by which stretching time brings it within (for a
/// rest-to-rest motion exactly; a re-plan needs a few rounds). Also names the worst limit.
fn excess(checks: &[(&str, f64, f64, bool)]) -> (f64, String) {
    let mut worst = (0.0, String::new());
    for &(what, need, limit, is_accel) in checks {
        let r = if is_accel { (need / limit).sqrt() } else { need / limit };
        if r > worst.0 {
            worst = (r, format!("{what} {need:.3} (limit {limit:.3})"));
        }
    }
    worst
}

/// Plans the Cartesian quintic from `start` (moving with `twist`, `accel`) to `goal` at rest,
/// within the Cartesian speed and acceleration limits.
pub fn plan_cartesian(
    limits: &MotionLimits,
    start: &Frame,
    twist: &Twist,
    accel: &Vector6<f64>,
    goal: &Frame,
) -> Result<CartesianTrajectory, PlanError> {
    let build =
        |t: f64| CartesianTrajectory::from_state(t, start, twist, accel, goal, limits.profile).map_err(PlanError::from);
    let check = |traj: &CartesianTrajectory| {
        let p = cartesian_peaks(traj);
        excess(&[
            ("linear speed (m/s)", p.linear_speed, limits.max_linear_speed, false),
            ("angular speed (rad/s)", p.angular_speed, limits.max_angular_speed, false),
            ("linear acceleration (m/s²)", p.linear_acceleration, limits.max_linear_acceleration, true),
            ("angular acceleration (rad/s²)", p.angular_acceleration, limits.max_angular_acceleration, true),
        ])
    };
    let dp = (goal.pos - start.pos).norm();
    let dth = orientation_error(&goal.rot, &start.rot).norm();
    // The duration a rest-to-rest quintic over the same distances needs for each limit, and
    // the limit that needs the longest: the least any motion needs.
    let least = [
        ("linear speed (m/s)", QUINTIC_PEAK_RATIO * dp / limits.max_linear_speed),
        ("angular speed (rad/s)", QUINTIC_PEAK_RATIO * dth / limits.max_angular_speed),
        ("linear acceleration (m/s²)", (QUINTIC_PEAK_ACCEL_RATIO * dp / limits.max_linear_acceleration).sqrt()),
        ("angular acceleration (rad/s²)", (QUINTIC_PEAK_ACCEL_RATIO * dth / limits.max_angular_acceleration).sqrt()),
    ]
    .into_iter()
    .fold(("", 0.0), |a, b| if b.1 > a.1 { b } else { a });
    if limits.duration > 0.0 {
        // A fixed duration far below that is too fast before anything is built (a microsecond
        // goal would overflow the coefficients and read as a non-finite boundary condition).
        if limits.duration * 1e3 < least.1 {
            return Err(PlanError::TooFast { limit: least.0.to_string(), duration: limits.duration, needed: least.1 });
        }
        let traj = build(limits.duration)?;
        let (r, what) = check(&traj);
        if r > 1.0 + LIMIT_SLACK {
            return Err(PlanError::TooFast { limit: what, duration: limits.duration, needed: limits.duration * r });
        }
        return Ok(traj);
    }
    let mut t = limits.min_duration.max(least.1);
    stretch(&mut t, build, check)
}

/// Lengthens `t` until `check` passes (at most 40 rounds).
fn stretch<T>(
    t: &mut f64,
    build: impl Fn(f64) -> Result<T, PlanError>,
    check: impl Fn(&T) -> (f64, String),
) -> Result<T, PlanError> {
    let mut last = String::new();
    for _ in 0..40 {
        let traj = build(*t)?;
        let (r, what) = check(&traj);
        if r <= 1.0 + LIMIT_SLACK {
            return Ok(traj);
        }
        last = what;
        *t *= r.max(1.02);
    }
    Err(PlanError::NoDuration { limit: last })
}

/// Plans the joint quintics from `start` to the joint goal `qf` at rest: `qf` inside the
/// position limits, peaks within the velocity limits and `max_joint_acceleration`.
pub fn plan_joint(
    model: &RobotModel,
    limits: &MotionLimits,
    start: &[Sample],
    qf: &[f64],
) -> Result<JointTrajectory, PlanError> {
    if start.len() != model.nq() || qf.len() != model.nq() {
        return Err(PlanError::WrongLength { expected: model.nq() });
    }
    for (j, &v) in model.joints.iter().zip(qf) {
        if !(v >= j.lower && v <= j.upper) {
            return Err(PlanError::OutsideJointLimits {
                joint: j.name.clone(),
                value: v,
                lower: j.lower,
                upper: j.upper,
            });
        }
    }
    let end: Vec<Sample> = qf.iter().map(|&p| Sample { p, v: 0.0, a: 0.0 }).collect();
    let build = |t: f64| JointTrajectory::new(t, start, &end).map_err(PlanError::from);
    let fixed = limits.duration > 0.0;
    let check = |traj: &JointTrajectory| {
        let mut worst = (0.0, String::new());
        for (j, quintic) in model.joints.iter().zip(&traj.joints) {
            let (pv, pa) = quintic.peaks();
            let vmax = if fixed { j.max_velocity } else { j.max_velocity * limits.joint_speed_fraction };
            let e = excess(&[
                (
                    &format!("joint '{}' speed (rad/s)", j.name),
                    pv,
                    if vmax > 0.0 { vmax } else { f64::INFINITY },
                    false,
                ),
                (&format!("joint '{}' acceleration (rad/s²)", j.name), pa, limits.max_joint_acceleration, true),
            ]);
            if e.0 > worst.0 {
                worst = e;
            }
        }
        worst
    };
    if fixed {
        let traj = build(limits.duration)?;
        let (r, what) = check(&traj);
        if r > 1.0 + LIMIT_SLACK {
            return Err(PlanError::TooFast { limit: what, duration: limits.duration, needed: limits.duration * r });
        }
        return Ok(traj);
    }
    let mut t = limits.min_duration;
    for ((j, s), b) in model.joints.iter().zip(start).zip(qf) {
        let d = (b - s.p).abs();
        let vmax = j.max_velocity * limits.joint_speed_fraction;
        if vmax.is_finite() && vmax > 0.0 {
            t = t.max(QUINTIC_PEAK_RATIO * d / vmax);
        }
        t = t.max((QUINTIC_PEAK_ACCEL_RATIO * d / limits.max_joint_acceleration).sqrt());
    }
    stretch(&mut t, build, check)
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
    } else if task.is_tool_axis() {
        // The goal's axis with the start's rotation about it: the shortest turn of the start's
        // z axis onto the goal's, so no roll about the axis is planned.
        let turn = crate::spatial::turn_between(&start.rot.column(2).into_owned(), &goal.rot.column(2).into_owned());
        g.rot = crate::spatial::rotation_exp(&turn) * start.rot;
    }
    g
}

/// Crude reach bound: the sum of every joint offset and the tip offset.
pub fn reach(model: &RobotModel) -> f64 {
    model.joints.iter().map(|j| j.origin.pos.norm()).sum::<f64>() + model.tip_offset.pos.norm()
}

/// Checks a Cartesian goal: the base origin distance against the reach bound.
pub fn check_cartesian_goal(model: &RobotModel, goal: &Frame) -> Result<(), PlanError> {
    let base_of_first = model.joints[0].origin.pos;
    let d = (goal.pos - base_of_first).norm();
    let r = reach(model) - base_of_first.norm();
    if d > r + 1e-9 {
        return Err(PlanError::OutsideWorkspace { distance: d, reach: r });
    }
    Ok(())
}

/// Whether some configuration inside the joint limits puts the tip at `goal` on the task rows:
/// damped least squares from `q0` (and from the middle of the limits if that stalls), with
/// joints held at a limit they are pushed against. Returns the reached configuration, refined
/// past `tolerance` toward [`REFINED_ERROR`] (a joint-space goal plans to it, so the verdict's
/// tolerance would otherwise be the goal's error), or the smallest task-row error found. Runs
/// at planning time (allocates), not in the control loop.
pub fn reachable_within_limits(
    model: &RobotModel,
    task: &TaskSpace,
    q0: &[f64],
    goal: &Frame,
    tolerance: f64,
) -> Result<Vec<f64>, f64> {
    use crate::kinematics::{fk_and_jacobian, KinematicsData};
    let n = model.nq();
    let rows = task.rows();
    let m = rows.len();
    let mut kin = KinematicsData::new(model);
    let mid: Vec<f64> = model
        .joints
        .iter()
        .map(|j| if j.lower.is_finite() && j.upper.is_finite() { 0.5 * (j.lower + j.upper) } else { 0.0 })
        .collect();
    let mut best = f64::INFINITY;
    for start in [q0, &mid] {
        let mut q = start.to_vec();
        // The best configuration within `tolerance`, and the steps taken since the first.
        let mut found: Option<(f64, Vec<f64>)> = None;
        let mut refining = 0;
        for _ in 0..300 {
            fk_and_jacobian(model, &mut kin, &q);
            let e_full = task.error(goal, &kin.tip);
            let e = nalgebra::DVector::from_iterator(m, rows.iter().map(|&r| e_full[r]));
            let err = e.norm();
            best = best.min(err);
            if err <= tolerance {
                if found.as_ref().is_none_or(|(f, _)| err < *f) {
                    found = Some((err, q.clone()));
                }
                refining += 1;
                if err <= REFINED_ERROR || refining > REFINE_STEPS {
                    break;
                }
            }
            let mut j = nalgebra::DMatrix::zeros(m, n);
            task.select_jacobian(&kin, &mut j);
            // Joints at a limit and pushed outward by the gradient step are frozen.
            let g = j.transpose() * &e;
            for (c, jm) in model.joints.iter().enumerate() {
                if (q[c] >= jm.upper && g[c] > 0.0) || (q[c] <= jm.lower && g[c] < 0.0) {
                    j.column_mut(c).fill(0.0);
                }
            }
            let lambda2 = 1e-4 + 1e-2 * err * err;
            let a = &j * j.transpose() + nalgebra::DMatrix::identity(m, m) * lambda2;
            let Some(chol) = a.cholesky() else { break };
            let dq = j.transpose() * chol.solve(&e);
            // Steps of at most 0.2 rad keep the linearisation honest.
            let s = (0.2 / dq.amax().max(1e-12)).min(1.0);
            for (c, jm) in model.joints.iter().enumerate() {
                q[c] = (q[c] + s * dq[c]).clamp(jm.lower, jm.upper);
            }
        }
        if let Some((_, q)) = found {
            return Ok(q);
        }
    }
    Err(best)
}

/// The task-row error [`reachable_within_limits`] refines a found configuration toward.
pub const REFINED_ERROR: f64 = 1e-12;
/// The most steps it takes for that once within the tolerance (each divides the error by about
/// 1e4 away from singularities).
const REFINE_STEPS: usize = 10;
