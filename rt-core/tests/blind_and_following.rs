//! The blind-tick predictor and the following-error monitor on their own.

mod common;

use rt_core::predictor::BlindPredictor;
use rt_core::safety::{FollowingErrorConfig, FollowingErrorMonitor};
use rt_core::{Dynamics, JointState, Stamped, TwoLinkArm, Vector};

const P: i64 = 1_000_000;

fn monitor(window: f64, time_ns: i64) -> FollowingErrorMonitor<2> {
    FollowingErrorMonitor::new(FollowingErrorConfig {
        window_rad: Vector::repeat(window),
        time_ns,
    })
    .expect("valid")
}

#[test]
fn an_excursion_shorter_than_the_time_out_does_not_trip_and_the_maximum_is_kept() {
    let mut fe = monitor(0.02, 5 * P);
    for k in 0..5 {
        assert!(fe.update(k * P, &Vector::<2>::new(0.0, 0.03)).is_none());
    }
    // Back inside on tick 5: the excursion (ticks 0-4, 4 ms) ends untripped.
    assert!(fe.update(5 * P, &Vector::<2>::new(0.0, 0.01)).is_none());
    for k in 6..11 {
        assert!(fe.update(k * P, &Vector::<2>::new(0.0, -0.025)).is_none());
    }
    // 5 ms after tick 6, still beyond: it trips, on joint 2, since tick 6.
    let trip = fe
        .update(11 * P, &Vector::<2>::new(0.0, -0.025))
        .expect("trips");
    assert_eq!((trip.joint, trip.since_ns, trip.t_ns), (1, 6 * P, 11 * P));
    assert_eq!(fe.max_abs_rad()[1], 0.03);
    assert_eq!(fe.max_at_ns()[1], 0);
    // Latched, reported once.
    assert!(fe.update(12 * P, &Vector::<2>::new(0.0, -0.5)).is_none());
    assert_eq!(fe.trip(), Some(trip));
}

#[test]
fn ticks_it_is_not_given_neither_start_nor_end_an_excursion() {
    // The pipeline calls it only on measured ticks: a blind stretch between two measured
    // ticks beyond the window is part of the excursion.
    let mut fe = monitor(0.02, 50 * P);
    assert!(fe.update(0, &Vector::<2>::new(0.05, 0.0)).is_none());
    let trip = fe
        .update(50 * P, &Vector::<2>::new(0.05, 0.0))
        .expect("trips");
    assert_eq!((trip.joint, trip.since_ns), (0, 0));
}

#[test]
fn the_joint_furthest_beyond_its_window_is_named_and_nan_is_beyond_any() {
    let mut fe = FollowingErrorMonitor::new(FollowingErrorConfig {
        window_rad: Vector::<2>::new(0.1, 0.01),
        time_ns: 0,
    })
    .expect("valid");
    // 0.15 / 0.1 = 1.5 against 0.02 / 0.01 = 2: joint 2.
    assert_eq!(
        fe.update(0, &Vector::<2>::new(0.15, 0.02)).map(|t| t.joint),
        Some(1)
    );
    let mut fe = monitor(0.02, 0);
    assert_eq!(
        fe.update(0, &Vector::<2>::new(0.03, f64::NAN))
            .map(|t| t.joint),
        Some(1)
    );
}

#[test]
fn a_bad_window_or_time_out_is_refused_by_name() {
    for (w, t, name) in [
        (0.0, 0, "following_error_rad"),
        (f64::NAN, 0, "following_error_rad"),
        (-1.0, 0, "following_error_rad"),
        (0.02, -1, "following_error_ns"),
    ] {
        let e = FollowingErrorMonitor::<2>::new(FollowingErrorConfig {
            window_rad: Vector::repeat(w),
            time_ns: t,
        })
        .expect_err("refused");
        assert_eq!(e.parameter, name);
    }
    assert!(FollowingErrorMonitor::<2>::new(FollowingErrorConfig::off()).is_ok());
}

/// The classical RK4 of `q'' = M^-1 (f - C q' - G)` over `n` sub-steps of `h / n`.
fn reference(arm: &TwoLinkArm, s: JointState<2>, f: &Vector<2>, h: f64, n: usize) -> JointState<2> {
    let a = |q: &Vector<2>, v: &Vector<2>| arm.acceleration(q, v, f).expect("SPD");
    let (mut q, mut v) = (s.q, s.qd);
    let dt = h / n as f64;
    for _ in 0..n {
        let a1 = a(&q, &v);
        let (q2, v2) = (q + v * (dt / 2.0), v + a1 * (dt / 2.0));
        let a2 = a(&q2, &v2);
        let (q3, v3) = (q + v2 * (dt / 2.0), v + a2 * (dt / 2.0));
        let a3 = a(&q3, &v3);
        let (q4, v4) = (q + v3 * dt, v + a3 * dt);
        let a4 = a(&q4, &v4);
        q += (v + v2 * 2.0 + v3 * 2.0 + v4) * (dt / 6.0);
        v += (a1 + a2 * 2.0 + a3 * 2.0 + a4) * (dt / 6.0);
    }
    JointState { q, qd: v }
}

