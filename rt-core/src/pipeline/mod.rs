//! The slave side of one control tick, end to end: the one thing `teleop sim` and the
//! controller process both call, so they share the exact code path.
//!
//! Per tick, in this order:
//!
//! 1. [`SlavePipeline::offer_master`] for every master sample that arrived (0, 1 or
//!    more): validated by a [`MasterGuard`] (finite, in [`SampleLimits`](crate::safety::SampleLimits), ordered), then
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
//! [`Controller::step`] on the delay line's sample.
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

mod config;
mod io;

pub use config::*;
pub use io::*;

use crate::predictor::BlindPredictor;
use crate::safety::{
    EventLog, FollowingErrorMonitor, MasterGuard, MasterMode, MasterWatchdog, PlantCommand,
    PlantWatchdog, PlantWatchdogConfig, RejectCounters, Rejection, SafeStop, SafetyEvent,
    SlaveStateGuard, StopCause, TorqueSanitizer,
};
use crate::{
    Controller, DelayLine, DelayModel, DelayProfile, Dynamics, JointState, MasterSample, Stamped,
    Vector,
};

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
    /// The blind-tick predictor, anchored on every fresh state.
    predictor: BlindPredictor<N>,
    /// The torque published last tick (zero with the brake request, or before any): what
    /// the drive applies until the next one, for the predictor.
    last_tau: Vector<N>,
    /// The tick time of the last fresh state.
    last_fresh_ns: Option<i64>,
    blind: BlindStats,
    following: FollowingErrorMonitor<N>,
    following_stop: Option<FollowingErrorStop>,
    /// The first tick that did not track: a safe stop, the brake request, the plant's
    /// brake.
    first_stop: Option<(i64, SlaveMode)>,
    events: EventLog<EVENT_LOG_CAPACITY>,
    counters: PipelineCounters,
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
        let following = FollowingErrorMonitor::new(config.following_error)?;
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
            predictor: BlindPredictor::new(),
            last_tau: Vector::zeros(),
            last_fresh_ns: None,
            blind: BlindStats::default(),
            following,
            following_stop: None,
            first_stop: None,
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
        let out = self.step_modes(t_ns);
        if self.first_stop.is_none()
            && matches!(
                out.mode,
                SlaveMode::SafeStop(_) | SlaveMode::PlantLost | SlaveMode::PlantBraked
            )
        {
            self.first_stop = Some((t_ns, out.mode));
        }
        out
    }

    /// [`step`](Self::step) but for the record of the first stop.
    #[inline]
    fn step_modes(&mut self, t_ns: i64) -> SlaveOutput<N> {
        let c = &mut self.counters;
        c.ticks = c.ticks.saturating_add(1);
        let fresh = self.fresh_state.take();
        // A state of this tick (stamped at most a period before it): the one the
        // following error is measured on. An older one (a plant catching up after a
        // stall of its own) would compare the arm of then with the reference of now.
        let current = fresh.is_some_and(|f| t_ns.saturating_sub(f.t_ns) <= self.period_ns);
        let plant = self.plant_dog.update(t_ns, fresh.as_ref());
        if fresh.is_none() && plant.missed_periods > 0 {
            c.states_missed = c.states_missed.saturating_add(1);
        }
        if let Some(tr) = plant.transition {
            self.events.push(SafetyEvent::PlantState(tr));
        }
        // Commanding from the last fresh state (the watchdog's) or, on a blind tick, from
        // the model's prediction.
        let blind = matches!(plant.command, PlantCommand::Control(_)) && plant.missed_periods > 0;
        let plant_command = match plant.command {
            PlantCommand::Control(s) if blind => PlantCommand::Control(self.predict(t_ns, &s)),
            PlantCommand::Control(s) => {
                if let Some(f) = fresh {
                    self.predictor.observe(f);
                }
                self.last_fresh_ns = Some(t_ns);
                PlantCommand::Control(s)
            }
            other => other,
        };

        let delay_ns = self.reference_delay_ns(t_ns);
        let delayed = self.line.sample_at(t_ns.saturating_sub(delay_ns));
        let newest_ns = self.line.newest().map_or(self.start_ns, |s| s.t_ns);
        let state = match plant_command {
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
            blind,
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
            self.last_tau = Vector::zeros();
            return out;
        }
        let state = match plant_command {
            PlantCommand::Wait => return out,
            PlantCommand::Stop => {
                self.last_tau = Vector::zeros();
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
        if blind {
            self.count_blind(t_ns);
        }

        let stop_cause = self.requested_stop.or(match master.mode {
            MasterMode::SafeStop => Some(StopCause::MasterLost),
            _ => None,
        });
        let (mut raw, mut mode) = match stop_cause {
            Some(cause) => (
                self.safe_stop_tau(t_ns, cause, &state, &mut out),
                SlaveMode::SafeStop(cause),
            ),
            None => (
                self.tracking_tau(t_ns, &state, blind, &mut out),
                tracking_mode(master.mode),
            ),
        };
        // The measured following error (a blind tick's error is the model's, a stale
        // state's is against a later reference): beyond its window for too long, the safe
        // stop takes over from this tick on.
        if stop_cause.is_none() && !blind && current && self.following_error_trips(t_ns, &out) {
            let cause = StopCause::FollowingError;
            raw = self.safe_stop_tau(t_ns, cause, &state, &mut out);
            mode = SlaveMode::SafeStop(cause);
        }
        out.tau = self.sanitize(&raw, &state);
        self.last_tau = out.tau;
        out.publish = Publish::Torque;
        out.mode = mode;
        out
    }

    /// Whether the measured error `out.e` at `t_ns` trips the following-error monitor;
    /// the trip is then recorded with what came before it and the safe stop requested.
    #[inline]
    fn following_error_trips(&mut self, t_ns: i64, out: &SlaveOutput<N>) -> bool {
        let Some(trip) = self.following.update(t_ns, &out.e) else {
            return false;
        };
        self.following_stop = Some(FollowingErrorStop {
            trip,
            blind_before: self.blind.last,
            master_mode: out.master_mode,
        });
        self.request_safe_stop(StopCause::FollowingError);
        true
    }

    /// The blind tick's state at `t_ns`: the model's prediction from the last fresh state
    /// under the torque published last tick and the frozen estimate; `last` (the plant
    /// watchdog's constant-velocity extrapolation) if the model fails.
    #[inline]
    fn predict(&mut self, t_ns: i64, last: &JointState<N>) -> JointState<N> {
        let d_hat = self.last_d_hat.unwrap_or_else(Vector::zeros);
        self.predictor
            .predict(self.safe_stop.model(), t_ns, &self.last_tau, &d_hat)
            .unwrap_or(*last)
    }

    /// Counts a blind tick at `t_ns` into the current stretch.
    #[inline]
    fn count_blind(&mut self, t_ns: i64) {
        let c = &mut self.counters;
        c.states_predicted = c.states_predicted.saturating_add(1);
        let b = &mut self.blind;
        let from_ns = self.last_fresh_ns.unwrap_or(t_ns);
        let stretch = BlindStretch {
            from_ns,
            to_ns: t_ns,
        };
        b.longest_ns = b.longest_ns.max(stretch.length_ns());
        b.last = Some(stretch);
    }

    /// How far behind `t_ns` the reference is read (eq. 7's `T(t)`): the profile's delay
    /// with [`DelayModel::Paper`]; with [`DelayModel::Arrival`], how far behind `t` the
    /// newest sample a FIFO network would have delivered is (that view never moves back).
    #[inline]
    fn reference_delay_ns(&mut self, t_ns: i64) -> i64 {
        let paper_delay_ns = self.delay.delay_ns(t_ns.saturating_sub(self.start_ns));
        match self.delay_model {
            DelayModel::Paper => paper_delay_ns,
            DelayModel::Arrival => {
                let view = DelayModel::Arrival
                    .view(t_ns.saturating_sub(paper_delay_ns), self.delivered_ns);
                self.delivered_ns = view;
                t_ns.saturating_sub(view)
            }
        }
    }

    /// The safe-stop law's torque for this tick, engaging it (and logging the cause) when
    /// the cause is new; `out.e` is the error against the watchdog's reference.
    #[inline]
    fn safe_stop_tau(
        &mut self,
        t_ns: i64,
        cause: StopCause,
        state: &JointState<N>,
        out: &mut SlaveOutput<N>,
    ) -> Vector<N> {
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
        out.e = state.q - out.reference.q;
        // The tracking law did not see this torque: reset it on the way back.
        self.needs_reset = true;
        self.safe_stop.step(state).tau
    }

    /// The tracking law's torque for this tick on `out.reference`: released from a safe
    /// stop and reset when it did not see the last torque, otherwise told how many periods
    /// passed since its last step; its observer frozen on a blind tick. Fills `out`'s
    /// error, fault, estimate and, when the law shapes it, reference.
    #[inline]
    fn tracking_tau(
        &mut self,
        t_ns: i64,
        state: &JointState<N>,
        blind: bool,
        out: &mut SlaveOutput<N>,
    ) -> Vector<N> {
        if self.stop_law.take().is_some() {
            self.safe_stop.release();
        }
        self.controller.hold_observer(blind);
        if self.needs_reset {
            self.controller.reset(state);
            self.needs_reset = false;
        } else if let Some(last) = self.last_tracking_ns {
            let periods = t_ns.saturating_sub(last) / self.period_ns.max(1);
            self.controller
                .set_elapsed_periods(u32::try_from(periods.max(1)).unwrap_or(u32::MAX));
        }
        self.last_tracking_ns = Some(t_ns);
        let ctl = self.controller.step(state, &out.reference);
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
        ctl.tau
    }

    /// `raw` made finite and within the limit by the [`TorqueSanitizer`] (gravity
    /// compensation at `state` replaces a non-finite torque), counting what it changed.
    #[inline]
    fn sanitize(&mut self, raw: &Vector<N>, state: &JointState<N>) -> Vector<N> {
        let safe_tau = self.safe_stop.model().gravity(&state.q);
        let (clamped, replaced) = (self.sanitizer.clamped(), self.sanitizer.replaced());
        let tau = self.sanitizer.apply(raw, &safe_tau);
        let c = &mut self.counters;
        c.torque_clamped = c
            .torque_clamped
            .saturating_add(self.sanitizer.clamped() - clamped);
        c.torque_replaced = c
            .torque_replaced
            .saturating_add(self.sanitizer.replaced() - replaced);
        tau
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

    /// The time of tick 0, ns.
    pub fn start_ns(&self) -> i64 {
        self.start_ns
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

    /// The blind stretches so far: the longest, the last one (how many blind ticks:
    /// [`PipelineCounters::states_predicted`]).
    pub fn blind(&self) -> BlindStats {
        self.blind
    }

    /// The following-error monitor: per joint the largest measured `|e|` and when, the
    /// window, and the trip if it happened.
    pub fn following_error(&self) -> &FollowingErrorMonitor<N> {
        &self.following
    }

    /// The first tick that did not track (safe stop, brake request, plant braked): its
    /// time and mode.
    pub fn first_stop(&self) -> Option<(i64, SlaveMode)> {
        self.first_stop
    }

    /// The following-error stop, if it happened: the trip and what came before it.
    pub fn following_error_stop(&self) -> Option<FollowingErrorStop> {
        self.following_stop
    }

    /// Forgets the stream orders (a restarted peer numbers from 0 again).
    pub fn resync_streams(&mut self) {
        self.master_guard.resync();
        self.state_guard.resync();
    }
}

/// The slave's mode while the tracking law runs, from the master watchdog's.
#[inline]
fn tracking_mode(master: MasterMode) -> SlaveMode {
    match master {
        MasterMode::Live => SlaveMode::Live,
        MasterMode::Holding => SlaveMode::Holding,
        MasterMode::Resuming => SlaveMode::Resuming,
        // Unreachable (SafeStop takes the other arm); the safe reading.
        MasterMode::SafeStop => SlaveMode::SafeStop(StopCause::MasterLost),
    }
}
