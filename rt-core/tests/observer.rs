//! The disturbance observer (eqs. 11-13): its error dynamics, convergence, and the two
//! readings of the paper's `X`.

mod common;

use common::{ConstantInertia, Rng, Start, closed_loop, exp3_gains, sine_master, x_row_major};
use rt_core::{
    CoreError, Dob, Dynamics, Matrix, SmcDob, StepFault, TorqueLimit, TwoLinkArm, Vector,
};

/// The four numbers of [`x_row_major`] read column-major.
fn x_col_major() -> Matrix<2> {
    Matrix::<2>::new(0.02, -0.02, 0.0, 0.02)
}

#[test]
fn estimate_rate_is_x_inv_m_inv_times_the_estimation_error() {
    // Plant with a known acceleration: pick q, q', q'' and d, apply tau = M q'' + C q' + G - d.
    // Then one Euler tick must give (d_hat(k+1) - d_hat(k)) / dt = X^-1 M^-1 (d - d_hat(k)),
    // with q'(k+1) = q'(k) + dt q''.
    let arm = TwoLinkArm::PAPER;
    let mut rng = Rng::new(10);
    for x in [
        x_row_major(),
        x_col_major(),
        Matrix::<2>::new(0.3, 0.1, -0.2, 0.5),
    ] {
        let x_inv = x.try_inverse().expect("invertible");
        for _ in 0..200 {
            let dt = 1e-3;
            let mut dob = Dob::new(arm, x, dt).expect("valid");
            let q = rng.vector::<2>(-3.0, 3.0);
            let qd = rng.vector::<2>(-2.0, 2.0);
            let qdd = rng.vector::<2>(-10.0, 10.0);
            let d = rng.vector::<2>(-5.0, 5.0);
            // Start from an arbitrary z, not from reset.
            dob.reset(&rng.vector::<2>(-1.0, 1.0));
            let tau = arm.inertia(&q) * qdd + arm.coriolis(&q, &qd) * qd + arm.gravity(&q) - d;
            let d_hat0 = dob.estimate(&qd);
            dob.advance(&q, &qd, &tau).expect("finite");
            let d_hat1 = dob.estimate(&(qd + qdd * dt));
            let rate = (d_hat1 - d_hat0) / dt;
            let m_inv = arm.inertia(&q).try_inverse().expect("PD");
            let expected = x_inv * m_inv * (d - d_hat0);
            assert!(
                (rate - expected).norm() < 1e-6 * (expected.norm() + 1.0),
                "d_hat' = {rate:?}, X^-1 M^-1 (d - d_hat) = {expected:?}"
            );
        }
    }
}

#[test]
fn reset_makes_the_initial_estimate_zero() {
    let mut dob = Dob::new(TwoLinkArm::PAPER, x_row_major(), 1e-3).expect("valid");
    let qd0 = Vector::<2>::new(0.7, -1.1);
    dob.reset(&qd0);
    assert!(dob.estimate(&qd0).norm() < 1e-12);
    // A NaN velocity must not leave a NaN state behind.
    dob.reset(&Vector::<2>::new(f64::NAN, 0.0));
    assert_eq!(dob.estimate(&Vector::<2>::zeros()), Vector::<2>::zeros());
}

#[test]
fn both_readings_of_x_are_accepted_and_give_the_same_observer_eigenvalues() {
    let arm = TwoLinkArm::PAPER;
    let row = Dob::new(arm, x_row_major(), 1e-3).expect("row-major X is invertible");
    let col = Dob::new(arm, x_col_major(), 1e-3).expect("column-major X is invertible");
    let mut rng = Rng::new(11);
    for _ in 0..500 {
        let q = rng.vector::<2>(-3.2, 3.2);
        let m_inv = arm.inertia(&q).try_inverse().expect("PD");
        // Error dynamics e' = -X^-1 M^-1 e: for 2x2, trace and determinant fix the eigenvalues.
        let a = row.x_inv() * m_inv;
        let b = col.x_inv() * m_inv;
        assert!((a.trace() - b.trace()).abs() < 1e-9 * a.trace().abs());
        assert!((a.determinant() - b.determinant()).abs() < 1e-9 * a.determinant().abs());
        // ...and they are stable: positive trace and determinant, so Re(eig) > 0.
        assert!(a.trace() > 0.0 && a.determinant() > 0.0);
    }
}

