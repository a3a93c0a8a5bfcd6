//! The slave side of one control tick, end to end: the one thing `teleop sim` and the
//! controller process both call, so they share the exact code path.
//!
//! Per tick, in this order:
//!
//! 1. [`SlavePipeline::offer_master`] for every master sample that arrived (0, 1 or
//!    more): validated by a [`MasterGuard`] (finite, in [`SampleLimits`], ordered), then
//!    pushed into the delay line keyed by the tick time it represents, stored as
//!    `Stamped<MasterSample>` so the watchdog knows how old the delayed view is.
//! 2. [`SlavePipeline::offer_state`] for the newest slave state (0 or 1; a second one
//!    replaces the first): validated by a [`SlaveStateGuard`].
//! 3. [`SlavePipeline::step`] at the tick time `t_ns`:
//!    - [`PlantWatchdog`]: `Wait` before the first state, the (extrapolated) state for up
//!      to `max_missed_periods - 1` missed periods, then a latched `Stop`;
//!    - delayed reference `q_m(t - T(t))` (eq. 7) from the delay line and the
//!      [`DelayProfile`] (or, with [`DelayModel::Arrival`], the newest sample a FIFO
//!      network would have delivered), through the [`MasterWatchdog`] (Live / Holding /
//!      SafeStop / Resuming);
//!    - the tracking law (SMC eq. 10, SMC-DOB eq. 14, or the delay-robust SMC-DOB, told
//!      how many periods passed since its last step), or the [`SafeStop`] law when the
//!      master watchdog is in SafeStop or a safe stop was requested from outside
//!      ([`SlavePipeline::request_safe_stop`], e.g. the executor's overrun escalation);
//!    - [`TorqueSanitizer`]: the published torque is finite and within the limit.
//!
//! The output ([`SlaveOutput`]) says what to publish: nothing ([`Publish::Nothing`],
//! before the first state), a torque ([`Publish::Torque`]) or `tau = 0` with the brake
//! request ([`Publish::Brake`], the plant state was lost). Every transition is also
//! pushed to an [`EventLog`] the shell drains with [`SlavePipeline::pop_event`].
//!
//! No clock, no allocation, no panic. With every sample arriving on time and nothing out
//! of its limits, the output torque is bit for bit the controller's own
//! [`Controller::step`] on the delay line's sample (the path `teleop sim` had before).
//!
//! ```
//! use rt_core::pipeline::{MasterArrival, PipelineConfig, Publish, SlaveMode, SlavePipeline, StateArrival};
//! use rt_core::{JointState, MasterSample, Smc, SmcGains, Switching, TorqueLimit, TwoLinkArm, Vector};
//! const P: i64 = 1_000_000; // 1 kHz
//! let config = PipelineConfig::<2>::new(P, 0, MasterSample::at_rest(Vector::zeros()));
//! let gains = SmcGains { lambda: Vector::<2>::repeat(150.0), switching_gain: 7.0, switching: Switching::Sign };
//! let smc = Smc::new(TwoLinkArm::PAPER, gains, TorqueLimit::off()).expect("valid gains");
//! let mut pipe = SlavePipeline::<_, _, 2, 64>::new(config, smc, TwoLinkArm::PAPER).expect("valid config");
//! for k in 0..10_i64 {
//!     let t = k * P;
//!     let m = MasterArrival { seq: k as u64, t_send_ns: t, t_tick_ns: t, sample: MasterSample::at_rest(Vector::zeros()) };
//!     pipe.offer_master(t, &m).expect("valid sample");
//!     let s = StateArrival { seq: k as u64, t_send_ns: t, t_tick_ns: t, state: JointState::at_rest(Vector::zeros()), force_n: 0.0 };
//!     pipe.offer_state(t, &s).expect("valid state");
//!     let out = pipe.step(t);
//!     assert_eq!(out.mode, SlaveMode::Live);
//!     assert!(matches!(out.publish, Publish::Torque));
//! }
//! ```

use core::fmt;

use crate::safety::{
    EventLog, MasterGuard, MasterMode, MasterTransition, MasterWatchdog, MasterWatchdogConfig,
    PlantCommand, PlantTransition, PlantWatchdog, PlantWatchdogConfig, RejectCounters, Rejection,
    SafeStop, SafeStopGains, SafetyConfigError, SafetyEvent, SampleLimits, SlaveStateGuard,
    StopCause, TorqueSanitizer,
};
use crate::{
    ControlOutput, Controller, CoreError, DelayLine, DelayModel, DelayProfile, Dynamics,
    JointState, MasterSample, RobustSmcDob, Smc, SmcDob, Stamped, StepFault, Vector,
};

