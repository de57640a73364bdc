//! The contact world of the simulated plant: rigid surfaces the tool point can press into, each
//! a spring and damper along its normal with Coulomb friction along it (the passive environment
//! of seed 000 §5.4's tasks: a table to polish, a wall to push, a plate with a hole). The plant
//! applies the wrench to the arm's dynamics as Jᵀ·F and reports it as its wrist force/torque
//! sensor would ([`ContactSim`], shared by both simulated plants).

use nalgebra::{Matrix3, Vector3};

use crate::dynamics::GRAVITY;
use crate::error::ConfigError;
use crate::kinematics::{fk_and_jacobian, KinematicsData};
use crate::payload::Payload;
use crate::spatial::{linear, rotate, stack, Wrench};
use crate::RobotModel;

/// The seed's passive environment at one contact: k·d − c·ḋ along the outward normal `n` at
/// depth `d` (never pulling), −μ·f_n along the slip.
fn spring_force(
    depth: f64,
    n: &Vector3<f64>,
    stiffness: f64,
    damping: f64,
    friction: f64,
    v: &Vector3<f64>,
) -> Vector3<f64> {
    if depth <= 0.0 {
        return Vector3::zeros();
    }
    let vn = v.dot(n);
    let fn_ = (stiffness * depth - damping * vn).max(0.0);
    let vt = v - n * vn;
    let slip = (vt.norm_squared() + STICTION_SPEED * STICTION_SPEED).sqrt();
    n * fn_ - vt * (friction * fn_ / slip)
}

fn check_surface(stiffness: f64, damping: f64, friction: f64) -> Result<(), ConfigError> {
    if !(stiffness.is_finite() && stiffness > 0.0) {
        return Err(ConfigError::range("contact stiffness", "> 0 (N/m)", stiffness));
    }
    if !(damping.is_finite() && damping >= 0.0) {
        return Err(ConfigError::range("contact damping", ">= 0 (N·s/m)", damping));
    }
    if !(friction.is_finite() && friction >= 0.0) {
        return Err(ConfigError::range("contact friction coefficient", ">= 0", friction));
    }
    Ok(())
}

/// A half-space bounded by a plane: the solid is on the side opposite the normal.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactPlane {
    /// A point of the surface (m, base frame).
    pub point: Vector3<f64>,
    /// Unit outward normal (pointing out of the solid).
    pub normal: Vector3<f64>,
    /// Normal stiffness (N/m) and damping (N·s/m) of the contact.
    pub stiffness: f64,
    pub damping: f64,
    /// Coulomb friction coefficient μ along the surface.
    pub friction: f64,
}

/// Slip speed (m/s) below which Coulomb friction is regularised to a steep viscous law, so that
/// a tool at rest on the surface is not chattered by a discontinuous force.
pub const STICTION_SPEED: f64 = 1e-3;

impl ContactPlane {
    /// Checks the data; the normal is normalised.
    pub fn new(
        point: Vector3<f64>,
        normal: Vector3<f64>,
        stiffness: f64,
        damping: f64,
        friction: f64,
    ) -> Result<ContactPlane, ConfigError> {
        if point.iter().chain(normal.iter()).any(|v| !v.is_finite()) {
            return Err(ConfigError::range("contact surface point and normal", "finite", [point, normal]));
        }
        let len = normal.norm();
        if len < 1e-9 {
            return Err(ConfigError::range("contact surface normal", "a non-zero vector", normal.as_slice()));
        }
        check_surface(stiffness, damping, friction)?;
        Ok(ContactPlane { point, normal: normal / len, stiffness, damping, friction })
    }

    /// How far `p` is inside the solid (m; ≤ 0 outside).
    pub fn penetration(&self, p: &Vector3<f64>) -> f64 {
        (self.point - p).dot(&self.normal)
    }

