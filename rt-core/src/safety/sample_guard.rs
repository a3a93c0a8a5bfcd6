//! Validation of every sample that crosses a process boundary, and the last check on
//! every torque that leaves the controller.
//!
//! Three guards, one per stream (a [`SampleGuard`] of the stream's kind), each owning its
//! stream's ordering state and its rejection counters:
//! - [`MasterGuard`]: master commands `(q_m, q'_m, q''_m)`, at the controller.
//! - [`SlaveStateGuard`]: slave states `(q_s, q'_s)` and the measured interaction force, at
//!   the controller.
//! - [`TorqueCommandGuard`]: torque commands, at the plant.
//!
//! A sample is accepted only if every value is finite and inside its [`SampleLimits`], its
//! send stamp is not in the future (`t_send_ns <= now_ns + future_tolerance_ns`), its
//! sequence number is greater than the last accepted one (equal = duplicate, smaller =
//! out of order) and its stamp is greater than the last accepted one. The checks run in
//! that order and the first failure is the [`Rejection`]; the ordering state only moves on
//! an accepted sample, so a rejected sample cannot lock the stream out.
//!
//! [`sanitize_torque`] is the final gate before publication: whatever the controller
//! computed, the published torque is finite and within `|tau_i| <= tau_max_nm[i]`.
//!
//! ```
//! use rt_core::safety::{MasterGuard, RejectReason, SampleLimits};
//! use rt_core::{MasterSample, Vector};
//! let mut guard = MasterGuard::new(SampleLimits::<2>::symmetric(2.0, 3.0, 50.0, 100.0, 20.0), 1_000_000)
//!     .expect("valid limits");
//! let ok = MasterSample::at_rest(Vector::<2>::new(0.1, 0.2));
//! assert!(guard.check(1, 1_000, 2_000, &ok).is_ok());
//! assert_eq!(guard.check(1, 1_500, 2_000, &ok).unwrap_err().reason, RejectReason::DuplicateSequence);
//! let nan = MasterSample::at_rest(Vector::<2>::new(f64::NAN, 0.0));
//! assert_eq!(guard.check(2, 1_600, 2_000, &nan).unwrap_err().reason, RejectReason::NonFinite);
//! assert_eq!(guard.counters().total(), 2);
//! ```

use core::fmt;
use core::marker::PhantomData;

use crate::safety::SafetyConfigError;
use crate::safety::error::require_positive_or_inf;
use crate::{JointState, MasterSample, Vector};

/// The physical limits a sample must respect, from the scenario.
///
/// A check passes when the value is inside the closed range. Position bounds may be
/// infinite (an unbounded joint); the magnitude limits may be `+inf` (not checked) except
/// the torque limit, which must be finite because it is also the clamp of
/// [`sanitize_torque`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SampleLimits<const N: usize> {
    /// Lowest joint position, rad.
    pub q_min_rad: Vector<N>,
    /// Highest joint position, rad (> `q_min_rad`).
    pub q_max_rad: Vector<N>,
    /// Largest `|q'|`, rad/s (> 0, may be `+inf`).
    pub qd_max_radps: Vector<N>,
    /// Largest `|q''|`, rad/s^2 (> 0, may be `+inf`).
    pub qdd_max_radps2: Vector<N>,
    /// Largest `|tau|`, N m (finite, > 0).
    pub tau_max_nm: Vector<N>,
    /// Largest measured interaction force magnitude, N (> 0, may be `+inf`).
    pub force_max_n: f64,
}

impl<const N: usize> SampleLimits<N> {
    /// The same limits on every joint: `|q| <= q_abs_max_rad`, and the magnitudes.
    pub fn symmetric(
        q_abs_max_rad: f64,
        qd_max_radps: f64,
        qdd_max_radps2: f64,
        tau_max_nm: f64,
        force_max_n: f64,
    ) -> Self {
        Self {
            q_min_rad: Vector::repeat(-q_abs_max_rad),
            q_max_rad: Vector::repeat(q_abs_max_rad),
            qd_max_radps: Vector::repeat(qd_max_radps),
            qdd_max_radps2: Vector::repeat(qdd_max_radps2),
            tau_max_nm: Vector::repeat(tau_max_nm),
            force_max_n,
        }
    }

