//! The kinematic controller's behaviour (seed 000 §5.2): each cycle, turn the newest fresh
//! reference into the next joint reference q*, integrating q* += dq*·dt over the time that
//! really passed.
//!
//! - Sources: a Cartesian reference stream, a joint reference stream (passed through within
//!   the limits) and jogging twists; the newest fresh one wins. Without any, q* comes to rest
//!   within the acceleration bound instead of stopping in one cycle.
//! - Jogging: the reference pose is where q* is, so only the twist acts.
//! - Watchdogs: stale `joint_states` hold q* and send no command (the servo brakes and holds on
//!   its own). When they return, or when the arm is more than
//!   `max_tracking_error` from q* (the servo braked and held elsewhere), q* restarts from the
//!   measured state, clamped into the limits, so nothing jumps. After a cycle later than
//!   `late_restart` in motion (the process paused past the servo's command timeout) no command
//!   goes out until the arm is at rest, and q* restarts there.
//! - q̈* for the servo's feedforward is the difference of consecutive dq* (the resolver works at
//!   velocity level).
//! - At rest with no source the command goes out at `idle_command_rate_hz`, not every cycle:
//!   the servo holds between commands (as MoveIt Servo stops publishing when its commands end).
//!   The measured state and the wrench are sampled likewise (the node asks the servo for one
//!   sample per few periods), except the wrench while force control needs every sample
//!   ([`KinematicController::wants_every_wrench`]).
//! - Admittance (seed 000 §5.4 for a position-controlled arm, optional): the measured wrench on
//!   the tool drives M*·ẍ_c + D*·ẋ_c + K*·x_c = F, and the offset x_c (with its rate) is added to
//!   the Cartesian reference; with no source, to the pose where the arm came to rest. The tool
//!   then yields to a push as the chosen impedance would, and K*⁻¹·F is its steady deflection.

use manipulator_core::dynamics::GRAVITY;
use manipulator_core::force::Admittance;
use manipulator_core::kinematics::{fk_and_jacobian, forward_kinematics, KinematicsData};
use manipulator_core::linalg::max_abs_difference;
use manipulator_core::redundancy::{CartesianReference, RedundancyResolver, ResolverStatus};
use manipulator_core::spatial::{self, rotation_exp, Frame};
use manipulator_core::{RobotModel, Twist, Wrench};
use nalgebra::Vector6;

use crate::hybrid_force::{ForceAnswer, ForceRequest, HybridForce};
use crate::status::{LogThrottle, Status, StatusCode, StatusLatch};
use crate::types::Stamp;
use crate::wrench::{FrameWrench, SensorParams, SensorPipeline};

#[derive(Debug, Clone, PartialEq)]
pub struct ControllerParams {
    pub rate_hz: f64,
    /// A Cartesian or joint reference older than this (s) no longer drives q*.
    pub reference_timeout: f64,
    /// A jog twist older than this (s) no longer drives q*.
    pub jog_timeout: f64,
    /// joint_states older than this (s) are stale: q* is held.
    pub state_timeout: f64,
    /// Restart from the measured state when it is farther than this from q* (rad or m).
    pub max_tracking_error: f64,
    /// The longest time a late cycle integrates q* over (s, the node's `max_catch_up`): set to
    /// the servo's hold, so that after a pause up to that long q* comes back where the servo has
    /// moved its reference on to. Bounded to 5 ms, q* resumed 10 ms behind after a 15 ms pause,
    /// the servo stepped back onto it, and the tip left its line by up to 1 mm.
    pub max_catch_up: f64,
    /// A cycle this long after the last (s, the node's `late_restart`): the controller was
    /// silent past the servo's command_timeout, so the servo has braked on its own; q* waits for
    /// the arm to come to rest and restarts there.
    pub late_restart: f64,
    pub status_rate_hz: f64,
    /// While q* is at rest with no source, the command is sent at this rate, not every cycle
    /// (Hz; 0: every cycle). The servo holds between commands, so a rest command repeated
    /// 1000 times a second told it nothing new; what it saves is most of an idle arm's traffic.
    pub idle_command_rate_hz: f64,
    /// K of the velocity command q̇* + K·(q* − q) for a velocity interface (1/s; 0: q̇* alone).
    /// Such a driver integrates the speeds over its own steps: without the measured position
    /// fed back, the timing jitter of two loops stays as position error.
    pub velocity_feedback_gain: f64,
    /// How q̈*, the servo's feedforward, is made.
    pub acceleration: AccelerationLaw,
}

/// The joint acceleration q̈* sent with q* and q̇*.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AccelerationLaw {
    /// The change of q̇* over the cycle: the derivative of what is sent as q̇*.
    #[default]
    Difference,
    /// Seed 000's computed acceleration q̈* = J⁺·(V̇ − J̇·q̇*), V̇ = Ẍ* + Kp·(Ẋ* − J·q̇*) the
    /// derivative of the closed loop's V, while a Cartesian reference drives q* at full speed
    /// with no force control; the difference otherwise.
    Computed,
}

