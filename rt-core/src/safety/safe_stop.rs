//! The safe-stop controller: hold the arm where it is, with damping, on the nominal model.
//!
//! `tau = G_o(q) + Kp (q_hold - q) - Kd q'`, clamped to `|tau_i| <= torque_limit_nm[i]`.
//! Engaging latches `q_hold` = the measured position at that tick, so there is no position
//! step; the arm then brakes with `-Kd q'` and settles back to `q_hold` (exactly, when the
//! nominal gravity `G_o` matches the plant's; otherwise with the offset `Kp^-1 dG`).
//!
//! It is the controller's answer to a lost master ([`MasterMode::SafeStop`]) and to the
//! executor's overrun escalation. It needs no reference and no observer state, so it is
//! valid however the fault left the rest of the controller.
//!
//! If a state sample is not finite, the step holds the last valid hold against gravity,
//! `tau = G_o(q_hold)`, with no feedback, and says so ([`SafeStopOutput::degraded`]); the
//! torque is always finite and within its limit.
//!
//! [`MasterMode::SafeStop`]: crate::safety::MasterMode::SafeStop
//!
//! ```
//! use rt_core::safety::{SafeStop, SafeStopGains};
//! use rt_core::{JointState, TwoLinkArm, Vector, Dynamics};
//! let gains = SafeStopGains::<2> {
//!     kp_nm_per_rad: Vector::<2>::new(400.0, 100.0),
//!     kd_nm_s_per_rad: Vector::<2>::new(150.0, 20.0),
//!     torque_limit_nm: Vector::<2>::new(250.0, 60.0),
//! };
//! let mut stop = SafeStop::new(TwoLinkArm::PAPER, gains).expect("valid gains");
//! let state = JointState { q: Vector::<2>::new(0.2, 0.1), qd: Vector::<2>::new(0.5, 0.0) };
//! let out = stop.step(&state); // first step latches q_hold = q
//! assert_eq!(stop.hold_position(), Some(&state.q));
//! let g = TwoLinkArm::PAPER.gravity(&state.q);
//! assert!((out.tau[0] - (g[0] - 150.0 * 0.5)).abs() < 1e-9);
//! ```

use crate::safety::SafetyConfigError;
use crate::{Dynamics, JointState, Vector};

/// Gains and limit of the safe stop.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SafeStopGains<const N: usize> {
    /// Position stiffness `Kp` per joint, N m / rad (finite, >= 0).
    pub kp_nm_per_rad: Vector<N>,
    /// Damping `Kd` per joint, N m s / rad (finite, > 0).
    pub kd_nm_s_per_rad: Vector<N>,
    /// `|tau_i| <= torque_limit_nm[i]`, N m (finite, > 0).
    pub torque_limit_nm: Vector<N>,
}

impl<const N: usize> SafeStopGains<N> {
    /// Checks every gain's range; the error names the field, joint and value.
    pub fn validate(&self) -> Result<(), SafetyConfigError> {
        for i in 0..N {
            let (kp, kd, limit) = (
                self.kp_nm_per_rad[i],
                self.kd_nm_s_per_rad[i],
                self.torque_limit_nm[i],
            );
            for (parameter, value, in_range, allowed) in [
                ("kp_nm_per_rad", kp, kp >= 0.0, "finite and >= 0 N m/rad"),
                ("kd_nm_s_per_rad", kd, kd > 0.0, "finite and > 0 N m s/rad"),
                ("torque_limit_nm", limit, limit > 0.0, "finite and > 0 N m"),
            ] {
                if !(value.is_finite() && in_range) {
                    return Err(SafetyConfigError::joint(parameter, i, value, allowed));
                }
            }
        }
        Ok(())
    }
}

/// One safe-stop step's result.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SafeStopOutput<const N: usize> {
    /// Torque to apply, N m: finite, within the limit.
    pub tau: Vector<N>,
    /// Whether the limit clamped at least one joint.
    pub limited: bool,
    /// The state was not finite (or no hold could be latched): the output is the gravity
    /// hold at the last valid `q_hold` without feedback, or zero if there is none.
    pub degraded: bool,
}

