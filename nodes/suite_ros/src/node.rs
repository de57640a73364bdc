//! A ROS 2 node as the suite's programs use it: created from the command line and parameter
//! files, with remapped topic names, its parameters declared (so `ros2 param list/get/set`
//! work), the ros2-client spinner on a small tokio runtime, and SIGINT/SIGTERM handling.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use manipulator_msgs::std_srvs::{trigger_type, TriggerRequest, TriggerResponse};
use manipulator_msgs::RosMessage;
use ros2_client::{Context, Name, Node, NodeName, NodeOptions, Publisher, QosProfile, Subscription};

use manipulator_msgs::builtin_interfaces::Time;

use crate::args::{split, RosArgs};
pub use crate::clock::Tick;
use crate::declare::{Declaration, Declared, ParamType};
use crate::params::{ParamError, Params};
use crate::realtime::{apply_realtime, RealTime};
use crate::robot::CommonParameters;

/// Checks one run-time value against a declared struct: `Ok(false)` when it has no such name.
type Checker = Box<dyn Fn(&str, &ros2_client::ParameterValue) -> Result<bool, ParamError> + Send + Sync>;

/// Everything known before the node exists: arguments, names, parameters.
pub struct NodeSetup {
    pub app_args: Vec<String>,
    pub ros: RosArgs,
    pub namespace: String,
    pub name: String,
    /// The node's fully qualified name (its parameter-file key and default enclave).
    pub fqn: String,
    pub params: Params,
    /// The parameters every node reads (robot, task, ...).
    pub common: CommonParameters,
    /// Every declared parameter, for `--list-parameters`.
    pub declarations: Vec<Declaration>,
    /// Checks a value set at run time against the declared structs the node reads.
    checkers: Vec<Checker>,
    realtime: RealTime,
}

impl NodeSetup {
    /// Reads the process arguments and the parameter files for a node called `default_name`.
    pub fn from_env(default_name: &str) -> Result<NodeSetup, String> {
        // Before the DDS threads and their buffers exist (crate::memory says why).
        let retention = crate::memory::bound_allocator_retention();
        let (app_args, ros) = split(std::env::args().skip(1))?;
        let namespace = match ros.namespace.as_deref() {
            None | Some("") | Some("/") => String::from("/"),
            Some(ns) if ns.starts_with('/') => ns.trim_end_matches('/').to_string(),
            Some(ns) => format!("/{}", ns.trim_end_matches('/')),
        };
        let name = ros.node_name.clone().unwrap_or_else(|| default_name.to_string());
        let mut log_level = ros.log_level.clone();
        let mut dds_log_level = None;
        for (logger, level) in &ros.named_log_levels {
            match logger.as_str() {
                "rustdds" | "ros2_client" => dds_log_level = Some(level.clone()),
                l if l == name => log_level = Some(level.clone()),
                l => {
                    return Err(format!(
                        "--log-level {l}:={level}: no logger '{l}' (this node logs as '{name}', the DDS libraries as 'rustdds')"
                    ))
                }
            }
        }
        crate::logging::init(&name, log_level.as_deref(), dds_log_level.as_deref());
        log::debug!("allocator: {retention:?}");
        let fqn = if namespace == "/" { format!("/{name}") } else { format!("{namespace}/{name}") };
        let mut params = Params::load(&ros.params_files, &ros.params, &fqn).map_err(|e| e.to_string())?;
        let common = CommonParameters::read(&mut params).map_err(|e| e.to_string())?;
        let realtime = RealTime {
            priority: common.realtime_priority as i32,
            lock_memory: common.lock_memory,
            cpus: common.cpu_affinity.iter().map(|&c| c as usize).collect(),
        };
        let declarations = CommonParameters::declarations();
        let checkers: Vec<Checker> = Vec::new();
        Ok(NodeSetup { app_args, ros, namespace, name, fqn, params, common, declarations, checkers, realtime })
    }

