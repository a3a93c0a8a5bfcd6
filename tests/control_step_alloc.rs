//! The control step path allocates nothing: 100k ticks of SMC, SMC-DOB and the
//! delay-robust SMC-DOB (N = 2; the paper's delay profile, so the robust law's reference
//! goes through its transitions) plus the delay line's push / sample_at, and 20k steps of
//! the SMC-DOB on the PUMA 560 with its inverse dynamics and Slotine-Li product, counted
//! by a global allocator. The PUMA's URDF is loaded before counting: loading allocates,
//! ticking must not.
//!
//! The counter is per thread, so allocations by the test harness's other threads cannot
//! mask or fake a result.

mod common;

use std::hint::black_box;

use alloc_probe::allocations_on_this_thread;
use common::arm::puma560;

use rt_core::{
    Controller, DelayLine, DelayProfile, Dynamics, JointState, MasterSample, Matrix,
    ReferenceShaping, RobustSmcDob, Smc, SmcDob, SmcGains, Switching, TorqueLimit, TwoLinkArm,
    Vector,
};

#[global_allocator]
static ALLOC: alloc_probe::CountingAllocator = alloc_probe::CountingAllocator::new();

#[test]
fn the_counter_counts() {
    let before = allocations_on_this_thread();
    let boxed = black_box(Box::new(black_box(42u64)));
    assert_eq!(*boxed, 42);
    assert!(
        allocations_on_this_thread() > before,
        "a Box allocation was not counted"
    );
}

#[test]
fn control_step_and_delay_line_allocate_nothing() {
    const PERIOD_NS: i64 = 1_000_000;
    const DT_S: f64 = 1e-3;
    const TICKS: i64 = 100_000;

    // Everything is built before the counted section.
    let arm = TwoLinkArm::PAPER;
    let gains = SmcGains {
        lambda: Vector::<2>::new(150.0, 150.0),
        switching_gain: 0.2,
        switching: Switching::Sign,
    };
    let limit = TorqueLimit::symmetric(Vector::<2>::new(400.0, 100.0));
    let mut smc = Smc::new(arm, gains, limit).expect("valid SMC parameters");
    let x = Matrix::<2>::new(0.02, 0.0, -0.02, 0.02);
    let mut smc_dob = SmcDob::new(arm, gains, x, DT_S, limit).expect("valid SMC-DOB parameters");
    let k_reach = Vector::<2>::new(300.0, 30.0);
    let mut robust = RobustSmcDob::new(
        arm,
        gains,
        k_reach,
        x,
        ReferenceShaping::DEFAULT,
        DT_S,
        limit,
    )
    .expect("valid robust SMC-DOB parameters");
    let profile = DelayProfile::PaperPiecewise;
    let mut line = DelayLine::<MasterSample<2>, 1300>::new(
        MasterSample::at_rest(Vector::<2>::zeros()),
        profile.max_delay_ns(),
        PERIOD_NS,
    )
    .expect("sized for 1.2 s at 1 kHz");
    let mut state = JointState::at_rest(Vector::<2>::zeros());
    smc.reset(&state);
    smc_dob.reset(&state);
    robust.reset(&state);
    let nan_state = JointState::at_rest(Vector::<2>::new(f64::NAN, 0.0));

    let before = allocations_on_this_thread();
    let mut faults = 0u64;
    for k in 0..TICKS {
        let t_ns = k * PERIOD_NS;
        let t = k as f64 * DT_S;
        let master = MasterSample {
            q: Vector::<2>::repeat(0.5 * t.sin()),
            qd: Vector::<2>::repeat(0.5 * t.cos()),
            qdd: Vector::<2>::repeat(-0.5 * t.sin()),
        };
        if line.push(t_ns, master).is_err() {
            faults += 1;
        }
        let reference = line.sample_at(t_ns - profile.delay_ns(t_ns));
        // Every 1000th tick goes down the fault path too.
        let input = if k % 1000 == 999 { &nan_state } else { &state };
        let out_smc = smc.step(black_box(input), black_box(&reference));
        let out = smc_dob.step(black_box(input), black_box(&reference));
        black_box(out_smc);
        black_box(robust.step(black_box(input), black_box(&reference)));
        // A crude Euler plant keeps the state moving (the dynamics' Cholesky included).
        let qdd = arm
            .acceleration(&state.q, &state.qd, &out.tau)
            .unwrap_or_else(Vector::<2>::zeros);
        state.qd += qdd * DT_S;
        state.q += state.qd * DT_S;
    }
    let delta = allocations_on_this_thread() - before;

    assert_eq!(delta, 0, "{delta} allocations in {TICKS} control ticks");
    assert_eq!(faults, 0, "delay line rejected a sample");
    assert_eq!(smc_dob.fault_count(), (TICKS / 1000) as u64);
    assert_eq!(robust.fault_count(), (TICKS / 1000) as u64);
    // The master starting at t = T(0) = 0.6 s and the delay steps at 10, 15, 25 and 30 s.
    assert_eq!(robust.reference().transitions(), 5);
    assert!(state.q.iter().all(|q| q.is_finite()));
}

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
