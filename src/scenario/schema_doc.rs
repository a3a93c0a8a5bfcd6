//! The schema table of `docs/scenario.md`, generated from the constants the checks use
//! ([`defaults`](super::defaults), [`ranges`](super::ranges) and the core's), so the
//! document cannot drift from the code: a test asserts the document contains
//! [`schema_table`] verbatim.

use std::fmt::Write as _;

use plant_sim::MAX_DISTURBANCE_TERMS;
use rt_core::MAX_DELAY_SEGMENTS;

use super::check::Range;
use super::ranges::{MAX_FAULT_SEED, MAX_FAULT_TICKS};
use super::{MAX_DELAY_LINE_SAMPLES, MAX_TICKS};
use super::{defaults as d, ranges as r};
use crate::safety_profile as profile;

/// The types of the table.
const FLOAT: &str = "float";
const INT: &str = "integer";
/// One value per joint: `N` is the arm's joint count (2 for the paper's arm).
const JOINT: &str = "[float; N]";

/// `1000.0`, `0.01`: a number as TOML writes it.
fn num(v: f64) -> String {
    format!("{v:?}")
}

/// `[50.0, 10.0]`: a per-joint default.
fn per_joint(v: &[f64]) -> String {
    let parts: Vec<String> = v.iter().map(|&x| num(x)).collect();
    format!("[{}]", parts.join(", "))
}

/// `v on every joint`: the same default on every joint.
fn every_joint(v: f64) -> String {
    format!("{} on every joint", num(v))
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
    t.range("run.rate_hz", FLOAT, &num(d::RATE_HZ), r::RATE_HZ);
    let duration = format!(
        "{}, and `rate_hz * duration_s` <= {MAX_TICKS} ticks",
        r::DURATION_S.describe()
    );
    t.row("run.duration_s", FLOAT, &num(d::DURATION_S), &duration);
    t.range(
        "run.rk4_substeps",
        INT,
        &d::RK4_SUBSTEPS.to_string(),
        r::RK4_SUBSTEPS,
    );
    let window = format!(
        "{}, and before `run.duration_s`",
        r::METRICS_WINDOW_START_S.describe()
    );
    let start = num(d::METRICS_WINDOW_START_S);
    t.row("run.metrics_window_start_s", FLOAT, &start, &window);
}