    /// Reads a declared parameter struct (and lists it in `--list-parameters`); its [`Live`]
    /// fields may then be set at run time (see [`SuiteNode::parameter_changes`]).
    ///
    /// [`Live`]: crate::declare::Live
    pub fn parameters<T: Declared>(&mut self) -> Result<T, ParamError> {
        self.declare::<T>();
        self.checkers.push(Box::new(|name, value| T::default().apply(name, value)));
        T::read(&mut self.params)
    }

    /// A rule that a run-time change of the number-array parameters `names` must meet besides
    /// each value's range (a length, a configuration the change needs): checked when the value
    /// is set, so the setter is answered with the reason and nothing changes.
    pub fn live_rule(
        &mut self,
        names: &'static [&'static str],
        rule: impl Fn(&str, &[f64]) -> Result<(), String> + Send + Sync + 'static,
    ) {
        self.checkers.insert(
            0,
            Box::new(move |name, value| {
                if !names.contains(&name) {
                    return Ok(false);
                }
                let mut p = Params::from_values([(name.to_string(), value.clone())]);
                let v = <Vec<f64> as ParamType>::read(&mut p, name, &Vec::new())?;
                // Passed: the declared struct's checker still checks each value's range.
                rule(name, &v).map(|()| false).map_err(ParamError)
            }),
        );
    }

    /// Lists a declared struct the node does not read in this configuration (the DC-motor
    /// parameters when the plant is ideal), so `--list-parameters` shows every parameter.
    pub fn declare<T: Declared>(&mut self) {
        for d in T::declarations() {
            if !self.declarations.iter().any(|e| e.name == d.name) {
                self.declarations.push(d);
            }
        }
    }

    /// The parameters of `T`, set under `/**` for the nodes that use them, are not this node's:
    /// not read, not declared, not reported as unused (the drive parameters in the monitor).
    pub fn not_mine<T: Declared>(&mut self) {
        for d in T::declarations() {
            self.params.forget(d.name);
        }
    }

    /// Creates the node, declaring every parameter the program read.
    pub fn create_node(self) -> Result<SuiteNode, String> {
        if self.app_args.iter().any(|a| a == "--list-parameters") {
            // Every declared parameter: name, type, default, range and description, tab
            // separated (docs/parameters.md's tables are generated from and tested against this).
            for d in &self.declarations {
                println!("{}", d.line());
            }
            std::process::exit(0);
        }
        for unused in self.params.unused() {
            log::warn!("parameter '{unused}' is set but not used by this node");
        }
        let domain = match std::env::var("ROS_DOMAIN_ID") {
            Ok(s) if !s.trim().is_empty() => s
                .trim()
                .parse::<u16>()
                .ok()
                .filter(|d| *d <= 232)
                .ok_or_else(|| format!("ROS_DOMAIN_ID must be 0..=232, got '{s}'"))?,
            _ => 0,
        };
        ros2_client::dds::rustdds::set_wire_limits(wire_limits_from_env()?);
        let context = crate::security::secure_context(domain, &self.fqn, self.ros.enclave.as_deref())?;
        // The parameter services are ours (crate::param_services): ros2-client's describe none.
        let mut options = NodeOptions::new().enable_rosout(true).start_parameter_services(false);
        for (k, v) in self.params.declared() {
            options = options.declare_parameter(k, v.clone());
        }
        // Run-time sets (`ros2 param set`): a value is taken when a declared struct has it as a
        // Live field and it passes the start-up checks; the loop applies it on its next cycle.
        // The store also validates every initial value, which is accepted as it is.
        let initial = self.params.declared().clone();
        let checkers = self.checkers;
        let validator = move |name: &str, value: &ros2_client::ParameterValue| -> Result<(), String> {
            if initial.get(name) == Some(value) {
                return Ok(());
            }
            for check in &checkers {
                match check(name, value) {
                    Ok(true) => return Ok(()),
                    Ok(false) => continue,
                    Err(e) => return Err(e.0),
                }
            }
            Err(format!("parameter '{name}' is read-only: it is taken at start-up only"))
        };
        let changes: Arc<Mutex<Vec<(String, ros2_client::ParameterValue)>>> = Default::default();
        // The store runs the set action for every initial value while the node is created: only
        // what is set after that is a change.
        let created = Arc::new(AtomicBool::new(false));
        let (queue, live) = (changes.clone(), created.clone());
        let set_action = move |name: &str, value: &ros2_client::ParameterValue| -> Result<(), String> {
            if live.load(Ordering::SeqCst) {
                queue.lock().unwrap_or_else(|e| e.into_inner()).push((name.to_string(), value.clone()));
            }
            Ok(())
        };
        options = options.parameter_validator(Box::new(validator)).parameter_set_action(Box::new(set_action));
        let node_name = NodeName::new(&self.namespace, &self.name)
            .map_err(|e| format!("invalid node name '{}' in '{}': {e:?}", self.name, self.namespace))?;
        let fqn = node_name.fully_qualified_name();
        let mut node = context.new_node(node_name, options).map_err(|e| format!("cannot create node: {e:?}"))?;
        created.store(true, Ordering::SeqCst);
        let param_services = crate::param_services::ParameterServices::new(&mut node, &fqn, self.declarations)?;
        crate::logging::attach_rosout(node.logging_handle());
        let runtime = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(1)
            .enable_all()
            .build()
            .map_err(|e| e.to_string())?;
        let spinner = node.spinner().map_err(|e| format!("cannot start spinner: {e:?}"))?;
        runtime.spawn(async move {
            if let Err(e) = spinner.spin().await {
                log::error!("spinner stopped: {e:?}");
            }
        });
        let stop = Arc::new(AtomicBool::new(false));
        {
            let stop = stop.clone();
            runtime.spawn(async move {
                use tokio::signal::unix::{signal, SignalKind};
                let (Ok(mut int), Ok(mut term)) = (signal(SignalKind::interrupt()), signal(SignalKind::terminate()))
                else {
                    return;
                };
                tokio::select! { _ = int.recv() => {}, _ = term.recv() => {} }
                stop.store(true, Ordering::SeqCst);
            });
        }
        let use_sim_time = self.common.use_sim_time;
        log::info!("started on ROS_DOMAIN_ID {domain}");
        Ok(SuiteNode {
            node,
            namespace: self.namespace,
            remaps: self.ros.remaps,
            runtime,
            stop,
            realtime: self.realtime,
            longest_interval: Default::default(),
            started: Instant::now(),
            use_sim_time,
            changes,
            param_services,
            fqn,
            endpoints: Vec::new(),
            list_topics: self.app_args.iter().any(|a| a == "--list-topics"),
            _context: context,
        })
    }
}

