//! The safe stop on the paper's arm, integrated with RK4 under zero-order-hold torque:
//! from a moving state it brings the arm to rest at the latched position, with a finite,
//! limited torque at every tick.

mod common;

use common::wild::wild_f64;
use proptest::prelude::*;
use rt_core::safety::{SafeStop, SafeStopGains};
use rt_core::{Dynamics, JointState, TwoLinkArm, Vector};

const DT: f64 = 1e-3;

fn gains() -> SafeStopGains<2> {
    SafeStopGains {
        kp_nm_per_rad: Vector::<2>::new(400.0, 100.0),
        kd_nm_s_per_rad: Vector::<2>::new(150.0, 20.0),
        torque_limit_nm: Vector::<2>::new(250.0, 60.0),
    }
}

/// Runs the safe stop on `plant` for `seconds`, from `start`; returns the final state, the
/// latched hold and the largest excursion from the hold seen per joint.
fn settle(
    nominal: TwoLinkArm,
    plant: TwoLinkArm,
    start: JointState<2>,
    seconds: f64,
) -> (JointState<2>, Vector<2>, Vector<2>) {
    let mut stop = SafeStop::new(nominal, gains()).expect("valid gains");
    assert!(stop.engage(&start.q));
    let mut x = start;
    let mut peak = Vector::<2>::zeros();
    let zero = |_: f64| Vector::<2>::zeros();
    let ticks = (seconds / DT) as usize;
    for k in 0..ticks {
        let out = stop.step(&x);
        assert!(!out.degraded, "tick {k}");
        for i in 0..2 {
            assert!(out.tau[i].is_finite(), "tick {k}");
            assert!(out.tau[i].abs() <= gains().torque_limit_nm[i], "tick {k}");
        }
        for j in 0..4 {
            let h = DT / 4.0;
            x = common::rk4(
                &plant,
                &x,
                &out.tau,
                &zero,
                (k as f64) * DT + j as f64 * h,
                h,
            );
        }
        let off = x.q - start.q;
        for i in 0..2 {
            peak[i] = peak[i].max(off[i].abs());
        }
    }
    let hold = *stop.hold_position().expect("engaged");
    (x, hold, peak)
}

#[test]
fn brings_a_moving_arm_to_rest_at_the_hold_position() {
    let start = JointState {
        q: Vector::<2>::new(0.3, 0.2),
        qd: Vector::<2>::new(1.0, -1.5),
    };
    let (end, hold, peak) = settle(TwoLinkArm::PAPER, TwoLinkArm::PAPER, start, 3.0);
    assert_eq!(hold, start.q, "latched at the position it engaged at");
    assert!(end.qd.amax() < 1e-3, "still moving: {:?}", end.qd);
    assert!(
        (end.q - hold).amax() < 1e-3,
        "off the hold by {:?}",
        end.q - hold
    );
    // Damped, not sprung: the arm stops within about v0 / (omega_n e) of where it
    // engaged (~0.06 rad here), then returns.
    assert!(peak.amax() < 0.15, "excursion {peak:?}");
    assert!(peak.amax() > 0.01, "it was moving: {peak:?}");
}

#[test]
fn with_model_error_it_rests_where_stiffness_balances_the_gravity_error() {
    let plant = TwoLinkArm {
        m1_kg: 11.0,
        m2_kg: 5.5,
        ..TwoLinkArm::PAPER
    };
    let start = JointState {
        q: Vector::<2>::new(-0.4, 0.9),
        qd: Vector::<2>::new(-0.8, 1.0),
    };
    let (end, hold, _) = settle(TwoLinkArm::PAPER, plant, start, 4.0);
    assert!(end.qd.amax() < 1e-3, "still moving: {:?}", end.qd);
    // At rest: G_o(q) + Kp (q_hold - q) = G(q).
    let residual = TwoLinkArm::PAPER.gravity(&end.q)
        + (hold - end.q).component_mul(&gains().kp_nm_per_rad)
        - plant.gravity(&end.q);
    assert!(residual.amax() < 0.05, "not at equilibrium: {residual:?}");
    assert!(
        (end.q - hold).amax() > 1e-3,
        "the model error shows as an offset"
    );
}

#[test]
fn the_torque_limit_holds_at_high_speed() {
    let mut stop = SafeStop::new(TwoLinkArm::PAPER, gains()).expect("valid gains");
    let fast = JointState {
        q: Vector::<2>::new(0.0, 0.0),
        qd: Vector::<2>::new(-100.0, 100.0),
    };
    let out = stop.step(&fast);
    assert!(out.limited);
    assert_eq!(out.tau, Vector::<2>::new(250.0, -60.0));
}

#[test]
fn a_non_finite_state_gives_the_gravity_hold_of_the_last_valid_position() {
    let mut stop = SafeStop::new(TwoLinkArm::PAPER, gains()).expect("valid gains");
    let bad = JointState {
        q: Vector::<2>::new(f64::NAN, 0.0),
        qd: Vector::<2>::zeros(),
    };
    // Nothing latched yet: zero torque, degraded.
    let out = stop.step(&bad);
    assert!(out.degraded);
    assert_eq!(out.tau, Vector::<2>::zeros());
    assert!(!stop.engage(&bad.q), "a NaN position is not latched");
    let good = JointState::at_rest(Vector::<2>::new(0.5, -0.5));
    stop.step(&good);
    let out = stop.step(&bad);
    assert!(out.degraded);
    assert_eq!(out.tau, TwoLinkArm::PAPER.gravity(&good.q));
}

#[test]
fn gains_are_range_checked() {
    let mut g = gains();
    g.kd_nm_s_per_rad[1] = 0.0;
    let e = SafeStop::new(TwoLinkArm::PAPER, g).unwrap_err();
    assert_eq!((e.parameter, e.joint), ("kd_nm_s_per_rad", Some(1)));
    let mut g = gains();
    g.torque_limit_nm[0] = f64::INFINITY;
    assert!(SafeStop::new(TwoLinkArm::PAPER, g).is_err());
}

fn wild() -> impl Strategy<Value = f64> {
    wild_f64(10.0, 3, &[f64::NAN, f64::INFINITY, -1e300])
}

proptest! {
    #[test]
    fn the_torque_is_always_finite_and_limited(
        q0 in [wild(), wild()], states in prop::collection::vec([wild(), wild(), wild(), wild()], 1..10),
    ) {
        let mut stop = SafeStop::new(TwoLinkArm::PAPER, gains()).expect("valid gains");
        stop.engage(&Vector::<2>::from(q0));
        for [a, b, c, d] in states {
            let out = stop.step(&JointState { q: Vector::<2>::new(a, b), qd: Vector::<2>::new(c, d) });
            for i in 0..2 {
                prop_assert!(out.tau[i].is_finite());
                prop_assert!(out.tau[i].abs() <= gains().torque_limit_nm[i]);
            }
        }
    }
}
