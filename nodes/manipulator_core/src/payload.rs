//! The tool's payload as a wrist force/torque sensor feels it: the weight of a mass at a centre
//! of mass fixed in the tool frame, which turns with the wrist, and its identification from a
//! few static poses by least squares (with the sensor's bias, which the same readings contain).
//!
//! Wrenches are `[f; m]` in the tool (tip link) frame about the tool point, the world's wrench
//! on the tool as the suite's sensor convention has it: a contact pushing the tool up reads +z.

use nalgebra::{Matrix3, Matrix4, Matrix6, SymmetricEigen, Vector3, Vector4, Vector6};

use crate::spatial::{angular, stack};
use crate::Wrench;

/// A rigid payload on the tool: its mass (kg) and centre of mass (m, tool frame, from the tool
/// point).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Payload {
    pub mass: f64,
    pub com: Vector3<f64>,
}

impl Payload {
    /// The payload's weight as the sensor reads it with the tool at orientation `tool_rot` (base
    /// ← tool) under `gravity` (base frame, m/s²): f = m·Rᵀg, m = c × f.
    pub fn wrench(&self, tool_rot: &Matrix3<f64>, gravity: &Vector3<f64>) -> Wrench {
        let f = tool_rot.transpose() * gravity * self.mass;
        stack(&f, &self.com.cross(&f))
    }
}

/// What [`identify`] found: the payload, the sensor's bias in the tool frame, and the largest
/// residual of a reading against the fitted model (N or N·m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PayloadEstimate {
    pub payload: Payload,
    pub bias: Wrench,
    pub residual: f64,
}

/// Why the readings do not identify the payload.
#[derive(Debug, Clone, PartialEq)]
pub enum IdentifyError {
    /// Fewer poses than the unknowns need.
    TooFewPoses { got: usize },
    /// The poses' gravity directions in the tool frame are too alike: `part` (the mass or the
    /// centre of mass) is not separable from the bias; the readings' noise would reach it
    /// multiplied by `amplification`.
    TooAlike { part: &'static str, amplification: f64 },
    /// A reading or orientation is not finite.
    NotFinite,
}

impl std::fmt::Display for IdentifyError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            IdentifyError::TooFewPoses { got } => write!(f, "{got} static poses: at least 3 are needed"),
            IdentifyError::TooAlike { part, amplification } => write!(
                f,
                "the poses turn gravity too little in the tool frame to separate the {part} from the \
                 bias (the readings' noise would be amplified {amplification:.0}×, at most \
                 {MAX_AMPLIFICATION}×): add a pose with the tool tilted differently"
            ),
            IdentifyError::NotFinite => write!(f, "a reading or an orientation is not finite"),
        }
    }
}

impl std::error::Error for IdentifyError {}

/// The most a part's estimate may amplify the noise of the mean readings (1/√λ_min of its normal
/// matrix, with the unknowns the weight in N and the moment arm times the weight in N·m). Three
/// poses 45° apart about one axis give 5× on the centre of mass, 20° apart 28×.
pub const MAX_AMPLIFICATION: f64 = 10.0;

