//! The DC-motor plant and the seed's joint control laws: PD-on-voltage step response against
//! its design, steady-state error under a disturbance, computed torque on the Panda (exact,
//! with 20 % mass error, and independent PD for comparison), integrator stability at the
//! electrical time constant, and the oscillation of a flexible gear.

use manipulator_core::dynamics::{crba, DynamicsData, Friction};
use manipulator_core::joint_control::*;
use manipulator_core::motor::*;
use manipulator_core::robots::embedded;
use manipulator_core::trajectory::{JointTrajectory, Sample};
use manipulator_core::RobotModel;

fn motor(gear: f64) -> MotorParams {
    // A 24–48 V brushed servo motor of the 100–200 W class (Ra ≈ 1 Ω, La ≈ 0.5 mH,
    // Kt = Ke ≈ 0.07 N·m/A, rotor 6e-5 kg·m²), with a 1:100 gear.
    MotorParams {
        ra: 1.2,
        la: 0.6e-3,
        kt: 0.07,
        ke: 0.07,
        im: 6e-5,
        kam: 1e-5,
        gear,
        kal: 0.2,
        v_max: 48.0,
        i_max: f64::INFINITY,
        k_dur: 0.0,
    }
}

/// Step response of the second-order closed loop ẍ + 2ξωn ẋ + ωn² x = ωn²: (overshoot, 2 % settling).
fn predicted(wn: f64, xi: f64) -> (f64, f64) {
    let x = |t: f64| {
        if (xi - 1.0).abs() < 1e-12 {
            1.0 - (1.0 + wn * t) * (-wn * t).exp()
        } else {
            let r = (xi * xi - 1.0).sqrt();
            let (s1, s2) = (-xi * wn + wn * r, -xi * wn - wn * r);
            1.0 - (s2 * (s1 * t).exp() - s1 * (s2 * t).exp()) / (s2 - s1)
        }
    };
    let (mut peak, mut settle) = (0.0f64, 0.0);
    let dt = 1e-6;
    let mut t = 0.0;
    while t < 20.0 / wn {
        let v = x(t);
        peak = peak.max(v);
        if (v - 1.0).abs() > 0.02 {
            settle = t;
        }
        t += dt;
    }
    (peak - 1.0, settle)
}

struct Measured {
    overshoot: f64,
    settling: f64,
    final_error: f64,
}

/// One joint of the planar 3R, the others locked, PD on voltage with the designed gains.
fn step_joint(wn: f64, xi: f64, disturbance: f64, plant_hz: f64) -> (Measured, GainDesign) {
    let model = embedded("planar3r").unwrap();
    let q0 = [0.0, 0.6, 0.4];
    let motors = vec![motor(0.01); 3];
    let mut arm = DcMotorArm::new(&model, motors.clone(), Friction::none(3), &q0).unwrap();
    arm.locked = vec![false, true, true];
    let mut dd = DynamicsData::new(&model);
    crba(&model, &mut dd, &q0);
    let design = design_pd_voltage(&motors[0], dd.mass_matrix[(0, 0)], wn, xi).unwrap();
    let cfg = JointControlConfig {
        law: ControlLaw::PdVoltage,
        kp: vec![design.kp; 3],
        kd: vec![design.kd; 3],
        ki: vec![0.0; 3],
        wn,
        xi,
        gravity_compensation: false,
        model_at_reference: false,
        model_update_every: 1,
        cartesian: None,
    };
    let mut ctl =
        JointController::new(cfg, NominalModel { model: model.clone(), motors, friction: Friction::none(3) }).unwrap();
    let step = 0.1;
    let q_ref = [step, q0[1], q0[2]];
    let dt = 1.0 / plant_hz;
    let (mut peak, mut settle, mut t) = (0.0f64, 0.0, 0.0);
    let mut va = [0.0; 3];
    let horizon = 20.0 / wn;
    while t < horizon {
        ctl.compute(&arm.q, &arm.qd, &q_ref, &[0.0; 3], &[0.0; 3], dt, &mut va);
        arm.step(&model, &va, dt);
        t += dt;
        let x = arm.q[0] / step;
        peak = peak.max(x);
        if (x - 1.0).abs() > 0.02 {
            settle = t;
        }
    }
    // Then a constant joint-side load torque, and the new steady state.
    arm.disturbance[0] = disturbance;
    let mut t2 = 0.0;
    while t2 < horizon {
        ctl.compute(&arm.q, &arm.qd, &q_ref, &[0.0; 3], &[0.0; 3], dt, &mut va);
        arm.step(&model, &va, dt);
        t2 += dt;
    }
    (Measured { overshoot: peak - 1.0, settling: settle, final_error: q_ref[0] - arm.q[0] }, design)
}

