//! The joint-level plant behind the servo node, as an interface (after ros2_control's
//! hardware interfaces) so a simulation and a real driver are interchangeable, and the one
//! factory that builds the configured plant ([`build_plant`]).

use std::fmt;

use crate::contact::{ContactSim, ContactWorld, RemoteCentreCompliance, SensorModel};
use crate::dynamics::{crba, DynamicsData, Friction};
use crate::error::ConfigError;
use crate::joint_control::{CartesianGains, ControlLaw, JointControlConfig, JointController, NominalModel};
use crate::linalg::{cholesky_in_place, cholesky_solve_in_place};
use crate::motor::{design_pd_voltage, DcMotorArm, GainDesign, MotorParams};
use crate::spatial::Wrench;
use crate::RobotModel;

/// A joint-level actuator set: takes a reference, advances, reports its state.
pub trait JointPlant: Send {
    fn nq(&self) -> usize;
    /// Reference q*, q̇*, q̈* (q̈* may be zeros).
    fn set_reference(&mut self, q: &[f64], qd: &[f64], qdd: &[f64]);
    /// Advances the plant by `dt` seconds.
    fn step(&mut self, dt: f64);
    fn positions(&self) -> &[f64];
    fn velocities(&self) -> &[f64];
    /// Joint torques (N·m) or forces (N), empty when the plant has no model of them.
    fn efforts(&self) -> &[f64];
    /// Armature voltages (V) per joint, for plants with motors.
    fn voltages(&self) -> Option<&[f64]> {
        None
    }
    /// Armature currents (A) per joint, for plants with motors.
    fn currents(&self) -> Option<&[f64]> {
        None
    }
    /// Whether some drive was at its voltage or current limit in the last step (the reference
    /// asks for more than it can deliver).
    fn saturated(&self) -> bool {
        false
    }
    /// Whether the plant is a simulation that advances only when stepped (the servo then steps
    /// it by the wall-clock time that passed, so a late cycle does not leave the simulated arm
    /// behind the time its commands were computed for); a real driver's time passes on its own.
    fn simulated(&self) -> bool {
        true
    }
    /// A wrench `[f; m]` (base frame, at the tool point) pushing on the tool from outside, held
    /// until changed (a person pushing the arm). Plants without arm dynamics ignore it.
    fn set_external_wrench(&mut self, _wrench: &Wrench) {}
    /// The wrist force/torque sensor: the wrench the world (contacts and external pushes) exerts
    /// on the tool, base frame, at the tool point; `None` for a plant without one.
    fn wrench(&self) -> Option<Wrench> {
        None
    }
}

/// Each joint an ideal second-order servo, ë = −2ξωn ė − ωn² e about the reference (the closed
/// loop the seed designs for, e = q* − q), with the URDF velocity and position limits enforced.
/// It reports no effort. A wrench on the tool (contact, a push) adds M(q)⁻¹·Jᵀ·F to q̈: the
/// arm then yields as one under perfect computed torque with these gains would.
#[derive(Debug, Clone)]
pub struct SecondOrderServo {
    model: RobotModel,
    contact: ContactSim,
    /// Whether the tool has had anything to sense (a surface configured, a push received, a
    /// sensor that reads something of its own): only then does the plant report its wrist sensor.
    sensing: bool,
    dd: DynamicsData,
    chol: nalgebra::DMatrix<f64>,
    tau: Vec<f64>,
    q: Vec<f64>,
    qd: Vec<f64>,
    q_ref: Vec<f64>,
    qd_ref: Vec<f64>,
    qdd_ref: Vec<f64>,
    wn: f64,
    zeta: f64,
    vmax: Vec<f64>,
    lower: Vec<f64>,
    upper: Vec<f64>,
}

impl SecondOrderServo {
    pub fn new(model: &RobotModel, q0: &[f64], wn: f64, zeta: f64) -> Result<Self, ConfigError> {
        let n = model.nq();
        if q0.len() != n {
            return Err(ConfigError::WrongLength {
                what: "the initial configuration".into(),
                expected: n,
                got: q0.len(),
            });
        }
        if !model.within_limits(q0, 0.0) {
            return Err(ConfigError::range("the initial configuration", "inside the joint limits", q0));
        }
        if !(wn.is_finite() && wn > 0.0 && zeta.is_finite() && zeta > 0.0) {
            return Err(ConfigError::range("natural frequency and damping", "> 0", (wn, zeta)));
        }
        Ok(SecondOrderServo {
            model: model.clone(),
            contact: ContactSim::new(model, ContactWorld::default(), SensorModel::default()),
            sensing: false,
            dd: DynamicsData::new(model),
            chol: nalgebra::DMatrix::zeros(n, n),
            tau: vec![0.0; n],
            q: q0.to_vec(),
            qd: vec![0.0; n],
            q_ref: q0.to_vec(),
            qd_ref: vec![0.0; n],
            qdd_ref: vec![0.0; n],
            wn,
            zeta,
            vmax: model.joints.iter().map(|j| j.max_velocity).collect(),
            lower: model.joints.iter().map(|j| j.lower).collect(),
            upper: model.joints.iter().map(|j| j.upper).collect(),
        })
    }

