//! The two inputs of a control step: the slave's measured state and the (delayed) master
//! sample it must track.
//!
//! ```
//! use rt_core::{JointState, MasterSample, Vector};
//! let slave = JointState::at_rest(Vector::<2>::zeros());
//! let master = MasterSample::at_rest(Vector::<2>::new(0.1, 0.2));
//! assert_eq!(slave.qd, Vector::<2>::zeros());
//! assert_eq!(master.qdd, Vector::<2>::zeros());
//! ```

use crate::Vector;

/// Measured joint positions `q_s` (rad) and velocities `q'_s` (rad/s) of the slave.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointState<const N: usize> {
    /// Joint positions, rad.
    pub q: Vector<N>,
    /// Joint velocities, rad/s.
    pub qd: Vector<N>,
}

impl<const N: usize> JointState<N> {
    /// The state at position `q` with zero velocity.
    ///
    /// ```
    /// use rt_core::{JointState, Vector};
    /// assert_eq!(JointState::at_rest(Vector::<1>::new(2.0)).q[0], 2.0);
    /// ```
    pub fn at_rest(q: Vector<N>) -> Self {
        Self {
            q,
            qd: Vector::zeros(),
        }
    }

    pub(crate) fn is_finite(&self) -> bool {
        all_finite(&self.q) && all_finite(&self.qd)
    }
}

/// One master sample: `q_m` (rad), `q'_m` (rad/s), `q''_m` (rad/s^2). The controller is
/// given the sample taken at `t - T(t)` (eqs. 7 and 9).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MasterSample<const N: usize> {
    /// Master joint positions, rad.
    pub q: Vector<N>,
    /// Master joint velocities, rad/s.
    pub qd: Vector<N>,
    /// Master joint accelerations, rad/s^2.
    pub qdd: Vector<N>,
}

impl<const N: usize> MasterSample<N> {
    /// The master held still at `q`: what the slave tracks before the first delayed sample
    /// arrives.
    ///
    /// ```
    /// use rt_core::{MasterSample, Vector};
    /// let m = MasterSample::at_rest(Vector::<2>::new(0.0, -1.57));
    /// assert_eq!(m.qd, Vector::<2>::zeros());
    /// ```
    pub fn at_rest(q: Vector<N>) -> Self {
        Self {
            q,
            qd: Vector::zeros(),
            qdd: Vector::zeros(),
        }
    }

    pub(crate) fn is_finite(&self) -> bool {
        all_finite(&self.q) && all_finite(&self.qd) && all_finite(&self.qdd)
    }
}

pub(crate) fn all_finite<const N: usize>(v: &Vector<N>) -> bool {
    v.iter().all(|x| x.is_finite())
}
