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

mod load;
mod verdict;

use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode, ExitStatus, Stdio};
use std::time::Duration;

use serde_json::{Value, json};

use crate::executor::clock::now_ns;
use crate::progress::Progress;
use crate::scenario::DEFAULT_SCENARIO;

pub use crate::safety_profile::kernel_is_preempt_rt;

pub use load::Load;
pub use verdict::{Check, Criteria, ProcessView, RunView, verdict};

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
        crate::atomic_file::write_json(&json_path, &Value::Object(out)).map_err(|e| {
            say(format!("cannot write {}: {e}", json_path.display()));
            ExitCode::from(1)
        })?;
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
        cmd.arg("--safety-profile").arg(p.name());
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