pub struct SuiteNode {
    pub node: Node,
    namespace: String,
    remaps: Vec<(String, String)>,
    pub runtime: tokio::runtime::Runtime,
    pub stop: Arc<AtomicBool>,
    /// Real-time settings of the `run_at` thread.
    pub realtime: RealTime,
    longest_interval: std::sync::atomic::AtomicU64,
    /// Origin of the node time the logic structs are stepped with.
    started: Instant,
    /// The loop runs on /clock (the `use_sim_time` parameter).
    use_sim_time: bool,
    /// Parameters set at run time, waiting for the loop.
    changes: Arc<Mutex<Vec<(String, ros2_client::ParameterValue)>>>,
    param_services: crate::param_services::ParameterServices,
    /// The node's fully qualified name, the namespace of its private (`~/`) services.
    fqn: String,
    /// Every topic endpoint made through this struct, for `--list-topics`.
    endpoints: Vec<Endpoint>,
    /// `--list-topics`: print `endpoints` at the start of the loop and exit.
    list_topics: bool,
    _context: Context,
}

/// One topic this node writes or reads, with its QoS in words (docs/interfaces.md's table).
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
pub struct Endpoint {
    pub topic: String,
    pub type_name: String,
    pub writes: bool,
    pub qos: String,
}

impl SuiteNode {
    /// The absolute topic name for a default (relative) name, after remapping and namespace.
    pub fn resolve(&self, name: &str) -> String {
        let absolute = |n: &str| {
            if n.starts_with('/') {
                n.to_string()
            } else if self.namespace == "/" {
                format!("/{n}")
            } else {
                format!("{}/{n}", self.namespace)
            }
        };
        let full = absolute(name);
        for (from, to) in &self.remaps {
            if from == name || absolute(from) == full {
                return absolute(to);
            }
        }
        full
    }