/// A Cartesian reference sample with its stamp and the goal it belongs to.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StampedReference {
    pub reference: CartesianReference,
    pub stamp: Stamp,
    pub goal_id: u32,
    /// The reference's acceleration `[v̇; ω̇]` (base frame), for [`AccelerationLaw::Computed`].
    pub accel: Vector6<f64>,
    /// Seconds from the sample's stamp to the cycle that took it (0 when unknown). Within
    /// [0, reference_timeout] the sample counts from its stamp, beyond from the cycle that took
    /// it (an unset stamp, or another host's clock off by more).
    pub age: f64,
}

/// (q*, q̇*) of a joint reference stream, in joint order.
pub type JointSample = (Vec<f64>, Vec<f64>);

/// What arrived since the last cycle, decoded into joint order (`Err` = could not be used).
#[derive(Debug, Clone, Default)]
pub struct ControllerInput {
    pub joint_state: Option<Result<Vec<f64>, String>>,
    pub cartesian: Option<Result<StampedReference, String>>,
    pub joint: Option<Result<JointSample, String>>,
    /// A jog twist `[vx, vy, vz, wx, wy, wz]`.
    pub jog: Option<Result<Twist, String>>,
    /// The wrist sensor's wrench on the tool (for the admittance and the force goals).
    pub wrench: Option<Result<FrameWrench, String>>,
    /// A hybrid force/position goal.
    pub force_goal: Option<ForceRequest>,
    /// A new setpoint for the running force goal: the wrench, and whether it is in the base
    /// frame (otherwise the goal's task frame).
    pub goal_wrench: Option<Result<(Wrench, bool), String>>,
}

/// A service call on the wrist sensor.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SensorRequest {
    /// The bias from the mean reading at rest (the tool touching nothing).
    Tare,
    /// The mean reading at rest kept as a static pose of the payload's identification.
    CapturePose,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Source {
    Cartesian,
    Joint,
    Jog,
}

/// What one cycle produced; `None` from [`KinematicController::step`] until the first state.
#[derive(Debug)]
pub struct ControllerOutput<'a> {
    pub position: &'a [f64],
    pub velocity: &'a [f64],
    pub acceleration: &'a [f64],
    /// The command of a velocity interface: q̇* + K·(q* − q) while q* moves, with q the latest
    /// joint_states and the correction bounded per joint; q̇* at rest.
    pub velocity_command: &'a [f64],
    /// The Cartesian sample's stamp and goal id when it drove this cycle with a fresh state.
    pub reference: Option<(Stamp, u32)>,
    pub source: Option<Source>,
    /// The share of the Cartesian reference's speed this cycle followed (1 without one); the
    /// generator slows its time by it.
    pub time_scale: f64,
    /// Whether this cycle's joint reference is to be sent. Not while joint_states are stale: the
    /// held q* may be far from where the servo braked to, and when the link returns it would
    /// reach the servo before the restarted one (the servo brakes and holds on its own).
    pub command: bool,
    pub status: Option<Status>,
    /// The force goals' answers of this cycle.
    pub force: Vec<ForceAnswer>,
    /// At rest with no source and no force control (no admittance, no force goal in the last
    /// [`WRENCH_FULL_RATE_LINGER`] s), with an idle command rate: nothing changes until an
    /// input arrives, so the node may cycle at `idle_command_rate_hz`. The watchdogs are in
    /// seconds; a new source waits at most one idle period.
    pub idle: bool,
}

/// The share of a joint's speed limit below which the arm counts as at rest after a late cycle.
const REST_SPEED_SHARE: f64 = 0.01;

/// Whether q* is the reference the arm follows: the controller's one state.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Continuity {
    /// q* is what the servo follows.
    Following,
    /// joint_states went stale: q* held, no command; it restarts from the measured state when
    /// they return.
    Unmeasured,
    /// A cycle came later than late_restart: the servo has braked along the path on its own.
    /// No command until the arm is at rest; then q* restarts there and the pose error brings
    /// the tip on along its path. (Pursued in joint space from where the servo braked to where
    /// q* had got to, the tip swerved from its line: docs/safety.md.)
    Late,
}

pub struct KinematicController {
    params: ControllerParams,
    model: RobotModel,
    resolver: RedundancyResolver,
    kin: KinematicsData,
    q_star: Option<Vec<f64>>,
    dq: Vec<f64>,
    dq_prev: Vec<f64>,
    ddq: Vec<f64>,
    q_meas: Vec<f64>,
    /// The measured joint velocity: the difference of the last two joint_states taken (∞:
    /// unknown). Unknown again on a late cycle: the first sample taken after a pause can be one
    /// from before it, which over the pause did not move.
    qd_meas: Vec<f64>,
    /// q* − q when the latest joint_states came, q* taken at the start of that cycle.
    q_error: Vec<f64>,
    /// A velocity interface's setpoint as the commands sent integrate it (see
    /// [`KinematicController::set_velocity_command`]).
    q_drive: Vec<f64>,
    velocity_command: Vec<f64>,
    last_cycle: Option<f64>,
    last_state: Option<f64>,
    continuity: Continuity,
    cart: Option<(f64, StampedReference)>,
    joint: Option<(f64, Vec<f64>, Vec<f64>)>,
    jog: Option<(f64, Twist)>,
    manipulability: f64,
    time_scale: f64,
    bad_input: LogThrottle,
    status: StatusLatch,
    admittance: Option<Admittance>,
    /// The last measured wrench in the base frame, cleaned, and when it came.
    wrench: Option<(f64, Wrench)>,
    /// The wrist sensor's tare, payload and filter.
    sensor: SensorPipeline,
    /// Where the arm came to rest without a source (the admittance's reference then).
    anchor: Option<Frame>,
    /// Hybrid force/position goals (none without [`KinematicController::with_force`]).
    force: Option<HybridForce>,
    /// When the next command at rest is due (`None` while q* moves).
    rest_due: Option<f64>,
    /// When a force goal last ran.
    force_seen: Option<f64>,
}

