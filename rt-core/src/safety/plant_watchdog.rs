//! The plant-state watchdog: the controller commands only while it knows where the arm is.
//!
//! Called once per control period with the plant state that arrived in it (if any). It
//! answers what to do this period:
//! - [`PlantCommand::Control`] with the state to compute the torque from: the fresh state,
//!   or, for up to `max_missed_periods - 1` periods without one, the last state
//!   extrapolated at constant velocity (`q + q' * age`, `q'` held, the age capped at
//!   `max_missed_periods * period_ns`);
//! - [`PlantCommand::Wait`] before the first state has arrived (and after
//!   [`PlantWatchdog::rearm`]): publish nothing; the plant's brake holds the arm from
//!   power-on until the first torque command.
//! - [`PlantCommand::Stop`] from the `max_missed_periods`-th consecutive period without a
//!   state. The loss is reported once
//!   ([`PlantTransition::Lost`]) and **latched**: only [`PlantWatchdog::rearm`] (an
//!   operator's decision, with the controller reset) allows commanding again. It never
//!   extrapolates beyond the cap.
//!
//! What "stop commanding" publishes (the contract with the plant): the controller does
//! **not** repeat its last torque. Each period in `Stop` it publishes a torque command
//! with `tau = 0` and the brake-request flag set, which the plant's brake takes as
//! `CommandArrival::BrakeRequest` and engages on at once (instead of waiting its own
//! `brake_after_periods` for a stale stream). If even that cannot be delivered, the
//! plant's own stale-command watchdog engages the brake.
//!
//! ```
//! use rt_core::safety::{PlantCommand, PlantWatchdog, PlantWatchdogConfig};
//! use rt_core::{JointState, Stamped, Vector};
//! let config = PlantWatchdogConfig { max_missed_periods: 3, period_ns: 1_000_000 };
//! let mut dog = PlantWatchdog::<1>::new(config).expect("valid config");
//! assert_eq!(dog.update(0, None).command, PlantCommand::Wait); // nothing yet
//! let s = Stamped { t_ns: 0, value: JointState { q: Vector::<1>::new(0.0), qd: Vector::<1>::new(1.0) } };
//! assert!(matches!(dog.update(0, Some(&s)).command, PlantCommand::Control(_)));
//! // Two periods without a state: extrapolated.
//! let PlantCommand::Control(x) = dog.update(1_000_000, None).command else { panic!() };
//! assert!((x.q[0] - 1e-3).abs() < 1e-12);
//! assert!(matches!(dog.update(2_000_000, None).command, PlantCommand::Control(_)));
//! // The third: stop, reported once.
//! let out = dog.update(3_000_000, None);
//! assert_eq!(out.command, PlantCommand::Stop);
//! assert!(out.transition.is_some());
//! ```

use crate::safety::{SafetyConfigError, error::require_positive_ns};
use crate::{JointState, Stamped};

/// Plant-state watchdog parameters.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PlantWatchdogConfig {
    /// Stop commanding at this many consecutive periods without a fresh state (>= 1).
    pub max_missed_periods: u32,
    /// The control period, ns (> 0): caps the extrapolation age.
    pub period_ns: i64,
}

impl PlantWatchdogConfig {
    /// Checks every field's range.
    pub fn validate(&self) -> Result<(), SafetyConfigError> {
        SafetyConfigError::require_periods("max_missed_periods", self.max_missed_periods)?;
        require_positive_ns("period_ns", self.period_ns)
    }
}

/// What the controller does this period.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PlantCommand<const N: usize> {
    /// Compute and publish a torque from this state.
    Control(JointState<N>),
    /// No state has arrived yet: publish nothing (a brake request now would latch the
    /// plant's brake before the run has started).
    Wait,
    /// Publish `tau = 0` with the brake request; do not repeat the last torque.
    Stop,
}

/// A change of the plant stream's status, with the tick time.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PlantTransition {
    /// The first state arrived: commanding starts.
    Started {
        /// `now_ns` of the tick.
        t_ns: i64,
    },
    /// No fresh state for `missed_periods` periods: commanding stopped (latched).
    Lost {
        /// `now_ns` of the tick.
        t_ns: i64,
        /// Consecutive periods without a fresh state.
        missed_periods: u32,
        /// Send stamp of the last state received.
        last_stamp_ns: i64,
    },
}

/// One period's result.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlantOutput<const N: usize> {
    /// What to do.
    pub command: PlantCommand<N>,
    /// Consecutive periods without a fresh state so far (0 on a fresh one).
    pub missed_periods: u32,
    /// The status change of this tick, if any.
    pub transition: Option<PlantTransition>,
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Status {
    AwaitingFirst,
    Commanding,
    Lost,
}

