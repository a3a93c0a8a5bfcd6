//! The master watchdog in a closed loop: a master `q_m = 0.5 sin t` behind a 100 ms
//! delay line that stalls and resumes. Checks the ticks the timeouts fire at, that the
//! reference stays continuous and self-consistent, and that an SMC-DOB tracking it shows
//! no torque spike through the stall and the resume.

mod common;

use common::{exp3_smc_dob, sine_master_at_ns};
use rt_core::safety::{MasterMode, MasterTransition, MasterWatchdog, MasterWatchdogConfig};
use rt_core::{
    Controller, DelayLine, JointState, MasterSample, SmcDob, Stamped, TwoLinkArm, Vector,
};

const PERIOD_NS: i64 = 1_000_000;
const DELAY_NS: i64 = 100_000_000;
const DT: f64 = 1e-3;
type Line = DelayLine<Stamped<MasterSample<2>>, 128>;

/// The tests' timings are those of the default: 50 ms hold, 500 ms to safe stop, 200 ms
/// ramp, blend of at least 200 ms adding at most 0.5 rad/s and 1 rad/s^2.
fn config() -> MasterWatchdogConfig {
    MasterWatchdogConfig::DEFAULT
}

/// A delay line pre-filled with the master's history over `[-T, 0]`, so the delayed
/// reference is `q_m(t - T)` from the first tick (no start-up step).
fn primed_line() -> Line {
    let t0 = -DELAY_NS;
    let mut line = Line::new(
        Stamped {
            t_ns: t0,
            value: sine_master_at_ns(t0),
        },
        DELAY_NS,
        PERIOD_NS,
    )
    .expect("128 slots hold 100 ms at 1 kHz");
    for k in (-DELAY_NS / PERIOD_NS)..0 {
        let t_ns = k * PERIOD_NS;
        let s = Stamped {
            t_ns,
            value: sine_master_at_ns(t_ns),
        };
        line.push(t_ns, s).expect("increasing stamps");
    }
    line
}

/// The master's side of the tick at `now_ns`: unless `stalled`, the master sends its
/// sample into `line`. Returns the delayed view (`now - T`) and the stamp of the newest
/// sample received.
fn master_tick(line: &mut Line, now_ns: i64, stalled: bool) -> (Stamped<MasterSample<2>>, i64) {
    if !stalled {
        let s = Stamped {
            t_ns: now_ns,
            value: sine_master_at_ns(now_ns),
        };
        line.push(now_ns, s).expect("increasing stamps");
    }
    let delayed = line.sample_at(now_ns - DELAY_NS);
    (delayed, line.newest().map_or(0, |s| s.t_ns))
}

/// The SMC-DOB of Exp. 3 on the paper's arm at 1 kHz, reset on the delayed master's start,
/// with the watchdog and the primed line it tracks: (law, state, line, watchdog).
fn exp3_behind_the_watchdog() -> (
    SmcDob<TwoLinkArm, 2>,
    JointState<2>,
    Line,
    MasterWatchdog<2>,
) {
    let mut ctl = exp3_smc_dob();
    let start = sine_master_at_ns(-DELAY_NS);
    let state = JointState {
        q: start.q,
        qd: start.qd,
    };
    ctl.reset(&state);
    let line = primed_line();
    let dog = MasterWatchdog::new(config(), 0, start).expect("valid config");
    (ctl, state, line, dog)
}

/// The disturbance on both joints in the closed-loop runs, N m.
fn disturbance(t: f64) -> Vector<2> {
    Vector::<2>::repeat((core::f64::consts::PI * t).sin())
}

/// Four RK4 sub-steps of the paper's arm over the tick from `t`, `tau` held.
fn advance(state: &JointState<2>, tau: &Vector<2>, t: f64) -> JointState<2> {
    let h = DT / 4.0;
    (0..4).fold(*state, |x, j| {
        common::rk4(
            &TwoLinkArm::PAPER,
            &x,
            tau,
            &disturbance,
            t + j as f64 * h,
            h,
        )
    })
}

