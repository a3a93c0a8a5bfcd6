//! Spatial (6-D) vectors and the spatial inertia of a rigid body, kept as pairs of
//! 3-vectors so that no 6x6 matrix is ever formed.
//!
//! The notation is Featherstone's (*Rigid Body Dynamics Algorithms*, Springer 2008, ch. 2):
//! a motion vector `(w, v)` is an angular velocity and the velocity of the body point that
//! is passing through the coordinate origin; a force vector `(n, f)` is a moment about the
//! origin and a force. All vectors of one computation are in one coordinate frame (the
//! arm's base frame, see [`SerialChain`](crate::SerialChain)).
//!
//! ```text
//! m1 x  m2 = (w1 x w2,            w1 x v2 + v1 x w2)     motion cross product  (2.31)
//! m  x* f  = (w x n + v x f,      w x f)                 force cross product   (2.32)
//! I m      = (I_O w + h x v,      mass v - h x w)        inertia times motion  (2.63)
//! ```
//!
//! with `h = mass c` the first moment of mass about the origin and `I_O` the rotational
//! inertia about the origin.

use crate::{Matrix, Vector};

/// A spatial motion vector: velocity, acceleration, or a joint's motion subspace.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Motion {
    /// Angular part, rad/s (or rad/s^2).
    pub ang: Vector<3>,
    /// Linear part at the coordinate origin, m/s (or m/s^2).
    pub lin: Vector<3>,
}

/// A spatial force vector: a moment about the coordinate origin and a force.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Force {
    /// Moment about the origin, N m.
    pub ang: Vector<3>,
    /// Force, N.
    pub lin: Vector<3>,
}

/// The spatial inertia of a rigid body (or a union of rigid bodies) about the origin of
/// the frame its numbers are expressed in.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Inertia {
    /// Mass, kg.
    pub mass: f64,
    /// First moment of mass `mass * c` about the origin, kg m.
    pub h: Vector<3>,
    /// Rotational inertia about the origin (not about the centre of mass), kg m^2.
    pub rot: Matrix<3>,
}

impl Motion {
    pub const ZERO: Self = Self {
        ang: Vector::<3>::new(0.0, 0.0, 0.0),
        lin: Vector::<3>::new(0.0, 0.0, 0.0),
    };

    /// `self * s`.
    #[inline]
    pub fn scaled(&self, s: f64) -> Self {
        Self {
            ang: self.ang * s,
            lin: self.lin * s,
        }
    }

    /// `self + other`.
    #[inline]
    pub fn plus(&self, other: &Self) -> Self {
        Self {
            ang: self.ang + other.ang,
            lin: self.lin + other.lin,
        }
    }

    /// `self x m` (eq. 2.31): the rate of change of `m` when it is fixed in a body moving
    /// with velocity `self`.
    #[inline]
    pub fn cross_motion(&self, m: &Self) -> Self {
        Self {
            ang: self.ang.cross(&m.ang),
            lin: self.ang.cross(&m.lin) + self.lin.cross(&m.ang),
        }
    }

    /// `self x* f` (eq. 2.32): the rate of change of `f` when it is fixed in a body moving
    /// with velocity `self`.
    #[inline]
    pub fn cross_force(&self, f: &Force) -> Force {
        Force {
            ang: self.ang.cross(&f.ang) + self.lin.cross(&f.lin),
            lin: self.ang.cross(&f.lin),
        }
    }

    /// The same motion in a child frame with orientation `r` (child to parent) and origin
    /// `p` in this frame: `(R^T w, R^T (v + w x p))` (the velocity of the point at the
    /// child's origin).
    #[inline]
    pub fn in_child(&self, r: &Matrix<3>, p: &Vector<3>) -> Self {
        Self {
            ang: r.tr_mul(&self.ang),
            lin: r.tr_mul(&(self.lin + self.ang.cross(p))),
        }
    }

    /// The power `self . f`: a joint torque when `self` is the joint's motion subspace.
    #[inline]
    pub fn dot(&self, f: &Force) -> f64 {
        self.ang.dot(&f.ang) + self.lin.dot(&f.lin)
    }
}

impl Force {
    pub const ZERO: Self = Self {
        ang: Vector::<3>::new(0.0, 0.0, 0.0),
        lin: Vector::<3>::new(0.0, 0.0, 0.0),
    };

    /// The same force in the parent frame of a child frame with orientation `r` (child to
    /// parent) and origin `p`: `(R n + p x R f, R f)`.
    #[inline]
    pub fn in_parent(&self, r: &Matrix<3>, p: &Vector<3>) -> Self {
        let lin = r * self.lin;
        Self {
            ang: r * self.ang + p.cross(&lin),
            lin,
        }
    }

    /// `self + other`.
    #[inline]
    pub fn plus(&self, other: &Self) -> Self {
        Self {
            ang: self.ang + other.ang,
            lin: self.lin + other.lin,
        }
    }
}

