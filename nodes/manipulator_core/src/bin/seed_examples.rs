//! Runs the two redundant-arm examples of seed 000 section 5.2 in the library and prints what
//! happened, with and without the null-space task.

use manipulator_core::robots::embedded;
use manipulator_core::seed_examples::{obstacle_example, singularity_example};

/// println! that ends the program quietly when its reader has gone (`seed_examples | head`):
/// println! would panic and exit 101.
macro_rules! out {
    ($($t:tt)*) => {{
        use std::io::Write;
        if writeln!(std::io::stdout(), $($t)*).is_err() {
            std::process::exit(0)
        }
    }};
}

/// What a recording of the obstacle scenario must show (`--expect`): the null-space run clears
/// the obstacle and keeps the tip within 2 mm of the line (tests/e2e/seeds.rs's bound); the
/// minimum-norm run crosses it (at least 100 samples inside) within 1 mm of the line.
#[derive(Clone, Copy)]
enum Expect {
    Clear,
    Cross,
}

/// `--judge-obstacle FILE.csv [--expect clear|cross]`: judges a recording of the obstacle
/// scenario (from `send_goal --record`) by the same geometry as the library run; exits 1 when
/// it does not show what `--expect` says.
fn judge(path: &str, expect: Option<Expect>) {
    use manipulator_core::kinematics::KinematicsData;
    use manipulator_core::seed_examples::{obstacle_geometry, PENETRATION_TOLERANCE};
    let model = embedded("planar3r").expect("embedded planar3r");
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| {
        eprintln!("error: cannot read {path}: {e}");
        std::process::exit(2)
    });
    let mut lines = text.lines();
    let head: Vec<&str> = lines.next().unwrap_or("").split(',').collect();
    let qi: Vec<usize> = head.iter().enumerate().filter(|(_, c)| c.starts_with("q_")).map(|(i, _)| i).collect();
    let xi = head.iter().position(|c| *c == "tip_x");
    if qi.len() != 3 || xi.is_none() {
        eprintln!("error: {path} is not a planar 3R recording");
        std::process::exit(2)
    }
    let mut kin = KinematicsData::new(&model);
    let (mut n, mut colliding, mut clearance, mut x0, mut dev) = (0, 0, f64::INFINITY, None, 0.0f64);
    for l in lines {
        let v: Vec<f64> = l.split(',').filter_map(|x| x.parse().ok()).collect();
        let q: Vec<f64> = qi.iter().map(|&i| v[i]).collect();
        let (pen, clear) = obstacle_geometry(&model, &mut kin, &q);
        if pen > PENETRATION_TOLERANCE {
            colliding += 1;
        }
        clearance = clearance.min(clear);
        let x = v[xi.unwrap()];
        dev = dev.max((x - *x0.get_or_insert(x)).abs());
        n += 1;
    }
    out!("  recorded {n} joint states: {colliding} with a link inside the obstacle, minimum clearance {clearance:.3} m, tip within {:.1} mm of the vertical line", dev * 1e3);
    let failed = match expect {
        Some(Expect::Clear) if colliding > 0 || dev > 2e-3 => Some("to clear the obstacle within 2 mm of the line"),
        Some(Expect::Cross) if colliding < 100 || dev > 1e-3 => {
            Some("to cross the obstacle (100 samples or more) within 1 mm of the line")
        }
        _ => None,
    };
    if let Some(what) = failed {
        eprintln!("error: {path}: expected the run {what}");
        std::process::exit(1)
    }
}

