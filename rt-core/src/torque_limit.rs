//! A per-joint symmetric torque clamp applied after the control law.
//!
//! The paper's scenarios run without one (and report a ~1.3 kN m spike when the master
//! starts moving); a deployable controller sets one. The controllers count how many steps
//! were clamped ([`Controller::torque_limit_hits`](crate::Controller::torque_limit_hits)).
//!
//! ```
//! use rt_core::{TorqueLimit, Vector};
//! let limit = TorqueLimit::symmetric(Vector::<2>::new(50.0, 20.0));
//! let (tau, limited) = limit.apply(&Vector::<2>::new(-80.0, 5.0));
//! assert_eq!(tau, Vector::<2>::new(-50.0, 5.0));
//! assert!(limited);
//! ```

use crate::{CoreError, Vector};

/// `|tau_i| <= limit_nm[i]` when `Some`; no limit when `None`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TorqueLimit<const N: usize> {
    /// Per-joint magnitude limit, N m. `None` = off (the paper's scenarios).
    pub limit_nm: Option<Vector<N>>,
}

impl<const N: usize> TorqueLimit<N> {
    /// No limit.
    ///
    /// ```
    /// use rt_core::{TorqueLimit, Vector};
    /// let (tau, limited) = TorqueLimit::<1>::off().apply(&Vector::<1>::new(1e6));
    /// assert_eq!((tau[0], limited), (1e6, false));
    /// ```
    pub const fn off() -> Self {
        Self { limit_nm: None }
    }

    /// `|tau_i| <= limit_nm[i]`.
    ///
    /// ```
    /// use rt_core::{TorqueLimit, Vector};
    /// assert!(TorqueLimit::symmetric(Vector::<2>::new(10.0, 10.0)).validate().is_ok());
    /// ```
    pub const fn symmetric(limit_nm: Vector<N>) -> Self {
        Self {
            limit_nm: Some(limit_nm),
        }
    }

    /// Checks every limit is > 0 and not NaN (`+inf` means that joint is unlimited).
    ///
    /// ```
    /// use rt_core::{TorqueLimit, Vector};
    /// assert!(TorqueLimit::symmetric(Vector::<2>::new(10.0, 0.0)).validate().is_err());
    /// ```
    pub fn validate(&self) -> Result<(), CoreError> {
        let Some(limit) = &self.limit_nm else {
            return Ok(());
        };
        match limit.iter().position(|&l| l.is_nan() || l <= 0.0) {
            Some(joint) => Err(CoreError::InvalidTorqueLimit {
                joint,
                value_nm: limit[joint],
            }),
            None => Ok(()),
        }
    }

    /// Clamps `tau` and says whether any joint was clamped. Never panics, whatever the
    /// limit holds (a NaN limit lets the torque through; `validate` rejects it).
    ///
    /// ```
    /// use rt_core::{TorqueLimit, Vector};
    /// let limit = TorqueLimit::symmetric(Vector::<1>::new(3.0));
    /// assert_eq!(limit.apply(&Vector::<1>::new(3.0)), (Vector::<1>::new(3.0), false));
    /// ```
    pub fn apply(&self, tau: &Vector<N>) -> (Vector<N>, bool) {
        let Some(limit) = &self.limit_nm else {
            return (*tau, false);
        };
        let mut out = *tau;
        let mut limited = false;
        for (t, &l) in out.iter_mut().zip(limit.iter()) {
            if *t > l {
                *t = l;
                limited = true;
            } else if *t < -l {
                *t = -l;
                limited = true;
            }
        }
        (out, limited)
    }
}
