//! Hybrid force/position control for a position-controlled arm (seed 000 §5.4), in the
//! kinematic controller. A force goal names a task frame {T} and, per axis of it, whether the
//! axis is position controlled (it follows the Cartesian reference) or force controlled. Along
//! a force axis the reference is replaced by a position the force loop moves:
//!
//!   ṗᵢ = sat(K_f·(F_d,i − F_c,i) + K_i·∫(F_d,i − F_c,i) dt, ±v_max),
//!
//! F_c = −F the force the tool exerts (F, the wrist sensor's, acts on the tool), F_d the
//! setpoint. Against a surface of stiffness k the exerted force obeys Ḟ_c = k·ṗ, so the loop is
//! first order with the rate k·K_f (its time constant 1/(k·K_f)) as long as the position loop
//! under it is faster. Before contact the tool approaches along the setpoint at up to v_max for
//! the goal's approach distance (where nothing can be touched), then at the touch speed v_t: a
//! position-controlled arm reacts to the touch only a few cycles t_r later, so the impact
//! overshoots by about k·v_t·t_r on a surface of stiffness k, and only a slow touch bounds it.
//! A force-controlled rotation about an axis of {T} turns the tool about it, through the tool
//! point, at
//!
//!   ωᵢ = sat(K_m·(M_d,i − M_c,i), ±ω_max),
//!
//! so a moment setpoint of zero lets the tool yield to any moment until it vanishes (the seed's
//! artificial constraint of zero moments about a peg's cross axes).
//!
//! A goal ends released (on request) or aborted (no contact within its timeout, or the wrist
//! sensor silent); either way the force axes then hold where they were, until a new Cartesian
//! goal (a new goal id, planned by the generator from the measured pose) or a joint or jog
//! source takes over, so nothing moves when force control stops.

use manipulator_core::force::Selection;
use manipulator_core::redundancy::CartesianReference;
use manipulator_core::spatial::Frame;
use manipulator_core::spatial::{linear, rotate, rotation_exp, rotation_log};
use manipulator_core::Wrench;
use nalgebra::{Matrix3, Vector3};

use crate::types::Stamp;

/// The force loop's parameters (the same for every force axis).
#[derive(Debug, Clone, PartialEq)]
pub struct ForceParams {
    /// K_f: speed along a force axis per newton of force error (m/s/N).
    pub gain: f64,
    /// K_i: speed per newton-second of integrated force error (m/s/(N·s)).
    pub integral_gain: f64,
    /// v_max: the largest speed along a force axis (m/s).
    pub max_speed: f64,
    /// v_t: the approach's speed past the goal's approach distance, at which it touches (m/s; at
    /// most v_max).
    pub touch_speed: f64,
    /// The approach's acceleration and deceleration along the setpoint (m/s²).
    pub approach_acceleration: f64,
    /// ρ: in contact, the force loop's rate k̂·K_f (1/s) that the gain is raised to on a soft
    /// surface, k̂ the contact's stiffness as sensed at the touch (K_f = max(gain, ρ/k̂)); 0:
    /// the gain alone.
    pub bandwidth: f64,
    /// K_m: turning speed about a force-controlled rotation axis per N·m of moment error
    /// (rad/s/(N·m)).
    pub moment_gain: f64,
    /// ω_max: the largest turning speed about such an axis (rad/s).
    pub max_angular_speed: f64,
    /// The largest moment setpoint accepted (N·m).
    pub max_moment: f64,
    /// The exerted force along the setpoint that counts as contact (N).
    pub contact_force: f64,
    /// A goal's contact timeout when it gives none (s).
    pub contact_timeout: f64,
    /// The largest setpoint accepted (N).
    pub max_force: f64,
    /// A force goal is aborted when the wrist sensor has been silent this long (s).
    pub wrench_timeout: f64,
    /// Interval between two status answers of the running goal (s).
    pub feedback_period: f64,
}

