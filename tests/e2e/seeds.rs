//! The seeds' own scenarios through the suite: the obstacle and the singularity of seed 001,
//! seed 000's examples with their own time law, and the examples binary's quiet end.

use super::*;

#[test]
fn seed_obstacle_is_cleared_with_the_null_space_and_crossed_without() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let (on, rec_on, judged_on) = scenario("obstacle_nullspace", "seed_obstacle_nullspace", domain::OBSTACLE_NULLSPACE);
    assert_eq!(on.code, 0, "goal not reached: {on:?}");
    let (off, rec_off, judged_off) = scenario("obstacle_minnorm", "seed_obstacle_minnorm", domain::OBSTACLE_MINNORM);
    assert_eq!(off.code, 0, "goal not reached: {off:?}");
    let (c_on, c_off) = (colliding_samples(&judged_on), colliding_samples(&judged_off));
    println!(
        "samples with a link inside the obstacle: null space {c_on} of {}, minimum norm {c_off} of {}",
        judged_on.rows.len(),
        judged_off.rows.len()
    );
    assert_eq!(c_on, 0, "a link entered the obstacle with the null-space task");
    assert!(c_off > 100, "the minimum-norm run should cross the obstacle ({c_off} samples)");
    // The demo's judge (launch_scripts/demo.sh) on the same recordings: each passes what it
    // shows and fails the other's expectation.
    for (tag, expect, code) in [
        ("obstacle_nullspace", "clear", 0),
        ("obstacle_nullspace", "cross", 1),
        ("obstacle_minnorm", "cross", 0),
        ("obstacle_minnorm", "clear", 1),
    ] {
        let out = Command::new(bin("seed_examples"))
            .args(["--judge-obstacle", &record_path(tag), "--expect", expect])
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(code), "{tag} --expect {expect}: {}", String::from_utf8_lossy(&out.stderr));
    }
    for (what, run, rec, judged) in
        [("null space", &on, &rec_on, &judged_on), ("minimum norm", &off, &rec_off, &judged_off)]
    {
        // Judged from the independent recording (Cyclone DDS, Pinocchio), which ends 0.1 s of
        // clock after the answer: 0.0435–0.0673 mm (null space) and 0.0182–0.0259 mm (minimum
        // norm), docs/testing.md.
        let last = judged.rows.last().unwrap();
        let (x, y) = (last[judged.col("tip_x")], last[judged.col("tip_y")]);
        let end = (x - 1.685086).hypot(y);
        println!("{what}: final tip {:.4} mm from the goal", end * 1e3);
        let bound = if what == "null space" { 0.2e-3 } else { 0.1e-3 };
        assert!(end < bound, "{what}: final tip ({x}, {y}), {:.3} mm from the goal", end * 1e3);
        // The seed's line x = 1.6851 at every measured sample, in the same runs: 1.01–1.24 mm
        // (null space: the posture task pulls the elbow while the tip runs at full speed) and
        // 0.28 mm (minimum norm). The bound of 2 mm for the first, 0.6 mm for the second.
        let bound = if what == "null space" { 2e-3 } else { 0.6e-3 };
        let off_line =
            |r: &Recording| r.rows.iter().map(|row| (row[r.col("tip_x")] - 1.685086).abs()).fold(0.0, f64::max);
        let (off_line, core_off_line) = (off_line(judged), off_line(rec));
        let (speed, past) = joint_limits_kept("planar3r", rec);
        println!(
            "{what}: {} | tip within {:.3} mm of the line ({:.3} mm from send_goal's record), fastest joint at {speed:.3} of its URDF speed, {past:.1e} past a position limit",
            run.stdout.trim(),
            off_line * 1e3,
            core_off_line * 1e3
        );
        assert!(off_line < bound, "{what}: the tip left the line by {:.2} mm", off_line * 1e3);
        // The core's kinematics (send_goal's record) and Pinocchio's agree.
        assert!((off_line - core_off_line).abs() < 1e-6, "{what}: judges disagree: {off_line} m, {core_off_line} m");
        // The reference keeps 97 % of the URDF speed; the servo's overshoot stays inside it
        // (measured at most 0.99); 1 % over is the bound.
        assert!(speed <= 1.01, "{what}: a joint at {speed:.3} of its URDF speed limit");
        assert!(past <= 0.0, "{what}: a joint {past} past its position limit");
    }
}

