//! What the actuators can keep: each joint's usable speed and acceleration from its URDF limit
//! and its DC motor and gearbox (seed 000 §5.3), derived once from the same parameters by the
//! servo, the controller and the generator, so the reference never asks for more than the
//! drive can deliver with voltage left for feedback.
//!
//! Speed: at most [`SPEED_HEADROOM`] of the motor's no-load joint speed K·v_max/Ke (at that
//! speed the back-EMF takes the whole supply) and [`TRACKING_MARGIN`] of the URDF's. Acceleration: [`TORQUE_HEADROOM`] of the joint
//! torque the motor still delivers at the usable speed, τ = (Kt/K)·min(i_max, (v_max −
//! Ke·v/K)/Ra) minus the viscous torque there, over the largest diagonal of the joint-space
//! inertia M(q) (sampled over the joint ranges) plus the rotor's reflected inertia Im/K². The
//! rest of the torque stays for feedback, coupling, Coriolis and gravity torques.

use crate::dynamics::{crba, DynamicsData};
use crate::motor::MotorParams;
use crate::RobotModel;

/// Share of a motor's no-load joint speed a joint may be commanded to: at 80 %, a fifth of
/// v_max stays for the current that feedback and acceleration need.
pub const SPEED_HEADROOM: f64 = 0.8;

/// Share of the torque left at the usable speed that a planned acceleration may take.
pub const TORQUE_HEADROOM: f64 = 0.5;

/// Share of the URDF speed limit the reference may use on a driven joint: the servo overshoots a
/// q̇* held at its bound by up to 2.2 % (measured on the planar 3R's DC-motor plant at ωn = 40),
/// so the measured speed stays under the URDF's.
pub const TRACKING_MARGIN: f64 = 0.97;

/// Configurations sampled for the largest inertia diagonal.
const INERTIA_SAMPLES: usize = 256;

/// One joint's limits and where they come from.
#[derive(Debug, Clone, PartialEq)]
pub struct ActuatorLimit {
    pub joint: String,
    /// The URDF velocity limit (rad/s or m/s; infinite when it gives none).
    pub urdf_velocity: f64,
    /// The motor's no-load joint speed K·v_max/Ke.
    pub no_load_speed: f64,
    /// The usable speed: min(TRACKING_MARGIN · URDF, SPEED_HEADROOM · no-load speed).
    pub velocity: f64,
    /// Joint torque (N·m or N) the motor delivers at the usable speed.
    pub torque_at_speed: f64,
    /// Largest M_jj over the sampled configurations plus Im/K² (kg·m² or kg).
    pub inertia: f64,
    /// The usable acceleration (rad/s² or m/s²).
    pub acceleration: f64,
}

/// The limits of every joint driven by `motors` (one per joint, in joint order).
pub fn actuator_limits(model: &RobotModel, motors: &[MotorParams]) -> Vec<ActuatorLimit> {
    let inertia = largest_inertia_diagonal(model);
    model
        .joints
        .iter()
        .zip(motors)
        .zip(&inertia)
        .map(|((j, m), &mjj)| {
            let no_load = m.no_load_joint_speed();
            let velocity = (TRACKING_MARGIN * j.max_velocity).min(SPEED_HEADROOM * no_load);
            let current = ((m.v_max - m.ke * velocity / m.gear) / m.ra).min(m.i_max).max(0.0);
            let viscous = (m.kal + m.kam / (m.gear * m.gear)) * velocity;
            let torque = (m.kt / m.gear * current - viscous).max(0.0);
            let inertia = mjj + m.im / (m.gear * m.gear);
            ActuatorLimit {
                joint: j.name.clone(),
                urdf_velocity: j.max_velocity,
                no_load_speed: no_load,
                velocity,
                torque_at_speed: torque,
                inertia,
                acceleration: TORQUE_HEADROOM * torque / inertia,
            }
        })
        .collect()
}

/// The model with each joint's velocity limit tightened to its usable speed.
pub fn tightened(model: &RobotModel, limits: &[ActuatorLimit]) -> RobotModel {
    let mut m = model.clone();
    for (j, l) in m.joints.iter_mut().zip(limits) {
        j.max_velocity = j.max_velocity.min(l.velocity);
    }
    m
}

/// max over sampled q of M_jj(q), per joint: a fixed low-discrepancy set over each joint's range
/// (±π for joints without limits), the same on every run.
fn largest_inertia_diagonal(model: &RobotModel) -> Vec<f64> {
    let n = model.nq();
    let mut data = DynamicsData::new(model);
    let mut best = vec![0.0f64; n];
    let mut q = vec![0.0; n];
    for k in 0..INERTIA_SAMPLES {
        for (i, j) in model.joints.iter().enumerate() {
            let (lo, hi) = (j.lower.max(-std::f64::consts::PI), j.upper.min(std::f64::consts::PI));
            // Additive recurrence with the golden ratio's conjugate, one offset per joint.
            let u = ((k as f64 + 0.5) * 0.618_033_988_749_895 + (i as f64) * 0.414_213_562_373_095).fract();
            q[i] = lo + u * (hi - lo);
        }
        crba(model, &mut data, &q);
        for (i, b) in best.iter_mut().enumerate() {
            *b = b.max(data.mass_matrix[(i, i)]);
        }
    }
    best
}
