//! A fixed-capacity, timestamped sample-and-hold line: the slave side's view of the
//! master, `q_m(t - T(t))` (eq. 7), out of a stream of stamped samples.
//!
//! Samples are pushed with strictly increasing `i64` nanosecond stamps (CLOCK_MONOTONIC in
//! the processes, `k * period` in the simulator). [`DelayLine::sample_at`] returns the
//! latest sample stamped at or before the query time, or the `initial` value before the
//! first one has arrived. Eviction happens only on push and keeps every sample any query
//! `t >= newest - max_delay_ns` needs; queries may move backwards in time (when the delay
//! steps up, `t - T(t)` jumps back) and are answered exactly.
//!
//! ```
//! use rt_core::DelayLine;
//! // 1 ms samples, up to 50 ms of delay.
//! let mut line = DelayLine::<f64, 64>::new(0.0, 50_000_000, 1_000_000).expect("capacity is enough");
//! assert_eq!(line.sample_at(0), 0.0); // nothing yet: the initial value
//! for k in 1..=100 {
//!     line.push(k * 1_000_000, k as f64).expect("increasing stamps");
//! }
//! assert_eq!(line.sample_at(100_000_000 - 20_000_000), 80.0);
//! assert_eq!(line.sample_at(80_500_000), 80.0); // held between samples
//! ```

use heapless::Deque;

use crate::CoreError;

/// A value with its timestamp, ns.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stamped<T> {
    /// Timestamp, ns.
    pub t_ns: i64,
    /// The sample.
    pub value: T,
}

/// Spare slots beyond `ceil(max_delay / period) + 1`, for stamps that arrive a little
/// closer together than the nominal period (jitter).
const CAPACITY_MARGIN: usize = 4;

/// The sample-and-hold delay line, holding at most `CAP` samples.
#[derive(Clone, Debug)]
pub struct DelayLine<T: Copy, const CAP: usize> {
    samples: Deque<Stamped<T>, CAP>,
    initial: T,
    max_delay_ns: i64,
    evicted_any: bool,
    overflows: u64,
}

impl<T: Copy, const CAP: usize> DelayLine<T, CAP> {
    /// The capacity needed for delays up to `max_delay_ns` with samples every `period_ns`:
    /// `ceil(max_delay_ns / period_ns)` samples inside the window, one held from before it,
    /// plus a margin of 4 for jitter. `usize::MAX` when the arguments are out of range
    /// (`max_delay_ns < 0`, `period_ns <= 0`) or the count does not fit a `usize`.
    ///
    /// ```
    /// use rt_core::DelayLine;
    /// // 1.2 s at 1 kHz.
    /// assert_eq!(DelayLine::<f64, 1>::required_capacity(1_200_000_000, 1_000_000), 1205);
    /// ```
    pub const fn required_capacity(max_delay_ns: i64, period_ns: i64) -> usize {
        if max_delay_ns < 0 || period_ns <= 0 {
            return usize::MAX;
        }
        let window = max_delay_ns / period_ns + (max_delay_ns % period_ns != 0) as i64;
        // `window >= 0`; on a 32-bit target it may not fit a usize: saturate, don't wrap.
        let spare = (usize::MAX - 1 - CAPACITY_MARGIN) as u64;
        if window as u64 > spare {
            return usize::MAX;
        }
        window as usize + 1 + CAPACITY_MARGIN
    }

    /// An empty line that answers `initial` until the first sample arrives.
    ///
    /// Errors when `max_delay_ns < 0`, `period_ns <= 0`, or `CAP` is smaller than
    /// [`required_capacity`](Self::required_capacity).
    ///
    /// ```
    /// use rt_core::{CoreError, DelayLine};
    /// let too_small = DelayLine::<f64, 8>::new(0.0, 1_000_000_000, 1_000_000);
    /// assert!(matches!(too_small, Err(CoreError::DelayLineTooSmall { required: 1005, .. })));
    /// ```
    pub const fn new(initial: T, max_delay_ns: i64, period_ns: i64) -> Result<Self, CoreError> {
        if max_delay_ns < 0 {
            return Err(CoreError::InvalidDuration {
                parameter: "max_delay_ns",
                value_ns: max_delay_ns,
                allowed: ">= 0",
            });
        }
        if period_ns <= 0 {
            return Err(CoreError::InvalidDuration {
                parameter: "period_ns",
                value_ns: period_ns,
                allowed: "> 0",
            });
        }
        let required = Self::required_capacity(max_delay_ns, period_ns);
        if CAP < required {
            return Err(CoreError::DelayLineTooSmall {
                capacity: CAP,
                required,
                max_delay_ns,
                period_ns,
            });
        }
        Ok(Self {
            samples: Deque::new(),
            initial,
            max_delay_ns,
            evicted_any: false,
            overflows: 0,
        })
    }