    /// The force (N, base frame) on a tool point at `p` moving at `v`: k·d − c·ḋ along the
    /// normal while in contact (never pulling: the surface pushes only), and −μ·f_n along the
    /// slip.
    pub fn force(&self, p: &Vector3<f64>, v: &Vector3<f64>) -> Vector3<f64> {
        spring_force(self.penetration(p), &self.normal, self.stiffness, self.damping, self.friction, v)
    }
}

/// A solid box: centre, orientation, half-extents along its own axes. A tool point inside it is
/// pushed out through the nearest face (the face's outward normal, the depth below it), so a box
/// turned about an axis gives a sloped face (a chamfer) and a few boxes make a plate with a hole.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactBox {
    pub center: Vector3<f64>,
    /// The box's axes in the base frame (columns).
    pub rotation: Matrix3<f64>,
    pub half_extents: Vector3<f64>,
    pub stiffness: f64,
    pub damping: f64,
    pub friction: f64,
}

impl ContactBox {
    /// Checks the data; `size` are the full edge lengths (m), `rotation` a rotation matrix.
    pub fn new(
        center: Vector3<f64>,
        rotation: Matrix3<f64>,
        size: Vector3<f64>,
        stiffness: f64,
        damping: f64,
        friction: f64,
    ) -> Result<ContactBox, ConfigError> {
        if center.iter().chain(size.iter()).chain(rotation.iter()).any(|v| !v.is_finite()) {
            return Err(ConfigError::range("contact box centre, orientation and size", "finite", center.as_slice()));
        }
        if size.iter().any(|s| *s <= 0.0) {
            return Err(ConfigError::range("contact box size", "> 0 along every edge (m)", size.as_slice()));
        }
        let err = (rotation.transpose() * rotation - Matrix3::identity()).amax();
        if !(err < 1e-9 && (rotation.determinant() - 1.0).abs() < 1e-9) {
            return Err(ConfigError::range("contact box orientation", "a rotation matrix", rotation.as_slice()));
        }
        check_surface(stiffness, damping, friction)?;
        Ok(ContactBox { center, rotation, half_extents: size / 2.0, stiffness, damping, friction })
    }

    /// The depth under the nearest face (≤ 0 outside) and that face's outward normal.
    pub fn penetration(&self, p: &Vector3<f64>) -> (f64, Vector3<f64>) {
        let local = self.rotation.transpose() * (p - self.center);
        let mut best = (f64::INFINITY, Vector3::zeros());
        for i in 0..3 {
            let depth = self.half_extents[i] - local[i].abs();
            if depth < best.0 {
                let sign = if local[i] >= 0.0 { 1.0 } else { -1.0 };
                best = (depth, self.rotation.column(i) * sign);
            }
        }
        best
    }

    /// The force on a tool point at `p` moving at `v`, as [`ContactPlane::force`] through the
    /// nearest face.
    pub fn force(&self, p: &Vector3<f64>, v: &Vector3<f64>) -> Vector3<f64> {
        let (depth, n) = self.penetration(p);
        spring_force(depth, &n, self.stiffness, self.damping, self.friction, v)
    }
}

/// The surfaces of the simulated world.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ContactWorld {
    pub planes: Vec<ContactPlane>,
    pub boxes: Vec<ContactBox>,
}

impl ContactWorld {
    pub fn is_empty(&self) -> bool {
        self.planes.is_empty() && self.boxes.is_empty()
    }

    /// Σ (k + c/dt)·n·nᵀ over the surfaces `p` is in: how their normal force changes with the
    /// position of a point moved over `dt` (for an implicit step of a compliance in series).
    pub fn normal_stiffness(&self, p: &Vector3<f64>, dt: f64) -> Matrix3<f64> {
        let mut m = Matrix3::zeros();
        for s in &self.planes {
            if s.penetration(p) > 0.0 {
                m += s.normal * s.normal.transpose() * (s.stiffness + s.damping / dt);
            }
        }
        for b in &self.boxes {
            let (depth, n) = b.penetration(p);
            if depth > 0.0 {
                m += n * n.transpose() * (b.stiffness + b.damping / dt);
            }
        }
        m
    }

