//! The schema table of `docs/scenario.md`, generated from the constants the checks use
//! ([`defaults`], [`ranges`] and the core's), so the document cannot drift from the code:
//! a test asserts the document contains [`schema_table`] verbatim.

use std::fmt::Write as _;

use plant_sim::MAX_DISTURBANCE_TERMS;
use rt_core::MAX_DELAY_SEGMENTS;

use super::check::Range;
use super::ranges::{MAX_FAULT_SEED, MAX_FAULT_TICKS};
use super::{JOINTS, MAX_DELAY_LINE_SAMPLES, MAX_TICKS, defaults, ranges};
use crate::safety_profile as profile;

/// `1000.0`, `0.01`: a number as TOML writes it.
fn num(v: f64) -> String {
    format!("{v:?}")
}

/// `[50.0, 10.0]`: a per-joint default.
fn per_joint(v: &[f64]) -> String {
    let parts: Vec<String> = v.iter().map(|&x| num(x)).collect();
    format!("[{}]", parts.join(", "))
}

/// `[v, v]`: the same default on every joint.
fn every_joint(v: f64) -> String {
    per_joint(&[v; JOINTS])
}

/// A duration of the core in ns, as the file's seconds.
fn seconds(ns: i64) -> String {
    num(ns as f64 / 1e9)
}

/// The profile's default of a period threshold: `rt 3 periods, non-rt 150 ms`.
fn threshold(rt_periods: u32, non_rt_ms: f64) -> String {
    format!("the profile's: rt {rt_periods} periods, non-rt {non_rt_ms} ms")
}

/// The rows of one table: field, type, default, allowed.
struct Table(String);

impl Table {
    fn row(&mut self, field: &str, ty: &str, default: &str, allowed: &str) {
        writeln!(self.0, "| `{field}` | {ty} | {default} | {allowed} |").expect("a String");
    }

    fn range(&mut self, field: &str, ty: &str, default: &str, range: Range) {
        self.row(field, ty, default, &range.describe());
    }
}

/// The markdown table of every field: its dotted path, type, default and allowed range.
///
/// ```
/// let table = teleop::scenario::schema_table();
/// assert!(table.contains("| `run.rate_hz` | float | 1000.0 | [50, 100000] Hz |"));
/// ```
pub fn schema_table() -> String {
    let mut t = Table(String::from(
        "| Field | Type | Default | Allowed |\n| --- | --- | --- | --- |\n",
    ));
    top_and_run(&mut t);
    controller(&mut t);
    delay_and_master(&mut t);
    arm_and_disturbance(&mut t);
    limits(&mut t);
    safety(&mut t);
    faults(&mut t);
    t.0
}

fn top_and_run(t: &mut Table) {
    t.row("name", "string", "the file's stem", "any");
    t.row("description", "string", "empty", "any");
    t.range(
        "run.rate_hz",
        "float",
        &num(defaults::RATE_HZ),
        ranges::RATE_HZ,
    );
    let duration = format!(
        "{}, and `rate_hz * duration_s` <= {MAX_TICKS} ticks",
        ranges::DURATION_S.describe()
    );
    t.row(
        "run.duration_s",
        "float",
        &num(defaults::DURATION_S),
        &duration,
    );
    t.range(
        "run.rk4_substeps",
        "integer",
        &defaults::RK4_SUBSTEPS.to_string(),
        ranges::RK4_SUBSTEPS,
    );
    let window = format!(
        "{}, and before `run.duration_s`",
        ranges::METRICS_WINDOW_START_S.describe()
    );
    let start = num(defaults::METRICS_WINDOW_START_S);
    t.row("run.metrics_window_start_s", "float", &start, &window);
}

