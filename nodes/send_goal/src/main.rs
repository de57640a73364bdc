//! send_goal: sends one goal to trajectory_generator through its MoveTo action (`move_to`),
//! shows the feedback on one line, and exits 0 when it is reached, 1 when it is rejected, aborted
//! or canceled (printing the reason), 3 when nobody answers; Ctrl-C cancels the goal. `--record
//! FILE.csv` writes t, q, q̇, the tip pose and w from `joint_states`.
//!
//!   send_goal pose 0.4 0.0 0.5 --rpy 3.14159 0 0 --duration 2
//!   send_goal joints 0.1 -0.3 0.2 --names joint1,joint2,joint3
//!   send_goal scenario --ros-args --params-file config/scenarios/seed_obstacle_nullspace.yaml
//!   send_goal press --force 10 --along -z --slide 0.1 0 0 --duration 5
//!
//! `press` sends a hybrid force/position goal to kinematic_controller (`force_goal`): once the
//! tool is in contact (`force_status`) and `--settle` s later, it sends the slide as a pose goal
//! from the pose the controller holds (its orientation kept), and exits 0 when the slide is reached still in
//! contact (1 when the force goal or the slide is rejected or aborted).

use clap::{Parser, Subcommand};
use manipulator_core::Frame;
use manipulator_msgs::builtin_interfaces::Time;
use manipulator_msgs::geometry_msgs::Quaternion;
use manipulator_msgs::manipulator_msgs::Goal;
use manipulator_msgs::std_msgs::Header;
use nalgebra::Vector3;
use suite_ros::convert::pose_from_frame;
use suite_ros::fail;
use suite_ros::node::NodeSetup;

mod move_to;
mod press;
mod push;
mod record;

/// The goals that are not trajectory_generator's.
enum Special {
    Press(press::Press),
    Push(push::Push),
}

#[derive(Parser)]
#[command(about = "Send a goal to trajectory_generator and wait for its end")]
struct Cli {
    #[command(subcommand)]
    goal: GoalArg,
    /// Duration in seconds (0: the generator derives it from its speed limits).
    #[arg(long, global = true, default_value_t = 0.0)]
    duration: f64,
    /// frame_id of a pose goal (empty means the base link).
    #[arg(long, global = true, default_value = "")]
    frame: String,
    /// Give up waiting after this many seconds.
    #[arg(long, global = true, default_value_t = 60.0)]
    timeout: f64,
    /// Record joint_states to this CSV file until the goal ends.
    #[arg(long, global = true)]
    record: Option<String>,
    /// No progress line, only the outcome.
    #[arg(long, global = true)]
    quiet: bool,
}

