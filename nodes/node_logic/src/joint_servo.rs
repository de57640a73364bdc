//! The joint servo's behaviour (seed 000 §5.3 at the joint level): track the newest joint
//! command with the configured plant, and fail safe when commands stop.
//!
//! - A command older than `command_timeout` is replaced by braking to rest along the path (every
//!   joint slowed by one factor, the fastest at `stop_deceleration`, never past a position
//!   limit) and holding there: a vanished controller never leaves the arm moving.
//! - While holding (and at start-up) a command is taken only if it starts within
//!   `resume_tolerance` of the held position; a farther one is approached along the straight
//!   line in joint space at `resume_speed` until it is that close. A controller that comes back
//!   with a reference elsewhere cannot make the arm jump, and an arm held off a running joint
//!   trajectory rejoins it.
//! - A command taken after a hold, after braking or after more than `hold_periods` without one
//!   is rejoined, not jumped to: the reference pursues the command's trajectory, changing speed
//!   at most at `stop_deceleration` (or as hard as the command does) and within the URDF speed,
//!   until it is on it. Taken at once, the moving command was a step in q̇* that the drive's PD
//!   overshot past the limit. (A limit on q*'s own speed, tried as well, clipped the commands'
//!   loop-phase jitter near full speed and left the seed's line 2.2–3.2 mm off, bound 2.)
//!   A stream that jumps by more than `resume_tolerance` (its source stalled and resumed
//!   further on its timeline) is rejoined likewise.
//! - Commands outside the joint limits, or that could not be decoded, are ignored and reported.
//! - A cycle without a new command continues the reference along its velocity and acceleration
//!   (a second-order hold, as drives in cyclic synchronous position mode interpolate; a joint
//!   near its speed limit is not sped up) for up to `hold_periods`, then brakes it along its
//!   path; a late command then continues the motion instead of arriving as a jump, and a
//!   curved joint path stays on its curve (a first-order hold left the tip of the seed's
//!   obstacle run up to 3.6 mm off its line when commands came 5–8 ms apart).
//! - A simulated plant is advanced by the time that passed on the node's clock (the control law
//!   runs once per period, up to [`CATCH_UP_PERIODS`] at once): when the process is starved the
//!   simulated arm still moves in real time, as a real one would.

use manipulator_core::kinematics::{forward_kinematics, KinematicsData};
use manipulator_core::linalg::max_abs_difference;
use manipulator_core::motor::GainDesign;
use manipulator_core::plant::{build_plant, JointPlant, PlantConfig};
use manipulator_core::trajectory::path_stop_scale;
use manipulator_core::{RobotModel, Wrench};

use crate::status::{LogThrottle, Status, StatusCode, StatusLatch};
use crate::wrench::{rotate, FrameWrench};

/// Rejoining ends once every joint is within this share of its URDF speed of the command's
/// speed (and within that over one period of its position): the drive's PD overshoots a step in
/// speed by about 14 % of it (ξ = 1), 0.7 % of the limit here.
const REJOIN_SPEED_SHARE: f64 = 0.05;

/// A held reference is not accelerated beyond this share of the joint's URDF speed.
const HOLD_SPEED_SHARE: f64 = 0.95;
/// Periods a late cycle catches up on a simulated plant; a longer pause (a stopped process) is
/// not replayed, the time is dropped and counted in [`JointServo::dropped_time`].
pub const CATCH_UP_PERIODS: usize = 50;

/// The servo's own parameters (the plant has its own, see `manipulator_core::plant`).
#[derive(Debug, Clone, PartialEq)]
pub struct ServoParams {
    /// Output rate (Hz): one `step` per period.
    pub rate_hz: f64,
    /// Plant substeps per output period (the plant runs at rate_hz × substeps).
    pub substeps: usize,
    /// A command older than this (s) is stale.
    pub command_timeout: f64,
    /// Cycles without a new command over which the reference continues along its velocity and
    /// acceleration before it brakes (the node's `hold_time`). A controller that died moves the
    /// reference on by at most hold·v before the brake, against v²/2a of the brake itself.
    pub hold_periods: usize,
    /// Braking deceleration on a stale command (rad/s² or m/s²).
    pub stop_deceleration: f64,
    /// Largest distance from the held position at which a command is taken at once (rad or m).
    pub resume_tolerance: f64,
    /// Speed at which a farther command is approached (rad/s or m/s).
    pub resume_speed: f64,
    /// Status messages per second.
    pub status_rate_hz: f64,
    /// How long one external_wrench message pushes on the tool (s).
    pub external_wrench_duration: f64,
    /// Contact force (N) at which the servo backs off to where the force was below half of it
    /// and holds; 0: no bound.
    pub max_contact_force: f64,
    /// Readings of the wrist sensor averaged at start-up into its tare (subtracted from every
    /// later reading; the tool must be free then); 0: none.
    pub wrench_tare_samples: usize,
    /// Per joint bound on a command's acceleration (rad/s² or m/s², what the motors can keep);
    /// empty: none. The command's q̈* is feedforward and extrapolates it; a spike of it was
    /// pursued near the speed limit and braked from there, 1 rad past the target.
    pub max_acceleration: Vec<f64>,
}

