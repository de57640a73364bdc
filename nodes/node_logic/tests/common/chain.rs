//! The suite's chain in one process on a fake clock: generator → controller → servo on the
//! DC-motor plant, each hop one cycle late as over DDS at 1 kHz. What the four processes do,
//! judged from the plant's state, without the processes (their tests judge the real ones).
#![allow(dead_code)]

use manipulator_core::actuator::{actuator_limits, tightened};
use manipulator_core::joint_control::ControlLaw;
use manipulator_core::kinematics::{forward_kinematics, KinematicsData};
use manipulator_core::motor::MotorParams;
use manipulator_core::planning::MotionLimits;
use manipulator_core::plant::{DcMotorConfig, PlantConfig};
use manipulator_core::redundancy::RedundancyResolver;
use manipulator_core::task::TaskSpace;
use manipulator_core::RobotModel;
use node_logic::joint_servo::{JointCommand, JointServo, ServoParams};
use node_logic::kinematic_controller::{
    AccelerationLaw, ControllerInput, ControllerParams, KinematicController, Source, StampedReference,
};
use node_logic::trajectory_generator::{GeneratorInput, GeneratorParams, GoalRequest, Reference, TrajectoryGenerator};
use node_logic::types::GoalState;

pub const RATE: f64 = 1000.0;

/// The motors of config/planar3r.yaml (the servo's defaults).
pub fn planar3r_motor() -> MotorParams {
    MotorParams {
        ra: 1.2,
        la: 6e-4,
        kt: 0.07,
        ke: 0.07,
        im: 6e-5,
        kam: 1e-5,
        gear: 0.01,
        kal: 0.2,
        v_max: 48.0,
        i_max: f64::INFINITY,
        k_dur: 0.0,
    }
}

/// The DC-motor plant of config/planar3r.yaml: computed torque at ωn = 40, ξ = 1.
pub fn dc_motor_plant(n: usize, motor: MotorParams) -> PlantConfig {
    PlantConfig::DcMotor(Box::new(DcMotorConfig {
        motors: vec![motor; n],
        law: ControlLaw::ComputedTorque,
        natural_frequency: 40.0,
        damping_ratio: 1.0,
        ki: 0.0,
        gravity_compensation: false,
        model_at_reference: false,
        model_update_every: 1,
        viscous_friction: vec![0.0; n],
        coulomb_friction: vec![0.0; n],
        nominal_mass_scale: 1.0,
        nominal_friction: true,
        contact: Default::default(),
        sensor: Default::default(),
        compliance: None,
        cartesian: None,
    }))
}

pub fn servo_params() -> ServoParams {
    ServoParams {
        rate_hz: RATE,
        substeps: 10,
        command_timeout: 0.05,
        hold_periods: 25,
        stop_deceleration: 10.0,
        resume_tolerance: 0.1,
        resume_speed: 1.0,
        status_rate_hz: 10.0,
        external_wrench_duration: 0.1,
        max_contact_force: 0.0,
        wrench_tare_samples: 0,
        max_acceleration: Vec::new(),
    }
}

pub fn controller_params() -> ControllerParams {
    ControllerParams {
        rate_hz: RATE,
        reference_timeout: 0.05,
        jog_timeout: 0.1,
        state_timeout: 0.5,
        max_tracking_error: 0.2,
        status_rate_hz: 10.0,
        idle_command_rate_hz: 100.0,
        max_catch_up: 0.025,
        late_restart: 0.05,
        velocity_feedback_gain: 0.0,
        acceleration: Default::default(),
    }
}

/// The generator's parameters of config/planar3r.yaml's tolerances and timeouts.
pub fn generator_params(task: TaskSpace, limits: MotionLimits) -> GeneratorParams {
    GeneratorParams {
        task,
        limits,
        position_tolerance: 0.001,
        orientation_tolerance: 0.01,
        joint_tolerance: 0.001,
        settle_timeout: 3.0,
        state_timeout: 0.5,
        controller_timeout: 0.5,
        check_reachability: true,
        status_rate_hz: 10.0,
        feedback_period: 0.05,
        time_scale_rate: 5.0,
    }
}

