//! The slave pipeline end to end on the paper's arm (semi-implicit Euler plant, 1 kHz,
//! T = 100 ms, `q_m = 0.5 sin t`, SMC-DOB of Exp. 3): the no-fault path is bit for bit the
//! bare controller's, and each fault gives its mode, event, counter and safe output.

mod common;

use common::{exp3_smc_dob, master_arrival, sine_master_at_ns, state_arrival};
use rt_core::pipeline::{
    MasterArrival, PipelineConfig, PipelineError, Publish, SlaveMode, SlaveOutput, SlavePipeline,
    StateArrival, TrackingController,
};
use rt_core::safety::{MasterMode, PlantTransition, RejectReason, SafetyEvent, StopCause};
use rt_core::{
    Controller, DelayLine, DelayProfile, Dynamics, JointState, MasterSample, TwoLinkArm, Vector,
};

const P: i64 = 1_000_000;
const T_NS: i64 = 100_000_000;
const CAP: usize = 128;
type Pipe = SlavePipeline<TrackingController<TwoLinkArm, 2>, TwoLinkArm, 2, CAP>;

fn config() -> PipelineConfig<2> {
    let mut c = PipelineConfig::new(P, 0, MasterSample::at_rest(Vector::zeros()));
    c.delay = DelayProfile::Constant { delay_ns: T_NS };
    c
}

/// The pipeline of the Exp. 3 SMC-DOB on the paper's arm, with `config`.
fn try_pipe(config: PipelineConfig<2>) -> Result<Pipe, PipelineError> {
    Pipe::new(
        config,
        TrackingController::SmcDob(exp3_smc_dob()),
        TwoLinkArm::PAPER,
    )
}

fn pipe(config: PipelineConfig<2>) -> Pipe {
    try_pipe(config).expect("valid config")
}

/// The plant: the paper's arm, semi-implicit Euler with `d = sin(pi t)` on both joints.
fn advance(s: &mut JointState<2>, t_ns: i64, tau: &Vector<2>) {
    let t = t_ns as f64 * 1e-9;
    let f = tau + Vector::<2>::repeat((core::f64::consts::PI * t).sin());
    let qdd = TwoLinkArm::PAPER
        .acceleration(&s.q, &s.qd, &f)
        .expect("M > 0");
    s.qd += qdd * 1e-3;
    s.q += s.qd * 1e-3;
}

/// What to do to the streams at tick `k`.
#[derive(Clone, Copy, Default)]
struct Faults {
    no_master: bool,
    no_state: bool,
    nan_master: bool,
}

/// Runs `ticks` ticks; `faults(k)` says what to break; returns every output.
fn run(p: &mut Pipe, ticks: i64, faults: impl Fn(i64) -> Faults) -> Vec<SlaveOutput<2>> {
    let mut s = JointState::at_rest(Vector::zeros());
    let mut applied = Vector::<2>::zeros();
    let mut outs = Vec::new();
    for k in 0..ticks {
        let t = k * P;
        let f = faults(k);
        if !f.no_master {
            let mut sample = sine_master_at_ns(t);
            if f.nan_master {
                sample.q[1] = f64::NAN;
            }
            let a = master_arrival(k as u64, t, sample);
            let _ = p.offer_master(t, &a);
        }
        if !f.no_state {
            let a = state_arrival(k as u64, t, s);
            p.offer_state(t, &a).expect("valid state");
        }
        let out = p.step(t);
        match out.publish {
            Publish::Torque => applied = out.tau,
            Publish::Brake => applied = Vector::zeros(),
            Publish::Nothing => {}
        }
        advance(&mut s, t, &applied);
        outs.push(out);
    }
    outs
}

fn max_dtau(outs: &[SlaveOutput<2>], from: usize) -> f64 {
    outs.windows(2)
        .skip(from)
        .map(|w| (w[1].tau - w[0].tau).amax())
        .fold(0.0, f64::max)
}