/// A push on the tool from outside (a person, a test), as it arrived.
pub type ExternalWrench = FrameWrench;

/// A joint command in the model's joint order (q̈* zeros when the message carried none).
#[derive(Debug, Clone, PartialEq)]
pub struct JointCommand {
    pub position: Vec<f64>,
    pub velocity: Vec<f64>,
    pub acceleration: Vec<f64>,
    /// Seconds from the command's stamp to the servo's cycle (0 when unknown): the reference is
    /// moved on along q̇* and q̈* by it when it lies within `command_timeout`. The servo's and
    /// the controller's loops run at independent phases, so the newest command a cycle finds
    /// is sometimes a period older than the last one's; taken as it is, q* jumped back by q̇*·T
    /// and a joint overshot its URDF speed. After a pause of the servo,
    /// the first command found can be as old as the pause. Beyond the timeout (or below 0) the
    /// age is an unset stamp or a skewed clock: such a command is taken as it is.
    pub age: f64,
}

/// What one cycle produced.
#[derive(Debug)]
pub struct ServoOutput<'a> {
    pub position: &'a [f64],
    pub velocity: &'a [f64],
    pub effort: &'a [f64],
    pub voltage: Option<&'a [f64]>,
    pub current: Option<&'a [f64]>,
    pub status: Option<Status>,
    /// The plant's wrist force/torque sensor: the world's wrench on the tool `[f; m]`, in the
    /// tool (tip link) frame at the tool point; `None` for a plant without one.
    pub wrench: Option<Wrench>,
    /// The plant's state is no longer finite: the node must stop.
    pub diverged: bool,
}

/// A point of a joint trajectory: positions, velocities, accelerations.
pub type JointPoint = [Vec<f64>; 3];

/// Where the servo is in its hold / brake / resume cycle: its one state, with the data that
/// belongs to it.
#[derive(Debug, Clone, PartialEq)]
pub enum ServoMode {
    /// Following commands; between two, the second-order hold, past `hold_periods` braking
    /// along the path until the next one or the timeout.
    Tracking,
    /// Pursuing the command's trajectory `target` (moved on every cycle) after a hold, braking,
    /// a gap of more than `hold_periods` or a jump, until the reference is on it.
    Rejoining { target: JointPoint },
    /// Commands went stale (`command_timeout`): decelerating to rest along the path.
    Braking,
    /// At rest at the held reference, waiting for a command within `resume_tolerance`.
    Holding(HoldCause),
    /// Moving toward a far command along the straight line in joint space at `resume_speed`,
    /// until it is one step away.
    Approaching,
}

/// Why the servo holds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum HoldCause {
    /// Since start-up, or since an approach stopped (its command left the joint limits).
    Waiting,
    /// Since a timeout: no command for `command_timeout`.
    Stale,
    /// Backed off from a contact force past `max_contact_force`, whose unit direction (base
    /// frame) this is: a command that presses further along it is refused.
    BackedOff { direction: [f64; 3] },
}

impl ServoMode {
    /// The reference rests on a held position (or is on its way back to rest or to a command
    /// from one): a command is measured against it before it is taken.
    fn held(&self) -> bool {
        matches!(self, ServoMode::Holding(_) | ServoMode::Approaching | ServoMode::Braking)
    }

    /// The contact direction while backed off.
    fn backed_off(&self) -> Option<[f64; 3]> {
        match self {
            ServoMode::Holding(HoldCause::BackedOff { direction }) => Some(*direction),
            _ => None,
        }
    }
}