/// Seconds the wrench stays at full rate after a force goal ends: goals come in series, and
/// each switch costs a DDS reader's discovery.
pub const WRENCH_FULL_RATE_LINGER: f64 = 5.0;

impl KinematicController {
    /// The parameters are the declared ones, already checked against their ranges.
    pub fn new(model: &RobotModel, params: ControllerParams, resolver: RedundancyResolver) -> Self {
        let n = model.nq();
        KinematicController {
            status: StatusLatch::new(params.status_rate_hz),
            params,
            model: model.clone(),
            resolver,
            kin: KinematicsData::new(model),
            q_star: None,
            dq: vec![0.0; n],
            dq_prev: vec![0.0; n],
            ddq: vec![0.0; n],
            q_meas: vec![0.0; n],
            qd_meas: vec![f64::INFINITY; n],
            q_error: vec![0.0; n],
            q_drive: vec![0.0; n],
            velocity_command: vec![0.0; n],
            last_cycle: None,
            last_state: None,
            continuity: Continuity::Following,
            cart: None,
            joint: None,
            jog: None,
            manipulability: 0.0,
            time_scale: 1.0,
            bad_input: LogThrottle::new(1.0),
            admittance: None,
            wrench: None,
            sensor: SensorPipeline::new(SensorParams::default(), GRAVITY),
            anchor: None,
            force: None,
            rest_due: None,
            force_seen: None,
        }
    }

    /// Taking hybrid force/position goals.
    pub fn with_force(mut self, force: HybridForce) -> Self {
        self.force = Some(force);
        self
    }

    /// For a change of the force loop's gains at run time.
    pub fn force_mut(&mut self) -> Option<&mut HybridForce> {
        self.force.as_mut()
    }

    /// With an admittance on the measured wrench (its rows `[x, y, z, rx, ry, rz]` of the base
    /// frame, stepped once per cycle).
    pub fn with_admittance(mut self, admittance: Admittance) -> Self {
        self.admittance = Some(admittance);
        self
    }

    /// The admittance, if configured, for a change of its gains at run time.
    pub fn admittance_mut(&mut self) -> Option<&mut Admittance> {
        self.admittance.as_mut()
    }

    /// The wrist sensor's cleaning (see [`SensorPipeline`]), for a change at run time too.
    pub fn sensor_mut(&mut self) -> &mut SensorPipeline {
        &mut self.sensor
    }

    /// A tare of the wrist sensor or a static pose for the payload's identification, asked at
    /// `now` (a service call, answered at once): what was done, or why not.
    pub fn serve_sensor(&mut self, now: f64, request: SensorRequest) -> Result<String, String> {
        let timeout = self.params.state_timeout;
        if self.last_state.is_none() {
            return Err("no joint_states received yet: the tool's orientation is unknown".into());
        }
        match self.wrench {
            None => return Err("no wrench received yet".into()),
            Some((t, _)) if now - t > timeout => return Err(format!("no wrench for {:.2} s", now - t)),
            Some(_) => {}
        }
        if let Some(s) = self.source(now) {
            return Err(format!("the arm is moving ({s:?} reference): hold it still"));
        }
        forward_kinematics(&self.model, &mut self.kin, &self.q_meas);
        let rot = self.kin.tip.rot;
        match request {
            SensorRequest::Tare => {
                let b = self.sensor.tare(&rot)?;
                Ok(format!("tared: bias {:?} (N, N·m, tool frame)", b.as_slice()))
            }
            SensorRequest::CapturePose => match self.sensor.capture_pose(&rot)? {
                (n, Ok(e)) => Ok(format!(
                    "payload from {n} poses: mass {:.4} kg, centre of mass {:?} m; bias {:?}; largest residual {:.3}",
                    e.payload.mass,
                    e.payload.com.as_slice(),
                    e.bias.as_slice(),
                    e.residual
                )),
                (n, Err(e)) => Ok(format!("pose {n} kept; not yet identified: {e}")),
            },
        }
    }

    /// The admittance's offset x_c and rate ẋ_c (zeros without one).
    pub fn admittance_offset(&self) -> ([f64; 6], [f64; 6]) {
        let mut out = ([0.0; 6], [0.0; 6]);
        if let Some(a) = &self.admittance {
            for i in 0..6 {
                out.0[i] = a.offset[i];
                out.1[i] = a.rate[i];
            }
        }
        out
    }

    /// A Cartesian reference arrived within the last two periods: the node may wait briefly
    /// for this period's sample (aligning its cycle with the generator's).
    pub fn cartesian_streaming(&self, now: f64) -> bool {
        self.cart.as_ref().is_some_and(|c| now - c.0 < 2.0 / self.params.rate_hz)
    }

