//! Rigid-body dynamics of a serial chain of `N` revolute or prismatic joints: the model a
//! URDF arm becomes, implementing [`Dynamics`] so that [`Smc`](crate::Smc),
//! [`Dob`](crate::Dob) and [`SmcDob`](crate::SmcDob) run on it as they do on
//! [`TwoLinkArm`](crate::TwoLinkArm).
//!
//! `M`, `C` and `G` are computed in the base frame, in Featherstone's spatial notation (see
//! `spatial.rs`), from the quantities of one forward pass over the chain: for body `k`, its
//! joint's motion subspace `S_k` (`(z_k, p_k x z_k)` for a revolute joint with axis `z_k`
//! through `p_k`, `(0, z_k)` for a prismatic one) and its spatial inertia `I_k`. With
//! `v_k = sum_{j<=k} S_j q'_j` the body velocities and `a_0 = (0, -g)` the base
//! acceleration that stands in for gravity:
//!
//! ```text
//! M_ij   = S_i . Ic_max(i,j) S_j,    Ic_k = sum_{l>=k} I_l                  (CRBA)
//! G_i    = S_i . Ic_i a_0
//! w_k    = w_{k-1} + S_k q'_r,k                                           (modified RNEA,
//! a_k    = a_{k-1} + S_k q''_r,k + v_k x S_k q'_r,k                        Slotine-Li /
//! f_k    = I_k a_k + B_k(v_k) w_k                                          Niemeyer-Slotine)
//! tau_i  = S_i . sum_{k>=i} f_k      = (M q''_r + C q'_r + G)_i
//! C_ij   = S_i . sum_{k>=max(i,j)} [ I_k (v_j x S_j) + B_k(v_k) S_j ]
//! ```
//!
//! `B_k(v) = (v x* I_k - I_k v x + (I_k v) xbar*) / 2` (Echeandia and Wensing 2021, eq. 13)
//! makes `C` the Christoffel-consistent factorisation: `C(q, x) y = C(q, y) x` and
//! `M' - 2C` is skew-symmetric (the paper's Property 1), because
//! `M' - 2C = sum_k J_k'^T I_k J_k - J_k^T I_k J_k' - J_k^T ((I_k v_k) xbar*) J_k` and each
//! of the three terms is skew. With `q'_r = q'` the modified RNEA is plain RNEA
//! (`B(v) v = v x* I v`), i.e. the inverse dynamics. The two public RNEAs
//! ([`inverse_dynamics`](SerialChain::inverse_dynamics),
//! [`slotine_li`](SerialChain::slotine_li)) run the same recursion in link frames instead
//! (each body's inertia is constant there, so only vectors are transformed, which is
//! cheaper than moving six inertias to the base). [`Dynamics::law_terms`], which needs the
//! base-frame inertias for `M` anyway, runs it in the base frame, where the backward pass
//! only adds. The tests check the routes against each other and against Pinocchio.
//!
//! References: R. Featherstone, *Rigid Body Dynamics Algorithms*, Springer 2008, ch. 5-6;
//! G. Niemeyer and J.-J. E. Slotine, "Performance in adaptive manipulator control", IJRR
//! 10(2), 1991; S. Echeandia and P. M. Wensing, J. Comput. Nonlinear Dynam. 16(9), 2021.
//!
//! ```
//! use rt_core::{Dynamics, Joint, JointKind, RigidBody, SerialChain, TwoLinkArm, Vector};
//! // The paper's two-link arm: point masses at the link ends, axes along -y, gravity -z.
//! let joint = |x| Joint::from_urdf_origin(JointKind::Revolute, [x, 0.0, 0.0], [0.0; 3], [0.0, -1.0, 0.0]);
//! let arm = SerialChain::new(
//!     [joint(0.0), joint(0.7)],
//!     [RigidBody::point_mass(10.0, Vector::<3>::new(0.7, 0.0, 0.0)), RigidBody::point_mass(5.0, Vector::<3>::new(0.5, 0.0, 0.0))],
//!     Vector::<3>::new(0.0, 0.0, -9.8),
//! ).expect("valid chain");
//! let q = Vector::<2>::new(0.3, -0.4);
//! let paper = TwoLinkArm::PAPER;
//! assert!((arm.inertia(&q) - paper.inertia(&q)).norm() < 1e-12);
//! assert!((arm.gravity(&q) - paper.gravity(&q)).norm() < 1e-12);
//! ```

