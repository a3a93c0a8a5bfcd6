//! The PUMA 560 model and the SMC-DOB on it allocate nothing per tick: 20k steps of the
//! law plus the inverse dynamics and the Slotine-Li product, counted by a per-thread global
//! allocator (own test binary: the allocator is process-wide). The URDF is loaded before
//! counting; loading allocates, ticking must not.

mod common;

use std::hint::black_box;

use common::arm::puma560;

use rt_core::{
    Controller, Dynamics, JointState, MasterSample, SmcDob, SmcGains, Switching, TorqueLimit,
    Vector,
};

#[global_allocator]
static ALLOC: alloc_probe::CountingAllocator = alloc_probe::CountingAllocator::new();

#[test]
fn the_6_joint_model_and_law_allocate_nothing_per_tick() {
    let arm = puma560();
    let q0 = Vector::<6>::new(0.1, -0.4, 0.3, 0.2, 0.5, -0.3);
    let x = arm.inertia(&q0).try_inverse().expect("invertible") * 0.01;
    let gains = SmcGains {
        lambda: Vector::<6>::repeat(20.0),
        switching_gain: 0.01,
        switching: Switching::Saturation { boundary: 0.05 },
    };
    let mut ctl = SmcDob::new(arm, gains, x, 2.5e-4, TorqueLimit::off()).expect("valid");
    ctl.reset(&JointState::at_rest(q0));
    let before = alloc_probe::allocations_on_this_thread();
    for k in 0..20_000 {
        let t = k as f64 * 2.5e-4;
        let state = JointState {
            q: q0 + Vector::<6>::repeat(0.1 * t.sin()),
            qd: Vector::<6>::repeat(0.1 * t.cos()),
        };
        let reference = MasterSample {
            q: q0,
            qd: Vector::zeros(),
            qdd: Vector::zeros(),
        };
        black_box(ctl.step(black_box(&state), black_box(&reference)));
        black_box(arm.inverse_dynamics(&state.q, &state.qd, &reference.qdd));
        black_box(arm.slotine_li(&state.q, &state.qd, &reference.qd, &reference.qdd));
    }
    let allocated = alloc_probe::allocations_on_this_thread() - before;
    assert_eq!(allocated, 0, "{allocated} allocations in 20k ticks");
    assert_eq!(ctl.fault_count(), 0);
}
