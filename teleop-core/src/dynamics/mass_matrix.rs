//! The joint-space mass matrix by the composite-rigid-body algorithm (CRBA).

use super::chain::Chain;
use super::spatial::{SMat, SVec, Xform};
use nalgebra::SMatrix;

impl<const N: usize> Chain<N> {
    /// `M(q)`, symmetric positive definite, armature on the diagonal (kg·m², kg, kg·m on the
    /// revolute–prismatic cross terms).
    pub fn mass_matrix(&self, q: &[f64; N]) -> SMatrix<f64, N, N> {
        let mut x = [Xform::from_pose(&crate::Pose::identity()); N];
        for (i, xi) in x.iter_mut().enumerate() {
            *xi = Xform::from_pose(&self.kinematics().links[i].transform(q[i]));
        }
        // Composite inertia of links i..N, in frame i.
        let mut composite: [SMat; N] = core::array::from_fn(|i| *self.spatial_inertia(i));
        for i in (1..N).rev() {
            let to_parent = x[i].inertia_to_parent(&composite[i]);
            composite[i - 1] += to_parent;
        }
        let mut m = SMatrix::<f64, N, N>::zeros();
        for i in 0..N {
            // The force that accelerates links i..N rigidly at unit joint-i acceleration.
            let mut f: SVec = composite[i].column(self.axis_index(i)).into_owned();
            m[(i, i)] = f[self.axis_index(i)] + self.dynamics().armature[i];
            for j in (0..i).rev() {
                f = x[j + 1].force_to_parent(&f);
                m[(i, j)] = f[self.axis_index(j)];
                m[(j, i)] = m[(i, j)];
            }
        }
        m
    }
}
