//! Forward kinematics and the Jacobian of an arm's instrument tip.
//!
//! The tip position `p(q)` and its Jacobian `J(q) = dp/dq` are what turn a task-frame
//! contact force `F_e` into the joint torque `J^T F_e` of eq. 1, and the joint velocity
//! into the tip velocity `p' = J q'` that a damped contact model needs.
//!
//! For the paper's planar two-link arm (eqs. 42-45) the task frame is the arm's vertical
//! plane: `x` along `q1 = 0`, `y` up (gravity acts along `-y`, as `G(q)` of eq. 45
//! says), origin at joint 1, metres. The tip is the end of link 2:
//!
//! ```text
//! p(q) = [ l1 c1 + l2 c12 ,  l1 s1 + l2 s12 ]
//! J(q) = [ -l1 s1 - l2 s12 , -l2 s12 ]
//!        [  l1 c1 + l2 c12 ,  l2 c12 ]
//! ```
//!
//! ```
//! use plant_sim::kinematics::Kinematics;
//! use rt_core::{TwoLinkArm, Vector};
//! let arm = TwoLinkArm::PAPER;
//! let q = Vector::<2>::zeros();
//! let p = arm.tip_position(&q);
//! assert!((p[0] - 1.2).abs() < 1e-12 && p[1].abs() < 1e-12); // stretched out along x
//! // A 1 N push along -x at the stretched-out tip gives no joint torque; along +y it
//! // gives l1 + l2 = 1.2 N m on joint 1 and l2 = 0.5 N m on joint 2.
//! let tau = arm.joint_torque(&q, &Vector::<2>::new(0.0, 1.0));
//! assert!((tau[0] - 1.2).abs() < 1e-12 && (tau[1] - 0.5).abs() < 1e-12);
//! ```

use nalgebra::SMatrix;
use rt_core::{TwoLinkArm, Vector};

/// A task-space Jacobian: `M` task coordinates by `N` joints.
pub type Jacobian<const M: usize, const N: usize> = SMatrix<f64, M, N>;

/// Where the instrument tip of an `N`-joint arm is in an `M`-dimensional task frame.
///
/// Implementations give `p(q)` and `J(q) = dp/dq`; the tests check `J` against finite
/// differences of `p`.
pub trait Kinematics<const N: usize, const M: usize> {
    /// Tip position `p(q)`, m.
    fn tip_position(&self, q: &Vector<N>) -> Vector<M>;

    /// Tip Jacobian `J(q) = dp/dq`, m/rad.
    fn jacobian(&self, q: &Vector<N>) -> Jacobian<M, N>;

    /// Tip velocity `p' = J(q) q'`, m/s.
    ///
    /// ```
    /// use plant_sim::kinematics::Kinematics;
    /// use rt_core::{TwoLinkArm, Vector};
    /// // Joint 1 turning at 1 rad/s with the arm stretched out: the tip moves along +y
    /// // at l1 + l2 = 1.2 m/s.
    /// let v = TwoLinkArm::PAPER.tip_velocity(&Vector::<2>::zeros(), &Vector::<2>::new(1.0, 0.0));
    /// assert!((v[1] - 1.2).abs() < 1e-12);
    /// ```
    fn tip_velocity(&self, q: &Vector<N>, qd: &Vector<N>) -> Vector<M> {
        self.jacobian(q) * qd
    }

    /// The joint torque `J(q)^T F` that a force `F` (N, task frame) on the tip produces,
    /// N m: the `J_s^T F_e` of eq. 1.
    ///
    /// ```
    /// use plant_sim::kinematics::Kinematics;
    /// use rt_core::{TwoLinkArm, Vector};
    /// let tau = TwoLinkArm::PAPER.joint_torque(&Vector::<2>::zeros(), &Vector::<2>::new(0.0, -2.0));
    /// assert!((tau[0] + 2.4).abs() < 1e-12);
    /// ```
    fn joint_torque(&self, q: &Vector<N>, force_n: &Vector<M>) -> Vector<N> {
        self.jacobian(q).transpose() * force_n
    }
}

impl Kinematics<2, 2> for TwoLinkArm {
    fn tip_position(&self, q: &Vector<2>) -> Vector<2> {
        let (s1, c1) = q[0].sin_cos();
        let (s12, c12) = (q[0] + q[1]).sin_cos();
        Vector::<2>::new(
            self.l1_m * c1 + self.l2_m * c12,
            self.l1_m * s1 + self.l2_m * s12,
        )
    }

    fn jacobian(&self, q: &Vector<2>) -> Jacobian<2, 2> {
        let (s1, c1) = q[0].sin_cos();
        let (s12, c12) = (q[0] + q[1]).sin_cos();
        let (l1, l2) = (self.l1_m, self.l2_m);
        Jacobian::<2, 2>::new(-l1 * s1 - l2 * s12, -l2 * s12, l1 * c1 + l2 * c12, l2 * c12)
    }
}
