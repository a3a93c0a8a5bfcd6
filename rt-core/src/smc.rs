//! The sliding mode controller of eq. 10 and its gains.
//!
//! `tau = M(q) q''_sr + C(q, q') q'_sr + G(q) - beta sw(S)` with `S = e' + Lambda e`
//! (eqs. 7-10).
//!
//! ```
//! use rt_core::{Controller, JointState, MasterSample, Smc, SmcGains, Switching, TorqueLimit, TwoLinkArm, Vector};
//! let gains = SmcGains { lambda: Vector::<2>::new(150.0, 150.0), switching_gain: 7.0, switching: Switching::Sign };
//! let mut smc = Smc::new(TwoLinkArm::PAPER, gains, TorqueLimit::off()).expect("valid gains");
//! let state = JointState::at_rest(Vector::<2>::zeros());
//! let out = smc.step(&state, &MasterSample::at_rest(Vector::<2>::new(0.01, 0.0)));
//! assert_eq!(out.e, Vector::<2>::new(-0.01, 0.0));
//! assert!(out.tau[0] > 0.0); // pushes joint 1 towards the reference
//! ```

use crate::joint_state::all_finite;
use crate::sliding_surface::SlidingSurface;
use crate::{
    ControlOutput, Controller, CoreError, Dynamics, JointState, MasterSample, StepFault, Switching,
    TorqueLimit, Vector,
};

/// The tuning of a sliding mode law (eq. 10 or 14).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SmcGains<const N: usize> {
    /// The diagonal of `Lambda` (eq. 8), 1/s, each > 0.
    pub lambda: Vector<N>,
    /// `beta` in eq. 10, `delta` in eq. 14, N m, >= 0.
    pub switching_gain: f64,
    /// `sgn` (the paper's simulations), `sat` (eq. 47) or `tanh`.
    pub switching: Switching,
}

impl<const N: usize> SmcGains<N> {
    /// Checks `Lambda > 0`, the switching gain `>= 0` and the switching function's width.
    ///
    /// ```
    /// use rt_core::{SmcGains, Switching, Vector};
    /// let g = SmcGains { lambda: Vector::<2>::new(5.0, 5.0), switching_gain: -3.0, switching: Switching::Sign };
    /// assert!(g.validate().is_err());
    /// ```
    pub fn validate(&self) -> Result<(), CoreError> {
        if let Some(joint) = self.lambda.iter().position(|&c| !c.is_finite() || c <= 0.0) {
            return Err(CoreError::NonPositiveLambda {
                joint,
                value: self.lambda[joint],
            });
        }
        if !self.switching_gain.is_finite() || self.switching_gain < 0.0 {
            return Err(CoreError::NegativeSwitchingGain {
                value: self.switching_gain,
            });
        }
        self.switching.validate()
    }

    /// `switching_gain * sw(S)`, the robust term of eqs. 10 and 14; with `per_joint`
    /// gains (see [`Smc::with_switching_gains`]) `diag(per_joint) sw(S)` instead.
    pub(crate) fn switching_term(&self, s: &Vector<N>, per_joint: Option<&Vector<N>>) -> Vector<N> {
        match per_joint {
            None => self.switching.apply_vector(s) * self.switching_gain,
            Some(g) => self.switching.apply_vector(s).component_mul(g),
        }
    }
}

/// Checks per-joint switching gains: each finite and `>= 0`, N m.
pub(crate) fn checked_switching_gains<const N: usize>(
    gains: Vector<N>,
) -> Result<Vector<N>, CoreError> {
    match gains.iter().find(|g| !g.is_finite() || **g < 0.0) {
        Some(&value) => Err(CoreError::NegativeSwitchingGain { value }),
        None => Ok(gains),
    }
}

/// The sliding mode controller of eq. 10 on the nominal model `D`.
#[derive(Clone, Debug)]
pub struct Smc<D, const N: usize> {
    model: D,
    gains: SmcGains<N>,
    /// Per-joint switching gains replacing `gains.switching_gain` (`None`: the scalar).
    switching_gains: Option<Vector<N>>,
    limit: TorqueLimit<N>,
    limit_hits: u64,
    faults: u64,
}

impl<D: Dynamics<N>, const N: usize> Smc<D, N> {
    /// A controller on the nominal `model`, after checking `gains` and `limit`.
    ///
    /// ```
    /// use rt_core::{Smc, SmcGains, Switching, TorqueLimit, TwoLinkArm, Vector};
    /// let gains = SmcGains { lambda: Vector::<2>::new(0.0, 150.0), switching_gain: 0.2, switching: Switching::Sign };
    /// assert!(Smc::new(TwoLinkArm::PAPER, gains, TorqueLimit::off()).is_err());
    /// ```
    pub fn new(model: D, gains: SmcGains<N>, limit: TorqueLimit<N>) -> Result<Self, CoreError> {
        gains.validate()?;
        limit.validate()?;
        Ok(Self {
            model,
            gains,
            switching_gains: None,
            limit,
            limit_hits: 0,
            faults: 0,
        })
    }

