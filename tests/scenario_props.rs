//! Property tests of the scenario parser: arbitrary text never panics, and an arbitrary
//! value in any numeric field (NaN, infinities, extremes, wrong types) is either accepted
//! or rejected with an error that names that field.

use proptest::prelude::*;
use teleop::scenario::{self, Overrides};

/// A scenario with every section and every numeric field, each value a `@i@` slot.
const TEMPLATE: &str = r#"
name = "props"
[run]
rate_hz = @0@
duration_s = @1@
rk4_substeps = @2@
metrics_window_start_s = @3@

[controller]
kind = "smc-dob"
lambda = [@4@, 150.0]
switching_gain = @5@
switching = "saturation"
boundary = @6@
torque_limit_nm = [@7@, 100.0]

[controller.observer]
x = [@8@, 0.0, -0.02, 0.02]

[delay]
kind = "constant"
delay_s = @9@

[master.trajectory]
kind = "sine"
amplitude_rad = [@10@, 0.5]
omega_rad_s = @11@

[initial]
q_s_rad = [@12@, 0.0]
qd_s_rad_s = [@13@, 0.0]
q_m_rad = [@14@, 0.0]

[arm.nominal]
m1_kg = @15@
l2_m = @16@
g_mps2 = @17@

[[disturbance]]
kind = "sinusoid"
amplitude_nm = [@18@, 0.0]
frequency_hz = @19@
phase_rad = @20@

[limits]
q_min_rad = [@21@, -3.2]
q_max_rad = [@22@, 3.2]
qd_max_rad_s = [@23@, 10.0]
qdd_max_rad_s2 = [@24@, 1000.0]
torque_nm = [@25@, 2000.0]
force_n = @26@

[safety]
hold_timeout_s = @27@
stop_timeout_s = @28@
ramp_s = @29@
blend_s = @30@
blend_speed_rad_s = @31@
blend_accel_rad_s2 = @32@
plant_missed_periods = @33@
future_tolerance_s = @34@
safe_stop_kp_nm_per_rad = [@35@, 400.0]
safe_stop_kd_nm_s_per_rad = [@36@, 150.0]
brake_after_periods = @37@
brake_damping_nm_s_per_rad = [@38@, 10.0]
drive_damping_after_periods = @50@
drive_damping_nm_s_per_rad = [@51@, 10.0]

[faults]
master_stall = { start_s = @39@, duration_s = @40@ }
nan_master_ticks = [@41@]
out_of_range_master_ticks = [@42@]
delay_spike = { start_s = @43@, duration_s = @44@, delay_s = @45@ }
master_loss_rate = @46@
seed = @47@
plant_state_stall = { start_s = @48@, duration_s = @49@ }
"#;

/// Per slot: a valid value, whether the field is an integer, and the names an error
/// about it may carry (its dotted path first; fields checked against each other also
/// name the other one). A value of the wrong type in a table picked by its `kind`
/// (`[delay]`, `[master.trajectory]`, `[[disturbance]]`) is reported by the toml crate at
/// the table's header, with the expected type, not at the key: those name the table.
const SLOTS: [(&str, bool, &[&str]); 52] = [
    ("1000.0", false, &["run.rate_hz", "delay"]),
    (
        "2.0",
        false,
        &["run.duration_s", "run.metrics_window_start_s"],
    ),
    ("1", true, &["run.rk4_substeps"]),
    ("0.5", false, &["run.metrics_window_start_s"]),
    ("150.0", false, &["controller.lambda"]),
    ("0.2", false, &["controller.switching_gain"]),
    ("0.2", false, &["controller.boundary"]),
    ("200.0", false, &["controller.torque_limit_nm"]),
    ("0.02", false, &["controller.observer.x"]),
    ("1.0", false, &["delay.delay_s", "delay", "[delay]"]),
    (
        "0.5",
        false,
        &["master.trajectory.amplitude_rad", "[master.trajectory]"],
    ),
    (
        "1.0",
        false,
        &["master.trajectory.omega_rad_s", "[master.trajectory]"],
    ),
    ("0.0", false, &["initial.q_s_rad"]),
    ("0.0", false, &["initial.qd_s_rad_s"]),
    ("0.0", false, &["initial.q_m_rad"]),
    ("10.0", false, &["arm.nominal.m1_kg"]),
    ("0.5", false, &["arm.nominal.l2_m"]),
    ("9.8", false, &["arm.nominal.g_mps2"]),
    (
        "1.0",
        false,
        &["disturbance[0].amplitude_nm", "[[disturbance]]"],
    ),
    (
        "2.0",
        false,
        &["disturbance[0].frequency_hz", "[[disturbance]]"],
    ),
    (
        "0.0",
        false,
        &["disturbance[0].phase_rad", "[[disturbance]]"],
    ),
    ("-3.2", false, &["limits.q_min_rad", "limits.q_max_rad"]),
    ("3.2", false, &["limits.q_max_rad"]),
    ("10.0", false, &["limits.qd_max_rad_s"]),
    ("1000.0", false, &["limits.qdd_max_rad_s2"]),
    ("2000.0", false, &["limits.torque_nm"]),
    ("50.0", false, &["limits.force_n"]),
    ("0.05", false, &["safety.hold_timeout_s"]),
    ("0.5", false, &["safety.stop_timeout_s"]),
    ("0.2", false, &["safety.ramp_s"]),
    ("0.2", false, &["safety.blend_s"]),
    ("0.5", false, &["safety.blend_speed_rad_s"]),
    ("1.0", false, &["safety.blend_accel_rad_s2"]),
    ("3", true, &["safety.plant_missed_periods"]),
    ("0.0", false, &["safety.future_tolerance_s"]),
    ("400.0", false, &["safety.safe_stop_kp_nm_per_rad"]),
    ("150.0", false, &["safety.safe_stop_kd_nm_s_per_rad"]),
    ("5", true, &["safety.brake_after_periods"]),
    ("50.0", false, &["safety.brake_damping_nm_s_per_rad"]),
    ("1.0", false, &["faults.master_stall.start_s"]),
    ("0.2", false, &["faults.master_stall.duration_s"]),
    ("100", true, &["faults.nan_master_ticks"]),
    ("200", true, &["faults.out_of_range_master_ticks"]),
    ("1.0", false, &["faults.delay_spike.start_s"]),
    ("0.1", false, &["faults.delay_spike.duration_s"]),
    ("1.3", false, &["faults.delay_spike.delay_s"]),
    ("0.1", false, &["faults.master_loss_rate"]),
    ("7", true, &["faults.seed"]),
    ("1.5", false, &["faults.plant_state_stall.start_s"]),
    ("0.1", false, &["faults.plant_state_stall.duration_s"]),
    ("2", true, &["safety.drive_damping_after_periods"]),
    ("50.0", false, &["safety.drive_damping_nm_s_per_rad"]),
];