use crate::spatial::{Force, Inertia, Motion};
use crate::{CoreError, Dynamics, Joint, JointKind, LawTerms, Matrix, RigidBody, Vector};

/// A serial chain of `N` revolute or prismatic joints, each carrying one rigid body.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SerialChain<const N: usize> {
    joints: [Joint; N],
    bodies: [RigidBody; N],
    /// Per joint, its placement in aligned frames (see [`AlignedJoint`]), computed once.
    aligned: [AlignedJoint; N],
    /// `bodies` in their aligned link frames, as spatial inertias about the frames'
    /// origins (for the link-frame RNEA).
    local: [Inertia; N],
    /// `bodies` in their aligned link frames (for the base-frame placement).
    aligned_bodies: [RigidBody; N],
    gravity_mps2: Vector<3>,
}

/// Joint `k` in aligned frames. Each link frame `k` is turned by a constant rotation
/// `A_k` with `A_k e_z = axis_k` (the base frame is not turned), so that every joint
/// rotates about, or slides along, its own `z`: `Rot(a, q) = A Rz(q) A^T` gives
/// `T_(k-1)'k'(q) = E'_k Rz(q)` at `A_(k-1)^T p_k` (revolute) and `E'_k` at
/// `A_(k-1)^T p_k + E'_k e_z q` (prismatic), with `E'_k = A_(k-1)^T E_k A_k`. A joint's
/// motion subspace is then `(e_z, 0)` or `(0, e_z)`: the recursions add one number where a
/// general axis takes a 3-vector product, and `Rz(q)` costs 12 products where Rodrigues'
/// formula for a general axis takes 18 and the sums. With every axis along `z` already
/// (URDF from DH parameters, such as the PUMA's), `A_k = 1` and `E'_k = E_k` exactly.
#[derive(Clone, Copy, Debug, PartialEq)]
struct AlignedJoint {
    kind: JointKind,
    /// `E'_k`: the aligned child frame's orientation in the aligned parent frame at
    /// `q = 0`.
    e: Matrix<3>,
    /// The joint origin in the aligned parent frame, m.
    origin: Vector<3>,
}

impl AlignedJoint {
    /// The child's orientation in the parent and its origin there, at `q`.
    #[inline]
    fn transform(&self, q: f64) -> (Matrix<3>, Vector<3>) {
        let e = &self.e;
        match self.kind {
            JointKind::Revolute => {
                let (sin, cos) = libm::sincos(q);
                let (x, y) = (e.column(0), e.column(1));
                let rot = Matrix::<3>::from_columns(&[
                    x * cos + y * sin,
                    y * cos - x * sin,
                    e.column(2).into_owned(),
                ]);
                (rot, self.origin)
            }
            JointKind::Prismatic => (*e, self.origin + e.column(2) * q),
        }
    }

    /// `m + S rate`, with `S = (e_z, 0)` (revolute) or `(0, e_z)` (prismatic).
    #[inline]
    fn plus_motion(&self, m: &Motion, rate: f64) -> Motion {
        let mut out = *m;
        match self.kind {
            JointKind::Revolute => out.ang.z += rate,
            JointKind::Prismatic => out.lin.z += rate,
        }
        out
    }

    /// `v x S rate` (eq. 2.31 with one half of `S` zero and the other `e_z`).
    #[inline]
    fn cross(&self, v: &Motion, rate: f64) -> Motion {
        let z_cross = |u: &Vector<3>| Vector::<3>::new(u.y * rate, -u.x * rate, 0.0);
        match self.kind {
            JointKind::Revolute => Motion {
                ang: z_cross(&v.ang),
                lin: z_cross(&v.lin),
            },
            JointKind::Prismatic => Motion {
                ang: Vector::<3>::zeros(),
                lin: z_cross(&v.ang),
            },
        }
    }

    /// `S . f`: the joint's share of a force.
    #[inline]
    fn project(&self, f: &Force) -> f64 {
        match self.kind {
            JointKind::Revolute => f.ang.z,
            JointKind::Prismatic => f.lin.z,
        }
    }
}

