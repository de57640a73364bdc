//! Test harness: starts the suite's real processes (release binaries) on a private
//! ROS_DOMAIN_ID, runs send_goal, reads its CSV recordings, and stops everything on drop.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use manipulator_core::kinematics::{forward_kinematics, KinematicsData};
use manipulator_core::robots::embedded;
use manipulator_core::seed_examples::{obstacle_geometry, PENETRATION_TOLERANCE};

/// End-to-end tests share two cores: one suite at a time.
pub static SERIAL: Mutex<()> = Mutex::new(());

/// One table of the ROS_DOMAIN_IDs, each declared once with its name, and the list of all of
/// them for the check that no two process tests share one.
macro_rules! domains {
    ($($name:ident = $id:literal,)*) => {
        /// The ROS_DOMAIN_ID of each process test (its suite, judge, recorders and peers): a
        /// test that left a process behind cannot reach the next test's nodes.
        pub mod domain {
            $(pub const $name: u16 = $id;)*
            /// Every entry, name and id.
            pub const ALL: &[(&str, u16)] = &[$((stringify!($name), $id),)*];
        }
    };
}

domains! {
    OBSTACLE_NULLSPACE = 61,
    OBSTACLE_MINNORM = 62,
    SINGULARITY_MANIPULABILITY = 63,
    SINGULARITY_MINNORM = 64,
    VP6242_LINE = 65,
    PANDA_LINE = 66,
    BAD_GOALS = 67,
    REPLAN = 68,
    JOG = 69,
    FORWARD_POSITION = 70,
    LATENCY_BENCH = 71,
    KILL_CONTROLLER = 72,
    KILL_SERVO = 73,
    NETCUT = 74,
    SING_WRIST = 75,
    SING_ELBOW = 76,
    SING_STRETCH = 78,
    MARKER = 79,
    BAG = 80,
    ONEWAY = 81,
    BURST_BENCH = 84,
    IMPEDANCE_PUSH = 89,
    HYBRID_POLISH = 94,
    STIFFNESS_WALL = 96,
    PEG_IN_HOLE = 98,
    SECURE_INTRUDER = 100,
    SECURE_BROKEN_KEYSTORES = 101,
    SECURE_OBSTACLE = 106,
    SECURE_THREADS = 107,
    RECORD_WITHOUT_STATES = 108,
    STOP_CONTINUE = 109,
    PAUSE_15_MS = 110,
    PAUSE_40_MS = 111,
    PAUSE_90_MS = 112,
    SECURE_EARLY_GOAL = 117,
    DOCS_PARAMETERS = 141,
    DOCS_TOPICS = 142,
    JOINT_LIMIT = 143,
    JOG_LIMIT_PANDA = 144,
    JOG_LIMIT_VP6242 = 145,
    FORWARD_VELOCITY = 146,
    JOINT_TRAJECTORY = 147,
    CTRL_C = 148,
    KILL_GENERATOR = 149,
    AS_PRINTED_RADIANS = 150,
    AS_PRINTED_DEGREES = 151,
    AS_PRINTED_SINGULARITY = 152,
    FORWARD_POSITION_POSITION = 153,
    JOINT_SPACE = 154,
    UNSECURED_INTRUDER = 157,
    FORWARD_POSITION_TOOL_AXIS = 158,
    FORWARD_VELOCITY_PAUSED = 159,
    SECURE_FLOOD = 160,
    START_UP_ERRORS = 161,
    SECURE_DENIED = 162,
    SECURE_ROGUE = 205,
    PARAMETER_FILES = 208,
    ZERO_MOMENT = 209,
    IMPEDANCE_FULL = 210,
    IMPEDANCE_MX = 211,
    IMPEDANCE_LOW_SPEED = 212,
    PEG_PASSIVE = 213,
    ADMITTANCE_LIVE = 214,
    FORCE_GAINS_LIVE = 215,
    FORWARD_POSITION_SYNCED = 216,
    FAST_APPROACH = 217,
}

pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).parent().unwrap().to_path_buf()
}

