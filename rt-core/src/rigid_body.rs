//! The mass properties of one link: mass, centre of mass and rotational inertia about the
//! centre of mass, in the link's own frame (URDF's `<inertial>` after its `<origin>` is
//! applied).
//!
//! ```
//! use rt_core::{Matrix, RigidBody, Vector};
//! let rod = RigidBody::new(2.0, Vector::<3>::new(0.5, 0.0, 0.0), Matrix::<3>::from_diagonal(&Vector::<3>::new(0.0, 1.0 / 6.0, 1.0 / 6.0)));
//! assert!(rod.validate(0).is_ok());
//! // Two halves rigidly joined weigh the same as the whole.
//! let half = RigidBody::point_mass(1.0, Vector::<3>::zeros());
//! let both = half.merged_with(&half, &Matrix::<3>::identity(), &Vector::<3>::new(1.0, 0.0, 0.0));
//! assert_eq!(both.mass_kg, 2.0);
//! assert_eq!(both.com_m, Vector::<3>::new(0.5, 0.0, 0.0));
//! ```

use crate::{CoreError, Matrix, Vector};

/// Mass properties of a rigid link in the link frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RigidBody {
    /// Mass, kg, finite and >= 0.
    pub mass_kg: f64,
    /// Centre of mass in the link frame, m.
    pub com_m: Vector<3>,
    /// Rotational inertia about the centre of mass, axes of the link frame, kg m^2:
    /// symmetric positive semidefinite (a point mass has all zeros).
    pub inertia_com_kgm2: Matrix<3>,
}

impl RigidBody {
    /// A body of `mass_kg` at `com_m` with inertia `inertia_com_kgm2` about its centre of
    /// mass (not checked here: see [`validate`](Self::validate)).
    ///
    /// ```
    /// use rt_core::{Matrix, RigidBody, Vector};
    /// let b = RigidBody::new(1.0, Vector::<3>::zeros(), Matrix::<3>::identity() * 0.1);
    /// assert_eq!(b.inertia_com_kgm2[(1, 1)], 0.1);
    /// ```
    pub const fn new(mass_kg: f64, com_m: Vector<3>, inertia_com_kgm2: Matrix<3>) -> Self {
        Self {
            mass_kg,
            com_m,
            inertia_com_kgm2,
        }
    }

    /// A point mass, as in the paper's two-link arm (eq. 42).
    ///
    /// ```
    /// use rt_core::{Matrix, RigidBody, Vector};
    /// let p = RigidBody::point_mass(5.0, Vector::<3>::new(0.5, 0.0, 0.0));
    /// assert_eq!(p.inertia_com_kgm2, Matrix::<3>::zeros());
    /// ```
    pub const fn point_mass(mass_kg: f64, com_m: Vector<3>) -> Self {
        Self::new(
            mass_kg,
            com_m,
            Matrix::<3>::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
        )
    }

    /// Checks that the mass is finite and >= 0, the centre of mass finite, and the
    /// inertia finite, symmetric and positive semidefinite (every principal minor >= 0,
    /// up to a rounding allowance of `1e-12` of its own scale). `body` names the link in
    /// the error (0-based index in the chain).
    ///
    /// ```
    /// use rt_core::{CoreError, Matrix, RigidBody, Vector};
    /// let bad = RigidBody::new(1.0, Vector::<3>::zeros(), Matrix::<3>::from_diagonal(&Vector::<3>::new(1.0, -1.0, 1.0)));
    /// assert!(matches!(bad.validate(3), Err(CoreError::InvalidInertia { body: 3, .. })));
    /// assert!(matches!(RigidBody::point_mass(-1.0, Vector::<3>::zeros()).validate(0), Err(CoreError::InvalidMass { .. })));
    /// ```
    pub fn validate(&self, body: usize) -> Result<(), CoreError> {
        if !self.mass_kg.is_finite() || self.mass_kg < 0.0 {
            return Err(CoreError::InvalidMass {
                body,
                value_kg: self.mass_kg,
            });
        }
        if !self.com_m.iter().all(|c| c.is_finite()) {
            return Err(CoreError::InvalidInertia {
                body,
                reason: "the centre of mass is not finite",
            });
        }
        let i = &self.inertia_com_kgm2;
        if !i.iter().all(|c| c.is_finite()) {
            return Err(CoreError::InvalidInertia {
                body,
                reason: "an entry is not finite",
            });
        }
        let scale = i.abs().max();
        let tol = 1e-12 * scale;
        for r in 0..3 {
            for c in r + 1..3 {
                if (i[(r, c)] - i[(c, r)]).abs() > tol {
                    return Err(CoreError::InvalidInertia {
                        body,
                        reason: "the matrix is not symmetric",
                    });
                }
            }
        }
        // Positive semidefinite <=> every principal minor >= 0 (Sylvester's criterion for
        // semidefiniteness needs all of them, not only the leading ones).
        let diag_ok = (0..3).all(|k| i[(k, k)] >= -tol);
        let minor = |a: usize, b: usize| i[(a, a)] * i[(b, b)] - i[(a, b)] * i[(b, a)];
        let minors_ok = [(0, 1), (0, 2), (1, 2)]
            .iter()
            .all(|&(a, b)| minor(a, b) >= -tol * scale);
        if !diag_ok || !minors_ok || i.determinant() < -tol * scale * scale {
            return Err(CoreError::InvalidInertia {
                body,
                reason: "the matrix is not positive semidefinite",
            });
        }
        Ok(())
    }

    /// The body made of `self` and `other` rigidly joined, where `other`'s frame has
    /// orientation `rotation` (other to self) and origin `translation_m` in `self`'s frame:
    /// how a link behind a fixed joint is folded into its parent. Masses add, the centre of
    /// mass is the mass-weighted mean, and the inertias are rotated into `self`'s axes and
    /// moved to the common centre of mass by the parallel-axis theorem. With zero total
    /// mass the centre of mass is the origin.
    ///
    /// ```
    /// use rt_core::{Matrix, RigidBody, Vector};
    /// let a = RigidBody::point_mass(1.0, Vector::<3>::new(-1.0, 0.0, 0.0));
    /// let b = RigidBody::point_mass(1.0, Vector::<3>::new(1.0, 0.0, 0.0));
    /// let ab = a.merged_with(&b, &Matrix::<3>::identity(), &Vector::<3>::zeros());
    /// assert_eq!(ab.inertia_com_kgm2[(2, 2)], 2.0); // two unit masses 1 m from the axis
    /// ```
    pub fn merged_with(
        &self,
        other: &RigidBody,
        rotation: &Matrix<3>,
        translation_m: &Vector<3>,
    ) -> RigidBody {
        let m = self.mass_kg + other.mass_kg;
        let other_com = translation_m + rotation * other.com_m;
        let com = if m > 0.0 {
            (self.com_m * self.mass_kg + other_com * other.mass_kg) / m
        } else {
            Vector::<3>::zeros()
        };
        let shift = |mass: f64, d: Vector<3>| {
            (Matrix::<3>::identity() * d.norm_squared() - d * d.transpose()) * mass
        };
        let inertia = self.inertia_com_kgm2
            + shift(self.mass_kg, self.com_m - com)
            + rotation * other.inertia_com_kgm2 * rotation.transpose()
            + shift(other.mass_kg, other_com - com);
        RigidBody::new(m, com, inertia)
    }
}
