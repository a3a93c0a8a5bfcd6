//! End to end: `teleop run` of a short scenario starts the three processes, they exchange
//! samples over shared memory, stop cleanly and leave nothing behind; the run computes
//! exactly what `teleop sim` of the same scenario computes under the timing the run
//! realised (`teleop sim --timing-of`; docs/architecture.md, "Agreement with `teleop
//! sim`"); two runs with different instances in parallel do not interfere.

mod common;
mod run_support;

use std::process::Command;

use run_support::{BIN, TestRun, assert_gone, finish, read_json, run_clean, wait_for_children};
use serde_json::Value;

const DURATION: &str = "3";

/// `teleop sim` of `scenario` for `duration` s (and the run's other flags `extra`) under
/// the timing the run in `t`'s results directory realised (`--timing-of`, which takes the
/// master mode and the contact from the run), with the run's own JSON summary `run`; its
/// output is returned. The replay
/// must find the run's record bit-identical (every `e`, applied torque, `d`, `d_hat` and
/// mode of every tick), and the run's metrics, computed from that record, must equal the
/// replay's exactly. docs/architecture.md ("Agreement with `teleop sim`") gives the
/// argument: with the realised timing as input, the simulator and the three processes
/// do the same floating-point operations in the same order, so no tolerance is needed.
fn assert_agrees(
    t: &TestRun,
    scenario: &std::path::Path,
    duration: &str,
    extra: &[&str],
    run: &Value,
) -> String {
    let json = t.path("replay.json");
    let out = Command::new(BIN)
        .args(["sim", "--scenario"])
        .arg(scenario)
        .args(["--duration", duration, "--json"])
        .arg(&json)
        .args(extra)
        .arg("--timing-of")
        .arg(t.dir.join("out"))
        .output()
        .expect("teleop sim ran");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "the timing replay diverges:\n{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let replay = read_json(&json);
    let r = &replay["timing_replay"];
    assert_eq!(r["identical"], Value::Bool(true), "{r}");
    assert_eq!(r["ticks"], run["ticks"], "{r}");
    // The perturbations the replay read are the ones the run counted.
    assert_eq!(r["late_torques"], run["late_torques"], "{r}");
    // The controller also counts a cycle that ran before the first state arrived (it has
    // no row, so the replay sees it as skipped).
    assert!(
        r["stale_states"].as_u64() <= run["stale_states"].as_u64(),
        "{r}"
    );
    assert_eq!(r["skipped_cycles"], run["controller_rows_missing"], "{r}");
    for key in [
        "tracking_rms_rad",
        "tracking_mean_abs_rad",
        "tracking_max_rad",
        "torque_hf_rms_nm",
        "torque_tv_per_s_nm",
        "torque_peak_nm",
        "torque_peak_run_nm",
        "disturbance_rms_nm",
        "dob_error_rms",
        "ticks",
        "window_samples",
    ] {
        assert!(run.get(key).is_some(), "the run's JSON lacks {key}");
        assert_eq!(run[key], replay[key], "{key}: run vs its timing replay");
    }
    stdout.into_owned()
}

#[test]
fn a_short_run_completes_leaves_nothing_and_agrees_with_sim() {
    let t = TestRun::new("e2e");
    let scenario = t.default_scenario();
    let json = t.path("run.json");
    let trace = t.path("run.csv");
    let (stdout, _) = run_clean(
        &t,
        t.command(&["--duration", DURATION, "--json"])
            .arg(&json)
            .arg("--trace")
            .arg(&trace),
        0,
    );
    assert!(stdout.contains("tracking error RMS") && stdout.contains("end-to-end (plant)"));

    let run = read_json(&json);
    assert_agrees(&t, &scenario, DURATION, &[], &run);
    // Every `teleop sim` key is there, plus the latency and loss figures.
    let sim = read_json(&t.path("replay.json"));
    for key in sim.as_object().expect("object").keys() {
        assert!(
            key == "timing_replay" || run.get(key).is_some(),
            "run JSON lacks the sim key {key}"
        );
    }
    for which in ["wakeup", "compute", "end_to_end"] {
        for p in ["p50", "p99", "p999", "max"] {
            let v = run["latency_us"][which][p].as_f64();
            assert!(v.is_some_and(|v| v > 0.0), "latency_us.{which}.{p} = {v:?}");
        }
    }
    assert!(run["deadline_misses"].is_u64() && run["samples_lost"].is_u64());
    assert_eq!(run["completed"], Value::Bool(true));
    assert_eq!(run["outcome"]["ok"], Value::Bool(true));
    // The samples really went through shared memory: the controller received the
    // master's stream, the plant got its torques back.
    let ctl = &run["processes"]["controller"]["results"];
    // (Most ticks: the rest is late torques and skipped cycles, which depend on the
    // machine's scheduling, not on the code.)
    assert!(ctl["master_seq"]["received"].as_u64() > Some(1500));
    let e2e = &run["processes"]["plant"]["results"]["end_to_end"];
    assert!(e2e["count"].as_u64() > Some(1500), "{e2e}");

    let text = std::fs::read_to_string(&trace).expect("trace written");
    let mut lines = text.lines();
    assert_eq!(
        lines.next(),
        Some("t,q_s_1,q_s_2,q_ref_1,q_ref_2,tau_1,tau_2,d_1,d_2,d_hat_1,d_hat_2,mode,brake")
    );
    assert_eq!(lines.count(), 3000);
}

