//! Disturbance torques `d_ext(t, q, q')` acting on the plant (the `d` of eq. 5 that is not
//! model error).
//!
//! Each profile is evaluated inside the RK4 sub-steps, at the sub-step time and with the
//! sub-step state, so state-dependent terms such as friction are integrated as part of the
//! dynamics rather than held over a tick.
//!
//! The sign convention is the plant's (eq. 5): `M q'' + C q' + G = tau + d`, so a positive
//! entry pushes the joint in its positive direction and friction comes out negative for a
//! positive velocity.
//!
//! ```
//! use plant_sim::{Disturbance, DisturbanceSum, DisturbanceTerm, Friction, Sinusoid};
//! use rt_core::Vector;
//! let d = DisturbanceSum::<2>::from_terms([
//!     DisturbanceTerm::Sinusoid(Sinusoid {
//!         amplitude_nm: Vector::<2>::new(1.0, 0.0),
//!         frequency_hz: 0.5,
//!         phase_rad: 0.0,
//!     }),
//!     DisturbanceTerm::Friction(Friction {
//!         viscous_nm_s_per_rad: Vector::<2>::new(0.5, 0.5),
//!         coulomb_nm: Vector::<2>::new(0.0, 0.0),
//!         velocity_scale_rad_s: 0.01,
//!     }),
//! ])
//! .expect("two terms");
//! let q = Vector::<2>::zeros();
//! let qd = Vector::<2>::new(0.0, 2.0);
//! let tau = d.torque(0.5, &q, &qd); // sin(2 pi 0.5 * 0.5) = 1 on joint 1; -0.5 * 2 on joint 2
//! assert!((tau[0] - 1.0).abs() < 1e-12 && (tau[1] + 1.0).abs() < 1e-12);
//! ```

use core::f64::consts::PI;

use rt_core::Vector;

use crate::PlantError;

/// The most terms a [`DisturbanceSum`] holds (fixed so the sum lives without allocation).
pub const MAX_DISTURBANCE_TERMS: usize = 8;

/// A torque acting on the joints as a function of time and the plant's state.
pub trait Disturbance<const N: usize> {
    /// The disturbance torque at time `t_s` (s) in state `(q, qd)`, N m per joint.
    fn torque(&self, t_s: f64, q: &Vector<N>, qd: &Vector<N>) -> Vector<N>;
}

/// No disturbance at all.
///
/// ```
/// use plant_sim::{Disturbance, NoDisturbance};
/// use rt_core::Vector;
/// let z = Vector::<2>::zeros();
/// assert_eq!(NoDisturbance.torque(3.0, &z, &z), z);
/// ```
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct NoDisturbance;

impl<const N: usize> Disturbance<N> for NoDisturbance {
    fn torque(&self, _t_s: f64, _q: &Vector<N>, _qd: &Vector<N>) -> Vector<N> {
        Vector::zeros()
    }
}

/// One sinusoid per joint, all at the same frequency and phase:
/// `d_i(t) = amplitude_i sin(2 pi f t + phase)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sinusoid<const N: usize> {
    /// Amplitude per joint, N m (0 leaves a joint alone; negative flips its sign).
    pub amplitude_nm: Vector<N>,
    /// Frequency, Hz, >= 0.
    pub frequency_hz: f64,
    /// Phase at t = 0, rad.
    pub phase_rad: f64,
}

impl<const N: usize> Sinusoid<N> {
    fn validate(&self) -> Result<(), PlantError> {
        if let Some(&a) = self.amplitude_nm.iter().find(|a| !a.is_finite()) {
            return Err(PlantError::InvalidParameter {
                parameter: "Sinusoid.amplitude_nm",
                value: a,
                allowed: "finite values",
            });
        }
        if !(self.frequency_hz.is_finite() && self.frequency_hz >= 0.0) {
            return Err(PlantError::InvalidParameter {
                parameter: "Sinusoid.frequency_hz",
                value: self.frequency_hz,
                allowed: "finite and >= 0",
            });
        }
        if !self.phase_rad.is_finite() {
            return Err(PlantError::InvalidParameter {
                parameter: "Sinusoid.phase_rad",
                value: self.phase_rad,
                allowed: "finite",
            });
        }
        Ok(())
    }
}

