//! The scenario module's unit tests: parsing, range errors, overrides and defaults.

use rt_core::safety::MasterWatchdogConfig;
use rt_core::{DelayModel, DelayProfile, ReferenceShaping, TwoLinkArm, Vector};

use super::*;

/// The built-in `name` with the first `replace` replaced by `by`, parsed.
fn edited(name: &str, replace: &str, by: &str) -> Result<Scenario, ScenarioError> {
    let text = builtin_text(name).expect("built-in");
    assert!(
        text.contains(replace),
        "test setup: `{replace}` not in the file"
    );
    parse(
        &text.replacen(replace, by, 1),
        "test",
        None,
        &Overrides::default(),
    )
}

fn with(replace: &str, by: &str) -> Result<Scenario, ScenarioError> {
    edited("paper-sim-smc-dob", replace, by)
}

#[test]
fn every_builtin_parses() {
    for name in builtin_names() {
        let any = load_any(name, &Overrides::default()).expect(name);
        assert_eq!(any.name(), name);
        let warnings = crate::with_scenario!(&any, s => s.warnings.clone());
        assert!(warnings.is_empty(), "{name}: {warnings:?}");
    }
}

#[test]
fn x_layout_selects_the_reading() {
    let row = with("x_layout = \"row-major\"", "x_layout = \"row-major\"").expect("valid");
    let col = with("x_layout = \"row-major\"", "x_layout = \"column-major\"").expect("valid");
    assert_eq!(row.controller.observer_x.expect("dob")[(1, 0)], -0.02);
    assert_eq!(col.controller.observer_x.expect("dob")[(0, 1)], -0.02);
}

#[test]
fn range_errors_name_field_value_and_range() {
    let err = with("lambda = [150.0, 150.0]", "lambda = [150.0, -3.0]").unwrap_err();
    assert_eq!(
        err.to_string(),
        "controller.lambda[1] = -3 is out of range: allowed is (0, 10000] 1/s"
    );
    let err = with("rk4_substeps = 1", "rk4_substeps = 0").unwrap_err();
    assert!(err.to_string().starts_with("run.rk4_substeps = 0"), "{err}");
    let err = with("x = [0.02, 0.0, -0.02, 0.02]", "x = [1.0, 2.0, 2.0, 4.0]").unwrap_err();
    assert!(err.to_string().contains("singular"), "{err}");
}

#[test]
fn unknown_keys_and_bad_kinds_are_located_toml_errors() {
    let err = with("rate_hz = 1000.0", "rate_hz = 1000.0\nrate_khz = 1.0").unwrap_err();
    let msg = err.to_string();
    assert!(msg.contains("rate_khz") && msg.contains("line"), "{msg}");
    let err = with("kind = \"paper-eq46\"", "kind = \"paper-eq47\"").unwrap_err();
    assert!(err.to_string().contains("paper-eq47"), "{err}");
}

#[test]
fn overrides_are_checked_and_labelled() {
    let text = builtin_text("paper-sim-smc-dob").expect("built-in");
    let o = Overrides {
        rate_hz: Some(10.0),
        ..Overrides::default()
    };
    let err = parse(text, "x", None, &o).unwrap_err().to_string();
    assert!(
        err.starts_with("run.rate_hz (from --rate-hz) = 10"),
        "{err}"
    );
    let o = Overrides {
        delay: Some(DelayOverride::PaperPiecewise),
        duration_s: Some(40.0),
        rate_hz: Some(4000.0),
        ..Overrides::default()
    };
    let s = parse(text, "x", None, &o).expect("valid");
    assert_eq!(s.delay.profile, DelayProfile::PaperPiecewise);
    assert_eq!((s.run.period_ns, s.run.ticks), (250_000, 160_000));
}