/// The payload and the bias from static readings `(tool orientation, mean reading)` under
/// `gravity`: f_i = m·R_iᵀg + b_f and τ_i = m·c × R_iᵀg + b_τ, two linear least-squares problems
/// (weight and force bias, then m·c and moment bias). The centre of mass needs three distinct
/// gravity directions in the tool frame (turning about one axis gives them). Allocation-free.
pub fn identify(samples: &[(Matrix3<f64>, Wrench)], gravity: &Vector3<f64>) -> Result<PayloadEstimate, IdentifyError> {
    if samples.len() < 3 {
        return Err(IdentifyError::TooFewPoses { got: samples.len() });
    }
    if samples.iter().any(|(r, w)| r.iter().chain(w.iter()).any(|v| !v.is_finite())) || !gravity.norm().is_normal() {
        return Err(IdentifyError::NotFinite);
    }
    let g = gravity.norm();
    // Unit gravity directions keep the unknowns (weight W = m·g in N, p = W·c in N·m) on the
    // scale of the bias, so the amplification means the same for every robot.
    let dir = |r: &Matrix3<f64>| r.transpose() * gravity / g;
    let (mut a, mut b) = (Matrix4::zeros(), Vector4::zeros());
    for (r, w) in samples {
        let d = dir(r);
        for i in 0..3 {
            let mut v = Vector4::zeros();
            v[0] = d[i];
            v[1 + i] = 1.0;
            a += v * v.transpose();
            b += v * w[i];
        }
    }
    let x = solve4(a, b, "mass")?;
    let (weight, bias_f) = (x[0], Vector3::new(x[1], x[2], x[3]));
    let (mut a6, mut b6) = (Matrix6::zeros(), Vector6::zeros());
    for (r, w) in samples {
        // τ = p × d + b_τ = −[d]× p + b_τ.
        let skew = -dir(r).cross_matrix();
        let mut rows = nalgebra::Matrix3x6::zeros();
        rows.fixed_view_mut::<3, 3>(0, 0).copy_from(&skew);
        rows.fixed_view_mut::<3, 3>(0, 3).copy_from(&Matrix3::identity());
        a6 += rows.transpose() * rows;
        b6 += rows.transpose() * angular(w);
    }
    let y = solve6(a6, b6, "centre of mass")?;
    let (p, bias_m) = (Vector3::new(y[0], y[1], y[2]), Vector3::new(y[3], y[4], y[5]));
    let com = if weight.abs() > f64::EPSILON { p / weight } else { Vector3::zeros() };
    let payload = Payload { mass: weight / g, com };
    let bias = stack(&bias_f, &bias_m);
    let residual = samples.iter().map(|(r, w)| (w - payload.wrench(r, gravity) - bias).amax()).fold(0.0, f64::max);
    Ok(PayloadEstimate { payload, bias, residual })
}

