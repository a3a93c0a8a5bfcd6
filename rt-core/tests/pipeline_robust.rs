//! The pipeline with the FIFO arrival model and with the delay-robust SMC-DOB: the view
//! of the master never runs backwards under the arrival model (it holds, then resumes),
//! the robust law's reference never jumps through a delay step, and a skipped cycle is not
//! taken for a jump of the stream.

mod common;

use common::{master_arrival, sine_master_at_ns, state_arrival, x_row_major};
use rt_core::pipeline::{
    PipelineConfig, SlaveMode, SlaveOutput, SlavePipeline, TrackingController,
};
use rt_core::{
    Controller, DelayModel, DelayProfile, DelaySegment, JointState, MasterSample, ReferenceShaping,
    RobustSmcDob, SmcDob, SmcGains, Switching, TorqueLimit, TwoLinkArm, Vector,
};

const P: i64 = 1_000_000;
const CAP: usize = 256;
type Pipe = SlavePipeline<TrackingController<TwoLinkArm, 2>, TwoLinkArm, 2, CAP>;

fn gains() -> SmcGains<2> {
    SmcGains {
        lambda: Vector::<2>::repeat(150.0),
        switching_gain: 0.2,
        switching: Switching::Saturation { boundary: 0.2 },
    }
}

/// 50 ms up to 0.5 s, then 150 ms: a step up of 100 ms.
fn config(model: DelayModel) -> PipelineConfig<2> {
    let mut c = PipelineConfig::new(P, 0, MasterSample::at_rest(Vector::zeros()));
    c.delay = DelayProfile::steps(&[
        DelaySegment {
            until_ns: 500_000_000,
            delay_ns: 50_000_000,
        },
        DelaySegment {
            until_ns: i64::MAX,
            delay_ns: 150_000_000,
        },
    ])
    .expect("valid profile");
    c.delay_model = model;
    c
}

/// Runs `ticks` ticks with the slave held on the reference (the state is the reference
/// itself, so only the pipeline's reference path is under test); `skip(k)` skips the
/// pipeline's step at tick k (a skipped controller cycle).
fn run(p: &mut Pipe, ticks: i64, skip: impl Fn(i64) -> bool) -> Vec<SlaveOutput<2>> {
    let mut outs = Vec::new();
    let mut state = JointState::at_rest(Vector::zeros());
    for k in 0..ticks {
        let t = k * P;
        let m = master_arrival(k as u64, t, sine_master_at_ns(t));
        p.offer_master(t, &m).expect("valid sample");
        if skip(k) {
            continue;
        }
        let s = state_arrival(k as u64, t, state);
        p.offer_state(t, &s).expect("valid state");
        let out = p.step(t);
        state = JointState {
            q: out.reference.q,
            qd: out.reference.qd,
        };
        outs.push(out);
    }
    outs
}

fn smc_dob() -> TrackingController<TwoLinkArm, 2> {
    TrackingController::SmcDob(
        SmcDob::new(
            TwoLinkArm::PAPER,
            gains(),
            x_row_major(),
            1e-3,
            TorqueLimit::off(),
        )
        .expect("valid"),
    )
}

fn robust() -> TrackingController<TwoLinkArm, 2> {
    TrackingController::RobustSmcDob(
        RobustSmcDob::new(
            TwoLinkArm::PAPER,
            gains(),
            Vector::<2>::new(300.0, 30.0),
            x_row_major(),
            ReferenceShaping::DEFAULT,
            1e-3,
            TorqueLimit::off(),
        )
        .expect("valid"),
    )
}

#[test]
fn the_arrival_view_holds_where_the_papers_jumps_back() {
    let mut paper =
        Pipe::new(config(DelayModel::Paper), smc_dob(), TwoLinkArm::PAPER).expect("valid config");
    let mut arrival =
        Pipe::new(config(DelayModel::Arrival), smc_dob(), TwoLinkArm::PAPER).expect("valid config");
    let (p, a) = (
        run(&mut paper, 900, |_| false),
        run(&mut arrival, 900, |_| false),
    );
    // Tick 501 (t > 0.5 s): the paper's view jumps back 100 ms, the arrival view holds
    // the sample of 450 ms until t - 150 ms reaches it (tick 600), then moves on.
    let q = |o: &[SlaveOutput<2>], k: usize| o[k].reference.q[0];
    assert_eq!(q(&p, 501), sine_master_at_ns::<2>(351 * P).q[0]);
    for k in 501..=600 {
        assert_eq!(q(&a, k), sine_master_at_ns::<2>(450 * P).q[0], "tick {k}");
    }
    assert_eq!(q(&a, 601), sine_master_at_ns::<2>(451 * P).q[0]);
    // Before the step and once caught up, the two agree.
    assert_eq!(q(&a, 400), q(&p, 400));
    assert_eq!(q(&a, 800), q(&p, 800));
    assert!(a.iter().all(|o| o.mode == SlaveMode::Live));
}

#[test]
fn the_robust_reference_is_continuous_through_the_step_and_a_skipped_cycle_is_no_jump() {
    let mut p =
        Pipe::new(config(DelayModel::Paper), robust(), TwoLinkArm::PAPER).expect("valid config");
    // Cycles 300-304 are skipped (an overrun), long after the start-up transition.
    let outs = run(&mut p, 2000, |k| (300..305).contains(&k));
    // The paper's view jumps back by about q'_m * 0.1 s (0.04 rad) at 0.5 s; the shaped
    // reference moves at most |q'_m| + |c'| per second: 0.5 rad/s, plus the velocity
    // mismatch it absorbs (< 0.05 rad/s), plus max_accel * D with D < 1 s: under 6 rad/s,
    // so 6e-3 rad per tick (the steps around the skipped cycles span 6 ticks).
    for w in outs.windows(2) {
        let dt_ticks = (w[1].t_ns - w[0].t_ns) / P;
        let step = (w[1].reference.q - w[0].reference.q).amax();
        assert!(
            step <= 6e-3 * dt_ticks as f64,
            "{step} rad at {} ns",
            w[1].t_ns
        );
    }
    let TrackingController::RobustSmcDob(c) = p.controller() else {
        panic!("the robust law");
    };
    // The start-up velocity step (the master's first sample, at 50 ms) and the delay step:
    // the skipped cycles started none.
    assert_eq!(c.reference().transitions(), 2);
    assert_eq!(c.fault_count(), 0);
}