    /// The law with a switching gain per joint, `beta_i`, instead of the scalar
    /// `switching_gain` (each finite and `>= 0`, N m): for an arm whose joint inertias
    /// differ by orders of magnitude, where one gain is either too small to reach the
    /// sliding surface on the heavy joints or chatters the light ones.
    ///
    /// ```
    /// use rt_core::{Smc, SmcGains, Switching, TorqueLimit, TwoLinkArm, Vector};
    /// let gains = SmcGains { lambda: Vector::<2>::new(5.0, 5.0), switching_gain: 3.0, switching: Switching::Sign };
    /// let smc = Smc::new(TwoLinkArm::PAPER, gains, TorqueLimit::off()).expect("valid");
    /// assert!(smc.clone().with_switching_gains(Vector::<2>::new(3.0, 0.5)).is_ok());
    /// assert!(smc.with_switching_gains(Vector::<2>::new(3.0, -0.5)).is_err());
    /// ```
    pub fn with_switching_gains(mut self, gains: Vector<N>) -> Result<Self, CoreError> {
        self.switching_gains = Some(checked_switching_gains(gains)?);
        Ok(self)
    }

    /// The nominal model the law uses.
    ///
    /// ```
    /// use rt_core::{Smc, SmcGains, Switching, TorqueLimit, TwoLinkArm, Vector};
    /// let gains = SmcGains { lambda: Vector::<2>::new(5.0, 5.0), switching_gain: 3.0, switching: Switching::Sign };
    /// let smc = Smc::new(TwoLinkArm::PAPER, gains, TorqueLimit::off()).expect("valid");
    /// assert_eq!(*smc.model(), TwoLinkArm::PAPER);
    /// ```
    pub fn model(&self) -> &D {
        &self.model
    }

    /// The gains the law uses.
    ///
    /// ```
    /// use rt_core::{Smc, SmcGains, Switching, TorqueLimit, TwoLinkArm, Vector};
    /// let gains = SmcGains { lambda: Vector::<2>::new(5.0, 5.0), switching_gain: 3.0, switching: Switching::Sign };
    /// let smc = Smc::new(TwoLinkArm::PAPER, gains, TorqueLimit::off()).expect("valid");
    /// assert_eq!(smc.gains().switching_gain, 3.0);
    /// ```
    pub fn gains(&self) -> &SmcGains<N> {
        &self.gains
    }

    fn faulted(&mut self, surface: &SlidingSurface<N>, fault: StepFault) -> ControlOutput<N> {
        self.faults = self.faults.saturating_add(1);
        ControlOutput {
            tau: Vector::zeros(),
            e: surface.e,
            s: surface.s,
            d_hat: None,
            limited: false,
            fault: Some(fault),
        }
    }
}

impl<D: Dynamics<N>, const N: usize> Controller<N> for Smc<D, N> {
    /// Eq. 10. On a non-finite input or torque: zero torque and a [`StepFault`].
    fn step(&mut self, state: &JointState<N>, reference: &MasterSample<N>) -> ControlOutput<N> {
        let surface = SlidingSurface::new(&self.gains.lambda, state, reference);
        if !state.is_finite() || !reference.is_finite() {
            return self.faulted(&surface, StepFault::NonFiniteInput);
        }
        // Eq. 10: tau = M q''_sr + C q'_sr + G - beta sgn(S).
        let tau = self
            .model
            .law_terms(&state.q, &state.qd, &surface.qsr_d, &surface.qsr_dd)
            .model_torque
            - self
                .gains
                .switching_term(&surface.s, self.switching_gains.as_ref());
        if !all_finite(&tau) {
            return self.faulted(&surface, StepFault::NonFiniteTorque);
        }
        let (tau, limited) = self.limit.apply(&tau);
        if limited {
            self.limit_hits = self.limit_hits.saturating_add(1);
        }
        ControlOutput {
            tau,
            e: surface.e,
            s: surface.s,
            d_hat: None,
            limited,
            fault: None,
        }
    }

    /// The SMC has no internal state; nothing to do.
    fn reset(&mut self, _state: &JointState<N>) {}

    fn torque_limit_hits(&self) -> u64 {
        self.limit_hits
    }

    fn fault_count(&self) -> u64 {
        self.faults
    }
}
