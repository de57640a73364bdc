//! The controller's parameters, declared once; `validate` turns them into the resolver's and
//! the logic's types with the rules across parameters.

use manipulator_core::actuator::ActuatorLimit;
use manipulator_core::force::Admittance;
use manipulator_core::payload::Payload;
use manipulator_core::redundancy::{CriterionGains, Regularisation, ResolverConfig, SecondaryTask, SingularityScaling};
use manipulator_core::RobotModel;
use node_logic::hybrid_force::ForceParams;
use node_logic::kinematic_controller::{AccelerationLaw, ControllerParams, KinematicController};
use node_logic::status::{FEEDBACK_PERIOD, STATUS_RATE_HZ};
use node_logic::wrench::{SensorParams, MAX_TARE_SAMPLES};
use serde::{Deserialize, Serialize};
use suite_ros::convert::SensorMount;
use suite_ros::declare::Live;
use suite_ros::params::vector3;
use suite_ros::robot::CommonParameters;
use suite_ros::{ParamError, PerJoint};

/// Where the joint reference goes: our servo, or a ros2_controllers controller.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum OutputKind {
    /// manipulator_msgs/JointReference (q*, q̇*, q̈*) for joint_servo.
    JointReference,
    /// std_msgs/Float64MultiArray of q* for forward_command_controller (position interface).
    ForwardPosition,
    /// std_msgs/Float64MultiArray of q̇* for forward_command_controller (velocity interface).
    ForwardVelocity,
    /// trajectory_msgs/JointTrajectory with one point one period ahead.
    JointTrajectory,
}
suite_ros::choice_parameter!(OutputKind);