/// `--as-printed`: both examples with the seed's own law (open loop, its cubic, the printed
/// gains; H = 0.2 also read as applied to an error in degrees), beside the suite's defaults.
fn as_printed(model: &manipulator_core::RobotModel, rate: f64) {
    let h_deg = 0.2f64.to_degrees();
    out!("seed 000 example A as printed (open loop, cubic, 1 kHz) and the suite's default");
    out!("| example A | H | colliding steps (of 1001) | min clearance (m) | max tip off the line (mm) | end error (mm) | max joint speed (rad/s) |");
    out!("|---|---|---|---|---|---|---|");
    let rows_a = [
        ("as printed, figure 5.5", 0.0, 0.0, "0"),
        ("as printed, figure 5.6", 0.2, 0.0, "0.2·I (rad)"),
        ("as printed, H read on degrees", h_deg, 0.0, "11.46·I"),
        ("suite default (Kp = 20/s, quintic)", 10.0, 20.0, "10·I"),
    ];
    for (law, h, kp, shown) in rows_a {
        let o = obstacle_example(model, h, kp, rate);
        out!(
            "| {law} | {shown} | {} | {:.3} | {:.3} | {:.3} | {:.2} |",
            o.colliding_steps,
            o.min_clearance,
            o.run.max_line_deviation * 1e3,
            o.run.final_error * 1e3,
            o.run.max_joint_speed
        );
    }
    out!("seed 000 example B as printed (open loop, cubic, 1 kHz) and the suite's default");
    out!("| example B | K_P on ∂w/∂q | min abs(sin q2) | crossed the fold | min w | max tip off the line (mm) | end error (mm) | max joint speed (rad/s) |");
    out!("|---|---|---|---|---|---|---|---|");
    for (law, k, kp) in [
        ("as printed, figure 5.7", 0.0, 0.0),
        ("as printed, figure 5.8", 20.0, 0.0),
        ("suite default (Kp = 20/s)", 20.0, 20.0),
    ] {
        let s = singularity_example(model, k, kp, rate);
        out!(
            "| {law} | {k} | {:.4} | {} | {:.4} | {:.3} | {:.3} | {:.2} |",
            s.min_abs_sin_q2,
            if s.crossed_fold { "yes" } else { "no" },
            s.min_w,
            s.run.max_line_deviation * 1e3,
            s.run.final_error * 1e3,
            s.run.max_joint_speed
        );
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if args.get(1).map(String::as_str) == Some("--judge-obstacle") {
        let expect = match (args.get(3).map(String::as_str), args.get(4).map(String::as_str)) {
            (None, _) => None,
            (Some("--expect"), Some("clear")) => Some(Expect::Clear),
            (Some("--expect"), Some("cross")) => Some(Expect::Cross),
            (a, b) => {
                eprintln!("error: after the file, only '--expect clear' or '--expect cross', got {a:?} {b:?}");
                std::process::exit(2)
            }
        };
        judge(args.get(2).map(String::as_str).unwrap_or(""), expect);
        return;
    }
    let model = embedded("planar3r").unwrap_or_else(|e| {
        eprintln!("error: {e}");
        std::process::exit(2)
    });
    let rate = 1000.0;
    if args.get(1).map(String::as_str) == Some("--as-printed") {
        as_printed(&model, rate);
        return;
    }
    // Optional argument: the closed-loop gain Kp of V = V* + Kp (X* - X); 0 is the seed's open-loop law, 20 the default.
    let pose_gain: f64 = match std::env::args().nth(1) {
        None => 20.0,
        Some(a) => match a.parse::<f64>() {
            Ok(g) if g.is_finite() && g >= 0.0 => g,
            _ => {
                eprintln!("error: closed-loop gain must be a finite number >= 0, got '{a}'");
                std::process::exit(2)
            }
        },
    };
    out!("seed 000 example A: vertical line past the obstacle [0.5,1]x[-1,0], 1 kHz, closed-loop gain {pose_gain}/s");
    for h in [0.0, 0.2, 5.0, 10.0] {
        let o = obstacle_example(&model, h, pose_gain, rate);
        out!(
            "  H = {h:>4}·I: colliding steps {:>4}, max link length inside {:.3} m, min clearance {:.3} m, max |x - x0| {:.2e} m, end error {:.2e} m, max |dq| {:.2} rad/s",
            o.colliding_steps, o.max_link_penetration, o.min_clearance, o.run.max_line_deviation, o.run.final_error, o.run.max_joint_speed
        );
    }
    let (off, on) = (obstacle_example(&model, 0.0, pose_gain, rate), obstacle_example(&model, 10.0, pose_gain, rate));
    out!(
        "  outcome A: without the null-space task a link crosses the obstacle: {}; with H = 10·I it is cleared: {}",
        off.colliding_steps > 0,
        on.colliding_steps == 0
    );
    out!("seed 000 example B: straight down through the workspace centre, 1 kHz, closed-loop gain {pose_gain}/s");
    for kp in [0.0, 20.0] {
        let s = singularity_example(&model, kp, pose_gain, rate);
        out!(
            "  Kp = {kp:>4}: min |sin q2| {:.4}, crossed the fold: {}, min w {:.4}, max |x - x0| {:.2e} m, end error {:.2e} m, max |dq| {:.2} rad/s",
            s.min_abs_sin_q2, s.crossed_fold, s.min_w, s.run.max_line_deviation, s.run.final_error, s.run.max_joint_speed
        );
    }
    let (off, on) =
        (singularity_example(&model, 0.0, pose_gain, rate), singularity_example(&model, 20.0, pose_gain, rate));
    out!(
        "  outcome B: with Kp = 0 the arm folds through q2 = 180°: {}; with Kp = 20 it stays clear: {}",
        off.crossed_fold,
        !on.crossed_fold
    );
}