/// How many events the pipeline's log keeps between two drains.
pub const EVENT_LOG_CAPACITY: usize = 64;

/// Everything the pipeline needs besides the controller and the nominal model.
#[derive(Clone, Debug, PartialEq)]
pub struct PipelineConfig<const N: usize> {
    /// Tick period, ns (> 0).
    pub period_ns: i64,
    /// Time of tick 0, ns (`t0_ns` in the processes, 0 in the simulator). The delay
    /// profile is evaluated at `t_ns - start_ns`.
    pub start_ns: i64,
    /// The (emulated) one-way delay `T(t)`, `t` counted from `start_ns`.
    pub delay: DelayProfile,
    /// How `T(t)` makes the view of the master: the paper's `t - T(t)` or a FIFO
    /// network's arrivals.
    pub delay_model: DelayModel,
    /// What the slave tracks before the first delayed master sample (finite).
    pub master_rest: MasterSample<N>,
    /// Limits for the master samples, the slave states and the published torque.
    pub limits: SampleLimits<N>,
    /// How far a send stamp may be ahead of the receiver's clock, ns (>= 0).
    pub future_tolerance_ns: i64,
    /// The master-stream watchdog.
    pub master_watchdog: MasterWatchdogConfig,
    /// Stop commanding at this many consecutive periods without a plant state (>= 1).
    pub max_missed_state_periods: u32,
    /// Gains of the safe stop; its torque limit is also applied by the sanitizer.
    pub safe_stop: SafeStopGains<N>,
    /// How many periods ahead of the tick being stepped master samples may have arrived
    /// with the delay line still answering that tick's query exactly. A controller
    /// cycle that runs `n` periods late finds the master's samples of the `n` ticks
    /// since already in, and a sample stamped `t` lets the line drop what queries before
    /// `t - horizon` need; the line's horizon is therefore the maximum delay plus these
    /// periods, and its capacity grows by as many slots ([`required_line_capacity`]).
    /// `teleop` sets it to the safety profile's escalation threshold plus 4: a cycle later
    /// than that has already switched to the safe stop.
    pub master_lookahead_periods: u32,
}

/// The safe stop's default position gain on every joint, N m/rad ([`PipelineConfig::new`];
/// also a scenario's `[safety] safe_stop_kp_nm_per_rad` default).
pub const DEFAULT_SAFE_STOP_KP_NM_PER_RAD: f64 = 400.0;

/// The safe stop's default velocity gain on every joint, N m s/rad ([`PipelineConfig::new`];
/// also a scenario's `[safety] safe_stop_kd_nm_s_per_rad` default).
pub const DEFAULT_SAFE_STOP_KD_NM_S_PER_RAD: f64 = 150.0;

/// The default of [`PipelineConfig::max_missed_state_periods`] (also the `rt` safety
/// profile's `plant_missed_periods`).
pub const DEFAULT_MAX_MISSED_STATE_PERIODS: u32 = 3;

impl<const N: usize> PipelineConfig<N> {
    /// No delay (the paper's model), every limit off ([`unchecked_limits`]: only finiteness and
    /// ordering are checked), the default watchdogs, 3 missed plant periods, and a safe
    /// stop with `Kp = 400`, `Kd = 150` N m (s)/rad on every joint.
    pub fn new(period_ns: i64, start_ns: i64, master_rest: MasterSample<N>) -> Self {
        Self {
            period_ns,
            start_ns,
            delay: DelayProfile::Constant { delay_ns: 0 },
            delay_model: DelayModel::Paper,
            master_rest,
            limits: unchecked_limits(),
            future_tolerance_ns: 0,
            master_watchdog: MasterWatchdogConfig::DEFAULT,
            max_missed_state_periods: DEFAULT_MAX_MISSED_STATE_PERIODS,
            master_lookahead_periods: DEFAULT_MASTER_LOOKAHEAD_PERIODS,
            safe_stop: SafeStopGains {
                kp_nm_per_rad: Vector::repeat(DEFAULT_SAFE_STOP_KP_NM_PER_RAD),
                kd_nm_s_per_rad: Vector::repeat(DEFAULT_SAFE_STOP_KD_NM_S_PER_RAD),
                torque_limit_nm: Vector::repeat(f64::MAX),
            },
        }
    }
}

