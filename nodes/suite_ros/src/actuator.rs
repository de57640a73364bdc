//! The drive parameters every node that bounds a motion reads (the servo to build its plant,
//! the controller and the generator for the limits the actuators can keep): the plant kind and
//! each joint's DC motor and gearbox. In a parameter file they go under `/**`, so all three
//! derive the same limits from the same numbers (`manipulator_core::actuator`).

use manipulator_core::actuator::{
    actuator_limits, tightened, ActuatorLimit, SPEED_HEADROOM, TORQUE_HEADROOM, TRACKING_MARGIN,
};
use manipulator_core::motor::MotorParams;
use manipulator_core::RobotModel;
use serde::{Deserialize, Serialize};

use crate::declare::PerJoint;
use crate::params::ParamError;

/// Which plant the servo drives.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PlantKind {
    /// A DC motor and gearbox per joint on the arm's rigid-body dynamics.
    DcMotor,
    /// An ideal second-order joint loop (no motors: the URDF's limits apply).
    SecondOrder,
}
crate::choice_parameter!(PlantKind);

crate::parameters! {
    /// The drives: the plant kind and each joint's motor and gear (seed 000 §5.3).
    pub struct ActuatorParameters {
        /// dc_motor (motors and gears on the arm dynamics, seed 000 §5.3) or second_order (an ideal joint loop).
        plant: PlantKind = PlantKind::DcMotor, "plant";
        /// Armature resistance Ra (Ω), per joint (one value for all, or one each).
        ra: PerJoint = 1.2, "motor.ra", "> 0 (Ω)", |v| v > 0.0;
        /// Armature inductance La (H), per joint.
        la: PerJoint = 6e-4, "motor.la", "> 0 (H)", |v| v > 0.0;
        /// Torque constant Kt (N·m/A), per joint.
        kt: PerJoint = 0.07, "motor.kt", "> 0 (N·m/A)", |v| v > 0.0;
        /// Back-EMF constant Ke (V·s/rad), per joint.
        ke: PerJoint = 0.07, "motor.ke", "> 0 (V·s/rad)", |v| v > 0.0;
        /// Rotor inertia Im (kg·m²), per joint.
        im: PerJoint = 6e-5, "motor.im", "> 0 (kg·m²)", |v| v > 0.0;
        /// Motor-side viscous friction Kam (N·m·s/rad), per joint.
        kam: PerJoint = 1e-5, "motor.kam", ">= 0 (N·m·s/rad)", |v| v >= 0.0;
        /// Gear ratio Nm/NL (joint turns per motor turn), per joint.
        gear: PerJoint = 0.01, "motor.gear", "in (0, 1]", |v| v > 0.0 && v <= 1.0;
        /// Load-side viscous friction Kal (N·m·s/rad), per joint.
        kal: PerJoint = 0.2, "motor.kal", ">= 0 (N·m·s/rad)", |v| v >= 0.0;
        /// Supply voltage limit (V), per joint.
        v_max: PerJoint = 48.0, "motor.v_max", "> 0 (V)", |v| v > 0.0;
        /// Current limit (A), per joint; 0: none.
        i_max: PerJoint = 0.0, "motor.i_max", ">= 0 (A)", |v| v >= 0.0;
        /// Gear stiffness K_dur (N·m/rad), per joint; 0: rigid.
        k_dur: PerJoint = 0.0, "motor.k_dur", ">= 0 (N·m/rad)", |v| v >= 0.0;
    }
}

impl ActuatorParameters {
    /// One motor per joint, or `None` when the plant has no motors.
    pub fn motors(&self, n: usize) -> Result<Option<Vec<MotorParams>>, ParamError> {
        if self.plant != PlantKind::DcMotor {
            return Ok(None);
        }
        let r = |v: &PerJoint, name: &str| v.resolve(name, n);
        let (ra, la, kt, ke) =
            (r(&self.ra, "motor.ra")?, r(&self.la, "motor.la")?, r(&self.kt, "motor.kt")?, r(&self.ke, "motor.ke")?);
        let (im, kam, gear, kal) = (
            r(&self.im, "motor.im")?,
            r(&self.kam, "motor.kam")?,
            r(&self.gear, "motor.gear")?,
            r(&self.kal, "motor.kal")?,
        );
        let (v_max, i_max, k_dur) =
            (r(&self.v_max, "motor.v_max")?, r(&self.i_max, "motor.i_max")?, r(&self.k_dur, "motor.k_dur")?);
        Ok(Some(
            (0..n)
                .map(|j| MotorParams {
                    ra: ra[j],
                    la: la[j],
                    kt: kt[j],
                    ke: ke[j],
                    im: im[j],
                    kam: kam[j],
                    gear: gear[j],
                    kal: kal[j],
                    v_max: v_max[j],
                    i_max: if i_max[j] > 0.0 { i_max[j] } else { f64::INFINITY },
                    k_dur: k_dur[j],
                })
                .collect(),
        ))
    }

    /// The limits the motors can keep (empty without motors: the URDF's apply) and the model
    /// with its velocity limits tightened to them.
    pub fn limits(&self, model: &RobotModel) -> Result<(Vec<ActuatorLimit>, RobotModel), ParamError> {
        let limits = match self.motors(model.nq())? {
            Some(m) => actuator_limits(model, &m),
            None => Vec::new(),
        };
        let tight = tightened(model, &limits);
        Ok((limits, tight))
    }
}

/// One log line per joint whose motor keeps less than its URDF speed, and the accelerations.
pub fn log_limits(limits: &[ActuatorLimit]) {
    for l in limits {
        if l.velocity < TRACKING_MARGIN * l.urdf_velocity {
            log::warn!(
                "joint '{}': speed limited to {:.3} (URDF {:.3}): {:.0} % of the {:.3} its motor reaches without load",
                l.joint,
                l.velocity,
                l.urdf_velocity,
                SPEED_HEADROOM * 100.0,
                l.no_load_speed
            );
        }
    }
    if !limits.is_empty() {
        let acc: Vec<String> = limits.iter().map(|l| format!("{:.2}", l.acceleration)).collect();
        log::info!(
            "accelerations the motors can keep ({:.0} % of the torque left at the usable speed over the largest inertia): [{}]",
            TORQUE_HEADROOM * 100.0,
            acc.join(", ")
        );
    }
}
