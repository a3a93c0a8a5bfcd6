//! Same scenario, same bytes: the trace CSV and the JSON summary of two runs are
//! identical, and the trace has the documented shape.

mod common;

use std::path::PathBuf;

use common::{arg, stderr, teleop, teleop_ok};

fn temp(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("teleop-sim-det-{}-{name}", std::process::id()))
}

/// Runs the binary and returns (trace bytes, json bytes).
fn run(tag: &str, args: &[&str]) -> (Vec<u8>, Vec<u8>) {
    let (trace, json) = (temp(&format!("{tag}.csv")), temp(&format!("{tag}.json")));
    let mut sim = vec!["sim", "--trace", arg(&trace), "--json", arg(&json)];
    sim.extend(args);
    teleop_ok(&sim);
    let mut tmp = trace.as_os_str().to_owned();
    tmp.push(".tmp");
    assert!(
        !PathBuf::from(tmp).exists(),
        "the .tmp must be renamed away"
    );
    let bytes = (
        std::fs::read(&trace).expect("trace"),
        std::fs::read(&json).expect("json"),
    );
    std::fs::remove_file(&trace).expect("cleanup");
    std::fs::remove_file(&json).expect("cleanup");
    bytes
}

#[test]
fn two_runs_give_identical_trace_and_json_bytes() {
    let args = ["--scenario", "paper-sim-smc-dob", "--duration", "3"];
    let (trace_a, json_a) = run("a", &args);
    let (trace_b, json_b) = run("b", &args);
    assert!(trace_a == trace_b, "trace bytes differ");
    assert_eq!(json_a, json_b);

    let text = String::from_utf8(trace_a).expect("ascii");
    let mut lines = text.lines();
    assert_eq!(
        lines.next(),
        Some("t,q_s_1,q_s_2,q_ref_1,q_ref_2,tau_1,tau_2,d_1,d_2,d_hat_1,d_hat_2")
    );
    let rows: Vec<&str> = lines.collect();
    assert_eq!(rows.len(), 3000);
    assert!(rows[1].starts_with("0.001,"));
    assert!(rows.iter().all(|r| r.split(',').count() == 11));

    let json: serde_json::Value = serde_json::from_slice(&json_a).expect("valid JSON");
    for key in [
        "scenario",
        "rate_hz",
        "duration_s",
        "tracking_rms_rad",
        "tracking_max_rad",
        "torque_hf_rms_nm",
        "torque_peak_nm",
        "dob_error_rms",
    ] {
        assert!(json.get(key).is_some(), "missing {key}");
    }
    assert_eq!(json["scenario"], "paper-sim-smc-dob");
    assert_eq!(json["tracking_rms_rad"].as_array().map(Vec::len), Some(2));
}

#[test]
fn smc_trace_has_no_observer_columns_and_json_null() {
    let (trace, json) = run(
        "smc",
        &[
            "--scenario",
            "paper-sim-smc-low",
            "--duration",
            "0.5",
            "--rate-hz",
            "2000",
        ],
    );
    let text = String::from_utf8(trace).expect("ascii");
    assert_eq!(
        text.lines().next(),
        Some("t,q_s_1,q_s_2,q_ref_1,q_ref_2,tau_1,tau_2,d_1,d_2")
    );
    assert_eq!(text.lines().count(), 1 + 1000);
    let json: serde_json::Value = serde_json::from_slice(&json).expect("valid JSON");
    assert!(json["dob_error_rms"].is_null());
    assert_eq!(json["rate_hz"], 2000.0);
}

#[test]
fn the_delay_holds_the_master_at_rest_until_its_first_sample_arrives() {
    let (trace, _) = run(
        "delay",
        &[
            "--scenario",
            "paper-sim-smc-high",
            "--duration",
            "1.5",
            "--delay",
            "const:0.25",
        ],
    );
    let text = String::from_utf8(trace).expect("ascii");
    for row in text.lines().skip(1) {
        let v: Vec<f64> = row.split(',').map(|x| x.parse().expect("number")).collect();
        let (t, q_ref) = (v[0], v[3]);
        let want = if t < 0.25 {
            0.0
        } else {
            0.5 * (t - 0.25).sin()
        };
        assert!(
            (q_ref - want).abs() < 1e-12,
            "t = {t}: q_ref = {q_ref}, want {want}"
        );
    }
}

/// A loop that diverges (Lambda h = 2.5 at 60 Hz) stops with exit code 1, and what was
/// simulated is still on disk under the real name, with the JSON saying it stopped.
#[test]
fn a_diverging_run_exits_1_and_still_finishes_its_trace() {
    let (trace, json) = (temp("diverge.csv"), temp("diverge.json"));
    let out = teleop(&[
        "sim",
        "--scenario",
        "paper-sim-smc-high",
        "--rate-hz",
        "60",
        "--trace",
        arg(&trace),
        "--json",
        arg(&json),
    ]);
    assert_eq!(out.status.code(), Some(1));
    let err = stderr(&out);
    assert!(
        err.contains("Lambda * h < 2") && err.contains("warning"),
        "{err}"
    );
    let text = std::fs::read_to_string(&trace).expect("the trace was renamed into place");
    assert!(text.lines().count() > 1);
    let summary = common::read_json(&json);
    assert_eq!(summary["completed"], false);
    assert!(
        summary["error"]
            .as_str()
            .expect("error text")
            .contains("non-finite")
    );
    std::fs::remove_file(&trace).expect("cleanup");
    std::fs::remove_file(&json).expect("cleanup");
}