#[test]
fn pd_on_voltage_step_matches_the_design_and_the_steady_state_error() {
    for (wn, xi) in [(20.0, 1.0), (20.0, 1.5), (40.0, 1.2)] {
        let (m, d) = step_joint(wn, xi, 3.0, 20_000.0);
        let (p_os, p_ts) = predicted(wn, xi);
        println!("ωn {wn}, ξ {xi}: KP {:.3}, KD {:.4}; overshoot {:.4} % (predicted {:.4} %), 2 % settling {:.4} s (predicted {:.4} s)", d.kp, d.kd, 100.0 * m.overshoot, 100.0 * p_os, m.settling, p_ts);
        assert!((m.settling - p_ts).abs() < 0.05 * p_ts, "settling {} vs {}", m.settling, p_ts);
        assert!((m.overshoot - p_os).abs() < 0.05 * p_os.max(0.01), "overshoot {} vs {}", m.overshoot, p_os);
        // e_rp = K·Ra·τ0/(Kt·KP) with τ0 the disturbance referred to the motor shaft (K·τ_joint).
        let tau0 = motor(0.01).gear * 3.0;
        let e_rp = d.error_per_tau0 * tau0;
        println!(
            "  3 N·m at the joint (τ0 = {tau0} N·m at the motor): steady-state error {:.6e} rad, predicted {:.6e}",
            -m.final_error, e_rp
        );
        assert!(((-m.final_error) - e_rp).abs() < 0.05 * e_rp, "e {} vs {}", -m.final_error, e_rp);
    }
}

#[test]
fn backward_euler_current_is_stable_at_steps_longer_than_la_over_ra() {
    // τe = La/Ra = 0.5 ms; a step of 2 ms (dt/τe = 4, where forward Euler diverges) still
    // converges to Va/Ra with the rotor blocked.
    let model = embedded("planar3r").unwrap();
    let mut arm = DcMotorArm::new(&model, vec![motor(0.01); 3], Friction::none(3), &[0.0; 3]).unwrap();
    arm.locked = vec![true; 3];
    for dt in [1e-4, 2e-3, 1e-2] {
        arm.current = vec![0.0; 3];
        for _ in 0..2000 {
            arm.step(&model, &[12.0, -6.0, 0.0], dt);
            assert!(arm.current.iter().all(|i| i.is_finite() && i.abs() <= 12.0 / 1.2 + 1e-9));
        }
        assert!(
            (arm.current[0] - 10.0).abs() < 1e-9 && (arm.current[1] + 5.0).abs() < 1e-9,
            "dt {dt}: {:?}",
            arm.current
        );
    }
    // And forward Euler at dt/τe = 4 does diverge: i' = i + dt/La (V − Ra i) multiplies the error by (1 − 4).
    let (ra, la, dt) = (1.2, 0.6e-3, 2e-3);
    let mut i = 0.0f64;
    for _ in 0..20 {
        i += dt / la * (12.0 - ra * i);
    }
    assert!(i.abs() > 1e6);
}

/// Panda on a quintic from q0 to q0 + dq in 2 s, with `law` and a nominal mass scale.
fn track_panda(law: ControlLaw, mass_scale: f64, q0: [f64; 7]) -> f64 {
    let dq = [0.4, -0.3, 0.3, 0.4, -0.4, 0.3, 0.5];
    track("panda", &q0, &dq, 2.0, mass_scale, |c| c.law = law)
}