fn controller(t: &mut Table) {
    let kinds = "`\"smc\"` (eq. 10), `\"smc-dob\"` (eq. 14), `\"robust-smc-dob\"` (eq. 14 + `-K S`, smooth reference)";
    t.row("controller.kind", "string", "required", kinds);
    t.range("controller.lambda", JOINT, "required", r::LAMBDA);
    let gain = format!(
        "{}: one for every joint, or a list of one per joint",
        r::SWITCHING_GAIN.describe()
    );
    let ty = "float or [float; N]";
    t.row("controller.switching_gain", ty, "required", &gain);
    let switching = "`\"sign\"`, `\"saturation\"` (eq. 47), `\"tanh\"`";
    t.row("controller.switching", "string", "`\"sign\"`", switching);
    let boundary = format!(
        "{}; required with saturation and tanh, not allowed with sign",
        r::BOUNDARY.describe()
    );
    t.row("controller.boundary", FLOAT, "none", &boundary);
    let limit = r::CONTROLLER_TORQUE_LIMIT_NM;
    t.range("controller.torque_limit_nm", JOINT, "off", limit);
    let reaching = format!("{}; robust-smc-dob only", r::REACHING_GAIN.describe());
    t.row("controller.reaching_gain", JOINT, "required", &reaching);
    let d = d::REFERENCE;
    for (key, default, range) in [
        (
            "max_accel_rad_s2",
            d.max_accel_rad_s2,
            r::REFERENCE_MAX_ACCEL,
        ),
        (
            "min_transition_s",
            d.min_transition_s,
            r::REFERENCE_MIN_TRANSITION,
        ),
        (
            "jump_tolerance_rad",
            d.jump_tolerance_rad,
            r::REFERENCE_JUMP_RAD,
        ),
        (
            "jump_tolerance_rad_s",
            d.jump_tolerance_rad_s,
            r::REFERENCE_JUMP_RAD_S,
        ),
    ] {
        let allowed = format!("{}; robust-smc-dob only", range.describe());
        t.row(
            &format!("controller.reference.{key}"),
            FLOAT,
            &num(default),
            &allowed,
        );
    }
    let x = format!(
        "each in {}, invertible; smc-dob and robust-smc-dob (this or `x_inverse_inertia_s` required), not smc",
        r::OBSERVER_X.describe()
    );
    t.row("controller.observer.x", "[float; N*N]", "required", &x);
    let c = format!(
        "{}: `X = c M_o(q_s(0))^-1`; instead of `x`",
        r::OBSERVER_X_INVERSE_INERTIA.describe()
    );
    t.row("controller.observer.x_inverse_inertia_s", FLOAT, "none", &c);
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
    let kinds = "`\"constant\"`, `\"paper-piecewise\"`, `\"steps\"`, `\"network\"` (none emulated: samples used as they arrive, `T(t)` measured)";
    t.row(
        "delay.kind",
        "string",
        "required unless `mode = \"network\"`",
        kinds,
    );
    let modes =
        "`\"emulated\"` (the profile of `kind`), `\"network\"` (the same as `kind = \"network\"`)";
    t.row("delay.mode", "string", "`\"emulated\"`", modes);
    let constant = format!("{}; constant only", r::DELAY_S.describe());
    t.row("delay.delay_s", FLOAT, "required", &constant);
    let segments = format!(
        "1 to {MAX_DELAY_SEGMENTS} `{{ until_s, delay_s }}`; steps only; `until_s` in {} increasing, `delay_s` in {}",
        r::SEGMENT_UNTIL_S.describe(),
        r::DELAY_S.describe()
    );
    t.row("delay.segments", "array of tables", "required", &segments);
    let models = "`\"paper\"` (`q_m(t - T(t))`), `\"arrival\"` (FIFO: holds, then bursts)";
    t.row("delay.model", "string", "`\"paper\"`", models);
    let settle = r::DELAY_CHANGE_SETTLE_S;
    t.range("metrics.delay_change_settle_s", FLOAT, "off", settle);
    t.row(
        "master.trajectory.kind",
        "string",
        "`\"sine\"`",
        "`\"sine\"`, `\"csv\"`",
    );
    let amplitude = every_joint(d::MASTER_AMPLITUDE_RAD);
    let range = r::MASTER_AMPLITUDE;
    t.range("master.trajectory.amplitude_rad", JOINT, &amplitude, range);
    let omega = num(d::MASTER_OMEGA_RAD_S);
    t.range(
        "master.trajectory.omega_rad_s",
        FLOAT,
        &omega,
        r::MASTER_OMEGA,
    );
    let csv = "csv only: rows `t, q_1, ..., q_N`, relative to the scenario file";
    t.row("master.trajectory.file", "string", "required", csv);
    let zero = every_joint(d::INITIAL);
    t.range("initial.q_s_rad", JOINT, &zero, r::INITIAL_Q);
    t.range("initial.qd_s_rad_s", JOINT, &zero, r::INITIAL_QD);
    let q_m = format!(
        "{}; for csv: equal to the first row",
        r::INITIAL_Q.describe()
    );
    t.row("initial.q_m_rad", JOINT, &zero, &q_m);
}

