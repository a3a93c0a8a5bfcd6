//! The plant-state watchdog: commanding stops at the N-th period without a fresh state,
//! is reported once, stays stopped, and the extrapolation in between is bounded.

use rt_core::safety::{PlantCommand, PlantTransition, PlantWatchdog, PlantWatchdogConfig};
use rt_core::{JointState, Stamped, Vector};

const P: i64 = 250_000; // 4 kHz

fn state(t_ns: i64, q: f64, qd: f64) -> Stamped<JointState<1>> {
    Stamped {
        t_ns,
        value: JointState {
            q: Vector::<1>::new(q),
            qd: Vector::<1>::new(qd),
        },
    }
}

fn dog(n: u32) -> PlantWatchdog<1> {
    PlantWatchdog::new(PlantWatchdogConfig {
        max_missed_periods: n,
        period_ns: P,
    })
    .expect("valid config")
}

#[test]
fn stops_at_the_nth_missed_period_and_reports_it_once() {
    let mut d = dog(4);
    assert_eq!(d.update(0, None).command, PlantCommand::Wait);
    let first = d.update(P, Some(&state(P, 0.0, 2.0)));
    assert_eq!(first.transition, Some(PlantTransition::Started { t_ns: P }));
    let mut stopped_at = None;
    let mut reports = 0;
    for k in 2..20 {
        let o = d.update(k * P, None);
        if let Some(PlantTransition::Lost {
            t_ns,
            missed_periods,
            last_stamp_ns,
        }) = o.transition
        {
            reports += 1;
            assert_eq!((missed_periods, last_stamp_ns), (4, P));
            stopped_at.get_or_insert(t_ns / P);
        }
        match o.command {
            PlantCommand::Control(x) => {
                assert!(k < 5, "still commanding at tick {k}");
                // Constant-velocity extrapolation by the state's age.
                let age_s = ((k - 1) * P) as f64 * 1e-9;
                assert!((x.q[0] - 2.0 * age_s).abs() < 1e-12);
                assert_eq!(x.qd[0], 2.0);
            }
            PlantCommand::Stop => assert!(k >= 5, "stopped early at tick {k}"),
            PlantCommand::Wait => panic!("waiting after the first state, tick {k}"),
        }
    }
    assert_eq!(stopped_at, Some(5));
    assert_eq!(reports, 1);
    assert!(d.is_lost());
}

#[test]
fn the_loss_is_latched_until_rearmed() {
    let mut d = dog(2);
    d.update(0, Some(&state(0, 0.0, 0.0)));
    d.update(P, None);
    assert_eq!(d.update(2 * P, None).command, PlantCommand::Stop);
    // The plant comes back: still stopped (the controller's state is stale).
    let o = d.update(3 * P, Some(&state(3 * P, 0.1, 0.0)));
    assert_eq!((o.command, o.transition), (PlantCommand::Stop, None));
    d.rearm();
    assert_eq!(d.update(4 * P, None).command, PlantCommand::Wait);
    assert!(matches!(
        d.update(5 * P, Some(&state(5 * P, 0.2, 0.0))).command,
        PlantCommand::Control(_)
    ));
}

#[test]
fn a_repeated_or_older_state_counts_as_missing() {
    let mut d = dog(3);
    let s = state(10 * P, 0.0, 0.0);
    d.update(10 * P, Some(&s));
    assert_eq!(d.update(11 * P, Some(&s)).missed_periods, 1);
    assert_eq!(
        d.update(12 * P, Some(&state(9 * P, 0.0, 0.0)))
            .missed_periods,
        2
    );
    assert_eq!(d.update(13 * P, Some(&s)).command, PlantCommand::Stop);
}

#[test]
fn the_extrapolation_age_is_capped() {
    // A state stamped far in the past (the stream stalled before the first period counted):
    // the extrapolation never reaches beyond max_missed_periods * period.
    let mut d = dog(3);
    d.update(0, Some(&state(0, 0.0, 1.0)));
    let PlantCommand::Control(x) = d.update(1_000_000_000, None).command else {
        panic!("one missed period still commands");
    };
    assert!((x.q[0] - 3.0 * P as f64 * 1e-9).abs() < 1e-12, "{}", x.q[0]);
}

#[test]
fn config_is_range_checked() {
    let e = PlantWatchdog::<1>::new(PlantWatchdogConfig {
        max_missed_periods: 0,
        period_ns: P,
    })
    .unwrap_err();
    assert_eq!(e.parameter, "max_missed_periods");
    let e = PlantWatchdog::<1>::new(PlantWatchdogConfig {
        max_missed_periods: 1,
        period_ns: 0,
    })
    .unwrap_err();
    assert_eq!(e.parameter, "period_ns");
}