#[test]
fn without_faults_the_torque_is_bit_for_bit_the_bare_controllers() {
    let mut p = pipe(config());
    let outs = run(&mut p, 3000, |_| Faults::default());

    let mut ctl = exp3_smc_dob();
    let mut line =
        DelayLine::<MasterSample<2>, CAP>::new(MasterSample::at_rest(Vector::zeros()), T_NS, P)
            .expect("sized");
    let mut s = JointState::at_rest(Vector::zeros());
    ctl.reset(&s);
    for (k, out) in outs.iter().enumerate() {
        let t = k as i64 * P;
        line.push(t, sine_master_at_ns(t)).expect("increasing");
        let reference = line.sample_at(t - T_NS);
        let bare = ctl.step(&s, &reference);
        assert_eq!(out.tau, bare.tau, "tick {k}");
        assert_eq!(out.d_hat, bare.d_hat, "tick {k}");
        assert_eq!(out.reference, reference, "tick {k}");
        assert_eq!(out.mode, SlaveMode::Live);
        advance(&mut s, t, &bare.tau);
    }
    let c = p.counters();
    assert_eq!((c.master_accepted, c.states_accepted), (3000, 3000));
    assert_eq!(c.master_rejected.total() + c.torque_clamped, 0);
    // Only the plant watchdog's start is an event.
    assert_eq!(
        p.pop_event(),
        Some(SafetyEvent::PlantState(PlantTransition::Started {
            t_ns: 0
        }))
    );
    assert_eq!(p.pop_event(), None);
}

#[test]
fn nothing_is_published_before_the_first_state() {
    let mut p = pipe(config());
    let outs = run(&mut p, 10, |k| Faults {
        no_state: k < 5,
        ..Faults::default()
    });
    for out in &outs[..5] {
        assert_eq!(
            (out.publish, out.mode, out.brake_request),
            (Publish::Nothing, SlaveMode::Waiting, false)
        );
        assert_eq!(out.tau, Vector::<2>::zeros());
    }
    assert_eq!(outs[5].publish, Publish::Torque);
    assert_eq!(
        outs[5].plant_transition,
        Some(PlantTransition::Started { t_ns: 5 * P })
    );
    assert_eq!(p.counters().states_missed, 0);
}

#[test]
fn bad_master_samples_are_rejected_counted_and_bridged() {
    let mut p = pipe(config());
    let bad = [500, 501, 502, 900];
    let outs = run(&mut p, 1500, |k| Faults {
        nan_master: bad.contains(&k),
        ..Faults::default()
    });
    let c = p.counters();
    assert_eq!(c.master_rejected.get(RejectReason::NonFinite), 4);
    assert_eq!(c.master_accepted, 1500 - 4);
    assert!(outs.iter().all(|o| o.tau.iter().all(|t| t.is_finite())));
    // Three missing samples (3 ms) are carried forward, well within the hold timeout.
    assert!(outs.iter().all(|o| o.master_mode == MasterMode::Live));
    // A duplicate and an out-of-order sequence number are refused too.
    let a = master_arrival(1499, 1499 * P, sine_master_at_ns(1499 * P));
    let r = p.offer_master(1500 * P, &a).unwrap_err();
    assert_eq!(r.reason, RejectReason::DuplicateSequence);
    let a = MasterArrival { seq: 10, ..a };
    let r = p.offer_master(1500 * P, &a).unwrap_err();
    assert_eq!(r.reason, RejectReason::OutOfOrderSequence);
}

#[test]
fn a_lost_plant_state_stops_commanding_with_the_brake_request_latched() {
    let mut c = config();
    c.max_missed_state_periods = 3;
    let mut p = pipe(c);
    let outs = run(&mut p, 1500, |k| Faults {
        no_state: (1000..1100).contains(&k),
        ..Faults::default()
    });
    // Ticks 1000, 1001: extrapolated; 1002: stop.
    assert_eq!(outs[1001].publish, Publish::Torque);
    assert_eq!(outs[1002].mode, SlaveMode::PlantLost);
    assert!(matches!(
        outs[1002].plant_transition,
        Some(PlantTransition::Lost {
            missed_periods: 3,
            ..
        })
    ));
    for out in &outs[1002..] {
        assert_eq!(
            (out.publish, out.brake_request, out.tau),
            (Publish::Brake, true, Vector::<2>::zeros())
        );
    }
    assert!(p.plant_lost());
    let c = p.counters();
    assert_eq!(c.states_predicted, 2);
    assert_eq!(c.brake_ticks, 1500 - 1002);
}