fn controller(t: &mut Table) {
    let kinds = "`\"smc\"` (eq. 10), `\"smc-dob\"` (eq. 14), `\"robust-smc-dob\"` (eq. 14 + `-K S`, smooth reference)";
    t.row("controller.kind", "string", "required", kinds);
    t.range(
        "controller.lambda",
        "[float; 2]",
        "required",
        ranges::LAMBDA,
    );
    let gain = ranges::SWITCHING_GAIN;
    t.range("controller.switching_gain", "float", "required", gain);
    let switching = "`\"sign\"`, `\"saturation\"` (eq. 47), `\"tanh\"`";
    t.row("controller.switching", "string", "`\"sign\"`", switching);
    let boundary = format!(
        "{}; required with saturation and tanh, not allowed with sign",
        ranges::BOUNDARY.describe()
    );
    t.row("controller.boundary", "float", "none", &boundary);
    let limit = ranges::CONTROLLER_TORQUE_LIMIT_NM;
    t.range("controller.torque_limit_nm", "[float; 2]", "off", limit);
    let reaching = format!("{}; robust-smc-dob only", ranges::REACHING_GAIN.describe());
    t.row(
        "controller.reaching_gain",
        "[float; 2]",
        "required",
        &reaching,
    );
    let d = defaults::REFERENCE;
    for (key, default, range) in [
        (
            "max_accel_rad_s2",
            d.max_accel_rad_s2,
            ranges::REFERENCE_MAX_ACCEL,
        ),
        (
            "min_transition_s",
            d.min_transition_s,
            ranges::REFERENCE_MIN_TRANSITION,
        ),
        (
            "jump_tolerance_rad",
            d.jump_tolerance_rad,
            ranges::REFERENCE_JUMP_RAD,
        ),
        (
            "jump_tolerance_rad_s",
            d.jump_tolerance_rad_s,
            ranges::REFERENCE_JUMP_RAD_S,
        ),
    ] {
        let allowed = format!("{}; robust-smc-dob only", range.describe());
        t.row(
            &format!("controller.reference.{key}"),
            "float",
            &num(default),
            &allowed,
        );
    }
    let x = format!(
        "each in {}, invertible; smc-dob and robust-smc-dob (required), not smc",
        ranges::OBSERVER_X.describe()
    );
    t.row("controller.observer.x", "[float; 4]", "required", &x);
    let layouts = "`\"row-major\"`, `\"column-major\"`";
    t.row(
        "controller.observer.x_layout",
        "string",
        "`\"row-major\"`",
        layouts,
    );
}

fn delay_and_master(t: &mut Table) {
    let line = format!(
        "the largest delay at `run.rate_hz` fits a delay line of {MAX_DELAY_LINE_SAMPLES} samples"
    );
    t.row("delay", "table", "required", &line);
    let kinds = "`\"constant\"`, `\"paper-piecewise\"`, `\"steps\"`";
    t.row("delay.kind", "string", "required", kinds);
    let constant = format!("{}; constant only", ranges::DELAY_S.describe());
    t.row("delay.delay_s", "float", "required", &constant);
    let segments = format!(
        "1 to {MAX_DELAY_SEGMENTS} `{{ until_s, delay_s }}`; steps only; `until_s` in {} increasing, `delay_s` in {}",
        ranges::SEGMENT_UNTIL_S.describe(),
        ranges::DELAY_S.describe()
    );
    t.row("delay.segments", "array of tables", "required", &segments);
    let models = "`\"paper\"` (`q_m(t - T(t))`), `\"arrival\"` (FIFO: holds, then bursts)";
    t.row("delay.model", "string", "`\"paper\"`", models);
    let settle = ranges::DELAY_CHANGE_SETTLE_S;
    t.range("metrics.delay_change_settle_s", "float", "off", settle);
    t.row(
        "master.trajectory.kind",
        "string",
        "`\"sine\"`",
        "`\"sine\"`, `\"csv\"`",
    );
    let amplitude = every_joint(defaults::MASTER_AMPLITUDE_RAD);
    let range = ranges::MASTER_AMPLITUDE;
    t.range(
        "master.trajectory.amplitude_rad",
        "[float; 2]",
        &amplitude,
        range,
    );
    let omega = num(defaults::MASTER_OMEGA_RAD_S);
    t.range(
        "master.trajectory.omega_rad_s",
        "float",
        &omega,
        ranges::MASTER_OMEGA,
    );
    let csv = "csv only: rows `t, q_1, q_2`, relative to the scenario file";
    t.row("master.trajectory.file", "string", "required", csv);
    let zero = every_joint(defaults::INITIAL);
    t.range("initial.q_s_rad", "[float; 2]", &zero, ranges::INITIAL_Q);
    t.range(
        "initial.qd_s_rad_s",
        "[float; 2]",
        &zero,
        ranges::INITIAL_QD,
    );
    let q_m = format!(
        "{}; for csv: equal to the first row",
        ranges::INITIAL_Q.describe()
    );
    t.row("initial.q_m_rad", "[float; 2]", &zero, &q_m);
}