suite_ros::parameters! {
    /// The kinematic controller's parameters.
    pub struct ControllerParameters {
        /// Control rate (Hz).
        rate_hz: f64 = 1000.0, "rate_hz", "in (0, 10000]", |v| v > 0.0 && v <= 10000.0;
        /// Kp of the closed loop V = V* + Kp (X* − X) (1/s).
        pose_gain: Live<f64> = 20.0, "pose_gain", ">= 0 (1/s)", |v| v >= 0.0;
        /// δ0 of the damped pseudo-inverse: δ = δ0 (1 − w/w0)² for w < w0.
        delta0: Live<f64> = 0.0, "regularisation.delta0", ">= 0", |v| v >= 0.0;
        /// w0 below which the damping acts.
        w0: Live<f64> = 0.0, "regularisation.w0", ">= 0", |v| v >= 0.0;
        /// Null-space gain on the gradient of Yoshikawa's w.
        manipulability: Live<f64> = 0.0, "criterion.manipulability", ">= 0", |v| v >= 0.0;
        /// Null-space gain on the gradient of the joint-limit distance.
        joint_limits: Live<f64> = 0.0, "criterion.joint_limits", ">= 0", |v| v >= 0.0;
        /// Posture target q2* of a secondary joint task (rad or m, one per joint); empty: none.
        joint_target: Vec<f64> = Vec::new(), "null_space.joint_target";
        /// Gain H = gain·I of that secondary task (1/s).
        joint_gain: Live<f64> = 0.0, "null_space.joint_gain", ">= 0 (1/s)", |v| v >= 0.0;
        /// Keep every joint within its speed limit (the URDF's, tightened to what its motor keeps): joints are taken out of the null space, then the reference is slowed.
        limit_velocity: Live<bool> = true, "limit_velocity";
        /// Bound on the change of dq* per second (rad/s²), tightened to what the motors keep; 0 for every joint: the motors' bound only (none without motors).
        max_joint_acceleration: PerJoint = 50.0, "max_joint_acceleration", ">= 0 (rad/s²)", |v| v >= 0.0;
        /// The share of that bound that brakes q* before a position limit; the rest is the servo's headroom, so that the measured joint stops at the limit, not past it.
        limit_braking_share: Live<f64> = 0.25, "limit_braking_share", "in (0, 1]", |v| v > 0.0 && v <= 1.0;
        /// Yoshikawa w below which the reference is slowed near a singularity (unless the motion raises w); 0: off.
        singularity_lower: Live<f64> = 0.0, "singularity.lower", ">= 0", |v| v >= 0.0;
        /// w at which the reference halts (below singularity.lower).
        singularity_hard: Live<f64> = 0.0, "singularity.hard", ">= 0", |v| v >= 0.0;
        /// Seconds before a Cartesian or joint reference counts as stale.
        reference_timeout: Live<f64> = 0.05, "reference_timeout", "> 0 (s)", |v| v > 0.0;
        /// Seconds before a jog command counts as stale.
        jog_timeout: Live<f64> = 0.1, "jog_timeout", "> 0 (s)", |v| v > 0.0;
        /// Seconds without joint_states before q* is held.
        state_timeout: Live<f64> = 0.5, "state_timeout", "> 0 (s)", |v| v > 0.0;
        /// When the measured arm is this far from q* (the servo stopped following), q* restarts from the measured state (rad or m).
        max_tracking_error: Live<f64> = 0.2, "max_tracking_error", "> 0 (rad or m)", |v| v > 0.0;
        /// The longest time a late cycle integrates q* over, one resolver step per missed period (s): after a pause up to this long q* is where it would have been; keep it at the servo's hold_time, which moves its reference on for as long.
        max_catch_up: Live<f64> = 0.025, "max_catch_up", ">= 0 (s)", |v| v >= 0.0;
        /// A cycle this long after the last (the controller paused) makes q* wait for the arm to come to rest and restart there, along the pose error; keep it at the servo's command_timeout, after which the servo has braked on its own and would otherwise pursue q* in joint space, off the path (s; joint_reference output only: the ros2_control controllers hold their last command instead).
        late_restart: Live<f64> = 0.05, "late_restart", "> 0 (s)", |v| v > 0.0;
        /// While q* is at rest with no reference and no force control, the loop runs and the joint reference is sent at this rate instead of every cycle (Hz; 0: every cycle); a new reference waits at most one such period. Keep it well above 1/command_timeout of the servo, which holds between commands.
        idle_command_rate_hz: f64 = 100.0, "idle_command_rate_hz", ">= 0 (Hz)", |v| v >= 0.0;
        /// joint_states are asked for at most once per this (s): q* is integrated from its own state, and the measured one serves the watchdogs, the restart and the wrench's frame, not the loop (DDS TIME_BASED_FILTER, which the suite's servo honours; 0: every sample).
        state_sample_period: f64 = 0.01, "state_sample_period", "in [0, 0.1] (s)", |v| (0.0..=0.1).contains(&v);
        /// The wrench (`wrench`) is asked for at most once per this (s; 0: every sample).
        wrench_sample_period: f64 = 0.005, "wrench_sample_period", "in [0, 0.1] (s)", |v| (0.0..=0.1).contains(&v);
        /// Run each cycle on a joint_states sample (a ros2_control driver's, published once per its period) instead of on the node's own timer, rate_hz then being the driver's rate: the command of each driver period is computed from that period's state and reaches the driver before its next one, so no period gets two commands or none when the two loops are not in phase (after 2.5 periods without a sample a cycle runs anyway); cycles are counted by the driver's stamps, and on forward_position and joint_trajectory each command stays within 1.25·|q̇*|·period of the target the driver holds when it takes it (judged on the stamps, which must be on this node's clock: one host or PTP), so a period that got no command is not followed by a double step.
        sync_to_joint_states: bool = false, "sync_to_joint_states";
        /// Seconds a cycle may wait for the period's Cartesian sample, at most 0.9/rate_hz (0: never).
        reference_sync_wait: f64 = 0.0008, "reference_sync_wait", ">= 0 (s)", |v| v >= 0.0;
        /// joint_reference, forward_position, forward_velocity or joint_trajectory.
        output: OutputKind = OutputKind::JointReference, "output";
        /// forward_velocity: the command is q̇* + gain·(q* − q), q from joint_states, while q* moves (the driver's integration then does not drift from q*; the correction at most a tenth of each joint's speed limit); while force control is engaged, q is the driver's setpoint as the speeds sent integrate it (the measured q deflects under a contact force); 0: q̇* alone (1/s).
        velocity_feedback_gain: Live<f64> = 10.0, "velocity_feedback_gain", ">= 0 (1/s)", |v| v >= 0.0;
        /// q̈* sent with q* and q̇*: difference (the change of q̇* over the cycle) or computed (seed 000's J⁺·(V̇ − J̇·q̇*), V̇ = Ẍ* + Kp·(Ẋ* − J·q̇*), while a Cartesian reference drives q* at full speed with no force control; the difference otherwise).
        acceleration: AccelerationLaw = AccelerationLaw::Difference, "acceleration";
        /// Topic of the output (empty: joint_command, or the ros2_controllers controller's command topic).
        output_topic: String = "", "output_topic";
        /// Admittance M* on the base frame's x, y, z, rx, ry, rz (kg, kg·m²; six values, > 0): the measured wrench on `wrench` offsets the reference by M*·ẍ + D*·ẋ + K*·x = F. Empty: no admittance.
        admittance_mass: Live<Vec<f64>> = Vec::new(), "admittance.mass", "> 0 (kg, kg·m²)", |v| v > 0.0;
        /// Admittance D* (N·s/m, N·m·s/rad; six values, >= 0). M*, D* and K* may change at run time when an admittance was set at start-up; the offset and its rate carry over, so the reference does not step.
        admittance_damping: Live<Vec<f64>> = Vec::new(), "admittance.damping", ">= 0 (N·s/m, N·m·s/rad)", |v| v >= 0.0;
        /// Admittance K* (N/m, N·m/rad; six values, >= 0; 0: the tool drifts with the push).
        admittance_stiffness: Live<Vec<f64>> = Vec::new(), "admittance.stiffness", ">= 0 (N/m, N·m/rad)", |v| v >= 0.0;
        /// Force goals (force_goal): K_f, the tool's speed along a force axis per newton of force error (m/s/N); against a surface of stiffness k the force settles with the time constant 1/(k·K_f).
        force_gain: Live<f64> = 0.0005, "force.gain", "> 0 (m/s/N)", |v| v > 0.0;
        /// K_i, the speed per newton-second of integrated force error (m/s/(N·s)); 0: none (the loop already integrates the position).
        force_integral_gain: Live<f64> = 0.0, "force.integral_gain", ">= 0 (m/s/(N·s))", |v| v >= 0.0;
        /// The largest speed along a force axis, also the approach's before contact over the goal's approach_distance (m/s).
        force_max_speed: Live<f64> = 0.01, "force.max_speed", "> 0 (m/s)", |v| v > 0.0;
        /// The approach's speed past the goal's approach_distance, at which the tool touches (at most force.max_speed): the impact overshoots the setpoint by about k·v·t_r on a surface of stiffness k, t_r the loop's reaction time (a few cycles), so it is chosen for the stiffest surface expected (m/s).
        force_touch_speed: Live<f64> = 0.0025, "force.touch_speed", "> 0 (m/s)", |v| v > 0.0;
        /// The approach's acceleration and deceleration along the setpoint (m/s²).
        force_approach_acceleration: Live<f64> = 0.5, "force.approach_acceleration", "> 0 (m/s²)", |v| v > 0.0;
        /// ρ, the force loop's rate in contact that the gain is raised to on a soft surface: K_f = max(force.gain, ρ/k̂), k̂ the contact's stiffness sensed at the touch (the force over the commanded depth at 80 % of the setpoint), so the force settles with 1/ρ on any surface softer than ρ/force.gain; 0: force.gain alone (1/s).
        force_bandwidth: Live<f64> = 0.0, "force.bandwidth", ">= 0 (1/s)", |v| v >= 0.0;
        /// K_m, the turning speed about a force-controlled rotation axis per N·m of moment error (rad/s/(N·m)): a zero moment setpoint lets the tool yield to a moment until it vanishes.
        force_moment_gain: Live<f64> = 0.1, "force.moment_gain", "> 0 (rad/s/(N·m))", |v| v > 0.0;
        /// The largest turning speed about a force-controlled rotation axis (rad/s).
        force_max_angular_speed: Live<f64> = 0.1, "force.max_angular_speed", "> 0 (rad/s)", |v| v > 0.0;
        /// The largest moment setpoint accepted (N·m).
        force_max_moment: Live<f64> = 5.0, "force.max_moment", "> 0 (N·m)", |v| v > 0.0;
        /// The exerted force along the setpoint that counts as contact (N).
        force_contact_force: Live<f64> = 1.0, "force.contact_force", "> 0 (N)", |v| v > 0.0;
        /// A force goal that has touched nothing this long is aborted and holds (s), unless the goal gives its own.
        force_contact_timeout: Live<f64> = 5.0, "force.contact_timeout", "> 0 (s)", |v| v > 0.0;
        /// The largest force setpoint accepted (N).
        force_max_force: Live<f64> = 50.0, "force.max_force", "> 0 (N)", |v| v > 0.0;
        /// The frame_id of a force/torque sensor mounted on the tool, as its driver reports wrenches (force_torque_sensor_broadcaster); empty: the wrench comes in the tip link's or the base frame.
        sensor_frame: String = "", "sensor.frame";
        /// Origin of that sensor frame in the tip link's frame (x, y, z in m).
        sensor_xyz: Vec<f64> = vec![0.0, 0.0, 0.0], "sensor.xyz";
        /// Orientation of that sensor frame in the tip link's frame (roll, pitch, yaw in rad).
        sensor_rpy: Vec<f64> = vec![0.0, 0.0, 0.0], "sensor.rpy";
        /// Readings at rest that a tare (service ~/tare_sensor) and a static pose of the payload's identification (~/capture_payload_pose) average.
        sensor_tare_samples: Live<f64> = 100.0, "sensor.tare_samples", "an integer in [1, 1000]", |v| (1.0..=MAX_TARE_SAMPLES as f64).contains(&v) && v.fract() == 0.0;
        /// Cut-off of the first-order low-pass filter on the wrench, after the tare and the payload (Hz; below rate_hz/2); 0: unfiltered.
        sensor_lowpass_hz: Live<f64> = 0.0, "sensor.lowpass_hz", ">= 0 (Hz)", |v| v >= 0.0;
        /// Mass of the tool's payload, whose weight is taken off every reading (kg); ~/capture_payload_pose sets it once identified.
        payload_mass: Live<f64> = 0.0, "payload.mass", ">= 0 (kg)", |v| v >= 0.0;
        /// Centre of mass of that payload (x, y, z in m, tip link frame, from the tool point).
        payload_com: Live<Vec<f64>> = vec![0.0, 0.0, 0.0], "payload.com";
    }
}