/// One tick's view of the loop.
struct Tick {
    k: i64,
    raw: MasterSample<2>,
    out: MasterSample<2>,
    mode: MasterMode,
    transition: Option<MasterTransition>,
}

/// Runs the master through `ticks` ticks; the master sends nothing in `[stall_from,
/// stall_to)` ticks.
fn run(ticks: i64, stall: Option<(i64, i64)>) -> Vec<Tick> {
    let mut line = primed_line();
    let mut dog =
        MasterWatchdog::new(config(), 0, sine_master_at_ns(-DELAY_NS)).expect("valid config");
    let mut log = Vec::with_capacity(ticks as usize);
    for k in 0..ticks {
        let now_ns = k * PERIOD_NS;
        let stalled = stall.is_some_and(|(a, b)| (a..b).contains(&k));
        let (delayed, newest) = master_tick(&mut line, now_ns, stalled);
        let o = dog.update(now_ns, DELAY_NS, newest, &delayed);
        log.push(Tick {
            k,
            raw: delayed.value,
            out: o.reference,
            mode: o.mode,
            transition: o.transition,
        });
    }
    log
}

fn transitions(log: &[Tick]) -> Vec<(i64, MasterMode, MasterMode)> {
    log.iter()
        .filter_map(|t| t.transition.map(|tr| (t.k, tr.from, tr.to)))
        .collect()
}

/// Largest per-tick change of q, q', q'' and the largest mismatch between the finite
/// difference of q and the mean of q' (the reference's consistency).
fn roughness(log: &[Tick], pick: fn(&Tick) -> MasterSample<2>) -> [f64; 4] {
    let mut m = [0.0f64; 4];
    for w in log.windows(2) {
        let (a, b) = (pick(&w[0]), pick(&w[1]));
        m[0] = m[0].max((b.q - a.q).amax());
        m[1] = m[1].max((b.qd - a.qd).amax());
        m[2] = m[2].max((b.qdd - a.qdd).amax());
        m[3] = m[3].max(((b.q - a.q) / DT - (a.qd + b.qd) / 2.0).amax());
    }
    m
}

/// The blend duration the module documents, in ticks, for a blend starting at tick `k`
/// (held output `h` there, live reference `l`).
fn documented_blend_ticks(h: &MasterSample<2>, l: &MasterSample<2>) -> i64 {
    let c = config();
    let dq = (l.q - h.q).amax();
    let dv = (l.qd - h.qd).amax();
    // Tb from the bounds: 1.875 dq / v <= Tb and 5.774 dq / Tb^2 + 3.94 dv / Tb <= a.
    let a = c.blend_accel_radps2;
    let by_accel = (3.940_234 * dv
        + ((3.940_234 * dv).powi(2) + 4.0 * a * 5.773_502_691_896_258 * dq).sqrt())
        / (2.0 * a);
    let tb = (c.blend_ns as f64 * 1e-9)
        .max(1.875 * dq / c.blend_speed_radps)
        .max(by_accel);
    (tb / DT).ceil() as i64
}

/// How long the blend that started at `from` lasted, in ticks; it must last what the docs
/// say (within the tick rounding).
fn blend_ticks(log: &[Tick], from: usize) -> i64 {
    let blend = log[from + 1..]
        .iter()
        .find(|t| t.mode == MasterMode::Live)
        .map_or(0, |t| t.k - from as i64);
    let expected = documented_blend_ticks(&log[from].out, &log[from].raw);
    assert!((blend - expected).abs() <= 1, "{blend} vs {expected}");
    blend
}

/// The watchdog's transitions in `log` are `episode` (from Live into the stall), then at
/// tick `resume` from the episode's last mode into Resuming, and a blend back to Live that
/// lasts what the docs say ([`blend_ticks`]). Returns the blend's length in ticks.
fn assert_episode_then_blend(
    log: &[Tick],
    episode: &[(i64, MasterMode, MasterMode)],
    resume: i64,
) -> i64 {
    let blend = blend_ticks(log, resume as usize);
    let (_, _, stalled) = *episode
        .last()
        .expect("an episode of one transition or more");
    let mut expected = episode.to_vec();
    expected.push((resume, stalled, MasterMode::Resuming));
    expected.push((resume + blend, MasterMode::Resuming, MasterMode::Live));
    assert_eq!(transitions(log), expected);
    blend
}

