//! `teleop sim`: the in-process, lockstep, deterministic simulator.
//!
//! One scenario, one thread, no clock: tick `k` is at `t_k = k * period_ns`, and each tick
//! (`lockstep.rs`) does what the three processes do in it, in their order:
//!
//! 1. reads the plant's state (the encoders) and the force sensor's reading there,
//! 2. runs the master's cycle (`wiring::SimMaster`): its sample of `t_k`, the scripted
//!    trajectory or, with `--master-mode surgeon`, the master arm integrated from
//!    `t_{k-1}` with the feedback it read at `k - 1` held; then it reads the feedback
//!    delayed by `T_s(t_k)`,
//! 3. sends that sample through the master link (where the scenario's `[faults]` stall,
//!    drop, corrupt or hold back samples) and offers what arrived to the slave pipeline
//!    (`rt_core::pipeline::SlavePipeline::offer_master`),
//! 4. offers the state with its measured force (`offer_state`; not during a
//!    `plant_state_stall`),
//! 5. steps the pipeline (`step`): guards, delay line `q_m(t_k - T(t_k))`, master and
//!    plant watchdogs, SMC / SMC-DOB or safe stop, torque sanitizer: the same call the
//!    controller process makes; and forwards the newest state's measured force as the
//!    tick's feedback to the master,
//! 6. advances the plant (`wiring::WorldPlant`: the scenario's disturbance and, with
//!    `--contact wall|needle`, the tissue's `J^T F_e` inside the RK4 stages) over the
//!    tick with the published torque held (zero-order hold; `tau = 0` while the brake is
//!    requested: the simulated arm has no brake model), and measures the force at the new
//!    state,
//! 7. records the tick (and writes a trace row) from the state read in 1, with the
//!    lumped disturbance `d = M_o q'' + C_o q' + G_o - tau` of the true `q''` at `t_k`
//!    (`recorder.rs`; with a contact, `F_e` and its measurement too, whose peaks the
//!    output prints).
//!
//! The defaults (`--master-mode scripted --contact none`) are the paper's simulation:
//! the master does not feel the feedback and the plant integrates the scenario's
//! disturbance alone.
//!
//! Without faults and limits the pipeline passes the delay line's sample straight to
//! the controller, so the paper scenarios give the same numbers, bit for bit, as the
//! bare controller loop did.
//!
//! The same scenario gives the same bytes in the trace and the JSON summary on every run
//! and machine with the same build: there is no randomness (the `[faults]` sample loss
//! draws from a seeded generator, the force sensor's noise from a seeded one), no wall
//! clock and no
//! thread interleaving in the loop.
//!
//! ```
//! use teleop::scenario::{self, Overrides};
//! let short = Overrides { duration_s: Some(3.0), ..Overrides::default() };
//! let s = scenario::load("paper-sim-smc-high", &short).expect("built-in");
//! let run = teleop::sim::run(&s, None).expect("valid setup");
//! assert!(run.failure.is_none());
//! let summary = teleop::sim::summarize(&s, &run);
//! assert_eq!(summary.ticks, 3000);
//! assert!(summary.tracking_max_rad[0] < 0.01);
//! ```

use std::path::Path;
use std::process::ExitCode;
use std::time::Instant;

use rt_core::{MasterSample, Stamped};

use crate::plot::{FigureOptions, ImageFormat, TraceBuilder, write_trace_figures};
use crate::scenario::{self, ArmDynamics, JOINTS, Scenario};
use crate::timing_replay::{self, Schedule, TimingReplay};
use crate::trace::TraceWriter;
pub use crate::wiring::{
    ContactKind, MasterMode, Record, Run, SafetySummary, SimError, Summary, TransitionSummary,
    WorldChoice, build_controller, pipeline_config, render_table, summarize,
};

pub use crate::scenario::DEFAULT_SCENARIO;

mod args;
mod lockstep;
mod recorder;

