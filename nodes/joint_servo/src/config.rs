//! The servo's parameters, declared once: the servo's own, the ideal plant's and the DC-motor
//! plant's; `validate` turns them into the logic's and the plant factory's types.

use manipulator_core::joint_control::ControlLaw;
use manipulator_core::motor::{GainDesign, MotorParams};
use manipulator_core::plant::{DcMotorConfig, PlantConfig, SpeedShortfall, SPEED_HEADROOM};
use manipulator_core::RobotModel;
use node_logic::joint_servo::ServoParams;
use serde::{Deserialize, Serialize};
use suite_ros::node::NodeSetup;
use suite_ros::{ParamError, PerJoint};

/// Which plant the servo drives.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PlantKind {
    /// A DC motor and gearbox per joint on the arm's rigid-body dynamics.
    DcMotor,
    /// An ideal second-order joint loop.
    SecondOrder,
}
suite_ros::choice_parameter!(PlantKind);

suite_ros::parameters! {
    /// The joint servo's own parameters.
    pub struct ServoParameters {
        /// Control-law and joint_states rate (Hz).
        rate_hz: f64 = 1000.0, "rate_hz", "in (0, 10000]", |v| v > 0.0 && v <= 10000.0;
        /// Plant integration rate (Hz): an integer multiple of rate_hz, at least ten times it.
        plant_rate_hz: f64 = 10000.0, "plant_rate_hz", "in (0, 100000]", |v| v > 0.0 && v <= 1e5;
        /// Start configuration (rad or m), inside the joint limits; empty: the middle of each joint's range.
        initial_positions: Vec<f64> = Vec::new(), "initial_positions";
        /// Seconds without joint_command before braking to rest and holding.
        command_timeout: f64 = 0.05, "command_timeout", "> 0 (s)", |v| v > 0.0;
        /// Deceleration of that braking from the last reference (rad/s² or m/s²).
        stop_deceleration: f64 = 10.0, "stop_deceleration", "> 0 (rad/s² or m/s²)", |v| v > 0.0;
        /// While holding (start-up, after a stale command) a command is taken only if it starts this close to the held position (rad or m).
        resume_tolerance: f64 = 0.1, "resume_tolerance", "> 0 (rad or m)", |v| v > 0.0;
        /// A farther command is approached at this speed until it is that close (rad/s or m/s).
        resume_speed: f64 = 1.0, "resume_speed", "> 0 (rad/s or m/s)", |v| v > 0.0;
        /// dc_motor (motors and gears on the arm dynamics, seed 000 §5.3) or second_order (an ideal joint loop).
        plant: PlantKind = PlantKind::DcMotor, "plant";
    }
}

suite_ros::parameters! {
    /// The ideal plant (`plant: second_order`).
    pub struct SecondOrderParameters {
        /// ωn of the ideal joint loop (rad/s).
        natural_frequency: f64 = 60.0, "natural_frequency", "> 0 (rad/s)", |v| v > 0.0;
        /// ξ of the ideal joint loop.
        damping_ratio: f64 = 1.0, "damping_ratio", "> 0", |v| v > 0.0;
    }
}

