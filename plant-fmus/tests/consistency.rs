//! The algorithms against each other: RNEA inverts ABA, CRBA equals RNEA's unit-acceleration
//! columns, ABA equals CRBA + Cholesky, link-by-link kinetic energy equals `0.5 qd^T M qd`.

mod common;

use common::{for_random_states, max_abs, max_diff};
use nalgebra::SVector;

const STATES: usize = 200;

#[test]
fn rnea_inverts_forward_dynamics_at_random_states() {
    for_random_states(1, STATES, |name, chain, rng| {
        let q = rng.configuration(chain);
        let qd = rng.rates(chain, 2.0);
        let tau = rng.symmetric::<6>(5.0);
        let wrench = rng.wrench(10.0, 1.0);
        for w in [None, Some(&wrench)] {
            let qdd = chain.forward_dynamics(&q, &qd, &tau, w);
            let back = chain.rnea(&q, &qd, &qdd, w);
            let err = max_diff(&back, &tau) / (1.0 + max_abs(&tau));
            assert!(err < 1e-12, "{name}: relative torque error {err:e}");
        }
    });
}

#[test]
fn mass_matrix_is_spd_and_equals_rnea_unit_acceleration_columns() {
    for_random_states(2, STATES, |name, chain, rng| {
        let q = rng.configuration(chain);
        let m = chain.mass_matrix(&q);
        assert!((m - m.transpose()).amax() < 1e-15 * m.amax(), "{name}: M not symmetric");
        assert!(m.symmetric_eigenvalues().min() > 0.0, "{name}: M not positive definite");
        let g = chain.gravity_torques(&q);
        for j in 0..6 {
            let mut unit = [0.0; 6];
            unit[j] = 1.0;
            let column = chain.rnea(&q, &[0.0; 6], &unit, None);
            for i in 0..6 {
                let from_rnea = column[i] - g[i];
                assert!(
                    (m[(i, j)] - from_rnea).abs() < 1e-12 * (1.0 + m.amax()),
                    "{name}: M[{i},{j}] = {} by CRBA, {from_rnea} by RNEA",
                    m[(i, j)]
                );
            }
        }
    });
}

#[test]
fn articulated_body_equals_crba_cholesky() {
    for_random_states(3, STATES, |name, chain, rng| {
        let q = rng.configuration(chain);
        let qd = rng.rates(chain, 2.0);
        let tau = rng.symmetric::<6>(5.0);
        let wrench = rng.wrench(10.0, 1.0);
        let aba = chain.forward_dynamics(&q, &qd, &tau, Some(&wrench));
        let crba = chain.forward_dynamics_crba(&q, &qd, &tau, Some(&wrench));
        let err = max_diff(&aba, &crba) / (1.0 + max_abs(&crba));
        assert!(err < 1e-12, "{name}: ABA vs CRBA {err:e}");
    });
}

#[test]
fn link_by_link_kinetic_energy_equals_the_quadratic_form() {
    for_random_states(4, STATES, |name, chain, rng| {
        let q = rng.configuration(chain);
        let qd = rng.rates(chain, 2.0);
        let m = chain.mass_matrix(&q);
        let v = SVector::<f64, 6>::from(qd);
        let quadratic = 0.5 * v.dot(&(m * v));
        let bodies = chain.kinetic_energy(&q, &qd);
        assert!((bodies - quadratic).abs() < 1e-13 * (1.0 + quadratic), "{name}");
        assert!(quadratic > 0.0, "{name}: a moving chain has kinetic energy");
    });
}