    /// Checks every limit's range; the error names the field, joint and value.
    ///
    /// ```
    /// use rt_core::safety::SampleLimits;
    /// let limits = SampleLimits::<2>::symmetric(2.0, 3.0, 50.0, f64::INFINITY, 20.0);
    /// assert_eq!(limits.validate().unwrap_err().parameter, "tau_max_nm");
    /// ```
    pub fn validate(&self) -> Result<(), SafetyConfigError> {
        for i in 0..N {
            let (lo, hi) = (self.q_min_rad[i], self.q_max_rad[i]);
            if lo.is_nan() || lo == f64::INFINITY {
                return Err(SafetyConfigError::joint(
                    "q_min_rad",
                    i,
                    lo,
                    "a number < q_max_rad (-inf allowed)",
                ));
            }
            if hi.is_nan() || hi <= lo {
                return Err(SafetyConfigError::joint(
                    "q_max_rad",
                    i,
                    hi,
                    "a number > q_min_rad (+inf allowed)",
                ));
            }
            positive_or_inf("qd_max_radps", i, self.qd_max_radps[i])?;
            positive_or_inf("qdd_max_radps2", i, self.qdd_max_radps2[i])?;
            let t = self.tau_max_nm[i];
            if !(t.is_finite() && t > 0.0) {
                return Err(SafetyConfigError::joint(
                    "tau_max_nm",
                    i,
                    t,
                    "finite and > 0 N m",
                ));
            }
        }
        require_positive_or_inf("force_max_n", self.force_max_n, "> 0 N (+inf = unchecked)")
    }

    fn check_positions(&self, q: &Vector<N>) -> Result<(), Rejection> {
        check_finite(q)?;
        match (0..N).find(|&i| q[i] < self.q_min_rad[i] || q[i] > self.q_max_rad[i]) {
            Some(i) => Err(Rejection::joint(RejectReason::PositionOutOfRange, i)),
            None => Ok(()),
        }
    }

    /// Positions `q` within their bounds, then velocities `|qd| <= qd_max_radps`.
    fn check_motion(&self, q: &Vector<N>, qd: &Vector<N>) -> Result<(), Rejection> {
        self.check_positions(q).and_then(|()| {
            Self::check_magnitudes(qd, &self.qd_max_radps, RejectReason::VelocityOutOfRange)
        })
    }

    fn check_magnitudes(
        v: &Vector<N>,
        max: &Vector<N>,
        reason: RejectReason,
    ) -> Result<(), Rejection> {
        check_finite(v)?;
        match (0..N).find(|&i| v[i].abs() > max[i]) {
            Some(i) => Err(Rejection::joint(reason, i)),
            None => Ok(()),
        }
    }
}

fn positive_or_inf(parameter: &'static str, joint: usize, v: f64) -> Result<(), SafetyConfigError> {
    if v.is_nan() || v <= 0.0 {
        Err(SafetyConfigError::joint(
            parameter,
            joint,
            v,
            "> 0 (+inf = unchecked)",
        ))
    } else {
        Ok(())
    }
}

fn check_finite<const N: usize>(v: &Vector<N>) -> Result<(), Rejection> {
    match v.iter().position(|x| !x.is_finite()) {
        Some(i) => Err(Rejection::joint(RejectReason::NonFinite, i)),
        None => Ok(()),
    }
}

/// Why a sample was rejected.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum RejectReason {
    /// A value was NaN or infinite.
    NonFinite,
    /// A joint position outside `[q_min_rad, q_max_rad]`.
    PositionOutOfRange,
    /// `|q'| > qd_max_radps`.
    VelocityOutOfRange,
    /// `|q''| > qdd_max_radps2`.
    AccelerationOutOfRange,
    /// `|tau| > tau_max_nm` (a torque command at the plant).
    TorqueOutOfRange,
    /// The interaction force magnitude `> force_max_n`.
    ForceOutOfRange,
    /// `t_send_ns > now_ns + future_tolerance_ns`.
    TimestampFromFuture,
    /// `t_send_ns` not greater than the last accepted sample's.
    TimestampBackwards,
    /// The same sequence number as the last accepted sample.
    DuplicateSequence,
    /// A sequence number smaller than the last accepted sample's.
    OutOfOrderSequence,
}