/// The gains and timeouts a run-time parameter change reaches: written into the resolver and the
/// controller logic (taken on the next cycle).
pub fn apply_live(p: &ControllerParameters, logic: &mut KinematicController) {
    match p.sensor_params() {
        Ok(s) => logic.sensor_mut().set_params(s),
        Err(e) => log::warn!("{e}: the sensor's cleaning is unchanged"),
    }
    if let Err(e) = p.write_live_gains(&mut logic.resolver_mut().config) {
        log::warn!("{e}: the slow-down is unchanged");
    }
    logic.set_params(p.controller_params());
    if let Some(f) = logic.force_mut() {
        f.set_params(p.force_params());
    }
    if let Some(a) = logic.admittance_mut() {
        let (m, d, k) = (&p.admittance_mass.0, &p.admittance_damping.0, &p.admittance_stiffness.0);
        if let Err(e) = a.set_gains(m, d, k) {
            log::warn!("admittance: {e}: its gains are unchanged");
        }
    }
}

/// The rule a run-time change of admittance.mass, .damping or .stiffness meets besides each
/// value's range: six values, and an admittance set at start-up (there is none to change
/// otherwise). Checked when the value is set, so `ros2 param set` answers with the reason.
pub fn admittance_rule(configured: bool) -> impl Fn(&str, &[f64]) -> Result<(), String> + Send + Sync + 'static {
    move |name, v| match (configured, v.len()) {
        (false, _) => Err(format!(
            "parameter '{name}': no admittance was set at start-up (admittance.* empty), so there is none to change"
        )),
        (true, 6) => Ok(()),
        (true, n) => Err(format!("parameter '{name}' needs 6 values (x, y, z, rx, ry, rz of the base frame), got {n}")),
    }
}

