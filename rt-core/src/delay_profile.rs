//! The one-way network delay `T(t)` as a function of time (Assumption 1: bounded,
//! `T_m = T_s`).
//!
//! ```
//! use rt_core::DelayProfile;
//! const S: i64 = 1_000_000_000;
//! let paper = DelayProfile::PaperPiecewise;
//! assert_eq!(paper.delay_ns(10 * S), 600_000_000);      // t <= 10 s
//! assert_eq!(paper.delay_ns(10 * S + 1), 1_000_000_000); // 10 s < t <= 15 s
//! assert_eq!(paper.max_delay_ns(), 1_200_000_000);
//! ```

use crate::CoreError;

/// How many segments a [`DelayProfile::Steps`] holds at most.
pub const MAX_DELAY_SEGMENTS: usize = 16;

/// One segment of a stepwise profile: `delay_ns` applies up to and including `until_ns`
/// (and after the previous segment's `until_ns`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct DelaySegment {
    /// End of the segment, inclusive, ns.
    pub until_ns: i64,
    /// The delay in the segment, ns, >= 0.
    pub delay_ns: i64,
}

const NS_PER_S: i64 = 1_000_000_000;

/// The experiment section's profile: 0.6 s (t <= 10 s), 1 s (10-15 s), 1.2 s (15-25 s),
/// 1 s (25-30 s), 0.6 s (t > 30 s).
const PAPER_SEGMENTS: [DelaySegment; 5] = [
    DelaySegment {
        until_ns: 10 * NS_PER_S,
        delay_ns: 600_000_000,
    },
    DelaySegment {
        until_ns: 15 * NS_PER_S,
        delay_ns: NS_PER_S,
    },
    DelaySegment {
        until_ns: 25 * NS_PER_S,
        delay_ns: 1_200_000_000,
    },
    DelaySegment {
        until_ns: 30 * NS_PER_S,
        delay_ns: NS_PER_S,
    },
    DelaySegment {
        until_ns: i64::MAX,
        delay_ns: 600_000_000,
    },
];

/// A delay `T(t)`, ns, as a function of the time `t`, ns.
// `Steps` holds its segments inline (no allocator in `no_std`); a profile is built once,
// before the loop, so its ~260 bytes are not a cost.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Debug, PartialEq)]
pub enum DelayProfile {
    /// The same delay at all times.
    Constant {
        /// The delay, ns, >= 0.
        delay_ns: i64,
    },
    /// The profile of the paper's Section IV (Fig. 2 as given in the text): 0.6 s
    /// (t <= 10 s), 1 s (10 < t <= 15), 1.2 s (15 < t <= 25), 1 s (25 < t <= 30), 0.6 s
    /// (t > 30).
    PaperPiecewise,
    /// Segments in increasing `until_ns`; the first whose `until_ns >= t` applies, the last
    /// one also after its end. Build with [`DelayProfile::steps`] to have it checked.
    Steps(heapless::Vec<DelaySegment, MAX_DELAY_SEGMENTS>),
}

impl DelayProfile {
    /// A checked stepwise profile: 1 to [`MAX_DELAY_SEGMENTS`] segments, `until_ns`
    /// strictly increasing, every `delay_ns >= 0`.
    ///
    /// ```
    /// use rt_core::{DelayProfile, DelaySegment};
    /// let p = DelayProfile::steps(&[
    ///     DelaySegment { until_ns: 100, delay_ns: 5 },
    ///     DelaySegment { until_ns: 200, delay_ns: 9 },
    /// ]).expect("valid");
    /// assert_eq!((p.delay_ns(100), p.delay_ns(101), p.delay_ns(1_000)), (5, 9, 9));
    /// assert!(DelayProfile::steps(&[]).is_err());
    /// ```
    pub fn steps(segments: &[DelaySegment]) -> Result<Self, CoreError> {
        let vec =
            heapless::Vec::from_slice(segments).map_err(|_| CoreError::DelaySegmentCount {
                count: segments.len(),
                max: MAX_DELAY_SEGMENTS,
            })?;
        let profile = Self::Steps(vec);
        profile.validate()?;
        Ok(profile)
    }

