//! When the controller cannot see the arm (blind ticks) and when the arm cannot follow
//! (the following-error stop), in `teleop sim`: the built-in Exp. 3 (paper-sim-smc-dob,
//! SMC-DOB, T = 1 s, 20 s) with a `[faults] plant_state_stall`, under the `non-rt`
//! profile (its 150 ms "plant state lost" threshold lets a 100 ms stall ride through and
//! ends a 300 ms one with the brake), at 1 kHz and 4 kHz.
//!
//! The bounds are issue 24's: after a 100 ms stall at 6 s, `|e|` stays within 2e-3 rad of
//! the fault-free run on each joint (the controller predicts the arm with its nominal
//! model, which here is the true one, and the held `d_hat`; the residual is
//! `M^-1 (d - d_hat) T^2 / 2` with `d` moving by up to `pi x 1 N m/s` over the stall), and
//! within 0.5 s after the stall it is back under twice the fault-free run's max.

mod common;

use common::{arg, scratch, teleop};
use teleop::scenario::{self, Overrides, Scenario};
use teleop::sim;

const STALL_AT_S: f64 = 6.0;

/// The built-in Exp. 3's text, with a `stall_s` plant-state stall at 6 s if given, and
/// `extra` appended.
fn exp3_text(stall_s: Option<f64>, extra: &str) -> String {
    let mut text = scenario::builtin_text("paper-sim-smc-dob")
        .expect("built in")
        .to_string();
    if let Some(d) = stall_s {
        text.push_str(&format!(
            "\n[faults]\nplant_state_stall = {{ start_s = {STALL_AT_S}, duration_s = {d} }}\n"
        ));
    }
    text.push_str(extra);
    text
}

fn stalled(rate_hz: f64, stall_s: Option<f64>, extra: &str) -> Scenario {
    let text = exp3_text(stall_s, extra);
    let overrides = Overrides {
        rate_hz: Some(rate_hz),
        safety_profile: Some(teleop::scenario::ProfileChoice::NonRt),
        ..Overrides::default()
    };
    scenario::parse(&text, "stalled", None, &overrides).expect("valid scenario")
}

fn run(sc: &Scenario) -> (sim::Run, sim::Summary) {
    let run = sim::run(sc, None).expect("runs");
    let summary = sim::summarize(sc, &run);
    (run, summary)
}

#[test]
fn a_100_ms_sensor_stall_is_ridden_through_on_the_prediction_with_the_observer_frozen() {
    for rate_hz in [1000.0, 4000.0] {
        let (free, free_summary) = run(&stalled(rate_hz, None, ""));
        let (hit, summary) = run(&stalled(rate_hz, Some(0.1), ""));
        let period_s = 1.0 / rate_hz;
        let k = |t: f64| (t / period_s).round() as usize;
        let (k_stall, k_back) = (k(STALL_AT_S), k(STALL_AT_S + 0.1));
        let what = format!("{rate_hz} Hz");
        assert!(
            summary.safety.failures().is_empty(),
            "{what}: {:?}",
            summary.safety.failures()
        );
        let blind = &summary.safety.blind;
        assert_eq!(blind.ticks, (k_back - k_stall) as u64, "{what}");
        assert!((blind.longest_ms - 100.0).abs() < 1e-6, "{what}: {blind:?}");
        for j in 0..2 {
            let (e_free, e_hit) = (&free.record.e_rad[j], &hit.record.e_rad[j]);
            let worst_added = e_free
                .iter()
                .zip(e_hit)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            assert!(
                worst_added <= 2e-3,
                "{what}, joint {}: the stall added {worst_added} rad",
                j + 1
            );
            let free_max = free_summary.tracking_max_rad[j];
            let back = k(STALL_AT_S + 0.1 + 0.5);
            let late = e_hit[back..].iter().map(|e| e.abs()).fold(0.0, f64::max);
            assert!(
                late <= 2.0 * free_max,
                "{what}, joint {}: 0.5 s after the stall |e| {late} > 2 x {free_max}",
                j + 1
            );
            // d_hat is held, bit for bit, over every blind tick, from the last measured one.
            let d_hat = &hit.record.d_hat_nm[j];
            let held = d_hat[k_stall - 1];
            assert!(
                d_hat[k_stall..k_back].iter().all(|d| *d == held),
                "{what}, joint {}: d_hat moved while blind",
                j + 1
            );
            // and it resumes from there without a jump (the observer re-anchored on it;
            // one observer step is < 0.03 N m here).
            let jump = (d_hat[k_back] - held).abs();
            assert!(
                jump < 1e-9,
                "{what}, joint {}: d_hat jumped by {jump}",
                j + 1
            );
        }
    }
}