    /// Whether every sample of the wrist sensor is wanted at `now`: always with an admittance,
    /// and while a force goal runs and [`WRENCH_FULL_RATE_LINGER`] s after (a goal that ended
    /// holds its axes still, without the wrench).
    /// Otherwise a sampled wrench serves (the watchdog, the frame of a new goal's first cycles),
    /// and an idle arm's sensor stream costs both processes a tenth as much.
    pub fn wants_every_wrench(&mut self, now: f64) -> bool {
        if self.force.as_ref().is_some_and(|f| f.active()) {
            self.force_seen = Some(now);
        }
        self.force_engaged(now)
    }

    /// An admittance, or a force goal that ran within [`WRENCH_FULL_RATE_LINGER`] s.
    fn force_engaged(&self, now: f64) -> bool {
        self.admittance.is_some()
            || self.force.as_ref().is_some_and(|f| f.active())
            || self.force_seen.is_some_and(|t| now - t <= WRENCH_FULL_RATE_LINGER)
    }

    /// For a change of gains at run time (taken on the next step).
    pub fn resolver_mut(&mut self) -> &mut RedundancyResolver {
        &mut self.resolver
    }

    /// New timeouts and bounds at run time (taken on the next step).
    pub fn set_params(&mut self, params: ControllerParams) {
        self.params = params;
    }

    fn log_error(&mut self, now: f64, e: &str) {
        if self.bad_input.ready(now) {
            log::error!("{e}");
        }
    }

    /// qd_meas from this joint state and the last (a driver's joint_states may come at tens of
    /// Hz: any spacing counts).
    fn measure_velocity(&mut self, now: f64, q: &[f64]) {
        match self.last_state.map(|t| now - t) {
            Some(dt) if dt > 0.0 && q.len() == self.q_meas.len() => {
                self.qd_meas.iter_mut().zip(q.iter().zip(&self.q_meas)).for_each(|(v, (a, b))| *v = (a - b) / dt)
            }
            _ => self.qd_meas.fill(f64::INFINITY),
        }
    }

    /// A measured joint state: q̇ from the last one, the tracking error, and the first one
    /// starts q* (clamped into the limits).
    fn take_joint_state(&mut self, now: f64, q: Vec<f64>) {
        self.measure_velocity(now, &q);
        self.last_state = Some(now);
        if self.q_star.is_none() {
            log::info!("first joint_states: starting from {q:?}");
            let mut start = q.clone();
            clamp_into_limits(&self.model, &mut start, &q);
            self.q_star = Some(start);
            self.q_drive.copy_from_slice(&q);
        }
        if let Some(qs) = &self.q_star {
            self.q_error.iter_mut().zip(qs.iter().zip(&q)).for_each(|(e, (s, m))| *e = s - m);
        }
        self.q_meas = q;
    }

    fn take_inputs(&mut self, now: f64, input: ControllerInput) {
        match input.joint_state {
            Some(Ok(q)) => self.take_joint_state(now, q),
            Some(Err(e)) => self.log_error(now, &e),
            None => {}
        }
        match input.cartesian {
            Some(Ok(c)) => {
                // From its stamp: after a pause of this process the first sample taken can be
                // one that waited in the reader for the whole pause: counted from the take, it
                // pulled q* back by that much of the motion. Believed up to reference_timeout
                // (past it the sample would be stale): bounded to the 25 ms of a late step, a
                // 40 ms pause's sample counted as fresh and the tip left its line by 0.3 mm.
                let age = crate::plausible_age(c.age, self.params.reference_timeout);
                self.cart = Some((now - age, c));
            }
            Some(Err(e)) => self.log_error(now, &format!("reference/cartesian: {e}")),
            None => {}
        }
        match input.joint {
            Some(Ok((q, qd))) => self.joint = Some((now, q, qd)),
            Some(Err(e)) => self.log_error(now, &e),
            None => {}
        }
        match input.jog {
            Some(Ok(t)) => self.jog = Some((now, t)),
            Some(Err(e)) => self.log_error(now, &format!("cmd_vel: {e}")),
            None => {}
        }
        match input.wrench.map(|w| w.and_then(|w| w.check("wrench").map(|_| w))) {
            Some(Ok(w)) => self.take_wrench(now, &w),
            Some(Err(e)) => self.log_error(now, &e),
            None => {}
        }
        if let Some(req) = input.force_goal {
            self.take_force_goal(now, req);
        }
        match (input.goal_wrench, self.force.as_mut()) {
            (Some(Ok((w, in_base))), Some(f)) => {
                if let Err(e) = f.set_setpoint(&w, in_base) {
                    self.log_error(now, &e);
                }
            }
            (Some(Err(e)), _) => self.log_error(now, &format!("goal_wrench: {e}")),
            (Some(Ok(_)), None) => self.log_error(now, "goal_wrench: force goals are off"),
            (None, _) => {}
        }
    }

    /// The reading turned into the tool frame at the measured pose, cleaned, then into the base
    /// frame.
    fn take_wrench(&mut self, now: f64, w: &FrameWrench) {
        forward_kinematics(&self.model, &mut self.kin, &self.q_meas);
        let rot = self.kin.tip.rot;
        let raw = if w.in_tool_frame { w.wrench } else { spatial::rotate(&rot.transpose(), &w.wrench) };
        let moving = self.source(now).is_some() || !self.arm_at_rest();
        let clean = self.sensor.process(now, &raw, &rot, moving);
        self.wrench = Some((now, spatial::rotate(&rot, &clean)));
    }