    /// The wrench `[f; m]` the surfaces exert on the tool point at `p` moving at `v` (the moment
    /// about the tool point is zero: each contact acts at it). Allocation-free.
    pub fn wrench(&self, p: &Vector3<f64>, v: &Vector3<f64>) -> Wrench {
        let f: Vector3<f64> = self.planes.iter().map(|s| s.force(p, v)).sum::<Vector3<f64>>()
            + self.boxes.iter().map(|b| b.force(p, v)).sum::<Vector3<f64>>();
        stack(&f, &Vector3::zeros())
    }
}

/// Newton iterations of the compliant wrist's implicit step: the contact forces are piecewise
/// linear, so it ends in one or two unless a contact is made or lost within the step.
const NEWTON_ITERATIONS: usize = 6;

/// A remote-centre-compliance wrist (seed 000 §5.4's passive compliance): a massless
/// spring-damper between the flange and the tool with its centre at the tool point, so a force
/// there moves the tool point δ without turning the tool: K·δ + D·δ̇ = F, K and D diagonal in
/// the tool frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RemoteCentreCompliance {
    pub stiffness: Vector3<f64>,
    pub damping: Vector3<f64>,
}

impl RemoteCentreCompliance {
    pub fn new(stiffness: Vector3<f64>, damping: Vector3<f64>) -> Result<Self, ConfigError> {
        if !stiffness.iter().all(|k| k.is_finite() && *k > 0.0) {
            return Err(ConfigError::range("compliance stiffness", "three values > 0 (N/m)", stiffness.as_slice()));
        }
        if !damping.iter().all(|d| d.is_finite() && *d >= 0.0) {
            return Err(ConfigError::range("compliance damping", "three values >= 0 (N·s/m)", damping.as_slice()));
        }
        Ok(RemoteCentreCompliance { stiffness, damping })
    }
}

/// What a simulated plant needs for contact: the world, the external push, the wrench both exert
/// on the tool (base frame, at the tool point) and the wrist sensor's reading of it.
#[derive(Debug, Clone)]
pub struct ContactSim {
    pub world: ContactWorld,
    pub sensor: SensorModel,
    /// The push from outside (`external_wrench`), held until changed.
    pub external: Wrench,
    /// The world's and the push's wrench at the last state, and the sensor's reading of it.
    pub sensed: Wrench,
    pub reading: Wrench,
    /// A compliant wrist between the flange and the tool, and its deflection δ (base frame,
    /// m) and rate: the surfaces meet the tool point at the arm's tip plus δ.
    pub compliance: Option<RemoteCentreCompliance>,
    pub deflection: Vector3<f64>,
    deflection_rate: Vector3<f64>,
    /// Seconds of readings, for the bias's drift.
    elapsed: f64,
    kin: KinematicsData,
    noise: NoiseSource,
}

impl ContactSim {
    pub fn new(model: &RobotModel, world: ContactWorld, sensor: SensorModel) -> ContactSim {
        ContactSim {
            world,
            sensor,
            external: Wrench::zeros(),
            sensed: Wrench::zeros(),
            reading: Wrench::zeros(),
            compliance: None,
            deflection: Vector3::zeros(),
            deflection_rate: Vector3::zeros(),
            elapsed: 0.0,
            kin: KinematicsData::new(model),
            noise: NoiseSource::new(0x5EED),
        }
    }