/// A rotation `A` with `A e_z = axis / |axis|`: the axis's frame ([`Joint::validate`]
/// allows an axis `1e-9` off unit length; `A` is orthonormal to rounding all the same).
/// Exactly the identity when the axis is `e_z`.
fn axis_frame(axis: &Vector<3>) -> Matrix<3> {
    if *axis == Vector::<3>::z() {
        return Matrix::<3>::identity();
    }
    let axis = &axis.normalize();
    // The coordinate axis least aligned with `axis` gives a well-conditioned cross product.
    let helper = if axis.x.abs() <= axis.y.abs() && axis.x.abs() <= axis.z.abs() {
        Vector::<3>::x()
    } else if axis.y.abs() <= axis.z.abs() {
        Vector::<3>::y()
    } else {
        Vector::<3>::z()
    };
    let x = helper.cross(axis).normalize();
    let y = axis.cross(&x);
    Matrix::<3>::from_columns(&[x, y, *axis])
}

/// Base-frame quantities at one configuration: joint motion subspaces and body inertias.
struct Placement<const N: usize> {
    s: [Motion; N],
    inertia: [Inertia; N],
}

impl<const N: usize> SerialChain<N> {
    /// A chain: joint `k` moves body `k` relative to body `k - 1` (body `-1` is the fixed
    /// base). `gravity_mps2` is the gravitational acceleration in the base frame
    /// (URDF's convention is `(0, 0, -9.81)`). Every joint and body is checked
    /// ([`Joint::validate`], [`RigidBody::validate`]).
    ///
    /// ```
    /// use rt_core::{CoreError, Joint, JointKind, RigidBody, SerialChain, Vector};
    /// let j = Joint::from_urdf_origin(JointKind::Revolute, [0.0; 3], [0.0; 3], [0.0, 0.0, 1.0]);
    /// let b = RigidBody::point_mass(-1.0, Vector::<3>::new(1.0, 0.0, 0.0));
    /// let err = SerialChain::new([j], [b], Vector::<3>::new(0.0, 0.0, -9.81)).unwrap_err();
    /// assert_eq!(err, CoreError::InvalidMass { body: 0, value_kg: -1.0 });
    /// ```
    pub fn new(
        joints: [Joint; N],
        bodies: [RigidBody; N],
        gravity_mps2: Vector<3>,
    ) -> Result<Self, CoreError> {
        for (k, joint) in joints.iter().enumerate() {
            joint.validate(k)?;
        }
        for (k, body) in bodies.iter().enumerate() {
            body.validate(k)?;
        }
        if !gravity_mps2.iter().all(|g| g.is_finite()) {
            return Err(CoreError::NonFiniteGravity);
        }
        let frames = joints.map(|j| axis_frame(&j.axis));
        let aligned = core::array::from_fn(|k| {
            let parent_t = if k == 0 {
                Matrix::<3>::identity()
            } else {
                frames[k - 1].transpose()
            };
            AlignedJoint {
                kind: joints[k].kind,
                e: parent_t * joints[k].origin_rotation * frames[k],
                origin: parent_t * joints[k].origin_translation_m,
            }
        });
        let aligned_bodies = core::array::from_fn(|k| {
            let (a, b) = (&frames[k], &bodies[k]);
            RigidBody::new(
                b.mass_kg,
                a.tr_mul(&b.com_m),
                a.transpose() * b.inertia_com_kgm2 * a,
            )
        });
        let local = aligned_bodies
            .map(|b: RigidBody| Inertia::from_com(b.mass_kg, &b.com_m, &b.inertia_com_kgm2));
        Ok(Self {
            joints,
            bodies,
            aligned,
            local,
            aligned_bodies,
            gravity_mps2,
        })
    }

    /// The joints, base first.
    ///
    /// ```
    /// # use rt_core::{Joint, JointKind, RigidBody, SerialChain, Vector};
    /// # let j = Joint::from_urdf_origin(JointKind::Prismatic, [0.0; 3], [0.0; 3], [0.0, 0.0, 1.0]);
    /// # let arm = SerialChain::new([j], [RigidBody::point_mass(1.0, Vector::<3>::zeros())], Vector::<3>::zeros()).expect("valid");
    /// assert_eq!(arm.joints()[0].kind, JointKind::Prismatic);
    /// ```
    pub fn joints(&self) -> &[Joint; N] {
        &self.joints
    }

