//! Dynamics seen from the actuators through a constant linear transmission `q = T a + c`, such
//! as the Chula III's parallelogram five-bar (`teleop-core`'s `FiveBar::jacobian()` is `T`).
//!
//! Rotors that sit on the actuators (behind the five-bar) are not on the joints' diagonal: their
//! inertia `diag(rotor)` enters as `T^T M T + diag(rotor)` in actuator space. Give such rotors
//! here and leave the chain's own `armature` at zero for them, or they count twice.

use super::chain::{Chain, Wrench};
use nalgebra::{SMatrix, SVector};

/// A constant linear map from actuator to joint coordinates, `q = T a + c`, with rotor inertias
/// on the actuator side.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Transmission<const N: usize> {
    /// `T = dq/da`, invertible.
    pub t: SMatrix<f64, N, N>,
    /// Rotor inertia reflected to each actuator's output, `n^2 J_m` (kg·m², kg if prismatic).
    pub rotor: [f64; N],
}

impl<const N: usize> Chain<N> {
    /// Actuator accelerations `add` under actuator torques `tau_a` and a tool `wrench`, at joint
    /// state `(q, qd)`: the solution of
    /// `(T^T M(q) T + diag(rotor)) add = tau_a - T^T (h(q, qd) - J^T [F; M])`.
    pub fn actuator_forward_dynamics(
        &self,
        transmission: &Transmission<N>,
        q: &[f64; N],
        qd: &[f64; N],
        tau_a: &[f64; N],
        wrench: Option<&Wrench>,
    ) -> [f64; N] {
        let t = &transmission.t;
        let mass = t.tr_mul(&(self.mass_matrix(q) * t)) + SMatrix::from_diagonal(&SVector::from(transmission.rotor));
        let rhs = SVector::from(*tau_a) - t.tr_mul(&SVector::from(self.rnea(q, qd, &[0.0; N], wrench)));
        match mass.cholesky() {
            Some(chol) => chol.solve(&rhs).into(),
            None => [f64::NAN; N],
        }
    }

    /// The actuator torques that give actuator accelerations `add` at joint state `(q, qd)`
    /// while `wrench` acts: `tau_a = T^T rnea(q, qd, T add) + rotor * add`.
    pub fn actuator_inverse_dynamics(
        &self,
        transmission: &Transmission<N>,
        q: &[f64; N],
        qd: &[f64; N],
        add: &[f64; N],
        wrench: Option<&Wrench>,
    ) -> [f64; N] {
        let qdd: [f64; N] = (transmission.t * SVector::from(*add)).into();
        let tau_q = SVector::from(self.rnea(q, qd, &qdd, wrench));
        let mut tau_a: [f64; N] = transmission.t.tr_mul(&tau_q).into();
        for i in 0..N {
            tau_a[i] += transmission.rotor[i] * add[i];
        }
        tau_a
    }
}