    fn take_force_goal(&mut self, now: f64, req: ForceRequest) {
        let goal = match (&self.cart, self.source(now)) {
            (Some(c), Some(Source::Cartesian)) => Some(c.1.goal_id),
            _ => None,
        };
        let Some(force) = self.force.as_mut() else { return };
        if self.resolver.config.task.is_tool_axis() {
            // Its selection and wrench are in the base or a task frame; the tool-axis task's
            // angular rows turn with the tool.
            return force.refuse(now, req.stamp, "force goals need a task in the base frame, not tool_axis");
        }
        match self.q_star.as_ref() {
            Some(q) => {
                forward_kinematics(&self.model, &mut self.kin, q);
                force.request(now, req, &self.kin.tip, goal);
            }
            None => force.refuse(now, req.stamp, "no joint_states yet: the tool's pose is unknown"),
        }
    }

    /// Steps the admittance on the fresh wrench (zero when it is older than state_timeout).
    fn step_admittance(&mut self, now: f64) {
        let timeout = self.params.state_timeout;
        if let Some(a) = self.admittance.as_mut() {
            let w = match self.wrench {
                Some((t, w)) if now - t <= timeout => w,
                _ => Wrench::zeros(),
            };
            a.step(w.as_slice());
        }
    }

    /// A reference with the admittance's offset added: position + x_c, orientation turned by
    /// the rotation vector x_c (base frame), twist + ẋ_c.
    fn offset_reference(&self, r: CartesianReference) -> CartesianReference {
        let Some(a) = &self.admittance else { return r };
        let (x, v) = (&a.offset, &a.rate);
        let mut out = r;
        for i in 0..3 {
            out.pose.pos[i] += x[i];
        }
        out.pose.rot = rotation_exp(&nalgebra::Vector3::new(x[3], x[4], x[5])) * r.pose.rot;
        for i in 0..6 {
            out.twist[i] += v[i];
        }
        out
    }

    /// The newest fresh source at `now`.
    fn source(&self, now: f64) -> Option<Source> {
        let p = &self.params;
        let mut best: Option<(f64, Source)> = None;
        let candidates = [
            (self.cart.as_ref().map(|c| c.0), Source::Cartesian, p.reference_timeout),
            (self.joint.as_ref().map(|j| j.0), Source::Joint, p.reference_timeout),
            (self.jog.as_ref().map(|j| j.0), Source::Jog, p.jog_timeout),
        ];
        for (t, s, timeout) in candidates {
            if let Some(t) = t {
                if now - t <= timeout && best.is_none_or(|(t0, _)| t > t0) {
                    best = Some((t, s));
                }
            }
        }
        best.map(|b| b.1)
    }

