//! The composite controller of eq. 14: the sliding mode law with the disturbance
//! observer's estimate subtracted.
//!
//! Per tick: `e`, `e'`, `S` from the state and the delayed reference (eqs. 7-9);
//! `d_hat = z + X^-1 q'_s` (eqs. 11, 13);
//! `tau = M q''_sr + C q'_sr + G - delta sw(S) - d_hat` (eq. 14); the torque limit; then
//! the observer's forward-Euler update with the torque actually applied (eqs. 11-12).
//! The model is evaluated once per tick for both, by [`Dynamics::law_terms`]: `M`, the
//! observer's bias `C q' + G` and the law's `M q''_sr + C q'_sr + G`.
//!
//! ```
//! use rt_core::{Controller, JointState, MasterSample, Matrix, SmcDob, SmcGains, Switching, TorqueLimit, TwoLinkArm, Vector};
//! let gains = SmcGains { lambda: Vector::<2>::new(150.0, 150.0), switching_gain: 0.2, switching: Switching::Sign };
//! let x = Matrix::<2>::new(0.02, 0.0, -0.02, 0.02); // Exp. 3, row-major reading
//! let mut ctl = SmcDob::new(TwoLinkArm::PAPER, gains, x, 1e-3, TorqueLimit::off()).expect("valid");
//! let state = JointState::at_rest(Vector::<2>::zeros());
//! ctl.reset(&state);
//! let out = ctl.step(&state, &MasterSample::at_rest(Vector::<2>::zeros()));
//! assert_eq!(out.d_hat, Some(Vector::<2>::zeros())); // d_hat(0) = 0
//! ```

use crate::cholesky::Cholesky;
use crate::joint_state::all_finite;
use crate::sliding_surface::SlidingSurface;
use crate::{
    ControlOutput, Controller, CoreError, Dob, Dynamics, JointState, MasterSample, Matrix,
    SmcGains, StepFault, TorqueLimit, Vector,
};

/// SMC-DOB (eq. 14) on the nominal model `D`.
#[derive(Clone, Debug)]
pub struct SmcDob<D, const N: usize> {
    stage: DobStage<D, N>,
    gains: SmcGains<N>,
    /// Per-joint switching gains replacing `gains.switching_gain` (`None`: the scalar).
    switching_gains: Option<Vector<N>>,
}

/// What an eq. 14 law keeps besides its gains, and the end of its step: the observer, the
/// torque limit and the counts of limit hits and faults. [`SmcDob`] and
/// [`RobustSmcDob`](crate::RobustSmcDob) hold one.
#[derive(Clone, Debug)]
pub(crate) struct DobStage<D, const N: usize> {
    pub(crate) dob: Dob<D, N>,
    limit: TorqueLimit<N>,
    pub(crate) limit_hits: u64,
    pub(crate) faults: u64,
    /// The estimate of the last step that ran the observer (`d_hat(0) = 0`).
    last_d_hat: Vector<N>,
    /// The estimate frozen by [`Controller::hold_observer`]; kept after the release
    /// until the next step re-anchors the observer on it.
    held: Option<Vector<N>>,
    /// Whether the observer is frozen.
    holding: bool,
}

impl<D: Dynamics<N>, const N: usize> DobStage<D, N> {
    /// The observer on `model` with matrix `x` and tick `dt_s` (eqs. 12-13), and `limit`
    /// (already validated).
    pub(crate) fn new(
        model: D,
        x: Matrix<N>,
        dt_s: f64,
        limit: TorqueLimit<N>,
    ) -> Result<Self, CoreError> {
        Ok(Self {
            dob: Dob::new(model, x, dt_s)?,
            limit,
            limit_hits: 0,
            faults: 0,
            last_d_hat: Vector::zeros(),
            held: None,
            holding: false,
        })
    }

    /// `z(0) = -X^-1 q'_s(0)` (so `d_hat(0) = 0`), not frozen.
    pub(crate) fn reset(&mut self, qd: &Vector<N>) {
        self.dob.reset(qd);
        self.last_d_hat = Vector::zeros();
        self.held = None;
        self.holding = false;
    }

    /// [`Controller::hold_observer`]: freezes the last estimate, or releases it.
    pub(crate) fn hold_observer(&mut self, hold: bool) {
        if hold && self.held.is_none() {
            self.held = Some(self.last_d_hat);
        }
        self.holding = hold;
    }

