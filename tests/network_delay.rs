//! `[delay] kind = "network"` (or `mode = "network"`, the same): no emulated delay, the
//! controller tracks the master's samples as they arrive, and `T(t)` is measured from
//! their stamps. Through zenoh (`teleop run --master-link zenoh`) the run reports `T(t)`
//! as a histogram that is at least the link's own delay; with an emulated delay the run
//! reports none; `teleop sim` says it has no network; a bad or contradicting `mode` is
//! refused naming the field.

mod common;
mod run_support;

use common::teleop_exit_2;
use run_support::{TestRun, read_json, run_clean};

const NETWORK: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/scenarios/examples/paper-sim-smc-dob-network.toml"
);

#[cfg(feature = "zenoh")]
fn f64_at(v: &serde_json::Value, path: &[&str]) -> f64 {
    let mut x = v;
    for p in path {
        x = &x[*p];
    }
    x.as_f64()
        .unwrap_or_else(|| panic!("{path:?} is not a number: {x}"))
}

/// Over zenoh on this machine: the run is ok, and `latency_us.measured_delay` holds
/// `T(t)`. Each cycle's `T(t)` is now minus the send stamp of a sample that had crossed
/// the link, so it is at least that sample's network delay (both in one clock here): the
/// median of `T(t)` is at least the gateway's median network delay. And the controller
/// runs a quarter period after the tick the master sends at, so `T(t)` has a floor of
/// about that offset, minus the master's own lateness; its median above a tenth of the
/// period is a conservative form of that (the default offset is a quarter).
#[cfg(feature = "zenoh")]
#[test]
fn over_zenoh_the_run_measures_t_as_a_histogram() {
    let t = TestRun::new("netdelay");
    let json = t.path("run.json");
    let (stdout, _) = run_clean(
        &t,
        t.command(&["--duration", "3", "--master-link", "zenoh", "--json"])
            .arg(&json)
            .args(["--scenario", NETWORK]),
        0,
    );
    assert!(
        stdout.contains("T(t) measured (controller)"),
        "the table names the measured delay:\n{stdout}"
    );
    let run = read_json(&json);
    assert_eq!(run["outcome"]["ok"], true, "{}", run["outcome"]);
    assert_eq!(run["delay"], "network");
    let p50 = f64_at(&run, &["latency_us", "measured_delay", "p50"]);
    let p99 = f64_at(&run, &["latency_us", "measured_delay", "p99"]);
    let max = f64_at(&run, &["latency_us", "measured_delay", "max"]);
    assert!(p50 <= p99 && p99 <= max, "{p50} {p99} {max}");
    let period_us = f64_at(&run, &["period_ns"]) / 1e3;
    assert!(p50 > 0.1 * period_us, "T(t) median {p50} µs");
    let net = f64_at(&run, &["network_delay_us", "p50"]);
    assert!(p50 >= net, "T(t) median {p50} µs < the link's {net} µs");
    // Nothing is counted late against a profile: there is none.
    let patient = &run["master_link"]["gateways"]["patient"];
    assert_eq!(patient["later_than_profile"], 0, "{patient}");
    let ctl: serde_json::Value = read_json(&t.dir.join("out/controller.json"));
    let hgrm = ctl["measured_delay"]["hgrm"]
        .as_str()
        .expect("the histogram");
    assert!(hgrm.contains("Percentile"), "{hgrm}");
}

/// With an emulated delay there is nothing measured, and the run says so by its absence
/// (null), not with a zero.
#[test]
fn an_emulated_delay_reports_no_measured_delay() {
    let t = TestRun::new("netdelay-emu");
    let scenario = t.default_scenario();
    let json = t.path("run.json");
    run_clean(
        &t,
        t.command(&["--duration", "1", "--json"])
            .arg(&json)
            .arg("--scenario")
            .arg(&scenario),
        0,
    );
    let run = read_json(&json);
    assert_eq!(run["outcome"]["ok"], true, "{}", run["outcome"]);
    assert!(
        run["latency_us"]["measured_delay"].is_null(),
        "{}",
        run["latency_us"]
    );
}

/// The example file, and the default scenario with `--delay network`.
#[test]
fn teleop_sim_runs_a_network_scenario_and_says_t_is_zero() {
    for args in [
        ["sim", "--scenario", NETWORK, "--duration", "1"],
        ["sim", "--delay", "network", "--duration", "1"],
    ] {
        let o = common::teleop_ok(&args);
        let err = common::stderr(&o);
        assert!(
            err.contains("the simulator has no network"),
            "{args:?}: {err}"
        );
        let out = String::from_utf8_lossy(&o.stdout);
        assert!(out.contains("delay network"), "{args:?}: {out}");
    }
}

/// `[delay] mode = "network"` (the words) is `kind = "network"`: the same
/// scenario, to the bit in `teleop sim`.
#[test]
fn delay_mode_network_is_kind_network() {
    let dir = common::scratch("netdelay-mode");
    let text = std::fs::read_to_string(NETWORK).expect("the example");
    let mut summaries = Vec::new();
    for (name, by) in [
        ("kind", "kind = \"network\""),
        ("mode", "mode = \"network\""),
        ("both", "kind = \"network\"\nmode = \"network\""),
    ] {
        let path = dir.join(format!("{name}.toml"));
        std::fs::write(&path, text.replacen("kind = \"network\"", by, 1)).expect("write");
        let json = dir.join(format!("{name}.json"));
        common::teleop_ok(&[
            "sim",
            "--scenario",
            common::arg(&path),
            "--duration",
            "1",
            "--json",
            common::arg(&json),
        ]);
        let mut v = read_json(&json);
        v.as_object_mut().expect("an object").remove("scenario");
        summaries.push((name, v));
    }
    for (name, v) in &summaries[1..] {
        assert_eq!(v, &summaries[0].1, "{name} differs from kind = \"network\"");
    }
}

#[test]
fn a_bad_delay_mode_and_a_network_delay_with_a_value_are_refused_naming_the_field() {
    let dir = common::scratch("netdelay-errors");
    let text = std::fs::read_to_string(NETWORK).expect("the example");
    for (name, by, want) in [
        ("mode-value", "mode = \"lan\"", "delay.mode"),
        (
            "mode-contradicts-kind",
            "mode = \"network\"\nkind = \"constant\"\ndelay_s = 0.1",
            "delay.mode",
        ),
        (
            "emulated-network",
            "mode = \"emulated\"\nkind = \"network\"",
            "delay.mode",
        ),
        ("value", "kind = \"network\"\ndelay_s = 0.1", "delay_s"),
    ] {
        let path = dir.join(format!("{name}.toml"));
        std::fs::write(&path, text.replacen("kind = \"network\"", by, 1)).expect("write");
        let err = teleop_exit_2(&["sim", "--scenario", common::arg(&path)]);
        assert!(err.contains(want), "{name}: {err}");
    }
}