impl RejectReason {
    /// Number of reasons (the length of [`RejectCounters`]).
    pub const COUNT: usize = 10;
    /// Every reason, in declaration order.
    pub const ALL: [Self; Self::COUNT] = [
        Self::NonFinite,
        Self::PositionOutOfRange,
        Self::VelocityOutOfRange,
        Self::AccelerationOutOfRange,
        Self::TorqueOutOfRange,
        Self::ForceOutOfRange,
        Self::TimestampFromFuture,
        Self::TimestampBackwards,
        Self::DuplicateSequence,
        Self::OutOfOrderSequence,
    ];

    /// A short snake_case name for summaries and JSON keys.
    pub const fn name(self) -> &'static str {
        match self {
            Self::NonFinite => "non_finite",
            Self::PositionOutOfRange => "position_out_of_range",
            Self::VelocityOutOfRange => "velocity_out_of_range",
            Self::AccelerationOutOfRange => "acceleration_out_of_range",
            Self::TorqueOutOfRange => "torque_out_of_range",
            Self::ForceOutOfRange => "force_out_of_range",
            Self::TimestampFromFuture => "timestamp_from_future",
            Self::TimestampBackwards => "timestamp_backwards",
            Self::DuplicateSequence => "duplicate_sequence",
            Self::OutOfOrderSequence => "out_of_order_sequence",
        }
    }

    const fn index(self) -> usize {
        self as usize
    }
}

/// A rejected sample: why, and which joint when the reason is a per-joint value.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Rejection {
    /// Why.
    pub reason: RejectReason,
    /// The first offending joint (0-based), for per-joint values.
    pub joint: Option<usize>,
}

impl Rejection {
    const fn joint(reason: RejectReason, joint: usize) -> Self {
        Self {
            reason,
            joint: Some(joint),
        }
    }

    const fn whole(reason: RejectReason) -> Self {
        Self {
            reason,
            joint: None,
        }
    }
}

impl fmt::Display for Rejection {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.joint {
            Some(j) => write!(f, "{} (joint {j})", self.reason.name()),
            None => f.write_str(self.reason.name()),
        }
    }
}

/// How many samples were rejected, per reason. Counters saturate at `u64::MAX`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RejectCounters {
    counts: [u64; RejectReason::COUNT],
}

impl RejectCounters {
    /// All zero.
    pub const fn new() -> Self {
        Self {
            counts: [0; RejectReason::COUNT],
        }
    }

    /// Counts one rejection.
    ///
    /// ```
    /// use rt_core::safety::{RejectCounters, RejectReason};
    /// let mut c = RejectCounters::new();
    /// c.record(RejectReason::NonFinite);
    /// c.record(RejectReason::NonFinite);
    /// assert_eq!(c.get(RejectReason::NonFinite), 2);
    /// assert_eq!(c.iter().find(|(_, n)| *n > 0).map(|(r, _)| r.name()), Some("non_finite"));
    /// ```
    pub fn record(&mut self, reason: RejectReason) {
        let c = &mut self.counts[reason.index()];
        *c = c.saturating_add(1);
    }

    /// Rejections for `reason`.
    pub fn get(&self, reason: RejectReason) -> u64 {
        self.counts[reason.index()]
    }

    /// Rejections for every reason.
    pub fn total(&self) -> u64 {
        self.counts.iter().fold(0u64, |a, &c| a.saturating_add(c))
    }

    /// `(reason, count)` for every reason, in declaration order.
    pub fn iter(&self) -> impl Iterator<Item = (RejectReason, u64)> + '_ {
        RejectReason::ALL.iter().map(|&r| (r, self.get(r)))
    }
}

/// The ordering state of one stream: the last accepted sequence number and send stamp.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct StreamOrder {
    future_tolerance_ns: i64,
    last: Option<(u64, i64)>,
}