    /// The surfaces the tool can touch, and the wrist sensor's imperfections.
    pub fn with_contact(mut self, world: ContactWorld, sensor: SensorModel) -> Self {
        self.sensing = !world.is_empty() || sensor != SensorModel::default();
        self.contact.world = world;
        self.contact.sensor = sensor;
        self
    }

    /// M(q)⁻¹·Jᵀ·F for the wrench at the current state into `self.tau` (false: none).
    fn contact_acceleration(&mut self, dt: f64) -> bool {
        let n = self.q.len();
        if !self.contact.joint_torque(&self.model, &self.q, &self.qd, dt, &mut self.tau) {
            return false;
        }
        crba(&self.model, &mut self.dd, &self.q);
        self.chol.copy_from(&self.dd.mass_matrix);
        if !cholesky_in_place(&mut self.chol, n) {
            return false;
        }
        cholesky_solve_in_place(&self.chol, n, &mut self.tau);
        true
    }
}

impl JointPlant for SecondOrderServo {
    fn nq(&self) -> usize {
        self.q.len()
    }

    fn set_reference(&mut self, q: &[f64], qd: &[f64], qdd: &[f64]) {
        self.q_ref.copy_from_slice(q);
        self.qd_ref.copy_from_slice(qd);
        self.qdd_ref.copy_from_slice(qdd);
    }

    fn step(&mut self, dt: f64) {
        let (k, d) = (self.wn * self.wn, 2.0 * self.zeta * self.wn);
        let pushed = self.contact_acceleration(dt);
        for i in 0..self.q.len() {
            let mut acc = self.qdd_ref[i] + d * (self.qd_ref[i] - self.qd[i]) + k * (self.q_ref[i] - self.q[i]);
            if pushed {
                acc += self.tau[i];
            }
            // Semi-implicit Euler: stable for ωn·dt < 2, here ωn·dt is about 0.01.
            self.qd[i] = (self.qd[i] + acc * dt).clamp(-self.vmax[i], self.vmax[i]);
            self.q[i] += self.qd[i] * dt;
            if self.q[i] > self.upper[i] || self.q[i] < self.lower[i] {
                self.q[i] = self.q[i].clamp(self.lower[i], self.upper[i]);
                self.qd[i] = 0.0;
            }
        }
        if self.sensing {
            self.contact.read(&self.model, &self.q, dt);
        }
    }

    fn set_external_wrench(&mut self, wrench: &Wrench) {
        self.sensing |= wrench.iter().any(|v| *v != 0.0);
        self.contact.external = *wrench;
    }

    fn wrench(&self) -> Option<Wrench> {
        self.sensing.then_some(self.contact.reading)
    }

    fn positions(&self) -> &[f64] {
        &self.q
    }

    fn velocities(&self) -> &[f64] {
        &self.qd
    }

    fn efforts(&self) -> &[f64] {
        &[]
    }
}

/// The seed's joint level as one plant behind [`JointPlant`]: a [`JointController`] computing
/// armature voltages at the servo rate (held between samples), driving the [`DcMotorArm`] at
/// the plant rate.
pub struct DcMotorServo {
    pub arm: DcMotorArm,
    pub controller: JointController,
    model: RobotModel,
    q_ref: Vec<f64>,
    qd_ref: Vec<f64>,
    qdd_ref: Vec<f64>,
    va: Vec<f64>,
    q_meas: Vec<f64>,
    qd_meas: Vec<f64>,
    control_due: bool,
    control_dt: f64,
    contact: ContactSim,
}

impl DcMotorServo {
    /// `control_dt` is the period of the control law (the servo rate).
    pub fn new(model: &RobotModel, arm: DcMotorArm, controller: JointController, control_dt: f64) -> Self {
        let n = model.nq();
        DcMotorServo {
            q_ref: arm.q.clone(),
            qd_ref: vec![0.0; n],
            qdd_ref: vec![0.0; n],
            va: vec![0.0; n],
            q_meas: vec![0.0; n],
            qd_meas: vec![0.0; n],
            model: model.clone(),
            arm,
            controller,
            control_due: true,
            control_dt,
            contact: ContactSim::new(model, ContactWorld::default(), SensorModel::default()),
        }
    }

