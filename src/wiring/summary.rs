//! The run's numbers, typed: the JSON of `teleop sim` and the metrics of `teleop run`.

use std::fmt::Write as _;

use rt_core::DelayModel;
use serde::Serialize;

use super::{Run, SafetySummary, TimingReplay};
use crate::metrics::{self, JointMetrics, JointSignals, max_abs};
use crate::scenario::{ControllerKind, Scenario};

/// The run's numbers: what `teleop sim` prints and writes as JSON. Per-joint arrays are
/// `[joint 1, ..., joint N]`; metrics are over the window `[window_start_s, end)` unless the
/// name says `run`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Summary {
    /// Scenario name.
    pub scenario: String,
    /// What it reproduces.
    pub description: String,
    /// The URDF arm (`[arm] builtin` or `urdf`) and its joint count; absent for the
    /// paper's two-link arm.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub arm: Option<ArmSummary>,
    /// `"smc"` or `"smc-dob"`.
    pub controller: &'static str,
    /// Requested rate, Hz.
    pub rate_hz: f64,
    /// Tick period, ns.
    pub period_ns: i64,
    /// Requested duration, s.
    pub duration_s: f64,
    /// Ticks simulated (fewer than planned if the run stopped).
    pub ticks: u64,
    /// RK4 sub-steps per tick.
    pub rk4_substeps: u32,
    /// The delay, e.g. `const:1s`.
    pub delay: String,
    /// Start of the metrics window, s.
    pub window_start_s: f64,
    /// Ticks in the window.
    pub window_samples: usize,
    /// RMS of `e = q_s - q_ref`, rad.
    pub tracking_rms_rad: Vec<f64>,
    /// Mean `|e|`, rad.
    pub tracking_mean_abs_rad: Vec<f64>,
    /// Max `|e|`, rad.
    pub tracking_max_rad: Vec<f64>,
    /// Chattering index: RMS of the torque above 50 Hz (zero-phase 4th-order Butterworth
    /// high-pass), N m; null if the rate is 100 Hz or less.
    pub torque_hf_rms_nm: Option<Vec<f64>>,
    /// Torque total variation per second, N m/s.
    pub torque_tv_per_s_nm: Vec<f64>,
    /// Peak `|tau|` in the window, N m.
    pub torque_peak_nm: Vec<f64>,
    /// Peak `|tau|` over the whole run (includes the start-up spike), N m.
    pub torque_peak_run_nm: Vec<f64>,
    /// RMS of the lumped disturbance `d`, N m.
    pub disturbance_rms_nm: Vec<f64>,
    /// RMS of `d - d_hat`, N m; null without an observer.
    pub dob_error_rms: Option<Vec<f64>>,
    /// Steps in which the torque limit clamped (whole run).
    pub torque_limit_hits: u64,
    /// Steps the controller faulted on (whole run).
    pub controller_faults: u64,
    /// The safety pipeline's counters (whole run).
    pub safety: SafetySummary,
    /// Whether all planned ticks ran.
    pub completed: bool,
    /// Why the run stopped, if it did.
    pub error: Option<String>,
    /// The paper's target and the transitions, when the scenario asks for them
    /// (`[metrics] delay_change_settle_s`); absent otherwise.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub delay_transitions: Option<TransitionSummary>,
    /// `teleop sim --timing-of DIR`: the run's timing replayed, and whether the run's
    /// record is bit-identical to the replay's; absent otherwise.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub timing_replay: Option<TimingReplay>,
}

/// The arm of a URDF scenario (the `arm` object of the JSON).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ArmSummary {
    /// `[arm] builtin` or `urdf`, as the scenario gives it.
    pub name: String,
    /// Its joint count.
    pub joints: usize,
}

