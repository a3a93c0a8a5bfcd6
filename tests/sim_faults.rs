//! Fault injection on the simulator (`[faults]`), asserted from the trace: the torque is
//! finite and within `[limits] torque_nm` at every tick, and each fault ends in the safe
//! behaviour of docs/safety.md within its deadline.
//!
//! All runs: the built-in Exp. 3 (SMC-DOB, 1 kHz, constant T = 1 s), 8 s, the default
//! `[safety]` (hold 50 ms, stop 500 ms, ramp 200 ms, blend >= 200 ms) but with
//! `plant_missed_periods = 3` (what a tuned PREEMPT_RT PC would use; the default is 50 ms
//! worth of periods), `torque_nm = 2000` (above the one-tick ~1.3 kN m start-up spike).

use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};

use teleop::scenario::{self, Overrides, Scenario};
use teleop::sim::{self, Summary};
use teleop::trace::TraceWriter;

const PERIOD_S: f64 = 1e-3;
const DELAY_S: f64 = 1.0;
const HOLD_S: f64 = 0.05;
const STOP_S: f64 = 0.5;
const TORQUE_LIMIT_NM: f64 = 2000.0;
const LIMITS: &str = "\n[limits]\nq_min_rad = [-3.2, -3.2]\nq_max_rad = [3.2, 3.2]\ntorque_nm = [2000.0, 2000.0]\n\
                      [safety]\nplant_missed_periods = 3\n";

/// The mode codes of `rt_core::pipeline::SlaveMode::code`.
const LIVE: u8 = 1;
const HOLDING: u8 = 2;
const RESUMING: u8 = 3;
const SAFE_STOP_MASTER: u8 = 4;
const PLANT_LOST: u8 = 7;

struct Trace {
    t: Vec<f64>,
    q_s: [Vec<f64>; 2],
    tau: [Vec<f64>; 2],
    mode: Vec<u8>,
    brake: Vec<bool>,
}

fn scenario_with(faults: &str, duration_s: f64) -> Scenario {
    let text = format!(
        "{}{LIMITS}\n[faults]\n{faults}\n",
        scenario::builtin_text("paper-sim-smc-dob").expect("built-in")
    );
    let o = Overrides {
        duration_s: Some(duration_s),
        ..Overrides::simulated()
    };
    scenario::parse(&text, "fault-test", None, &o).expect("valid fault scenario")
}

/// Runs `faults` on the built-in Exp. 3 for `duration_s`; the trace and the summary. Every
/// run's torque is checked to be finite and within the limit at every tick.
fn run(tag: &str, faults: &str, duration_s: f64) -> (Trace, Summary) {
    let sc = scenario_with(faults, duration_s);
    static RUNS: AtomicUsize = AtomicUsize::new(0);
    let n = RUNS.fetch_add(1, Ordering::Relaxed);
    let path: PathBuf = std::env::temp_dir().join(format!(
        "teleop-faults-{}-{tag}-{n}.csv",
        std::process::id()
    ));
    let mut w = TraceWriter::create_with_mode(&path, 2, true, true).expect("temp dir writable");
    let run = sim::run(&sc, Some(&mut w)).expect("starts");
    assert!(run.failure.is_none(), "{tag}: {:?}", run.failure);
    w.finish().expect("trace finished");
    let summary = sim::summarize(&sc, &run);
    let text = std::fs::read_to_string(&path).expect("trace");
    std::fs::remove_file(&path).expect("cleanup");
    let trace = parse_trace(&text);
    assert_torque_safe(tag, &trace);
    (trace, summary)
}

fn parse_trace(text: &str) -> Trace {
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    let col = |name: &str| {
        header
            .iter()
            .position(|h| *h == name)
            .unwrap_or_else(|| panic!("no column {name}"))
    };
    assert_eq!(
        &header[..3],
        ["t", "q_s_1", "q_s_2"],
        "standard columns first"
    );
    assert_eq!(&header[header.len() - 2..], ["mode", "brake"]);
    let (it, iq1, iq2, it1, it2, im, ib) = (
        col("t"),
        col("q_s_1"),
        col("q_s_2"),
        col("tau_1"),
        col("tau_2"),
        col("mode"),
        col("brake"),
    );
    let mut tr = Trace {
        t: vec![],
        q_s: [vec![], vec![]],
        tau: [vec![], vec![]],
        mode: vec![],
        brake: vec![],
    };
    for line in lines {
        let v: Vec<&str> = line.split(',').collect();
        let f = |i: usize| v[i].parse::<f64>().expect("number");
        tr.t.push(f(it));
        tr.q_s[0].push(f(iq1));
        tr.q_s[1].push(f(iq2));
        tr.tau[0].push(f(it1));
        tr.tau[1].push(f(it2));
        tr.mode.push(v[im].parse().expect("mode code"));
        tr.brake.push(v[ib] == "1");
    }
    tr
}

