//! The one configuration error of the safety layer: which parameter, which joint, what
//! value, and what is allowed.
//!
//! Errors only come out of constructors (`new`), before the real-time loop starts; the
//! per-cycle paths never fail, they degrade to a safe output and report it.
//!
//! ```
//! use rt_core::safety::{MasterWatchdog, MasterWatchdogConfig};
//! let config = MasterWatchdogConfig { hold_timeout_ns: -1, ..MasterWatchdogConfig::DEFAULT };
//! let err = config.validate().unwrap_err();
//! assert_eq!(err.parameter, "hold_timeout_ns");
//! assert!(err.to_string().contains("hold_timeout_ns = -1"));
//! ```

use core::fmt;

/// A safety parameter that is out of its allowed range.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SafetyConfigError {
    /// The parameter's name as it appears in the config struct.
    pub parameter: &'static str,
    /// Joint index (0-based) for per-joint parameters.
    pub joint: Option<usize>,
    /// The rejected value (durations in ns and counts are converted to `f64`).
    pub value: f64,
    /// What is allowed, in words.
    pub allowed: &'static str,
}

impl SafetyConfigError {
    /// An error for a scalar parameter.
    pub const fn new(parameter: &'static str, value: f64, allowed: &'static str) -> Self {
        Self {
            parameter,
            joint: None,
            value,
            allowed,
        }
    }

    /// `Ok` when a count of periods is at least 1.
    ///
    /// ```
    /// use rt_core::safety::SafetyConfigError;
    /// assert!(SafetyConfigError::require_periods("max_missed_periods", 1).is_ok());
    /// let err = SafetyConfigError::require_periods("max_missed_periods", 0).unwrap_err();
    /// assert_eq!(err.to_string(), "max_missed_periods = 0: must be >= 1 period");
    /// ```
    pub const fn require_periods(parameter: &'static str, periods: u32) -> Result<(), Self> {
        if periods >= 1 {
            Ok(())
        } else {
            Err(Self::new(parameter, 0.0, ">= 1 period"))
        }
    }

    /// An error for one joint of a per-joint parameter.
    pub const fn joint(
        parameter: &'static str,
        joint: usize,
        value: f64,
        allowed: &'static str,
    ) -> Self {
        Self {
            parameter,
            joint: Some(joint),
            value,
            allowed,
        }
    }
}

impl fmt::Display for SafetyConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.joint {
            Some(j) => write!(
                f,
                "{}[{j}] = {}: must be {}",
                self.parameter, self.value, self.allowed
            ),
            None => write!(
                f,
                "{} = {}: must be {}",
                self.parameter, self.value, self.allowed
            ),
        }
    }
}

impl core::error::Error for SafetyConfigError {}

/// `Ok` when `value` is a finite number `> 0`.
pub(crate) fn require_positive_ns(
    parameter: &'static str,
    value: i64,
) -> Result<(), SafetyConfigError> {
    if value > 0 {
        Ok(())
    } else {
        Err(SafetyConfigError::new(parameter, value as f64, "> 0 ns"))
    }
}

/// `Ok` when `value` is `> 0` (`+inf` included: no bound); `allowed` says so with the unit.
pub(crate) fn require_positive_or_inf(
    parameter: &'static str,
    value: f64,
    allowed: &'static str,
) -> Result<(), SafetyConfigError> {
    if value.is_nan() || value <= 0.0 {
        Err(SafetyConfigError::new(parameter, value, allowed))
    } else {
        Ok(())
    }
}