    /// Appends a sample. A stamp that is not strictly greater than the newest one is
    /// rejected and handed back unchanged.
    ///
    /// Before appending, drops the samples no query at or after
    /// `t_ns - max_delay_ns` can need. If the line is still full (stamps arriving faster
    /// than the `period_ns` it was sized for), the oldest sample is dropped anyway and
    /// [`overflows`](Self::overflows) counts it.
    ///
    /// ```
    /// use rt_core::{DelayLine, Stamped};
    /// let mut line = DelayLine::<u8, 16>::new(0, 5, 1).expect("capacity is enough");
    /// assert!(line.push(10, 1).is_ok());
    /// assert_eq!(line.push(10, 2), Err(Stamped { t_ns: 10, value: 2 }));
    /// assert_eq!(line.push(9, 3), Err(Stamped { t_ns: 9, value: 3 }));
    /// ```
    pub fn push(&mut self, t_ns: i64, value: T) -> Result<(), Stamped<T>> {
        let sample = Stamped { t_ns, value };
        if let Some(newest) = self.samples.back()
            && t_ns <= newest.t_ns
        {
            return Err(sample);
        }
        let horizon = t_ns.saturating_sub(self.max_delay_ns);
        // The oldest sample is needed only while it is the latest one at or before the
        // horizon, i.e. while its successor (possibly the new sample) is after it.
        while !self.samples.is_empty() {
            let successor_t_ns = self.samples.get(1).map_or(t_ns, |s| s.t_ns);
            if successor_t_ns > horizon {
                break;
            }
            self.samples.pop_front();
            self.evicted_any = true;
        }
        if self.samples.is_full() {
            self.samples.pop_front();
            self.evicted_any = true;
            self.overflows = self.overflows.saturating_add(1);
        }
        self.samples.push_back(sample)
    }

    /// The latest sample stamped at or before `t_ns` (sample-and-hold), or `initial` if no
    /// sample has arrived by then. For the delayed master: `q_m(t - T(t)) =
    /// sample_at(t - T(t))`.
    ///
    /// Exact for any `t_ns >= newest - max_delay_ns`. Older queries, whose sample has been
    /// evicted, get the oldest sample kept (the answer is clamped to the horizon).
    /// `O(log CAP)`.
    ///
    /// ```
    /// use rt_core::DelayLine;
    /// let mut line = DelayLine::<i32, 16>::new(-1, 10, 1).expect("capacity is enough");
    /// line.push(5, 50).expect("increasing");
    /// assert_eq!(line.sample_at(4), -1);
    /// assert_eq!(line.sample_at(5), 50);
    /// assert_eq!(line.sample_at(1_000), 50);
    /// ```
    pub fn sample_at(&self, t_ns: i64) -> T {
        let (older, newer) = self.samples.as_slices();
        for part in [newer, older] {
            let after = part.partition_point(|s| s.t_ns <= t_ns);
            if let Some(s) = after.checked_sub(1).and_then(|i| part.get(i)) {
                return s.value;
            }
        }
        match self.samples.front() {
            Some(oldest) if self.evicted_any => oldest.value,
            _ => self.initial,
        }
    }

    /// The newest sample, if any.
    ///
    /// ```
    /// use rt_core::{DelayLine, Stamped};
    /// let mut line = DelayLine::<u8, 16>::new(0, 5, 1).expect("capacity is enough");
    /// assert_eq!(line.newest(), None);
    /// line.push(3, 7).expect("increasing");
    /// assert_eq!(line.newest(), Some(Stamped { t_ns: 3, value: 7 }));
    /// ```
    pub fn newest(&self) -> Option<Stamped<T>> {
        self.samples.back().copied()
    }

    /// How many samples are held.
    ///
    /// ```
    /// use rt_core::DelayLine;
    /// let mut line = DelayLine::<u8, 16>::new(0, 2, 1).expect("capacity is enough");
    /// for t in 0..10 { line.push(t, 0).expect("increasing"); }
    /// assert_eq!(line.len(), 3); // stamps 7, 8, 9 cover every query >= 9 - 2
    /// ```
    pub fn len(&self) -> usize {
        self.samples.len()
    }

    /// Whether no sample has been pushed (or all were evicted, which push never does).
    ///
    /// ```
    /// use rt_core::DelayLine;
    /// assert!(DelayLine::<u8, 16>::new(0, 2, 1).expect("capacity is enough").is_empty());
    /// ```
    pub fn is_empty(&self) -> bool {
        self.samples.is_empty()
    }

    /// How many samples were dropped because the line was full (stamps denser than the
    /// `period_ns` it was sized for). Zero in correct operation.
    ///
    /// ```
    /// use rt_core::DelayLine;
    /// let mut line = DelayLine::<u8, 8>::new(0, 3, 1).expect("capacity is enough");
    /// for t in 0..100 { line.push(t, 0).expect("increasing"); }
    /// assert_eq!(line.overflows(), 0);
    /// ```
    pub fn overflows(&self) -> u64 {
        self.overflows
    }

    /// The maximum delay the line was sized for, ns.
    ///
    /// ```
    /// use rt_core::DelayLine;
    /// assert_eq!(DelayLine::<u8, 8>::new(0, 3, 1).expect("capacity is enough").max_delay_ns(), 3);
    /// ```
    pub fn max_delay_ns(&self) -> i64 {
        self.max_delay_ns
    }
}
