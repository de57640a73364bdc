//! SROS2 (issue 14): the suite secured by a keystore of launch_scripts/keystore.sh, its nodes
//! real processes, an unsecured Eclipse Cyclone DDS peer beside it (tests/intruder_peer.py).
//! What the arm did is judged from a secured Fast DDS participant's recording in the /operator
//! enclave (Judge::start_secure, Pinocchio), not through the suite's own DDS.

use std::path::Path;
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use manipulator_msgs::geometry_msgs::Twist;
use manipulator_msgs::sensor_msgs::JointState;
use manipulator_msgs::RosMessage;
use suite_tests::*;

/// What a listener received: (receipt time, positions) per /joint_states sample.
type Heard = Arc<Mutex<Vec<(Instant, Vec<f64>)>>>;

/// Every /joint_states sample a secured participant of enclave `enclave` receives, as
/// (receipt time, positions), until `stop`.
fn secured_listener(
    domain: u16,
    keystore: &Path,
    enclave: &str,
    stop: Arc<AtomicBool>,
) -> (Heard, std::thread::JoinHandle<()>) {
    let seen: Heard = Default::default();
    let (seen2, dir) = (seen.clone(), keystore.join("enclaves").join(enclave.trim_start_matches('/')));
    let h = std::thread::spawn(move || {
        let opts = ros2_client::ContextOptions::new().domain_id(domain).enable_security(&dir, String::new());
        let ctx = ros2_client::Context::with_options(opts).expect("a secured test participant");
        let mut node = ctx
            .new_node(ros2_client::NodeName::new("/", "security_check").unwrap(), ros2_client::NodeOptions::new())
            .unwrap();
        let sub = subscribe::<JointState>(&mut node, "joint_states", &ros2_client::QosProfile::publisher_default());
        while !stop.load(Ordering::SeqCst) {
            while let Ok(Some((m, _))) = sub.take() {
                seen2.lock().unwrap().push((Instant::now(), m.position));
            }
            std::thread::sleep(Duration::from_millis(1));
        }
    });
    (seen, h)
}

/// A secured planar 3R suite (Enforce) on `domain` with a fresh keystore, and its independent
/// judge: a secured Fast DDS participant in /operator recording /joint_states (Pinocchio's tips).
struct SecuredArm {
    suite: Suite,
    keystore: std::path::PathBuf,
    judge: Judge,
}

impl SecuredArm {
    fn start(tag: &str, domain: u16) -> SecuredArm {
        let keystore = keystore(tag, 30);
        let suite = Suite::start_env(tag, "config/planar3r.yaml", domain, &[], &secure_env(&keystore, "Enforce"));
        let judge = Judge::start_secure(tag, domain, "planar3r", &keystore, "/operator");
        SecuredArm { suite, keystore, judge }
    }

    /// Stops the judge; the suite must still be running. What the judge recorded.
    fn finish(mut self) -> Recording {
        let recording = self.judge.finish();
        self.suite.assert_alive();
        recording
    }
}

/// The host time now (s since the UNIX epoch), as the nodes stamp their joint_states.
fn host_now() -> f64 {
    stamp_of(epoch().elapsed().as_secs_f64())
}

/// Of the samples (time, q) from `from` on (before `to`, if given): how many, and the largest
/// change of any joint from the first of them.
fn largest_change<T: PartialOrd + Copy>(
    samples: impl IntoIterator<Item = (T, Vec<f64>)>,
    from: T,
    to: Option<T>,
) -> (usize, f64) {
    let during: Vec<Vec<f64>> =
        samples.into_iter().filter(|(t, _)| *t >= from && to.is_none_or(|to| *t < to)).map(|s| s.1).collect();
    let moved = during
        .iter()
        .map(|q| q.iter().zip(during[0].iter()).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max))
        .fold(0.0, f64::max);
    (during.len(), moved)
}

/// The judge's samples as (stamp, q).
fn judged(rec: &Recording) -> Vec<(f64, Vec<f64>)> {
    rec.samples().into_iter().map(|(t, q, _)| (t, q)).collect()
}

/// Runs tests/intruder_peer.py (an unsecured Cyclone DDS participant) on `domain` for `seconds`.
fn intruder(domain: u16, seconds: f64) -> std::process::Output {
    Command::new(python())
        .arg(root().join("tests/intruder_peer.py"))
        .arg(domain.to_string())
        .arg(seconds.to_string())
        .stderr(Stdio::piped())
        .output()
        .unwrap()
}

