//! The DC-motor-and-gearbox joint drive of seed 000 §5.3, coupled to the full multibody
//! dynamics of the arm:
//!
//!   Va = Ra·ia + La·dia/dt + Ke·dθm/dt,   τe = Kt·ia,   θL = K·θm (K = Nm/NL < 1),
//!   τe = Im·θ̈m + Kam·θ̇m + K·τL,          τL = (arm dynamics) + KaL·θ̇L + disturbance.
//!
//! Rigid gearing folds the rotor into joint space: (M + diag(Im/K²)) q̈ + h + (KaL + Kam/K²) q̇
//! = Kt·ia/K. With `k_dur` > 0 the gear output is a spring of stiffness K_dur (motor side), so
//! the rotor has its own state and the resonance ωr = sqrt(K_dur/Ie) of the seed exists.
//!
//! Integration at a fixed step: the armature current by backward Euler (unconditionally stable
//! for the short electrical time constant La/Ra), the mechanics by semi-implicit Euler.

use serde::{Deserialize, Serialize};

use crate::dynamics::{bias_torque, crba, DynamicsData, Friction};
use crate::error::ConfigError;
use crate::linalg::{cholesky_in_place, cholesky_solve_in_place};
use crate::model::RobotModel;
use nalgebra::DMatrix;

/// One joint's motor, gearbox and bearings (SI units; Ke in V·s/rad, Kt in N·m/A).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MotorParams {
    pub ra: f64,
    pub la: f64,
    pub kt: f64,
    pub ke: f64,
    /// Rotor inertia Im (kg·m²) and rotor viscous friction Kam (N·m·s/rad), motor side.
    pub im: f64,
    pub kam: f64,
    /// Gear ratio K = Nm/NL (< 1): θL = K·θm.
    pub gear: f64,
    /// Joint bearing viscous friction KaL (N·m·s/rad), joint side.
    pub kal: f64,
    /// Supply voltage: |Va| is saturated here.
    pub v_max: f64,
    /// Current limit (A); infinite when absent.
    pub i_max: f64,
    /// Gear stiffness K_dur (N·m/rad, motor side); 0 = rigid.
    pub k_dur: f64,
}

impl MotorParams {
    pub fn validate(&self) -> Result<(), ConfigError> {
        let pos = [
            ("ra", self.ra),
            ("la", self.la),
            ("kt", self.kt),
            ("ke", self.ke),
            ("im", self.im),
            ("v_max", self.v_max),
            ("i_max", self.i_max),
        ];
        for (n, v) in pos {
            if v.is_nan() || v <= 0.0 {
                return Err(ConfigError::range(format!("motor parameter {n}"), "> 0", v));
            }
        }
        for (n, v) in [("kam", self.kam), ("kal", self.kal), ("k_dur", self.k_dur)] {
            if !(v >= 0.0 && v.is_finite()) {
                return Err(ConfigError::range(format!("motor parameter {n}"), "finite and >= 0", v));
            }
        }
        if !(self.gear > 0.0 && self.gear <= 1.0) {
            return Err(ConfigError::range("motor parameter gear (K = Nm/NL)", "in (0, 1]", self.gear));
        }
        Ok(())
    }

    /// Joint speed the motor reaches at v_max without load: ω = K·v_max/Ke (rad/s at the joint).
    pub fn no_load_joint_speed(&self) -> f64 {
        self.gear * self.v_max / self.ke
    }

    /// Effective inertia Ie = Im + K²·IL and friction Kae = Kam + K²·KaL (motor side).
    pub fn effective(&self, load_inertia: f64) -> (f64, f64) {
        (self.im + self.gear * self.gear * load_inertia, self.kam + self.gear * self.gear * self.kal)
    }
}

/// The simulated arm with one drive per joint.
#[derive(Debug, Clone)]
pub struct DcMotorArm {
    pub motors: Vec<MotorParams>,
    pub friction: Friction,
    pub dyn_data: DynamicsData,
    pub q: Vec<f64>,
    pub qd: Vec<f64>,
    /// Armature currents.
    pub current: Vec<f64>,
    /// Applied (saturated) armature voltages of the last step.
    pub voltage: Vec<f64>,
    /// Motor-side angle and speed of flexible joints (θm, θ̇m); equal to q/K, q̇/K when rigid.
    pub theta_m: Vec<f64>,
    pub omega_m: Vec<f64>,
    /// Joint torque delivered by each drive in the last step (N·m), reported as effort.
    pub joint_torque: Vec<f64>,
    /// External joint torques (joint side), added every step: disturbances.
    pub disturbance: Vec<f64>,
    /// Joints held fixed (the arm "locked" around a joint under test).
    pub locked: Vec<bool>,
    m: DMatrix<f64>,
    idx: Vec<usize>,
    rhs: Vec<f64>,
    qdd: Vec<f64>,
}