    /// A default (relative) topic, service or action name resolved as a ROS 2 name.
    pub fn name(&self, name: &str) -> Result<Name, String> {
        let full = self.resolve(name);
        let (ns, base) = full.rsplit_once('/').unwrap_or(("", &full));
        let ns = if ns.is_empty() { "/" } else { ns };
        Name::new(ns, base).map_err(|e| format!("invalid name '{full}': {e:?}"))
    }

    /// A server of std_srvs/Trigger at the node's private name `~/name`.
    pub fn trigger_server(
        &mut self,
        name: &str,
    ) -> Result<ros2_client::service::Server<TriggerRequest, TriggerResponse>, String> {
        crate::param_services::private_server(&mut self.node, &self.fqn, name, &trigger_type())
    }

    fn topic<M: RosMessage>(&self, name: &str, qos: &QosProfile) -> Result<ros2_client::dds::rustdds::Topic, String> {
        let n = self.name(name)?;
        self.node.create_topic(&n, M::type_name(), qos).map_err(|e| format!("cannot create topic '{name}': {e:?}"))
    }

    fn record<M: RosMessage>(&mut self, name: &str, writes: bool, qos: String) {
        let type_name = format!("{}/{}", M::PACKAGE, M::NAME);
        self.endpoints.push(Endpoint { topic: self.resolve(name), type_name, writes, qos });
    }

    pub fn publisher<M: RosMessage + serde::Serialize>(
        &mut self,
        name: &str,
        qos: QosProfile,
    ) -> Result<Publisher<M>, String> {
        let t = self.topic::<M>(name, &qos)?;
        self.record::<M>(name, true, crate::qos::describe(&qos));
        self.node.create_publisher(&t, Some(qos)).map_err(|e| format!("cannot publish '{name}': {e:?}"))
    }

    pub fn subscription<M: RosMessage + serde::de::DeserializeOwned>(
        &mut self,
        name: &str,
        qos: QosProfile,
    ) -> Result<Subscription<M>, String> {
        let t = self.topic::<M>(name, &qos)?;
        self.record::<M>(name, false, crate::qos::describe(&qos));
        self.node.create_subscription(&t, Some(qos)).map_err(|e| crate::io::cannot_subscribe(name, e))
    }

    /// As [`Self::subscription`], while the node runs (`&self`): a reader wanted only for a
    /// while. Graph tools do not list it (it is not in the node's ros_discovery_info entry).
    pub fn extra_subscription<M: RosMessage + serde::de::DeserializeOwned>(
        &self,
        name: &str,
        qos: QosProfile,
    ) -> Result<Subscription<M>, String> {
        let t = self.topic::<M>(name, &qos)?;
        self.node.create_extra_subscription(&t, Some(qos)).map_err(|e| crate::io::cannot_subscribe(name, e))
    }