/// Every tick: finite and within the limit.
fn assert_torque_safe(tag: &str, tr: &Trace) {
    for j in 0..2 {
        for (k, tau) in tr.tau[j].iter().enumerate() {
            assert!(
                tau.is_finite() && tau.abs() <= TORQUE_LIMIT_NM,
                "{tag}: tau_{} = {tau} at t = {}",
                j + 1,
                tr.t[k]
            );
        }
    }
}

/// Max |tau_k - tau_{k-1}| over both joints for ticks with `t` in `[from_s, to_s)`.
fn max_dtau(tr: &Trace, from_s: f64, to_s: f64) -> f64 {
    let mut m: f64 = 0.0;
    for k in 1..tr.t.len() {
        if tr.t[k] >= from_s && tr.t[k] < to_s {
            for j in 0..2 {
                m = m.max((tr.tau[j][k] - tr.tau[j][k - 1]).abs());
            }
        }
    }
    m
}

/// The torque of the fault run `tr` changes per tick by at most `factor` times what it
/// does in the fault-free run `base`, from [`FROM_S`] to the end of the [`COMPARED_S`] runs.
fn assert_no_torque_spike(tag: &str, base: &Trace, tr: &Trace, factor: f64) {
    let (normal_dtau, fault_dtau) = (
        max_dtau(base, FROM_S, COMPARED_S),
        max_dtau(tr, FROM_S, COMPARED_S),
    );
    eprintln!(
        "{tag}: max |dtau| per tick from {FROM_S} s {fault_dtau:.4} N m, {normal_dtau:.4} N m without the fault"
    );
    assert!(
        fault_dtau <= factor * normal_dtau,
        "{tag}: {fault_dtau} vs normal {normal_dtau}"
    );
}

fn first_tick(tr: &Trace, from_s: f64, mode: u8) -> Option<usize> {
    (0..tr.t.len()).find(|&k| tr.t[k] >= from_s && tr.mode[k] == mode)
}

/// The start-up spike is at t = T = 1 s; compare from 1.5 s on.
const FROM_S: f64 = 1.5;

/// The length of [`normal`] and of the runs compared with it, s.
const COMPARED_S: f64 = 8.0;

/// `faults` for [`COMPARED_S`], tick by tick comparable with [`normal`].
fn faulted(tag: &str, faults: &str) -> (Trace, Summary) {
    run(tag, faults, COMPARED_S)
}

/// No fault.
fn normal() -> (Trace, Summary) {
    faulted("normal", "")
}

/// After the hold that starts at tick `hold`, `tr` resumes: Resuming first at `at_s` (to
/// within 1.5 periods), then Live from the first Live tick after it to the end, and never
/// the master's safe stop. The ticks of Resuming and of that Live.
fn assert_resumes_at(tr: &Trace, hold: usize, at_s: f64) -> (usize, usize) {
    let resume = first_tick(tr, tr.t[hold], RESUMING).expect("resumes");
    assert!(
        (tr.t[resume] - at_s).abs() < 1.5 * PERIOD_S,
        "Resuming at {} s, expected {at_s} s",
        tr.t[resume]
    );
    let live = first_tick(tr, tr.t[resume], LIVE).expect("back to live");
    assert!(tr.mode[live..].iter().all(|&m| m == LIVE));
    assert!(!tr.mode.contains(&SAFE_STOP_MASTER));
    (resume, live)
}

#[test]
fn no_fault_run_is_live_throughout_and_within_limits() {
    let (tr, s) = normal();
    assert!(tr.mode.iter().all(|&m| m == LIVE));
    assert!(tr.brake.iter().all(|&b| !b));
    assert_eq!(s.safety.master_rejected, 0);
    assert_eq!(s.safety.master_accepted, 8000);
}

