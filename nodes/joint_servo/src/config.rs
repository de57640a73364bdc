//! The servo's parameters, declared once: the servo's own, the ideal plant's and the DC-motor
//! plant's; `validate` turns them into the logic's and the plant factory's types.

use manipulator_core::actuator::{ActuatorLimit, TRACKING_MARGIN};
use manipulator_core::contact::{ContactBox, ContactPlane, ContactWorld, RemoteCentreCompliance, SensorModel};
use manipulator_core::force::{ImpedanceGains, ImpedanceLaw};
use manipulator_core::joint_control::{CartesianGains, ControlLaw};
use manipulator_core::motor::{GainDesign, MotorParams};
use manipulator_core::payload::Payload;
use manipulator_core::plant::{DcMotorConfig, PlantConfig};
use manipulator_core::task::TaskSpace;
use manipulator_core::{RobotModel, Wrench};
use nalgebra::Vector3;
use node_logic::joint_servo::ServoParams;
use node_logic::status::STATUS_RATE_HZ;
use suite_ros::actuator::{log_limits, ActuatorParameters};
use suite_ros::node::NodeSetup;
use suite_ros::params::vector3;
use suite_ros::{ParamError, PerJoint};

suite_ros::parameters! {
    /// The joint servo's own parameters.
    pub struct ServoParameters {
        /// Control-law and joint_states rate (Hz).
        rate_hz: f64 = 1000.0, "rate_hz", "in (0, 10000]", |v| v > 0.0 && v <= 10000.0;
        /// Plant integration rate (Hz): an integer multiple of rate_hz, at least ten times it.
        plant_rate_hz: f64 = 10000.0, "plant_rate_hz", "in (0, 100000]", |v| v > 0.0 && v <= 1e5;
        /// Start configuration (rad or m), inside the joint limits; empty: the middle of each joint's range.
        initial_positions: Vec<f64> = Vec::new(), "initial_positions";
        /// Seconds without joint_command before the servo reports stale input and holds (it brakes along its path after hold_time without one).
        command_timeout: f64 = 0.05, "command_timeout", "> 0 (s)", |v| v > 0.0;
        /// Seconds the reference goes on along the last command's velocity and acceleration before it brakes (a late command then continues the motion: a loaded machine delays a healthy controller's commands by tens of ms); at most command_timeout.
        hold_time: f64 = 0.025, "hold_time", ">= 0 (s)", |v| v >= 0.0;
        /// Deceleration of that braking from the last reference (rad/s² or m/s²).
        stop_deceleration: f64 = 10.0, "stop_deceleration", "> 0 (rad/s² or m/s²)", |v| v > 0.0;
        /// While holding (start-up, after a stale command) a command is taken only if it starts this close to the held position (rad or m).
        resume_tolerance: f64 = 0.1, "resume_tolerance", "> 0 (rad or m)", |v| v > 0.0;
        /// A farther command is approached at this speed until it is that close (rad/s or m/s).
        resume_speed: f64 = 1.0, "resume_speed", "> 0 (rad/s or m/s)", |v| v > 0.0;
        /// How long one external_wrench message pushes on the tool of a simulated arm (s): stream it to push longer.
        external_wrench_duration: f64 = 0.1, "external_wrench_duration", "> 0 (s)", |v| v > 0.0;
        /// Contact force on the wrist sensor (N) past which the servo backs off to where the force was below half of it and holds, taking then only commands that do not press further into the contact; 0: no bound.
        max_contact_force: f64 = 0.0, "max_contact_force", ">= 0 (N)", |v| v >= 0.0;
        /// Wrist-sensor readings averaged at start-up into its tare, subtracted from every later reading (the tool must be free then); 0: none.
        wrench_tare_samples: f64 = 0.0, "wrench_tare_samples", "an integer >= 0", |v| v >= 0.0 && v.fract() == 0.0;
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
    /// The simulated world the tool can touch and the wrist sensor that feels it, for either
    /// simulated plant.
    pub struct ContactParameters {
        /// Contact surfaces of the simulated world, planes: a point of each (x, y, z in m, base frame), three values per surface; empty: free space.
        contact_points: Vec<f64> = Vec::new(), "contact.points";
        /// Outward normal of each surface (three values per surface, need not be unit).
        contact_normals: Vec<f64> = Vec::new(), "contact.normals";
        /// Normal stiffness of each surface (N/m).
        contact_stiffness: Vec<f64> = Vec::new(), "contact.stiffness";
        /// Normal damping of each surface (N·s/m); empty: none.
        contact_damping: Vec<f64> = Vec::new(), "contact.damping";
        /// Coulomb friction coefficient of each surface; empty: frictionless.
        contact_friction: Vec<f64> = Vec::new(), "contact.friction";
        /// Standard deviation of the wrist sensor's white noise on each reading (N, N·m).
        sensor_noise: f64 = 0.0, "sensor.noise", ">= 0 (N, N·m)", |v| v >= 0.0;
        /// The wrist sensor's constant bias (fx, fy, fz, tx, ty, tz in N and N·m, tool frame); empty: none.
        sensor_bias: Vec<f64> = Vec::new(), "sensor.bias";
        /// How fast that bias drifts (six values in N/s and N·m/s, tool frame), as a strain-gauge sensor warming up; empty: not at all.
        sensor_drift: Vec<f64> = Vec::new(), "sensor.drift";
        /// Mass of a payload on the tool that the wrist sensor weighs (kg); 0: none.
        sensor_payload_mass: f64 = 0.0, "sensor.payload.mass", ">= 0 (kg)", |v| v >= 0.0;
        /// Centre of mass of that payload (x, y, z in m, tool frame, from the tool point).
        sensor_payload_com: Vec<f64> = vec![0.0, 0.0, 0.0], "sensor.payload.com";
        /// Solid boxes of the simulated world: the centre of each (x, y, z in m, base frame), three values per box; empty: none.
        box_centers: Vec<f64> = Vec::new(), "contact.box_centers";
        /// Orientation of each box (roll, pitch, yaw in rad, base frame), three values per box; empty: aligned with the base.
        box_rpy: Vec<f64> = Vec::new(), "contact.box_rpy";
        /// Edge lengths of each box along its own x, y, z (m), three values per box.
        box_sizes: Vec<f64> = Vec::new(), "contact.box_sizes";
        /// Normal stiffness of each box's faces (N/m), one value per box.
        box_stiffness: Vec<f64> = Vec::new(), "contact.box_stiffness";
        /// Normal damping of each box (N·s/m); empty: none.
        box_damping: Vec<f64> = Vec::new(), "contact.box_damping";
        /// Coulomb friction coefficient of each box; empty: frictionless.
        box_friction: Vec<f64> = Vec::new(), "contact.box_friction";
    }
}

suite_ros::parameters! {
    /// The DC-motor plant (`plant: dc_motor`): the control law and friction (the motors are
    /// `suite_ros::actuator::ActuatorParameters`).
    pub struct DcMotorParameters {
        /// pd_voltage, pid_voltage, independent, effective_inertia, inertia_decoupling or computed_torque (seed 000 §5.3); stiffness or impedance (§5.4, task space, with cartesian.*).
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
        /// Joint viscous friction of the plant (N·m·s/rad), per joint; 0: the URDF's <dynamics damping>.
        viscous: PerJoint = 0.0, "friction.viscous", ">= 0 (N·m·s/rad)", |v| v >= 0.0;
        /// Joint Coulomb friction of the plant (N·m), per joint; 0: the URDF's <dynamics friction>.
        coulomb: PerJoint = 0.0, "friction.coulomb", ">= 0 (N·m)", |v| v >= 0.0;
        /// K* of the stiffness and impedance laws on the base frame's x, y, z, rx, ry, rz (N/m, N·m/rad; six values >= 0, the task's rows are used).
        cartesian_stiffness: Vec<f64> = Vec::new(), "cartesian.stiffness";
        /// D* of those laws on the task velocity error (N·s/m, N·m·s/rad; six values >= 0).
        cartesian_damping: Vec<f64> = Vec::new(), "cartesian.damping";
        /// M* of the impedance law (kg, kg·m²; six values > 0); empty: the simplified law M* = M_X (and for the stiffness law).
        cartesian_mass: Vec<f64> = Vec::new(), "cartesian.mass";
        /// K_fd, the force gain of the simplified and low-speed laws (six values > 0); empty: 1 (with the stiffness law, the seed's stiffness control).
        cartesian_force_gain: Vec<f64> = Vec::new(), "cartesian.force_gain";
        /// A remote-centre-compliance wrist between the flange and the tool, centred at the tool point (seed 000 §5.4's passive compliance): its stiffness along the tool frame's x, y, z (N/m, three values > 0); empty: a rigid tool.
        compliance_stiffness: Vec<f64> = Vec::new(), "compliance.stiffness";
        /// Its damping along the same axes (N·s/m, three values >= 0).
        compliance_damping: Vec<f64> = vec![0.0, 0.0, 0.0], "compliance.damping";
    }
}

impl ContactParameters {
    /// The contact world: one plane per stiffness value, every list of that length (three
    /// values per plane for points and normals); damping and friction may be left empty.
    fn contact(&self) -> Result<ContactWorld, ParamError> {
        let k = self.contact_stiffness.len();
        let need = |name: &str, v: &[f64], per: usize, optional: bool| -> Result<(), ParamError> {
            if v.len() == per * k || (optional && v.is_empty()) {
                Ok(())
            } else {
                Err(ParamError(format!(
                    "parameter '{name}' needs {} values ({per} per contact surface, {k} surfaces from contact.stiffness), got {}",
                    per * k,
                    v.len()
                )))
            }
        };
        need("contact.points", &self.contact_points, 3, false)?;
        need("contact.normals", &self.contact_normals, 3, false)?;
        need("contact.damping", &self.contact_damping, 1, true)?;
        need("contact.friction", &self.contact_friction, 1, true)?;
        let v3 = |v: &[f64], i: usize| Vector3::new(v[3 * i], v[3 * i + 1], v[3 * i + 2]);
        let or0 = |v: &[f64], i: usize| v.get(i).copied().unwrap_or(0.0);
        let planes = (0..k)
            .map(|i| {
                ContactPlane::new(
                    v3(&self.contact_points, i),
                    v3(&self.contact_normals, i),
                    self.contact_stiffness[i],
                    or0(&self.contact_damping, i),
                    or0(&self.contact_friction, i),
                )
                .map_err(|e| ParamError(format!("contact surface {i}: {e}")))
            })
            .collect::<Result<Vec<_>, _>>()?;
        Ok(ContactWorld { planes, boxes: self.boxes()? })
    }

    /// The boxes: one per contact.box_stiffness value, three values per box for the centres,
    /// orientations (or none) and sizes; damping and friction may be left empty.
    fn boxes(&self) -> Result<Vec<ContactBox>, ParamError> {
        let k = self.box_stiffness.len();
        let lists: [(&str, &Vec<f64>, usize, bool); 5] = [
            ("contact.box_centers", &self.box_centers, 3, false),
            ("contact.box_rpy", &self.box_rpy, 3, true),
            ("contact.box_sizes", &self.box_sizes, 3, false),
            ("contact.box_damping", &self.box_damping, 1, true),
            ("contact.box_friction", &self.box_friction, 1, true),
        ];
        for (name, v, per, optional) in lists {
            if v.len() != per * k && !(optional && v.is_empty()) {
                return Err(ParamError(format!(
                    "parameter '{name}' needs {} values ({per} per box, {k} boxes from contact.box_stiffness), got {}",
                    per * k,
                    v.len()
                )));
            }
        }
        let v3 = |v: &[f64], i: usize| Vector3::new(v[3 * i], v[3 * i + 1], v[3 * i + 2]);
        let or0 = |v: &[f64], i: usize| v.get(i).copied().unwrap_or(0.0);
        (0..k)
            .map(|i| {
                let rot = if self.box_rpy.is_empty() {
                    nalgebra::Matrix3::identity()
                } else {
                    let r = v3(&self.box_rpy, i);
                    nalgebra::Rotation3::from_euler_angles(r.x, r.y, r.z).into_inner()
                };
                ContactBox::new(
                    v3(&self.box_centers, i),
                    rot,
                    v3(&self.box_sizes, i),
                    self.box_stiffness[i],
                    or0(&self.box_damping, i),
                    or0(&self.box_friction, i),
                )
                .map_err(|e| ParamError(format!("contact box {i}: {e}")))
            })
            .collect()
    }

    fn sensor(&self) -> Result<SensorModel, ParamError> {
        let six = |name: &str, v: &[f64]| match v.len() {
            0 => Ok(Wrench::zeros()),
            6 => Ok(Wrench::from_column_slice(v)),
            got => Err(ParamError(format!("parameter '{name}' needs 6 values or none, got {got}"))),
        };
        let (bias, drift) = (six("sensor.bias", &self.sensor_bias)?, six("sensor.drift", &self.sensor_drift)?);
        let com = vector3("sensor.payload.com", &self.sensor_payload_com)?;
        let payload = Payload { mass: self.sensor_payload_mass, com };
        SensorModel::new(self.sensor_noise, bias)
            .and_then(|s| s.with_load(drift, payload))
            .map_err(|e| ParamError(e.to_string()))
    }
}

pub struct Config {
    pub servo: ServoParams,
    pub plant: PlantConfig,
    pub initial_positions: Vec<f64>,
    /// What the motors can keep (empty without motors).
    pub limits: Vec<ActuatorLimit>,
}

impl DcMotorParameters {
    /// compliance.stiffness and .damping: three values each, or no stiffness (a rigid tool).
    fn compliance(&self) -> Result<Option<RemoteCentreCompliance>, ParamError> {
        let (k, d) = (&self.compliance_stiffness, &self.compliance_damping);
        if k.is_empty() {
            return Ok(None);
        }
        let (k, d) = (vector3("compliance.stiffness", k)?, vector3("compliance.damping", d)?);
        RemoteCentreCompliance::new(k, d).map(Some).map_err(|e| ParamError(e.to_string()))
    }

    /// The task-space gains of the stiffness and impedance laws on the task's rows (none for the
    /// joint-space laws, which must not be given them).
    fn cartesian(&self, task: &TaskSpace) -> Result<Option<CartesianGains>, ParamError> {
        let (k, d, m, kf) =
            (&self.cartesian_stiffness, &self.cartesian_damping, &self.cartesian_mass, &self.cartesian_force_gain);
        if !matches!(self.law, ControlLaw::Stiffness | ControlLaw::Impedance) {
            if k.is_empty() && d.is_empty() && m.is_empty() && kf.is_empty() {
                return Ok(None);
            }
            return Err(ParamError(format!(
                "parameters 'cartesian.*' are for control.law stiffness or impedance, not {:?}",
                self.law
            )));
        }
        if task.is_tool_axis() {
            return Err(ParamError(format!(
                "control.law {:?} needs a task in the base frame (pose, position, planar or planar_position), not tool_axis",
                self.law
            )));
        }
        if self.law == ControlLaw::Stiffness && !m.is_empty() {
            return Err(ParamError("parameter 'cartesian.mass' is for control.law impedance only".into()));
        }
        let full = self.law == ControlLaw::Impedance && !m.is_empty();
        let mut lists = vec![("cartesian.stiffness", k), ("cartesian.damping", d)];
        if full {
            lists.push(("cartesian.mass", m));
        }
        if !kf.is_empty() {
            lists.push(("cartesian.force_gain", kf));
        }
        for (name, v) in lists {
            if v.len() != 6 {
                return Err(ParamError(format!(
                    "parameter '{name}' needs 6 values (x, y, z, rx, ry, rz of the base frame), got {}",
                    v.len()
                )));
            }
        }
        let rows = |v: &[f64]| -> Vec<f64> { task.rows().iter().map(|&r| v[r]).collect() };
        let ones = vec![1.0; task.dim()];
        let mass = if full { rows(m) } else { ones.clone() };
        let force_gain = if kf.is_empty() { ones } else { rows(kf) };
        let gains = ImpedanceGains::diagonal(&mass, &rows(d), &rows(k), &force_gain)
            .map_err(|e| ParamError(format!("cartesian.*: {e}")))?;
        let impedance = if full { ImpedanceLaw::Full } else { ImpedanceLaw::Simplified };
        Ok(Some(CartesianGains { task: *task, gains, impedance }))
    }

    fn into_config(
        self,
        motors: Vec<MotorParams>,
        n: usize,
        task: &TaskSpace,
        (contact, sensor): (ContactWorld, SensorModel),
    ) -> Result<DcMotorConfig, ParamError> {
        let r = |v: &PerJoint, name: &str| v.resolve(name, n);
        let cartesian = self.cartesian(task)?;
        let compliance = self.compliance()?;
        Ok(DcMotorConfig {
            cartesian,
            compliance,
            contact,
            sensor,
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
    if s.hold_time > s.command_timeout {
        return Err(ParamError(format!(
            "parameter 'hold_time' ({} s) must be at most command_timeout ({} s): the servo brakes by then",
            s.hold_time, s.command_timeout
        )));
    }
    let initial_positions = if s.initial_positions.is_empty() {
        model.joints.iter().map(|j| if j.lower.is_finite() { 0.5 * (j.lower + j.upper) } else { 0.0 }).collect()
    } else {
        s.initial_positions.clone()
    };
    let actuators: ActuatorParameters = setup.parameters()?;
    let (limits, _) = actuators.limits(model)?;
    let world: ContactParameters = setup.parameters()?;
    let (contact, sensor) = (world.contact()?, world.sensor()?);
    let plant = match actuators.motors(n)? {
        None => {
            setup.declare::<DcMotorParameters>();
            let p: SecondOrderParameters = setup.parameters()?;
            let (natural_frequency, damping_ratio) = (p.natural_frequency, p.damping_ratio);
            PlantConfig::SecondOrder { natural_frequency, damping_ratio, contact, sensor }
        }
        Some(motors) => {
            let p: DcMotorParameters = setup.parameters()?;
            setup.declare::<SecondOrderParameters>();
            let task = setup.common.task_space();
            PlantConfig::DcMotor(Box::new(p.into_config(motors, n, &task, (contact, sensor))?))
        }
    };
    let servo = ServoParams {
        rate_hz: s.rate_hz,
        substeps,
        command_timeout: s.command_timeout,
        hold_periods: (s.hold_time * s.rate_hz).round() as usize,
        stop_deceleration: s.stop_deceleration,
        resume_tolerance: s.resume_tolerance,
        resume_speed: s.resume_speed,
        status_rate_hz: STATUS_RATE_HZ,
        external_wrench_duration: s.external_wrench_duration,
        max_contact_force: s.max_contact_force,
        wrench_tare_samples: s.wrench_tare_samples as usize,
        // Twice what the motors keep with half their torque left, about what full torque gives:
        // a command beyond it cannot be followed, and one within it is not changed. Every
        // joint's, or none: the bound is per joint by index.
        max_acceleration: if limits.iter().all(|l| l.acceleration.is_finite() && l.acceleration > 0.0) {
            limits.iter().map(|l| 2.0 * l.acceleration).collect()
        } else {
            Vec::new()
        },
    };
    Ok(Config { servo, plant, initial_positions, limits })
}
/// Logs the gain design of every joint; with `--design` prints it and exits (0), or exits 2
/// when the plant has no design.
pub fn log_design(names: &[String], design: &[GainDesign], limits: &[ActuatorLimit], design_only: bool) {
    log_limits(limits);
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
            let l = limits.iter().find(|l| &l.joint == name);
            let (v, a, urdf) =
                l.map_or((f64::NAN, f64::NAN, f64::NAN), |l| (l.velocity, l.acceleration, l.urdf_velocity));
            println!(
                "{name} KP {:.6} KD {:.6} Ie {:.6e} Kae {:.6e} e_rp_per_tau0 {:.6e} wr {wr} resonance_ok {} max_velocity {v:.6} urdf_velocity {urdf:.6} max_acceleration {a:.6} speed_ok {}",
                d.kp, d.kd, d.ie, d.kae, d.error_per_tau0, d.resonance_ok, v >= TRACKING_MARGIN * urdf
            );
        }
        std::process::exit(0);
    }
}
