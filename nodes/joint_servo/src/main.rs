//! joint_servo: the joint level (seed 000 §5.3). Tracks the joint reference with the configured
//! control law and plant and publishes the measured state on `joint_states` (names from the
//! URDF, effort = the joint torque the drive delivers).
//!
//! Plants: `dc_motor` (default; a DC motor and gearbox per joint coupled to the arm's
//! rigid-body dynamics) or `second_order` (an ideal joint loop). Laws (`control.law`):
//! pd_voltage, pid_voltage, independent, effective_inertia, inertia_decoupling, computed_torque.
//!
//! Topics: sub `joint_command` (manipulator_msgs/JointReference); pub `joint_states`,
//! `motor/voltage` and `motor/current` (std_msgs/Float64MultiArray, joint order).
//! A stale command (older than `command_timeout`) is replaced by braking to rest with bounded
//! deceleration and holding there, so a vanished controller never leaves the arm moving. While
//! holding (and at start-up) a command is taken only if it starts within `resume_tolerance` of
//! the held position; a command farther away is approached at `resume_speed` until it is that
//! close, so a controller that comes back with a reference elsewhere cannot make the arm jump,
//! and an arm held off a running joint trajectory rejoins it. Health on `servo_status` (manipulator_msgs/NodeStatus).
//! `joint_servo --design --ros-args --params-file F` prints the gain design and exits.

use std::time::Instant;

use manipulator_core::dynamics::{crba, DynamicsData, Friction};
use manipulator_core::joint_control::{ControlLaw, JointControlConfig, JointController, NominalModel};
use manipulator_core::linalg::max_abs_difference;
use manipulator_core::motor::{design_pd_voltage, DcMotorArm, GainDesign, MotorParams};
use manipulator_core::servo::{DcMotorServo, JointPlant, SecondOrderServo};
use manipulator_core::RobotModel;
use manipulator_msgs::builtin_interfaces::Time;
use manipulator_msgs::manipulator_msgs::JointReference;
use manipulator_msgs::manipulator_msgs::NodeStatus;
use manipulator_msgs::sensor_msgs::JointState;
use manipulator_msgs::std_msgs::{Float64MultiArray, Header, MultiArrayDimension, MultiArrayLayout};
use suite_ros::convert::by_joint_name;
use suite_ros::node::{stream_qos, take_latest, NodeSetup, Throttle};
use suite_ros::status::StatusReporter;
use suite_ros::{fail, robot, ParamError, Params};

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

/// The PD-on-voltage design of every joint for its load inertia M_jj at `q0`.
fn designs(
    model: &RobotModel,
    motors: &[MotorParams],
    q0: &[f64],
    wn: f64,
    xi: f64,
) -> Result<Vec<GainDesign>, String> {
    let mut dd = DynamicsData::new(model);
    crba(model, &mut dd, q0);
    motors
        .iter()
        .enumerate()
        .map(|(j, m)| {
            design_pd_voltage(m, dd.mass_matrix[(j, j)], wn, xi)
                .map_err(|e| format!("joint '{}': {e}", model.joints[j].name))
        })
        .collect()
}

fn array(labels: &str, data: &[f64]) -> Float64MultiArray {
    Float64MultiArray {
        layout: MultiArrayLayout {
            dim: vec![MultiArrayDimension {
                label: labels.to_string(),
                size: data.len() as u32,
                stride: data.len() as u32,
            }],
            data_offset: 0,
        },
        data: data.to_vec(),
    }
}

