//! `teleop soak`: the deployed system (`teleop run`, three processes over shared memory)
//! for a long time at a high rate, optionally with a CPU load competing for both cores,
//! and a PASS/FAIL verdict on what a surgical deployment must not show.
//!
//! The run itself is a child `teleop run` started from this binary (the same code path
//! as a user's run, with its supervision and shared-memory cleanup); the soak adds:
//!
//! - the load: `--load-threads` busy threads (default: one per online CPU) at normal
//!   priority (SCHED_OTHER), floating-point work touching a 4 MiB buffer each so that
//!   caches and the memory bus are contended too. They live in this process, are stopped
//!   and joined before the verdict, and die with it if it is killed.
//! - a progress line on a terminal (wall-clock seconds of the run);
//! - the verdict against [`Criteria`] (printed, in `--json`, exit 1 on FAIL).
//!
//! The run uses the scenario's safety profile exactly as a user's run does (`auto`:
//! `non-rt` on a kernel without PREEMPT_RT); `--safety-profile` picks another.
//!
//! Each check is either about **integrity** or about **timing**. Integrity: the run
//! completed (every process exited 0 on its own: none crashed, panicked, was killed or
//! failed), every process left its results, no sample was lost on any of the four
//! streams or in telemetry, no sample was rejected by a guard, and no brake, safe stop or
//! overrun escalation happened (the soak injects no fault, so any of them is a failure).
//! Timing: the deadline misses and late torques stay below `--max-miss-fraction`. With
//! `--timing-advisory` on a kernel that is not PREEMPT_RT (`/sys/kernel/realtime` absent
//! or 0), failed timing checks are reported but do not fail the verdict
//! (docs/reliability.md); integrity checks always decide. The run's summary is read
//! back typed ([`RunView`]): a missing field fails the soak, it is never read as 0.
//!
//! Exit status: 0 PASS; 1 FAIL (or the run could not be started or gathered); 2 bad input.

use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode, ExitStatus, Stdio};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::Duration;

use serde::Deserialize;
use serde_json::{Value, json};

use crate::executor::clock::now_ns;
use crate::process::report::{BrakeRecord, EscalationRecord};
use crate::progress::Progress;
use crate::run::{Outcome, StreamRecord};
use crate::scenario::DEFAULT_SCENARIO;

pub use crate::safety_profile::kernel_is_preempt_rt;

/// Arguments of `teleop soak`.
#[derive(Debug, Clone, clap::Args)]
pub struct SoakArgs {
    /// Length of the run, s.
    #[arg(long, value_name = "S")]
    pub duration: f64,
    /// Control rate of all three processes, Hz.
    #[arg(long, value_name = "R", default_value_t = 4000.0)]
    pub rate_hz: f64,
    /// Run a CPU-load generator (busy threads at normal priority) during the run.
    #[arg(long)]
    pub load: bool,
    /// Busy threads of the load generator [default: one per online CPU].
    #[arg(long, value_name = "N")]
    pub load_threads: Option<usize>,
    /// Built-in scenario name, or path to a scenario TOML file.
    #[arg(long, value_name = "NAME|FILE.toml", default_value = DEFAULT_SCENARIO)]
    pub scenario: String,
    /// Write the run's summary plus the soak verdict as JSON here.
    #[arg(long, value_name = "FILE.json")]
    pub json: Option<PathBuf>,
    /// Directory for the processes' result files (passed to `teleop run --out`).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Safety profile of the run (passed to `teleop run --safety-profile`) [default: the
    /// scenario's, else auto: non-rt on a kernel without PREEMPT_RT].
    #[arg(long, value_enum, value_name = "PROFILE")]
    pub safety_profile: Option<crate::safety_profile::ProfileChoice>,
    /// Largest tolerated fraction of deadline misses (and of late torques) per process.
    #[arg(long, value_name = "FRACTION", default_value_t = Criteria::DEFAULT.max_miss_fraction)]
    pub max_miss_fraction: f64,
    /// On a kernel without PREEMPT_RT, report failed timing checks (deadline misses, late
    /// torques) without failing the verdict; the integrity checks (a completed run, no
    /// loss, no rejection, no brake, no safe stop) still decide. What CI uses on its
    /// virtual machines. No effect on a PREEMPT_RT kernel.
    #[arg(long)]
    pub timing_advisory: bool,
}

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
///     "safety": {"safe_stop_ticks": 0},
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