pub struct JointServo {
    params: ServoParams,
    model: RobotModel,
    plant: Box<dyn JointPlant>,
    q_ref: Vec<f64>,
    qd_ref: Vec<f64>,
    qdd_ref: Vec<f64>,
    mode: ServoMode,
    /// Periods since the last command was taken, in every mode (the second-order hold, then
    /// braking, count from the command, also across a rejoin).
    since_command: usize,
    /// Where a command's trajectory is computed before it is taken or rejoined; it becomes the
    /// rejoin target and returns here after (preallocated: the cycle never allocates).
    work: JointPoint,
    last_cmd: Option<f64>,
    /// When the last command was taken, kept through a timeout (for `longest_command_gap`).
    last_taken: Option<f64>,
    bad_input: LogThrottle,
    status: StatusLatch,
    /// Whether the plant was saturated in each of the last second's cycles (a ring).
    saturation: Vec<bool>,
    saturation_at: usize,
    saturated_cycles: usize,
    saturation_log: LogThrottle,
    /// Longest interval between two commands taken (s), for the node's closing log line.
    pub longest_command_gap: f64,
    /// Node time up to which a simulated plant has been advanced.
    plant_time: Option<f64>,
    /// Periods run beyond one per call (catching up late cycles), and time not caught up (s).
    pub caught_up_periods: u64,
    pub dropped_time: f64,
    /// The external push in the base frame and the node time it ends.
    external: (Wrench, f64),
    kin: KinematicsData,
    /// The last reference at which the contact force was below half of max_contact_force.
    safe_ref: Vec<f64>,
    /// This period's sensor reading in the tool frame, less the tare.
    sensed: Option<Wrench>,
    /// The tare's running sum and count, and the tare once taken.
    tare_sum: (Wrench, usize),
    tare: Wrench,
}

impl JointServo {
    /// The servo on the configured plant (built by the core's factory) starting at `q0`, the
    /// reference held until the first command; with the plant's gain design (empty without
    /// motors).
    pub fn new(
        model: &RobotModel,
        params: ServoParams,
        plant: &PlantConfig,
        q0: &[f64],
    ) -> Result<(Self, Vec<GainDesign>), String> {
        check_initial(model, q0)?;
        let built = build_plant(model, plant, q0, 1.0 / params.rate_hz).map_err(|e| e.to_string())?;
        Ok((JointServo::with_plant(model, params, built.plant, q0)?, built.design))
    }

    /// The servo on a plant built elsewhere (a real driver behind the same interface).
    pub fn with_plant(
        model: &RobotModel,
        params: ServoParams,
        plant: Box<dyn JointPlant>,
        q0: &[f64],
    ) -> Result<Self, String> {
        let n = model.nq();
        check_initial(model, q0)?;
        if plant.nq() != n {
            return Err(format!("the plant has {} joints, the model {n}", plant.nq()));
        }
        Ok(JointServo {
            params: params.clone(),
            status: StatusLatch::new(params.status_rate_hz),
            model: model.clone(),
            plant,
            q_ref: q0.to_vec(),
            qd_ref: vec![0.0; n],
            qdd_ref: vec![0.0; n],
            mode: ServoMode::Holding(HoldCause::Waiting),
            since_command: 0,
            work: [q0.to_vec(), vec![0.0; n], vec![0.0; n]],
            last_cmd: None,
            last_taken: None,
            bad_input: LogThrottle::new(1.0),
            saturation: vec![false; (params.rate_hz.round() as usize).max(1)],
            saturation_at: 0,
            saturated_cycles: 0,
            saturation_log: LogThrottle::new(5.0),
            longest_command_gap: 0.0,
            plant_time: None,
            caught_up_periods: 0,
            dropped_time: 0.0,
            external: (Wrench::zeros(), f64::NEG_INFINITY),
            kin: KinematicsData::new(model),
            safe_ref: q0.to_vec(),
            sensed: None,
            tare_sum: (Wrench::zeros(), 0),
            tare: Wrench::zeros(),
        })
    }

    pub fn mode(&self) -> &ServoMode {
        &self.mode
    }

    /// The reference the plant is given this cycle (q*, q̇*, q̈*).
    pub fn reference(&self) -> (&[f64], &[f64], &[f64]) {
        (&self.q_ref, &self.qd_ref, &self.qdd_ref)
    }

    pub fn plant(&self) -> &dyn JointPlant {
        self.plant.as_ref()
    }