/// The tests' Python: the pinned virtual environment tests/run.sh creates (SUITE_PYTHON), so a
/// package present only on this machine's Python cannot make a test pass.
pub fn python() -> PathBuf {
    let p = std::env::var_os("SUITE_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| root().join("target/test-venv/bin/python3"));
    assert!(
        p.exists(),
        "{} missing: run `bash tests/run.sh` (or `. tests/python_env.sh`) once to create the tests' Python environment",
        p.display()
    );
    p
}

/// A release binary of the suite; `SUITE_BIN_DIR` points at another build (the latency
/// benchmark's before/after comparison runs two builds side by side).
pub fn bin(name: &str) -> PathBuf {
    let dir = std::env::var_os("SUITE_BIN_DIR").map(PathBuf::from).unwrap_or_else(|| root().join("target/release"));
    let p = dir.join(name);
    assert!(p.exists(), "{} is missing: tests/run.sh builds the release binaries first", p.display());
    p
}

pub fn log_dir() -> PathBuf {
    let d = root().join("target/e2e-logs");
    std::fs::create_dir_all(&d).unwrap();
    d
}

pub struct Suite {
    children: Vec<(String, Child)>,
    pub domain: u16,
    pub config: PathBuf,
    tag: String,
    extra: Vec<String>,
    /// Network namespace per node (started with `ip netns exec`); absent: the test's own.
    netns: Vec<(String, String)>,
    /// Environment of the nodes and of send_goal (the SROS2 variables of tests/e2e/security.rs).
    env: Vec<(String, String)>,
    /// The test-owned /clock the nodes and send_goal run on ([`Suite::start_lockstep`]).
    clock: Option<LockstepClock>,
}

pub const NODES: [&str; 4] = ["joint_servo", "kinematic_controller", "trajectory_generator", "manipulability_monitor"];

impl Suite {
    /// Starts the four nodes with `config` (relative to the repository) and extra `--ros-args`.
    pub fn start(tag: &str, config: &str, domain: u16, extra: &[&str]) -> Suite {
        Self::start_in(tag, config, domain, extra, &[])
    }

    /// As [`Self::start`], on a [`LockstepClock`]: every node and send_goal with
    /// `use_sim_time`, so the machine's load changes how long the run takes, not its motion.
    pub fn start_lockstep(tag: &str, config: &str, domain: u16, extra: &[&str]) -> Suite {
        let mut args = vec!["-p", "use_sim_time:=true"];
        args.extend_from_slice(extra);
        let mut s = Self::start(tag, config, domain, &args);
        s.clock = Some(LockstepClock::start(domain));
        s
    }

    /// As [`Self::start_env`] (the SROS2 variables), on a [`LockstepClock`] in the keystore's
    /// `/simulator` enclave.
    pub fn start_env_lockstep(tag: &str, config: &str, domain: u16, env: &[(&str, String)], keystore: &Path) -> Suite {
        let mut s = Self::start_env(tag, config, domain, &["-p", "use_sim_time:=true"], env);
        s.clock = Some(LockstepClock::start_secure(domain, &keystore.join("enclaves/simulator")));
        s
    }

    /// Stops the lockstep clock (after the nodes); what it did. None when the suite runs on
    /// the host's clock.
    pub fn finish_clock(&mut self) -> Option<LockstepReport> {
        self.stop();
        self.clock.as_mut().map(LockstepClock::finish)
    }

    /// The suite's lockstep clock; panics on a suite on the host's clock.
    pub fn clock(&self) -> &LockstepClock {
        self.clock.as_ref().expect("a suite started on the lockstep clock")
    }

    /// Waits `seconds` of the lockstep clock.
    pub fn sleep_clock(&self, seconds: f64) {
        self.clock().wait_until(self.clock().now() + seconds);
    }

    /// As [`Self::start`], with some nodes inside network namespaces: (node, namespace).
    pub fn start_in(tag: &str, config: &str, domain: u16, extra: &[&str], netns: &[(&str, &str)]) -> Suite {
        Self::start_full(tag, config, domain, extra, netns, &[])
    }

    /// As [`Self::start`], with `env` set for the nodes and for this suite's send_goal runs.
    pub fn start_env(tag: &str, config: &str, domain: u16, extra: &[&str], env: &[(&str, String)]) -> Suite {
        Self::start_full(tag, config, domain, extra, &[], env)
    }

    fn start_full(
        tag: &str,
        config: &str,
        domain: u16,
        extra: &[&str],
        netns: &[(&str, &str)],
        env: &[(&str, String)],
    ) -> Suite {
        let config = root().join(config);
        let env = env.iter().map(|(k, v)| (k.to_string(), v.clone())).collect();
        let netns = netns.iter().map(|(n, ns)| (n.to_string(), ns.to_string())).collect();
        let mut s = Suite {
            children: Vec::new(),
            domain,
            config,
            tag: tag.to_string(),
            extra: extra.iter().map(|e| e.to_string()).collect(),
            netns,
            env,
            clock: None,
        };
        // Fresh logs for this run; a restart within the run appends to them.
        for n in NODES {
            let _ = std::fs::remove_file(log_dir().join(format!("{tag}-{n}.log")));
        }
        for n in NODES {
            let child = s.spawn(n);
            s.children.push((n.to_string(), child));
        }
        std::thread::sleep(Duration::from_millis(800));
        s.assert_alive();
        s
    }

    fn spawn(&self, n: &str) -> Child {
        let log = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(log_dir().join(format!("{}-{n}.log", self.tag)))
            .unwrap();
        let mut cmd = match self.netns.iter().find(|(node, _)| node == n) {
            // `ip netns exec` execs the program, so the child's pid is the node's.
            Some((_, ns)) => {
                let mut c = Command::new("ip");
                c.args(["netns", "exec", ns]).arg(bin(n));
                c
            }
            None => Command::new(bin(n)),
        };
        // From the repository's root, where a configuration's relative paths start (urdf_file).
        cmd.current_dir(root())
            .arg("--ros-args")
            .arg("--params-file")
            .arg(&self.config)
            .args(&self.extra)
            .envs(self.env.iter().map(|(k, v)| (k, v)))
            .env("ROS_DOMAIN_ID", self.domain.to_string())
            .stdout(Stdio::null())
            .stderr(log);
        cmd.spawn().unwrap_or_else(|e| panic!("cannot start {n}: {e}"))
    }

    /// Sends `signal` to node `name` and, for SIGKILL, reaps it.
    pub fn signal(&mut self, name: &str, signal: i32) {
        let (_, c) = self.children.iter_mut().find(|(n, _)| n == name).expect("a node of the suite");
        unsafe { libc::kill(c.id() as i32, signal) };
        if signal == libc::SIGKILL {
            let _ = c.wait();
        }
    }

    /// Starts node `name` again (after a kill), with the same parameters.
    pub fn restart(&mut self, name: &str) {
        let child = self.spawn(name);
        let slot = self.children.iter_mut().find(|(n, _)| n == name).expect("a node of the suite");
        slot.1 = child;
    }

    pub fn assert_alive(&mut self) {
        for (n, c) in &mut self.children {
            let status = c.try_wait().unwrap();
            assert!(status.is_none(), "{n} exited early with {status:?}; see target/e2e-logs");
        }
    }

    pub fn pids(&self) -> Vec<u32> {
        self.children.iter().map(|(_, c)| c.id()).collect()
    }

    /// SIGTERM to every node, then wait (at most 3 s) for their shutdown lines.
    pub fn stop(&mut self) {
        for (_, c) in &mut self.children {
            // SIGTERM: the nodes' own shutdown path.
            unsafe { libc::kill(c.id() as i32, libc::SIGTERM) };
        }
        let t = Instant::now();
        for (_, c) in &mut self.children {
            while c.try_wait().ok().flatten().is_none() && t.elapsed() < Duration::from_secs(3) {
                std::thread::sleep(Duration::from_millis(10));
            }
            let _ = c.kill();
            let _ = c.wait();
        }
        self.children.clear();
    }

    /// Starts send_goal with `args` on a thread and returns at once; join for its output.
    pub fn send_goal_background(&self, args: &[&str]) -> std::thread::JoinHandle<std::process::Output> {
        let mut cmd = Command::new(bin("send_goal"));
        cmd.args(args)
            .arg("--quiet")
            .arg("--ros-args")
            .arg("--params-file")
            .arg(&self.config)
            .args(if self.clock.is_some() { &["-p", "use_sim_time:=true"][..] } else { &[] })
            .current_dir(root())
            .env("ROS_DOMAIN_ID", self.domain.to_string());
        std::thread::spawn(move || cmd.output().unwrap())
    }

    /// As [`Self::send_goal_background`], run inside network namespace `ns`.
    pub fn send_goal_background_in(&self, ns: &str, args: &[&str]) -> std::thread::JoinHandle<std::process::Output> {
        let mut cmd = Command::new("ip");
        cmd.args(["netns", "exec", ns])
            .arg(bin("send_goal"))
            .args(args)
            .arg("--quiet")
            .arg("--ros-args")
            .arg("--params-file")
            .arg(&self.config)
            .current_dir(root())
            .env("ROS_DOMAIN_ID", self.domain.to_string());
        std::thread::spawn(move || cmd.output().unwrap())
    }

    /// Runs send_goal with `args` (before --ros-args) against this suite.
    pub fn send_goal(&self, args: &[&str]) -> GoalRun {
        self.send_goal_with(args, &[])
    }

    pub fn send_goal_with(&self, args: &[&str], ros_extra: &[&str]) -> GoalRun {
        let t = Instant::now();
        let out = Command::new(bin("send_goal"))
            .args(args)
            .arg("--quiet")
            .arg("--ros-args")
            .arg("--params-file")
            .arg(&self.config)
            .args(if self.clock.is_some() { &["-p", "use_sim_time:=true"][..] } else { &[] })
            .args(ros_extra)
            .current_dir(root())
            .envs(self.env.iter().map(|(k, v)| (k, v)))
            .env("ROS_DOMAIN_ID", self.domain.to_string())
            .output()
            .unwrap();
        GoalRun {
            code: out.status.code().unwrap_or(-1),
            stdout: String::from_utf8_lossy(&out.stdout).to_string(),
            stderr: String::from_utf8_lossy(&out.stderr).to_string(),
            seconds: t.elapsed().as_secs_f64(),
        }
    }
}

impl Drop for Suite {
    fn drop(&mut self) {
        self.stop();
    }
}

#[derive(Debug)]
pub struct GoalRun {
    pub code: i32,
    pub stdout: String,
    pub stderr: String,
    pub seconds: f64,
}

/// A CSV written by `send_goal --record`: column names and rows.
pub struct Recording {
    pub columns: Vec<String>,
    pub rows: Vec<Vec<f64>>,
}

impl Recording {
    pub fn read(path: &std::path::Path) -> Recording {
        let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let mut lines = text.lines();
        let columns: Vec<String> = lines.next().expect("header").split(',').map(String::from).collect();
        let rows: Vec<Vec<f64>> = lines.map(|l| l.split(',').map(|v| v.parse().unwrap()).collect()).collect();
        assert!(!rows.is_empty(), "{} has no samples", path.display());
        Recording { columns, rows }
    }

    pub fn col(&self, name: &str) -> usize {
        self.columns.iter().position(|c| c == name).unwrap_or_else(|| panic!("no column {name}"))
    }

    /// The tip position of recorded row `row`.
    pub fn tip(&self, row: &[f64]) -> nalgebra::Vector3<f64> {
        nalgebra::Vector3::new(row[self.col("tip_x")], row[self.col("tip_y")], row[self.col("tip_z")])
    }

    /// The tip orientation of row `row` of a [`Judge`]'s recording (columns tip_qx..tip_qw).
    pub fn tip_rotation(&self, row: &[f64]) -> nalgebra::Matrix3<f64> {
        let c = |n: &str| row[self.col(n)];
        let q = nalgebra::Quaternion::new(c("tip_qw"), c("tip_qx"), c("tip_qy"), c("tip_qz"));
        nalgebra::UnitQuaternion::from_quaternion(q).to_rotation_matrix().into_inner()
    }

    /// The row of a [`Judge`]'s recording stamped `stamp` (s), or the last one before it.
    pub fn row_at_stamp(&self, stamp: f64) -> &[f64] {
        let c = self.col("stamp");
        &self.rows[self.rows.partition_point(|r| r[c] <= stamp + 1e-7).saturating_sub(1)]
    }

    /// (stamp, q, q̇) of every row of a [`Judge`]'s recording, in the shape of [`Samples`].
    pub fn samples(&self) -> Vec<(f64, Vec<f64>, Vec<f64>)> {
        let pick = |prefix: &str| -> Vec<usize> {
            self.columns.iter().enumerate().filter(|(_, c)| c.starts_with(prefix)).map(|(i, _)| i).collect()
        };
        let (stamp, q, qd) = (self.col("stamp"), pick("q_"), pick("qd_"));
        let take = |r: &[f64], idx: &[usize]| idx.iter().map(|&i| r[i]).collect();
        self.rows.iter().map(|r| (r[stamp], take(r, &q), take(r, &qd))).collect()
    }

    /// The judge's verdict on the URDF's limits over every row: (largest |q̇|/velocity limit,
    /// largest distance past a position limit).
    pub fn limits_kept(&self) -> (f64, f64) {
        let (speed, past) = (self.col("speed_ratio"), self.col("past_limit"));
        self.rows.iter().fold((0.0f64, 0.0f64), |(s, p), r| (s.max(r[speed]), p.max(r[past])))
    }

    /// The joint positions of every row (columns q_*).
    pub fn q(&self) -> Vec<Vec<f64>> {
        let idx: Vec<usize> =
            self.columns.iter().enumerate().filter(|(_, c)| c.starts_with("q_")).map(|(i, _)| i).collect();
        self.rows.iter().map(|r| idx.iter().map(|&i| r[i]).collect()).collect()
    }
}

/// The independent judge of a run (tests/judge_peer.py, issue 32 item 3): /joint_states
/// recorded through Cyclone DDS, every sample's tip computed by Pinocchio from the robot's URDF;
/// neither RustDDS nor manipulator_core takes part.
pub struct Judge {
    child: Child,
    out: PathBuf,
    /// Where the judge writes /wrench, when it records it ([`Judge::start_with_wrench`]).
    wrench_out: Option<PathBuf>,
}

impl Judge {
    /// Starts recording the joint_states of the arm of `robots/{urdf}.urdf` on `domain` (its tip:
    /// the URDF's last link); returns once the first arrived.
    pub fn start(tag: &str, domain: u16, urdf: &str) -> Judge {
        Judge::start_in(tag, domain, urdf, None)
    }

    /// As [`Judge::start`], inside network namespace `netns` when given.
    pub fn start_in(tag: &str, domain: u16, urdf: &str, netns: Option<&str>) -> Judge {
        Judge::spawn(tag, domain, urdf, netns, &[])
    }

    /// As [`Judge::start`], recording /wrench through Cyclone DDS too (see
    /// [`Judge::finish_with_wrench`]).
    pub fn start_with_wrench(tag: &str, domain: u16, urdf: &str) -> Judge {
        let mut judge = Judge::spawn(tag, domain, urdf, None, &["--wrench".as_ref()]);
        judge.wrench_out = Some(log_dir().join(format!("{tag}-judge-wrench.csv")));
        judge
    }

    /// As [`Judge::start`] for a secured suite: it records through a secured Fast DDS
    /// participant of the keystore's enclave `enclave` (tests/fastdds_secure_peer.cpp).
    pub fn start_secure(tag: &str, domain: u16, urdf: &str, keystore: &Path, enclave: &str) -> Judge {
        let dir = keystore.join("enclaves").join(enclave.trim_start_matches('/'));
        Judge::spawn(tag, domain, urdf, None, &["--fastdds".as_ref(), dir.as_os_str(), enclave.as_ref()])
    }

    fn spawn(tag: &str, domain: u16, urdf: &str, netns: Option<&str>, extra: &[&std::ffi::OsStr]) -> Judge {
        use std::io::BufRead;
        let out = log_dir().join(format!("{tag}-judge.csv"));
        let mut command = match netns {
            Some(ns) => {
                let mut c = Command::new("ip");
                c.args(["netns", "exec", ns]).arg(python());
                c
            }
            None => Command::new(python()),
        };
        let mut child = command
            .arg(root().join("tests/judge_peer.py"))
            .arg(domain.to_string())
            .arg(root().join(format!("robots/{urdf}.urdf")))
            .arg(&out)
            .args(extra)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .spawn()
            .expect("python3 tests/judge_peer.py");
        let mut line = String::new();
        let _ = std::io::BufReader::new(child.stdout.take().unwrap()).read_line(&mut line);
        assert!(line.contains("recording"), "{tag}: the judge did not start recording: {line:?}");
        Judge { child, out, wrench_out: None }
    }

    /// Stops recording; what the judge recorded, with its tips.
    pub fn finish(mut self) -> Recording {
        drop(self.child.stdin.take());
        let status = self.child.wait().unwrap();
        assert!(status.success(), "tests/judge_peer.py: {status}");
        Recording::read(&self.out)
    }

    /// As [`Judge::finish`], with the /wrench samples (columns stamp, fx, fy, fz, tx, ty, tz) of
    /// a judge started with [`Judge::start_with_wrench`].
    pub fn finish_with_wrench(mut self) -> (Recording, Recording) {
        let wrench_out = self.wrench_out.take().expect("a judge started with start_with_wrench");
        let states = self.finish();
        (states, Recording::read(&wrench_out))
    }
}

/// Sets parameters of a running node as `ros2 param set` would (tests/set_parameters.py --stdin:
/// rclpy on Fast DDS, started once, so a change takes milliseconds): each [`Self::set`] sends
/// its assignments in one SetParameters request.
pub struct ParameterSetter {
    child: Child,
    lines: std::io::Lines<std::io::BufReader<std::process::ChildStdout>>,
}

impl ParameterSetter {
    /// Starts the setter for `node` on `domain`; returns once its service answers.
    pub fn start(domain: u16, node: &str) -> ParameterSetter {
        use std::io::BufRead;
        let mut child = Command::new(python())
            .arg(root().join("tests/set_parameters.py"))
            .arg(domain.to_string())
            .arg(node)
            .arg("--stdin")
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .spawn()
            .expect("python3 tests/set_parameters.py");
        let mut lines = std::io::BufReader::new(child.stdout.take().unwrap()).lines();
        let first = lines.next().and_then(|l| l.ok()).unwrap_or_default();
        assert_eq!(first, "ready", "tests/set_parameters.py for {node}");
        ParameterSetter { child, lines }
    }

    /// `NAME:=VALUE` each, in one request: the code (0 all set, 1 one refused, 2 no answer) and
    /// the lines (`NAME: set` or `NAME: refused: REASON`).
    pub fn set(&mut self, assignments: &[&str]) -> (i32, String) {
        use std::io::Write;
        let stdin = self.child.stdin.as_mut().unwrap();
        writeln!(stdin, "{}", assignments.join("\t")).and_then(|_| stdin.flush()).expect("the setter's stdin");
        let mut text = String::new();
        for line in self.lines.by_ref() {
            let line = line.expect("the setter's stdout");
            if let Some(code) = line.strip_prefix("end ") {
                return (code.parse().unwrap_or(-1), text);
            }
            text.push_str(&line);
            text.push('\n');
        }
        panic!("tests/set_parameters.py ended: {text}");
    }
}

impl Drop for ParameterSetter {
    fn drop(&mut self) {
        drop(self.child.stdin.take());
        let _ = self.child.wait();
    }
}

/// The tip of `robots/{urdf}.urdf` (its last link, as the judge takes it) at the joint positions
/// `q` given by name, and its 6×n Jacobian in the base frame (linear rows first), from Pinocchio:
/// an independent check of what manipulator_core computes.
pub fn pinocchio_tip_jacobian(urdf: &str, q: &[(String, f64)]) -> (nalgebra::Vector3<f64>, nalgebra::DMatrix<f64>) {
    const SCRIPT: &str = "import sys, numpy as np, pinocchio as pin
m = pin.buildModelFromUrdf(sys.argv[1]); d = m.createData()
given = dict(a.split('=') for a in sys.argv[2:])
q = np.array([float(given[m.names[i]]) for i in range(1, m.njoints)])
f = m.nframes - 1
pin.computeJointJacobians(m, d, q); pin.framesForwardKinematics(m, d, q)
print(' '.join(repr(float(v)) for v in d.oMf[f].translation))
for row in pin.getFrameJacobian(m, d, f, pin.LOCAL_WORLD_ALIGNED): print(' '.join(repr(float(v)) for v in row))";
    let out = Command::new(python())
        .arg("-c")
        .arg(SCRIPT)
        .arg(root().join(format!("robots/{urdf}.urdf")))
        .args(q.iter().map(|(n, v)| format!("{n}={v:?}")))
        .output()
        .expect("python3 with pinocchio");
    assert!(out.status.success(), "pinocchio: {}", String::from_utf8_lossy(&out.stderr));
    let rows: Vec<Vec<f64>> = String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(|l| l.split(' ').map(|v| v.parse().unwrap()).collect())
        .collect();
    let tip = nalgebra::Vector3::new(rows[0][0], rows[0][1], rows[0][2]);
    let j = nalgebra::DMatrix::from_fn(6, rows[1].len(), |r, c| rows[1 + r][c]);
    (tip, j)
}

/// (time since the recorder started, q, q̇) of every /joint_states sample.
pub type Samples = std::sync::Arc<Mutex<Vec<(f64, Vec<f64>, Vec<f64>)>>>;

/// (receive time in s, NodeStatus code) of every status message a recorder saw.
pub type StatusCodes = std::sync::Arc<Mutex<Vec<(f64, u8)>>>;

/// Records every /joint_states sample and the codes of NodeStatus topic `status_topic` from an
/// independent ros2-client node on a thread, until `stop`; inside network namespace `netns`
/// when given (setns on the recorder's thread, before DDS opens its sockets).
pub fn recorder(
    domain: u16,
    status_topic: &str,
    netns: Option<&str>,
    stop: std::sync::Arc<std::sync::atomic::AtomicBool>,
) -> (Samples, StatusCodes, std::thread::JoinHandle<()>) {
    use manipulator_msgs::manipulator_msgs::NodeStatus;
    use manipulator_msgs::sensor_msgs::JointState;
    use std::sync::atomic::Ordering;
    let samples: Samples = Default::default();
    let codes: std::sync::Arc<Mutex<Vec<(f64, u8)>>> = Default::default();
    let (s2, c2) = (samples.clone(), codes.clone());
    let topic = status_topic.to_string();
    let netns = netns.map(String::from);
    let h = std::thread::spawn(move || {
        if let Some(ns) = netns {
            enter_netns(&ns);
        }
        let ctx = ros2_client::Context::with_options(ros2_client::ContextOptions::new().domain_id(domain)).unwrap();
        let mut node = ctx
            .new_node(ros2_client::NodeName::new("/", "test_recorder").unwrap(), ros2_client::NodeOptions::new())
            .unwrap();
        let qos =
            ros2_client::QosProfile::publisher_default().history(ros2_client::qos::History::KeepLast { depth: 5000 });
        let js = subscribe::<JointState>(&mut node, "joint_states", &qos);
        let st = subscribe::<NodeStatus>(&mut node, &topic, &qos);
        let t0 = epoch();
        while !stop.load(Ordering::SeqCst) {
            while let Ok(Some((m, _))) = js.take() {
                s2.lock().unwrap().push((t0.elapsed().as_secs_f64(), m.position, m.velocity));
            }
            while let Ok(Some((m, _))) = st.take() {
                c2.lock().unwrap().push((t0.elapsed().as_secs_f64(), m.code));
            }
            std::thread::sleep(Duration::from_millis(1));
        }
    });
    (samples, codes, h)
}

/// The one clock of every recorder of a test process, so their samples can be compared in time.
pub fn epoch() -> Instant {
    static EPOCH: std::sync::OnceLock<Instant> = std::sync::OnceLock::new();
    *EPOCH.get_or_init(Instant::now)
}

/// The host time (s since the UNIX epoch: what the nodes stamp their messages with when they
/// are not on /clock) of the time `t` on [`epoch`].
pub fn stamp_of(t: f64) -> f64 {
    let now = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).unwrap().as_secs_f64();
    now - (epoch().elapsed().as_secs_f64() - t)
}