fn arm_and_disturbance(t: &mut Table) {
    let a = defaults::ARM_NOMINAL;
    for (key, default, range) in [
        ("m1_kg", a.m1_kg, ranges::ARM_MASS),
        ("m2_kg", a.m2_kg, ranges::ARM_MASS),
        ("l1_m", a.l1_m, ranges::ARM_LENGTH),
        ("l2_m", a.l2_m, ranges::ARM_LENGTH),
        ("g_mps2", a.g_mps2, ranges::ARM_GRAVITY),
    ] {
        t.range(&format!("arm.nominal.{key}"), "float", &num(default), range);
        t.range(
            &format!("arm.true.{key}"),
            "float",
            "`arm.nominal`'s",
            range,
        );
    }
    let kinds = format!(
        "`\"paper-eq46\"`, `\"sinusoid\"`, `\"friction\"`; at most {MAX_DISTURBANCE_TERMS} terms, summed"
    );
    t.row("disturbance[].kind", "string", "none", &kinds);
    let amplitude = ranges::SINUSOID_AMPLITUDE;
    t.range(
        "disturbance[].amplitude_nm",
        "[float; 2]",
        "required",
        amplitude,
    );
    let frequency = ranges::SINUSOID_FREQUENCY;
    t.range("disturbance[].frequency_hz", "float", "required", frequency);
    let phase = num(defaults::SINUSOID_PHASE_RAD);
    t.range(
        "disturbance[].phase_rad",
        "float",
        &phase,
        ranges::SINUSOID_PHASE,
    );
    let zero = every_joint(defaults::FRICTION_COEFFICIENT);
    let viscous = ranges::FRICTION_VISCOUS;
    t.range(
        "disturbance[].viscous_nm_s_per_rad",
        "[float; 2]",
        &zero,
        viscous,
    );
    t.range(
        "disturbance[].coulomb_nm",
        "[float; 2]",
        &zero,
        ranges::FRICTION_COULOMB,
    );
    let scale = num(defaults::FRICTION_VELOCITY_SCALE_RAD_S);
    let range = ranges::FRICTION_VELOCITY_SCALE;
    t.range("disturbance[].velocity_scale_rad_s", "float", &scale, range);
}

fn limits(t: &mut Table) {
    let position = format!(
        "{}, `q_min_rad < q_max_rad` per joint",
        ranges::LIMIT_POSITION.describe()
    );
    t.row("limits.q_min_rad", "[float; 2]", "unchecked", &position);
    t.row("limits.q_max_rad", "[float; 2]", "unchecked", &position);
    t.range(
        "limits.qd_max_rad_s",
        "[float; 2]",
        "unchecked",
        ranges::LIMIT_QD,
    );
    t.range(
        "limits.qdd_max_rad_s2",
        "[float; 2]",
        "unchecked",
        ranges::LIMIT_QDD,
    );
    t.range(
        "limits.torque_nm",
        "[float; 2]",
        "unchecked",
        ranges::LIMIT_TORQUE,
    );
    t.range("limits.force_n", "float", "unchecked", ranges::LIMIT_FORCE);
}

