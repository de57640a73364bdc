//! Runs the two redundant-arm examples of seed 000 section 5.2 in the library and prints what
//! happened, with and without the null-space task.

use manipulator_core::robots::embedded;
use manipulator_core::seed_examples::{obstacle_example, singularity_example};

fn main() {
    let model = embedded("planar3r").unwrap_or_else(|e| {
        eprintln!("error: {e}");
        std::process::exit(2)
    });
    let rate = 1000.0;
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
    println!("seed 000 example A: vertical line past the obstacle [0.5,1]x[-1,0], 1 kHz, closed-loop gain {pose_gain}/s");
    for h in [0.0, 0.2, 5.0, 10.0] {
        let o = obstacle_example(&model, h, pose_gain, rate);
        println!(
            "  H = {h:>4}·I: colliding steps {:>4}, max link length inside {:.3} m, min clearance {:.3} m, max |x - x0| {:.2e} m, end error {:.2e} m, max |dq| {:.2} rad/s",
            o.colliding_steps, o.max_link_penetration, o.min_clearance, o.run.max_line_deviation, o.run.final_error, o.run.max_joint_speed
        );
    }
    let (off, on) = (obstacle_example(&model, 0.0, pose_gain, rate), obstacle_example(&model, 10.0, pose_gain, rate));
    println!(
        "  outcome A: without the null-space task a link crosses the obstacle: {}; with H = 10·I it is cleared: {}",
        off.colliding_steps > 0,
        on.colliding_steps == 0
    );
    println!("seed 000 example B: straight down through the workspace centre, 1 kHz, closed-loop gain {pose_gain}/s");
    for kp in [0.0, 20.0] {
        let s = singularity_example(&model, kp, pose_gain, rate);
        println!(
            "  Kp = {kp:>4}: min |sin q2| {:.4}, crossed the fold: {}, min w {:.4}, max |x - x0| {:.2e} m, end error {:.2e} m, max |dq| {:.2} rad/s",
            s.min_abs_sin_q2, s.crossed_fold, s.min_w, s.run.max_line_deviation, s.run.final_error, s.run.max_joint_speed
        );
    }
    let (off, on) = (singularity_example(&model, 0.0, pose_gain, rate), singularity_example(&model, 20.0, pose_gain, rate));
    println!("  outcome B: with Kp = 0 the arm folds through q2 = 180°: {}; with Kp = 20 it stays clear: {}", off.crossed_fold, !on.crossed_fold);
}
