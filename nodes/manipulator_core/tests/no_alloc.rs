//! The 1 kHz cycle (FK + Jacobian + Hessian + manipulability gradient + regularised null-space
//! solve) must not touch the heap: counted with a global allocator wrapper.

use std::alloc::{GlobalAlloc, Layout, System};

use manipulator_core::kinematics::{forward_kinematics, KinematicsData};
use manipulator_core::redundancy::*;
use manipulator_core::robots::embedded;
use manipulator_core::task::{TaskKind, TaskSpace};
use nalgebra::Vector3;

struct Counting;

thread_local! {
    /// Per thread: whether allocations count now, and how many were counted (the test harness
    /// and the other tests allocate on other threads).
    static COUNTING: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
    static COUNT: std::cell::Cell<usize> = const { std::cell::Cell::new(0) };
}

fn note_allocation() {
    if COUNTING.try_with(|c| c.get()).unwrap_or(false) {
        let _ = COUNT.try_with(|c| c.set(c.get() + 1));
    }
}

/// Allocations made by this thread while running `f`.
fn allocations_in(f: impl FnOnce()) -> usize {
    let before = COUNT.with(|c| c.get());
    COUNTING.with(|c| c.set(true));
    f();
    COUNTING.with(|c| c.set(false));
    COUNT.with(|c| c.get()) - before
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        note_allocation();
        System.alloc(l)
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        System.dealloc(p, l)
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        note_allocation();
        System.realloc(p, l, n)
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn controller_step_does_not_allocate() {
    for (name, task) in [
        ("panda", TaskSpace::full()),
        ("vp6242", TaskSpace::full()),
        ("vp6242", TaskSpace::of_kind(TaskKind::ToolAxis)),
        ("planar3r", TaskSpace::of_kind(TaskKind::PlanarPosition)),
    ] {
        let model = embedded(name).unwrap();
        let n = model.nq();
        let mut cfg = ResolverConfig::new(task);
        cfg.pose_gain = 10.0;
        cfg.regularisation = Regularisation { delta0: 0.01, w0: 0.05 };
        cfg.criterion = CriterionGains { manipulability: 2.0, joint_limits: 1.0 };
        let mut plain = RedundancyResolver::new(&model, cfg.clone()).unwrap();
        cfg.secondary.push(SecondaryTask::PointPosition {
            joint: 1,
            point: Vector3::zeros(),
            axes: [true, false, false],
            gain: 1.0,
        });
        cfg.secondary.push(SecondaryTask::JointPosition { gain: vec![1.0; n] });
        let mut priority = RedundancyResolver::new(&model, cfg).unwrap();
        priority.set_secondary_target(1, &vec![0.1; n], &vec![0.0; n]).unwrap();
        let mut kin = KinematicsData::new(&model);
        let mut q: Vec<f64> = model
            .joints
            .iter()
            .map(|j| if j.lower.is_finite() { 0.5 * (j.lower + j.upper) + 0.1 } else { 0.3 })
            .collect();
        forward_kinematics(&model, &mut kin, &q);
        let mut r = CartesianReference { pose: kin.tip, twist: [0.01, 0.0, -0.01, 0.0, 0.02, 0.0].into() };
        for res in [&mut plain, &mut priority] {
            res.step(&model, &q, &r, 1e-3); // warm-up
            let mut invalid = 0;
            let count = allocations_in(|| {
                for k in 0..1000 {
                    r.pose.pos.x += 1e-5;
                    let rep = res.step(&model, &q, &r, 1e-3);
                    invalid += (rep.status == ResolverStatus::InvalidInput) as usize;
                    q.copy_from_slice(res.q_next.as_slice());
                    if k == 500 && !task.is_tool_axis() {
                        res.computed_acceleration(&model, &q, &[0.1; 7][..n], &nalgebra::Vector6::zeros()).unwrap();
                    }
                }
            });
            assert_eq!(invalid, 0);
            assert_eq!(count, 0, "{name}: {count} heap allocations in 1000 cycles");
        }
    }
}

#[test]
fn bounded_steps_do_not_allocate() {
    // Every branch of the bounds: the one-degree-of-freedom programme (panda on the pose,
    // planar 3R on (x, y), vp6242 with none), the joint-by-joint saturation (panda on the
    // position, four free), the singularity probe; each asked for far more than its joints
    // can do.
    for (name, task) in [
        ("panda", TaskSpace::full()),
        ("panda", TaskSpace::of_kind(TaskKind::Position)),
        ("panda", TaskSpace::of_kind(TaskKind::ToolAxis)),
        ("vp6242", TaskSpace::full()),
        ("planar3r", TaskSpace::of_kind(TaskKind::PlanarPosition)),
    ] {
        let model = embedded(name).unwrap();
        let n = model.nq();
        let mut cfg = ResolverConfig::new(task);
        cfg.pose_gain = 10.0;
        cfg.max_acceleration = vec![5.0; n];
        // Always below `lower`: the probe (gradient of w) runs every cycle.
        cfg.singularity = SingularityScaling { lower: 1e6, hard: 1e-3 };
        cfg.secondary.push(SecondaryTask::JointPosition { gain: vec![50.0; n] });
        let mut res = RedundancyResolver::new(&model, cfg).unwrap();
        res.set_secondary_target(0, &vec![0.0; n], &vec![0.0; n]).unwrap();
        let mut kin = KinematicsData::new(&model);
        let mut q: Vec<f64> = model
            .joints
            .iter()
            .map(|j| if j.lower.is_finite() { 0.5 * (j.lower + j.upper) + 0.3 } else { 0.3 })
            .collect();
        forward_kinematics(&model, &mut kin, &q);
        let r = CartesianReference { pose: kin.tip, twist: [3.0, -2.0, 2.0, 4.0, 3.0, -5.0].into() };
        res.step(&model, &q, &r, 1e-3); // warm-up
        let mut bounded = 0;
        let count = allocations_in(|| {
            for _ in 0..300 {
                let rep = res.step(&model, &q, &r, 1e-3);
                bounded += (rep.saturated > 0 || rep.task_scale < 1.0) as usize;
                q.copy_from_slice(res.q_next.as_slice());
            }
        });
        assert_eq!(count, 0, "{name} {task:?}: {count} heap allocations in 300 bounded cycles");
        assert!(bounded > 250, "{name}: bounds met in {bounded} of 300 cycles");
    }
}

#[test]
fn dynamics_plant_and_joint_control_do_not_allocate() {
    use manipulator_core::dynamics::{crba, forward_dynamics, rnea, DynamicsData, Friction};
    use manipulator_core::joint_control::{ControlLaw, JointControlConfig, JointController, NominalModel};
    use manipulator_core::motor::{DcMotorArm, MotorParams};
    let model = embedded("panda").unwrap();
    let n = model.nq();
    let q = [0.1, -0.5, 0.2, -2.0, 0.3, 1.5, 0.6];
    let qd = [0.2; 7];
    let motor = MotorParams {
        ra: 1.2,
        la: 0.6e-3,
        kt: 0.1,
        ke: 0.1,
        im: 6e-5,
        kam: 1e-5,
        gear: 0.01,
        kal: 0.2,
        v_max: 48.0,
        i_max: f64::INFINITY,
        k_dur: 0.0,
    };
    let mut d = DynamicsData::new(&model);
    let fr = Friction { viscous: vec![0.1; n], coulomb: vec![0.05; n] };
    let mut arm = DcMotorArm::new(&model, vec![motor; n], fr.clone(), &q).unwrap();
    let mut ctl = JointController::new(
        JointControlConfig {
            law: ControlLaw::ComputedTorque,
            kp: vec![],
            kd: vec![],
            ki: vec![],
            wn: 40.0,
            xi: 1.0,
            gravity_compensation: false,
            model_at_reference: false,
            model_update_every: 1,
            cartesian: None,
        },
        NominalModel { model: model.clone(), motors: vec![motor; n], friction: fr.clone() },
    )
    .unwrap();
    let mut va = [0.0; 7];
    let zeros = [0.0; 7];
    ctl.compute(&q, &qd, &q, &zeros, &zeros, 1e-3, &mut va);
    arm.step(&model, &va, 1e-4);
    let mut ok = true;
    let count = allocations_in(|| {
        for _ in 0..1000 {
            rnea(&model, &mut d, &q, &qd, &zeros);
            crba(&model, &mut d, &q);
            ok &= forward_dynamics(&model, &mut d, &q, &qd, &zeros, &fr, &zeros);
            ctl.compute(&q, &qd, &q, &zeros, &zeros, 1e-3, &mut va);
            arm.step(&model, &va, 1e-4);
        }
    });
    assert!(ok);
    assert_eq!(count, 0, "{count} heap allocations in 1000 dynamics/plant/control cycles");
    // The servo's task-space laws (seed 000 §5.4) too.
    use manipulator_core::force::ImpedanceLaw;
    for (law, impedance) in [
        (ControlLaw::Stiffness, ImpedanceLaw::LowSpeed),
        (ControlLaw::Impedance, ImpedanceLaw::Full),
        (ControlLaw::Impedance, ImpedanceLaw::Simplified),
    ] {
        let task = manipulator_core::TaskSpace::of_kind(manipulator_core::task::TaskKind::Pose);
        let gains =
            manipulator_core::force::ImpedanceGains::diagonal(&[2.0; 6], &[60.0; 6], &[500.0; 6], &[1.0; 6]).unwrap();
        let cartesian = Some(manipulator_core::joint_control::CartesianGains { task, gains, impedance });
        let cfg = JointControlConfig { law, cartesian, ..ctl.config.clone() };
        let mut c = JointController::new(cfg, ctl.nominal.clone()).unwrap();
        let (q_ref, w) = ([0.1; 7], [1.0, 2.0, 3.0, 0.1, 0.2, 0.3].into());
        c.compute(&q, &qd, &q_ref, &zeros, &zeros, 1e-3, &mut va);
        let count = allocations_in(|| {
            for _ in 0..1000 {
                c.set_wrench(&w);
                c.compute(&q, &qd, &q_ref, &zeros, &zeros, 1e-3, &mut va);
            }
        });
        assert!(va.iter().all(|v| v.is_finite() && *v != 0.0), "{law:?}: {va:?}");
        assert_eq!(count, 0, "{law:?}: {count} heap allocations in 1000 cycles");
    }
}

#[test]
fn the_counter_sees_an_allocation() {
    let n = allocations_in(|| {
        let v = std::hint::black_box(vec![1u8; 10]);
        drop(v);
    });
    assert_eq!(n, 1);
}

#[test]
fn force_laws_do_not_allocate() {
    use manipulator_core::dynamics::DynamicsData;
    use manipulator_core::force::*;
    // Every law on the redundant panda with a null-space torque (the widest path).
    let model = embedded("panda").unwrap();
    let task = TaskSpace::full();
    let mut dd = DynamicsData::new(&model);
    let mut fd = ForceData::new(&model, &task);
    let q = [0.1, -0.5, 0.2, -2.0, 0.3, 1.5, 0.6];
    let qd = [0.2; 7];
    let six = [0.01, -0.02, 0.01, 0.05, 0.0, -0.03];
    let gains = ImpedanceGains::diagonal(&[2.0; 6], &[40.0; 6], &[500.0; 6], &[1.0; 6]).unwrap();
    let sel = Selection::new([true, true, false, true, true, true], nalgebra::Matrix3::identity()).unwrap();
    let hg = HybridGains::uniform(400.0, 40.0, 1.0, 5.0, 30.0, 1.5);
    let mut hybrid = HybridForcePosition::new(sel, hg).unwrap();
    let mut adm = Admittance::new(&[2.0; 6], &[40.0; 6], &[500.0; 6], 1e-3).unwrap();
    let k = nalgebra::DMatrix::from_diagonal_element(6, 6, 500.0);
    let input = ForceInput {
        q: &q,
        qd: &qd,
        error: &six,
        error_rate: &six,
        reference_acceleration: &six,
        wrench: &six,
        null_torque: Some(&qd),
    };
    let mut ok = true;
    let count = allocations_in(|| {
        for _ in 0..200 {
            for law in [ImpedanceLaw::Full, ImpedanceLaw::Simplified, ImpedanceLaw::LowSpeed] {
                ok &= impedance_torque(&model, &mut dd, &mut fd, &task, &gains, law, &input).is_ok();
            }
            ok &= hybrid.step(&model, &mut dd, &mut fd, &input, &six, &six, 1e-3).is_ok();
            ok &= stiffness_torque(&model, &mut dd, &mut fd, &task, &k, &q, &qd).is_ok();
            adm.step(&six);
            // A live change of the gains is taken in the cycle, in place.
            ok &= adm.set_gains(&[2.0; 6], &[40.0; 6], &[400.0 + q[0]; 6]).is_ok();
        }
    });
    assert!(ok, "a force law failed on a regular configuration");
    assert_eq!(count, 0, "{count} heap allocations in 200 cycles of the force laws");
}
