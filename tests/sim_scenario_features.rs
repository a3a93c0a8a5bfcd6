//! Scenario features beyond the built-ins: torque limit, tanh switching, stepwise delay,
//! friction and sinusoid disturbances, model error, all parsed from TOML and run.

use teleop::scenario::{self, Overrides};
use teleop::sim;

const FILE: &str = r#"
name = "features"

[run]
rate_hz = 2000.0
duration_s = 6.0
rk4_substeps = 2
metrics_window_start_s = 3.0

[controller]
kind = "smc-dob"
lambda = [40.0, 40.0]
switching_gain = 0.5
switching = "tanh"
boundary = 0.05
torque_limit_nm = [200.0, 60.0]

[controller.observer]
x = [0.02, 0.0, 0.0, 0.02]

[delay]
kind = "steps"
segments = [{ until_s = 2.0, delay_s = 0.2 }, { until_s = 4.0, delay_s = 0.3 }, { until_s = 10.0, delay_s = 0.1 }]

[master.trajectory]
kind = "sine"
amplitude_rad = [0.3, -0.2]
omega_rad_s = 2.0

[initial]
q_s_rad = [0.1, 0.0]
q_m_rad = [0.1, 0.0]

[arm.true]
m1_kg = 10.5

[safety]
# The delay steps make the delayed reference jump (0.06 rad on joint 1 at 2 s), which this
# law recovers slowly: beyond the default 0.02 rad following-error window. This test is
# about the sections parsing and running, so the window is the paper experiments' 0.5.
following_error_rad = [0.5, 0.5]
following_error_s = 0.01

[[disturbance]]
kind = "sinusoid"
amplitude_nm = [2.0, 0.5]
frequency_hz = 1.5

[[disturbance]]
kind = "friction"
viscous_nm_s_per_rad = [0.4, 0.2]
coulomb_nm = [1.0, 0.3]
"#;

/// [`FILE`] with `replace` replaced by `by` is refused with a message that starts with
/// `message`.
fn assert_edit_refused(replace: &str, by: &str, message: &str) {
    assert!(FILE.contains(replace), "test setup: `{replace}`");
    let err = scenario::parse(&FILE.replace(replace, by), "x", None, &Overrides::default())
        .unwrap_err()
        .to_string();
    assert!(err.starts_with(message), "{err}");
}

#[test]
fn a_scenario_using_every_section_parses_and_runs() {
    let s = scenario::parse(FILE, "features.toml", None, &Overrides::default()).expect("valid");
    assert_eq!(s.name, "features");
    assert_eq!(s.disturbance.terms().len(), 2);
    assert_eq!(s.arm.truth.m1_kg, 10.5);
    assert_eq!(s.arm.nominal.m1_kg, 10.0);
    assert_eq!(s.delay.profile.delay_ns(3_000_000_000), 300_000_000);
    assert_eq!(s.safety.following_error.window_rad[1], 0.5);
    assert_eq!(s.safety.following_error.time_ns, 10_000_000);
    let run = sim::run(&s, None).expect("starts");
    assert!(run.failure.is_none(), "{:?}", run.failure);
    let summary = sim::summarize(&s, &run);
    assert_eq!(summary.ticks, 12_000);
    assert_eq!(summary.window_samples, 6_000);
    // The limit clips (the joint-2 start-up and delay-step demands exceed 60 N m) and
    // is never exceeded.
    assert!(summary.torque_limit_hits > 0);
    assert!(summary.torque_peak_run_nm[0] <= 200.0 && summary.torque_peak_run_nm[1] <= 60.0);
    // Bounded tracking despite friction, the sinusoid and the model error. (Joint 1 keeps
    // most of the ~0.06 rad jump of the delayed reference at the 2 s delay step: without
    // a term proportional to S, delta = 0.5 recovers it only slowly; see the docs.)
    let rms = summary.tracking_rms_rad;
    assert!(rms[0] < 0.15 && rms[1] < 0.02, "tracking RMS {rms:?} rad");
}

#[test]
fn defaults_fill_optional_sections() {
    let minimal = r#"
[controller]
kind = "smc"
lambda = [150.0, 150.0]
switching_gain = 7.0

[delay]
kind = "constant"
delay_s = 1.0
"#;
    let s =
        scenario::parse(minimal, "dir/minimal.toml", None, &Overrides::default()).expect("valid");
    assert_eq!(s.name, "minimal");
    assert_eq!(
        (
            s.run.rate_hz,
            s.run.duration_s,
            s.run.rk4_substeps,
            s.run.window_start_s
        ),
        (1000.0, 20.0, 4, 2.0)
    );
    assert_eq!(s.arm.truth, rt_core::TwoLinkArm::PAPER);
    assert!(s.disturbance.terms().is_empty());
    assert!(s.controller.torque_limit.limit_nm.is_none());
}

#[test]
fn switching_boundary_must_match_the_switching_function() {
    assert_edit_refused(
        "switching = \"tanh\"",
        "switching = \"sign\"",
        "controller.boundary: only used with",
    );
    assert_edit_refused("boundary = 0.05\n", "", "controller.boundary: required");
}

#[test]
fn delay_segments_must_increase() {
    assert_edit_refused(
        "until_s = 4.0",
        "until_s = 1.0",
        "delay.segments[1].until_s = 1 is out of range",
    );
}

#[test]
fn too_large_a_delay_line_is_refused_with_the_numbers() {
    let o = Overrides {
        rate_hz: Some(100_000.0),
        ..Overrides::default()
    };
    let err = scenario::load("paper-exp-smc", &o).unwrap_err().to_string();
    assert!(
        err.starts_with("delay: a maximum delay of 1.2 s at 100000 Hz needs a delay line of"),
        "{err}"
    );
}
