//! Wrenches `[f; m]` at the tool point as they arrive, in the base frame or the tool's (the tip
//! link's, as a wrist force/torque sensor reports them), their rotation between the two at a
//! measured configuration, and the sensor's cleaning before the force loop (bias, payload,
//! low-pass filter: [`SensorPipeline`]).

use manipulator_core::kinematics::{forward_kinematics, KinematicsData};
use manipulator_core::payload::{self, IdentifyError, Payload, PayloadEstimate};
use manipulator_core::spatial;
use manipulator_core::RobotModel;
use manipulator_core::Wrench;
use nalgebra::{Matrix3, Vector3};

/// A wrench `[f; m]` (N, N·m) at the tool point and the frame it is expressed in.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameWrench {
    pub wrench: Wrench,
    /// In the tool (tip link) frame; otherwise the base frame.
    pub in_tool_frame: bool,
}

impl FrameWrench {
    /// Refuses a wrench with a non-finite value, naming `what`.
    pub fn check(&self, what: &str) -> Result<(), String> {
        if self.wrench.iter().all(|v| v.is_finite()) {
            Ok(())
        } else {
            Err(format!("{what} {:?} is not finite: ignored", self.wrench))
        }
    }

    /// In the base frame at joint positions `q`.
    pub fn in_base(&self, model: &RobotModel, kin: &mut KinematicsData, q: &[f64]) -> Wrench {
        if self.in_tool_frame {
            rotate(model, kin, q, &self.wrench, false)
        } else {
            self.wrench
        }
    }
}

/// Rotates a wrench between the base and the tool frame at `q`: `to_tool` applies Rᵀ (base →
/// tool), otherwise R (tool → base), R the tool's orientation.
pub fn rotate(model: &RobotModel, kin: &mut KinematicsData, q: &[f64], w: &Wrench, to_tool: bool) -> Wrench {
    forward_kinematics(model, kin, q);
    let r = if to_tool { kin.tip.rot.transpose() } else { kin.tip.rot };
    spatial::rotate(&r, w)
}

/// The most readings a tare or a static pose averages (preallocated: no allocation later).
pub const MAX_TARE_SAMPLES: usize = 1000;

/// The most static poses kept for the payload's identification (the oldest go first).
pub const MAX_PAYLOAD_POSES: usize = 12;

/// How the wrist sensor's readings are cleaned before the admittance and the force loop.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorParams {
    /// The tool's payload, whose weight is taken off every reading.
    pub payload: Payload,
    /// Cut-off of the first-order low-pass filter (Hz); 0: unfiltered.
    pub lowpass_hz: f64,
    /// Readings averaged by a tare and by a static pose (1..=[`MAX_TARE_SAMPLES`]).
    pub tare_samples: usize,
}

impl Default for SensorParams {
    fn default() -> Self {
        SensorParams { payload: Payload::default(), lowpass_hz: 0.0, tare_samples: 100 }
    }
}

/// A wrench as the force loop sees it, from the sensor's reading r in the tool frame at tool
/// orientation R: w = LP(r − b − W(R)), with b the bias (the tare) and W(R) the payload's
/// weight. The last `tare_samples` readings taken at rest are kept for a tare and for the
/// static poses that identify the payload.
#[derive(Debug, Clone)]
pub struct SensorPipeline {
    params: SensorParams,
    gravity: Vector3<f64>,
    bias: Wrench,
    /// The filter's output and the time of its last input.
    filtered: Option<(f64, Wrench)>,
    recent: Vec<Wrench>,
    next: usize,
    /// Readings in `recent` since the arm last moved (at most `tare_samples`).
    at_rest: usize,
    poses: Vec<(Matrix3<f64>, Wrench)>,
}

impl SensorPipeline {
    pub fn new(params: SensorParams, gravity: Vector3<f64>) -> SensorPipeline {
        SensorPipeline {
            params,
            gravity,
            bias: Wrench::zeros(),
            filtered: None,
            recent: vec![Wrench::zeros(); MAX_TARE_SAMPLES],
            next: 0,
            at_rest: 0,
            poses: Vec::with_capacity(MAX_PAYLOAD_POSES),
        }
    }

    pub fn params(&self) -> &SensorParams {
        &self.params
    }

    /// For a change at run time: a shorter average drops the oldest readings, a longer one waits
    /// for new ones.
    pub fn set_params(&mut self, params: SensorParams) {
        self.params = SensorParams { tare_samples: params.tare_samples.clamp(1, MAX_TARE_SAMPLES), ..params };
        self.at_rest = self.at_rest.min(self.params.tare_samples);
    }

