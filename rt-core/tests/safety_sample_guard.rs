//! The sample validators and the torque gate: each rejection reason, the ordering rules,
//! and properties over arbitrary `f64` input (NaN, infinities, huge values): nothing
//! panics, every sample is either accepted (and then finite and in range) or rejected
//! and counted, and nothing non-finite or out of limits is ever published.

mod common;

use common::wild::wild_f64;
use proptest::prelude::*;
use rt_core::safety::{
    MasterGuard, RejectReason, SampleLimits, SlaveStateGuard, TorqueCommandGuard, TorqueFix,
    TorqueSanitizer, sanitize_torque,
};
use rt_core::{JointState, MasterSample, Vector};

const TOL_NS: i64 = 1_000;

fn limits() -> SampleLimits<2> {
    SampleLimits {
        q_min_rad: Vector::<2>::new(-1.0, -2.0),
        q_max_rad: Vector::<2>::new(1.5, 2.0),
        qd_max_radps: Vector::<2>::new(3.0, 4.0),
        qdd_max_radps2: Vector::<2>::new(50.0, 60.0),
        tau_max_nm: Vector::<2>::new(200.0, 50.0),
        force_max_n: 30.0,
    }
}

fn master(q: [f64; 2], qd: [f64; 2], qdd: [f64; 2]) -> MasterSample<2> {
    MasterSample {
        q: Vector::<2>::from(q),
        qd: Vector::<2>::from(qd),
        qdd: Vector::<2>::from(qdd),
    }
}

fn ok_master() -> MasterSample<2> {
    master([0.1, 0.2], [0.0, 0.0], [0.0, 0.0])
}

#[test]
fn each_value_reason_is_reported_with_its_joint() {
    let mut g = MasterGuard::new(limits(), TOL_NS).expect("valid limits");
    let cases = [
        (
            master([0.0, f64::NAN], [0.0; 2], [0.0; 2]),
            RejectReason::NonFinite,
            1,
        ),
        (
            master([0.0; 2], [f64::INFINITY, 0.0], [0.0; 2]),
            RejectReason::NonFinite,
            0,
        ),
        (
            master([1.6, 0.0], [0.0; 2], [0.0; 2]),
            RejectReason::PositionOutOfRange,
            0,
        ),
        (
            master([0.0, -2.1], [0.0; 2], [0.0; 2]),
            RejectReason::PositionOutOfRange,
            1,
        ),
        (
            master([0.0; 2], [0.0, -4.5], [0.0; 2]),
            RejectReason::VelocityOutOfRange,
            1,
        ),
        (
            master([0.0; 2], [0.0; 2], [51.0, 0.0]),
            RejectReason::AccelerationOutOfRange,
            0,
        ),
    ];
    for (seq, (sample, reason, joint)) in cases.iter().enumerate() {
        let r = g
            .check(seq as u64, seq as i64, 100, sample)
            .expect_err("bad sample");
        assert_eq!((r.reason, r.joint), (*reason, Some(*joint)), "case {seq}");
    }
    assert_eq!(g.counters().get(RejectReason::NonFinite), 2);
    assert_eq!(g.counters().get(RejectReason::PositionOutOfRange), 2);
    assert_eq!(g.counters().total(), 6);
    // The bounds themselves are allowed.
    let edge = master([1.5, -2.0], [3.0, -4.0], [-50.0, 60.0]);
    assert!(g.check(10, 10, 100, &edge).is_ok());
}

#[test]
fn ordering_rules_and_the_future_tolerance() {
    let mut g = MasterGuard::new(limits(), TOL_NS).expect("valid limits");
    let s = ok_master();
    let now = 1_000_000;
    // Exactly at the tolerance is accepted; one ns more is from the future.
    assert_eq!(
        g.check(1, now + TOL_NS + 1, now, &s).unwrap_err().reason,
        RejectReason::TimestampFromFuture
    );
    assert!(g.check(1, now + TOL_NS, now, &s).is_ok());
    let t = now + TOL_NS;
    assert_eq!(
        g.check(1, t + 5, now + 10, &s).unwrap_err().reason,
        RejectReason::DuplicateSequence
    );
    assert_eq!(
        g.check(0, t + 5, now + 10, &s).unwrap_err().reason,
        RejectReason::OutOfOrderSequence
    );
    assert_eq!(
        g.check(2, t, now + 10, &s).unwrap_err().reason,
        RejectReason::TimestampBackwards
    );
    assert_eq!(
        g.check(2, t - 1, now + 10, &s).unwrap_err().reason,
        RejectReason::TimestampBackwards
    );
    // Gaps in the numbering are fine (lost samples).
    assert!(g.check(7, t + 1, now + 10, &s).is_ok());
    for r in [
        RejectReason::TimestampFromFuture,
        RejectReason::DuplicateSequence,
        RejectReason::OutOfOrderSequence,
    ] {
        assert_eq!(g.counters().get(r), 1, "{r:?}");
    }
    assert_eq!(g.counters().get(RejectReason::TimestampBackwards), 2);
}