/// The CPU-load generator: busy threads at normal priority until dropped.
pub struct Load {
    stop: Arc<AtomicBool>,
    threads: Vec<JoinHandle<u64>>,
}

impl Load {
    /// Starts `n` busy threads.
    ///
    /// # Errors
    /// The OS error if a thread cannot be started (the ones already started are stopped).
    pub fn start(n: usize) -> std::io::Result<Self> {
        let stop = Arc::new(AtomicBool::new(false));
        let mut load = Load {
            stop: stop.clone(),
            threads: Vec::with_capacity(n),
        };
        for i in 0..n {
            let stop = stop.clone();
            let t = std::thread::Builder::new()
                .name(format!("soak-load-{i}"))
                .spawn(move || burn(&stop))?;
            load.threads.push(t);
        }
        Ok(load)
    }

    /// Stops and joins the threads; returns the work units they did.
    pub fn stop(mut self) -> u64 {
        self.join()
    }

    fn join(&mut self) -> u64 {
        self.stop.store(true, Ordering::SeqCst);
        self.threads.drain(..).map(|t| t.join().unwrap_or(0)).sum()
    }
}

impl Drop for Load {
    fn drop(&mut self) {
        self.join();
    }
}

/// Floating-point work over a 4 MiB buffer until `stop`.
fn burn(stop: &AtomicBool) -> u64 {
    let mut buf = vec![1.0f64; 512 * 1024];
    let mut units = 0u64;
    let mut x = 1.000_001f64;
    while !stop.load(Ordering::Relaxed) {
        for v in buf.iter_mut() {
            x = (x * 1.000_000_1).sin().abs() + 1.0;
            *v = *v * 0.5 + x;
        }
        units += 1;
    }
    std::hint::black_box(&buf);
    units
}

fn say(msg: impl std::fmt::Display) {
    eprintln!("teleop soak: {msg}");
}

/// `teleop soak`: validate, start the load and `teleop run`, wait, judge, report.
pub fn main(args: &SoakArgs) -> ExitCode {
    match soak(args) {
        Ok(code) | Err(code) => code,
    }
}

