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
//! Each check is either about **integrity** (no sample lost in transport or telemetry, no
//! sample rejected by a guard, `teleop run` ended by itself rather than being killed or
//! crashing) or about **timing** (deadline misses, late torques, and the safe stops and
//! brakes that stalls cause). With `--timing-advisory` on a kernel that is not
//! PREEMPT_RT (`/sys/kernel/realtime` absent or 0), failed timing checks are reported but
//! do not fail the verdict: such a host cannot keep a 4 kHz deadline and says nothing
//! about the code (docs/reliability.md). On a PREEMPT_RT kernel the flag changes nothing.
//!
//! Exit status: 0 PASS; 1 FAIL (or the run could not be started or gathered); 2 bad input.

use std::path::PathBuf;
use std::process::{Command, ExitCode, Stdio};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use serde_json::{Value, json};

use crate::progress::Progress;
use crate::sim::DEFAULT_SCENARIO;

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
    /// Staleness limit of every stream, ms (passed to `teleop run --stale-periods` as
    /// `rate * ms / 1000` periods): a peer silent for longer counts as dead and fails the
    /// run. 50 ms tolerates the multi-millisecond scheduling hiccups of a shared machine.
    #[arg(long, value_name = "MS", default_value_t = 50.0)]
    pub stale_ms: f64,
    /// Raise the scenario's `[safety] plant_missed_periods` (controller: stop commanding,
    /// brake request) and `brake_after_periods` (plant: brake, latched) to this many ms
    /// (`rate * ms / 1000` periods) for the soak; 0 keeps the scenario's own. On a shared,
    /// non-real-time machine the defaults (3 and 5 periods, under 1.3 ms at 4 kHz) latch a
    /// stop on a single scheduling stall; the soak measures the data path, the stops are
    /// the fault tests' subject (docs/reliability.md).
    #[arg(long, value_name = "MS", default_value_t = 50.0)]
    pub safety_ms: f64,
    /// Largest tolerated fraction of deadline misses (and of late torques) per process.
    #[arg(long, value_name = "FRACTION", default_value_t = Criteria::DEFAULT.max_miss_fraction)]
    pub max_miss_fraction: f64,
    /// On a kernel without PREEMPT_RT, report failed timing checks (misses, late torques,
    /// stall-caused safe stops and brakes) without failing the verdict; the integrity
    /// checks (no loss, no rejection, a clean end) still decide. What CI uses on its
    /// virtual machines. No effect on a PREEMPT_RT kernel.
    #[arg(long)]
    pub timing_advisory: bool,
}