fn arm_and_disturbance(t: &mut Table) {
    let builtins: Vec<String> = crate::arm::BUILTIN_ARMS
        .iter()
        .map(|a| format!("`\"{}\"`", a.name))
        .collect();
    let urdf_joints = format!("{:?}", r::URDF_JOINTS);
    let builtin = format!(
        "{}; a chain of {urdf_joints} joints; not with `urdf`, `[arm.nominal]`, `[arm.true]`",
        builtins.join(", ")
    );
    let paper = "the paper's arm (`[arm.nominal]`)";
    t.row("arm.builtin", "string", paper, &builtin);
    let urdf = format!(
        "a URDF file, relative to the scenario file; a chain of {urdf_joints} joints; not with `builtin`"
    );
    t.row("arm.urdf", "string", paper, &urdf);
    let link = "a link of the URDF; with `builtin` or `urdf` only";
    t.row("arm.base_link", "string", "the root link", link);
    t.row(
        "arm.tip_link",
        "string",
        "the only leaf below the base",
        link,
    );
    let gravity = format!(
        "each in {}, base frame; with `builtin` or `urdf` only",
        r::ARM_GRAVITY_COMPONENT.describe()
    );
    let g = per_joint(&d::URDF_GRAVITY_MPS2);
    t.row("arm.gravity_mps2", "[float; 3]", &g, &gravity);
    let scale = format!(
        "{}: the true arm's masses and inertias over the nominal's; with `builtin` or `urdf` only",
        r::ARM_TRUE_MASS_SCALE.describe()
    );
    let one = num(d::TRUE_MASS_SCALE);
    t.row("arm.true_mass_scale", FLOAT, &one, &scale);
    let a = d::ARM_NOMINAL;
    for (key, default, range) in [
        ("m1_kg", a.m1_kg, r::ARM_MASS),
        ("m2_kg", a.m2_kg, r::ARM_MASS),
        ("l1_m", a.l1_m, r::ARM_LENGTH),
        ("l2_m", a.l2_m, r::ARM_LENGTH),
        ("g_mps2", a.g_mps2, r::ARM_GRAVITY),
    ] {
        t.range(&format!("arm.nominal.{key}"), FLOAT, &num(default), range);
        t.range(&format!("arm.true.{key}"), FLOAT, "`arm.nominal`'s", range);
    }
    let kinds = format!(
        "`\"paper-eq46\"`, `\"sinusoid\"`, `\"friction\"`; at most {MAX_DISTURBANCE_TERMS} terms, summed"
    );
    t.row("disturbance[].kind", "string", "none", &kinds);
    let amplitude = r::SINUSOID_AMPLITUDE;
    t.range("disturbance[].amplitude_nm", JOINT, "required", amplitude);
    let frequency = r::SINUSOID_FREQUENCY;
    t.range("disturbance[].frequency_hz", FLOAT, "required", frequency);
    let phase = num(d::SINUSOID_PHASE_RAD);
    t.range("disturbance[].phase_rad", FLOAT, &phase, r::SINUSOID_PHASE);
    let zero = every_joint(d::FRICTION_COEFFICIENT);
    let viscous = r::FRICTION_VISCOUS;
    t.range("disturbance[].viscous_nm_s_per_rad", JOINT, &zero, viscous);
    t.range(
        "disturbance[].coulomb_nm",
        JOINT,
        &zero,
        r::FRICTION_COULOMB,
    );
    let scale = num(d::FRICTION_VELOCITY_SCALE_RAD_S);
    let range = r::FRICTION_VELOCITY_SCALE;
    t.range("disturbance[].velocity_scale_rad_s", FLOAT, &scale, range);
}

fn limits(t: &mut Table) {
    let position = format!(
        "{}, `q_min_rad < q_max_rad` per joint",
        r::LIMIT_POSITION.describe()
    );
    t.row("limits.q_min_rad", JOINT, "unchecked", &position);
    t.row("limits.q_max_rad", JOINT, "unchecked", &position);
    t.range("limits.qd_max_rad_s", JOINT, "unchecked", r::LIMIT_QD);
    t.range("limits.qdd_max_rad_s2", JOINT, "unchecked", r::LIMIT_QDD);
    t.range("limits.torque_nm", JOINT, "unchecked", r::LIMIT_TORQUE);
    t.range("limits.force_n", FLOAT, "unchecked", r::LIMIT_FORCE);
}