#[test]
fn an_unsecured_peer_moves_nothing_and_hears_nothing() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let domain = domain::SECURE_INTRUDER;
    let arm = SecuredArm::start("secure_intruder", domain);
    let start = host_now();
    let out = intruder(domain, 4.0);
    std::thread::sleep(Duration::from_millis(1000)); // what a goal taken at the end would do
    let (samples, moved) = largest_change(judged(&arm.finish()), start, None);
    let text = String::from_utf8_lossy(&out.stdout).to_string();
    assert!(out.status.success(), "intruder_peer.py: {}{}", text, String::from_utf8_lossy(&out.stderr));
    println!(
        "{text}secured judge: {samples} joint_states during and after the intrusion, largest change {moved:.2e} rad"
    );
    // The secured judge kept hearing the servo (so "nothing moved" is measured, not assumed):
    // 5 s at 1 kHz, at least half of it.
    assert!(samples > 2500, "the secured judge heard only {samples} samples");
    // The goal would move joints by 0.4 rad, the command by 0.05 rad; the DC-motor plant at rest
    // drifts by µrad; the bound is 1e-4 rad, what tests/rclpy_peer.py uses for "moves nothing".
    assert!(moved < 1e-4, "the arm moved {moved} rad while the unsecured peer published");
    for line in text.lines().filter(|l| l.starts_with("heard ")) {
        let n: usize = line.rsplit(' ').next().unwrap().parse().unwrap();
        assert_eq!(n, 0, "the unsecured peer received data: {line}");
    }
    assert!(text.contains("sent "), "{text}");
    // Nothing in the nodes acted on it: no goal taken, no fake state believed.
    let gen = std::fs::read_to_string(log_dir().join("secure_intruder-trajectory_generator.log")).unwrap();
    assert!(!gen.contains("goal 1"), "the generator saw a goal:\n{gen}");
    // The control run: the same peer beside the suite unsecured hears its streams and its goal
    // is taken, so the checks above can fail.
    let domain = domain::UNSECURED_INTRUDER;
    let suite = Suite::start("unsecured_intruder", "config/planar3r.yaml", domain, &[]);
    std::thread::sleep(Duration::from_millis(1000));
    let out = intruder(domain, 2.0);
    drop(suite);
    let text = String::from_utf8_lossy(&out.stdout).to_string();
    println!("unsecured control run: {}", text.replace('\n', "; "));
    let heard = |topic: &str| -> usize {
        let line = text.lines().find(|l| l.starts_with(&format!("heard {topic} "))).unwrap_or("heard - 0");
        line.rsplit(' ').next().unwrap().parse().unwrap()
    };
    assert!(heard("joint_states") > 500 && heard("manipulability") > 0, "unsecured, the peer heard: {text}");
    let gen = std::fs::read_to_string(log_dir().join("unsecured_intruder-trajectory_generator.log")).unwrap();
    assert!(gen.contains("goal 1"), "unsecured, the generator took no goal:\n{gen}");
}

/// The secured suite under tests/flood_peer.py's flood (issue 31): 105 000 of its own datagrams,
/// captured and mutated, over 32 s on its ports, each node under a 1 GiB address-space limit. None
/// authenticates, so nothing reaches a reader: the arm at rest does not move (measured by the
/// secured /operator listener), no node stops or grows by more than 32 MiB, and a goal sent in
/// /operator afterwards is reached.
#[test]
fn the_secured_suite_does_not_move_under_a_flood_of_malformed_datagrams() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    // Its own secured RustDDS reader, not the Fast DDS judge: the flood reaches every
    // participant on the host, and the judge, flooded too, heard a third of the samples.
    let (tag, domain) = ("secure_flood", domain::SECURE_FLOOD);
    let keystore = keystore(tag, 30);
    let mut suite = Suite::start_env(tag, "config/planar3r.yaml", domain, &[], &secure_env(&keystore, "Enforce"));
    let stop = Arc::new(AtomicBool::new(false));
    let (heard, listener) = secured_listener(domain, &keystore, "/operator", stop.clone());
    let t0 = Instant::now();
    while heard.lock().unwrap().is_empty() && t0.elapsed() < Duration::from_secs(20) {
        std::thread::sleep(Duration::from_millis(50));
    }
    let pids = suite.pids();
    let limit = libc::rlimit { rlim_cur: 1 << 30, rlim_max: 1 << 30 };
    for &p in &pids {
        let rc = unsafe { libc::prlimit(p as i32, libc::RLIMIT_AS, &limit, std::ptr::null_mut()) };
        assert_eq!(rc, 0, "prlimit of {p}");
    }
    let rss = |p: u32| -> f64 {
        let s = std::fs::read_to_string(format!("/proc/{p}/status")).unwrap_or_default();
        let kb =
            s.lines().find(|l| l.starts_with("VmRSS:")).and_then(|l| l.split_whitespace().nth(1)?.parse::<f64>().ok());
        kb.unwrap_or(f64::NAN) / 1024.0
    };
    let before: Vec<f64> = pids.iter().map(|&p| rss(p)).collect();
    let list = pids.iter().map(|p| p.to_string()).collect::<Vec<_>>().join(",");
    let start = Instant::now();
    let out = Command::new(python()).arg(root().join("tests/flood_peer.py")).env("FLOOD_PIDS", &list).output().unwrap();
    let end = Instant::now();
    let text = String::from_utf8_lossy(&out.stdout).to_string();
    assert!(out.status.success(), "flood_peer.py: {text}{}", String::from_utf8_lossy(&out.stderr));
    let grown: Vec<f64> = pids.iter().zip(&before).map(|(&p, b)| rss(p) - b).collect();
    let (samples, moved) = largest_change(heard.lock().unwrap().clone(), start, Some(end));
    suite.assert_alive();
    let run = suite.send_goal_with(&["joints", "0.5", "0.4", "0.2"], &["--enclave", "/operator"]);
    std::thread::sleep(Duration::from_millis(300));
    let last = heard.lock().unwrap().last().map(|(_, q)| q.clone()).unwrap_or_default();
    let err = last.iter().zip([0.5, 0.4, 0.2]).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    stop.store(true, Ordering::SeqCst);
    listener.join().unwrap();
    suite.assert_alive();
    println!(
        "{}secured: {samples} joint_states during the flood, largest change {moved:.2e} rad; RSS growth {:?} MiB; goal after: exit {}, |q - goal| {err:.1e} rad",
        text,
        grown.iter().map(|g| (g * 10.0).round() / 10.0).collect::<Vec<_>>(),
        run.code
    );
    // 32 s at 1 kHz; at least half of it heard, so "did not move" is measured.
    assert!(samples > 16_000, "the secured reader heard only {samples} samples during the flood");
    // The bound: at rest within 1e-6 rad (the DC-motor plant at rest drifts by less).
    assert!(moved < 1e-6, "the arm moved {moved} rad during the flood");
    assert!(grown.iter().all(|g| *g <= 32.0), "RSS growth {grown:?} MiB");
    assert_eq!(run.code, 0, "the goal after the flood: {run:?}");
    assert!(err < 2e-3, "the goal after the flood ended {err} rad away");
}

