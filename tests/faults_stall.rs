//! Stalled processes (SIGSTOP, then SIGCONT): a master that stalls for 200 ms is held
//! and resumed by the controller without failing the run; a controller that stalls
//! beyond the plant's brake deadline makes the plant brake within `brake_after_periods`.
//! Every torque is finite and within its limit; nothing is left behind.

mod faults_support;
mod run_support;
#[path = "common/text.rs"]
mod text;

use std::process::Command;
use std::time::Duration;

use faults_support::{Csv, assert_torques_finite_and_limited, command, scenario_file};
use run_support::{TestRun, finish_clean, pid_of, read_json, signal, start};
use text::assert_contains;

/// `rt_core::pipeline::SlaveMode::code`.
const LIVE: f64 = 1.0;
const HOLDING: f64 = 2.0;

/// Runs `cmd` of `t`, stopping its `role` process (SIGSTOP) 1.8 s after all three started
/// (about 0.8 s into the run, after the 1 s start-up margin) for `stall_ms`, then letting
/// it go on (SIGCONT); the run must end as [`finish_clean`] asserts, with exit status
/// `code`. Returns its stdout and stderr.
fn stalled_run(
    t: &TestRun,
    cmd: &mut Command,
    role: &str,
    stall_ms: u64,
    code: i32,
) -> (String, String) {
    let (child, kids) = start(cmd);
    let pid = pid_of(&kids, role);
    std::thread::sleep(Duration::from_millis(1800));
    signal(pid, libc::SIGSTOP);
    std::thread::sleep(Duration::from_millis(stall_ms));
    signal(pid, libc::SIGCONT);
    finish_clean(t, child, &kids, code)
}

#[test]
fn a_master_stalled_for_200_ms_is_held_and_resumed_and_the_run_completes() {
    let t = TestRun::new("stall-master");
    let sc = scenario_file(&t, "");
    // The stall shows at the controller T = 1 s later, so Holding and the resume both
    // fall inside the 4 s.
    let cmd = &mut command(&t, &sc, &["--duration", "4"]);
    let (_stdout, stderr) = stalled_run(&t, cmd, "master", 200, 0);
    let dir = t.path("out");
    assert_torques_finite_and_limited(&dir);

    let ctl = Csv::read(&dir.join("controller.csv"));
    let mode = ctl.column("mode");
    let k = ctl.column("k");
    let first_hold = mode.iter().position(|m| *m == HOLDING);
    let first_hold = first_hold.unwrap_or_else(|| panic!("never Holding; stderr:\n{stderr}"));
    // Held 50 ms (hold timeout) after the view reached the gap, i.e. at least
    // T + 50 ms = 1.05 s after the stall began (~0.8 s): not before 1.8 s.
    assert!(k[first_hold] >= 1800.0, "Holding at tick {}", k[first_hold]);
    // And back to Live before the end.
    assert_eq!(
        mode.last().copied(),
        Some(LIVE),
        "the run ended in mode {:?}",
        mode.last()
    );
    let report = read_json(&dir.join("controller.json"));
    assert_eq!(
        report["safety"]["safe_stop_ticks"], 0,
        "{}",
        report["safety"]
    );
}

#[test]
fn a_controller_stalled_beyond_the_brake_deadline_makes_the_plant_brake_in_time() {
    let t = TestRun::new("stall-ctl");
    // Studies the brake's deadline, to the tick: a short `brake_after_periods` (20) that
    // the 600 ms stall exceeds by far.
    let sc = scenario_file(&t, "[safety]\nbrake_after_periods = 20\n");
    // Long enough for the plant's staleness limit (the profile's peer_stale) to end it.
    let cmd = &mut command(&t, &sc, &["--duration", "4"]);
    let (_stdout, stderr) = stalled_run(&t, cmd, "controller", 600, 1);
    assert_contains(&stderr, "the controller process is dead or stalled");
    let dir = t.path("out");
    let plant = read_json(&dir.join("plant.json"));
    let brake = &plant["brake"];
    let engaged = brake["engaged_at_tick"]
        .as_u64()
        .expect("the brake engaged");
    let last = brake["last_command_tick"].as_u64().expect("a last command");
    // The brake's first tick is the one whose due command is 20 periods old.
    assert_eq!(
        engaged.checked_sub(last),
        Some(20),
        "brake at tick {engaged}, last command (controller tick) {last}: {brake}"
    );
    assert_eq!(brake["cause"], "stale_command", "{brake}");
    // The plant's trace: from the brake on, the motor torque is off and the joints see
    // only the brake's viscous torque -B q' (B = [50, 10] N m s/rad, the default).
    let p = Csv::read(&dir.join("plant.csv"));
    let (k, brake_col) = (p.column("k"), p.column("brake"));
    let tau = [p.column("tau_1"), p.column("tau_2")];
    let qd = [p.column("qd_s_1"), p.column("qd_s_2")];
    let mut braked_rows = 0;
    for i in 0..k.len() {
        // `engaged_at_tick` is the first tick the brake acted on.
        if k[i] >= engaged as f64 {
            braked_rows += 1;
            assert_eq!(brake_col[i], 1.0, "brake column at tick {}", k[i]);
            for (j, b) in [50.0_f64, 10.0].iter().enumerate() {
                let want: f64 = -b * qd[j][i];
                assert!(
                    (tau[j][i] - want).abs() <= 1e-9 * want.abs().max(1.0),
                    "tick {}: tau_{} = {} but -B q' = {want}",
                    k[i],
                    j + 1,
                    tau[j][i]
                );
            }
        }
    }
    assert!(braked_rows > 0, "no braked tick in the trace");
    assert!(faults_support::assert_torques_in(&dir.join("plant.csv")) > 0);
}