#[test]
fn the_robust_controller_through_teleop_run_agrees_with_sim() {
    // robust-sim-tv's first 3 s, on its defaults: the master starting from rest at
    // T(0) = 0.6 s, which the robust law's reference absorbs in a transition.
    let t = TestRun::new("e2e-robust");
    let scenario = t.path("robust.toml");
    let text = teleop::scenario::builtin_text("robust-sim-tv").expect("built-in");
    std::fs::write(&scenario, text).expect("scenario written");
    let json = t.path("run.json");
    run_clean(
        &t,
        t.command(&["--duration", DURATION, "--json"])
            .arg(&json)
            .arg("--scenario")
            .arg(&scenario),
        0,
    );
    let run = read_json(&json);
    assert_eq!(run["controller"], "robust-smc-dob");
    assert_agrees(&t, &scenario, DURATION, &[], &run);
}

#[test]
fn two_runs_in_parallel_with_different_instances_do_not_interfere() {
    let runs = [TestRun::new("par-a"), TestRun::new("par-b")];
    let scenario = runs[0].default_scenario();
    let children: Vec<_> = runs
        .iter()
        .map(|t| {
            t.command(&["--duration", DURATION, "--json"])
                .arg(t.path("run.json"))
                .spawn()
                .expect("spawn")
        })
        .collect();
    let kids: Vec<_> = children.iter().map(wait_for_children).collect();
    let outputs: Vec<_> = children.into_iter().map(finish).collect();
    for (i, t) in runs.iter().enumerate() {
        let (out, _, stderr) = &outputs[i];
        assert_eq!(out.status.code(), Some(0), "run {i} stderr:\n{stderr}");
        assert_gone(&kids[i], &t.instance);
        t.assert_no_shm_left();
        let run = read_json(&t.path("run.json"));
        // A sample of the other run would show up as a duplicate or out-of-order sequence
        // number, or as far more samples than ticks.
        let link = &run["processes"]["controller"]["results"]["master_seq"];
        assert_eq!(link["duplicates"], 0, "run {i}: {link}");
        assert_eq!(link["out_of_order"], 0, "run {i}: {link}");
        assert!(link["received"].as_u64() <= Some(3000), "run {i}: {link}");
        for st in run["streams"].as_array().expect("streams") {
            assert_eq!(st["reordered"], 0, "run {i}: {st}");
            assert_eq!(st["lost"], 0, "run {i}: {st}");
            assert!(st["received"].as_u64() <= Some(3001), "run {i}: {st}");
        }
        assert_agrees(t, &scenario, DURATION, &[], &run);
    }
}

/// Column `name` of a CSV file as numbers, indexed by its tick column `k` (a tick the
/// process skipped has no row; it reads as 0 here).
fn column(path: &std::path::Path, name: &str) -> Vec<f64> {
    let text = std::fs::read_to_string(path).expect("csv written");
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    let i = header.iter().position(|h| *h == name).expect("column");
    let mut out = Vec::new();
    for l in lines {
        let fields: Vec<&str> = l.split(',').collect();
        let k: usize = fields[0].parse().expect("tick");
        if out.len() <= k {
            out.resize(k + 1, 0.0);
        }
        out[k] = fields[i].parse().expect("number");
    }
    out
}

