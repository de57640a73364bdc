//! The joint-level plant behind the servo node, as an interface (after ros2_control's
//! hardware interfaces) so a simulation and a real driver are interchangeable.

/// A joint-level actuator set: takes a reference, advances, reports its state.
pub trait JointPlant: Send {
    fn nq(&self) -> usize;
    /// Reference q*, q̇*, q̈* (q̈* may be zeros).
    fn set_reference(&mut self, q: &[f64], qd: &[f64], qdd: &[f64]);
    /// Advances the plant by `dt` seconds.
    fn step(&mut self, dt: f64);
    fn positions(&self) -> &[f64];
    fn velocities(&self) -> &[f64];
    /// Joint torques (N·m) or forces (N), empty when the plant has no model of them.
    fn efforts(&self) -> &[f64];
}

/// Each joint an ideal second-order servo, ë = −2ξωn ė − ωn² e about the reference (the closed
/// loop the seed designs for, e = q* − q), with the URDF velocity and position limits enforced.
/// A stand-in until the DC-motor plant: it has no dynamics of the arm and reports no effort.
#[derive(Debug, Clone)]
pub struct SecondOrderServo {
    q: Vec<f64>,
    qd: Vec<f64>,
    q_ref: Vec<f64>,
    qd_ref: Vec<f64>,
    qdd_ref: Vec<f64>,
    wn: f64,
    zeta: f64,
    vmax: Vec<f64>,
    lower: Vec<f64>,
    upper: Vec<f64>,
}

impl SecondOrderServo {
    pub fn new(model: &crate::RobotModel, q0: &[f64], wn: f64, zeta: f64) -> Result<Self, String> {
        let n = model.nq();
        if q0.len() != n {
            return Err(format!("initial configuration needs {n} values, got {}", q0.len()));
        }
        if !model.within_limits(q0, 0.0) {
            return Err("initial configuration is outside the joint limits".into());
        }
        if !(wn.is_finite() && wn > 0.0 && zeta.is_finite() && zeta > 0.0) {
            return Err(format!("natural frequency and damping must be > 0, got {wn} and {zeta}"));
        }
        Ok(SecondOrderServo {
            q: q0.to_vec(),
            qd: vec![0.0; n],
            q_ref: q0.to_vec(),
            qd_ref: vec![0.0; n],
            qdd_ref: vec![0.0; n],
            wn,
            zeta,
            vmax: model.joints.iter().map(|j| j.max_velocity).collect(),
            lower: model.joints.iter().map(|j| j.lower).collect(),
            upper: model.joints.iter().map(|j| j.upper).collect(),
        })
    }
}

impl JointPlant for SecondOrderServo {
    fn nq(&self) -> usize {
        self.q.len()
    }

    fn set_reference(&mut self, q: &[f64], qd: &[f64], qdd: &[f64]) {
        self.q_ref.copy_from_slice(q);
        self.qd_ref.copy_from_slice(qd);
        self.qdd_ref.copy_from_slice(qdd);
    }

    fn step(&mut self, dt: f64) {
        let (k, d) = (self.wn * self.wn, 2.0 * self.zeta * self.wn);
        for i in 0..self.q.len() {
            let acc = self.qdd_ref[i] + d * (self.qd_ref[i] - self.qd[i]) + k * (self.q_ref[i] - self.q[i]);
            // Semi-implicit Euler: stable for ωn·dt < 2, here ωn·dt is about 0.01.
            self.qd[i] = (self.qd[i] + acc * dt).clamp(-self.vmax[i], self.vmax[i]);
            self.q[i] += self.qd[i] * dt;
            if self.q[i] > self.upper[i] || self.q[i] < self.lower[i] {
                self.q[i] = self.q[i].clamp(self.lower[i], self.upper[i]);
                self.qd[i] = 0.0;
            }
        }
    }

    fn positions(&self) -> &[f64] {
        &self.q
    }

    fn velocities(&self) -> &[f64] {
        &self.qd
    }

    fn efforts(&self) -> &[f64] {
        &[]
    }
}

/// The seed's joint level as one plant behind [`JointPlant`]: a [`JointController`] computing
/// armature voltages at the servo rate (held between samples), driving the [`DcMotorArm`] at
/// the plant rate.
pub struct DcMotorServo {
    pub arm: crate::motor::DcMotorArm,
    pub controller: crate::joint_control::JointController,
    model: crate::RobotModel,
    q_ref: Vec<f64>,
    qd_ref: Vec<f64>,
    qdd_ref: Vec<f64>,
    va: Vec<f64>,
    q_meas: Vec<f64>,
    qd_meas: Vec<f64>,
    control_due: bool,
    control_dt: f64,
}

impl DcMotorServo {
    /// `control_dt` is the period of the control law (the servo rate).
    pub fn new(
        model: &crate::RobotModel,
        arm: crate::motor::DcMotorArm,
        controller: crate::joint_control::JointController,
        control_dt: f64,
    ) -> Self {
        let n = model.nq();
        DcMotorServo {
            q_ref: arm.q.clone(),
            qd_ref: vec![0.0; n],
            qdd_ref: vec![0.0; n],
            va: vec![0.0; n],
            q_meas: vec![0.0; n],
            qd_meas: vec![0.0; n],
            model: model.clone(),
            arm,
            controller,
            control_due: true,
            control_dt,
        }
    }

    pub fn voltages(&self) -> &[f64] {
        &self.arm.voltage
    }

    pub fn currents(&self) -> &[f64] {
        &self.arm.current
    }
}

impl JointPlant for DcMotorServo {
    fn nq(&self) -> usize {
        self.q_ref.len()
    }

    fn set_reference(&mut self, q: &[f64], qd: &[f64], qdd: &[f64]) {
        self.q_ref.copy_from_slice(q);
        self.qd_ref.copy_from_slice(qd);
        self.qdd_ref.copy_from_slice(qdd);
        self.control_due = true;
    }

    fn step(&mut self, dt: f64) {
        if self.control_due {
            for j in 0..self.q_ref.len() {
                self.q_meas[j] = self.arm.encoder_position(j);
                self.qd_meas[j] = self.arm.encoder_velocity(j);
            }
            self.controller.compute(
                &self.q_meas,
                &self.qd_meas,
                &self.q_ref,
                &self.qd_ref,
                &self.qdd_ref,
                self.control_dt,
                &mut self.va,
            );
            self.control_due = false;
        }
        self.arm.step(&self.model, &self.va, dt);
    }

    fn positions(&self) -> &[f64] {
        &self.arm.q
    }

    fn velocities(&self) -> &[f64] {
        &self.arm.qd
    }

    fn efforts(&self) -> &[f64] {
        &self.arm.joint_torque
    }
}