    pub fn bias(&self) -> &Wrench {
        &self.bias
    }

    /// The reading `raw` (tool frame) at `now` with the tool at `rot`, cleaned; `moving` says
    /// the arm moves, so the reading is not one of a static pose.
    pub fn process(&mut self, now: f64, raw: &Wrench, rot: &Matrix3<f64>, moving: bool) -> Wrench {
        let n = self.params.tare_samples;
        if moving {
            self.at_rest = 0;
        } else {
            // `next` may be past a shortened average's end (set_params).
            let i = self.next % n;
            self.recent[i] = *raw;
            self.next = (i + 1) % n;
            self.at_rest = (self.at_rest + 1).min(n);
        }
        let clean = raw - self.bias - self.params.payload.wrench(rot, &self.gravity);
        let out = match self.filtered {
            Some((t, y)) if self.params.lowpass_hz > 0.0 && now > t => {
                // The exact discretisation of 1/(1 + s/ωc) for a held input, at any sample gap.
                let a = 1.0 - (-std::f64::consts::TAU * self.params.lowpass_hz * (now - t)).exp();
                y + (clean - y) * a
            }
            Some((t, y)) if self.params.lowpass_hz > 0.0 && now <= t => y,
            _ => clean,
        };
        self.filtered = Some((now, out));
        out
    }

    /// The mean of the readings kept, or why there are too few.
    fn mean_at_rest(&self) -> Result<Wrench, String> {
        let n = self.params.tare_samples;
        if self.at_rest < n {
            return Err(format!(
                "{} of the {n} readings at rest so far (sensor.tare_samples): hold the arm still and call again",
                self.at_rest
            ));
        }
        Ok(self.recent[..n].iter().sum::<Wrench>() / n as f64)
    }

    /// The bias as the mean reading at rest less the payload's weight at `rot`: the tool must
    /// touch nothing. The filter is moved by the change, so the output steps at once.
    pub fn tare(&mut self, rot: &Matrix3<f64>) -> Result<Wrench, String> {
        let bias = self.mean_at_rest()? - self.params.payload.wrench(rot, &self.gravity);
        self.set_bias(bias);
        Ok(bias)
    }

    fn set_bias(&mut self, bias: Wrench) {
        if let Some((_, y)) = self.filtered.as_mut() {
            *y -= bias - self.bias;
        }
        self.bias = bias;
    }

