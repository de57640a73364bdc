//! Start-up: bad parameters stop a node with the parameter named and a non-zero exit.

use super::*;

#[test]
fn bad_parameters_stop_a_node_at_start_up_with_the_parameter_named() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let dir = log_dir();
    let bad_yaml = dir.join("bad.yaml");
    std::fs::write(&bad_yaml, "/**:\n  ros__parameters: [oops\n").unwrap();
    let cfg = root().join("config/planar3r.yaml");
    let cfg = cfg.to_str().unwrap();
    for (node, args, expect) in [
        ("kinematic_controller", vec!["--params-file", cfg, "-p", "pose_gain:=-1.0"], "'pose_gain'"),
        ("kinematic_controller", vec!["--params-file", cfg, "-p", "output:=bogus"], "'output'"),
        (
            "kinematic_controller",
            vec!["--params-file", cfg, "-p", "null_space.joint_target:=[1.0, 2.0]"],
            "'null_space.joint_target' needs 3",
        ),
        ("joint_servo", vec!["--params-file", cfg, "-p", "initial_positions:=[0.0, 0.0]"], "initial_positions"),
        (
            "joint_servo",
            vec!["--params-file", cfg, "-p", "control.natural_frequency:=0.0"],
            "'control.natural_frequency'",
        ),
        (
            "joint_servo",
            vec!["--params-file", cfg, "-p", "plant:=second_order", "-p", "natural_frequency:=-1.0"],
            "'natural_frequency'",
        ),
        ("joint_servo", vec!["--params-file", cfg, "-p", "motor.gear:=2.0"], "'motor.gear'"),
        ("joint_servo", vec!["--params-file", cfg, "-p", "hold_time:=0.08"], "'hold_time' (0.08 s) must be at most"),
        (
            "joint_servo",
            vec![
                "--params-file",
                cfg,
                "-p",
                "task:=tool_axis",
                "-p",
                "control.law:=stiffness",
                "-p",
                "cartesian.stiffness:=[1.0, 1.0, 1.0, 1.0, 1.0, 1.0]",
                "-p",
                "cartesian.damping:=[1.0, 1.0, 1.0, 1.0, 1.0, 1.0]",
            ],
            "not tool_axis",
        ),
        ("joint_servo", vec!["--params-file", cfg, "-p", "motor.ra:=[1.0, 2.0]"], "'motor.ra' needs 1 or 3 values"),
        ("joint_servo", vec!["--params-file", cfg, "-p", "control.law:=magic"], "'control.law'"),
        (
            "joint_servo",
            vec!["--params-file", cfg, "-p", "control.law:=stiffness", "-p", "cartesian.stiffness:=[1.0, 2.0]"],
            "'cartesian.stiffness' needs 6 values",
        ),
        (
            "joint_servo",
            vec![
                "--params-file",
                cfg,
                "-p",
                "control.law:=stiffness",
                "-p",
                "cartesian.stiffness:=[500.0, -1.0, 500.0, 5.0, 5.0, 5.0]",
                "-p",
                "cartesian.damping:=[60.0, 60.0, 60.0, 1.0, 1.0, 1.0]",
            ],
            "impedance stiffness K*",
        ),
        (
            "joint_servo",
            vec!["--params-file", cfg, "-p", "contact.box_stiffness:=[1000.0]", "-p", "contact.box_centers:=[0.0]"],
            "'contact.box_centers' needs 3 values",
        ),
        ("trajectory_generator", vec!["--params-file", cfg, "-p", "robot:=ur5"], "parameter 'robot' must be one of"),
        (
            "kinematic_controller",
            vec!["--params-file", cfg, "-p", "task:=tool_axis"],
            "'tool_axis', of 5 rows, but the chain has 3 joints",
        ),
        ("trajectory_generator", vec!["--params-file", cfg, "-p", "task:=tool_axis"], "of 5 rows, but the chain has 3"),
        ("trajectory_generator", vec!["--params-file", cfg, "-p", "urdf_file:=/no/such.urdf"], "/no/such.urdf"),
        ("manipulability_monitor", vec!["--params-file", bad_yaml.to_str().unwrap()], "not valid YAML"),
        ("manipulability_monitor", vec!["--params-file", "/no/such.yaml"], "cannot read parameter file /no/such.yaml"),
    ] {
        let out = output_within(
            std::process::Command::new(bin(node))
                .arg("--ros-args")
                .args(&args)
                .env("ROS_DOMAIN_ID", domain::START_UP_ERRORS.to_string()),
            10.0,
        );
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{node} {args:?} should exit 2; stderr: {err}");
        assert!(err.contains(expect), "{node} {args:?}: expected '{expect}' in: {err}");
    }
    let out = output_within(
        std::process::Command::new(bin("joint_servo"))
            .args(["--ros-args", "--params-file", cfg])
            .env("ROS_DOMAIN_ID", "999"),
        10.0,
    );
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("ROS_DOMAIN_ID must be 0..=232"));
    // The same with stderr a pipe nobody reads any more (a launcher that went away): still exit
    // 2, not a panic on the failed write of the error (101).
    use std::os::fd::FromRawFd;
    let mut fds = [0; 2];
    // SAFETY: pipe fills two new descriptors; the read end is closed at once and the write end
    // is owned by the OwnedFd that becomes the child's stderr.
    let closed = unsafe {
        assert_eq!(libc::pipe(fds.as_mut_ptr()), 0);
        libc::close(fds[0]);
        std::os::fd::OwnedFd::from_raw_fd(fds[1])
    };
    let status = std::process::Command::new(bin("joint_servo"))
        .args(["--ros-args", "--params-file", cfg])
        .env("ROS_DOMAIN_ID", "999")
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::from(closed))
        .status()
        .unwrap();
    assert_eq!(status.code(), Some(2), "a start-up error with stderr closed");
}