/// The peak joint error of `robot` on the DC-motor plant following a rest-to-rest joint quintic
/// from `q0` by `dq` in `duration` s, the controller configured by `set` (ωn 50, ξ 1 first),
/// its nominal masses × `mass_scale`: 1 kHz control, the plant in 10 substeps.
fn track(
    robot: &str,
    q0: &[f64],
    dq: &[f64],
    duration: f64,
    mass_scale: f64,
    set: impl Fn(&mut JointControlConfig),
) -> f64 {
    let model = embedded(robot).unwrap();
    let n = model.nq();
    let motors: Vec<MotorParams> = (0..n).map(|_| motor(0.01)).collect();
    let mut arm = DcMotorArm::new(&model, motors.clone(), Friction::none(n), q0).unwrap();
    let start: Vec<Sample> = q0.iter().map(|&p| Sample { p, v: 0.0, a: 0.0 }).collect();
    let goal: Vec<Sample> = q0.iter().zip(dq).map(|(&p, d)| Sample { p: p + d, v: 0.0, a: 0.0 }).collect();
    let traj = JointTrajectory::new(duration, &start, &goal).unwrap();
    let nominal = NominalModel::scaled(&model, &motors, Friction::none(n), mass_scale);
    let mut cfg = JointControlConfig {
        law: ControlLaw::ComputedTorque,
        kp: vec![],
        kd: vec![],
        ki: vec![],
        wn: 50.0,
        xi: 1.0,
        gravity_compensation: false,
        model_at_reference: false,
        model_update_every: 1,
        cartesian: None,
    };
    set(&mut cfg);
    let law = cfg.law;
    let mut ctl = JointController::new(cfg, nominal).unwrap();
    // Start at rest in equilibrium: hold the first reference for 0.5 s before the motion.
    let (ctl_dt, sub) = (1e-3, 10);
    let (mut qr, mut qdr, mut qddr) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    let mut va = vec![0.0; n];
    let mut peak = 0.0f64;
    let steps = ((duration + 1.0) / ctl_dt) as usize;
    for k in 0..steps {
        let t = (k as f64 * ctl_dt - 0.5).max(0.0);
        traj.sample_into(t, &mut qr, &mut qdr, &mut qddr);
        ctl.compute(&arm.q, &arm.qd, &qr, &qdr, &qddr, ctl_dt, &mut va);
        for _ in 0..sub {
            arm.step(&model, &va, ctl_dt / sub as f64);
        }
        if k >= 500 {
            // Error against the reference at the end of the period.
            let mut qn = vec![0.0; n];
            traj.sample_into(((k + 1) as f64 * ctl_dt - 0.5).max(0.0), &mut qn, &mut qdr, &mut qddr);
            for j in 0..n {
                peak = peak.max((qn[j] - arm.q[j]).abs());
            }
        }
        assert!(arm.q.iter().all(|v| v.is_finite()), "{law:?}: plant diverged");
    }
    peak
}

#[test]
fn computed_torque_tracks_the_panda_and_degrades_gracefully() {
    let q0 = [0.0, -0.6, 0.0, -2.2, 0.0, 1.6, 0.6];
    let exact = track_panda(ControlLaw::ComputedTorque, 1.0, q0);
    let off = track_panda(ControlLaw::ComputedTorque, 1.2, q0);
    let decoupling = track_panda(ControlLaw::InertiaDecoupling, 1.0, q0);
    let effective = track_panda(ControlLaw::EffectiveInertia, 1.0, q0);
    let independent = track_panda(ControlLaw::Independent, 1.0, q0);
    let q_far = [0.0, 0.2, 0.0, -1.0, 0.0, 1.2, 0.6];
    let independent_far = track_panda(ControlLaw::Independent, 1.0, q_far);
    println!("Panda quintic, 2 s, peak joint error (rad): computed torque {exact:.3e}; masses +20 % {off:.3e}; inertia decoupling {decoupling:.3e}; effective inertia {effective:.3e}; independent (M* = I) {independent:.3e}, from another configuration {independent_far:.3e}");
    // Deterministic simulations: each bound about three times its measured value (computed
    // torque 7.55e-6, masses +20 % 1.06e-3, inertia decoupling 5.71e-3, effective inertia
    // 5.47e-3, independent 7.70e-3), and the order the seed's argument gives: the full model
    // best, a 20 % mass error better than leaving out h(q, q̇), any model better than M* = I.
    assert!(exact < 2.5e-5, "exact computed torque peak error {exact}");
    assert!(off > exact && off < 3.5e-3, "20 % mass error: bounded and larger ({off})");
    assert!(decoupling > 10.0 * exact && decoupling < 1.8e-2, "inertia decoupling {decoupling}");
    assert!(effective > 10.0 * exact && effective < 1.7e-2, "effective inertia {effective}");
    assert!(off < decoupling, "a 20 % mass error ({off}) should beat leaving out h(q, q̇) ({decoupling})");
    assert!(
        decoupling < independent && effective < independent,
        "a model of the inertia should beat M* = I: decoupling {decoupling}, effective {effective}, independent {independent}"
    );
    assert!(independent > 10.0 * exact && independent < 2.5e-2, "independent joint control ({independent})");
    assert!(
        (independent - independent_far).abs() > 0.2 * independent.min(independent_far),
        "independent control should depend on the configuration: {independent} vs {independent_far}"
    );
}