/// Limits that check nothing but finiteness: positions unbounded, magnitudes `+inf`,
/// the torque `f64::MAX` (the sanitizer needs a finite limit; no finite torque reaches
/// it). What a scenario without a `[limits]` section gets.
///
/// ```
/// let l = rt_core::pipeline::unchecked_limits::<2>();
/// assert!(l.validate().is_ok());
/// assert_eq!(l.tau_max_nm[0], f64::MAX);
/// ```
pub fn unchecked_limits<const N: usize>() -> SampleLimits<N> {
    SampleLimits {
        q_min_rad: Vector::repeat(f64::NEG_INFINITY),
        q_max_rad: Vector::repeat(f64::INFINITY),
        qd_max_radps: Vector::repeat(f64::INFINITY),
        qdd_max_radps2: Vector::repeat(f64::INFINITY),
        tau_max_nm: Vector::repeat(f64::MAX),
        force_max_n: f64::INFINITY,
    }
}

/// Why a pipeline could not be built: which parameter, what value, what is allowed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PipelineError {
    /// The delay line or the delay profile refused (see [`CoreError`]).
    Core(CoreError),
    /// A safety parameter is out of range (see [`SafetyConfigError`]).
    Safety(SafetyConfigError),
}

impl fmt::Display for PipelineError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Core(e) => write!(f, "{e}"),
            Self::Safety(e) => write!(f, "{e}"),
        }
    }
}

impl core::error::Error for PipelineError {}

impl From<CoreError> for PipelineError {
    fn from(e: CoreError) -> Self {
        Self::Core(e)
    }
}

impl From<SafetyConfigError> for PipelineError {
    fn from(e: SafetyConfigError) -> Self {
        Self::Safety(e)
    }
}

/// One master sample as it arrived.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MasterArrival<const N: usize> {
    /// The sender's tick index.
    pub seq: u64,
    /// When it was sent (the sender's clock), ns: checked for order and not in the future.
    pub t_send_ns: i64,
    /// The tick time the sample represents (`t0 + seq * period`), ns: the delay line key.
    pub t_tick_ns: i64,
    /// `q_m, q'_m, q''_m`.
    pub sample: MasterSample<N>,
}

/// One slave state as it arrived.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StateArrival<const N: usize> {
    /// The plant's tick index.
    pub seq: u64,
    /// When it was sent, ns.
    pub t_send_ns: i64,
    /// The tick time of the measurement (`t0 + seq * period`), ns.
    pub t_tick_ns: i64,
    /// `q_s, q'_s`.
    pub state: JointState<N>,
    /// Measured interaction force magnitude, N (0 without a sensor).
    pub force_n: f64,
}

/// What the controller is doing this tick. [`SlaveMode::code`] is the trace's `mode`
/// column.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum SlaveMode {
    /// No plant state yet: nothing is published (the plant's brake holds).
    Waiting,
    /// Tracking the live delayed master.
    Live,
    /// Tracking the held reference (master stale), coasting to rest.
    Holding,
    /// Tracking the blend back to the live master.
    Resuming,
    /// The safe-stop law (position hold with damping), because of `cause`.
    SafeStop(StopCause),
    /// The plant state was lost: `tau = 0` with the brake request (latched).
    PlantLost,
    /// The plant reported its brake engaged: nothing is published, the observer is
    /// frozen (latched; [`SlavePipeline::plant_braked`]).
    PlantBraked,
}

impl SlaveMode {
    /// The trace's numeric code: 0 waiting, 1 live, 2 holding, 3 resuming, 4 safe stop
    /// (master lost), 5 safe stop (deadline overruns), 6 safe stop (requested), 7 plant
    /// lost (brake requested), 8 plant braked (reported by the plant).
    pub const fn code(self) -> u8 {
        match self {
            Self::Waiting => 0,
            Self::Live => 1,
            Self::Holding => 2,
            Self::Resuming => 3,
            Self::SafeStop(StopCause::MasterLost) => 4,
            Self::SafeStop(StopCause::DeadlineOverruns) => 5,
            Self::SafeStop(StopCause::Requested) => 6,
            Self::PlantLost => 7,
            Self::PlantBraked => 8,
        }
    }