#[test]
fn seed_singularity_is_kept_away_by_the_manipulability_gradient() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let (on, rec_on, judged_on) =
        scenario("singularity_manipulability", "seed_singularity_manipulability", domain::SINGULARITY_MANIPULABILITY);
    assert_eq!(on.code, 0, "{on:?}");
    let (off, rec_off, judged_off) =
        scenario("singularity_minnorm", "seed_singularity_minnorm", domain::SINGULARITY_MINNORM);
    assert_eq!(off.code, 0, "{off:?}");
    let min_sin =
        |r: &Recording| r.rows.iter().map(|row| row[r.col("q_joint2")].sin().abs()).fold(f64::INFINITY, f64::min);
    let (s_on, s_off) = (min_sin(&judged_on), min_sin(&judged_off));
    println!("min |sin q2|: manipulability gradient {s_on:.4}, minimum norm {s_off:.5}");
    assert!(s_on > 0.15, "Kp = 20 should stay off the fold (min |sin q2| = {s_on})");
    assert!(s_off < 0.02, "Kp = 0 should fold through q2 = 180° (min |sin q2| = {s_off})");
    // Both along the seed's straight line to (0.2848, -0.1) and within the joint limits: on
    // the lockstep clock measured 0.07–0.08 mm (gradient) and 0.02–0.04 mm (minimum norm);
    // bound 0.3 mm.
    let goal = nalgebra::Vector3::new(0.284808, -0.1, 0.0);
    for (what, run, rec, judged) in
        [("gradient", &on, &rec_on, &judged_on), ("minimum norm", &off, &rec_off, &judged_off)]
    {
        let (dev, core_dev) = (line_deviation(judged, &goal), line_deviation(rec, &goal));
        let (speed, past) = joint_limits_kept("planar3r", rec);
        println!(
            "{what}: {} | tip within {:.3} mm of the line ({:.3} mm from send_goal's record), fastest joint at {speed:.3} of its URDF speed",
            run.stdout.trim(),
            dev * 1e3,
            core_dev * 1e3
        );
        assert!(dev < 0.3e-3, "{what}: the tip left the line by {:.3} mm", dev * 1e3);
        assert!((dev - core_dev).abs() < 1e-6, "{what}: judges disagree: {dev} m, {core_dev} m");
        assert!(speed <= 1.01, "{what}: a joint at {speed:.3} of its URDF speed limit");
        assert!(past <= 0.0, "{what}: a joint {past} past its position limit");
    }
}

/// The residual (m) of the tip's y against y0 + (yf − y0)·s(τ) with the best start time, for the
/// time law `s` over 1 s: which law the measured arm followed.
fn time_law_residual(rec: &Recording, yf: f64, s: impl Fn(f64) -> f64) -> f64 {
    let (t, y): (Vec<f64>, Vec<f64>) = rec.rows.iter().map(|r| (r[rec.col("t")], r[rec.col("tip_y")])).unzip();
    let y0 = y[0];
    let moved = t[y.iter().position(|v| (v - y0).abs() > 5e-4).expect("the tip never moved")];
    (0..=60)
        .map(|k| {
            let t0 = moved - 0.06 + k as f64 * 1e-3;
            t.iter()
                .zip(&y)
                .filter(|(ti, _)| **ti >= t0 && **ti <= t0 + 1.0)
                .map(|(ti, yi)| (yi - (y0 + (yf - y0) * s(ti - t0))).abs())
                .fold(0.0, f64::max)
        })
        .fold(f64::INFINITY, f64::min)
}