pub use args::SimArgs;
use lockstep::simulate;

/// Delay lines up to this many samples run on a small stack; larger ones on a big one.
const SMALL_LINE: usize = 4096;
const LARGE_LINE: usize = scenario::MAX_DELAY_LINE_SAMPLES;

/// One delay-line slot of the pipeline: the tick stamp and the stamped sample.
type LineSlot<const N: usize = JOINTS> = Stamped<Stamped<MasterSample<N>>>;

/// Runs `scenario` to the end (or until the plant diverges), writing trace rows to
/// `trace` if given: the paper's simulation (the scripted master in free space). `Err`
/// only when the run cannot start.
pub fn run<const N: usize, D: ArmDynamics<N>>(
    scenario: &Scenario<N, D>,
    trace: Option<&mut TraceWriter>,
) -> Result<Run<N>, SimError> {
    run_recording(scenario, trace, None)
}

/// Like [`run`], in `world`: the surgeon's master arm with force feedback
/// (`--master-mode surgeon`) and tissue at the tip (`--contact`), as `teleop run` has
/// them.
///
/// ```
/// use teleop::scenario::{self, DelayOverride, Overrides};
/// use teleop::sim::{ContactKind, MasterMode, WorldChoice};
/// let o = Overrides {
///     duration_s: Some(5.5),
///     delay: Some(DelayOverride::ConstantS(0.1)),
///     ..Overrides::simulated()
/// };
/// let s = scenario::load("paper-sim-smc-dob", &o).expect("built-in");
/// let world = WorldChoice { master_mode: MasterMode::Surgeon, contact: ContactKind::Wall };
/// let run = teleop::sim::run_in(&s, world, None, None).expect("valid setup");
/// assert!(run.failure.is_none());
/// // The tip meets the wall near the trajectory's deepest point (t = 3 pi / 2 + 0.1 s).
/// let (peak_e, _) = run.record.peak_force_n();
/// assert!(peak_e > 1.0 && peak_e < 12.0, "{peak_e}");
/// ```
pub fn run_in<const N: usize, D: ArmDynamics<N>>(
    scenario: &Scenario<N, D>,
    world: WorldChoice,
    trace: Option<&mut TraceWriter>,
    figures: Option<&mut TraceBuilder>,
) -> Result<Run<N>, SimError> {
    run_inner(scenario, world, trace, figures, None)
}

/// The in-memory trace [`run_recording`] fills: the trace CSV's columns for this scenario
/// (the standard ones, and `mode,brake` for a scenario with faults).
pub fn figure_builder<const N: usize, D>(sc: &Scenario<N, D>) -> TraceBuilder {
    let builder = TraceBuilder::new(N, sc.controller.observer_x.is_some());
    if sc.faults.is_some() {
        builder.extra_columns(&["mode", "brake"])
    } else {
        builder
    }
}

/// Like [`run`], and also appends every tick to `figures` (made by [`figure_builder`]),
/// so the run can be plotted without writing and re-reading a CSV.
///
/// ```
/// use teleop::scenario::{self, Overrides};
/// let short = Overrides { duration_s: Some(0.5), ..Overrides::default() };
/// let s = scenario::load("paper-sim-smc-dob", &short).expect("built-in");
/// let mut figures = teleop::sim::figure_builder(&s);
/// teleop::sim::run_recording(&s, None, Some(&mut figures)).expect("valid setup");
/// assert_eq!(figures.build().expect("a valid trace").len(), 500);
/// ```
pub fn run_recording<const N: usize, D: ArmDynamics<N>>(
    scenario: &Scenario<N, D>,
    trace: Option<&mut TraceWriter>,
    figures: Option<&mut TraceBuilder>,
) -> Result<Run<N>, SimError> {
    run_in(scenario, WorldChoice::default(), trace, figures)
}

