//! Trajectory generation (seed 000 section 5.1): quintic polynomials with position, velocity and
//! acceleration at both ends, segments joined with continuous acceleration, joint-space
//! trajectories, and Cartesian trajectories with a quintic per position axis and the orientation
//! interpolated by the equivalent angle-axis of R0ᵀ Rf.

use nalgebra::{Matrix3, Vector3, Vector6};

use crate::spatial::{angular, rotation_exp, rotation_log, stack, Frame, Twist};

/// Position, velocity and acceleration of one coordinate.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Sample {
    pub p: f64,
    pub v: f64,
    pub a: f64,
}

#[derive(Debug, Clone, PartialEq)]
pub enum TrajectoryError {
    BadDuration(f64),
    NotFinite,
    LengthMismatch,
    Empty,
}

impl std::fmt::Display for TrajectoryError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            TrajectoryError::BadDuration(t) => write!(f, "duration must be finite and > 0, got {t}"),
            TrajectoryError::NotFinite => write!(f, "non-finite boundary condition"),
            TrajectoryError::LengthMismatch => write!(f, "start and goal have different lengths"),
            TrajectoryError::Empty => write!(f, "no segment"),
        }
    }
}

impl std::error::Error for TrajectoryError {}

/// The time law of a Cartesian motion's coordinates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Profile {
    /// Position, speed and acceleration continuous, rest to rest (seed 000 §5.1).
    #[default]
    Quintic,
    /// Position and speed continuous, the acceleration jumping at both ends: the law seed 000
    /// §5.2's examples print.
    Cubic,
}

/// θ(t) = a0 + a1 t + … + a5 t⁵ on [0, T].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Quintic {
    /// The seed's coefficients a0…a5 (time in seconds).
    pub a: [f64; 6],
    pub duration: f64,
    /// The same polynomial in normalised time τ = t/T: b_k = a_k T^k. Evaluating in τ avoids
    /// the cancellation of large a_k t^k terms when T is short.
    b: [f64; 6],
}

impl Quintic {
    /// The seed's closed-form coefficients for the boundary conditions
    /// θ(0) = start.p, θ'(0) = start.v, θ''(0) = start.a and the same for `end` at t = T.
    ///
    /// One correction: seed 000 prints the T² term of a3 as (θf'' − 12·θ0''); substituting back
    /// into θ(T) and θ'(T) shows it must be (θf'' − 3·θ0'') (the usual result), which the
    /// boundary-condition test checks with θ0'' ≠ 0.
    pub fn new(duration: f64, start: Sample, end: Sample) -> Result<Quintic, TrajectoryError> {
        if !(duration.is_finite() && duration > 0.0) {
            return Err(TrajectoryError::BadDuration(duration));
        }
        let vals = [start.p, start.v, start.a, end.p, end.v, end.a];
        if !vals.iter().all(|v| v.is_finite()) {
            return Err(TrajectoryError::NotFinite);
        }
        let t = duration;
        let (t2, t3) = (t * t, t * t * t);
        let (t4, t5) = (t3 * t, t3 * t2);
        let d = end.p - start.p;
        let (v0, a0, vf, af) = (start.v * t, start.a * t2, end.v * t, end.a * t2);
        let b = [
            start.p,
            v0,
            a0 / 2.0,
            (20.0 * d - (8.0 * vf + 12.0 * v0) + (af - 3.0 * a0)) / 2.0,
            (-30.0 * d + (14.0 * vf + 16.0 * v0) + (3.0 * a0 - 2.0 * af)) / 2.0,
            (12.0 * d - (6.0 * vf + 6.0 * v0) + (af - a0)) / 2.0,
        ];
        Ok(Quintic {
            b,
            a: [
                start.p,
                start.v,
                start.a / 2.0,
                (20.0 * d - (8.0 * end.v + 12.0 * start.v) * t + (end.a - 3.0 * start.a) * t2) / (2.0 * t3),
                (-30.0 * d + (14.0 * end.v + 16.0 * start.v) * t + (3.0 * start.a - 2.0 * end.a) * t2) / (2.0 * t4),
                (12.0 * d - (6.0 * end.v + 6.0 * start.v) * t + (end.a - start.a) * t2) / (2.0 * t5),
            ],
            duration,
        })
    }

    /// Rest-to-rest motion from p0 to pf.
    pub fn rest_to_rest(duration: f64, p0: f64, pf: f64) -> Result<Quintic, TrajectoryError> {
        Quintic::new(duration, Sample { p: p0, ..Default::default() }, Sample { p: pf, ..Default::default() })
    }

    /// The cubic from p0 moving at v0 to pf at rest (seed 000 §5.2's examples print
    /// y0·(1 − 3t² + 2t³) from rest): four conditions fix it, and the quintic with its boundary
    /// accelerations a(0) = 2c2, a(T) = 2c2 + 6c3·T is that cubic. The acceleration jumps from
    /// and to zero at both ends.
    pub fn cubic(duration: f64, p0: f64, v0: f64, pf: f64) -> Result<Quintic, TrajectoryError> {
        let (d, t) = (pf - p0, duration);
        let c2 = (3.0 * d - 2.0 * v0 * t) / (t * t);
        let c3 = (v0 * t - 2.0 * d) / (t * t * t);
        Quintic::new(t, Sample { p: p0, v: v0, a: 2.0 * c2 }, Sample { p: pf, v: 0.0, a: 2.0 * c2 + 6.0 * c3 * t })
    }

