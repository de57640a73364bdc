//! Latency benchmark of the running chain (not a timed test): the suite at 1 kHz on the planar
//! 3R for `--seconds` (default 60) with Cartesian goals back to back, measuring for every joint
//! reference the controller sends the time from the start of the generator cycle that sampled
//! the Cartesian reference it was derived from (the reference's stamp) to the command leaving
//! the controller (JointReference.header.stamp − reference_stamp, one host clock).
//! Beside it, in the same run, a bare ros2-client ping-pong between two participants.
//! Also reports each node's missed cycles (from its shutdown line) and resident memory.
//! `--load N` runs N busy processes (a shell loop each) beside the chain for the whole run;
//! `--realtime` starts the nodes with their real-time settings (SCHED_FIFO priority 80 for the
//! loop, memory locked); `launch_scripts/latency_load.sh` alternates the two under load.
//! `--secure` runs the chain secured (SROS2, a fresh keystore of launch_scripts/keystore.sh,
//! Enforce; the goals and this probe in the /operator enclave).
//!
//!   cargo bench -p suite_tests --bench latency -- --seconds 60 [--load 2] [--realtime] [--secure]

use std::time::{Duration, Instant};

use manipulator_msgs::builtin_interfaces::Time;
use manipulator_msgs::manipulator_msgs::JointReference;
use manipulator_msgs::std_msgs::Header;
use manipulator_msgs::RosMessage;
use ros2_client::{Context, ContextOptions, Name, NodeName, NodeOptions, QosProfile};
use suite_tests::*;

fn percentiles(mut v: Vec<f64>) -> (f64, f64, f64, usize) {
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let at = |p: f64| v[((v.len() as f64 - 1.0) * p).round() as usize];
    (at(0.5), at(0.99), *v.last().unwrap(), v.len())
}

fn node(domain: u16, name: &str, enclave: Option<&std::path::Path>) -> (Context, ros2_client::Node) {
    let mut opts = ContextOptions::new().domain_id(domain);
    if let Some(dir) = enclave {
        opts = opts.enable_security(dir, String::new());
    }
    let ctx = Context::with_options(opts).unwrap();
    let node = ctx.new_node(NodeName::new("/", name).unwrap(), NodeOptions::new()).unwrap();
    (ctx, node)
}

/// Ping-pong between two participants: one-way latency taken as half the round trip.
fn ping_pong(domain: u16, seconds: f64) -> Vec<f64> {
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let s2 = stop.clone();
    let qos = QosProfile::subscription_default();
    let pong = std::thread::spawn(move || {
        let (_c, mut n) = node(domain, "pong", None);
        let t_in = n.create_topic(&Name::new("/", "ping").unwrap(), Header::type_name(), &qos).unwrap();
        let t_out = n.create_topic(&Name::new("/", "pong").unwrap(), Header::type_name(), &qos).unwrap();
        let sub = n.create_subscription::<Header>(&t_in, None).unwrap();
        let pb = n.create_publisher::<Header>(&t_out, None).unwrap();
        while !s2.load(std::sync::atomic::Ordering::SeqCst) {
            while let Ok(Some((m, _))) = sub.take() {
                let _ = pb.publish(m);
            }
            std::thread::sleep(Duration::from_micros(50));
        }
    });
    let (_c, mut n) = node(domain, "ping", None);
    let t_out = n
        .create_topic(&Name::new("/", "ping").unwrap(), Header::type_name(), &QosProfile::subscription_default())
        .unwrap();
    let t_in = n
        .create_topic(&Name::new("/", "pong").unwrap(), Header::type_name(), &QosProfile::subscription_default())
        .unwrap();
    let pb = n.create_publisher::<Header>(&t_out, None).unwrap();
    let sub = n.create_subscription::<Header>(&t_in, None).unwrap();
    std::thread::sleep(Duration::from_secs(2)); // discovery
    let mut out = Vec::new();
    let t0 = Instant::now();
    let mut next = Instant::now();
    while t0.elapsed().as_secs_f64() < seconds {
        let _ = pb.publish(Header { stamp: Time::now(), frame_id: String::new() });
        next += Duration::from_millis(1);
        while Instant::now() < next {
            while let Ok(Some((m, _))) = sub.take() {
                out.push((Time::now().seconds() - m.stamp.seconds()) / 2.0);
            }
            std::thread::sleep(Duration::from_micros(50));
        }
    }
    stop.store(true, std::sync::atomic::Ordering::SeqCst);
    let _ = pong.join();
    out
}

