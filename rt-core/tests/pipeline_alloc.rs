//! The slave pipeline's per-tick path allocates nothing: 63k ticks through every mode
//! (live, bad samples, master stall to holding, safe stop and back, a requested safe
//! stop, blind ticks on the prediction, plant-state loss with the brake request, the
//! following-error stop), counted by a per-thread global
//! allocator. (Its own test binary: the allocator is process-wide.)

mod common;

use std::hint::black_box;

use common::{exp3_smc_dob, master_arrival, state_arrival};
use rt_core::pipeline::{PipelineConfig, SlaveMode, SlavePipeline, TrackingController};
use rt_core::safety::{FollowingErrorConfig, StopCause};
use rt_core::{DelayProfile, Dynamics, JointState, MasterSample, TwoLinkArm, Vector};

#[global_allocator]
static ALLOC: alloc_probe::CountingAllocator = alloc_probe::CountingAllocator::new();

fn allocations() -> u64 {
    alloc_probe::allocations_on_this_thread()
}

const P: i64 = 1_000_000;

#[test]
fn every_mode_of_the_pipeline_allocates_nothing() {
    let ctl = exp3_smc_dob();
    let mut config = PipelineConfig::new(P, 0, MasterSample::at_rest(Vector::zeros()));
    config.delay = DelayProfile::Constant {
        delay_ns: 100_000_000,
    };
    config.limits.q_min_rad = Vector::repeat(-3.2);
    config.limits.q_max_rad = Vector::repeat(3.2);
    config.limits.tau_max_nm = Vector::repeat(500.0);
    // Built (and moved into a Box) before counting: construction may allocate nothing
    // either, but only the loop is the claim.
    let mut pipe = Box::new(
        SlavePipeline::<_, _, 2, 256>::new(
            config,
            TrackingController::SmcDob(ctl),
            TwoLinkArm::PAPER,
        )
        .expect("valid config"),
    );
    // A second pipeline for the blind stretch and the following-error stop: 50 periods
    // before the plant state counts as lost (20 blind ticks ride through on the
    // prediction), and a 0.01 rad window that a measured arm 0.1 rad off trips.
    let mut config2 = PipelineConfig::new(P, 0, MasterSample::at_rest(Vector::zeros()));
    config2.max_missed_state_periods = 50;
    config2.following_error = FollowingErrorConfig {
        window_rad: Vector::repeat(0.01),
        time_ns: 5 * P,
    };
    let mut pipe2 = Box::new(
        SlavePipeline::<_, _, 2, 256>::new(
            config2,
            TrackingController::SmcDob(exp3_smc_dob()),
            TwoLinkArm::PAPER,
        )
        .expect("valid config"),
    );
    let mut s = JointState::at_rest(Vector::<2>::zeros());
    let mut seen = [false; 10];
    let before = allocations();
    for k in 0..3_000_i64 {
        let t = k * P;
        let a = master_arrival(k as u64, t, MasterSample::at_rest(Vector::zeros()));
        let _ = black_box(pipe2.offer_master(t, &a));
        let off = if k >= 2_000 { 0.1 } else { 0.0 };
        if !(1_000..1_020).contains(&k) {
            let state = JointState::at_rest(Vector::repeat(off));
            let _ = black_box(pipe2.offer_state(t, &state_arrival(k as u64, t, state)));
        }
        let out = black_box(pipe2.step(t));
        seen[usize::from(out.mode.code())] = true;
        while black_box(pipe2.pop_event()).is_some() {}
    }
    assert_eq!(pipe2.counters().states_predicted, 20);
    assert!(pipe2.following_error_stop().is_some());
    for k in 0..60_000_i64 {
        let t = k * P;
        let ts = t as f64 * 1e-9;
        let stalled = (5_000..7_000).contains(&(k % 20_000));
        if !stalled {
            let mut sample = MasterSample::at_rest(Vector::repeat(0.5 * ts.sin()));
            if k % 997 == 0 {
                sample.q[0] = f64::NAN;
            }
            if k % 1009 == 0 {
                sample.q[1] = 10.0;
            }
            let a = master_arrival(k as u64, t, sample);
            let _ = black_box(pipe.offer_master(t, &a));
        }
        if k == 30_000 {
            pipe.request_safe_stop(StopCause::DeadlineOverruns);
        }
        if k == 31_000 {
            pipe.release_safe_stop();
        }
        if !(50_000..50_010).contains(&k) {
            let a = state_arrival(k as u64, t, s);
            let _ = black_box(pipe.offer_state(t, &a));
        }
        let out = pipe.step(t);
        seen[usize::from(out.mode.code())] = true;
        while black_box(pipe.pop_event()).is_some() {}
        let f = out.tau + Vector::repeat((std::f64::consts::PI * ts).sin());
        if let Some(qdd) = TwoLinkArm::PAPER.acceleration(&s.q, &s.qd, &f) {
            s.qd += qdd * 1e-3;
            s.q += s.qd * 1e-3;
        }
    }
    let after = allocations();
    for mode in [
        SlaveMode::Live,
        SlaveMode::Holding,
        SlaveMode::Resuming,
        SlaveMode::SafeStop(StopCause::MasterLost),
        SlaveMode::SafeStop(StopCause::DeadlineOverruns),
        SlaveMode::PlantLost,
        SlaveMode::SafeStop(StopCause::FollowingError),
    ] {
        assert!(
            seen[usize::from(mode.code())],
            "{} not reached",
            mode.name()
        );
    }
    assert!(pipe.counters().master_rejected.total() > 0);
    assert_eq!(after - before, 0, "allocations in 63 000 pipeline ticks");
}