#[test]
fn a_rejected_sample_does_not_move_the_stream_state() {
    let mut g = MasterGuard::new(limits(), TOL_NS).expect("valid limits");
    assert!(g.check(1, 10, 100, &ok_master()).is_ok());
    // A corrupt sample with a huge sequence number and a NaN is rejected for the NaN...
    let bad = master([f64::NAN, 0.0], [0.0; 2], [0.0; 2]);
    assert!(g.check(u64::MAX, 20, 100, &bad).is_err());
    // ...and does not lock the stream out: the next good sample still passes.
    assert!(g.check(2, 30, 100, &ok_master()).is_ok());
    // A restarted peer numbers from 0 again: rejected until the shell resyncs.
    assert!(g.check(0, 40, 100, &ok_master()).is_err());
    g.resync();
    assert!(g.check(0, 40, 100, &ok_master()).is_ok());
    assert_eq!(g.counters().total(), 2, "counters survive resync");
}

#[test]
fn slave_state_and_torque_guards() {
    let mut s = SlaveStateGuard::new(limits(), TOL_NS).expect("valid limits");
    let state = JointState::at_rest(Vector::<2>::new(0.0, 0.0));
    assert!(s.check(1, 1, 10, &state, 29.0).is_ok());
    assert_eq!(
        s.check(2, 2, 10, &state, -31.0).unwrap_err().reason,
        RejectReason::ForceOutOfRange
    );
    assert_eq!(
        s.check(2, 2, 10, &state, f64::NAN).unwrap_err().reason,
        RejectReason::NonFinite
    );
    let fast = JointState {
        q: Vector::<2>::zeros(),
        qd: Vector::<2>::new(0.0, 9.0),
    };
    assert_eq!(
        s.check(2, 2, 10, &fast, 0.0).unwrap_err().reason,
        RejectReason::VelocityOutOfRange
    );

    let mut t = TorqueCommandGuard::new(limits(), TOL_NS).expect("valid limits");
    assert!(t.check(1, 1, 10, &Vector::<2>::new(-200.0, 50.0)).is_ok());
    let r = t.check(2, 2, 10, &Vector::<2>::new(0.0, 50.1)).unwrap_err();
    assert_eq!(
        (r.reason, r.joint),
        (RejectReason::TorqueOutOfRange, Some(1))
    );
    assert_eq!(
        t.check(2, 2, 10, &Vector::<2>::new(f64::NEG_INFINITY, 0.0))
            .unwrap_err()
            .reason,
        RejectReason::NonFinite
    );
}

#[test]
fn limits_and_tolerance_are_range_checked() {
    let mut l = limits();
    l.q_max_rad[1] = -3.0;
    let e = l.validate().unwrap_err();
    assert_eq!((e.parameter, e.joint), ("q_max_rad", Some(1)));
    assert!(e.to_string().contains("q_max_rad[1] = -3"), "{e}");
    let mut l = limits();
    l.qd_max_radps[0] = f64::NAN;
    assert_eq!(l.validate().unwrap_err().parameter, "qd_max_radps");
    let mut l = limits();
    l.force_max_n = 0.0;
    assert_eq!(l.validate().unwrap_err().parameter, "force_max_n");
    // Unbounded positions and unchecked magnitudes are allowed; an unbounded torque is not.
    let mut l = limits();
    l.q_min_rad[0] = f64::NEG_INFINITY;
    l.q_max_rad[0] = f64::INFINITY;
    l.qdd_max_radps2[1] = f64::INFINITY;
    assert!(l.validate().is_ok());
    assert_eq!(
        MasterGuard::new(limits(), -1).unwrap_err().parameter,
        "future_tolerance_ns"
    );
    assert!(TorqueSanitizer::new(Vector::<2>::new(1.0, f64::INFINITY)).is_err());
}

#[test]
fn sanitize_replaces_non_finite_and_clamps() {
    let limit = Vector::<2>::new(10.0, 5.0);
    let safe = Vector::<2>::new(20.0, f64::NAN); // a bad safe torque is fixed too
    let (out, fix) = sanitize_torque(&Vector::<2>::new(1.0, f64::INFINITY), &safe, &limit);
    assert_eq!(
        (out, fix),
        (Vector::<2>::new(10.0, 0.0), TorqueFix::Replaced)
    );
    let (out, fix) = sanitize_torque(&Vector::<2>::new(-3.0, 4.0), &safe, &limit);
    assert_eq!((out, fix), (Vector::<2>::new(-3.0, 4.0), TorqueFix::None));
    let mut gate = TorqueSanitizer::new(limit).expect("finite limits");
    gate.apply(&Vector::<2>::new(-30.0, 0.0), &Vector::<2>::zeros());
    gate.apply(&Vector::<2>::new(f64::NAN, 0.0), &Vector::<2>::zeros());
    gate.apply(&Vector::<2>::new(1.0, 0.0), &Vector::<2>::zeros());
    assert_eq!((gate.clamped(), gate.replaced()), (1, 1));
}