fn soak(args: &SoakArgs) -> Result<ExitCode, ExitCode> {
    let (sc, threads) = validate(args)?;
    let exe = std::env::current_exe().map_err(|e| {
        say(format!("cannot find my own executable: {e}"));
        ExitCode::from(1)
    })?;
    let json_path = match &args.json {
        Some(p) => p.clone(),
        None => std::env::temp_dir().join(format!("teleop-soak-{}.json", std::process::id())),
    };
    let _ = std::fs::remove_file(&json_path);
    // The flag lets this process outlive a Ctrl-C long enough to reap its `teleop run`
    // (which gets the terminal's SIGINT itself and stops its three processes).
    let _ = crate::executor::shutdown::install();
    let cmd = run_command(&exe, args, &json_path);
    say(sc.safety.describe(sc.run.rate_hz));
    say(format!(
        "{} s at {} Hz, scenario {}, load {}",
        args.duration,
        args.rate_hz,
        args.scenario,
        if args.load {
            format!("{threads} busy thread(s)")
        } else {
            "off".into()
        }
    ));
    let (status, work) = run_under_load(cmd, args, threads)?;
    if status.code() == Some(2) {
        say("`teleop run` refused the input (exit 2)");
        return Err(ExitCode::from(2));
    }
    let (summary, view) = read_summary(&json_path)?;
    let ticks = (args.duration * args.rate_hz).round() as u64;
    let criteria = Criteria {
        max_miss_fraction: args.max_miss_fraction,
    };
    let checks = verdict(&view, status.code(), ticks, &criteria);
    let advisory = args.timing_advisory && !kernel_is_preempt_rt();
    let pass = checks.iter().all(|c| c.pass || (advisory && c.timing));
    let timing_failed = checks.iter().filter(|c| !c.pass && c.timing).count();
    print_verdict(args, threads, work, &checks, advisory, pass, timing_failed);

    let mut out = match summary {
        Value::Object(m) => m,
        _ => serde_json::Map::new(),
    };
    out.insert(
        "soak".into(),
        json!({
            "duration_s": args.duration,
            "rate_hz": args.rate_hz,
            "ticks": ticks,
            "load_threads": if args.load { threads } else { 0 },
            "load_work_units": work,
            "safety_profile": sc.safety.describe(sc.run.rate_hz),
            "criteria": {"max_miss_fraction": criteria.max_miss_fraction},
            "checks": checks,
            "timing_advisory": advisory,
            "timing_checks_failed": timing_failed,
            "verdict": if pass { "PASS" } else { "FAIL" },
        }),
    );
    if args.json.is_some() {
        let text = serde_json::to_string_pretty(&Value::Object(out)).unwrap_or_default();
        crate::atomic_file::write_atomic(&json_path, format!("{text}\n").as_bytes()).map_err(
            |e| {
                say(format!("cannot write {}: {e}", json_path.display()));
                ExitCode::from(1)
            },
        )?;
    } else {
        let _ = std::fs::remove_file(&json_path);
    }
    Ok(if pass {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}

/// Checks the arguments (exit 2 when bad); the scenario and the load's thread count.
fn validate(args: &SoakArgs) -> Result<(crate::scenario::Scenario, usize), ExitCode> {
    if !(args.duration.is_finite() && args.duration > 0.0 && args.duration <= 86_400.0) {
        say(format!(
            "--duration {}: allowed is 0 < S <= 86400",
            args.duration
        ));
        return Err(ExitCode::from(2));
    }
    if !(args.max_miss_fraction.is_finite() && (0.0..=1.0).contains(&args.max_miss_fraction)) {
        say(format!(
            "--max-miss-fraction {}: allowed is 0 to 1",
            args.max_miss_fraction
        ));
        return Err(ExitCode::from(2));
    }
    let overrides = crate::scenario::Overrides {
        rate_hz: Some(args.rate_hz),
        duration_s: Some(args.duration),
        safety_profile: args.safety_profile,
        ..crate::scenario::Overrides::default()
    };
    let sc = crate::scenario::load(&args.scenario, &overrides).map_err(|e| {
        say(e);
        ExitCode::from(2)
    })?;
    let threads = match args.load_threads {
        Some(0) | Some(257..) => {
            say(format!(
                "--load-threads {}: allowed is 1 to 256",
                args.load_threads.unwrap_or(0)
            ));
            return Err(ExitCode::from(2));
        }
        Some(n) => n,
        None => std::thread::available_parallelism().map_or(2, |n| n.get()),
    };
    Ok((sc, threads))
}

/// The child `teleop run` of the soak, writing its summary to `json_path`.
fn run_command(exe: &Path, args: &SoakArgs, json_path: &Path) -> Command {
    let mut cmd = Command::new(exe);
    cmd.arg("run")
        .arg("--scenario")
        .arg(&args.scenario)
        .arg("--duration")
        .arg(args.duration.to_string())
        .arg("--rate-hz")
        .arg(args.rate_hz.to_string())
        .arg("--json")
        .arg(json_path)
        .stdin(Stdio::null());
    if let Some(out) = &args.out {
        cmd.arg("--out").arg(out);
    }
    if let Some(p) = args.safety_profile {
        cmd.arg("--safety-profile").arg(match p {
            crate::safety_profile::ProfileChoice::Auto => "auto",
            crate::safety_profile::ProfileChoice::Rt => "rt",
            crate::safety_profile::ProfileChoice::NonRt => "non-rt",
        });
    }
    // If this process dies (even by SIGKILL), its `teleop run` gets SIGTERM and stops its
    // three processes: a soak never leaves a run behind.
    crate::child_process::die_with_parent(&mut cmd, crate::child_process::Group::Parent);
    cmd
}

/// Starts the load (if asked) and `cmd`, waits for it with a progress line (forwarding
/// a SIGINT/SIGTERM once), stops the load; the run's status and the load's work units.
fn run_under_load(
    mut cmd: Command,
    args: &SoakArgs,
    threads: usize,
) -> Result<(ExitStatus, Option<u64>), ExitCode> {
    let load = if args.load {
        Some(Load::start(threads).map_err(|e| {
            say(format!("cannot start the load threads: {e}"));
            ExitCode::from(1)
        })?)
    } else {
        None
    };
    let mut child = cmd.spawn().map_err(|e| {
        say(format!("cannot start `teleop run`: {e}"));
        ExitCode::from(1)
    })?;
    let started_ns = now_ns();
    let mut progress = Progress::new("soak", args.duration);
    let mut forwarded = false;
    let status = loop {
        match child.try_wait() {
            Ok(Some(s)) => break Some(s),
            Ok(None) => {}
            Err(e) => {
                say(format!("waiting for `teleop run`: {e}"));
                break None;
            }
        }
        if crate::executor::shutdown::requested() && !forwarded {
            // SAFETY: kill(2) on our own child's pid; it is not reaped yet.
            unsafe { libc::kill(child.id() as libc::pid_t, libc::SIGTERM) };
            forwarded = true;
        }
        let elapsed_s = (now_ns() - started_ns) as f64 * 1e-9;
        progress.update(elapsed_s.min(args.duration), 0);
        std::thread::sleep(Duration::from_millis(100));
    };
    progress.finish();
    let work = load.map(Load::stop);
    let status = match status {
        Some(s) => s,
        None => {
            let _ = child.kill();
            child.wait().map_err(|_| ExitCode::from(1))?
        }
    };
    Ok((status, work))
}

/// The run's summary, as JSON and typed; exit 1 when it is missing or incomplete.
fn read_summary(json_path: &Path) -> Result<(Value, RunView), ExitCode> {
    let text = std::fs::read_to_string(json_path).map_err(|e| e.to_string());
    let view = text.clone().and_then(|t| RunView::parse(&t));
    match (text, view) {
        (Ok(t), Ok(v)) => Ok((serde_json::from_str(&t).unwrap_or(Value::Null), v)),
        (Err(e), _) | (_, Err(e)) => {
            say(format!(
                "no usable summary from `teleop run` ({}): {e}; FAIL",
                json_path.display()
            ));
            Err(ExitCode::from(1))
        }
    }
}

/// Prints the soak's header, one line per check and the verdict.
fn print_verdict(
    args: &SoakArgs,
    threads: usize,
    work: Option<u64>,
    checks: &[Check],
    advisory: bool,
    pass: bool,
    timing_failed: usize,
) {
    println!(
        "\n  soak: {} s at {} Hz, load {}",
        args.duration,
        args.rate_hz,
        match work {
            Some(units) => format!("{threads} thread(s), {units} work units"),
            None => "off".into(),
        }
    );
    for c in checks {
        println!(
            "  [{}] {}: {}",
            match (c.pass, advisory && c.timing) {
                (true, _) => "ok",
                (false, true) => "FAIL, timing, advisory",
                (false, false) => "FAIL",
            },
            c.name,
            c.measured
        );
    }
    let verdict_text = match (pass, advisory && timing_failed > 0) {
        (true, true) => format!(
            "PASS on integrity; {timing_failed} timing check(s) failed, advisory: this kernel \
             is not PREEMPT_RT (docs/reliability.md)"
        ),
        (true, false) => "PASS".to_string(),
        (false, _) => "FAIL".to_string(),
    };
    println!("  verdict: {verdict_text}");
}