impl DcMotorArm {
    pub fn new(
        model: &RobotModel,
        motors: Vec<MotorParams>,
        friction: Friction,
        q0: &[f64],
    ) -> Result<Self, ConfigError> {
        let n = model.nq();
        if motors.len() != n || friction.viscous.len() != n || friction.coulomb.len() != n || q0.len() != n {
            let got = motors.len().min(friction.viscous.len()).min(friction.coulomb.len()).min(q0.len());
            return Err(ConfigError::WrongLength {
                what: "the DC-motor plant's motors, frictions and initial positions".into(),
                expected: n,
                got,
            });
        }
        for (j, m) in motors.iter().enumerate() {
            m.validate().map_err(|e| ConfigError::Joint { joint: model.joints[j].name.clone(), error: Box::new(e) })?;
        }
        Ok(DcMotorArm {
            theta_m: q0.iter().zip(&motors).map(|(q, m)| q / m.gear).collect(),
            omega_m: vec![0.0; n],
            motors,
            friction,
            dyn_data: DynamicsData::new(model),
            q: q0.to_vec(),
            qd: vec![0.0; n],
            current: vec![0.0; n],
            voltage: vec![0.0; n],
            joint_torque: vec![0.0; n],
            disturbance: vec![0.0; n],
            locked: vec![false; n],
            m: DMatrix::zeros(n, n),
            idx: Vec::with_capacity(n),
            rhs: vec![0.0; n],
            qdd: vec![0.0; n],
        })
    }

    /// Measured joint position as the drive's encoder sees it: the motor angle through the gear
    /// (for a rigid gear, the joint angle itself).
    pub fn encoder_position(&self, j: usize) -> f64 {
        if self.motors[j].k_dur > 0.0 {
            self.theta_m[j] * self.motors[j].gear
        } else {
            self.q[j]
        }
    }

    pub fn encoder_velocity(&self, j: usize) -> f64 {
        if self.motors[j].k_dur > 0.0 {
            self.omega_m[j] * self.motors[j].gear
        } else {
            self.qd[j]
        }
    }

    /// Advances by `dt` with armature voltages `va` (saturated at ±v_max). Allocation-free.
    pub fn step(&mut self, model: &RobotModel, va: &[f64], dt: f64) {
        self.step_currents(model.nq(), va, dt);
        self.arm_acceleration(model);
        for j in 0..model.nq() {
            if self.locked[j] {
                self.qd[j] = 0.0;
                continue;
            }
            self.qd[j] += self.qdd[j] * dt;
            self.q[j] += self.qd[j] * dt;
        }
        self.step_rotors(dt);
    }

    /// Electrical: La di/dt = Va − Ra i − Ke θ̇m, backward Euler in i; then the torque each
    /// drive delivers at its joint.
    fn step_currents(&mut self, n: usize, va: &[f64], dt: f64) {
        for j in 0..n {
            let m = &self.motors[j];
            let v = va[j].clamp(-m.v_max, m.v_max);
            self.voltage[j] = v;
            let wm = if m.k_dur > 0.0 { self.omega_m[j] } else { self.qd[j] / m.gear };
            let i = (self.current[j] + dt / m.la * (v - m.ke * wm)) / (1.0 + dt * m.ra / m.la);
            self.current[j] = i.clamp(-m.i_max, m.i_max);
        }
        for j in 0..n {
            let m = &self.motors[j];
            self.joint_torque[j] = if m.k_dur > 0.0 {
                m.k_dur * (self.theta_m[j] - self.q[j] / m.gear) / m.gear
            } else {
                m.kt * self.current[j] / m.gear - m.kam / (m.gear * m.gear) * self.qd[j]
            };
        }
    }