impl<const N: usize> Disturbance<N> for Sinusoid<N> {
    fn torque(&self, t_s: f64, _q: &Vector<N>, _qd: &Vector<N>) -> Vector<N> {
        self.amplitude_nm * (2.0 * PI * self.frequency_hz * t_s + self.phase_rad).sin()
    }
}

/// Viscous plus Coulomb joint friction, as a disturbance torque:
/// `d_i = -(b_i q'_i + F_c,i tanh(q'_i / v_s))`.
///
/// The Coulomb term's `sgn(q')` is smoothed with `tanh(q' / v_s)`: an exact sign would
/// make the plant's right-hand side discontinuous at `q' = 0`, which RK4 integrates badly
/// (the step straddles the switch) and which no real joint has (friction has a
/// pre-sliding regime). With `v_s` small against the motion's velocities the smoothed law
/// is within `1 - tanh(3) = 0.5 %` of the full Coulomb torque once `|q'| > 3 v_s`. Keep
/// `F_c / v_s` (its stiffness in N m s/rad) below about `2 M / h_substep` or the RK4
/// sub-step becomes unstable.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Friction<const N: usize> {
    /// Viscous coefficient `b` per joint, N m s/rad, >= 0.
    pub viscous_nm_s_per_rad: Vector<N>,
    /// Coulomb level `F_c` per joint, N m, >= 0.
    pub coulomb_nm: Vector<N>,
    /// Velocity scale `v_s` of the tanh smoothing, rad/s, > 0.
    pub velocity_scale_rad_s: f64,
}

impl<const N: usize> Friction<N> {
    fn validate(&self) -> Result<(), PlantError> {
        let nonneg =
            |parameter, v: &Vector<N>| match v.iter().find(|x| !(x.is_finite() && **x >= 0.0)) {
                Some(&value) => Err(PlantError::InvalidParameter {
                    parameter,
                    value,
                    allowed: "finite and >= 0",
                }),
                None => Ok(()),
            };
        nonneg("Friction.viscous_nm_s_per_rad", &self.viscous_nm_s_per_rad)?;
        nonneg("Friction.coulomb_nm", &self.coulomb_nm)?;
        if !(self.velocity_scale_rad_s.is_finite() && self.velocity_scale_rad_s > 0.0) {
            return Err(PlantError::InvalidParameter {
                parameter: "Friction.velocity_scale_rad_s",
                value: self.velocity_scale_rad_s,
                allowed: "finite and > 0",
            });
        }
        Ok(())
    }
}

impl<const N: usize> Disturbance<N> for Friction<N> {
    fn torque(&self, _t_s: f64, _q: &Vector<N>, qd: &Vector<N>) -> Vector<N> {
        let inv_vs = 1.0 / self.velocity_scale_rad_s;
        Vector::from_fn(|i, _| {
            -(self.viscous_nm_s_per_rad[i] * qd[i] + self.coulomb_nm[i] * (qd[i] * inv_vs).tanh())
        })
    }
}

/// One term of a [`DisturbanceSum`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum DisturbanceTerm<const N: usize> {
    /// The paper's eq. 46 on every joint: `sin(pi t)` for `t < 10 s`, `5 sin(pi t)` after.
    PaperEq46,
    /// A sinusoid per joint.
    Sinusoid(Sinusoid<N>),
    /// Viscous + smoothed Coulomb friction.
    Friction(Friction<N>),
}

impl<const N: usize> DisturbanceTerm<N> {
    fn validate(&self) -> Result<(), PlantError> {
        match self {
            Self::PaperEq46 => Ok(()),
            Self::Sinusoid(s) => s.validate(),
            Self::Friction(f) => f.validate(),
        }
    }
}

/// Eq. 46: `d = sin(pi t)` for `t < 10`, `5 sin(pi t)` for `t >= 10`, on every joint.
///
/// ```
/// use plant_sim::disturbance::paper_eq46;
/// assert!((paper_eq46(0.5) - 1.0).abs() < 1e-12);
/// assert!((paper_eq46(10.5) - 5.0).abs() < 1e-12);
/// ```
pub fn paper_eq46(t_s: f64) -> f64 {
    let amplitude = if t_s < 10.0 { 1.0 } else { 5.0 };
    amplitude * (PI * t_s).sin()
}