/// Starts joint_servo alone with `env` on an otherwise empty domain; (exit code or None if still
/// running after 3 s, its stderr).
fn servo_start(env: &[(&str, String)], tag: &str) -> (Option<i32>, String) {
    let log = log_dir().join(format!("{tag}.log"));
    let mut child = Command::new(bin("joint_servo"))
        .args(["--ros-args", "--params-file"])
        .arg(root().join("config/planar3r.yaml"))
        .envs(env.iter().map(|(k, v)| (*k, v.as_str())))
        .env("ROS_DOMAIN_ID", domain::SECURE_BROKEN_KEYSTORES.to_string())
        .stdout(Stdio::null())
        .stderr(std::fs::File::create(&log).unwrap())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    let code = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s.code();
        }
        if t0.elapsed() > Duration::from_secs(3) {
            unsafe { libc::kill(child.id() as i32, libc::SIGTERM) };
            let _ = child.wait();
            break None;
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    (code, std::fs::read_to_string(&log).unwrap_or_default())
}

/// Runs `openssl` with `args`; the test fails with its stderr if it does.
fn openssl<S: AsRef<std::ffi::OsStr> + std::fmt::Debug>(args: &[S]) {
    let out = Command::new("openssl").args(args).output().unwrap();
    assert!(out.status.success(), "openssl {args:?}: {}", String::from_utf8_lossy(&out.stderr));
}

/// Replaces `enclave`'s cert.pem by one for the same key and name, signed by the keystore's CA,
/// valid only in 2020 (openssl ca, which takes explicit dates).
fn expire(ks: &Path, enclave: &Path) {
    let work = enclave.join("expire");
    std::fs::create_dir_all(&work).unwrap();
    std::fs::write(work.join("index.txt"), "").unwrap();
    std::fs::write(work.join("serial"), "1000\n").unwrap();
    let cnf = format!(
        "[ca]\ndefault_ca = ca_default\n[ca_default]\ndatabase = {w}/index.txt\nnew_certs_dir = {w}\nserial = {w}/serial\ndefault_md = sha256\npolicy = any\n[any]\ncommonName = supplied\n[req]\nprompt = no\ndistinguished_name = dn\n[dn]\nCN = /joint_servo\n",
        w = work.display()
    );
    std::fs::write(work.join("ca.cnf"), cnf).unwrap();
    let (w, e, k) = (work.display().to_string(), enclave.display().to_string(), ks.display().to_string());
    openssl(&[
        "req",
        "-new",
        "-key",
        &format!("{e}/key.pem"),
        "-config",
        &format!("{w}/ca.cnf"),
        "-out",
        &format!("{w}/req.csr"),
    ]);
    openssl(&[
        "ca",
        "-batch",
        "-config",
        &format!("{w}/ca.cnf"),
        "-cert",
        &format!("{k}/public/ca.cert.pem"),
        "-keyfile",
        &format!("{k}/private/ca.key.pem"),
        "-in",
        &format!("{w}/req.csr"),
        "-out",
        &format!("{e}/cert.pem"),
        "-notext",
        "-startdate",
        "20200101000000Z",
        "-enddate",
        "20201231000000Z",
    ]);
    std::fs::remove_dir_all(&work).unwrap();
}

/// Changes the last letter of `cert`'s subject "/joint_servo" in its DER, keeping the CA's
/// signature: a certificate whose signature no longer verifies.
fn tamper_subject(cert: &Path) {
    let der = cert.with_extension("der");
    openssl(&[
        "x509".as_ref(),
        "-in".as_ref(),
        cert.as_os_str(),
        "-outform".as_ref(),
        "DER".as_ref(),
        "-out".as_ref(),
        der.as_os_str(),
    ]);
    let mut bytes = std::fs::read(&der).unwrap();
    let at = bytes.windows(12).position(|w| w == b"/joint_servo").expect("the servo's subject in its certificate");
    bytes[at + 11] = b'p';
    std::fs::write(&der, bytes).unwrap();
    openssl(&[
        "x509".as_ref(),
        "-inform".as_ref(),
        "DER".as_ref(),
        "-in".as_ref(),
        der.as_os_str(),
        "-out".as_ref(),
        cert.as_os_str(),
    ]);
    std::fs::remove_file(der).unwrap();
}