/// The rule of a run-time change of payload.com: three values (x, y, z).
pub fn payload_com_rule(name: &str, v: &[f64]) -> Result<(), String> {
    vector3(name, v).map(|_| ()).map_err(|e| e.0)
}

pub struct Config {
    pub resolver: ResolverConfig,
    /// The posture target of the joint-position null-space task (empty: none).
    pub joint_target: Vec<f64>,
    pub controller: ControllerParams,
    pub reference_sync_wait: f64,
    pub sync_to_joint_states: bool,
    pub output: OutputKind,
    pub output_topic: String,
    /// The admittance on the measured wrench, if configured.
    pub admittance: Option<Admittance>,
    /// A force/torque sensor's mount on the tool, if its frame is named.
    pub sensor: Option<SensorMount>,
    pub sensor_params: SensorParams,
}

impl ControllerParameters {
    fn controller_params(&self) -> ControllerParams {
        ControllerParams {
            rate_hz: self.rate_hz,
            reference_timeout: self.reference_timeout.0,
            jog_timeout: self.jog_timeout.0,
            state_timeout: self.state_timeout.0,
            max_tracking_error: self.max_tracking_error.0,
            status_rate_hz: STATUS_RATE_HZ,
            idle_command_rate_hz: self.idle_command_rate_hz,
            max_catch_up: self.max_catch_up.0,
            // The ros2_control command controllers hold the last command instead of braking on
            // their own: a forward_velocity arm silent until at rest never came to rest.
            late_restart: if self.output == OutputKind::JointReference { self.late_restart.0 } else { f64::INFINITY },
            acceleration: self.acceleration,
            velocity_feedback_gain: if self.output == OutputKind::ForwardVelocity {
                self.velocity_feedback_gain.0
            } else {
                0.0
            },
        }
    }