/// The planar 3R at q0 = [0, 0.6, 0.4] with a gear on joint 1 flexible enough for the seed's
/// ωr = sqrt(K_dur/Ie) = 2π·20 Hz: (model, q0, motor, load inertia IL = M_11, ωr).
fn flexible_joint_one() -> (RobotModel, [f64; 3], MotorParams, f64, f64) {
    let model: RobotModel = embedded("planar3r").unwrap();
    let q0 = [0.0, 0.6, 0.4];
    let mut m = motor(0.01);
    let mut dd = DynamicsData::new(&model);
    crba(&model, &mut dd, &q0);
    let il = dd.mass_matrix[(0, 0)];
    let (ie, _) = m.effective(il);
    let wr = 2.0 * std::f64::consts::PI * 20.0;
    m.k_dur = ie * wr * wr;
    (model, q0, m, il, wr)
}

#[test]
fn flexible_gear_oscillates_at_the_two_inertia_frequency() {
    // Arm locked but joint 1, winding open (i_max tiny): the rotor Im and the load K²·IL
    // (motor side) swing against K_dur at ω = sqrt(K_dur (1/Im + 1/(K² IL))). The seed's
    // ωr = sqrt(K_dur/Ie) is the same spring against the whole effective inertia.
    let (model, q0, mut m, il, wr) = flexible_joint_one();
    m.i_max = 1e-12;
    m.kam = 0.0;
    m.kal = 0.0;
    let mut arm = DcMotorArm::new(&model, vec![m; 3], Friction::none(3), &q0).unwrap();
    arm.locked = vec![false, true, true];
    arm.theta_m[0] += 0.01 / m.gear; // wind the spring up by 0.01 rad at the joint
    let dt = 1e-6;
    let (mut crossings, mut first, mut last, mut prev) = (0, 0.0, 0.0, f64::NAN);
    for k in 0..200_000 {
        arm.step(&model, &[0.0; 3], dt);
        let defl = arm.theta_m[0] * m.gear - arm.q[0];
        if prev.is_finite() && prev < 0.0 && defl >= 0.0 {
            let t = k as f64 * dt;
            if crossings == 0 {
                first = t;
            }
            last = t;
            crossings += 1;
        }
        prev = defl;
    }
    let measured = 2.0 * std::f64::consts::PI * (crossings - 1) as f64 / (last - first);
    let expect = (m.k_dur * (1.0 / m.im + 1.0 / (m.gear * m.gear * il))).sqrt();
    println!("flexible gear: measured {measured:.2} rad/s, two-inertia {expect:.2} rad/s, seed's ωr {wr:.2} rad/s");
    assert!(crossings > 5 && (measured - expect).abs() < 0.01 * expect, "{measured} vs {expect}");
}

