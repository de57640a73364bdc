//! The contact world of the simulated plant: rigid surfaces the tool point can press into, each
//! a spring and damper along its normal with Coulomb friction along it (the passive environment
//! of seed 000 §5.4's tasks: a table to polish, a wall to push). The plant applies the wrench
//! to the arm's dynamics as Jᵀ·F and reports it as its wrist force/torque sensor would.

use nalgebra::Vector3;

use crate::error::ConfigError;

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
        if !(stiffness.is_finite() && stiffness > 0.0) {
            return Err(ConfigError::range("contact stiffness", "> 0 (N/m)", stiffness));
        }
        if !(damping.is_finite() && damping >= 0.0) {
            return Err(ConfigError::range("contact damping", ">= 0 (N·s/m)", damping));
        }
        if !(friction.is_finite() && friction >= 0.0) {
            return Err(ConfigError::range("contact friction coefficient", ">= 0", friction));
        }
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
        let depth = self.penetration(p);
        if depth <= 0.0 {
            return Vector3::zeros();
        }
        let vn = v.dot(&self.normal);
        let fn_ = (self.stiffness * depth - self.damping * vn).max(0.0);
        let vt = v - self.normal * vn;
        let slip = (vt.norm_squared() + STICTION_SPEED * STICTION_SPEED).sqrt();
        self.normal * fn_ - vt * (self.friction * fn_ / slip)
    }
}

/// The surfaces of the simulated world.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ContactWorld {
    pub planes: Vec<ContactPlane>,
}

impl ContactWorld {
    pub fn is_empty(&self) -> bool {
        self.planes.is_empty()
    }

    /// The wrench `[f; m]` the surfaces exert on the tool point at `p` moving at `v` (the moment
    /// about the tool point is zero: each contact acts at it). Allocation-free.
    pub fn wrench(&self, p: &Vector3<f64>, v: &Vector3<f64>) -> [f64; 6] {
        let f: Vector3<f64> = self.planes.iter().map(|s| s.force(p, v)).sum();
        [f.x, f.y, f.z, 0.0, 0.0, 0.0]
    }
}

/// The wrist force/torque sensor's imperfections: white noise of standard deviation `noise` on
/// each of its six readings (N, N·m) and a constant `bias`, as a strain-gauge sensor shows them
/// before it is tared.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SensorModel {
    pub noise: f64,
    pub bias: [f64; 6],
}

impl SensorModel {
    pub fn new(noise: f64, bias: [f64; 6]) -> Result<SensorModel, ConfigError> {
        if !(noise.is_finite() && noise >= 0.0) {
            return Err(ConfigError::range("sensor noise", "finite and >= 0 (N, N·m)", noise));
        }
        if bias.iter().any(|b| !b.is_finite()) {
            return Err(ConfigError::range("sensor bias", "finite", bias));
        }
        Ok(SensorModel { noise, bias })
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

    /// `sensed` as the sensor reads it.
    pub fn read(&mut self, model: &SensorModel, sensed: &[f64; 6]) -> [f64; 6] {
        let mut out = [0.0; 6];
        for i in 0..6 {
            let n = if model.noise > 0.0 { model.noise * self.gaussian() } else { 0.0 };
            out[i] = sensed[i] + model.bias[i] + n;
        }
        out
    }
}
