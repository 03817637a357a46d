//! Energy: conservation under RK4, the energy-rate identity `dE/dt = qd . tau + P_wrench`, and
//! the Coriolis term of RNEA against the Christoffel symbols of `dM/dq` (the identity behind the
//! skew symmetry of `dM/dt - 2C`).

mod common;

use common::{anthropomorphic, dot, for_random_states, test_chains, Rng};
use nalgebra::{SMatrix, SVector};
use plant_fmus::dynamics::{rk4_step, Chain, Integrable, JointState};
use teleop_core::Vec3;

/// 10 s at the plant models' slowest internal step.
const STEP: f64 = 0.25e-3;
const DURATION: f64 = 10.0;
const SAMPLE: f64 = 1e-3;

/// Integrates the free (tau = 0) motion for [`DURATION`] in steps of `step` and returns the
/// largest `|E(t) - E(0)|` divided by the largest kinetic energy seen, the scale on which the
/// drift matters.
fn free_motion_drift(chain: &Chain<6>, start: JointState<6>, step: f64) -> f64 {
    let rate = |_t: f64, x: &JointState<6>| chain.state_rate(x, &[0.0; 6], None);
    let e0 = chain.energy(&start.q, &start.qd).total();
    let (mut x, mut worst, mut kinetic_max) = (start, 0.0_f64, 0.0_f64);
    let steps = (DURATION / step).round() as usize;
    // Energy is sampled once per millisecond (a plant FMU's communication step), which halves
    // the cost of this test in debug builds without hiding a drift that builds up over seconds.
    let sample_every = (SAMPLE / step).round() as usize;
    for k in 0..steps {
        x = rk4_step(rate, k as f64 * step, &x, step);
        if (k + 1) % sample_every == 0 {
            let e = chain.energy(&x.q, &x.qd);
            worst = worst.max((e.total() - e0).abs());
            kinetic_max = kinetic_max.max(e.kinetic);
        }
    }
    worst / kinetic_max
}

#[test]
fn energy_is_conserved_without_gravity() {
    for (name, mut chain) in test_chains() {
        chain.set_gravity(Vec3::zeros()).expect("zero gravity");
        let mut rng = Rng::new(20);
        let q = rng.configuration(&chain);
        let qd = rng.rates(&chain, 1.0);
        let drift = free_motion_drift(&chain, JointState { q, qd }, STEP);
        eprintln!("{name}, gravity off: relative energy drift {drift:e}");
        assert!(drift < 1e-11, "{name}: relative energy drift {drift:e}");
    }
}

#[test]
fn kinetic_plus_potential_is_conserved_with_gravity() {
    // The master arm's rod would slide out of its guide under gravity without joint limits, so
    // the gravity case runs on the 6R arm, in a general pose and slowly moving at the start.
    let chain = anthropomorphic();
    let mut rng = Rng::new(21);
    let q = rng.configuration(&chain);
    let start = JointState { q, qd: rng.rates(&chain, 0.5) };
    let drift = free_motion_drift(&chain, start, STEP);
    eprintln!("6R, gravity on: relative energy drift {drift:e}");
    assert!(drift < 1e-8, "6R with gravity: relative energy drift {drift:e}");
    // What drift there is must be RK4's truncation error, shrinking ~16-fold per halved step;
    // an inconsistency between the dynamics and the energy would not shrink.
    let coarse = free_motion_drift(&chain, start, 2.0 * STEP);
    eprintln!("6R, gravity on, step {} s: drift {coarse:e}", 2.0 * STEP);
    assert!(coarse / drift > 10.0, "drift {coarse:e} at 2h vs {drift:e} at h: not 4th order");
}

