//! The brake's per-tick paths (watchdog tick, brake torque, constrained acceleration,
//! lock update) allocate nothing, counted by a per-thread global allocator.

use std::hint::black_box;

use alloc_probe::allocations_on_this_thread;

use plant_sim::brake::{Brake, BrakeConfig, BrakeRelease, CommandArrival};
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
