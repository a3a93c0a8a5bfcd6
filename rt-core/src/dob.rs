//! The nonlinear disturbance observer of eqs. 11-13, discretised by forward Euler.
//!
//! ```text
//! z'    = L(q) (C(q, q') q' + G(q) - tau) - L(q) d_hat      (11)
//! d_hat = z + p(q')                                          (11)
//! L(q)  = X^-1 M(q)^-1                                       (12)
//! p(q') = X^-1 q'                                            (13)
//! ```
//!
//! With the plant `M q'' + C q' + G = tau + d` this gives
//! `d_hat' = X^-1 M^-1 (d - d_hat)`: the estimate converges to a slow disturbance
//! whatever `tau` is. Per tick: read [`Dob::estimate`] (uses this tick's `q'`), apply the
//! torque, then [`Dob::advance`] with the torque actually applied.
//!
//! ```
//! use rt_core::{Dob, Matrix, TwoLinkArm, Vector};
//! let x = Matrix::<2>::new(0.02, 0.0, -0.02, 0.02);
//! let mut dob = Dob::new(TwoLinkArm::PAPER, x, 1e-3).expect("X invertible, dt > 0");
//! let qd0 = Vector::<2>::new(0.1, -0.2);
//! dob.reset(&qd0);
//! assert!(dob.estimate(&qd0).norm() < 1e-12); // d_hat(0) = 0
//! ```

use crate::cholesky::Cholesky;
use crate::joint_state::all_finite;
use crate::{CoreError, Dynamics, Matrix, StepFault, Vector};

/// The disturbance observer of eqs. 11-13 on the nominal model `D`, with a constant
/// invertible `X` and a fixed sample time.
#[derive(Clone, Debug)]
pub struct Dob<D, const N: usize> {
    model: D,
    x_inv: Matrix<N>,
    dt_s: f64,
    z: Vector<N>,
}

impl<D: Dynamics<N>, const N: usize> Dob<D, N> {
    /// An observer with gain matrix `X` (any invertible matrix; the paper's LMI (32) is the
    /// design condition, not checked here) updated every `dt_s` seconds. `z` starts at 0;
    /// call [`reset`](Self::reset) with the initial velocity before the first tick.
    ///
    /// The forward-Euler update is stable only while `dt_s` times the largest eigenvalue
    /// of `X^-1 M(q)^-1` stays below 2; that depends on `q` and is the caller's design
    /// check.
    ///
    /// ```
    /// use rt_core::{CoreError, Dob, Matrix, TwoLinkArm};
    /// let singular = Matrix::<2>::new(1.0, 2.0, 2.0, 4.0);
    /// assert!(matches!(Dob::new(TwoLinkArm::PAPER, singular, 1e-3), Err(CoreError::SingularObserverMatrix { .. })));
    /// assert!(matches!(Dob::new(TwoLinkArm::PAPER, Matrix::<2>::identity(), 0.0), Err(CoreError::InvalidTimeStep { .. })));
    /// ```
    pub fn new(model: D, x: Matrix<N>, dt_s: f64) -> Result<Self, CoreError> {
        if !dt_s.is_finite() || dt_s <= 0.0 {
            return Err(CoreError::InvalidTimeStep { dt_s });
        }
        for row in 0..N {
            for col in 0..N {
                let value = x[(row, col)];
                if !value.is_finite() {
                    return Err(CoreError::NonFiniteObserverMatrix { row, col, value });
                }
            }
        }
        let (determinant, x_inv) = lu_inverse(&x);
        let x_inv = x_inv
            .filter(all_finite_matrix)
            .ok_or(CoreError::SingularObserverMatrix { determinant })?;
        Ok(Self {
            model,
            x_inv,
            dt_s,
            z: Vector::zeros(),
        })
    }

