//! Faults injected inside the real streams of `teleop run` (the processes honour the
//! scenario's `[faults]` section and the hidden `--fault ROLE:nan@S|range@S`): NaN and
//! out-of-range samples in the master commands, the slave states, the torque commands and
//! the force feedback are rejected and counted by the receiving side; a delay spike beyond
//! the hold timeout is held and resumed; 10 % sample loss is tolerated. Each asserts,
//! from the traces: torque finite and within its limit at every tick, no panic, the run's
//! exit code, and nothing left behind. Rejections are compared with what the sender
//! reports it injected (`injected` in its results: corrupted samples actually sent), not
//! with a fixed number that a skipped period can change.

mod faults_support;
mod run_support;

use faults_support::{Csv, assert_torques_finite_and_limited, command, scenario_file};
use run_support::{TestRun, finish_clean, read_json, wait_for_children};

/// `rt_core::pipeline::SlaveMode::code`.
const LIVE: f64 = 1.0;
const HOLDING: f64 = 2.0;
const RESUMING: f64 = 3.0;
const SAFE_STOP_MASTER: f64 = 4.0;

/// Runs `teleop run` for `duration` s with `extra` scenario text and arguments; asserts
/// it exits `code`, nothing panicked, nothing is left; returns the results directory.
fn run(t: &TestRun, extra_toml: &str, args: &[&str], duration: &str, code: i32) -> String {
    let sc = scenario_file(t, extra_toml);
    let mut all = vec!["--duration", duration];
    all.extend_from_slice(args);
    let child = command(t, &sc, &all).spawn().expect("spawn");
    let kids = wait_for_children(&child);
    let (stdout, stderr) = finish_clean(t, child, &kids, code);
    format!("{stdout}{stderr}")
}

/// `(nan, out_of_range)` that `role` reports it injected into `stream`.
fn injected(dir: &std::path::Path, role: &str, stream: &str) -> (u64, u64) {
    let r = read_json(&dir.join(format!("{role}.json")));
    let rec = r["injected"]
        .as_array()
        .expect("injected")
        .iter()
        .find(|i| i["stream"] == stream)
        .unwrap_or_else(|| panic!("{role} reports no {stream}: {r}"))
        .clone();
    (
        rec["nan"].as_u64().expect("count"),
        rec["out_of_range"].as_u64().expect("count"),
    )
}

fn count(v: &serde_json::Value) -> u64 {
    v.as_u64().unwrap_or(0)
}

#[test]
fn nan_and_out_of_range_master_commands_are_rejected_by_the_controller() {
    let t = TestRun::new("inj-master");
    // Scenario faults: 2 NaN and 2 out-of-range master samples; plus the hidden flag: 2
    // (`CORRUPT_TICKS`) NaN samples at 1.5 s.
    run(
        &t,
        "[faults]\nnan_master_ticks = [500, 501]\nout_of_range_master_ticks = [700, 701]\n",
        &["--fault", "master:nan@1.5"],
        "2.5",
        0,
    );
    let dir = t.path("out");
    assert_torques_finite_and_limited(&dir);
    let (nan, range) = injected(&dir, "master", "master_cmd");
    // At most 4 NaN and 2 out of range were asked for; a tick the master skipped sends
    // none. Most of them must have gone out, or the test shows nothing.
    assert!(
        (3..=4).contains(&nan) && (1..=2).contains(&range),
        "{nan} {range}"
    );
    let c = read_json(&dir.join("controller.json"));
    let s = &c["safety"];
    assert_eq!(
        count(&s["master_rejected_by_reason"]["non_finite"]),
        nan,
        "{s}"
    );
    assert_eq!(
        count(&s["master_rejected_by_reason"]["position_out_of_range"]),
        range,
        "{s}"
    );
    assert_eq!(s["safe_stop_ticks"], 0, "{s}");
}

/// The corrupted states (`--fault plant:KIND@1.0`: ticks 1000 and 1001 of the 1 kHz
/// scenario, `teleop::process::CORRUPT_TICKS`) that the controller read: the distinct
/// `state_seq` of its rows in that window. The controller reads only the newest state
/// each tick, so a corrupted state that a newer one overtook (the controller's cycle was
/// late, or skipped) is never read, and never checked.
fn corrupted_states_read(dir: &std::path::Path) -> u64 {
    let first = 1000.0;
    let last = first + teleop::process::CORRUPT_TICKS as f64 - 1.0;
    let mut read: Vec<f64> = Csv::read(&dir.join("controller.csv"))
        .column("state_seq")
        .into_iter()
        .filter(|seq| (first..=last).contains(seq))
        .collect();
    read.dedup();
    read.len() as u64
}

