//! Inverse dynamics by the recursive Newton–Euler algorithm (Featherstone's RNEA, with gravity
//! entering as a fictitious upward base acceleration).

use super::chain::{Chain, Wrench};
use super::spatial::{cross_force, SVec};
use crate::kinematics::dh::{ChainFrames, JointKind};
use crate::math::Vec3;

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

    /// `g(q)` from the link frames of `q` (the chain's own [`DhChain::frames`]), by one backward
    /// sweep of each subtree's mass and first moment: joint `i` holds
    /// `-z_i . ((S_i - M_i p_i) x g)` (revolute) or `-z_i . (M_i g)` (prismatic), `M_i`, `S_i` the
    /// mass and first moment of links `i..N`. The same torques as [`Chain::gravity_torques`]
    /// (a test holds them together) at a fraction of the recursion's cost: the controller's
    /// tick uses it where it has the frames already.
    ///
    /// [`DhChain::frames`]: crate::kinematics::dh::DhChain::frames
    pub fn gravity_torques_from_frames(&self, frames: &ChainFrames<N>) -> [f64; N] {
        let g = self.dynamics().gravity;
        let (mut mass, mut moment) = (0.0, Vec3::zeros());
        let mut tau = [0.0; N];
        for i in (0..N).rev() {
            let (frame, link) = (&frames.frames[i], &self.dynamics().links[i]);
            mass += link.mass();
            moment += (frame.p + frame.r * link.com()) * link.mass();
            let z = frame.r.matrix().column(2);
            tau[i] = match self.kinematics().links[i].kind {
                JointKind::Revolute => -z.dot(&(moment - frame.p * mass).cross(&g)),
                JointKind::Prismatic => -z.dot(&(g * mass)),
            };
        }
        tau
    }

    /// `h(q, qd) = C(q, qd) qd + g(q)`: everything but the inertial term, so that
    /// `M(q) qdd = tau - h(q, qd) + J^T [F; M]`.
    pub fn bias_torques(&self, q: &[f64; N], qd: &[f64; N]) -> [f64; N] {
        self.rnea(q, qd, &[0.0; N], None)
    }
}

#[cfg(test)]
mod tests {
    use crate::dynamics::params::ArmDynamics;
    use crate::dynamics::Chain;
    use crate::params::defaults;

    /// The frames' sweep and the RNEA agree on both shipped arms (the master has a prismatic
    /// joint, the slave a payload) at poses across their ranges.
    #[test]
    fn gravity_from_frames_is_the_recursions_gravity() {
        let master = defaults::master_arm();
        let slave = defaults::chula3();
        let arms: [(crate::kinematics::dh::DhChain<6>, ArmDynamics, [f64; 6], [f64; 6]); 2] = [
            (*crate::kinematics::MasterArm::new(master).chain(), master.dynamics, master.joint_min, master.joint_max),
            (*crate::kinematics::Chula3::new(slave).chain(), slave.dynamics, slave.joint_min, slave.joint_max),
        ];
        for (k, (kin, dynamics, lo, hi)) in arms.into_iter().enumerate() {
            let mut chain = Chain::new(kin, dynamics.chain_dynamics([0.0; 6]).unwrap()).unwrap();
            if k == 1 {
                chain.add_payload(2.0, &crate::Vec3::new(0.0, 0.0, 0.03)).unwrap();
            }
            for step in 0..=10 {
                let s = step as f64 / 10.0;
                let q: [f64; 6] = core::array::from_fn(|i| lo[i] + (hi[i] - lo[i]) * ((s + 0.37 * i as f64) % 1.0));
                let (fast, rnea) = (chain.gravity_torques_from_frames(&kin.frames(&q)), chain.gravity_torques(&q));
                assert!((0..6).all(|i| (fast[i] - rnea[i]).abs() < 1e-10), "arm {k} at {q:?}: {fast:?} vs {rnea:?}");
            }
            assert!(chain.gravity_torques(&lo).iter().any(|t| t.abs() > 0.1), "gravity is felt");
        }
    }
}
