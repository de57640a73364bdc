//! The core's kernels timed as tools/pinocchio_timings.cpp times Pinocchio's: the mean over a
//! batch of configurations, one call each, the median of three passes. Both read the same
//! configurations file, so the ratios compare the same work (launch_scripts/bench_pinocchio_cpp.sh).
//!
//!   batch ROBOT FILE [--write N]
//!
//! ROBOT: an embedded robot (planar3r, vp6242, panda). `--write N` first writes N configurations
//! to FILE: q uniform within the joint limits, q̇ and τ uniform in [-1, 1], from a fixed seed.
//! FILE: two little-endian u32 (joints n, configurations N), then N rows of 3n f64 (q, q̇, τ).

use std::hint::black_box;
use std::time::Instant;

use manipulator_core::dynamics::{crba, forward_dynamics, rnea, DynamicsData, Friction};
use manipulator_core::kinematics::{fk_and_jacobian, forward_kinematics, KinematicsData};
use manipulator_core::robots::embedded;
use manipulator_core::RobotModel;

/// A fixed-seed generator (64-bit LCG, Knuth's constants), uniform in [0, 1).
struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

fn write(model: &RobotModel, path: &str, count: u32) -> std::io::Result<()> {
    let n = model.nq();
    let mut rng = Lcg(42);
    let mut bytes = Vec::with_capacity(8 + count as usize * 3 * n * 8);
    bytes.extend_from_slice(&(n as u32).to_le_bytes());
    bytes.extend_from_slice(&count.to_le_bytes());
    for _ in 0..count {
        for j in &model.joints {
            bytes.extend_from_slice(&(j.lower + (j.upper - j.lower) * rng.next()).to_le_bytes());
        }
        for _ in 0..2 * n {
            bytes.extend_from_slice(&(2.0 * rng.next() - 1.0).to_le_bytes());
        }
    }
    std::fs::write(path, bytes)
}

/// The rows (q, q̇, τ) of a configurations file for a chain of `n` joints.
fn read(path: &str, n: usize) -> Result<Vec<[Vec<f64>; 3]>, String> {
    let bytes = std::fs::read(path).map_err(|e| format!("{path}: {e}"))?;
    let word = |k: usize| bytes.get(4 * k..4 * k + 4).map(|b| u32::from_le_bytes(b.try_into().unwrap()) as usize);
    let (Some(file_n), Some(count)) = (word(0), word(1)) else { return Err(format!("{path}: no header")) };
    if file_n != n || bytes.len() != 8 + count * 3 * n * 8 {
        return Err(format!("{path}: {file_n} joints and {} bytes, expected {n} joints", bytes.len()));
    }
    let values: Vec<f64> = bytes[8..].chunks_exact(8).map(|c| f64::from_le_bytes(c.try_into().unwrap())).collect();
    Ok(values.chunks_exact(3 * n).map(|r| [r[..n].to_vec(), r[n..2 * n].to_vec(), r[2 * n..].to_vec()]).collect())
}

/// Mean time per configuration (ns) of `f` over the batch, the median of three passes.
fn mean_ns(rows: &[[Vec<f64>; 3]], mut f: impl FnMut(&[Vec<f64>; 3])) -> f64 {
    let mut passes: Vec<f64> = (0..3)
        .map(|_| {
            let t0 = Instant::now();
            rows.iter().for_each(&mut f);
            t0.elapsed().as_nanos() as f64 / rows.len() as f64
        })
        .collect();
    passes.sort_by(f64::total_cmp);
    passes[1]
}

fn main() {
    // `cargo bench` passes --bench; `cargo test --benches` runs this with no robot: nothing to do.
    let args: Vec<String> = std::env::args().skip(1).filter(|a| a != "--bench").collect();
    let (Some(robot), Some(path)) = (args.first(), args.get(1)) else {
        eprintln!("usage: batch ROBOT FILE [--write N]");
        return;
    };
    let model = embedded(robot).unwrap_or_else(|e| panic!("robot {robot}: {e}"));
    if let Some(i) = args.iter().position(|a| a == "--write") {
        let count = args.get(i + 1).and_then(|s| s.parse().ok()).expect("--write N");
        write(&model, path, count).unwrap_or_else(|e| panic!("{path}: {e}"));
    }
    let rows = read(path, model.nq()).unwrap_or_else(|e| panic!("{e}"));
    let n = model.nq();
    let (mut kin, mut dyn_data) = (KinematicsData::new(&model), DynamicsData::new(&model));
    let (zeros, fr) = (vec![0.0; n], Friction::none(n));
    let times = [
        ("fk", mean_ns(&rows, |r| forward_kinematics(&model, &mut kin, black_box(&r[0])))),
        ("jacobians", mean_ns(&rows, |r| fk_and_jacobian(&model, &mut kin, black_box(&r[0])))),
        ("rnea", mean_ns(&rows, |r| rnea(&model, &mut dyn_data, black_box(&r[0]), &r[1], &r[2]))),
        ("crba", mean_ns(&rows, |r| crba(&model, &mut dyn_data, black_box(&r[0])))),
        (
            "forward",
            mean_ns(&rows, |r| {
                black_box(forward_dynamics(&model, &mut dyn_data, black_box(&r[0]), &r[1], &r[2], &fr, &zeros));
            }),
        ),
    ];
    println!("manipulator_core, {robot}, nq {n}, {} configurations", rows.len());
    for (name, t) in times {
        println!("{name:<10} {t:8.1} ns");
    }
}