    /// As [`Self::subscription`], asking the writers for at most one sample per `period` s (DDS
    /// TIME_BASED_FILTER; 0: every sample). For a node that reads a 1 kHz stream at a lower
    /// rate: a RustDDS writer, as the servo's, then sends it only those samples, which saves
    /// both processes a datagram each for the others. A writer that ignores the filter (Fast
    /// DDS) sends everything, and the node takes the newest as before.
    pub fn subscription_sampled<M: RosMessage + serde::de::DeserializeOwned>(
        &mut self,
        name: &str,
        qos: QosProfile,
        period: f64,
    ) -> Result<Subscription<M>, String> {
        if period <= 0.0 {
            return self.subscription(name, qos);
        }
        let t = self.topic::<M>(name, &qos)?;
        self.record::<M>(name, false, format!("{}, at most one per {period} s", crate::qos::describe(&qos)));
        self.node
            .create_subscription_time_filtered(&t, Some(qos), Duration::from_secs_f64(period))
            .map_err(|e| crate::io::cannot_subscribe(name, e))
    }

    /// `--list-topics`: each endpoint as `topic, type, write|read, QoS`, tab separated and
    /// sorted (docs/interfaces.md's QoS table is generated from and tested against this); exits.
    fn print_endpoints(&self) -> ! {
        let mut all = self.endpoints.clone();
        all.sort();
        all.dedup();
        for e in &all {
            let kind = if e.writes { "write" } else { "read" };
            println!("{}\t{}\t{kind}\t{}", e.topic, e.type_name, e.qos);
        }
        std::process::exit(0)
    }

    /// `t` as the node's time in seconds (monotonic, from the node's creation): the `now` the
    /// node logic is stepped with.
    pub fn seconds(&self, t: Instant) -> f64 {
        t.duration_since(self.started).as_secs_f64()
    }

    /// The parameters set (and accepted) since the last call, in order; empty almost always,
    /// and then free of allocation.
    pub fn parameter_changes(&self) -> Vec<(String, ros2_client::ParameterValue)> {
        std::mem::take(&mut *self.changes.lock().unwrap_or_else(|e| e.into_inner()))
    }

    pub fn stopped(&self) -> bool {
        self.stop.load(Ordering::SeqCst)
    }

    /// Runs `cycle` at `rate_hz` on this thread until SIGINT/SIGTERM or until `cycle` returns
    /// false or [`Flow::Stop`], paced by a [`Pacer`] on the host's monotonic clock, or under
    /// `use_sim_time` by /clock (see [`crate::clock`]). A cycle that returns
    /// [`Flow::Idle`]`(n)` is followed by the next one n periods on. Returns (cycles, missed).
    /// Ends by logging how many malformed messages the process dropped, if any (the periodic
    /// warning is rate-limited, so only this line gives the exact count).
    pub fn run_at<F: Into<Flow>>(&self, rate_hz: f64, cycle: impl FnMut(Tick) -> F) -> (u64, u64) {
        if self.list_topics {
            self.print_endpoints();
        }
        apply_realtime(&self.realtime);
        let counts = if self.use_sim_time {
            self.run_on_sim_time(rate_hz, cycle)
        } else {
            self.run_on_host_time(rate_hz, cycle)
        };
        let dropped = crate::io::malformed_count();
        if dropped > 0 {
            log::info!("dropped {dropped} malformed messages in all");
        }
        counts
    }

    fn run_on_host_time<F: Into<Flow>>(&self, rate_hz: f64, mut cycle: impl FnMut(Tick) -> F) -> (u64, u64) {
        let mut pacer = Pacer::new(rate_hz);
        let mut served = Instant::now();
        while !self.stopped() {
            let now = pacer.wait();
            // The stamp is read with the cycle's start, not when a message is built, so a
            // sample's stamp is the time its value was computed for.
            let tick = Tick { instant: now, t: self.seconds(now), stamp: Time::now(), sim: false };
            // Parameter requests are answered between cycles, every 10 ms at most.
            if now.duration_since(served) >= std::time::Duration::from_millis(10) {
                self.param_services.serve(&self.node);
                served = now;
            }
            match cycle(tick).into() {
                Flow::Continue => {}
                Flow::Idle(periods) => pacer.idle(periods),
                Flow::Stop => break,
            }
        }
        log::debug!(
            "loop: {} cycles, {} missed, longest interval {:.2} ms",
            pacer.cycles,
            pacer.missed,
            pacer.longest.as_secs_f64() * 1e3
        );
        self.longest_interval.store(pacer.longest.as_micros() as u64, Ordering::Relaxed);
        (pacer.cycles, pacer.missed)
    }