/// Like [`run_in`], under the timing a `teleop run` realised ([`Schedule`]: its skipped
/// controller and master cycles, stale states and late torques), recorded as `teleop run`
/// joins its results (see [`crate::timing_replay`]).
pub fn run_with_schedule<const N: usize, D: ArmDynamics<N>>(
    scenario: &Scenario<N, D>,
    world: WorldChoice,
    schedule: &Schedule,
    trace: Option<&mut TraceWriter>,
) -> Result<Run<N>, SimError> {
    run_inner(scenario, world, trace, None, Some(schedule))
}

fn run_inner<const N: usize, D: ArmDynamics<N>>(
    scenario: &Scenario<N, D>,
    world: WorldChoice,
    trace: Option<&mut TraceWriter>,
    figures: Option<&mut TraceBuilder>,
    schedule: Option<&Schedule>,
) -> Result<Run<N>, SimError> {
    let required = scenario.delay_line_samples();
    let small = required <= SMALL_LINE;
    // The pipeline's delay line lives on the stack (it is a fixed-size heapless ring, the
    // same type the controller process uses), so give the loop a thread whose stack holds
    // it a few times over, whatever the caller's stack is (test threads get 2 MiB). The
    // large line's size counts whichever line this scenario needs: when the optimiser
    // inlines the arms of the match below into one frame, that frame holds the large line
    // too (measured: a 5 MiB stack overflowed on the small line after an unrelated
    // change elsewhere in the crate). Only the pages touched are committed.
    let stack = (8 << 20) + 4 * LARGE_LINE * size_of::<LineSlot<N>>();
    std::thread::scope(|s| {
        let handle = std::thread::Builder::new()
            .name("teleop-sim".into())
            .stack_size(stack)
            .spawn_scoped(s, move || match (schedule, small) {
                (None, true) => simulate::<SMALL_LINE, N, D>(scenario, world, trace, figures),
                (None, false) => simulate::<LARGE_LINE, N, D>(scenario, world, trace, figures),
                (Some(p), true) => {
                    timing_replay::replay::<SMALL_LINE, N, D>(scenario, world, p, trace)
                }
                (Some(p), false) => {
                    timing_replay::replay::<LARGE_LINE, N, D>(scenario, world, p, trace)
                }
            })
            .map_err(|e| SimError::Setup(format!("cannot start the simulation thread: {e}")))?;
        handle
            .join()
            .unwrap_or_else(|panic| std::panic::resume_unwind(panic))
    })
}

/// Draws the run's figures into `dir`, listing them on stderr; returns the exit code (0
/// when written, 1 when not: the trace is the run's own, so a failure is not bad input).
fn write_figures<const N: usize, D>(
    sc: &Scenario<N, D>,
    builder: TraceBuilder,
    dir: &Path,
    format: ImageFormat,
) -> u8 {
    let mut options = FigureOptions::new(&sc.name).format(format);
    if sc.faults.is_some() {
        // The safety pipeline's mode and the brake request over time, beside the rest.
        options = options.extra_column("mode").extra_column("brake");
    }
    let written = builder
        .build()
        .and_then(|trace| write_trace_figures(&trace, dir, &options));
    match written {
        Ok(paths) => {
            for p in paths {
                eprintln!("teleop sim: figure {}", p.display());
            }
            0
        }
        Err(e) => {
            eprintln!("teleop sim: cannot write --plot {}: {e}", dir.display());
            1
        }
    }
}

/// The timing of the run in `dir` ([`Schedule::load`]), with the tick its controller's
/// overrun escalation engaged at (`controller.json`).
fn load_schedule(dir: &Path, ticks: u64) -> Result<Schedule, String> {
    let mut schedule = Schedule::load(dir, ticks)?;
    let ctl: crate::process::report::ControllerResults =
        crate::process::report::read(dir, "controller")?;
    schedule.escalation_tick = ctl.escalation.map(|e| e.tick);
    Ok(schedule)
}

