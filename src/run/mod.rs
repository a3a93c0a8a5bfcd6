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
pub mod supervisor;

use std::ffi::OsString;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::{Duration, Instant};

use serde_json::{Value, json};
use shm_bridge::Instance;

use crate::process::master::MasterMode;
use crate::process::plant::ContactKind;
use crate::scenario::{self, DelayOverride, Overrides};
use crate::sim::DEFAULT_SCENARIO;
use supervisor::{ChildSpec, Ending, Supervision};

/// Arguments of `teleop run`.
#[derive(Debug, Clone, clap::Args)]
pub struct RunArgs {
    /// Built-in scenario name, or path to a scenario TOML file.
    #[arg(long, value_name = "NAME|FILE.toml", default_value = DEFAULT_SCENARIO)]
    pub scenario: String,
    /// Duration, s [default: the scenario's run.duration_s].
    #[arg(long, value_name = "S")]
    pub duration: Option<f64>,
    /// Control rate, Hz (whole number) [default: the scenario's run.rate_hz].
    #[arg(long, value_name = "R")]
    pub rate_hz: Option<f64>,
    /// One-way delay T_m = T_s: `const:SECONDS` or `paper-piecewise`.
    #[arg(long, value_name = "const:SECONDS|paper-piecewise")]
    pub delay: Option<DelayOverride>,
    /// Write the summary as JSON here.
    #[arg(long, value_name = "FILE.json")]
    pub json: Option<PathBuf>,
    /// Write the joined per-tick trace CSV here (the `teleop sim` trace format).
    #[arg(long, value_name = "FILE.csv")]
    pub trace: Option<PathBuf>,
    /// Write figures of the run into DIR: the paper's Section IV figures per joint (as
    /// `teleop sim --plot`), and `latency` — the controller's wake-up and compute time and
    /// the plant's end-to-end latency on HdrHistogram's percentile axis, against the period.
    #[arg(long, value_name = "DIR")]
    pub plot: Option<PathBuf>,
    /// Image format of --plot.
    #[arg(long, value_enum, default_value_t = crate::plot::ImageFormat::Svg, requires = "plot")]
    pub format: crate::plot::ImageFormat,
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
    /// Tissue at the slave's instrument tip (not modelled by `teleop sim`: only `none`
    /// is comparable with it).
    #[arg(long, value_enum, default_value_t = ContactKind::None)]
    pub contact: ContactKind,
    /// Run the processes as normal threads instead of SCHED_FIFO.
    #[arg(long)]
    pub no_rt: bool,
    /// Missed samples in a row after which a peer counts as dead or stalled
    /// [default: the periods in 100 ms, at least 20].
    #[arg(long, value_name = "N")]
    pub stale_periods: Option<u64>,
    /// Test hook: `ROLE:exit@S`, `ROLE:stall@S`, `ROLE:nan@S` or `ROLE:range@S` for one
    /// process (nan/range corrupt its output stream for two ticks).
    #[arg(long, value_name = "ROLE:exit@S", hide = true)]
    pub fault: Option<String>,
}

impl RunArgs {
    /// What `teleop` with no arguments runs: the default scenario, summary only.
    pub fn default_run() -> Self {
        Self {
            scenario: DEFAULT_SCENARIO.into(),
            duration: None,
            rate_hz: None,
            delay: None,
            json: None,
            trace: None,
            plot: None,
            format: crate::plot::ImageFormat::Svg,
            out: None,
            instance: None,
            startup_margin: 1.5,
            grace: 2.0,
            master_mode: MasterMode::Scripted,
            contact: ContactKind::None,
            no_rt: false,
            stale_periods: None,
            fault: None,
        }
    }
}

const ROLES: [&str; 3] = ["plant", "controller", "master"];

fn say(msg: impl std::fmt::Display) {
    eprintln!("teleop run: {msg}");
}

