//! `teleop sim`: the in-process, lockstep, deterministic simulator.
//!
//! One scenario, one thread, no clock: tick `k` is at `t_k = k * period_ns`, and each tick
//!
//! 1. reads the plant's state (the encoders),
//! 2. sends the master's sample of `t_k` through the master link (where the scenario's
//!    `[faults]` stall, drop, corrupt or hold back samples) and offers what arrived to
//!    the slave pipeline (`rt_core::pipeline::SlavePipeline::offer_master`),
//! 3. offers the state (`offer_state`; not during a `plant_state_stall`),
//! 4. steps the pipeline (`step`): guards, delay line `q_m(t_k - T(t_k))`, master and
//!    plant watchdogs, SMC / SMC-DOB or safe stop, torque sanitizer: the same call the
//!    controller process makes,
//! 5. advances the plant over the tick with the published torque held (zero-order hold;
//!    `tau = 0` while the brake is requested: the simulated arm has no brake model),
//! 6. records the tick (and writes a trace row) from the state read in 1, with the
//!    lumped disturbance `d = M_o q'' + C_o q' + G_o - tau` of the true `q''` at `t_k`.
//!
//! Without faults and limits the pipeline passes the delay line's sample straight to
//! the controller, so the paper scenarios give the same numbers, bit for bit, as the
//! bare controller loop did.
//!
//! The same scenario gives the same bytes in the trace and the JSON summary on every run
//! and machine with the same build: there is no randomness (the `[faults]` sample loss
//! draws from a seeded generator), no wall clock and no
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

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use plant_sim::lumped_disturbance;
use rt_core::pipeline::{MasterArrival, Publish, SlaveOutput, StateArrival};
use rt_core::{Controller, JointState, MasterSample, Stamped, Vector};

use crate::plot::{FigureOptions, ImageFormat, TraceBuilder, write_trace_figures};
use crate::process::report::{ControllerResults, MasterResults, PlantResults};
use crate::safety_profile::ProfileChoice;
use crate::scenario::{self, DelayOverride, JOINTS, Overrides, Scenario};
use crate::timing_replay::{self, Schedule, TimingReplay};
use crate::trace::TraceWriter;
pub use crate::wiring::{
    ContactKind, MasterMode, Record, Run, SafetySummary, SimError, Summary, TransitionSummary,
    WorldChoice, build_controller, pipeline_config, render_table, summarize,
};
use crate::wiring::{FaultLink, ForceSensing, SimMaster, build_pipeline, build_world_plant};

pub use crate::scenario::DEFAULT_SCENARIO;

