//! Task selection: which rows of the 6-row tip twist the primary task controls.

use nalgebra::{DMatrix, Matrix3, Matrix6xX, Vector6};
use serde::{Deserialize, Serialize};

use crate::kinematics::KinematicsData;
use crate::spatial::{angular, linear, pose_error, stack, turn_between, Frame};

/// Row indices into `[vx, vy, vz, wx, wy, wz]`, in increasing order. The angular rows are in
/// the base frame, or for a tool-axis task in the tool's own frame (its x and y axes).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TaskSpace {
    rows: [usize; 6],
    m: usize,
    tool_axis: bool,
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
    /// An axisymmetric tool (a drill, a spray nozzle, a welding torch): the tip position and
    /// the direction of the tool's z axis, 5 rows; the rotation about that axis is left to the
    /// null space. The angular rows are the rotations about the tool's own x and y axes.
    ToolAxis,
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
        (m > 0).then_some(TaskSpace { rows, m, tool_axis: false })
    }

    pub fn of_kind(kind: TaskKind) -> TaskSpace {
        let mask = match kind {
            TaskKind::Pose => [true; 6],
            TaskKind::Position => [true, true, true, false, false, false],
            TaskKind::Planar => [true, true, false, false, false, true],
            TaskKind::PlanarPosition => [true, true, false, false, false, false],
            TaskKind::ToolAxis => [true, true, true, true, true, false],
        };
        let t = TaskSpace::from_mask(mask).expect("non-empty mask");
        TaskSpace { tool_axis: kind == TaskKind::ToolAxis, ..t }
    }

    /// Whether the angular rows are about the tool's x and y axes (a [`TaskKind::ToolAxis`]).
    pub fn is_tool_axis(&self) -> bool {
        self.tool_axis
    }

    /// A 6-vector of the base frame (a twist, a Jacobian column) in the task's frame: for a
    /// tool-axis task the angular part in the tool's frame `tool` (the tip's rotation), else
    /// as it is.
    pub fn in_task_frame(&self, v: &Vector6<f64>, tool: &Matrix3<f64>) -> Vector6<f64> {
        if !self.tool_axis {
            return *v;
        }
        stack(&linear(v), &(tool.transpose() * angular(v)))
    }

    /// The error of `actual` against `goal` on this task, rows as [`pose_error`]'s: for a
    /// tool-axis task the angular part is the rotation (its angle, about z × z*) that turns the
    /// tool's z axis onto the goal's, in the tool's frame, so a rotation about the axis is no
    /// error; else the pose error in the base frame.
    pub fn error(&self, goal: &Frame, actual: &Frame) -> [f64; 6] {
        let mut e = pose_error(goal, actual);
        if self.tool_axis {
            let (z, z_goal) = (actual.rot.column(2).into_owned(), goal.rot.column(2).into_owned());
            let w = actual.rot.transpose() * turn_between(&z, &z_goal);
            e[3..].copy_from_slice(w.as_slice());
        }
        e
    }

    /// The task rows of the tip Jacobian in `data` into `out` (m x n), in the task's frame.
    pub fn select_jacobian(&self, data: &KinematicsData, out: &mut DMatrix<f64>) {
        if !self.tool_axis {
            return self.select_rows(&data.jacobian, out);
        }
        for (c, col) in data.jacobian.column_iter().enumerate() {
            let col = self.in_task_frame(&col.into_owned(), &data.tip.rot);
            for (k, &src) in self.rows().iter().enumerate() {
                out[(k, c)] = col[src];
            }
        }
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

    /// Copies the selected rows of a 6-row matrix of the base frame into `out` (m x cols),
    /// without allocating (a tool-axis task's rows need the tool's frame: [`Self::select_jacobian`]).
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
    pub fn select<'a>(&'a self, v: &'a Vector6<f64>) -> impl Iterator<Item = f64> + 'a {
        self.rows().iter().map(move |&r| v[r])
    }
}
