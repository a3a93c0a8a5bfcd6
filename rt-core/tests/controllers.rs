//! SMC (eq. 10) and SMC-DOB (eq. 14): the laws term by term, switching functions, torque
//! limit, fault behaviour, and closed-loop tracking for N = 2 and N = 6.

mod common;

use common::{
    ConstantInertia, Rng, Start, Tick, closed_loop, exp3_gains, exp3_smc_dob, max_abs_error,
    sine_master, x_row_major,
};
use rt_core::{
    Controller, CoreError, Dynamics, JointState, MasterSample, Matrix, Smc, SmcDob, SmcGains,
    StepFault, Switching, TorqueLimit, TwoLinkArm, Vector,
};

/// Disturbance (46): sin(pi t) before 10 s, 5 sin(pi t) after, on both joints.
fn paper_disturbance(t: f64) -> Vector<2> {
    let a = if t < 10.0 { 1.0 } else { 5.0 };
    Vector::<2>::repeat(a * (std::f64::consts::PI * t).sin())
}

/// `ctl` at 1 kHz on the paper's arm (RK4 plant) tracking the paper's sine, no delay.
fn on_the_paper_arm<C: Controller<2>>(
    ctl: &mut C,
    disturbance: &dyn Fn(f64) -> Vector<2>,
    duration_s: f64,
    start: Start,
) -> Vec<Tick<2>> {
    closed_loop(
        ctl,
        &TwoLinkArm::PAPER,
        &sine_master::<2>,
        disturbance,
        1e-3,
        duration_s,
        start,
    )
}

#[test]
fn sign_saturation_and_tanh() {
    assert_eq!(Switching::Sign.apply(2.5), 1.0);
    assert_eq!(Switching::Sign.apply(-1e-300), -1.0);
    assert_eq!(Switching::Sign.apply(0.0), 0.0);
    let sat = Switching::Saturation { boundary: 0.2 };
    // Eq. 47: 1 above Delta, S / Delta inside, -1 below -Delta; continuous at +-Delta.
    assert_eq!(sat.apply(0.2), 1.0);
    assert_eq!(sat.apply(-0.2), -1.0);
    assert_eq!(sat.apply(0.05), 0.25);
    assert_eq!(sat.apply(-0.1), -0.5);
    assert_eq!(sat.apply(7.0), 1.0);
    assert_eq!(sat.apply(-7.0), -1.0);
    let tanh = Switching::Tanh { width: 0.5 };
    assert!((tanh.apply(0.5) - 1.0f64.tanh()).abs() < 1e-15);
    assert_eq!(tanh.apply(0.0), 0.0);
    assert!(tanh.apply(100.0) <= 1.0 && tanh.apply(-100.0) >= -1.0);
    for f in [Switching::Sign, sat, tanh] {
        assert!(f.apply(f64::NAN).is_nan(), "{f:?} hides a NaN");
    }
    assert_eq!(
        Switching::Saturation { boundary: -1.0 }.validate(),
        Err(CoreError::NonPositiveBoundary {
            parameter: "Saturation.boundary",
            value: -1.0
        })
    );
    assert!(Switching::Tanh { width: f64::NAN }.validate().is_err());
}

#[test]
fn gains_are_validated_with_actionable_messages() {
    let bad_lambda = SmcGains {
        lambda: Vector::<2>::new(150.0, 0.0),
        ..exp3_gains()
    };
    let err = Smc::new(TwoLinkArm::PAPER, bad_lambda, TorqueLimit::off()).unwrap_err();
    assert_eq!(
        err,
        CoreError::NonPositiveLambda {
            joint: 1,
            value: 0.0
        }
    );
    let msg = err.to_string();
    assert!(
        msg.contains("Lambda[1]") && msg.contains("= 0") && msg.contains("> 0"),
        "{msg}"
    );

    let bad_gain = SmcGains {
        switching_gain: -0.2,
        ..exp3_gains()
    };
    let err = SmcDob::new(
        TwoLinkArm::PAPER,
        bad_gain,
        x_row_major(),
        1e-3,
        TorqueLimit::off(),
    )
    .unwrap_err();
    assert!(err.to_string().contains("switching_gain = -0.2"), "{err}");

    let bad_limit = TorqueLimit::symmetric(Vector::<2>::new(f64::NAN, 1.0));
    let err = Smc::new(TwoLinkArm::PAPER, exp3_gains(), bad_limit).unwrap_err();
    assert!(matches!(
        err,
        CoreError::InvalidTorqueLimit { joint: 0, .. }
    ));

    let err = SmcDob::new(
        TwoLinkArm::PAPER,
        exp3_gains(),
        x_row_major(),
        0.0,
        TorqueLimit::off(),
    )
    .unwrap_err();
    assert!(err.to_string().contains("dt_s = 0"), "{err}");
    let err = SmcDob::new(
        TwoLinkArm::PAPER,
        exp3_gains(),
        Matrix::<2>::zeros(),
        1e-3,
        TorqueLimit::off(),
    )
    .unwrap_err();
    assert!(err.to_string().contains("singular"), "{err}");
}