#[test]
fn broken_keystores_stop_a_node_under_enforce_naming_the_file_and_warn_under_permissive() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let ks = keystore("secure_broken", 30);
    let enclave = ks.join("enclaves/joint_servo");
    // A missing enclave.
    let mut env = secure_env(&ks, "Enforce");
    env.push(("ROS_SECURITY_ENCLAVE_OVERRIDE", "/nobody".into()));
    let (code, err) = servo_start(&env, "secure_missing");
    println!("missing enclave: {code:?} {}", err.lines().find(|l| l.starts_with("error")).unwrap_or(""));
    assert!(
        code == Some(2) && err.contains("no enclave '/nobody'") && err.contains("enclaves/nobody"),
        "{code:?} {err}"
    );
    // A permissions document that no longer matches its signature: one topic renamed.
    let p = enclave.join("permissions.p7s");
    let signed = std::fs::read_to_string(&p).unwrap();
    std::fs::write(&p, signed.replace("rt/joint_states", "rt/joint_stateZ")).unwrap();
    let (code, err) = servo_start(&secure_env(&ks, "Enforce"), "secure_tampered");
    println!("tampered permissions: {code:?} {}", err.lines().find(|l| l.starts_with("error")).unwrap_or(""));
    assert!(
        code == Some(2) && err.contains("permissions.p7s") && err.contains("hash in signature does not match"),
        "{code:?} {err}"
    );
    // The same under permissive: a warning naming the file, and the node runs without security.
    let (code, err) = servo_start(&secure_env(&ks, "Permissive"), "secure_tampered_permissive");
    println!("tampered, permissive: {code:?} {}", err.lines().find(|l| l.contains("WITHOUT")).unwrap_or(""));
    assert!(code.is_none() && err.contains("permissions.p7s") && err.contains("WITHOUT security"), "{code:?} {err}");
    std::fs::write(&p, signed).unwrap();
    // An expired certificate: the servo's, signed again by the CA for 2020 only.
    let cert = enclave.join("cert.pem");
    let good = std::fs::read(&cert).unwrap();
    expire(&ks, &enclave);
    let (code, err) = servo_start(&secure_env(&ks, "Enforce"), "secure_expired");
    println!("expired certificate: {code:?} {}", err.lines().find(|l| l.starts_with("error")).unwrap_or(""));
    let expired = err.contains("enclaves/joint_servo/cert.pem' expired at 2020-12-31");
    assert!(code == Some(2) && expired, "{code:?} {err}");
    std::fs::write(&cert, &good).unwrap();
    // A tampered certificate: one letter of its subject changed, so the CA's signature no
    // longer matches (the file still parses; `openssl verify` says "certificate signature
    // failure").
    tamper_subject(&cert);
    let (code, err) = servo_start(&secure_env(&ks, "Enforce"), "secure_forged");
    println!("tampered certificate: {code:?} {}", err.lines().find(|l| l.starts_with("error")).unwrap_or(""));
    let named = |err: &str| err.contains("enclaves/joint_servo/cert.pem") && err.contains("does not verify");
    assert!(code == Some(2) && named(&err), "{code:?} {err}");
    let (code, err) = servo_start(&secure_env(&ks, "Permissive"), "secure_forged_permissive");
    println!(
        "tampered certificate, permissive: {code:?} {}",
        err.lines().find(|l| l.contains("WITHOUT")).unwrap_or("")
    );
    assert!(code.is_none() && named(&err) && err.contains("WITHOUT security"), "{code:?} {err}");
    std::fs::write(&cert, good).unwrap();
    // The repaired keystore starts.
    let (code, err) = servo_start(&secure_env(&ks, "Enforce"), "secure_repaired");
    assert!(code.is_none() && err.contains("security: enclave '/joint_servo'"), "{code:?} {err}");
}

#[test]
fn a_valid_identity_without_the_permission_cannot_publish_joint_command() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let ks = keystore("secure_denied", 30);
    // A participant with the monitor's identity (valid, signed by the CA) whose permissions do
    // not grant joint_command: DDS Security refuses its writer; its own topic is granted.
    let dir = ks.join("enclaves/manipulability_monitor");
    let opts = ros2_client::ContextOptions::new().domain_id(domain::SECURE_DENIED).enable_security(&dir, String::new());
    let ctx = ros2_client::Context::with_options(opts).expect("the monitor's identity is valid");
    let mut node = ctx
        .new_node(ros2_client::NodeName::new("/", "manipulability_monitor").unwrap(), ros2_client::NodeOptions::new())
        .unwrap();
    let qos = ros2_client::QosProfile::publisher_default();
    let mut writer = |topic: &str, type_name: ros2_client::MessageTypeName| {
        let t = node.create_topic(&ros2_client::Name::new("/", topic).unwrap(), type_name, &qos);
        t.map_err(|e| format!("{e:?}")).and_then(|t| {
            node.create_publisher::<manipulator_msgs::std_msgs::Float64>(&t, Some(qos.clone()))
                .map(|_| ())
                .map_err(|e| format!("{e:?}"))
        })
    };
    let denied = writer("joint_command", manipulator_msgs::manipulator_msgs::JointReference::type_name());
    println!("joint_command writer with the monitor's permissions: {denied:?}");
    assert!(denied.as_ref().is_err_and(|e| e.contains("joint_command")), "{denied:?}");
    let granted = writer("manipulability", manipulator_msgs::std_msgs::Float64::type_name());
    assert!(granted.is_ok(), "its own topic refused: {granted:?}");
}