/// The paper's target and the transitions after each delay change (the `delay_transitions`
/// object of the JSON). Per-joint arrays are `[joint 1, ..., joint N]`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TransitionSummary {
    /// What `e_target` is measured against: `q_m(t - T(t))` (the paper's model, so
    /// `e_target` is the paper's `e_paper`) or `q_m(newest delivered)` (arrival model).
    pub target: &'static str,
    /// The excluded settling window after each change, s.
    pub settle_s: f64,
    /// The changes: every `t` at which `T(t)` changed, and the first arrival of the
    /// master's stream (the master starting from rest), s.
    pub changes_s: Vec<f64>,
    /// Samples of the metrics window outside the settling windows.
    pub settled_samples: usize,
    /// RMS of `e_target = q_s - target` over the metrics window outside the settling
    /// windows, rad.
    pub e_target_rms_rad: Vec<f64>,
    /// Max `|e_target|` over the same samples, rad.
    pub e_target_max_rad: Vec<f64>,
    /// Largest `|q_ref - target|` over the whole run: how far the reference the
    /// controller tracked ever was from the target (0 for the paper's laws), rad.
    pub reference_deviation_max_rad: Vec<f64>,
    /// Peak `|tau|` inside the settling windows (whole run), N m.
    pub torque_peak_transition_nm: Vec<f64>,
    /// Peak `|tau|` outside them (whole run), N m.
    pub torque_peak_settled_nm: Vec<f64>,
    /// The tolerance of `settling_s`, rad.
    pub settling_tolerance_rad: f64,
    /// Per change: how long after it `|e_target|` needs, on both joints, to stay within
    /// the tolerance until the next change (or the end), s; null if it never does.
    pub settling_s: Vec<Option<f64>>,
}

/// The metrics of `run` over the scenario's window.
pub fn summarize<const N: usize, D: crate::scenario::ArmDynamics<N>>(
    sc: &Scenario<N, D>,
    run: &Run<N>,
) -> Summary {
    let rec = &run.record;
    let period_ns = sc.run.period_ns;
    let start_ns = (sc.run.window_start_s * 1e9).round() as i64;
    let k0 = usize::try_from((start_ns + period_ns - 1) / period_ns)
        .unwrap_or(0)
        .min(rec.len());
    let rate = sc.run.effective_rate_hz();
    let observer = sc.controller.observer_x.is_some();
    let joints: Vec<JointMetrics> = (0..N)
        .map(|j| {
            JointMetrics::compute(
                &JointSignals {
                    e_rad: &rec.e_rad[j][k0..],
                    tau_nm: &rec.tau_nm[j][k0..],
                    d_nm: Some(&rec.d_nm[j][k0..]),
                    d_hat_nm: observer.then(|| &rec.d_hat_nm[j][k0..]),
                },
                rate,
            )
        })
        .collect();
    let per = |f: fn(&JointMetrics) -> f64| joints.iter().map(f).collect::<Vec<f64>>();
    let per_opt =
        |f: fn(&JointMetrics) -> Option<f64>| joints.iter().map(f).collect::<Option<Vec<f64>>>();
    Summary {
        scenario: sc.name.clone(),
        description: sc.description.clone(),
        arm: sc.arm.truth.paper_arm().is_none().then(|| ArmSummary {
            name: sc.arm.name.clone(),
            joints: N,
        }),
        controller: sc.controller.kind.as_str(),
        rate_hz: sc.run.rate_hz,
        period_ns,
        duration_s: sc.run.duration_s,
        ticks: rec.len() as u64,
        rk4_substeps: sc.run.rk4_substeps,
        delay: sc.delay.label.clone(),
        window_start_s: sc.run.window_start_s,
        window_samples: rec.len() - k0,
        tracking_rms_rad: per(|m| m.tracking_rms_rad),
        tracking_mean_abs_rad: per(|m| m.tracking_mean_abs_rad),
        tracking_max_rad: per(|m| m.tracking_max_rad),
        torque_hf_rms_nm: per_opt(|m| m.torque_hf_rms_nm),
        torque_tv_per_s_nm: per(|m| m.torque_tv_per_s_nm),
        torque_peak_nm: per(|m| m.torque_peak_nm),
        torque_peak_run_nm: rec.tau_nm.iter().map(|t| max_abs(t)).collect(),
        disturbance_rms_nm: per(|m| m.disturbance_rms_nm.unwrap_or(f64::NAN)),
        dob_error_rms: if observer {
            per_opt(|m| m.dob_error_rms_nm)
        } else {
            None
        },
        torque_limit_hits: run.torque_limit_hits,
        controller_faults: run.controller_faults,
        safety: run.safety.clone(),
        completed: run.failure.is_none() && rec.len() as u64 == sc.run.ticks,
        error: run.failure.as_ref().map(|e| e.to_string()),
        delay_transitions: sc
            .delay_change_settle_s
            .and_then(|settle_s| transitions(sc, run, k0, settle_s)),
        timing_replay: None,
    }
}

