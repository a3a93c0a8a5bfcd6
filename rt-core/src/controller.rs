//! What every controller of the core looks like from the real-time loop: one `step` per
//! tick, a `reset` before the first one, and counters the shell reports.
//!
//! ```
//! use rt_core::{Controller, JointState, MasterSample, Smc, SmcGains, Switching, TorqueLimit, TwoLinkArm, Vector};
//! let gains = SmcGains { lambda: Vector::<2>::new(150.0, 150.0), switching_gain: 7.0, switching: Switching::Sign };
//! let mut smc = Smc::new(TwoLinkArm::PAPER, gains, TorqueLimit::off()).expect("valid gains");
//! let state = JointState::at_rest(Vector::<2>::zeros());
//! smc.reset(&state);
//! let out = smc.step(&state, &MasterSample::at_rest(Vector::<2>::zeros()));
//! assert!(out.fault.is_none());
//! assert_eq!(smc.torque_limit_hits(), 0);
//! ```

use crate::{JointState, MasterSample, Vector};

/// A joint-space tracking controller that runs once per tick.
pub trait Controller<const N: usize> {
    /// One control tick: the torque to apply now, from the slave's measured state and the
    /// delayed master sample `q_m(t - T(t))`.
    ///
    /// Never panics, never allocates. The returned `tau` is always finite: when the inputs
    /// are not finite, or the model gives a non-positive-definite `M(q)`, or the law
    /// evaluates to a non-finite torque, the step returns zero torque and says why in
    /// [`ControlOutput::fault`] (see [`StepFault`]).
    fn step(&mut self, state: &JointState<N>, reference: &MasterSample<N>) -> ControlOutput<N>;

    /// Re-initialises the internal state for a start at `state` (for the DOB:
    /// `z(0) = -p(q'_s(0))`, so `d_hat(0) = 0`). Counters are not cleared.
    fn reset(&mut self, state: &JointState<N>);

    /// How many steps had at least one joint clamped by the torque limit.
    fn torque_limit_hits(&self) -> u64;

    /// How many steps returned a [`StepFault`]. Implementations that can fault override
    /// this; the default is for controllers that never do.
    fn fault_count(&self) -> u64 {
        0
    }

    /// The reference the last step tracked, for a law that shapes the delayed sample it
    /// is given (the delay-robust SMC-DOB); `None` (the default) for the paper's laws,
    /// which track the sample as given.
    ///
    /// ```
    /// use rt_core::{Controller, Smc, SmcGains, Switching, TorqueLimit, TwoLinkArm, Vector};
    /// let gains = SmcGains { lambda: Vector::<2>::repeat(150.0), switching_gain: 7.0, switching: Switching::Sign };
    /// let smc = Smc::new(TwoLinkArm::PAPER, gains, TorqueLimit::off()).expect("valid gains");
    /// assert!(smc.shaped_reference().is_none());
    /// ```
    fn shaped_reference(&self) -> Option<MasterSample<N>> {
        None
    }

    /// Tells the law how many periods the coming step is after the previous one: 1
    /// normally, more after the loop skipped cycles. The paper's laws ignore it (their
    /// observer advances by one period per step, as in the paper); the delay-robust law's
    /// reference generator uses it to tell a skipped cycle from a jump of the stream.
    ///
    /// ```
    /// use rt_core::{Controller, Smc, SmcGains, Switching, TorqueLimit, TwoLinkArm, Vector};
    /// let gains = SmcGains { lambda: Vector::<2>::repeat(150.0), switching_gain: 7.0, switching: Switching::Sign };
    /// let mut smc = Smc::new(TwoLinkArm::PAPER, gains, TorqueLimit::off()).expect("valid gains");
    /// smc.set_elapsed_periods(3); // no effect on eq. 10
    /// ```
    fn set_elapsed_periods(&mut self, _periods: u32) {}

