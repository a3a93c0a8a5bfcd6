//! Following-error supervision: the measured arm must stay near its reference.
//!
//! A servo drive faults when its following error stays beyond a window for longer than a
//! time-out (CiA 402: the following error window 0x6065 and its time-out 0x6066); so does
//! this monitor, per joint, on the tracking error `e = q_s - q_ref` of every **measured**
//! state (the pipeline gives it a tick whose fresh plant state is stamped at most one
//! period before the tick). A blind tick (no fresh state, the state predicted by the
//! model) or a stale state (a plant catching up after its own stall: the arm of then
//! against the reference of now) neither starts nor ends an excursion.
//!
//! [`FollowingErrorMonitor::update`] trips, once and latched, at the first measured tick
//! at which some joint's `|e|` has been above its window for at least `time_ns` (measured
//! from the first measured tick above it; any measured tick back inside the window ends
//! the excursion). It also keeps, per joint, the largest measured `|e|` and when it was
//! seen, tripped or not: how close the run came.
//!
//! ```
//! use rt_core::safety::{FollowingErrorConfig, FollowingErrorMonitor};
//! use rt_core::Vector;
//! let config = FollowingErrorConfig { window_rad: Vector::<2>::new(0.02, 0.02), time_ns: 3 };
//! let mut fe = FollowingErrorMonitor::new(config).expect("valid config");
//! assert!(fe.update(0, &Vector::<2>::new(0.01, 0.0)).is_none());
//! assert!(fe.update(1, &Vector::<2>::new(0.0, -0.05)).is_none()); // above since t = 1
//! assert!(fe.update(2, &Vector::<2>::new(0.0, -0.05)).is_none());
//! let trip = fe.update(4, &Vector::<2>::new(0.0, -0.06)).expect("3 ns above the window");
//! assert_eq!((trip.joint, trip.t_ns, trip.since_ns), (1, 4, 1));
//! assert_eq!(fe.max_abs_rad()[1], 0.06);
//! ```

use crate::Vector;
use crate::safety::SafetyConfigError;

/// The window and the time-out.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FollowingErrorConfig<const N: usize> {
    /// Per joint, the largest `|e|` allowed for longer than `time_ns`, rad (`> 0`;
    /// `+inf` disables the joint).
    pub window_rad: Vector<N>,
    /// How long `|e|` may stay above the window, ns (`>= 0`; 0 trips on the first
    /// measured tick above it).
    pub time_ns: i64,
}

impl<const N: usize> FollowingErrorConfig<N> {
    /// No supervision (every window `+inf`); the maxima are still kept.
    pub fn off() -> Self {
        Self {
            window_rad: Vector::repeat(f64::INFINITY),
            time_ns: 0,
        }
    }

    /// Checks every field's range.
    pub fn validate(&self) -> Result<(), SafetyConfigError> {
        for (j, w) in self.window_rad.iter().enumerate() {
            if w.is_nan() || *w <= 0.0 {
                return Err(SafetyConfigError::joint(
                    "following_error_rad",
                    j,
                    *w,
                    "> 0 rad (inf: unchecked)",
                ));
            }
        }
        if self.time_ns < 0 {
            return Err(SafetyConfigError::new(
                "following_error_ns",
                self.time_ns as f64,
                ">= 0 ns",
            ));
        }
        Ok(())
    }
}

/// The trip: which joint, how far, when, and since when it was above the window.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FollowingErrorTrip {
    /// The joint (0-based); the one furthest beyond its window if several trip at once.
    pub joint: usize,
    /// Its `|e|` at the trip, rad.
    pub error_rad: f64,
    /// Its window, rad.
    pub window_rad: f64,
    /// The tick time of the trip, ns.
    pub t_ns: i64,
    /// The first measured tick of the excursion, ns.
    pub since_ns: i64,
}

/// The monitor for `N` joints.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FollowingErrorMonitor<const N: usize> {
    config: FollowingErrorConfig<N>,
    /// Per joint, the first measured tick of the current excursion.
    above_since_ns: [Option<i64>; N],
    max_abs_rad: Vector<N>,
    max_at_ns: [i64; N],
    trip: Option<FollowingErrorTrip>,
}

impl<const N: usize> FollowingErrorMonitor<N> {
    /// A monitor with no excursion and no maximum yet.
    pub fn new(config: FollowingErrorConfig<N>) -> Result<Self, SafetyConfigError> {
        config.validate()?;
        Ok(Self {
            config,
            above_since_ns: [None; N],
            max_abs_rad: Vector::zeros(),
            max_at_ns: [0; N],
            trip: None,
        })
    }

    /// One measured tick at `t_ns` with the tracking error `e`: the trip on the tick it
    /// happens (once; [`trip`](Self::trip) keeps it). A non-finite `e_j` counts as beyond
    /// any window and is not a maximum.
    pub fn update(&mut self, t_ns: i64, e: &Vector<N>) -> Option<FollowingErrorTrip> {
        let mut worst: Option<(f64, FollowingErrorTrip)> = None;
        for j in 0..N {
            let abs = e[j].abs();
            if abs > self.max_abs_rad[j] {
                self.max_abs_rad[j] = abs;
                self.max_at_ns[j] = t_ns;
            }
            let window = self.config.window_rad[j];
            // NaN is beyond any window, and the furthest beyond.
            if abs.is_nan() || abs > window {
                let since = *self.above_since_ns[j].get_or_insert(t_ns);
                let beyond = t_ns.saturating_sub(since) >= self.config.time_ns;
                let ratio = if abs.is_nan() {
                    f64::INFINITY
                } else {
                    abs / window
                };
                if beyond && worst.is_none_or(|(r, _)| ratio > r) {
                    let trip = FollowingErrorTrip {
                        joint: j,
                        error_rad: abs,
                        window_rad: window,
                        t_ns,
                        since_ns: since,
                    };
                    worst = Some((ratio, trip));
                }
            } else {
                self.above_since_ns[j] = None;
            }
        }
        match (self.trip, worst) {
            (None, Some((_, t))) => {
                self.trip = Some(t);
                Some(t)
            }
            _ => None,
        }
    }

    /// The trip, if it happened (latched).
    pub fn trip(&self) -> Option<FollowingErrorTrip> {
        self.trip
    }

    /// Per joint, the largest measured `|e|` so far, rad.
    pub fn max_abs_rad(&self) -> &Vector<N> {
        &self.max_abs_rad
    }

    /// Per joint, the tick time of that maximum, ns (0 before any).
    pub fn max_at_ns(&self) -> &[i64; N] {
        &self.max_at_ns
    }

    /// The configuration.
    pub fn config(&self) -> &FollowingErrorConfig<N> {
        &self.config
    }
}
