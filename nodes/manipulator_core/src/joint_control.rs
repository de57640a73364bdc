//! The seed's joint control laws (§5.3), each producing armature voltages for the DC-motor
//! drives: independent PD (and PID) on voltage, and the family derived from computed torque
//! τ = M*(q)[q̈* + KD ė + KP e] + τR*(q, q̇) with M* = I, diag M, full M (± gravity) or the full
//! nominal model. Torque laws reach the motor through Va = Ra·(K·τ/Kt) + Ke·θ̇m (the drive's
//! inverse with La neglected, as the seed allows for the design, not for the plant).
//!
//! Two laws of §5.4 act in task space, where the joint torque is computed: `stiffness`, the
//! seed's stiffness (compliance) control τ = Jᵀ·K*·ΔX + g(q) with a damping D* on the task
//! velocity error (the seed's law has none; the arm would ring on its springs), ΔX = X(q*) − X(q)
//! the pose error (the seed's J·Δq to first order), and with a force gain K_fd ≠ I the seed's
//! low-speed impedance law; and `impedance`, the seed's full active impedance law with M*, D*,
//! K* and the wrist sensor's wrench, or without M* its simplified law (M* = M_X, K_fd). The
//! reference pose is where q* puts the tool, so both take the same joint reference stream as
//! every other law.

use serde::{Deserialize, Serialize};

use crate::dynamics::{bias_torque, crba, gravity_torque, DynamicsData, Friction};
use crate::error::ConfigError;
use crate::force::{impedance_torque, ForceData, ForceInput, ImpedanceGains, ImpedanceLaw};
use crate::kinematics::{fk_and_jacobian, forward_kinematics, KinematicsData};
use crate::model::RobotModel;
use crate::motor::MotorParams;
use crate::spatial::{pose_error, Wrench};
use crate::task::TaskSpace;
use nalgebra::DVector;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ControlLaw {
    /// Va = [KP e + KD ė]/K, gains from [`crate::motor::design_pd_voltage`].
    PdVoltage,
    /// The same plus KI ∫e.
    PidVoltage,
    /// Computed torque with M* = I, τR* = 0.
    Independent,
    /// M* = diag M(q), τR* = 0.
    EffectiveInertia,
    /// M* = M(q), τR* = 0, optionally + g(q).
    InertiaDecoupling,
    /// M* = M(q), τR* = C q̇ + g + friction, the full nominal model.
    ComputedTorque,
    /// τ = Jᵀ·(K*·ΔX + D*·ΔẊ) + g(q) (seed 000 §5.4, stiffness control).
    Stiffness,
    /// The full impedance law on the Cartesian dynamic model and the measured wrench: the tool
    /// behaves as M*·(Ẍ − Ẍ*) + D*·(Ẋ − Ẋ*) + K*·(X − X*) = F (seed 000 §5.4).
    Impedance,
}

/// The task-space gains of the stiffness and impedance laws.
#[derive(Debug, Clone, PartialEq)]
pub struct CartesianGains {
    pub task: TaskSpace,
    /// M*, D*, K* and K_fd on the task rows.
    pub gains: ImpedanceGains,
    /// Which of the seed's laws the impedance law is: `Full` (M* given) or `Simplified`
    /// (M* = M_X, with K_fd); the stiffness law is always the low-speed one.
    pub impedance: ImpedanceLaw,
}

/// Buffers of the task-space laws.
struct CartesianState {
    task: TaskSpace,
    gains: ImpedanceGains,
    impedance: ImpedanceLaw,
    fd: ForceData,
    kin: KinematicsData,
    error: Vec<f64>,
    error_rate: Vec<f64>,
    zero: Vec<f64>,
    wrench: Vec<f64>,
    failed: bool,
}

