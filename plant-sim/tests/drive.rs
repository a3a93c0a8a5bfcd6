//! The drive (`plant_sim::drive`): each tick applies the command due at it (the newest
//! stamped no later than the tick), also on the ticks a stalled plant catches up on; a
//! stale command is held, then damped, then the brake engages on the tick it is
//! `brake_after_periods` old; a brake request acts from its own tick.

use plant_sim::brake::{BrakeCause, BrakeConfig, BrakeEvent};
use plant_sim::drive::{CommandHistory, Drive, DriveCommand, StaleDamping};
use rt_core::Vector;

const B: Vector<2> = Vector::<2>::new(50.0, 10.0);
const BRAKE_AFTER: u32 = 20;
const DAMP_AFTER: u32 = 4;

fn drive() -> Drive<2, 64> {
    Drive::new(
        BrakeConfig::viscous(BRAKE_AFTER, B),
        StaleDamping::new(DAMP_AFTER, B).expect("valid"),
    )
    .expect("valid")
}

/// Command `seq`, answering state `answers`, with `tau = (seq, -seq)`.
fn cmd(seq: u64, answers: u64) -> DriveCommand<2> {
    DriveCommand {
        seq,
        answers_seq: answers,
        tau: Vector::<2>::new(seq as f64, -(seq as f64)),
        brake_request: false,
    }
}

#[test]
fn a_plant_catching_up_applies_to_each_tick_the_command_due_at_it() {
    let mut d = drive();
    let qd = Vector::<2>::new(0.3, -0.2);
    for s in 0..10 {
        d.receive(cmd(s, s));
        assert_eq!(d.tick(s, &qd).applied, Some(cmd(s, s)));
    }
    // The plant stalls after tick 9: the controller goes on computing commands for ticks
    // 10..=49 from its extrapolation of state 9; the plant finds them all at once.
    for seq in 10..50 {
        d.receive(cmd(seq, 9));
    }
    for s in 10..50 {
        let t = d.tick(s, &qd);
        assert_eq!(t.applied.map(|c| c.seq), Some(s), "tick {s}");
        assert_eq!(t.age_periods, 0);
        assert_eq!(t.tau, Vector::<2>::new(s as f64, -(s as f64)), "not damped");
        assert!(
            !t.damped && !t.braked && t.event.is_none(),
            "tick {s}: {t:?}"
        );
    }
    assert_eq!(d.history().pending(), 0);
}

#[test]
fn a_silent_controller_is_held_then_damped_then_braked_on_its_tick() {
    let mut d = drive();
    let qd = Vector::<2>::new(0.3, -0.2);
    let last = 5;
    for s in 0..=last {
        d.receive(cmd(s, s));
        d.tick(s, &qd);
    }
    for s in last + 1..last + 40 {
        let t = d.tick(s, &qd);
        let age = s - last;
        assert_eq!(t.age_periods, age);
        if age < u64::from(DAMP_AFTER) {
            // The last command alone.
            assert_eq!(t.tau, cmd(last, last).tau, "tick {s}");
        } else if age < u64::from(BRAKE_AFTER) {
            // The last command with -B_d q'.
            assert!(t.damped, "tick {s}");
            assert_eq!(t.tau, Vector::<2>::new(5.0 - 50.0 * 0.3, -5.0 + 10.0 * 0.2));
        } else {
            // The brake's -B q', the motor torque off; engaged on the tick the due
            // command is BRAKE_AFTER periods old.
            assert!(t.braked && !t.damped, "tick {s}");
            assert_eq!(t.tau, Vector::<2>::new(-50.0 * 0.3, 10.0 * 0.2));
            let want = (age == u64::from(BRAKE_AFTER)).then_some(BrakeEvent::Engaged {
                tick: last + u64::from(BRAKE_AFTER),
                cause: BrakeCause::StaleCommand {
                    missed_periods: BRAKE_AFTER,
                },
            });
            assert_eq!(t.event, want, "tick {s}");
        }
    }
}

#[test]
fn a_stalled_plant_that_finds_no_fresh_command_brakes_on_the_caught_up_tick() {
    // The controller died at tick 5 and the plant stalled too: on catching up, the
    // watchdog counts each caught-up tick as it would have in real time.
    let mut d = drive();
    let qd = Vector::<2>::zeros();
    for s in 0..=5 {
        d.receive(cmd(s, s));
        d.tick(s, &qd);
    }
    let events: Vec<_> = (6..40).filter_map(|s| d.tick(s, &qd).event).collect();
    assert_eq!(
        events,
        vec![BrakeEvent::Engaged {
            tick: 25,
            cause: BrakeCause::StaleCommand { missed_periods: 20 }
        }]
    );
}

#[test]
fn a_brake_request_found_on_catching_up_acts_from_its_own_tick() {
    let mut d = drive();
    let qd = Vector::<2>::zeros();
    d.receive(cmd(0, 0));
    d.tick(0, &qd);
    for seq in 1..10 {
        d.receive(cmd(seq, 0));
    }
    d.receive(DriveCommand {
        brake_request: true,
        tau: Vector::zeros(),
        ..cmd(10, 0)
    });
    for s in 1..10 {
        assert!(!d.tick(s, &qd).braked, "tick {s} is before the request");
    }
    let t = d.tick(10, &qd);
    assert!(t.braked);
    assert_eq!(
        t.event,
        Some(BrakeEvent::Engaged {
            tick: 10,
            cause: BrakeCause::Requested
        })
    );
}

#[test]
fn a_late_command_is_applied_from_the_first_tick_it_is_there_with_its_age() {
    let mut d = drive();
    let qd = Vector::<2>::zeros();
    d.receive(cmd(0, 0));
    assert_eq!(d.tick(0, &qd).age_periods, 0);
    // The command of tick 1 comes after tick 1 was integrated: tick 1 holds command 0.
    assert_eq!(d.tick(1, &qd).applied, Some(cmd(0, 0)));
    d.receive(cmd(1, 1));
    let t = d.tick(2, &qd);
    assert_eq!((t.applied, t.age_periods), (Some(cmd(1, 1)), 1));
    // A command for a later tick is not applied before it.
    d.receive(cmd(5, 2));
    assert_eq!(d.tick(3, &qd).applied, Some(cmd(1, 1)));
    assert_eq!(d.tick(5, &qd).applied, Some(cmd(5, 2)));
}

#[test]
fn a_full_history_drops_its_oldest_pending_command() {
    let mut h = CommandHistory::<2, 4>::new();
    for seq in 0..5 {
        h.push(cmd(seq, 0));
    }
    assert_eq!((h.pending(), h.dropped()), (4, 1));
    // Tick 0's command was dropped: nothing is due at tick 0 yet.
    assert_eq!(h.at(0).0, None);
    assert_eq!(h.at(1).0, Some(cmd(1, 0)));
}