#[test]
fn seed_examples_run_with_the_seeds_own_law_through_the_suite() {
    // Seed 000's examples with its own law (open loop, its cubic, its gains): the outcomes of the
    // library run (`seed_examples --as-printed`), now judged from the measured joints.
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let (rad, rec_rad, _) =
        scenario("as_printed_radians", "seed_obstacle_as_printed_radians", domain::AS_PRINTED_RADIANS);
    let (deg, rec_deg, _) =
        scenario("as_printed_degrees", "seed_obstacle_as_printed_degrees", domain::AS_PRINTED_DEGREES);
    let (sing, rec_sing, _) =
        scenario("as_printed_singularity", "seed_singularity_as_printed", domain::AS_PRINTED_SINGULARITY);
    for run in [&rad, &deg, &sing] {
        assert_eq!(run.code, 0, "goal not reached: {run:?}");
    }
    let off_line =
        |rec: &Recording, x0: f64| rec.rows.iter().map(|r| (r[rec.col("tip_x")] - x0).abs()).fold(0.0, f64::max);
    let (c_rad, c_deg) = (colliding_samples(&rec_rad), colliding_samples(&rec_deg));
    let (l_rad, l_deg) = (off_line(&rec_rad, 1.685086), off_line(&rec_deg, 1.685086));
    println!(
        "H = 0.2 (radians): {c_rad} of {} samples colliding, {:.2} mm off the line; H = 0.2 on degrees: {c_deg} of {}, {:.2} mm",
        rec_rad.rows.len(),
        l_rad * 1e3,
        rec_deg.rows.len(),
        l_deg * 1e3
    );
    // Measured 683 of 1119 samples colliding (radians; the library 683 of 1001 steps), 0
    // (degrees), the tip 0.88 and 3.27 mm off the line (library: 0.87 and 3.22 mm).
    assert!(c_rad > 500, "the seed's H = 0.2 in radians is too weak to clear the obstacle: {c_rad} samples");
    assert_eq!(c_deg, 0, "H = 0.2 on degrees (11.46/s) clears the obstacle in the library run");
    assert!(l_rad < 3e-3 && l_deg < 10e-3, "open loop off the line: {l_rad} m, {l_deg} m");
    let s_sing = rec_sing.rows.iter().map(|r| r[rec_sing.col("q_joint2")].sin().abs()).fold(f64::INFINITY, f64::min);
    let l_sing = line_deviation(&rec_sing, &nalgebra::Vector3::new(0.284808, -0.1, 0.0));
    println!("singularity as printed: min |sin q2| {s_sing:.4}, {:.2} mm off the line", l_sing * 1e3);
    // Measured 0.1736 (the start's) and 0.25 mm.
    assert!(s_sing > 0.15, "K_P = 20 keeps the arm off the fold: min |sin q2| {s_sing}");
    assert!(l_sing < 1e-3, "the tip left the line by {:.2} mm", l_sing * 1e3);
    // The measured tip followed the seed's cubic, not the suite's quintic (73 mm apart at τ = 0.25).
    let cubic = |t: f64| {
        let t = t.clamp(0.0, 1.0);
        3.0 * t * t - 2.0 * t * t * t
    };
    let quintic = |t: f64| {
        let t = t.clamp(0.0, 1.0);
        t * t * t * (10.0 - 15.0 * t + 6.0 * t * t)
    };
    let (rc, rq) = (time_law_residual(&rec_deg, 0.0, cubic), time_law_residual(&rec_deg, 0.0, quintic));
    println!("tip y against the cubic {:.2} mm, against the quintic {:.2} mm", rc * 1e3, rq * 1e3);
    assert!(rc < 0.2 * rq, "the arm did not follow the cubic: {rc} m against the quintic's {rq} m");
}

#[test]
fn seed_examples_ends_quietly_when_its_reader_goes() {
    // `seed_examples | head -1`: println! panicked on the closed pipe (exit 101, a backtrace).
    for args in [&[][..], &["--as-printed"][..]] {
        let mut child = Command::new(bin("seed_examples"))
            .args(args)
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        drop(child.stdout.take());
        let out = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(out.status.code() == Some(0) && err.is_empty(), "{args:?}: {:?} {err}", out.status.code());
    }
}