#[derive(Debug, Clone, PartialEq)]
pub struct JointControlConfig {
    pub law: ControlLaw,
    /// Voltage-law gains per joint (KP, KD in V·K per rad and rad/s, KI per rad·s).
    pub kp: Vec<f64>,
    pub kd: Vec<f64>,
    pub ki: Vec<f64>,
    /// Torque-law error dynamics: KP = ωn², KD = 2ξωn.
    pub wn: f64,
    pub xi: f64,
    /// Inertia decoupling with gravity compensation.
    pub gravity_compensation: bool,
    /// Evaluate the model along the reference (q*, q̇*) instead of the measured state.
    pub model_at_reference: bool,
    /// Recompute the model every N control cycles (the seed's dual-rate scheme); 1 = always.
    pub model_update_every: usize,
    /// The stiffness and impedance laws' gains (required by those laws).
    pub cartesian: Option<CartesianGains>,
}

/// The nominal model the controller believes in: it may differ from the plant.
#[derive(Debug, Clone)]
pub struct NominalModel {
    pub model: RobotModel,
    pub motors: Vec<MotorParams>,
    pub friction: Friction,
}

impl NominalModel {
    /// A copy of `model` with every link mass and inertia scaled by `mass_scale`.
    pub fn scaled(model: &RobotModel, motors: &[MotorParams], friction: Friction, mass_scale: f64) -> NominalModel {
        let mut m = model.clone();
        for j in &mut m.joints {
            j.inertial.mass *= mass_scale;
            j.inertial.inertia *= mass_scale;
        }
        NominalModel { model: m, motors: motors.to_vec(), friction }
    }
}

pub struct JointController {
    pub config: JointControlConfig,
    pub nominal: NominalModel,
    data: DynamicsData,
    m_star: nalgebra::DMatrix<f64>,
    tau_r: DVector<f64>,
    integral: Vec<f64>,
    cmd: Vec<f64>,
    tau: Vec<f64>,
    cycle: usize,
    cart: Option<CartesianState>,
}

impl JointController {
    pub fn new(config: JointControlConfig, nominal: NominalModel) -> Result<Self, ConfigError> {
        let n = nominal.model.nq();
        let voltage = matches!(config.law, ControlLaw::PdVoltage | ControlLaw::PidVoltage);
        if voltage && (config.kp.len() != n || config.kd.len() != n || config.ki.len() != n) {
            let got = config.kp.len().min(config.kd.len()).min(config.ki.len());
            return Err(ConfigError::WrongLength { what: "kp, kd and ki of a voltage law".into(), expected: n, got });
        }
        if config.kp.iter().chain(&config.kd).chain(&config.ki).any(|g| !(g.is_finite() && *g >= 0.0)) {
            return Err(ConfigError::range(
                "the voltage-law gains",
                "finite and >= 0",
                (&config.kp, &config.kd, &config.ki),
            ));
        }
        let torque_gains_ok = config.wn > 0.0 && config.xi > 0.0 && config.wn.is_finite() && config.xi.is_finite();
        if !voltage && !torque_gains_ok {
            return Err(ConfigError::range("ωn and ξ of a torque law", "> 0", (config.wn, config.xi)));
        }
        if config.model_update_every == 0 {
            return Err(ConfigError::range("model_update_every", ">= 1", 0));
        }
        let cartesian_law = matches!(config.law, ControlLaw::Stiffness | ControlLaw::Impedance);
        let cart = match (&config.cartesian, cartesian_law) {
            (Some(c), true) => {
                let m = c.task.dim();
                if c.gains.dim() != m {
                    let what = "stiffness/impedance gains (task rows)".into();
                    return Err(ConfigError::WrongLength { what, expected: m, got: c.gains.dim() });
                }
                let mut fd = ForceData::new(&nominal.model, &c.task);
                // The drives as the computed-torque law counts them: the rotor inertia seen
                // through the gear (Im/K², K the reduction) and the viscous friction of both sides.
                for (j, mo) in nominal.motors.iter().enumerate() {
                    fd.drive_inertia[j] = mo.im / (mo.gear * mo.gear);
                    fd.drive_viscous[j] = mo.kal + mo.kam / (mo.gear * mo.gear);
                }
                Some(CartesianState {
                    task: c.task,
                    gains: c.gains.clone(),
                    impedance: c.impedance,
                    fd,
                    kin: KinematicsData::new(&nominal.model),
                    error: vec![0.0; m],
                    error_rate: vec![0.0; m],
                    zero: vec![0.0; m],
                    wrench: vec![0.0; m],
                    failed: false,
                })
            }
            (None, true) => {
                return Err(ConfigError::range(
                    "the stiffness and impedance laws",
                    "need their K*, D* (and M*)",
                    "none",
                ))
            }
            _ => None,
        };
        Ok(JointController {
            cart,
            data: DynamicsData::new(&nominal.model),
            m_star: nalgebra::DMatrix::zeros(n, n),
            tau_r: DVector::zeros(n),
            integral: vec![0.0; n],
            cmd: vec![0.0; n],
            tau: vec![0.0; n],
            cycle: 0,
            config,
            nominal,
        })
    }

