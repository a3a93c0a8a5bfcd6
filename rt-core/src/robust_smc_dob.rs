//! Beyond the paper: a delay-robust SMC-DOB. The law of eq. 14 with a reaching term
//! `-K S`, tracking a reference that never jumps.
//!
//! Per tick:
//! - `r = SmoothReference(q_m(t - T(t)))`: the delayed sample, with every discontinuity
//!   (a delay step, the master starting from rest) absorbed into a correction that decays
//!   smoothly, with bounded acceleration (see [`SmoothReference`]);
//! - `e = q_s - r`, `S = e' + Lambda e`, `q'_sr = r' - Lambda e`, `q''_sr = r'' - Lambda e'`
//!   (eqs. 7-9 with `r` in place of `q_m(t - T)`);
//! - `d_hat = z + X^-1 q'_s` (eqs. 11, 13);
//! - `tau = M q''_sr + C q'_sr + G - K S - delta sw(S) - d_hat` (eq. 14 plus `-K S`);
//! - the torque limit, then the observer's forward-Euler update (eqs. 11-12).
//!
//! The closed loop is `M S' + C S = -K S - delta sw(S) + e_dob` with `e_dob = d - d_hat`.
//! With `V = S^T M S / 2` and `M' - 2C` skew-symmetric (Property 1),
//! `V' = -S^T K S - delta S^T sw(S) + S^T e_dob`: `S` decays at a rate of at least
//! `k_min / m_max` into the ball `|S| <= |e_dob| / k_min`, whether or not
//! `delta > |e_dob|` (eq. 39) holds (the full argument is in docs/paper-reproduction.md).
//!
//! ```
//! use rt_core::{Controller, JointState, MasterSample, Matrix, ReferenceShaping, RobustSmcDob, SmcGains, Switching, TorqueLimit, TwoLinkArm, Vector};
//! let gains = SmcGains { lambda: Vector::<2>::new(150.0, 150.0), switching_gain: 0.2, switching: Switching::Saturation { boundary: 0.2 } };
//! let x = Matrix::<2>::new(0.02, 0.0, -0.02, 0.02);
//! let k = Vector::<2>::new(300.0, 100.0);
//! let mut ctl = RobustSmcDob::new(TwoLinkArm::PAPER, gains, k, x, ReferenceShaping::DEFAULT, 1e-3, TorqueLimit::off()).expect("valid");
//! let state = JointState::at_rest(Vector::<2>::zeros());
//! ctl.reset(&state);
//! // The reference jumps by 0.1 rad: the law does not.
//! let out = ctl.step(&state, &MasterSample::at_rest(Vector::<2>::new(0.1, 0.0)));
//! assert_eq!(out.e, Vector::<2>::zeros()); // the reference starts where the slave is
//! assert!(out.tau.norm() < 200.0);
//! ```

use crate::smc_dob::DobStage;
use crate::{
    ControlOutput, Controller, CoreError, Dob, Dynamics, JointState, MasterSample, Matrix,
    ReferenceShaping, SmcGains, SmoothReference, TorqueLimit, Vector,
};

/// The delay-robust SMC-DOB on the nominal model `D`.
#[derive(Clone, Debug)]
pub struct RobustSmcDob<D, const N: usize> {
    stage: DobStage<D, N>,
    gains: SmcGains<N>,
    /// Per-joint switching gains replacing `gains.switching_gain` (`None`: the scalar).
    switching_gains: Option<Vector<N>>,
    reaching_gain: Vector<N>,
    reference: SmoothReference<N>,
}

impl<D: Dynamics<N>, const N: usize> RobustSmcDob<D, N> {
    /// The law: `gains` as in eq. 14, `reaching_gain` the diagonal of `K` (N m s/rad,
    /// each finite and > 0), `x` the observer matrix, `shaping` the reference generator's
    /// bounds, `dt_s` the tick.
    ///
    /// ```
    /// use rt_core::{Matrix, ReferenceShaping, RobustSmcDob, SmcGains, Switching, TorqueLimit, TwoLinkArm, Vector};
    /// let gains = SmcGains { lambda: Vector::<2>::repeat(150.0), switching_gain: 0.2, switching: Switching::Sign };
    /// let x = Matrix::<2>::identity() * 0.02;
    /// let ok = RobustSmcDob::new(TwoLinkArm::PAPER, gains, Vector::<2>::repeat(100.0), x, ReferenceShaping::DEFAULT, 1e-3, TorqueLimit::off());
    /// assert!(ok.is_ok());
    /// let no_k = RobustSmcDob::new(TwoLinkArm::PAPER, gains, Vector::<2>::new(100.0, 0.0), x, ReferenceShaping::DEFAULT, 1e-3, TorqueLimit::off());
    /// assert!(no_k.is_err());
    /// ```
    pub fn new(
        model: D,
        gains: SmcGains<N>,
        reaching_gain: Vector<N>,
        x: Matrix<N>,
        shaping: ReferenceShaping,
        dt_s: f64,
        limit: TorqueLimit<N>,
    ) -> Result<Self, CoreError> {
        gains.validate()?;
        limit.validate()?;
        if let Some(&value) = reaching_gain.iter().find(|k| !k.is_finite() || **k <= 0.0) {
            return Err(CoreError::InvalidShaping {
                parameter: "reaching_gain",
                value,
                allowed: "finite and > 0 on every joint",
            });
        }
        Ok(Self {
            stage: DobStage::new(model, x, dt_s, limit)?,
            gains,
            switching_gains: None,
            reaching_gain,
            reference: SmoothReference::new(shaping, dt_s)?,
        })
    }