/// Arguments of `teleop sim`.
#[derive(Debug, Clone, clap::Args)]
#[command(after_help = builtin_help())]
pub struct SimArgs {
    /// Built-in scenario name, or path to a scenario TOML file.
    #[arg(long, value_name = "NAME|FILE.toml", default_value = DEFAULT_SCENARIO)]
    pub scenario: String,
    /// Controller rate, Hz [default: the scenario's run.rate_hz].
    #[arg(long, value_name = "R")]
    pub rate_hz: Option<f64>,
    /// Simulated duration, s [default: the scenario's run.duration_s].
    #[arg(long, value_name = "S")]
    pub duration: Option<f64>,
    /// One-way delay T_m = T_s: `const:SECONDS` or `paper-piecewise` [default: the
    /// scenario's delay section].
    #[arg(long, value_name = "const:SECONDS|paper-piecewise")]
    pub delay: Option<DelayOverride>,
    /// Write the per-tick trace CSV here (via FILE.csv.tmp, renamed when done).
    #[arg(long, value_name = "FILE.csv")]
    pub trace: Option<PathBuf>,
    /// Write the summary as JSON here.
    #[arg(long, value_name = "FILE.json")]
    pub json: Option<PathBuf>,
    /// Write the paper's Section IV figures of the run into DIR, per joint (tracking,
    /// error, torque and its zoom; disturbance and DOB error with an observer).
    #[arg(long, value_name = "DIR")]
    pub plot: Option<PathBuf>,
    /// Image format of --plot.
    #[arg(long, value_enum, default_value_t = ImageFormat::Svg, requires = "plot")]
    pub format: ImageFormat,
    /// Replay the timing of a `teleop run` results directory (its `--out`): simulate the
    /// scenario with the run's skipped controller cycles, stale states and late torques,
    /// and check that the run's joined record is bit-identical to the replay's (exit 1
    /// with the first divergence if not). Give the scenario, duration and rate the run
    /// had.
    #[arg(long, value_name = "DIR")]
    pub timing_of: Option<PathBuf>,
    /// How the master moves: `scripted`, the scenario's trajectory (the paper's
    /// simulation), or `surgeon`, a simulated master arm held by the surgeon model (eq.
    /// 17) that feels the measured tip force, forwarded by the controller each tick and
    /// delayed by T_s, as in `teleop run --master-mode` [default: scripted; with
    /// --timing-of, the run's, from its master.json].
    #[arg(long, value_enum, value_name = "scripted|surgeon")]
    pub master_mode: Option<MasterMode>,
    /// Tissue at the slave's instrument tip, at the site on the paper's trajectory of
    /// docs/world-models.md, as in `teleop run --contact`: `none`, `wall` (about 5 N at the
    /// deepest point) or `needle` (punctures at 2 N); the force acts through J^T inside
    /// the plant's RK4 stages and a force sensor measures it each tick [default: none;
    /// with --timing-of, the run's, from its plant.json].
    #[arg(long, value_enum, value_name = "none|wall|needle")]
    pub contact: Option<ContactKind>,
    /// Safety profile whose thresholds the scenario's `[safety]` defaults to: `auto`
    /// picks by this host's kernel, as `teleop run` does [default: rt, so that results
    /// do not depend on the host; with --timing-of, the profile the run had].
    #[arg(long, value_name = "auto|rt|non-rt")]
    pub safety_profile: Option<ProfileChoice>,
}

fn builtin_help() -> String {
    let mut help = String::from("Built-in scenarios (also shipped as scenarios/NAME.toml):\n");
    for name in scenario::builtin_names() {
        let s = scenario::load(name, &Overrides::simulated());
        let description = s.map(|s| s.description).unwrap_or_default();
        let _ = writeln!(help, "  {name:<20} {description}");
    }
    help.push_str(
        "\nThe summary gives, per joint over the metrics window (default 2 s to the end): \
         tracking error RMS / mean |e| / max |e| against the delayed reference, the \
         chattering index (RMS of the torque above 50 Hz), torque total variation per \
         second, peak torque, and the DOB estimation error RMS.",
    );
    help
}

impl SimArgs {
    fn overrides(&self) -> Result<Overrides, String> {
        let mut o = Overrides {
            rate_hz: self.rate_hz,
            duration_s: self.duration,
            delay: self.delay,
            ..Overrides::simulated()
        };
        let recorded = match (&self.timing_of, self.safety_profile) {
            (Some(dir), None) => {
                let ctl: ControllerResults = crate::process::report::read(dir, "controller")
                    .map_err(|e| format!("--timing-of needs the run's safety profile: {e} (or give --safety-profile)"))?;
                Some(ctl.profile.parse::<ProfileChoice>().map_err(|e| {
                    format!("{}: profile: {e}", dir.join("controller.json").display())
                })?)
            }
            _ => None,
        };
        if let Some(choice) = self.safety_profile.or(recorded) {
            // Explicit: `auto` resolves by this host's kernel, as in `teleop run`.
            o.safety_profile = Some(choice);
            o.auto_profile = None;
        }
        Ok(o)
    }
}