/// Corrupted slave states `fault` (`plant:nan@1.0` or `plant:range@1.0`) are rejected by
/// the controller's guard for `reason`, exactly as many as it read, and never reach a
/// torque. The guard is what this studies, not the host's timing: a run in which the
/// controller read none of them (its cycle late or skipped over those ticks, as on a
/// loaded VM) did not exercise it, and is made again, up to four attempts.
fn corrupted_states_are_rejected(tag: &str, fault: &str, reason: &str) {
    for attempt in 1..=4 {
        let t = TestRun::new(&format!("{tag}-{attempt}"));
        run(&t, "", &["--fault", fault], "2", 0);
        let dir = t.path("out");
        assert_torques_finite_and_limited(&dir);
        let (nan, range) = injected(&dir, "plant", "slave_state");
        let sent = if reason == "non_finite" { nan } else { range };
        assert!(
            (1..=2).contains(&sent),
            "{tag}: {sent} corrupted states sent"
        );
        let c = read_json(&dir.join("controller.json"));
        let s = &c["safety"];
        let rejected = count(&s["states_rejected_by_reason"][reason]);
        let read = corrupted_states_read(&dir);
        assert_eq!(
            rejected, read,
            "{tag}: rejected {rejected}, read {read}: {s}"
        );
        // Missing states are bridged by the model's prediction (the plant watchdog stops
        // commanding only after `[safety] plant_missed_periods`): no brake.
        assert_eq!(s["brake_ticks"], 0, "{s}");
        if read > 0 {
            return;
        }
        eprintln!(
            "{tag}: attempt {attempt}: the controller read none of the {sent} corrupted states"
        );
    }
    panic!("{tag}: in four runs the controller never read a corrupted state");
}

#[test]
fn nan_and_out_of_range_slave_states_are_rejected_by_the_controller() {
    corrupted_states_are_rejected("inj-state", "plant:nan@1.0", "non_finite");
    corrupted_states_are_rejected(
        "inj-state-range",
        "plant:range@1.0",
        "position_out_of_range",
    );
}

#[test]
fn nan_and_out_of_range_torques_and_feedback_are_rejected_by_plant_and_master() {
    for (tag, fault, reason) in [
        ("inj-tau-nan", "controller:nan@1.0", "non_finite"),
        (
            "inj-tau-range",
            "controller:range@1.0",
            "torque_out_of_range",
        ),
    ] {
        let t = TestRun::new(tag);
        run(&t, "", &["--fault", fault], "2", 0);
        let dir = t.path("out");
        // The plant applied only guarded torques (its trace), the controller's CSV holds
        // the sanitized ones; the corrupted ones existed only on the wire.
        assert_torques_finite_and_limited(&dir);
        let p = read_json(&dir.join("plant.json"));
        let (nan, range) = injected(&dir, "controller", "torque_cmd");
        let sent = nan + range;
        assert!(
            (1..=2).contains(&sent),
            "{tag}: {sent} corrupted torques sent"
        );
        assert_eq!(
            count(&p["torque_rejected"]["by_reason"][reason]),
            sent,
            "{tag}: {p}"
        );
        assert!(
            p["brake"]["engaged_at_tick"].is_null(),
            "{tag}: braked: {}",
            p["brake"]
        );
        let m = read_json(&dir.join("master.json"));
        let want = if reason == "non_finite" {
            "non_finite"
        } else {
            "force_out_of_range"
        };
        let (nan, range) = injected(&dir, "controller", "force_feedback");
        assert_eq!(
            count(&m["feedback_rejected"]["by_reason"][want]),
            nan + range,
            "{tag}: {m}"
        );
    }
}

