//! The safety layer's per-tick paths allocate nothing: 100k ticks through every mode of
//! the master and plant watchdogs, the three validators (good and bad samples), the safe
//! stop, the torque gate and the event log, counted by a global allocator.
//!
//! The counter is per thread, so allocations by the test harness's other threads cannot
//! mask or fake a result.

mod common;

use std::hint::black_box;

use alloc_probe::allocations_on_this_thread;
use common::sine_master;

use rt_core::safety::{
    EventLog, MasterGuard, MasterMode, MasterWatchdog, MasterWatchdogConfig, PlantCommand,
    PlantWatchdog, PlantWatchdogConfig, SafeStop, SafeStopGains, SafetyEvent, SampleLimits,
    SlaveStateGuard, StopCause, TorqueCommandGuard, TorqueSanitizer,
};
use rt_core::{DelayLine, Dynamics, JointState, MasterSample, Stamped, TwoLinkArm, Vector};

#[global_allocator]
static ALLOC: alloc_probe::CountingAllocator = alloc_probe::CountingAllocator::new();

const PERIOD_NS: i64 = 1_000_000;
const DELAY_NS: i64 = 100_000_000;
const TICKS: i64 = 100_000;

#[test]
fn the_safety_paths_allocate_nothing() {
    // Everything is built before counting starts (startup may allocate; ticks may not).
    let limits = SampleLimits::<2>::symmetric(3.0, 5.0, 100.0, 300.0, 50.0);
    let mut master_guard = MasterGuard::new(limits, 1_000).expect("valid limits");
    let mut slave_guard = SlaveStateGuard::new(limits, 1_000).expect("valid limits");
    let mut torque_guard = TorqueCommandGuard::new(limits, 1_000).expect("valid limits");
    let mut gate = TorqueSanitizer::new(limits.tau_max_nm).expect("finite limits");
    let start = Stamped {
        t_ns: 0,
        value: sine_master(0.0),
    };
    let mut line =
        DelayLine::<Stamped<MasterSample<2>>, 128>::new(start, DELAY_NS, PERIOD_NS).expect("sized");
    let mut master_dog =
        MasterWatchdog::new(MasterWatchdogConfig::DEFAULT, 0, sine_master(0.0)).expect("valid");
    let mut plant_dog = PlantWatchdog::<2>::new(PlantWatchdogConfig {
        max_missed_periods: 5,
        period_ns: PERIOD_NS,
    })
    .expect("valid");
    let gains = SafeStopGains {
        kp_nm_per_rad: Vector::<2>::new(400.0, 100.0),
        kd_nm_s_per_rad: Vector::<2>::new(150.0, 20.0),
        torque_limit_nm: Vector::<2>::new(250.0, 60.0),
    };
    let mut stop = SafeStop::new(TwoLinkArm::PAPER, gains).expect("valid gains");
    let mut log = EventLog::<64>::new();
    let mut seen = [false; 4];
    let mut plant_stops = 0u64;

    let before = allocations_on_this_thread();
    for k in 0..TICKS {
        let now = k * PERIOD_NS;
        let t = now as f64 * 1e-9;
        // The master stalls 800 ms of every 4 s (hold, then safe stop), and sends a NaN
        // sample every 97 ticks.
        let stalled = (3000..3800).contains(&(k % 4000));
        if !stalled {
            let mut m = sine_master(t);
            if k % 97 == 0 {
                m.q[1] = f64::NAN;
            }
            if master_guard.check(k as u64, now, now, &m).is_ok() {
                let _ = line.push(
                    now,
                    Stamped {
                        t_ns: now,
                        value: m,
                    },
                );
            }
        }
        let delayed = line.sample_at(now - DELAY_NS);
        let newest = line.newest().map_or(0, |s| s.t_ns);
        let out = master_dog.update(now, DELAY_NS, newest, &delayed);
        seen[out.mode as usize] = true;
        if let Some(tr) = out.transition {
            log.push(SafetyEvent::Master(tr));
        }
        // The plant drops out for 10 ticks once, late in the run (then is rearmed).
        let state = JointState {
            q: out.reference.q,
            qd: out.reference.qd,
        };
        let plant_ok = !(90_000..90_010).contains(&k);
        let fresh = plant_ok && slave_guard.check(k as u64, now, now, &state, 1.0).is_ok();
        let stamped = Stamped {
            t_ns: now,
            value: state,
        };
        let p = plant_dog.update(now, fresh.then_some(&stamped));
        if let Some(tr) = p.transition {
            log.push(SafetyEvent::PlantState(tr));
        }
        let tau = match (p.command, out.mode) {
            (PlantCommand::Stop | PlantCommand::Wait, _) => {
                plant_stops += 1;
                if plant_ok {
                    plant_dog.rearm();
                }
                Vector::<2>::zeros()
            }
            (PlantCommand::Control(x), MasterMode::SafeStop) => {
                if !stop.is_engaged() {
                    log.push(SafetyEvent::SafeStopEngaged {
                        t_ns: now,
                        cause: StopCause::MasterLost,
                    });
                }
                stop.step(&x).tau
            }
            (PlantCommand::Control(x), _) => {
                stop.release();
                let mut tau = TwoLinkArm::PAPER.gravity(&x.q);
                if k % 101 == 0 {
                    tau[0] = f64::NAN;
                }
                tau
            }
        };
        let safe = TwoLinkArm::PAPER.gravity(&state.q);
        let published = gate.apply(&tau, &safe);
        let _ = torque_guard.check(k as u64, now, now, &published);
        black_box(published);
        while log.len() > 32 {
            black_box(log.pop());
        }
    }
    let after = allocations_on_this_thread();

    assert_eq!(after - before, 0, "allocations on the safety paths");
    assert_eq!(seen, [true; 4], "every master mode was exercised");
    assert!(plant_stops > 0 && gate.replaced() > 0);
    assert!(master_guard.counters().total() > 0);
    // The counter is live: a real allocation is seen.
    black_box(Vec::<u8>::with_capacity(8));
    assert!(allocations_on_this_thread() > after);
}
