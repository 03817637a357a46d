//! Inverse dynamics by the recursive Newton–Euler algorithm (Featherstone's RNEA, with gravity
//! entering as a fictitious upward base acceleration).

use super::chain::{Chain, Wrench};
use super::spatial::{cross_force, SVec};

impl<const N: usize> Chain<N> {
    /// The joint torques (N·m; N for a prismatic joint) that give accelerations `qdd` at
    /// `(q, qd)` while `wrench` acts on the tool:
    /// `tau = M(q) qdd + C(q, qd) qd + g(q) - J(q)^T [F; M]`, armature included.
    pub fn rnea(&self, q: &[f64; N], qd: &[f64; N], qdd: &[f64; N], wrench: Option<&Wrench>) -> [f64; N] {
        let pass = self.pass(q, qd);
        let mut f = [SVec::zeros(); N];
        let mut a_parent = self.base_acceleration();
        for i in 0..N {
            let a = pass.x[i].motion_to_child(&a_parent) + self.joint_motion(i, qdd[i]) + pass.c[i];
            let inertia = self.spatial_inertia(i);
            f[i] = inertia * a + cross_force(&pass.v[i], &(inertia * pass.v[i]));
            a_parent = a;
        }
        if let Some(w) = wrench {
            f[N - 1] -= self.wrench_on_last_link(&pass, w);
        }
        let mut tau = [0.0; N];
        for i in (0..N).rev() {
            tau[i] = f[i][self.axis_index(i)] + self.dynamics().armature[i] * qdd[i];
            if i > 0 {
                let to_parent = pass.x[i].force_to_parent(&f[i]);
                f[i - 1] += to_parent;
            }
        }
        tau
    }

    /// `g(q)`: the torques that hold the chain still against gravity.
    pub fn gravity_torques(&self, q: &[f64; N]) -> [f64; N] {
        self.rnea(q, &[0.0; N], &[0.0; N], None)
    }

    /// `h(q, qd) = C(q, qd) qd + g(q)`: everything but the inertial term, so that
    /// `M(q) qdd = tau - h(q, qd) + J^T [F; M]`.
    pub fn bias_torques(&self, q: &[f64; N], qd: &[f64; N]) -> [f64; N] {
        self.rnea(q, qd, &[0.0; N], None)
    }
}