    /// Sample at t, clamped to [0, T] (before: start state; after: end state, held).
    pub fn sample(&self, t: f64) -> Sample {
        let tau = t.clamp(0.0, self.duration) / self.duration;
        let (b, inv) = (&self.b, 1.0 / self.duration);
        Sample {
            p: b[0] + tau * (b[1] + tau * (b[2] + tau * (b[3] + tau * (b[4] + tau * b[5])))),
            v: (b[1] + tau * (2.0 * b[2] + tau * (3.0 * b[3] + tau * (4.0 * b[4] + tau * 5.0 * b[5])))) * inv,
            a: (2.0 * b[2] + tau * (6.0 * b[3] + tau * (12.0 * b[4] + tau * 20.0 * b[5]))) * inv * inv,
        }
    }

    /// Peak |velocity| and |acceleration| over the segment (dense scan; for limit checks).
    pub fn peaks(&self) -> (f64, f64) {
        let steps = 200;
        (0..=steps).fold((0.0f64, 0.0f64), |(pv, pa), k| {
            let s = self.sample(self.duration * k as f64 / steps as f64);
            (pv.max(s.v.abs()), pa.max(s.a.abs()))
        })
    }
}

/// Several quintic segments back to back; each starts at the previous one's end state, so
/// position, velocity and acceleration are continuous at the joins.
#[derive(Debug, Clone, PartialEq)]
pub struct QuinticSpline {
    segments: Vec<Quintic>,
    starts: Vec<f64>,
}

impl QuinticSpline {
    /// Through `waypoints` (state at each knot) with the given segment durations.
    pub fn through(waypoints: &[Sample], durations: &[f64]) -> Result<QuinticSpline, TrajectoryError> {
        if waypoints.len() < 2 {
            return Err(TrajectoryError::Empty);
        }
        if durations.len() != waypoints.len() - 1 {
            return Err(TrajectoryError::LengthMismatch);
        }
        let mut segments = Vec::with_capacity(durations.len());
        let mut starts = Vec::with_capacity(durations.len());
        let mut t0 = 0.0;
        for (w, &d) in waypoints.windows(2).zip(durations) {
            segments.push(Quintic::new(d, w[0], w[1])?);
            starts.push(t0);
            t0 += d;
        }
        Ok(QuinticSpline { segments, starts })
    }

    pub fn duration(&self) -> f64 {
        self.starts.last().unwrap() + self.segments.last().unwrap().duration
    }

    pub fn sample(&self, t: f64) -> Sample {
        let i = self.starts.partition_point(|&s| s <= t).saturating_sub(1);
        self.segments[i].sample(t - self.starts[i])
    }

    pub fn segments(&self) -> &[Quintic] {
        &self.segments
    }
}

/// One quintic per joint, all of the same duration.
#[derive(Debug, Clone, PartialEq)]
pub struct JointTrajectory {
    pub joints: Vec<Quintic>,
}

impl JointTrajectory {
    pub fn new(duration: f64, start: &[Sample], goal: &[Sample]) -> Result<JointTrajectory, TrajectoryError> {
        if start.len() != goal.len() {
            return Err(TrajectoryError::LengthMismatch);
        }
        let joints = start.iter().zip(goal).map(|(s, g)| Quintic::new(duration, *s, *g)).collect::<Result<_, _>>()?;
        Ok(JointTrajectory { joints })
    }

    pub fn duration(&self) -> f64 {
        self.joints.first().map_or(0.0, |q| q.duration)
    }

    /// Writes q, q̇, q̈ at t into the three slices (no allocation).
    pub fn sample_into(&self, t: f64, q: &mut [f64], qd: &mut [f64], qdd: &mut [f64]) {
        for (i, j) in self.joints.iter().enumerate() {
            let s = j.sample(t);
            q[i] = s.p;
            qd[i] = s.v;
            qdd[i] = s.a;
        }
    }
}

/// Pose, twist and acceleration of the tip at one instant (base frame, `[v; w]`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CartesianSample {
    pub pose: Frame,
    pub twist: Twist,
    /// The twist's derivative `[v̇; ω̇]`.
    pub accel: Vector6<f64>,
}

/// Straight-line position (a quintic per axis) and angle-axis orientation.
///
/// The orientation is R(t) = R0 · exp([r(t)]) with r a rotation vector in the R0 frame, one
/// quintic per component from r(0) = 0 to r(T) = log(R0ᵀ Rf). From rest every component is the
/// same quintic scaled by the axis, so r(t) = k θ(t): exactly the seed's equivalent angle-axis
/// interpolation with a quintic on the angle (k fixed, θ from 0 to θf). Starting from a moving
/// state (a re-plan) r'(0) = R0ᵀ ω0 and r''(0) = R0ᵀ α0 make the angular velocity and
/// acceleration continuous. Every R(t) is a rotation, unlike the element-wise interpolation the
/// seed warns about.
#[derive(Debug, Clone, PartialEq)]
pub struct CartesianTrajectory {
    pub position: [Quintic; 3],
    pub r0: Matrix3<f64>,
    pub rotation: [Quintic; 3],
}

