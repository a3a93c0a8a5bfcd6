//! End to end: `teleop run` of a short scenario starts the three processes, they exchange
//! samples over shared memory, stop cleanly and leave nothing behind; the run tells the
//! same story as `teleop sim` of the same scenario (docs/architecture.md, "Agreement with
//! teleop sim", gives the tolerance and why); two runs with different instances in
//! parallel do not interfere.

mod run_support;

use std::process::Command;

use run_support::{BIN, TestRun, assert_gone, finish, read_json, wait_for_children};
use serde_json::Value;

const DURATION: &str = "3";

fn sim_summary(t: &TestRun, scenario: &std::path::Path) -> Value {
    sim_summary_for(t, scenario, DURATION)
}

fn sim_summary_for(t: &TestRun, scenario: &std::path::Path, duration: &str) -> Value {
    let json = t.path("sim.json");
    let out = Command::new(BIN)
        .args(["sim", "--scenario"])
        .arg(scenario)
        .args(["--duration", duration, "--json"])
        .arg(&json)
        .output()
        .expect("teleop sim ran");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    read_json(&json)
}

fn per_joint(v: &Value, key: &str) -> Vec<f64> {
    v[key]
        .as_array()
        .unwrap_or_else(|| panic!("{key} is not an array: {v}"))
        .iter()
        .map(|x| x.as_f64().expect("number"))
        .collect()
}

/// The longest run of consecutive ticks whose torque was late (held), from plant.csv.
fn longest_late_streak(plant_csv: &std::path::Path) -> u64 {
    let on_time = column(plant_csv, "on_time");
    let (mut longest, mut current) = (0, 0);
    for x in on_time {
        current = if x == 0.0 { current + 1 } else { 0 };
        longest = longest.max(current);
    }
    longest
}

/// Whether the run's metrics agree with the simulator's: exactly when no torque was late,
/// no state stale and no controller cycle skipped; else within the documented tolerance.
/// `streak` is the longest run of held torques: the max error may grow by up to the
/// reference speed (0.5 rad/s) times that long.
fn assert_agrees(run: &Value, sim: &Value, streak: u64) {
    let late = run["late_torques"].as_u64().expect("late_torques");
    let stale = run["stale_states"].as_u64().expect("stale_states");
    let missing = run["controller_rows_missing"]
        .as_u64()
        .expect("rows missing");
    let exact = late == 0 && stale == 0 && missing == 0;
    // The share of ticks whose torque was perturbed (held, computed from an extrapolated
    // state, or not computed): the relative tolerance grows with it
    // (docs/architecture.md, "Agreement with teleop sim").
    let ticks = sim["ticks"].as_u64().expect("ticks") as f64;
    let perturbed = (late + stale + missing) as f64 / ticks;
    // (key, relative, absolute) tolerance when some torques were late. The absolute floor
    // of the tracking error grows with the perturbed share too: on joint 2, whose error in
    // the sim is ~1e-6 rad, held torques across the SMC term's sign switches left up to
    // 2.0e-4 rad RMS at a perturbed share of 0.26 (measured: two runs sharing 2 cores).
    let track_abs = 1e-4 + 1e-3 * perturbed;
    let checks = [
        ("tracking_rms_rad", 0.05 + 2.0 * perturbed, track_abs),
        ("tracking_mean_abs_rad", 0.05 + 2.0 * perturbed, track_abs),
        (
            "tracking_max_rad",
            0.05 + 2.0 * perturbed,
            5e-4 + 0.5 * 1e-3 * (streak + 1) as f64,
        ),
        ("disturbance_rms_nm", 0.01, 1e-3),
        ("dob_error_rms", 0.10 + 2.0 * perturbed, 0.05),
    ];
    for (key, rel, abs) in checks {
        let (r, s) = (per_joint(run, key), per_joint(sim, key));
        for j in 0..2 {
            let tol = if exact {
                1e-12 * s[j].abs().max(1.0)
            } else {
                rel * s[j].abs() + abs
            };
            assert!(
                (r[j] - s[j]).abs() <= tol,
                "{key}[{j}]: run {} vs sim {} (tolerance {tol}; late torques {late}, stale \
                 states {stale}, skipped controller cycles {missing}, longest held streak \
                 {streak})",
                r[j],
                s[j]
            );
        }
    }
    assert_eq!(run["ticks"], sim["ticks"]);
    assert_eq!(run["window_samples"], sim["window_samples"]);
}

