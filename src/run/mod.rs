//! `teleop run`: the deployed system on one machine. Starts `teleop plant`,
//! `teleop controller` and `teleop master` from this binary on a shared tick grid, over
//! iceoryx2 shared memory under one instance prefix, supervises them
//! ([`supervisor`]), removes the run's shared-memory files, joins their results into the
//! `teleop sim` metrics plus latency and loss figures ([`gather`]), and prints one
//! summary.
//!
//! Exit status: 0 when all three processes completed; 1 when one failed (the summary
//! names it, with its exit status or signal and its last output lines), the run timed
//! out, or its results are incomplete; 2 for bad input; 130 when interrupted.

pub mod gather;
mod host;
mod summary;
pub mod supervisor;

use std::ffi::OsString;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::{Duration, Instant};

use serde::{Deserialize, Serialize};
use shm_bridge::Instance;

use crate::process::report::{
    self, ControllerResults, MasterResults, PlantResults, StreamIn, StreamOut,
};
use crate::scenario::{self, ArmDynamics, SafetyArgs, ScenarioArgs};
use crate::wiring::{ContactKind, MasterMode};
pub(crate) use host::{Host, Launched};
use host::{instances, remove_all};
use supervisor::{ChildSpec, Ending, Supervision};

/// Arguments of `teleop run`.
#[derive(Debug, Clone, clap::Args)]
pub struct RunArgs {
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    #[command(flatten)]
    pub output: crate::plot::RunOutput,
    /// Directory for the processes' result files [default:
    /// target/teleop-runs/INSTANCE if ./target exists, else $TMPDIR/teleop-runs/INSTANCE].
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Shared-memory namespace of the run [default: teleop-PID-NANOS, unique per launch].
    #[arg(long, value_name = "NAME")]
    pub instance: Option<String>,
    /// Time between launch and tick 0, for the processes to start and connect, s.
    #[arg(long, value_name = "S", default_value_t = 1.5)]
    pub startup_margin: f64,
    /// Time the processes get to stop after SIGTERM before SIGKILL, s.
    #[arg(long, value_name = "S", default_value_t = 2.0)]
    pub grace: f64,
    /// How the master moves: the scripted trajectory, or a simulated master arm held by
    /// the surgeon model (eq. 17) with force feedback.
    #[arg(long, value_enum, default_value_t = MasterMode::Scripted)]
    pub master_mode: MasterMode,
    /// Tissue at the slave's instrument tip (`teleop sim --contact` models the same).
    #[arg(long, value_enum, default_value_t = ContactKind::None)]
    pub contact: ContactKind,
    /// Record every input of the controller's pipeline, and each step, to FILE: `teleop
    /// replay FILE` replays it bit for bit, or through a changed controller
    /// (docs/recording.md).
    #[arg(long, value_name = "FILE")]
    pub record: Option<PathBuf>,
    /// Run the processes as normal threads instead of SCHED_FIFO.
    #[arg(long)]
    pub no_rt: bool,
    #[command(flatten)]
    pub safety: SafetyArgs,
    /// Test hook: `ROLE:exit@S`, `ROLE:stall@S`, `ROLE:nan@S` or `ROLE:range@S` for one
    /// process (nan/range corrupt its output stream for two ticks).
    #[arg(long, value_name = "ROLE:exit@S", hide = true)]
    pub fault: Option<String>,
    /// How master commands and force feedback cross between the master and the
    /// controller: iceoryx2 shared memory, or zenoh through a gateway on each side (both
    /// on this machine; docs/transport.md).
    #[arg(long, value_enum, default_value_t = MasterLink::Iceoryx2)]
    pub master_link: MasterLink,
    /// With `--master-link zenoh`: the endpoint the console side listens on, so an
    /// outside zenoh client can connect and watch [default: a free port on 127.0.0.1].
    #[arg(long, value_name = "ENDPOINT", requires = "master_link")]
    pub zenoh_listen: Option<String>,
}

/// The transport of the master link (`--master-link`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum MasterLink {
    /// iceoryx2 shared memory, as the other streams.
    Iceoryx2,
    /// zenoh, through a gateway on each side.
    Zenoh,
}