impl SimArgs {
    /// The master mode and contact: as given, else with `--timing-of` the run's (a flag
    /// that contradicts the run is an error), else the defaults.
    fn world(&self) -> Result<WorldChoice, String> {
        let Some(dir) = &self.timing_of else {
            return Ok(WorldChoice {
                master_mode: self.master_mode.unwrap_or_default(),
                contact: self.contact.unwrap_or_default(),
            });
        };
        let master: MasterResults = crate::process::report::read(dir, "master")
            .map_err(|e| format!("--timing-of needs the run's master mode: {e}"))?;
        let plant: PlantResults = crate::process::report::read(dir, "plant")
            .map_err(|e| format!("--timing-of needs the run's contact: {e}"))?;
        let master_mode = recorded("--master-mode", self.master_mode, Some(&master.mode))?
            .ok_or("master.json has no mode")?;
        let contact =
            recorded("--contact", self.contact, plant.contact.as_deref())?.ok_or_else(|| {
                format!(
                    "{} does not record the run's contact: give --contact",
                    dir.join("plant.json").display()
                )
            })?;
        Ok(WorldChoice {
            master_mode,
            contact,
        })
    }
}

/// The value of `flag`: `given`, which must agree with the run's `recorded` value, or the
/// recorded one.
fn recorded<T: clap::ValueEnum + PartialEq + std::fmt::Debug>(
    flag: &str,
    given: Option<T>,
    recorded: Option<&str>,
) -> Result<Option<T>, String> {
    let recorded = match recorded {
        Some(name) => {
            Some(T::from_str(name, false).map_err(|e| format!("the run's {flag} {name:?}: {e}"))?)
        }
        None => None,
    };
    match (given, recorded) {
        (Some(g), Some(r)) if g != r => Err(format!(
            "{flag} {g:?} contradicts the run's {r:?} (--timing-of takes it from the run)"
        )),
        (g, r) => Ok(g.or(r)),
    }
}

/// Delay lines up to this many samples run on a small stack; larger ones on a big one.
const SMALL_LINE: usize = 4096;
const LARGE_LINE: usize = scenario::MAX_DELAY_LINE_SAMPLES;

/// One delay-line slot of the pipeline: the tick stamp and the stamped sample.
type LineSlot = Stamped<Stamped<MasterSample<JOINTS>>>;