#[derive(Subcommand)]
enum GoalArg {
    /// A tip pose: x y z in metres, orientation as --rpy (rad) or --quat x y z w.
    Pose {
        /// The tip's position x y z (m, in --frame).
        #[arg(num_args = 3, allow_negative_numbers = true, value_names = ["X", "Y", "Z"])]
        xyz: Vec<f64>,
        /// Orientation as roll pitch yaw (rad).
        #[arg(long, num_args = 3, allow_negative_numbers = true, value_names = ["ROLL", "PITCH", "YAW"])]
        rpy: Option<Vec<f64>>,
        /// Orientation as a unit quaternion x y z w.
        #[arg(long, num_args = 4, allow_negative_numbers = true, value_names = ["X", "Y", "Z", "W"])]
        quat: Option<Vec<f64>>,
        /// Reach it in joint space (seed 000 §5.1): the generator solves for a configuration and
        /// plans a joint quintic to it; the tip's path is then no straight line.
        #[arg(long)]
        joint_space: bool,
    },
    /// A joint configuration (rad or m), in the order of --names (default: the model's joints).
    Joints {
        /// One position per joint (rad, or m for a prismatic joint).
        #[arg(allow_negative_numbers = true, required = true, value_name = "POSITION")]
        positions: Vec<f64>,
        /// The joints the positions are for, comma-separated (default: the model's, in order).
        #[arg(long, value_delimiter = ',', value_name = "NAME,...")]
        names: Option<Vec<String>>,
    },
    /// The goal in the parameters: goal.kind (pose|joints), goal.position, goal.rpy,
    /// goal.joints, goal.duration.
    Scenario,
    /// Push the simulated tool with --wrench fx fy fz tx ty tz (N, N·m, base frame) for --duration s.
    Push {
        /// The wrench fx fy fz tx ty tz (N, N·m, base frame).
        #[arg(long, num_args = 6, allow_negative_numbers = true, value_names = ["FX", "FY", "FZ", "TX", "TY", "TZ"])]
        wrench: Vec<f64>,
        /// Seconds of recording after the push.
        #[arg(long, default_value_t = 2.0)]
        settle: f64,
    },
    /// Press with --force newtons along --along (x, y, z, -x, -y or -z of the task frame: the
    /// base frame turned by --frame-rpy) and, in contact, slide by --slide dx dy dz (m, base frame).
    Press {
        /// The force to hold (N).
        #[arg(long, default_value_t = 0.0)]
        force: f64,
        /// The force-controlled axis of the task frame: x, y, z, -x, -y or -z.
        #[arg(long, allow_hyphen_values = true, value_name = "AXIS")]
        along: Option<String>,
        /// Axes that comply instead (force controlled at 0 N, or 0 N·m about rx, ry, rz), e.g. x,y,rx,ry across a hole.
        #[arg(long, value_delimiter = ',', value_name = "AXIS,...")]
        comply: Vec<String>,
        /// Once in contact, slide by dx dy dz (m, base frame).
        #[arg(long, num_args = 3, allow_negative_numbers = true, value_names = ["DX", "DY", "DZ"])]
        slide: Option<Vec<f64>>,
        /// The task frame's orientation in the base frame, roll pitch yaw (rad).
        #[arg(long, num_args = 3, allow_negative_numbers = true, value_names = ["ROLL", "PITCH", "YAW"])]
        frame_rpy: Option<Vec<f64>>,
        /// Seconds to find contact (0: the controller's force.contact_timeout).
        #[arg(long, default_value_t = 0.0)]
        contact_timeout: f64,
        /// Metres the tool may move along the force before it can touch anything: covered at up to the controller's force.max_speed, the rest at its force.touch_speed (0: all at the touch speed).
        #[arg(long, default_value_t = 0.0, value_name = "METRES")]
        approach: f64,
        /// Seconds in contact before the slide starts (the force settles).
        #[arg(long, default_value_t = 0.5)]
        settle: f64,
        /// Release the force goal at the end (the tool then holds where it is).
        #[arg(long)]
        release: bool,
    },
}

/// The complying axes of `press --comply`.
fn comply_axes(names: &[String]) -> Result<Vec<usize>, String> {
    names
        .iter()
        .map(|a| {
            ["x", "y", "z", "rx", "ry", "rz"]
                .iter()
                .position(|n| n == a)
                .ok_or_else(|| format!("--comply '{a}': a list of x, y, z, rx, ry, rz"))
        })
        .collect()
}

/// The force-controlled axis of `press --along` and its sign.
fn force_axis(along: &str) -> Result<(usize, f64), String> {
    let (sign, axis) = match along.strip_prefix('-') {
        Some(a) => (-1.0, a),
        None => (1.0, along.strip_prefix('+').unwrap_or(along)),
    };
    let i = ["x", "y", "z"]
        .iter()
        .position(|a| *a == axis)
        .ok_or_else(|| format!("--along '{along}': x, y, z, -x, -y or -z"))?;
    Ok((i, sign))
}

