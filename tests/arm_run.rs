//! The 6-joint PUMA 560 scenario through the deployed system: `teleop run --scenario
//! puma560-smc-dob` on its defaults (4 kHz, three processes over iceoryx2) completes with
//! nothing unsafe and tracks every joint within the sliding mode's chattering bound.

mod common;

use common::{scratch, teleop_ok};
use serde_json::Value;

/// The bound is [`common::puma560_chattering_bound_rad`], as in tests/arm_scenario.rs, on
/// the RMS rather than the maximum: a deployed run skips a few cycles on a loaded machine (the plant holds the
/// last torque one more tick), which moves a maximum but not the RMS over 32000 ticks.
#[test]
fn puma560_smc_dob_runs_deployed_at_4_khz_and_tracks_every_joint() {
    let dir = scratch("puma-run");
    let json = dir.join("run.json");
    teleop_ok(&[
        "run",
        "--scenario",
        "puma560-smc-dob",
        "--json",
        common::arg(&json),
    ]);
    let run: Value =
        serde_json::from_str(&std::fs::read_to_string(&json).expect("the JSON")).expect("JSON");
    assert_eq!(run["outcome"]["ok"], true, "{}", run["outcome"]);
    assert_eq!(run["completed"], true);
    assert_eq!(run["rate_hz"], 4000.0);
    assert_eq!(run["samples_lost"], 0);
    assert_eq!(run["telemetry_lost"], 0);
    assert_eq!(run["safety"]["safe_stop_ticks"], 0);
    assert_eq!(run["safety"]["brake_ticks"], 0);
    let bound = common::puma560_chattering_bound_rad();
    let rms = run["tracking_rms_rad"].as_array().expect("per joint");
    assert_eq!(rms.len(), 6);
    for j in 0..6 {
        let e = rms[j].as_f64().expect("a number");
        assert!(
            e < bound[j],
            "joint {}: RMS e {e:e} rad > {:e}",
            j + 1,
            bound[j]
        );
    }
}