/// The [`TransitionSummary`] of a run that recorded `e_target` (the simulator's).
fn transitions<const N: usize, D>(
    sc: &Scenario<N, D>,
    run: &Run<N>,
    k0: usize,
    settle_s: f64,
) -> Option<TransitionSummary> {
    let rec = &run.record;
    let n = rec.len();
    if rec.e_target_rad.iter().any(|e| e.len() != n) {
        return None;
    }
    let dt_s = sc.run.period_ns as f64 / 1e9;
    let settle = (settle_s / dt_s).round() as usize;
    let changes: Vec<usize> = rec.delay_changes.iter().map(|&k| k as usize).collect();
    let inside = metrics::transition_mask(n, &changes, settle);
    let settled = |j: usize| -> Vec<f64> {
        (k0..n)
            .filter(|&k| !inside[k])
            .map(|k| rec.e_target_rad[j][k])
            .collect()
    };
    let peak = |j: usize, want_inside: bool| {
        (0..n)
            .filter(|&k| inside[k] == want_inside)
            .map(|k| rec.tau_nm[j][k].abs())
            .fold(0.0, f64::max)
    };
    let settled_e: Vec<Vec<f64>> = (0..N).map(settled).collect();
    let tol = metrics::SETTLING_TOLERANCE_RAD;
    let settling_s = changes
        .iter()
        .enumerate()
        .map(|(i, &c)| {
            let end = changes.get(i + 1).copied().unwrap_or(n);
            (0..N)
                .map(|j| metrics::settling_samples(&rec.e_target_rad[j], c, end, tol))
                .try_fold(0usize, |acc, s| s.map(|s| acc.max(s)))
                .map(|s| s as f64 * dt_s)
        })
        .collect();
    Some(TransitionSummary {
        target: match sc.delay.model {
            DelayModel::Paper => "q_m(t - T(t))",
            DelayModel::Arrival => "q_m(newest delivered)",
        },
        settle_s,
        changes_s: changes.iter().map(|&k| k as f64 * dt_s).collect(),
        settled_samples: settled_e[0].len(),
        e_target_rms_rad: settled_e.iter().map(|e| metrics::rms(e)).collect(),
        e_target_max_rad: settled_e.iter().map(|e| max_abs(e)).collect(),
        reference_deviation_max_rad: (0..N)
            .map(|j| {
                (0..n)
                    .map(|k| (rec.e_target_rad[j][k] - rec.e_rad[j][k]).abs())
                    .fold(0.0, f64::max)
            })
            .collect(),
        torque_peak_transition_nm: (0..N).map(|j| peak(j, true)).collect(),
        torque_peak_settled_nm: (0..N).map(|j| peak(j, false)).collect(),
        settling_tolerance_rad: tol,
        settling_s,
    })
}

/// Four significant digits, in plain decimals where that stays short.
fn num(v: f64) -> String {
    let a = v.abs();
    if v == 0.0 {
        "0".into()
    } else if !v.is_finite() {
        format!("{v}")
    } else if (1e-3..1e5).contains(&a) {
        let decimals = (3 - a.log10().floor() as i32).max(0) as usize;
        format!("{v:.decimals$}")
    } else {
        format!("{v:.3e}")
    }
}

/// The summary as a readable table.
pub fn render_table(s: &Summary) -> String {
    let mut out = String::new();
    render_header(&mut out, s);
    let joints = s.tracking_rms_rad.len();
    let _ = write!(out, "  {:<34}", "");
    for j in 1..=joints {
        let _ = write!(out, "{:>14}", format!("joint {j}"));
    }
    out.push('\n');
    // A run that stopped before the window began has no window metrics: say so rather
    // than print the zeros of an empty window as if the tracking were perfect.
    let no_window = s.window_samples == 0;
    let rows = [
        ("tracking error RMS", "rad", Some(&s.tracking_rms_rad), ""),
        (
            "tracking error mean |e|",
            "rad",
            Some(&s.tracking_mean_abs_rad),
            "",
        ),
        (
            "tracking error max |e|",
            "rad",
            Some(&s.tracking_max_rad),
            "",
        ),
        (
            "chattering (>50 Hz RMS)",
            "N m",
            s.torque_hf_rms_nm.as_ref(),
            "n/a",
        ),
        (
            "torque variation / s",
            "N m/s",
            Some(&s.torque_tv_per_s_nm),
            "",
        ),
        ("torque peak (window)", "N m", Some(&s.torque_peak_nm), ""),
        (WHOLE_RUN_PEAK, "N m", Some(&s.torque_peak_run_nm), ""),
        ("disturbance d RMS", "N m", Some(&s.disturbance_rms_nm), ""),
        (
            "DOB error d - d_hat RMS",
            "N m",
            s.dob_error_rms.as_ref(),
            "no DOB",
        ),
    ];
    for (label, unit, values, none) in rows {
        render_row(&mut out, joints, no_window, label, unit, values, none);
    }
    let _ = writeln!(
        out,
        "\n  torque-limit hits {}, controller faults {}{}",
        s.torque_limit_hits,
        s.controller_faults,
        if s.completed {
            ""
        } else {
            ", RUN STOPPED EARLY"
        }
    );
    if let Some(t) = &s.delay_transitions {
        render_transitions(&mut out, no_window, t);
    }
    render_safety(&mut out, &s.safety);
    out
}