/// Runs `scenario` to the end (or until the plant diverges), writing trace rows to
/// `trace` if given: the paper's simulation (the scripted master in free space). `Err`
/// only when the run cannot start.
pub fn run(scenario: &Scenario, trace: Option<&mut TraceWriter>) -> Result<Run, SimError> {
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
pub fn run_in(
    scenario: &Scenario,
    world: WorldChoice,
    trace: Option<&mut TraceWriter>,
    figures: Option<&mut TraceBuilder>,
) -> Result<Run, SimError> {
    run_inner(scenario, world, trace, figures, None)
}

/// The in-memory trace [`run_recording`] fills: the trace CSV's columns for this scenario
/// (the standard ones, and `mode,brake` for a scenario with faults).
pub fn figure_builder(sc: &Scenario) -> TraceBuilder {
    let builder = TraceBuilder::new(JOINTS, sc.controller.observer_x.is_some());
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
pub fn run_recording(
    scenario: &Scenario,
    trace: Option<&mut TraceWriter>,
    figures: Option<&mut TraceBuilder>,
) -> Result<Run, SimError> {
    run_in(scenario, WorldChoice::default(), trace, figures)
}

/// Like [`run_in`], under the timing a `teleop run` realised ([`Schedule`]: its skipped
/// controller and master cycles, stale states and late torques), recorded as `teleop run`
/// joins its results (see [`crate::timing_replay`]).
pub fn run_with_schedule(
    scenario: &Scenario,
    world: WorldChoice,
    schedule: &Schedule,
    trace: Option<&mut TraceWriter>,
) -> Result<Run, SimError> {
    run_inner(scenario, world, trace, None, Some(schedule))
}

fn run_inner(
    scenario: &Scenario,
    world: WorldChoice,
    trace: Option<&mut TraceWriter>,
    figures: Option<&mut TraceBuilder>,
    schedule: Option<&Schedule>,
) -> Result<Run, SimError> {
    let required = rt_core::pipeline::required_line_capacity(
        scenario.delay.max_delay_ns(),
        scenario.run.period_ns,
        scenario.safety.master_lookahead_periods(),
    );
    let small = required <= SMALL_LINE;
    // The pipeline's delay line lives on the stack (it is a fixed-size heapless ring, the
    // same type the controller process uses), so give the loop a thread whose stack holds
    // it a few times over, whatever the caller's stack is (test threads get 2 MiB). The
    // large line's size counts whichever line this scenario needs: when the optimiser
    // inlines both arms of `dispatch` into one frame, that frame holds the large line
    // too (measured: a 5 MiB stack overflowed on the small line after an unrelated
    // change elsewhere in the crate). Only the pages touched are committed.
    let stack = (8 << 20) + 4 * LARGE_LINE * size_of::<LineSlot>();
    std::thread::scope(|s| {
        let handle = std::thread::Builder::new()
            .name("teleop-sim".into())
            .stack_size(stack)
            .spawn_scoped(s, move || {
                dispatch(scenario, world, trace, figures, schedule, small)
            })
            .map_err(|e| SimError::Setup(format!("cannot start the simulation thread: {e}")))?;
        handle
            .join()
            .unwrap_or_else(|panic| std::panic::resume_unwind(panic))
    })
}

fn dispatch(
    sc: &Scenario,
    world: WorldChoice,
    trace: Option<&mut TraceWriter>,
    figures: Option<&mut TraceBuilder>,
    schedule: Option<&Schedule>,
    small: bool,
) -> Result<Run, SimError> {
    match (schedule, small) {
        (None, true) => simulate::<SMALL_LINE>(sc, world, trace, figures),
        (None, false) => simulate::<LARGE_LINE>(sc, world, trace, figures),
        (Some(s), true) => timing_replay::replay::<SMALL_LINE>(sc, world, s, trace),
        (Some(s), false) => timing_replay::replay::<LARGE_LINE>(sc, world, s, trace),
    }
}

/// The lockstep loop: each tick runs the master's cycle, the controller's (offer, step,
/// forward the force feedback) and the plant's, in the processes' order.
fn simulate<const CAP: usize>(
    sc: &Scenario,
    world: WorldChoice,
    trace: Option<&mut TraceWriter>,
    figures: Option<&mut TraceBuilder>,
) -> Result<Run, SimError> {
    let period_ns = sc.run.period_ns;
    let dt_s = crate::ticks::period_s(period_ns);
    let mut plant = build_world_plant(sc, world.contact)?;
    let mut sensing = ForceSensing::new(period_ns, world.contact)
        .map_err(|e| SimError::Setup(format!("force sensor: {e}")))?;
    let mut master = SimMaster::new(sc, world.master_mode)?;
    let mut pipeline = build_pipeline::<CAP>(sc, 0)?;
    let ticks = usize::try_from(sc.run.ticks).unwrap_or(usize::MAX);
    let mut recorder = Recorder::new(sc, ticks, world.contact, trace, figures);
    let mut view = TargetView::new(sc, ticks);
    let mut link = FaultLink::<MasterArrival<JOINTS>>::new(sc.faults.as_ref());
    let state_stall = sc.faults.as_ref().and_then(|f| f.plant_state_stall);
    let mut failure = None;
    // What the plant applies: the last published torque (ZOH), zero before the first.
    let mut applied = Vector::<JOINTS>::zeros();
    // F_e and its measurement at the plant's state; the newest measurement offered.
    let mut force = sensing.sense(plant.disturbance(), plant.state());
    let mut newest_force = None;
    for k in 0..sc.run.ticks {
        let t_ns = k as i64 * period_ns;
        let t_s = crate::ticks::tick_s(k, period_ns);
        let state: JointState<JOINTS> = *plant.state();
        let sample = match master.cycle(k) {
            Ok(sample) => sample,
            Err(e) => {
                failure = Some(SimError::Master(e));
                break;
            }
        };
        let target_q = view.target(sc, k, &sample, &mut recorder.record);
        let arrival = MasterArrival {
            seq: k,
            t_send_ns: t_ns,
            t_tick_ns: t_ns,
            sample,
        };
        // Not sent or corrupted: the pipeline's guards and watchdog see to it.
        let _ = link.send(k, t_ns, t_ns, arrival);
        while let Some(arrival) = link.receive(t_ns) {
            // Rejections are counted by the pipeline.
            let _ = pipeline.offer_master(t_ns, &arrival);
        }
        if !state_stall.is_some_and(|w| w.contains(t_ns)) {
            let arrival = StateArrival {
                seq: k,
                t_send_ns: t_ns,
                t_tick_ns: t_ns,
                state,
                force_n: force.1.norm(),
            };
            let _ = pipeline.offer_state(t_ns, &arrival);
            newest_force = Some(force.1);
        }
        let out = pipeline.step(t_ns);
        if let Some(f) = &newest_force {
            master.forward(k, f);
        }
        match out.publish {
            Publish::Torque => applied = out.tau,
            // The sim has no brake physics: the drive's torque is off (see docs/safety.md).
            Publish::Brake => applied = Vector::zeros(),
            Publish::Nothing => {}
        }
        // Advance first: the first RK4 stage is the tick's true q'', which the lumped
        // disturbance needs; the row is then written from the pre-advance `state`.
        let qdd = match plant.advance(t_s, &applied, dt_s) {
            Ok(qdd) => qdd,
            Err(e) => {
                failure = Some(SimError::Plant(e));
                break;
            }
        };
        let tick = Tick {
            t_s,
            state: &state,
            out: &out,
            applied: &applied,
            d: &lumped_disturbance(&sc.arm_nominal, &state, &qdd, &applied),
            target_q: &target_q,
            force: &force,
        };
        if let Err(e) = recorder.push(&tick) {
            failure = Some(e);
            break;
        }
        force = sensing.sense(plant.disturbance(), plant.state());
        while pipeline.pop_event().is_some() {}
    }
    let counters = pipeline.counters();
    let ctl = pipeline.controller();
    Ok(Run {
        record: recorder.record,
        torque_limit_hits: ctl.torque_limit_hits(),
        controller_faults: ctl.fault_count(),
        safety: SafetySummary::of(&counters),
        failure,
    })
}

/// The delay model's view of the master (for `e_target`), independent of the pipeline:
/// the latest master tick at or before it, or the master at rest before the first; and
/// the ticks at which the delay changed or the first sample arrived.
struct TargetView {
    with_target: bool,
    view_ns: i64,
    last_delay_ns: Option<i64>,
    /// `q_m` of every tick so far (only with the target).
    masters_q: Vec<Vector<JOINTS>>,
}

impl TargetView {
    fn new(sc: &Scenario, ticks: usize) -> Self {
        let with_target = sc.delay_change_settle_s.is_some();
        Self {
            with_target,
            view_ns: i64::MIN,
            last_delay_ns: None,
            masters_q: Vec::with_capacity(if with_target { ticks } else { 0 }),
        }
    }

    /// The target `q_m(view)` of tick `k`, whose master sample is `sample` (zero without
    /// the target); records the tick in `record.delay_changes` if the view changed so.
    fn target(
        &mut self,
        sc: &Scenario,
        k: u64,
        sample: &MasterSample<JOINTS>,
        record: &mut Record,
    ) -> Vector<JOINTS> {
        let period_ns = sc.run.period_ns;
        let t_ns = k as i64 * period_ns;
        let delay_ns = sc.delay.delay_ns(t_ns);
        let previous_view_ns = self.view_ns;
        self.view_ns = sc
            .delay_model
            .view(t_ns.saturating_sub(delay_ns), self.view_ns);
        let first_arrival = self.view_ns >= 0 && previous_view_ns < 0;
        if self.last_delay_ns.is_some_and(|d| d != delay_ns) || first_arrival {
            record.delay_changes.push(k);
        }
        self.last_delay_ns = Some(delay_ns);
        if !self.with_target {
            return Vector::zeros();
        }
        self.masters_q.push(sample.q);
        match (self.view_ns >= 0).then(|| self.view_ns.div_euclid(period_ns)) {
            Some(v) => self.masters_q.get(v as usize).copied().unwrap_or(sample.q),
            None => sc.master_rest.q,
        }
    }
}

/// One tick of the lockstep loop, as it is recorded.
struct Tick<'a> {
    t_s: f64,
    /// The plant's state at `t_k`.
    state: &'a JointState<JOINTS>,
    out: &'a SlaveOutput<JOINTS>,
    /// The torque applied on `[t_k, t_{k+1}]`.
    applied: &'a Vector<JOINTS>,
    /// The lumped disturbance at `t_k`.
    d: &'a Vector<JOINTS>,
    target_q: &'a Vector<JOINTS>,
    /// `F_e` and its measurement at `t_k`.
    force: &'a (Vector<JOINTS>, Vector<JOINTS>),
}

/// Where the lockstep loop's ticks go: the [`Record`], the trace CSV and the in-memory
/// trace of the figures.
struct Recorder<'a> {
    record: Record,
    trace: Option<&'a mut TraceWriter>,
    figures: Option<&'a mut TraceBuilder>,
    /// The figures' row, reused.
    row: Vec<f64>,
    observer: bool,
    with_target: bool,
    with_mode: bool,
    with_force: bool,
}