/// Columns `cols` of a CSV file by its tick column `k` (only the ticks with a row).
fn by_tick(path: &std::path::Path, cols: &[&str]) -> std::collections::BTreeMap<u64, Vec<f64>> {
    let text = std::fs::read_to_string(path).expect("csv written");
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    let at: Vec<usize> = cols
        .iter()
        .map(|c| header.iter().position(|h| h == c).expect("column"))
        .collect();
    lines
        .map(|l| {
            let fields: Vec<&str> = l.split(',').collect();
            let values = at.iter().map(|&i| fields[i].parse().expect("number"));
            (fields[0].parse().expect("tick"), values.collect())
        })
        .collect()
}

fn argmax(v: &[f64]) -> usize {
    (0..v.len()).fold(0, |best, i| if v[i] > v[best] { i } else { best })
}

/// The peak of `|(x, y)|` of two columns of `path`, printed as `teleop sim` prints it.
fn peak_norm(path: &std::path::Path, x: &str, y: &str) -> String {
    let peak = column(path, x)
        .iter()
        .zip(&column(path, y))
        .map(|(a, b)| a.hypot(*b))
        .fold(0.0, f64::max);
    format!("{peak:.4} N")
}

/// A `teleop run` with `--contact contact --master-mode surgeon` for `duration` s under a
/// delay of 0.1 s, its JSON summary in `run.json`; it must complete and leave nothing
/// behind. Its timing replay must agree with it ([`assert_agrees`], with the contact and
/// the mode taken from the results) and compute the plant's forces: the replay's peak
/// `|F_e|` and measured `|F|` are `plant.csv`'s.
fn contact_run_agrees(t: &TestRun, contact: &str, duration: &str) {
    let json = t.path("run.json");
    run_clean(
        t,
        t.command(&[])
            .args(["--duration", duration, "--delay", "const:0.1"])
            .args(["--contact", contact, "--master-mode", "surgeon", "--json"])
            .arg(&json),
        0,
    );
    let run = read_json(&json);
    let delay = ["--delay", "const:0.1"];
    let replay = assert_agrees(t, &t.default_scenario(), duration, &delay, &run);
    let plant = t.dir.join("out").join("plant.csv");
    let expected = format!(
        "contact ({contact}): peak |F_e| {}, peak measured |F| {}",
        peak_norm(&plant, "f_e_x", "f_e_y"),
        peak_norm(&plant, "f_meas_x", "f_meas_y")
    );
    assert!(replay.contains(&expected), "{expected}\n{replay}");
}

#[test]
fn wall_contact_is_measured_and_fed_back_to_the_surgeon_master_after_the_delay() {
    let t = TestRun::new("wall");
    contact_run_agrees(&t, "wall", "6");
    let dir = t.dir.join("out");
    let norm = |x: Vec<f64>, y: Vec<f64>| -> Vec<f64> {
        x.iter().zip(&y).map(|(a, b)| a.hypot(*b)).collect()
    };
    let f_e = norm(
        column(&dir.join("plant.csv"), "f_e_x"),
        column(&dir.join("plant.csv"), "f_e_y"),
    );
    let f_fb = norm(
        column(&dir.join("master.csv"), "f_fb_1"),
        column(&dir.join("master.csv"), "f_fb_2"),
    );
    // The tip reaches the wall around t = 3 pi / 2 + 0.1 s (the slave follows the master
    // 0.1 s late) and is pushed back with a few newtons (measured: 6.8 N with the
    // scripted master, 4.9 N with the surgeon's master arm, which lags its target and
    // feels the wall). An arm that fell through the wall (no torque) shows hundreds.
    let k_e = argmax(&f_e);
    assert!(
        f_e[k_e] > 2.0 && f_e[k_e] < 20.0,
        "peak |F_e| = {}",
        f_e[k_e]
    );
    assert!((4500..5200).contains(&k_e), "peak at tick {k_e}");
    // Before contact there is only sensor noise (0.01 N per axis).
    assert!(f_fb[..4000].iter().all(|f| *f < 0.1));
    let k_fb = argmax(&f_fb);
    assert!(f_fb[k_fb] > 2.0, "peak feedback {}", f_fb[k_fb]);
    // The master feels it T_s = 0.1 s later, exactly: what its cycle k read is the
    // measurement the controller forwarded at its newest cycle j <= k - 100, that of
    // the state j used (the controller's cycle and the state's send come long before
    // the 100 ticks are over, whatever the scheduling did).
    let rows = |name: &str, cols: &[&str]| by_tick(&dir.join(name), cols);
    let fed = rows("master.csv", &["f_fb_1", "f_fb_2"]);
    let used = rows("controller.csv", &["state_seq"]);
    let measured = rows("plant.csv", &["f_meas_x", "f_meas_y"]);
    for (&k, f) in fed.range(100..) {
        let sent = used.range(..=k - 100).next_back().map(|(_, s)| s[0] as u64);
        let expected = sent.map_or(vec![0.0, 0.0], |s| measured[&s].clone());
        assert_eq!(
            *f, expected,
            "master tick {k} read the feedback of state {sent:?}"
        );
    }
    // Surgeon mode: the master arm is simulated, not the scripted q_d = 0.5 sin t.
    let q_m = column(&dir.join("master.csv"), "q_m_1");
    let scripted_dev = (0..q_m.len())
        .filter(|&k| q_m[k] != 0.0)
        .map(|k| (q_m[k] - 0.5 * (k as f64 * 1e-3).sin()).abs())
        .fold(0.0, f64::max);
    assert!(
        scripted_dev > 1e-4,
        "master follows q_d exactly: not the surgeon model"
    );
}