    /// `z(0) = -p(q'(0)) = -X^-1 q'(0)`, so that `d_hat(0) = 0`. A non-finite `qd0` sets
    /// `z = 0` instead (the observer must not start from NaN).
    ///
    /// ```
    /// use rt_core::{Dob, Matrix, TwoLinkArm, Vector};
    /// let mut dob = Dob::new(TwoLinkArm::PAPER, Matrix::<2>::identity() * 0.5, 1e-3).expect("valid");
    /// dob.reset(&Vector::<2>::new(1.0, 2.0));
    /// assert_eq!(dob.estimate(&Vector::<2>::new(1.0, 2.0)), Vector::<2>::zeros());
    /// ```
    pub fn reset(&mut self, qd0: &Vector<N>) {
        let z = -(self.x_inv * qd0);
        self.z = if all_finite(&z) { z } else { Vector::zeros() };
    }

    /// Sets `z` so that the estimate at `qd` is `d_hat` (`z = d_hat - X^-1 q'`): the
    /// observer resumes from a held estimate without a jump. Non-finite inputs leave `z`
    /// unchanged.
    ///
    /// ```
    /// use rt_core::{Dob, Matrix, TwoLinkArm, Vector};
    /// let mut dob = Dob::new(TwoLinkArm::PAPER, Matrix::<2>::identity() * 0.5, 1e-3).expect("valid");
    /// let (d_hat, qd) = (Vector::<2>::new(1.0, -2.0), Vector::<2>::new(0.3, 0.1));
    /// dob.anchor(&d_hat, &qd);
    /// assert!((dob.estimate(&qd) - d_hat).norm() < 1e-12);
    /// ```
    pub fn anchor(&mut self, d_hat: &Vector<N>, qd: &Vector<N>) {
        let z = d_hat - self.x_inv * qd;
        if all_finite(&z) {
            self.z = z;
        }
    }

    /// `d_hat = z + X^-1 q'` (eqs. 11 and 13), N m.
    ///
    /// ```
    /// use rt_core::{Dob, Matrix, TwoLinkArm, Vector};
    /// let dob = Dob::new(TwoLinkArm::PAPER, Matrix::<2>::identity() * 0.5, 1e-3).expect("valid");
    /// assert_eq!(dob.estimate(&Vector::<2>::new(1.0, 0.0)), Vector::<2>::new(2.0, 0.0));
    /// ```
    pub fn estimate(&self, qd: &Vector<N>) -> Vector<N> {
        self.z + self.x_inv * qd
    }

    /// One forward-Euler step of `z` (eq. 11, with `L` of eq. 12) over `dt_s`, using the
    /// torque actually applied during the tick. On error `z` is left unchanged.
    ///
    /// ```
    /// use rt_core::{Dob, Dynamics, Matrix, StepFault, TwoLinkArm, Vector};
    /// let arm = TwoLinkArm::PAPER;
    /// let mut dob = Dob::new(arm, Matrix::<2>::identity() * 0.02, 1e-3).expect("valid");
    /// let (q, qd) = (Vector::<2>::zeros(), Vector::<2>::zeros());
    /// dob.reset(&qd);
    /// // The arm stays still while tau = G - [1, 1]: the plant says d = [1, 1].
    /// let tau = arm.gravity(&q) - Vector::<2>::new(1.0, 1.0);
    /// for _ in 0..5000 {
    ///     dob.advance(&q, &qd, &tau).expect("finite inputs");
    /// }
    /// assert!((dob.estimate(&qd) - Vector::<2>::new(1.0, 1.0)).norm() < 1e-6);
    /// assert_eq!(dob.advance(&q, &Vector::<2>::new(f64::NAN, 0.0), &tau), Err(StepFault::NonFiniteInput));
    /// ```
    pub fn advance(
        &mut self,
        q: &Vector<N>,
        qd: &Vector<N>,
        tau_applied: &Vector<N>,
    ) -> Result<(), StepFault> {
        if !all_finite(q) || !all_finite(qd) || !all_finite(tau_applied) {
            return Err(StepFault::NonFiniteInput);
        }
        let (m, c, g) = self.model.terms(q, qd);
        let inertia = Cholesky::new(&m).ok_or(StepFault::InertiaNotPositiveDefinite)?;
        self.advance_with(&inertia, &(c * qd + g), qd, tau_applied)
    }