#[test]
fn a_delay_spike_beyond_the_hold_timeout_is_held_and_resumed() {
    let t = TestRun::new("inj-spike");
    // Samples sent in [0.5, 0.6) s take 1.3 s to arrive (T = 1 s, hold timeout 50 ms),
    // and the later ones queue behind them (FIFO): the backlog of about 1300 samples is
    // released as one burst at 1.8 s, which the subscriber's buffer (2048) holds, so
    // nothing is lost and the run completes.
    run(
        &t,
        "[faults]\ndelay_spike = { start_s = 0.5, duration_s = 0.1, delay_s = 1.3 }\n",
        &[],
        "3.5",
        0,
    );
    let dir = t.path("out");
    assert_torques_finite_and_limited(&dir);
    let ctl = Csv::read(&dir.join("controller.csv"));
    let (k, mode) = (ctl.column("k"), ctl.column("mode"));
    let hold = mode
        .iter()
        .position(|m| *m == HOLDING)
        .expect("the spike is held");
    // The view reaches the spike at 0.5 s + T = 1.5 s; Holding 50 ms later.
    assert!(
        (1540.0..=1600.0).contains(&k[hold]),
        "Holding at tick {}",
        k[hold]
    );
    // Resuming once the backlog is through (Live about 3.6 s after the spike's start in
    // `teleop sim`, after this run's end).
    let resumed = mode[hold..].iter().position(|m| *m == RESUMING);
    assert!(resumed.is_some(), "never resumed");
    assert!(
        [LIVE, RESUMING].contains(&mode[mode.len() - 1]),
        "ends in mode {}",
        mode[mode.len() - 1]
    );
    // The burst brings the view back 250 ms into the hold, before the 500 ms stop
    // timeout: no safe stop, and not a sample lost.
    assert!(
        !mode.contains(&SAFE_STOP_MASTER),
        "safe stop at tick {:?}",
        mode.iter()
            .position(|m| *m == SAFE_STOP_MASTER)
            .map(|i| k[i])
    );
    let c = read_json(&dir.join("controller.json"));
    assert_eq!(c["streams_in"][0]["stream"], "master_cmd");
    assert_eq!(c["streams_in"][0]["lost"], 0, "{}", c["streams_in"][0]);
}

#[test]
fn ten_percent_master_sample_loss_is_tolerated() {
    let t = TestRun::new("inj-loss");
    run(
        &t,
        "[faults]\nmaster_loss_rate = 0.1\nseed = 7\n",
        &[],
        "2",
        0,
    );
    let dir = t.path("out");
    assert_torques_finite_and_limited(&dir);
    let m = read_json(&dir.join("master.json"));
    let not_sent = m["injected_not_sent"].as_u64().expect("count");
    // 10 % of 2000 samples, within 4.5 standard deviations (sqrt(2000 * 0.09) = 13.4).
    assert!((140..=260).contains(&not_sent), "not sent {not_sent}");
    let c = read_json(&dir.join("controller.json"));
    // Not sent is not lost in transport: the master's sequence has the gaps, the
    // publisher's sent index does not.
    assert!(c["master_seq"]["gaps"].as_u64().expect("count") >= not_sent);
    let master_cmd = &c["streams_in"][0];
    assert_eq!(master_cmd["stream"], "master_cmd");
    assert_eq!(master_cmd["lost"], 0, "{master_cmd}");
    let s = &c["safety"];
    assert_eq!(s["safe_stop_ticks"], 0, "{s}");
    assert_eq!(s["master_rejected"], 0, "{s}");
    // One sample missing is carried forward one period, not held.
    let mode = Csv::read(&dir.join("controller.csv")).column("mode");
    assert!(
        !mode.contains(&HOLDING),
        "a 10 % loss made the controller hold"
    );
}

