//! The soak's verdict: [`Criteria`], the part of the run's summary it reads ([`RunView`],
//! typed), and [`verdict`], one [`Check`] per criterion, each about integrity or timing
//! (see the module docs of [`crate::soak`]).

use serde::Deserialize;
use serde_json::{Value, json};

use crate::process::report::{BrakeRecord, EscalationRecord};
use crate::run::{Outcome, StreamRecord};

/// What a soak must show to PASS. See `docs/reliability.md` for why these numbers.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Criteria {
    /// Largest tolerated `deadline misses / ticks` of each process, and of `late torques /
    /// ticks` at the plant. One miss costs one period of zero-order hold on the previous
    /// torque (or one master sample never sent). The default, 1e-2, is a tenth of the
    /// sustained miss rate at which the controller's overrun escalation puts the arm into
    /// its safe stop (10 %, `docs/reliability.md`): a PASS keeps a factor of ten from it.
    pub max_miss_fraction: f64,
}

impl Criteria {
    /// The defaults: at most one miss in a hundred ticks per process.
    pub const DEFAULT: Criteria = Criteria {
        max_miss_fraction: 1e-2,
    };
}

/// One criterion and how the run fared on it.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Check {
    /// What is checked, in words.
    pub name: String,
    /// The measured value, in words.
    pub measured: String,
    /// Whether it passed.
    pub pass: bool,
    /// Whether it is a timing check (see the module doc) rather than an integrity check.
    pub timing: bool,
}

fn check(name: impl Into<String>, measured: impl Into<String>, pass: bool) -> Check {
    Check {
        name: name.into(),
        measured: measured.into(),
        pass,
        timing: false,
    }
}

fn timing(name: impl Into<String>, measured: impl Into<String>, pass: bool) -> Check {
    Check {
        timing: true,
        ..check(name, measured, pass)
    }
}

/// The part of `teleop run --json` the verdict reads, typed: every field must be there.
#[derive(Clone, Debug, Deserialize)]
pub struct RunView {
    pub outcome: Outcome,
    pub streams: Vec<StreamRecord>,
    pub telemetry_lost: u64,
    pub deadline_misses_by_process: std::collections::BTreeMap<String, Option<u64>>,
    pub late_torques: Option<u64>,
    pub plant_brake: Option<BrakeRecord>,
    pub escalation: Option<EscalationRecord>,
    pub safe_stop_ticks: Option<u64>,
    /// The controller's following error and blind ticks (the run's `safety` object);
    /// `None` when the run has none (no results from the controller).
    pub following_error: Option<crate::wiring::FollowingErrorSummary>,
    pub blind: Option<crate::wiring::BlindSummary>,
    pub processes: std::collections::BTreeMap<String, ProcessView>,
}

/// One process in [`RunView`].
#[derive(Clone, Debug, Deserialize)]
pub struct ProcessView {
    pub status: String,
    pub exit_code: Option<i32>,
    /// `null` when the process left no results.
    pub results: Value,
}

impl RunView {
    /// Reads the summary text; the error names what is missing or malformed.
    pub fn parse(text: &str) -> Result<Self, String> {
        let mut v: Value = serde_json::from_str(text).map_err(|e| e.to_string())?;
        // The safe-stop ticks are in the sim-style `safety` object.
        let ticks = v["safety"]["safe_stop_ticks"].as_u64();
        v["safe_stop_ticks"] = json!(ticks);
        for key in ["following_error", "blind"] {
            v[key] = v["safety"][key].clone();
        }
        serde_json::from_value(v).map_err(|e| e.to_string())
    }
}