/// x = A⁻¹b for a symmetric positive semi-definite A of a fixed size, refused when A is
/// ill-conditioned (one function per size: nalgebra's eigen solver is not generic over it).
macro_rules! solve_fixed {
    ($name:ident, $m:ty, $v:ty) => {
        fn $name(a: $m, b: $v, part: &'static str) -> Result<$v, IdentifyError> {
            let eig = SymmetricEigen::new(a);
            let lo = eig.eigenvalues.iter().fold(f64::INFINITY, |lo, v| lo.min(*v));
            let amplification = 1.0 / lo.max(0.0).sqrt();
            if amplification.is_nan() || amplification > MAX_AMPLIFICATION {
                return Err(IdentifyError::TooAlike { part, amplification });
            }
            let scaled = (eig.eigenvectors.transpose() * b).component_div(&eig.eigenvalues);
            Ok(eig.eigenvectors * scaled)
        }
    };
}
solve_fixed!(solve4, Matrix4<f64>, Vector4<f64>);
solve_fixed!(solve6, Matrix6<f64>, Vector6<f64>);

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contact::NoiseSource;
    use crate::dynamics::GRAVITY as G;
    use crate::spatial::axis_angle_matrix;

    fn poses() -> Vec<Matrix3<f64>> {
        vec![
            Matrix3::identity(),
            axis_angle_matrix(&Vector3::x(), 1.2),
            axis_angle_matrix(&Vector3::y(), -0.9),
            axis_angle_matrix(&Vector3::new(1.0, 1.0, 0.0).normalize(), 2.5),
        ]
    }

    /// Exact readings of the truth's payload and bias with the tool turned by each of `angles`
    /// about `axis`.
    fn turned(axis: Vector3<f64>, angles: &[f64]) -> Vec<(Matrix3<f64>, Wrench)> {
        let (p, bias) = truth();
        angles.iter().map(|a| axis_angle_matrix(&axis, *a)).map(|r| (r, p.wrench(&r, &G) + bias)).collect()
    }

    fn truth() -> (Payload, Wrench) {
        (Payload { mass: 1.37, com: Vector3::new(0.012, -0.02, 0.085) }, Wrench::new(2.1, -0.7, 4.4, 0.05, -0.12, 0.02))
    }

    #[test]
    fn the_weight_turns_with_the_tool_and_acts_at_the_centre_of_mass() {
        let p = Payload { mass: 2.0, com: Vector3::new(0.0, 0.0, 0.1) };
        let up = p.wrench(&Matrix3::identity(), &G);
        assert!((up - Wrench::new(0.0, 0.0, -19.62, 0.0, 0.0, 0.0)).amax() < 1e-12);
        // Tool turned 90° about x: gravity lies along the tool's -y, the lever along its z.
        let side = p.wrench(&axis_angle_matrix(&Vector3::x(), std::f64::consts::FRAC_PI_2), &G);
        assert!((side - Wrench::new(0.0, -19.62, 0.0, 1.962, 0.0, 0.0)).amax() < 1e-12, "{side:?}");
    }

    #[test]
    fn exact_readings_give_back_the_payload_and_the_bias() {
        let (p, bias) = truth();
        let samples: Vec<_> = poses().into_iter().map(|r| (r, p.wrench(&r, &G) + bias)).collect();
        let e = identify(&samples[..3], &G).unwrap();
        assert!((e.payload.mass - p.mass).abs() < 1e-12, "{e:?}");
        assert!((e.payload.com - p.com).amax() < 1e-12, "{e:?}");
        assert!((e.bias - bias).amax() < 1e-12 && e.residual < 1e-12, "{e:?}");
    }

    #[test]
    fn noisy_readings_give_the_payload_within_the_noise() {
        let (p, bias) = truth();
        let mut noise = NoiseSource::new(7);
        // Each reading the mean of 100 samples of 0.2 N (N·m) noise: 0.02 left.
        let samples: Vec<_> = poses()
            .into_iter()
            .map(|r| (r, p.wrench(&r, &G) + bias + Wrench::from_fn(|_, _| 0.02 * noise.gaussian())))
            .collect();
        let e = identify(&samples, &G).unwrap();
        assert!((e.payload.mass - p.mass).abs() < 0.01, "{e:?}");
        assert!((e.payload.com - p.com).amax() < 0.005, "{e:?}");
        assert!(e.residual < 0.1, "{e:?}");
    }

    #[test]
    fn poses_that_only_turn_about_gravity_are_refused() {
        // A planar arm in a horizontal plane: every pose turns the tool about the vertical.
        let samples = turned(Vector3::z(), &[0.0, 1.0, 2.0, 3.0]);
        let err = identify(&samples, &G).unwrap_err();
        assert!(matches!(err, IdentifyError::TooAlike { part: "mass", .. }), "{err}");
        assert!(identify(&samples[..2], &G).is_err_and(|e| e == IdentifyError::TooFewPoses { got: 2 }));
        let mut bad = samples.clone();
        bad[1].1[2] = f64::NAN;
        assert_eq!(identify(&bad, &G), Err(IdentifyError::NotFinite));
    }

    #[test]
    fn two_gravity_directions_leave_the_centre_of_mass_along_their_difference_open() {
        // Three poses, two of them alike: the weight is found (two directions separate it
        // from the bias), the moment arm along the directions' difference is not.
        let samples = turned(Vector3::x(), &[0.0, 1.2, 1.2]);
        let err = identify(&samples, &G).unwrap_err();
        assert!(matches!(err, IdentifyError::TooAlike { part: "centre of mass", .. }), "{err}");
        // Turning about one axis only is enough: three directions on a circle.
        let e = identify(&turned(Vector3::x(), &[0.0, 0.8, 1.6]), &G).unwrap();
        assert!((e.payload.com - truth().0.com).amax() < 1e-9, "{e:?}");
    }
}