fn rss_kb(pid: u32) -> Option<u64> {
    let s = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    s.lines().find(|l| l.starts_with("VmRSS:"))?.split_whitespace().nth(1)?.parse().ok()
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let seconds: f64 = args
        .iter()
        .position(|a| a == "--seconds")
        .and_then(|i| args.get(i + 1))
        .and_then(|s| s.parse().ok())
        .unwrap_or(60.0);
    let load: usize =
        args.iter().position(|a| a == "--load").and_then(|i| args.get(i + 1)).and_then(|s| s.parse().ok()).unwrap_or(0);
    let realtime = args.iter().any(|a| a == "--realtime");
    let secure = args.iter().any(|a| a == "--secure");
    let domain = domain::LATENCY_BENCH;
    println!(
        "latency benchmark: {seconds} s at 1 kHz on the planar 3R, ROS_DOMAIN_ID {domain}, {load} busy processes beside it, real-time settings {}, security {}",
        if realtime { "on" } else { "off" },
        if secure { "on (SROS2, Enforce)" } else { "off" }
    );
    let keystore = secure.then(|| suite_tests::keystore("latency", 3650));
    let env = keystore.as_deref().map(|k| secure_env(k, "Enforce")).unwrap_or_default();
    let operator = keystore.as_ref().map(|k| k.join("enclaves/operator"));
    // The load: busy shell loops, in their own process group so that all of them stop with us.
    let busy: Vec<std::process::Child> = (0..load)
        .map(|_| {
            use std::os::unix::process::CommandExt;
            std::process::Command::new("sh").args(["-c", "while :; do :; done"]).process_group(0).spawn().unwrap()
        })
        .collect();
    let rt_args: &[&str] = if realtime { &["-p", "realtime_priority:=80.0", "-p", "lock_memory:=true"] } else { &[] };
    let mut suite = Suite::start_env("latency", "config/planar3r.yaml", domain, rt_args, &env);
    let goal_env: Vec<(String, String)> = env.iter().map(|(k, v)| (k.to_string(), v.clone())).collect();
    let goal_enclave: &[&str] = if secure { &["--enclave", "/operator"] } else { &[] };
    let pids = suite.pids();

    // Goals back to back between two points, 2 s each, for the whole run.
    let cfg = suite.config.clone();
    let driver = std::thread::spawn(move || {
        let t0 = Instant::now();
        let mut k = 0;
        while t0.elapsed().as_secs_f64() < seconds {
            let y = if k % 2 == 0 { "0.8" } else { "1.3" };
            let _ = std::process::Command::new(bin("send_goal"))
                .args(["pose", "1.4", y, "0", "--duration", "2", "--quiet", "--ros-args", "--params-file"])
                .arg(&cfg)
                .args(goal_enclave)
                .envs(goal_env.iter().map(|(k, v)| (k, v)))
                .env("ROS_DOMAIN_ID", domain.to_string())
                .output();
            k += 1;
        }
        k
    });

    let (_c, mut n) = node(domain, "latency_probe", operator.as_deref());
    let topic = n
        .create_topic(
            &Name::new("/", "joint_command").unwrap(),
            JointReference::type_name(),
            &QosProfile::subscription_default(),
        )
        .unwrap();
    let sub = n
        .create_subscription::<JointReference>(
            &topic,
            Some(QosProfile::publisher_default().history(ros2_client::qos::History::KeepLast { depth: 5000 })),
        )
        .unwrap();
    let mut lat = Vec::new();
    let mut seen = std::collections::HashSet::new();
    // Baseline of the machine itself: a bare 1 kHz absolute-deadline sleep loop in this process.
    let baseline = std::thread::spawn(move || {
        // The nodes' own pacing, with nothing else in the cycle.
        let mut pacer = suite_ros::node::Pacer::new(1000.0);
        let t0 = Instant::now();
        while t0.elapsed().as_secs_f64() < seconds {
            pacer.wait();
        }
        (pacer.cycles, pacer.missed)
    });
    let mut rss_peak = vec![0u64; pids.len()];
    let t0 = Instant::now();
    while t0.elapsed().as_secs_f64() < seconds {
        while let Ok(Some((m, _))) = sub.take() {
            // The first joint reference derived from each reference sample (the controller
            // reuses a sample until a newer one arrives; those reuses are not new latencies).
            if m.reference_stamp != Time::default() && seen.insert((m.reference_stamp.sec, m.reference_stamp.nanosec)) {
                lat.push(m.header.stamp.seconds() - m.reference_stamp.seconds());
            }
        }
        for (i, pid) in pids.iter().enumerate() {
            rss_peak[i] = rss_peak[i].max(rss_kb(*pid).unwrap_or(0));
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    let goals = driver.join().unwrap();
    suite.stop();
    for mut b in busy {
        let _ = b.kill();
        let _ = b.wait();
    }
    println!("goals sent: {goals}");
    if lat.is_empty() {
        println!("no joint references derived from a Cartesian reference were received");
        std::process::exit(1);
    }
    let (p50, p99, max, count) = percentiles(lat);
    println!("generator -> controller (reference sample to derived joint reference): p50 {:.3} ms, p99 {:.3} ms, max {:.3} ms over {count} samples", p50 * 1e3, p99 * 1e3, max * 1e3);
    for (name, kb) in NODES.iter().zip(&rss_peak) {
        println!("  {name}: peak resident memory {:.1} MB", *kb as f64 / 1024.0);
    }
    for name in NODES {
        let log = std::fs::read_to_string(log_dir().join(format!("latency-{name}.log"))).unwrap_or_default();
        if let Some(line) = log.lines().find(|l| l.contains("stopped after")) {
            let words: Vec<&str> = line.split_whitespace().collect();
            let cycles: f64 =
                words.iter().position(|w| *w == "after").and_then(|i| words[i + 1].parse().ok()).unwrap_or(0.0);
            let missed: f64 = words
                .iter()
                .position(|w| w.starts_with("missed"))
                .and_then(|i| words[i - 1].parse().ok())
                .unwrap_or(0.0);
            println!("  {name}: {missed} of {cycles} cycles missed ({:.3} %)", 100.0 * missed / cycles.max(1.0));
        }
    }
    let (bc, bm) = baseline.join().unwrap();
    println!(
        "  baseline: a bare 1 kHz sleep loop on this machine missed {bm} of {bc} cycles ({:.3} %)",
        100.0 * bm as f64 / bc.max(1) as f64
    );
    let pp = ping_pong(domain + 1, seconds.min(20.0));
    let (p50, p99, max, count) = percentiles(pp);
    println!("bare ros2-client ping-pong, one way (half the round trip): p50 {:.3} ms, p99 {:.3} ms, max {:.3} ms over {count} samples", p50 * 1e3, p99 * 1e3, max * 1e3);
}
