//! Test harness: starts the suite's real processes (release binaries) on a private
//! ROS_DOMAIN_ID, runs send_goal, reads its CSV recordings, and stops everything on drop.

use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// End-to-end tests share two cores: one suite at a time.
pub static SERIAL: Mutex<()> = Mutex::new(());

pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).parent().unwrap().to_path_buf()
}

pub fn bin(name: &str) -> PathBuf {
    let p = root().join("target/release").join(name);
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
}

pub const NODES: [&str; 4] = ["joint_servo", "kinematic_controller", "trajectory_generator", "manipulability_monitor"];

impl Suite {
    /// Starts the four nodes with `config` (relative to the repository) and extra `--ros-args`.
    pub fn start(tag: &str, config: &str, domain: u16, extra: &[&str]) -> Suite {
        let config = root().join(config);
        let mut s = Suite { children: Vec::new(), domain, config, tag: tag.to_string(), extra: extra.iter().map(|e| e.to_string()).collect() };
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
        let log = std::fs::OpenOptions::new().create(true).append(true).open(log_dir().join(format!("{}-{n}.log", self.tag))).unwrap();
        let mut cmd = Command::new(bin(n));
        cmd.arg("--ros-args").arg("--params-file").arg(&self.config).args(&self.extra).env("ROS_DOMAIN_ID", self.domain.to_string()).stdout(Stdio::null()).stderr(log);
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
    }

    /// Starts send_goal with `args` on a thread and returns at once; join for its output.
    pub fn send_goal_background(&self, args: &[&str]) -> std::thread::JoinHandle<std::process::Output> {
        let mut cmd = Command::new(bin("send_goal"));
        cmd.args(args).arg("--quiet").arg("--ros-args").arg("--params-file").arg(&self.config).env("ROS_DOMAIN_ID", self.domain.to_string());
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
            .args(ros_extra)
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

    /// The joint positions of every row (columns q_*).
    pub fn q(&self) -> Vec<Vec<f64>> {
        let idx: Vec<usize> = self.columns.iter().enumerate().filter(|(_, c)| c.starts_with("q_")).map(|(i, _)| i).collect();
        self.rows.iter().map(|r| idx.iter().map(|&i| r[i]).collect()).collect()
    }
}