    /// The bodies, base first.
    ///
    /// ```
    /// # use rt_core::{Joint, JointKind, RigidBody, SerialChain, Vector};
    /// # let j = Joint::from_urdf_origin(JointKind::Prismatic, [0.0; 3], [0.0; 3], [0.0, 0.0, 1.0]);
    /// # let arm = SerialChain::new([j], [RigidBody::point_mass(1.5, Vector::<3>::zeros())], Vector::<3>::zeros()).expect("valid");
    /// assert_eq!(arm.bodies()[0].mass_kg, 1.5);
    /// ```
    pub fn bodies(&self) -> &[RigidBody; N] {
        &self.bodies
    }

    /// Gravitational acceleration in the base frame, m/s^2.
    ///
    /// ```
    /// # use rt_core::{Joint, JointKind, RigidBody, SerialChain, Vector};
    /// # let j = Joint::from_urdf_origin(JointKind::Prismatic, [0.0; 3], [0.0; 3], [0.0, 0.0, 1.0]);
    /// let arm = SerialChain::new([j], [RigidBody::point_mass(1.0, Vector::<3>::zeros())], Vector::<3>::new(0.0, 0.0, -9.81)).expect("valid");
    /// assert_eq!(arm.gravity_mps2().z, -9.81);
    /// ```
    pub fn gravity_mps2(&self) -> Vector<3> {
        self.gravity_mps2
    }

    /// Inverse dynamics by RNEA: the joint forces `tau = M q'' + C q' + G` that produce
    /// `qdd` at `(q, qd)`, N m (revolute) or N (prismatic).
    ///
    /// ```
    /// # use rt_core::{Joint, JointKind, RigidBody, SerialChain, Vector};
    /// // A 2 kg slider on a vertical axis: holding it still takes m g, accelerating it m (a + g).
    /// let j = Joint::from_urdf_origin(JointKind::Prismatic, [0.0; 3], [0.0; 3], [0.0, 0.0, 1.0]);
    /// let arm = SerialChain::new([j], [RigidBody::point_mass(2.0, Vector::<3>::zeros())], Vector::<3>::new(0.0, 0.0, -9.81)).expect("valid");
    /// let tau = arm.inverse_dynamics(&Vector::<1>::new(0.3), &Vector::<1>::new(1.0), &Vector::<1>::new(0.5));
    /// assert!((tau[0] - 2.0 * (0.5 + 9.81)).abs() < 1e-12);
    /// ```
    pub fn inverse_dynamics(&self, q: &Vector<N>, qd: &Vector<N>, qdd: &Vector<N>) -> Vector<N> {
        self.newton_euler(q, qd, None, qdd)
    }

    /// `M(q) q''_r + C(q, q') q'_r + G(q)` in one pass (the modified RNEA above), with
    /// the same Christoffel-consistent `C` as [`Dynamics::coriolis`]: the model part of
    /// the sliding-mode laws (eqs. 10 and 14) with `q'_r = q'_sr`, `q''_r = q''_sr`.
    ///
    /// ```
    /// use rt_core::{Dynamics, Joint, JointKind, RigidBody, SerialChain, Vector};
    /// let j = |x| Joint::from_urdf_origin(JointKind::Revolute, [x, 0.0, 0.0], [0.0; 3], [0.0, 0.0, 1.0]);
    /// let b = RigidBody::point_mass(1.0, Vector::<3>::new(0.5, 0.0, 0.0));
    /// let arm = SerialChain::new([j(0.0), j(0.5)], [b, b], Vector::<3>::new(0.0, -9.81, 0.0)).expect("valid");
    /// let (q, qd) = (Vector::<2>::new(0.1, 0.2), Vector::<2>::new(-1.0, 2.0));
    /// let (qd_r, qdd_r) = (Vector::<2>::new(0.5, 0.3), Vector::<2>::new(1.0, -2.0));
    /// let dense = arm.inertia(&q) * qdd_r + arm.coriolis(&q, &qd) * qd_r + arm.gravity(&q);
    /// assert!((arm.slotine_li(&q, &qd, &qd_r, &qdd_r) - dense).norm() < 1e-12);
    /// ```
    pub fn slotine_li(
        &self,
        q: &Vector<N>,
        qd: &Vector<N>,
        qd_r: &Vector<N>,
        qdd_r: &Vector<N>,
    ) -> Vector<N> {
        self.newton_euler(q, qd, Some(qd_r), qdd_r)
    }