impl StreamOrder {
    fn check(&self, seq: u64, t_send_ns: i64, now_ns: i64) -> Result<(), Rejection> {
        if t_send_ns > now_ns.saturating_add(self.future_tolerance_ns) {
            return Err(Rejection::whole(RejectReason::TimestampFromFuture));
        }
        if let Some((last_seq, last_t_ns)) = self.last {
            if seq == last_seq {
                return Err(Rejection::whole(RejectReason::DuplicateSequence));
            }
            if seq < last_seq {
                return Err(Rejection::whole(RejectReason::OutOfOrderSequence));
            }
            if t_send_ns <= last_t_ns {
                return Err(Rejection::whole(RejectReason::TimestampBackwards));
            }
        }
        Ok(())
    }
}

/// Ordering state plus counters: what the guard of every stream keeps.
#[derive(Clone, Copy, Debug, PartialEq)]
struct StreamGuard {
    order: StreamOrder,
    counters: RejectCounters,
}

impl StreamGuard {
    fn new(future_tolerance_ns: i64) -> Result<Self, SafetyConfigError> {
        if future_tolerance_ns < 0 {
            return Err(SafetyConfigError::new(
                "future_tolerance_ns",
                future_tolerance_ns as f64,
                ">= 0 ns",
            ));
        }
        Ok(Self {
            order: StreamOrder {
                future_tolerance_ns,
                last: None,
            },
            counters: RejectCounters::new(),
        })
    }

    fn admit(
        &mut self,
        seq: u64,
        t_send_ns: i64,
        now_ns: i64,
        values: Result<(), Rejection>,
    ) -> Result<(), Rejection> {
        let verdict = values.and_then(|()| self.order.check(seq, t_send_ns, now_ns));
        match verdict {
            Ok(()) => self.order.last = Some((seq, t_send_ns)),
            Err(r) => self.counters.record(r.reason),
        }
        verdict
    }
}

/// A guard for one stream of samples of kind `K` ([`MasterGuard`], [`SlaveStateGuard`],
/// [`TorqueCommandGuard`]): the limits its values are checked against, the stream's
/// ordering state and its rejection counters. Each kind has its own `check`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SampleGuard<K, const N: usize> {
    limits: SampleLimits<N>,
    stream: StreamGuard,
    kind: PhantomData<K>,
}

/// The stream of [`MasterGuard`]: master commands.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MasterSamples {}

/// The stream of [`SlaveStateGuard`]: slave states and the measured force.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SlaveStates {}

/// The stream of [`TorqueCommandGuard`]: torque commands.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TorqueCommands {}

/// Validates master commands `(q_m, q'_m, q''_m)` against positions, `|q'| <= qd_max`,
/// `|q''| <= qdd_max`, and the stream's ordering.
pub type MasterGuard<const N: usize> = SampleGuard<MasterSamples, N>;

/// Validates slave states `(q_s, q'_s)` and the measured interaction force magnitude
/// against positions, `|q'| <= qd_max`, `|force| <= force_max_n`, and the ordering.
pub type SlaveStateGuard<const N: usize> = SampleGuard<SlaveStates, N>;

/// Validates torque commands at the plant: finite, `|tau| <= tau_max_nm`, and ordered.
pub type TorqueCommandGuard<const N: usize> = SampleGuard<TorqueCommands, N>;

impl<K, const N: usize> SampleGuard<K, N> {
    /// A guard with no sample seen yet. `future_tolerance_ns >= 0` is how far ahead of the
    /// receiver's clock a send stamp may be (clock granularity; on one machine all
    /// processes share CLOCK_MONOTONIC, so a small value).
    pub fn new(
        limits: SampleLimits<N>,
        future_tolerance_ns: i64,
    ) -> Result<Self, SafetyConfigError> {
        limits.validate()?;
        Ok(Self {
            limits,
            stream: StreamGuard::new(future_tolerance_ns)?,
            kind: PhantomData,
        })
    }

    /// Rejections so far, per reason.
    pub fn counters(&self) -> &RejectCounters {
        &self.stream.counters
    }

    /// The limits checked against.
    pub fn limits(&self) -> &SampleLimits<N> {
        &self.limits
    }

    /// Forgets the last accepted sequence number and stamp, so the next valid sample
    /// is accepted whatever its number. For the shell, when the peer is known to have
    /// restarted (its numbering starts again). Counters are kept.
    pub fn resync(&mut self) {
        self.stream.order.last = None;
    }
}

