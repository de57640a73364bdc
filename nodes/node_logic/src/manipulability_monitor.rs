//! The manipulability monitor's behaviour: the measures of the task Jacobian (seed 000 "Medidas
//! de Manipulabilidade") and the tip's linear-velocity ellipsoid at each measured state, a
//! warning below `warn_threshold`, and stale input when joint_states stop.

use manipulator_core::kinematics::{fk_and_jacobian, KinematicsData};
use manipulator_core::manipulability::{linear_velocity_ellipsoid, ManipulabilityWorkspace, Measures};
use manipulator_core::spatial::Frame;
use manipulator_core::task::TaskSpace;
use manipulator_core::RobotModel;
use nalgebra::Matrix3;

use crate::status::{LogThrottle, Status, StatusCode, StatusLatch};

#[derive(Debug, Clone, PartialEq)]
pub struct MonitorParams {
    pub task: TaskSpace,
    /// Near singularity below this Yoshikawa w.
    pub warn_threshold: f64,
    pub state_timeout: f64,
    pub status_rate_hz: f64,
}

/// The measures at one measured state.
#[derive(Debug, Clone, Copy)]
pub struct Measured {
    pub measures: Measures,
    /// Tip pose in the base frame.
    pub tip: Frame,
    /// Semi-axes σi of the linear-velocity ellipsoid and their directions Ui (columns).
    pub sigma: [f64; 3],
    pub axes: Matrix3<f64>,
}

#[derive(Debug)]
pub struct MonitorOutput {
    /// When a state arrived this cycle.
    pub measured: Option<Measured>,
    pub status: Option<Status>,
}

pub struct ManipulabilityMonitor {
    params: MonitorParams,
    model: RobotModel,
    kin: KinematicsData,
    ws: ManipulabilityWorkspace,
    last_state: Option<f64>,
    below: bool,
    warn: LogThrottle,
    bad: LogThrottle,
    status: StatusLatch,
}

impl ManipulabilityMonitor {
    pub fn new(model: &RobotModel, params: MonitorParams) -> Self {
        ManipulabilityMonitor {
            status: StatusLatch::new(params.status_rate_hz),
            ws: ManipulabilityWorkspace::new(model, params.task),
            params,
            model: model.clone(),
            kin: KinematicsData::new(model),
            last_state: None,
            below: false,
            warn: LogThrottle::new(1.0),
            bad: LogThrottle::new(1.0),
        }
    }

    /// A new warning threshold at run time.
    pub fn set_warn_threshold(&mut self, w: f64) {
        self.params.warn_threshold = w;
    }

    /// One cycle at node time `now` (s) with the joint state that arrived since the last.
    pub fn step(&mut self, now: f64, joint_state: Option<Result<Vec<f64>, String>>) -> MonitorOutput {
        let timeout = self.params.state_timeout;
        if self.last_state.is_none_or(|t| now - t > timeout) {
            self.status.report(StatusCode::StaleInput, || format!("no joint_states for {timeout} s"));
        }
        let status = self.status.due(now);
        let q = match joint_state {
            None => return MonitorOutput { measured: None, status },
            Some(Err(e)) => {
                if self.bad.ready(now) {
                    log::error!("{e}");
                }
                self.status.report(StatusCode::Fault, || e);
                return MonitorOutput { measured: None, status };
            }
            Some(Ok(q)) => q,
        };
        self.last_state = Some(now);
        fk_and_jacobian(&self.model, &mut self.kin, &q);
        self.ws.load_task_jacobian(&self.kin);
        let m = self.ws.measures();
        self.status.set_manipulability(m.w);
        let threshold = self.params.warn_threshold;
        if m.w < threshold {
            self.status.report(StatusCode::NearSingularity, || {
                format!("w = {:.5} below {threshold} (σmin {:.5})", m.w, m.sigma_min)
            });
            if !self.below || self.warn.ready(now) {
                log::warn!(
                    "manipulability w = {:.5} below {threshold} (σmin {:.5}): near a singularity",
                    m.w,
                    m.sigma_min
                );
            }
            self.below = true;
        } else if self.below {
            log::info!("manipulability back to w = {:.5}", m.w);
            self.below = false;
        }
        let (sigma, axes) = linear_velocity_ellipsoid(&self.kin);
        MonitorOutput { measured: Some(Measured { measures: m, tip: self.kin.tip, sigma, axes }), status }
    }
}