/// A force goal as the node decoded it (a part it could not decode is `Err(reason)`).
#[derive(Debug, Clone, PartialEq)]
pub struct ForceRequest {
    pub stamp: Stamp,
    /// End the running goal and hold.
    pub release: bool,
    /// Orientation of {T} in the base frame.
    pub frame: Result<Matrix3<f64>, String>,
    /// Six values: true = position, false = force controlled.
    pub position_axes: Vec<bool>,
    /// What the tool should exert, in {T} (N, N·m).
    pub wrench: Wrench,
    /// Seconds; 0: the parameter's.
    pub contact_timeout: f64,
    /// How far along the setpoint the tool may move before contact is possible (m): covered at
    /// up to v_max; 0: the whole approach at the touch speed.
    pub approach_distance: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ForceState {
    Seeking,
    InContact,
    Released,
    Aborted,
    Rejected,
}

/// One answer to a force goal: a change of state or the running goal's feedback.
#[derive(Debug, Clone, PartialEq)]
pub struct ForceAnswer {
    pub stamp: Stamp,
    pub state: ForceState,
    /// The wrench the tool exerts, in {T}.
    pub exerted: Wrench,
    /// max |F_d,i − F_c,i| over the force axes (N) and the moment axes (N·m).
    pub force_error: f64,
    pub reason: String,
    /// The running (or last) goal's task frame and selection.
    pub selection: Selection,
    /// The pose the goal holds the tool to, force axes included (`None` before `apply` ran).
    pub reference: Option<Frame>,
}

/// What a force axis knows of the contact's stiffness.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Touch {
    /// Not touched (or the contact was lost).
    Free,
    /// Touched with the loop's offset and the force at the touch.
    At { offset: f64, force: f64 },
    /// The contact's stiffness k̂ (N/m) along the axis, as the loop sees it.
    Known(f64),
}

/// The share of the setpoint at which the stiffness is read: far enough from the touch for the
/// secant to be well conditioned, before the loop slows down near the setpoint.
const TOUCH_SHARE: f64 = 0.8;

#[derive(Debug, Clone, Copy, PartialEq)]
enum Phase {
    Idle,
    Active {
        contact: bool,
        since: f64,
        timeout: f64,
    },
    /// Ended; the force axes hold while the Cartesian source's goal id is this one (`None`: no
    /// source).
    Held {
        goal: Option<Option<u32>>,
    },
}

pub struct HybridForce {
    params: ForceParams,
    phase: Phase,
    selection: Selection,
    setpoint: Wrench,
    stamp: Stamp,
    /// The tip position in {T} when the goal started, and the force loop's offset from it.
    origin: Vector3<f64>,
    offset: Vector3<f64>,
    rate: Vector3<f64>,
    /// The tip orientation when the goal started, and the moment loop's turn from it about the
    /// axes of {T} (a rotation vector in {T}) and its rate.
    origin_rot: Matrix3<f64>,
    turn: Vector3<f64>,
    turn_rate: Vector3<f64>,
    integral: Vector3<f64>,
    /// The goal's approach distance (m).
    approach: f64,
    /// Per force axis, the contact's stiffness as sensed at the touch.
    touch: [Touch; 3],
    exerted: Wrench,
    error: f64,
    last_feedback: f64,
    /// The reference pose of the last `apply` of this goal.
    reference: Option<Frame>,
    answers: Vec<ForceAnswer>,
}

impl HybridForce {
    pub fn new(params: ForceParams) -> Self {
        HybridForce {
            params,
            phase: Phase::Idle,
            selection: Selection { axes: [true; 6], frame: Matrix3::identity() },
            setpoint: Wrench::zeros(),
            stamp: (0, 0),
            origin: Vector3::zeros(),
            offset: Vector3::zeros(),
            rate: Vector3::zeros(),
            origin_rot: Matrix3::identity(),
            turn: Vector3::zeros(),
            turn_rate: Vector3::zeros(),
            integral: Vector3::zeros(),
            approach: 0.0,
            touch: [Touch::Free; 3],
            exerted: Wrench::zeros(),
            error: 0.0,
            last_feedback: f64::NEG_INFINITY,
            reference: None,
            answers: Vec::new(),
        }
    }