/// The seed obstacle scenario (seed 000 §5.2) on the secured suite, send_goal in /operator: the
/// MoveTo result answered (before the fix of vendor/rustdds's payload decoding, every encrypted
/// payload whose length is not a multiple of 4 failed its MAC at the reader, so the result never
/// arrived and send_goal ran into its timeout), the tip at the goal, no link inside the obstacle,
/// the tip near the seed's line and the limits kept, judged from the measured joint_states.
/// Before RustDDS's plugins lock waited instead of sleeping 100 ms when taken, a participant
/// joining stalled the 1 kHz streams (the servo braked 4-10 times a run) and one run in three
/// put a link inside the obstacle.
/// A joint goal sent 0.8 s after the secured suite starts, while the nodes' handshakes run
/// (about 2.5 s): send_goal waits for the generator's status to leave stale input, so the goal
/// is reached, not rejected for "no joint_states received yet" (issue 34).
#[test]
fn a_goal_sent_as_the_secured_suite_starts_is_reached() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let ks = keystore("secure_early_goal", 30);
    let suite = Suite::start_env(
        "secure_early_goal",
        "config/planar3r.yaml",
        domain::SECURE_EARLY_GOAL,
        &[],
        &secure_env(&ks, "Enforce"),
    );
    let run = suite.send_goal_with(&["joints", "0.5", "0.4", "0.2"], &["--enclave", "/operator"]);
    let log = std::fs::read_to_string(log_dir().join("secure_early_goal-trajectory_generator.log")).unwrap_or_default();
    let answered = log.lines().find(|l| l.contains("goal 1 ")).unwrap_or("no answer logged");
    println!("early goal: exit {} after {:.2} s; generator: {answered}", run.code, run.seconds);
    assert_eq!(run.code, 0, "{run:?}\n{log}");
    assert!(!log.contains("rejected"), "{log}");
}

#[test]
fn the_secured_suite_answers_the_seed_obstacle_goal_with_its_result() {
    // Alone: the scenario's timing is judged, and a second suite beside it on two cores (the
    // rogue-peer test's) once put a joint at 1.027 of its speed.
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let ks = keystore("secure_obstacle", 30);
    let env = secure_env(&ks, "Enforce");
    // On the lockstep clock, its participant in the keystore's /simulator enclave: on the
    // host's clock a loaded CI machine once put a joint at 1.019 of its speed.
    let mut suite = Suite::start_env_lockstep(
        "secure_obstacle",
        "config/scenarios/seed_obstacle_nullspace.yaml",
        domain::SECURE_OBSTACLE,
        &env,
        &ks,
    );
    // The motion is judged from what a secured Fast DDS participant in /operator received,
    // with Pinocchio (tests/judge_peer.py --fastdds), not from the suite's own DDS.
    let judge = Judge::start_secure("secure_obstacle", suite.domain, "planar3r", &ks, "/operator");
    // Sent while the nodes' other handshakes may still run: send_goal waits for the
    // generator's status to say it hears its inputs, so the goal is not rejected.
    let run = suite.send_goal_with(&["scenario"], &["--enclave", "/operator"]);
    let log = std::fs::read_to_string(log_dir().join("secure_obstacle-trajectory_generator.log")).unwrap_or_default();
    assert!(!log.contains("rejected"), "a goal sent at the start was rejected: {log}");
    suite.sleep_clock(0.1);
    let rec = judge.finish();
    let clock = suite.finish_clock().unwrap();
    assert_eq!(run.code, 0, "the secured scenario's goal: {run:?}");
    assert_eq!(clock.servo_timeouts, 0, "{clock:?}");
    let last = rec.rows.last().unwrap();
    let (x, y) = (last[rec.col("tip_x")], last[rec.col("tip_y")]);
    let off_line = rec.rows.iter().map(|r| (r[rec.col("tip_x")] - 1.685086).abs()).fold(0.0, f64::max);
    let (speed, past) = rec.limits_kept();
    let colliding = colliding_samples(&rec);
    let stale = std::fs::read_to_string(log_dir().join("secure_obstacle-joint_servo.log"))
        .unwrap_or_default()
        .matches("joint_command stale")
        .count();
    println!(
        "secured: {} | {} samples, {colliding} inside the obstacle, final tip ({x:.6}, {y:.6}), within {:.2} mm of the line, fastest joint at {speed:.3} of its URDF speed, {past:.1e} past a limit; servo logged joint_command stale {stale} times",
        run.stdout.trim(),
        rec.rows.len(),
        off_line * 1e3
    );
    assert!(rec.rows.len() > 500, "too few joint_states recorded: {}", rec.rows.len());
    // Measured: 0 samples inside, 0.86-1.27 mm off the line (unsecured 0.94-0.97);
    // the bound is e2e's for the unsecured suite, 2 mm: the same result as unsecured.
    assert_eq!(colliding, 0, "samples with a link inside the obstacle");
    assert!(off_line < 2e-3, "the tip left the line by {:.2} mm", off_line * 1e3);
    assert!((x - 1.685086).abs() < 1e-3 && y.abs() < 1e-3, "final tip ({x}, {y})");
    assert!(speed <= 1.01, "a joint at {speed:.3} of its URDF speed limit");
    assert!(past <= 0.0, "a joint {past} past its position limit");
    // docs/security.md's "the servo never stale" (issue 32 item 6): 0 in the runs measured.
    assert_eq!(stale, 0, "the secured servo went without joint commands {stale} times");
}