    /// The loop under `use_sim_time`: a cycle whenever /clock passes the next deadline, polled
    /// every half millisecond of host time; parameters are served on host time meanwhile, so a
    /// node waiting for its first /clock still answers `ros2 param`. Missed cycles are not
    /// counted here (a coarse /clock skips periods by design); the skips are logged at the end.
    fn run_on_sim_time<F: Into<Flow>>(&self, rate_hz: f64, mut cycle: impl FnMut(Tick) -> F) -> (u64, u64) {
        let mut schedule = crate::clock::SimSchedule::new(rate_hz);
        let (mut cycles, mut served, started) = (0u64, Instant::now(), Instant::now());
        let mut waiting_logged = false;
        log::info!("use_sim_time: the loop runs on /clock ({rate_hz} Hz of clock time)");
        while !self.stopped() {
            let now = Instant::now();
            if now.duration_since(served) >= std::time::Duration::from_millis(10) {
                self.param_services.serve(&self.node);
                served = now;
            }
            let ns = self.node.time_now().to_nanos();
            if !schedule.due(ns) {
                if ns <= 0 && !waiting_logged && started.elapsed() >= Duration::from_secs(2) {
                    log::warn!("use_sim_time: no /clock received yet; the loop waits for it");
                    waiting_logged = true;
                }
                std::thread::sleep(Duration::from_micros(500));
                continue;
            }
            cycles += 1;
            let tick = Tick { instant: now, t: ns as f64 * 1e-9, stamp: crate::clock::time_of_nanos(ns), sim: true };
            // Idle strides are not taken on /clock: a coarse clock already sets the pace.
            if matches!(cycle(tick).into(), Flow::Stop) {
                break;
            }
        }
        log::info!(
            "sim-time loop: {cycles} cycles, {} clock steps longer than a period, clock went back {} times",
            schedule.skipped,
            schedule.went_back
        );
        (cycles, 0)
    }

    /// Longest interval between two cycle starts of the last [`Self::run_at`], in µs.
    pub fn longest_interval_us(&self) -> u64 {
        self.longest_interval.load(Ordering::Relaxed)
    }
}

/// What a cycle asks of the loop that runs it ([`SuiteNode::run_at`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Flow {
    /// The next cycle one period on.
    Continue,
    /// Nothing changes until an input arrives: the next cycle this many periods on, on the same
    /// grid of deadlines. An idle 1 kHz loop spends much of its CPU waking up
    /// (docs/testing.md, idle CPU), so a node at rest wakes a tenth as often.
    Idle(u32),
    Stop,
}

impl From<bool> for Flow {
    fn from(go_on: bool) -> Flow {
        if go_on {
            Flow::Continue
        } else {
            Flow::Stop
        }
    }
}

/// Periods per cycle at `idle_rate_hz` for a loop at `rate_hz` (at least 1; 0 Hz: 1, every
/// cycle).
pub fn idle_stride(rate_hz: f64, idle_rate_hz: f64) -> u32 {
    if idle_rate_hz <= 0.0 {
        return 1;
    }
    (rate_hz / idle_rate_hz).round().clamp(1.0, 1000.0) as u32
}

