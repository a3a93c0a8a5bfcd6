//! The offset between the two hosts' clocks, from NTP's four timestamps (RFC 5905 §8).
//!
//! The patient sends a ping at `t1` (its clock); the console stamps its arrival `t2` and
//! its answer's departure `t3` (its clock); the patient stamps the answer's arrival `t4`.
//! Then, with `θ = console - patient`:
//!
//! - offset `θ̂ = ((t2 - t1) + (t3 - t4)) / 2`,
//! - round trip `δ = (t4 - t1) - (t3 - t2)`,
//! - and, whatever the two one-way delays are (each at least 0), `|θ - θ̂| <= δ / 2`.
//!
//! The estimate is the probe of the smallest round trip among the last [`WINDOW`] (the
//! least queued one, NTP's clock filter), and its bound grows with the probe's age at
//! [`DRIFT_PPM`] (what two free-running crystal clocks may drift apart; an assumption,
//! not a measurement) so the bound covers the time since.
//!
//! ```
//! use teleop::gateway::clock_sync::ClockSync;
//! use teleop::gateway::wire::Pong;
//! let mut sync = ClockSync::default();
//! // console = patient + 1000 ns; 300 ns out, 100 ns in, 50 ns in the console
//! assert!(sync.add(Pong { t1_ns: 0, t2_ns: 1300, t3_ns: 1350 }, 450));
//! let e = sync.estimate(450).unwrap();
//! assert_eq!((e.offset_ns, e.rtt_ns, e.uncertainty_ns), (1100, 400, 200));
//! assert!((e.offset_ns - 1000).abs() <= e.uncertainty_ns);
//! ```

/// Probes the estimate is chosen from.
pub const WINDOW: usize = 16;

/// Drift allowed between the clocks when the bound is aged, parts per million.
pub const DRIFT_PPM: i64 = 100;

/// One answered probe.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Probe {
    offset_ns: i64,
    rtt_ns: i64,
    /// Its `t4`, patient clock.
    at_ns: i64,
}

/// The best estimate now.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub struct Estimate {
    /// `console clock - patient clock`, ns.
    pub offset_ns: i64,
    /// The bound on its error now: half the probe's round trip plus the drift since, ns.
    pub uncertainty_ns: i64,
    /// The probe's round trip, ns.
    pub rtt_ns: i64,
    /// Probes answered so far.
    pub samples: u64,
}

/// The estimator: the last [`WINDOW`] probes.
#[derive(Clone, Debug, Default)]
pub struct ClockSync {
    window: [Option<Probe>; WINDOW],
    next: usize,
    samples: u64,
    /// Answers whose stamps are inconsistent (negative round trip): dropped.
    pub rejected: u64,
}

impl ClockSync {
    /// Adds the answer `pong` that arrived at `t4_ns`; `false` (and counted in
    /// `rejected`) if its stamps give a negative round trip.
    pub fn add(&mut self, pong: crate::gateway::wire::Pong, t4_ns: i64) -> bool {
        let rtt_ns = (t4_ns - pong.t1_ns) - (pong.t3_ns - pong.t2_ns);
        if rtt_ns < 0 || pong.t3_ns < pong.t2_ns {
            self.rejected += 1;
            return false;
        }
        let offset_ns = ((pong.t2_ns - pong.t1_ns) + (pong.t3_ns - t4_ns)) / 2;
        self.window[self.next] = Some(Probe {
            offset_ns,
            rtt_ns,
            at_ns: t4_ns,
        });
        self.next = (self.next + 1) % WINDOW;
        self.samples += 1;
        true
    }