    /// One cycle at node time `now` (s). `None` until the first joint state has arrived.
    pub fn step(&mut self, now: f64, input: ControllerInput) -> Option<ControllerOutput<'_>> {
        self.take_inputs(now, input);
        let period = 1.0 / self.params.rate_hz;
        let (mut dt, passed) = self.cycle_dt(now, period);
        if passed > self.params.late_restart {
            self.note_late(now, passed);
        }
        let mut q = self.q_star.take()?;
        let state_fresh = self.last_state.is_some_and(|t| now - t <= self.params.state_timeout);
        let source = self.source(now);
        self.dq.fill(0.0);
        self.time_scale = 1.0;
        let (mut code, mut restarted) = (StatusCode::Ok, false);
        if !state_fresh {
            self.hold_without_measurements();
        } else if self.continuity == Continuity::Late && !self.arm_at_rest() {
            self.status.report(StatusCode::StaleInput, || "a late cycle: waiting for the arm to come to rest".into());
        } else {
            restarted = self.restart_if_off(now, &mut q);
            if restarted {
                // The measured state is of now: no missed periods to step through from it.
                dt = period;
            }
            code = self.advance(now, &mut q, source, dt, period);
        }
        // No q̈* on the cycle of a restart: the difference from rest to a joint reference's
        // velocity was a spike of qdr/dt (2000 rad/s² at 2 rad/s), which the servo pursued as
        // feedforward and then braked from near the speed limit, 1 rad past.
        let computed = !restarted && state_fresh && source == Some(Source::Cartesian) && self.computed_ddq(now, &q);
        for i in 0..self.dq.len() {
            if !computed {
                self.ddq[i] = if restarted { 0.0 } else { (self.dq[i] - self.dq_prev[i]) / dt };
            }
            self.dq_prev[i] = self.dq[i];
        }
        self.report(code);
        let reference = match (source, self.cart.as_ref()) {
            (Some(Source::Cartesian), Some(c)) if state_fresh => Some((c.1.stamp, c.1.goal_id)),
            _ => None,
        };
        self.q_star = Some(q);
        let at_rest = source.is_none() && self.dq.iter().chain(&self.ddq).all(|v| *v == 0.0);
        let command = state_fresh && self.continuity == Continuity::Following && self.command_due(now, at_rest);
        let engaged = self.force_engaged(now);
        self.set_velocity_command(at_rest, engaged, period);
        let idle = at_rest && self.params.idle_command_rate_hz > 0.0 && !engaged;
        Some(ControllerOutput {
            position: self.q_star.as_deref().unwrap_or_default(),
            velocity: &self.dq,
            acceleration: &self.ddq,
            velocity_command: &self.velocity_command,
            reference,
            source,
            time_scale: self.time_scale,
            command,
            status: self.status.due(now),
            force: self.force.as_mut().map(|f| f.take_answers().collect()).unwrap_or_default(),
            idle,
        })
    }

    /// One cycle with measurements: the admittance, the force loop and q* along the source.
    fn advance(&mut self, now: f64, q: &mut [f64], source: Option<Source>, dt: f64, period: f64) -> StatusCode {
        self.step_admittance(now);
        if let Some(f) = self.force.as_mut() {
            f.step(now, dt, self.wrench.map(|(t, w)| (now - t, w)));
        }
        self.drive(now, q, source, dt, period)
    }

    /// The time to integrate over this cycle: what really passed since the last (a stalled
    /// cycle must not slow q* down against the real-time reference), bounded to max_catch_up,
    /// and at least half a period: the cycle after a late one can start a fraction of a period
    /// later, and over such a sliver the acceleration bound leaves no room (the bounded q̇* then
    /// jumped and its difference quotient gave the servo q̈* spikes: millimetres off the line).
    /// Also the time that really passed (s).
    fn cycle_dt(&mut self, now: f64, period: f64) -> (f64, f64) {
        let passed = self.last_cycle.map_or(period, |t| now - t);
        self.last_cycle = Some(now);
        (passed.clamp(0.5 * period, self.params.max_catch_up.max(period)), passed)
    }

    /// A cycle `passed` s after the last, past late_restart, while q* moved: it no longer
    /// continues what the arm does.
    fn note_late(&mut self, now: f64, passed: f64) {
        // At rest q* is where the servo holds anyway (an idle node cycles slowly on purpose).
        let moving = self.dq_prev.iter().any(|v| *v != 0.0);
        if self.continuity != Continuity::Following || !moving {
            return;
        }
        self.continuity = Continuity::Late;
        self.qd_meas.fill(f64::INFINITY);
        if self.bad_input.ready(now) {
            let (late, limit) = (passed * 1e3, self.params.late_restart);
            log::warn!(
                "a cycle {late:.1} ms after the last (late_restart {limit} s): restarting where the arm comes to rest"
            );
        }
    }

    /// Every joint slower than REST_SPEED_SHARE of its speed limit: q* can restart there at
    /// rest.
    fn arm_at_rest(&self) -> bool {
        self.qd_meas.iter().zip(&self.model.joints).all(|(v, j)| v.abs() <= REST_SPEED_SHARE * j.max_velocity)
    }

    /// Without measurements the arm's state is unknown: q* is held.
    fn hold_without_measurements(&mut self) {
        let state_timeout = self.params.state_timeout;
        self.status.report(StatusCode::StaleInput, || format!("no joint_states for {state_timeout} s: holding"));
        if self.continuity != Continuity::Unmeasured {
            log::warn!("joint_states stale for {state_timeout} s: holding the joint reference");
            self.continuity = Continuity::Unmeasured;
        }
    }

    /// After stale measurements or a late cycle, or with the arm farther from q* than
    /// max_tracking_error, q* restarts from the measured state (moved into the limits) with the
    /// motion forgotten.
    fn restart_if_off(&mut self, now: f64, q: &mut [f64]) -> bool {
        let max_tracking = self.params.max_tracking_error;
        let tracking = max_abs_difference(q, &self.q_meas);
        let off = self.continuity != Continuity::Following || tracking > max_tracking;
        if !off {
            return false;
        }
        if self.continuity == Continuity::Unmeasured {
            log::info!("joint_states back: restarting from the measured state {:?}", self.q_meas);
        } else if self.continuity == Continuity::Late {
            log::info!("the arm at rest: restarting from the measured state {:?}", self.q_meas);
        } else {
            self.status.report(StatusCode::Fault, || {
                format!("tracking error {tracking:.3} over max_tracking_error {max_tracking}: restarted from the measured state")
            });
            if self.bad_input.ready(now) {
                log::warn!("the arm is {tracking:.3} from q* (max_tracking_error {max_tracking}): restarting from the measured state");
            }
        }
        clamp_into_limits(&self.model, q, &self.q_meas);
        self.resolver.reset_motion();
        self.q_error.fill(0.0);
        self.q_drive.copy_from_slice(&self.q_meas);
        self.continuity = Continuity::Following;
        self.anchor = None;
        true
    }

    /// This cycle's status from the resolver's `code`, with w and the time scale.
    fn report(&mut self, code: StatusCode) {
        let (w, s) = (self.manipulability, self.time_scale);
        self.status.set_manipulability(w);
        self.status.note_time_scale(s);
        self.status.report(code, || match code {
            StatusCode::NearSingularity if s < 1.0 => {
                format!("near a singularity (w = {w:.4}): slowed to time scale {s:.3}")
            }
            StatusCode::NearSingularity => format!("inside the regularisation region (w = {w:.4})"),
            StatusCode::VelocityLimited if s < 1.0 => {
                format!("a joint at its speed or acceleration bound: the reference slowed to time scale {s:.3}")
            }
            StatusCode::VelocityLimited => {
                "a joint at its speed or acceleration bound: taken out of the null space".into()
            }
            StatusCode::JointLimit => "step shortened at a joint position limit".into(),
            StatusCode::Fault => "invalid reference: holding".into(),
            _ => String::new(),
        });
    }

    /// [`AccelerationLaw::Computed`] into `self.ddq` at the new q*, q̇*; false (the difference
    /// is used) when the law is not chosen, the reference was slowed, force control acts, or
    /// the core refuses (a tool-axis task).
    fn computed_ddq(&mut self, now: f64, q: &[f64]) -> bool {
        let Some((_, c)) = self.cart.as_ref() else { return false };
        if self.params.acceleration != AccelerationLaw::Computed || self.time_scale < 1.0 || self.force_engaged(now) {
            return false;
        }
        let (twist, kp) = (c.reference.twist, self.resolver.config.pose_gain);
        fk_and_jacobian(&self.model, &mut self.kin, q);
        let mut v_dot = c.accel;
        for (r, v) in v_dot.iter_mut().enumerate() {
            let jdq: f64 = (0..q.len()).map(|k| self.kin.jacobian[(r, k)] * self.dq[k]).sum();
            *v += kp * (twist[r] - jdq);
        }
        if self.resolver.computed_acceleration(&self.model, q, &self.dq, &v_dot).is_err() {
            return false;
        }
        self.ddq.copy_from_slice(self.resolver.ddq.as_slice());
        true
    }

    /// q̇* with the position fed back while q* moves: the measured one, or while force control
    /// is `engaged` the driver's setpoint as the commands sent integrate it over each `period`
    /// (anchored to the measured one until then): in contact the measured q deflects under the
    /// force by design, and feeding that back winds the contact force up without bound. At rest
    /// none: a velocity interface keeps its last command, and at the idle command rate the loop
    /// would be K/idle_command_rate_hz per step, near instability. The correction is bounded to
    /// a tenth of each joint's speed limit, so a driver that stops following is not chased.
    fn set_velocity_command(&mut self, at_rest: bool, engaged: bool, period: f64) {
        let k = if at_rest { 0.0 } else { self.params.velocity_feedback_gain };
        for (i, j) in self.model.joints.iter().enumerate() {
            // q_error is q* − q at the measurement, so this is q* − the driver's setpoint.
            let error = if engaged { self.q_error[i] + self.q_meas[i] - self.q_drive[i] } else { self.q_error[i] };
            let bound = 0.1 * j.max_velocity;
            self.velocity_command[i] = self.dq[i] + (k * error).clamp(-bound, bound);
            let anchor = if engaged { self.q_drive[i] } else { self.q_meas[i] };
            self.q_drive[i] = anchor + self.velocity_command[i] * period;
        }
    }

    /// Whether this cycle's command is sent: always while q* moves; at rest, on the first
    /// cycle at rest and then at `idle_command_rate_hz`, on a grid of due times (within half a
    /// period) so that a late cycle does not push the next command a whole idle period back.
    fn command_due(&mut self, now: f64, at_rest: bool) -> bool {
        let rate = self.params.idle_command_rate_hz;
        if !at_rest || rate <= 0.0 {
            self.rest_due = None;
            return true;
        }
        let period = 1.0 / rate;
        match self.rest_due {
            Some(due) if now < due - 0.5 / self.params.rate_hz => false,
            // The next on the grid; the first at rest, or far behind (cycles were missed): a
            // new grid from now.
            last => {
                self.rest_due = Some(match last {
                    Some(due) if now - due <= period => due + period,
                    _ => now + period,
                });
                true
            }
        }
    }

    /// This cycle's q* and dq* from the chosen source, over `dt` s (the time since the last cycle,
    /// bounded) of nominal `period`s; returns the resolver's status.
    fn drive(&mut self, now: f64, q: &mut [f64], source: Option<Source>, dt: f64, period: f64) -> StatusCode {
        match source {
            Some(s @ (Source::Cartesian | Source::Jog)) => self.drive_task(now, q, s, dt, period),
            Some(Source::Joint) => {
                self.drive_joints(now, q);
                StatusCode::Ok
            }
            None => {
                self.drive_to_rest(q, dt);
                StatusCode::Ok
            }
        }
    }

    /// A Cartesian reference or a jog twist through the redundancy resolver.
    fn drive_task(&mut self, now: f64, q: &mut [f64], s: Source, dt: f64, period: f64) -> StatusCode {
        self.anchor = None;
        // A late cycle of a Cartesian stream stands for the periods it missed: one step each,
        // toward the reference of its own time, as if the cycles had run. One step over all of
        // them took the whole lag through the pose gain: q̇* jumped and the tip left its line
        // (docs/safety.md, late samples).
        let steps = if s == Source::Cartesian { (dt / period).round().max(1.0) } else { 1.0 };
        let h = dt / steps;
        let mut rep = None;
        for k in (0..steps as usize).rev() {
            let Some(reference) = self.task_reference(now, q, s, k as f64 * h) else { return StatusCode::Ok };
            let r = self.resolver.step(&self.model, q, &reference, h);
            if r.status == ResolverStatus::InvalidInput {
                rep = Some(r);
                break;
            }
            q.copy_from_slice(self.resolver.q_next.as_slice());
            self.dq.copy_from_slice(self.resolver.dq.as_slice());
            if s == Source::Cartesian {
                self.time_scale = self.time_scale.min(r.task_scale);
            }
            rep = Some(r);
        }
        let Some(rep) = rep else { return StatusCode::Ok };
        self.manipulability = rep.manipulability;
        match rep.status {
            ResolverStatus::Ok => StatusCode::Ok,
            ResolverStatus::NearSingularity => StatusCode::NearSingularity,
            ResolverStatus::VelocityLimited => StatusCode::VelocityLimited,
            ResolverStatus::PositionLimited => StatusCode::JointLimit,
            ResolverStatus::InvalidInput => StatusCode::Fault,
        }
    }

    /// The task reference of one step: the Cartesian sample moved on to `before` s ahead of
    /// now (offset by the admittance, its force axes moved by a force goal), or the jog twist
    /// from the current pose; `None` without either.
    fn task_reference(&mut self, now: f64, q: &[f64], s: Source, before: f64) -> Option<CartesianReference> {
        match (s, &self.cart, &self.jog) {
            (Source::Cartesian, Some(c), _) => {
                let (goal_id, moved) = (c.1.goal_id, moved_on(c.1.reference, (now - c.0).max(0.0) - before));
                let mut r = self.offset_reference(moved);
                if let Some(f) = self.force.as_mut() {
                    f.apply(&mut r, Some(goal_id));
                }
                Some(r)
            }
            (_, _, Some(j)) => {
                let twist = j.1;
                if let Some(f) = self.force.as_mut() {
                    f.drop_for(now, "a jog twist");
                }
                forward_kinematics(&self.model, &mut self.kin, q);
                Some(CartesianReference { pose: self.kin.tip, twist })
            }
            _ => None,
        }
    }

    /// A joint reference, taken as it is within the position and speed limits.
    fn drive_joints(&mut self, now: f64, q: &mut [f64]) {
        self.anchor = None;
        if let Some(f) = self.force.as_mut() {
            f.drop_for(now, "a joint reference");
        }
        if let Some((_, qr, qdr)) = &self.joint {
            for (i, j) in self.model.joints.iter().enumerate() {
                q[i] = qr[i].clamp(j.lower, j.upper);
                self.dq[i] = qdr[i].clamp(-j.max_velocity, j.max_velocity);
            }
        }
        self.resolver.set_last_velocity(&self.dq);
    }

    /// No reference (a jog released, a stream ended): to rest within the acceleration bound
    /// instead of in one cycle; at rest, the pose held where it stopped while an admittance or
    /// a force goal acts on it.
    fn drive_to_rest(&mut self, q: &mut [f64], dt: f64) {
        let moving = self.anchor.is_none() && self.resolver.decelerate(&self.model, q, dt);
        if moving {
            q.copy_from_slice(self.resolver.q_next.as_slice());
            self.dq.copy_from_slice(self.resolver.dq.as_slice());
            return;
        }
        if self.admittance.is_none() && !self.force.as_ref().is_some_and(|f| f.holds_pose()) {
            return;
        }
        let anchor = match self.anchor {
            Some(a) => a,
            None => {
                forward_kinematics(&self.model, &mut self.kin, q);
                *self.anchor.insert(self.kin.tip)
            }
        };
        let mut reference = self.offset_reference(CartesianReference { pose: anchor, twist: Twist::zeros() });
        if let Some(f) = self.force.as_mut() {
            f.apply(&mut reference, None);
        }
        let rep = self.resolver.step(&self.model, q, &reference, dt);
        self.manipulability = rep.manipulability;
        if rep.status != ResolverStatus::InvalidInput {
            q.copy_from_slice(self.resolver.q_next.as_slice());
            self.dq.copy_from_slice(self.resolver.dq.as_slice());
        }
    }
}

