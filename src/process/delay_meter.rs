//! The delay `T(t)` the controller tracked under, measured (`[delay] kind = "network"`).
//!
//! With no emulated delay the pipeline's reference at tick `k` is the newest master
//! sample that has arrived stamped at or before the tick. At each cycle the meter takes
//! that sample's send stamp, already in this host's CLOCK_MONOTONIC (a gateway maps a
//! remote stamp through the clock offset on the way in), and records
//! `T(t) = now - t_send` into a histogram: the age of the master's position the slave is
//! tracking, network and relaying included, when the law uses it.
//!
//! Allocation-free after [`DelayMeter::new`]: a fixed ring of the last accepted samples'
//! stamps and a preallocated HdrHistogram.

use heapless::Deque;

use crate::executor::CycleHistogram;

/// Accepted samples whose stamps are kept: a cycle looks back past samples stamped after
/// its tick, which exist only when it runs more than a period late.
const RING: usize = 16;

/// The largest `T(t)` recorded exactly, ns; larger ones are clamped and counted.
const MAX_DELAY_NS: u64 = 60_000_000_000;

/// The measured delay of a run.
pub struct DelayMeter {
    /// `(tick, t_send_ns)` of the newest accepted master samples, oldest first.
    stamps: Deque<(u64, i64), RING>,
    hist: CycleHistogram,
}

impl DelayMeter {
    /// An empty meter.
    pub fn new() -> Result<Self, String> {
        Ok(Self {
            stamps: Deque::new(),
            hist: CycleHistogram::new(MAX_DELAY_NS).map_err(|e| e.to_string())?,
        })
    }

    /// The pipeline accepted the master sample of tick `seq`, sent at `t_send_ns`.
    pub fn accepted(&mut self, seq: u64, t_send_ns: i64) {
        if self.stamps.is_full() {
            self.stamps.pop_front();
        }
        // Accepted samples come in increasing `seq` (the controller drops older ones).
        let _ = self.stamps.push_back((seq, t_send_ns));
    }

    /// Cycle `k` used the newest sample stamped at or before its tick; records its age at
    /// `now_ns`. Nothing before the first sample.
    pub fn at_step(&mut self, k: u64, now_ns: i64) {
        if let Some(&(_, t_send)) = self.stamps.iter().rev().find(|(seq, _)| *seq <= k) {
            self.hist.record(now_ns - t_send);
        }
    }

    /// The histogram so far (ns).
    pub fn histogram(&self) -> &CycleHistogram {
        &self.hist
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_age_is_that_of_the_newest_sample_at_or_before_the_tick() {
        let mut m = DelayMeter::new().expect("meter");
        m.at_step(0, 5);
        assert_eq!(m.histogram().len(), 0, "nothing before the first sample");
        m.accepted(3, 1_000);
        m.accepted(4, 2_000);
        // Cycle 3 ran late and sample 4 is already in: it tracked sample 3.
        m.at_step(3, 2_500);
        m.at_step(4, 2_500);
        let s = m.histogram().summary_us();
        assert!((s.max - 1.5).abs() < 0.01, "{s:?}");
        assert!((s.min - 0.5).abs() < 0.01, "{s:?}");
    }

    #[test]
    fn the_ring_keeps_the_newest_stamps() {
        let mut m = DelayMeter::new().expect("meter");
        for seq in 0..100 {
            m.accepted(seq, seq as i64 * 1_000);
        }
        m.at_step(99, 99_000 + 700);
        let s = m.histogram().summary_us();
        assert!((s.max - 0.7).abs() < 0.01, "{s:?}");
    }
}