/// Runs a command that should exit by itself; kills it after `seconds` so a test cannot hang.
fn output_within(cmd: &mut std::process::Command, seconds: f64) -> std::process::Output {
    let mut child = cmd.stdout(std::process::Stdio::piped()).stderr(std::process::Stdio::piped()).spawn().unwrap();
    let t = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if t.elapsed().as_secs_f64() > seconds {
            let _ = child.kill();
            break;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    child.wait_with_output().unwrap()
}

/// Every parameter file shipped starts every node it is for (suite.sh gives it to all four) and
/// send_goal (which the docs tell to read the scenario files) with no parameter left unused: an
/// unused parameter is one a node does not take, a misspelt name or one moved elsewhere.
#[test]
fn every_parameter_file_starts_every_node_with_nothing_unused() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let mut files: Vec<std::path::PathBuf> = Vec::new();
    for dir in ["config", "config/scenarios"] {
        files.extend(std::fs::read_dir(root().join(dir)).unwrap().map(|e| e.unwrap().path()));
    }
    files.retain(|f| f.extension().is_some_and(|e| e == "yaml"));
    assert!(files.len() >= 19, "{files:?}");
    let domain = domain::PARAMETER_FILES.to_string();
    for f in &files {
        for node in NODES {
            let out = output_within(
                std::process::Command::new(bin(node))
                    .arg("--list-topics")
                    .args(["--ros-args", "--params-file", f.to_str().unwrap()])
                    .current_dir(root())
                    .env("ROS_DOMAIN_ID", &domain),
                10.0,
            );
            let err = String::from_utf8_lossy(&out.stderr);
            assert!(out.status.success(), "{node} with {}: {err}", f.display());
            assert!(!err.contains("not used"), "{node} with {}: {err}", f.display());
        }
        let out = output_within(
            std::process::Command::new(bin("send_goal"))
                .args(["--timeout", "0.2", "scenario", "--ros-args", "--params-file", f.to_str().unwrap()])
                .current_dir(root())
                .env("ROS_DOMAIN_ID", &domain),
            10.0,
        );
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!err.contains("set but not used"), "send_goal with {}: {err}", f.display());
    }
}