#[test]
fn a_300_ms_sensor_stall_ends_in_the_brake_request_and_the_run_fails_naming_it() {
    let dir = scratch("sim-blind-300");
    let toml = dir.join("stall.toml");
    std::fs::write(&toml, exp3_text(Some(0.3), "")).expect("writes");
    let out = teleop(&[
        "sim",
        "--scenario",
        arg(&toml),
        "--safety-profile",
        "non-rt",
    ]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(1), "{stdout}");
    let first: Vec<&str> = stdout.lines().take(2).collect();
    assert!(first[0].starts_with("teleop sim: FAILED"), "{stdout}");
    // 150 ms of the non-rt profile after the last state at 5.999 s.
    assert!(
        first[1].contains("plant state lost: brake requested at 6.149"),
        "{stdout}"
    );
}

#[test]
fn an_arm_that_cannot_hold_itself_is_stopped_on_its_following_error_at_the_right_tick() {
    // 5 N m on joint 2 against the ~24 N m gravity needs at rest: it falls from tick 0.
    let limits = "\n[limits]\ntorque_nm = [30.0, 5.0]\n";
    for rate_hz in [1000.0, 4000.0] {
        let sc = stalled(rate_hz, None, limits);
        let (hit, summary) = run(&sc);
        let window = sc.safety.following_error.window_rad;
        let time_ns = sc.safety.following_error.time_ns;
        // The first tick beyond the window on any joint, and the first one at least the
        // time-out after it that is still beyond (the arm keeps falling: every tick is).
        let period_ns = sc.run.period_ns;
        let beyond = |k: usize| (0..2).any(|j| hit.record.e_rad[j][k].abs() > window[j]);
        let first = (0..hit.record.e_rad[0].len())
            .find(|&k| beyond(k))
            .expect("it falls");
        let trip = first + usize::try_from(time_ns / period_ns).expect("periods");
        let stop = summary
            .safety
            .following_error
            .stop
            .clone()
            .expect("a following-error stop");
        let t = |k: usize| k as f64 * period_ns as f64 * 1e-9;
        assert!(
            (stop.since_s - t(first)).abs() < 1e-9,
            "{rate_hz}: {stop:?}"
        );
        assert!((stop.t_s - t(trip)).abs() < 1e-9, "{rate_hz}: {stop:?}");
        let first_stop = summary.safety.first_stop.clone().expect("stopped");
        assert_eq!(first_stop.mode, "safe_stop_following_error");
        assert!((first_stop.t_s - t(trip)).abs() < 1e-9);
        // From the trip on, the trace is in the safe stop (mode 9) to the end.
        assert!(hit.record.mode[trip..].iter().all(|&m| m == 9), "{rate_hz}");
    }
    // The command line: exit 1, the joint named in the first lines.
    let dir = scratch("sim-following-error");
    let toml = dir.join("weak.toml");
    std::fs::write(&toml, exp3_text(None, limits)).expect("writes");
    let out = teleop(&["sim", "--scenario", arg(&toml)]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(1), "{stdout}");
    let head: String = stdout.lines().take(2).collect::<Vec<_>>().join("\n");
    assert!(head.contains("FAILED"), "{head}");
    assert!(head.contains("following error on joint"), "{head}");
}

#[test]
fn no_builtin_scenario_trips_its_following_error_without_a_fault() {
    let dir = scratch("sim-following-error-builtins");
    for name in scenario::builtin_names() {
        for rate in ["1000", "4000"] {
            let json = dir.join(format!("{name}-{rate}.json"));
            let out = teleop(&[
                "sim",
                "--scenario",
                name,
                "--rate-hz",
                rate,
                "--json",
                arg(&json),
            ]);
            let stdout = String::from_utf8_lossy(&out.stdout);
            assert_eq!(out.status.code(), Some(0), "{name} at {rate} Hz: {stdout}");
            assert!(stdout.starts_with("teleop sim: ok"), "{stdout}");
            let v = common::read_json(&json);
            let fe = &v["safety"]["following_error"];
            let (max, window) = (fe["max_rad"].as_array(), fe["window_rad"].as_array());
            let (max, window) = (max.expect("max_rad"), window.expect("window_rad"));
            assert_eq!(max.len(), window.len());
            for (m, w) in max.iter().zip(window) {
                let (m, w) = (m.as_f64().expect("a number"), w.as_f64().expect("a number"));
                assert!(m > 0.0 && m < w, "{name} at {rate} Hz: {fe}");
            }
            assert!(fe["stop"].is_null() && v["safety"]["first_stop"].is_null());
        }
    }
}