    /// The law with a switching gain per joint instead of the scalar `delta` (each finite
    /// and `>= 0`, N m); see [`Smc::with_switching_gains`](crate::Smc::with_switching_gains).
    pub fn with_switching_gains(mut self, gains: Vector<N>) -> Result<Self, CoreError> {
        self.switching_gains = Some(crate::smc::checked_switching_gains(gains)?);
        Ok(self)
    }

    /// The observer inside.
    ///
    /// ```
    /// use rt_core::{Matrix, ReferenceShaping, RobustSmcDob, SmcGains, Switching, TorqueLimit, TwoLinkArm, Vector};
    /// let gains = SmcGains { lambda: Vector::<2>::repeat(150.0), switching_gain: 0.2, switching: Switching::Sign };
    /// let ctl = RobustSmcDob::new(TwoLinkArm::PAPER, gains, Vector::<2>::repeat(100.0), Matrix::<2>::identity(), ReferenceShaping::DEFAULT, 1e-3, TorqueLimit::off()).expect("valid");
    /// assert_eq!(ctl.observer().dt_s(), 1e-3);
    /// ```
    pub fn observer(&self) -> &Dob<D, N> {
        &self.stage.dob
    }

    /// The reference generator inside (its last output is the reference tracked).
    ///
    /// ```
    /// use rt_core::{Matrix, ReferenceShaping, RobustSmcDob, SmcGains, Switching, TorqueLimit, TwoLinkArm, Vector};
    /// let gains = SmcGains { lambda: Vector::<2>::repeat(150.0), switching_gain: 0.2, switching: Switching::Sign };
    /// let ctl = RobustSmcDob::new(TwoLinkArm::PAPER, gains, Vector::<2>::repeat(100.0), Matrix::<2>::identity(), ReferenceShaping::DEFAULT, 1e-3, TorqueLimit::off()).expect("valid");
    /// assert_eq!(ctl.reference().transitions(), 0);
    /// ```
    pub fn reference(&self) -> &SmoothReference<N> {
        &self.reference
    }

    /// The diagonal of `K`, N m s/rad.
    ///
    /// ```
    /// use rt_core::{Matrix, ReferenceShaping, RobustSmcDob, SmcGains, Switching, TorqueLimit, TwoLinkArm, Vector};
    /// let gains = SmcGains { lambda: Vector::<2>::repeat(150.0), switching_gain: 0.2, switching: Switching::Sign };
    /// let ctl = RobustSmcDob::new(TwoLinkArm::PAPER, gains, Vector::<2>::new(300.0, 100.0), Matrix::<2>::identity(), ReferenceShaping::DEFAULT, 1e-3, TorqueLimit::off()).expect("valid");
    /// assert_eq!(ctl.reaching_gain()[0], 300.0);
    /// ```
    pub fn reaching_gain(&self) -> &Vector<N> {
        &self.reaching_gain
    }
}

impl<D: Dynamics<N>, const N: usize> Controller<N> for RobustSmcDob<D, N> {
    /// The smoothed reference, eq. 14 with `-K S`, then the observer update (eqs. 11-13).
    /// On a fault: zero torque, observer not advanced (except
    /// [`StepFault::NonFiniteObserverState`](crate::StepFault::NonFiniteObserverState)).
    fn step(&mut self, state: &JointState<N>, reference: &MasterSample<N>) -> ControlOutput<N> {
        let r = self.reference.update(reference);
        // Eq. 14 with the reaching term:
        // tau = M q''_sr + C q'_sr + G - K S - delta sw(S) - d_hat.
        self.stage.step(
            &self.gains,
            self.switching_gains.as_ref(),
            Some(&self.reaching_gain),
            state,
            &r,
        )
    }

    /// `z(0) = -X^-1 q'_s(0)` (so `d_hat(0) = 0`, not frozen), and the reference restarts
    /// at the slave's state.
    fn reset(&mut self, state: &JointState<N>) {
        self.stage.reset(&state.qd);
        self.reference.reset(state);
    }

    fn hold_observer(&mut self, hold: bool) {
        self.stage.hold_observer(hold);
    }

    fn torque_limit_hits(&self) -> u64 {
        self.stage.limit_hits
    }

    fn fault_count(&self) -> u64 {
        self.stage.faults
    }

    fn shaped_reference(&self) -> Option<MasterSample<N>> {
        self.reference.last().copied()
    }

    fn set_elapsed_periods(&mut self, periods: u32) {
        self.reference.set_elapsed_periods(periods);
    }
}