/// `dE/dt` by a central difference of `E` along the motion, against the power put in by the
/// joint torques and by the tool wrench (tool twist from teleop-core's Jacobian).
#[test]
fn energy_rate_equals_input_power() {
    for_random_states(22, 50, |name, chain, rng| {
        let x = JointState { q: rng.configuration(chain), qd: rng.rates(chain, 2.0) };
        let tau = rng.symmetric::<6>(3.0);
        let wrench = rng.wrench(10.0, 1.0);
        let rate = chain.state_rate(&x, &tau, Some(&wrench));
        let eps = 1e-6;
        let energy_at = |s: f64| {
            let moved = x.add_scaled(s, &rate);
            chain.energy(&moved.q, &moved.qd).total()
        };
        let de_dt = (energy_at(eps) - energy_at(-eps)) / (2.0 * eps);
        let twist = chain.kinematics().jacobian(&x.q) * SVector::<f64, 6>::from(x.qd);
        let v = Vec3::new(twist[0], twist[1], twist[2]);
        let w = Vec3::new(twist[3], twist[4], twist[5]);
        let power = dot(&x.qd, &tau) + wrench.force.dot(&v) + wrench.moment.dot(&w);
        assert!((de_dt - power).abs() < 1e-6 * (1.0 + power.abs()), "{name}: dE/dt {de_dt} vs power {power}");
    });
}

/// `dM/dq_k` by central differences of CRBA's `M`.
fn mass_matrix_gradient(chain: &Chain<6>, q: &[f64; 6]) -> [SMatrix<f64, 6, 6>; 6] {
    core::array::from_fn(|k| {
        let eps = 1e-6;
        let (mut plus, mut minus) = (*q, *q);
        plus[k] += eps;
        minus[k] -= eps;
        (chain.mass_matrix(&plus) - chain.mass_matrix(&minus)) / (2.0 * eps)
    })
}

/// The Christoffel-symbol Coriolis matrix `C_kj = sum_i c_ijk qd_i`,
/// `c_ijk = 0.5 (dM_kj/dq_i + dM_ki/dq_j - dM_ij/dq_k)`, is the one for which `dM/dt - 2C` is
/// skew; RNEA's velocity terms `h(q, qd) - g(q)` must equal `C qd`, and then
/// `qd^T (dM/dt - 2C) qd = 0` holds for RNEA's Coriolis torques too.
#[test]
fn rnea_coriolis_equals_christoffel_form_and_mdot_minus_2c_is_skew() {
    for_random_states(23, 30, |name, chain, rng| {
        let q = rng.configuration(chain);
        let qd = rng.rates(chain, 2.0);
        let dm = mass_matrix_gradient(chain, &q);
        let mut c = SMatrix::<f64, 6, 6>::zeros();
        for k in 0..6 {
            for j in 0..6 {
                c[(k, j)] = (0..6).map(|i| 0.5 * (dm[i][(k, j)] + dm[j][(k, i)] - dm[k][(i, j)]) * qd[i]).sum();
            }
        }
        let m_dot: SMatrix<f64, 6, 6> = (0..6).map(|i| dm[i] * qd[i]).sum();
        let n = m_dot - 2.0 * c;
        assert!((n + n.transpose()).amax() < 1e-8, "{name}: dM/dt - 2C not skew");

        let qd_v = SVector::<f64, 6>::from(qd);
        let coriolis = c * qd_v;
        let (h, g) = (chain.bias_torques(&q, &qd), chain.gravity_torques(&q));
        let rnea_coriolis: [f64; 6] = core::array::from_fn(|i| h[i] - g[i]);
        for i in 0..6 {
            assert!(
                (rnea_coriolis[i] - coriolis[i]).abs() < 1e-7 * (1.0 + coriolis.amax()),
                "{name}: joint {i}: RNEA {} vs Christoffel {}",
                rnea_coriolis[i],
                coriolis[i]
            );
        }
        // The energy form with RNEA's own velocity torques.
        let m_dot_quad = qd_v.dot(&(m_dot * qd_v));
        let quad = m_dot_quad - 2.0 * dot(&qd, &rnea_coriolis);
        assert!(quad.abs() < 1e-7 * (1.0 + m_dot_quad.abs()), "{name}: {quad}");
    });
}