/// The run in `dir` against `run`, its timing replayed under `schedule`.
fn compare_with_run<const N: usize, D: ArmDynamics<N>>(
    dir: &Path,
    sc: &Scenario<N, D>,
    schedule: &Schedule,
    run: &Run<N>,
) -> Result<TimingReplay, String> {
    let recorded = crate::run::gather::read_record(dir, sc)?;
    let first_divergence = timing_replay::first_divergence(&recorded, &run.record);
    Ok(TimingReplay {
        dir: dir.display().to_string(),
        ticks: recorded.len() as u64,
        late_torques: schedule.late_torques,
        stale_states: schedule.stale_states(),
        skipped_cycles: schedule.skipped_cycles(),
        skipped_master_cycles: schedule.skipped_master_cycles(),
        identical: first_divergence.is_none(),
        first_divergence,
    })
}

/// The replay's verdict, the first line of the output; `true` if identical.
fn print_timing_replay(r: &TimingReplay, period_ns: i64) -> bool {
    let timing = format!(
        "{} ticks replayed with {} late torques, {} stale states, {} skipped controller \
         cycles, {} skipped master cycles",
        r.ticks, r.late_torques, r.stale_states, r.skipped_cycles, r.skipped_master_cycles
    );
    match &r.first_divergence {
        None => {
            println!("teleop sim: timing of {}: identical ({timing})", r.dir);
            true
        }
        Some(d) => {
            println!(
                "teleop sim: timing of {}: DIVERGES at tick {} (t = {} s): {} run {} vs \
                 replay {} ({timing})",
                r.dir,
                d.tick,
                crate::ticks::tick_s(d.tick, period_ns),
                d.signal,
                d.run,
                d.sim
            );
            false
        }
    }
}

/// The `--trace` writer, if asked for (`Err`: the exit code, the reason said).
fn create_trace<const N: usize, D>(
    args: &SimArgs,
    sc: &Scenario<N, D>,
) -> Result<Option<TraceWriter>, ExitCode> {
    let Some(path) = &args.output.trace else {
        return Ok(None);
    };
    let observer = sc.controller.observer_x.is_some();
    match TraceWriter::create_with_mode(path, N, observer, sc.faults.is_some()) {
        Ok(w) => Ok(Some(w)),
        Err(e) => {
            eprintln!(
                "teleop sim: cannot create the trace {}.tmp: {e}",
                path.display()
            );
            Err(ExitCode::from(1))
        }
    }
}

/// Finishes the trace whatever happened in the run, so that what was simulated is on
/// disk; a run that could not start (`started` false) leaves no trace. The exit code: 1
/// if finishing failed.
fn finish_trace(trace: Option<TraceWriter>, started: bool) -> u8 {
    match trace {
        Some(w) if !started => {
            let _ = w.discard();
            0
        }
        Some(w) => {
            let rows = w.rows();
            match w.finish() {
                Ok(path) => {
                    eprintln!("teleop sim: trace {} ({rows} rows)", path.display());
                    0
                }
                Err(e) => {
                    eprintln!("teleop sim: finishing the trace failed: {e}");
                    1
                }
            }
        }
        None => 0,
    }
}

/// Writes the summary as JSON to `path`; the exit code (1 if it could not).
fn write_json(path: &Path, summary: &Summary) -> u8 {
    match crate::atomic_file::write_json(path, summary) {
        Ok(()) => 0,
        Err(e) => {
            eprintln!("teleop sim: cannot write {}: {e}", path.display());
            1
        }
    }
}

/// `teleop sim`.
pub fn main(args: &SimArgs) -> ExitCode {
    let overrides = match args.overrides() {
        Ok(o) => o,
        Err(e) => {
            eprintln!("teleop sim: {e}");
            return ExitCode::from(2);
        }
    };
    let any = match scenario::load_any(&args.scenario.name, &overrides) {
        Ok(sc) => sc,
        Err(e) => {
            eprintln!("teleop sim: {e}");
            return ExitCode::from(2);
        }
    };
    crate::with_scenario!(&any, sc => main_with(args, sc))
}

