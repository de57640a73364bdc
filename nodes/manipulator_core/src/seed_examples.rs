//! The two redundant-arm examples of seed 000 section 5.2 on the planar 3R (L = 1, 1, 0.3 m),
//! integrated at a fixed rate with the library alone, with the geometry needed to judge them.
//!
//! (A) Obstacle: the tip goes down the vertical line x = x0 from q = [20°, 30°, 20°] to y = 0 in
//!     1 s while the null space tracks q2* = [45°, −70°, 0°] with gain H; the rectangle
//!     [0.5, 1] x [−1, 0] must not be crossed by any link.
//! (B) Singularity: from q = [180°, −170°, −10°] the tip goes straight down by 0.1 m past y = 0
//!     ((x0, y0) taken from the angles: the seed prints (0.28, 0.27), but FK of those angles gives
//!     (0.285, 0.174)), with K = Kp·∂w/∂q in the null space.

use nalgebra::{Matrix3, Vector2, Vector3};

use crate::kinematics::{forward_kinematics, KinematicsData};
use crate::model::RobotModel;
use crate::redundancy::{
    CartesianReference, CriterionGains, RedundancyResolver, ResolverConfig, ResolverStatus, SecondaryTask,
};
use crate::spatial::{Frame, Twist};
use crate::task::{TaskKind, TaskSpace};
use crate::trajectory::Quintic;

/// Axis-aligned rectangle [xmin, xmax] x [ymin, ymax].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rect {
    pub min: Vector2<f64>,
    pub max: Vector2<f64>,
}

/// The obstacle of example (A).
pub const OBSTACLE: Rect = Rect { min: Vector2::new(0.5, -1.0), max: Vector2::new(1.0, 0.0) };

impl Rect {
    /// Length of segment a–b inside the rectangle (Liang–Barsky clipping); 0 if it misses.
    pub fn clipped_length(&self, a: &Vector2<f64>, b: &Vector2<f64>) -> f64 {
        let d = b - a;
        let (mut t0, mut t1) = (0.0f64, 1.0f64);
        for k in 0..2 {
            if d[k].abs() < 1e-15 {
                if a[k] < self.min[k] || a[k] > self.max[k] {
                    return 0.0;
                }
            } else {
                let (ta, tb) = ((self.min[k] - a[k]) / d[k], (self.max[k] - a[k]) / d[k]);
                t0 = t0.max(ta.min(tb));
                t1 = t1.min(ta.max(tb));
            }
        }
        if t1 > t0 {
            (t1 - t0) * d.norm()
        } else {
            0.0
        }
    }

    /// Distance from a point to the rectangle (0 inside).
    pub fn distance_to_point(&self, p: &Vector2<f64>) -> f64 {
        let dx = (self.min.x - p.x).max(0.0).max(p.x - self.max.x);
        let dy = (self.min.y - p.y).max(0.0).max(p.y - self.max.y);
        (dx * dx + dy * dy).sqrt()
    }

    /// Distance between segment a–b and the rectangle (0 if they touch).
    pub fn distance_to_segment(&self, a: &Vector2<f64>, b: &Vector2<f64>) -> f64 {
        if self.clipped_length(a, b) > 0.0 {
            return 0.0;
        }
        let corners = [self.min, Vector2::new(self.max.x, self.min.y), self.max, Vector2::new(self.min.x, self.max.y)];
        let mut best = self.distance_to_point(a).min(self.distance_to_point(b));
        for c in corners {
            let d = b - a;
            let t = ((c - a).dot(&d) / d.norm_squared().max(1e-300)).clamp(0.0, 1.0);
            best = best.min((a + d * t - c).norm());
        }
        best
    }
}

/// Joint positions (base, elbow 1, elbow 2, tip) in the plane for the current `data.frames`.
pub fn planar_points(data: &KinematicsData) -> [Vector2<f64>; 4] {
    let p = |v: &Vector3<f64>| Vector2::new(v.x, v.y);
    [p(&data.frames[0].pos), p(&data.frames[1].pos), p(&data.frames[2].pos), p(&data.tip.pos)]
}

