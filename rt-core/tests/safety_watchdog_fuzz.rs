//! The watchdogs under arbitrary input (any times, including `i64` extremes and time going
//! backwards; any values, including NaN, infinities and huge numbers): they never panic,
//! their outputs are always finite, and the master watchdog only moves along the edges of
//! its documented state machine, at most once per tick.

mod common;

use common::wild::wild_f64;
use proptest::prelude::*;
use rt_core::safety::{
    MasterMode, MasterWatchdog, MasterWatchdogConfig, PlantCommand, PlantWatchdog,
    PlantWatchdogConfig,
};
use rt_core::{JointState, MasterSample, Stamped, Vector};

fn wild() -> impl Strategy<Value = f64> {
    wild_f64(5.0, 4, &[f64::NAN, f64::INFINITY, 1e300])
}

fn time() -> impl Strategy<Value = i64> {
    prop_oneof![
        6 => 0i64..5_000_000_000,
        1 => any::<i64>(),
        1 => Just(i64::MIN),
        1 => Just(i64::MAX),
    ]
}

fn sample() -> impl Strategy<Value = MasterSample<2>> {
    [wild(), wild(), wild(), wild(), wild(), wild()].prop_map(|v| MasterSample {
        q: Vector::<2>::new(v[0], v[1]),
        qd: Vector::<2>::new(v[2], v[3]),
        qdd: Vector::<2>::new(v[4], v[5]),
    })
}

fn finite(m: &MasterSample<2>) -> bool {
    m.q.iter()
        .chain(m.qd.iter())
        .chain(m.qdd.iter())
        .all(|x| x.is_finite())
}

fn allowed(from: MasterMode, to: MasterMode) -> bool {
    use MasterMode::*;
    matches!(
        (from, to),
        (Live, Holding)
            | (Holding, SafeStop)
            | (Holding, Resuming)
            | (SafeStop, Resuming)
            | (Resuming, Holding)
            | (Resuming, Live)
    )
}

proptest! {
    #[test]
    fn master_watchdog_never_panics_and_stays_finite(
        ticks in prop::collection::vec((time(), time(), time(), time(), sample(), any::<bool>()), 1..60),
    ) {
        let initial = MasterSample::at_rest(Vector::<2>::new(0.1, -0.2));
        let mut dog = MasterWatchdog::new(MasterWatchdogConfig::DEFAULT, 0, initial).expect("valid");
        for (now, delay, newest, stamp, value, follow) in ticks {
            if follow {
                dog.follow_arm(now, &JointState { q: value.q, qd: value.qd });
            }
            let before = dog.mode();
            let out = dog.update(now, delay, newest, &Stamped { t_ns: stamp, value });
            prop_assert!(finite(&out.reference), "{:?}", out.reference);
            match out.transition {
                Some(t) => {
                    prop_assert!(allowed(t.from, t.to), "{:?} -> {:?}", t.from, t.to);
                    prop_assert_eq!((t.from, t.to, t.t_ns), (before, out.mode, now));
                }
                None => prop_assert_eq!(out.mode, before),
            }
        }
    }

    #[test]
    fn plant_watchdog_never_panics_and_stays_finite(
        ticks in prop::collection::vec((time(), prop::option::of((time(), [wild(), wild(), wild(), wild()]))), 1..60),
        n in 1u32..5,
    ) {
        let mut dog = PlantWatchdog::<2>::new(PlantWatchdogConfig { max_missed_periods: n, period_ns: 1_000_000 })
            .expect("valid");
        for (now, fresh) in ticks {
            let fresh = fresh.map(|(t_ns, v)| Stamped {
                t_ns,
                value: JointState { q: Vector::<2>::new(v[0], v[1]), qd: Vector::<2>::new(v[2], v[3]) },
            });
            let out = dog.update(now, fresh.as_ref());
            if let PlantCommand::Control(x) = out.command {
                prop_assert!(x.q.iter().chain(x.qd.iter()).all(|v| v.is_finite()), "{x:?}");
                prop_assert!(out.missed_periods < n);
            }
        }
    }
}