#[test]
fn a_200_ms_stall_holds_then_blends_back_at_the_right_ticks() {
    // Master silent for ticks 2000..2200 (its last sample is stamped 1.999 s).
    let log = run(4000, Some((2000, 2200)));
    // Hold: (now - T) - 1.999 s > 50 ms first at now = 2.150 s.
    // Resume: the view reaches the first post-stall sample (2.200 s) at now = 2.300 s.
    let blend =
        assert_episode_then_blend(&log, &[(2150, MasterMode::Live, MasterMode::Holding)], 2300);
    let t = log[2150].transition.expect("a transition at 2150");
    assert_eq!(t.t_ns, 2150 * PERIOD_NS);
    // The blend lasts what the docs say (checked by blend_ticks), longer than blend_ns
    // here because of the acceleration bound.
    assert!(blend > 200);
    // Outside the episode the output is the delayed master, bit for bit.
    assert!(log[..2100].iter().all(|t| t.out == t.raw));
    assert!(
        log[(2300 + blend) as usize..]
            .iter()
            .all(|t| t.out == t.raw)
    );
}

#[test]
fn a_long_stall_escalates_to_safe_stop_and_resumes_from_it() {
    let log = run(6000, Some((2000, 3000)));
    let blend = assert_episode_then_blend(
        &log,
        &[
            (2150, MasterMode::Live, MasterMode::Holding),
            (2650, MasterMode::Holding, MasterMode::SafeStop),
        ],
        3100,
    );
    // After a 1 s stall the master is ~0.3 rad away: the speed bound rules the blend.
    let offset = (log[3100].raw.q - log[3100].out.q).amax();
    assert!(offset > 0.2, "offset {offset}");
    assert!(blend >= (1.875 * offset / 0.5 / DT) as i64);
    // At rest in SafeStop (the 200 ms ramp is over long before).
    for t in &log[2650..3100] {
        assert_eq!(t.out.qd, Vector::<2>::zeros());
        assert_eq!(t.out.qdd, Vector::<2>::zeros());
        assert_eq!(t.out.q, log[2650].out.q);
    }
    check_smooth(&log);
}

/// Per tick, the reference moves no faster than the master plus the blend's bounds
/// allow, and its q' is the derivative of its q.
fn check_smooth(log: &[Tick]) {
    let c = config();
    let [dq, dqd, dqdd, consistency] = roughness(log, |t| t.out);
    let v_max = 0.5 + c.blend_speed_radps;
    assert!(dq <= v_max * DT * 1.01, "max |dq| per tick = {dq}");
    // In the hold ramp |q''| is at most about 1.875 |v0| / Tr + |a0|
    // ~ 1.875 * 0.23 / 0.2 + 0.44 ~ 2.6 rad/s^2; a blend starts from the held
    // acceleration and adds at most blend_accel to the decaying offset.
    assert!(dqd <= 4.0e-3, "max |dq'| per tick = {dqd}");
    assert!(dqdd <= 0.05, "max |dq''| per tick = {dqdd}");
    assert!(
        consistency <= 1e-3,
        "finite-difference mismatch {consistency}"
    );
}

#[test]
fn the_reference_is_continuous_and_consistent_through_stall_and_resume() {
    let stalled = run(4000, Some((2000, 2200)));
    check_smooth(&stalled);
    // The raw stale-to-fresh delayed stream is not smooth (so the check can fail).
    let raw = roughness(&stalled, |t| t.raw);
    assert!(raw[0] > 0.03, "the raw stream jumps by {} rad", raw[0]);
    assert!(
        raw[1] > 0.05,
        "the raw stream's velocity jumps by {}",
        raw[1]
    );
}