/// Left Jacobian of SO(3): ω = J_l(r) ṙ for R = exp([r]).
fn left_jacobian(r: &Vector3<f64>) -> Matrix3<f64> {
    let th = r.norm();
    let k = r.cross_matrix();
    if th < 1e-8 {
        return Matrix3::identity() + k * 0.5;
    }
    Matrix3::identity() + k * ((1.0 - th.cos()) / (th * th)) + k * k * ((th - th.sin()) / (th * th * th))
}

impl CartesianTrajectory {
    /// From pose `start` at rest to `goal` at rest.
    pub fn new(duration: f64, start: &Frame, goal: &Frame) -> Result<Self, TrajectoryError> {
        Self::from_state(duration, start, &Twist::zeros(), &Vector6::zeros(), goal, Profile::Quintic)
    }

    /// From pose `start` moving with `twist` and `accel` (base frame, `[v; ω]`) to `goal` at
    /// rest, each coordinate along `profile` (a cubic ignores `accel`).
    pub fn from_state(
        duration: f64,
        start: &Frame,
        twist: &Twist,
        accel: &Vector6<f64>,
        goal: &Frame,
        profile: Profile,
    ) -> Result<Self, TrajectoryError> {
        if !twist.iter().chain(accel.iter()).all(|v| v.is_finite()) {
            return Err(TrajectoryError::NotFinite);
        }
        let q = |p0: f64, v0: f64, a0: f64, pf: f64| match profile {
            Profile::Quintic => {
                Quintic::new(duration, Sample { p: p0, v: v0, a: a0 }, Sample { p: pf, v: 0.0, a: 0.0 })
            }
            Profile::Cubic => Quintic::cubic(duration, p0, v0, pf),
        };
        let position = [
            q(start.pos.x, twist[0], accel[0], goal.pos.x)?,
            q(start.pos.y, twist[1], accel[1], goal.pos.y)?,
            q(start.pos.z, twist[2], accel[2], goal.pos.z)?,
        ];
        let rf = rotation_log(&(start.rot.transpose() * goal.rot));
        let w0 = start.rot.transpose() * angular(twist);
        let a0 = start.rot.transpose() * angular(accel);
        let rotation = [q(0.0, w0.x, a0.x, rf.x)?, q(0.0, w0.y, a0.y, rf.y)?, q(0.0, w0.z, a0.z, rf.z)?];
        Ok(CartesianTrajectory { position, r0: start.rot, rotation })
    }

    pub fn duration(&self) -> f64 {
        self.position[0].duration
    }

    fn angular(&self, t: f64) -> (Matrix3<f64>, Vector3<f64>) {
        let s = [self.rotation[0].sample(t), self.rotation[1].sample(t), self.rotation[2].sample(t)];
        let r = Vector3::new(s[0].p, s[1].p, s[2].p);
        let rd = Vector3::new(s[0].v, s[1].v, s[2].v);
        let rot = self.r0 * rotation_exp(&r);
        (rot, self.r0 * (left_jacobian(&r) * rd))
    }

    pub fn sample(&self, t: f64) -> CartesianSample {
        let s = [self.position[0].sample(t), self.position[1].sample(t), self.position[2].sample(t)];
        let (rot, w) = self.angular(t);
        // ω̇ = R0 (J_l(r) r̈ + J̇_l ṙ); the second term vanishes whenever r ∥ ṙ (every motion from
        // rest), so it is taken by a central difference of ω, exact to O(h²).
        let h = 1e-6;
        let tc = t.clamp(h, self.duration() - h);
        let wdot = (self.angular(tc + h).1 - self.angular(tc - h).1) / (2.0 * h);
        let wdot = if t >= self.duration() { Vector3::zeros() } else { wdot };
        CartesianSample {
            pose: Frame { rot, pos: Vector3::new(s[0].p, s[1].p, s[2].p) },
            twist: stack(&Vector3::new(s[0].v, s[1].v, s[2].v), &w),
            accel: stack(&Vector3::new(s[0].a, s[1].a, s[2].a), &wdot),
        }
    }
}

/// The factor of a path-maintaining stop (IEC 60204-1 category 1, as industrial controllers make
/// their controlled stops): over `dt` every joint's speed becomes s·vᵢ, so all stop in the same
/// cycle along the direction they had and the tip stays on its path to first order. s ∈ [0, 1]
/// is the smallest that keeps every change (1 − s)|vᵢ| within `decel(i)`·dt; 0 when every joint
/// can stop within this step. Used by the servo's braking and the resolver's stop alike.
pub fn path_stop_scale(v: &[f64], decel: impl Fn(usize) -> f64, dt: f64) -> f64 {
    v.iter().enumerate().filter(|(_, v)| v.abs() > 0.0).map(|(i, v)| 1.0 - decel(i) * dt / v.abs()).fold(0.0, f64::max)
}