suite_ros::parameters! {
    /// The DC-motor plant (`plant: dc_motor`): the control law, motors and friction.
    pub struct DcMotorParameters {
        /// pd_voltage, pid_voltage, independent, effective_inertia, inertia_decoupling or computed_torque (seed 000 §5.3).
        law: ControlLaw = ControlLaw::ComputedTorque, "control.law";
        /// ωn of the design (rad/s): KP = ωn², KD = 2ξωn for the torque laws; the seed's KP, KD design for the voltage laws.
        natural_frequency: f64 = 40.0, "control.natural_frequency", "> 0 (rad/s)", |v| v > 0.0;
        /// ξ of the design (the seed designs for ξ >= 1).
        damping_ratio: f64 = 1.0, "control.damping_ratio", ">= 1", |v| v >= 1.0;
        /// Integral gain of pid_voltage.
        ki: f64 = 0.0, "control.ki", ">= 0", |v| v >= 0.0;
        /// inertia_decoupling adds the gravity torque g(q).
        gravity_compensation: bool = false, "control.gravity_compensation";
        /// Evaluate the model at the reference (q*, q̇*) instead of the measured state.
        model_at_reference: bool = false, "control.model_at_reference";
        /// Recompute the model every N control cycles (the seed's dual-rate scheme).
        model_update_every: f64 = 1.0, "control.model_update_every", "an integer >= 1", |v| v >= 1.0 && v.fract() == 0.0;
        /// The controller's model has the URDF masses times this (model error on purpose).
        mass_scale: f64 = 1.0, "nominal.mass_scale", "> 0", |v| v > 0.0;
        /// The controller's model knows the plant's friction.
        nominal_friction: bool = true, "nominal.friction";
        /// Armature resistance Ra (Ω), per joint (one value for all, or one each).
        ra: PerJoint = 1.2, "motor.ra", "> 0 (Ω)", |v| v > 0.0;
        /// Armature inductance La (H), per joint.
        la: PerJoint = 6e-4, "motor.la", "> 0 (H)", |v| v > 0.0;
        /// Torque constant Kt (N·m/A), per joint.
        kt: PerJoint = 0.07, "motor.kt", "> 0 (N·m/A)", |v| v > 0.0;
        /// Back-EMF constant Ke (V·s/rad), per joint.
        ke: PerJoint = 0.07, "motor.ke", "> 0 (V·s/rad)", |v| v > 0.0;
        /// Rotor inertia Im (kg·m²), per joint.
        im: PerJoint = 6e-5, "motor.im", "> 0 (kg·m²)", |v| v > 0.0;
        /// Motor-side viscous friction Kam (N·m·s/rad), per joint.
        kam: PerJoint = 1e-5, "motor.kam", ">= 0 (N·m·s/rad)", |v| v >= 0.0;
        /// Gear ratio Nm/NL (joint turns per motor turn), per joint.
        gear: PerJoint = 0.01, "motor.gear", "in (0, 1]", |v| v > 0.0 && v <= 1.0;
        /// Load-side viscous friction Kal (N·m·s/rad), per joint.
        kal: PerJoint = 0.2, "motor.kal", ">= 0 (N·m·s/rad)", |v| v >= 0.0;
        /// Supply voltage limit (V), per joint.
        v_max: PerJoint = 48.0, "motor.v_max", "> 0 (V)", |v| v > 0.0;
        /// Current limit (A), per joint; 0: none.
        i_max: PerJoint = 0.0, "motor.i_max", ">= 0 (A)", |v| v >= 0.0;
        /// Gear stiffness K_dur (N·m/rad), per joint; 0: rigid.
        k_dur: PerJoint = 0.0, "motor.k_dur", ">= 0 (N·m/rad)", |v| v >= 0.0;
        /// Joint viscous friction of the plant (N·m·s/rad), per joint; 0: the URDF's <dynamics damping>.
        viscous: PerJoint = 0.0, "friction.viscous", ">= 0 (N·m·s/rad)", |v| v >= 0.0;
        /// Joint Coulomb friction of the plant (N·m), per joint; 0: the URDF's <dynamics friction>.
        coulomb: PerJoint = 0.0, "friction.coulomb", ">= 0 (N·m)", |v| v >= 0.0;
    }
}

pub struct Config {
    pub servo: ServoParams,
    pub plant: PlantConfig,
    pub initial_positions: Vec<f64>,
}

impl DcMotorParameters {
    fn into_config(self, n: usize) -> Result<DcMotorConfig, ParamError> {
        let r = |v: &PerJoint, name: &str| v.resolve(name, n);
        let (ra, la, kt, ke) =
            (r(&self.ra, "motor.ra")?, r(&self.la, "motor.la")?, r(&self.kt, "motor.kt")?, r(&self.ke, "motor.ke")?);
        let (im, kam, gear, kal) = (
            r(&self.im, "motor.im")?,
            r(&self.kam, "motor.kam")?,
            r(&self.gear, "motor.gear")?,
            r(&self.kal, "motor.kal")?,
        );
        let (v_max, i_max, k_dur) =
            (r(&self.v_max, "motor.v_max")?, r(&self.i_max, "motor.i_max")?, r(&self.k_dur, "motor.k_dur")?);
        let motors = (0..n)
            .map(|j| MotorParams {
                ra: ra[j],
                la: la[j],
                kt: kt[j],
                ke: ke[j],
                im: im[j],
                kam: kam[j],
                gear: gear[j],
                kal: kal[j],
                v_max: v_max[j],
                i_max: if i_max[j] > 0.0 { i_max[j] } else { f64::INFINITY },
                k_dur: k_dur[j],
            })
            .collect();
        Ok(DcMotorConfig {
            motors,
            law: self.law,
            natural_frequency: self.natural_frequency,
            damping_ratio: self.damping_ratio,
            ki: self.ki,
            gravity_compensation: self.gravity_compensation,
            model_at_reference: self.model_at_reference,
            model_update_every: self.model_update_every as usize,
            viscous_friction: r(&self.viscous, "friction.viscous")?,
            coulomb_friction: r(&self.coulomb, "friction.coulomb")?,
            nominal_mass_scale: self.mass_scale,
            nominal_friction: self.nominal_friction,
        })
    }
}