fn fill(slot: usize, value: &str) -> String {
    let mut text = TEMPLATE.to_string();
    for (i, (default, _, _)) in SLOTS.iter().enumerate() {
        let v = if i == slot { value } else { default };
        text = text.replace(&format!("@{i}@"), v);
    }
    text
}

fn toml_float(v: f64) -> String {
    if v.is_nan() {
        "nan".into()
    } else if v.is_infinite() {
        if v > 0.0 { "inf".into() } else { "-inf".into() }
    } else {
        format!("{v:?}")
    }
}

fn parse(text: &str) -> Result<scenario::Scenario, scenario::ScenarioError> {
    scenario::parse(text, "props", None, &Overrides::default())
}

#[test]
fn the_template_with_its_defaults_parses() {
    let s = parse(&fill(usize::MAX, "")).expect("valid template");
    let f = s.faults.expect("faults section");
    assert_eq!(f.nan_master_ticks, vec![100]);
    assert_eq!(s.safety.plant_missed_periods, 3);
    assert_eq!(s.safety.drive_damping_after_periods, 2);
    assert_eq!(s.limits.tau_max_nm[0], 2000.0);
}

fn any_float() -> impl Strategy<Value = f64> {
    prop_oneof![
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(f64::NEG_INFINITY),
        Just(0.0),
        Just(-0.0),
        Just(f64::MAX),
        Just(f64::MIN_POSITIVE),
        -10.0..10.0_f64,
        -1e7..1e7_f64,
        any::<f64>(),
    ]
}

/// The error must name the slot's field: by its dotted path (range errors) or, for a
/// value of the wrong type, by its key in the located TOML message.
fn assert_names_field(slot: usize, value: &str, err: &scenario::ScenarioError) {
    let msg = err.to_string();
    let names = SLOTS[slot].2;
    let key = names[0].rsplit('.').next().expect("key");
    let key = key.split('[').next().expect("key");
    assert!(
        names.iter().any(|n| msg.contains(n)) || msg.contains(key),
        "slot {slot} = {value}: `{msg}` names none of {names:?}"
    );
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 512, ..ProptestConfig::default() })]

    #[test]
    fn any_float_in_any_field_is_accepted_or_names_the_field(
        slot in 0..SLOTS.len(),
        v in any_float(),
    ) {
        let value = if SLOTS[slot].1 && v.is_finite() && v.fract() == 0.0 && v.abs() < 9e18 {
            format!("{}", v as i64)
        } else {
            toml_float(v)
        };
        match parse(&fill(slot, &value)) {
            Err(e) => assert_names_field(slot, &value, &e),
            Ok(_) => prop_assert!(v.is_finite(), "slot {} accepted {}", slot, value),
        }
    }

    #[test]
    fn any_integer_in_any_field_is_accepted_or_names_the_field(
        slot in 0..SLOTS.len(),
        v in prop_oneof![Just(i64::MIN), Just(i64::MAX), Just(0_i64), -5..5_i64, any::<i64>()],
    ) {
        let value = v.to_string();
        if let Err(e) = parse(&fill(slot, &value)) {
            assert_names_field(slot, &value, &e);
        }
    }

    #[test]
    fn any_string_in_any_field_is_rejected_naming_it(
        slot in 0..SLOTS.len(),
        s in "[a-z0-9 ]{0,8}",
    ) {
        let value = format!("\"{s}\"");
        let e = parse(&fill(slot, &value)).expect_err("a string is never a number");
        assert_names_field(slot, &value, &e);
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    /// Arbitrary TOML-ish text: never a panic; an error always says something.
    #[test]
    fn arbitrary_text_never_panics(text in r#"[\[\]a-z_.=" 0-9\n{},+-]{0,300}"#) {
        if let Err(e) = parse(&text) {
            prop_assert!(!e.to_string().is_empty());
        }
    }

    /// The valid template with a random line replaced by arbitrary text.
    #[test]
    fn a_corrupted_line_never_panics(line in 0..90_usize, junk in r#"[\[\]a-z_.=" 0-9{},+-]{0,40}"#) {
        let text = fill(usize::MAX, "");
        let corrupted: Vec<&str> = text
            .lines()
            .enumerate()
            .map(|(i, l)| if i == line { junk.as_str() } else { l })
            .collect();
        if let Err(e) = parse(&corrupted.join("\n")) {
            prop_assert!(!e.to_string().is_empty());
        }
    }
}