    /// Checks every delay is `>= 0` and, for `Steps`, the segment count and order.
    ///
    /// ```
    /// use rt_core::DelayProfile;
    /// assert!(DelayProfile::Constant { delay_ns: -1 }.validate().is_err());
    /// assert!(DelayProfile::PaperPiecewise.validate().is_ok());
    /// ```
    pub fn validate(&self) -> Result<(), CoreError> {
        let segments: &[DelaySegment] = match self {
            Self::Constant { delay_ns } => {
                return check_delay(*delay_ns);
            }
            Self::PaperPiecewise => &PAPER_SEGMENTS,
            Self::Steps(segments) => segments,
        };
        if segments.is_empty() {
            return Err(CoreError::DelaySegmentCount {
                count: 0,
                max: MAX_DELAY_SEGMENTS,
            });
        }
        for pair in segments.windows(2) {
            if pair[1].until_ns <= pair[0].until_ns {
                return Err(CoreError::InvalidDuration {
                    parameter: "until_ns",
                    value_ns: pair[1].until_ns,
                    allowed: "strictly greater than the previous segment's until_ns",
                });
            }
        }
        segments.iter().try_for_each(|s| check_delay(s.delay_ns))
    }

    /// `T(t)`, ns. An empty `Steps` gives 0.
    ///
    /// ```
    /// use rt_core::DelayProfile;
    /// assert_eq!(DelayProfile::Constant { delay_ns: 1_000_000_000 }.delay_ns(42), 1_000_000_000);
    /// ```
    pub fn delay_ns(&self, t_ns: i64) -> i64 {
        let segments: &[DelaySegment] = match self {
            Self::Constant { delay_ns } => return *delay_ns,
            Self::PaperPiecewise => &PAPER_SEGMENTS,
            Self::Steps(segments) => segments,
        };
        segments
            .iter()
            .find(|s| t_ns <= s.until_ns)
            .or(segments.last())
            .map_or(0, |s| s.delay_ns)
    }

    /// The largest delay the profile ever gives, ns: what a [`DelayLine`](crate::DelayLine)
    /// must be sized for.
    ///
    /// ```
    /// use rt_core::DelayProfile;
    /// assert_eq!(DelayProfile::Constant { delay_ns: 7 }.max_delay_ns(), 7);
    /// ```
    pub fn max_delay_ns(&self) -> i64 {
        let segments: &[DelaySegment] = match self {
            Self::Constant { delay_ns } => return *delay_ns,
            Self::PaperPiecewise => &PAPER_SEGMENTS,
            Self::Steps(segments) => segments,
        };
        segments.iter().map(|s| s.delay_ns).max().unwrap_or(0)
    }
}

/// How the delay `T(t)` turns the master stream into the slave's view of it.
///
/// ```
/// use rt_core::DelayModel;
/// // T steps up from 0.6 s to 1 s at t = 10 s: the paper's view jumps back by 0.4 s,
/// // the arrival view holds until the stream catches up.
/// let (t, before) = (10.1, 10.0 - 0.6);
/// assert_eq!(DelayModel::Paper.view(t - 1.0, before), t - 1.0);
/// assert_eq!(DelayModel::Arrival.view(t - 1.0, before), before);
/// ```
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum DelayModel {
    /// The paper's `q_m(t - T(t))`: the view is `t - T(t)`, which runs backwards when `T`
    /// steps up (samples already shown are shown again) and jumps forward when it steps
    /// down.
    #[default]
    Paper,
    /// A FIFO network: a sample sent at `s` arrives at `s + T`, and nothing overtakes.
    /// The view is the newest sample delivered so far, `max over t' <= t of (t' - T(t'))`:
    /// when `T` steps up it holds (nothing arrives for `ΔT`), when it steps down it jumps
    /// forward (the samples queued behind the longer delay arrive at once).
    Arrival,
}

impl DelayModel {
    /// The view time given the paper's `t - T(t)` and the previous view (any time unit;
    /// the pipeline uses ns).
    ///
    /// ```
    /// use rt_core::DelayModel;
    /// assert_eq!(DelayModel::Arrival.view(5, 7), 7);
    /// assert_eq!(DelayModel::Arrival.view(9, 7), 9);
    /// assert_eq!(DelayModel::Paper.view(5, 7), 5);
    /// ```
    pub fn view<T: PartialOrd>(self, paper_view: T, previous_view: T) -> T {
        match self {
            Self::Paper => paper_view,
            Self::Arrival if paper_view > previous_view => paper_view,
            Self::Arrival => previous_view,
        }
    }
}

fn check_delay(delay_ns: i64) -> Result<(), CoreError> {
    if delay_ns < 0 {
        Err(CoreError::InvalidDuration {
            parameter: "delay_ns",
            value_ns: delay_ns,
            allowed: ">= 0",
        })
    } else {
        Ok(())
    }
}