    /// This step's estimate: the frozen one while holding; after a release, the observer
    /// re-anchored on the frozen one at this step's `q'` (no jump), then its own.
    fn estimate(&mut self, qd: &Vector<N>) -> Vector<N> {
        if self.holding {
            if let Some(d) = self.held {
                return d;
            }
        } else if let Some(d) = self.held.take() {
            self.dob.anchor(&d, qd);
        }
        let d_hat = self.dob.estimate(qd);
        if all_finite(&d_hat) {
            self.last_d_hat = d_hat;
        }
        d_hat
    }

    /// A faulted step: zero torque, counted.
    pub(crate) fn faulted(
        &mut self,
        surface: &SlidingSurface<N>,
        d_hat: Vector<N>,
        fault: StepFault,
    ) -> ControlOutput<N> {
        self.faults = self.faults.saturating_add(1);
        ControlOutput {
            tau: Vector::zeros(),
            e: surface.e,
            s: surface.s,
            d_hat: Some(d_hat),
            limited: false,
            fault: Some(fault),
        }
    }

    /// The start of the step: the sliding surface of `lambda` against `reference` at
    /// `state`, the observer's estimate and the model's terms with `M` factored. `Err` is
    /// the faulted output of a non-finite input or an `M` that is not positive definite.
    fn begin(
        &mut self,
        lambda: &Vector<N>,
        state: &JointState<N>,
        reference: &MasterSample<N>,
    ) -> Result<StepStart<N>, ControlOutput<N>> {
        let surface = SlidingSurface::new(lambda, state, reference);
        let d_hat = self.estimate(&state.qd);
        if !state.is_finite() || !reference.is_finite() {
            return Err(self.faulted(&surface, d_hat, StepFault::NonFiniteInput));
        }
        let terms =
            self.dob
                .model()
                .law_terms(&state.q, &state.qd, &surface.qsr_d, &surface.qsr_dd);
        let Some(inertia) = Cholesky::new(&terms.inertia) else {
            return Err(self.faulted(&surface, d_hat, StepFault::InertiaNotPositiveDefinite));
        };
        Ok(StepStart {
            surface,
            d_hat,
            model_torque: terms.model_torque,
            bias: terms.bias,
            inertia,
            qd: state.qd,
        })
    }

    /// The end of the step once the law's torque `tau` is computed from `start`: a
    /// non-finite torque is a fault; else the torque limit, then the observer's update
    /// (eqs. 11-13, forward Euler) with the torque as applied.
    fn apply(&mut self, tau: &Vector<N>, start: &StepStart<N>) -> ControlOutput<N> {
        let StepStart {
            surface,
            d_hat,
            bias,
            inertia,
            qd,
            ..
        } = start;
        if !all_finite(tau) {
            return self.faulted(surface, *d_hat, StepFault::NonFiniteTorque);
        }
        let (tau, limited) = self.limit.apply(tau);
        if limited {
            self.limit_hits = self.limit_hits.saturating_add(1);
        }
        // Frozen (a blind tick): the observer does not advance.
        let fault = if self.holding {
            None
        } else {
            self.dob.advance_with(inertia, bias, qd, &tau).err()
        };
        if fault.is_some() {
            self.faults = self.faults.saturating_add(1);
        }
        ControlOutput {
            tau,
            e: surface.e,
            s: surface.s,
            d_hat: Some(*d_hat),
            limited,
            fault,
        }
    }

    /// One step of the eq. 14 law of `gains` (`delta` per joint where `switching_gains`
    /// are given): [`Self::begin`], the torque
    /// `M q''_sr + C q'_sr + G - K S - delta sw(S) - d_hat` (the term `K S` only where
    /// `reaching_gain`, the diagonal of `K`, is given), then [`Self::apply`].
    pub(crate) fn step(
        &mut self,
        gains: &SmcGains<N>,
        switching_gains: Option<&Vector<N>>,
        reaching_gain: Option<&Vector<N>>,
        state: &JointState<N>,
        reference: &MasterSample<N>,
    ) -> ControlOutput<N> {
        let t = match self.begin(&gains.lambda, state, reference) {
            Ok(t) => t,
            Err(faulted) => return faulted,
        };
        let mut tau = t.model_torque;
        if let Some(k) = reaching_gain {
            tau -= k.component_mul(&t.surface.s);
        }
        let tau = tau - gains.switching_term(&t.surface.s, switching_gains) - t.d_hat;
        self.apply(&tau, &t)
    }
}