#[test]
fn a_300_ms_sigstop_of_the_controller_brakes_the_plant_and_the_run_fails_naming_it() {
    // The default profile (no threshold relaxed): the plant brakes after
    // `brake_after_periods` without a command, well inside the 300 ms stall.
    let t = TestRun::new("stall-300");
    let sc = scenario_file(&t, "");
    let json = t.path("run.json");
    let trace = t.path("trace.csv");
    let json_arg = json.to_str().expect("utf-8").to_string();
    let trace_arg = trace.to_str().expect("utf-8").to_string();
    let cmd = &mut command(
        &t,
        &sc,
        &[
            "--duration",
            "4",
            "--json",
            &json_arg,
            "--trace",
            &trace_arg,
        ],
    );
    let (stdout, _stderr) = stalled_run(&t, cmd, "controller", 300, 1);
    // The summary's first lines: FAILED, and the brake with its time and cause.
    let head: Vec<&str> = stdout.lines().take(6).collect();
    assert!(head[0].starts_with("teleop run: FAILED"), "{stdout}");
    assert!(
        head.iter().any(|l| l.contains("plant brake at t = ")
            && l.contains("no torque command for")
            && l.contains("braked ticks")),
        "the brake and its cause in the first lines:\n{stdout}"
    );
    // Braked ticks > 0 in the summary table, the JSON and the trace.
    let brake_ticks = stdout
        .lines()
        .find_map(|l| l.split_once("brake ticks ").map(|(_, r)| r))
        .and_then(|r| r.split(';').next())
        .and_then(|n| n.trim().parse::<u64>().ok())
        .expect("the summary counts brake ticks");
    assert!(brake_ticks > 0, "{stdout}");
    let run = read_json(&json);
    assert_eq!(run["outcome"]["ok"], false);
    assert_eq!(
        run["plant_brake"]["cause"], "stale_command",
        "{}",
        run["plant_brake"]
    );
    assert_eq!(run["plant_brake"]["braked_ticks"], brake_ticks);
    assert_eq!(run["safety"]["brake_ticks"], brake_ticks);
    let braked_rows = Csv::read(&trace)
        .column("brake")
        .iter()
        .filter(|b| **b == 1.0)
        .count() as u64;
    assert!(
        braked_rows > 0 && braked_rows <= brake_ticks + 1,
        "{braked_rows} vs {brake_ticks}"
    );
    // The controller saw the plant's report and stopped commanding.
    let c = read_json(&t.path("out").join("controller.json"));
    assert!(c["plant_brake"].is_object(), "{}", c["failure"]);
    assert!(
        c["safety"]["plant_braked_ticks"].as_u64() >= Some(1),
        "{}",
        c["safety"]
    );
}

#[test]
fn a_controller_stalled_past_its_overrun_limit_escalates_to_the_safe_stop() {
    // Studies the escalation, so the plant's brake is relaxed past the stall (400 ms
    // instead of the profile's brake_after): a 200 ms stall then trips only the
    // controller's burst limit (the profile's escalation_periods, 150 ms).
    let t = TestRun::new("stall-esc");
    let sc = scenario_file(&t, "[safety]\nbrake_after_periods = 400\n");
    let cmd = &mut command(&t, &sc, &["--duration", "4", "--grace", "3"]);
    let (stdout, _stderr) = stalled_run(&t, cmd, "controller", 200, 1);
    assert_contains(&stdout, "safe stop at t = ");
    let dir = t.path("out");
    let c = read_json(&dir.join("controller.json"));
    let esc = c["escalation"]["tick"].as_u64().expect("escalated");
    assert!(
        c["failure"]
            .as_str()
            .is_some_and(|f| f.contains("deadline overruns escalated")),
        "{}",
        c["failure"]
    );
    // From the escalation on, every row the controller wrote is the safe stop's (mode
    // 5), to the end of the run: the cycle itself switched, at once, and kept it.
    let ctl = Csv::read(&dir.join("controller.csv"));
    let (k, mode) = (ctl.column("k"), ctl.column("mode"));
    let after: Vec<f64> = k
        .iter()
        .zip(&mode)
        .filter(|(k, _)| **k > esc as f64)
        .map(|(_, m)| *m)
        .collect();
    assert!(
        after.len() > 1000,
        "{} rows after the escalation",
        after.len()
    );
    assert!(after.iter().all(|m| *m == 5.0), "modes after: {after:?}");
    assert_eq!(k.last().copied(), Some(3999.0), "published to the end");
    faults_support::assert_torques_in(&dir.join("controller.csv"));
    let plant = read_json(&dir.join("plant.json"));
    assert!(
        plant["brake"]["engaged_at_tick"].is_null(),
        "{}",
        plant["brake"]
    );
}