    /// Kinetic energy `q'^T M(q) q' / 2`, J, as `sum_k v_k . I_k v_k / 2`.
    ///
    /// ```
    /// # use rt_core::{Joint, JointKind, RigidBody, SerialChain, Vector};
    /// let j = Joint::from_urdf_origin(JointKind::Prismatic, [0.0; 3], [0.0; 3], [1.0, 0.0, 0.0]);
    /// let arm = SerialChain::new([j], [RigidBody::point_mass(2.0, Vector::<3>::zeros())], Vector::<3>::zeros()).expect("valid");
    /// assert_eq!(arm.kinetic_energy_j(&Vector::<1>::new(0.0), &Vector::<1>::new(3.0)), 9.0);
    /// ```
    pub fn kinetic_energy_j(&self, q: &Vector<N>, qd: &Vector<N>) -> f64 {
        let p = self.placement(q);
        let mut v = Motion::ZERO;
        let mut energy = 0.0;
        for k in 0..N {
            v = v.plus(&p.s[k].scaled(qd[k]));
            energy += v.dot(&p.inertia[k].mul(&v));
        }
        0.5 * energy
    }

    /// Potential energy `-sum_k m_k g . c_k(q)`, J (zero with every centre of mass at the
    /// base origin): `G = dV/dq`.
    ///
    /// ```
    /// # use rt_core::{Joint, JointKind, RigidBody, SerialChain, Vector};
    /// let j = Joint::from_urdf_origin(JointKind::Prismatic, [0.0; 3], [0.0; 3], [0.0, 0.0, 1.0]);
    /// let arm = SerialChain::new([j], [RigidBody::point_mass(2.0, Vector::<3>::zeros())], Vector::<3>::new(0.0, 0.0, -10.0)).expect("valid");
    /// assert_eq!(arm.potential_energy_j(&Vector::<1>::new(0.5)), 10.0);
    /// ```
    pub fn potential_energy_j(&self, q: &Vector<N>) -> f64 {
        let p = self.placement(q);
        -p.inertia
            .iter()
            .map(|i| self.gravity_mps2.dot(&i.h))
            .sum::<f64>()
    }

    /// `a_0 = (0, -g)`: the base's acceleration that stands in for gravity in every
    /// recursion.
    fn base_acceleration(&self) -> Motion {
        Motion {
            ang: Vector::<3>::zeros(),
            lin: -self.gravity_mps2,
        }
    }

    /// Forward kinematics: `S_k` and `I_k` in the base frame at `q`.
    fn placement(&self, q: &Vector<N>) -> Placement<N> {
        let mut s = [Motion::ZERO; N];
        let mut inertia = [Inertia::ZERO; N];
        let mut rot = Matrix::<3>::identity();
        let mut pos = Vector::<3>::zeros();
        for k in 0..N {
            let (joint, body) = (&self.aligned[k], &self.aligned_bodies[k]);
            let (r, p) = joint.transform(q[k]);
            pos += rot * p;
            rot *= r;
            // The joint's axis in the base frame is the aligned frame's z.
            let axis = rot.column(2).into_owned();
            s[k] = match joint.kind {
                JointKind::Revolute => Motion {
                    ang: axis,
                    lin: pos.cross(&axis),
                },
                JointKind::Prismatic => Motion {
                    ang: Vector::<3>::zeros(),
                    lin: axis,
                },
            };
            // The body in the base frame: centre of mass `p + R c`, inertia `R I_c R^T`.
            let com = pos + rot * body.com_m;
            let i_com = rot * body.inertia_com_kgm2 * rot.transpose();
            inertia[k] = Inertia::from_com(body.mass_kg, &com, &i_com);
        }
        Placement { s, inertia }
    }