fn safety(t: &mut Table) {
    let profiles = "`\"auto\"` (rt on a PREEMPT_RT kernel), `\"rt\"`, `\"non-rt\"`; `--safety-profile` overrides";
    t.row("safety.profile", "string", "`\"auto\"`", profiles);
    let w = defaults::MASTER_WATCHDOG;
    for (key, default, range) in [
        (
            "hold_timeout_s",
            seconds(w.hold_timeout_ns),
            ranges::HOLD_TIMEOUT,
        ),
        (
            "stop_timeout_s",
            seconds(w.stop_timeout_ns),
            ranges::STOP_TIMEOUT,
        ),
        ("ramp_s", seconds(w.ramp_ns), ranges::RAMP),
        ("blend_s", seconds(w.blend_ns), ranges::BLEND),
        (
            "blend_speed_rad_s",
            num(w.blend_speed_radps),
            ranges::BLEND_SPEED,
        ),
        (
            "blend_accel_rad_s2",
            num(w.blend_accel_radps2),
            ranges::BLEND_ACCEL,
        ),
    ] {
        t.range(&format!("safety.{key}"), "float", &default, range);
    }
    for (key, rt, non_rt_ms, max) in [
        (
            "plant_missed_periods",
            profile::RT_PLANT_MISSED_PERIODS,
            profile::NON_RT_PLANT_MISSED_MS,
            ranges::MAX_PLANT_PERIODS,
        ),
        (
            "brake_after_periods",
            profile::RT_BRAKE_AFTER_PERIODS,
            profile::NON_RT_BRAKE_AFTER_MS,
            ranges::MAX_PLANT_PERIODS,
        ),
        (
            "peer_stale_periods",
            profile::RT_PEER_STALE_PERIODS,
            profile::NON_RT_PEER_STALE_MS,
            ranges::MAX_PEER_PERIODS,
        ),
        (
            "escalation_periods",
            profile::RT_ESCALATION_PERIODS,
            profile::NON_RT_ESCALATION_MS,
            ranges::MAX_PEER_PERIODS,
        ),
    ] {
        let allowed = format!("[1, {max}] periods");
        t.row(
            &format!("safety.{key}"),
            "integer",
            &threshold(rt, non_rt_ms),
            &allowed,
        );
    }
    let future = num(defaults::FUTURE_TOLERANCE_S);
    t.range(
        "safety.future_tolerance_s",
        "float",
        &future,
        ranges::FUTURE_TOLERANCE,
    );
    let kp = every_joint(defaults::SAFE_STOP_KP_NM_PER_RAD);
    t.range(
        "safety.safe_stop_kp_nm_per_rad",
        "[float; 2]",
        &kp,
        ranges::SAFE_STOP_KP,
    );
    let kd = every_joint(defaults::SAFE_STOP_KD_NM_S_PER_RAD);
    t.range(
        "safety.safe_stop_kd_nm_s_per_rad",
        "[float; 2]",
        &kd,
        ranges::SAFE_STOP_KD,
    );
    let brake = per_joint(&defaults::BRAKE_DAMPING_NM_S_PER_RAD);
    let range = ranges::BRAKE_DAMPING;
    t.range(
        "safety.brake_damping_nm_s_per_rad",
        "[float; 2]",
        &brake,
        range,
    );
}