#[test]
fn master_stall_of_200_ms_holds_in_time_and_resumes_without_a_torque_spike() {
    let (base, _) = normal();
    let (tr, _) = faulted(
        "stall200",
        "master_stall = { start_s = 3.0, duration_s = 0.2 }",
    );
    // Last sample sent at 2.999 s: Holding at the first tick with now - T - 2.999 > hold.
    let deadline = 2.999 + DELAY_S + HOLD_S + PERIOD_S;
    let hold = first_tick(&tr, 0.0, HOLDING).expect("holds");
    assert!(
        tr.t[hold] <= deadline + 1e-9 && tr.t[hold] > 2.999 + DELAY_S + HOLD_S - 1e-9,
        "Holding at {} s, deadline {deadline} s",
        tr.t[hold]
    );
    assert!(tr.mode[..hold].iter().all(|&m| m == LIVE));
    // The first post-stall sample (3.2 s) reaches the view at 4.2 s: Resuming, then Live.
    assert_resumes_at(&tr, hold, 3.2 + DELAY_S);
    assert_no_torque_spike("stall200", &base, &tr, 3.0);
}

#[test]
fn long_master_stall_ends_in_safe_stop_in_time_with_the_arm_held() {
    let (tr, s) = faulted(
        "stall2s",
        "master_stall = { start_s = 3.0, duration_s = 10.0 }",
    );
    let hold = first_tick(&tr, 0.0, HOLDING).expect("holds");
    let stop = first_tick(&tr, 0.0, SAFE_STOP_MASTER).expect("safe stop");
    let waited = tr.t[stop] - tr.t[hold];
    assert!(
        (STOP_S - 1e-9..=STOP_S + PERIOD_S + 1e-9).contains(&waited),
        "SafeStop {waited} s after Holding"
    );
    assert!(tr.mode[stop..].iter().all(|&m| m == SAFE_STOP_MASTER));
    assert!(s.safety.safe_stop_ticks > 0);
    // Held: the 1 N m disturbance (eq. 46, t < 10 s) still moves the arm against
    // Kp = 400 N m/rad, by about 1 / 400 = 2.5 mrad each way. Over the last second the
    // arm travels less than 10 mrad and its peak speed is under a tenth of its peak
    // speed in the second before the stall.
    let n = tr.t.len();
    let speed = |q: &[f64], k: usize| (q[k] - q[k - 1]).abs() / PERIOD_S;
    let before = first_tick(&tr, 2.0, LIVE).expect("live at 2 s");
    for j in 0..2 {
        let q = &tr.q_s[j];
        let span = q[n - 1000..]
            .iter()
            .fold((f64::MAX, f64::MIN), |(lo, hi), &x| (lo.min(x), hi.max(x)));
        let moving = (before..before + 1000)
            .map(|k| speed(q, k))
            .fold(0.0, f64::max);
        let held = (n - 1000..n).map(|k| speed(q, k)).fold(0.0, f64::max);
        eprintln!(
            "joint {}: travel over the last second {:.2e} rad, peak speed {held:.2e} rad/s (moving: {moving:.2e})",
            j + 1,
            span.1 - span.0
        );
        assert!(span.1 - span.0 < 1e-2, "joint {}: {:?}", j + 1, span);
        assert!(held < 0.1 * moving, "joint {}: {held} vs {moving}", j + 1);
    }
}

#[test]
fn nan_and_out_of_range_master_samples_are_rejected_counted_and_never_reach_the_torque() {
    let (base, _) = normal();
    let (tr, s) = faulted(
        "bad",
        "nan_master_ticks = [2500, 2501, 4000]\nout_of_range_master_ticks = [3000, 5000, 5001]",
    );
    let by = &s.safety.master_rejected_by_reason;
    assert_eq!(by.get("non_finite"), Some(&3), "{by:?}");
    assert_eq!(by.get("position_out_of_range"), Some(&3), "{by:?}");
    assert_eq!(s.safety.master_rejected, 6);
    assert_eq!(s.safety.master_accepted, 8000 - 6);
    // A missing sample is bridged by the one before (carried forward one period): the
    // run stays Live and the torque stays as smooth as without the fault.
    assert!(tr.mode.iter().all(|&m| m == LIVE));
    assert_no_torque_spike("bad", &base, &tr, 1.5);
}