/// (header stamp, q*) of every joint_command the controller sent.
pub type Commands = std::sync::Arc<Mutex<Vec<(f64, Vec<f64>)>>>;

/// Records every `joint_command` (manipulator_msgs/JointReference) on a thread until `stop`,
/// inside network namespace `netns` when given.
pub fn command_recorder(
    domain: u16,
    netns: Option<&str>,
    stop: std::sync::Arc<std::sync::atomic::AtomicBool>,
) -> (Commands, std::thread::JoinHandle<()>) {
    use manipulator_msgs::manipulator_msgs::JointReference;
    let commands: Commands = Default::default();
    let c2 = commands.clone();
    let netns = netns.map(String::from);
    let h = std::thread::spawn(move || {
        if let Some(ns) = netns {
            enter_netns(&ns);
        }
        let ctx = ros2_client::Context::with_options(ros2_client::ContextOptions::new().domain_id(domain)).unwrap();
        let mut node = ctx
            .new_node(
                ros2_client::NodeName::new("/", "test_command_recorder").unwrap(),
                ros2_client::NodeOptions::new(),
            )
            .unwrap();
        // The servo's QoS (suite_ros::qos::stream_qos, best effort): what the servo is sent,
        // not the reliable writer's backlog a reliable reader would be given after a cut.
        let sub =
            subscribe::<JointReference>(&mut node, "joint_command", &ros2_client::QosProfile::subscription_default());
        while !stop.load(std::sync::atomic::Ordering::SeqCst) {
            while let Ok(Some((m, _))) = sub.take() {
                c2.lock().unwrap().push((m.header.stamp.seconds(), m.position));
            }
            std::thread::sleep(Duration::from_millis(1));
        }
    });
    (commands, h)
}