/// Reads the servo's parameters (and declares the plant it does not use, for the listing),
/// with the rules across parameters.
pub fn read(setup: &mut NodeSetup, model: &RobotModel) -> Result<Config, ParamError> {
    let n = model.nq();
    let s: ServoParameters = setup.parameters()?;
    let substeps = (s.plant_rate_hz / s.rate_hz).round().max(1.0) as usize;
    if ((s.plant_rate_hz / s.rate_hz) - substeps as f64).abs() > 1e-9 || substeps < 10 {
        return Err(ParamError(format!(
            "parameter 'plant_rate_hz' ({}) must be an integer multiple of rate_hz ({}), at least ten times it",
            s.plant_rate_hz, s.rate_hz
        )));
    }
    let initial_positions = if s.initial_positions.is_empty() {
        model.joints.iter().map(|j| if j.lower.is_finite() { 0.5 * (j.lower + j.upper) } else { 0.0 }).collect()
    } else {
        s.initial_positions.clone()
    };
    let plant = match s.plant {
        PlantKind::SecondOrder => {
            setup.declare::<DcMotorParameters>();
            let p: SecondOrderParameters = setup.parameters()?;
            PlantConfig::SecondOrder { natural_frequency: p.natural_frequency, damping_ratio: p.damping_ratio }
        }
        PlantKind::DcMotor => {
            let p: DcMotorParameters = setup.parameters()?;
            setup.declare::<SecondOrderParameters>();
            PlantConfig::DcMotor(Box::new(p.into_config(n)?))
        }
    };
    let servo = ServoParams {
        rate_hz: s.rate_hz,
        substeps,
        command_timeout: s.command_timeout,
        stop_deceleration: s.stop_deceleration,
        resume_tolerance: s.resume_tolerance,
        resume_speed: s.resume_speed,
        status_rate_hz: 10.0,
    };
    Ok(Config { servo, plant, initial_positions })
}
/// Logs the gain design of every joint; with `--design` prints it and exits (0), or exits 2
/// when the plant has no design.
pub fn log_design(names: &[String], design: &[GainDesign], shortfalls: &[SpeedShortfall], design_only: bool) {
    for s in shortfalls {
        log::warn!(
            "joint '{}': its velocity limit {:.3} rad/s is more than {:.0} % of the {:.3} rad/s its motor reaches without load: near that speed the servo has no voltage left to correct errors; lower the limit in the URDF",
            s.joint, s.limit, SPEED_HEADROOM * 100.0, s.no_load_speed
        );
    }
    for (name, d) in names.iter().zip(design) {
        let resonance = match d.wr {
            Some(w) if d.resonance_ok => format!(", ωr {w:.1} rad/s: ωn < ωr/2 ok"),
            Some(w) => format!(", ωr {w:.1} rad/s: ωn >= ωr/2, resonance risk"),
            None => String::new(),
        };
        log::info!(
            "{name}: PD on voltage for ωn {:.1} rad/s, ξ {:.2}: Ie {:.4e} kg·m², KP {:.4}, KD {:.4}, e_rp/τ0 {:.4e} rad/(N·m at the motor){resonance}",
            d.wn, d.xi, d.ie, d.kp, d.kd, d.error_per_tau0
        );
        if !d.resonance_ok {
            log::warn!("{name}: ωn {:.1} is not below half the resonance {:.1}", d.wn, d.wr.unwrap_or(0.0) / 2.0);
        }
    }
    if let Some(d) = design.first() {
        log::info!("torque laws use KP = ωn² = {:.1}, KD = 2ξωn = {:.1}", d.wn * d.wn, 2.0 * d.xi * d.wn);
    }
    if design_only {
        if design.is_empty() {
            suite_ros::fail("--design needs plant dc_motor");
        }
        for (name, d) in names.iter().zip(design) {
            let wr = d.wr.map_or("none".into(), |w| format!("{w:.3}"));
            let speed_ok = !shortfalls.iter().any(|s| &s.joint == name);
            println!(
                "{name} KP {:.6} KD {:.6} Ie {:.6e} Kae {:.6e} e_rp_per_tau0 {:.6e} wr {wr} resonance_ok {} speed_ok {speed_ok}",
                d.kp, d.kd, d.ie, d.kae, d.error_per_tau0, d.resonance_ok
            );
        }
        std::process::exit(0);
    }
}
