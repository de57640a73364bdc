//! The servo's parameters, read and checked into the logic's and the plant factory's types.

use manipulator_core::joint_control::ControlLaw;
use manipulator_core::motor::{GainDesign, MotorParams};
use manipulator_core::plant::{DcMotorConfig, PlantConfig};
use manipulator_core::RobotModel;
use node_logic::joint_servo::ServoParams;
use suite_ros::{ParamError, Params};

pub struct Config {
    pub servo: ServoParams,
    pub plant: PlantConfig,
    pub initial_positions: Vec<f64>,
}

/// Motor, gear and bearing data per joint from `motor.*` (one value or one per joint).
fn motors(p: &mut Params, n: usize) -> Result<Vec<MotorParams>, ParamError> {
    let pos = |v: f64| v > 0.0;
    let nonneg = |v: f64| v >= 0.0;
    let ra = p.per_joint("motor.ra", 1.2, n, "> 0 (Ω)", pos)?;
    let la = p.per_joint("motor.la", 0.6e-3, n, "> 0 (H)", pos)?;
    let kt = p.per_joint("motor.kt", 0.07, n, "> 0 (N·m/A)", pos)?;
    let ke = p.per_joint("motor.ke", 0.07, n, "> 0 (V·s/rad)", pos)?;
    let im = p.per_joint("motor.im", 6e-5, n, "> 0 (kg·m²)", pos)?;
    let kam = p.per_joint("motor.kam", 1e-5, n, ">= 0 (N·m·s/rad)", nonneg)?;
    let gear = p.per_joint("motor.gear", 0.01, n, "in (0, 1] (Nm/NL)", |v| v > 0.0 && v <= 1.0)?;
    let kal = p.per_joint("motor.kal", 0.2, n, ">= 0 (N·m·s/rad)", nonneg)?;
    let v_max = p.per_joint("motor.v_max", 48.0, n, "> 0 (V)", pos)?;
    let i_max = p.per_joint("motor.i_max", 0.0, n, ">= 0 (A; 0 = no limit)", nonneg)?;
    let k_dur = p.per_joint("motor.k_dur", 0.0, n, ">= 0 (N·m/rad; 0 = rigid)", nonneg)?;
    Ok((0..n)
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
        .collect())
}

fn dc_motor(p: &mut Params, n: usize) -> Result<DcMotorConfig, ParamError> {
    let motors = motors(p, n)?;
    let laws =
        ["pd_voltage", "pid_voltage", "independent", "effective_inertia", "inertia_decoupling", "computed_torque"];
    let law = match p.choice("control.law", "computed_torque", &laws)?.as_str() {
        "pd_voltage" => ControlLaw::PdVoltage,
        "pid_voltage" => ControlLaw::PidVoltage,
        "independent" => ControlLaw::Independent,
        "effective_inertia" => ControlLaw::EffectiveInertia,
        "inertia_decoupling" => ControlLaw::InertiaDecoupling,
        _ => ControlLaw::ComputedTorque,
    };
    Ok(DcMotorConfig {
        motors,
        law,
        natural_frequency: p.f64_where("control.natural_frequency", 40.0, "> 0 (rad/s)", |v| v > 0.0)?,
        damping_ratio: p.f64_where("control.damping_ratio", 1.0, ">= 1 (the seed's design)", |v| v >= 1.0)?,
        ki: p.f64_where("control.ki", 0.0, ">= 0", |v| v >= 0.0)?,
        gravity_compensation: p.bool("control.gravity_compensation", false)?,
        model_at_reference: p.bool("control.model_at_reference", false)?,
        model_update_every: p
            .f64_where("control.model_update_every", 1.0, "an integer >= 1", |v| v >= 1.0 && v.fract() == 0.0)?
            as usize,
        nominal_mass_scale: p.f64_where("nominal.mass_scale", 1.0, "> 0", |v| v > 0.0)?,
        nominal_friction: p.bool("nominal.friction", true)?,
        // Joint friction of the plant: the URDF <dynamics damping friction>, unless set here.
        viscous_friction: p.per_joint("friction.viscous", 0.0, n, ">= 0 (N·m·s/rad)", |v| v >= 0.0)?,
        coulomb_friction: p.per_joint("friction.coulomb", 0.0, n, ">= 0 (N·m)", |v| v >= 0.0)?,
    })
}

pub fn read(p: &mut Params, model: &RobotModel) -> Result<Config, ParamError> {
    let n = model.nq();
    let mid: Vec<f64> =
        model.joints.iter().map(|j| if j.lower.is_finite() { 0.5 * (j.lower + j.upper) } else { 0.0 }).collect();
    let rate = p.f64_where("rate_hz", 1000.0, "in (0, 10000]", |v| v > 0.0 && v <= 10000.0)?;
    let plant_rate =
        p.f64_where("plant_rate_hz", 10000.0, "a multiple of rate_hz up to 100 kHz", |v| v > 0.0 && v <= 1e5)?;
    let initial_positions = p.f64_array("initial_positions", &mid)?;
    let command_timeout = p.f64_where("command_timeout", 0.05, "> 0 (s)", |v| v > 0.0)?;
    let stop_deceleration = p.f64_where("stop_deceleration", 10.0, "> 0 (rad/s² or m/s²)", |v| v > 0.0)?;
    let plant_kind = p.choice("plant", "dc_motor", &["dc_motor", "second_order"])?;
    let resume_tolerance = p.f64_where("resume_tolerance", 0.1, "> 0 (rad or m)", |v| v > 0.0)?;
    let resume_speed = p.f64_where("resume_speed", 1.0, "> 0 (rad/s or m/s)", |v| v > 0.0)?;
    let substeps = (plant_rate / rate).round().max(1.0) as usize;
    if ((plant_rate / rate) - substeps as f64).abs() > 1e-9 || substeps < 10 {
        return Err(ParamError(format!(
            "parameter 'plant_rate_hz' ({plant_rate}) must be an integer multiple of rate_hz ({rate}), at least ten times it"
        )));
    }
    let plant = if plant_kind == "second_order" {
        PlantConfig::SecondOrder {
            natural_frequency: p.f64_where("natural_frequency", 60.0, "> 0 (rad/s)", |v| v > 0.0)?,
            damping_ratio: p.f64_where("damping_ratio", 1.0, "> 0", |v| v > 0.0)?,
        }
    } else {
        PlantConfig::DcMotor(Box::new(dc_motor(p, n)?))
    };
    let servo = ServoParams {
        rate_hz: rate,
        substeps,
        command_timeout,
        stop_deceleration,
        resume_tolerance,
        resume_speed,
        status_rate_hz: 10.0,
    };
    Ok(Config { servo, plant, initial_positions })
}

/// Logs the gain design of every joint; with `--design` prints it and exits (0), or exits 2
/// when the plant has no design.
pub fn log_design(names: &[String], design: &[GainDesign], design_only: bool) {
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
            println!(
                "{name} KP {:.6} KD {:.6} Ie {:.6e} Kae {:.6e} e_rp_per_tau0 {:.6e} wr {wr} resonance_ok {}",
                d.kp, d.kd, d.ie, d.kae, d.error_per_tau0, d.resonance_ok
            );
        }
        std::process::exit(0);
    }
}