    /// The joint torques of the last torque-law cycle (zero for voltage laws).
    pub fn torque(&self) -> &[f64] {
        &self.tau
    }

    /// The wrist sensor's wrench on the tool `[f; m]`, base frame, for the impedance law.
    pub fn set_wrench(&mut self, w: &Wrench) {
        if let Some(c) = self.cart.as_mut() {
            for (k, &r) in c.task.rows().iter().enumerate() {
                c.wrench[k] = w[r];
            }
        }
    }

    /// τ of the stiffness or impedance law at (q, q̇) for the reference (q*, q̇*) into `self.tau`.
    fn task_space_torque(&mut self, q: &[f64], qd: &[f64], q_ref: &[f64], qd_ref: &[f64]) {
        let model = &self.nominal.model;
        let Some(c) = self.cart.as_mut() else { return };
        forward_kinematics(model, &mut c.kin, q_ref);
        let goal = c.kin.tip;
        fk_and_jacobian(model, &mut c.kin, q);
        let e = pose_error(&goal, &c.kin.tip);
        for (k, &r) in c.task.rows().iter().enumerate() {
            c.error[k] = e[r];
            // ΔẊ = J(q)·(q̇* − q̇): the task velocity error to first order.
            c.error_rate[k] = (0..q.len()).map(|j| c.kin.jacobian[(r, j)] * (qd_ref[j] - qd[j])).sum();
        }
        // The stiffness law is the low-speed law: with K_fd = I (the default) its wrench term
        // vanishes and it is the seed's stiffness control; otherwise the low-speed impedance law.
        let law = if self.config.law == ControlLaw::Impedance { c.impedance } else { ImpedanceLaw::LowSpeed };
        let input = ForceInput {
            q,
            qd,
            error: &c.error,
            error_rate: &c.error_rate,
            reference_acceleration: &c.zero,
            wrench: &c.wrench,
            null_torque: None,
        };
        match impedance_torque(model, &mut self.data, &mut c.fd, &c.task, &c.gains, law, &input) {
            Ok(()) => {
                self.tau.copy_from_slice(c.fd.tau.as_slice());
                c.failed = false;
            }
            Err(e) => {
                // A singular J·M⁻¹·Jᵀ: hold against gravity only until the arm leaves it.
                if !c.failed {
                    log::warn!("{:?} law: {e}: gravity compensation only", self.config.law);
                    c.failed = true;
                }
                gravity_torque(model, &mut self.data, q);
                self.tau.copy_from_slice(self.data.tau.as_slice());
            }
        }
    }

    /// Armature voltages for the measured state (q, q̇) and the reference (q*, q̇*, q̈*).
    #[allow(clippy::too_many_arguments)] // the seed's law takes each signal separately
    pub fn compute(
        &mut self,
        q: &[f64],
        qd: &[f64],
        q_ref: &[f64],
        qd_ref: &[f64],
        qdd_ref: &[f64],
        dt: f64,
        va: &mut [f64],
    ) {
        match self.config.law {
            ControlLaw::PdVoltage | ControlLaw::PidVoltage => {
                self.voltage_law(q, qd, q_ref, qd_ref, dt, va);
                return;
            }
            ControlLaw::Stiffness | ControlLaw::Impedance => self.task_space_torque(q, qd, q_ref, qd_ref),
            _ => self.joint_space_torque(q, qd, q_ref, qd_ref, qdd_ref),
        }
        self.drive_voltages(qd, va);
    }