/// `teleop run`.
pub fn main(args: &RunArgs) -> ExitCode {
    let bad = |msg: String| {
        say(msg);
        ExitCode::from(2)
    };
    let overrides = Overrides {
        rate_hz: args.rate_hz,
        duration_s: args.duration,
        delay: args.delay,
    };
    let sc = match scenario::load(&args.scenario, &overrides) {
        Ok(sc) => sc,
        Err(e) => return bad(e.to_string()),
    };
    if let Err(e) = crate::process::check_rate(&sc) {
        return bad(e);
    }
    for w in &sc.warnings {
        say(format!("warning: {w}"));
    }
    if !(0.1..=60.0).contains(&args.startup_margin) {
        return bad(format!(
            "--startup-margin {}: allowed is 0.1 to 60 s",
            args.startup_margin
        ));
    }
    if !(0.0..=60.0).contains(&args.grace) {
        return bad(format!("--grace {}: allowed is 0 to 60 s", args.grace));
    }
    let fault = match args.fault.as_deref().map(parse_fault).transpose() {
        Ok(f) => f,
        Err(e) => return bad(e),
    };
    let instance = match &args.instance {
        Some(name) => match Instance::new(name) {
            Ok(i) => i,
            Err(e) => return bad(e.to_string()),
        },
        None => Instance::unique(),
    };
    let exe = match std::env::current_exe() {
        Ok(exe) => exe,
        Err(e) => {
            say(format!("cannot find my own executable: {e}"));
            return ExitCode::from(1);
        }
    };
    let out_dir = args
        .out
        .clone()
        .unwrap_or_else(|| default_out_dir(instance.name()));
    if let Err(e) = std::fs::create_dir_all(&out_dir) {
        return bad(format!("cannot create --out {}: {e}", out_dir.display()));
    }
    for role in ROLES {
        for ext in ["json", "csv"] {
            let _ = std::fs::remove_file(out_dir.join(format!("{role}.{ext}")));
        }
    }

    let cleaned = shm_bridge::cleanup_stale_runs();
    if cleaned.dead_nodes_removed + cleaned.files_removed > 0 {
        say(format!("cleaned up after earlier runs: {cleaned}"));
    }
    if !instance.leftover_files().is_empty() {
        return bad(format!(
            "instance {:?} is in use (its shared-memory files exist: {}); choose another --instance",
            instance.name(),
            instance.leftover_files()[0].display()
        ));
    }
    if let Err(e) = supervisor::install_signal_handlers() {
        say(format!("cannot install the SIGINT/SIGTERM handlers: {e}"));
        return ExitCode::from(1);
    }

    let margin_ns = (args.startup_margin * 1e9) as i64;
    let t0_ns = crate::executor::clock::now_ns() + margin_ns;
    let run_ns = (sc.run.ticks as i64 + 1) * sc.run.period_ns;
    let deadline = Instant::now()
        + Duration::from_nanos((margin_ns + run_ns) as u64)
        + Duration::from_secs(10);
    let specs: Vec<ChildSpec> = ROLES
        .iter()
        .map(|&role| ChildSpec {
            role,
            args: child_args(args, &instance, t0_ns, &out_dir, role, fault.as_ref()),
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
        t0: Instant::now() + Duration::from_nanos(margin_ns.max(0) as u64),
        duration_s: run_ns as f64 * 1e-9,
    };
    let supervision = supervisor::supervise(
        &exe,
        &specs,
        deadline,
        Duration::from_secs_f64(args.grace),
        &clock,
    );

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

    let failure_text = describe_ending(&supervision, &out_dir);
    if let Some(text) = &failure_text {
        eprint!("{text}");
    }
    let report = report(args, &sc, &instance, &out_dir, &supervision, &mut problems);
    for p in &problems {
        say(format!("problem: {p}"));
    }
    match supervision.ending {
        Ending::Interrupted => ExitCode::from(130),
        Ending::Completed if problems.is_empty() && report => ExitCode::SUCCESS,
        _ => ExitCode::from(1),
    }
}

fn default_out_dir(instance: &str) -> PathBuf {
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
        "--scenario".into(),
        args.scenario.clone().into(),
        format!("--t0-ns={t0_ns}").into(),
        "--out-dir".into(),
        out_dir.into(),
    ];
    if let Some(n) = args.stale_periods {
        v.extend(["--stale-periods".into(), n.to_string().into()]);
    }
    if let Some(d) = args.duration {
        v.extend(["--duration".into(), d.to_string().into()]);
    }
    if let Some(r) = args.rate_hz {
        v.extend(["--rate-hz".into(), r.to_string().into()]);
    }
    if let Some(d) = args.delay {
        let text = match d {
            DelayOverride::ConstantS(s) => format!("const:{s}"),
            DelayOverride::PaperPiecewise => "paper-piecewise".into(),
        };
        v.extend(["--delay".into(), text.into()]);
    }
    if args.no_rt {
        v.extend(["--priority".into(), "0".into()]);
    }
    if role == "master" {
        v.extend(["--mode".into(), args.master_mode.as_str().into()]);
    }
    if role == "plant" {
        let contact = match args.contact {
            ContactKind::None => "none",
            ContactKind::Wall => "wall",
            ContactKind::Needle => "needle",
        };
        v.extend(["--contact".into(), contact.into()]);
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
fn culprit(s: &Supervision, out_dir: &Path) -> Option<(usize, Option<String>)> {
    let Ending::ChildFailed(first) = s.ending else {
        return None;
    };
    let c = &s.children[first];
    let by_signal = c.status.is_some_and(|st| st.code().is_none());
    let results = |role: &str| gather::read_results(out_dir, role).ok();
    if by_signal || c.spawn_error.is_some() || results(c.role).is_none() {
        return Some((first, None));
    }
    let earliest = s
        .children
        .iter()
        .enumerate()
        .filter_map(|(i, c)| {
            let r = results(c.role)?;
            Some((
                r["failed_at_tick"].as_u64()?,
                i,
                r["failure"].as_str()?.to_string(),
            ))
        })
        .min();
    match earliest {
        Some((_, i, why)) => Some((i, Some(why))),
        None => Some((first, None)),
    }
}

/// The failure report: who failed and why, with its last lines; `None` if all three
/// completed.
fn describe_ending(s: &Supervision, out_dir: &Path) -> Option<String> {
    let mut out = String::new();
    let mut named = None;
    match s.ending {
        Ending::Completed => return None,
        Ending::ChildFailed(first) => {
            let (i, why) = culprit(s, out_dir).unwrap_or((first, None));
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

/// Gathers, prints and writes the summary; `false` if the results are incomplete.
fn report(
    args: &RunArgs,
    sc: &scenario::Scenario,
    instance: &Instance,
    out_dir: &Path,
    s: &Supervision,
    problems: &mut Vec<String>,
) -> bool {
    let mut results = serde_json::Map::new();
    for role in ROLES {
        match gather::read_results(out_dir, role) {
            Ok(v) => {
                results.insert(role.into(), v);
            }
            Err(e) => problems.push(e),
        }
    }
    let complete = results.len() == ROLES.len();
    let null = Value::Null;
    let ctl = results.get("controller").unwrap_or(&null);
    let plant = results.get("plant").unwrap_or(&null);
    let master = results.get("master").unwrap_or(&null);
    let counters = (
        gather::count(&ctl["torque_limit_hits"]),
        gather::count(&ctl["controller_faults"]),
    );
    let stopped = match s.ending {
        Ending::Completed => None,
        _ => Some(
            describe_ending(s, out_dir)
                .unwrap_or_default()
                .lines()
                .next()
                .unwrap_or("stopped")
                .trim_start_matches("teleop run: ")
                .to_string(),
        ),
    };
    let safety = gather::safety_summary(ctl);
    // --plot draws from the joined trace: write it into the run directory when no
    // --trace was asked for.
    let trace_path = args
        .trace
        .clone()
        .or_else(|| args.plot.as_ref().map(|_| out_dir.join("trace.csv")));
    let gathered = match gather::join(
        out_dir,
        sc,
        counters,
        safety,
        stopped.clone(),
        trace_path.as_deref(),
    ) {
        Ok(g) => Some(g),
        Err(e) => {
            problems.push(format!("cannot join the results: {e}"));
            None
        }
    };

    if let Some(g) = &gathered {
        if let Some(k) = g.first_brake_tick {
            problems.push(format!(
                "the controller's safety pipeline lost the plant state at tick {k} (no fresh \
                 state for safety.plant_missed_periods = {} periods) and stopped commanding: \
                 tau = 0 with the brake request for {} ticks",
                sc.safety.plant_missed_periods, g.summary.safety.brake_ticks
            ));
        }
        if let Some(k) = g.first_safe_stop_tick {
            say(format!(
                "warning: the controller's safety pipeline ran the safe stop from tick {k} \
                 ({} ticks; {})",
                g.summary.safety.safe_stop_ticks,
                match g.first_safe_stop_mode {
                    Some(5) => "deadline overruns: the executor's escalation",
                    Some(6) => "requested",
                    _ => "the master was lost",
                }
            ));
        }
    }
    let deadline_misses = gather::count(&ctl["executor"]["deadline_misses"]);
    let misses_by = json!({
        "controller": ctl["executor"]["deadline_misses"],
        "plant": plant["executor"]["deadline_misses"],
        "master": master["executor"]["deadline_misses"],
    });
    let master_lost = gather::count(&ctl["master_link"]["lost"]);
    let feedback_lost = gather::count(&master["feedback_link"]["lost"]);
    let telemetry_lost: u64 = [ctl, plant, master]
        .iter()
        .map(|v| gather::count(&v["executor"]["telemetry_lost"]))
        .sum();
    let samples_lost = master_lost + feedback_lost + telemetry_lost;
    let late_torques = gather::count(&plant["late_torques"]);
    let stale_states = gather::count(&ctl["stale_states"]);
    let latency = json!({
        "wakeup": gather::percentiles(&ctl["executor"]["wakeup"]),
        "compute": gather::percentiles(&ctl["executor"]["compute"]),
        "end_to_end": gather::percentiles(&plant["end_to_end"]),
    });

    let mut table = String::new();
    if let Some(g) = &gathered {
        table.push_str(&crate::sim::render_table(&g.summary));
    }
    let cell = |v: &Value| match v.as_f64() {
        Some(x) => format!("{x:>10.1}"),
        None => format!("{:>10}", "-"),
    };
    let _ = writeln!(
        table,
        "\n  latency (µs)              {:>10}{:>10}{:>10}{:>10}",
        "p50", "p99", "p99.9", "max"
    );
    for (label, key) in [
        ("wake-up (controller)", "wakeup"),
        ("compute (controller)", "compute"),
        ("end-to-end (plant)", "end_to_end"),
    ] {
        let l = &latency[key];
        let _ = writeln!(
            table,
            "  {label:<26}{}{}{}{}",
            cell(&l["p50"]),
            cell(&l["p99"]),
            cell(&l["p999"]),
            cell(&l["max"])
        );
    }
    let _ = writeln!(
        table,
        "  end-to-end = torque arrival at the plant - state send time (resolution {} µs)",
        plant["end_to_end_resolution_us"]
            .as_f64()
            .unwrap_or(f64::NAN)
    );
    let _ = writeln!(
        table,
        "\n  deadline misses: controller {}, plant {}, master {}",
        misses_by["controller"], misses_by["plant"], misses_by["master"]
    );
    let _ = writeln!(
        table,
        "  late torques {late_torques}, stale states {stale_states}, samples lost {samples_lost} \
         (master_cmd {master_lost}, force_feedback {feedback_lost}, telemetry {telemetry_lost})"
    );
    if let Some(g) = &gathered {
        let _ = writeln!(
            table,
            "  joined {} of {} ticks; {} without a controller row (skipped cycles)",
            g.joined_ticks, sc.run.ticks, g.controller_rows_missing
        );
    }
    for role in ROLES {
        let v = results.get(role).unwrap_or(&null);
        let _ = writeln!(
            table,
            "  {role:<11} {}",
            v["executor"]["rt"].as_str().unwrap_or("(no results)")
        );
    }
    let _ = writeln!(
        table,
        "  instance {}, results in {}",
        instance.name(),
        out_dir.display()
    );
    print!("{table}");

    if let Some(path) = &args.json {
        let mut out = match gathered.as_ref().map(|g| serde_json::to_value(&g.summary)) {
            Some(Ok(Value::Object(m))) => m,
            _ => serde_json::Map::new(),
        };
        out.insert("latency_us".into(), latency);
        out.insert("deadline_misses".into(), deadline_misses.into());
        out.insert("deadline_misses_by_process".into(), misses_by);
        out.insert("samples_lost".into(), samples_lost.into());
        out.insert(
            "samples_lost_by_stream".into(),
            json!({"master_cmd": master_lost, "force_feedback": feedback_lost, "telemetry": telemetry_lost}),
        );
        out.insert("late_torques".into(), late_torques.into());
        if let Some(g) = &gathered {
            out.insert(
                "controller_rows_missing".into(),
                g.controller_rows_missing.into(),
            );
        }
        out.insert("stale_states".into(), stale_states.into());
        out.insert("instance".into(), instance.name().into());
        out.insert("results_dir".into(), out_dir.display().to_string().into());
        let processes: serde_json::Map<String, Value> = s
            .children
            .iter()
            .map(|c| {
                (
                    c.role.to_string(),
                    json!({
                        "pid": c.pid,
                        "status": c.describe(),
                        "results": gather::without_hgrm(results.get(c.role).unwrap_or(&null)),
                    }),
                )
            })
            .collect();
        out.insert("processes".into(), Value::Object(processes));
        out.insert(
            "outcome".into(),
            json!({
                "ok": s.ending == Ending::Completed && problems.is_empty(),
                "ending": format!("{:?}", s.ending),
                "failed_process": culprit(s, out_dir).map(|(i, _)| s.children[i].role),
                "reason": stopped,
            }),
        );
        let text = serde_json::to_string_pretty(&Value::Object(out)).unwrap_or_default();
        if let Err(e) = crate::process::results::write_atomic(path, format!("{text}\n").as_bytes())
        {
            problems.push(format!("cannot write {}: {e}", path.display()));
        }
    }
    if let Some(dir) = &args.plot {
        let period_us = sc.run.period_ns as f64 * 1e-3;
        let latencies = [
            ("wake-up (controller)", &ctl["executor"]["wakeup"]),
            ("compute (controller)", &ctl["executor"]["compute"]),
            ("end-to-end (plant)", &plant["end_to_end"]),
        ];
        let figures = write_run_figures(
            dir,
            args.format,
            &sc.name,
            trace_path.as_deref().filter(|_| gathered.is_some()),
            &latencies,
            period_us,
        );
        match figures {
            Ok(paths) => {
                for p in paths {
                    say(format!("figure {}", p.display()));
                }
            }
            Err(e) => problems.push(format!("cannot write --plot {}: {e}", dir.display())),
        }
    }
    complete && gathered.is_some_and(|g| g.summary.completed)
}

/// The figures of `teleop run --plot`: the trace's Section IV figures (when the run's
/// trace could be joined) and the latency percentile figure from the processes' `.hgrm`
/// histograms (values in µs).
fn write_run_figures(
    dir: &Path,
    format: crate::plot::ImageFormat,
    title: &str,
    trace: Option<&Path>,
    latencies: &[(&str, &Value)],
    period_us: f64,
) -> Result<Vec<PathBuf>, crate::plot::PlotError> {
    use crate::plot::{self, FigureOptions};
    let mut written = Vec::new();
    if let Some(path) = trace {
        let trace = plot::read_trace(path)?;
        written.extend(plot::write_trace_figures(
            &trace,
            dir,
            &FigureOptions::new(title).format(format),
        )?);
    }
    let curves = latencies
        .iter()
        .filter_map(|(label, record)| {
            let text = record["hgrm"].as_str()?;
            Some(plot::hgrm::parse_hgrm(text, label, label, 1.0))
        })
        .collect::<Result<Vec<_>, _>>()?;
    if !curves.is_empty() {
        let path = dir.join(format!("latency.{}", format.extension()));
        plot::latency::write_curves_plot(
            &curves,
            Some(period_us),
            &format!("{title}: latency of teleop run"),
            &path,
            format,
        )?;
        written.push(path);
    }
    Ok(written)
}