    /// A short snake_case name.
    pub const fn name(self) -> &'static str {
        match self {
            Self::Waiting => "waiting",
            Self::Live => "live",
            Self::Holding => "holding",
            Self::Resuming => "resuming",
            Self::SafeStop(StopCause::MasterLost) => "safe_stop_master_lost",
            Self::SafeStop(StopCause::DeadlineOverruns) => "safe_stop_overruns",
            Self::SafeStop(StopCause::Requested) => "safe_stop_requested",
            Self::PlantLost => "plant_lost",
            Self::PlantBraked => "plant_braked",
        }
    }
}

/// What to send to the plant this tick.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Publish {
    /// Nothing (no plant state yet).
    Nothing,
    /// [`SlaveOutput::tau`].
    Torque,
    /// `tau = 0` with the brake-request flag.
    Brake,
}

/// One tick's result.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SlaveOutput<const N: usize> {
    /// The tick time, ns.
    pub t_ns: i64,
    /// What to publish.
    pub publish: Publish,
    /// The torque to publish, N m: finite and within the limit; zero unless
    /// `publish == Torque`.
    pub tau: Vector<N>,
    /// Whether the brake is requested (`publish == Brake`).
    pub brake_request: bool,
    /// What the controller did.
    pub mode: SlaveMode,
    /// The master watchdog's mode.
    pub master_mode: MasterMode,
    /// The reference used: the watchdog's output, or, when the tracking law shapes it
    /// (the delay-robust SMC-DOB, [`Controller::shaped_reference`]), the shaped reference
    /// the law tracked this tick.
    pub reference: MasterSample<N>,
    /// The state the torque was computed from (`None` when Waiting or PlantLost).
    pub state: Option<JointState<N>>,
    /// Tracking error `q_s - q_ref`, rad (zero without a state).
    pub e: Vector<N>,
    /// The observer's estimate: this tick's, or the last one while the tracking law is
    /// not running; `None` for controllers without an observer.
    pub d_hat: Option<Vector<N>>,
    /// The tracking law's fault this tick, if any.
    pub fault: Option<StepFault>,
    /// The master watchdog's mode change this tick.
    pub master_transition: Option<MasterTransition>,
    /// The plant watchdog's status change this tick.
    pub plant_transition: Option<PlantTransition>,
    /// Set on the tick the safe-stop law took over.
    pub safe_stop_engaged: Option<StopCause>,
}

/// The pipeline's counters (saturating).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct PipelineCounters {
    /// Ticks stepped.
    pub ticks: u64,
    /// Master samples accepted into the delay line.
    pub master_accepted: u64,
    /// Master samples rejected by the guard, per reason.
    pub master_rejected: RejectCounters,
    /// Valid master samples the delay line refused (tick stamp not increasing).
    pub master_stamp_refused: u64,
    /// Slave states accepted.
    pub states_accepted: u64,
    /// Slave states rejected by the guard, per reason.
    pub states_rejected: RejectCounters,
    /// Ticks without a fresh slave state (after the first one).
    pub states_missed: u64,
    /// Ticks commanded from an extrapolated state.
    pub states_extrapolated: u64,
    /// Ticks the tracking law ran.
    pub tracking_ticks: u64,
    /// Ticks the safe-stop law ran.
    pub safe_stop_ticks: u64,
    /// Ticks with the brake request.
    pub brake_ticks: u64,
    /// Ticks after the plant reported its brake engaged (nothing commanded).
    pub plant_braked_ticks: u64,
    /// Published torques the sanitizer clamped.
    pub torque_clamped: u64,
    /// Published torques the sanitizer replaced (non-finite).
    pub torque_replaced: u64,
    /// Steps the tracking law faulted on.
    pub controller_faults: u64,
}

/// The tracking laws, for a pipeline over any of them without a trait object.
#[derive(Clone, Debug)]
pub enum TrackingController<D, const N: usize> {
    /// Eq. 10.
    Smc(Smc<D, N>),
    /// Eq. 14 with the observer of eqs. 11-13.
    SmcDob(SmcDob<D, N>),
    /// Beyond the paper: eq. 14 with `-K S`, on a reference that never jumps.
    RobustSmcDob(RobustSmcDob<D, N>),
}

