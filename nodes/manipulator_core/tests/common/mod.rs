//! Shared helpers of the core tests: the shipped models and a small deterministic RNG.
#![allow(dead_code)]

use manipulator_core::robots::embedded;
use manipulator_core::RobotModel;

pub fn robots() -> Vec<(&'static str, RobotModel)> {
    ["planar3r", "vp6242", "panda"].into_iter().map(|n| (n, embedded(n).expect("shipped URDF loads"))).collect()
}

/// The tests' Python: the pinned virtual environment tests/run.sh creates (SUITE_PYTHON).
pub fn python() -> std::path::PathBuf {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let p = std::env::var_os("SUITE_PYTHON")
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|| root.join("target/test-venv/bin/python3"));
    assert!(
        p.exists(),
        "{} missing: run `bash tests/run.sh` (or `. tests/python_env.sh`) once to create the tests' Python environment",
        p.display()
    );
    p
}

/// xorshift64*: reproducible random numbers without a dependency.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Rng {
        Rng(seed.max(1))
    }
    pub fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545F4914F6CDD1D) >> 11) as f64 / (1u64 << 53) as f64
    }
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.uniform()
    }
    /// A configuration inside the joint limits (|q| <= pi where a joint is unlimited).
    pub fn config(&mut self, model: &RobotModel) -> Vec<f64> {
        model.joints.iter().map(|j| self.range(j.lower.max(-3.1), j.upper.min(3.1))).collect()
    }
}