    /// The wrench on the tool at (q, q̇) into `sensed`, and its joint torque Jᵀ·F into `tau`,
    /// the compliant wrist (if any) stepped over `dt`. Returns false (and zeros) when nothing
    /// touches or pushes, without computing J.
    pub fn joint_torque(&mut self, model: &RobotModel, q: &[f64], qd: &[f64], dt: f64, tau: &mut [f64]) -> bool {
        if self.world.is_empty() && self.external.iter().all(|v| *v == 0.0) {
            self.sensed = Wrench::zeros();
            tau.iter_mut().for_each(|t| *t = 0.0);
            return false;
        }
        fk_and_jacobian(model, &mut self.kin, q);
        let mut v = Vector3::zeros();
        for (c, qd) in qd.iter().enumerate() {
            v += self.kin.jacobian.fixed_view::<3, 1>(0, c) * *qd;
        }
        self.sensed = match self.compliance {
            Some(c) => self.compliant_wrench(&c, &v, dt) + self.external,
            None => self.world.wrench(&self.kin.tip.pos, &v) + self.external,
        };
        let j = &self.kin.jacobian;
        for (c, t) in tau.iter_mut().enumerate() {
            *t = (0..6).map(|r| j[(r, c)] * self.sensed[r]).sum();
        }
        true
    }

    /// The surfaces' wrench through the compliant wrist, δ stepped by implicit Euler on the
    /// springs in series (stable however stiff the surface): D·(δ' − δ)/dt + K·δ' = F(p + δ'),
    /// K, D turned into the base frame and F taken at the step's own rate, solved by Newton's
    /// method with the surfaces' normal stiffness at each iterate (a contact made or lost within
    /// the step is found, not chattered over). The moment is the force's about the arm's tool
    /// point, δ × f.
    fn compliant_wrench(&mut self, c: &RemoteCentreCompliance, v: &Vector3<f64>, dt: f64) -> Wrench {
        let r = self.kin.tip.rot;
        let k = r * Matrix3::from_diagonal(&c.stiffness) * r.transpose();
        let d = r * Matrix3::from_diagonal(&c.damping) * r.transpose();
        let old = self.deflection;
        if dt <= 0.0 {
            let through = k * old + d * self.deflection_rate;
            return stack(&through, &old.cross(&through));
        }
        let mut x = old;
        for _ in 0..NEWTON_ITERATIONS {
            let p = self.kin.tip.pos + x;
            let rate = (x - old) / dt;
            let residual = d * rate + k * x - linear(&self.world.wrench(&p, &(v + rate)));
            let jacobian = d / dt + k + self.world.normal_stiffness(&p, dt);
            let step = jacobian.lu().solve(&residual).unwrap_or_else(Vector3::zeros);
            x -= step;
            if step.amax() < 1e-12 {
                break;
            }
        }
        self.deflection = x;
        self.deflection_rate = (x - old) / dt;
        // The force through the springs, K·δ + D·δ̇: what the flange (and the sensor on it) bears.
        let through = k * self.deflection + d * self.deflection_rate;
        stack(&through, &self.deflection.cross(&through))
    }

    /// The sensor's reading of `sensed` at `q`, `dt` after the last: its bias (drifting since
    /// start-up) and the payload's weight are fixed in the tool frame, so they are turned into
    /// the base frame at the arm's pose; then the noise.
    pub fn read(&mut self, model: &RobotModel, q: &[f64], dt: f64) {
        self.elapsed += dt;
        let mut w = self.sensed;
        let s = &self.sensor;
        if s.bias.iter().chain(s.drift.iter()).any(|b| *b != 0.0) || s.payload.mass != 0.0 {
            crate::kinematics::forward_kinematics(model, &mut self.kin, q);
            let r = self.kin.tip.rot;
            let in_tool = s.bias + s.drift * self.elapsed + s.payload.wrench(&r, &GRAVITY);
            w += rotate(&r, &in_tool);
        }
        self.reading = self.noise.read(self.sensor.noise, &w);
    }
}

/// The wrist force/torque sensor's imperfections: white noise of standard deviation `noise` on
/// each of its six readings (N, N·m), a `bias` that drifts by `drift` a second (a strain-gauge
/// sensor warming up), and the weight of a `payload` between it and the tool point, all before
/// the controller's tare and payload compensation remove them.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SensorModel {
    pub noise: f64,
    pub bias: Wrench,
    pub drift: Wrench,
    pub payload: Payload,
}