#[test]
fn a_prediction_over_100_periods_follows_the_model_to_rk4_accuracy() {
    // A falling arm (half its gravity compensation) with a constant disturbance estimate:
    // the prediction, one RK4 step per 1 ms tick, against 100 sub-steps per tick. RK4's
    // global error is O(h^4): with |q''| ~ 10 rad/s^2 and h = 1 ms it is far below 1e-9.
    let arm = TwoLinkArm::PAPER;
    let s0 = JointState {
        q: Vector::<2>::new(0.3, -0.6),
        qd: Vector::<2>::new(0.2, -0.1),
    };
    let tau = arm.gravity(&s0.q) * 0.5;
    let d_hat = Vector::<2>::new(1.0, -0.5);
    let mut p = BlindPredictor::<2>::new();
    assert!(p.predict(&arm, P, &tau, &d_hat).is_none(), "no anchor yet");
    p.observe(Stamped { t_ns: 0, value: s0 });
    assert!(
        p.predict(&arm, 0, &tau, &d_hat).is_none(),
        "not after the anchor"
    );
    let mut want = s0;
    let mut got = s0;
    for k in 1..=100 {
        got = p.predict(&arm, k * P, &tau, &d_hat).expect("predicts");
        want = reference(&arm, want, &(tau + d_hat), 1e-3, 100);
    }
    assert!(
        (got.q - want.q).norm() < 1e-9,
        "{:?} vs {:?}",
        got.q,
        want.q
    );
    assert!((got.qd - want.qd).norm() < 1e-8);
    // It fell: the prediction is not the held state.
    assert!((got.q - s0.q).norm() > 1e-2);
    // After skipped cycles: one step over the interval, still close (5 ms, O(h^5) local).
    let mut q = BlindPredictor::<2>::new();
    q.observe(Stamped { t_ns: 0, value: s0 });
    let jump = q.predict(&arm, 5 * P, &tau, &d_hat).expect("predicts");
    let fine = reference(&arm, s0, &(tau + d_hat), 5e-3, 500);
    assert!((jump.q - fine.q).norm() < 1e-8);
}

#[test]
fn the_pipeline_measures_the_following_error_on_states_of_the_tick_only() {
    use rt_core::MasterSample;
    use rt_core::pipeline::{PipelineConfig, SlaveMode, SlavePipeline, TrackingController};
    use rt_core::safety::StopCause;
    // The master moves at 1 rad/s; the arm is where the master was. A state of the tick
    // has error 0; a 50 ms old state, as a plant catching up sends, compared with the
    // reference of now reads 0.05 rad, beyond the 0.01 rad window for 20 ms: not a trip
    // (the gate on the state's age; without it this trips at tick 155).
    let mut config = PipelineConfig::new(P, 0, MasterSample::at_rest(Vector::zeros()));
    config.max_missed_state_periods = 1000;
    config.following_error = FollowingErrorConfig {
        window_rad: Vector::repeat(0.01),
        time_ns: 5 * P,
    };
    let mut pipe = SlavePipeline::<_, _, 2, 256>::new(
        config,
        TrackingController::SmcDob(common::exp3_smc_dob()),
        TwoLinkArm::PAPER,
    )
    .expect("valid");
    let master = |k: i64| {
        let t = (k * P) as f64 * 1e-9;
        MasterSample {
            q: Vector::repeat(t),
            qd: Vector::repeat(1.0),
            qdd: Vector::zeros(),
        }
    };
    let arm = |k: i64| JointState {
        q: master(k).q,
        qd: master(k).qd,
    };
    for k in 0..200_i64 {
        let t = k * P;
        let _ = pipe.offer_master(t, &common::master_arrival(k as u64, t, master(k)));
        // Ticks 100-149: no state (the plant stalled); 150-169: it catches up, each state
        // newer than the last but 50 ticks old; from 170: states of the tick again.
        let s = match k {
            100..150 => None,
            150..170 => Some(k - 50),
            _ => Some(k),
        };
        if let Some(s) = s {
            let mut a = common::state_arrival(s as u64, s * P, arm(s));
            a.t_send_ns = t;
            let _ = pipe.offer_state(t, &a);
        }
        let out = pipe.step(t);
        assert_ne!(
            out.mode,
            SlaveMode::SafeStop(StopCause::FollowingError),
            "tick {k}"
        );
    }
    assert!(pipe.following_error_stop().is_none());
    assert!(
        pipe.following_error()
            .max_abs_rad()
            .iter()
            .all(|e| *e < 0.01)
    );
}