/// `teleop sim` on the loaded scenario, for its arm's joint count `N`.
fn main_with<const N: usize, D: ArmDynamics<N>>(args: &SimArgs, sc: &Scenario<N, D>) -> ExitCode {
    for w in &sc.warnings {
        eprintln!("teleop sim: warning: {w}");
    }
    if sc.delay.mode == scenario::DelayMode::Network {
        eprintln!(
            "teleop sim: note: [delay] kind = \"network\": the simulator has no network, so \
             T(t) = 0 here (teleop run and teleop patient measure it)"
        );
    }
    let mut trace = match create_trace(args, sc) {
        Ok(t) => t,
        Err(code) => return code,
    };
    let mut figures = args.output.plot.dir.as_ref().map(|_| figure_builder(sc));
    let schedule = match &args.timing_of {
        Some(dir) => match load_schedule(dir, sc.run.ticks) {
            Ok(s) => Some(s),
            Err(e) => {
                eprintln!("teleop sim: --timing-of: {e}");
                return ExitCode::from(2);
            }
        },
        None => None,
    };
    let world = match args.world() {
        Ok(w) => w,
        Err(e) => {
            eprintln!("teleop sim: {e}");
            return ExitCode::from(2);
        }
    };
    let started = Instant::now();
    let result = run_inner(
        sc,
        world,
        trace.as_mut(),
        figures.as_mut(),
        schedule.as_ref(),
    );
    let wall_s = started.elapsed().as_secs_f64();
    let trace_code = finish_trace(trace, result.is_ok());
    let run = match result {
        Ok(run) => run,
        Err(e) => {
            eprintln!("teleop sim: {e}");
            return ExitCode::from(e.exit_code());
        }
    };
    let mut summary = summarize(sc, &run);
    if let (Some(dir), Some(schedule)) = (&args.timing_of, &schedule) {
        match compare_with_run(dir, sc, schedule, &run) {
            Ok(replay) => summary.timing_replay = Some(replay),
            Err(e) => {
                eprintln!("teleop sim: --timing-of {}: {e}", dir.display());
                return ExitCode::from(2);
            }
        }
    }
    let mut code = trace_code;
    if let Some(r) = &summary.timing_replay
        && !print_timing_replay(r, sc.run.period_ns)
    {
        code = 1;
    }
    // The verdict first: a safe stop or a brake fails the run (exit 1), named here.
    let failures = summary.safety.failures();
    if failures.is_empty() {
        println!("teleop sim: ok: tracked throughout, no safe stop, no brake request");
    } else {
        println!("teleop sim: FAILED ({} finding(s)):", failures.len());
        for f in &failures {
            println!("  - {f}");
        }
        code = code.max(1);
    }
    print!("{}", render_table(&summary));
    if world.contact != ContactKind::None {
        let (f_e, f_meas) = run.record.peak_force_n();
        println!(
            "  contact ({}): peak |F_e| {f_e:.4} N, peak measured |F| {f_meas:.4} N (task frame)",
            world.contact.as_str()
        );
    }
    let simulated_s = summary.ticks as f64 * sc.run.period_ns as f64 / 1e9;
    println!(
        "  simulated {simulated_s} s in {:.1} ms of wall time ({:.0}x real time)",
        wall_s * 1e3,
        simulated_s / wall_s.max(1e-9)
    );
    if let Some(path) = &args.output.json {
        code = code.max(write_json(path, &summary));
    }
    if let (Some(dir), Some(builder)) = (&args.output.plot.dir, figures) {
        code = code.max(write_figures(sc, builder, dir, args.output.plot.format));
    }
    if let Some(e) = &run.failure {
        eprintln!("teleop sim: the run stopped early: {e}");
        code = code.max(e.exit_code());
    }
    ExitCode::from(code)
}
