//! The 6-joint PUMA 560 scenario through the deployed system: `teleop run --scenario
//! puma560-smc-dob` on its defaults (4 kHz, three processes over iceoryx2) completes with
//! nothing unsafe, and computes exactly what `teleop sim` computes under the timing the
//! run realised (`teleop sim --timing-of`).

mod common;

use common::{scratch, teleop_ok};
use serde_json::Value;

fn read_json(path: &std::path::Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).expect("the JSON")).expect("JSON")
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
    let json = dir.join("run.json");
    let out = dir.join("out");
    teleop_ok(&[
        "run",
        "--scenario",
        "puma560-smc-dob",
        "--json",
        common::arg(&json),
        "--out",
        common::arg(&out),
    ]);
    let run = read_json(&json);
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

    let replay_json = dir.join("replay.json");
    teleop_ok(&[
        "sim",
        "--scenario",
        "puma560-smc-dob",
        "--json",
        common::arg(&replay_json),
        "--timing-of",
        common::arg(&out),
    ]);
    let replay = read_json(&replay_json);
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