/// For configuration `q`: the largest length of any link inside [`OBSTACLE`] (0 when none
/// crosses it) and the smallest link–obstacle distance.
pub fn obstacle_geometry(model: &RobotModel, kin: &mut KinematicsData, q: &[f64]) -> (f64, f64) {
    forward_kinematics(model, kin, q);
    let pts = planar_points(kin);
    pts.windows(2).fold((0.0f64, f64::INFINITY), |(pen, clear), seg| {
        (pen.max(OBSTACLE.clipped_length(&seg[0], &seg[1])), clear.min(OBSTACLE.distance_to_segment(&seg[0], &seg[1])))
    })
}

/// A link is inside the obstacle when more than this length of it is.
pub const PENETRATION_TOLERANCE: f64 = 1e-9;

#[derive(Debug, Clone, PartialEq)]
pub struct Run {
    /// Time, joint positions and tip position (x, y) at every step, the start included.
    pub t: Vec<f64>,
    pub q: Vec<[f64; 3]>,
    pub tip: Vec<[f64; 2]>,
    pub w: Vec<f64>,
    pub statuses: Vec<ResolverStatus>,
    pub max_joint_speed: f64,
    /// Largest |x − x0| of the tip along the run (m).
    pub max_line_deviation: f64,
    /// Tip position error against the reference at the end (m).
    pub final_error: f64,
}

#[derive(Debug, Clone, PartialEq)]
pub struct ObstacleOutcome {
    pub run: Run,
    /// Largest length of any link inside the obstacle at any step (0: never crossed).
    pub max_link_penetration: f64,
    /// Smallest link–obstacle distance over the run (0 when touching or crossing).
    pub min_clearance: f64,
    /// Steps at which some link was inside the obstacle.
    pub colliding_steps: usize,
}

#[derive(Debug, Clone, PartialEq)]
pub struct SingularityOutcome {
    pub run: Run,
    pub min_abs_sin_q2: f64,
    pub min_w: f64,
    /// Whether q2 passed through ±180° (the fold) during the run.
    pub crossed_fold: bool,
}

pub fn deg(v: [f64; 3]) -> [f64; 3] {
    v.map(f64::to_radians)
}

pub const OBSTACLE_START_DEG: [f64; 3] = [20.0, 30.0, 20.0];
pub const OBSTACLE_NULL_TARGET_DEG: [f64; 3] = [45.0, -70.0, 0.0];
pub const SINGULARITY_START_DEG: [f64; 3] = [180.0, -170.0, -10.0];

/// The seed's vertical-line reference y(t) = y0 + (yf − y0)(3t² − 2t³) on [0, T].
pub fn seed_line(y0: f64, yf: f64, duration: f64) -> Quintic {
    Quintic::cubic(duration, y0, 0.0, yf).expect("valid line")
}

