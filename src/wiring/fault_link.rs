//! The master link with the scenario's `[faults]` applied: the one implementation that
//! `teleop sim` (between its master and its pipeline) and the master process (before its
//! iceoryx2 publisher) use.
//!
//! Per sample, in this order: one draw for the loss (so that the losses do not depend on
//! the other faults), the stall window (nothing sent), the NaN and out-of-range ticks
//! (written into the first joint's position), then the transport delay (a sample sent
//! in a delay spike is released after the spike's delay). A FIFO: a late sample holds
//! back what is sent after it. Fixed capacity, allocated once; a sample that does not fit
//! is not sent (and counted).

use plant_sim::Xoshiro256StarStar;
use rt_core::MasterSample;
use rt_core::pipeline::MasterArrival;
use shm_bridge::MasterCommand;

use crate::scenario::{FaultSettings, OUT_OF_RANGE_Q_RAD};

/// Samples the link holds at most (16 384: 4 s of delay spike at 4 kHz).
pub const FAULT_LINK_CAPACITY: usize = 16_384;

/// A sample the link can corrupt: its first joint's position.
pub trait LinkSample: Copy {
    /// The first joint's position.
    fn q0_mut(&mut self) -> &mut f64;
}

impl<const N: usize> LinkSample for MasterSample<N> {
    fn q0_mut(&mut self) -> &mut f64 {
        &mut self.q[0]
    }
}

impl<const N: usize> LinkSample for MasterArrival<N> {
    fn q0_mut(&mut self) -> &mut f64 {
        &mut self.sample.q[0]
    }
}

impl<const N: usize> LinkSample for MasterCommand<N> {
    fn q0_mut(&mut self) -> &mut f64 {
        &mut self.q[0]
    }
}

/// What became of an offered sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Offered {
    /// Lost, in a stall, or the link was full.
    NotSent,
    /// Queued; `q0` is its first joint's position after the faults.
    Queued {
        /// The first joint's position as sent.
        q0: f64,
    },
}

/// The faulty master link (see the module docs).
pub struct FaultLink<S> {
    faults: FaultSettings,
    rng: Xoshiro256StarStar,
    queue: Box<heapless::Deque<(i64, S), FAULT_LINK_CAPACITY>>,
    last_release_ns: i64,
    /// Samples not sent: lost, stalled, or the link full.
    pub not_sent: u64,
    /// Samples the scenario's faults corrupted (NaN or out of range).
    pub corrupted: u64,
}

impl<S: LinkSample> FaultLink<S> {
    /// A link with `faults` (none: a perfect link).
    pub fn new(faults: Option<&FaultSettings>) -> Self {
        let faults = faults.cloned().unwrap_or_default();
        Self {
            rng: Xoshiro256StarStar::seed_from_u64(faults.seed),
            faults,
            queue: Box::default(),
            last_release_ns: i64::MIN,
            not_sent: 0,
            corrupted: 0,
        }
    }

    /// Sends the sample of tick `k` (scenario time `t_ns`) at `now_ns` on the link's clock.
    pub fn send(&mut self, k: u64, t_ns: i64, now_ns: i64, mut sample: S) -> Offered {
        let f = &self.faults;
        let lost = f.master_loss_rate > 0.0 && self.rng.next_f64() < f.master_loss_rate;
        if lost || f.master_stall.is_some_and(|w| w.contains(t_ns)) {
            self.not_sent += 1;
            return Offered::NotSent;
        }
        if f.nan_master_ticks.binary_search(&k).is_ok() {
            *sample.q0_mut() = f64::NAN;
            self.corrupted += 1;
        }
        if f.out_of_range_master_ticks.binary_search(&k).is_ok() {
            *sample.q0_mut() = OUT_OF_RANGE_Q_RAD;
            self.corrupted += 1;
        }
        let q0 = *sample.q0_mut();
        // A sample on time is released at once (the receiver's delay line emulates
        // T(t)); one in a spike after the spike's own delay, which may be longer.
        let transport_ns = match f.delay_spike {
            Some((w, delay_ns)) if w.contains(t_ns) => delay_ns,
            _ => 0,
        };
        let release_ns = (now_ns + transport_ns).max(self.last_release_ns);
        self.last_release_ns = release_ns;
        if self.queue.push_back((release_ns, sample)).is_err() {
            self.not_sent += 1;
            return Offered::NotSent;
        }
        Offered::Queued { q0 }
    }

    /// The next sample released by `now_ns`, oldest first.
    pub fn receive(&mut self, now_ns: i64) -> Option<S> {
        match self.queue.front() {
            Some((release_ns, _)) if *release_ns <= now_ns => {
                self.queue.pop_front().map(|(_, s)| s)
            }
            _ => None,
        }
    }
}
