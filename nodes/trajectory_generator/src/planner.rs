//! The goal checks that take milliseconds, off the 1 kHz loop: every goal passes through one
//! worker thread in arrival order; a Cartesian goal comes back with its reachability verdict
//! (`node_logic::trajectory_generator::check_reachability`), every other goal as it went in.
//! The loop hands goals over and takes the finished ones without ever waiting; what remains in
//! the loop per goal is the closed-form quintic from the current state (microseconds).

use std::sync::mpsc::{channel, Receiver, Sender, TryRecvError};

use manipulator_core::RobotModel;
use node_logic::trajectory_generator::{check_reachability, GeneratorParams, GoalRequest};

struct Job {
    goal: GoalRequest,
    q: Option<Vec<f64>>,
    params: GeneratorParams,
}

pub struct Planner {
    jobs: Sender<Job>,
    done: Receiver<GoalRequest>,
    /// Goals handed over and not yet back.
    pub pending: usize,
}

impl Planner {
    pub fn new(model: &RobotModel) -> Result<Planner, String> {
        let (jobs, inbox) = channel::<Job>();
        let (outbox, done) = channel();
        let model = model.clone();
        std::thread::Builder::new()
            .name("planner".into())
            .spawn(move || {
                for mut job in inbox {
                    job.goal.reachability = check_reachability(&model, &job.params, job.q.as_deref(), &job.goal);
                    if outbox.send(job.goal).is_err() {
                        return;
                    }
                }
            })
            .map_err(|e| format!("cannot start the planner thread: {e}"))?;
        Ok(Planner { jobs, done, pending: 0 })
    }

    /// Hands `goals` over (in order) with the measured configuration and the parameters of now.
    pub fn submit(&mut self, goals: &mut Vec<GoalRequest>, q: Option<&[f64]>, params: &GeneratorParams) {
        for goal in goals.drain(..) {
            let job = Job { goal, q: q.map(<[f64]>::to_vec), params: params.clone() };
            if self.jobs.send(job).is_ok() {
                self.pending += 1;
            } else {
                log::error!("the planner thread is gone: a goal is lost");
            }
        }
    }

    /// The goals checked since the last call, in arrival order (appended to `out`); never waits.
    pub fn take_ready(&mut self, out: &mut Vec<GoalRequest>) {
        loop {
            match self.done.try_recv() {
                Ok(g) => {
                    self.pending -= 1;
                    out.push(g);
                }
                Err(TryRecvError::Empty) => return,
                Err(TryRecvError::Disconnected) => {
                    if self.pending > 0 {
                        log::error!("the planner thread stopped with {} goals unanswered", self.pending);
                        self.pending = 0;
                    }
                    return;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use manipulator_core::spatial::Frame;
    use manipulator_core::task::TaskSpace;
    use node_logic::status::{FEEDBACK_PERIOD, STATUS_RATE_HZ};
    use node_logic::trajectory_generator::GoalTarget;

    fn params() -> GeneratorParams {
        GeneratorParams {
            task: TaskSpace::of_kind(manipulator_core::task::TaskKind::PlanarPosition),
            limits: Default::default(),
            position_tolerance: 1e-3,
            orientation_tolerance: 1e-2,
            joint_tolerance: 1e-3,
            settle_timeout: 1.0,
            state_timeout: 0.5,
            controller_timeout: 0.0,
            check_reachability: true,
            status_rate_hz: STATUS_RATE_HZ,
            feedback_period: FEEDBACK_PERIOD,
            time_scale_rate: 5.0,
        }
    }

    #[test]
    fn goals_come_back_in_order_with_their_verdicts() {
        let model =
            RobotModel::from_urdf_str(include_str!("../../../robots/planar3r.urdf"), "base_link", "tool").unwrap();
        let mut planner = Planner::new(&model).unwrap();
        let pose = |x: f64, y: f64| {
            let mut f = Frame::identity();
            f.pos = nalgebra::Vector3::new(x, y, 0.0);
            GoalRequest {
                stamp: (0, 0),
                tag: (x * 10.0) as u64,
                target: GoalTarget::Pose { frame_id: String::new(), pose: Ok(f), joint_space: false },
                duration: 1.0,
                reachability: None,
            }
        };
        let joints = GoalRequest {
            stamp: (0, 0),
            tag: 99,
            target: GoalTarget::Joints(Ok(vec![0.1, 0.2, 0.3])),
            duration: 1.0,
            reachability: None,
        };
        // A reachable pose, a joint goal, a pose near the edge of the reach: the verdict is the
        // core's function's (tested in the core and the generator's tests); this test checks the
        // plumbing: arrival order kept, a verdict on each pose and none on the joint goal.
        let mut goals = vec![pose(1.2, 1.0), joints, pose(2.2, 0.0)];
        let q = [0.35, 0.52, 0.35];
        planner.submit(&mut goals, Some(&q), &params());
        assert!(goals.is_empty());
        let mut back = Vec::new();
        let start = std::time::Instant::now();
        while back.len() < 3 && start.elapsed() < std::time::Duration::from_secs(5) {
            planner.take_ready(&mut back);
            std::thread::sleep(std::time::Duration::from_millis(1));
        }
        assert_eq!(back.iter().map(|g| g.tag).collect::<Vec<_>>(), vec![12, 99, 22]);
        assert!(matches!(back[0].reachability, Some(Ok(ref q)) if q.len() == 3));
        assert_eq!(back[1].reachability, None, "a joint goal has no reachability check");
        let expected = check_reachability(&model, &params(), Some(&q), &pose(2.2, 0.0));
        assert_eq!(back[2].reachability, expected);
        assert_eq!(planner.pending, 0);
    }
}
