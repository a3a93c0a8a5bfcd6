//! Properties 1 and 2 of the paper (eqs. 2-3) for `TwoLinkArm` on many random states: they
//! guard the typo fixes of eq. 45 (see ERRATA.md).

mod common;

use common::{Rng, central_difference};
use rt_core::{Dynamics, Matrix, TwoLinkArm, Vector};

/// `M'` along the motion, by central differences of `M(q + s q')` in `s`.
fn inertia_rate(arm: &TwoLinkArm, q: &Vector<2>, qd: &Vector<2>) -> Matrix<2> {
    central_difference(|q| arm.inertia(q), q, qd, 1e-6)
}

#[test]
fn property_1_mdot_minus_2c_is_skew_symmetric() {
    let arm = TwoLinkArm::PAPER;
    let mut rng = Rng::new(1);
    for _ in 0..2000 {
        let q = rng.vector::<2>(-std::f64::consts::PI, std::f64::consts::PI);
        let qd = rng.vector::<2>(-5.0, 5.0);
        let x = rng.vector::<2>(-3.0, 3.0);
        let n = inertia_rate(&arm, &q, &qd) - arm.coriolis(&q, &qd) * 2.0;
        let scale = arm.coriolis(&q, &qd).norm() * x.norm_squared() + 1.0;
        let quad = x.dot(&(n * x));
        assert!(
            quad.abs() < 1e-7 * scale,
            "x^T (M' - 2C) x = {quad} at q = {q:?}, q' = {qd:?}"
        );
        let sym = n + n.transpose();
        assert!(
            sym.norm() < 1e-7 * (n.norm() + 1.0),
            "M' - 2C not skew: {n:?}"
        );
    }
}

#[test]
fn property_1_fails_with_the_printed_c12() {
    // The printed (45) has -h (q1 + q2') for the entry that is C12: Property 1 must then fail,
    // so the test above can detect that typo.
    let arm = TwoLinkArm::PAPER;
    let q = Vector::<2>::new(0.4, 0.9);
    let qd = Vector::<2>::new(1.3, -0.7);
    let mut c = arm.coriolis(&q, &qd);
    let h = 5.0 * 0.7 * 0.5 * q[1].sin();
    c[(0, 1)] = -h * (q[0] + qd[1]);
    let n = inertia_rate(&arm, &q, &qd) - c * 2.0;
    assert!((n + n.transpose()).norm() > 1e-2);
}

#[test]
fn property_2_inertia_is_symmetric_positive_definite() {
    let arm = TwoLinkArm::PAPER;
    let mut rng = Rng::new(2);
    let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
    for _ in 0..2000 {
        let q = rng.vector::<2>(-10.0, 10.0);
        let m = arm.inertia(&q);
        assert_eq!(m[(0, 1)], m[(1, 0)], "M not symmetric at {q:?}");
        let eig = m.symmetric_eigenvalues();
        lo = lo.min(eig.min());
        hi = hi.max(eig.max());
        assert!(m.cholesky().is_some(), "M not PD at {q:?}");
    }
    // gamma_1 and gamma_2 of eq. 3 exist: bounded away from 0 and above.
    assert!(lo > 0.1 && hi < 20.0, "eigenvalues of M in [{lo}, {hi}]");
}

#[test]
fn gravity_is_the_gradient_of_the_potential_energy() {
    // Guards the cos(q1) fix in G1.
    let arm = TwoLinkArm::PAPER;
    let potential = |q: &Vector<2>| {
        let (m1, m2, l1, l2, g) = (10.0, 5.0, 0.7, 0.5, 9.8);
        (m1 + m2) * g * l1 * q[0].sin() + m2 * g * l2 * (q[0] + q[1]).sin()
    };
    let mut rng = Rng::new(3);
    for _ in 0..200 {
        let q = rng.vector::<2>(-3.0, 3.0);
        let grad = Vector::<2>::from_fn(|i, _| {
            central_difference(potential, &q, &Vector::ith(i, 1.0), 1e-6)
        });
        assert!(
            (grad - arm.gravity(&q)).norm() < 1e-6,
            "G != dU/dq at {q:?}"
        );
    }
}