impl<D: Dynamics<N>, const N: usize> Controller<N> for TrackingController<D, N> {
    fn step(&mut self, state: &JointState<N>, reference: &MasterSample<N>) -> ControlOutput<N> {
        match self {
            Self::Smc(c) => c.step(state, reference),
            Self::SmcDob(c) => c.step(state, reference),
            Self::RobustSmcDob(c) => c.step(state, reference),
        }
    }
    fn reset(&mut self, state: &JointState<N>) {
        match self {
            Self::Smc(c) => c.reset(state),
            Self::SmcDob(c) => c.reset(state),
            Self::RobustSmcDob(c) => c.reset(state),
        }
    }
    fn torque_limit_hits(&self) -> u64 {
        match self {
            Self::Smc(c) => c.torque_limit_hits(),
            Self::SmcDob(c) => c.torque_limit_hits(),
            Self::RobustSmcDob(c) => c.torque_limit_hits(),
        }
    }
    fn fault_count(&self) -> u64 {
        match self {
            Self::Smc(c) => c.fault_count(),
            Self::SmcDob(c) => c.fault_count(),
            Self::RobustSmcDob(c) => c.fault_count(),
        }
    }
    fn shaped_reference(&self) -> Option<MasterSample<N>> {
        match self {
            Self::Smc(c) => c.shaped_reference(),
            Self::SmcDob(c) => c.shaped_reference(),
            Self::RobustSmcDob(c) => c.shaped_reference(),
        }
    }
    fn set_elapsed_periods(&mut self, periods: u32) {
        match self {
            Self::Smc(c) => c.set_elapsed_periods(periods),
            Self::SmcDob(c) => c.set_elapsed_periods(periods),
            Self::RobustSmcDob(c) => c.set_elapsed_periods(periods),
        }
    }
}

/// The slave-side pipeline: guards, delay line (`CAP` samples), watchdogs, tracking law
/// `C` or safe stop on the nominal model `D`, torque sanitizer.
#[derive(Clone, Debug)]
pub struct SlavePipeline<C, D, const N: usize, const CAP: usize> {
    period_ns: i64,
    start_ns: i64,
    delay: DelayProfile,
    delay_model: DelayModel,
    /// The arrival model's view so far, ns (`i64::MIN` before the first tick).
    delivered_ns: i64,
    master_guard: MasterGuard<N>,
    state_guard: SlaveStateGuard<N>,
    line: DelayLine<Stamped<MasterSample<N>>, CAP>,
    master_dog: MasterWatchdog<N>,
    plant_dog: PlantWatchdog<N>,
    controller: C,
    safe_stop: SafeStop<D, N>,
    sanitizer: TorqueSanitizer<N>,
    fresh_state: Option<Stamped<JointState<N>>>,
    requested_stop: Option<StopCause>,
    plant_braked: bool,
    stop_law: Option<StopCause>,
    needs_reset: bool,
    /// The tick time of the last tracking step (to count skipped periods).
    last_tracking_ns: Option<i64>,
    last_d_hat: Option<Vector<N>>,
    events: EventLog<EVENT_LOG_CAPACITY>,
    counters: PipelineCounters,
}

/// The default of [`PipelineConfig::master_lookahead_periods`].
pub const DEFAULT_MASTER_LOOKAHEAD_PERIODS: u32 = 4;

/// The delay line's horizon for delays up to `max_delay_ns` at `period_ns` with
/// `lookahead_periods` ([`PipelineConfig::master_lookahead_periods`]): the delay plus
/// that many periods (a negative delay is passed through, for the line to reject).
pub const fn line_horizon_ns(max_delay_ns: i64, period_ns: i64, lookahead_periods: u32) -> i64 {
    if max_delay_ns < 0 || period_ns <= 0 {
        return max_delay_ns;
    }
    max_delay_ns.saturating_add((lookahead_periods as i64).saturating_mul(period_ns))
}

/// The delay-line capacity (`CAP` of [`SlavePipeline`]) for delays up to `max_delay_ns` at
/// `period_ns`, with `lookahead_periods`.
///
/// ```
/// // 1 s at 1 kHz: 1000 samples in the window, 1 held, 4 of margin, 4 of lookahead.
/// assert_eq!(rt_core::pipeline::required_line_capacity(1_000_000_000, 1_000_000, 4), 1009);
/// ```
pub const fn required_line_capacity(
    max_delay_ns: i64,
    period_ns: i64,
    lookahead_periods: u32,
) -> usize {
    DelayLine::<(), 1>::required_capacity(
        line_horizon_ns(max_delay_ns, period_ns, lookahead_periods),
        period_ns,
    )
}

