//! The 6-joint PUMA 560 scenario through the deployed system: `teleop run --scenario
//! puma560-smc-dob` on its defaults (4 kHz, three processes over iceoryx2) completes with
//! nothing unsafe, and computes exactly what `teleop sim` computes under the timing the
//! run realised (`teleop sim --timing-of`). A run the host's timing stops (the controller's
//! overrun escalation, a FAILED verdict) is made again, up to [`host_timing::ATTEMPTS`] in
//! all; when every attempt is stopped so, the test checks the safe stop and the record up
//! to it instead, and says so.

mod common;

use common::{host_timing, read_json, scratch};
use serde_json::Value;

/// `teleop {subcommand} --scenario puma560-smc-dob --json {json} {flag} {path}`.
fn teleop_puma560(
    subcommand: &str,
    json: &std::path::Path,
    flag: &str,
    path: &std::path::Path,
) -> std::process::Output {
    common::teleop(&[
        subcommand,
        "--scenario",
        "puma560-smc-dob",
        "--json",
        common::arg(json),
        flag,
        common::arg(path),
    ])
}

/// The run on the scenario's defaults until one is not stopped by the host's timing
/// ([`host_timing::retried`]; any other failure fails here), or the last attempt: its JSON
/// and results directory.
fn deployed_run(dir: &std::path::Path) -> (Value, std::path::PathBuf) {
    let run = host_timing::retried(|attempt| {
        let json = dir.join(format!("run-{attempt}.json"));
        let out = dir.join(format!("out-{attempt}"));
        let o = teleop_puma560("run", &json, "--out", &out);
        let run = read_json(&json);
        if o.status.success() {
            return Ok((run, out));
        }
        assert!(
            !run["escalation"].is_null(),
            "the run failed, not by the host's timing: {}\n{}",
            run["outcome"],
            common::stderr(&o)
        );
        eprintln!(
            "attempt {attempt}: the host's timing escalated to the safe stop ({})",
            run["escalation"]
        );
        Err((run, out))
    });
    run.unwrap_or_else(|stopped| stopped)
}

/// `teleop sim --timing-of out`: the replay's JSON.
fn replay_of(dir: &std::path::Path, out: &std::path::Path) -> Value {
    let json = dir.join("replay.json");
    // Exit 1 when the records differ; the JSON says where.
    let _ = teleop_puma560("sim", &json, "--timing-of", out);
    read_json(&json)
}

/// When the host's timing stopped every attempt: the verdict FAILED names the escalation
/// first, nothing was lost, and the record is the simulator's under the run's timing up
/// to the tick of the safe stop (which the replay does not model, so it diverges there and
/// not before).
fn check_the_safe_stop(run: &Value, dir: &std::path::Path, out: &std::path::Path) {
    let tick = run["escalation"]["tick"]
        .as_u64()
        .expect("the escalation's tick");
    let first = run["outcome"]["findings"][0].as_str().unwrap_or_default();
    assert!(
        first.contains("deadline overruns escalated"),
        "{}",
        run["outcome"]
    );
    assert_eq!(run["samples_lost"], 0);
    let r = &replay_of(dir, out)["timing_replay"];
    assert_eq!(r["identical"], false, "{r}");
    assert_eq!(
        r["first_divergence"]["tick"], tick,
        "the record differs before the safe stop: {r}"
    );
    eprintln!(
        "every attempt was stopped by the host's timing: checked the safe stop at tick {tick} \
         and the record up to it, not a completed run"
    );
}

/// Why the tracking is not held to a bound here: the sliding mode's chattering bound
/// ([`common::puma560_chattering_bound_rad`]) assumes the torque answers each tick's own
/// state, which tests/arm_scenario.rs checks in `teleop sim`. A deployed run on a shared
/// machine does not have that timing: CI's 2 cores once gave joint 1 an RMS of 9.5e-6 rad
/// against 3.3e-7 in `teleop sim` (bound 8.3e-6), and a run here beside a compiler, with
/// 428 late torques and 46 skipped cycles of 40000 ticks, 4.1e-7. What the deployment
/// itself must get right is checked instead, to the bit: the record of the three processes
/// is the simulator's under the run's own late torques, stale states and skipped cycles,
/// so the tracking is the law's under that timing and nothing of the wiring's.
#[test]
fn puma560_smc_dob_runs_deployed_at_4_khz_and_computes_what_the_simulator_does() {
    let dir = scratch("puma-run");
    let (run, out) = deployed_run(&dir);
    if !run["escalation"].is_null() {
        return check_the_safe_stop(&run, &dir, &out);
    }
    assert_eq!(run["outcome"]["ok"], true, "{}", run["outcome"]);
    assert_eq!(run["completed"], true);
    assert_eq!(run["rate_hz"], 4000.0);
    assert_eq!(run["samples_lost"], 0);
    assert_eq!(run["telemetry_lost"], 0);
    assert_eq!(run["safety"]["safe_stop_ticks"], 0);
    assert_eq!(run["safety"]["brake_ticks"], 0);
    assert_eq!(run["arm"]["joints"], 6);
    let p99 = run["latency_us"]["compute"]["p99"].as_f64();
    assert!(p99.is_some_and(|p| p > 0.0), "compute p99 {p99:?}");

    let replay = replay_of(&dir, &out);
    let r = &replay["timing_replay"];
    assert_eq!(
        r["identical"], true,
        "the run diverges from its replay: {r}"
    );
    assert_eq!(r["ticks"], run["ticks"], "{r}");
    assert_eq!(r["late_torques"], run["late_torques"], "{r}");
    assert_eq!(r["skipped_cycles"], run["controller_rows_missing"], "{r}");
    for key in ["tracking_rms_rad", "tracking_max_rad", "torque_hf_rms_nm"] {
        let (a, b) = (&run[key], &replay[key]);
        assert_eq!(a.as_array().map(Vec::len), Some(6), "{key}: {a}");
        assert_eq!(a, b, "{key}: run vs its timing replay ({r})");
    }
}