#[test]
fn a_needle_run_with_the_surgeon_master_agrees_with_its_timing_replay() {
    // Past the deepest point (t = 3 pi / 2 + 0.1 s), where the needle punctures.
    let t = TestRun::new("needle");
    contact_run_agrees(&t, "needle", "5.5");
}

#[test]
fn run_plot_writes_the_section_iv_figures_and_the_latency_figure() {
    let t = TestRun::new("plot");
    let dir = t.path("figs");
    let (_, stderr) = run_clean(&t, t.command(&["--duration", "2", "--plot"]).arg(&dir), 0);
    for joint in 1..=2 {
        for name in common::SECTION_IV_FIGURES {
            let path = dir.join(format!("joint{joint}_{name}.svg"));
            let text = std::fs::read_to_string(&path)
                .unwrap_or_else(|e| panic!("{}: {e}\nstderr:\n{stderr}", path.display()));
            roxmltree::Document::parse(&text)
                .unwrap_or_else(|e| panic!("{} is not well-formed: {e}", path.display()));
        }
    }
    let latency = std::fs::read_to_string(dir.join("latency.svg")).expect("latency figure");
    let doc = roxmltree::Document::parse(&latency).expect("well-formed latency SVG");
    let texts: Vec<&str> = doc
        .descendants()
        .filter(|n| n.is_text())
        .filter_map(|n| n.text())
        .collect();
    for label in [
        "wake-up (controller)",
        "compute (controller)",
        "end-to-end (plant)",
        "deadline: control period 1000",
    ] {
        assert!(
            texts.iter().any(|s| s.contains(label)),
            "latency figure lacks {label:?}: {texts:?}"
        );
    }
}

/// `teleop run` exactly as a user's `cargo run --release` runs it: the default scenario
/// on every default (safety profile, thresholds, duration, rate); the only arguments say
/// where the output goes (instance, results directory, JSON). It must complete (exit 0)
/// with no brake, no safe stop and no sample lost on any stream, and agree with
/// `teleop sim` by the same criterion as the short run above.
#[test]
fn the_default_run_exactly_as_a_user_gets_it_completes_and_agrees_with_sim() {
    let t = TestRun::new("default");
    let json = t.path("run.json");
    let (stdout, _) = run_clean(&t, t.command(&["--json"]).arg(&json), 0);
    assert!(
        stdout.starts_with("teleop run: ok: completed, no brake, no safe stop, no sample lost"),
        "stdout:\n{stdout}"
    );
    let run = read_json(&json);
    assert_eq!(run["outcome"]["ok"], Value::Bool(true));
    assert_eq!(run["plant_brake"]["engaged_at_tick"], Value::Null);
    assert_eq!(run["safety"]["safe_stop_ticks"], 0);
    assert_eq!(run["samples_lost"], 0);
    for st in run["streams"].as_array().expect("streams") {
        assert_eq!(st["lost"], 0, "{st}");
    }
    assert_eq!(run["ticks"], 20_000, "the default duration and rate");
    assert_agrees(&t, &t.default_scenario(), "20", &[], &run);
}