    /// Arm: M q̈ = τ − h − friction into `self.qdd`, the rigid rotors' inertia reflected into M
    /// and locked joints held (q̈ = 0).
    fn arm_acceleration(&mut self, model: &RobotModel) {
        bias_torque(model, &mut self.dyn_data, &self.q, &self.qd);
        crba(model, &mut self.dyn_data, &self.q);
        self.idx.clear();
        self.idx.extend((0..model.nq()).filter(|&j| !self.locked[j]));
        let nu = self.idx.len();
        for (a, &ja) in self.idx.iter().enumerate() {
            let m = &self.motors[ja];
            let rotor = if m.k_dur > 0.0 { 0.0 } else { m.im / (m.gear * m.gear) };
            for (b, &jb) in self.idx.iter().enumerate() {
                self.m[(a, b)] = self.dyn_data.mass_matrix[(ja, jb)] + if a == b { rotor } else { 0.0 };
            }
            self.rhs[a] = self.joint_torque[ja] + self.disturbance[ja]
                - self.dyn_data.tau[ja]
                - m.kal * self.qd[ja]
                - self.friction.torque(ja, self.qd[ja]);
        }
        if nu > 0 && cholesky_in_place(&mut self.m, nu) {
            cholesky_solve_in_place(&self.m, nu, &mut self.rhs[..nu]);
        }
        self.qdd.iter_mut().for_each(|v| *v = 0.0);
        for (a, &j) in self.idx.iter().enumerate() {
            self.qdd[j] = self.rhs[a];
        }
    }

    /// Rotors of flexible joints: Im θ̈m = Kt i − Kam θ̇m − K_dur (θm − q/K); rigid ones follow
    /// the joint through the gear.
    fn step_rotors(&mut self, dt: f64) {
        for (j, m) in self.motors.iter().enumerate() {
            if m.k_dur > 0.0 {
                let acc = (m.kt * self.current[j]
                    - m.kam * self.omega_m[j]
                    - m.k_dur * (self.theta_m[j] - self.q[j] / m.gear))
                    / m.im;
                self.omega_m[j] += acc * dt;
                self.theta_m[j] += self.omega_m[j] * dt;
            } else {
                self.omega_m[j] = self.qd[j] / m.gear;
                self.theta_m[j] = self.q[j] / m.gear;
            }
        }
    }
}

/// The seed's PD-on-voltage gain design for one joint (§5.3, "Controle independente de junta por
/// realimentação PD"), for a load inertia IL seen at the joint.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GainDesign {
    pub wn: f64,
    pub xi: f64,
    pub ie: f64,
    pub kae: f64,
    /// KP = Ra·Ie·ωn²/Kt and KD = [2ξ·sqrt(Kt·KP·Ra·Ie) − Ra·Kae − Kt·Ke]/Kt.
    pub kp: f64,
    pub kd: f64,
    /// Resonance ωr = sqrt(K_dur/Ie) when the gear is flexible.
    pub wr: Option<f64>,
    /// ωn < ωr/2 (true when rigid).
    pub resonance_ok: bool,
    /// Steady-state error per unit motor-side disturbance torque: e_rp/τ0 = K·Ra/(Kt·KP).
    pub error_per_tau0: f64,
}

pub fn design_pd_voltage(m: &MotorParams, load_inertia: f64, wn: f64, xi: f64) -> Result<GainDesign, ConfigError> {
    if !(wn.is_finite() && wn > 0.0) {
        return Err(ConfigError::range("natural frequency", "> 0", wn));
    }
    if !(xi.is_finite() && xi >= 1.0) {
        return Err(ConfigError::range("damping ratio", ">= 1 (the seed's design)", xi));
    }
    let (ie, kae) = m.effective(load_inertia);
    let kp = m.ra * ie * wn * wn / m.kt;
    let kd = (2.0 * xi * (m.kt * kp * m.ra * ie).sqrt() - m.ra * kae - m.kt * m.ke) / m.kt;
    if kd < 0.0 {
        return Err(ConfigError::BelowMotorDamping { wn, kd });
    }
    let wr = (m.k_dur > 0.0).then(|| (m.k_dur / ie).sqrt());
    Ok(GainDesign {
        wn,
        xi,
        ie,
        kae,
        kp,
        kd,
        wr,
        resonance_ok: wr.is_none_or(|w| wn < w / 2.0),
        error_per_tau0: m.gear * m.ra / (m.kt * kp),
    })
}
