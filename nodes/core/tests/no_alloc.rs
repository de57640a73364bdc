//! The 1 kHz cycle (FK + Jacobian + Hessian + manipulability gradient + regularised null-space
//! solve) must not touch the heap: counted with a global allocator wrapper.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use manipulator_core::kinematics::{forward_kinematics, KinematicsData};
use manipulator_core::redundancy::*;
use manipulator_core::robots::embedded;
use manipulator_core::task::{TaskKind, TaskSpace};
use nalgebra::Vector3;

struct Counting;
static ALLOCS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::SeqCst);
        System.alloc(l)
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        System.dealloc(p, l)
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::SeqCst);
        System.realloc(p, l, n)
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn controller_step_does_not_allocate() {
    for (name, task) in [("panda", TaskSpace::full()), ("vp6242", TaskSpace::full()), ("planar3r", TaskSpace::of_kind(TaskKind::PlanarPosition))] {
        let model = embedded(name).unwrap();
        let n = model.nq();
        let mut cfg = ResolverConfig::new(task);
        cfg.pose_gain = 10.0;
        cfg.regularisation = Regularisation { delta0: 0.01, w0: 0.05 };
        cfg.criterion = CriterionGains { manipulability: 2.0, joint_limits: 1.0 };
        let mut plain = RedundancyResolver::new(&model, cfg.clone()).unwrap();
        cfg.secondary.push(SecondaryTask::PointPosition { joint: 1, point: Vector3::zeros(), axes: [true, false, false], gain: 1.0 });
        cfg.secondary.push(SecondaryTask::JointPosition { gain: vec![1.0; n] });
        let mut priority = RedundancyResolver::new(&model, cfg).unwrap();
        priority.set_secondary_target(1, &vec![0.1; n], &vec![0.0; n]).unwrap();
        let mut kin = KinematicsData::new(&model);
        let mut q: Vec<f64> = model.joints.iter().map(|j| if j.lower.is_finite() { 0.5 * (j.lower + j.upper) + 0.1 } else { 0.3 }).collect();
        forward_kinematics(&model, &mut kin, &q);
        let mut r = CartesianReference { pose: kin.tip, twist: [0.01, 0.0, -0.01, 0.0, 0.02, 0.0] };
        for res in [&mut plain, &mut priority] {
            res.step(&model, &q, &r, 1e-3); // warm-up
            let before = ALLOCS.load(Ordering::SeqCst);
            for k in 0..1000 {
                r.pose.pos.x += 1e-5;
                let rep = res.step(&model, &q, &r, 1e-3);
                assert_ne!(rep.status, ResolverStatus::InvalidInput);
                q.copy_from_slice(res.q_next.as_slice());
                if k == 500 {
                    res.computed_acceleration(&model, &q, &[0.1; 7][..n], &[0.0; 6]).unwrap();
                }
            }
            let after = ALLOCS.load(Ordering::SeqCst);
            assert_eq!(after - before, 0, "{name}: {} heap allocations in 1000 cycles", after - before);
        }
    }
}
