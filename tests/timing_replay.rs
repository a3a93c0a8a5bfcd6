//! The timing replay (`teleop sim --timing-of`) against the simulator: under the timing
//! of a perfect run (every cycle on its tick, every torque on time) it computes exactly
//! what `teleop sim` computes, for every built-in scenario it can replay; a perturbation
//! changes the record from the tick it acts on, and not before. With the end-to-end
//! tests (a real run's record is bit-identical to its replay), this is the chain that
//! makes a run agree with `teleop sim` without a tolerance.

use teleop::scenario::{self, ArmDynamics, Overrides, Scenario};
use teleop::sim::{self, ContactKind, MasterMode, WorldChoice};
use teleop::timing_replay::{Cycle, Schedule, first_divergence};

fn perfect(ticks: u64) -> Schedule {
    Schedule {
        cycles: (0..ticks)
            .map(|k| Cycle::Ran { state_seq: Some(k) })
            .collect(),
        tau_seq: (0..ticks).map(Some).collect(),
        master_sent: vec![true; ticks as usize],
        late_torques: 0,
        escalation_tick: None,
    }
}

fn load(name: &str, duration_s: f64) -> Scenario {
    let o = Overrides {
        duration_s: Some(duration_s),
        ..Overrides::simulated()
    };
    scenario::load(name, &o).expect("built-in")
}

/// Whether `sc` was replayed (not with faults), after checking that its perfect-timing
/// replay is `teleop sim`'s run bit for bit.
fn replays_like_sim<const N: usize, D: ArmDynamics<N>>(sc: &Scenario<N, D>) -> bool {
    if sc.faults.is_some() {
        // The processes inject faults on their own streams; not replayed.
        return false;
    }
    let name = &sc.name;
    let plain = sim::run(sc, None).expect("sim runs");
    let replay = sim::run_with_schedule(sc, WorldChoice::default(), &perfect(sc.run.ticks), None)
        .expect("replays");
    assert_eq!(
        first_divergence(&plain.record, &replay.record),
        None,
        "{name}: the perfect-timing replay differs from teleop sim"
    );
    assert_eq!(plain.record.len() as u64, sc.run.ticks, "{name}");
    true
}

#[test]
fn a_perfect_timing_replays_every_builtin_scenario_bit_for_bit() {
    let mut replayed = 0;
    let o = Overrides {
        duration_s: Some(3.0),
        ..Overrides::simulated()
    };
    for name in scenario::builtin_names() {
        let any = scenario::load_any(name, &o).expect("built-in");
        if teleop::with_scenario!(&any, sc => replays_like_sim(sc)) {
            replayed += 1;
        }
    }
    assert!(replayed >= 3, "only {replayed} scenarios replayed");
}

#[test]
fn a_late_torque_changes_the_record_from_its_tick_on_and_not_before() {
    let sc = load(sim::DEFAULT_SCENARIO, 2.0);
    let plain = sim::run(&sc, None).expect("sim runs");
    let mut late = perfect(sc.run.ticks);
    // The plant held tick 1499's command over tick 1500.
    late.tau_seq[1500] = Some(1499);
    let replay = sim::run_with_schedule(&sc, WorldChoice::default(), &late, None).expect("replays");
    let d = first_divergence(&plain.record, &replay.record).expect("diverges");
    assert_eq!((d.tick, d.signal.as_str()), (1500, "tau_1"), "{d:?}");
}