impl SensorModel {
    pub fn new(noise: f64, bias: Wrench) -> Result<SensorModel, ConfigError> {
        if !(noise.is_finite() && noise >= 0.0) {
            return Err(ConfigError::range("sensor noise", "finite and >= 0 (N, N·m)", noise));
        }
        if bias.iter().any(|b| !b.is_finite()) {
            return Err(ConfigError::range("sensor bias", "finite", bias.as_slice()));
        }
        Ok(SensorModel { noise, bias, ..SensorModel::default() })
    }

    /// With a bias drifting by `drift` a second (tool frame) and a `payload` on the tool.
    pub fn with_load(self, drift: Wrench, payload: Payload) -> Result<SensorModel, ConfigError> {
        if drift.iter().any(|b| !b.is_finite()) {
            return Err(ConfigError::range("sensor drift", "finite", drift.as_slice()));
        }
        if !(payload.mass.is_finite() && payload.mass >= 0.0) || payload.com.iter().any(|c| !c.is_finite()) {
            return Err(ConfigError::range(
                "sensor payload",
                "a finite mass >= 0 (kg) at a finite centre of mass",
                payload.mass,
            ));
        }
        Ok(SensorModel { drift, payload, ..self })
    }
}

/// Reproducible Gaussian samples for the sensor noise (xorshift64* and Box–Muller), without a
/// dependency and without allocation.
#[derive(Debug, Clone)]
pub struct NoiseSource {
    state: u64,
    spare: Option<f64>,
}

impl NoiseSource {
    pub fn new(seed: u64) -> NoiseSource {
        NoiseSource { state: seed.max(1), spare: None }
    }

    fn uniform(&mut self) -> f64 {
        self.state ^= self.state >> 12;
        self.state ^= self.state << 25;
        self.state ^= self.state >> 27;
        // In (0, 1]: the logarithm below needs it above 0.
        ((self.state.wrapping_mul(0x2545F4914F6CDD1D) >> 11) as f64 + 1.0) / (1u64 << 53) as f64
    }

    /// A standard normal sample.
    pub fn gaussian(&mut self) -> f64 {
        if let Some(z) = self.spare.take() {
            return z;
        }
        let (u, v) = (self.uniform(), self.uniform());
        let r = (-2.0 * u.ln()).sqrt();
        let a = std::f64::consts::TAU * v;
        self.spare = Some(r * a.sin());
        r * a.cos()
    }