    /// The wrist sensor's noise and bias.
    pub fn with_sensor(mut self, sensor: SensorModel) -> Self {
        self.contact.sensor = sensor;
        self.contact.read(&self.model, &self.arm.q, 0.0);
        self
    }

    /// The surfaces the tool can touch.
    pub fn with_contact(mut self, contact: ContactWorld) -> Self {
        self.contact.world = contact;
        self
    }

    /// A remote-centre-compliance wrist between the flange and the tool.
    pub fn with_compliance(mut self, compliance: Option<RemoteCentreCompliance>) -> Self {
        self.contact.compliance = compliance;
        self
    }
}

impl JointPlant for DcMotorServo {
    fn nq(&self) -> usize {
        self.q_ref.len()
    }

    fn set_reference(&mut self, q: &[f64], qd: &[f64], qdd: &[f64]) {
        self.q_ref.copy_from_slice(q);
        self.qd_ref.copy_from_slice(qd);
        self.qdd_ref.copy_from_slice(qdd);
        self.control_due = true;
    }

    fn step(&mut self, dt: f64) {
        if self.control_due {
            for j in 0..self.q_ref.len() {
                self.q_meas[j] = self.arm.encoder_position(j);
                self.qd_meas[j] = self.arm.encoder_velocity(j);
            }
            self.controller.set_wrench(&self.contact.reading);
            self.controller.compute(
                &self.q_meas,
                &self.qd_meas,
                &self.q_ref,
                &self.qd_ref,
                &self.qdd_ref,
                self.control_dt,
                &mut self.va,
            );
            self.control_due = false;
        }
        // The world's wrench at the arm's state, applied to the dynamics as Jᵀ·F.
        self.contact.joint_torque(&self.model, &self.arm.q, &self.arm.qd, dt, &mut self.arm.disturbance);
        self.arm.step(&self.model, &self.va, dt);
        self.contact.read(&self.model, &self.arm.q, dt);
    }

    fn set_external_wrench(&mut self, wrench: &Wrench) {
        self.contact.external = *wrench;
    }

    fn wrench(&self) -> Option<Wrench> {
        Some(self.contact.reading)
    }

    fn positions(&self) -> &[f64] {
        &self.arm.q
    }

    fn velocities(&self) -> &[f64] {
        &self.arm.qd
    }

    fn efforts(&self) -> &[f64] {
        &self.arm.joint_torque
    }

    fn voltages(&self) -> Option<&[f64]> {
        Some(&self.arm.voltage)
    }

    fn currents(&self) -> Option<&[f64]> {
        Some(&self.arm.current)
    }

    fn saturated(&self) -> bool {
        let a = &self.arm;
        a.motors.iter().zip(&a.voltage).zip(&a.current).any(|((m, v), i)| {
            v.abs() >= m.v_max * (1.0 - 1e-9) || (m.i_max.is_finite() && i.abs() >= m.i_max * (1.0 - 1e-9))
        })
    }
}

/// Which plant the servo drives, with its data (chosen by the `plant` parameter).
#[derive(Debug, Clone)]
pub enum PlantConfig {
    /// An ideal second-order loop per joint, feeling the contact world through M(q)⁻¹·Jᵀ·F.
    SecondOrder { natural_frequency: f64, damping_ratio: f64, contact: ContactWorld, sensor: SensorModel },
    /// A DC motor and gearbox per joint on the arm's rigid-body dynamics, with the seed's laws.
    DcMotor(Box<DcMotorConfig>),
}

/// The DC-motor plant: motors, the control law and its design targets, friction, and the
/// nominal model the law uses.
#[derive(Debug, Clone)]
pub struct DcMotorConfig {
    pub motors: Vec<MotorParams>,
    pub law: ControlLaw,
    /// Design targets of the PD-on-voltage gains (and the torque laws' error dynamics).
    pub natural_frequency: f64,
    pub damping_ratio: f64,
    pub ki: f64,
    pub gravity_compensation: bool,
    pub model_at_reference: bool,
    pub model_update_every: usize,
    /// Per joint; 0 takes the URDF's `<dynamics damping friction>`.
    pub viscous_friction: Vec<f64>,
    pub coulomb_friction: Vec<f64>,
    /// The nominal model's masses are the URDF's times this (model error for experiments).
    pub nominal_mass_scale: f64,
    /// Whether the nominal model knows the plant's friction.
    pub nominal_friction: bool,
    /// Surfaces the tool can press into (none: free space).
    pub contact: ContactWorld,
    /// The wrist sensor's noise and bias.
    pub sensor: SensorModel,
    /// A remote-centre-compliance wrist between the flange and the tool, if any.
    pub compliance: Option<RemoteCentreCompliance>,
    /// The stiffness and impedance laws' task-space gains.
    pub cartesian: Option<CartesianGains>,
}