#[test]
fn safety_sections_default_and_are_range_checked() {
    let s = load("paper-sim-smc-dob", &Overrides::default()).expect("built-in");
    assert!(s.faults.is_none());
    assert_eq!(s.limits.tau_max_nm[0], f64::MAX);
    assert_eq!(s.safety.master_watchdog, MasterWatchdogConfig::DEFAULT);
    let extra = |section: &str| with("g_mps2 = 9.8\n", &format!("g_mps2 = 9.8\n{section}\n"));
    let err = extra("[limits]\nq_min_rad = [0.0, 0.0]\nq_max_rad = [1.0, -1.0]").unwrap_err();
    assert_eq!(
        err.to_string(),
        "limits.q_max_rad[1] = -1 is out of range: allowed is > limits.q_min_rad[1] = 0 rad"
    );
    let err = extra("[safety]\nhold_timeout_s = 0.0").unwrap_err();
    assert_eq!(
        err.to_string(),
        "safety.hold_timeout_s = 0 is out of range: allowed is (0, 10] s"
    );
    let err = extra("[faults]\nmaster_loss_rate = 1.5").unwrap_err();
    assert!(
        err.to_string().starts_with("faults.master_loss_rate = 1.5"),
        "{err}"
    );
    let err = extra("[faults]\nnan_master_ticks = [1, -2]").unwrap_err();
    assert!(
        err.to_string()
            .starts_with("faults.nan_master_ticks[1] = -2"),
        "{err}"
    );
    let err = extra("[faults]\nmaster_stall = { start_s = 1.0, duration_s = 0.0 }").unwrap_err();
    assert!(
        err.to_string()
            .starts_with("faults.master_stall.duration_s = 0"),
        "{err}"
    );
    let s = extra("[faults]\nnan_master_ticks = [5, 3, 5]\n[safety]\nplant_missed_periods = 7")
        .expect("valid");
    assert_eq!(s.faults.expect("faults").nan_master_ticks, vec![3, 5]);
    assert_eq!(s.safety.plant_missed_periods, 7);
}

#[test]
fn true_arm_defaults_to_nominal_field_by_field() {
    let s = with("g_mps2 = 9.8\n", "g_mps2 = 9.8\n[arm.true]\nm2_kg = 6.0\n").expect("valid");
    assert_eq!(
        s.arm.truth,
        TwoLinkArm {
            m2_kg: 6.0,
            ..TwoLinkArm::PAPER
        }
    );
}

fn robust_with(replace: &str, by: &str) -> Result<Scenario, ScenarioError> {
    edited("robust-sim-tv", replace, by)
}

#[test]
fn robust_fields_are_range_checked_and_only_allowed_where_used() {
    let ok = robust_with("", "").expect("valid");
    assert_eq!(ok.controller.kind, ControllerKind::RobustSmcDob);
    assert_eq!(
        ok.controller.reaching_gain,
        Some(Vector::<JOINTS>::new(300.0, 30.0))
    );
    assert_eq!(ok.controller.shaping, Some(ReferenceShaping::DEFAULT));
    assert_eq!(ok.delay_change_settle_s, Some(0.5));
    let cases = [
        (
            "reaching_gain = [300.0, 30.0]",
            "reaching_gain = [300.0, 0.0]",
            "controller.reaching_gain[1] = 0 is out of range: allowed is (0, 1000000] N m s/rad",
        ),
        (
            "max_accel_rad_s2 = 4.5",
            "max_accel_rad_s2 = -1.0",
            "controller.reference.max_accel_rad_s2 = -1 is out of range: allowed is (0, 10000] rad/s^2",
        ),
        (
            "min_transition_s = 0.4",
            "min_transition_s = 20.0",
            "controller.reference.min_transition_s = 20 is out of range: allowed is (0, 10] s",
        ),
        (
            "delay_change_settle_s = 0.5",
            "delay_change_settle_s = -0.5",
            "metrics.delay_change_settle_s = -0.5 is out of range: allowed is [0, 10] s",
        ),
    ];
    for (replace, by, message) in cases {
        let err = robust_with(replace, by).unwrap_err().to_string();
        assert_eq!(err, message);
    }
    let missing = robust_with("reaching_gain = [300.0, 30.0]", "").unwrap_err();
    assert!(
        missing.to_string().contains("controller.reaching_gain"),
        "{missing}"
    );
    let bad_model = robust_with(
        "kind = \"paper-piecewise\"",
        "kind = \"paper-piecewise\"\nmodel = \"fifo\"",
    );
    assert!(bad_model.unwrap_err().to_string().contains("arrival"));
    let arrival = robust_with(
        "kind = \"paper-piecewise\"",
        "kind = \"paper-piecewise\"\nmodel = \"arrival\"",
    )
    .expect("valid");
    assert_eq!(arrival.delay.model, DelayModel::Arrival);
    assert_eq!(arrival.delay.label, "paper-piecewise,arrival");
    // The robust law's fields on a paper law are an error, not ignored.
    let on_paper = with(
        "switching = \"sign\"",
        "switching = \"sign\"\nreaching_gain = [1.0, 1.0]",
    );
    assert!(
        on_paper
            .unwrap_err()
            .to_string()
            .contains("only used with kind = \"robust-smc-dob\"")
    );
}
