//! `teleop latency`: a cyclictest-style wake-up latency measurement on the same
//! executor the controller runs on, so the two can be held side by side on one machine.
//!
//! The step is empty: what is measured is how late the real-time thread wakes after its
//! absolute deadline (`clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME)`), which is what
//! cyclictest reports as latency. Run `cyclictest -m -p 80 -i 250 -a 1 -q -D 60` next to
//! `teleop latency --rate-hz 4000 --priority 80 --cpu 1 --duration 60` and compare.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Duration;

use crate::executor::{
    CycleControl, CycleHistogram, Executor, ExecutorConfig, ExecutorReport, SimulatedRefusal,
    StopReason, shutdown,
};
use crate::plot::{ImageFormat, PlotOutput, latency::write_cycle_histogram_plot};
use crate::progress::Progress;

/// Runs longer than this show a progress line (on a terminal, outside CI).
const PROGRESS_AFTER_S: f64 = 2.0;

/// Measure the executor's wake-up latency, cyclictest-style.
#[derive(Debug, Clone, clap::Args)]
#[command(
    long_about = "Measure the real-time executor's wake-up latency, cyclictest-style.\n\n\
    A thread sleeps to absolute deadlines on CLOCK_MONOTONIC at --rate-hz and records how \
    late it wakes (now - deadline). Prints min/p50/p99/p99.9/p99.99/max in microseconds, the \
    overruns and the cycles. Compare with `cyclictest -m -p 80 -i 250 -a 1 -q -D 60` on the \
    same machine. Ctrl-C ends early and prints the statistics of the cycles that ran.",
    after_help = "Example: teleop latency --rate-hz 4000 --duration 60 --priority 80 --cpu 1 \
    --hgrm wakeup.hgrm --json wakeup.json --plot figures",
    mut_arg("plot", |a| a.help(
        "Write the latency figure DIR/latency.svg (or .png): the wake-up lateness and compute \
         time percentile distributions on HdrHistogram's log axis, the period as the deadline"
    ))
)]
pub struct LatencyArgs {
    /// Loop rate in Hz; the period is 1e9/rate ns (cyclictest -i 250 is 4000 Hz).
    #[arg(long, value_name = "HZ", default_value_t = 4000,
          value_parser = clap::value_parser!(u32).range(1..=i64::from(crate::executor::MAX_RATE_HZ)))]
    pub rate_hz: u32,
    /// How long to measure, in seconds (fractions allowed).
    #[arg(
        long,
        value_name = "SECONDS",
        default_value_t = 60.0,
        allow_negative_numbers = true
    )]
    pub duration: f64,
    /// SCHED_FIFO priority 1-99 of the measuring thread (cyclictest -p). Without it the
    /// thread runs SCHED_OTHER, which is not real-time.
    #[arg(long, value_name = "1-99", value_parser = clap::value_parser!(u8).range(1..=99))]
    pub priority: Option<u8>,
    /// Pin the measuring thread to this CPU (cyclictest -a). Default: not pinned.
    #[arg(long, value_name = "CPU")]
    pub cpu: Option<usize>,
    /// Exit with status 2 instead of falling back to a normal thread when SCHED_FIFO,
    /// the CPU affinity, mlockall or /dev/cpu_dma_latency is refused. Needs --priority.
    #[arg(long)]
    pub require_rt: bool,
    /// Do not hold /dev/cpu_dma_latency at 0 us during the run (by default it is held,
    /// as cyclictest does, so the CPUs stay out of deep C-states).
    #[arg(long)]
    pub no_dma_latency: bool,
    /// Write the wake-up lateness histogram to FILE in the HdrHistogram percentile
    /// distribution format (.hgrm, values in microseconds) for the HdrHistogram plotter.
    #[arg(long, value_name = "FILE")]
    pub hgrm: Option<PathBuf>,
    /// Write a JSON summary to FILE (keys: rate_hz, cycles, overruns, wakeup_us{min,p50,
    /// p99,p999,p9999,max}, compute_us, period_us, rt, ...).
    #[arg(long, value_name = "FILE")]
    pub json: Option<PathBuf>,
    #[command(flatten)]
    pub plot: PlotOutput,
    /// Upper bound of the histograms in microseconds; larger samples are recorded at the
    /// bound and counted as clamped (the exact max is still reported).
    #[arg(long, value_name = "US", default_value_t = 100_000)]
    pub histogram_max_us: u64,
    /// Simulate an unprivileged user: every real-time request is refused with EPERM.
    #[arg(long, hide = true)]
    pub simulate_rt_refusal: bool,
}