#[test]
fn a_gap_that_ended_before_the_view_reached_it_is_still_held() {
    // An 80 ms gap (ticks 2000..2080) that is over, in real time, long before the 100 ms
    // delayed view reaches it: the link is live, but the view's sample is stale.
    let log = run(3500, Some((2000, 2080)));
    let tr = transitions(&log);
    assert_eq!(tr[0], (2150, MasterMode::Live, MasterMode::Holding));
    assert_eq!(tr[1], (2180, MasterMode::Holding, MasterMode::Resuming));
    assert_eq!(tr[2].2, MasterMode::Live);
    assert_eq!(tr.len(), 3);
    check_smooth(&log);
}

/// A master at rest at q = (0.1, 0.2), and a watchdog started on that sample at t = 0.
fn a_watchdog_on_a_master_at_rest() -> (MasterSample<2>, MasterWatchdog<2>) {
    let initial = MasterSample::at_rest(Vector::<2>::new(0.1, 0.2));
    let dog = MasterWatchdog::new(config(), 0, initial).expect("valid config");
    (initial, dog)
}

#[test]
fn a_non_finite_delayed_sample_is_treated_as_stale() {
    let (initial, mut dog) = a_watchdog_on_a_master_at_rest();
    let bad = Stamped {
        t_ns: 0,
        value: MasterSample::at_rest(Vector::<2>::new(f64::NAN, 0.0)),
    };
    let out = dog.update(PERIOD_NS, 0, PERIOD_NS, &bad);
    assert_eq!(out.mode, MasterMode::Holding);
    assert_eq!(out.reference, initial);
}

#[test]
fn a_master_that_never_starts_ends_in_safe_stop() {
    let (initial, mut dog) = a_watchdog_on_a_master_at_rest();
    let start = Stamped {
        t_ns: 0,
        value: initial,
    };
    let mut modes = Vec::new();
    for k in 0..1000 {
        let o = dog.update(k * PERIOD_NS, DELAY_NS, 0, &start);
        assert_eq!(o.reference, initial);
        if let Some(t) = o.transition {
            modes.push((k, t.to));
        }
    }
    // Hold at T + 50 ms + 1 tick, safe stop 500 ms later.
    assert_eq!(
        modes,
        vec![(151, MasterMode::Holding), (651, MasterMode::SafeStop)]
    );
}

/// The SMC-DOB of Exp. 3 on the paper's arm, tracking the watchdog's reference.
fn closed_loop_dtau(stall: Option<(i64, i64)>, use_watchdog: bool) -> (f64, f64) {
    let (mut ctl, mut state, mut line, mut dog) = exp3_behind_the_watchdog();
    let mut prev_tau: Option<Vector<2>> = None;
    let (mut max_dtau, mut max_e) = (0.0f64, 0.0f64);
    for k in 0..4000 {
        let now_ns = k * PERIOD_NS;
        let t = now_ns as f64 * 1e-9;
        let stalled = stall.is_some_and(|(a, b)| (a..b).contains(&k));
        let (delayed, newest) = master_tick(&mut line, now_ns, stalled);
        let reference = if use_watchdog {
            dog.update(now_ns, DELAY_NS, newest, &delayed).reference
        } else {
            delayed.value
        };
        let out = ctl.step(&state, &reference);
        assert!(out.fault.is_none(), "fault at tick {k}: {:?}", out.fault);
        if k >= 500 {
            if let Some(p) = prev_tau {
                let d = (out.tau - p).amax();
                max_dtau = max_dtau.max(d);
            }
            max_e = max_e.max(out.e.amax());
        }
        prev_tau = Some(out.tau);
        state = advance(&state, &out.tau, t);
    }
    (max_dtau, max_e)
}