    /// The modified RNEA of the module docs, run in the aligned link frames
    /// ([`AlignedJoint`]; Featherstone's RNEA, Table 5.1, with `B(v) w` for `v x* I v`):
    /// the same sums as in the base frame, but each body's inertia stays constant in its
    /// own frame and only motion and force vectors are transformed. `qd_r = None` means
    /// `q'_r = q'` (plain RNEA, whose velocity-product force `v x* I v` is cheaper than
    /// `B(v) w`).
    ///
    /// Inlined into each of its three callers, so that `qd_r = None` (plain RNEA) is
    /// folded away at compile time rather than tested in the loop (`cargo bench --bench
    /// arm_dynamics`: the RNEA's median went from 417 to 332-341 ns on 2026-12-23).
    #[inline(always)]
    fn newton_euler(
        &self,
        q: &Vector<N>,
        qd: &Vector<N>,
        qd_r: Option<&Vector<N>>,
        qdd_r: &Vector<N>,
    ) -> Vector<N> {
        // Link k's orientation in link k-1 and origin there.
        let mut rot = [Matrix::<3>::zeros(); N];
        let mut pos = [Vector::<3>::zeros(); N];
        let mut f = [Force::ZERO; N];
        let mut v = Motion::ZERO;
        let mut w = Motion::ZERO;
        let mut a = self.base_acceleration();
        for k in 0..N {
            let joint = &self.aligned[k];
            (rot[k], pos[k]) = joint.transform(q[k]);
            let (r, p) = (&rot[k], &pos[k]);
            let rate_r = qd_r.map_or(qd[k], |r| r[k]);
            v = joint.plus_motion(&v.in_child(r, p), qd[k]);
            a = joint
                .plus_motion(&a.in_child(r, p), qdd_r[k])
                .plus(&joint.cross(&v, rate_r));
            let inertia = &self.local[k];
            let momentum = inertia.mul(&v);
            let bias = match qd_r {
                None => v.cross_force(&momentum),
                Some(_) => {
                    w = joint.plus_motion(&w.in_child(r, p), rate_r);
                    inertia.coriolis_force(&v, &momentum, &w)
                }
            };
            f[k] = inertia.mul(&a).plus(&bias);
        }
        let mut tau = Vector::<N>::zeros();
        for k in (0..N).rev() {
            tau[k] = self.aligned[k].project(&f[k]);
            if k > 0 {
                f[k - 1] = f[k - 1].plus(&f[k].in_parent(&rot[k], &pos[k]));
            }
        }
        tau
    }

    /// CRBA: `M_ij = S_i . Ic_j S_j` for `i <= j`, mirrored.
    fn mass_matrix(p: &Placement<N>) -> Matrix<N> {
        let mut m = Matrix::<N>::zeros();
        let mut composite = Inertia::ZERO;
        for j in (0..N).rev() {
            composite = composite.plus(&p.inertia[j]);
            let f = composite.mul(&p.s[j]);
            for i in 0..=j {
                let m_ij = p.s[i].dot(&f);
                m[(i, j)] = m_ij;
                m[(j, i)] = m_ij;
            }
        }
        m
    }

    /// `G_i = S_i . Ic_i a_0`.
    fn gravity_vector(&self, p: &Placement<N>) -> Vector<N> {
        let a0 = self.base_acceleration();
        let mut g = Vector::<N>::zeros();
        let mut composite = Inertia::ZERO;
        for i in (0..N).rev() {
            composite = composite.plus(&p.inertia[i]);
            g[i] = p.s[i].dot(&composite.mul(&a0));
        }
        g
    }

    /// The modified RNEA in the base frame, on a [`placement`](Self::placement) that the
    /// CRBA shares: `(C q' + G, M q''_r + C q'_r + G)`, the two sums of the module docs for
    /// `(q'_r, q''_r) = (q', 0)` and for the given pair. In the base frame no vector is
    /// transformed and the backward pass only adds.
    fn base_frame_rnea(
        &self,
        p: &Placement<N>,
        qd: &Vector<N>,
        qd_r: &Vector<N>,
        qdd_r: &Vector<N>,
    ) -> (Vector<N>, Vector<N>) {
        let a0 = self.base_acceleration();
        let (mut v, mut w, mut a_bias, mut a) = (Motion::ZERO, Motion::ZERO, a0, a0);
        let mut f_bias = [Force::ZERO; N];
        let mut f = [Force::ZERO; N];
        for k in 0..N {
            let (s, inertia) = (&p.s[k], &p.inertia[k]);
            let s_qd = s.scaled(qd[k]);
            let s_qd_r = s.scaled(qd_r[k]);
            v = v.plus(&s_qd);
            w = w.plus(&s_qd_r);
            a_bias = a_bias.plus(&v.cross_motion(&s_qd));
            a = a.plus(&s.scaled(qdd_r[k])).plus(&v.cross_motion(&s_qd_r));
            let momentum = inertia.mul(&v);
            f_bias[k] = inertia.mul(&a_bias).plus(&v.cross_force(&momentum));
            f[k] = inertia
                .mul(&a)
                .plus(&inertia.coriolis_force(&v, &momentum, &w));
        }
        let (mut bias, mut model) = (Vector::<N>::zeros(), Vector::<N>::zeros());
        let (mut sum_bias, mut sum) = (Force::ZERO, Force::ZERO);
        for k in (0..N).rev() {
            sum_bias = sum_bias.plus(&f_bias[k]);
            sum = sum.plus(&f[k]);
            bias[k] = p.s[k].dot(&sum_bias);
            model[k] = p.s[k].dot(&sum);
        }
        (bias, model)
    }

