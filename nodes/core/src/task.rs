//! Task selection: which rows of the 6-row tip twist the primary task controls.

use nalgebra::{DMatrix, Matrix6xX};
use serde::{Deserialize, Serialize};

/// Row indices into `[vx, vy, vz, wx, wy, wz]`, in increasing order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TaskSpace {
    rows: [usize; 6],
    m: usize,
}

/// The named task spaces a parameter file can ask for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TaskKind {
    /// Full pose: 6 rows.
    Pose,
    /// Tip position only: vx, vy, vz.
    Position,
    /// Planar arm: vx, vy, wz (seed 001 eq. 2.49).
    Planar,
    /// Planar arm, tip position only: vx, vy (the seed 000 examples).
    PlanarPosition,
}

impl TaskSpace {
    /// From a mask over `[vx, vy, vz, wx, wy, wz]`; `None` if no row is selected.
    pub fn from_mask(mask: [bool; 6]) -> Option<TaskSpace> {
        let mut rows = [0; 6];
        let mut m = 0;
        for (i, &on) in mask.iter().enumerate() {
            if on {
                rows[m] = i;
                m += 1;
            }
        }
        (m > 0).then_some(TaskSpace { rows, m })
    }

    pub fn of_kind(kind: TaskKind) -> TaskSpace {
        let mask = match kind {
            TaskKind::Pose => [true; 6],
            TaskKind::Position => [true, true, true, false, false, false],
            TaskKind::Planar => [true, true, false, false, false, true],
            TaskKind::PlanarPosition => [true, true, false, false, false, false],
        };
        TaskSpace::from_mask(mask).expect("non-empty mask")
    }

    pub fn full() -> TaskSpace {
        TaskSpace::of_kind(TaskKind::Pose)
    }

    /// Number of task rows m.
    pub fn dim(&self) -> usize {
        self.m
    }

    pub fn rows(&self) -> &[usize] {
        &self.rows[..self.m]
    }

    /// Copies the selected rows of a 6-row matrix into `out` (m x cols), without allocating.
    pub fn select_rows(&self, full: &Matrix6xX<f64>, out: &mut DMatrix<f64>) {
        debug_assert_eq!(out.nrows(), self.m);
        for (r, &src) in self.rows().iter().enumerate() {
            out.row_mut(r).copy_from(&full.row(src));
        }
    }

    /// Norms of a 6-row error on the task's rows: (position rows, orientation rows); a task
    /// without orientation rows has 0 orientation error.
    pub fn error_norms(&self, err: &[f64; 6]) -> (f64, f64) {
        let (mut p2, mut o2) = (0.0, 0.0);
        for &r in self.rows() {
            if r < 3 {
                p2 += err[r] * err[r];
            } else {
                o2 += err[r] * err[r];
            }
        }
        (p2.sqrt(), o2.sqrt())
    }

    /// Selected entries of a 6-vector.
    pub fn select<'a>(&'a self, v: &'a [f64; 6]) -> impl Iterator<Item = f64> + 'a {
        self.rows().iter().map(move |&r| v[r])
    }
}