impl Inertia {
    pub const ZERO: Self = Self {
        mass: 0.0,
        h: Vector::<3>::new(0.0, 0.0, 0.0),
        rot: Matrix::<3>::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
    };

    /// A body of `mass` with its centre of mass at `com` and rotational inertia `i_com`
    /// about the centre of mass, all in one frame: the parallel-axis theorem moves the
    /// inertia to the origin, `I_O = I_c + mass (|c|^2 1 - c c^T)`.
    #[inline]
    pub fn from_com(mass: f64, com: &Vector<3>, i_com: &Matrix<3>) -> Self {
        let shift = (Matrix::<3>::identity() * com.norm_squared() - com * com.transpose()) * mass;
        Self {
            mass,
            h: com * mass,
            rot: i_com + shift,
        }
    }

    /// `self + other`: the inertia of the two bodies rigidly joined.
    #[inline]
    pub fn plus(&self, other: &Self) -> Self {
        Self {
            mass: self.mass + other.mass,
            h: self.h + other.h,
            rot: self.rot + other.rot,
        }
    }

    /// `I m` (eq. 2.63): the momentum of the body moving with velocity `m`, or the force
    /// that gives it acceleration `m` from rest.
    #[inline]
    pub fn mul(&self, m: &Motion) -> Force {
        Force {
            ang: self.rot * m.ang + self.h.cross(&m.lin),
            lin: m.lin * self.mass - self.h.cross(&m.ang),
        }
    }

    /// `B(v) w` with `B(v) = (v x* I - I v x + (I v) xbar*) / 2`, the body's share of the
    /// Christoffel-consistent Coriolis matrix (Echeandia and Wensing, "Numerical methods to
    /// compute the Coriolis matrix and Christoffel symbols for rigid-body systems", J.
    /// Comput. Nonlinear Dynam. 16(9), 2021, eq. 13), where `f xbar* w = w x* f`.
    /// `momentum` must be `I v`. `B(v) v = v x* I v`, the velocity-product force of RNEA.
    #[inline]
    pub fn coriolis_force(&self, v: &Motion, momentum: &Force, w: &Motion) -> Force {
        let a = v.cross_force(&self.mul(w));
        let b = self.mul(&v.cross_motion(w));
        let c = w.cross_force(momentum);
        Force {
            ang: (a.ang - b.ang + c.ang) * 0.5,
            lin: (a.lin - b.lin + c.lin) * 0.5,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn motion(a: [f64; 6]) -> Motion {
        Motion {
            ang: Vector::<3>::new(a[0], a[1], a[2]),
            lin: Vector::<3>::new(a[3], a[4], a[5]),
        }
    }

    fn body() -> Inertia {
        let i_com = Matrix::<3>::new(0.3, 0.01, -0.02, 0.01, 0.2, 0.03, -0.02, 0.03, 0.25);
        Inertia::from_com(2.5, &Vector::<3>::new(0.1, -0.2, 0.3), &i_com)
    }

    #[test]
    fn power_of_a_cross_product_is_antisymmetric() {
        // m . (w x* f) = -(w x m) . f, the identity behind the skew symmetry of M' - 2C.
        let (m, w) = (
            motion([0.1, 0.2, 0.3, -0.4, 0.5, 0.6]),
            motion([0.7, -0.8, 0.9, 1.0, 1.1, -1.2]),
        );
        let f = body().mul(&motion([1.0, 2.0, -3.0, 0.5, 0.1, 0.2]));
        let lhs = m.dot(&w.cross_force(&f));
        let rhs = -w.cross_motion(&m).dot(&f);
        assert!((lhs - rhs).abs() < 1e-14);
    }

    #[test]
    fn power_is_the_same_in_parent_and_child_frames() {
        // m . f is frame-independent: (m in the child) . (f in the child) equals
        // (m in the parent) . (f in the parent), which ties in_child and in_parent together.
        let r = Matrix::<3>::new(0.0, -1.0, 0.0, 0.6, 0.0, -0.8, 0.8, 0.0, 0.6);
        let p = Vector::<3>::new(0.4, 0.5, -0.6);
        let m_parent = motion([0.3, -0.1, 0.7, 0.2, -0.5, 0.4]);
        let f_child = body().mul(&motion([1.0, 2.0, -3.0, 0.5, 0.1, 0.2]));
        let lhs = m_parent.in_child(&r, &p).dot(&f_child);
        let rhs = m_parent.dot(&f_child.in_parent(&r, &p));
        assert!((lhs - rhs).abs() < 1e-14 * (1.0 + lhs.abs()));
    }

    #[test]
    fn coriolis_force_at_its_own_velocity_is_the_rnea_bias() {
        let (i, v) = (body(), motion([0.3, -0.1, 0.7, 0.2, -0.5, 0.4]));
        let h = i.mul(&v);
        let b = i.coriolis_force(&v, &h, &v);
        let rnea = v.cross_force(&h);
        assert!((b.ang - rnea.ang).norm() + (b.lin - rnea.lin).norm() < 1e-15);
    }
}