#[test]
fn delay_spike_beyond_the_hold_timeout_holds_then_resumes() {
    let (base, _) = normal();
    let (tr, _) = faulted(
        "spike",
        "delay_spike = { start_s = 3.0, duration_s = 0.1, delay_s = 1.3 }",
    );
    let hold = first_tick(&tr, 0.0, HOLDING).expect("holds");
    // The last on-time sample was sent at 2.999 s.
    assert!(tr.t[hold] <= 2.999 + DELAY_S + HOLD_S + PERIOD_S + 1e-9);
    let modes: Vec<(f64, u8)> = (1..tr.t.len())
        .filter(|&k| tr.mode[k] != tr.mode[k - 1])
        .map(|k| (tr.t[k], tr.mode[k]))
        .collect();
    eprintln!("delay spike mode changes: {modes:?}");
    // Samples of [3.0, 3.1) arrive 1.3 s after sending, the later ones queue behind: the
    // backlog is through at 3.099 + 1.3 s, and the view is fresh again from then on.
    let (resume, live) = assert_resumes_at(&tr, hold, 3.099 + 1.3);
    eprintln!(
        "delay spike: Holding {} s, Resuming {} s, Live {} s",
        tr.t[hold], tr.t[resume], tr.t[live]
    );
    assert_no_torque_spike("spike", &base, &tr, 3.0);
}

#[test]
fn ten_percent_master_loss_still_tracks_and_is_counted() {
    let (_, base) = normal();
    let (_, s) = faulted("loss", "master_loss_rate = 0.1\nseed = 7");
    let lost = 8000 - s.safety.master_accepted;
    eprintln!(
        "lost {lost} of 8000; tracking RMS {:?} vs {:?} rad without loss",
        s.tracking_rms_rad, base.tracking_rms_rad
    );
    assert!((600..=1000).contains(&lost), "lost {lost}");
    assert_eq!(s.safety.master_rejected, 0, "losses are not rejections");
    for j in 0..2 {
        assert!(
            s.tracking_rms_rad[j] < 1.5 * base.tracking_rms_rad[j] + 1e-4,
            "joint {}: {} vs {}",
            j + 1,
            s.tracking_rms_rad[j],
            base.tracking_rms_rad[j]
        );
    }
}

#[test]
fn plant_state_stall_stops_commanding_within_n_periods_and_requests_the_brake() {
    let (tr, s) = run(
        "plant",
        "plant_state_stall = { start_s = 3.0, duration_s = 0.5 }",
        5.0,
    );
    let lost = first_tick(&tr, 0.0, PLANT_LOST).expect("stops");
    // The last state is of tick 2999; 3 missed periods: Stop at tick 3002.
    assert_eq!(lost, 3002, "stopped at t = {}", tr.t[lost]);
    assert!(tr.mode[..lost].iter().all(|&m| m == LIVE));
    // Latched: tau = 0 with the brake request from then on, also after the stall.
    for k in lost..tr.t.len() {
        assert_eq!(tr.mode[k], PLANT_LOST);
        assert!(tr.brake[k]);
        assert_eq!((tr.tau[0][k], tr.tau[1][k]), (0.0, 0.0));
    }
    assert!(tr.brake[..lost].iter().all(|&b| !b));
    assert_eq!(s.safety.brake_ticks as usize, tr.t.len() - lost);
    assert_eq!(s.safety.blind.ticks, 2);
}

#[test]
fn fault_injection_is_deterministic() {
    let faults = "master_loss_rate = 0.1\nseed = 3\nnan_master_ticks = [2000]\ndelay_spike = { start_s = 3.0, duration_s = 0.1, delay_s = 1.3 }";
    let (a, sa) = run("det-a", faults, 5.0);
    let (b, sb) = run("det-b", faults, 5.0);
    assert_eq!(a.tau, b.tau);
    assert_eq!(a.mode, b.mode);
    assert_eq!(sa, sb);
    let (c, _) = run("det-c", &faults.replace("seed = 3", "seed = 4"), 5.0);
    assert_ne!(a.tau, c.tau, "another seed loses other samples");
}
