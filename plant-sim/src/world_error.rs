//! Why a world model (contact, force sensor, master arm) could not be built or advanced.
//!
//! Its variants have the shapes of the plant's own error (`PlantError` on the `sim`
//! branch), so that the two can be folded into one enum when the branches meet.
//!
//! ```
//! use plant_sim::world_error::WorldError;
//! let e = WorldError::InvalidParameter {
//!     parameter: "WallLaw::KelvinVoigt.stiffness_n_per_m",
//!     value: -1.0,
//!     allowed: "finite and >= 0",
//! };
//! assert_eq!(
//!     e.to_string(),
//!     "WallLaw::KelvinVoigt.stiffness_n_per_m = -1: allowed is finite and >= 0"
//! );
//! ```

use std::fmt;

/// Why a world model could not be built or advanced.
#[derive(Clone, Debug, PartialEq)]
pub enum WorldError {
    /// A parameter is out of range (construction time).
    InvalidParameter {
        /// Which parameter, as `Type.field`.
        parameter: &'static str,
        /// The rejected value.
        value: f64,
        /// What is allowed, in words.
        allowed: &'static str,
    },
    /// The simulated master arm's state became NaN or infinite.
    NonFiniteState {
        /// Time at which it was detected, s.
        t_s: f64,
    },
    /// The master arm's `M(q)` is not positive definite (Property 2 violated).
    InertiaNotPositiveDefinite {
        /// Time at which it was detected, s.
        t_s: f64,
    },
}

impl fmt::Display for WorldError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::InvalidParameter {
                parameter,
                value,
                allowed,
            } => write!(f, "{parameter} = {value}: allowed is {allowed}"),
            Self::NonFiniteState { t_s } => write!(
                f,
                "the simulated master arm's state became non-finite at t = {t_s} s \
                 (check the surgeon gains, the feedback force and the step size)"
            ),
            Self::InertiaNotPositiveDefinite { t_s } => write!(
                f,
                "the master arm's inertia matrix is not positive definite at t = {t_s} s \
                 (check the arm parameters)"
            ),
        }
    }
}

impl std::error::Error for WorldError {}

/// `Ok(value)` when `value` is finite and `>= 0`.
pub(crate) fn non_negative(parameter: &'static str, value: f64) -> Result<f64, WorldError> {
    if value.is_finite() && value >= 0.0 {
        Ok(value)
    } else {
        Err(WorldError::InvalidParameter {
            parameter,
            value,
            allowed: "finite and >= 0",
        })
    }
}

/// `Ok(value)` when `value` is finite and `> 0`.
pub(crate) fn positive(parameter: &'static str, value: f64) -> Result<f64, WorldError> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(WorldError::InvalidParameter {
            parameter,
            value,
            allowed: "finite and > 0",
        })
    }
}
