//! One joint of a serial chain: a fixed placement in the parent link (URDF's `<origin>`),
//! then a rotation about, or a translation along, a unit axis.
//!
//! The child link's frame is the joint frame after the motion, as in URDF:
//! `T_parent_child(q) = T_origin * Rot(axis, q)` (revolute) or `T_origin * Trans(axis q)`
//! (prismatic), with `T_origin = Trans(xyz) * Rz(yaw) Ry(pitch) Rx(roll)`.
//!
//! ```
//! use rt_core::{Joint, JointKind, Vector};
//! let j = Joint::from_urdf_origin(JointKind::Revolute, [0.7, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 1.0]);
//! assert!(j.validate(0).is_ok());
//! assert_eq!(j.origin_translation_m, Vector::<3>::new(0.7, 0.0, 0.0));
//! ```

use crate::{CoreError, Matrix, Vector};

/// Allowed deviation of the joint axis from unit length: the axis is normalised by the
/// loader, so anything further off is a caller's mistake, not rounding.
const AXIS_UNIT_TOLERANCE: f64 = 1e-9;

/// What a joint does along its axis.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JointKind {
    /// Rotation about the axis by `q` rad (URDF `revolute` and `continuous`).
    Revolute,
    /// Translation along the axis by `q` m (URDF `prismatic`).
    Prismatic,
}

/// A revolute or prismatic joint of a serial chain.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Joint {
    /// Rotation or translation.
    pub kind: JointKind,
    /// Orientation of the joint frame in the parent link frame (joint to parent).
    pub origin_rotation: Matrix<3>,
    /// Position of the joint frame's origin in the parent link frame, m.
    pub origin_translation_m: Vector<3>,
    /// Unit axis of the motion, in the joint frame.
    pub axis: Vector<3>,
}

impl Joint {
    /// A joint from URDF numbers: `<origin xyz rpy>` and `<axis xyz>`. The axis is
    /// normalised here (URDF allows any non-zero length); a zero axis stays zero and fails
    /// [`validate`](Self::validate).
    ///
    /// ```
    /// use rt_core::{Joint, JointKind, Vector};
    /// let j = Joint::from_urdf_origin(JointKind::Prismatic, [0.0; 3], [0.0; 3], [0.0, 0.0, 2.0]);
    /// assert_eq!(j.axis, Vector::<3>::new(0.0, 0.0, 1.0));
    /// ```
    pub fn from_urdf_origin(kind: JointKind, xyz: [f64; 3], rpy: [f64; 3], axis: [f64; 3]) -> Self {
        let axis = Vector::<3>::from(axis);
        let norm = axis.norm();
        Self {
            kind,
            origin_rotation: rotation_from_rpy(rpy),
            origin_translation_m: Vector::<3>::from(xyz),
            axis: if norm > 0.0 { axis / norm } else { axis },
        }
    }

    /// Checks that every number is finite, the axis has unit length and the origin
    /// rotation is orthonormal with determinant +1 (to `1e-9`). `joint` names the joint in
    /// the error (0-based).
    ///
    /// ```
    /// use rt_core::{CoreError, Joint, JointKind};
    /// let j = Joint::from_urdf_origin(JointKind::Revolute, [0.0; 3], [0.0; 3], [0.0, 0.0, 0.0]);
    /// assert!(matches!(j.validate(2), Err(CoreError::InvalidJoint { joint: 2, .. })));
    /// ```
    pub fn validate(&self, joint: usize) -> Result<(), CoreError> {
        let finite = self.origin_rotation.iter().all(|x| x.is_finite())
            && self.origin_translation_m.iter().all(|x| x.is_finite())
            && self.axis.iter().all(|x| x.is_finite());
        if !finite {
            return Err(CoreError::InvalidJoint {
                joint,
                reason: "a number of its origin or axis is not finite",
            });
        }
        if (self.axis.norm() - 1.0).abs() > AXIS_UNIT_TOLERANCE {
            return Err(CoreError::InvalidJoint {
                joint,
                reason: "the axis is not a unit vector",
            });
        }
        let r = &self.origin_rotation;
        let orthonormal = (r.transpose() * r - Matrix::<3>::identity()).abs().max()
            <= AXIS_UNIT_TOLERANCE
            && (r.determinant() - 1.0).abs() <= AXIS_UNIT_TOLERANCE;
        if !orthonormal {
            return Err(CoreError::InvalidJoint {
                joint,
                reason: "the origin rotation is not a rotation matrix",
            });
        }
        Ok(())
    }
}

/// URDF's fixed-axis roll-pitch-yaw: `R = Rz(yaw) Ry(pitch) Rx(roll)`.
///
/// ```
/// use rt_core::{Vector, rotation_from_rpy};
/// let r = rotation_from_rpy([0.0, 0.0, core::f64::consts::FRAC_PI_2]);
/// assert!((r * Vector::<3>::x() - Vector::<3>::y()).norm() < 1e-15);
/// ```
pub fn rotation_from_rpy(rpy: [f64; 3]) -> Matrix<3> {
    let (sr, cr) = libm::sincos(rpy[0]);
    let (sp, cp) = libm::sincos(rpy[1]);
    let (sy, cy) = libm::sincos(rpy[2]);
    Matrix::<3>::new(
        cy * cp,
        cy * sp * sr - sy * cr,
        cy * sp * cr + sy * sr,
        sy * cp,
        sy * sp * sr + cy * cr,
        sy * sp * cr - cy * sr,
        -sp,
        cp * sr,
        cp * cr,
    )
}