#[derive(Debug, Clone, Copy, Default)]
pub struct ChainOptions {
    /// The controller skips three cycles out of every this many (a stalled process).
    pub controller_stall_every: Option<u64>,
    /// The controller stopped for longer: `count` pauses of `cycles` cycles each, `every`
    /// cycles apart from cycle `first` (a SIGSTOP, or a stall of the whole machine).
    pub controller_pauses: Option<Pauses>,
    /// The run ends here (s) if the goal has not.
    pub time_limit: f64,
    /// The controller's q̈*.
    pub acceleration: AccelerationLaw,
}

#[derive(Debug, Clone, Copy)]
pub struct Pauses {
    pub first: u64,
    pub every: u64,
    pub count: u64,
    pub cycles: u64,
}

impl Pauses {
    fn covers(&self, k: u64) -> bool {
        k >= self.first && (k - self.first) / self.every < self.count && (k - self.first) % self.every < self.cycles
    }
}

/// One sample of the measured arm.
#[derive(Debug, Clone)]
pub struct Sample {
    pub t: f64,
    pub q: Vec<f64>,
    pub qd: Vec<f64>,
    /// The tip position of the measured q.
    pub tip: [f64; 3],
    pub voltage: Vec<f64>,
    /// The servo's reference q* this cycle and the tip position of it.
    pub q_ref: Vec<f64>,
    pub tip_ref: [f64; 3],
}

#[derive(Debug)]
pub struct Run {
    pub samples: Vec<Sample>,
    pub end: GoalState,
    pub reason: String,
    /// Time of the goal's end (s after it was sent).
    pub end_time: f64,
    /// The smallest time scale in the generator's answers.
    pub slowest: f64,
}

impl Run {
    /// The largest |q̇ᵢ| / limitᵢ over the run.
    pub fn worst_speed_ratio(&self, model: &RobotModel) -> f64 {
        let mut worst: f64 = 0.0;
        for s in &self.samples {
            for (v, j) in s.qd.iter().zip(&model.joints) {
                worst = worst.max(v.abs() / j.max_velocity);
            }
        }
        worst
    }

    /// Samples with some armature voltage at its limit.
    pub fn saturated_samples(&self, v_max: f64) -> usize {
        self.samples.iter().filter(|s| s.voltage.iter().any(|v| v.abs() >= v_max * 0.999)).count()
    }
}