/// Position hold with damping on the nominal model `D`.
#[derive(Clone, Copy, Debug)]
pub struct SafeStop<D, const N: usize> {
    model: D,
    gains: SafeStopGains<N>,
    q_hold: Option<Vector<N>>,
}

impl<D: Dynamics<N>, const N: usize> SafeStop<D, N> {
    /// A disengaged safe stop.
    pub fn new(model: D, gains: SafeStopGains<N>) -> Result<Self, SafetyConfigError> {
        gains.validate()?;
        Ok(Self {
            model,
            gains,
            q_hold: None,
        })
    }

    /// Latches `q_hold = q` (a new engagement replaces the previous hold). A non-finite `q`
    /// is refused (returns `false`) and the previous hold, if any, is kept.
    ///
    /// ```
    /// use rt_core::safety::{SafeStop, SafeStopGains};
    /// use rt_core::{TwoLinkArm, Vector};
    /// let gains = SafeStopGains::<2> {
    ///     kp_nm_per_rad: Vector::<2>::repeat(100.0),
    ///     kd_nm_s_per_rad: Vector::<2>::repeat(20.0),
    ///     torque_limit_nm: Vector::<2>::repeat(200.0),
    /// };
    /// let mut stop = SafeStop::new(TwoLinkArm::PAPER, gains).expect("valid gains");
    /// assert!(stop.engage(&Vector::<2>::new(0.1, 0.2)));
    /// assert!(!stop.engage(&Vector::<2>::new(f64::NAN, 0.2)));
    /// assert_eq!(stop.hold_position(), Some(&Vector::<2>::new(0.1, 0.2)));
    /// stop.release();
    /// assert!(!stop.is_engaged());
    /// ```
    pub fn engage(&mut self, q: &Vector<N>) -> bool {
        if q.iter().all(|x| x.is_finite()) {
            self.q_hold = Some(*q);
            true
        } else {
            false
        }
    }

    /// Forgets the hold: the next [`step`](Self::step) latches afresh.
    pub fn release(&mut self) {
        self.q_hold = None;
    }

    /// The latched hold position, rad.
    pub fn hold_position(&self) -> Option<&Vector<N>> {
        self.q_hold.as_ref()
    }

    /// Whether a hold is latched.
    pub fn is_engaged(&self) -> bool {
        self.q_hold.is_some()
    }

    /// One tick: `tau = G_o(q) + Kp (q_hold - q) - Kd q'`, limited. Engages at `state.q`
    /// if not engaged yet. Never panics, never allocates, always finite.
    pub fn step(&mut self, state: &JointState<N>) -> SafeStopOutput<N> {
        let finite = state.q.iter().chain(state.qd.iter()).all(|x| x.is_finite());
        if finite && self.q_hold.is_none() {
            self.q_hold = Some(state.q);
        }
        let (raw, degraded) = match (finite, self.q_hold) {
            (true, Some(hold)) => {
                let g = self.model.gravity(&state.q);
                let tau = g + (hold - state.q).component_mul(&self.gains.kp_nm_per_rad)
                    - state.qd.component_mul(&self.gains.kd_nm_s_per_rad);
                (tau, false)
            }
            (false, Some(hold)) => (self.model.gravity(&hold), true),
            (_, None) => (Vector::zeros(), true),
        };
        let mut limited = false;
        let mut degraded = degraded;
        let tau = Vector::from_fn(|i, _| {
            let l = self.gains.torque_limit_nm[i];
            let t = raw[i];
            if !t.is_finite() {
                degraded = true;
                return 0.0;
            }
            let c = t.clamp(-l, l);
            if c != t {
                limited = true;
            }
            c
        });
        SafeStopOutput {
            tau,
            limited,
            degraded,
        }
    }

    /// The nominal model.
    pub fn model(&self) -> &D {
        &self.model
    }

    /// The gains.
    pub fn gains(&self) -> &SafeStopGains<N> {
        &self.gains
    }
}