/// A reference `age` s after the cycle that took it, moved on along its twist (first-order
/// hold). Cycles without a new sample happen when the generator or its sample is late (on a
/// loaded machine, docs/safety.md); held still, the pose error grows by v·age and the pose gain
/// turns it into a velocity jump past the acceleration bound when the next sample comes.
pub fn extrapolated(r: CartesianReference, age: f64) -> CartesianReference {
    if age <= 0.0 {
        return r;
    }
    moved_on(r, age)
}

/// The reference `dt` s on along its twist (back for a negative `dt`).
fn moved_on(r: CartesianReference, dt: f64) -> CartesianReference {
    let mut out = r;
    for i in 0..3 {
        out.pose.pos[i] += r.twist[i] * dt;
    }
    out.pose.rot = rotation_exp(&(nalgebra::Vector3::new(r.twist[3], r.twist[4], r.twist[5]) * dt)) * r.pose.rot;
    out
}

/// `q` = the measurement `m` moved into the joint limits: a measurement may lie up to the
/// plausibility margin outside, a reference may not.
fn clamp_into_limits(model: &RobotModel, q: &mut [f64], m: &[f64]) {
    for ((qi, &mi), j) in q.iter_mut().zip(m).zip(&model.joints) {
        *qi = mi.clamp(j.lower, j.upper);
    }
}
