//! The algorithms against each other: RNEA inverts ABA, CRBA equals RNEA's unit-acceleration
//! columns, ABA equals CRBA + Cholesky, link-by-link kinetic energy equals `0.5 qd^T M qd`.

mod common;

use common::{dot, max_abs, max_diff, test_chains, Rng};
use nalgebra::SVector;

const STATES: usize = 200;

#[test]
fn rnea_inverts_forward_dynamics_at_random_states() {
    for (name, chain) in test_chains() {
        let mut rng = Rng::new(1);
        let mut worst = 0.0_f64;
        for k in 0..STATES {
            let q = rng.configuration(&chain);
            let qd = rng.rates(&chain, 2.0);
            let tau = rng.symmetric::<6>(5.0);
            let wrench = rng.wrench(10.0, 1.0);
            let w = if k % 2 == 0 { Some(&wrench) } else { None };
            let qdd = chain.forward_dynamics(&q, &qd, &tau, w);
            let back = chain.rnea(&q, &qd, &qdd, w);
            worst = worst.max(max_diff(&back, &tau) / (1.0 + max_abs(&tau)));
        }
        assert!(worst < 1e-10, "{name}: relative torque error {worst:e}");
    }
}

#[test]
fn mass_matrix_is_spd_and_equals_rnea_unit_acceleration_columns() {
    for (name, chain) in test_chains() {
        let mut rng = Rng::new(2);
        for _ in 0..STATES {
            let q = rng.configuration(&chain);
            let m = chain.mass_matrix(&q);
            assert!((m - m.transpose()).amax() < 1e-15 * m.amax(), "{name}: M not symmetric");
            assert!(m.symmetric_eigenvalues().min() > 0.0, "{name}: M not positive definite");
            let g = chain.gravity_torques(&q);
            for j in 0..6 {
                let mut e = [0.0; 6];
                e[j] = 1.0;
                let col = chain.rnea(&q, &[0.0; 6], &e, None);
                for i in 0..6 {
                    let from_rnea = col[i] - g[i];
                    assert!(
                        (m[(i, j)] - from_rnea).abs() < 1e-12 * (1.0 + m.amax()),
                        "{name}: M[{i},{j}] = {} by CRBA, {from_rnea} by RNEA",
                        m[(i, j)]
                    );
                }
            }
        }
    }
}

#[test]
fn articulated_body_equals_crba_cholesky() {
    for (name, chain) in test_chains() {
        let mut rng = Rng::new(3);
        for _ in 0..STATES {
            let q = rng.configuration(&chain);
            let qd = rng.rates(&chain, 2.0);
            let tau = rng.symmetric::<6>(5.0);
            let wrench = rng.wrench(10.0, 1.0);
            let aba = chain.forward_dynamics(&q, &qd, &tau, Some(&wrench));
            let crba = chain.forward_dynamics_crba(&q, &qd, &tau, Some(&wrench));
            let err = max_diff(&aba, &crba) / (1.0 + max_abs(&crba));
            assert!(err < 1e-9, "{name}: ABA vs CRBA {err:e}");
        }
    }
}

#[test]
fn link_by_link_kinetic_energy_equals_the_quadratic_form() {
    for (name, chain) in test_chains() {
        let mut rng = Rng::new(4);
        for _ in 0..STATES {
            let q = rng.configuration(&chain);
            let qd = rng.rates(&chain, 2.0);
            let m = chain.mass_matrix(&q);
            let v = SVector::<f64, 6>::from(qd);
            let quadratic = 0.5 * v.dot(&(m * v));
            let bodies = chain.kinetic_energy(&q, &qd);
            assert!((bodies - quadratic).abs() < 1e-13 * (1.0 + quadratic), "{name}");
            assert!(bodies > 0.0 || dot(&qd, &qd) == 0.0);
        }
    }
}
