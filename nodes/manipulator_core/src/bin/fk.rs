//! Prints the tip pose (xyz, rpy, quaternion) and manipulability of a shipped robot at a joint
//! configuration: `fk panda 0 -0.785 0 -2.356 0 1.571 0.785`.

use manipulator_core::kinematics::{fk_and_jacobian, KinematicsData};
use manipulator_core::manipulability::ManipulabilityWorkspace;
use manipulator_core::robots::embedded;
use manipulator_core::task::TaskSpace;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let fail = |m: String| -> ! {
        eprintln!("error: {m}\nusage: fk ROBOT Q1 Q2 ...");
        std::process::exit(2)
    };
    let Some(name) = args.first() else { fail("no robot given".into()) };
    let model = embedded(name).unwrap_or_else(|e| fail(e.to_string()));
    let q: Vec<f64> =
        args[1..].iter().map(|a| a.parse().unwrap_or_else(|_| fail(format!("'{a}' is not a number")))).collect();
    if q.len() != model.nq() {
        fail(format!("{name} has {} joints, got {} values", model.nq(), q.len()));
    }
    let mut d = KinematicsData::new(&model);
    fk_and_jacobian(&model, &mut d, &q);
    let r = nalgebra::Rotation3::from_matrix_unchecked(d.tip.rot);
    let (roll, pitch, yaw) = r.euler_angles();
    let uq = nalgebra::UnitQuaternion::from_rotation_matrix(&r);
    let mut ws = ManipulabilityWorkspace::new(&model, TaskSpace::full());
    ws.load_task_jacobian(&d);
    println!("xyz {:.6} {:.6} {:.6}", d.tip.pos.x, d.tip.pos.y, d.tip.pos.z);
    println!("rpy {roll:.6} {pitch:.6} {yaw:.6}");
    println!("quat xyzw {:.6} {:.6} {:.6} {:.6}", uq.i, uq.j, uq.k, uq.w);
    println!("w (full pose) {:.6}", ws.measures().w);
}