#[test]
fn a_sensor_dropout_withholds_the_states_of_its_window_while_the_arm_moves_on() {
    let t = TestRun::new("inj-dropout");
    // 100 ms without plant states at 2 s (the arm moving, after the start-up at T = 1 s).
    // The controller's plant-state threshold is set past it (200 ms), as the non-rt
    // profile's 150 ms is: it rides the dropout out on its blind-tick prediction. Not
    // asserted here: how well it tracks through it (tests/sim_blind.rs, and
    // docs/measure/blind.py for the deployed runs); the run's exit code either way names
    // no fault of the plant's.
    let sc = scenario_file(
        &t,
        "[safety]\nplant_missed_periods = 200\n\n\
         [faults]\nplant_state_stall = { start_s = 2.0, duration_s = 0.1 }\n",
    );
    let child = command(&t, &sc, &["--duration", "3"])
        .spawn()
        .expect("spawn");
    let kids = wait_for_children(&child);
    let (out, stdout, stderr) = run_support::finish(child);
    let code = out.status.code();
    eprintln!("teleop run exited {code:?}");
    assert!(matches!(code, Some(0 | 1)), "{stdout}\n{stderr}");
    run_support::assert_no_panic(&stderr);
    run_support::assert_gone(&kids, &t.instance);
    t.assert_no_shm_left();
    let dir = t.path("out");
    assert_torques_finite_and_limited(&dir);

    // The plant's record of the dropout: the 100 ticks [2000, 2100), none published.
    let p = read_json(&dir.join("plant.json"));
    let stall = &p["state_stall"];
    assert_eq!(stall["first_tick"], 2000, "{stall}");
    assert_eq!(stall["last_tick"], 2099, "{stall}");
    assert_eq!(stall["not_sent"], 100, "{stall}");
    assert!(p["brake"]["engaged_at_tick"].is_null(), "{}", p["brake"]);
    let sent = p["streams_out"][0]["sent"].as_u64().expect("sent");
    assert!(
        sent + 100 <= 3000,
        "{sent} states sent besides the 100 withheld"
    );

    // No state of the window reached the controller: its cycles there used state 1999
    // or older, and each counted a missed state; after the window it has new ones.
    let ctl = Csv::read(&dir.join("controller.csv"));
    let (k, seq) = (ctl.column("k"), ctl.column("state_seq"));
    let in_window: Vec<usize> = (0..k.len())
        .filter(|&i| (2000.0..2100.0).contains(&k[i]))
        .collect();
    assert!(
        in_window.len() >= 50,
        "{} controller rows in the window",
        in_window.len()
    );
    for &i in &in_window {
        assert!(seq[i] <= 1999.0, "cycle {} used state {}", k[i], seq[i]);
    }
    assert!(
        (0..k.len()).any(|i| k[i] >= 2100.0 && seq[i] >= 2100.0),
        "no state after the window reached the controller"
    );
    let c = read_json(&dir.join("controller.json"));
    let missed = c["safety"]["states_missed"].as_u64().expect("count");
    assert!(missed >= in_window.len() as u64, "{}", c["safety"]);
    // Every cycle of the window was a blind tick, commanded from the model's prediction,
    // and the controller knows how long it did not see the arm (>= the 100 ms window,
    // less the ticks the host may have skipped at its edges).
    let blind = &c["safety"]["blind"];
    assert!(
        blind["ticks"].as_u64().expect("count") >= in_window.len() as u64,
        "{blind}"
    );
    assert!(blind["longest_ms"].as_f64().expect("ms") >= 90.0, "{blind}");
    assert!(c["stale_states"].as_u64().expect("count") >= in_window.len() as u64);

    // The arm moved on: plant.csv has every tick, each integrated from the one before
    // (the position's change is the integral of its velocity), each with the command
    // due at it, none answering a state of the window (the controller never saw one).
    let plant = Csv::read(&dir.join("plant.csv"));
    let pk = plant.column("k");
    assert_eq!(pk.len(), 3000, "plant.csv rows");
    assert!(pk.iter().enumerate().all(|(i, k)| *k == i as f64));
    let (tau_seq, on_time) = (plant.column("tau_seq"), plant.column("on_time"));
    for (i, on) in on_time.iter().enumerate().take(2100).skip(2000) {
        assert_eq!(
            *on, 0.0,
            "tick {i}: a torque answering its unpublished state"
        );
    }
    assert!(
        (0..3000).all(|i| tau_seq[i].is_nan() || tau_seq[i] <= i as f64),
        "a tick applied a command computed after it"
    );
    let own = (2000..2100).filter(|&i| tau_seq[i] == i as f64).count();
    assert!(
        own >= 50,
        "only {own} window ticks applied their own tick's command"
    );
    for j in ["1", "2"] {
        let q = plant.column(&format!("q_s_{j}"));
        let qd = plant.column(&format!("qd_s_{j}"));
        let travel = q[2100] - q[2000];
        let integral: f64 = (2000..2100).map(|i| 0.5 * (qd[i] + qd[i + 1]) * 1e-3).sum();
        // The trapezoid rule's error over 100 ms at the arm's accelerations (a few
        // rad/s^2) is below 1e-6 rad; a state frozen or skipped over the window is off
        // by the whole travel.
        assert!(
            travel.abs() > 1e-3,
            "joint {j} moved {travel} rad in the window"
        );
        assert!(
            (travel - integral).abs() < 1e-5,
            "joint {j}: moved {travel} rad, its velocity integrates to {integral}"
        );
    }
}