fn main() {
    let mut setup = NodeSetup::from_env("send_goal").unwrap_or_else(|e| fail(e));
    setup.not_mine::<suite_ros::actuator::ActuatorParameters>();
    let cli = Cli::parse_from(std::iter::once("send_goal".to_string()).chain(plain_numbers(&setup.app_args)));
    let p = &mut setup.params;
    let model = setup.common.load_model().unwrap_or_else(|e| fail(e));
    let task = setup.common.task_space();
    let model_names: Vec<String> = model.joint_names().map(String::from).collect();
    let mut goal = Goal {
        header: Header { stamp: Time::default(), frame_id: cli.frame.clone() },
        duration: cli.duration,
        ..Default::default()
    };
    let rot_rpy = |v: &[f64]| nalgebra::Rotation3::from_euler_angles(v[0], v[1], v[2]).into_inner();
    let mut special: Option<Special> = None;
    if !matches!(cli.goal, GoalArg::Scenario) {
        // A scenario file's goal is for `send_goal scenario`; the command line's goal wins.
        let file_goal = p.forget_under("goal.");
        if !file_goal.is_empty() {
            log::info!("the goal on the command line is sent; the file's {} are not used", file_goal.join(", "));
        }
    }
    match &cli.goal {
        GoalArg::Pose { xyz, rpy, quat, joint_space } => {
            goal.kind = if *joint_space { Goal::POSE_JOINT_SPACE } else { Goal::POSE };
            let rot = rpy.as_ref().map(|r| rot_rpy(r)).unwrap_or_else(nalgebra::Matrix3::identity);
            goal.pose = pose_from_frame(&Frame { rot, pos: Vector3::new(xyz[0], xyz[1], xyz[2]) });
            if let Some(q) = quat {
                // Sent as given: the generator rejects a non-unit quaternion with its reason.
                goal.pose.orientation = Quaternion { x: q[0], y: q[1], z: q[2], w: q[3] };
            }
        }
        GoalArg::Joints { positions, names } => {
            goal.kind = Goal::JOINTS;
            goal.joint_names = names.clone().unwrap_or_else(|| model_names.clone());
            goal.joint_positions = positions.clone();
        }
        GoalArg::Press { force, along, comply, slide, frame_rpy, contact_timeout, approach, settle, release } => {
            let rot = frame_rpy.as_ref().map(|r| rot_rpy(r)).unwrap_or_else(nalgebra::Matrix3::identity);
            // --force alone pushes along -z.
            let along = along.clone().or_else(|| (*force != 0.0 || comply.is_empty()).then(|| "-z".to_string()));
            let axis = along.map(|a| force_axis(&a).unwrap_or_else(|e| fail(e)));
            let comply = comply_axes(comply).unwrap_or_else(|e| fail(e));
            special = Some(Special::Press(press::Press {
                force: *force,
                axis,
                comply,
                frame: rot,
                slide: slide.clone(),
                contact_timeout: *contact_timeout,
                approach: *approach,
                settle: *settle,
                release: *release,
                duration: cli.duration,
                timeout: cli.timeout,
                quiet: cli.quiet,
            }));
        }
        GoalArg::Push { wrench, settle } => {
            let wrench = manipulator_core::Wrench::from_fn(|i, _| wrench[i]);
            let (seconds, settle, timeout) = (cli.duration, *settle, cli.timeout);
            special = Some(Special::Push(push::Push { wrench, seconds, settle, timeout }));
        }
        GoalArg::Scenario => {
            let read = (|| -> Result<(), suite_ros::ParamError> {
                let kind = p.choice("goal.kind", "pose", &["pose", "joints", "press", "push"])?;
                goal.duration = p.f64_where("goal.duration", 0.0, ">= 0", |v| v >= 0.0)?;
                if kind == "press" {
                    let force = p.f64_where("goal.force", 0.0, ">= 0 (N)", |v| v >= 0.0)?;
                    let along = p.string("goal.along", if force > 0.0 { "-z" } else { "" })?;
                    let axis =
                        if along.is_empty() { None } else { Some(force_axis(&along).map_err(suite_ros::ParamError)?) };
                    let comply = p.string("goal.comply", "")?;
                    let comply: Vec<String> =
                        comply.split(',').map(|a| a.trim().to_string()).filter(|a| !a.is_empty()).collect();
                    let comply = comply_axes(&comply).map_err(suite_ros::ParamError)?;
                    let slide = p.f64_array("goal.slide", &[])?;
                    let rpy = p.f64_array("goal.frame_rpy", &[0.0, 0.0, 0.0])?;
                    if !(slide.is_empty() || slide.len() == 3) || rpy.len() != 3 {
                        return Err(suite_ros::ParamError(
                            "goal.slide needs 3 values or none, goal.frame_rpy 3".into(),
                        ));
                    }
                    special = Some(Special::Press(press::Press {
                        force,
                        axis,
                        comply,
                        frame: rot_rpy(&rpy),
                        slide: (!slide.is_empty()).then_some(slide),
                        contact_timeout: p.f64_where("goal.contact_timeout", 0.0, ">= 0 (s)", |v| v >= 0.0)?,
                        approach: p.f64_where("goal.approach_distance", 0.0, ">= 0 (m)", |v| v >= 0.0)?,
                        settle: p.f64_where("goal.settle", 0.5, ">= 0 (s)", |v| v >= 0.0)?,
                        release: p.bool("goal.release", false)?,
                        duration: goal.duration,
                        timeout: cli.timeout,
                        quiet: cli.quiet,
                    }));
                } else if kind == "push" {
                    let w = p.f64_array("goal.wrench", &[])?;
                    if w.len() != 6 {
                        return Err(suite_ros::ParamError(format!(
                            "goal.wrench needs 6 values (fx fy fz tx ty tz, base frame), got {}",
                            w.len()
                        )));
                    }
                    special = Some(Special::Push(push::Push {
                        wrench: manipulator_core::Wrench::from_column_slice(&w),
                        seconds: goal.duration,
                        settle: p.f64_where("goal.settle", 2.0, ">= 0 (s)", |v| v >= 0.0)?,
                        timeout: cli.timeout,
                    }));
                } else if kind == "pose" {
                    goal.kind = Goal::POSE;
                    let pos = p.f64_array("goal.position", &[])?;
                    let rpy = p.f64_array("goal.rpy", &[0.0, 0.0, 0.0])?;
                    if pos.len() != 3 || rpy.len() != 3 {
                        return Err(suite_ros::ParamError("goal.position and goal.rpy need 3 values each".into()));
                    }
                    goal.pose =
                        pose_from_frame(&Frame { rot: rot_rpy(&rpy), pos: Vector3::new(pos[0], pos[1], pos[2]) });
                } else {
                    goal.kind = Goal::JOINTS;
                    goal.joint_positions = p.f64_array("goal.joints", &[])?;
                    goal.joint_names = model_names.clone();
                }
                Ok(())
            })();
            read.unwrap_or_else(|e| fail(e));
        }
    }

    let mut node = setup.create_node().unwrap_or_else(|e| fail(e));
    let mut csv =
        cli.record.as_ref().map(|f| record::Recorder::create(f, &model, task, &mut node).unwrap_or_else(|e| fail(e)));
    if let Some(special) = special {
        let (code, msg) = match special {
            Special::Press(p) => press::run(&mut node, &model, p, csv.as_mut()),
            Special::Push(p) => push::run(&mut node, &model.base_link, p, csv.as_mut()),
        };
        leave(node, csv, code, &msg);
    }
    let (code, msg) =
        move_to::run(&mut node, goal, move_to::Options { timeout: cli.timeout, quiet: cli.quiet }, csv.as_mut());
    leave(node, csv, code, &msg);
}