impl<'a> Recorder<'a> {
    fn new(
        sc: &Scenario,
        ticks: usize,
        contact: ContactKind,
        trace: Option<&'a mut TraceWriter>,
        mut figures: Option<&'a mut TraceBuilder>,
    ) -> Self {
        let observer = sc.controller.observer_x.is_some();
        let with_target = sc.delay_change_settle_s.is_some();
        let with_force = contact != ContactKind::None;
        let mut row = Vec::new();
        if let Some(b) = figures.as_deref_mut() {
            b.reserve(ticks);
            row.reserve(1 + 5 * JOINTS + 2);
        }
        Self {
            record: Record::with_capacity(ticks, observer, with_target, with_force),
            trace,
            figures,
            row,
            observer,
            with_target,
            with_mode: sc.faults.is_some(),
            with_force,
        }
    }

    fn push(&mut self, t: &Tick<'_>) -> Result<(), SimError> {
        let (state, out, applied, d) = (t.state, t.out, t.applied, t.d);
        let d_hat = if self.observer {
            Some(out.d_hat.unwrap_or_else(Vector::zeros))
        } else {
            None
        };
        let e = match out.state {
            Some(_) => out.e,
            None => state.q - out.reference.q,
        };
        let record = &mut self.record;
        for j in 0..JOINTS {
            record.e_rad[j].push(e[j]);
            if self.with_target {
                record.e_target_rad[j].push(state.q[j] - t.target_q[j]);
            }
            record.tau_nm[j].push(applied[j]);
            record.d_nm[j].push(d[j]);
            if let Some(d_hat) = &d_hat {
                record.d_hat_nm[j].push(d_hat[j]);
            }
            if self.with_force {
                record.f_e_n[j].push(t.force.0[j]);
                record.f_meas_n[j].push(t.force.1[j]);
            }
        }
        record.mode.push(out.mode.code());
        record.brake.push(out.brake_request);
        if let Some(w) = self.trace.as_deref_mut() {
            w.write_row_with_mode(
                t.t_s,
                state.q.as_slice(),
                out.reference.q.as_slice(),
                applied.as_slice(),
                d.as_slice(),
                d_hat.as_ref().map(|v| v.as_slice()),
                out.mode.code(),
                out.brake_request,
            )
            .map_err(SimError::Trace)?;
        }
        if let Some(b) = self.figures.as_deref_mut() {
            // The trace CSV's row, values and column order (see `figure_builder`).
            let row = &mut self.row;
            row.clear();
            row.push(t.t_s);
            for v in [&state.q, &out.reference.q, applied, d] {
                row.extend(v.iter());
            }
            if let Some(d_hat) = &d_hat {
                row.extend(d_hat.iter());
            }
            if self.with_mode {
                row.extend([
                    f64::from(out.mode.code()),
                    f64::from(u8::from(out.brake_request)),
                ]);
            }
            b.push_row(row)
                .map_err(|e| SimError::Setup(format!("figure trace: {e}")))?;
        }
        Ok(())
    }
}