#[test]
fn smc_and_smc_dob_compute_eqs_10_and_14_term_by_term() {
    let arm = TwoLinkArm::PAPER;
    let mut rng = Rng::new(20);
    let gains = SmcGains {
        lambda: Vector::<2>::new(150.0, 40.0),
        switching_gain: 0.7,
        switching: Switching::Saturation { boundary: 0.2 },
    };
    let mut smc = Smc::new(arm, gains, TorqueLimit::off()).expect("valid");
    let mut smc_dob =
        SmcDob::new(arm, gains, x_row_major(), 1e-3, TorqueLimit::off()).expect("valid");
    for _ in 0..200 {
        let state = JointState {
            q: rng.vector(-3.0, 3.0),
            qd: rng.vector(-2.0, 2.0),
        };
        let reference = MasterSample {
            q: rng.vector(-3.0, 3.0),
            qd: rng.vector(-2.0, 2.0),
            qdd: rng.vector(-2.0, 2.0),
        };
        let lambda = Matrix::<2>::from_diagonal(&gains.lambda);
        let e = state.q - reference.q;
        let e_dot = state.qd - reference.qd;
        let s = e_dot + lambda * e;
        let qsr_d = reference.qd - lambda * e;
        let qsr_dd = reference.qdd - lambda * e_dot;
        let sat = s.map(|si| (si / 0.2).clamp(-1.0, 1.0));
        let (m, c, g) = (
            arm.inertia(&state.q),
            arm.coriolis(&state.q, &state.qd),
            arm.gravity(&state.q),
        );
        let tau10 = m * qsr_dd + c * qsr_d + g - sat * 0.7;

        let out = smc.step(&state, &reference);
        assert_eq!((out.e, out.s, out.d_hat, out.fault), (e, s, None, None));
        assert!((out.tau - tau10).norm() < 1e-9 * (tau10.norm() + 1.0));

        let d_hat = smc_dob.observer().estimate(&state.qd);
        let out = smc_dob.step(&state, &reference);
        assert_eq!(out.d_hat, Some(d_hat));
        let tau14 = tau10 - d_hat;
        assert!((out.tau - tau14).norm() < 1e-9 * (tau14.norm() + 1.0));
    }
}

#[test]
fn torque_limit_clamps_each_joint_and_counts_limited_steps() {
    let arm = TwoLinkArm::PAPER;
    // Above gravity at q = 0 (127.4 and 24.5 N m), far below the start spike.
    let limit = TorqueLimit::symmetric(Vector::<2>::new(200.0, 30.0));
    assert_eq!(
        limit.apply(&Vector::<2>::new(250.0, -31.0)),
        (Vector::<2>::new(200.0, -30.0), true)
    );
    assert_eq!(
        limit.apply(&Vector::<2>::new(-200.0, 30.0)),
        (Vector::<2>::new(-200.0, 30.0), false)
    );
    let mut smc = Smc::new(arm, exp3_gains(), limit).expect("valid");
    let mut smc_dob = SmcDob::new(arm, exp3_gains(), x_row_major(), 1e-3, limit).expect("valid");
    let state = JointState::at_rest(Vector::<2>::zeros());
    smc_dob.reset(&state);
    // The master starts moving at 0.5 rad/s: the unlimited law asks for ~1.3 kN m (ERRATA).
    let start = MasterSample {
        qd: Vector::<2>::new(0.5, 0.5),
        ..MasterSample::at_rest(Vector::<2>::zeros())
    };
    for ctl in [&mut smc as &mut dyn Controller<2>, &mut smc_dob] {
        let out = ctl.step(&state, &start);
        assert!(out.limited);
        assert!(out.tau[0].abs() <= 200.0 && out.tau[1].abs() <= 30.0);
        assert_eq!(out.tau[0].abs(), 200.0);
        let quiet = ctl.step(&state, &MasterSample::at_rest(Vector::<2>::zeros()));
        assert!(!quiet.limited);
        let _ = ctl.step(&state, &start);
        assert_eq!(ctl.torque_limit_hits(), 2);
    }
    let mut unlimited = Smc::new(arm, exp3_gains(), TorqueLimit::off()).expect("valid");
    let spike = unlimited.step(&state, &start);
    assert!(spike.tau.amax() > 1000.0, "spike {:?}", spike.tau);
    assert_eq!(unlimited.torque_limit_hits(), 0);
}