impl RunArgs {
    /// What `teleop` with no arguments runs: `teleop run` with every flag at its default
    /// (the default scenario, summary only), parsed from an empty command line so that
    /// the two cannot drift apart.
    pub fn default_run() -> Self {
        use clap::{Args as _, FromArgMatches as _};
        let matches = Self::augment_args(clap::Command::new("run"))
            .try_get_matches_from(["run"])
            .expect("`teleop run` without a flag parses");
        Self::from_arg_matches(&matches).expect("`teleop run` without a flag parses")
    }
}

pub(crate) const ROLES: [&str; 3] = ["plant", "controller", "master"];

fn say(msg: impl std::fmt::Display) {
    eprintln!("teleop run: {msg}");
}

/// `teleop run` over iceoryx2 alone.
struct OneHost;
impl Host for OneHost {}

/// `teleop run` with the master link over iceoryx2; the command line
/// ([`crate::cli::main`]) sends `--master-link zenoh` to the zenoh gateways instead.
pub fn main(args: &RunArgs) -> ExitCode {
    deployed(args, &mut OneHost)
}

/// A run of `host`'s processes, with the summary of `teleop run`.
pub(crate) fn deployed(args: &RunArgs, host: &mut impl Host) -> ExitCode {
    match launch(args, host) {
        Ok(mut l) => {
            let report = crate::with_scenario!(&l.scenario, sc => summary::report(
                args,
                sc,
                &l.instance,
                &l.out_dir,
                &l.supervision,
                &mut l.problems,
            ));
            for p in &l.problems {
                say(format!("problem: {p}"));
            }
            l.exit_code(report)
        }
        Err(code) => code,
    }
}

/// Loads and checks the scenario, starts `host`'s processes, supervises them until they
/// end and removes their shared memory; prints how it ended. `Err`: the exit code of a
/// run that could not start.
pub(crate) fn launch(args: &RunArgs, host: &mut impl Host) -> Result<Launched, ExitCode> {
    let overrides = args.scenario.overrides(args.safety.overrides());
    let any = scenario::load_any(&args.scenario.name, &overrides).map_err(|e| {
        say(e);
        ExitCode::from(2)
    })?;
    let (instance, out_dir, supervision, problems) =
        crate::with_scenario!(&any, sc => launch_scenario(args, sc, host))?;
    Ok(Launched {
        scenario: any,
        instance,
        out_dir,
        supervision,
        problems,
    })
}

/// [`launch`] of the loaded scenario, for its arm's joint count `N`.
fn launch_scenario<const N: usize, D: ArmDynamics<N>>(
    args: &RunArgs,
    sc: &scenario::Scenario<N, D>,
    host: &mut impl Host,
) -> Result<(Instance, PathBuf, Supervision, Vec<String>), ExitCode> {
    let bad = |msg: String| {
        say(msg);
        ExitCode::from(2)
    };
    check_scenario(sc).map_err(bad)?;
    let fault = check_args(args).map_err(bad)?;
    let instance = match &args.instance {
        Some(name) => Instance::new(name).map_err(|e| bad(e.to_string()))?,
        None => Instance::unique(),
    };
    let exe = std::env::current_exe().map_err(|e| {
        say(format!("cannot find my own executable: {e}"));
        ExitCode::from(1)
    })?;
    let out_dir = args
        .out
        .clone()
        .unwrap_or_else(|| default_out_dir(instance.name()));
    std::fs::create_dir_all(&out_dir)
        .map_err(|e| bad(format!("cannot create --out {}: {e}", out_dir.display())))?;
    for role in ROLES {
        for ext in ["json", "csv"] {
            let _ = std::fs::remove_file(out_dir.join(format!("{role}.{ext}")));
        }
    }

    let cleaned = shm_bridge::cleanup_stale_runs();
    if cleaned.dead_nodes_removed + cleaned.files_removed > 0 {
        say(format!("cleaned up after earlier runs: {cleaned}"));
    }
    let instances = instances(host, &instance);
    for i in &instances {
        if !i.leftover_files().is_empty() {
            return Err(bad(format!(
                "instance {:?} is in use (its shared-memory files exist: {}); choose another --instance",
                i.name(),
                i.leftover_files()[0].display()
            )));
        }
    }
    if let Err(e) = supervisor::install_signal_handlers() {
        say(format!("cannot install the SIGINT/SIGTERM handlers: {e}"));
        return Err(ExitCode::from(1));
    }

    let margin_ns = (args.startup_margin * 1e9) as i64;
    let proposed = crate::executor::clock::now_ns() + margin_ns;
    let t0_ns = match host.start(sc, &instance, proposed) {
        Ok(t0) => t0,
        Err((why, code)) => {
            say(why);
            host.abort();
            let problems = remove_all(&instances);
            problems.iter().for_each(|p| say(format!("problem: {p}")));
            return Err(ExitCode::from(code));
        }
    };
    let run_ns = (sc.run.ticks as i64 + 1) * sc.run.period_ns;
    let to_t0 = Duration::from_nanos((t0_ns - crate::executor::clock::now_ns()).max(0) as u64);
    let deadline =
        Instant::now() + to_t0 + Duration::from_nanos(run_ns as u64) + Duration::from_secs(10);
    let specs: Vec<ChildSpec> = host
        .roles()
        .iter()
        .map(|&role| ChildSpec {
            role,
            args: child_args(
                args,
                &host.instance_of(role, &instance),
                t0_ns,
                &out_dir,
                role,
                fault.as_ref(),
            ),
        })
        .collect();
    say(format!(
        "instance {}, scenario {} ({} ticks at {} Hz), results in {}",
        instance.name(),
        sc.name,
        sc.run.ticks,
        sc.run.rate_hz,
        out_dir.display()
    ));
    let clock = supervisor::RunClock {
        t0_ns,
        duration_s: run_ns as f64 * 1e-9,
        results_dir: out_dir.clone(),
    };
    let react_ns = react_ns(args, sc);
    let supervision = supervisor::supervise(
        &exe,
        &specs,
        deadline + Duration::from_nanos(react_ns as u64),
        Duration::from_secs_f64(args.grace),
        Duration::from_nanos(react_ns as u64),
        &clock,
    );

    let mut problems = host.finish(&out_dir, &supervision);
    problems.extend(remove_all(&instances));

    if let Some(text) = describe_ending(&supervision, &Results::read(&out_dir)) {
        eprint!("{text}");
    }
    Ok((instance, out_dir, supervision, problems))
}