/// Prints the outcome and exits with its code after dropping the node, so the DDS participant
/// announces that it leaves: the suite's nodes then forget it at once instead of keeping its
/// endpoints until its lease runs out (and RustDDS keeps a timed-out participant's endpoints for
/// ten minutes in case it comes back).
fn leave(node: suite_ros::SuiteNode, csv: Option<record::Recorder>, code: i32, msg: &str) -> ! {
    println!("{msg}");
    drop(csv);
    drop(node);
    std::process::exit(code);
}

/// Every negative number written the way clap takes it: in exponent notation (what Python prints
/// for a rounding residue, `-6.123233995736766e-17`) or as `-.5` clap would take it for an
/// option. Rust prints an f64 without an exponent, exactly (shortest round trip).
fn plain_numbers(args: &[String]) -> Vec<String> {
    args.iter()
        .map(|a| match a.parse::<f64>() {
            Ok(v) if v.is_finite() && a.starts_with('-') => v.to_string(),
            _ => a.clone(),
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(args: &[&str]) -> Result<Cli, clap::Error> {
        let args: Vec<String> = args.iter().map(|s| s.to_string()).collect();
        Cli::try_parse_from(std::iter::once("send_goal".to_string()).chain(plain_numbers(&args)))
    }

    /// `send_goal SUBCOMMAND --help` explains every argument (issue 33 item 5): none without help.
    #[test]
    fn every_argument_has_help_text() {
        use clap::CommandFactory;
        let cli = Cli::command();
        let mut bare = Vec::new();
        for sub in cli.get_subcommands() {
            for arg in sub.get_arguments().chain(cli.get_arguments()) {
                if arg.get_help().is_none() && arg.get_id() != "help" {
                    bare.push(format!("{} {}", sub.get_name(), arg.get_id()));
                }
            }
        }
        assert!(bare.is_empty(), "arguments without help: {bare:?}");
    }

    #[test]
    fn every_number_a_script_prints_is_taken() {
        let cli =
            parse(&["pose", "0.4", "0.1", "0.4", "--quat", "-6.123233995736766e-17", "1.0", "0.0", "-0"]).unwrap();
        let GoalArg::Pose { xyz, quat, .. } = cli.goal else { panic!("not a pose") };
        assert_eq!(xyz, vec![0.4, 0.1, 0.4]);
        let quat = quat.unwrap();
        assert_eq!(quat[0], -6.123233995736766e-17, "the exact value");
        assert!(quat[3] == 0.0 && quat[3].is_sign_negative(), "negative zero kept");
        let cli = parse(&["joints", "1e-3", "-2.5E+0", "-.5"]).unwrap();
        let GoalArg::Joints { positions, .. } = cli.goal else { panic!("not joints") };
        assert_eq!(positions, vec![1e-3, -2.5, -0.5]);
    }

    #[test]
    fn an_argument_that_is_no_number_is_named() {
        let e = parse(&["pose", "0.4", "zero", "0.4"]).err().unwrap().to_string();
        assert!(e.contains("'zero'"), "{e}");
    }
}
