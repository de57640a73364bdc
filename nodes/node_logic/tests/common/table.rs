//! A VP6242 rig on a fake clock for the force tests: the kinematic controller and the servo's
//! DC-motor plant with a table in its contact world, each hop one cycle late as over DDS at
//! 1 kHz. Judged from the plant: its joint positions and its wrist sensor.
#![allow(dead_code)]

use manipulator_core::contact::{ContactPlane, ContactWorld};
use manipulator_core::kinematics::{forward_kinematics, KinematicsData};
use manipulator_core::plant::{DcMotorConfig, PlantConfig};
use manipulator_core::redundancy::{RedundancyResolver, Regularisation, ResolverConfig};
use manipulator_core::robots::embedded;
use manipulator_core::spatial::Frame;
use manipulator_core::task::{TaskKind, TaskSpace};
use manipulator_core::{RobotModel, Wrench};
use nalgebra::Vector3;
use node_logic::hybrid_force::{ForceAnswer, ForceParams, ForceRequest, ForceState, HybridForce};
use node_logic::joint_servo::{JointCommand, JointServo};
use node_logic::kinematic_controller::{ControllerInput, KinematicController, StampedReference};
use node_logic::wrench::FrameWrench;

pub const DT: f64 = 1e-3;
/// config/vp6242.yaml's start with the wrist turned so that the tool points straight down
/// (q2 + q3 + q5 = π).
pub const Q0: [f64; 6] = [0.0, 0.3, 1.6, 0.0, std::f64::consts::PI - 1.9, 0.0];
/// The table: 5 mm under the tool, 100 N·s/m, Coulomb friction 0.2; 20 kN/m unless given.
pub const GAP: f64 = 0.005;
pub const K_TABLE: f64 = 2e4;

/// The force loop of config/scenarios/seed_hybrid_polish.yaml (contact timeout 2 s).
pub fn params() -> ForceParams {
    ForceParams {
        gain: 5e-4,
        integral_gain: 0.0,
        max_speed: 0.01,
        touch_speed: 0.005,
        approach_acceleration: 0.5,
        bandwidth: 0.0,
        moment_gain: 0.1,
        max_angular_speed: 0.1,
        max_moment: 5.0,
        contact_force: 1.0,
        contact_timeout: 2.0,
        max_force: 50.0,
        wrench_timeout: 0.5,
        feedback_period: 0.05,
    }
}

pub fn tip(model: &RobotModel, q: &[f64]) -> Frame {
    let mut k = KinematicsData::new(model);
    forward_kinematics(model, &mut k, q);
    k.tip
}

pub struct Rig {
    pub model: RobotModel,
    pub servo: JointServo,
    pub ctrl: KinematicController,
    pub t: f64,
    pub command: Option<JointCommand>,
    pub q: Vec<f64>,
    pub wrench: Wrench,
    pub answers: Vec<(f64, ForceAnswer)>,
}

impl Rig {
    /// `law` sets the servo's control law on the DC-motor plant; `table`: the stiffness (N/m)
    /// of a table `GAP` under the tool, or free space.
    pub fn new(law: impl FnOnce(&mut DcMotorConfig), table: Option<f64>) -> Rig {
        Rig::with_table(law, table.map(|k| (k, Vector3::z())))
    }

    /// As [`Rig::new`], the table's surface normal `(stiffness, normal)` given (a slope).
    pub fn with_table(law: impl FnOnce(&mut DcMotorConfig), table: Option<(f64, Vector3<f64>)>) -> Rig {
        Rig::with_table_at(law, table, GAP)
    }

    /// As [`Rig::with_table`], the table `gap` (m) under the tool.
    pub fn with_table_at(law: impl FnOnce(&mut DcMotorConfig), table: Option<(f64, Vector3<f64>)>, gap: f64) -> Rig {
        let model = embedded("vp6242").unwrap();
        let p0 = tip(&model, &Q0).pos;
        let mut plant = super::chain::dc_motor_plant(6, super::chain::planar3r_motor());
        if let PlantConfig::DcMotor(c) = &mut plant {
            law(c);
            if let Some((k, normal)) = table {
                let top = ContactPlane::new(p0 - Vector3::new(0.0, 0.0, gap), normal, k, 100.0, 0.2).unwrap();
                c.contact = ContactWorld { planes: vec![top], ..Default::default() };
            }
        }
        let (servo, _) = JointServo::new(&model, super::chain::servo_params(), &plant, &Q0).unwrap();
        let mut c = ResolverConfig::new(TaskSpace::of_kind(TaskKind::Pose));
        c.pose_gain = 20.0;
        c.regularisation = Regularisation { delta0: 1e-4, w0: 2e-3 };
        c.max_acceleration = vec![50.0; 6];
        let resolver = RedundancyResolver::new(&model, c).unwrap();
        let ctrl = KinematicController::new(&model, super::chain::controller_params(), resolver)
            .with_force(HybridForce::new(params()));
        Rig { model, servo, ctrl, t: 0.0, command: None, q: Q0.to_vec(), wrench: Wrench::zeros(), answers: Vec::new() }
    }

    /// One period: the servo takes the last command, the controller the last measurement.
    pub fn step(&mut self, cart: Option<StampedReference>, force_goal: Option<ForceRequest>) {
        let out = self.servo.step(self.t, self.command.take().map(Ok));
        let (q_meas, w) = (self.q.clone(), self.wrench);
        self.q = out.position.to_vec();
        self.wrench = out.wrench.unwrap();
        let input = ControllerInput {
            joint_state: Some(Ok(q_meas)),
            cartesian: cart.map(Ok),
            wrench: Some(Ok(FrameWrench { wrench: w, in_tool_frame: true })),
            force_goal,
            ..Default::default()
        };
        if let Some(o) = self.ctrl.step(self.t, input) {
            self.answers.extend(o.force.iter().map(|a| (self.t, a.clone())));
            self.command = Some(JointCommand {
                position: o.position.to_vec(),
                velocity: o.velocity.to_vec(),
                acceleration: o.acceleration.to_vec(),
                age: 0.0,
            });
        }
        self.t += DT;
    }

    /// The normal force the tool exerts on the table (N): the table pushes the tool up by as
    /// much, F_z of the sensor's wrench on the tool in the base frame.
    pub fn pressing(&self) -> f64 {
        let r = tip(&self.model, &self.q).rot;
        (r * Vector3::new(self.wrench[0], self.wrench[1], self.wrench[2])).z
    }

    pub fn states(&self) -> Vec<ForceState> {
        self.answers.iter().map(|a| a.1.state).collect()
    }
}