/// Runs one goal from `q0` through the chain until it ends (at most `options.time_limit` s).
pub fn run_goal(
    model: &RobotModel,
    resolver: RedundancyResolver,
    limits: MotionLimits,
    plant: &PlantConfig,
    q0: &[f64],
    goal: GoalRequest,
    options: ChainOptions,
) -> Run {
    let limit = options.time_limit;
    let dt = 1.0 / RATE;
    // The generator and the controller plan within what the motors keep, as the nodes do.
    let tight = match plant {
        PlantConfig::DcMotor(c) => tightened(model, &actuator_limits(model, &c.motors)),
        _ => model.clone(),
    };
    let mut gen = TrajectoryGenerator::new(&tight, generator_params(resolver.config.task, limits), 0.0);
    let params = ControllerParams { acceleration: options.acceleration, ..controller_params() };
    let mut ctrl = KinematicController::new(&tight, params, resolver);
    let (mut servo, _) = JointServo::new(model, servo_params(), plant, q0).expect("servo");
    let mut kin = KinematicsData::new(model);
    // What is "on the wire" between the processes (sent this cycle, taken the next).
    let mut q_meas: Vec<f64> = q0.to_vec();
    let mut cart: Option<StampedReference> = None;
    let mut joint: Option<(Vec<f64>, Vec<f64>)> = None;
    let mut command: Option<JointCommand> = None;
    let mut time_scale: Option<f64> = None;
    // A paused controller's stale sample, and the newest one held back for the next cycle.
    let mut waiting: Option<(u64, StampedReference)> = None;
    let mut cart_next: Option<StampedReference> = None;
    let mut slowest: f64 = 1.0;
    let mut goals = vec![goal];
    let mut samples = Vec::new();
    let mut k = 0u64;
    loop {
        k += 1;
        let now = k as f64 * dt;
        if now > limit {
            return Run { samples, end: GoalState::Executing, reason: "time limit".into(), end_time: now, slowest };
        }
        // Servo first: it takes the command sent last cycle.
        let out = servo.step(now, command.take().map(Ok));
        let q_new = out.position.to_vec();
        let qd_new = out.velocity.to_vec();
        let voltage = out.voltage.map(|v| v.to_vec()).unwrap_or_default();
        forward_kinematics(model, &mut kin, &q_new);
        let tip = [kin.tip.pos[0], kin.tip.pos[1], kin.tip.pos[2]];
        let q_ref = servo.reference().0.to_vec();
        forward_kinematics(model, &mut kin, &q_ref);
        let tip_ref = [kin.tip.pos[0], kin.tip.pos[1], kin.tip.pos[2]];
        samples.push(Sample { t: now, q: q_new.clone(), qd: qd_new, tip, voltage, q_ref, tip_ref });
        let input = ControllerInput {
            joint_state: Some(Ok(q_meas.clone())),
            cartesian: cart.take().or(cart_next.take()).map(Ok),
            joint: joint.take().map(Ok),
            jog: None,
            wrench: None,
            ..Default::default()
        };
        // A stalled controller process: no cycle for three periods (the other nodes run on).
        let stalled = options.controller_stall_every.is_some_and(|every| k % every < 3);
        let paused = options.controller_pauses.is_some_and(|p| p.covers(k));
        if paused {
            // The process stopped, its reader too: the first cycle after takes the sample
            // that arrived before the stop, stamped then (the newest arrives a cycle later).
            if waiting.is_none() {
                waiting = input.cartesian.and_then(Result::ok).map(|c| (k, c));
            }
            cart = None;
        } else if stalled {
            cart = None;
        } else if let Some(o) = ctrl.step(now, {
            let mut input = input;
            if let Some((sent, mut c)) = waiting.take() {
                c.age = (k - sent) as f64 * dt;
                input.cartesian = Some(Ok(c));
                cart_next = cart.take();
            }
            input
        }) {
            time_scale = (o.source == Some(Source::Cartesian)).then_some(o.time_scale);
            // As the node: only the commands the controller sends (at rest, a few a second).
            command = o.command.then(|| JointCommand {
                position: o.position.to_vec(),
                velocity: o.velocity.to_vec(),
                acceleration: o.acceleration.to_vec(),
                age: 0.0,
            });
        }
        let g = gen.step(
            now,
            GeneratorInput {
                joint_state: Some(Ok(q_meas.clone())),
                controller_heard: true,
                servo_status: None,
                goals: std::mem::take(&mut goals),
                time_scale: time_scale.take(),
                force_axes: None,
                cancel: None,
            },
        );
        for a in g.answers {
            slowest = slowest.min(a.time_scale);
            if matches!(a.state, GoalState::Reached | GoalState::Aborted | GoalState::Rejected) {
                return Run { samples, end: a.state, reason: a.reason.clone(), end_time: now, slowest };
            }
        }
        match g.reference {
            Some((Reference::Cartesian(c), id)) => {
                cart = Some(StampedReference {
                    reference: manipulator_core::redundancy::CartesianReference { pose: c.pose, twist: c.twist },
                    stamp: (0, 0),
                    goal_id: id,
                    accel: c.accel,
                    age: 0.0,
                })
            }
            Some((Reference::Joint { position, velocity, .. }, _)) => {
                joint = Some((position.to_vec(), velocity.to_vec()))
            }
            None => {}
        }
        q_meas = q_new;
    }
}