    /// The force loop's parameters (the wrench counts as silent after state_timeout, as the
    /// joint states do).
    pub fn force_params(&self) -> ForceParams {
        ForceParams {
            gain: self.force_gain.0,
            integral_gain: self.force_integral_gain.0,
            max_speed: self.force_max_speed.0,
            touch_speed: self.force_touch_speed.0,
            approach_acceleration: self.force_approach_acceleration.0,
            bandwidth: self.force_bandwidth.0,
            moment_gain: self.force_moment_gain.0,
            max_angular_speed: self.force_max_angular_speed.0,
            max_moment: self.force_max_moment.0,
            contact_force: self.force_contact_force.0,
            contact_timeout: self.force_contact_timeout.0,
            max_force: self.force_max_force.0,
            wrench_timeout: self.state_timeout.0,
            feedback_period: FEEDBACK_PERIOD,
        }
    }

    /// The gains a run-time change reaches, into `r`: at start-up and for live changes alike.
    /// The singularity rule is checked here, once; when it fails `r`'s slow-down is left as it was.
    fn write_live_gains(&self, r: &mut ResolverConfig) -> Result<(), ParamError> {
        r.pose_gain = self.pose_gain.0;
        r.regularisation = Regularisation { delta0: self.delta0.0, w0: self.w0.0 };
        r.criterion = CriterionGains { manipulability: self.manipulability.0, joint_limits: self.joint_limits.0 };
        r.limit_velocity = self.limit_velocity.0;
        r.limit_braking_share = self.limit_braking_share.0;
        for t in &mut r.secondary {
            if let SecondaryTask::JointPosition { gain } = t {
                gain.iter_mut().for_each(|g| *g = self.joint_gain.0);
            }
        }
        let singularity = SingularityScaling { lower: self.singularity_lower.0, hard: self.singularity_hard.0 };
        if singularity.lower > 0.0 && singularity.hard >= singularity.lower {
            return Err(ParamError(format!(
                "parameter 'singularity.hard' must be below singularity.lower ({}), got {}",
                singularity.lower, singularity.hard
            )));
        }
        r.singularity = singularity;
        Ok(())
    }

