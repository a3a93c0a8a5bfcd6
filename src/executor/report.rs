//! What a finished run measured: [`ExecutorReport`].

use super::{CycleHistogram, Escalation, RtStatus};

/// Why the loop ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StopReason {
    /// `ExecutorConfig::cycles` cycles ran.
    CycleLimit,
    /// The grid reached `ExecutorConfig::duration`.
    Duration,
    /// The step returned [`CycleControl::Stop`](super::CycleControl::Stop).
    StepStopped,
    /// The executor's stop flag was set ([`Executor::stop_flag`](super::Executor::stop_flag)).
    StopFlag,
    /// SIGINT or SIGTERM (see [`shutdown`](super::shutdown)).
    Signal,
}

/// The statistics of one run, complete also when it was interrupted.
#[derive(Debug, Clone)]
pub struct ExecutorReport {
    /// The configured rate.
    pub rate_hz: u32,
    /// The period, ns.
    pub period_ns: i64,
    /// `CLOCK_MONOTONIC` of the first deadline; deadline of slot k = `start_ns + k * period_ns`.
    pub start_ns: i64,
    /// `CLOCK_MONOTONIC` when the loop ended.
    pub end_ns: i64,
    /// Executed cycles.
    pub cycles: u64,
    /// Cycles that finished after the next deadline.
    pub overruns: u64,
    /// Periods skipped after overruns (= missed deadlines); `cycles + skipped_periods`
    /// is the number of grid slots covered.
    pub skipped_periods: u64,
    /// Wake-up lateness, `now - deadline`, per cycle, ns.
    pub wakeup: CycleHistogram,
    /// Step compute time per cycle, ns.
    pub compute: CycleHistogram,
    /// Time between consecutive wake-ups, ns (one sample fewer than cycles).
    pub period: CycleHistogram,
    /// Telemetry items dropped because the queue was full.
    pub telemetry_lost: u64,
    /// Executor events (overrun notices) dropped because their queue was full.
    pub events_lost: u64,
    /// What the real-time setup was granted.
    pub rt: RtStatus,
    /// The overrun policy's escalation, if it happened (the loop went on after it).
    pub escalation: Option<Escalation>,
    /// Why the loop ended.
    pub stop: StopReason,
}

impl ExecutorReport {
    /// Samples clamped in all three histograms (0 means no value was out of range).
    pub fn clamped_samples(&self) -> u64 {
        [&self.wakeup, &self.compute, &self.period]
            .iter()
            .map(|h| h.clamped_high() + h.clamped_low())
            .sum()
    }

    /// Wall time from the first deadline to the end of the loop, seconds.
    pub fn elapsed_s(&self) -> f64 {
        (self.end_ns - self.start_ns).max(0) as f64 / 1e9
    }

    /// The escalation, if the run had one.
    pub fn escalation(&self) -> Option<Escalation> {
        self.escalation
    }
}