fn main() {
    let mut setup = NodeSetup::from_env("joint_servo").unwrap_or_else(|e| fail(e));
    let design_only = setup.app_args.iter().any(|a| a == "--design");
    let p = &mut setup.params;
    let model = robot::load_model(p).unwrap_or_else(|e| fail(e));
    let n = model.nq();
    let mid: Vec<f64> =
        model.joints.iter().map(|j| if j.lower.is_finite() { 0.5 * (j.lower + j.upper) } else { 0.0 }).collect();
    let cfg = (|| -> Result<_, ParamError> {
        let rate = p.f64_where("rate_hz", 1000.0, "in (0, 10000]", |v| v > 0.0 && v <= 10000.0)?;
        let plant_rate =
            p.f64_where("plant_rate_hz", 10000.0, "a multiple of rate_hz up to 100 kHz", |v| v > 0.0 && v <= 1e5)?;
        let q0 = p.f64_array("initial_positions", &mid)?;
        let timeout = p.f64_where("command_timeout", 0.05, "> 0 (s)", |v| v > 0.0)?;
        let decel = p.f64_where("stop_deceleration", 10.0, "> 0 (rad/s² or m/s²)", |v| v > 0.0)?;
        let plant = p.choice("plant", "dc_motor", &["dc_motor", "second_order"])?;
        let resume = p.f64_where("resume_tolerance", 0.1, "> 0 (rad or m)", |v| v > 0.0)?;
        let resume_speed = p.f64_where("resume_speed", 1.0, "> 0 (rad/s or m/s)", |v| v > 0.0)?;
        Ok((rate, plant_rate, q0, timeout, decel, plant, resume, resume_speed))
    })();
    let (rate, plant_rate, q0, timeout, decel, plant_kind, resume_tolerance, resume_speed) =
        cfg.unwrap_or_else(|e| fail(e));
    let substeps = (plant_rate / rate).round().max(1.0) as usize;
    if ((plant_rate / rate) - substeps as f64).abs() > 1e-9 || substeps < 10 {
        fail(format!("parameter 'plant_rate_hz' ({plant_rate}) must be an integer multiple of rate_hz ({rate}), at least ten times it"));
    }
    if q0.len() != n || !model.within_limits(&q0, 0.0) {
        fail(format!("parameter 'initial_positions' needs {n} values inside the joint limits, got {q0:?}"));
    }

    enum Plant {
        Ideal(SecondOrderServo),
        Motor(Box<DcMotorServo>),
    }
    let mut plant = if plant_kind == "second_order" {
        let wn = p.f64_where("natural_frequency", 60.0, "> 0 (rad/s)", |v| v > 0.0).unwrap_or_else(|e| fail(e));
        let zeta = p.f64_where("damping_ratio", 1.0, "> 0", |v| v > 0.0).unwrap_or_else(|e| fail(e));
        Plant::Ideal(SecondOrderServo::new(&model, &q0, wn, zeta).unwrap_or_else(|e| fail(e)))
    } else {
        let motors = motors(p, n).unwrap_or_else(|e| fail(e));
        let c = (|| -> Result<_, ParamError> {
            let law = p.choice(
                "control.law",
                "computed_torque",
                &[
                    "pd_voltage",
                    "pid_voltage",
                    "independent",
                    "effective_inertia",
                    "inertia_decoupling",
                    "computed_torque",
                ],
            )?;
            let wn = p.f64_where("control.natural_frequency", 40.0, "> 0 (rad/s)", |v| v > 0.0)?;
            let xi = p.f64_where("control.damping_ratio", 1.0, ">= 1 (the seed's design)", |v| v >= 1.0)?;
            let ki = p.f64_where("control.ki", 0.0, ">= 0", |v| v >= 0.0)?;
            let gravity = p.bool("control.gravity_compensation", false)?;
            let at_ref = p.bool("control.model_at_reference", false)?;
            let every = p
                .f64_where("control.model_update_every", 1.0, "an integer >= 1", |v| v >= 1.0 && v.fract() == 0.0)?
                as usize;
            let scale = p.f64_where("nominal.mass_scale", 1.0, "> 0", |v| v > 0.0)?;
            let friction = p.bool("nominal.friction", true)?;
            Ok((law, wn, xi, ki, gravity, at_ref, every, scale, friction))
        })();
        let (law, wn, xi, ki, gravity, at_ref, every, scale, with_friction) = c.unwrap_or_else(|e| fail(e));
        let design = designs(&model, &motors, &q0, wn, xi).unwrap_or_else(|e| fail(format!("gain design: {e}")));
        for (j, d) in design.iter().enumerate() {
            log::info!(
                "{}: PD on voltage for ωn {:.1} rad/s, ξ {:.2}: Ie {:.4e} kg·m², KP {:.4}, KD {:.4}, e_rp/τ0 {:.4e} rad/(N·m at the motor){}",
                model.joints[j].name, d.wn, d.xi, d.ie, d.kp, d.kd, d.error_per_tau0,
                match d.wr { Some(w) if d.resonance_ok => format!(", ωr {w:.1} rad/s: ωn < ωr/2 ok"), Some(w) => format!(", ωr {w:.1} rad/s: ωn >= ωr/2, resonance risk"), None => String::new() }
            );
            if !d.resonance_ok {
                log::warn!(
                    "{}: ωn {:.1} is not below half the resonance {:.1}",
                    model.joints[j].name,
                    d.wn,
                    d.wr.unwrap_or(0.0) / 2.0
                );
            }
        }
        if design_only {
            for (j, d) in design.iter().enumerate() {
                println!(
                    "{} KP {:.6} KD {:.6} Ie {:.6e} Kae {:.6e} e_rp_per_tau0 {:.6e} wr {} resonance_ok {}",
                    model.joints[j].name,
                    d.kp,
                    d.kd,
                    d.ie,
                    d.kae,
                    d.error_per_tau0,
                    d.wr.map_or("none".into(), |w| format!("{w:.3}")),
                    d.resonance_ok
                );
            }
            std::process::exit(0);
        }
        let law = match law.as_str() {
            "pd_voltage" => ControlLaw::PdVoltage,
            "pid_voltage" => ControlLaw::PidVoltage,
            "independent" => ControlLaw::Independent,
            "effective_inertia" => ControlLaw::EffectiveInertia,
            "inertia_decoupling" => ControlLaw::InertiaDecoupling,
            _ => ControlLaw::ComputedTorque,
        };
        log::info!("control law {law:?}: torque laws use KP = ωn² = {:.1}, KD = 2ξωn = {:.1}", wn * wn, 2.0 * xi * wn);
        // Joint friction of the plant: the URDF <dynamics damping friction>, unless set here.
        let urdf = Friction::from_urdf(&model);
        let friction = (|| -> Result<Friction, ParamError> {
            let viscous = p.per_joint("friction.viscous", 0.0, n, ">= 0 (N·m·s/rad)", |v| v >= 0.0)?;
            let coulomb = p.per_joint("friction.coulomb", 0.0, n, ">= 0 (N·m)", |v| v >= 0.0)?;
            Ok(Friction {
                viscous: viscous.iter().zip(&urdf.viscous).map(|(a, b)| if *a > 0.0 { *a } else { *b }).collect(),
                coulomb: coulomb.iter().zip(&urdf.coulomb).map(|(a, b)| if *a > 0.0 { *a } else { *b }).collect(),
            })
        })()
        .unwrap_or_else(|e| fail(e));
        let nominal_friction = if with_friction { friction.clone() } else { Friction::none(n) };
        let cfg = JointControlConfig {
            law,
            kp: design.iter().map(|d| d.kp).collect(),
            kd: design.iter().map(|d| d.kd).collect(),
            ki: vec![ki; n],
            wn,
            xi,
            gravity_compensation: gravity,
            model_at_reference: at_ref,
            model_update_every: every,
        };
        let nominal = NominalModel::scaled(&model, &motors, nominal_friction, scale);
        let controller = JointController::new(cfg, nominal).unwrap_or_else(|e| fail(e));
        let arm = DcMotorArm::new(&model, motors, friction, &q0).unwrap_or_else(|e| fail(e));
        Plant::Motor(Box::new(DcMotorServo::new(&model, arm, controller, 1.0 / rate)))
    };
    if design_only {
        fail("--design needs plant dc_motor");
    }
    let names: Vec<String> = model.joint_names().map(String::from).collect();
    let name_refs: Vec<&str> = model.joint_names().collect();

    let mut node = setup.create_node().unwrap_or_else(|e| fail(e));
    let cmd_sub = node.subscription::<JointReference>("joint_command", stream_qos()).unwrap_or_else(|e| fail(e));
    let state_pub = node.publisher::<JointState>("joint_states", ros2_qos()).unwrap_or_else(|e| fail(e));
    let volt_pub = node.publisher::<Float64MultiArray>("motor/voltage", ros2_qos()).unwrap_or_else(|e| fail(e));
    let curr_pub = node.publisher::<Float64MultiArray>("motor/current", ros2_qos()).unwrap_or_else(|e| fail(e));
    let mut health = StatusReporter::new(&mut node, "servo_status", 10.0).unwrap_or_else(|e| fail(e));
    log::info!(
        "{n} joints, plant {plant_kind}, {rate} Hz out, plant {} Hz ({substeps} substeps)",
        rate * substeps as f64
    );

    let dt = 1.0 / (rate * substeps as f64);
    let mut last_cmd: Option<Instant> = None;
    let zeros = vec![0.0; n];
    let (mut q_ref, mut qd_ref, mut qdd_ref) = (q0.clone(), zeros.clone(), zeros.clone());
    let mut stale_logged = false;
    let mut braking = false;
    // Holding: at start-up and after a stale command, until a command close to q_ref arrives.
    let mut holding = true;
    let cycle_dt = 1.0 / rate;
    let mut bad_input = Throttle::new(1.0);
    let mut max_gap: f64 = 0.0;
    let labels = names.join(",");
    let (cycles, missed) = node.run_at(rate, |now| {
        if let Some(cmd) = take_latest(&cmd_sub) {
            let parsed = by_joint_name(&name_refs, &cmd.name, &cmd.position, "joint_command position").and_then(|q| {
                let qd = by_joint_name(&name_refs, &cmd.name, &cmd.velocity, "joint_command velocity")?;
                // Acceleration is optional (empty): feed-forward zero then.
                let qdd = if cmd.acceleration.is_empty() { zeros.clone() } else { by_joint_name(&name_refs, &cmd.name, &cmd.acceleration, "joint_command acceleration")? };
                Ok((q, qd, qdd))
            });
            // How far a command starts from the held position (checked only while holding).
            let jump = match &parsed {
                Ok((q, _, _)) if holding => max_abs_difference(q, &q_ref),
                _ => 0.0,
            };
            match parsed {
                Ok((q, _, _)) if jump > resume_tolerance => {
                    let d = jump;
                    if !braking && model.within_limits(&q, 1e-9) {
                        // Approach the command along the straight line in joint space at
                        // resume_speed (one factor for all joints); take it once within tolerance.
                        let s = (resume_speed * cycle_dt / d).min(1.0);
                        for j in 0..q_ref.len() {
                            let step = s * (q[j] - q_ref[j]);
                            q_ref[j] += step;
                            qd_ref[j] = step / cycle_dt;
                            qdd_ref[j] = 0.0;
                        }
                        last_cmd = Some(now);
                        stale_logged = false;
                    }
                    health.report(NodeStatus::FAULT, || format!("joint_command {d:.3} from the held position (resume_tolerance {resume_tolerance}): approaching at {resume_speed}"));
                    if bad_input.ready() {
                        log::warn!("joint_command starts {d:.3} from the held position (more than resume_tolerance {resume_tolerance}): approaching it at {resume_speed}");
                    }
                }
                Ok((q, qd, qdd)) if model.within_limits(&q, 1e-9) => {
                    (q_ref, qd_ref, qdd_ref) = (q, qd, qdd);
                    braking = false;
                    holding = false;
                    if let Some(t) = last_cmd {
                        max_gap = max_gap.max(now.duration_since(t).as_secs_f64());
                    }
                    last_cmd = Some(now);
                    stale_logged = false;
                }
                Ok(_) => {
                    health.report(NodeStatus::JOINT_LIMIT, || "joint_command outside the joint limits: ignored".into());
                    if bad_input.ready() {
                        log::error!("joint_command outside the joint limits: ignored");
                    }
                }
                Err(e) => {
                    health.report(NodeStatus::FAULT, || format!("{e}: ignored"));
                    if bad_input.ready() {
                        log::error!("{e}: ignored");
                    }
                }
            }
        }
        if last_cmd.is_some_and(|t| now.duration_since(t).as_secs_f64() > timeout) {
            if !stale_logged {
                log::warn!("joint_command stale for {timeout} s: braking at {decel} rad/s² and holding");
                stale_logged = true;
            }
            braking = true;
            holding = true;
            last_cmd = None;
        }
        if holding && !braking {
            health.report(NodeStatus::STALE_INPUT, || if last_cmd.is_none() && stale_logged { format!("no joint_command for {timeout} s: holding") } else { "waiting for joint_command: holding".into() });
        } else if braking {
            health.report(NodeStatus::STALE_INPUT, || format!("no joint_command for {timeout} s: braking at {decel}"));
        }
        if braking {
            // Bring every joint to rest with bounded deceleration from the last reference,
            // never past a position limit, then hold there.
            let mut moving = false;
            for (j, jm) in model.joints.iter().enumerate() {
                let v = qd_ref[j];
                let dv = decel * cycle_dt;
                let (v_new, a) = if v.abs() <= dv { (0.0, -v / cycle_dt) } else { (v - dv * v.signum(), -decel * v.signum()) };
                qd_ref[j] = v_new;
                qdd_ref[j] = a;
                q_ref[j] = (q_ref[j] + v_new * cycle_dt).clamp(jm.lower, jm.upper);
                if q_ref[j] == jm.lower || q_ref[j] == jm.upper {
                    qd_ref[j] = 0.0;
                }
                moving |= qd_ref[j] != 0.0;
            }
            if !moving {
                qdd_ref.iter_mut().for_each(|v| *v = 0.0);
                braking = false;
            }
        }
        let p: &mut dyn JointPlant = match &mut plant {
            Plant::Ideal(s) => s,
            Plant::Motor(m) => m.as_mut(),
        };
        p.set_reference(&q_ref, &qd_ref, &qdd_ref);
        for _ in 0..substeps {
            p.step(dt);
        }
        if !p.positions().iter().all(|v| v.is_finite()) {
            log::error!("the simulated plant diverged: stopping");
            health.report(NodeStatus::FAULT, || "the simulated plant diverged".into());
            health.tick(now);
            return false;
        }
        health.tick(now);
        let header = Header { stamp: Time::now(), frame_id: String::new() };
        let msg = JointState { header, name: names.clone(), position: p.positions().to_vec(), velocity: p.velocities().to_vec(), effort: p.efforts().to_vec() };
        if let Err(e) = state_pub.publish(msg) {
            log::warn!("joint_states not published: {e:?}");
        }
        if let Plant::Motor(m) = &plant {
            let _ = volt_pub.publish(array(&labels, m.voltages()));
            let _ = curr_pub.publish(array(&labels, m.currents()));
        }
        true
    });
    log::info!("stopped after {cycles} cycles, {missed} missed, longest cycle interval {:.1} ms; longest gap between joint commands {:.1} ms", node.longest_interval_us() as f64 / 1e3, max_gap * 1e3);
}

/// joint_states is read by rclpy tools with the default (reliable) QoS: publish reliably.
fn ros2_qos() -> ros2_client::QosProfile {
    ros2_client::QosProfile::publisher_default().history(ros2_client::qos::History::KeepLast { depth: 10 })
}