/// Draws the run's figures into `dir`, listing them on stderr; returns the exit code (0
/// when written, 1 when not: the trace is the run's own, so a failure is not bad input).
fn write_figures(sc: &Scenario, builder: TraceBuilder, dir: &Path, format: ImageFormat) -> u8 {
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

/// The run in `dir` against `run`, its timing replayed under `schedule`.
fn compare_with_run(
    dir: &Path,
    sc: &Scenario,
    schedule: &Schedule,
    run: &Run,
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

/// `teleop sim`.
pub fn main(args: &SimArgs) -> ExitCode {
    let overrides = match args.overrides() {
        Ok(o) => o,
        Err(e) => {
            eprintln!("teleop sim: {e}");
            return ExitCode::from(2);
        }
    };
    let sc = match scenario::load(&args.scenario, &overrides) {
        Ok(sc) => sc,
        Err(e) => {
            eprintln!("teleop sim: {e}");
            return ExitCode::from(2);
        }
    };
    for w in &sc.warnings {
        eprintln!("teleop sim: warning: {w}");
    }
    let mut trace = match &args.trace {
        Some(path) => match TraceWriter::create_with_mode(
            path,
            JOINTS,
            sc.controller.observer_x.is_some(),
            sc.faults.is_some(),
        ) {
            Ok(w) => Some(w),
            Err(e) => {
                eprintln!(
                    "teleop sim: cannot create the trace {}.tmp: {e}",
                    path.display()
                );
                return ExitCode::from(1);
            }
        },
        None => None,
    };
    let mut figures = args.plot.as_ref().map(|_| figure_builder(&sc));
    let schedule = match &args.timing_of {
        Some(dir) => match Schedule::load(dir, sc.run.ticks) {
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
        &sc,
        world,
        trace.as_mut(),
        figures.as_mut(),
        schedule.as_ref(),
    );
    let wall_s = started.elapsed().as_secs_f64();
    // Finish the trace whatever happened in the run, so that what was simulated is on
    // disk; a run that could not start leaves no trace.
    let mut trace_code = 0u8;
    match (trace, &result) {
        (Some(w), Err(_)) => {
            let _ = w.discard();
        }
        (Some(w), Ok(_)) => {
            let rows = w.rows();
            match w.finish() {
                Ok(path) => eprintln!("teleop sim: trace {} ({rows} rows)", path.display()),
                Err(e) => {
                    eprintln!("teleop sim: finishing the trace failed: {e}");
                    trace_code = 1;
                }
            }
        }
        (None, _) => {}
    }
    let run = match result {
        Ok(run) => run,
        Err(e) => {
            eprintln!("teleop sim: {e}");
            return ExitCode::from(e.exit_code());
        }
    };
    let mut summary = summarize(&sc, &run);
    if let (Some(dir), Some(schedule)) = (&args.timing_of, &schedule) {
        match compare_with_run(dir, &sc, schedule, &run) {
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
    if let Some(path) = &args.json {
        let written = serde_json::to_string_pretty(&summary)
            .map_err(|e| e.to_string())
            .and_then(|text| {
                crate::atomic_file::write_atomic(path, (text + "\n").as_bytes())
                    .map_err(|e| e.to_string())
            });
        if let Err(e) = written {
            eprintln!("teleop sim: cannot write {}: {e}", path.display());
            code = 1;
        }
    }
    if let (Some(dir), Some(builder)) = (&args.plot, figures) {
        code = code.max(write_figures(&sc, builder, dir, args.format));
    }
    if let Some(e) = &run.failure {
        eprintln!("teleop sim: the run stopped early: {e}");
        code = code.max(e.exit_code());
    }
    ExitCode::from(code)
}
