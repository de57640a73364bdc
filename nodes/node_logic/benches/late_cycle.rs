//! What a late cycle of the kinematic controller costs (issue 17). A cycle that starts `k`
//! periods after the last one makes one resolver step for each period it missed, each toward
//! the Cartesian reference of its own time (up to `MAX_STEP_PERIODS`), so that q* comes back
//! where the servo moved its reference on to. Ids `late_cycle/<robot>/<k>`: one whole
//! `KinematicController::step` (inputs taken, watchdogs, `k` resolver steps, status) on a
//! Cartesian stream that circles the start pose, the measured state where the last cycle
//! commanded. `k` = 1 is a cycle on time; the cost of `k` = 25 against 1 is the price of the
//! catch-up, and it must fit in the period that follows.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use std::hint::black_box;

use manipulator_core::kinematics::{forward_kinematics, KinematicsData};
use manipulator_core::redundancy::{
    CartesianReference, CriterionGains, RedundancyResolver, Regularisation, ResolverConfig,
};
use manipulator_core::robots::embedded;
use manipulator_core::task::{TaskKind, TaskSpace};
use node_logic::kinematic_controller::{ControllerInput, KinematicController, StampedReference};

// The suite's parameters as the logic tests set them up (config/planar3r.yaml's).
#[path = "../tests/common/chain.rs"]
mod chain;
use chain::RATE;

/// The controller as config/planar3r.yaml sets it up (1 kHz, its timeouts), with pose gain
/// 20/s, regularised near singularities, manipulability in the null space, and an acceleration
/// bound of 50 rad/s².
fn controller(robot: &str, task: TaskSpace) -> (manipulator_core::RobotModel, KinematicController) {
    let model = embedded(robot).unwrap();
    let mut c = ResolverConfig::new(task);
    c.pose_gain = 20.0;
    c.regularisation = Regularisation { delta0: 0.01, w0: 0.01 };
    c.criterion = CriterionGains { manipulability: 1.0, joint_limits: 0.0 };
    c.max_acceleration = vec![50.0; model.nq()];
    let resolver = RedundancyResolver::new(&model, c).unwrap();
    let k = KinematicController::new(&model, chain::controller_params(), resolver);
    (model, k)
}

fn benches(c: &mut Criterion) {
    let mut g = c.benchmark_group("late_cycle");
    for (robot, task, q0) in [
        ("planar3r", TaskSpace::of_kind(TaskKind::PlanarPosition), vec![0.3, 0.5, 0.3]),
        ("panda", TaskSpace::full(), vec![0.0, -0.4, 0.0, -2.0, 0.0, 1.6, 0.8]),
    ] {
        let p = chain::controller_params();
        for late in [1, 5, (p.max_catch_up * p.rate_hz).round() as usize] {
            let (model, mut ctrl) = controller(robot, task);
            let mut kin = KinematicsData::new(&model);
            forward_kinematics(&model, &mut kin, &q0);
            let start = kin.tip;
            let mut q = q0.clone();
            let mut t = 0.0;
            ctrl.step(t, ControllerInput { joint_state: Some(Ok(q.clone())), ..Default::default() });
            let (radius, omega) = (0.02, 2.0); // 4 cm/s around the start position
            let mut seq = 0u32;
            g.bench_function(BenchmarkId::new(robot, late), |b| {
                b.iter(|| {
                    t += late as f64 / RATE;
                    seq += 1;
                    let (s, co) = (omega * t).sin_cos();
                    let mut reference = CartesianReference { pose: start, twist: [0.0; 6].into() };
                    reference.pose.pos.x += radius * (co - 1.0);
                    reference.pose.pos.y += radius * s;
                    reference.twist[0] = -radius * omega * s;
                    reference.twist[1] = radius * omega * co;
                    let input = ControllerInput {
                        joint_state: Some(Ok(q.clone())),
                        cartesian: Some(Ok(StampedReference {
                            reference,
                            stamp: (seq as i32, 0),
                            goal_id: 1,
                            accel: [0.0; 6].into(),
                            age: 0.0,
                        })),
                        ..Default::default()
                    };
                    let out = ctrl.step(black_box(t), input).unwrap();
                    q.copy_from_slice(out.position);
                })
            });
        }
    }
    g.finish();
}

criterion_group!(late_cycle, benches);
criterion_main!(late_cycle);
