//! The receiving side of one emulated network link: sequence checks, emulated loss and
//! delay, and the delayed view the consumer reads each cycle.
//!
//! ## Delivery semantics
//!
//! Every sample that arrives from shared memory is first checked by sequence number:
//! a repeat of a sequence number already accepted is a **duplicate**; a number older than
//! the newest accepted one is **out of order** (so is a newer number whose send stamp does
//! not increase); both are dropped and counted. A jump forward counts the skipped numbers
//! as **lost** (a late arrival that fills such a gap moves it from `lost` to
//! `out_of_order`). A number not above the newest but with a newer send stamp is a
//! restarted sender (a new publisher process counting from 0): the check starts over and
//! **restarts** counts it. Accepted samples are then dropped with probability `loss_rate`
//! (**dropped_by_emulation**). What remains is delayed:
//!
//! - **Without jitter** (the paper's model, eq. 7): the samples go into an rt-core
//!   [`DelayLine`] keyed by their send time, and at local time `t` the consumer gets the
//!   latest sample sent at or before `t - T(t)`: `q_m(t - T_m(t))`. `T` is evaluated at the
//!   receiver's time since the epoch. When `T` steps up, the view jumps back in time, as in
//!   the paper.
//! - **With jitter**: each sample `i` gets its own delay `d_i = T(t_send_i) + j_i`,
//!   `j_i` uniform in `[-J, J]`, clamped so `d_i >= 0`, and becomes visible at
//!   `t_send_i + d_i`, as a packet would arrive. The consumer gets the newest (highest
//!   sequence number) visible sample; a sample that becomes visible after a newer one was
//!   delivered is dropped and counted as **overtaken**. The view never goes back in time.
//!
//! Before the first sample is visible the consumer gets `initial` (the master at rest,
//! per the errata).
//!
//! ```
//! use shm_bridge::{DelaySchedule, DelayedLink, Impairment, LinkConfig, MasterCommand, Message};
//! use rt_core::{DelayProfile, MasterSample, Vector};
//! const MS: i64 = 1_000_000;
//! let config = LinkConfig {
//!     schedule: DelaySchedule::Profile(DelayProfile::Constant { delay_ns: 5 * MS }),
//!     impairment: Impairment::NONE,
//!     period_ns: MS,
//!     epoch_ns: 0,
//! };
//! let initial = MasterCommand::from_sample(&MasterSample::at_rest(Vector::<2>::zeros()));
//! let mut link = DelayedLink::<_, 16>::new(initial, config).expect("capacity 16 >= 5 ms / 1 ms + 5");
//! for k in 0..20 {
//!     let mut m = initial;
//!     m.set_stamp(k as u64, k * MS);
//!     link.arrive(m);
//! }
//! assert_eq!(link.output_at(19 * MS).t_send_ns(), 14 * MS); // sent 5 ms before
//! assert_eq!(link.counters().received, 20);
//! ```
use heapless::Deque;
use rt_core::DelayLine;

use crate::impairment::SplitMix64;
use crate::{BridgeError, DelaySchedule, Impairment, Message};

/// How one link is emulated.
#[derive(Clone, Debug, PartialEq)]
pub struct LinkConfig {
    /// `T(t)`.
    pub schedule: DelaySchedule,
    /// Jitter and loss.
    pub impairment: Impairment,
    /// The sender's period, ns: sizes the buffers (samples per maximum delay).
    pub period_ns: i64,
    /// CLOCK_MONOTONIC time of the run's start, ns: `t = 0` of the schedule.
    pub epoch_ns: i64,
}

/// What happened to the samples of one link. All counts are since construction.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct LinkCounters {
    /// Samples handed to [`DelayedLink::arrive`].
    pub received: u64,
    /// Repeats of an accepted sequence number.
    pub duplicates: u64,
    /// Older than the newest accepted sample (or a non-increasing send stamp).
    pub out_of_order: u64,
    /// Sequence numbers never seen (gaps), e.g. overwritten in a full subscriber queue.
    pub lost: u64,
    /// Dropped by the emulated loss.
    pub dropped_by_emulation: u64,
    /// With jitter: became visible after a newer sample was already delivered.
    pub overtaken: u64,
    /// Dropped because the buffers were full (a sender faster than `period_ns`).
    pub overflows: u64,
    /// Times the sender restarted its numbering (a sequence number not above the newest,
    /// but with a newer send stamp: a restarted publisher process). The sequence check
    /// starts over from the new number; the sample is accepted.
    pub restarts: u64,
}

