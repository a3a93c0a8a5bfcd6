//! The periodic loop itself, exactly as cyclictest times it, and the per-cycle types a
//! step sees.
//!
//! The first deadline is one period after the thread is ready; deadline k is
//! `start_ns + k * period_ns` (slot k). Each cycle sleeps to its absolute deadline, reads
//! the clock (lateness = now - deadline), runs the step, reads the clock again (compute
//! time), and advances the deadline by one period. If the step ended after that next
//! deadline, the cycle *overran*: every period whose deadline has passed is skipped
//! whole and counted, so the loop lands back on the original grid without a burst of
//! catch-up cycles and without drift. The last slot of a duration-limited run is never
//! skipped: it always runs, late if need be.

use std::sync::atomic::{AtomicBool, Ordering};

use super::overrun::LeakyBucket;
use super::{CycleHistogram, Escalation, StopReason, TelemetryProducer, clock, shutdown};

/// What a step knows about the current cycle.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CycleInfo {
    /// 0-based count of executed cycles.
    pub cycle: u64,
    /// Grid slot: `deadline_ns == start_ns + slot * period_ns`. Jumps by `1 + skipped`
    /// after an overrun.
    pub slot: u64,
    /// The first deadline of the run, ns.
    pub start_ns: i64,
    /// The period, ns.
    pub period_ns: i64,
    /// This cycle's deadline (the wake-up time asked for), `CLOCK_MONOTONIC` ns.
    pub deadline_ns: i64,
    /// When the thread actually woke, `CLOCK_MONOTONIC` ns.
    pub now_ns: i64,
    /// The overrun policy's escalation, once it happened (then on every later cycle):
    /// the step must keep the system in its safe state.
    pub escalated: Option<Escalation>,
}

impl CycleInfo {
    /// Wake-up lateness of this cycle, `now_ns - deadline_ns`.
    pub fn lateness_ns(&self) -> i64 {
        self.now_ns - self.deadline_ns
    }
}

/// What the step wants after this cycle.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CycleControl {
    /// Run the next cycle.
    Continue,
    /// End the run after this cycle.
    Stop,
}

/// A notice from the real-time thread to the monitor thread.
#[derive(Debug, Clone, Copy)]
pub(crate) enum ExecutorEvent {
    Overrun {
        cycle: u64,
        lateness_ns: i64,
        compute_ns: i64,
        missed: u64,
    },
    Escalated(Escalation),
}

/// Everything the loop needs, prepared (allocated, touched) before it starts.
pub(crate) struct CycleLoop<'a, 'q> {
    pub period_ns: i64,
    pub cycle_limit: Option<u64>,
    pub slot_limit: Option<u64>,
    pub start_ns: Option<i64>,
    pub wakeup: &'a mut CycleHistogram,
    pub compute: &'a mut CycleHistogram,
    pub period: &'a mut CycleHistogram,
    pub events: &'a mut TelemetryProducer<'q, ExecutorEvent>,
    pub bucket: Option<LeakyBucket>,
    pub safe_state: Option<&'a mut (dyn FnMut(&Escalation) + Send)>,
    pub stop: &'a AtomicBool,
}

/// What the loop counted.
#[derive(Debug, Clone, Copy)]
pub(crate) struct LoopOutcome {
    pub start_ns: i64,
    pub end_ns: i64,
    pub cycles: u64,
    pub overruns: u64,
    pub skipped_periods: u64,
    pub escalation: Option<Escalation>,
    pub stop: StopReason,
}

impl CycleLoop<'_, '_> {
    /// Runs cycles until a limit, a stop request or the step's `Stop`. An escalation calls
    /// the safe-state handler once and is handed to every later step
    /// ([`CycleInfo::escalated`]). Allocates nothing; the only system call is the sleep.
    pub(crate) fn run(mut self, step: &mut dyn FnMut(&CycleInfo) -> CycleControl) -> LoopOutcome {
        let period_ns = self.period_ns;
        let start_ns = self.start_ns.unwrap_or_else(|| clock::now_ns() + period_ns);
        let mut deadline_ns = start_ns;
        let mut slot = 0u64;
        let mut cycles = 0u64;
        let mut overruns = 0u64;
        let mut skipped_periods = 0u64;
        let mut previous_wake_ns: Option<i64> = None;
        let mut escalated: Option<Escalation> = None;

        let stop = loop {
            if self.stop.load(Ordering::Relaxed) {
                break StopReason::StopFlag;
            }
            if shutdown::requested() {
                break StopReason::Signal;
            }
            if self.cycle_limit.is_some_and(|limit| cycles >= limit) {
                break StopReason::CycleLimit;
            }
            if self.slot_limit.is_some_and(|limit| slot >= limit) {
                break StopReason::Duration;
            }

            clock::sleep_until_ns(deadline_ns);
            let now_ns = clock::now_ns();
            self.wakeup.record(now_ns - deadline_ns);
            if let Some(previous) = previous_wake_ns {
                self.period.record(now_ns - previous);
            }
            previous_wake_ns = Some(now_ns);

            let info = CycleInfo {
                cycle: cycles,
                slot,
                start_ns,
                period_ns,
                deadline_ns,
                now_ns,
                escalated,
            };
            let control = step(&info);
            let end_ns = clock::now_ns();
            self.compute.record(end_ns - now_ns);
            cycles += 1;

            slot += 1;
            deadline_ns += period_ns;
            let mut missed = 0;
            if end_ns > deadline_ns {
                // Skip every period whose deadline has already passed: 1 if we are inside
                // the next period, 2 if inside the one after, ...
                missed = ((end_ns - deadline_ns) / period_ns + 1) as u64;
                // Periods past the end of a duration-limited run are not the run's: an
                // overrun of the last cycle ends it, it does not skip beyond it. And the
                // last slot is never skipped: a skip that would reach it stops one short,
                // so the run's final cycle runs (late), and a step that catches up on
                // missed ticks (the plant's integration) does so to the end.
                if let Some(limit) = self.slot_limit {
                    let last = limit.saturating_sub(1);
                    missed = if slot <= last {
                        missed.min(last - slot)
                    } else {
                        0
                    };
                }
                slot += missed;
                deadline_ns += missed as i64 * period_ns;
                overruns += 1;
                skipped_periods += missed;
                // A full event queue is counted by the producer; the overrun itself is
                // still in `overruns`.
                let _ = self.events.push(ExecutorEvent::Overrun {
                    cycle: info.cycle,
                    lateness_ns: info.lateness_ns(),
                    compute_ns: end_ns - now_ns,
                    missed,
                });
            }
            if escalated.is_none()
                && let Some(bucket) = self.bucket.as_mut()
                && bucket.on_cycle(missed)
            {
                let escalation = Escalation {
                    cycle: info.cycle,
                    slot: info.slot,
                    now_ns: end_ns,
                    missed_total: skipped_periods,
                };
                if let Some(handler) = self.safe_state.as_mut() {
                    handler(&escalation);
                }
                let _ = self.events.push(ExecutorEvent::Escalated(escalation));
                escalated = Some(escalation);
            }
            if control == CycleControl::Stop {
                break StopReason::StepStopped;
            }
        };

        LoopOutcome {
            start_ns,
            end_ns: clock::now_ns(),
            cycles,
            overruns,
            skipped_periods,
            escalation: escalated,
            stop,
        }
    }
}
