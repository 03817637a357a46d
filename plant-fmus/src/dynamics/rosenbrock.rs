//! A linearly implicit integrator for mechanical states: the two-stage Rosenbrock-W method
//! ROS2 (Verwer, Spee, Blom & Hundsdorfer, *SIAM J. Sci. Comput.* 20 (1999) 1456–1480),
//! second order and L-stable, with the stiff part of the forces treated implicitly.
//!
//! Why: the plants' stiff parts are few and simple (smooth Coulomb friction near rest, whose
//! slope `coulomb / smoothing_velocity` is large against a light wrist's inertia, and end-stop
//! springs and dampers), and they sit on the joints. RK4 must resolve them (0.25 ms steps, 16
//! rate evaluations per millisecond); ROS2 with their linearisation stays stable and accurate
//! at 1 ms with two rate evaluations and one 6×6 Cholesky factorisation.
//!
//! For `y = (q, qd)` with `d/dt y = F(y) = (qd, qdd(q, qd))`, one step of length `h` is
//!
//! ```text
//! (I - g h J) k1 = F(y)
//! (I - g h J) k2 = F(y + h k1) - 2 k1
//! y+ = y + h (3/2 k1 + 1/2 k2),        g = 1 - 1/sqrt(2)
//! ```
//!
//! Both roots `g = 1 ± 1/sqrt(2)` make the method L-stable: its stability function is
//! `R(z) = (1 + (1 - 2g) z) / (1 - g z)^2`. Verwer et al. take the larger for positivity
//! (`R > 0` on the negative axis); we take the smaller, whose local error on an oscillation,
//! `(g - g^2 - 1/6) z^3`, is 34 times smaller (0.040 against -1.37): an end stop rings at
//! several hundred rad/s, and what the plants need is its phase, while a very stiff damper
//! still collapses at once (`|R(-1000)|` ≈ 0.005), only with an alternating sign.
//!
//! with `J = [0, I; -M^-1 K, -M^-1 D]`: `K` and `D` the stiffness and damping of the forces
//! (`-d tau / dq`, `-d tau / dqd`), `M` the mass matrix. As a W-method, ROS2 keeps its second
//! order for any `J`; an approximate `J` (no Coriolis or gravity derivatives here) only costs
//! some stability on the parts it leaves out, which are not stiff. The caller linearises over
//! the step, from the start state toward the explicit Euler prediction `y + h F(y)` (which
//! costs nothing: `F(y)` is the first stage's right-hand side), so that a strongly nonlinear
//! force such as the smooth Coulomb sign can be taken by its chord over the rates the step
//! will cross rather than by its slope at the start. The solve of the 12×12
//! system reduces to the 6×6 `(M + g h D + g² h² K) x_v = M b_v - g h K b_q`,
//! `x_q = b_q + g h x_v`.

use nalgebra::{Cholesky, Const, SMatrix, SVector};
use teleop_core::dynamics::JointState;

/// The ROS2 parameter `gamma = 1 - 1/sqrt(2)` (L-stable, the smaller error constant).
pub const GAMMA: f64 = 1.0 - core::f64::consts::FRAC_1_SQRT_2;

/// The linear part of a mechanical system about a state, in the coordinates of its
/// [`JointState`]: `M dqdd ≈ -K dq - D dqd`. `K` and `D` must be symmetric positive
/// semi-definite (springs and dampers), `M` symmetric positive definite.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Linearization<const N: usize> {
    /// Mass matrix `M`.
    pub mass: SMatrix<f64, N, N>,
    /// Stiffness `K = -d tau / dq`.
    pub stiffness: SMatrix<f64, N, N>,
    /// Damping `D = -d tau / dqd`.
    pub damping: SMatrix<f64, N, N>,
}

impl<const N: usize> Linearization<N> {
    /// `M` with no stiffness or damping: ROS2 then treats nothing implicitly (it is still a
    /// second-order explicit method).
    pub fn inertia_only(mass: SMatrix<f64, N, N>) -> Self {
        Linearization { mass, stiffness: SMatrix::zeros(), damping: SMatrix::zeros() }
    }
}

