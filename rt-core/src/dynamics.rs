//! Rigid-arm dynamics `M(q) q'' + C(q, q') q' + G(q) = tau + d` (eq. 5).
//!
//! [`Dynamics`] is what the controller and the observer need from a model; [`TwoLinkArm`]
//! is the planar 2-DOF arm of the paper's Section IV (eqs. 42-45, with the printed typos
//! fixed as in `ERRATA.md`).
//!
//! ```
//! use rt_core::{Dynamics, TwoLinkArm, Vector};
//! let arm = TwoLinkArm::PAPER;
//! let q = Vector::<2>::new(0.3, -0.2);
//! let m = arm.inertia(&q);
//! assert!((m[(0, 1)] - m[(1, 0)]).abs() < 1e-12); // Property 2: symmetric
//! ```

use crate::{Matrix, Vector};

/// The three terms of the joint-space dynamics of an `N`-joint arm.
///
/// Implementations must satisfy the paper's Property 1 (`M' - 2C` skew-symmetric) and
/// Property 2 (`M` symmetric positive definite); the tests check both for [`TwoLinkArm`].
pub trait Dynamics<const N: usize> {
    /// Inertia matrix `M(q)`.
    fn inertia(&self, q: &Vector<N>) -> Matrix<N>;
    /// Coriolis and centrifugal matrix `C(q, q')`, in the factorisation that makes
    /// `M' - 2C` skew-symmetric.
    fn coriolis(&self, q: &Vector<N>, qd: &Vector<N>) -> Matrix<N>;
    /// Gravity vector `G(q)`.
    fn gravity(&self, q: &Vector<N>) -> Vector<N>;

    /// `(M(q), C(q, q'), G(q))` at once, what the default [`law_terms`](Self::law_terms)
    /// builds on. The default
    /// calls the three methods; a model whose three terms share work (the forward
    /// kinematics of a [`SerialChain`](crate::SerialChain)) overrides it. Must equal the
    /// three methods' results.
    ///
    /// ```
    /// use rt_core::{Dynamics, TwoLinkArm, Vector};
    /// let (arm, q, qd) = (TwoLinkArm::PAPER, Vector::<2>::new(0.1, 0.2), Vector::<2>::new(1.0, -1.0));
    /// assert_eq!(arm.terms(&q, &qd), (arm.inertia(&q), arm.coriolis(&q, &qd), arm.gravity(&q)));
    /// ```
    fn terms(&self, q: &Vector<N>, qd: &Vector<N>) -> (Matrix<N>, Matrix<N>, Vector<N>) {
        (self.inertia(q), self.coriolis(q, qd), self.gravity(q))
    }

    /// What one tick of the laws evaluates (eqs. 10, 11, 12 and 14): `M(q)` for the
    /// observer's `M^-1`, its bias `C(q, q') q' + G(q)`, and the model part of the sliding
    /// mode law, `M(q) q''_r + C(q, q') q'_r + G(q)` with `q'_r = q'_sr`, `q''_r = q''_sr`.
    /// The default evaluates [`terms`](Self::terms) and the dense products, in the order
    /// the laws always have (so the paper's arm gives the same bits); a
    /// [`SerialChain`](crate::SerialChain) computes `M` by CRBA and both vectors by one
    /// recursion, without forming `C`. Must equal the default up to rounding.
    ///
    /// ```
    /// use rt_core::{Dynamics, TwoLinkArm, Vector};
    /// let (arm, q, qd) = (TwoLinkArm::PAPER, Vector::<2>::new(0.1, 0.2), Vector::<2>::new(1.0, -1.0));
    /// let (qd_r, qdd_r) = (Vector::<2>::new(0.5, 0.3), Vector::<2>::new(1.0, -2.0));
    /// let t = arm.law_terms(&q, &qd, &qd_r, &qdd_r);
    /// let (m, c, g) = arm.terms(&q, &qd);
    /// assert_eq!((t.inertia, t.bias), (m, c * qd + g));
    /// assert_eq!(t.model_torque, m * qdd_r + c * qd_r + g);
    /// ```
    fn law_terms(
        &self,
        q: &Vector<N>,
        qd: &Vector<N>,
        qd_r: &Vector<N>,
        qdd_r: &Vector<N>,
    ) -> LawTerms<N> {
        let (m, c, g) = self.terms(q, qd);
        LawTerms {
            inertia: m,
            bias: c * qd + g,
            model_torque: m * qdd_r + c * qd_r + g,
        }
    }

