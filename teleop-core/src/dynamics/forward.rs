//! Forward dynamics: the articulated-body algorithm (ABA), `O(N)`, and a second route through
//! CRBA and a Cholesky solve, `O(N^3)`, kept as a cross-check and for callers who also want
//! `M(q)`.

use super::chain::{Chain, Wrench};
use super::spatial::{cross_force, SMat, SVec};
use nalgebra::{SMatrix, SVector};

impl<const N: usize> Chain<N> {
    /// The joint accelerations `qdd` (rad/s², m/s²) under joint torques `tau` and a tool
    /// `wrench`: the solution of `M(q) qdd + C(q, qd) qd + g(q) = tau + J^T [F; M]`, by
    /// Featherstone's articulated-body algorithm, armature included.
    ///
    /// `M(q)` is positive definite for every valid chain, so this is defined everywhere; NaN
    /// inputs give NaN outputs, which the caller checks.
    pub fn forward_dynamics(&self, q: &[f64; N], qd: &[f64; N], tau: &[f64; N], wrench: Option<&Wrench>) -> [f64; N] {
        let pass = self.pass(q, qd);
        // Articulated inertias and bias forces, seeded with the rigid links.
        let mut ia: [SMat; N] = core::array::from_fn(|i| *self.spatial_inertia(i));
        let mut pa: [SVec; N] = core::array::from_fn(|i| cross_force(&pass.v[i], &(ia[i] * pass.v[i])));
        if let Some(w) = wrench {
            pa[N - 1] -= self.wrench_on_last_link(&pass, w);
        }
        let mut u = [SVec::zeros(); N];
        let mut d = [0.0; N];
        let mut torque_left = [0.0; N];
        for i in (0..N).rev() {
            let k = self.axis_index(i);
            u[i] = ia[i].column(k).into_owned();
            d[i] = u[i][k] + self.dynamics().armature[i];
            torque_left[i] = tau[i] - pa[i][k];
            if i > 0 {
                // What link i and its successors pass on once joint i takes its own share.
                let ia_i = ia[i] - u[i] * u[i].transpose() / d[i];
                let pa_i = pa[i] + ia_i * pass.c[i] + u[i] * (torque_left[i] / d[i]);
                let (ia_parent, pa_parent) = (pass.x[i].inertia_to_parent(&ia_i), pass.x[i].force_to_parent(&pa_i));
                ia[i - 1] += ia_parent;
                pa[i - 1] += pa_parent;
            }
        }
        let mut qdd = [0.0; N];
        let mut a_parent = self.base_acceleration();
        for i in 0..N {
            let a = pass.x[i].motion_to_child(&a_parent) + pass.c[i];
            qdd[i] = (torque_left[i] - u[i].dot(&a)) / d[i];
            a_parent = a + self.joint_motion(i, qdd[i]);
        }
        qdd
    }

    /// The same accelerations as [`forward_dynamics`](Self::forward_dynamics), solved as
    /// `M(q) qdd = tau - h(q, qd) + (tau_wrench)` with `M` from CRBA, `h` and the wrench's
    /// joint torques from RNEA, and a Cholesky factorisation. Slower; an independent route.
    pub fn forward_dynamics_crba(
        &self,
        q: &[f64; N],
        qd: &[f64; N],
        tau: &[f64; N],
        wrench: Option<&Wrench>,
    ) -> [f64; N] {
        // rnea(qdd = 0) = h - J^T [F; M], which is exactly the part tau must overcome.
        let rhs = SVector::<f64, N>::from(*tau) - SVector::from(self.rnea(q, qd, &[0.0; N], wrench));
        let m: SMatrix<f64, N, N> = self.mass_matrix(q);
        match m.cholesky() {
            Some(chol) => chol.solve(&rhs).into(),
            None => [f64::NAN; N],
        }
    }
}