impl<C: Controller<N>, D: Dynamics<N>, const N: usize, const CAP: usize>
    SlavePipeline<C, D, N, CAP>
{
    /// Checks `config` and builds the pipeline around `controller` (reset at the first
    /// state) and the nominal `model` (for the safe stop's gravity term).
    ///
    /// Errors: a non-positive period; a delay profile with a negative delay; `CAP`
    /// smaller than [`required_line_capacity`] of `delay.max_delay_ns()` and the lookahead; any limit, watchdog
    /// or safe-stop parameter out of range; the torque limit not finite.
    pub fn new(config: PipelineConfig<N>, controller: C, model: D) -> Result<Self, PipelineError> {
        config.delay.validate()?;
        let initial = Stamped {
            t_ns: config.start_ns,
            value: config.master_rest,
        };
        let line = DelayLine::new(
            initial,
            line_horizon_ns(
                config.delay.max_delay_ns(),
                config.period_ns,
                config.master_lookahead_periods,
            ),
            config.period_ns,
        )?;
        let master_dog =
            MasterWatchdog::new(config.master_watchdog, config.start_ns, config.master_rest)?;
        let plant_dog = PlantWatchdog::new(PlantWatchdogConfig {
            max_missed_periods: config.max_missed_state_periods,
            period_ns: config.period_ns,
        })?;
        let master_guard = MasterGuard::new(config.limits, config.future_tolerance_ns)?;
        let state_guard = SlaveStateGuard::new(config.limits, config.future_tolerance_ns)?;
        let sanitizer = TorqueSanitizer::new(config.limits.tau_max_nm)?;
        let mut gains = config.safe_stop;
        gains.torque_limit_nm = gains
            .torque_limit_nm
            .zip_map(&config.limits.tau_max_nm, f64::min);
        let safe_stop = SafeStop::new(model, gains)?;
        Ok(Self {
            period_ns: config.period_ns,
            start_ns: config.start_ns,
            delay: config.delay,
            delay_model: config.delay_model,
            delivered_ns: i64::MIN,
            master_guard,
            state_guard,
            line,
            master_dog,
            plant_dog,
            controller,
            safe_stop,
            sanitizer,
            fresh_state: None,
            requested_stop: None,
            plant_braked: false,
            stop_law: None,
            needs_reset: true,
            last_tracking_ns: None,
            last_d_hat: None,
            events: EventLog::new(),
            counters: PipelineCounters::default(),
        })
    }

    /// Offers one master sample received at `now_ns` (the receiver's clock). Accepted
    /// samples go into the delay line under `t_tick_ns`; rejected ones are counted per
    /// reason and change nothing else. Call it for every sample that arrived, before
    /// [`step`](Self::step).
    pub fn offer_master(
        &mut self,
        now_ns: i64,
        arrival: &MasterArrival<N>,
    ) -> Result<(), Rejection> {
        self.master_guard
            .check(arrival.seq, arrival.t_send_ns, now_ns, &arrival.sample)?;
        let value = Stamped {
            t_ns: arrival.t_tick_ns,
            value: arrival.sample,
        };
        match self.line.push(arrival.t_tick_ns, value) {
            Ok(()) => {
                self.counters.master_accepted = self.counters.master_accepted.saturating_add(1);
            }
            Err(_) => {
                self.counters.master_stamp_refused =
                    self.counters.master_stamp_refused.saturating_add(1);
            }
        }
        Ok(())
    }

    /// Offers the newest slave state received at `now_ns`. An accepted state is used by
    /// the next [`step`](Self::step) (a later accepted one replaces it).
    pub fn offer_state(&mut self, now_ns: i64, arrival: &StateArrival<N>) -> Result<(), Rejection> {
        self.state_guard.check(
            arrival.seq,
            arrival.t_send_ns,
            now_ns,
            &arrival.state,
            arrival.force_n,
        )?;
        self.counters.states_accepted = self.counters.states_accepted.saturating_add(1);
        self.fresh_state = Some(Stamped {
            t_ns: arrival.t_tick_ns,
            value: arrival.state,
        });
        Ok(())
    }

    /// Asks for the safe stop from outside (the executor's overrun escalation, an
    /// operator): from the next [`step`](Self::step) on, the safe-stop law runs whatever
    /// the master does. Latched until [`release_safe_stop`](Self::release_safe_stop).
    pub fn request_safe_stop(&mut self, cause: StopCause) {
        if self.requested_stop.is_none() {
            self.requested_stop = Some(cause);
        }
    }

    /// The plant reports its brake engaged since its tick `plant_tick`, seen at the tick
    /// time `t_ns`: from the next [`step`](Self::step) on nothing is published (the
    /// brake holds the arm), the observer is frozen at its last estimate (it would wind
    /// up against a torque that never acts) and the mode is [`SlaveMode::PlantBraked`].
    /// Latched; the first report is logged as [`SafetyEvent::PlantBraked`].
    pub fn plant_braked(&mut self, t_ns: i64, plant_tick: u64) {
        if !self.plant_braked {
            self.plant_braked = true;
            self.events
                .push(SafetyEvent::PlantBraked { t_ns, plant_tick });
        }
    }

    /// Whether the plant reported its brake engaged (latched).
    pub fn is_plant_braked(&self) -> bool {
        self.plant_braked
    }

    /// Withdraws a [`request_safe_stop`](Self::request_safe_stop) (an operator's
    /// decision). The tracking law resumes, reset, once the master watchdog allows it.
    pub fn release_safe_stop(&mut self) {
        self.requested_stop = None;
    }

    /// One control tick at the tick time `t_ns` (`start_ns + k * period_ns`).
    ///
    /// Never panics, never allocates; `tau` is always finite and within the limit.
    pub fn step(&mut self, t_ns: i64) -> SlaveOutput<N> {
        let c = &mut self.counters;
        c.ticks = c.ticks.saturating_add(1);
        let fresh = self.fresh_state.take();
        let plant = self.plant_dog.update(t_ns, fresh.as_ref());
        if fresh.is_none() && plant.missed_periods > 0 {
            c.states_missed = c.states_missed.saturating_add(1);
        }
        if let Some(tr) = plant.transition {
            self.events.push(SafetyEvent::PlantState(tr));
        }

        let paper_delay_ns = self.delay.delay_ns(t_ns.saturating_sub(self.start_ns));
        // The arrival model's view is never behind the last one: the delay it emulates is
        // how far behind `t` that view is.
        let delay_ns = match self.delay_model {
            DelayModel::Paper => paper_delay_ns,
            DelayModel::Arrival => {
                let view = DelayModel::Arrival
                    .view(t_ns.saturating_sub(paper_delay_ns), self.delivered_ns);
                self.delivered_ns = view;
                t_ns.saturating_sub(view)
            }
        };
        let delayed = self.line.sample_at(t_ns.saturating_sub(delay_ns));
        let newest_ns = self.line.newest().map_or(self.start_ns, |s| s.t_ns);
        let state = match plant.command {
            PlantCommand::Control(s) => Some(s),
            PlantCommand::Wait | PlantCommand::Stop => None,
        };
        if let Some(s) = &state {
            self.master_dog.follow_arm(t_ns, s);
        }
        let master = self.master_dog.update(t_ns, delay_ns, newest_ns, &delayed);
        if let Some(tr) = master.transition {
            self.events.push(SafetyEvent::Master(tr));
        }
        let reference = master.reference;

        let mut out = SlaveOutput {
            t_ns,
            publish: Publish::Nothing,
            tau: Vector::zeros(),
            brake_request: false,
            mode: SlaveMode::Waiting,
            master_mode: master.mode,
            reference,
            state,
            e: Vector::zeros(),
            d_hat: self.last_d_hat,
            fault: None,
            master_transition: master.transition,
            plant_transition: plant.transition,
            safe_stop_engaged: None,
        };
        if self.plant_braked {
            let c = &mut self.counters;
            c.plant_braked_ticks = c.plant_braked_ticks.saturating_add(1);
            out.mode = SlaveMode::PlantBraked;
            self.needs_reset = true;
            return out;
        }
        let state = match plant.command {
            PlantCommand::Wait => return out,
            PlantCommand::Stop => {
                let c = &mut self.counters;
                c.brake_ticks = c.brake_ticks.saturating_add(1);
                out.publish = Publish::Brake;
                out.brake_request = true;
                out.mode = SlaveMode::PlantLost;
                // The observer saw no torque while the brake held: start afresh if ever
                // re-armed.
                self.needs_reset = true;
                return out;
            }
            PlantCommand::Control(s) => s,
        };
        if plant.missed_periods > 0 {
            let c = &mut self.counters;
            c.states_extrapolated = c.states_extrapolated.saturating_add(1);
        }

        let stop_cause = self.requested_stop.or(match master.mode {
            MasterMode::SafeStop => Some(StopCause::MasterLost),
            _ => None,
        });
        let (raw, mode) = match stop_cause {
            Some(cause) => {
                if self.stop_law != Some(cause) {
                    if self.stop_law.is_none() {
                        self.safe_stop.engage(&state.q);
                    }
                    self.stop_law = Some(cause);
                    out.safe_stop_engaged = Some(cause);
                    self.events
                        .push(SafetyEvent::SafeStopEngaged { t_ns, cause });
                }
                let c = &mut self.counters;
                c.safe_stop_ticks = c.safe_stop_ticks.saturating_add(1);
                out.e = state.q - reference.q;
                // The tracking law did not see this torque: reset it on the way back.
                self.needs_reset = true;
                (self.safe_stop.step(&state).tau, SlaveMode::SafeStop(cause))
            }
            None => {
                if self.stop_law.take().is_some() {
                    self.safe_stop.release();
                }
                if self.needs_reset {
                    self.controller.reset(&state);
                    self.needs_reset = false;
                } else if let Some(last) = self.last_tracking_ns {
                    let periods = t_ns.saturating_sub(last) / self.period_ns.max(1);
                    self.controller
                        .set_elapsed_periods(u32::try_from(periods.max(1)).unwrap_or(u32::MAX));
                }
                self.last_tracking_ns = Some(t_ns);
                let ctl = self.controller.step(&state, &reference);
                let c = &mut self.counters;
                c.tracking_ticks = c.tracking_ticks.saturating_add(1);
                if ctl.fault.is_some() {
                    c.controller_faults = c.controller_faults.saturating_add(1);
                }
                out.e = ctl.e;
                out.fault = ctl.fault;
                if let Some(shaped) = self.controller.shaped_reference() {
                    out.reference = shaped;
                }
                if ctl.d_hat.is_some() {
                    self.last_d_hat = ctl.d_hat;
                    out.d_hat = ctl.d_hat;
                }
                let mode = match master.mode {
                    MasterMode::Live => SlaveMode::Live,
                    MasterMode::Holding => SlaveMode::Holding,
                    MasterMode::Resuming => SlaveMode::Resuming,
                    // Unreachable (SafeStop takes the other arm); the safe reading.
                    MasterMode::SafeStop => SlaveMode::SafeStop(StopCause::MasterLost),
                };
                (ctl.tau, mode)
            }
        };
        let safe_tau = self.safe_stop.model().gravity(&state.q);
        let (clamped, replaced) = (self.sanitizer.clamped(), self.sanitizer.replaced());
        out.tau = self.sanitizer.apply(&raw, &safe_tau);
        let c = &mut self.counters;
        c.torque_clamped = c
            .torque_clamped
            .saturating_add(self.sanitizer.clamped() - clamped);
        c.torque_replaced = c
            .torque_replaced
            .saturating_add(self.sanitizer.replaced() - replaced);
        out.publish = Publish::Torque;
        out.mode = mode;
        out
    }

    /// The oldest event not drained yet.
    pub fn pop_event(&mut self) -> Option<SafetyEvent> {
        self.events.pop()
    }

    /// Events dropped because the log was full (drain it every tick or so).
    pub fn events_dropped(&self) -> u64 {
        self.events.dropped()
    }

    /// The counters so far (the rejections are the guards' own).
    pub fn counters(&self) -> PipelineCounters {
        PipelineCounters {
            master_rejected: *self.master_guard.counters(),
            states_rejected: *self.state_guard.counters(),
            controller_faults: self.counters.controller_faults,
            ..self.counters
        }
    }

    /// The tick period, ns.
    pub fn period_ns(&self) -> i64 {
        self.period_ns
    }

    /// Rejected master samples per reason (the guard's own counters).
    pub fn master_rejections(&self) -> &RejectCounters {
        self.master_guard.counters()
    }

    /// Rejected slave states per reason.
    pub fn state_rejections(&self) -> &RejectCounters {
        self.state_guard.counters()
    }

    /// The tracking controller (for its own counters).
    pub fn controller(&self) -> &C {
        &self.controller
    }

    /// The master watchdog's mode.
    pub fn master_mode(&self) -> MasterMode {
        self.master_dog.mode()
    }

    /// Whether the plant state was lost (latched).
    pub fn plant_lost(&self) -> bool {
        self.plant_dog.is_lost()
    }

    /// Forgets the stream orders (a restarted peer numbers from 0 again).
    pub fn resync_streams(&mut self) {
        self.master_guard.resync();
        self.state_guard.resync();
    }
}