/// Runs the measurement; exit 0 on success (also after Ctrl-C), 2 for bad arguments or
/// refused real-time with --require-rt, 1 for a failure at run time (e.g. an output file).
pub fn main(args: &LatencyArgs) -> ExitCode {
    let cfg = match config_from_args(args) {
        Ok(cfg) => cfg,
        Err(msg) => {
            eprintln!("teleop latency: {msg}");
            return ExitCode::from(2);
        }
    };
    let executor = match Executor::new(cfg) {
        Ok(e) => e,
        Err(e) => {
            eprintln!("teleop latency: {e}");
            return ExitCode::from(e.exit_code());
        }
    };
    let executor = if args.simulate_rt_refusal {
        executor.with_scheduler_ops(SimulatedRefusal)
    } else {
        executor
    };
    if let Some(dir) = &args.plot.dir
        && let Err(e) = std::fs::create_dir_all(dir)
    {
        eprintln!(
            "teleop latency: cannot create --plot {}: {e}",
            dir.display()
        );
        return ExitCode::FAILURE;
    }
    if let Err(e) = shutdown::install() {
        eprintln!("teleop latency: cannot install the SIGINT/SIGTERM handler: {e}");
        return ExitCode::FAILURE;
    }
    let result = if args.duration > PROGRESS_AFTER_S {
        // Drawn from the executor's monitor thread, never from the real-time step.
        let mut progress = Progress::new(&format!("latency {} Hz", args.rate_hz), args.duration);
        let started = std::time::Instant::now();
        let result = executor.run_with_monitor(
            |_| CycleControl::Continue,
            |status| {
                let elapsed_s = started.elapsed().as_secs_f64().min(args.duration);
                progress.update(elapsed_s, status.overruns);
            },
        );
        progress.finish();
        result
    } else {
        executor.run(|_| CycleControl::Continue)
    };
    let report = match result {
        Ok(r) => r,
        Err(e) => {
            eprintln!("teleop latency: {e}");
            return ExitCode::from(e.exit_code());
        }
    };

    print!("{}", render_text(&report));
    let mut status = ExitCode::SUCCESS;
    if let Some(path) = &args.hgrm
        && let Err(e) = write_file(path, |w| report.wakeup.write_hgrm(w))
    {
        eprintln!(
            "teleop latency: cannot write --hgrm {}: {e}",
            path.display()
        );
        status = ExitCode::FAILURE;
    }
    if let Some(dir) = &args.plot.dir {
        let path = dir.join(format!("latency.{}", args.plot.format.extension()));
        match write_plot(&report, &path, args.plot.format) {
            Ok(()) => eprintln!("teleop latency: figure {}", path.display()),
            Err(e) => {
                eprintln!(
                    "teleop latency: cannot write --plot {}: {e}",
                    path.display()
                );
                status = ExitCode::FAILURE;
            }
        }
    }
    if let Some(path) = &args.json {
        let json = render_json(&report);
        if let Err(e) = write_file(path, |w| writeln!(w, "{json:#}")) {
            eprintln!(
                "teleop latency: cannot write --json {}: {e}",
                path.display()
            );
            status = ExitCode::FAILURE;
        }
    }
    status
}

fn config_from_args(args: &LatencyArgs) -> Result<ExecutorConfig, String> {
    if !args.duration.is_finite() || args.duration <= 0.0 || args.duration > 366.0 * 86_400.0 {
        return Err(format!(
            "invalid --duration {}: allowed is a number of seconds > 0 and <= 31622400 (a year)",
            args.duration
        ));
    }
    if args.require_rt && args.priority.is_none() {
        return Err(
            "--require-rt needs --priority (a SCHED_FIFO priority 1-99 to require)".to_string(),
        );
    }
    if !(1..=10_000_000).contains(&args.histogram_max_us) {
        return Err(format!(
            "invalid --histogram-max-us {}: allowed is 1..=10000000 (10 s)",
            args.histogram_max_us
        ));
    }
    let period_s = 1.0 / f64::from(args.rate_hz);
    if args.duration < period_s {
        return Err(format!(
            "invalid --duration {}: shorter than one period ({period_s} s at {} Hz)",
            args.duration, args.rate_hz
        ));
    }
    let cfg = ExecutorConfig {
        priority: args.priority,
        cpu: args.cpu,
        require_rt: args.require_rt,
        cpu_dma_latency_us: (!args.no_dma_latency).then_some(0),
        duration: Some(Duration::from_secs_f64(args.duration)),
        histogram_max_ns: args.histogram_max_us * 1_000,
        // Nothing to drain but overrun notices: wake the monitor thread rarely, so it
        // disturbs the measurement as little as possible.
        drain_interval: Duration::from_millis(50),
        ..ExecutorConfig::new(args.rate_hz)
    };
    cfg.validate().map_err(|e| match e {
        crate::executor::ExecutorError::Config {
            field,
            value,
            allowed,
        } => format!(
            "invalid --{} {value}: allowed is {allowed}",
            field.replace('_', "-")
        ),
        other => other.to_string(),
    })?;
    Ok(cfg)
}