#[test]
fn a_requested_safe_stop_takes_over_at_once_and_releases_into_a_reset_controller() {
    let mut p = pipe(config());
    let mut outs = run(&mut p, 1000, |_| Faults::default());
    p.request_safe_stop(StopCause::DeadlineOverruns);
    // Continue the same run by hand for one tick to see the hand-over.
    let t = 1000 * P;
    let s = outs[999].state.expect("commanding");
    let a = state_arrival(1000, t, s);
    p.offer_master(t, &master_arrival(1000, t, sine_master_at_ns(t)))
        .expect("valid");
    p.offer_state(t, &a).expect("valid");
    let out = p.step(t);
    assert_eq!(out.mode, SlaveMode::SafeStop(StopCause::DeadlineOverruns));
    assert_eq!(out.mode.code(), 5);
    assert_eq!(out.safe_stop_engaged, Some(StopCause::DeadlineOverruns));
    // First safe-stop tick: q_hold = q, so tau = G_o(q) - Kd q'.
    let want = TwoLinkArm::PAPER.gravity(&s.q) - s.qd * 150.0;
    assert!((out.tau - want).amax() < 1e-9, "{:?} vs {want:?}", out.tau);
    outs.push(out);
    let events: Vec<_> = core::iter::from_fn(|| p.pop_event()).collect();
    assert!(events.contains(&SafetyEvent::SafeStopEngaged {
        t_ns: t,
        cause: StopCause::DeadlineOverruns
    }));
    assert_eq!(p.counters().safe_stop_ticks, 1);
    // Released: the tracking law takes over again, reset (d_hat = 0 at its first tick).
    p.release_safe_stop();
    let t = 1001 * P;
    p.offer_state(
        t,
        &StateArrival {
            seq: 1001,
            t_send_ns: t,
            t_tick_ns: t,
            ..a
        },
    )
    .expect("valid");
    let out = p.step(t);
    assert_eq!(out.mode, SlaveMode::Live);
    assert_eq!(out.d_hat, Some(Vector::<2>::zeros()));
}

#[test]
fn master_stall_holds_then_safe_stops_then_resumes_smoothly() {
    let cfg = config();
    let (hold_ns, stop_ns) = (
        cfg.master_watchdog.hold_timeout_ns,
        cfg.master_watchdog.stop_timeout_ns,
    );
    let mut base = pipe(cfg.clone());
    let normal = run(&mut base, 5000, |_| Faults::default());
    let mut p = pipe(cfg);
    // The master is silent for 1 s from tick 1000.
    let outs = run(&mut p, 5000, |k| Faults {
        no_master: (1000..2000).contains(&k),
        ..Faults::default()
    });
    let first = |m: SlaveMode| outs.iter().position(|o| o.mode == m).expect("reached");
    let hold = first(SlaveMode::Holding);
    let stop = first(SlaveMode::SafeStop(StopCause::MasterLost));
    let resume = first(SlaveMode::Resuming);
    // Last sample at tick 999: stale at the first tick with now - T - 999 ms > hold.
    assert_eq!(hold as i64, 999 + (T_NS + hold_ns) / P + 1);
    assert_eq!(stop - hold, (stop_ns / P) as usize);
    // The first new sample (tick 2000) reaches the view at 2000 + T.
    assert_eq!(resume as i64, 2000 + T_NS / P);
    assert!(
        outs[resume..]
            .iter()
            .all(|o| matches!(o.mode, SlaveMode::Resuming | SlaveMode::Live))
    );
    assert_eq!(outs[4999].mode, SlaveMode::Live);
    let (dn, df) = (max_dtau(&normal, 200), max_dtau(&outs, 200));
    eprintln!("max |dtau| per tick: normal {dn:.3} N m, 1 s stall {df:.3} N m");
    assert!(df < 3.0 * dn.max(0.5), "{df} vs {dn}");
    assert!(p.counters().safe_stop_ticks > 0);
}

#[test]
fn the_published_torque_is_clamped_to_the_limit() {
    let mut c = config();
    c.limits.tau_max_nm = Vector::<2>::new(100.0, 20.0);
    let mut p = pipe(c);
    let outs = run(&mut p, 500, |_| Faults::default());
    assert!(
        outs.iter()
            .all(|o| o.tau[0].abs() <= 100.0 && o.tau[1].abs() <= 20.0)
    );
    assert!(p.counters().torque_clamped > 0);
}

#[test]
fn configuration_errors_name_the_parameter() {
    let small = SlavePipeline::<_, _, 2, 8>::new(
        config(),
        TrackingController::SmcDob(exp3_smc_dob()),
        TwoLinkArm::PAPER,
    );
    assert!(matches!(small, Err(PipelineError::Core(_))));
    // (an invalid setting, the name the error must give)
    type Spoil = fn(&mut PipelineConfig<2>);
    let cases: [(Spoil, &str); 3] = [
        (|c| c.master_watchdog.hold_timeout_ns = 0, "hold_timeout_ns"),
        (|c| c.limits.tau_max_nm[1] = f64::INFINITY, "tau_max_nm[1]"),
        (|c| c.max_missed_state_periods = 0, "max_missed_periods"),
    ];
    for (spoil, name) in cases {
        let mut c = config();
        spoil(&mut c);
        let Err(err) = try_pipe(c) else {
            panic!("a pipeline with a bad {name} was built");
        };
        assert!(err.to_string().contains(name), "{err}");
    }
}
