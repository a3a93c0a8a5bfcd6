//! The brake's per-tick paths (watchdog tick, brake torque, constrained acceleration,
//! lock update) and the drive's (`plant_sim::drive::Drive`: the command history ring,
//! the command due at each tick, the stale-command damping, the brake on each tick, as
//! the plant process steps them) allocate nothing, counted by a per-thread global
//! allocator.

use std::hint::black_box;

use alloc_probe::allocations_on_this_thread;

use plant_sim::brake::{Brake, BrakeConfig, BrakeRelease, CommandArrival};
use plant_sim::drive::{Drive, DriveCommand, StaleDamping};
use rt_core::{Dynamics, TwoLinkArm, Vector};

#[global_allocator]
static ALLOC: alloc_probe::CountingAllocator = alloc_probe::CountingAllocator::new();

#[test]
fn the_brake_paths_allocate_nothing() {
    let arm = TwoLinkArm::PAPER;
    let config = BrakeConfig {
        brake_after_periods: 3,
        damping_nm_s_per_rad: Vector::<2>::new(60.0, 10.0),
        friction_nm: Vector::<2>::new(200.0, 40.0),
        lock_below_radps: 0.01,
        holding_torque_nm: Vector::<2>::new(500.0, f64::INFINITY),
        release: BrakeRelease::OnFreshTorque,
    };
    let mut brake = Brake::new(config).expect("valid config");
    let mut q = Vector::<2>::new(0.3, 0.2);
    let mut qd = Vector::<2>::new(0.5, -0.5);
    let mut engaged_ticks = 0u64;
    let before = allocations_on_this_thread();
    for k in 0..100_000u64 {
        // Commands for 700 ticks, silence for 300, repeatedly.
        let arrival = if k % 1000 < 700 {
            CommandArrival::Torque
        } else {
            CommandArrival::Nothing
        };
        black_box(brake.on_tick(k, arrival));
        let tau = brake.joint_torque(&arm.gravity(&q), &qd);
        let qdd = brake.acceleration(&arm, &q, &qd, &tau).unwrap_or_default();
        q += qd * 1e-3;
        qd += qdd * 1e-3;
        if k % 1000 == 0 {
            qd = Vector::<2>::new(0.5, -0.5);
        }
        black_box(brake.update_locks(&arm, &q, &mut qd, &tau));
        engaged_ticks += u64::from(brake.is_engaged());
    }
    let after = allocations_on_this_thread();
    assert_eq!(after - before, 0, "allocations on the brake paths");
    assert!(engaged_ticks > 0 && engaged_ticks < 100_000);
    black_box(Vec::<u8>::with_capacity(8));
    assert!(allocations_on_this_thread() > after, "the counter is live");
}

#[test]
fn the_drive_paths_allocate_nothing() {
    let b = Vector::<2>::new(50.0, 10.0);
    // The plant process's ring size, boxed as the process holds it.
    let mut drive = Box::new(
        Drive::<2, 4096>::new(
            BrakeConfig::viscous(600, b),
            StaleDamping::new(40, b).expect("valid"),
        )
        .expect("valid"),
    );
    let qd = Vector::<2>::new(0.5, -0.5);
    let (mut damped, mut next) = (0u64, 0u64);
    let before = allocations_on_this_thread();
    let mut s = 0u64;
    // 20 rounds of: 1000 ticks on time, a plant stall of 400 ticks (its commands found at
    // once, then caught up on), a controller silence of 300 ticks (held, then damped).
    for _ in 0..20 {
        for phase in 0..3 {
            let ticks = [1000, 400, 300][phase];
            if phase == 1 {
                for seq in s..s + ticks {
                    drive.receive(DriveCommand {
                        seq,
                        answers_seq: s,
                        tau: Vector::<2>::repeat(seq as f64),
                        brake_request: false,
                    });
                }
                next = s + ticks;
            }
            for _ in 0..ticks {
                if phase == 0 {
                    drive.receive(DriveCommand {
                        seq: s,
                        answers_seq: s,
                        tau: Vector::<2>::repeat(1.0),
                        brake_request: false,
                    });
                    next = s + 1;
                }
                let t = black_box(drive.tick(s, &qd));
                damped += u64::from(t.damped);
                s += 1;
            }
        }
    }
    let after = allocations_on_this_thread();
    assert_eq!(after - before, 0, "allocations on the drive's paths");
    assert_eq!(next, s - 300);
    // Each silence is damped from 40 periods on: 300 - 40 + 1 ticks (age 40..=300).
    assert_eq!(damped, 20 * 261, "damped ticks");
    assert!(!drive.brake().is_engaged());
    black_box(Vec::<u8>::with_capacity(8));
    assert!(allocations_on_this_thread() > after, "the counter is live");
}