fn write_file(
    path: &Path,
    write: impl FnOnce(&mut BufWriter<File>) -> std::io::Result<()>,
) -> std::io::Result<()> {
    let mut w = BufWriter::new(File::create(path)?);
    write(&mut w)?;
    w.flush()
}

/// The latency figure: wake-up lateness and compute time against the period.
fn write_plot(
    r: &ExecutorReport,
    path: &Path,
    format: ImageFormat,
) -> Result<(), crate::plot::PlotError> {
    let series: Vec<(&str, &CycleHistogram)> = [
        ("wake-up lateness", &r.wakeup),
        ("compute time", &r.compute),
    ]
    .into_iter()
    .filter(|(_, h)| !h.is_empty())
    .collect();
    let scheduling = match (r.rt.requested_priority, r.rt.fifo_granted) {
        (Some(p), true) => format!("SCHED_FIFO {p}"),
        _ => "SCHED_OTHER (not real-time)".to_string(),
    };
    let title = format!(
        "teleop latency: {} Hz, {} cycles in {:.1} s, {scheduling}",
        r.rate_hz,
        r.cycles,
        r.elapsed_s(),
    );
    write_cycle_histogram_plot(
        &series,
        Some(r.period_ns as f64 / 1e3),
        &title,
        path,
        format,
    )
}

fn stop_text(stop: StopReason) -> &'static str {
    match stop {
        StopReason::CycleLimit => "cycle limit reached",
        StopReason::Duration => "duration reached",
        StopReason::StepStopped => "step stopped",
        StopReason::StopFlag => "stop requested",
        StopReason::Signal => "interrupted by signal (statistics of the cycles that ran)",
    }
}

fn histogram_line(name: &str, h: &CycleHistogram) -> String {
    let s = h.summary_us();
    format!(
        "{name:<20} min {:>9.1}  p50 {:>9.1}  p99 {:>9.1}  p99.9 {:>9.1}  p99.99 {:>9.1}  \
         max {:>9.1}  avg {:>9.1}\n",
        s.min,
        s.p50,
        s.p99,
        s.p999,
        s.p9999,
        s.max,
        h.mean_ns() / 1e3
    )
}

/// The human-readable summary printed to stdout.
pub(crate) fn render_text(r: &ExecutorReport) -> String {
    let mut out = format!(
        "teleop latency: {} Hz (period {:.1} us), {}\n\
         cycles {}, overruns {} ({} periods skipped), {:.3} s, {}\n",
        r.rate_hz,
        r.period_ns as f64 / 1e3,
        r.rt.describe(),
        r.cycles,
        r.overruns,
        r.skipped_periods,
        r.elapsed_s(),
        stop_text(r.stop),
    );
    out.push_str(&histogram_line("wake-up lateness us", &r.wakeup));
    out.push_str(&histogram_line("period us", &r.period));
    out.push_str(&histogram_line("compute us", &r.compute));
    if r.clamped_samples() > 0 {
        out.push_str(&format!(
            "clamped samples: {} (above --histogram-max-us {} us; exact max still shown)\n",
            r.clamped_samples(),
            r.wakeup.upper_ns() / 1_000
        ));
    }
    out
}

/// The `--json` document.
pub(crate) fn render_json(r: &ExecutorReport) -> serde_json::Value {
    serde_json::json!({
        "rate_hz": r.rate_hz,
        "period_ns": r.period_ns,
        "cycles": r.cycles,
        "overruns": r.overruns,
        "skipped_periods": r.skipped_periods,
        "elapsed_s": r.elapsed_s(),
        "stop": stop_text(r.stop),
        "wakeup_us": r.wakeup.summary_us(),
        "wakeup_mean_us": r.wakeup.mean_ns() / 1e3,
        "period_us": r.period.summary_us(),
        "compute_us": r.compute.summary_us(),
        "clamped_samples": r.clamped_samples(),
        "histogram_max_us": r.wakeup.upper_ns() / 1_000,
        "rt": {
            "description": r.rt.describe(),
            "priority": r.rt.requested_priority,
            "fifo_granted": r.rt.fifo_granted,
            "cpu": r.rt.requested_cpu,
            "pinned": r.rt.pinned,
            "memory_locked": r.rt.memory_locked,
            "cpu_dma_latency_held": r.rt.cpu_dma_latency_held,
            "explanation": r.rt.explanation(),
        },
    })
}