#[test]
fn non_finite_input_gives_zero_torque_a_fault_and_leaves_the_observer_intact() {
    let arm = TwoLinkArm::PAPER;
    let mut smc = Smc::new(arm, exp3_gains(), TorqueLimit::off()).expect("valid");
    let mut smc_dob = exp3_smc_dob();
    let good = JointState {
        q: Vector::<2>::new(0.1, -0.2),
        qd: Vector::<2>::new(0.3, 0.1),
    };
    smc_dob.reset(&good);
    let reference = MasterSample::at_rest(Vector::<2>::zeros());
    let reference_out = smc_dob.clone().step(&good, &reference);

    let nan_state = JointState {
        qd: Vector::<2>::new(f64::NAN, 0.0),
        ..good
    };
    let inf_ref = MasterSample {
        qdd: Vector::<2>::new(0.0, f64::INFINITY),
        ..reference
    };
    for (state, reference_in) in [(nan_state, reference), (good, inf_ref)] {
        for ctl in [&mut smc as &mut dyn Controller<2>, &mut smc_dob] {
            let out = ctl.step(&state, &reference_in);
            assert_eq!(out.tau, Vector::<2>::zeros());
            assert_eq!(out.fault, Some(StepFault::NonFiniteInput));
            assert!(!out.limited);
        }
    }
    assert_eq!(smc.fault_count(), 2);
    assert_eq!(smc_dob.fault_count(), 2);
    // The faulted steps did not advance (or poison) the observer.
    let after = smc_dob.step(&good, &reference);
    assert_eq!(after, reference_out);

    // Overflow inside the law: finite inputs, non-finite torque.
    let huge = JointState::at_rest(Vector::<2>::new(1e307, 0.0));
    let out = smc.step(&huge, &MasterSample::at_rest(Vector::<2>::new(-1e307, 0.0)));
    assert_eq!(
        (out.tau, out.fault),
        (Vector::<2>::zeros(), Some(StepFault::NonFiniteTorque))
    );
}

/// The SMC-DOB on one joint of `ConstantInertia(inertia)`: `lambda` and `switching_gain`
/// with `sgn` switching, the observer gain `X = [x]`, the step `dt_s`, no torque limit.
/// The parameters must be valid (the model itself is not checked).
fn one_joint_smc_dob(
    inertia: f64,
    lambda: f64,
    switching_gain: f64,
    x: f64,
    dt_s: f64,
) -> SmcDob<ConstantInertia, 1> {
    let gains = SmcGains {
        lambda: Vector::<1>::new(lambda),
        switching_gain,
        switching: Switching::Sign,
    };
    SmcDob::new(
        ConstantInertia(inertia),
        gains,
        Matrix::<1>::new(x),
        dt_s,
        TorqueLimit::off(),
    )
    .expect("parameters are valid; the model is not checked here")
}

#[test]
fn smc_dob_reports_a_non_positive_definite_model() {
    let mut ctl = one_joint_smc_dob(-1.0, 10.0, 0.1, 1.0, 1e-3);
    let out = ctl.step(
        &JointState::at_rest(Vector::<1>::zeros()),
        &MasterSample::at_rest(Vector::<1>::new(1.0)),
    );
    assert_eq!(
        (out.tau[0], out.fault),
        (0.0, Some(StepFault::InertiaNotPositiveDefinite))
    );
    assert_eq!(ctl.fault_count(), 1);
}

#[test]
fn an_overflowing_observer_update_is_rejected_and_reported_with_the_torque() {
    // X^-1 = 1e300 and dt = 1e10 s: valid parameters whose Euler step overflows.
    let mut ctl = one_joint_smc_dob(1.0, 1.0, 0.0, 1e-300, 1e10);
    let state = JointState::at_rest(Vector::<1>::zeros());
    ctl.reset(&state);
    let reference = MasterSample {
        qdd: Vector::<1>::new(1.0),
        ..MasterSample::at_rest(Vector::<1>::zeros())
    };
    let out = ctl.step(&state, &reference);
    assert_eq!(out.fault, Some(StepFault::NonFiniteObserverState));
    assert_eq!(
        out.tau,
        Vector::<1>::new(1.0),
        "tau = M q''_sr, computed and applied"
    );
    assert_eq!(
        ctl.observer().estimate(&state.qd),
        Vector::<1>::zeros(),
        "z kept"
    );
    assert_eq!(ctl.fault_count(), 1);
}