/// The verdict on a `teleop run` whose process exited with `run_exit` (`None`: killed by
/// a signal), for `ticks` planned ticks.
///
/// ```
/// use teleop::soak::{Criteria, RunView, verdict};
/// let stream = |name: &str, lost: u64| serde_json::json!({"stream": name, "from": "a", "to": "b",
///     "sent": 100, "received": 100 - lost, "lost": lost, "reordered": 0, "longest_silence_periods": 1});
/// let run = |lost: u64, ok: bool, brake: serde_json::Value| RunView::parse(&serde_json::json!({
///     "outcome": {"ok": ok, "ending": "Completed", "failed_process": null, "reason": null,
///                 "findings": [], "notices": [], "ended_early": []},
///     "streams": [stream("master_cmd", 0), stream("slave_state", lost),
///                 stream("torque_cmd", 0), stream("force_feedback", 0)],
///     "telemetry_lost": 0,
///     "deadline_misses_by_process": {"controller": 1, "plant": 0, "master": 1},
///     "late_torques": 2, "plant_brake": brake, "escalation": null,
///     "safety": {"safe_stop_ticks": 0,
///                "following_error": {"max_rad": [0.004, 0.003], "at_s": [1.9, 1.0],
///                                    "window_rad": [0.02, 0.02], "time_s": 0.005, "stop": null},
///                "blind": {"ticks": 3, "longest_ms": 0.75}},
///     "processes": {
///         "controller": {"status": "exited with status 0", "exit_code": 0, "results": {"ticks_run": 10000}},
///         "plant": {"status": "exited with status 0", "exit_code": 0, "results": {}},
///         "master": {"status": "exited with status 0", "exit_code": 0, "results": {}}
///     }
/// }).to_string()).expect("complete");
/// let none = serde_json::json!({"engaged_at_tick": null, "cause": null, "last_command_tick": null,
///     "engagements": 0, "requests": 0, "braked_ticks": 0, "brake_after_periods": 5});
/// assert!(verdict(&run(0, true, none.clone()), Some(0), 10_000, &Criteria::DEFAULT).iter().all(|c| c.pass));
/// // A plant-state sample lost in transport fails an integrity check.
/// let lossy = verdict(&run(1, true, none.clone()), Some(0), 10_000, &Criteria::DEFAULT);
/// assert!(lossy.iter().any(|c| !c.pass && !c.timing));
/// // A brake fails integrity, whatever the timing.
/// let mut braked = none.clone();
/// braked["engaged_at_tick"] = 5086.into();
/// braked["cause"] = "stale_command".into();
/// let checks = verdict(&run(0, false, braked), Some(1), 10_000, &Criteria::DEFAULT);
/// assert!(checks.iter().any(|c| !c.pass && !c.timing));
/// // A following-error stop fails integrity, and a summary without the following error
/// // is not a pass either.
/// let stopped = |stop: serde_json::Value| {
///     let mut r = run(0, false, none.clone());
///     r.following_error.as_mut().expect("present").stop = serde_json::from_value(stop).ok();
///     verdict(&r, Some(1), 10_000, &Criteria::DEFAULT)
/// };
/// let stop = serde_json::json!({"joint": 2, "error_rad": 0.03, "window_rad": 0.02, "t_s": 6.1,
///     "since_s": 6.095, "blind_before": null, "master_mode": "Live"});
/// assert!(stopped(stop).iter().any(|c| !c.pass && !c.timing && c.name == "no following-error stop"));
/// let mut unknown = run(0, true, none.clone());
/// unknown.following_error = None;
/// assert!(verdict(&unknown, Some(0), 10_000, &Criteria::DEFAULT).iter().any(|c| !c.pass));
/// // Killed by a signal: an integrity failure.
/// let killed = verdict(&run(0, true, none), None, 10_000, &Criteria::DEFAULT);
/// assert!(killed.iter().any(|c| !c.pass && !c.timing));
/// // A summary without the streams is an error, not zeros.
/// assert!(RunView::parse(r#"{"outcome": {"ok": true}}"#).is_err());
/// ```
pub fn verdict(run: &RunView, run_exit: Option<i32>, ticks: u64, c: &Criteria) -> Vec<Check> {
    let missing: Vec<&str> = run
        .processes
        .iter()
        .filter(|(_, p)| p.results.is_null())
        .map(|(role, _)| role.as_str())
        .collect();
    let mut checks = vec![
        completion_check(run, run_exit),
        check(
            "every process left its results",
            if missing.is_empty() {
                "all three".to_string()
            } else {
                format!("none from {}", missing.join(", "))
            },
            missing.is_empty() && run.processes.len() == 3,
        ),
        loss_check(run),
        brake_check(run),
        safe_stop_check(run),
        following_error_check(run),
    ];
    checks.extend(timing_checks(run, ticks, c));
    checks.push(rejection_check(run, missing.is_empty()));
    checks
}

/// The run completed: `teleop run` exited 0 with outcome ok.
fn completion_check(run: &RunView, run_exit: Option<i32>) -> Check {
    check(
        "teleop run completed: every process exited 0 on its own, outcome ok",
        format!(
            "{}, outcome {}{}",
            match run_exit {
                Some(code) => format!("teleop run exit {code}"),
                None => "teleop run killed by a signal".into(),
            },
            if run.outcome.ok { "ok" } else { "failed" },
            run.outcome
                .findings
                .first()
                .map_or(String::new(), |f| format!(": {f}"))
        ),
        run_exit == Some(0) && run.outcome.ok && run.outcome.ending == "Completed",
    )
}