    /// Column `j` of `C` is the modified RNEA's output for `q'_r = e_j`, `q''_r = 0`, no
    /// gravity: `w_k = S_j` and `a_k = v_j x S_j` for every `k >= j`, zero before.
    fn coriolis_matrix(p: &Placement<N>, qd: &Vector<N>) -> Matrix<N> {
        let mut v = [Motion::ZERO; N];
        let mut momentum = [Force::ZERO; N];
        let mut vel = Motion::ZERO;
        for k in 0..N {
            vel = vel.plus(&p.s[k].scaled(qd[k]));
            v[k] = vel;
            momentum[k] = p.inertia[k].mul(&vel);
        }
        let mut c = Matrix::<N>::zeros();
        for j in 0..N {
            let s_j = &p.s[j];
            let s_dot = v[j].cross_motion(s_j);
            let mut f = Force::ZERO;
            for k in (j..N).rev() {
                let inertia = &p.inertia[k];
                f = f.plus(&inertia.mul(&s_dot)).plus(&inertia.coriolis_force(
                    &v[k],
                    &momentum[k],
                    s_j,
                ));
                if k > j {
                    c[(k, j)] = p.s[k].dot(&f);
                }
            }
            for i in 0..=j {
                c[(i, j)] = p.s[i].dot(&f);
            }
        }
        c
    }
}

impl<const N: usize> Dynamics<N> for SerialChain<N> {
    /// CRBA in the base frame.
    fn inertia(&self, q: &Vector<N>) -> Matrix<N> {
        Self::mass_matrix(&self.placement(q))
    }

    /// The Christoffel-consistent `C` (module docs), `O(N^2)`.
    fn coriolis(&self, q: &Vector<N>, qd: &Vector<N>) -> Matrix<N> {
        Self::coriolis_matrix(&self.placement(q), qd)
    }

    /// `G_i = S_i . Ic_i a_0`.
    fn gravity(&self, q: &Vector<N>) -> Vector<N> {
        self.gravity_vector(&self.placement(q))
    }

    /// The three terms from one forward pass.
    fn terms(&self, q: &Vector<N>, qd: &Vector<N>) -> (Matrix<N>, Matrix<N>, Vector<N>) {
        let p = self.placement(q);
        (
            Self::mass_matrix(&p),
            Self::coriolis_matrix(&p, qd),
            self.gravity_vector(&p),
        )
    }

    /// One forward pass: `M` by CRBA, and the observer's bias and the law's torque by the
    /// modified RNEA in the base frame (`O(N)` each), so `C` is never formed.
    fn law_terms(
        &self,
        q: &Vector<N>,
        qd: &Vector<N>,
        qd_r: &Vector<N>,
        qdd_r: &Vector<N>,
    ) -> LawTerms<N> {
        let p = self.placement(q);
        let (bias, model_torque) = self.base_frame_rnea(&p, qd, qd_r, qdd_r);
        LawTerms {
            inertia: Self::mass_matrix(&p),
            bias,
            model_torque,
        }
    }

    /// Forward dynamics by CRBA and RNEA: `q'' = M^-1 (f - RNEA(q, q', 0))`, the bias
    /// `C q' + G` from one recursion rather than the `O(N^2)` `C` times `q'`
    /// (Featherstone 2008, sec. 6.1). What the plant integrates.
    fn acceleration(
        &self,
        q: &Vector<N>,
        qd: &Vector<N>,
        generalized_force: &Vector<N>,
    ) -> Option<Vector<N>> {
        let bias = self.newton_euler(q, qd, None, &Vector::zeros());
        let rhs = generalized_force - bias;
        self.inertia(q).cholesky().map(|chol| chol.solve(&rhs))
    }
}