    /// The rules across parameters, and the typed configuration.
    /// `limits` are what the motors keep (empty without motors).
    pub fn validate(
        &self,
        common: &CommonParameters,
        model: &RobotModel,
        limits: &[ActuatorLimit],
    ) -> Result<Config, ParamError> {
        let n = model.nq();
        let mut c = ResolverConfig::new(common.task_space());
        self.write_live_gains(&mut c)?;
        c.limit_position = true;
        let acc = self.max_joint_acceleration.resolve("max_joint_acceleration", n)?;
        let acc = if acc.iter().all(|&a| a > 0.0) {
            acc
        } else if acc.iter().all(|&a| a == 0.0) {
            vec![f64::INFINITY; n]
        } else {
            return Err(ParamError(
                "parameter 'max_joint_acceleration' must be > 0 for every joint, or 0 for all".into(),
            ));
        };
        // The same bound the motors can keep, as the servo derives it.
        let acc: Vec<f64> =
            acc.iter().enumerate().map(|(i, &a)| limits.get(i).map_or(a, |l| a.min(l.acceleration))).collect();
        c.max_acceleration = if acc.iter().all(|a| a.is_finite()) { acc } else { Vec::new() };
        if !self.joint_target.is_empty() {
            if self.joint_target.len() != n {
                return Err(ParamError(format!(
                    "parameter 'null_space.joint_target' needs {n} values, got {}",
                    self.joint_target.len()
                )));
            }
            c.secondary.push(SecondaryTask::JointPosition { gain: vec![self.joint_gain.0; n] });
        }
        if self.reference_sync_wait > 0.9 / self.rate_hz {
            return Err(ParamError(format!(
                "parameter 'reference_sync_wait' must be in [0, 0.9/rate_hz] (s), got {}",
                self.reference_sync_wait
            )));
        }
        let controller = self.controller_params();
        let admittance = self.admittance(1.0 / self.rate_hz)?;
        let sensor = self.sensor_mount()?;
        let sensor_params = self.sensor_params()?;
        let output_topic = if !self.output_topic.is_empty() {
            self.output_topic.clone()
        } else {
            match self.output {
                OutputKind::ForwardPosition => "/forward_position_controller/commands",
                OutputKind::ForwardVelocity => "/forward_velocity_controller/commands",
                OutputKind::JointTrajectory => "/joint_trajectory_controller/joint_trajectory",
                OutputKind::JointReference => "joint_command",
            }
            .to_string()
        };
        Ok(Config {
            resolver: c,
            joint_target: self.joint_target.clone(),
            controller,
            reference_sync_wait: self.reference_sync_wait,
            sync_to_joint_states: self.sync_to_joint_states,
            output: self.output,
            output_topic,
            admittance,
            sensor,
            sensor_params,
        })
    }

    /// The wrist sensor's cleaning: payload.com three finite values, sensor.lowpass_hz below
    /// half the rate (a filter past Nyquist does not filter).
    pub fn sensor_params(&self) -> Result<SensorParams, ParamError> {
        let com = vector3("payload.com", &self.payload_com.0)?;
        if self.sensor_lowpass_hz.0 >= 0.5 * self.rate_hz {
            return Err(ParamError(format!(
                "parameter 'sensor.lowpass_hz' must be below rate_hz/2 ({} Hz), got {}",
                0.5 * self.rate_hz,
                self.sensor_lowpass_hz.0
            )));
        }
        Ok(SensorParams {
            payload: Payload { mass: self.payload_mass.0, com },
            lowpass_hz: self.sensor_lowpass_hz.0,
            tare_samples: self.sensor_tare_samples.0 as usize,
        })
    }

    /// sensor.frame with sensor.xyz and sensor.rpy (three finite values each).
    fn sensor_mount(&self) -> Result<Option<SensorMount>, ParamError> {
        let (p, r) = (vector3("sensor.xyz", &self.sensor_xyz)?, vector3("sensor.rpy", &self.sensor_rpy)?);
        if self.sensor_frame.is_empty() {
            return Ok(None);
        }
        Ok(Some(SensorMount {
            frame: self.sensor_frame.trim_start_matches('/').to_string(),
            rotation: nalgebra::Rotation3::from_euler_angles(r.x, r.y, r.z).into_inner(),
            offset: p,
        }))
    }

    /// The admittance from admittance.mass, .damping, .stiffness: all empty (none) or six each.
    fn admittance(&self, dt: f64) -> Result<Option<Admittance>, ParamError> {
        let (m, d, k) = (&self.admittance_mass.0, &self.admittance_damping.0, &self.admittance_stiffness.0);
        if m.is_empty() && d.is_empty() && k.is_empty() {
            return Ok(None);
        }
        for (name, v) in [("admittance.mass", m), ("admittance.damping", d), ("admittance.stiffness", k)] {
            if v.len() != 6 {
                return Err(ParamError(format!(
                    "parameter '{name}' needs 6 values (x, y, z, rx, ry, rz of the base frame) when an admittance is set, got {}",
                    v.len()
                )));
            }
        }
        Admittance::new(m, d, k, dt).map(Some).map_err(|e| ParamError(format!("admittance: {e}")))
    }
}
