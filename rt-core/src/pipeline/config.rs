//! The pipeline's configuration, its defaults, and the delay line's size.

use core::fmt;

use crate::safety::{
    FollowingErrorConfig, MasterWatchdogConfig, SafeStopGains, SafetyConfigError, SampleLimits,
};
use crate::{CoreError, DelayLine, DelayModel, DelayProfile, MasterSample, Vector};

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
    /// Following-error supervision of the measured states: beyond the window for longer
    /// than the time-out, the safe stop ([`StopCause::FollowingError`](crate::safety::StopCause::FollowingError)).
    /// [`PipelineConfig::new`] leaves it off (every window `+inf`); the maxima are kept
    /// either way.
    pub following_error: FollowingErrorConfig<N>,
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
            following_error: FollowingErrorConfig::off(),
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

/// The delay-line capacity (`CAP` of [`SlavePipeline`](super::SlavePipeline)) for delays up to `max_delay_ns` at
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