fn run_line(
    model: &RobotModel,
    resolver: &mut RedundancyResolver,
    q0: [f64; 3],
    yf: f64,
    duration: f64,
    rate_hz: f64,
) -> Run {
    let mut kin = KinematicsData::new(model);
    forward_kinematics(model, &mut kin, &q0);
    let (x0, y0) = (kin.tip.pos.x, kin.tip.pos.y);
    let line = seed_line(y0, yf, duration);
    let dt = 1.0 / rate_hz;
    let steps = (duration * rate_hz).round() as usize;
    let mut q = q0;
    let mut run = Run {
        t: vec![0.0],
        q: vec![q0],
        tip: vec![[x0, y0]],
        w: Vec::new(),
        statuses: Vec::new(),
        max_joint_speed: 0.0,
        max_line_deviation: 0.0,
        final_error: 0.0,
    };
    for k in 0..steps {
        let t = k as f64 * dt;
        let s = line.sample(t);
        let reference = CartesianReference {
            pose: Frame { rot: Matrix3::identity(), pos: Vector3::new(x0, s.p, 0.0) },
            twist: Twist::new(0.0, s.v, 0.0, 0.0, 0.0, 0.0),
        };
        let rep = resolver.step(model, &q, &reference, dt);
        run.w.push(rep.manipulability);
        run.statuses.push(rep.status);
        run.max_joint_speed = run.max_joint_speed.max(resolver.dq.amax());
        q.copy_from_slice(resolver.q_next.as_slice());
        forward_kinematics(model, &mut kin, &q);
        run.t.push(t + dt);
        run.q.push(q);
        run.tip.push([kin.tip.pos.x, kin.tip.pos.y]);
        run.max_line_deviation = run.max_line_deviation.max((kin.tip.pos.x - x0).abs());
    }
    let end = line.sample(duration);
    let tip = run.tip.last().unwrap();
    run.final_error = ((tip[0] - x0).powi(2) + (tip[1] - end.p).powi(2)).sqrt();
    run
}

/// Example (A) with null-space gain `h` (H = h·I), closed-loop gain `pose_gain`, at `rate_hz`.
pub fn obstacle_example(model: &RobotModel, h: f64, pose_gain: f64, rate_hz: f64) -> ObstacleOutcome {
    let mut cfg = ResolverConfig::new(TaskSpace::of_kind(TaskKind::PlanarPosition));
    cfg.pose_gain = pose_gain;
    cfg.secondary.push(SecondaryTask::JointPosition { gain: vec![h; 3] });
    let mut resolver = RedundancyResolver::new(model, cfg).expect("valid config");
    resolver.set_secondary_target(0, &deg(OBSTACLE_NULL_TARGET_DEG), &[0.0; 3]).expect("3 values");
    let run = run_line(model, &mut resolver, deg(OBSTACLE_START_DEG), 0.0, 1.0, rate_hz);
    let mut kin = KinematicsData::new(model);
    let (mut pen, mut clear, mut colliding) = (0.0f64, f64::INFINITY, 0);
    for q in &run.q {
        let (step_pen, step_clear) = obstacle_geometry(model, &mut kin, q);
        if step_pen > PENETRATION_TOLERANCE {
            colliding += 1;
        }
        pen = pen.max(step_pen);
        clear = clear.min(step_clear);
    }
    ObstacleOutcome { run, max_link_penetration: pen, min_clearance: clear, colliding_steps: colliding }
}

/// Example (B) with criterion gain `kp` on ∂w/∂q, closed-loop gain `pose_gain`, at `rate_hz`.
pub fn singularity_example(model: &RobotModel, kp: f64, pose_gain: f64, rate_hz: f64) -> SingularityOutcome {
    let mut cfg = ResolverConfig::new(TaskSpace::of_kind(TaskKind::PlanarPosition));
    cfg.pose_gain = pose_gain;
    cfg.criterion = CriterionGains { manipulability: kp, joint_limits: 0.0 };
    let mut resolver = RedundancyResolver::new(model, cfg).expect("valid config");
    let q0 = deg(SINGULARITY_START_DEG);
    let mut kin = KinematicsData::new(model);
    forward_kinematics(model, &mut kin, &q0);
    let yf = -0.1;
    let run = run_line(model, &mut resolver, q0, yf, 1.0, rate_hz);
    let min_abs_sin_q2 = run.q.iter().map(|q| q[1].sin().abs()).fold(f64::INFINITY, f64::min);
    let min_w = run.w.iter().copied().fold(f64::INFINITY, f64::min);
    // The fold is q2 = ±π: crossing it flips the sign of sin q2.
    let crossed_fold = run.q.windows(2).any(|p| p[0][1].sin() * p[1][1].sin() < 0.0 && p[0][1].cos() < 0.0);
    SingularityOutcome { run, min_abs_sin_q2, min_w, crossed_fold }
}
