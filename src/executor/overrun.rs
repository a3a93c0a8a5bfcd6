//! What the executor does when a cycle misses its deadline.
//!
//! A cycle *overruns* when it finishes after the next deadline. The executor then skips
//! every period whose deadline has already passed (no burst of catch-up cycles) and
//! counts each skipped period as one *missed deadline*. The [`OverrunPolicy`] decides
//! what happens next:
//!
//! - [`OverrunPolicy::Warn`]: keep running; a non-real-time thread prints a summary line at
//!   most once per `interval` (the real-time thread only enqueues an event).
//! - [`OverrunPolicy::Escalate`]: a leaky bucket of missed deadlines, as OROCOS and
//!   ros2_control watchdogs do it: each missed deadline pours `window_cycles` units in,
//!   each cycle drains `max_misses` units, and when the level exceeds
//!   `max_misses * window_cycles` the executor calls the safe-state handler (on the
//!   real-time thread, at once) and stops. A burst of more than `max_misses` misses
//!   escalates immediately; a sustained miss rate above `max_misses / window_cycles`
//!   escalates eventually; occasional misses below that rate never do. (A leaky bucket
//!   is a rate limit, so misses spread evenly over a window may add up to slightly more
//!   than `max_misses` without escalating.)
//!
//! ```
//! use std::time::Duration;
//! use teleop::executor::OverrunPolicy;
//!
//! let warn = OverrunPolicy::Warn { interval: Duration::from_secs(1) };
//! let strict = OverrunPolicy::Escalate { max_misses: 3, window_cycles: 1000 };
//! assert_ne!(warn, strict);
//! ```

use std::time::Duration;

/// How to react to missed deadlines. See the [module docs](self).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OverrunPolicy {
    /// Count, keep running, and print at most one warning line per `interval`.
    Warn {
        /// Minimum time between two warning lines.
        interval: Duration,
    },
    /// Warn as above, and put the system into its safe state when more than `max_misses`
    /// deadlines are missed within about `window_cycles` cycles: the safe-state handler
    /// runs once and every later cycle is told ([`CycleInfo::escalated`](super::CycleInfo::escalated)).
    Escalate {
        /// Misses tolerated per window (>= 1).
        max_misses: u32,
        /// Window length in cycles (>= 1).
        window_cycles: u32,
    },
}

impl Default for OverrunPolicy {
    fn default() -> Self {
        Self::Warn {
            interval: Duration::from_secs(1),
        }
    }
}

/// Why and when the executor escalated to the safe state; handed to the safe-state
/// handler and kept in the report.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Escalation {
    /// Index of the cycle whose overrun tipped the bucket (0-based, executed cycles).
    pub cycle: u64,
    /// Grid slot of that cycle: its deadline was `start_ns + slot * period_ns`.
    pub slot: u64,
    /// `CLOCK_MONOTONIC` when the overrun was detected, ns.
    pub now_ns: i64,
    /// Deadlines missed since the start of the run.
    pub missed_total: u64,
}

/// The leaky bucket of [`OverrunPolicy::Escalate`]. Pure arithmetic, no clock.
#[derive(Debug, Clone, Copy)]
pub(crate) struct LeakyBucket {
    level: u64,
    per_miss: u64,
    per_cycle: u64,
    limit: u64,
}

impl LeakyBucket {
    pub(crate) fn new(max_misses: u32, window_cycles: u32) -> Self {
        Self {
            level: 0,
            per_miss: u64::from(window_cycles),
            per_cycle: u64::from(max_misses),
            limit: u64::from(max_misses) * u64::from(window_cycles),
        }
    }

    /// Accounts one executed cycle that missed `missed` deadlines; true = escalate.
    pub(crate) fn on_cycle(&mut self, missed: u64) -> bool {
        self.level = self
            .level
            .saturating_sub(self.per_cycle)
            .saturating_add(missed.saturating_mul(self.per_miss));
        self.level > self.limit
    }
}

/// Rate limiter for warning lines (used on the non-real-time monitor thread).
#[derive(Debug, Clone, Copy)]
pub(crate) struct WarnThrottle {
    interval_ns: i64,
    last_ns: Option<i64>,
}

impl WarnThrottle {
    pub(crate) fn new(interval: Duration) -> Self {
        Self {
            interval_ns: i64::try_from(interval.as_nanos()).unwrap_or(i64::MAX),
            last_ns: None,
        }
    }

    /// True if a line may be printed at `now_ns` (and records that it was).
    pub(crate) fn may_print(&mut self, now_ns: i64) -> bool {
        match self.last_ns {
            Some(last) if now_ns - last < self.interval_ns => false,
            _ => {
                self.last_ns = Some(now_ns);
                true
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_burst_of_more_than_max_misses_escalates_at_once() {
        let mut b = LeakyBucket::new(3, 100);
        assert!(!b.on_cycle(3));
        let mut b = LeakyBucket::new(3, 100);
        assert!(b.on_cycle(4));
    }

    #[test]
    fn four_misses_ten_cycles_apart_escalate_with_max_three() {
        let mut b = LeakyBucket::new(3, 100);
        let mut escalated_at = None;
        for cycle in 0..100 {
            let missed = u64::from(cycle % 10 == 0);
            if b.on_cycle(missed) {
                escalated_at = Some(cycle);
                break;
            }
        }
        assert_eq!(escalated_at, Some(30));
    }

    #[test]
    fn a_miss_rate_below_the_limit_never_escalates() {
        let mut b = LeakyBucket::new(3, 100);
        for cycle in 0..100_000 {
            assert!(!b.on_cycle(u64::from(cycle % 50 == 0)), "cycle {cycle}");
        }
    }

    #[test]
    fn warnings_are_throttled_to_one_per_interval() {
        let mut t = WarnThrottle::new(Duration::from_millis(10));
        assert!(t.may_print(0));
        assert!(!t.may_print(9_999_999));
        assert!(t.may_print(10_000_000));
        assert!(!t.may_print(10_000_001));
    }
}