#[test]
fn gain_design_checks_its_inputs() {
    let m = motor(0.01);
    assert!(design_pd_voltage(&m, 1.0, 20.0, 0.7).unwrap_err().to_string().contains(">= 1"));
    assert!(design_pd_voltage(&m, 1.0, -1.0, 1.0).is_err());
    let d = design_pd_voltage(&m, 1.0, 20.0, 1.0).unwrap();
    // ωn² = Kt·KP/(Ra·Ie) and 2ξωn = (Ra·Kae + Kt·Ke + Kt·KD)/(Ra·Ie).
    assert!((m.kt * d.kp / (m.ra * d.ie) - 400.0).abs() < 1e-9);
    assert!(((m.ra * d.kae + m.kt * m.ke + m.kt * d.kd) / (m.ra * d.ie) - 40.0).abs() < 1e-9);
    let mut flex = m;
    flex.k_dur = d.ie * 30.0 * 30.0; // ωr = 30 < 2 ωn
    assert!(!design_pd_voltage(&flex, 1.0, 20.0, 1.0).unwrap().resonance_ok);
    let mut bad = m;
    bad.gear = 2.0;
    assert!(bad.validate().unwrap_err().to_string().contains("gear"));
}

/// One flexible joint (arm locked) under PD on voltage designed at ωn = 0.9·ωr/2 (just inside
/// the seed's bound), sampled at `rate_hz` with a zero-order hold, encoder on the motor side.
/// Returns (RMS error over a 1 s quintic of 0.2 rad and 1 s after it, the plant's resonance in Hz).
fn flexible_tracking(rate_hz: f64) -> (f64, f64) {
    let (model, q0, m, il, wr) = flexible_joint_one();
    let f_res = (m.k_dur * (1.0 / m.im + 1.0 / (m.gear * m.gear * il))).sqrt() / (2.0 * std::f64::consts::PI);
    let motors = vec![m; 3];
    let mut arm = DcMotorArm::new(&model, motors.clone(), Friction::none(3), &q0).unwrap();
    arm.locked = vec![false, true, true];
    let design = design_pd_voltage(&m, il, 0.9 * wr / 2.0, 1.0).unwrap();
    let cfg = JointControlConfig {
        law: ControlLaw::PdVoltage,
        kp: vec![design.kp; 3],
        kd: vec![design.kd; 3],
        ki: vec![0.0; 3],
        wn: design.wn,
        xi: 1.0,
        gravity_compensation: false,
        model_at_reference: false,
        model_update_every: 1,
        cartesian: None,
    };
    let mut ctl =
        JointController::new(cfg, NominalModel { model: model.clone(), motors, friction: Friction::none(3) }).unwrap();
    let traj =
        JointTrajectory::new(1.0, &[Sample { p: 0.0, v: 0.0, a: 0.0 }], &[Sample { p: 0.2, v: 0.0, a: 0.0 }]).unwrap();
    let plant_dt = 1e-5;
    let ctl_every = ((1.0 / rate_hz) / plant_dt).round().max(1.0) as usize;
    let (mut va, mut sq, mut n) = ([0.0; 3], 0.0, 0usize);
    let (mut qr, mut qdr, mut qddr) = ([0.0; 1], [0.0; 1], [0.0; 1]);
    for k in 0..200_000 {
        let t = k as f64 * plant_dt;
        if k % ctl_every == 0 {
            traj.sample_into(t, &mut qr, &mut qdr, &mut qddr);
            let q = [arm.encoder_position(0), q0[1], q0[2]];
            let qd = [arm.encoder_velocity(0), 0.0, 0.0];
            ctl.compute(
                &q,
                &qd,
                &[qr[0], q0[1], q0[2]],
                &[qdr[0], 0.0, 0.0],
                &[0.0; 3],
                ctl_every as f64 * plant_dt,
                &mut va,
            );
        }
        arm.step(&model, &va, plant_dt);
        traj.sample_into(t + plant_dt, &mut qr, &mut qdr, &mut qddr);
        let e = qr[0] - arm.q[0];
        if e.is_nan() || e.abs() >= 10.0 {
            return (f64::INFINITY, f_res);
        }
        sq += e * e;
        n += 1;
    }
    ((sq / n as f64).sqrt(), f_res)
}

#[test]
fn sampling_below_twice_the_resonance_degrades_and_ten_times_does_not() {
    let (_, f_res) = flexible_tracking(1000.0);
    let slow = flexible_tracking(1.5 * f_res).0;
    let ten = flexible_tracking(10.0 * f_res).0;
    let fast = flexible_tracking(100.0 * f_res).0;
    println!("flexible joint, resonance {f_res:.1} Hz: RMS error {slow:.3e} rad sampled at 1.5×, {ten:.3e} at 10×, {fast:.3e} at 100×");
    assert!(slow > 3.0 * ten, "sampling below twice the resonance should degrade the loop visibly ({slow} vs {ten})");
    assert!(ten < 1.2 * fast, "ten times the resonance should be as good as continuous ({ten} vs {fast})");
}