#[derive(Debug, Clone, PartialEq)]
pub enum PlantError {
    /// The initial configuration or a plant parameter is unusable.
    Config(ConfigError),
    /// The gain design failed for a joint (for example ξ < 1).
    Design { joint: String, reason: ConfigError },
}

impl fmt::Display for PlantError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            PlantError::Config(e) => e.fmt(f),
            PlantError::Design { joint, reason } => write!(f, "gain design: joint '{joint}': {reason}"),
        }
    }
}

impl std::error::Error for PlantError {}

/// The PD-on-voltage design of every joint for its load inertia M_jj at `q0`.
pub fn gain_designs(
    model: &RobotModel,
    motors: &[MotorParams],
    q0: &[f64],
    wn: f64,
    xi: f64,
) -> Result<Vec<GainDesign>, PlantError> {
    let mut dd = DynamicsData::new(model);
    crba(model, &mut dd, q0);
    motors
        .iter()
        .enumerate()
        .map(|(j, m)| {
            design_pd_voltage(m, dd.mass_matrix[(j, j)], wn, xi)
                .map_err(|reason| PlantError::Design { joint: model.joints[j].name.clone(), reason })
        })
        .collect()
}

/// A built plant: the interface and the gain design (empty when the plant has no motors).
pub struct BuiltPlant {
    pub plant: Box<dyn JointPlant>,
    pub design: Vec<GainDesign>,
}

/// Builds the configured plant at `q0`, its control law run every `control_dt` seconds.
pub fn build_plant(
    model: &RobotModel,
    config: &PlantConfig,
    q0: &[f64],
    control_dt: f64,
) -> Result<BuiltPlant, PlantError> {
    let n = model.nq();
    match config {
        PlantConfig::SecondOrder { natural_frequency, damping_ratio, contact, sensor } => Ok(BuiltPlant {
            plant: Box::new(
                SecondOrderServo::new(model, q0, *natural_frequency, *damping_ratio)
                    .map_err(PlantError::Config)?
                    .with_contact(contact.clone(), *sensor),
            ),
            design: Vec::new(),
        }),
        PlantConfig::DcMotor(c) => {
            if c.motors.len() != n || c.viscous_friction.len() != n || c.coulomb_friction.len() != n {
                let got = c.motors.len().min(c.viscous_friction.len()).min(c.coulomb_friction.len());
                let what = "the DC-motor plant's motor and friction data".into();
                return Err(PlantError::Config(ConfigError::WrongLength { what, expected: n, got }));
            }
            let (wn, xi) = (c.natural_frequency, c.damping_ratio);
            let design = gain_designs(model, &c.motors, q0, wn, xi)?;
            let urdf = Friction::from_urdf(model);
            let pick = |given: &[f64], urdf: &[f64]| -> Vec<f64> {
                given.iter().zip(urdf).map(|(a, b)| if *a > 0.0 { *a } else { *b }).collect()
            };
            let friction = Friction {
                viscous: pick(&c.viscous_friction, &urdf.viscous),
                coulomb: pick(&c.coulomb_friction, &urdf.coulomb),
            };
            let nominal_friction = if c.nominal_friction { friction.clone() } else { Friction::none(n) };
            let cfg = JointControlConfig {
                law: c.law,
                kp: design.iter().map(|d| d.kp).collect(),
                kd: design.iter().map(|d| d.kd).collect(),
                ki: vec![c.ki; n],
                wn,
                xi,
                gravity_compensation: c.gravity_compensation,
                model_at_reference: c.model_at_reference,
                model_update_every: c.model_update_every,
                cartesian: c.cartesian.clone(),
            };
            let nominal = NominalModel::scaled(model, &c.motors, nominal_friction, c.nominal_mass_scale);
            let controller = JointController::new(cfg, nominal).map_err(PlantError::Config)?;
            let arm = DcMotorArm::new(model, c.motors.clone(), friction, q0).map_err(PlantError::Config)?;
            let plant = DcMotorServo::new(model, arm, controller, control_dt)
                .with_contact(c.contact.clone())
                .with_sensor(c.sensor)
                .with_compliance(c.compliance);
            Ok(BuiltPlant { plant: Box::new(plant), design })
        }
    }
}