#[test]
fn rejects_singular_or_non_finite_x_and_bad_dt() {
    let arm = TwoLinkArm::PAPER;
    let singular = Matrix::<2>::new(0.02, 0.04, 0.01, 0.02);
    assert!(matches!(
        Dob::new(arm, singular, 1e-3),
        Err(CoreError::SingularObserverMatrix { .. })
    ));
    let nan = Matrix::<2>::new(0.02, 0.0, f64::NAN, 0.02);
    assert!(matches!(
        Dob::new(arm, nan, 1e-3),
        Err(CoreError::NonFiniteObserverMatrix { row: 1, col: 0, .. })
    ));
    for dt in [0.0, -1e-3, f64::NAN, f64::INFINITY] {
        assert!(matches!(
            Dob::new(arm, x_row_major(), dt),
            Err(CoreError::InvalidTimeStep { .. })
        ));
    }
    // A 3x3 X (on a unit-mass model) with a zero leading pivot needs the row exchange, and is fine.
    let permuted = Matrix::<3>::new(0.0, 1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 2.0);
    let dob = Dob::new(ConstantInertia(1.0), permuted, 1e-3).expect("invertible after pivoting");
    assert!((dob.x_inv() * permuted - Matrix::<3>::identity()).norm() < 1e-15);
}

#[test]
fn advance_rejects_non_finite_input_and_keeps_its_state() {
    let arm = TwoLinkArm::PAPER;
    let mut dob = Dob::new(arm, x_row_major(), 1e-3).expect("valid");
    let qd = Vector::<2>::new(0.1, 0.2);
    dob.reset(&qd);
    let before = dob.estimate(&qd);
    let q = Vector::<2>::zeros();
    assert_eq!(
        dob.advance(&q, &qd, &Vector::<2>::new(f64::INFINITY, 0.0)),
        Err(StepFault::NonFiniteInput)
    );
    assert_eq!(dob.estimate(&qd), before);
}

#[test]
fn converges_to_a_constant_disturbance_in_closed_loop() {
    // SMC-DOB (Exp. 3 gains, both X readings) on the exact model, constant d = [2, -1.5].
    let arm = TwoLinkArm::PAPER;
    let gains = exp3_gains();
    let d = Vector::<2>::new(2.0, -1.5);
    for x in [x_row_major(), x_col_major()] {
        let mut ctl = SmcDob::new(arm, gains, x, 1e-3, TorqueLimit::off()).expect("valid");
        let log = closed_loop(
            &mut ctl,
            &arm,
            &sine_master::<2>,
            &|_| d,
            1e-3,
            5.0,
            Start::OnReference,
        );
        let last = log.last().expect("ran");
        let d_hat = last.d_hat.expect("SMC-DOB reports d_hat");
        // The observer's error follows e' = -X^-1 M^-1 e plus the sgn chattering it also
        // sees; after 5 s (slowest pole ~4 rad/s) it is a few mN m (measured: 2-3e-3).
        assert!((d_hat - d).amax() < 0.02, "d_hat = {d_hat:?}, d = {d:?}");
    }
}

#[test]
fn open_loop_estimate_converges_to_a_constant_disturbance() {
    // No controller: a fixed torque, the arm moves, the estimate still converges
    // ("whatever tau is", ERRATA). Exact model, plant integrated by RK4 inside the tick.
    let arm = TwoLinkArm::PAPER;
    let dt = 1e-3;
    let mut dob = Dob::new(arm, x_row_major(), dt).expect("valid");
    let d = Vector::<2>::new(1.0, -0.5);
    let tau = Vector::<2>::new(120.0, 20.0); // roughly holds the arm up near q = 0
    let mut x = rt_core::JointState::at_rest(Vector::<2>::new(0.0, 0.0));
    dob.reset(&x.qd);
    for k in 0..3000 {
        dob.advance(&x.q, &x.qd, &tau).expect("finite");
        for j in 0..4 {
            x = common::rk4(
                &arm,
                &x,
                &tau,
                &|_| d,
                k as f64 * dt + j as f64 * dt / 4.0,
                dt / 4.0,
            );
        }
    }
    let err = (dob.estimate(&x.qd) - d).amax();
    // Measured 0.015: the forward-Euler bias while the arm swings, not a lack of convergence.
    assert!(
        err < 0.05,
        "|d_hat - d| = {err} after 3 s, arm at {:?}",
        x.q
    );
}
