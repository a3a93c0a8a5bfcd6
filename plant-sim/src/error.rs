//! The one error type of `plant-sim`.
//!
//! Configuration errors (bad sub-step count, too many disturbance terms, a parameter of a
//! disturbance or world model out of range, a malformed trajectory table) come out of
//! constructors; the only run-time errors are a plant or master-arm state that stopped
//! being finite or an inertia matrix that lost positive definiteness, both of which mean
//! the simulated world has diverged.
//!
//! ```
//! use plant_sim::PlantError;
//! let e = PlantError::InvalidSubsteps { value: 0 };
//! assert!(e.to_string().contains("substeps = 0"));
//! let e = PlantError::InvalidParameter {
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

/// Why the plant, a disturbance, a trajectory or a world model (contact, force sensor,
/// surgeon, master arm) could not be built or advanced.
#[derive(Clone, Debug, PartialEq)]
pub enum PlantError {
    /// The number of RK4 sub-steps per controller tick is outside `1..=MAX_SUBSTEPS`.
    InvalidSubsteps {
        /// The rejected value.
        value: u32,
    },
    /// The integration step is not finite or not > 0.
    InvalidTimeStep {
        /// The rejected value, s.
        dt_s: f64,
    },
    /// More disturbance terms than [`MAX_DISTURBANCE_TERMS`](crate::MAX_DISTURBANCE_TERMS).
    TooManyDisturbanceTerms {
        /// The maximum allowed.
        max: usize,
    },
    /// A parameter of a disturbance or a world model is out of range (construction time).
    InvalidParameter {
        /// Which parameter, as `Type.field`.
        parameter: &'static str,
        /// The rejected value.
        value: f64,
        /// What is allowed, in words.
        allowed: &'static str,
    },
    /// The plant's state (or the acceleration computed from it) is NaN or infinite: the
    /// closed loop has diverged.
    NonFiniteState {
        /// Simulation time at which it was detected, s.
        t_s: f64,
    },
    /// The true arm's `M(q)` is not positive definite at the current state (Property 2
    /// violated), so the forward dynamics have no solution.
    InertiaNotPositiveDefinite {
        /// Simulation time at which it was detected, s.
        t_s: f64,
    },
    /// The simulated master arm's state became NaN or infinite.
    MasterArmNonFiniteState {
        /// Time at which it was detected, s.
        t_s: f64,
    },
    /// The master arm's `M(q)` is not positive definite (Property 2 violated).
    MasterArmInertiaNotPositiveDefinite {
        /// Time at which it was detected, s.
        t_s: f64,
    },
    /// A trajectory table could not be read.
    Trajectory {
        /// 1-based line number in the table's text (0 when the error is about the whole
        /// table).
        line: usize,
        /// What is wrong, and what is allowed.
        reason: String,
    },
}

impl fmt::Display for PlantError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::InvalidSubsteps { value } => write!(
                f,
                "substeps = {value}: the number of RK4 sub-steps per tick must be 1 to {}",
                crate::plant::MAX_SUBSTEPS
            ),
            Self::InvalidTimeStep { dt_s } => write!(
                f,
                "dt_s = {dt_s}: the plant's integration step must be finite and > 0 s"
            ),
            Self::TooManyDisturbanceTerms { max } => {
                write!(f, "too many disturbance terms: at most {max} are allowed")
            }
            Self::InvalidParameter {
                parameter,
                value,
                allowed,
            } => write!(f, "{parameter} = {value}: allowed is {allowed}"),
            Self::NonFiniteState { t_s } => write!(
                f,
                "the plant state became non-finite at t = {t_s:.6} s: the closed loop diverged \
                 (check the rate against Lambda * h < 2, the gains and the torque limit)"
            ),
            Self::InertiaNotPositiveDefinite { t_s } => write!(
                f,
                "the true arm's inertia matrix is not positive definite at t = {t_s:.6} s \
                 (check the arm parameters)"
            ),
            Self::MasterArmNonFiniteState { t_s } => write!(
                f,
                "the simulated master arm's state became non-finite at t = {t_s} s \
                 (check the surgeon gains, the feedback force and the step size)"
            ),
            Self::MasterArmInertiaNotPositiveDefinite { t_s } => write!(
                f,
                "the master arm's inertia matrix is not positive definite at t = {t_s} s \
                 (check the arm parameters)"
            ),
            Self::Trajectory { line: 0, reason } => write!(f, "trajectory table: {reason}"),
            Self::Trajectory { line, reason } => {
                write!(f, "trajectory table, line {line}: {reason}")
            }
        }
    }
}

impl std::error::Error for PlantError {}

/// `Ok(value)` when `value` is finite and `>= 0`.
pub(crate) fn non_negative(parameter: &'static str, value: f64) -> Result<f64, PlantError> {
    if value.is_finite() && value >= 0.0 {
        Ok(value)
    } else {
        Err(PlantError::InvalidParameter {
            parameter,
            value,
            allowed: "finite and >= 0",
        })
    }
}

/// `Ok(value)` when `value` is finite and `> 0`.
pub(crate) fn positive(parameter: &'static str, value: f64) -> Result<f64, PlantError> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(PlantError::InvalidParameter {
            parameter,
            value,
            allowed: "finite and > 0",
        })
    }
}