#[test]
fn smc_dob_torque_has_no_spike_through_stall_and_resume() {
    let (normal, _) = closed_loop_dtau(None, true);
    let (guarded, e) = closed_loop_dtau(Some((2000, 2200)), true);
    let (unguarded, _) = closed_loop_dtau(Some((2000, 2200)), false);
    eprintln!(
        "max |dtau|/tick: normal {normal:.3}, stall+watchdog {guarded:.3}, stall raw {unguarded:.3}; max |e| {e:.2e}"
    );
    // Normally the per-tick change is the switching term's chatter (2 delta = 0.4 N m)
    // plus the master's own motion. Through the stall it is that plus the smooth
    // deceleration of the hold ramp (peak added jerk ~5.8 |v0| / Tr^2 ~ 30 rad/s^3, times
    // M11 ~ 12 kg m^2 and 1 ms: ~0.35 N m per tick): a ramp in torque, not a step.
    assert!(
        guarded <= 1.5 * normal,
        "watchdog run: {guarded} N m per tick vs {normal} normally"
    );
    // The slave keeps tracking the substituted reference closely.
    assert!(e < 1e-3, "max |e| = {e}");
    // Without the watchdog the stale-to-fresh step is a spike (the test can fail).
    assert!(
        unguarded > 100.0 * normal,
        "raw run: {unguarded} vs {normal}"
    );
}

/// A 1 s stall with the full handover: SMC-DOB while Live/Holding/Resuming, the safe stop
/// while the watchdog says SafeStop, the SMC-DOB reset when it leaves SafeStop. Returns the
/// largest |Δtau| per tick at the two handovers and elsewhere.
fn handover_dtau(follow_arm: bool) -> (f64, f64, f64) {
    use rt_core::safety::{SafeStop, SafeStopGains};
    let (mut ctl, mut state, mut line, mut dog) = exp3_behind_the_watchdog();
    let mut stop = SafeStop::new(
        TwoLinkArm::PAPER,
        SafeStopGains {
            kp_nm_per_rad: Vector::<2>::new(400.0, 100.0),
            kd_nm_s_per_rad: Vector::<2>::new(150.0, 20.0),
            torque_limit_nm: Vector::<2>::new(250.0, 60.0),
        },
    )
    .expect("valid gains");
    let mut prev: Option<Vector<2>> = None;
    let (mut enter, mut leave, mut other) = (0.0f64, 0.0f64, 0.0f64);
    for k in 0..5000 {
        let now_ns = k * PERIOD_NS;
        let t = now_ns as f64 * 1e-9;
        let (delayed, newest) = master_tick(&mut line, now_ns, (2000..3000).contains(&k));
        if follow_arm {
            dog.follow_arm(now_ns, &state);
        }
        let o = dog.update(now_ns, DELAY_NS, newest, &delayed);
        let tau = if o.mode == MasterMode::SafeStop {
            stop.step(&state).tau
        } else {
            if stop.is_engaged() {
                stop.release();
                ctl.reset(&state);
            }
            ctl.step(&state, &o.reference).tau
        };
        assert!(tau.iter().all(|v| v.is_finite()));
        if let Some(p) = prev {
            let d = (tau - p).amax();
            match o.transition.map(|tr| (tr.from, tr.to)) {
                Some((_, MasterMode::SafeStop)) => enter = d,
                Some((MasterMode::SafeStop, _)) => leave = d,
                _ if k >= 500 => other = other.max(d),
                _ => {}
            }
        }
        prev = Some(tau);
        state = advance(&state, &tau, t);
    }
    (enter, leave, other)
}

#[test]
fn the_safe_stop_handover_steps_the_torque_by_about_the_disturbance() {
    let (enter, leave, other) = handover_dtau(true);
    let (_, leave_held, _) = handover_dtau(false);
    eprintln!(
        "|dtau| at SafeStop entry {enter:.3} N m, at exit {leave:.3} N m \
         ({leave_held:.3} N m resuming from the held reference), elsewhere max {other:.3} N m"
    );
    // The SMC-DOB cancels d (|d| <= 1 N m here) with d_hat; the safe stop does not, and
    // the SMC-DOB restarts with d_hat = 0: each handover steps the torque by about |d|
    // plus the switching term, far from a spike.
    assert!(enter < 1.5 && leave < 1.0, "entry {enter}, exit {leave}");
    assert!(other < 1.0, "elsewhere {other}");
    // Resuming from the held reference instead of the arm's state steps it by the
    // safe stop's residual error through Lambda e' (the reason for follow_arm).
    assert!(leave_held > 2.0 * leave, "{leave_held} vs {leave}");
}