    /// The PD/PID law on the position error, straight to armature voltages (τ is not formed).
    fn voltage_law(&mut self, q: &[f64], qd: &[f64], q_ref: &[f64], qd_ref: &[f64], dt: f64, va: &mut [f64]) {
        let c = &self.config;
        for (j, m) in self.nominal.motors.iter().enumerate().take(q.len()) {
            let e = q_ref[j] - q[j];
            if c.law == ControlLaw::PidVoltage {
                self.integral[j] += e * dt;
            }
            va[j] = (c.kp[j] * e + c.kd[j] * (qd_ref[j] - qd[j]) + c.ki[j] * self.integral[j]) / m.gear;
            self.tau[j] = 0.0;
        }
    }

    /// τ of the joint-space torque laws: the PD command on the error, shaped by the law's
    /// model (none, the effective inertia, M* or M* plus the bias terms) into `self.tau`.
    fn joint_space_torque(&mut self, q: &[f64], qd: &[f64], q_ref: &[f64], qd_ref: &[f64], qdd_ref: &[f64]) {
        let n = q.len();
        let c = &self.config;
        let (kp, kd) = (c.wn * c.wn, 2.0 * c.xi * c.wn);
        for j in 0..n {
            self.cmd[j] = qdd_ref[j] + kd * (qd_ref[j] - qd[j]) + kp * (q_ref[j] - q[j]);
        }
        let needs_model = !matches!(c.law, ControlLaw::Independent);
        if needs_model && self.cycle % c.model_update_every == 0 {
            let (qm, qdm) = if c.model_at_reference { (q_ref, qd_ref) } else { (q, qd) };
            self.update_model(qm, qdm);
        }
        self.cycle += 1;
        for i in 0..n {
            self.tau[i] = match self.config.law {
                ControlLaw::Independent => self.cmd[i],
                ControlLaw::EffectiveInertia => self.m_star[(i, i)] * self.cmd[i],
                _ => (0..n).map(|k| self.m_star[(i, k)] * self.cmd[k]).sum::<f64>() + self.tau_r[i],
            };
        }
    }

    /// M* (the link inertia plus the rotors' Im/K²) and the law's bias τ_r at (qm, q̇m).
    fn update_model(&mut self, qm: &[f64], qdm: &[f64]) {
        let model = &self.nominal.model;
        let motors = &self.nominal.motors;
        crba(model, &mut self.data, qm);
        self.m_star.copy_from(&self.data.mass_matrix);
        for (j, m) in motors.iter().enumerate().take(qm.len()) {
            self.m_star[(j, j)] += m.im / (m.gear * m.gear);
        }
        match self.config.law {
            ControlLaw::ComputedTorque => {
                bias_torque(model, &mut self.data, qm, qdm);
                for (j, m) in motors.iter().enumerate().take(qm.len()) {
                    self.tau_r[j] = self.data.tau[j]
                        + (m.kal + m.kam / (m.gear * m.gear)) * qdm[j]
                        + self.nominal.friction.torque(j, qdm[j]);
                }
            }
            ControlLaw::InertiaDecoupling if self.config.gravity_compensation => {
                gravity_torque(model, &mut self.data, qm);
                self.tau_r.copy_from(&self.data.tau);
            }
            _ => self.tau_r.fill(0.0),
        }
    }

    /// The drive's inverse for `self.tau`: Va = Ra·(K·τ/Kt) + Ke·θ̇m.
    fn drive_voltages(&self, qd: &[f64], va: &mut [f64]) {
        for (j, m) in self.nominal.motors.iter().enumerate() {
            let i_star = m.gear * self.tau[j] / m.kt;
            va[j] = m.ra * i_star + m.ke * qd[j] / m.gear;
        }
    }
}