/// The plant-state watchdog for `N` joints.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlantWatchdog<const N: usize> {
    config: PlantWatchdogConfig,
    status: Status,
    last: Option<Stamped<JointState<N>>>,
    missed: u32,
}

impl<const N: usize> PlantWatchdog<N> {
    /// A watchdog waiting for the first state (it answers `Wait` until then).
    pub fn new(config: PlantWatchdogConfig) -> Result<Self, SafetyConfigError> {
        config.validate()?;
        Ok(Self {
            config,
            status: Status::AwaitingFirst,
            last: None,
            missed: 0,
        })
    }

    /// After a loss: wait for a fresh state again, as at startup. Reset the controller too
    /// (its observer state is stale).
    ///
    /// ```
    /// use rt_core::safety::{PlantWatchdog, PlantWatchdogConfig};
    /// use rt_core::{JointState, Stamped, Vector};
    /// let mut dog = PlantWatchdog::<1>::new(PlantWatchdogConfig { max_missed_periods: 1, period_ns: 10 })
    ///     .expect("valid config");
    /// let s = |t_ns| Stamped { t_ns, value: JointState::at_rest(Vector::<1>::zeros()) };
    /// dog.update(0, Some(&s(0)));
    /// dog.update(10, None);
    /// assert!(dog.is_lost());
    /// dog.update(20, Some(&s(20)));
    /// assert!(dog.is_lost()); // latched
    /// dog.rearm();
    /// assert_eq!(dog.update(30, None).command, rt_core::safety::PlantCommand::Wait);
    /// dog.update(30, Some(&s(30)));
    /// assert!(dog.is_commanding());
    /// ```
    pub fn rearm(&mut self) {
        self.status = Status::AwaitingFirst;
        self.last = None;
        self.missed = 0;
    }

    /// One control period at `now_ns`; `fresh` is the state that arrived in it (validated
    /// by a [`SlaveStateGuard`](crate::safety::SlaveStateGuard)), if any. A state not newer
    /// than the last one, or not finite, counts as missing, so a `Control` state is always
    /// finite.
    pub fn update(
        &mut self,
        now_ns: i64,
        fresh: Option<&Stamped<JointState<N>>>,
    ) -> PlantOutput<N> {
        let fresh = fresh.filter(|s| {
            let finite = s
                .value
                .q
                .iter()
                .chain(s.value.qd.iter())
                .all(|x| x.is_finite());
            finite && self.last.is_none_or(|l| s.t_ns > l.t_ns)
        });
        if let Some(s) = fresh {
            self.last = Some(*s);
            self.missed = 0;
        } else if self.last.is_some() {
            self.missed = self.missed.saturating_add(1);
        }
        let mut transition = None;
        let command = match (self.status, self.last) {
            (Status::Lost, _) => PlantCommand::Stop,
            (Status::AwaitingFirst, None) => PlantCommand::Wait,
            (Status::AwaitingFirst, Some(s)) => {
                self.status = Status::Commanding;
                transition = Some(PlantTransition::Started { t_ns: now_ns });
                PlantCommand::Control(s.value)
            }
            (Status::Commanding, Some(s)) if self.missed >= self.config.max_missed_periods => {
                self.status = Status::Lost;
                transition = Some(PlantTransition::Lost {
                    t_ns: now_ns,
                    missed_periods: self.missed,
                    last_stamp_ns: s.t_ns,
                });
                PlantCommand::Stop
            }
            (Status::Commanding, Some(s)) => PlantCommand::Control(self.extrapolate(now_ns, &s)),
            (Status::Commanding, None) => PlantCommand::Stop,
        };
        PlantOutput {
            command,
            missed_periods: self.missed,
            transition,
        }
    }

    fn extrapolate(&self, now_ns: i64, s: &Stamped<JointState<N>>) -> JointState<N> {
        if self.missed == 0 {
            return s.value;
        }
        let cap_ns = self
            .config
            .period_ns
            .saturating_mul(i64::from(self.config.max_missed_periods));
        let age_ns = now_ns.saturating_sub(s.t_ns).clamp(0, cap_ns);
        let q = s.value.q + s.value.qd * (age_ns as f64 * 1e-9);
        if q.iter().all(|x| x.is_finite()) {
            JointState { q, qd: s.value.qd }
        } else {
            s.value
        }
    }

    /// Whether the controller may command (a state is known and not lost).
    pub fn is_commanding(&self) -> bool {
        self.status == Status::Commanding
    }

    /// Whether the stream was lost (latched until [`rearm`](Self::rearm)).
    pub fn is_lost(&self) -> bool {
        self.status == Status::Lost
    }

    /// The configuration.
    pub fn config(&self) -> &PlantWatchdogConfig {
        &self.config
    }
}