fn faults(t: &mut Table) {
    let window = format!(
        "`start_s` in {}, `duration_s` in {}",
        ranges::FAULT_WINDOW_START.describe(),
        ranges::FAULT_WINDOW_DURATION.describe()
    );
    let table = "`{ start_s, duration_s }`";
    t.row("faults.master_stall", table, "none", &window);
    let ticks = format!("at most {MAX_FAULT_TICKS} ticks, each in [0, {MAX_TICKS}]");
    t.row("faults.nan_master_ticks", "[integer]", "[]", &ticks);
    t.row(
        "faults.out_of_range_master_ticks",
        "[integer]",
        "[]",
        &ticks,
    );
    let spike = format!(
        "{window}, `delay_s` in {}",
        ranges::DELAY_SPIKE_S.describe()
    );
    t.row(
        "faults.delay_spike",
        "`{ start_s, duration_s, delay_s }`",
        "none",
        &spike,
    );
    let loss = num(defaults::MASTER_LOSS_RATE);
    t.range(
        "faults.master_loss_rate",
        "float",
        &loss,
        ranges::MASTER_LOSS_RATE,
    );
    let seed = format!("[0, {MAX_FAULT_SEED}]");
    t.row(
        "faults.seed",
        "integer",
        &defaults::FAULT_SEED.to_string(),
        &seed,
    );
    t.row("faults.plant_state_stall", table, "none", &window);
}

#[cfg(test)]
mod tests {
    use super::schema_table;
    use crate::scenario::{Overrides, builtin_text, parse};

    /// The lines of `docs/scenario.md` the generated table stands between.
    const TABLE_BEGIN: &str =
        "<!-- BEGIN schema table: generated by teleop::scenario::schema_table -->\n";
    const TABLE_END: &str = "<!-- END schema table -->\n";

    /// `docs/scenario.md` holds the generated table verbatim: the document users read is
    /// the code's. `TELEOP_BLESS=1 cargo test --release --lib scenario` rewrites it there
    /// (after a deliberate change of a default or a range).
    #[test]
    fn docs_scenario_md_has_the_generated_table() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/docs/scenario.md");
        let doc = std::fs::read_to_string(path).expect("docs/scenario.md");
        let table = format!("{TABLE_BEGIN}{}{TABLE_END}", schema_table());
        if std::env::var_os("TELEOP_BLESS").is_some_and(|v| v == "1") {
            let (begin, end) = (doc.find(TABLE_BEGIN), doc.find(TABLE_END));
            let (Some(begin), Some(end)) = (begin, end) else {
                panic!("docs/scenario.md has no table markers");
            };
            let blessed = format!("{}{table}{}", &doc[..begin], &doc[end + TABLE_END.len()..]);
            std::fs::write(path, blessed).expect("write docs/scenario.md");
            return;
        }
        assert!(
            doc.contains(&table),
            "docs/scenario.md does not contain the generated schema table \
             (TELEOP_BLESS=1 rewrites it); it is:\n\n{table}"
        );
    }

    /// Every key a section accepts (serde's list in its unknown-field error) has a row.
    #[test]
    fn the_table_has_a_row_for_every_key() {
        let table = schema_table();
        let text = builtin_text("robust-sim-tv").expect("built-in");
        for section in [
            "run",
            "controller",
            "controller.reference",
            "controller.observer",
            "initial",
            "arm.nominal",
            "limits",
            "safety",
            "faults",
            "metrics",
        ] {
            let edited = format!("{text}\n[{section}]\nzz_unknown = 1\n");
            let edited = if text.contains(&format!("[{section}]\n")) {
                text.replacen(
                    &format!("[{section}]\n"),
                    &format!("[{section}]\nzz_unknown = 1\n"),
                    1,
                )
            } else {
                edited
            };
            let err = parse(&edited, "t", None, &Overrides::default())
                .expect_err("an unknown key")
                .to_string();
            let expected = err
                .split_once("expected")
                .unwrap_or_else(|| panic!("{section}: {err}"))
                .1;
            let keys: Vec<&str> = expected.split('`').skip(1).step_by(2).collect();
            assert!(!keys.is_empty(), "{section}: {err}");
            for key in keys {
                let (field, sub) = (format!("`{section}.{key}`"), format!("`{section}.{key}."));
                assert!(
                    table.contains(&format!("| {field} |")) || table.contains(&format!("| {sub}")),
                    "{section}.{key} has no row in the schema table"
                );
            }
        }
    }
}