fn safety(t: &mut Table) {
    let profiles = "`\"auto\"` (rt on a PREEMPT_RT kernel), `\"rt\"`, `\"non-rt\"`; `--safety-profile` overrides";
    t.row("safety.profile", "string", "`\"auto\"`", profiles);
    let w = d::MASTER_WATCHDOG;
    for (key, default, range) in [
        (
            "hold_timeout_s",
            seconds(w.hold_timeout_ns),
            r::HOLD_TIMEOUT,
        ),
        (
            "stop_timeout_s",
            seconds(w.stop_timeout_ns),
            r::STOP_TIMEOUT,
        ),
        ("ramp_s", seconds(w.ramp_ns), r::RAMP),
        ("blend_s", seconds(w.blend_ns), r::BLEND),
        (
            "blend_speed_rad_s",
            num(w.blend_speed_radps),
            r::BLEND_SPEED,
        ),
        (
            "blend_accel_rad_s2",
            num(w.blend_accel_radps2),
            r::BLEND_ACCEL,
        ),
    ] {
        t.range(&format!("safety.{key}"), FLOAT, &default, range);
    }
    for (key, rt, non_rt_ms, max) in [
        (
            "plant_missed_periods",
            profile::RT_PLANT_MISSED_PERIODS,
            profile::NON_RT_PLANT_MISSED_MS,
            r::MAX_PLANT_PERIODS,
        ),
        (
            "brake_after_periods",
            profile::RT_BRAKE_AFTER_PERIODS,
            profile::NON_RT_BRAKE_AFTER_MS,
            r::MAX_PLANT_PERIODS,
        ),
        (
            "peer_stale_periods",
            profile::RT_PEER_STALE_PERIODS,
            profile::NON_RT_PEER_STALE_MS,
            r::MAX_PEER_PERIODS,
        ),
        (
            "escalation_periods",
            profile::RT_ESCALATION_PERIODS,
            profile::NON_RT_ESCALATION_MS,
            r::MAX_PEER_PERIODS,
        ),
    ] {
        let allowed = format!("[1, {max}] periods");
        t.row(
            &format!("safety.{key}"),
            INT,
            &threshold(rt, non_rt_ms),
            &allowed,
        );
    }
    let future = num(d::FUTURE_TOLERANCE_S);
    t.range(
        "safety.future_tolerance_s",
        FLOAT,
        &future,
        r::FUTURE_TOLERANCE,
    );
    let kp = every_joint(d::SAFE_STOP_KP_NM_PER_RAD);
    t.range(
        "safety.safe_stop_kp_nm_per_rad",
        JOINT,
        &kp,
        r::SAFE_STOP_KP,
    );
    let kd = every_joint(d::SAFE_STOP_KD_NM_S_PER_RAD);
    t.range(
        "safety.safe_stop_kd_nm_s_per_rad",
        JOINT,
        &kd,
        r::SAFE_STOP_KD,
    );
    let brake = format!(
        "{} (the paper's arm); required for a URDF arm",
        per_joint(&d::BRAKE_DAMPING_NM_S_PER_RAD)
    );
    let range = r::BRAKE_DAMPING;
    t.range("safety.brake_damping_nm_s_per_rad", JOINT, &brake, range);
    let window = every_joint(d::FOLLOWING_ERROR_RAD);
    let range = r::FOLLOWING_ERROR;
    t.range("safety.following_error_rad", JOINT, &window, range);
    let time = num(d::FOLLOWING_ERROR_S);
    let range = r::FOLLOWING_ERROR_TIME;
    t.range("safety.following_error_s", FLOAT, &time, range);
    t.row(
        "safety.drive_damping_after_periods",
        INT,
        &threshold(
            profile::RT_DRIVE_DAMPING_AFTER_PERIODS,
            profile::NON_RT_DRIVE_DAMPING_AFTER_MS,
        ),
        &format!("[1, {}] periods", r::MAX_PLANT_PERIODS),
    );
    t.range(
        "safety.drive_damping_nm_s_per_rad",
        JOINT,
        "`brake_damping_nm_s_per_rad`",
        r::DRIVE_DAMPING,
    );
}

fn faults(t: &mut Table) {
    let window = format!(
        "`start_s` in {}, `duration_s` in {}",
        r::FAULT_WINDOW_START.describe(),
        r::FAULT_WINDOW_DURATION.describe()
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
    let spike = format!("{window}, `delay_s` in {}", r::DELAY_SPIKE_S.describe());
    t.row(
        "faults.delay_spike",
        "`{ start_s, duration_s, delay_s }`",
        "none",
        &spike,
    );
    let loss = num(d::MASTER_LOSS_RATE);
    t.range("faults.master_loss_rate", FLOAT, &loss, r::MASTER_LOSS_RATE);
    let seed = format!("[0, {MAX_FAULT_SEED}]");
    t.row("faults.seed", INT, &d::FAULT_SEED.to_string(), &seed);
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
            "",
            "run",
            "controller",
            "controller.reference",
            "controller.observer",
            "delay",
            "master.trajectory",
            "initial",
            "arm",
            "arm.nominal",
            "limits",
            "safety",
            "faults",
            "metrics",
        ] {
            let header = format!("[{section}]\n");
            let edited = if section.is_empty() {
                format!("zz_unknown = 1\n{text}")
            } else if text.contains(&header) {
                text.replacen(&header, &format!("{header}zz_unknown = 1\n"), 1)
            } else {
                format!("{text}\n{header}zz_unknown = 1\n")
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
                let path = if section.is_empty() {
                    key.to_string()
                } else {
                    format!("{section}.{key}")
                };
                assert!(
                    ["` |", ".", "[]."]
                        .iter()
                        .any(|end| table.contains(&format!("| `{path}{end}"))),
                    "{path} has no row in the schema table ({err})"
                );
            }
        }
    }
}