/// Tracks the newest accepted sequence number and which of the 64 before it were seen.
#[derive(Clone, Copy, Debug)]
struct SeqWindow {
    newest: Option<u64>,
    seen: u64,
}

enum Verdict {
    Fresh { gap: u64 },
    Duplicate,
    Late { filled_gap: bool },
}

impl SeqWindow {
    const fn new() -> Self {
        Self {
            newest: None,
            seen: 0,
        }
    }

    /// Forgets the history: the next number is accepted as the first.
    fn restart(&mut self, seq: u64) {
        self.newest = Some(seq);
        self.seen = 1;
    }

    fn check(&mut self, seq: u64) -> Verdict {
        let Some(newest) = self.newest else {
            self.newest = Some(seq);
            self.seen = 1;
            return Verdict::Fresh { gap: 0 };
        };
        if seq > newest {
            let shift = seq - newest;
            self.seen = if shift >= 64 { 0 } else { self.seen << shift } | 1;
            self.newest = Some(seq);
            return Verdict::Fresh { gap: shift - 1 };
        }
        let age = newest - seq;
        if age >= 64 {
            return Verdict::Late { filled_gap: false };
        }
        let bit = 1u64 << age;
        if self.seen & bit != 0 {
            Verdict::Duplicate
        } else {
            self.seen |= bit;
            Verdict::Late { filled_gap: true }
        }
    }
}

#[derive(Clone, Copy, Debug)]
struct InFlight<M> {
    visible_at_ns: i64,
    msg: M,
}

enum Mode<M: Copy, const CAP: usize> {
    /// `q(t - T(t))` from a delay line keyed by send time.
    Paper(DelayLine<M, CAP>),
    /// Per-sample delays: samples in flight in send order, and the newest delivered.
    PerSample {
        in_flight: Deque<InFlight<M>, CAP>,
        current: Option<M>,
    },
}

/// The receiving side of one link, holding up to `CAP` samples (no allocation after
/// construction). `CAP` must be at least
/// `DelayLine::required_capacity(max_delay + jitter, period)`; at 1 kHz and the paper's
/// 1.2 s that is 1205, at 4 kHz 4805 (about 80 bytes per slot for `N = 2`: box the link).
pub struct DelayedLink<M: Message, const CAP: usize> {
    schedule: DelaySchedule,
    impairment: Impairment,
    /// Lower bound of any sample's delay: `min T - J`, at least 0.
    min_delay_ns: i64,
    epoch_ns: i64,
    initial: M,
    rng: SplitMix64,
    seq: SeqWindow,
    newest_stamp_ns: Option<i64>,
    counters: LinkCounters,
    mode: Mode<M, CAP>,
}

impl<M: Message, const CAP: usize> DelayedLink<M, CAP> {
    /// A link that answers `initial` until its first sample is visible. Errors when a
    /// parameter is out of range or `CAP` is too small for the schedule's maximum delay
    /// (plus jitter) at `period_ns`.
    pub fn new(initial: M, config: LinkConfig) -> Result<Self, BridgeError> {
        config.schedule.validate()?;
        config.impairment.validate()?;
        let max_delay_ns = config
            .schedule
            .max_delay_ns()
            .saturating_add(config.impairment.jitter_max_ns);
        let mode = if config.impairment.jitter_max_ns == 0 {
            Mode::Paper(DelayLine::new(initial, max_delay_ns, config.period_ns)?)
        } else {
            // Same sizing as the delay line: every sample sent within the maximum delay
            // may be in flight at once.
            DelayLine::<M, CAP>::new(initial, max_delay_ns, config.period_ns)?;
            Mode::PerSample {
                in_flight: Deque::new(),
                current: None,
            }
        };
        let min_delay_ns = config
            .schedule
            .min_delay_ns()
            .saturating_sub(config.impairment.jitter_max_ns)
            .max(0);
        Ok(Self {
            min_delay_ns,
            schedule: config.schedule,
            impairment: config.impairment,
            epoch_ns: config.epoch_ns,
            initial,
            rng: SplitMix64::new(config.impairment.seed),
            seq: SeqWindow::new(),
            newest_stamp_ns: None,
            counters: LinkCounters::default(),
            mode,
        })
    }