    /// The estimate at `now_ns` (patient clock), `None` before the first answer.
    pub fn estimate(&self, now_ns: i64) -> Option<Estimate> {
        let best = self.window.iter().flatten().min_by_key(|p| p.rtt_ns)?;
        let age = (now_ns - best.at_ns).max(0);
        Some(Estimate {
            offset_ns: best.offset_ns,
            uncertainty_ns: best.rtt_ns / 2 + age / 1_000_000 * DRIFT_PPM,
            rtt_ns: best.rtt_ns,
            samples: self.samples,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gateway::wire::Pong;

    /// A probe through one-way delays `out` and `back` with `theta = console - patient`.
    fn probe(t1: i64, theta: i64, out: i64, back: i64) -> (Pong, i64) {
        let t2 = t1 + out + theta;
        let t3 = t2 + 10;
        (
            Pong {
                t1_ns: t1,
                t2_ns: t2,
                t3_ns: t3,
            },
            t3 - theta + back,
        )
    }

    #[test]
    fn the_bound_holds_for_any_split_and_the_least_queued_probe_wins() {
        let theta = -123_456_789;
        let mut sync = ClockSync::default();
        for (i, (out, back)) in [
            (5_000, 90_000),
            (70_000, 1_000),
            (400, 600),
            (30_000, 30_000),
        ]
        .into_iter()
        .enumerate()
        {
            let (pong, t4) = probe(i as i64 * 1_000_000, theta, out, back);
            assert!(sync.add(pong, t4));
            let e = sync.estimate(t4).unwrap();
            assert!((e.offset_ns - theta).abs() <= e.uncertainty_ns, "{e:?}");
        }
        let e = sync.estimate(4_000_000).unwrap();
        assert_eq!(e.rtt_ns, 1_000);
        assert_eq!(e.samples, 4);
        // Aged by 1 s at 100 ppm: 100 us more.
        let later = sync.estimate(2_000_000 + 1_010 + 1_000_000_000).unwrap();
        assert_eq!(later.uncertainty_ns, 500 + 100_000);
    }

    #[test]
    fn inconsistent_stamps_are_dropped() {
        let mut sync = ClockSync::default();
        assert!(!sync.add(
            Pong {
                t1_ns: 100,
                t2_ns: 0,
                t3_ns: 500
            },
            200
        ));
        assert_eq!((sync.rejected, sync.estimate(0)), (1, None));
    }
}

/// How fast the offset a gateway maps stamps with may follow a new estimate: by at most
/// 1 / `SLEW_DIVISOR` of the time between the stamps it maps (5 %).
pub const SLEW_DIVISOR: i64 = 20;

/// The offset a gateway maps one stream's stamps with: the estimate, slewed.
///
/// Each new probe can move the estimate by up to its uncertainty (about 100 µs on a loaded
/// machine), more than the 250 µs between two samples at 4 kHz is safe from: mapped
/// through a stepping offset, a stamp could come out earlier than the one before, which
/// the receiver's guard rejects as a timestamp going backwards. So the offset applied
/// moves toward the estimate by at most [`SLEW_DIVISOR`]`^-1` of the wire time since the
/// last stamp (as NTP slews a clock instead of stepping it): mapped stamps keep the
/// order, and at least 95 % of the spacing, of the wire stamps, and a 100 µs correction is
/// taken up within 2 ms of stamps. The first stamp takes the estimate as it is (it was
/// agreed before tick 0).
///
/// ```
/// use teleop::gateway::clock_sync::OffsetSlew;
/// let mut s = OffsetSlew::default();
/// assert_eq!(s.offset_for(1_000_000, 500), 500);
/// // The estimate steps by 300 µs; 250 µs later the applied offset moves 12.5 µs.
/// assert_eq!(s.offset_for(1_250_000, 300_500), 13_000);
/// // A stamp that is not later than the last one moves nothing.
/// assert_eq!(s.offset_for(1_250_000, 300_500), 13_000);
/// ```
#[derive(Clone, Copy, Debug, Default)]
pub struct OffsetSlew {
    /// The applied offset and the wire stamp it was applied to.
    last: Option<(i64, i64)>,
}

impl OffsetSlew {
    /// The offset to map the wire stamp `wire_ns` with, given the estimate `target_ns`.
    pub fn offset_for(&mut self, wire_ns: i64, target_ns: i64) -> i64 {
        let applied = match self.last {
            None => target_ns,
            Some((offset, last_wire)) => {
                let step = (wire_ns.saturating_sub(last_wire)).max(0) / SLEW_DIVISOR;
                offset + (target_ns - offset).clamp(-step, step)
            }
        };
        if self.last.is_none_or(|(_, w)| wire_ns > w) {
            self.last = Some((applied, wire_ns));
        }
        applied
    }
}

#[cfg(test)]
mod slew_tests {
    use super::*;

    #[test]
    fn mapped_stamps_keep_their_order_whatever_the_estimate_does() {
        let mut s = OffsetSlew::default();
        let mut last_mapped = None;
        // 4 kHz stamps; the estimate jumps by +-400 µs every 7 samples.
        for k in 0..10_000_i64 {
            let wire = k * 250_000;
            let target = if (k / 7) % 2 == 0 { 400_000 } else { -400_000 };
            let mapped = wire - s.offset_for(wire, target);
            if let Some(last) = last_mapped {
                assert!(
                    mapped - last >= 250_000 * 19 / 20,
                    "k {k}: {last} then {mapped}"
                );
            }
            last_mapped = Some(mapped);
        }
    }

    #[test]
    fn a_steady_estimate_is_reached() {
        let mut s = OffsetSlew::default();
        s.offset_for(0, 0);
        let mut applied = 0;
        for k in 1..=100_i64 {
            applied = s.offset_for(k * 250_000, 100_000);
        }
        assert_eq!(applied, 100_000, "8 samples (2 ms) suffice for 100 µs");
    }
}
