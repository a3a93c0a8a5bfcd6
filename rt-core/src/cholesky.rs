//! A small Cholesky factorisation `M = L L^T` for the per-tick `M^-1 v` of the observer
//! (eq. 12).
//!
//! Plain loops over a fixed-size matrix with stored reciprocal pivots, so the per-tick
//! substitutions multiply instead of divide; same contract as nalgebra's `Cholesky`:
//! `None` unless every pivot is a finite number > 0.

use crate::{Matrix, Vector};

/// The lower-triangular factor `L` of a symmetric positive definite `M` (only the lower
/// triangle of `M` is read).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Cholesky<const N: usize> {
    l: Matrix<N>,
    /// `1 / L_ii`: the substitutions multiply instead of dividing (divisions dominate the
    /// dependency chain of a 6x6 solve).
    inv_diag: Vector<N>,
}

impl<const N: usize> Cholesky<N> {
    /// `None` when `M` is not positive definite (a pivot `<= 0`) or not finite.
    pub fn new(m: &Matrix<N>) -> Option<Self> {
        let mut l = Matrix::<N>::zeros();
        let mut inv_diag = Vector::<N>::zeros();
        for j in 0..N {
            let mut pivot = m[(j, j)];
            for k in 0..j {
                pivot -= l[(j, k)] * l[(j, k)];
            }
            if pivot.is_nan() || pivot <= 0.0 || pivot == f64::INFINITY {
                return None;
            }
            let l_jj = libm::sqrt(pivot);
            l[(j, j)] = l_jj;
            inv_diag[j] = 1.0 / l_jj;
            for i in j + 1..N {
                let mut s = m[(i, j)];
                for k in 0..j {
                    s -= l[(i, k)] * l[(j, k)];
                }
                l[(i, j)] = s * inv_diag[j];
            }
        }
        Some(Self { l, inv_diag })
    }

    /// `M^-1 b`, by forward then backward substitution.
    pub fn solve(&self, b: &Vector<N>) -> Vector<N> {
        let l = &self.l;
        let mut y = *b;
        for i in 0..N {
            let mut s = y[i];
            for k in 0..i {
                s -= l[(i, k)] * y[k];
            }
            y[i] = s * self.inv_diag[i];
        }
        for i in (0..N).rev() {
            let mut s = y[i];
            for k in i + 1..N {
                s -= l[(k, i)] * y[k];
            }
            y[i] = s * self.inv_diag[i];
        }
        y
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_nalgebra_on_random_spd_matrices() {
        let mut seed = 7u64;
        let mut next = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        for _ in 0..500 {
            let a = Matrix::<6>::from_fn(|_, _| next());
            let m = a * a.transpose() + Matrix::<6>::identity() * 0.1;
            let b = Vector::<6>::from_fn(|_, _| next());
            let ours = Cholesky::new(&m).expect("SPD").solve(&b);
            let theirs = m.cholesky().expect("SPD").solve(&b);
            assert!((ours - theirs).norm() < 1e-10 * (theirs.norm() + 1.0));
            assert!((m * ours - b).norm() < 1e-10);
        }
    }

    #[test]
    fn rejects_indefinite_and_non_finite_matrices() {
        assert!(Cholesky::new(&Matrix::<2>::new(1.0, 2.0, 2.0, 1.0)).is_none());
        assert!(Cholesky::new(&Matrix::<2>::new(0.0, 0.0, 0.0, 1.0)).is_none());
        assert!(Cholesky::new(&Matrix::<2>::new(f64::NAN, 0.0, 0.0, 1.0)).is_none());
        assert!(Cholesky::new(&Matrix::<2>::new(f64::INFINITY, 0.0, 0.0, 1.0)).is_none());
        assert!(Cholesky::new(&Matrix::<1>::new(-1.0)).is_none());
        assert!(Cholesky::new(&Matrix::<1>::new(4.0)).is_some());
    }
}