/// Two threads of one secured participant making entities at once finish (RustDDS took its
/// SecurityPlugins lock and then, for the domain id, the participant's; creating a topic takes
/// them the other way round: send_goal's main thread making the action client's topics and
/// ros2-client's spin task making its reader deadlocked one run in about ten).
#[test]
fn a_secured_participant_making_topics_and_readers_from_two_threads_does_not_deadlock() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let ks = keystore("secure_threads", 30);
    let dir = ks.join("enclaves/operator");
    let opts =
        ros2_client::ContextOptions::new().domain_id(domain::SECURE_THREADS).enable_security(&dir, String::new());
    let ctx = ros2_client::Context::with_options(opts).expect("the operator's identity is valid");
    // Secured traffic of the same participant takes the plugins' lock for every sample; a
    // maker that finds it taken sleeps holding the participant's lock, which opens the window.
    let stop = Arc::new(AtomicBool::new(false));
    let (ctx3, stop2) = (ctx.clone(), stop.clone());
    std::thread::spawn(move || {
        let name = ros2_client::NodeName::new("/", "threads_traffic").unwrap();
        let mut node = ctx3.new_node(name, ros2_client::NodeOptions::new()).unwrap();
        let qos = ros2_client::QosProfile::publisher_default();
        let name = ros2_client::Name::new("/", "cmd_vel").unwrap();
        let t = node.create_topic(&name, Twist::type_name(), &qos).expect("the operator's cmd_vel");
        let publisher = node.create_publisher::<Twist>(&t, None).expect("the operator writes cmd_vel");
        while !stop2.load(Ordering::SeqCst) {
            let _ = publisher.publish(Default::default());
            std::thread::sleep(Duration::from_micros(200));
        }
    });
    // Ten rounds of two makers. Without the event loop's backlog, 7 of 8 runs of five rounds
    // deadlocked (both channels full); without the domain id taken first, 1 of 6.
    for round in 0..10 {
        let (done, finished) = std::sync::mpsc::channel();
        for k in 0..2 {
            let (ctx, done) = (ctx.clone(), done.clone());
            std::thread::spawn(move || {
                let name = ros2_client::NodeName::new("/", &format!("threads{round}_{k}")).unwrap();
                let mut node = ctx.new_node(name, ros2_client::NodeOptions::new()).unwrap();
                let qos = ros2_client::QosProfile::publisher_default();
                let topic = ros2_client::Name::new("/", "cmd_vel").unwrap();
                let mut subs = Vec::new();
                let made = (0..20).try_for_each(|_| {
                    let t = node.create_topic(&topic, Twist::type_name(), &qos).map_err(|e| format!("{e:?}"))?;
                    subs.push(node.create_subscription::<Twist>(&t, Some(qos.clone())).map_err(|e| format!("{e:?}"))?);
                    Ok::<_, String>(())
                });
                let _ = done.send(made.map(|_| subs.len()));
            });
        }
        let t = Instant::now();
        let made: Vec<_> = (0..2).filter_map(|_| finished.recv_timeout(Duration::from_secs(20)).ok()).collect();
        println!("round {round}: readers made by each thread: {made:?} in {:.2} s", t.elapsed().as_secs_f64());
        if made != [Ok(20), Ok(20)] {
            stop.store(true, Ordering::SeqCst);
            panic!("round {round}: a thread stuck making its entities (deadlock) or failed: {made:?}");
        }
        // RustDDS's event loop takes at most 100 new readers queued at once.
        std::thread::sleep(Duration::from_millis(500));
    }
    stop.store(true, Ordering::SeqCst);
}

/// RustDDS's built-in access control with the local checks skipped: a participant that creates
/// whatever topics, writers and readers it likes, as a peer built from modified DDS Security
/// plugins (or from a library without the local checks) would. Everything it presents to others
/// (its identity, its signed permissions) is the built-in plugin's, so only the remote side's
/// checks can refuse it.
struct SkipsLocalChecks(rustdds::security::AccessControlBuiltin);

mod rogue_access {
    use super::SkipsLocalChecks;
    use rustdds::discovery::{SpdpDiscoveredParticipantData, TopicBuiltinTopicData};
    use rustdds::security::access_control::*;
    use rustdds::security::authentication::{AuthenticatedPeerCredentialToken, IdentityHandle};
    use rustdds::security::{
        Authentication, PublicationBuiltinTopicDataSecure, SecurityResult, SubscriptionBuiltinTopicDataSecure,
    };
    use rustdds::QosPolicies;

    impl AccessControl for SkipsLocalChecks {}