/// Whether the running kernel is PREEMPT_RT (`/sys/kernel/realtime` reads 1).
pub fn kernel_is_preempt_rt() -> bool {
    std::fs::read_to_string("/sys/kernel/realtime").is_ok_and(|s| s.trim() == "1")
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

fn count(v: &Value) -> u64 {
    v.as_u64().unwrap_or(0)
}

/// The verdict on a `teleop run --json` summary (`summary`) whose process exited with
/// `run_exit` (`None`: killed by a signal), for `ticks` planned ticks (the miss fractions
/// are taken of the ticks the controller ran, if fewer).
///
/// ```
/// use serde_json::json;
/// use teleop::soak::{Criteria, verdict};
///
/// let ok = json!({
///     "outcome": {"ok": true}, "samples_lost": 1, "late_torques": 2,
///     "samples_lost_by_stream": {"master_cmd": 1, "force_feedback": 0, "telemetry": 0},
///     "deadline_misses_by_process": {"controller": 1, "plant": 0, "master": 1},
///     "processes": {}
/// });
/// assert!(verdict(&ok, Some(0), 10_000, &Criteria::DEFAULT).iter().all(|c| c.pass));
/// let lossy = json!({
///     "outcome": {"ok": true}, "samples_lost": 1, "processes": {},
///     "samples_lost_by_stream": {"master_cmd": 1, "force_feedback": 0, "telemetry": 0}
/// });
/// let checks = verdict(&lossy, Some(0), 10_000, &Criteria::DEFAULT);
/// // A loss fails an integrity check: --timing-advisory cannot excuse it.
/// assert!(checks.iter().any(|c| !c.pass && !c.timing));
/// let stalled = json!({
///     "outcome": {"ok": false}, "samples_lost": 0, "late_torques": 900,
///     "samples_lost_by_stream": {"master_cmd": 0, "force_feedback": 0, "telemetry": 0},
///     "deadline_misses_by_process": {"controller": 800, "plant": 0, "master": 0},
///     "processes": {}
/// });
/// let checks = verdict(&stalled, Some(1), 10_000, &Criteria::DEFAULT);
/// // A run that a stall stopped fails only timing checks.
/// assert!(checks.iter().any(|c| !c.pass));
/// assert!(checks.iter().all(|c| c.pass || c.timing));
/// // Killed by a signal: an integrity failure.
/// let killed = verdict(&ok, None, 10_000, &Criteria::DEFAULT);
/// assert!(killed.iter().any(|c| !c.pass && !c.timing));
/// ```
pub fn verdict(summary: &Value, run_exit: Option<i32>, ticks: u64, c: &Criteria) -> Vec<Check> {
    let mut checks = Vec::new();
    let ok = summary["outcome"]["ok"].as_bool().unwrap_or(false);
    checks.push(check(
        "teleop run ended by itself (exit 0, or 1 for a failure it detected and reported)",
        match run_exit {
            Some(code) => format!("exit {code}"),
            None => "killed by a signal".into(),
        },
        matches!(run_exit, Some(0 | 1)),
    ));
    checks.push(timing(
        "the run completed (all three processes exited 0)",
        match run_exit {
            Some(code) => format!(
                "teleop run exit {code}, outcome {}",
                if ok { "ok" } else { "failed" }
            ),
            None => "teleop run killed by a signal".into(),
        },
        run_exit == Some(0) && ok,
    ));
    // A sender that skipped a period (a deadline miss) never sent that sample, and the
    // receiver counts the gap as lost; what is lost *in transport* is the rest.
    let misses = |role: &str| count(&summary["deadline_misses_by_process"][role]);
    let by_stream = &summary["samples_lost_by_stream"];
    let transport = count(&by_stream["master_cmd"]).saturating_sub(misses("master"))
        + count(&by_stream["force_feedback"]).saturating_sub(misses("controller"));
    let telemetry = count(&by_stream["telemetry"]);
    checks.push(check(
        "no sample lost in transport or telemetry (gaps beyond the senders' skipped periods)",
        format!(
            "{transport} in transport, {telemetry} telemetry rows; all gaps {}",
            count(&summary["samples_lost"])
        ),
        transport == 0 && telemetry == 0 && summary["samples_lost"].is_u64(),
    ));
    // A run that stopped early is judged on the ticks it ran (it fails check 1 anyway).
    let ran = summary["processes"]["controller"]["results"]["ticks_run"]
        .as_u64()
        .filter(|&r| r > 0)
        .unwrap_or(ticks)
        .min(ticks);
    let ticks = ran;
    let limit = (c.max_miss_fraction * ticks as f64).floor() as u64;
    for role in ["controller", "plant", "master"] {
        let misses = count(&summary["deadline_misses_by_process"][role]);
        checks.push(timing(
            format!(
                "{role} deadline misses <= {} of {ticks} ticks ({limit})",
                c.max_miss_fraction
            ),
            misses.to_string(),
            misses <= limit,
        ));
    }
    let late = count(&summary["late_torques"]);
    checks.push(timing(
        format!("late torques at the plant <= {limit}"),
        late.to_string(),
        late <= limit,
    ));
    let ctl = &summary["processes"]["controller"]["results"];
    let plant = &summary["processes"]["plant"]["results"];
    let safe_stop = count(&ctl["safety"]["safe_stop_ticks"]) + count(&ctl["safety"]["brake_ticks"]);
    let escalated = !ctl["escalation"].is_null();
    checks.push(timing(
        "no safe stop, no brake request, no overrun escalation at the controller",
        format!(
            "{safe_stop} safe-stop/brake ticks, escalation {}",
            if escalated { "yes" } else { "no" }
        ),
        safe_stop == 0 && !escalated,
    ));
    let brakes = count(&plant["brake"]["engagements"]);
    checks.push(timing(
        "the plant's brake never engaged after start-up",
        brakes.to_string(),
        brakes == 0,
    ));
    let rejected = count(&ctl["safety"]["master_rejected"])
        + count(&ctl["safety"]["states_rejected"])
        + count(&plant["torque_rejected"]["total"]);
    checks.push(check(
        "no sample rejected by a guard",
        rejected.to_string(),
        rejected == 0,
    ));
    checks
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

/// Writes `scenario` (built-in name or file) with `[safety] plant_missed_periods` and
/// `brake_after_periods` raised to at least `periods` into a temporary file; its path.
fn relaxed_scenario(scenario: &str, periods: u64) -> Result<PathBuf, String> {
    let text = match crate::scenario::builtin_text(scenario) {
        Some(t) => t.to_string(),
        None => std::fs::read_to_string(scenario)
            .map_err(|e| format!("--scenario {scenario}: cannot read it: {e}"))?,
    };
    let mut table: toml::Table = text
        .parse()
        .map_err(|e| format!("--scenario {scenario}: {e}"))?;
    let safety = table
        .entry("safety")
        .or_insert_with(|| toml::Value::Table(toml::Table::new()));
    let toml::Value::Table(safety) = safety else {
        return Err(format!("--scenario {scenario}: [safety] is not a table"));
    };
    for key in ["plant_missed_periods", "brake_after_periods"] {
        let own = safety
            .get(key)
            .and_then(toml::Value::as_integer)
            .unwrap_or(0);
        let raised = i64::try_from(periods).unwrap_or(i64::MAX).max(own);
        safety.insert(key.into(), toml::Value::Integer(raised));
    }
    let stem = std::path::Path::new(scenario)
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("scenario");
    let path = std::env::temp_dir().join(format!("teleop-soak-{}-{stem}.toml", std::process::id()));
    std::fs::write(&path, table.to_string())
        .map_err(|e| format!("cannot write {}: {e}", path.display()))?;
    Ok(path)
}

fn say(msg: impl std::fmt::Display) {
    eprintln!("teleop soak: {msg}");
}

/// `teleop soak`.
pub fn main(args: &SoakArgs) -> ExitCode {
    if !(args.duration.is_finite() && args.duration > 0.0 && args.duration <= 86_400.0) {
        say(format!(
            "--duration {}: allowed is 0 < S <= 86400",
            args.duration
        ));
        return ExitCode::from(2);
    }
    if !(args.max_miss_fraction.is_finite() && (0.0..=1.0).contains(&args.max_miss_fraction)) {
        say(format!(
            "--max-miss-fraction {}: allowed is 0 to 1",
            args.max_miss_fraction
        ));
        return ExitCode::from(2);
    }
    let stale_periods = (args.stale_ms * 1e-3 * args.rate_hz).round();
    if !(args.stale_ms.is_finite() && (1.0..=1e9).contains(&stale_periods)) {
        say(format!(
            "--stale-ms {}: allowed is at least one period and at most 1e9 periods",
            args.stale_ms
        ));
        return ExitCode::from(2);
    }
    let safety_periods = (args.safety_ms * 1e-3 * args.rate_hz).round();
    if !(args.safety_ms.is_finite() && (0.0..=10_000.0).contains(&safety_periods)) {
        say(format!(
            "--safety-ms {}: allowed is 0 (keep the scenario's) up to 10000 periods",
            args.safety_ms
        ));
        return ExitCode::from(2);
    }
    let scenario_arg = if safety_periods >= 1.0 {
        match relaxed_scenario(&args.scenario, safety_periods as u64) {
            Ok(path) => path.display().to_string(),
            Err(e) => {
                say(e);
                return ExitCode::from(2);
            }
        }
    } else {
        args.scenario.clone()
    };
    let threads = match args.load_threads {
        Some(0) | Some(257..) => {
            say(format!(
                "--load-threads {}: allowed is 1 to 256",
                args.load_threads.unwrap_or(0)
            ));
            return ExitCode::from(2);
        }
        Some(n) => n,
        None => std::thread::available_parallelism().map_or(2, |n| n.get()),
    };
    let exe = match std::env::current_exe() {
        Ok(e) => e,
        Err(e) => {
            say(format!("cannot find my own executable: {e}"));
            return ExitCode::from(1);
        }
    };
    let json_path = match &args.json {
        Some(p) => p.clone(),
        None => std::env::temp_dir().join(format!("teleop-soak-{}.json", std::process::id())),
    };
    let _ = std::fs::remove_file(&json_path);
    // The flag lets this process outlive a Ctrl-C long enough to reap its `teleop run`
    // (which gets the terminal's SIGINT itself and stops its three processes).
    let _ = crate::executor::shutdown::install();

    let mut cmd = Command::new(&exe);
    cmd.arg("run")
        .arg("--scenario")
        .arg(&scenario_arg)
        .arg("--duration")
        .arg(args.duration.to_string())
        .arg("--rate-hz")
        .arg(args.rate_hz.to_string())
        .arg("--stale-periods")
        .arg(format!("{stale_periods}"))
        .arg("--json")
        .arg(&json_path)
        .stdin(Stdio::null());
    if let Some(out) = &args.out {
        cmd.arg("--out").arg(out);
    }
    // If this process dies (even by SIGKILL), its `teleop run` gets SIGTERM and stops its
    // three processes: a soak never leaves a run behind.
    let parent = std::process::id() as libc::pid_t;
    // SAFETY: between fork and exec only async-signal-safe calls (prctl, getppid, _exit).
    unsafe {
        use std::os::unix::process::CommandExt;
        cmd.pre_exec(move || {
            libc::prctl(
                libc::PR_SET_PDEATHSIG,
                libc::SIGTERM as libc::c_ulong,
                0,
                0,
                0,
            );
            if libc::getppid() != parent {
                libc::_exit(1);
            }
            Ok(())
        });
    }
    say(format!(
        "{} s at {} Hz, scenario {}, staleness limit {} ms ({stale_periods} periods), \
         safety periods {} ms ({safety_periods}), load {}",
        args.duration,
        args.rate_hz,
        args.scenario,
        args.stale_ms,
        args.safety_ms,
        if args.load {
            format!("{threads} busy thread(s)")
        } else {
            "off".into()
        }
    ));
    let load = if args.load {
        match Load::start(threads) {
            Ok(l) => Some(l),
            Err(e) => {
                say(format!("cannot start the load threads: {e}"));
                return ExitCode::from(1);
            }
        }
    } else {
        None
    };
    let mut child = match cmd.spawn() {
        Ok(c) => c,
        Err(e) => {
            say(format!("cannot start `teleop run`: {e}"));
            return ExitCode::from(1);
        }
    };
    let started = Instant::now();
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
        progress.update(started.elapsed().as_secs_f64().min(args.duration), 0);
        std::thread::sleep(Duration::from_millis(100));
    };
    progress.finish();
    let work = load.map(Load::stop);
    if scenario_arg != args.scenario {
        let _ = std::fs::remove_file(&scenario_arg);
    }
    let status = match status {
        Some(s) => s,
        None => {
            let _ = child.kill();
            match child.wait() {
                Ok(s) => s,
                Err(_) => return ExitCode::from(1),
            }
        }
    };
    if status.code() == Some(2) {
        say("`teleop run` refused the input (exit 2)");
        return ExitCode::from(2);
    }
    let summary: Value = match std::fs::read_to_string(&json_path)
        .map_err(|e| e.to_string())
        .and_then(|t| serde_json::from_str(&t).map_err(|e| e.to_string()))
    {
        Ok(v) => v,
        Err(e) => {
            say(format!(
                "no summary from `teleop run` ({}): {e}; FAIL",
                json_path.display()
            ));
            return ExitCode::from(1);
        }
    };
    let ticks = (args.duration * args.rate_hz).round() as u64;
    let criteria = Criteria {
        max_miss_fraction: args.max_miss_fraction,
    };
    let checks = verdict(&summary, status.code(), ticks, &criteria);
    let advisory = args.timing_advisory && !kernel_is_preempt_rt();
    let pass = checks.iter().all(|c| c.pass || (advisory && c.timing));
    let timing_failed = checks.iter().filter(|c| !c.pass && c.timing).count();

    println!(
        "\n  soak: {} s at {} Hz, load {}",
        args.duration,
        args.rate_hz,
        match work {
            Some(units) => format!("{threads} thread(s), {units} work units"),
            None => "off".into(),
        }
    );
    for c in &checks {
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
            "stale_ms": args.stale_ms,
            "safety_ms": args.safety_ms,
            "criteria": {"max_miss_fraction": criteria.max_miss_fraction},
            "checks": checks,
            "timing_advisory": advisory,
            "timing_checks_failed": timing_failed,
            "verdict": if pass { "PASS" } else { "FAIL" },
        }),
    );
    if args.json.is_some() {
        let text = serde_json::to_string_pretty(&Value::Object(out)).unwrap_or_default();
        let tmp = json_path.with_extension("json.tmp");
        if let Err(e) = std::fs::write(&tmp, format!("{text}\n"))
            .and_then(|()| std::fs::rename(&tmp, &json_path))
        {
            say(format!("cannot write {}: {e}", json_path.display()));
            return ExitCode::from(1);
        }
    } else {
        let _ = std::fs::remove_file(&json_path);
    }
    if pass {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    }
}
