//! The sliding surface and the reference velocities shared by the SMC (eq. 10) and the
//! SMC-DOB (eq. 14).

use crate::{JointState, MasterSample, Vector};

/// `e`, `e'`, `S` and `q'_sr`, `q''_sr` of one tick.
#[derive(Clone, Copy, Debug)]
pub(crate) struct SlidingSurface<const N: usize> {
    pub e: Vector<N>,
    pub s: Vector<N>,
    pub qsr_d: Vector<N>,
    pub qsr_dd: Vector<N>,
}

impl<const N: usize> SlidingSurface<N> {
    pub fn new(lambda: &Vector<N>, state: &JointState<N>, reference: &MasterSample<N>) -> Self {
        // Eq. 7: e = q_s - q_m(t - T).
        let e = state.q - reference.q;
        let e_dot = state.qd - reference.qd;
        // Eq. 8: S = e' + Lambda e (Lambda diagonal).
        let s = e_dot + lambda.component_mul(&e);
        // Eq. 9: q'_sr = q'_m(t - T) - Lambda e, q''_sr = q''_m(t - T) - Lambda e'.
        let qsr_d = reference.qd - lambda.component_mul(&e);
        let qsr_dd = reference.qdd - lambda.component_mul(&e_dot);
        Self {
            e,
            s,
            qsr_d,
            qsr_dd,
        }
    }
}