/// What [`DobStage::begin`] evaluates once per tick for both the law and the observer.
struct StepStart<const N: usize> {
    surface: SlidingSurface<N>,
    d_hat: Vector<N>,
    /// `M q''_sr + C q'_sr + G` (eq. 14).
    model_torque: Vector<N>,
    /// `C q' + G`, the observer's bias (eq. 11).
    bias: Vector<N>,
    inertia: Cholesky<N>,
    qd: Vector<N>,
}

impl<D: Dynamics<N>, const N: usize> SmcDob<D, N> {
    /// The composite controller: `gains.switching_gain` is `delta` of eq. 14, `x` the
    /// observer matrix `X` (eqs. 12-13), `dt_s` the tick the observer is advanced by.
    ///
    /// ```
    /// use rt_core::{Matrix, SmcDob, SmcGains, Switching, TorqueLimit, TwoLinkArm, Vector};
    /// let gains = SmcGains { lambda: Vector::<2>::new(5.0, 5.0), switching_gain: 1.3, switching: Switching::Saturation { boundary: 0.2 } };
    /// // Section V settings (tuned for the real Denso arm, slow on this model).
    /// assert!(SmcDob::new(TwoLinkArm::PAPER, gains, Matrix::<2>::identity() * 3.2, 1e-3, TorqueLimit::off()).is_ok());
    /// assert!(SmcDob::new(TwoLinkArm::PAPER, gains, Matrix::<2>::zeros(), 1e-3, TorqueLimit::off()).is_err());
    /// ```
    pub fn new(
        model: D,
        gains: SmcGains<N>,
        x: Matrix<N>,
        dt_s: f64,
        limit: TorqueLimit<N>,
    ) -> Result<Self, CoreError> {
        gains.validate()?;
        limit.validate()?;
        Ok(Self {
            stage: DobStage::new(model, x, dt_s, limit)?,
            gains,
            switching_gains: None,
        })
    }

    /// The law with a switching gain per joint, `delta_i`, instead of the scalar `delta`
    /// (each finite and `>= 0`, N m); see [`Smc::with_switching_gains`](crate::Smc::with_switching_gains).
    pub fn with_switching_gains(mut self, gains: Vector<N>) -> Result<Self, CoreError> {
        self.switching_gains = Some(crate::smc::checked_switching_gains(gains)?);
        Ok(self)
    }

    /// The observer inside.
    ///
    /// ```
    /// use rt_core::{Matrix, SmcDob, SmcGains, Switching, TorqueLimit, TwoLinkArm, Vector};
    /// let gains = SmcGains { lambda: Vector::<2>::new(5.0, 5.0), switching_gain: 1.3, switching: Switching::Sign };
    /// let ctl = SmcDob::new(TwoLinkArm::PAPER, gains, Matrix::<2>::identity(), 1e-3, TorqueLimit::off()).expect("valid");
    /// assert_eq!(ctl.observer().dt_s(), 1e-3);
    /// ```
    pub fn observer(&self) -> &Dob<D, N> {
        &self.stage.dob
    }

    /// The gains the law uses.
    ///
    /// ```
    /// use rt_core::{Matrix, SmcDob, SmcGains, Switching, TorqueLimit, TwoLinkArm, Vector};
    /// let gains = SmcGains { lambda: Vector::<2>::new(5.0, 5.0), switching_gain: 1.3, switching: Switching::Sign };
    /// let ctl = SmcDob::new(TwoLinkArm::PAPER, gains, Matrix::<2>::identity(), 1e-3, TorqueLimit::off()).expect("valid");
    /// assert_eq!(ctl.gains().switching_gain, 1.3);
    /// ```
    pub fn gains(&self) -> &SmcGains<N> {
        &self.gains
    }
}

impl<D: Dynamics<N>, const N: usize> Controller<N> for SmcDob<D, N> {
    /// Eq. 14, then the observer update (eqs. 11-13). On a fault: zero torque, observer
    /// not advanced (except [`StepFault::NonFiniteObserverState`], see there).
    fn step(&mut self, state: &JointState<N>, reference: &MasterSample<N>) -> ControlOutput<N> {
        // Eq. 14: tau = M q''_sr + C q'_sr + G - delta sgn(S) - d_hat.
        self.stage.step(
            &self.gains,
            self.switching_gains.as_ref(),
            None,
            state,
            reference,
        )
    }

    /// `z(0) = -X^-1 q'_s(0)`, so `d_hat(0) = 0`; the observer is not frozen.
    fn reset(&mut self, state: &JointState<N>) {
        self.stage.reset(&state.qd);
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
}