    /// Hands over one sample as it came out of shared memory.
    pub fn arrive(&mut self, msg: M) {
        self.counters.received += 1;
        match self.seq.check(msg.seq()) {
            Verdict::Duplicate | Verdict::Late { .. }
                if self.newest_stamp_ns.is_some_and(|t| msg.t_send_ns() > t) =>
            {
                self.seq.restart(msg.seq());
                self.counters.restarts += 1;
            }
            Verdict::Duplicate => {
                self.counters.duplicates += 1;
                return;
            }
            Verdict::Late { filled_gap } => {
                if filled_gap {
                    self.counters.lost = self.counters.lost.saturating_sub(1);
                }
                self.counters.out_of_order += 1;
                return;
            }
            Verdict::Fresh { gap } => self.counters.lost += gap,
        }
        if self.newest_stamp_ns.is_some_and(|t| msg.t_send_ns() <= t) {
            self.counters.out_of_order += 1;
            return;
        }
        self.newest_stamp_ns = Some(msg.t_send_ns());
        if self.impairment.loss_rate > 0.0 && self.rng.next_unit() < self.impairment.loss_rate {
            self.counters.dropped_by_emulation += 1;
            return;
        }
        match &mut self.mode {
            Mode::Paper(line) => {
                if line.push(msg.t_send_ns(), msg).is_err() {
                    // Unreachable: stamps were checked to increase above.
                    self.counters.out_of_order += 1;
                }
            }
            Mode::PerSample { in_flight, .. } => {
                let base = self.schedule.delay_ns(msg.t_send_ns() - self.epoch_ns);
                let jitter = self.rng.next_symmetric(self.impairment.jitter_max_ns);
                let delay = base.saturating_add(jitter).max(0);
                let entry = InFlight {
                    visible_at_ns: msg.t_send_ns().saturating_add(delay),
                    msg,
                };
                if in_flight.is_full() {
                    in_flight.pop_front();
                    self.counters.overflows += 1;
                }
                // Cannot fail: a slot was freed above.
                let _ = in_flight.push_back(entry);
            }
        }
    }

    /// The delayed view at CLOCK_MONOTONIC `now_ns`: `q(t - T(t))` without jitter, the
    /// newest visible sample with jitter; `initial` before the first one.
    pub fn output_at(&mut self, now_ns: i64) -> M {
        match &mut self.mode {
            Mode::Paper(line) => {
                let delay = self.schedule.delay_ns(now_ns - self.epoch_ns);
                line.sample_at(now_ns.saturating_sub(delay))
            }
            Mode::PerSample { in_flight, current } => {
                // The newest visible sample; everything sent before it is now obsolete.
                // In send order, so the scan stops at the first sample sent too recently
                // to have arrived even with the smallest delay.
                let sent_by_ns = now_ns.saturating_sub(self.min_delay_ns);
                let newest_visible = in_flight
                    .iter()
                    .take_while(|f| f.msg.t_send_ns() <= sent_by_ns)
                    .enumerate()
                    .filter(|(_, f)| f.visible_at_ns <= now_ns)
                    .map(|(i, _)| i)
                    .last();
                if let Some(index) = newest_visible {
                    for _ in 0..index {
                        if let Some(older) = in_flight.pop_front()
                            && older.visible_at_ns > now_ns
                        {
                            self.counters.overtaken += 1;
                        }
                    }
                    if let Some(delivered) = in_flight.pop_front() {
                        *current = Some(delivered.msg);
                    }
                }
                current.unwrap_or(self.initial)
            }
        }
    }

    /// `T(t)` at CLOCK_MONOTONIC `now_ns`, ns (without jitter).
    pub fn delay_ns_at(&self, now_ns: i64) -> i64 {
        self.schedule.delay_ns(now_ns - self.epoch_ns)
    }

    /// The counts so far.
    pub fn counters(&self) -> LinkCounters {
        let mut c = self.counters;
        if let Mode::Paper(line) = &self.mode {
            c.overflows += line.overflows();
        }
        c
    }
}