    /// Freezes (`true`) or releases (`false`) the observer, for the pipeline's blind
    /// ticks (no fresh plant state; the state given to [`step`](Self::step) is the
    /// model's prediction). While frozen, `d_hat` is held at the last step's estimate and
    /// the observer's state does not advance: it would otherwise wind up against a state
    /// that never answered. On release the next step resumes from the frozen estimate,
    /// with no jump. Call it before every step; the paper's SMC (no observer) ignores it.
    ///
    /// ```
    /// use rt_core::{Controller, JointState, MasterSample, Matrix, SmcDob, SmcGains, Switching, TorqueLimit, TwoLinkArm, Vector};
    /// let gains = SmcGains { lambda: Vector::<2>::repeat(150.0), switching_gain: 0.2, switching: Switching::Sign };
    /// let mut ctl = SmcDob::new(TwoLinkArm::PAPER, gains, Matrix::<2>::identity() * 0.02, 1e-3, TorqueLimit::off()).expect("valid");
    /// let rest = JointState::at_rest(Vector::<2>::zeros());
    /// ctl.reset(&rest);
    /// let reference = MasterSample::at_rest(Vector::<2>::new(0.1, 0.0));
    /// let last = ctl.step(&rest, &reference).d_hat;
    /// ctl.hold_observer(true);
    /// let moving = JointState { q: Vector::zeros(), qd: Vector::<2>::new(0.5, -0.5) };
    /// assert_eq!(ctl.step(&moving, &reference).d_hat, last); // held
    /// assert_eq!(ctl.step(&moving, &reference).d_hat, last); // not advanced
    /// ctl.hold_observer(false);
    /// let resumed = ctl.step(&moving, &reference).d_hat.expect("an observer");
    /// assert!((resumed - last.expect("an observer")).norm() < 1e-12); // no jump
    /// ```
    fn hold_observer(&mut self, _hold: bool) {}
}

/// What one step produced.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ControlOutput<const N: usize> {
    /// The torque to apply, N m: after the torque limit, always finite.
    pub tau: Vector<N>,
    /// Tracking error `e = q_s - q_m(t - T)` (eq. 7). Diagnostic: may be non-finite on a
    /// faulted step.
    pub e: Vector<N>,
    /// Sliding variable `S = e' + Lambda e` (eq. 8). Diagnostic: may be non-finite on a
    /// faulted step.
    pub s: Vector<N>,
    /// The disturbance estimate `d_hat` used in this step (eq. 11), for controllers with an
    /// observer. Diagnostic: may be non-finite on a faulted step.
    pub d_hat: Option<Vector<N>>,
    /// Whether the torque limit clamped at least one joint in this step.
    pub limited: bool,
    /// `Some` when the step could not evaluate the control law: `tau` is then zero (the one
    /// exception, [`StepFault::NonFiniteObserverState`], comes with the computed torque).
    pub fault: Option<StepFault>,
}

/// Why a step fell back to its safe output.
///
/// The safe output is **zero torque** on every joint, and the observer (if any) is not
/// advanced, so one bad sample does not poison its state. Zero torque is what a drive's
/// "safe torque off" does; it is not a hold (a gravity-loaded arm will sag), so the shell
/// must treat any fault as an event to act on (brakes, stop), not as normal operation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StepFault {
    /// A position, velocity or acceleration in the state or the reference was NaN or
    /// infinite.
    NonFiniteInput,
    /// The model's `M(q)` failed its Cholesky factorisation (not positive definite,
    /// Property 2 violated), so `M^-1` in the observer (eq. 12) does not exist.
    InertiaNotPositiveDefinite,
    /// The control law (eq. 10 or 14) evaluated to a non-finite torque (overflow).
    NonFiniteTorque,
    /// The torque was computed and applied, but the observer's forward-Euler update
    /// (eq. 11) overflowed; `z` kept its previous value. Only this fault comes with a
    /// non-zero `tau`.
    NonFiniteObserverState,
}