/// The one row of the table that is not over the metrics window.
const WHOLE_RUN_PEAK: &str = "torque peak (whole run)";

/// The lines above the table: scenario, run and window.
fn render_header(out: &mut String, s: &Summary) {
    let _ = writeln!(out, "scenario  {}", s.scenario);
    if !s.description.is_empty() {
        let _ = writeln!(out, "          {}", s.description);
    }
    let _ = writeln!(
        out,
        "run       {} at {} Hz for {} s ({} ticks, RK4 x{}), delay {}",
        s.controller, s.rate_hz, s.duration_s, s.ticks, s.rk4_substeps, s.delay
    );
    let _ = writeln!(
        out,
        "window    {} s to the end ({} ticks); e = q_s - q_ref ({})\n",
        s.window_start_s,
        s.window_samples,
        if s.controller == ControllerKind::RobustSmcDob.as_str() {
            "the shaped reference the law tracked"
        } else {
            "delayed reference"
        }
    );
}

/// One row of the table: the per-joint `values`, `none` where there are none, and `n/a`
/// for a windowed row when the window is empty (`no_window`).
fn render_row(
    out: &mut String,
    joints: usize,
    no_window: bool,
    label: &str,
    unit: &str,
    values: Option<&Vec<f64>>,
    none: &str,
) {
    let windowed = label != WHOLE_RUN_PEAK;
    let cells = match values {
        Some(v) if no_window && windowed => format!("{:>14}", "n/a").repeat(v.len()),
        Some(v) => v
            .iter()
            .map(|x| format!("{:>14}", num(*x)))
            .collect::<String>(),
        None => format!("{none:>14}").repeat(joints),
    };
    let _ = writeln!(out, "  {:<26}{:<8}{cells}", label, unit);
}

/// The `delay_transitions` block: the target, the changes, their rows and settling times.
fn render_transitions(out: &mut String, no_window: bool, t: &TransitionSummary) {
    let _ = writeln!(
        out,
        "\n  target {} (e_target = q_s - target), changes at {:?} s, excluded {} s after each:",
        t.target, t.changes_s, t.settle_s
    );
    let rows = [
        ("e_target RMS (settled)", "rad", &t.e_target_rms_rad),
        ("e_target max (settled)", "rad", &t.e_target_max_rad),
        (
            "reference - target, max (run)",
            "rad",
            &t.reference_deviation_max_rad,
        ),
        (
            "torque peak, transitions",
            "N m",
            &t.torque_peak_transition_nm,
        ),
        ("torque peak, settled", "N m", &t.torque_peak_settled_nm),
    ];
    for (label, unit, values) in rows {
        render_row(out, values.len(), no_window, label, unit, Some(values), "");
    }
    let _ = writeln!(
        out,
        "  settling to {} rad after each change: {}",
        t.settling_tolerance_rad,
        t.settling_s
            .iter()
            .map(|s| s.map_or("never".to_string(), |s| format!("{s:.3} s")))
            .collect::<Vec<_>>()
            .join(", ")
    );
}

/// The safety pipeline's counters, on one line.
fn render_safety(out: &mut String, f: &SafetySummary) {
    let _ = writeln!(
        out,
        "  safety: master samples accepted {}, rejected {}; plant states missed {}; safe-stop ticks {}; brake ticks {}; torque clamped {}, replaced {}",
        f.master_accepted,
        f.master_rejected,
        f.states_missed,
        f.safe_stop_ticks,
        f.brake_ticks,
        f.torque_clamped,
        f.torque_replaced
    );
    let fe = &f.following_error;
    let list = |v: &[f64], digits: usize| {
        v.iter()
            .map(|x| format!("{x:.digits$}"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let _ = writeln!(
        out,
        "  following error: max |e| [{}] rad at [{}] s, window [{}] rad for {} ms \
         (worst {:.0} % of its window); blind ticks {}, longest {:.2} ms",
        list(&fe.max_rad, 6),
        list(&fe.at_s, 3),
        list(&fe.window_rad, 4),
        fe.time_s * 1e3,
        fe.worst_share() * 100.0,
        f.blind.ticks,
        f.blind.longest_ms
    );
}