    /// One output period at node time `now` (s), with the command that arrived since the last.
    /// A simulated plant is advanced by every period that passed since the last call.
    pub fn step(&mut self, now: f64, command: Option<Result<JointCommand, String>>) -> ServoOutput<'_> {
        let dt_cycle = 1.0 / self.params.rate_hz;
        let periods = self.periods_due(now, dt_cycle);
        let mut command = command;
        if periods == 0 {
            // Ahead of the clock (a catch-up cycle came early): take the command for the next.
            if let Some(cmd) = command.take() {
                self.since_command += usize::from(!self.take_command(now, cmd, dt_cycle));
            }
        }
        // The newest command belongs to now: the periods caught up before it hold the last one.
        let mut diverged = false;
        for k in 0..periods {
            let t = now - (periods - 1 - k) as f64 * dt_cycle;
            diverged |= self.period(t, if k + 1 == periods { command.take() } else { None }, dt_cycle);
        }
        let wrench = self.sensed;
        let plant = self.plant.as_ref();
        ServoOutput {
            wrench,
            position: plant.positions(),
            velocity: plant.velocities(),
            effort: plant.efforts(),
            voltage: plant.voltages(),
            current: plant.currents(),
            status: self.status.due(now),
            diverged,
        }
    }

    /// A push on the tool, applied from `now` for `external_wrench_duration`; a non-finite one
    /// is refused with the reason and changes nothing.
    pub fn push_external_wrench(&mut self, now: f64, push: ExternalWrench) -> Result<(), String> {
        push.check("external_wrench")?;
        let w = push.in_base(&self.model, &mut self.kin, self.plant.positions());
        self.external = (w, now + self.params.external_wrench_duration);
        Ok(())
    }

    /// Control periods to run at `now`: one per period of the node's clock since the plant was
    /// last advanced (at most [`CATCH_UP_PERIODS`]); always one for a real driver.
    fn periods_due(&mut self, now: f64, dt: f64) -> usize {
        if !self.plant.simulated() {
            return 1;
        }
        let t = *self.plant_time.get_or_insert(now - dt);
        let due = ((now - t) / dt).round();
        if due.is_nan() || due < 0.0 {
            self.plant_time = Some(now); // a clock that went back
            return 0;
        }
        let n = (due as usize).min(CATCH_UP_PERIODS);
        if n < due as usize {
            self.dropped_time += (due - n as f64) * dt;
        }
        // The plant's periods stay in phase with the calls: after a pacer re-phased (a missed
        // deadline) the calls would sit half a period off the grid, where the rounding flips
        // between 0 and 2 periods per call.
        let t_new = t + n as f64 * dt;
        self.plant_time = Some(if (now - t_new).abs() > 0.25 * dt { now } else { t_new });
        self.caught_up_periods += n.saturating_sub(1) as u64;
        n
    }

    /// One control period ending at `now`; true when the plant diverged.
    fn period(&mut self, now: f64, command: Option<Result<JointCommand, String>>, dt_cycle: f64) -> bool {
        let taken = command.is_some_and(|cmd| self.take_command(now, cmd, dt_cycle));
        if self.last_cmd.is_some_and(|t| now - t > self.params.command_timeout) {
            self.time_out();
        }
        self.report_mode();
        if taken {
            self.since_command = 0;
        } else {
            self.since_command += 1;
            match self.mode {
                ServoMode::Rejoining { .. } => self.move_target_on(dt_cycle),
                ServoMode::Tracking => self.hold_between_commands(dt_cycle),
                _ => {}
            }
        }
        if matches!(self.mode, ServoMode::Rejoining { .. }) {
            self.rejoin(dt_cycle);
        } else if self.mode == ServoMode::Braking && !self.brake(dt_cycle) {
            self.set_mode(ServoMode::Holding(HoldCause::Stale));
        }
        self.plant.set_reference(&self.q_ref, &self.qd_ref, &self.qdd_ref);
        let push = if now < self.external.1 { self.external.0 } else { Wrench::zeros() };
        self.plant.set_external_wrench(&push);
        let dt = dt_cycle / self.params.substeps as f64;
        for _ in 0..self.params.substeps {
            self.plant.step(dt);
        }
        self.read_sensor();
        self.guard_contact();
        let diverged = !self.plant.positions().iter().all(|v| v.is_finite());
        if diverged {
            log::error!("the simulated plant diverged: stopping");
            self.status.report(StatusCode::Fault, || "the simulated plant diverged".into());
        }
        self.report_tracking(now);
        diverged
    }

    /// The one place the mode changes: a rejoin target that is left returns to `work`.
    fn set_mode(&mut self, mode: ServoMode) {
        if let ServoMode::Rejoining { target } = std::mem::replace(&mut self.mode, mode) {
            self.work = target;
        }
    }

    /// Braking → the commands stopped for `command_timeout`: brake to rest, then hold (logged
    /// once: the transition happens once per timeout, as it forgets the last command). A hold
    /// after a back-off stays one: its reference is at rest, and the contact is still there.
    fn time_out(&mut self) {
        let p = &self.params;
        log::warn!(
            "joint_command stale for {} s: braking at {} rad/s² and holding",
            p.command_timeout,
            p.stop_deceleration
        );
        if self.mode.backed_off().is_none() {
            self.set_mode(ServoMode::Braking);
        }
        self.last_cmd = None;
    }

    /// The status of a mode without commands (holding or approaching from a hold, braking).
    fn report_mode(&mut self) {
        let (timeout, decel) = (self.params.command_timeout, self.params.stop_deceleration);
        match self.mode {
            ServoMode::Holding(HoldCause::Stale) => {
                self.status.report(StatusCode::StaleInput, || format!("no joint_command for {timeout} s: holding"))
            }
            ServoMode::Holding(HoldCause::Waiting) | ServoMode::Approaching => {
                self.status.report(StatusCode::StaleInput, || "waiting for joint_command: holding".into())
            }
            ServoMode::Braking => self
                .status
                .report(StatusCode::StaleInput, || format!("no joint_command for {timeout} s: braking at {decel}")),
            // A back-off's fault is reported by guard_contact.
            ServoMode::Holding(HoldCause::BackedOff { .. }) | ServoMode::Tracking | ServoMode::Rejoining { .. } => {}
        }
    }

    /// A period without a new command while tracking: the reference goes on along its velocity
    /// and acceleration (never past a position limit) for `hold_periods`, then decelerates at
    /// `stop_deceleration` until a command comes or the timeout makes it a hold.
    fn hold_between_commands(&mut self, dt: f64) {
        if self.since_command > self.params.hold_periods {
            self.brake(dt);
            return;
        }
        for (j, jm) in self.model.joints.iter().enumerate() {
            // Second order along the commanded q̈* (a curved joint path stays on its curve, and
            // the tip on its Cartesian path), but never speeding a joint up near its limit.
            let (v, a) = (self.qd_ref[j], self.qdd_ref[j]);
            let v_next = v + a * dt;
            let a = if v_next.abs() > v.abs() && v_next.abs() > HOLD_SPEED_SHARE * jm.max_velocity { 0.0 } else { a };
            (self.q_ref[j], self.qd_ref[j]) = second_order(self.q_ref[j], v, a, dt, jm.lower, jm.upper);
            self.qdd_ref[j] = a;
            if self.q_ref[j] == jm.lower || self.q_ref[j] == jm.upper {
                self.qd_ref[j] = 0.0;
                self.qdd_ref[j] = 0.0;
            }
        }
    }

    /// A period without a command while rejoining: the target goes on along its q̇ and q̈.
    fn move_target_on(&mut self, dt: f64) {
        let ServoMode::Rejoining { target: [q, v, a] } = &mut self.mode else { return };
        for (j, jm) in self.model.joints.iter().enumerate() {
            (q[j], v[j]) = second_order(q[j], v[j], a[j], dt, jm.lower, jm.upper);
        }
    }

    /// One step of the pursuit of the target, all joints together: each joint's speed goes
    /// toward the target's plus a share of its error, the same share for every joint, set by
    /// the joint that needs longest (stopping on the target at 0.8 of a_max, stop_deceleration
    /// plus |q̈| of the command, so that it can follow the command's own acceleration and still
    /// close the gap, and near it closing half the error a period);
    /// the speeds change by one factor, at most a_max·dt for any joint, within the speed limits;
    /// the command is taken again once every joint is on it. The reference then closes the gap
    /// along the straight line in joint space to the moving target, which after a stall lies
    /// along the path, and the tip stays near its line. (Pursued joint by joint, each at its
    /// own a_max, the joints' speeds lost their ratio: the tip of a Cartesian line swerved
    /// 45 mm after a 40 ms stall.) Taking a moving command at once after a stall was a step in
    /// q̇*, which the drive's PD overshot past the joint's limit (1.19 of it after 100 ms).
    fn rejoin(&mut self, dt: f64) {
        let ServoMode::Rejoining { target: [q, v, acc] } = &self.mode else { return };
        let joints = &self.model.joints;
        let a_max = |j: usize| self.params.stop_deceleration + acc[j].abs();
        // The target is where the command is at this cycle, the reference where it was one
        // period ago: the error counts from the reference moved on at the target's speed.
        // Counted from the reference itself, the pursuit settled one period ahead of the target
        // (q̇·dt), outside the joined check above 5 % of the speed limit, and a rejoin in
        // motion never ended.
        let err = |j: usize| q[j] - (self.q_ref[j] + v[j] * dt);
        let bound = |j: usize| v[j].abs().max(HOLD_SPEED_SHARE * joints[j].max_velocity).min(joints[j].max_velocity);
        // The time the slowest joint needs to close its error: at the stopping speed for 0.8
        // of a_max (braking a little early), and near the target at the speed that closes
        // half the error in a period (the discrete pursuit then settles instead of cycling).
        let mut horizon = 0.0_f64;
        for j in 0..joints.len() {
            let e = err(j).abs();
            let closing = (1.6 * a_max(j) * e).sqrt().min(0.5 * e / dt);
            if closing > 0.0 {
                horizon = horizon.max(e / closing);
            }
        }
        let correction = |j: usize| if horizon > 0.0 { err(j) / horizon } else { 0.0 };
        // The largest share of the corrections that keeps every joint within its speed bound.
        let mut share = 1.0_f64;
        for j in 0..joints.len() {
            let (c, b) = (correction(j), bound(j));
            if (v[j] + c).abs() > b && c != 0.0 {
                share = share.min(((b * c.signum() - v[j]) / c).clamp(0.0, 1.0));
            }
        }
        // One factor on every joint's change of speed, the largest within each one's a_max.
        let mut rate = 1.0_f64;
        for j in 0..joints.len() {
            let change = (v[j] + share * correction(j) - self.qd_ref[j]).abs();
            if change > a_max(j) * dt {
                rate = rate.min(a_max(j) * dt / change);
            }
        }
        let mut joined = true;
        for (j, jm) in joints.iter().enumerate() {
            let old = self.qd_ref[j];
            let e = q[j] - (self.q_ref[j] + v[j] * dt);
            let wanted = v[j] + if horizon > 0.0 { share * e / horizon } else { 0.0 };
            let new = (old + rate * (wanted - old)).clamp(-jm.max_velocity, jm.max_velocity);
            self.q_ref[j] = (self.q_ref[j] + new * dt).clamp(jm.lower, jm.upper);
            self.qd_ref[j] = new;
            self.qdd_ref[j] = (new - old) / dt;
            // On it: a step in speed of REJOIN_SPEED_SHARE of the limit is overshot by a
            // fraction of that, and a step in position of it over one period likewise.
            let dv = REJOIN_SPEED_SHARE * jm.max_velocity;
            joined &= (q[j] - self.q_ref[j]).abs() <= dv * dt && (v[j] - new).abs() <= dv;
        }
        if joined {
            self.q_ref.copy_from_slice(q);
            self.qd_ref.copy_from_slice(v);
            self.qdd_ref.copy_from_slice(acc);
            self.set_mode(ServoMode::Tracking);
        }
    }

    /// Tracking error |q* − q| and the share of the last second at a drive limit, into the
    /// status; a warning (at most every 5 s) while the drives saturate.
    fn report_tracking(&mut self, now: f64) {
        let error = max_abs_difference(&self.q_ref, self.plant.positions());
        self.status.note_tracking_error(error);
        let sat = self.plant.saturated();
        let slot = &mut self.saturation[self.saturation_at];
        self.saturated_cycles = self.saturated_cycles + sat as usize - *slot as usize;
        *slot = sat;
        self.saturation_at = (self.saturation_at + 1) % self.saturation.len();
        let share = self.saturated_cycles as f64 / self.saturation.len() as f64;
        self.status.set_saturation(share);
        if sat {
            self.status.report(StatusCode::VelocityLimited, || {
                format!("a drive at its voltage or current limit ({:.1} % of the last second)", 100.0 * share)
            });
            if self.saturation_log.ready(now) {
                log::warn!("a drive is at its voltage or current limit ({:.1} % of the last second, tracking error {error:.4}): the reference asks for more than the motors deliver", 100.0 * share);
            }
        }
    }

    /// The plant's sensor reading in the tool frame, tared: the first `wrench_tare_samples`
    /// readings are averaged into the tare (and reported untared meanwhile).
    fn read_sensor(&mut self) {
        let Some(w) = self.plant.wrench() else { return };
        let mut w = rotate(&self.model, &mut self.kin, self.plant.positions(), &w, true);
        let want = self.params.wrench_tare_samples;
        let (sum, n) = &mut self.tare_sum;
        if *n < want {
            for i in 0..6 {
                sum[i] += w[i];
            }
            *n += 1;
            if *n == want {
                self.tare = sum.map(|v| v / want as f64);
                log::info!("wrist sensor tared over {want} readings: {:?}", self.tare);
            }
        }
        for i in 0..6 {
            w[i] -= self.tare[i];
        }
        self.sensed = Some(w);
    }

    /// max_contact_force: past it, the reference goes back to the last one where the force was
    /// below half of it, and the servo holds there; while it holds, it reports a fault.
    fn guard_contact(&mut self) {
        let max = self.params.max_contact_force;
        let Some(wt) = (max > 0.0).then_some(self.sensed).flatten() else { return };
        // The norm is the same in either frame: the base frame is needed only for the direction
        // remembered at a back-off.
        let f = (wt[0] * wt[0] + wt[1] * wt[1] + wt[2] * wt[2]).sqrt();
        let backed_off = self.mode.backed_off().is_some();
        if f <= 0.5 * max && !backed_off {
            self.safe_ref.copy_from_slice(&self.q_ref);
        }
        if f > max && !backed_off {
            log::error!("contact force {f:.1} N over max_contact_force {max} N: backing off to where it was below {:.1} N and holding", 0.5 * max);
            self.q_ref.copy_from_slice(&self.safe_ref);
            self.qd_ref.fill(0.0);
            self.qdd_ref.fill(0.0);
            let w = rotate(&self.model, &mut self.kin, self.plant.positions(), &wt, false);
            let direction = [w[0] / f, w[1] / f, w[2] / f];
            self.set_mode(ServoMode::Holding(HoldCause::BackedOff { direction }));
        }
        if self.mode.backed_off().is_some() {
            self.status.report(StatusCode::Fault, || {
                format!("contact force passed max_contact_force {max} N: backed off, holding ({f:.1} N now)")
            });
        }
    }

    /// After a back-off, whether `q` would press the tool further into the contact (by more
    /// than 0.1 mm along the force it backed off from) than the held reference does.
    fn presses_further(&mut self, q: &[f64]) -> bool {
        let Some(dir) = self.mode.backed_off() else { return false };
        forward_kinematics(&self.model, &mut self.kin, &self.q_ref);
        let held = self.kin.tip.pos;
        forward_kinematics(&self.model, &mut self.kin, q);
        let d = self.kin.tip.pos - held;
        // The force points out of the surface: pressing further is moving against it.
        d.x * dir[0] + d.y * dir[1] + d.z * dir[2] < -1e-4
    }

    /// Takes a command into the reference; true when it moved the reference (taken or approached).
    fn take_command(&mut self, now: f64, cmd: Result<JointCommand, String>, dt_cycle: f64) -> bool {
        let cmd = match cmd {
            Ok(c) => c,
            Err(e) => {
                if self.bad_input.ready(now) {
                    log::error!("{e}: ignored");
                }
                self.status.report(StatusCode::Fault, || format!("{e}: ignored"));
                return false;
            }
        };
        if self.presses_further(&cmd.position) {
            if self.bad_input.ready(now) {
                log::warn!("joint_command would press further into the contact the servo backed off from: ignored");
            }
            self.heard(now);
            return false;
        }
        // How far a command starts from the held position (checked only from a hold).
        let jump = if self.mode.held() { max_abs_difference(&cmd.position, &self.q_ref) } else { 0.0 };
        let within = self.model.within_limits(&cmd.position, 1e-9);
        let take_within = if self.mode == ServoMode::Approaching {
            self.params.resume_speed * dt_cycle
        } else {
            self.params.resume_tolerance
        };
        if jump > take_within {
            self.approach(now, &cmd.position, jump, within, dt_cycle)
        } else if within {
            self.follow(now, &cmd);
            true
        } else {
            self.status.report(StatusCode::JointLimit, || "joint_command outside the joint limits: ignored".into());
            if self.bad_input.ready(now) {
                log::error!("joint_command outside the joint limits: ignored");
            }
            false
        }
    }

    /// A command `jump` from the held reference: approached along the straight line in joint
    /// space at resume_speed (one factor for all joints) while it is inside the limits and the
    /// servo is not braking; it is taken once within one step. True when the reference moved.
    fn approach(&mut self, now: f64, target: &[f64], jump: f64, within: bool, dt_cycle: f64) -> bool {
        let (tol, speed) = (self.params.resume_tolerance, self.params.resume_speed);
        let approach = self.mode != ServoMode::Braking && within;
        if approach {
            self.set_mode(ServoMode::Approaching);
            let s = (speed * dt_cycle / jump).min(1.0);
            for j in 0..self.q_ref.len() {
                let step = s * (target[j] - self.q_ref[j]);
                self.q_ref[j] += step;
                self.qd_ref[j] = step / dt_cycle;
                self.qdd_ref[j] = 0.0;
            }
            self.heard(now);
        } else if self.mode == ServoMode::Approaching {
            self.set_mode(ServoMode::Holding(HoldCause::Waiting));
        }
        self.status.report(StatusCode::Fault, || {
            format!("joint_command {jump:.3} from the held position (resume_tolerance {tol}): approaching at {speed}")
        });
        if self.bad_input.ready(now) {
            log::warn!("joint_command starts {jump:.3} from the held position (more than resume_tolerance {tol}): approaching it at {speed}");
        }
        approach
    }

    /// A command inside the limits near the reference: its trajectory at this cycle (moved on
    /// by its age) is taken, or pursued when the servo comes from a hold, braking, a gap or a
    /// jump (Rejoining).
    fn follow(&mut self, now: f64, cmd: &JointCommand) {
        let age = crate::plausible_age(cmd.age, self.params.command_timeout);
        // While rejoining, the target itself moves to the new command.
        let [q, v, a] = match &mut self.mode {
            ServoMode::Rejoining { target } => target,
            _ => &mut self.work,
        };
        // Where the command's trajectory is at this cycle, never past a position limit.
        for (j, jm) in self.model.joints.iter().enumerate() {
            let aj =
                self.params.max_acceleration.get(j).map_or(cmd.acceleration[j], |&m| cmd.acceleration[j].clamp(-m, m));
            (q[j], v[j]) = second_order(cmd.position[j], cmd.velocity[j], aj, age, jm.lower, jm.upper);
            a[j] = aj;
        }
        // After a hold, braking or a gap of more than hold_periods (or while rejoining) the
        // command is pursued, not jumped to; so is a stream that jumps by more than
        // resume_tolerance (a source that stalled and resumed further on its timeline: a
        // stream's own steps are a few mrad). The end of an approach at resume_speed is taken
        // as it is: it is one step away.
        let jumped = max_abs_difference(q, &self.q_ref) > self.params.resume_tolerance;
        let rejoin = match self.mode {
            ServoMode::Approaching => false,
            ServoMode::Rejoining { .. } | ServoMode::Braking | ServoMode::Holding(_) => true,
            ServoMode::Tracking => self.since_command > self.params.hold_periods || jumped,
        };
        if !rejoin {
            let [q, v, a] = &self.work;
            self.q_ref.copy_from_slice(q);
            self.qd_ref.copy_from_slice(v);
            self.qdd_ref.copy_from_slice(a);
            self.set_mode(ServoMode::Tracking);
        } else if !matches!(self.mode, ServoMode::Rejoining { .. }) {
            let target = std::mem::take(&mut self.work);
            self.set_mode(ServoMode::Rejoining { target });
        }
        self.heard(now);
    }

    /// A command was taken at `now`: the staleness clock restarts, and the gap since the one
    /// before counts toward `longest_command_gap`, also across a timeout (the gaps that matter).
    fn heard(&mut self, now: f64) {
        if let Some(t) = self.last_taken {
            self.longest_command_gap = self.longest_command_gap.max(now - t);
        }
        self.last_cmd = Some(now);
        self.last_taken = Some(now);
    }

    /// Every joint toward rest from the last reference, never past a position limit; at rest the
    /// reference is held. A path-maintaining stop ([`path_stop_scale`]), the fastest joint at
    /// `stop_deceleration`: braked at one deceleration each, a slow joint stopped first and the
    /// tip swerved off the line. False once at rest.
    fn brake(&mut self, dt: f64) -> bool {
        let decel = self.params.stop_deceleration;
        let scale = path_stop_scale(&self.qd_ref, |_| decel, dt);
        let mut moving = false;
        for (j, jm) in self.model.joints.iter().enumerate() {
            let v = self.qd_ref[j];
            let v_new = v * scale;
            self.qd_ref[j] = v_new;
            self.qdd_ref[j] = (v_new - v) / dt;
            self.q_ref[j] = (self.q_ref[j] + v_new * dt).clamp(jm.lower, jm.upper);
            if self.q_ref[j] == jm.lower || self.q_ref[j] == jm.upper {
                self.qd_ref[j] = 0.0;
            }
            moving |= self.qd_ref[j] != 0.0;
        }
        if !moving {
            self.qdd_ref.iter_mut().for_each(|v| *v = 0.0);
        }
        moving
    }
}

fn check_initial(model: &RobotModel, q0: &[f64]) -> Result<(), String> {
    let n = model.nq();
    if q0.len() != n || !model.within_limits(q0, 0.0) {
        return Err(format!("parameter 'initial_positions' needs {n} values inside the joint limits, got {q0:?}"));
    }
    Ok(())
}

/// (q, q̇) after `dt` along q̈ = `a` from (q, v), q kept within [lower, upper]: the servo's
/// second-order hold, the command moved on by its age, and the rejoin target moved on.
fn second_order(q: f64, v: f64, a: f64, dt: f64, lower: f64, upper: f64) -> (f64, f64) {
    ((q + v * dt + 0.5 * a * dt * dt).clamp(lower, upper), v + a * dt)
}
