//! The switching function `sw(S)` of the sliding mode laws (eqs. 10 and 14).
//!
//! The paper uses the discontinuous `sgn` in simulation and the boundary-layer
//! saturation of eq. 47 on the real arm; `tanh` is the common smooth alternative.
//!
//! ```
//! use rt_core::{Switching, Vector};
//! let sat = Switching::Saturation { boundary: 0.2 };
//! assert_eq!(sat.apply(0.1), 0.5);
//! assert_eq!(sat.apply(3.0), 1.0);
//! let s = Vector::<2>::new(-1.0, 0.0);
//! assert_eq!(Switching::Sign.apply_vector(&s), Vector::<2>::new(-1.0, 0.0));
//! ```

use crate::{CoreError, Vector};

/// Which switching function multiplies the switching gain.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Switching {
    /// `sgn(S)`, element-wise, with `sgn(0) = 0` (the paper's simulations).
    Sign,
    /// `sat(S)` of eq. 47: `S / Delta` inside the boundary layer `|S| <= Delta`, `±1`
    /// outside. `boundary` is `Delta`.
    Saturation {
        /// Boundary-layer thickness `Delta`, > 0.
        boundary: f64,
    },
    /// `tanh(S / width)`.
    Tanh {
        /// Width of the smooth transition, > 0.
        width: f64,
    },
}

impl Switching {
    /// Checks that the boundary / width is finite and > 0.
    ///
    /// ```
    /// use rt_core::Switching;
    /// assert!(Switching::Saturation { boundary: 0.2 }.validate().is_ok());
    /// assert!(Switching::Tanh { width: 0.0 }.validate().is_err());
    /// ```
    pub fn validate(&self) -> Result<(), CoreError> {
        let (parameter, value) = match *self {
            Self::Sign => return Ok(()),
            Self::Saturation { boundary } => ("Saturation.boundary", boundary),
            Self::Tanh { width } => ("Tanh.width", width),
        };
        if value.is_finite() && value > 0.0 {
            Ok(())
        } else {
            Err(CoreError::NonPositiveBoundary { parameter, value })
        }
    }

    /// The switching function of one scalar. A NaN input gives NaN (the controllers check
    /// their inputs before they get here).
    ///
    /// ```
    /// use rt_core::Switching;
    /// assert_eq!(Switching::Sign.apply(-0.3), -1.0);
    /// assert_eq!(Switching::Sign.apply(0.0), 0.0);
    /// assert!((Switching::Tanh { width: 1.0 }.apply(1.0) - 1.0f64.tanh()).abs() < 1e-15);
    /// ```
    pub fn apply(&self, s: f64) -> f64 {
        match *self {
            Self::Sign => {
                if s > 0.0 {
                    1.0
                } else if s < 0.0 {
                    -1.0
                } else {
                    // 0 stays 0, NaN stays NaN.
                    s
                }
            }
            // Eq. 47, with k = 1 / Delta.
            Self::Saturation { boundary } => (s / boundary).clamp(-1.0, 1.0),
            Self::Tanh { width } => libm::tanh(s / width),
        }
    }

    /// The switching function applied element-wise: `sgn(S)`, `sat(S)` or `tanh(S / w)`.
    ///
    /// ```
    /// use rt_core::{Switching, Vector};
    /// let sat = Switching::Saturation { boundary: 0.5 };
    /// assert_eq!(sat.apply_vector(&Vector::<2>::new(0.25, -2.0)), Vector::<2>::new(0.5, -1.0));
    /// ```
    pub fn apply_vector<const N: usize>(&self, s: &Vector<N>) -> Vector<N> {
        s.map(|si| self.apply(si))
    }
}