/// Nothing lost on the four streams or in telemetry; a stream without its receiver's
/// count fails.
fn loss_check(run: &RunView) -> Check {
    let mut lost_text = Vec::new();
    let mut complete = run.streams.len() == 4;
    let mut lost_total = 0;
    for st in &run.streams {
        match st.lost {
            Some(l) => {
                lost_total += l;
                lost_text.push(format!("{} {l}", st.stream));
            }
            None => {
                complete = false;
                lost_text.push(format!("{} unknown (no receiver results)", st.stream));
            }
        }
    }
    check(
        "no sample lost on any stream or in telemetry",
        format!("{}; telemetry {}", lost_text.join(", "), run.telemetry_lost),
        complete && lost_total == 0 && run.telemetry_lost == 0,
    )
}

/// The plant's brake never engaged after start-up (unknown without its results: fails).
fn brake_check(run: &RunView) -> Check {
    let brake = run.plant_brake.as_ref();
    let braked = brake.is_none_or(|b| b.engaged_at_tick.is_some());
    check(
        "no brake (the plant's brake never engaged after start-up)",
        match brake {
            Some(b) => match (&b.engaged_at_tick, &b.cause) {
                (Some(k), Some(cause)) => format!("engaged at tick {k} ({cause})"),
                _ => "never engaged".into(),
            },
            None => "unknown: the plant left no results".into(),
        },
        !braked,
    )
}

/// No safe-stop tick and no overrun escalation at the controller.
fn safe_stop_check(run: &RunView) -> Check {
    let safe_stop = run.safe_stop_ticks;
    check(
        "no safe stop and no overrun escalation at the controller",
        format!(
            "{} safe-stop ticks, escalation {}",
            safe_stop.map_or("unknown".into(), |t| t.to_string()),
            match &run.escalation {
                Some(e) => format!("at tick {} ({} missed)", e.tick, e.missed_total),
                None => "none".into(),
            }
        ),
        safe_stop == Some(0) && run.escalation.is_none(),
    )
}

/// No following-error stop, and how close the arm came to its window (unknown without
/// the controller's results: fails).
fn following_error_check(run: &RunView) -> Check {
    let Some(fe) = &run.following_error else {
        return check(
            "no following-error stop",
            "unknown: no following error in the run's summary",
            false,
        );
    };
    let blind = run.blind.as_ref().map_or("unknown".to_string(), |b| {
        format!("{} blind ticks, longest {:.2} ms", b.ticks, b.longest_ms)
    });
    let measured = match fe.describe_stop() {
        Some(stop) => stop,
        None => format!(
            "max |e| {:.0} % of its window (joints {:?} rad, windows {:?} rad); {blind}",
            fe.worst_share() * 100.0,
            fe.max_rad,
            fe.window_rad
        ),
    };
    check(
        "no following-error stop",
        measured,
        fe.stop.is_none() && !fe.max_rad.is_empty(),
    )
}

/// Deadline misses of each process and late torques at the plant within `c`'s fraction
/// of the ticks the controller ran (at most `ticks`).
fn timing_checks(run: &RunView, ticks: u64, c: &Criteria) -> Vec<Check> {
    let ran = run
        .processes
        .get("controller")
        .and_then(|p| p.results["ticks_run"].as_u64())
        .filter(|&r| r > 0)
        .unwrap_or(ticks)
        .min(ticks);
    let limit = (c.max_miss_fraction * ran as f64).floor() as u64;
    let mut checks = Vec::new();
    for role in ["controller", "plant", "master"] {
        let misses = run.deadline_misses_by_process.get(role).copied().flatten();
        checks.push(timing(
            format!(
                "{role} deadline misses <= {} of {ran} ticks ({limit})",
                c.max_miss_fraction
            ),
            misses.map_or("unknown".into(), |m| m.to_string()),
            misses.is_some_and(|m| m <= limit),
        ));
    }
    checks.push(timing(
        format!("late torques at the plant <= {limit}"),
        run.late_torques.map_or("unknown".into(), |l| l.to_string()),
        run.late_torques.is_some_and(|l| l <= limit),
    ));
    checks
}

/// No guard rejected a sample, and every process left the results that count them
/// (`all_results`).
fn rejection_check(run: &RunView, all_results: bool) -> Check {
    let rejected: u64 = ["controller", "plant", "master"]
        .iter()
        .filter_map(|r| run.processes.get(*r))
        .map(|p| {
            let r = &p.results;
            r["safety"]["master_rejected"].as_u64().unwrap_or(0)
                + r["safety"]["states_rejected"].as_u64().unwrap_or(0)
                + r["torque_rejected"]["total"].as_u64().unwrap_or(0)
                + r["feedback_rejected"]["total"].as_u64().unwrap_or(0)
        })
        .sum();
    check(
        "no sample rejected by a guard",
        rejected.to_string(),
        rejected == 0 && all_results,
    )
}
