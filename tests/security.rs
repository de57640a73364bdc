//! SROS2 (issue 14): the suite secured by a keystore of launch_scripts/keystore.sh, its nodes
//! real processes, an unsecured Eclipse Cyclone DDS peer beside it (tests/intruder_peer.py), and
//! the arm's motion judged from a secured reader of /joint_states in the /operator enclave.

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

#[test]
fn an_unsecured_peer_moves_nothing_and_hears_nothing() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let ks = keystore("secure_intruder", 30);
    let domain = 100;
    let suite = Suite::start_env("secure_intruder", "config/planar3r.yaml", domain, &[], &secure_env(&ks, "Enforce"));
    let stop = Arc::new(AtomicBool::new(false));
    let (seen, listener) = secured_listener(domain, &ks, "/operator", stop.clone());
    // The secured reader first has the arm's state (authentication and discovery take a while).
    let t0 = Instant::now();
    while seen.lock().unwrap().is_empty() && t0.elapsed() < Duration::from_secs(20) {
        std::thread::sleep(Duration::from_millis(50));
    }
    assert!(!seen.lock().unwrap().is_empty(), "the secured reader got no joint_states in 20 s");
    let start = Instant::now();
    let out = Command::new(python())
        .arg(root().join("tests/intruder_peer.py"))
        .arg(domain.to_string())
        .arg("4")
        .stderr(Stdio::piped())
        .output()
        .unwrap();
    std::thread::sleep(Duration::from_millis(1000)); // what a goal taken at the end would do
    stop.store(true, Ordering::SeqCst);
    listener.join().unwrap();
    let mut suite = suite;
    suite.assert_alive();
    drop(suite);
    let text = String::from_utf8_lossy(&out.stdout).to_string();
    assert!(out.status.success(), "intruder_peer.py: {}{}", text, String::from_utf8_lossy(&out.stderr));
    let seen = seen.lock().unwrap();
    let during: Vec<&Vec<f64>> = seen.iter().filter(|(t, _)| *t >= start).map(|(_, q)| q).collect();
    let moved = during
        .iter()
        .map(|q| q.iter().zip(during[0].iter()).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max))
        .fold(0.0, f64::max);
    println!(
        "{text}secured reader: {} joint_states during and after the intrusion, largest change {moved:.2e} rad",
        during.len()
    );
    // The secured reader kept hearing the servo (so "nothing moved" is measured, not assumed):
    // 5 s at 1 kHz, at least half of it.
    assert!(during.len() > 2500, "the secured reader heard only {} samples", during.len());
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
}

/// Starts joint_servo alone with `env` on an otherwise empty domain; (exit code or None if still
/// running after 3 s, its stderr).
fn servo_start(env: &[(&str, String)], tag: &str) -> (Option<i32>, String) {
    let log = log_dir().join(format!("{tag}.log"));
    let mut child = Command::new(bin("joint_servo"))
        .args(["--ros-args", "--params-file"])
        .arg(root().join("config/planar3r.yaml"))
        .envs(env.iter().map(|(k, v)| (*k, v.as_str())))
        .env("ROS_DOMAIN_ID", "101")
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
    let run = |args: &[&str]| {
        let out = Command::new("openssl").args(args).output().unwrap();
        assert!(out.status.success(), "openssl {args:?}: {}", String::from_utf8_lossy(&out.stderr));
    };
    let (w, e, k) = (work.display().to_string(), enclave.display().to_string(), ks.display().to_string());
    run(&[
        "req",
        "-new",
        "-key",
        &format!("{e}/key.pem"),
        "-config",
        &format!("{w}/ca.cnf"),
        "-out",
        &format!("{w}/req.csr"),
    ]);
    run(&[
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
    assert!(code == Some(2) && err.contains("permissions.p7s"), "{code:?} {err}");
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
    assert!(code == Some(2) && err.contains("enclaves/joint_servo/cert.pem"), "{code:?} {err}");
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
    let opts = ros2_client::ContextOptions::new().domain_id(101).enable_security(&dir, String::new());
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
#[test]
fn the_secured_suite_answers_the_seed_obstacle_goal_with_its_result() {
    let ks = keystore("secure_obstacle", 30);
    let env = secure_env(&ks, "Enforce");
    let suite = Suite::start_env("secure_obstacle", "config/scenarios/seed_obstacle_nullspace.yaml", 106, &[], &env);
    // The handshakes take longer than an unsecured start: the goal goes once the generator
    // hears the servo and the controller (its status ok), as an operator would wait.
    let log = log_dir().join("secure_obstacle-trajectory_generator.log");
    let t = Instant::now();
    while !std::fs::read_to_string(&log).unwrap_or_default().contains("status ok") {
        assert!(t.elapsed() < Duration::from_secs(20), "the secured generator never reported status ok");
        std::thread::sleep(Duration::from_millis(50));
    }
    println!("secured suite ready after {:.2} s", t.elapsed().as_secs_f64() + 0.8);
    let csv = record_path("secure_obstacle");
    let run = suite.send_goal_with(&["scenario", "--record", &csv], &["--enclave", "/operator"]);
    drop(suite);
    assert_eq!(run.code, 0, "the secured scenario's goal: {run:?}");
    let rec = Recording::read(Path::new(&csv));
    let last = rec.rows.last().unwrap();
    let (x, y) = (last[rec.col("tip_x")], last[rec.col("tip_y")]);
    let off_line = rec.rows.iter().map(|r| (r[rec.col("tip_x")] - 1.685086).abs()).fold(0.0, f64::max);
    let (speed, past) = joint_limits_kept("planar3r", &rec);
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
    // Measured in 6 runs: 0 samples inside, 0.86-1.27 mm off the line (unsecured 0.94-0.97);
    // the bound is e2e's for the unsecured suite, 2 mm: the same result as unsecured.
    assert_eq!(colliding, 0, "samples with a link inside the obstacle");
    assert!(off_line < 2e-3, "the tip left the line by {:.2} mm", off_line * 1e3);
    assert!((x - 1.685086).abs() < 1e-3 && y.abs() < 1e-3, "final tip ({x}, {y})");
    assert!(speed <= 1.01, "a joint at {speed:.3} of its URDF speed limit");
    assert!(past <= 0.0, "a joint {past} past its position limit");
}

/// Two threads of one secured participant making entities at once finish (RustDDS took its
/// SecurityPlugins lock and then, for the domain id, the participant's; creating a topic takes
/// them the other way round: send_goal's main thread making the action client's topics and
/// ros2-client's spin task making its reader deadlocked one run in about ten).
#[test]
fn a_secured_participant_making_topics_and_readers_from_two_threads_does_not_deadlock() {
    let ks = keystore("secure_threads", 30);
    let dir = ks.join("enclaves/operator");
    let opts = ros2_client::ContextOptions::new().domain_id(107).enable_security(&dir, String::new());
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
