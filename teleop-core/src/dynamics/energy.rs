//! Kinetic and potential energy, for conservation checks and for plant outputs.

use super::chain::{Chain, Energy};
use super::spatial::SVec;

impl<const N: usize> Chain<N> {
    /// Kinetic energy `0.5 qd^T M(q) qd` (J), summed link by link from the spatial velocities
    /// (`0.5 v_i . I_i v_i`) plus the rotors' `0.5 armature_i qd_i^2`, in `O(N)`.
    pub fn kinetic_energy(&self, q: &[f64; N], qd: &[f64; N]) -> f64 {
        let pass = self.pass(q, qd);
        let links: f64 = (0..N)
            .map(|i| {
                let v: &SVec = &pass.v[i];
                v.dot(&(self.spatial_inertia(i) * v))
            })
            .sum();
        let rotors: f64 = (0..N).map(|i| self.dynamics().armature[i] * qd[i] * qd[i]).sum();
        0.5 * (links + rotors)
    }

    /// Potential energy in gravity, `-sum_i m_i g . p_com_i` (J), centres of mass in the base
    /// frame; zero at the base origin.
    pub fn potential_energy(&self, q: &[f64; N]) -> f64 {
        let frames = self.kinematics().frames(q);
        let g = self.dynamics().gravity;
        (0..N)
            .map(|i| {
                let link = &self.dynamics().links[i];
                let com = frames.frames[i].p + frames.frames[i].r * link.com();
                -link.mass() * g.dot(&com)
            })
            .sum()
    }

    /// Both energies at `(q, qd)`.
    pub fn energy(&self, q: &[f64; N], qd: &[f64; N]) -> Energy {
        Energy { kinetic: self.kinetic_energy(q, qd), potential: self.potential_energy(q) }
    }
}