    /// `sensed` with white noise of standard deviation `sigma` on each reading.
    pub fn read(&mut self, sigma: f64, sensed: &Wrench) -> Wrench {
        let mut out = *sensed;
        if sigma > 0.0 {
            for v in out.iter_mut() {
                *v += sigma * self.gaussian();
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robots::embedded;
    use crate::spatial::angular;

    /// The VP6242 at rest with its tool pointing down: the model, q and the tool point.
    fn vp6242_at_rest() -> (RobotModel, [f64; 6], Vector3<f64>) {
        let model = embedded("vp6242").unwrap();
        let q = [0.0, 0.3, 1.6, 0.0, std::f64::consts::PI - 1.9, 0.0];
        let mut kin = KinematicsData::new(&model);
        crate::kinematics::forward_kinematics(&model, &mut kin, &q);
        (model, q, kin.tip.pos)
    }

    /// The VP6242 at rest with its tool point `depth` below a plane of stiffness `k` facing
    /// `normal`, through a wrist of stiffness `wrist` (tool frame): the sensed force after 2 s.
    fn pressed(
        depth: f64,
        k: f64,
        normal: Vector3<f64>,
        wrist: Option<RemoteCentreCompliance>,
    ) -> (Wrench, Vector3<f64>) {
        let (model, q, tip) = vp6242_at_rest();
        let n = normal.normalize();
        let plane = ContactPlane::new(tip + n * depth, n, k, 0.0, 0.0).unwrap();
        let mut sim =
            ContactSim::new(&model, ContactWorld { planes: vec![plane], ..Default::default() }, SensorModel::default());
        sim.compliance = wrist;
        let mut tau = [0.0; 6];
        for _ in 0..20_000 {
            sim.joint_torque(&model, &q, &[0.0; 6], 1e-4, &mut tau);
        }
        (sim.sensed, sim.deflection)
    }

    #[test]
    fn a_compliant_wrist_is_a_spring_in_series_with_the_surface_and_moves_the_tool_point_only() {
        let (depth, k) = (0.002, 2e5);
        let (rigid, _) = pressed(depth, k, Vector3::z(), None);
        assert!((rigid[2] - k * depth).abs() < 1e-9, "{rigid:?}");
        // The tool points down (its z along the base's −z), so the base's z is the wrist's
        // stiff axis, the base's x one of its soft ones.
        let wrist = RemoteCentreCompliance::new(Vector3::new(500.0, 800.0, 1e5), Vector3::new(5.0, 5.0, 50.0)).unwrap();
        for (normal, kw) in [(Vector3::z(), 1e5), (Vector3::x(), 500.0)] {
            let (f, delta) = pressed(depth, k, normal, Some(wrist));
            let series = depth * k * kw / (k + kw);
            let along = linear(&f).dot(&normal);
            assert!((along - series).abs() < 1e-6 * series, "{normal:?}: {along} N against {series} N in series");
            // Pushed out along the normal by F/K of the wrist.
            assert!((delta.dot(&normal) - series / kw).abs() < 1e-9, "deflection {delta:?}");
            // The moment about the arm's tool point is the force's at the deflected point.
            assert!((angular(&f) - delta.cross(&linear(&f))).amax() < 1e-12);
        }
        assert!(RemoteCentreCompliance::new(Vector3::new(0.0, 1.0, 1.0), Vector3::zeros()).is_err());
        assert!(RemoteCentreCompliance::new(Vector3::repeat(1.0), Vector3::new(-1.0, 0.0, 0.0)).is_err());
    }

    #[test]
    fn a_compliant_wrist_slides_across_a_rising_slope_without_chatter() {
        // A 45° slope rising under the tool at 1 mm/s (a chamfer met from above): the tip slides
        // across it against the soft lateral spring, the force growing smoothly.
        let (model, q, tip) = vp6242_at_rest();
        let soft = RemoteCentreCompliance::new(Vector3::new(400.0, 400.0, 1e5), Vector3::new(4.0, 4.0, 100.0)).unwrap();
        let mut sim = ContactSim::new(&model, ContactWorld::default(), SensorModel::default());
        sim.compliance = Some(soft);
        let (mut tau, mut last, mut worst_jump) = ([0.0; 6], Vector3::zeros(), 0.0f64);
        let n = Vector3::new(-1.0, 0.0, 1.0).normalize();
        for k in 0..30_000 {
            let rise = -0.001 + k as f64 * 1e-7;
            let slope = ContactPlane::new(tip + Vector3::z() * rise, n, 2e5, 100.0, 0.1).unwrap();
            sim.world = ContactWorld { planes: vec![slope], ..Default::default() };
            sim.joint_torque(&model, &q, &[0.0; 6], 1e-4, &mut tau);
            let f = linear(&sim.sensed);
            worst_jump = worst_jump.max((f - last).norm());
            last = f;
        }
        // 2 mm of rise past the touch: the tip about 2 mm across (measured 1.981: the axial
        // spring and the surface's penetration take the rest), 0.8 N laterally.
        let lateral = -last.x;
        println!(
            "slope: {:.4} N across, deflection {:.4} mm, largest step {:.2e} N",
            lateral,
            -sim.deflection.x * 1e3,
            worst_jump
        );
        assert!(
            (sim.deflection.x + 0.002).abs() < 5e-5 && (lateral - 0.8).abs() < 0.01,
            "{last:?} {:?}",
            sim.deflection
        );
        // Measured 8.7e-4 N; with the surfaces' rate taken from the last step it chattered by 15 N.
        assert!(worst_jump < 3e-3, "the force jumped {worst_jump} N in one step");
    }
}