/// Moves the calling thread into network namespace `ns` (made with `ip netns add`).
pub fn enter_netns(ns: &str) {
    use std::os::fd::AsRawFd;
    let f =
        std::fs::File::open(format!("/var/run/netns/{ns}")).unwrap_or_else(|e| panic!("network namespace {ns}: {e}"));
    // SAFETY: setns on a valid namespace file descriptor; affects this thread only.
    let rc = unsafe { libc::setns(f.as_raw_fd(), libc::CLONE_NEWNET) };
    assert_eq!(rc, 0, "setns({ns}): {}", std::io::Error::last_os_error());
}

/// Largest |q̇| of a joint_states sample.
pub fn speed(sample: &(f64, Vec<f64>, Vec<f64>)) -> f64 {
    sample.2.iter().fold(0.0f64, |a, v| a.max(v.abs()))
}

/// Waits until the arm's last measured sample moves faster than 0.01 rad/s (the start of a
/// motion, judged from joint_states rather than from the command's launch), or `timeout` passes.
pub fn wait_until_moving(arm: &Samples, timeout: Duration) {
    let t = Instant::now();
    while arm.lock().unwrap().last().map_or(0.0, speed) < 0.01 && t.elapsed() < timeout {
        std::thread::sleep(Duration::from_millis(2));
    }
}