#[test]
fn a_stale_command_is_held_then_damped_as_the_plant_does() {
    let sc = load(sim::DEFAULT_SCENARIO, 2.0);
    let after = u64::from(sc.safety.drive_damping_after_periods);
    let b = sc.safety.drive_damping_nm_s_per_rad;
    // The controller's cycles 1501..1530 ran late, after the plant had integrated
    // their ticks: the plant held tick 1500's command over 30 more ticks.
    let mut stale = perfect(sc.run.ticks);
    for k in 1501..1531 {
        stale.tau_seq[k] = Some(1500);
    }
    let replay =
        sim::run_with_schedule(&sc, WorldChoice::default(), &stale, None).expect("replays");
    let r = &replay.record;
    for k in 1500..1531_usize {
        let age = k as u64 - 1500;
        for j in 0..2 {
            let held = r.tau_nm[j][1500];
            if age < after {
                assert_eq!(
                    r.tau_nm[j][k].to_bits(),
                    held.to_bits(),
                    "tick {k} joint {j}"
                );
            } else {
                // tau = held - B_d q': the joint speed it implies is the arm's, which
                // tracks the default trajectory (at most 0.5 rad/s) and cannot have
                // left it by much in 30 ms of a held torque.
                let qd = (held - r.tau_nm[j][k]) / b[j];
                assert!(
                    qd.is_finite() && qd != 0.0,
                    "tick {k} joint {j}: not damped"
                );
                assert!(qd.abs() < 1.0, "tick {k} joint {j}: q' = {qd} rad/s");
            }
        }
    }
}

#[test]
fn an_escalated_run_replays_the_safe_stop_from_the_cycle_after_the_escalation() {
    let sc = load(sim::DEFAULT_SCENARIO, 2.0);
    let plain = sim::run(&sc, None).expect("sim runs");
    let mut escalated = perfect(sc.run.ticks);
    escalated.escalation_tick = Some(1200);
    let replay =
        sim::run_with_schedule(&sc, WorldChoice::default(), &escalated, None).expect("replays");
    let d = first_divergence(&plain.record, &replay.record).expect("diverges");
    // The escalating cycle itself tracked; its successor runs the safe stop (mode 5,
    // `SlaveMode::SafeStop(DeadlineOverruns)`), and so does every cycle after.
    assert_eq!(d.tick, 1201, "{d:?}");
    let modes = &replay.record.mode;
    assert_eq!(modes[1200], 1);
    assert!(
        modes[1201..].iter().all(|m| *m == 5),
        "{:?}",
        &modes[1195..1210]
    );
}

#[test]
fn a_stale_state_and_a_skipped_cycle_change_the_record_where_they_act() {
    let sc = load(sim::DEFAULT_SCENARIO, 2.0);
    let plain = sim::run(&sc, None).expect("sim runs");
    // Cycle 1200 saw only state 1199 (a blind tick, predicted): its torque differs, and the
    // plant applies it over tick 1200.
    let mut stale = perfect(sc.run.ticks);
    stale.cycles[1200] = Cycle::Ran {
        state_seq: Some(1199),
    };
    let replay =
        sim::run_with_schedule(&sc, WorldChoice::default(), &stale, None).expect("replays");
    let d = first_divergence(&plain.record, &replay.record).expect("diverges");
    assert_eq!(d.tick, 1200, "{d:?}");
    // Cycle 1300 skipped: the plant held tick 1299's command, and the row's reference
    // comes from the master's samples, which is the same reference: the first
    // difference is the torque.
    let mut skipped = perfect(sc.run.ticks);
    skipped.cycles[1300] = Cycle::Skipped;
    skipped.tau_seq[1300] = Some(1299);
    let replay =
        sim::run_with_schedule(&sc, WorldChoice::default(), &skipped, None).expect("replays");
    let d = first_divergence(&plain.record, &replay.record).expect("diverges");
    assert_eq!((d.tick, d.signal.as_str()), (1300, "tau_1"), "{d:?}");
}