#[test]
fn smc_dob_tracks_the_paper_sine_on_the_two_link_arm() {
    // Exp. 3 gains, no delay, disturbance (46) (t < 10 s), exact model, 1 kHz, RK4 plant.
    let log = on_the_paper_arm(
        &mut exp3_smc_dob(),
        &paper_disturbance,
        6.0,
        Start::OnReference,
    );
    let err_dob = max_abs_error(&log, 1.0);
    let d_err = log
        .iter()
        .filter(|tick| tick.t >= 3.0)
        .map(|tick| (tick.d_hat.expect("observer") - tick.d).amax())
        .fold(0.0, f64::max);

    // Same scenario with the plain SMC of Exp. 1 (beta = 0.2 < |d|): worse, which is the
    // paper's point, and shows the test can tell the two apart.
    let mut smc = Smc::new(TwoLinkArm::PAPER, exp3_gains(), TorqueLimit::off()).expect("valid");
    let log_smc = on_the_paper_arm(&mut smc, &paper_disturbance, 6.0, Start::OnReference);
    let err_smc = max_abs_error(&log_smc, 1.0);
    // Measured: SMC-DOB 1.2e-4 rad, SMC 3.0e-3 rad.
    assert!(err_dob < 5e-4, "SMC-DOB max |e| = {err_dob}");
    assert!(
        err_dob * 10.0 < err_smc,
        "SMC-DOB {err_dob} vs SMC {err_smc}"
    );
    // The observer is a first-order lag with its slowest pole near 4 rad/s: at pi rad/s it
    // trails a unit sine by ~0.6 (measured 0.64). Bounded, not diverging.
    assert!(d_err < 0.8, "observer error {d_err}");
}

#[test]
fn smc_dob_for_six_joints_converges_under_a_disturbance() {
    let plant = SixJoint;
    let gains = SmcGains {
        lambda: Vector::<6>::repeat(20.0),
        switching_gain: 0.3,
        switching: Switching::Saturation { boundary: 0.05 },
    };
    let x = Matrix::<6>::identity() * 0.05;
    let mut ctl = SmcDob::new(
        plant,
        gains,
        x,
        1e-3,
        TorqueLimit::symmetric(Vector::<6>::repeat(200.0)),
    )
    .expect("valid");
    let disturbance =
        |t: f64| Vector::<6>::from_fn(|i, _| 2.0 + (i as f64) * 0.3 * (0.5 * t).sin());
    let log = closed_loop(
        &mut ctl,
        &plant,
        &sine_master::<6>,
        &disturbance,
        1e-3,
        5.0,
        Start::OnReference,
    );
    let err = max_abs_error(&log, 2.0);
    let d_err = (log.last().expect("ran").d_hat.expect("observer") - disturbance(5.0)).amax();
    // Measured: 1.2e-4 rad and 1.6e-2 N m.
    assert!(err < 1e-3, "max |e| = {err}");
    assert!(d_err < 0.1, "|d_hat - d| = {d_err}");
}

/// Six decoupled joints, `M = diag(m_i + 0.1 cos q_i)`, `C` its Christoffel form (so
/// Property 1 holds), `G_i = g_i cos q_i`.
#[derive(Clone, Copy)]
struct SixJoint;

const MASS: [f64; 6] = [2.0, 1.5, 1.2, 0.8, 0.5, 0.3];
const GRAV: [f64; 6] = [9.0, 6.0, 4.0, 1.0, 0.5, 0.1];

impl Dynamics<6> for SixJoint {
    fn inertia(&self, q: &Vector<6>) -> Matrix<6> {
        Matrix::<6>::from_diagonal(&Vector::<6>::from_fn(|i, _| MASS[i] + 0.1 * q[i].cos()))
    }
    fn coriolis(&self, q: &Vector<6>, qd: &Vector<6>) -> Matrix<6> {
        Matrix::<6>::from_diagonal(&Vector::<6>::from_fn(|i, _| -0.05 * q[i].sin() * qd[i]))
    }
    fn gravity(&self, q: &Vector<6>) -> Vector<6> {
        Vector::<6>::from_fn(|i, _| GRAV[i] * q[i].cos())
    }
}

#[test]
fn from_rest_the_sliding_variable_recovers_only_at_the_switching_gain_rate() {
    // ERRATA: the laws have no term proportional to S. Starting at rest while q'_m(0) = 0.5
    // gives S(0) = -0.5. Joint 2 (small inertia) recovers; joint 1 barely moves in 3 s with
    // delta = 0.2, so e_1 settles near S_1 / Lambda (measured -3.5e-3 at 3 s).
    let log = on_the_paper_arm(
        &mut exp3_smc_dob(),
        &|_| Vector::<2>::zeros(),
        3.0,
        Start::AtRest,
    );
    let last = log.last().expect("ran");
    assert!(
        (last.e[0] - (-0.5 / 150.0)).abs() < 0.5e-3,
        "e_1 = {}",
        last.e[0]
    );
}