    impl LocalEntityAccessControl for SkipsLocalChecks {
        fn check_create_datawriter(
            &self,
            _: PermissionsHandle,
            _: u16,
            _: String,
            _: &QosPolicies,
        ) -> SecurityResult<bool> {
            Ok(true)
        }
        fn check_create_datareader(
            &self,
            _: PermissionsHandle,
            _: u16,
            _: String,
            _: &QosPolicies,
        ) -> SecurityResult<bool> {
            Ok(true)
        }
        fn check_create_topic(&self, _: PermissionsHandle, _: u16, _: String, _: &QosPolicies) -> SecurityResult<bool> {
            Ok(true)
        }
        fn get_topic_sec_attributes(
            &self,
            h: PermissionsHandle,
            topic: &str,
        ) -> SecurityResult<TopicSecurityAttributes> {
            self.0.get_topic_sec_attributes(h, topic)
        }
        fn get_datawriter_sec_attributes(
            &self,
            h: PermissionsHandle,
            topic: String,
        ) -> SecurityResult<EndpointSecurityAttributes> {
            self.0.get_datawriter_sec_attributes(h, topic)
        }
        fn get_datareader_sec_attributes(
            &self,
            h: PermissionsHandle,
            topic: String,
        ) -> SecurityResult<EndpointSecurityAttributes> {
            self.0.get_datareader_sec_attributes(h, topic)
        }
    }

    impl ParticipantAccessControl for SkipsLocalChecks {
        fn validate_local_permissions(
            &mut self,
            auth: &dyn Authentication,
            identity: IdentityHandle,
            domain_id: u16,
            qos: &QosPolicies,
        ) -> SecurityResult<PermissionsHandle> {
            self.0.validate_local_permissions(auth, identity, domain_id, qos)
        }
        fn validate_remote_permissions(
            &mut self,
            auth: &dyn Authentication,
            local: IdentityHandle,
            remote: IdentityHandle,
            token: &PermissionsToken,
            credential: &AuthenticatedPeerCredentialToken,
        ) -> SecurityResult<PermissionsHandle> {
            self.0.validate_remote_permissions(auth, local, remote, token, credential)
        }
        fn check_create_participant(
            &self,
            h: PermissionsHandle,
            domain_id: u16,
            qos: &QosPolicies,
        ) -> SecurityResult<bool> {
            self.0.check_create_participant(h, domain_id, qos)
        }
        fn check_remote_participant(
            &self,
            h: PermissionsHandle,
            domain_id: u16,
            data: Option<&SpdpDiscoveredParticipantData>,
        ) -> SecurityResult<bool> {
            self.0.check_remote_participant(h, domain_id, data)
        }
        fn get_permissions_token(&self, h: PermissionsHandle) -> SecurityResult<PermissionsToken> {
            self.0.get_permissions_token(h)
        }
        fn get_permissions_credential_token(&self, h: PermissionsHandle) -> SecurityResult<PermissionsCredentialToken> {
            self.0.get_permissions_credential_token(h)
        }
        fn set_listener(&self) -> SecurityResult<()> {
            self.0.set_listener()
        }
        fn get_participant_sec_attributes(
            &self,
            h: PermissionsHandle,
        ) -> SecurityResult<ParticipantSecurityAttributes> {
            self.0.get_participant_sec_attributes(h)
        }
    }

    impl RemoteEntityAccessControl for SkipsLocalChecks {
        fn check_remote_datawriter(
            &self,
            h: PermissionsHandle,
            domain_id: u16,
            data: &PublicationBuiltinTopicDataSecure,
        ) -> SecurityResult<bool> {
            self.0.check_remote_datawriter(h, domain_id, data)
        }
        fn check_remote_datareader(
            &self,
            h: PermissionsHandle,
            domain_id: u16,
            data: &SubscriptionBuiltinTopicDataSecure,
        ) -> SecurityResult<(bool, bool)> {
            self.0.check_remote_datareader(h, domain_id, data)
        }
        fn check_remote_topic(
            &self,
            h: PermissionsHandle,
            domain_id: u16,
            data: &TopicBuiltinTopicData,
        ) -> SecurityResult<bool> {
            self.0.check_remote_topic(h, domain_id, data)
        }
    }
}