#[test]
fn a_results_directory_without_the_torque_column_is_refused_by_name() {
    let dir = std::env::temp_dir().join(format!("teleop-replay-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    std::fs::write(
        dir.join("controller.csv"),
        "k,state_seq,q_s_1\n0,0,0\n1,1,0\n",
    )
    .expect("written");
    std::fs::write(dir.join("plant.csv"), "k,q_s_1,on_time\n0,0,1\n1,0,1\n").expect("written");
    std::fs::write(dir.join("master.csv"), "k,q_m_1\n0,0\n1,0\n").expect("written");
    let e = Schedule::load(&dir, 2).expect_err("no tau_seq");
    assert!(e.contains("tau_seq"), "{e}");
    // A run of another length: the tick missing from plant.csv is named.
    std::fs::write(
        dir.join("plant.csv"),
        "k,q_s_1,on_time,tau_seq\n0,0,1,0\n1,0,1,1\n",
    )
    .expect("written");
    let e = Schedule::load(&dir, 3).expect_err("short");
    assert!(e.contains("tick 2"), "{e}");
    let s = Schedule::load(&dir, 2).expect("loads");
    assert_eq!(
        (s.late_torques, s.stale_states(), s.skipped_cycles()),
        (0, 0, 0)
    );
    std::fs::remove_dir_all(&dir).expect("cleaned up");
}

/// The default scenario long enough for the tip to reach the tissue (the trajectory's
/// deepest point is at t = 3 pi / 2 = 4.71 s; the slave follows 0.1 s late).
fn contact_scenario() -> Scenario {
    let o = Overrides {
        duration_s: Some(5.5),
        delay: Some(scenario::DelayOverride::ConstantS(0.1)),
        ..Overrides::simulated()
    };
    scenario::load(sim::DEFAULT_SCENARIO, &o).expect("built-in")
}

#[test]
fn a_perfect_timing_replays_contact_and_the_surgeon_master_bit_for_bit() {
    let sc = contact_scenario();
    for master_mode in [MasterMode::Scripted, MasterMode::Surgeon] {
        for contact in [ContactKind::None, ContactKind::Wall, ContactKind::Needle] {
            let world = WorldChoice {
                master_mode,
                contact,
            };
            let plain = sim::run_in(&sc, world, None, None).expect("sim runs");
            let replay =
                sim::run_with_schedule(&sc, world, &perfect(sc.run.ticks), None).expect("replays");
            assert!(
                plain.failure.is_none() && replay.failure.is_none(),
                "{world:?}"
            );
            assert_eq!(
                first_divergence(&plain.record, &replay.record),
                None,
                "{world:?}: the perfect-timing replay differs from teleop sim"
            );
            assert_eq!(plain.record.len() as u64, sc.run.ticks, "{world:?}");
            // The forces the replay computed are the simulator's, to the bit.
            assert_eq!(plain.record.f_e_n, replay.record.f_e_n, "{world:?}");
            assert_eq!(plain.record.f_meas_n, replay.record.f_meas_n, "{world:?}");
            // Not vacuous: the tip does meet the tissue (1 N is a hundred times the
            // sensor's noise).
            let (peak_e, _) = plain.record.peak_force_n();
            assert_eq!(
                peak_e > 1.0,
                contact != ContactKind::None,
                "{world:?}: peak |F_e| {peak_e}"
            );
        }
    }
}

#[test]
fn a_skipped_master_cycle_in_surgeon_mode_changes_the_record_from_the_delayed_tick_on() {
    let sc = contact_scenario();
    let world = WorldChoice {
        master_mode: MasterMode::Surgeon,
        contact: ContactKind::Wall,
    };
    let plain = sim::run_in(&sc, world, None, None).expect("sim runs");
    // Master cycle 4800 (the tip in the wall) did not run: sample 4800 is not sent, and
    // the arm goes on with the feedback read at 4799 held. The controller reads the
    // master 100 ticks late, so nothing differs before tick 4900, where it would have
    // read sample 4800.
    let mut skipped = perfect(sc.run.ticks);
    skipped.master_sent[4800] = false;
    let replay = sim::run_with_schedule(&sc, world, &skipped, None).expect("replays");
    let d = first_divergence(&plain.record, &replay.record).expect("diverges");
    assert_eq!(d.tick, 4900, "{d:?}");
}