impl<const N: usize> MasterGuard<N> {
    /// Accepts (`Ok`) or rejects and counts (`Err`) one sample with sequence number `seq`,
    /// sent at `t_send_ns`, received at `now_ns`. Never panics.
    pub fn check(
        &mut self,
        seq: u64,
        t_send_ns: i64,
        now_ns: i64,
        sample: &MasterSample<N>,
    ) -> Result<(), Rejection> {
        let l = &self.limits;
        let values = l.check_motion(&sample.q, &sample.qd).and_then(|()| {
            SampleLimits::check_magnitudes(
                &sample.qdd,
                &l.qdd_max_radps2,
                RejectReason::AccelerationOutOfRange,
            )
        });
        self.stream.admit(seq, t_send_ns, now_ns, values)
    }
}

impl<const N: usize> SlaveStateGuard<N> {
    /// Accepts or rejects one slave state; `force_n` is the magnitude (or any component)
    /// of the measured interaction force, checked as `|force_n| <= force_max_n`.
    ///
    /// ```
    /// use rt_core::safety::{RejectReason, SampleLimits, SlaveStateGuard};
    /// use rt_core::{JointState, Vector};
    /// let mut g = SlaveStateGuard::new(SampleLimits::<2>::symmetric(2.0, 3.0, 50.0, 100.0, 20.0), 0)
    ///     .expect("valid limits");
    /// let s = JointState::at_rest(Vector::<2>::zeros());
    /// assert!(g.check(1, 10, 10, &s, 5.0).is_ok());
    /// assert_eq!(g.check(2, 11, 10, &s, 5.0).unwrap_err().reason, RejectReason::TimestampFromFuture);
    /// ```
    pub fn check(
        &mut self,
        seq: u64,
        t_send_ns: i64,
        now_ns: i64,
        state: &JointState<N>,
        force_n: f64,
    ) -> Result<(), Rejection> {
        let l = &self.limits;
        let values = l.check_motion(&state.q, &state.qd).and_then(|()| {
            if !force_n.is_finite() {
                Err(Rejection::whole(RejectReason::NonFinite))
            } else if force_n.abs() > l.force_max_n {
                Err(Rejection::whole(RejectReason::ForceOutOfRange))
            } else {
                Ok(())
            }
        });
        self.stream.admit(seq, t_send_ns, now_ns, values)
    }
}

impl<const N: usize> TorqueCommandGuard<N> {
    /// Accepts or rejects one torque command.
    ///
    /// ```
    /// use rt_core::safety::{RejectReason, SampleLimits, TorqueCommandGuard};
    /// use rt_core::Vector;
    /// let mut g = TorqueCommandGuard::new(SampleLimits::<1>::symmetric(2.0, 3.0, 50.0, 100.0, 20.0), 0)
    ///     .expect("valid limits");
    /// let r = g.check(1, 0, 0, &Vector::<1>::new(150.0)).unwrap_err();
    /// assert_eq!((r.reason, r.joint), (RejectReason::TorqueOutOfRange, Some(0)));
    /// ```
    pub fn check(
        &mut self,
        seq: u64,
        t_send_ns: i64,
        now_ns: i64,
        tau: &Vector<N>,
    ) -> Result<(), Rejection> {
        let values = SampleLimits::check_magnitudes(
            tau,
            &self.limits.tau_max_nm,
            RejectReason::TorqueOutOfRange,
        );
        self.stream.admit(seq, t_send_ns, now_ns, values)
    }
}

/// What [`sanitize_torque`] had to do.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TorqueFix {
    /// Finite and within limits: passed unchanged.
    None,
    /// At least one joint was clamped to `±tau_max_nm`.
    Clamped,
    /// At least one entry was not finite: the whole vector was replaced by the safe torque
    /// (itself made finite and clamped).
    Replaced,
}