/// Any `f64`, with the awkward ones well represented: the extremes of the range and the
/// smallest normal number share one weight among them.
fn wild() -> impl Strategy<Value = f64> {
    prop_oneof![
        6 => wild_f64(5.0, 3, &[f64::NAN, f64::INFINITY, f64::NEG_INFINITY]),
        1 => prop_oneof![Just(f64::MAX), Just(f64::MIN), Just(1e300), Just(-1e300), Just(f64::MIN_POSITIVE), Just(-0.0)],
    ]
}

fn wild2() -> impl Strategy<Value = [f64; 2]> {
    [wild(), wild()]
}

fn in_range(l: &SampleLimits<2>, m: &MasterSample<2>) -> bool {
    (0..2).all(|i| {
        m.q[i].is_finite()
            && m.qd[i].is_finite()
            && m.qdd[i].is_finite()
            && l.q_min_rad[i] <= m.q[i]
            && m.q[i] <= l.q_max_rad[i]
            && m.qd[i].abs() <= l.qd_max_radps[i]
            && m.qdd[i].abs() <= l.qdd_max_radps2[i]
    })
}

proptest! {
    #[test]
    fn master_samples_are_accepted_only_if_finite_in_range_and_in_order(
        samples in prop::collection::vec(
            (wild2(), wild2(), wild2(), 0u64..20, -50i64..2_000, 0i64..1_000),
            1..40,
        )
    ) {
        let l = limits();
        let mut g = MasterGuard::new(l, TOL_NS).expect("valid limits");
        let mut last: Option<(u64, i64)> = None;
        let mut rejected = 0u64;
        let mut now = 0i64;
        for (q, qd, qdd, seq, t_send, dt) in samples {
            now += dt;
            let m = master(q, qd, qdd);
            let before = g.counters().total();
            match g.check(seq, t_send, now, &m) {
                Ok(()) => {
                    prop_assert!(in_range(&l, &m), "accepted {m:?}");
                    prop_assert!(t_send <= now + TOL_NS);
                    if let Some((s0, t0)) = last {
                        prop_assert!(seq > s0 && t_send > t0);
                    }
                    last = Some((seq, t_send));
                    prop_assert_eq!(g.counters().total(), before);
                }
                Err(r) => {
                    rejected += 1;
                    prop_assert_eq!(g.counters().total(), before + 1);
                    prop_assert!(g.counters().get(r.reason) >= 1);
                    if in_range(&l, &m) {
                        // A valid value can only fail on ordering or time.
                        prop_assert!(matches!(r.reason,
                            RejectReason::TimestampFromFuture | RejectReason::TimestampBackwards
                            | RejectReason::DuplicateSequence | RejectReason::OutOfOrderSequence));
                    }
                }
            }
        }
        prop_assert_eq!(g.counters().total(), rejected);
    }

    #[test]
    fn slave_states_and_torques_never_pass_non_finite(
        q in wild2(), qd in wild2(), f in wild(), tau in wild2(), seq in 0u64..5, t in -10i64..10,
    ) {
        let l = limits();
        let mut s = SlaveStateGuard::new(l, TOL_NS).expect("valid limits");
        let state = JointState { q: Vector::<2>::from(q), qd: Vector::<2>::from(qd) };
        if s.check(seq, t, 0, &state, f).is_ok() {
            prop_assert!(state.q.iter().chain(state.qd.iter()).all(|x| x.is_finite()));
            prop_assert!(f.is_finite() && f.abs() <= l.force_max_n);
            prop_assert!((0..2).all(|i| state.qd[i].abs() <= l.qd_max_radps[i]));
        }
        let mut g = TorqueCommandGuard::new(l, TOL_NS).expect("valid limits");
        let tau = Vector::<2>::from(tau);
        if g.check(seq, t, 0, &tau).is_ok() {
            prop_assert!((0..2).all(|i| tau[i].is_finite() && tau[i].abs() <= l.tau_max_nm[i]));
        } else {
            prop_assert_eq!(g.counters().total(), 1);
        }
    }

    #[test]
    fn sanitized_torque_is_always_finite_and_within_limits(
        tau in wild2(), safe in wild2(), limit in wild2(),
    ) {
        let limit = Vector::<2>::from(limit);
        let (out, fix) = sanitize_torque(&Vector::<2>::from(tau), &Vector::<2>::from(safe), &limit);
        for i in 0..2 {
            let bound = if limit[i].is_finite() && limit[i] > 0.0 { limit[i] } else { 0.0 };
            prop_assert!(out[i].is_finite(), "joint {i}: {}", out[i]);
            prop_assert!(out[i].abs() <= bound, "joint {i}: {} > {bound}", out[i]);
        }
        let tau_finite = tau.iter().all(|t| t.is_finite());
        prop_assert_eq!(fix == TorqueFix::Replaced, !tau_finite);
        if fix == TorqueFix::None {
            prop_assert_eq!(out, Vector::<2>::from(tau));
        }
    }
}