/// Fixed-rate pacing against absolute deadlines: a cycle that starts more than one period late
/// counts as missed and the schedule skips ahead instead of bursting to catch up.
pub struct Pacer {
    period: Duration,
    next: Instant,
    last_start: Option<Instant>,
    /// Periods the last cycle asked to skip (not counted in `longest`).
    skipped: Duration,
    pub cycles: u64,
    pub missed: u64,
    /// Longest interval between two cycle starts.
    pub longest: Duration,
}

impl Pacer {
    pub fn new(rate_hz: f64) -> Pacer {
        Pacer {
            period: Duration::from_secs_f64(1.0 / rate_hz),
            next: Instant::now(),
            last_start: None,
            skipped: Duration::ZERO,
            cycles: 0,
            missed: 0,
            longest: Duration::ZERO,
        }
    }

    /// Sleeps until the next deadline and returns the cycle's start time.
    pub fn wait(&mut self) -> Instant {
        let now = Instant::now();
        if now < self.next {
            std::thread::sleep(self.next - now);
        } else if now - self.next > self.period {
            self.missed += 1;
            self.next = now;
        }
        let start = Instant::now();
        if let Some(l) = self.last_start {
            self.longest = self.longest.max((start - l).saturating_sub(self.skipped));
        }
        self.skipped = Duration::ZERO;
        self.last_start = Some(start);
        self.cycles += 1;
        self.next += self.period;
        start
    }

    /// The cycle just run asks for the next one `periods` periods on instead of one (an idle
    /// stride): the deadlines stay on the grid, and the longer interval is neither a missed
    /// cycle nor the longest.
    pub fn idle(&mut self, periods: u32) {
        let extra = self.period * periods.saturating_sub(1);
        self.next += extra;
        self.skipped += extra;
    }
}

/// What remote DDS peers can make this process hold: RustDDS's defaults, each replaceable by
/// an environment variable (docs/wire_limits.md). Environment, not ROS parameters: a parameter
/// more made the controller's list_parameters response too large for rclpy (see that page).
pub fn wire_limits_from_env() -> Result<ros2_client::dds::rustdds::WireLimits, String> {
    let mut limits = ros2_client::dds::rustdds::WireLimits::DEFAULT;
    let fields: [(&str, &mut usize, usize, usize); 4] = [
        ("DDS_MAX_SAMPLE_BYTES", &mut limits.max_sample_bytes, 1 << 16, 1 << 30),
        ("DDS_MAX_REASSEMBLY_BYTES", &mut limits.max_reassembly_bytes, 1 << 16, 1 << 32),
        ("DDS_MAX_REMOTE_PARTICIPANTS", &mut limits.max_remote_participants, 1, 100_000),
        ("DDS_MAX_ENDPOINTS_PER_PARTICIPANT", &mut limits.max_endpoints_per_participant, 1, 100_000),
    ];
    for (name, field, lo, hi) in fields {
        if let Ok(text) = std::env::var(name) {
            *field = text
                .trim()
                .parse::<usize>()
                .ok()
                .filter(|v| (lo..=hi).contains(v))
                .ok_or_else(|| format!("{name} must be an integer in {lo}..={hi}, got '{text}'"))?;
        }
    }
    Ok(limits)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_idle_stride_keeps_the_grid_and_is_neither_missed_nor_the_longest_interval() {
        let mut p = Pacer::new(1000.0);
        p.wait();
        let next = p.next;
        p.idle(10);
        assert_eq!(p.next, next + Duration::from_millis(9), "the next deadline is nine periods further");
        p.idle(1);
        assert_eq!(p.next, next + Duration::from_millis(9), "a stride of one changes nothing");
        p.wait();
        assert_eq!(p.missed, 0);
        // The interval was about ten periods; less the nine skipped it is about one.
        assert!(p.longest < Duration::from_millis(5), "longest {:?}", p.longest);
        assert_eq!(p.next, next + Duration::from_millis(10));
        assert_eq!((idle_stride(1000.0, 100.0), idle_stride(1000.0, 0.0), idle_stride(1000.0, 5000.0)), (10, 1, 1));
    }
}