/// The final gate on every published torque: the result is finite and
/// `|tau_i| <= tau_max_nm[i]` on every joint, whatever the inputs.
///
/// - Any non-finite entry of `tau` means the law broke down, so the whole vector is
///   replaced by `safe_tau` (e.g. the gravity hold of the safe stop), which is itself
///   clamped, and non-finite entries of it become 0.
/// - Otherwise each entry is clamped to `±tau_max_nm[i]`.
///
/// A non-finite or non-positive limit is treated as 0 (nothing gets through), so even a
/// mis-built limit cannot let a torque escape; [`SampleLimits::validate`] rejects such
/// limits at startup.
///
/// ```
/// use rt_core::safety::{sanitize_torque, TorqueFix};
/// use rt_core::Vector;
/// let limit = Vector::<2>::new(10.0, 5.0);
/// let safe = Vector::<2>::new(1.0, 0.5);
/// assert_eq!(sanitize_torque(&Vector::<2>::new(20.0, -1.0), &safe, &limit),
///            (Vector::<2>::new(10.0, -1.0), TorqueFix::Clamped));
/// assert_eq!(sanitize_torque(&Vector::<2>::new(f64::NAN, 1.0), &safe, &limit),
///            (safe, TorqueFix::Replaced));
/// ```
pub fn sanitize_torque<const N: usize>(
    tau: &Vector<N>,
    safe_tau: &Vector<N>,
    tau_max_nm: &Vector<N>,
) -> (Vector<N>, TorqueFix) {
    let replace = tau.iter().any(|t| !t.is_finite());
    let source = if replace { safe_tau } else { tau };
    let mut clamped = false;
    let out = Vector::from_fn(|i, _| {
        let limit = tau_max_nm[i];
        let limit = if limit.is_finite() && limit > 0.0 {
            limit
        } else {
            0.0
        };
        let t = source[i];
        let t = if t.is_finite() { t } else { 0.0 };
        let c = t.clamp(-limit, limit);
        if c != t {
            clamped = true;
        }
        c
    });
    let fix = if replace {
        TorqueFix::Replaced
    } else if clamped {
        TorqueFix::Clamped
    } else {
        TorqueFix::None
    };
    (out, fix)
}

/// [`sanitize_torque`] with its limits and counters: what the controller's publish path
/// holds.
///
/// ```
/// use rt_core::safety::TorqueSanitizer;
/// use rt_core::Vector;
/// let mut gate = TorqueSanitizer::new(Vector::<1>::new(2.0)).expect("finite limit");
/// assert_eq!(gate.apply(&Vector::<1>::new(3.0), &Vector::<1>::zeros())[0], 2.0);
/// assert_eq!((gate.clamped(), gate.replaced()), (1, 0));
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TorqueSanitizer<const N: usize> {
    tau_max_nm: Vector<N>,
    clamped: u64,
    replaced: u64,
}

impl<const N: usize> TorqueSanitizer<N> {
    /// A gate with `|tau_i| <= tau_max_nm[i]`; every limit must be finite and > 0.
    pub fn new(tau_max_nm: Vector<N>) -> Result<Self, SafetyConfigError> {
        if let Some(i) = (0..N).find(|&i| !(tau_max_nm[i].is_finite() && tau_max_nm[i] > 0.0)) {
            return Err(SafetyConfigError::joint(
                "tau_max_nm",
                i,
                tau_max_nm[i],
                "finite and > 0 N m",
            ));
        }
        Ok(Self {
            tau_max_nm,
            clamped: 0,
            replaced: 0,
        })
    }

    /// The torque to publish; counts clamps and replacements.
    pub fn apply(&mut self, tau: &Vector<N>, safe_tau: &Vector<N>) -> Vector<N> {
        let (out, fix) = sanitize_torque(tau, safe_tau, &self.tau_max_nm);
        match fix {
            TorqueFix::None => {}
            TorqueFix::Clamped => self.clamped = self.clamped.saturating_add(1),
            TorqueFix::Replaced => self.replaced = self.replaced.saturating_add(1),
        }
        out
    }

    /// Publications with at least one joint clamped.
    pub fn clamped(&self) -> u64 {
        self.clamped
    }

    /// Publications whose computed torque was non-finite and replaced.
    pub fn replaced(&self) -> u64 {
        self.replaced
    }

    /// The per-joint limit, N m.
    pub fn limit_nm(&self) -> &Vector<N> {
        &self.tau_max_nm
    }
}