impl<const N: usize> Disturbance<N> for DisturbanceTerm<N> {
    fn torque(&self, t_s: f64, q: &Vector<N>, qd: &Vector<N>) -> Vector<N> {
        match self {
            Self::PaperEq46 => Vector::repeat(paper_eq46(t_s)),
            Self::Sinusoid(s) => s.torque(t_s, q, qd),
            Self::Friction(f) => f.torque(t_s, q, qd),
        }
    }
}

/// The sum of up to [`MAX_DISTURBANCE_TERMS`] terms; with none it is no disturbance.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct DisturbanceSum<const N: usize> {
    terms: heapless::Vec<DisturbanceTerm<N>, MAX_DISTURBANCE_TERMS>,
}

impl<const N: usize> DisturbanceSum<N> {
    /// No disturbance.
    ///
    /// ```
    /// use plant_sim::{Disturbance, DisturbanceSum};
    /// use rt_core::Vector;
    /// let z = Vector::<2>::zeros();
    /// assert_eq!(DisturbanceSum::<2>::none().torque(1.0, &z, &z), z);
    /// ```
    pub fn none() -> Self {
        Self::default()
    }

    /// The sum of `terms`, after checking each one's parameters and the count.
    ///
    /// ```
    /// use plant_sim::{DisturbanceSum, DisturbanceTerm};
    /// assert!(DisturbanceSum::<2>::from_terms([DisturbanceTerm::PaperEq46; 9]).is_err());
    /// ```
    pub fn from_terms(
        terms: impl IntoIterator<Item = DisturbanceTerm<N>>,
    ) -> Result<Self, PlantError> {
        let mut sum = Self::none();
        for term in terms {
            term.validate()?;
            sum.terms
                .push(term)
                .map_err(|_| PlantError::TooManyDisturbanceTerms {
                    max: MAX_DISTURBANCE_TERMS,
                })?;
        }
        Ok(sum)
    }

    /// The terms, in the order they were given.
    pub fn terms(&self) -> &[DisturbanceTerm<N>] {
        &self.terms
    }
}

impl<const N: usize> Disturbance<N> for DisturbanceSum<N> {
    fn torque(&self, t_s: f64, q: &Vector<N>, qd: &Vector<N>) -> Vector<N> {
        self.terms
            .iter()
            .fold(Vector::zeros(), |acc, term| acc + term.torque(t_s, q, qd))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eq46_switches_amplitude_at_ten_seconds() {
        let z = Vector::<2>::zeros();
        let d = DisturbanceTerm::<2>::PaperEq46;
        assert!((d.torque(9.5, &z, &z)[0] - (PI * 9.5).sin()).abs() < 1e-12);
        assert!((d.torque(10.5, &z, &z)[1] - 5.0 * (PI * 10.5).sin()).abs() < 1e-12);
    }

    #[test]
    fn friction_opposes_motion_and_saturates() {
        let f = Friction::<1> {
            viscous_nm_s_per_rad: Vector::<1>::new(0.0),
            coulomb_nm: Vector::<1>::new(2.0),
            velocity_scale_rad_s: 0.01,
        };
        let z = Vector::<1>::zeros();
        assert!((f.torque(0.0, &z, &Vector::<1>::new(1.0))[0] + 2.0).abs() < 1e-9);
        assert!((f.torque(0.0, &z, &Vector::<1>::new(-1.0))[0] - 2.0).abs() < 1e-9);
        assert_eq!(f.torque(0.0, &z, &z)[0], 0.0);
    }

    #[test]
    fn invalid_friction_is_rejected_by_name() {
        let f = Friction::<1> {
            viscous_nm_s_per_rad: Vector::<1>::new(-1.0),
            coulomb_nm: Vector::<1>::new(0.0),
            velocity_scale_rad_s: 0.01,
        };
        let err = DisturbanceSum::from_terms([DisturbanceTerm::Friction(f)]).unwrap_err();
        assert!(
            err.to_string()
                .contains("Friction.viscous_nm_s_per_rad = -1")
        );
    }
}