/// The timing arguments checked; the `--fault` asked for. `Err` names the bad one.
fn check_args(args: &RunArgs) -> Result<Option<(String, String)>, String> {
    if !(0.1..=60.0).contains(&args.startup_margin) {
        return Err(format!(
            "--startup-margin {}: allowed is 0.1 to 60 s",
            args.startup_margin
        ));
    }
    if !(0.0..=60.0).contains(&args.grace) {
        return Err(format!("--grace {}: allowed is 0 to 60 s", args.grace));
    }
    args.fault.as_deref().map(parse_fault).transpose()
}

/// The scenario checked for `teleop run`; its safety profile and warnings printed.
/// `Err` is the reason it is unusable.
fn check_scenario<const N: usize, D>(sc: &scenario::Scenario<N, D>) -> Result<(), String> {
    crate::process::check_rate(sc)?;
    say(sc.safety.describe(sc.run.rate_hz));
    for w in &sc.warnings {
        say(format!("warning: {w}"));
    }
    Ok(())
}

/// Removes the run's shared-memory files; what went wrong, as problems of the run.
pub(crate) fn remove_shared_memory(instance: &Instance) -> Vec<String> {
    let mut problems: Vec<String> = Vec::new();
    match instance.remove() {
        Ok(_) => {}
        Err(e) => problems.push(format!("shared-memory cleanup: {e}")),
    }
    let left = instance.leftover_files();
    if !left.is_empty() {
        problems.push(format!(
            "{} shared-memory file(s) of instance {} are left: {}",
            left.len(),
            instance.name(),
            left.iter()
                .map(|p| p.display().to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ));
    }
    problems
}

/// After a failure the others get this long to notice it on their own (a silent
/// master is safe-stopped only after the delay plus the hold and stop timeouts), ns.
fn react_ns<const N: usize, D>(args: &RunArgs, sc: &scenario::Scenario<N, D>) -> i64 {
    let stale_ns = args.safety.stale_periods(sc) as i64 * sc.run.period_ns;
    let wd = sc.safety.master_watchdog;
    stale_ns
        + sc.delay.profile.max_delay_ns()
        + wd.hold_timeout_ns
        + wd.stop_timeout_ns
        + 500_000_000
}

pub(crate) fn default_out_dir(instance: &str) -> PathBuf {
    let target = Path::new("target");
    let base = if target.is_dir() {
        target.join("teleop-runs")
    } else {
        std::env::temp_dir().join("teleop-runs")
    };
    base.join(instance)
}

fn parse_fault(s: &str) -> Result<(String, String), String> {
    let (role, fault) = s.split_once(':').ok_or_else(|| {
        format!("--fault {s}: expected ROLE:exit@S, ROLE:stall@S, ROLE:nan@S or ROLE:range@S")
    })?;
    if !ROLES.contains(&role) {
        return Err(format!(
            "--fault {s}: ROLE must be plant, controller or master"
        ));
    }
    fault
        .parse::<crate::process::Fault>()
        .map_err(|e| format!("--fault {s}: {e}"))?;
    Ok((role.into(), fault.into()))
}

fn child_args(
    args: &RunArgs,
    instance: &Instance,
    t0_ns: i64,
    out_dir: &Path,
    role: &str,
    fault: Option<&(String, String)>,
) -> Vec<OsString> {
    let mut v: Vec<OsString> = vec![
        "--instance".into(),
        instance.name().into(),
        format!("--t0-ns={t0_ns}").into(),
        "--out-dir".into(),
        out_dir.into(),
    ];
    v.extend(args.scenario.to_args());
    v.extend(args.safety.to_args());
    if args.no_rt {
        v.extend(["--priority".into(), "0".into()]);
    }
    if role == "master" {
        v.extend(["--mode".into(), args.master_mode.as_str().into()]);
    }
    if role == "controller"
        && let Some(file) = &args.record
    {
        let file = std::path::absolute(file).unwrap_or_else(|_| file.clone());
        v.extend(["--record".into(), file.into()]);
    }
    if role == "plant" {
        v.extend(["--contact".into(), args.contact.as_str().into()]);
    }
    if let Some((r, f)) = fault
        && r == role
    {
        v.extend(["--fault".into(), f.into()]);
    }
    v
}

/// The process to blame for a failed run, and why: a child that was killed by a signal
/// or left no results is blamed itself (its peers only saw its silence); otherwise the
/// child that detected a failure at the earliest tick (a stalled process exits last, but
/// its peers name it in their staleness messages).
fn culprit(s: &Supervision, results: &Results) -> Option<(usize, Option<String>)> {
    let Ending::ChildFailed(first) = s.ending else {
        return None;
    };
    let c = &s.children[first];
    let by_signal = c.status.is_some_and(|st| st.code().is_none());
    if by_signal || c.spawn_error.is_some() || !results.has(c.role) {
        return Some((first, None));
    }
    let earliest = s
        .children
        .iter()
        .enumerate()
        .filter_map(|(i, c)| {
            let (tick, why) = results.failure(c.role)?;
            Some((tick, i, why))
        })
        .min();
    match earliest {
        Some((_, i, why)) => Some((i, Some(why))),
        None => Some((first, None)),
    }
}

/// The failure report: who failed and why, with its last lines; `None` if all three
/// completed.
fn describe_ending(s: &Supervision, results: &Results) -> Option<String> {
    let mut out = String::new();
    let mut named = None;
    match s.ending {
        Ending::Completed => return None,
        Ending::ChildFailed(first) => {
            let (i, why) = culprit(s, results).unwrap_or((first, None));
            named = Some(i);
            let c = &s.children[i];
            match why {
                Some(why) => {
                    let _ = writeln!(
                        out,
                        "teleop run: FAILED: the {} process (pid {}) {}: {why}",
                        c.role,
                        c.pid,
                        c.describe()
                    );
                }
                None => {
                    let _ = writeln!(
                        out,
                        "teleop run: FAILED: the {} process (pid {}) {}",
                        c.role,
                        c.pid,
                        c.describe()
                    );
                }
            }
            if !c.tail.is_empty() {
                let _ = writeln!(out, "  its last output lines:");
                for l in &c.tail {
                    let _ = writeln!(out, "    {l}");
                }
            }
            if i != first {
                let _ = writeln!(
                    out,
                    "  (the first to exit was the {})",
                    s.children[first].role
                );
            }
        }
        Ending::Interrupted => {
            let _ = writeln!(out, "teleop run: interrupted; stopped the processes");
        }
        Ending::TimedOut => {
            let _ = writeln!(
                out,
                "teleop run: FAILED: the processes did not finish in time; stopped them"
            );
        }
    }
    for (i, c) in s.children.iter().enumerate() {
        if named == Some(i) {
            continue;
        }
        let how = match (c.sent_sigkill, c.sent_sigterm) {
            (true, _) => " after SIGTERM and SIGKILL",
            (false, true) => " after SIGTERM",
            _ => "",
        };
        let _ = writeln!(out, "  {}: {}{how}", c.role, c.describe());
    }
    Some(out)
}

/// The processes' typed results (each `Err` says why it is missing).
struct Results {
    controller: Result<ControllerResults, String>,
    plant: Result<PlantResults, String>,
    master: Result<MasterResults, String>,
}

impl Results {
    fn read(dir: &Path) -> Self {
        Self {
            controller: report::read(dir, "controller"),
            plant: report::read(dir, "plant"),
            master: report::read(dir, "master"),
        }
    }

    /// The part of `role`'s results every process writes, if it left them.
    fn record(&self, role: &str) -> Option<&report::ProcessRecord> {
        match role {
            "controller" => self.controller.as_ref().ok().map(|r| &r.record),
            "plant" => self.plant.as_ref().ok().map(|r| &r.record),
            _ => self.master.as_ref().ok().map(|r| &r.record),
        }
    }

    /// `(failed_at_tick, failure)` of `role`, if it reported one.
    fn failure(&self, role: &str) -> Option<(u64, String)> {
        let r = self.record(role)?;
        Some((r.failed_at_tick?, r.failure.clone()?))
    }

    fn executor(&self, role: &str) -> Option<&report::ExecutorRecord> {
        self.record(role).map(|r| &r.executor)
    }

    fn has(&self, role: &str) -> bool {
        self.record(role).is_some()
    }

    /// Every stream with what its sender sent and its receiver counted.
    fn streams(&self) -> Vec<StreamRecord> {
        let records: Vec<&report::ProcessRecord> = ["controller", "plant", "master"]
            .into_iter()
            .filter_map(|role| self.record(role))
            .collect();
        let outs: Vec<&StreamOut> = records.iter().flat_map(|r| &r.streams_out).collect();
        let ins: Vec<&StreamIn> = records.iter().flat_map(|r| &r.streams_in).collect();
        STREAMS
            .iter()
            .map(|&(stream, from, to)| {
                let input = ins.iter().find(|s| s.stream == stream);
                StreamRecord {
                    stream: stream.into(),
                    from: from.into(),
                    to: to.into(),
                    sent: outs.iter().find(|s| s.stream == stream).map(|s| s.sent),
                    received: input.map(|s| s.received),
                    lost: input.map(|s| s.lost),
                    reordered: input.map(|s| s.reordered),
                    longest_silence_periods: input.map(|s| s.longest_silence_periods),
                }
            })
            .collect()
    }
}

/// The four streams of a run: name, publisher, subscriber.
const STREAMS: [(&str, &str, &str); 4] = [
    ("master_cmd", "master", "controller"),
    ("slave_state", "plant", "controller"),
    ("torque_cmd", "controller", "plant"),
    ("force_feedback", "controller", "master"),
];

/// One stream of the run, as its sender and receiver counted it (`None`: that process
/// left no results).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StreamRecord {
    pub stream: String,
    pub from: String,
    pub to: String,
    pub sent: Option<u64>,
    pub received: Option<u64>,
    /// Lost in transport (gaps in the publisher's sent index).
    pub lost: Option<u64>,
    pub reordered: Option<u64>,
    /// The receiver's longest run of periods without a new sample.
    pub longest_silence_periods: Option<u64>,
}

/// What the run's verdict rests on: `ok` only when nothing unsafe happened and nothing is
/// missing. `findings` lists, first cause first, what did happen.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Outcome {
    pub ok: bool,
    pub ending: String,
    pub failed_process: Option<String>,
    pub reason: Option<String>,
    pub findings: Vec<String>,
    /// What the run handled safely but reports (samples its guards rejected).
    pub notices: Vec<String>,
    /// The processes whose rows end before the last tick: `{role, last_tick}`.
    pub ended_early: Vec<EndedEarly>,
}

/// A process's rows ending before the run's last tick.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EndedEarly {
    pub process: String,
    pub last_tick: Option<u64>,
}