    /// Keeps the mean reading at rest with the tool at `rot` as a static pose; once the poses
    /// identify the payload, its estimate (with the bias, set at once) and the poses used.
    pub fn capture_pose(
        &mut self,
        rot: &Matrix3<f64>,
    ) -> Result<(usize, Result<PayloadEstimate, IdentifyError>), String> {
        let mean = self.mean_at_rest()?;
        if self.poses.len() == MAX_PAYLOAD_POSES {
            self.poses.remove(0);
        }
        self.poses.push((*rot, mean));
        let estimate = payload::identify(&self.poses, &self.gravity);
        if let Ok(e) = &estimate {
            self.params.payload = e.payload;
            self.set_bias(e.bias);
        }
        Ok((self.poses.len(), estimate))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use manipulator_core::dynamics::GRAVITY;
    use manipulator_core::spatial::axis_angle_matrix;

    fn payload() -> Payload {
        Payload { mass: 1.2, com: Vector3::new(0.01, -0.02, 0.06) }
    }

    /// What a sensor with `bias` reads of `payload` at `rot`, touching nothing.
    fn reading(p: &Payload, bias: &Wrench, rot: &Matrix3<f64>) -> Wrench {
        p.wrench(rot, &GRAVITY) + bias
    }

    #[test]
    fn a_known_payload_and_a_tare_leave_nothing_at_any_orientation() {
        let bias = Wrench::new(1.5, -0.8, 2.0, 0.05, -0.03, 0.02);
        let params = SensorParams { payload: payload(), tare_samples: 10, ..SensorParams::default() };
        let mut s = SensorPipeline::new(params, GRAVITY);
        let r0 = axis_angle_matrix(&Vector3::x(), 0.4);
        let before = s.process(0.0, &reading(&payload(), &bias, &r0), &r0, false);
        assert!((before - bias).amax() < 1e-12, "untared, the bias is left: {before:?}");
        assert!(s.tare(&r0).is_err(), "one reading of ten");
        for k in 1..10 {
            s.process(k as f64 * 0.01, &reading(&payload(), &bias, &r0), &r0, false);
        }
        assert!((s.tare(&r0).unwrap() - bias).amax() < 1e-12);
        for (axis, angle) in [(Vector3::y(), 1.3), (Vector3::z(), -2.0), (Vector3::new(1.0, 1.0, 1.0).normalize(), 2.7)]
        {
            let r = axis_angle_matrix(&axis, angle);
            let w = s.process(1.0, &reading(&payload(), &bias, &r), &r, true);
            assert!(w.amax() < 1e-12, "{w:?}");
        }
    }

    #[test]
    fn readings_while_moving_do_not_count_for_a_tare() {
        let mut s = SensorPipeline::new(SensorParams { tare_samples: 5, ..SensorParams::default() }, GRAVITY);
        let r = Matrix3::identity();
        for k in 0..4 {
            s.process(k as f64, &Wrench::repeat(1.0), &r, false);
        }
        s.process(4.0, &Wrench::repeat(9.0), &r, true);
        for k in 5..9 {
            s.process(k as f64, &Wrench::repeat(2.0), &r, false);
        }
        let err = s.tare(&r).unwrap_err();
        assert!(err.starts_with("4 of the 5 readings at rest"), "{err}");
        s.process(9.0, &Wrench::repeat(2.0), &r, false);
        assert!((s.tare(&r).unwrap() - Wrench::repeat(2.0)).amax() < 1e-12);
    }

    #[test]
    fn the_low_pass_filter_reaches_63_percent_of_a_step_after_its_time_constant() {
        let fc = 5.0;
        let mut s = SensorPipeline::new(SensorParams { lowpass_hz: fc, ..SensorParams::default() }, GRAVITY);
        let r = Matrix3::identity();
        s.process(0.0, &Wrench::zeros(), &r, true);
        let tau = 1.0 / (std::f64::consts::TAU * fc);
        let (mut t, mut out) = (0.0, Wrench::zeros());
        // Uneven sample gaps: the discretisation is exact for any.
        for (k, dt) in [0.001, 0.003, 0.0005].iter().cycle().enumerate() {
            if t + dt > tau + 1e-12 {
                out = s.process(tau, &Wrench::repeat(10.0), &r, true);
                break;
            }
            t += dt;
            out = s.process(t, &Wrench::repeat(10.0), &r, true);
            assert!(k < 1000);
        }
        let expected = 10.0 * (1.0 - (-1.0f64).exp());
        assert!((out[2] - expected).abs() < 1e-9, "{} against {expected}", out[2]);
        // A tare moves the filter's state too: the output steps at once.
        let mut rest =
            SensorPipeline::new(SensorParams { lowpass_hz: fc, tare_samples: 1, ..SensorParams::default() }, GRAVITY);
        rest.process(0.0, &Wrench::repeat(3.0), &r, false);
        rest.tare(&r).unwrap();
        let after = rest.process(0.001, &Wrench::repeat(3.0), &r, false);
        assert!(after.amax() < 1e-12, "{after:?}");
    }

    #[test]
    fn three_static_poses_identify_the_payload_and_set_it() {
        let bias = Wrench::new(0.4, 0.3, -1.1, 0.02, 0.01, -0.04);
        let mut s = SensorPipeline::new(SensorParams { tare_samples: 3, ..SensorParams::default() }, GRAVITY);
        let poses = [
            axis_angle_matrix(&Vector3::x(), 0.1),
            axis_angle_matrix(&Vector3::y(), 1.4),
            axis_angle_matrix(&Vector3::new(1.0, -1.0, 0.0).normalize(), 2.4),
        ];
        for (i, r) in poses.iter().enumerate() {
            s.process(i as f64, &Wrench::zeros(), r, true);
            for k in 0..3 {
                s.process(i as f64 + 0.1 * (k + 1) as f64, &reading(&payload(), &bias, r), r, false);
            }
            let (n, estimate) = s.capture_pose(r).unwrap();
            assert_eq!(n, i + 1);
            assert_eq!(estimate.is_ok(), i == 2, "{estimate:?}");
        }
        assert!((s.params().payload.mass - 1.2).abs() < 1e-9 && (s.params().payload.com - payload().com).amax() < 1e-9);
        assert!((s.bias() - bias).amax() < 1e-9);
        let r = axis_angle_matrix(&Vector3::z(), 0.7);
        assert!(s.process(9.0, &reading(&payload(), &bias, &r), &r, true).amax() < 1e-9);
    }
}