    /// [`advance`](Self::advance) with `M` (factorised) and the bias `C q' + G` already
    /// evaluated at this tick's state (the SMC-DOB evaluates them once for the law and the
    /// observer, by [`Dynamics::law_terms`]).
    pub(crate) fn advance_with(
        &mut self,
        inertia: &Cholesky<N>,
        bias: &Vector<N>,
        qd: &Vector<N>,
        tau_applied: &Vector<N>,
    ) -> Result<(), StepFault> {
        let d_hat = self.estimate(qd);
        // Eqs. 11-12: z' = X^-1 M^-1 (C q' + G - tau - d_hat).
        let z_dot = self.x_inv * inertia.solve(&(bias - tau_applied - d_hat));
        let z = self.z + z_dot * self.dt_s;
        if !all_finite(&z) {
            return Err(StepFault::NonFiniteObserverState);
        }
        self.z = z;
        Ok(())
    }

    /// The nominal model the observer uses.
    ///
    /// ```
    /// use rt_core::{Dob, Matrix, TwoLinkArm};
    /// let dob = Dob::new(TwoLinkArm::PAPER, Matrix::<2>::identity(), 1e-3).expect("valid");
    /// assert_eq!(*dob.model(), TwoLinkArm::PAPER);
    /// ```
    pub fn model(&self) -> &D {
        &self.model
    }

    /// `X^-1`, as computed by LU at construction.
    ///
    /// ```
    /// use rt_core::{Dob, Matrix, TwoLinkArm};
    /// let dob = Dob::new(TwoLinkArm::PAPER, Matrix::<2>::identity() * 0.5, 1e-3).expect("valid");
    /// assert_eq!(*dob.x_inv(), Matrix::<2>::identity() * 2.0);
    /// ```
    pub fn x_inv(&self) -> &Matrix<N> {
        &self.x_inv
    }

    /// The observer sample time, s.
    ///
    /// ```
    /// use rt_core::{Dob, Matrix, TwoLinkArm};
    /// let dob = Dob::new(TwoLinkArm::PAPER, Matrix::<2>::identity(), 1e-3).expect("valid");
    /// assert_eq!(dob.dt_s(), 1e-3);
    /// ```
    pub fn dt_s(&self) -> f64 {
        self.dt_s
    }
}

/// `det(X)` and `X^-1` by Gauss-Jordan elimination with partial pivoting (an LU
/// factorisation). `None` when a pivot is exactly zero. Construction only: nalgebra's own
/// LU needs typenum bounds a const-generic `N` cannot name.
fn lu_inverse<const N: usize>(x: &Matrix<N>) -> (f64, Option<Matrix<N>>) {
    let mut a = *x;
    let mut inv = Matrix::<N>::identity();
    let mut det = 1.0;
    for col in 0..N {
        let mut pivot = col;
        for row in col + 1..N {
            if a[(row, col)].abs() > a[(pivot, col)].abs() {
                pivot = row;
            }
        }
        if a[(pivot, col)] == 0.0 {
            return (0.0, None);
        }
        if pivot != col {
            a.swap_rows(pivot, col);
            inv.swap_rows(pivot, col);
            det = -det;
        }
        let p = a[(col, col)];
        det *= p;
        for j in 0..N {
            a[(col, j)] /= p;
            inv[(col, j)] /= p;
        }
        for row in 0..N {
            let factor = a[(row, col)];
            if row != col && factor != 0.0 {
                for j in 0..N {
                    a[(row, j)] -= factor * a[(col, j)];
                    inv[(row, j)] -= factor * inv[(col, j)];
                }
            }
        }
    }
    (det, Some(inv))
}

fn all_finite_matrix<const N: usize>(m: &Matrix<N>) -> bool {
    m.iter().all(|x| x.is_finite())
}