    /// Forward dynamics: `q'' = M^-1 (tau + d - C q' - G)`, with `generalized_force = tau + d`.
    ///
    /// Returns `None` when `M(q)` is not positive definite (a model that violates
    /// Property 2, or a non-finite state).
    fn acceleration(
        &self,
        q: &Vector<N>,
        qd: &Vector<N>,
        generalized_force: &Vector<N>,
    ) -> Option<Vector<N>> {
        let rhs = generalized_force - self.coriolis(q, qd) * qd - self.gravity(q);
        self.inertia(q).cholesky().map(|chol| chol.solve(&rhs))
    }
}

/// What [`Dynamics::law_terms`] returns: the model quantities of one tick of the laws.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LawTerms<const N: usize> {
    /// `M(q)`, for the observer's `M^-1` (eq. 12).
    pub inertia: Matrix<N>,
    /// `C(q, q') q' + G(q)`, the observer's model of the bias (eq. 11).
    pub bias: Vector<N>,
    /// `M(q) q''_r + C(q, q') q'_r + G(q)`, the model part of the law (eqs. 10, 14).
    pub model_torque: Vector<N>,
}

/// The planar two-link arm of the paper's simulation section (eqs. 42-45).
///
/// Master and slave share this model in the paper. Two instances with different
/// parameters give the "nominal" model the controller uses and the "true" plant, which
/// is how the model error `Delta M, Delta C, Delta G` of eq. 4 is simulated.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TwoLinkArm {
    /// Mass of link 1, kg.
    pub m1_kg: f64,
    /// Mass of link 2, kg.
    pub m2_kg: f64,
    /// Length of link 1, m.
    pub l1_m: f64,
    /// Length of link 2, m.
    pub l2_m: f64,
    /// Gravitational acceleration, m/s^2.
    pub g_mps2: f64,
}

impl TwoLinkArm {
    /// The parameters of Section IV: m1 = 10 kg, m2 = 5 kg, l1 = 0.7 m, l2 = 0.5 m, g = 9.8.
    pub const PAPER: Self = Self {
        m1_kg: 10.0,
        m2_kg: 5.0,
        l1_m: 0.7,
        l2_m: 0.5,
        g_mps2: 9.8,
    };

    /// `h = m2 l1 l2 sin q2`, the coefficient shared by all Coriolis entries (eq. 45).
    fn h(&self, q2: f64) -> f64 {
        self.m2_kg * self.l1_m * self.l2_m * libm::sin(q2)
    }
}

impl Dynamics<2> for TwoLinkArm {
    /// Eq. 42.
    fn inertia(&self, q: &Vector<2>) -> Matrix<2> {
        let Self {
            m1_kg: m1,
            m2_kg: m2,
            l1_m: l1,
            l2_m: l2,
            ..
        } = *self;
        let c2 = libm::cos(q[1]);
        let m11 = (m1 + m2) * l1 * l1 + m2 * l2 * (2.0 * l1 * c2 + l2);
        let m12 = m2 * l2 * l2 + m2 * l1 * l2 * c2;
        let m22 = m2 * l2 * l2;
        Matrix::<2>::new(m11, m12, m12, m22)
    }

    /// Eqs. 43 and 45, with C12 = -h (q1' + q2') (the printed "C21 = -h (q1 + q2')" is a typo).
    fn coriolis(&self, q: &Vector<2>, qd: &Vector<2>) -> Matrix<2> {
        let h = self.h(q[1]);
        Matrix::<2>::new(-h * qd[1], -h * (qd[0] + qd[1]), h * qd[0], 0.0)
    }

    /// Eqs. 44 and 45, with cos(q1) in G1 (the printed cos(q2) is a typo).
    fn gravity(&self, q: &Vector<2>) -> Vector<2> {
        let Self {
            m1_kg: m1,
            m2_kg: m2,
            l1_m: l1,
            l2_m: l2,
            g_mps2: g,
        } = *self;
        let c1 = libm::cos(q[0]);
        let c12 = libm::cos(q[0] + q[1]);
        Vector::<2>::new(((m1 + m2) * l1 * c1 + m2 * l2 * c12) * g, m2 * l2 * c12 * g)
    }
}