#[test]
fn a_short_run_completes_leaves_nothing_and_agrees_with_sim() {
    let t = TestRun::new("e2e");
    let scenario = t.default_scenario();
    let json = t.path("run.json");
    let trace = t.path("run.csv");
    let child = t
        .command(&["--duration", DURATION, "--json"])
        .arg(&json)
        .arg("--trace")
        .arg(&trace)
        .spawn()
        .expect("spawn");
    let kids = wait_for_children(&child);
    let (out, stdout, stderr) = finish(child);
    assert_eq!(
        out.status.code(),
        Some(0),
        "stderr:\n{stderr}\nstdout:\n{stdout}"
    );
    assert!(stdout.contains("tracking error RMS") && stdout.contains("end-to-end (plant)"));
    assert_gone(&kids, &t.instance);
    t.assert_no_shm_left();

    let run = read_json(&json);
    let sim = sim_summary(&t, &scenario);
    // Every `teleop sim` key is there, plus the latency and loss figures.
    for key in sim.as_object().expect("object").keys() {
        assert!(run.get(key).is_some(), "run JSON lacks the sim key {key}");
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
    assert_agrees(
        &run,
        &sim,
        longest_late_streak(&t.dir.join("out/plant.csv")),
    );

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
    // robust-sim-tv's first 3 s: the master starting from rest at T(0) = 0.6 s, which the
    // robust law's reference absorbs in a transition; relaxed like the paper's run above.
    let t = TestRun::new("e2e-robust");
    let scenario = t.path("robust.toml");
    let text = teleop::scenario::builtin_text("robust-sim-tv").expect("built-in");
    std::fs::write(
        &scenario,
        format!("{text}\n[safety]\nplant_missed_periods = 200\nbrake_after_periods = 200\n"),
    )
    .expect("scenario written");
    let json = t.path("run.json");
    let child = Command::new(BIN)
        .arg("run")
        .arg("--scenario")
        .arg(&scenario)
        .args(["--instance", &t.instance])
        .arg("--out")
        .arg(t.dir.join("out"))
        .args(["--startup-margin", "1.0", "--stale-periods", "200"])
        .args(["--duration", DURATION, "--json"])
        .arg(&json)
        .stdin(std::process::Stdio::null())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("spawn");
    let kids = wait_for_children(&child);
    let (out, stdout, stderr) = finish(child);
    assert_eq!(
        out.status.code(),
        Some(0),
        "stderr:\n{stderr}\nstdout:\n{stdout}"
    );
    assert_gone(&kids, &t.instance);
    t.assert_no_shm_left();
    let run = read_json(&json);
    assert_eq!(run["controller"], "robust-smc-dob");
    let sim = sim_summary(&t, &scenario);
    assert_agrees(
        &run,
        &sim,
        longest_late_streak(&t.dir.join("out/plant.csv")),
    );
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
    let sim = sim_summary(&runs[0], &scenario);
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
        assert_agrees(
            &run,
            &sim,
            longest_late_streak(&t.dir.join("out/plant.csv")),
        );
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

fn argmax(v: &[f64]) -> usize {
    (0..v.len()).fold(0, |best, i| if v[i] > v[best] { i } else { best })
}

#[test]
fn wall_contact_is_measured_and_fed_back_to_the_surgeon_master_after_the_delay() {
    let t = TestRun::new("wall");
    let child = t
        .command(&[])
        .args([
            "--duration",
            "6",
            "--delay",
            "const:0.1",
            "--contact",
            "wall",
            "--master-mode",
            "surgeon",
        ])
        .spawn()
        .expect("spawn");
    let kids = wait_for_children(&child);
    let (out, _, stderr) = finish(child);
    assert_eq!(out.status.code(), Some(0), "stderr:\n{stderr}");
    assert_gone(&kids, &t.instance);
    t.assert_no_shm_left();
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
    // The master feels it T_s = 0.1 s later: the first tick above 0.5 N comes 100 ticks
    // after the plant's, plus at most a couple for the sensor's 200 Hz low-pass.
    let k_fb = argmax(&f_fb);
    assert!(f_fb[k_fb] > 2.0, "peak feedback {}", f_fb[k_fb]);
    let onset = |f: &[f64]| f.iter().position(|x| *x > 0.5).expect("above 0.5 N");
    let lag = onset(&f_fb) as i64 - onset(&f_e) as i64;
    assert!((100..=102).contains(&lag), "feedback lag {lag} ticks");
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
fn run_plot_writes_the_section_iv_figures_and_the_latency_figure() {
    let t = TestRun::new("plot");
    let dir = t.path("figs");
    let child = t
        .command(&["--duration", "2", "--plot"])
        .arg(&dir)
        .spawn()
        .expect("spawn");
    let kids = wait_for_children(&child);
    let (out, _, stderr) = finish(child);
    assert_eq!(out.status.code(), Some(0), "stderr:\n{stderr}");
    assert_gone(&kids, &t.instance);
    t.assert_no_shm_left();
    for joint in 1..=2 {
        for name in [
            "tracking",
            "error",
            "torque",
            "torque_zoom",
            "disturbance",
            "dob_error",
        ] {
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
    let child = t.command(&["--json"]).arg(&json).spawn().expect("spawn");
    let kids = wait_for_children(&child);
    let (out, stdout, stderr) = finish(child);
    assert_eq!(
        out.status.code(),
        Some(0),
        "stderr:\n{stderr}\nstdout:\n{stdout}"
    );
    assert!(
        stdout.starts_with("teleop run: ok: completed, no brake, no safe stop, no sample lost"),
        "stdout:\n{stdout}"
    );
    assert_gone(&kids, &t.instance);
    t.assert_no_shm_left();
    let run = read_json(&json);
    assert_eq!(run["outcome"]["ok"], Value::Bool(true));
    assert_eq!(run["plant_brake"]["engaged_at_tick"], Value::Null);
    assert_eq!(run["safety"]["safe_stop_ticks"], 0);
    assert_eq!(run["samples_lost"], 0);
    for st in run["streams"].as_array().expect("streams") {
        assert_eq!(st["lost"], 0, "{st}");
    }
    let sim = sim_summary_for(&t, &t.default_scenario(), "20");
    assert_eq!(run["ticks"], 20_000, "the default duration and rate");
    assert_agrees(
        &run,
        &sim,
        longest_late_streak(&t.dir.join("out/plant.csv")),
    );
}
