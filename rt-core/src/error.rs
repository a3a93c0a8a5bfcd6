//! The one error type of `rt-core`: every rejected parameter, with its value and what is
//! allowed.
//!
//! Errors only come out of constructors and validators, before the real-time loop starts;
//! the step path never returns an error (see [`StepFault`](crate::StepFault) for what it
//! does instead).
//!
//! ```
//! use rt_core::{CoreError, SmcGains, Switching, Vector};
//! let gains = SmcGains { lambda: Vector::<2>::new(150.0, -1.0), switching_gain: 0.2, switching: Switching::Sign };
//! let err = gains.validate().unwrap_err();
//! assert_eq!(err, CoreError::NonPositiveLambda { joint: 1, value: -1.0 });
//! assert!(err.to_string().contains("Lambda"));
//! ```

use core::fmt;

/// Why a controller, observer, delay line or delay profile could not be built.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum CoreError {
    /// A diagonal entry of `Lambda` (eq. 8) is not a finite number > 0.
    NonPositiveLambda {
        /// Joint index, 0-based.
        joint: usize,
        /// The rejected value.
        value: f64,
    },
    /// The switching gain (`beta` in eq. 10, `delta` in eq. 14) is negative or not finite.
    NegativeSwitchingGain {
        /// The rejected value.
        value: f64,
    },
    /// The boundary-layer thickness `Delta` of eq. 47 (or the tanh width) is not a finite
    /// number > 0.
    NonPositiveBoundary {
        /// `"Saturation.boundary"` or `"Tanh.width"`.
        parameter: &'static str,
        /// The rejected value.
        value: f64,
    },
    /// The observer matrix `X` of eqs. 12-13 has a non-finite entry.
    NonFiniteObserverMatrix {
        /// Row of the first offending entry, 0-based.
        row: usize,
        /// Column of the first offending entry, 0-based.
        col: usize,
        /// The rejected value.
        value: f64,
    },
    /// The observer matrix `X` of eqs. 12-13 is not invertible (a zero pivot in the LU
    /// elimination, or an inverse that is not finite).
    SingularObserverMatrix {
        /// `det(X)` as computed.
        determinant: f64,
    },
    /// The observer sample time is `<= 0` or not finite.
    InvalidTimeStep {
        /// The rejected value, s.
        dt_s: f64,
    },
    /// A torque limit entry is not a number > 0 (`+inf` is allowed and means "no limit on
    /// this joint").
    InvalidTorqueLimit {
        /// Joint index, 0-based.
        joint: usize,
        /// The rejected value, N m.
        value_nm: f64,
    },
    /// A time parameter of the delay line or delay profile is out of range.
    InvalidDuration {
        /// Which parameter (`"max_delay_ns"`, `"period_ns"`, `"delay_ns"`, `"until_ns"`).
        parameter: &'static str,
        /// The rejected value, ns.
        value_ns: i64,
        /// What is allowed, in words.
        allowed: &'static str,
    },
    /// The delay line's fixed capacity cannot hold `max_delay_ns / period_ns` samples plus
    /// the margin.
    DelayLineTooSmall {
        /// The const-generic capacity `CAP`.
        capacity: usize,
        /// `DelayLine::required_capacity(max_delay_ns, period_ns)`.
        required: usize,
        /// The requested maximum delay, ns.
        max_delay_ns: i64,
        /// The requested sample period, ns.
        period_ns: i64,
    },
    /// A stepwise delay profile has no segment or more than
    /// [`MAX_DELAY_SEGMENTS`](crate::MAX_DELAY_SEGMENTS).
    DelaySegmentCount {
        /// The number of segments given.
        count: usize,
        /// The maximum allowed.
        max: usize,
    },
    /// A parameter of the delay-robust law (its reaching gain `K` or the reference
    /// shaping) is out of range.
    InvalidShaping {
        /// Which parameter (`"reaching_gain"`, `"max_accel_rad_s2"`, ...).
        parameter: &'static str,
        /// The rejected value.
        value: f64,
        /// What is allowed, in words.
        allowed: &'static str,
    },
    /// A link's mass is negative or not finite.
    InvalidMass {
        /// Body index in the chain, 0-based.
        body: usize,
        /// The rejected value, kg.
        value_kg: f64,
    },
    /// A link's centre of mass or inertia is not finite, or the inertia is not symmetric
    /// positive semidefinite.
    InvalidInertia {
        /// Body index in the chain, 0-based.
        body: usize,
        /// What is wrong, in words.
        reason: &'static str,
    },
    /// A joint's origin or axis is unusable.
    InvalidJoint {
        /// Joint index in the chain, 0-based.
        joint: usize,
        /// What is wrong, in words.
        reason: &'static str,
    },
    /// The gravity vector of a serial chain has a non-finite component.
    NonFiniteGravity,
}

impl fmt::Display for CoreError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Self::NonPositiveLambda { joint, value } => write!(
                f,
                "Lambda[{joint}] = {value}: the sliding-surface gains (eq. 8) must be finite and > 0"
            ),
            Self::NegativeSwitchingGain { value } => write!(
                f,
                "switching_gain = {value}: the switching gain (beta in eq. 10, delta in eq. 14) must be finite and >= 0"
            ),
            Self::NonPositiveBoundary { parameter, value } => write!(
                f,
                "{parameter} = {value}: the boundary-layer thickness (eq. 47) must be finite and > 0"
            ),
            Self::NonFiniteObserverMatrix { row, col, value } => write!(
                f,
                "X[({row}, {col})] = {value}: the observer matrix X (eqs. 12-13) must have finite entries"
            ),
            Self::SingularObserverMatrix { determinant } => write!(
                f,
                "X is singular (det = {determinant}): the observer matrix (eqs. 12-13) must be invertible"
            ),
            Self::InvalidTimeStep { dt_s } => write!(
                f,
                "dt_s = {dt_s}: the observer sample time must be finite and > 0 s"
            ),
            Self::InvalidTorqueLimit { joint, value_nm } => write!(
                f,
                "torque limit[{joint}] = {value_nm} N m: a torque limit must be > 0 (+inf = unlimited)"
            ),
            Self::InvalidDuration {
                parameter,
                value_ns,
                allowed,
            } => write!(f, "{parameter} = {value_ns} ns: allowed is {allowed}"),
            Self::DelayLineTooSmall {
                capacity,
                required,
                max_delay_ns,
                period_ns,
            } => write!(
                f,
                "delay line capacity {capacity} is too small for max_delay_ns = {max_delay_ns} at period_ns = {period_ns}: \
                 at least {required} samples are needed"
            ),
            Self::DelaySegmentCount { count, max } => write!(
                f,
                "delay profile has {count} segments: allowed is 1 to {max}"
            ),
            Self::InvalidShaping {
                parameter,
                value,
                allowed,
            } => write!(f, "{parameter} = {value}: allowed is {allowed}"),
            Self::InvalidMass { body, value_kg } => write!(
                f,
                "body {body}: mass = {value_kg} kg: a link's mass must be finite and >= 0"
            ),
            Self::InvalidInertia { body, reason } => write!(
                f,
                "body {body}: {reason}: a link's inertia must be finite, symmetric and positive semidefinite"
            ),
            Self::InvalidJoint { joint, reason } => write!(
                f,
                "joint {joint}: {reason}: a joint needs a finite origin, a rotation matrix and a unit axis"
            ),
            Self::NonFiniteGravity => write!(f, "the gravity vector must be finite"),
        }
    }
}

impl core::error::Error for CoreError {}