/// The factorised `I - gamma h J` of one step.
struct StageSolver<const N: usize> {
    lin: Linearization<N>,
    gh: f64,
    chol: Cholesky<f64, Const<N>>,
}

impl<const N: usize> StageSolver<N> {
    fn new(lin: &Linearization<N>, h: f64) -> Option<Self> {
        let gh = GAMMA * h;
        let a = lin.mass + lin.damping * gh + lin.stiffness * (gh * gh);
        Some(StageSolver { lin: *lin, gh, chol: a.cholesky()? })
    }

    /// `x` with `(I - gamma h J) x = b`.
    fn solve(&self, b: &JointState<N>) -> JointState<N> {
        let (bq, bv) = (SVector::from(b.q), SVector::from(b.qd));
        let xv = self.chol.solve(&(self.lin.mass * bv - self.lin.stiffness * bq * self.gh));
        let xq = bq + xv * self.gh;
        JointState { q: xq.into(), qd: xv.into() }
    }
}

fn axpy<const N: usize>(x: &JointState<N>, h: f64, k: &JointState<N>) -> JointState<N> {
    JointState { q: core::array::from_fn(|i| x.q[i] + h * k.q[i]), qd: core::array::from_fn(|i| x.qd[i] + h * k.qd[i]) }
}

/// One ROS2 step of length `h` from `x` for `d/dt x = rate(x)`, with
/// `linearize(x, predicted)` the system's linear part over the step (`predicted = x + h
/// rate(x)`). `None` when `M + g h D + g² h² K` is not positive definite (a NaN in the state
/// or the linearisation, or data that is not a mechanical system).
pub fn ros2_step<const N: usize>(
    mut rate: impl FnMut(&JointState<N>) -> JointState<N>,
    linearize: impl FnOnce(&JointState<N>, &JointState<N>) -> Linearization<N>,
    x: &JointState<N>,
    h: f64,
) -> Option<JointState<N>> {
    let f1 = rate(x);
    let solver = StageSolver::new(&linearize(x, &axpy(x, h, &f1)), h)?;
    Some(solver.step(&mut rate, x, h, f1))
}

impl<const N: usize> StageSolver<N> {
    /// The two stages from `x`, whose rate `f1` is known.
    fn step(
        &self,
        rate: &mut impl FnMut(&JointState<N>) -> JointState<N>,
        x: &JointState<N>,
        h: f64,
        f1: JointState<N>,
    ) -> JointState<N> {
        let k1 = self.solve(&f1);
        let f2 = rate(&axpy(x, h, &k1));
        let k2 = self.solve(&axpy(&f2, -2.0, &k1));
        axpy(&axpy(x, 1.5 * h, &k1), 0.5 * h, &k2)
    }
}

/// Advances `x` over `duration` in equal ROS2 steps no longer than `max_step`, all with the
/// one linearisation `linearize(x, predicted)` taken at the start (over the first step) and
/// factorised once: a W-method keeps its order with any matrix, and within a millisecond the
/// stiff parts change little. `None` if the matrix could not be factorised.
pub fn ros2_advance_frozen<const N: usize>(
    mut rate: impl FnMut(&JointState<N>) -> JointState<N>,
    linearize: impl FnOnce(&JointState<N>, &JointState<N>) -> Linearization<N>,
    x: &JointState<N>,
    duration: f64,
    max_step: f64,
) -> Option<JointState<N>> {
    let Some((steps, h)) = super::rk4::equal_steps(duration, max_step) else {
        return Some(*x);
    };
    let f1 = rate(x);
    let solver = StageSolver::new(&linearize(x, &axpy(x, h, &f1)), h)?;
    let mut state = solver.step(&mut rate, x, h, f1);
    for _ in 1..steps {
        let f1 = rate(&state);
        state = solver.step(&mut rate, &state, h, f1);
    }
    Some(state)
}