#[test]
fn the_model_along_the_reference_at_a_slower_rate_and_decoupling_with_gravity_track_as_the_seed_says() {
    // Seed 000 §5.3: the model may be evaluated along the reference instead of the measured
    // state, and recomputed at a slower rate than the servo loop; inertia decoupling may add
    // g(q). The Panda's quintic of the test above, under gravity.
    let (q0, dq) = ([0.0, -0.6, 0.0, -2.2, 0.0, 1.6, 0.6], [0.4, -0.3, 0.3, 0.4, -0.4, 0.3, 0.5]);
    let run = |set: &dyn Fn(&mut JointControlConfig)| track("panda", &q0, &dq, 2.0, 1.0, set);
    let measured = run(&|_| {});
    let reference = run(&|c| c.model_at_reference = true);
    let every_10 = run(&|c| c.model_update_every = 10);
    let every_50 = run(&|c| c.model_update_every = 50);
    let decoupling = run(&|c| c.law = ControlLaw::InertiaDecoupling);
    let with_g = run(&|c| {
        c.law = ControlLaw::InertiaDecoupling;
        c.gravity_compensation = true;
    });
    println!(
        "Panda, peak joint error (rad): model at the measured state {measured:.3e}, along the reference {reference:.3e}, \
         updated every 10 cycles {every_10:.3e}, every 50 {every_50:.3e}; inertia decoupling {decoupling:.3e}, with g(q) {with_g:.3e}"
    );
    // Measured: 7.554e-6 at the measured state, 7.546e-6 along the reference (the reference is
    // where the arm is to within that error: the same model), 1.287e-5 updated every 10 cycles
    // and 6.595e-5 every 50 (the model moves slowly: 10 ms of staleness costs less than the
    // error doubling), inertia decoupling 5.712e-3 without g(q) and 1.076e-4 with it (gravity is
    // most of what decoupling leaves out). Bounds about three times the measured values.
    assert!(reference < 2.5e-5 && reference != measured, "model along the reference: {reference}");
    assert!(every_10 < 4.0e-5 && every_10 > measured, "every 10 cycles: {every_10}");
    assert!(every_50 < 2.0e-4 && every_50 > every_10, "every 50 cycles: {every_50}");
    assert!(with_g < 3.5e-4 && with_g < 0.1 * decoupling, "decoupling with g(q) {with_g} against {decoupling}");
}

#[test]
fn inertia_decoupling_beats_the_effective_inertia_where_the_coupling_acts() {
    // Seed 000 §5.3 claims M* = M(q) beats M* = diag M(q): the off-diagonal terms carry the
    // torque one joint's acceleration asks of the others. On the Panda under gravity neither law
    // compensates g(q), which then decides (decoupling 5.71e-3 against 5.47e-3 above). On the
    // planar 3R (horizontal: gravity does no work) a fast motion of joints 1 and 2 in opposite
    // directions loads the coupling M12, with nothing else of h(q, q̇) but the velocity terms.
    let (q0, dq) = ([0.0, 1.2, 0.3], [1.0, -1.0, 0.5]);
    let run = |law: ControlLaw, d: f64| track("planar3r", &q0, &dq, d, 1.0, |c| c.law = law);
    for d in [0.8, 1.5] {
        let (decoupling, effective) = (run(ControlLaw::InertiaDecoupling, d), run(ControlLaw::EffectiveInertia, d));
        println!(
            "planar 3R, {d} s: inertia decoupling {decoupling:.3e}, effective inertia {effective:.3e} (x{:.2})",
            effective / decoupling
        );
        // Measured x7.45 (0.8 s: 5.45e-4 against 4.06e-3 rad) and x7.93 (1.5 s).
        assert!(
            3.0 * decoupling < effective,
            "{d} s: decoupling {decoupling} should beat effective inertia {effective}"
        );
    }
}