    /// New parameters (a live change); bumpless: the integral term k_i·∫e keeps its value
    /// across a change of k_i (a step in it is a step in the speed pressed into the surface).
    /// Set to 0, the term goes, and its speed with it.
    pub fn set_params(&mut self, params: ForceParams) {
        let (old, new) = (self.params.integral_gain, params.integral_gain);
        if new > 0.0 && old != new {
            self.integral *= old / new;
        }
        self.params = params;
    }

    /// A goal runs.
    pub fn active(&self) -> bool {
        matches!(self.phase, Phase::Active { .. })
    }

    /// A goal runs or holds its axes: without a source the controller must hold the pose.
    pub fn holds_pose(&self) -> bool {
        !matches!(self.phase, Phase::Idle)
    }

    /// The answers due since the last call, oldest first.
    pub fn take_answers(&mut self) -> std::vec::Drain<'_, ForceAnswer> {
        self.answers.drain(..)
    }

    fn answer(&mut self, now: f64, stamp: Stamp, state: ForceState, reason: String) {
        self.last_feedback = now;
        let (exerted, force_error, selection, reference) = (self.exerted, self.error, self.selection, self.reference);
        self.answers.push(ForceAnswer { stamp, state, exerted, force_error, reason, selection, reference });
    }

    /// Why a setpoint cannot be taken for `axes`, if it cannot.
    fn check_setpoint(&self, axes: &[bool; 6], w: &Wrench) -> Result<(), String> {
        if !w.iter().all(|v| v.is_finite()) {
            return Err(format!("wrench {w:?} is not finite"));
        }
        if let Some(i) = (0..6).find(|&i| axes[i] && w[i] != 0.0) {
            return Err(format!(
                "wrench component {} = {} on a position-controlled axis (it must be 0 there)",
                AXIS_NAMES[i], w[i]
            ));
        }
        let f = Vector3::new(w[0], w[1], w[2]).norm();
        if f > self.params.max_force {
            return Err(format!("force setpoint {f:.3} N over force.max_force {} N", self.params.max_force));
        }
        let m = Vector3::new(w[3], w[4], w[5]).norm();
        if m > self.params.max_moment {
            return Err(format!("moment setpoint {m:.3} N·m over force.max_moment {} N·m", self.params.max_moment));
        }
        Ok(())
    }

    /// Refuses a goal the caller could not take.
    pub fn refuse(&mut self, now: f64, stamp: Stamp, reason: &str) {
        log::warn!("force goal rejected: {reason}");
        let last = self.last_feedback;
        self.answer(now, stamp, ForceState::Rejected, reason.into());
        self.last_feedback = last;
    }

    /// Takes a goal at `now`; `tip` is the commanded tip pose, `goal` the Cartesian source's goal
    /// id now (`None`: no Cartesian source).
    pub fn request(&mut self, now: f64, req: ForceRequest, tip: &Frame, goal: Option<u32>) {
        if req.release {
            if self.active() {
                self.hold(goal);
                self.answer(now, req.stamp, ForceState::Released, String::new());
            } else {
                self.answer(now, req.stamp, ForceState::Rejected, "release: no force goal is running".into());
            }
            return;
        }
        match self.accept(&req) {
            Ok(selection) => {
                if self.active() {
                    let (stamp, err) = (self.stamp, "replaced by a new force goal".to_string());
                    self.answer(now, stamp, ForceState::Released, err);
                }
                self.selection = selection;
                self.setpoint = req.wrench;
                self.stamp = req.stamp;
                self.origin = selection.frame.transpose() * tip.pos;
                self.origin_rot = tip.rot;
                self.reference = None;
                self.offset.fill(0.0);
                self.rate.fill(0.0);
                self.turn.fill(0.0);
                self.turn_rate.fill(0.0);
                self.integral.fill(0.0);
                self.approach = req.approach_distance;
                self.touch = [Touch::Free; 3];
                let timeout = if req.contact_timeout > 0.0 { req.contact_timeout } else { self.params.contact_timeout };
                // A zero setpoint (comply, as across a peg's hole) needs no contact.
                let contact = linear(&self.setpoint).iter().all(|v| *v == 0.0);
                self.phase = Phase::Active { contact, since: now, timeout };
                let state = if contact { ForceState::InContact } else { ForceState::Seeking };
                self.answer(now, req.stamp, state, String::new());
            }
            Err(reason) => {
                log::warn!("force goal rejected: {reason}");
                self.answer(now, req.stamp, ForceState::Rejected, reason);
            }
        }
    }

    fn accept(&self, req: &ForceRequest) -> Result<Selection, String> {
        let frame = req.frame.clone()?;
        let axes: [bool; 6] =
            req.position_axes.as_slice().try_into().map_err(|_| {
                format!("position_axes needs 6 values (x y z rx ry rz), got {}", req.position_axes.len())
            })?;
        if axes.iter().all(|a| *a) {
            return Err("no axis is force controlled (position_axes all true)".into());
        }
        if !(req.contact_timeout.is_finite() && req.contact_timeout >= 0.0) {
            return Err(format!("contact_timeout {} is not a time >= 0", req.contact_timeout));
        }
        if !(req.approach_distance.is_finite() && req.approach_distance >= 0.0) {
            return Err(format!("approach_distance {} is not a distance >= 0 (m)", req.approach_distance));
        }
        self.check_setpoint(&axes, &req.wrench)?;
        Selection::new(axes, frame).map_err(|e| e.to_string())
    }

    /// A new setpoint for the running goal (the standard `goal_wrench`), in {T} or, with
    /// `in_base`, in the base frame.
    pub fn set_setpoint(&mut self, w: &Wrench, in_base: bool) -> Result<(), String> {
        if !self.active() {
            return Err("goal_wrench: no force goal is running".into());
        }
        let mut w = *w;
        if in_base {
            let rt = self.selection.frame.transpose();
            w = rotate(&rt, &w);
            // Rounding leaves residues on the position axes of a frame not aligned with the base.
            for i in 0..6 {
                if self.selection.axes[i] && w[i].abs() < 1e-9 {
                    w[i] = 0.0;
                }
            }
        }
        self.check_setpoint(&self.selection.axes, &w).map_err(|e| format!("goal_wrench: {e}"))?;
        self.setpoint = w;
        Ok(())
    }

    fn hold(&mut self, goal: Option<u32>) {
        self.rate.fill(0.0);
        self.turn_rate.fill(0.0);
        self.phase = Phase::Held { goal: Some(goal) };
    }

    /// Held, bound to the source of the next [`HybridForce::apply`].
    fn hold_unbound(&mut self) {
        self.rate.fill(0.0);
        self.turn_rate.fill(0.0);
        self.phase = Phase::Held { goal: None };
    }

    /// Joint or jog sources ended Cartesian control: force control ends with it.
    pub fn drop_for(&mut self, now: f64, what: &str) {
        if self.active() {
            let stamp = self.stamp;
            self.answer(now, stamp, ForceState::Aborted, format!("{what} took over the arm"));
        }
        self.phase = Phase::Idle;
    }

    /// One cycle of `dt` s: `wrench` is the newest measured wrench on the tool in the base frame
    /// and its age (s), if any arrived.
    pub fn step(&mut self, now: f64, dt: f64, wrench: Option<(f64, Wrench)>) {
        let Phase::Active { contact, since, timeout } = self.phase else { return };
        let stamp = self.stamp;
        let w = match wrench {
            Some((age, w)) if age <= self.params.wrench_timeout => w,
            _ => {
                self.hold_unbound();
                let why = format!("no wrench from the wrist sensor for {} s: holding", self.params.wrench_timeout);
                log::warn!("force goal aborted: {why}");
                return self.answer(now, stamp, ForceState::Aborted, why);
            }
        };
        self.exerted = -rotate(&self.selection.frame.transpose(), &w);
        self.error = 0.0;
        self.step_moments(dt);
        self.step_forces(contact, dt);
        self.step_contact(now, contact, since, timeout);
    }

    /// The force loop on the force axes; before contact, the approach along the setpoint.
    fn step_forces(&mut self, contact: bool, dt: f64) {
        let p = self.params.clone();
        let (f, fd) = (linear(&self.exerted), linear(&self.setpoint));
        let dir = if fd.norm() > 0.0 { fd / fd.norm() } else { Vector3::zeros() };
        let approach = (!contact && fd.norm() > 0.0).then(|| self.approach_speed(&dir, dt));
        for i in 0..3 {
            if self.selection.axes[i] {
                continue;
            }
            let e = fd[i] - f[i];
            self.error = self.error.max(e.abs());
            if let Some(v) = approach.filter(|_| dir[i] != 0.0) {
                self.rate[i] = v * dir[i];
                self.offset[i] += self.rate[i] * dt;
                continue;
            }
            let gain = self.axis_gain(i, contact, f[i], fd[i]);
            let v = gain * e + p.integral_gain * self.integral[i];
            let sat = v.clamp(-p.max_speed, p.max_speed);
            // Integrate only while unsaturated, or when the error pulls out of saturation.
            if sat == v || e * v < 0.0 {
                self.integral[i] += e * dt;
            }
            self.rate[i] = sat;
            self.offset[i] += sat * dt;
        }
    }

    /// The approach's speed along the setpoint this cycle: up to v_max until the goal's approach
    /// distance, slowing down there to v_t, v_t beyond; speeding up and slowing down at the
    /// approach's acceleration.
    fn approach_speed(&self, dir: &Vector3<f64>, dt: f64) -> f64 {
        let p = &self.params;
        let touch = p.touch_speed.min(p.max_speed);
        let left = (self.approach - self.offset.dot(dir)).max(0.0);
        let braking = (touch * touch + 2.0 * p.approach_acceleration * left).sqrt();
        braking.min(p.max_speed).min(self.rate.dot(dir) + p.approach_acceleration * dt)
    }

    /// The goal's contact after this cycle's force, and its answers.
    fn step_contact(&mut self, now: f64, contact: bool, since: f64, timeout: f64) {
        let (contact_force, period, stamp) = (self.params.contact_force, self.params.feedback_period, self.stamp);
        let (f, fd) = (linear(&self.exerted), linear(&self.setpoint));
        let along = if fd.norm() > 0.0 { f.dot(&fd) / fd.norm() } else { 0.0 };
        if !contact && fd.norm() > 0.0 && along >= contact_force {
            self.phase = Phase::Active { contact: true, since, timeout };
            self.answer(now, stamp, ForceState::InContact, String::new());
        } else if contact && fd.norm() > 0.0 && along < 0.5 * contact_force {
            self.phase = Phase::Active { contact: false, since: now, timeout };
            self.touch = [Touch::Free; 3];
            log::warn!("force goal: contact lost ({along:.2} N along the setpoint)");
            self.answer(now, stamp, ForceState::Seeking, format!("contact lost ({along:.2} N along the setpoint)"));
        } else if !contact && now - since > timeout {
            self.hold_unbound();
            let why = format!(
                "no contact within {timeout} s (exerted {along:.2} N along the setpoint, contact at {} N): holding",
                contact_force
            );
            log::warn!("force goal aborted: {why}");
            self.answer(now, stamp, ForceState::Aborted, why);
        } else if now - self.last_feedback >= period {
            let state = if contact { ForceState::InContact } else { ForceState::Seeking };
            self.answer(now, stamp, state, String::new());
        }
    }

    /// K_f of force axis `i` this cycle, exerting `f` of the setpoint `fd`: the gain, raised on a
    /// soft contact to ρ/k̂. k̂ is the secant of the force over the commanded depth from the touch
    /// to the force's first reaching 80 % of the setpoint, kept while the contact lasts: taken
    /// from the commanded depth it includes the arm's own give, so the loop's rate k·K_f stays
    /// at ρ; on a stiff surface ρ/k̂ is below the gain, which then acts alone.
    fn axis_gain(&mut self, i: usize, contact: bool, f: f64, fd: f64) -> f64 {
        let p = &self.params;
        match self.touch[i] {
            _ if !contact || fd == 0.0 || p.bandwidth <= 0.0 => {}
            Touch::Free => self.touch[i] = Touch::At { offset: self.offset[i], force: f },
            Touch::At { offset, force } if f.abs() >= TOUCH_SHARE * fd.abs() => {
                let (dx, df) = (self.offset[i] - offset, f - force);
                if dx * df > 0.0 {
                    self.touch[i] = Touch::Known(df / dx);
                }
            }
            _ => {}
        }
        match self.touch[i] {
            Touch::Known(k) => p.gain.max(p.bandwidth / k),
            _ => p.gain,
        }
    }

    /// The moment loop on the force-controlled rotation axes: ωᵢ = sat(K_m·(M_d,i − M_c,i)).
    fn step_moments(&mut self, dt: f64) {
        let p = &self.params;
        for i in 0..3 {
            if self.selection.axes[3 + i] {
                continue;
            }
            let e = self.setpoint[3 + i] - self.exerted[3 + i];
            self.error = self.error.max(e.abs());
            self.turn_rate[i] = (p.moment_gain * e).clamp(-p.max_angular_speed, p.max_angular_speed);
            self.turn[i] += self.turn_rate[i] * dt;
        }
    }

    /// Replaces the force axes of `reference` (its Cartesian goal id `goal`, `None` for the
    /// controller's own hold) by the force loop's position and speed.
    pub fn apply(&mut self, reference: &mut CartesianReference, goal: Option<u32>) {
        match self.phase {
            // A new goal (planned by the generator from where the arm is) or the end of the
            // held one's stream (q* then stays where it is): the hold ends.
            Phase::Held { goal: Some(held) } if held != goal => self.phase = Phase::Idle,
            Phase::Held { goal: None } => self.phase = Phase::Held { goal: Some(goal) },
            _ => {}
        }
        if matches!(self.phase, Phase::Idle) {
            return;
        }
        let r = self.selection.frame;
        let mut pos = r.transpose() * reference.pose.pos;
        let t = &mut reference.twist;
        let mut vel = r.transpose() * Vector3::new(t[0], t[1], t[2]);
        for i in 0..3 {
            if !self.selection.axes[i] {
                pos[i] = self.origin[i] + self.offset[i];
                vel[i] = self.rate[i];
            }
        }
        reference.pose.pos = r * pos;
        let v = r * vel;
        t.fixed_rows_mut::<3>(0).copy_from(&v);
        if self.selection.axes[3..].iter().any(|a| !a) {
            self.apply_turn(reference);
        }
        self.reference = Some(reference.pose);
    }

    /// The reference's orientation with its turn about the force-controlled rotation axes of {T}
    /// replaced by the moment loop's: the reference's rotation from the goal's start,
    /// R_ref·R₀ᵀ = R_T·exp(φ)·R_Tᵀ, gets φᵢ = turnᵢ on those axes, and its angular velocity
    /// the loop's rates there.
    fn apply_turn(&self, reference: &mut CartesianReference) {
        let r = self.selection.frame;
        let mut phi = rotation_log(&(r.transpose() * reference.pose.rot * self.origin_rot.transpose() * r));
        let t = &mut reference.twist;
        let mut w = r.transpose() * Vector3::new(t[3], t[4], t[5]);
        for i in 0..3 {
            if !self.selection.axes[3 + i] {
                phi[i] = self.turn[i];
                w[i] = self.turn_rate[i];
            }
        }
        reference.pose.rot = r * rotation_exp(&phi) * r.transpose() * self.origin_rot;
        t.fixed_rows_mut::<3>(3).copy_from(&(r * w));
    }
}

const AXIS_NAMES: [&str; 6] = ["x", "y", "z", "rx", "ry", "rz"];