/// What a rogue participant of `enclave`'s identity did in `seconds` at 100 Hz: it published the
/// goal, a joint command 0.05 rad from the arm and a fake joint state, on writers its own
/// permissions do not need to grant (SkipsLocalChecks). Returns how many of each it sent.
fn rogue_publishes(domain: u16, keystore: &Path, enclave: &str, seconds: f64) -> usize {
    use manipulator_msgs::builtin_interfaces::Time;
    use manipulator_msgs::geometry_msgs::{Point, Pose, PoseStamped, Quaternion};
    use manipulator_msgs::manipulator_msgs::JointReference;
    use manipulator_msgs::std_msgs::Header;
    let dir = keystore.join("enclaves").join(enclave.trim_start_matches('/'));
    let files = rustdds::DomainParticipantSecurityConfigFiles::with_ros_default_names(&dir, String::new());
    let mut builder = rustdds::DomainParticipantBuilder::new(domain);
    builder.security(
        Box::new(rustdds::security::AuthenticationBuiltin::new()),
        Box::new(SkipsLocalChecks(rustdds::security::AccessControlBuiltin::new())),
        Box::new(rustdds::security::CryptographicBuiltin::new()),
        files.into_property_policy(),
    );
    let dp = builder.build().expect("the rogue's identity and permissions are valid");
    let ctx = ros2_client::Context::from_domain_participant(dp).unwrap();
    let mut node =
        ctx.new_node(ros2_client::NodeName::new("/", "rogue").unwrap(), ros2_client::NodeOptions::new()).unwrap();
    let qos = ros2_client::QosProfile::publisher_default();
    let topic = |node: &mut ros2_client::Node, name: &str, type_name| {
        node.create_topic(&ros2_client::Name::new("/", name).unwrap(), type_name, &qos).unwrap()
    };
    let goal_t = topic(&mut node, "goal_pose", PoseStamped::type_name());
    let command_t = topic(&mut node, "joint_command", JointReference::type_name());
    let state_t = topic(&mut node, "joint_states", JointState::type_name());
    let goal = node.create_publisher::<PoseStamped>(&goal_t, None).expect("no local check refuses it");
    let command = node.create_publisher::<JointReference>(&command_t, None).expect("no local check refuses it");
    let state = node.create_publisher::<JointState>(&state_t, None).expect("no local check refuses it");
    let names: Vec<String> = ["joint1", "joint2", "joint3"].map(String::from).to_vec();
    let (end, mut sent) = (Instant::now() + Duration::from_secs_f64(seconds), 0);
    while Instant::now() < end {
        let header = Header { stamp: Time::now(), frame_id: "base_link".into() };
        // The goal tests/intruder_peer.py sends (reachable: tests/rclpy_peer.py reaches it), a
        // command 0.05 rad from the initial configuration (inside resume_tolerance), a state 0.3
        // rad off.
        let pose = Pose {
            position: Point { x: 1.2, y: 1.0, z: 0.0 },
            orientation: Quaternion { x: 0.0, y: 0.0, z: 0.0, w: 1.0 },
        };
        let _ = goal.publish(PoseStamped { header: header.clone(), pose });
        let _ = command.publish(JointReference {
            header: header.clone(),
            name: names.clone(),
            position: vec![0.399, 0.5736, 0.399],
            velocity: vec![0.0; 3],
            acceleration: vec![0.0; 3],
            goal_id: 0,
            reference_stamp: header.stamp,
        });
        let _ = state.publish(JointState {
            header: header.clone(),
            name: names.clone(),
            position: vec![0.65, 0.82, 0.65],
            velocity: vec![0.0; 3],
            effort: vec![0.0; 3],
        });
        sent += 1;
        std::thread::sleep(Duration::from_millis(10));
    }
    sent
}

/// A peer with a valid identity, the monitor's, that skips its own permission checks
/// (SkipsLocalChecks) and publishes /goal_pose, /joint_command and /joint_states, none of which
/// its signed permissions grant: the suite's participants check its writers against those
/// permissions when they discover them (DDS Security check_remote_datawriter), refuse them, and
/// the arm does not move. The same peer with the operator's identity, which may send goals, is
/// obeyed: the refusal comes from the permissions, not from the peer not being heard.
#[test]
fn a_peer_that_skips_its_own_permission_checks_is_refused_by_the_suite() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let domain = domain::SECURE_ROGUE;
    let arm = SecuredArm::start("secure_rogue", domain);
    let start = host_now();
    let sent = rogue_publishes(domain, &arm.keystore, "/manipulability_monitor", 4.0);
    std::thread::sleep(Duration::from_millis(1000)); // what a goal taken at the end would do
    let refused_end = host_now();
    let gen_log = log_dir().join("secure_rogue-trajectory_generator.log");
    let gen = std::fs::read_to_string(&gen_log).unwrap();
    // The operator's identity: the same peer's goal is taken and the arm moves.
    let sent_ok = rogue_publishes(domain, &arm.keystore, "/operator", 2.0);
    std::thread::sleep(Duration::from_millis(500));
    let rec = arm.finish();
    let (samples, moved) = largest_change(judged(&rec), start, Some(refused_end));
    let (samples_ok, moved_ok) = largest_change(judged(&rec), refused_end, None);
    println!(
        "the monitor's identity, local checks skipped: sent {sent} goals, commands and states; secured judge: {samples} joint_states, largest change {moved:.2e} rad"
    );
    println!(
        "the operator's identity, local checks skipped: sent {sent_ok}; secured judge: {samples_ok} joint_states, largest change {moved_ok:.3} rad"
    );
    // 4 s of publishing and 1 s after, at 1 kHz: at least half of it, so "nothing moved" is measured.
    assert!(samples > 2500, "the secured judge heard only {samples} samples");
    assert!(sent > 200, "the rogue sent only {sent}");
    // The goal moves joints by 0.4 rad, the command by 0.05 rad; the bound is the unsecured
    // intruder test's, 1e-4 rad.
    assert!(moved < 1e-4, "the arm moved {moved} rad while a peer without the permissions published");
    assert!(!gen.contains("goal 1"), "the generator took a goal from a peer without the permission:\n{gen}");
    // Control: permitted, the same peer moves the arm (its goal is 0.4 rad away).
    assert!(moved_ok > 0.05, "the operator's goal moved the arm by only {moved_ok} rad");
}
