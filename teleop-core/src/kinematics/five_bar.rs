//! The Chula III's parallelogram five-bar: joints 2 and 3 are driven from the base.
//!
//! Actuator 2 turns the upper arm directly; actuator 3 turns a crank whose coupler keeps the
//! forearm parallel to it, so actuator 3 sets the forearm's *absolute* angle
//! `phi3 = theta2 + theta3 + offset`. In a parallelogram this holds exactly whatever the bar
//! lengths, which is why the map is linear; its Jacobian is constant.
//!
//! Actuator angles `a` (what the drives' encoders read, at the link side of the gears) and DH
//! joint angles `q` are related by `q = J a + c`; torques by virtual work, `tau_a = J^T tau_q`.

use nalgebra::{Matrix6, Vector6};

/// The five-bar coupling.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FiveBar {
    /// `phi3 - (theta2 + theta3)`, rad.
    pub phi3_offset: f64,
}

impl FiveBar {
    /// DH joint angles from actuator angles: `theta3 = phi3 - theta2 - offset`.
    pub fn joints_from_actuators(&self, a: &[f64; 6]) -> [f64; 6] {
        [a[0], a[1], a[2] - a[1] - self.phi3_offset, a[3], a[4], a[5]]
    }

    /// Actuator angles from DH joint angles: `phi3 = theta2 + theta3 + offset`.
    pub fn actuators_from_joints(&self, q: &[f64; 6]) -> [f64; 6] {
        [q[0], q[1], q[1] + q[2] + self.phi3_offset, q[3], q[4], q[5]]
    }

    /// Joint rates from actuator rates (the offset drops out).
    pub fn joint_rates(&self, ad: &[f64; 6]) -> [f64; 6] {
        [ad[0], ad[1], ad[2] - ad[1], ad[3], ad[4], ad[5]]
    }

    /// Actuator rates from joint rates.
    pub fn actuator_rates(&self, qd: &[f64; 6]) -> [f64; 6] {
        [qd[0], qd[1], qd[1] + qd[2], qd[3], qd[4], qd[5]]
    }

    /// `dq/da`.
    pub fn jacobian(&self) -> Matrix6<f64> {
        let mut j = Matrix6::identity();
        j[(2, 1)] = -1.0;
        j
    }

    /// Actuator torques that produce joint torques `tau_q`: `tau_a = (dq/da)^T tau_q`.
    pub fn actuator_torques(&self, tau_q: &[f64; 6]) -> [f64; 6] {
        let t = self.jacobian().transpose() * Vector6::from_column_slice(tau_q);
        [t[0], t[1], t[2], t[3], t[4], t[5]]
    }

    /// Joint torques from actuator torques: `tau_q = (dq/da)^-T tau_a`.
    pub fn joint_torques(&self, tau_a: &[f64; 6]) -> [f64; 6] {
        // (dq/da)^-T has the single off-diagonal entry +1 at (1, 2).
        [tau_a[0], tau_a[1] + tau_a[2], tau_a[2], tau_a[3], tau_a[4], tau_a[5]]
    }
}
