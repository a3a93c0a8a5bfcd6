//! What goes into the pipeline (arrivals) and what comes out of a step.

use crate::safety::{
    FollowingErrorTrip, MasterMode, MasterTransition, PlantTransition, RejectCounters, StopCause,
};
use crate::{
    ControlOutput, Controller, Dynamics, JointState, MasterSample, RobustSmcDob, Smc, SmcDob,
    StepFault, Vector,
};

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
    /// frozen (latched; [`SlavePipeline::plant_braked`](super::SlavePipeline::plant_braked)).
    PlantBraked,
}

impl SlaveMode {
    /// The trace's numeric code: 0 waiting, 1 live, 2 holding, 3 resuming, 4 safe stop
    /// (master lost), 5 safe stop (deadline overruns), 6 safe stop (requested), 7 plant
    /// lost (brake requested), 8 plant braked (reported by the plant), 9 safe stop
    /// (following error).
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
            Self::SafeStop(StopCause::FollowingError) => 9,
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
            Self::SafeStop(StopCause::FollowingError) => "safe_stop_following_error",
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
    /// The state the torque was computed from (`None` when Waiting or PlantLost): the
    /// measured one, or on a blind tick the model's prediction.
    pub state: Option<JointState<N>>,
    /// Whether this is a blind tick: commanding, with no fresh plant state (`state` is
    /// predicted, `e` is against the prediction, the observer is frozen).
    pub blind: bool,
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
    /// Blind ticks: commanded from the model's prediction, with no fresh state
    /// ([`crate::predictor`]).
    pub states_predicted: u64,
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
    fn hold_observer(&mut self, hold: bool) {
        match self {
            Self::Smc(c) => c.hold_observer(hold),
            Self::SmcDob(c) => c.hold_observer(hold),
            Self::RobustSmcDob(c) => c.hold_observer(hold),
        }
    }
}

/// A stretch of blind ticks: from the tick of the last fresh state to the last tick
/// commanded without one.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct BlindStretch {
    /// The tick time of the last fresh state before it, ns.
    pub from_ns: i64,
    /// The tick time of its last blind tick, ns.
    pub to_ns: i64,
}

impl BlindStretch {
    /// How long the controller did not see the arm, ns.
    pub const fn length_ns(&self) -> i64 {
        self.to_ns.saturating_sub(self.from_ns)
    }
}

/// The pipeline's blind stretches (how many blind ticks: [`PipelineCounters::states_predicted`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct BlindStats {
    /// The longest stretch, ns (0 without one).
    pub longest_ns: i64,
    /// The most recent stretch (the current one while it lasts).
    pub last: Option<BlindStretch>,
}

/// The following-error stop: the trip, and what came before it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FollowingErrorStop {
    /// Which joint, how far, when, since when.
    pub trip: FollowingErrorTrip,
    /// The most recent blind stretch before the trip, if any.
    pub blind_before: Option<BlindStretch>,
    /// The master watchdog's mode at the trip.
    pub master_mode: MasterMode,
}