/// Largest change of any joint between consecutive samples.
pub fn worst_step(samples: &[(f64, Vec<f64>, Vec<f64>)]) -> f64 {
    samples.windows(2).map(|w| manipulator_core::linalg::max_abs_difference(&w[0].1, &w[1].1)).fold(0.0f64, f64::max)
}

/// A subscription of a test participant's `node` to `topic` of the root namespace.
pub fn subscribe<M>(
    node: &mut ros2_client::Node,
    topic: &str,
    qos: &ros2_client::QosProfile,
) -> ros2_client::Subscription<M>
where
    M: manipulator_msgs::RosMessage + serde::de::DeserializeOwned + 'static,
{
    let name = ros2_client::Name::parse(&format!("/{topic}")).unwrap_or_else(|e| panic!("topic {topic}: {e:?}"));
    let t = node.create_topic(&name, M::type_name(), qos).unwrap();
    node.create_subscription::<M>(&t, Some(qos.clone())).unwrap()
}

/// An independent probe of machine stalls: a thread of the test process that sleeps 1 ms at a
/// time and keeps the longest time between two wake-ups. When it sees a gap, the whole machine
/// paused (the suite's nodes cannot cause a stall of the test process).
pub struct StallProbe {
    stop: std::sync::Arc<std::sync::atomic::AtomicBool>,
    worst_us: std::sync::Arc<std::sync::atomic::AtomicU64>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl StallProbe {
    pub fn start() -> StallProbe {
        use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
        let stop = std::sync::Arc::new(AtomicBool::new(false));
        let worst_us = std::sync::Arc::new(AtomicU64::new(0));
        let (s, w) = (stop.clone(), worst_us.clone());
        // From the call, not from the thread's first run: a pause before the thread was first
        // scheduled counts too (the self-test's pause came first once when tests ran beside it).
        let mut last = Instant::now();
        let thread = std::thread::spawn(move || {
            while !s.load(Ordering::Relaxed) {
                std::thread::sleep(Duration::from_millis(1));
                let now = Instant::now();
                w.fetch_max(now.duration_since(last).as_micros() as u64, Ordering::Relaxed);
                last = now;
            }
        });
        StallProbe { stop, worst_us, thread: Some(thread) }
    }

    /// Stops the probe; the longest gap it saw (ms).
    pub fn finish(mut self) -> f64 {
        self.stop.store(true, std::sync::atomic::Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
        self.worst_us.load(std::sync::atomic::Ordering::Relaxed) as f64 / 1e3
    }
}

/// The shortest machine pause, seen by the test's own probe, that lets a real-time test run
/// again (ms): the servo's default hold_time; the suite is built to ride out less.
pub const RERUN_MIN_PAUSE_MS: f64 = 25.0;

/// Runs `test`; when it fails while an independent probe in this process saw a machine pause
/// of at least [`RERUN_MIN_PAUSE_MS`], prints and records the failure and the pause (tests/run.sh
/// counts reruns and fails on more than one), then runs it once more, whose result stands.
pub fn rerun_once_after_a_pause(tag: &str, test: fn()) {
    for attempt in 1..=2 {
        let probe = StallProbe::start();
        let result = std::panic::catch_unwind(test);
        let machine = probe.finish();
        match result {
            Ok(()) => return,
            Err(e) if attempt == 1 && machine >= RERUN_MIN_PAUSE_MS => {
                let first = panic_text(&e);
                note_rerun(
                    tag,
                    &format!("failed while the test's own probe saw a {machine:.0} ms machine pause: {first}"),
                )
            }
            Err(e) => std::panic::resume_unwind(e),
        }
    }
}

/// A panic's message (its first line), for the rerun record.
fn panic_text(e: &Box<dyn std::any::Any + Send>) -> String {
    let text = e.downcast_ref::<String>().map(String::as_str).or_else(|| e.downcast_ref::<&str>().copied());
    text.unwrap_or("(no message)").lines().next().unwrap_or_default().to_string()
}

/// The largest distance of the recorded tip from the segment from its first sample to `end`.
pub fn line_deviation(rec: &Recording, end: &nalgebra::Vector3<f64>) -> f64 {
    let start = rec.tip(&rec.rows[0]);
    let d = end - start;
    rec.rows
        .iter()
        .map(|r| {
            let p = rec.tip(r) - start;
            (p - d * (p.dot(&d) / d.norm_squared()).clamp(0.0, 1.0)).norm()
        })
        .fold(0.0, f64::max)
}

/// Records a rerun in target/e2e-logs/reruns.txt, which tests/run.sh counts in its closing line
/// (a passing test's output is captured, so a printed line would be lost).
pub fn note_rerun(tag: &str, why: &str) {
    use std::io::Write;
    println!("rerun: {tag}: {why}");
    if let Ok(mut f) = std::fs::OpenOptions::new().create(true).append(true).open(log_dir().join(RERUNS_FILE)) {
        let _ = writeln!(f, "{tag}: {why}");
    }
}

/// The reruns' record in [`log_dir`]; the harness's own tests keep theirs apart.
const RERUNS_FILE: &str = if cfg!(test) { "reruns-harness-test.txt" } else { "reruns.txt" };

/// Where a test's send_goal --record CSV goes.
pub fn record_path(tag: &str) -> String {
    log_dir().join(format!("{tag}.csv")).to_string_lossy().to_string()
}

/// The largest measured |q̇ᵢ| over its URDF limit and the largest distance past a position
/// limit, over every sample of `rec` (the servo's reported velocities).
pub fn joint_limits_kept(robot: &str, rec: &Recording) -> (f64, f64) {
    let model = embedded(robot).unwrap();
    let (mut speed, mut past) = (0.0f64, 0.0f64);
    for row in &rec.rows {
        for j in &model.joints {
            let (q, v) = (row[rec.col(&format!("q_{}", j.name))], row[rec.col(&format!("qd_{}", j.name))]);
            speed = speed.max(v.abs() / j.max_velocity);
            past = past.max(q - j.upper).max(j.lower - q);
        }
    }
    (speed, past)
}

/// The largest distance between manipulator_core's tip and Pinocchio's (the judge's columns)
/// over the judge's own samples: the two kinematics compared on the same joint positions, so a
/// sample one recorder lost and the other kept cannot tell them apart.
pub fn core_tip_off_pinocchio(robot: &str, judged: &Recording) -> f64 {
    let model = embedded(robot).unwrap();
    let mut kin = KinematicsData::new(&model);
    let cols: Vec<usize> = model.joints.iter().map(|j| judged.col(&format!("q_{}", j.name))).collect();
    let mut q = vec![0.0; cols.len()];
    let mut worst = 0.0f64;
    for row in &judged.rows {
        for (qi, &c) in q.iter_mut().zip(&cols) {
            *qi = row[c];
        }
        forward_kinematics(&model, &mut kin, &q);
        worst = worst.max((kin.tip.pos - judged.tip(row)).norm());
    }
    worst
}

/// Samples of `rec` with a link of the planar 3R inside the seed's obstacle.
pub fn colliding_samples(rec: &Recording) -> usize {
    let model = embedded("planar3r").unwrap();
    let mut kin = KinematicsData::new(&model);
    rec.q().iter().filter(|q| obstacle_geometry(&model, &mut kin, q).0 > PENETRATION_TOLERANCE).count()
}

/// A fresh keystore for `tag` (certificates valid for `days`).
pub fn keystore(tag: &str, days: u32) -> PathBuf {
    let dir = log_dir().join(format!("{tag}-keystore"));
    let _ = std::fs::remove_dir_all(&dir);
    let out = Command::new("bash")
        .arg(root().join("launch_scripts/keystore.sh"))
        .arg(&dir)
        .arg(days.to_string())
        .output()
        .unwrap();
    assert!(out.status.success(), "keystore.sh: {}", String::from_utf8_lossy(&out.stderr));
    dir
}

/// The SROS2 environment for a suite secured by `keystore` under `strategy`.
pub fn secure_env(keystore: &Path, strategy: &str) -> Vec<(&'static str, String)> {
    vec![
        ("ROS_SECURITY_ENABLE", "true".into()),
        ("ROS_SECURITY_STRATEGY", strategy.into()),
        ("ROS_SECURITY_KEYSTORE", keystore.display().to_string()),
    ]
}

#[cfg(test)]
mod domain_tests {
    use super::*;

    #[test]
    fn every_process_test_has_its_own_domain() {
        let mut seen = std::collections::BTreeMap::new();
        for &(name, id) in domain::ALL {
            assert!(id <= 232, "{name}: ROS_DOMAIN_ID {id} is past 232");
            if let Some(other) = seen.insert(id, name) {
                panic!("{name} and {other} share ROS_DOMAIN_ID {id}");
            }
        }
    }

    /// The usual ways of writing a domain id by hand; each test takes its id from the table.
    #[test]
    fn no_test_writes_its_domain_by_hand() {
        let literal = |line: &str| {
            let digits_after = |key: &str| {
                line.split(key)
                    .skip(1)
                    .any(|rest| rest.trim_start_matches(['"', ' ']).starts_with(|c: char| c.is_ascii_digit()))
            };
            ["ROS_DOMAIN_ID\",", "domain_id(", "let domain =", "recorder("].into_iter().any(digits_after)
        };
        let mut files: Vec<PathBuf> =
            std::fs::read_dir(root().join("tests")).unwrap().map(|e| e.unwrap().path()).collect();
        files.extend(std::fs::read_dir(root().join("tests/e2e")).unwrap().map(|e| e.unwrap().path()));
        let mut found = Vec::new();
        for f in files.iter().filter(|f| f.extension().is_some_and(|e| e == "rs")) {
            for (k, line) in std::fs::read_to_string(f).unwrap().lines().enumerate() {
                if literal(line) && !line.contains("999") {
                    found.push(format!("{}:{}: {}", f.display(), k + 1, line.trim()));
                }
            }
        }
        assert!(found.is_empty(), "domain ids written by hand:\n{}", found.join("\n"));
    }
}

#[cfg(test)]
mod rerun_tests {
    use super::*;
    use std::sync::atomic::{AtomicU32, Ordering};

    static CALLS: AtomicU32 = AtomicU32::new(0);

    /// Stops this whole process for about 60 ms (a helper sends SIGCONT), as a machine pause.
    fn machine_pause() {
        let pid = std::process::id();
        let mut helper = Command::new("sh").args(["-c", &format!("sleep 0.06; kill -CONT {pid}")]).spawn().unwrap();
        unsafe { libc::raise(libc::SIGSTOP) };
        let _ = helper.wait();
    }

    fn fails_once_during_a_pause() {
        if CALLS.fetch_add(1, Ordering::SeqCst) == 0 {
            machine_pause();
            panic!("the first attempt's own failure");
        }
    }

    fn fails_without_a_pause() {
        panic!("a failure with no pause");
    }

    #[test]
    fn a_failure_during_a_pause_runs_once_more_and_is_recorded_with_its_message() {
        let file = log_dir().join(RERUNS_FILE);
        let _ = std::fs::remove_file(&file);
        rerun_once_after_a_pause("harness_self_test", fails_once_during_a_pause);
        assert_eq!(CALLS.load(Ordering::SeqCst), 2, "run once more after the failure");
        let record = std::fs::read_to_string(&file).unwrap();
        assert!(record.contains("harness_self_test: failed while the test's own probe saw a"), "{record}");
        assert!(record.contains("the first attempt's own failure"), "{record}");
        // A failure without a pause of the machine stands.
        let r = std::panic::catch_unwind(|| rerun_once_after_a_pause("harness_self_test", fails_without_a_pause));
        assert!(r.is_err(), "a failure with no machine pause must not be rerun");
        assert_eq!(std::fs::read_to_string(&file).unwrap().lines().count(), 1, "no second record");
    }
}

/// A /clock this test owns, stepped in lockstep with the suite's 1 kHz loop, so that a loaded
/// machine slows a run down but cannot change it (issue 32 item 1). Each step publishes the
/// next millisecond and waits until the servo has published joint_states stamped with it, and
/// so has each loop stream that published at the step before (the controller's joint_command,
/// the generator's references): a node starved by the machine holds the clock instead of
/// missing cycles. What is left to chance is the order of the nodes within one step.
pub struct LockstepClock {
    stop: std::sync::Arc<std::sync::atomic::AtomicBool>,
    /// The last time published (ns), for tests that act at clock times.
    now_ns: std::sync::Arc<std::sync::atomic::AtomicI64>,
    thread: Option<std::thread::JoinHandle<LockstepReport>>,
}

/// What a [`LockstepClock`] did.
#[derive(Debug, Clone, Copy, Default)]
pub struct LockstepReport {
    pub steps: u64,
    /// Steps the servo did not answer within [`LOCKSTEP_SERVO_WAIT`] (the clock went on).
    pub servo_timeouts: u64,
    /// Times a stream that was publishing every step stopped (the end of a motion, or a late
    /// node given up on after [`LOCKSTEP_STREAM_WAIT`]).
    pub streams_stopped: u64,
    /// Clock time reached (s).
    pub clock: f64,
    /// Wall time per clock time over the run.
    pub slowdown: f64,
}

/// The clock's first time (s): far from zero, which rclcpp reads as "no /clock yet".
pub const LOCKSTEP_START: f64 = 100.0;
/// Longest wait for the servo's joint_states of a step before the clock goes on anyway.
pub const LOCKSTEP_SERVO_WAIT: Duration = Duration::from_secs(2);
/// Longest wait for a stream that published at the previous step.
pub const LOCKSTEP_STREAM_WAIT: Duration = Duration::from_millis(30);

impl LockstepClock {
    pub fn start(domain: u16) -> LockstepClock {
        Self::start_with(ros2_client::ContextOptions::new().domain_id(domain))
    }

    /// As [`Self::start`], a participant of the DDS Security enclave at `enclave_dir` (the
    /// keystore's `/simulator`).
    pub fn start_secure(domain: u16, enclave_dir: &Path) -> LockstepClock {
        let opts = ros2_client::ContextOptions::new().domain_id(domain).enable_security(enclave_dir, String::new());
        Self::start_with(opts)
    }

    fn start_with(opts: ros2_client::ContextOptions) -> LockstepClock {
        use std::sync::atomic::{AtomicBool, AtomicI64};
        let stop = std::sync::Arc::new(AtomicBool::new(false));
        let now_ns = std::sync::Arc::new(AtomicI64::new((LOCKSTEP_START * 1e9) as i64));
        let (s, n) = (stop.clone(), now_ns.clone());
        let thread = std::thread::spawn(move || lockstep(opts, &s, &n));
        LockstepClock { stop, now_ns, thread: Some(thread) }
    }

    /// The last time published (s).
    pub fn now(&self) -> f64 {
        self.now_ns.load(std::sync::atomic::Ordering::SeqCst) as f64 * 1e-9
    }

    /// Waits until the clock has published `t` (s); panics when the clock makes no progress for
    /// twice [`LOCKSTEP_SERVO_WAIT`] (it has stopped).
    pub fn wait_until(&self, t: f64) {
        let (mut last, mut since) = (self.now(), Instant::now());
        while self.now() < t - 1e-10 {
            std::thread::sleep(Duration::from_micros(100));
            if self.now() > last {
                (last, since) = (self.now(), Instant::now());
            }
            assert!(since.elapsed() < LOCKSTEP_SERVO_WAIT * 2, "the lockstep clock stopped at {last} s, before {t} s");
        }
    }

    /// Stops the clock; what it did.
    pub fn finish(&mut self) -> LockstepReport {
        self.stop.store(true, std::sync::atomic::Ordering::SeqCst);
        self.thread.take().map(|t| t.join().expect("the lockstep clock panicked")).unwrap_or_default()
    }
}

impl Drop for LockstepClock {
    fn drop(&mut self) {
        self.finish();
    }
}

/// Newest header stamp (ns) of what has arrived on `sub`.
fn newest_stamp<M>(sub: &ros2_client::Subscription<M>, stamp: impl Fn(&M) -> i64, newest: &mut i64)
where
    M: serde::de::DeserializeOwned + 'static,
{
    while let Ok(Some((m, _))) = sub.take() {
        *newest = (*newest).max(stamp(&m));
    }
}

fn ns_of(t: &manipulator_msgs::builtin_interfaces::Time) -> i64 {
    t.sec as i64 * 1_000_000_000 + t.nanosec as i64
}

fn lockstep(
    opts: ros2_client::ContextOptions,
    stop: &std::sync::atomic::AtomicBool,
    now_ns: &std::sync::atomic::AtomicI64,
) -> LockstepReport {
    use manipulator_msgs::builtin_interfaces::Time;
    use manipulator_msgs::manipulator_msgs::{CartesianReference, JointReference};
    use manipulator_msgs::sensor_msgs::JointState;
    use std::sync::atomic::Ordering;
    let ctx = ros2_client::Context::with_options(opts).expect("the lockstep clock's participant");
    let mut node = ctx
        .new_node(ros2_client::NodeName::new("/", "test_lockstep_clock").unwrap(), ros2_client::NodeOptions::new())
        .unwrap();
    // rosgraph_msgs/Clock's only field is a Time: its CDR is a Time's.
    let qos = ros2_client::QosProfile::publisher_default().history(ros2_client::qos::History::KeepLast { depth: 1 });
    let topic = node
        .create_topic(
            &ros2_client::Name::new("/", "clock").unwrap(),
            ros2_client::MessageTypeName::new("rosgraph_msgs", "Clock"),
            &qos,
        )
        .unwrap();
    let clock = node.create_publisher::<Time>(&topic, Some(qos)).unwrap();
    // Reliable (the streams' writers are): a sample lost on the way would hold a step for
    // LOCKSTEP_SERVO_WAIT.
    let sub_qos =
        ros2_client::QosProfile::publisher_default().history(ros2_client::qos::History::KeepLast { depth: 100 });
    let states = subscribe::<JointState>(&mut node, "joint_states", &sub_qos);
    let commands = subscribe::<JointReference>(&mut node, "joint_command", &sub_qos);
    let cartesian = subscribe::<CartesianReference>(&mut node, "reference/cartesian", &sub_qos);
    let joint_refs = subscribe::<JointReference>(&mut node, "reference/joint", &sub_qos);
    let (mut servo, mut streams) = (i64::MIN, [i64::MIN; 3]);
    let mut report = LockstepReport::default();
    let period = 1_000_000i64;
    let mut t = (LOCKSTEP_START * 1e9) as i64;
    let started = Instant::now();
    // Until this reader hears the servo (discovery, start-up), the clock runs free at a fifth
    // of real time: the servo runs one cycle per new time, so a repeated time could pass
    // unheard while the reader was still being matched, and then never come again.
    while !stop.load(Ordering::SeqCst) && servo < t {
        t += period;
        let _ = clock.publish(suite_ros::clock::time_of_nanos(t));
        now_ns.store(t, Ordering::SeqCst);
        std::thread::sleep(Duration::from_millis(5));
        newest_stamp(&states, |m| ns_of(&m.header.stamp), &mut servo);
    }
    let first_answer = Instant::now();
    while !stop.load(Ordering::SeqCst) {
        t += period;
        let _ = clock.publish(suite_ros::clock::time_of_nanos(t));
        now_ns.store(t, Ordering::SeqCst);
        report.steps += 1;
        let active: Vec<bool> = streams.iter().map(|&s| s >= t - period).collect();
        let step_start = Instant::now();
        loop {
            newest_stamp(&states, |m| ns_of(&m.header.stamp), &mut servo);
            newest_stamp(&commands, |m| ns_of(&m.header.stamp), &mut streams[0]);
            newest_stamp(&cartesian, |m| ns_of(&m.header.stamp), &mut streams[1]);
            newest_stamp(&joint_refs, |m| ns_of(&m.header.stamp), &mut streams[2]);
            let waited = step_start.elapsed();
            let streams_done = streams.iter().zip(&active).all(|(&s, &a)| !a || s >= t);
            if servo >= t && (streams_done || waited >= LOCKSTEP_STREAM_WAIT) {
                report.streams_stopped += (!streams_done) as u64;
                break;
            }
            if stop.load(Ordering::SeqCst) {
                break;
            }
            if waited >= LOCKSTEP_SERVO_WAIT {
                report.servo_timeouts += 1;
                break;
            }
            std::thread::sleep(Duration::from_micros(50));
        }
    }
    report.clock = t as f64 * 1e-9;
    let clock_run = (report.steps as f64 * 1e-3).max(1e-3);
    report.slowdown = first_answer.elapsed().as_secs_f64() / clock_run;
    log_lockstep(&report, first_answer.duration_since(started));
    report
}

fn log_lockstep(r: &LockstepReport, first: Duration) {
    println!(
        "lockstep clock: {} steps to {:.3} s, servo first answered after {:.2} s, {:.2} s of wall time per s of clock, {} servo timeouts, {} streams stopped",
        r.steps,
        r.clock,
        first.as_secs_f64(),
        r.slowdown,
        r.servo_timeouts,
        r.streams_stopped
    );
}