/// Advances `x` over `duration` in equal ROS2 steps no longer than `max_step`, relinearising
/// for each (`linearize(start, predicted)`, see [`ros2_step`]). A `duration` that is zero,
/// negative or not finite leaves `x` unchanged; `None` if a step's matrix could not be
/// factorised.
pub fn ros2_advance<const N: usize>(
    mut rate: impl FnMut(&JointState<N>) -> JointState<N>,
    mut linearize: impl FnMut(&JointState<N>, &JointState<N>) -> Linearization<N>,
    x: &JointState<N>,
    duration: f64,
    max_step: f64,
) -> Option<JointState<N>> {
    match super::rk4::equal_steps(duration, max_step) {
        Some((steps, h)) => (0..steps).try_fold(*x, |state, _| ros2_step(&mut rate, &mut linearize, &state, h)),
        None => Some(*x),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Matrix1;

    fn oscillator(k: f64, d: f64) -> impl Fn(&JointState<1>) -> JointState<1> {
        move |x| JointState { q: x.qd, qd: [-k * x.q[0] - d * x.qd[0]] }
    }

    fn lin(k: f64, d: f64) -> Linearization<1> {
        Linearization { mass: Matrix1::new(1.0), stiffness: Matrix1::new(k), damping: Matrix1::new(d) }
    }

    /// A damped oscillator against its closed form: the error must shrink 4-fold when the step
    /// halves, with the exact Jacobian and with a wrong one (the W-method property), and with
    /// none at all.
    #[test]
    fn converges_at_second_order_whatever_the_jacobian() {
        let (k, d): (f64, f64) = (400.0, 4.0);
        let (wd, s) = ((k - d * d / 4.0).sqrt(), d / 2.0);
        let exact = |t: f64| (-s * t).exp() * ((wd * t).cos() + s / wd * (wd * t).sin());
        for (kj, dj) in [(k, d), (0.3 * k, 3.0 * d), (0.0, 0.0)] {
            let error = |h: f64| {
                let end =
                    ros2_advance(oscillator(k, d), |_, _| lin(kj, dj), &JointState { q: [1.0], qd: [0.0] }, 0.5, h)
                        .expect("factorises");
                (end.q[0] - exact(0.5)).abs()
            };
            let (coarse, fine) = (error(1e-3), error(0.5e-3));
            let order = (coarse / fine).log2();
            assert!((order - 2.0).abs() < 0.15, "J = ({kj}, {dj}): observed order {order}");
        }
    }

    /// A very stiff damper (`h D / M` = 1000): explicit methods blow up; ROS2 with the exact
    /// Jacobian damps the velocity by its stability function `R(-1000)` ≈ -0.005 per step (the
    /// sign alternates, the size collapses) and ends where the true motion stops, after
    /// `qd0 M / D` = 1e-6 m.
    #[test]
    fn stiff_damping_is_stable_and_collapses_at_once() {
        let d = 1e6;
        let z = -d * 1e-3;
        let r = (1.0 + (1.0 - 2.0 * GAMMA) * z) / ((1.0 - GAMMA * z) * (1.0 - GAMMA * z));
        let mut x = JointState { q: [0.0], qd: [1.0] };
        for _ in 0..5 {
            let next = ros2_step(oscillator(0.0, d), |_, _| lin(0.0, d), &x, 1e-3).expect("factorises");
            assert!((next.qd[0] - r * x.qd[0]).abs() <= 1e-12 * x.qd[0].abs(), "{} -> {}", x.qd[0], next.qd[0]);
            x = next;
        }
        assert!(r.abs() < 0.01);
        assert!((x.q[0] - 1e-6).abs() < 2e-8, "{}", x.q[0]);
    }

    #[test]
    fn refuses_a_matrix_that_is_not_positive_definite() {
        let bad = Linearization { mass: Matrix1::new(f64::NAN), ..lin(0.0, 0.0) };
        assert!(ros2_step(oscillator(1.0, 0.0), |_, _| bad, &JointState { q: [1.0], qd: [0.0] }, 1e-3).is_none());
        let x = JointState { q: [1.0], qd: [0.5] };
        assert_eq!(ros2_advance(oscillator(1.0, 0.0), |_, _| lin(1.0, 0.0), &x, -1.0, 1e-3), Some(x));
    }
}
