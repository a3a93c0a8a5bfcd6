//! The state on a blind tick: the controller's nominal model, integrated from the last
//! measured state with the torques actually commanded and the observer's last estimate.
//!
//! A **blind tick** is a control tick with no fresh plant state (a stalled sensor, a
//! late plant process). The arm still moves under the torque the drive applies, so the
//! last measured state, held or carried at constant velocity, is a worse guess with
//! every tick. The plant obeys `M q'' + C q' + G = tau + d` (ERRATA.md; the observer's
//! `d_hat` estimates `d`), so the predictor integrates
//!
//! ```text
//! q'' = M_o(q)^-1 (tau + d_hat - C_o(q, q') q' - G_o(q))
//! ```
//!
//! on the nominal model `M_o, C_o, G_o`, with `tau` the torque commanded on the previous
//! tick (held, as the drive holds it: zero-order hold) and `d_hat` frozen at its last
//! estimate, from the anchor (the last measured state, or the last prediction) to the
//! tick time, by one classical RK4 step over the whole interval: the cost of a blind
//! tick is four forward-dynamics evaluations whatever the interval (a tick after skipped
//! cycles is not a loop of steps). A fresh state re-anchors it.
//!
//! Its error grows with the model's error and with `d - d_hat` over the blind stretch:
//! for a constant acceleration error `a = M^-1 (d - d_hat)`, `|a| T^2 / 2` after `T`;
//! constant-velocity extrapolation errs by the arm's whole `|q''| T^2 / 2` instead.
//!
//! No allocation, no panic; a model that fails (non-positive-definite `M`, a non-finite
//! result) gives `None`, and the caller falls back to the anchor.
//!
//! ```
//! use rt_core::predictor::BlindPredictor;
//! use rt_core::{Dynamics, JointState, Stamped, TwoLinkArm, Vector};
//! let arm = TwoLinkArm::PAPER;
//! let q = Vector::<2>::new(0.3, -0.2);
//! let mut p = BlindPredictor::<2>::new();
//! p.observe(Stamped { t_ns: 0, value: JointState::at_rest(q) });
//! // Gravity compensation and no disturbance: the arm stays where it was.
//! let s = p.predict(&arm, 1_000_000, &arm.gravity(&q), &Vector::zeros()).expect("a model");
//! assert!((s.q - q).norm() < 1e-12 && s.qd.norm() < 1e-12);
//! ```

use crate::{Dynamics, JointState, Stamped, Vector};

/// The blind-tick predictor for `N` joints.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BlindPredictor<const N: usize> {
    anchor: Option<Stamped<JointState<N>>>,
}

impl<const N: usize> BlindPredictor<N> {
    /// A predictor with no anchor yet ([`predict`](Self::predict) gives `None`).
    pub const fn new() -> Self {
        Self { anchor: None }
    }

    /// A measured state: the anchor from now on.
    #[inline]
    pub fn observe(&mut self, state: Stamped<JointState<N>>) {
        self.anchor = Some(state);
    }

    /// The state at `t_ns` on `model` under the held torque `tau` and the disturbance
    /// estimate `d_hat`, integrated from the anchor; the prediction becomes the anchor.
    /// `None` without an anchor, for `t_ns` not after it, or when the model fails.
    #[inline]
    pub fn predict<D: Dynamics<N>>(
        &mut self,
        model: &D,
        t_ns: i64,
        tau: &Vector<N>,
        d_hat: &Vector<N>,
    ) -> Option<JointState<N>> {
        let anchor = self.anchor?;
        if t_ns <= anchor.t_ns {
            return None;
        }
        let h = t_ns.saturating_sub(anchor.t_ns) as f64 * 1e-9;
        let force = tau + d_hat;
        let next = rk4(model, &anchor.value, &force, h)?;
        self.anchor = Some(Stamped { t_ns, value: next });
        Some(next)
    }

    /// The anchor: the last measured or predicted state, with its time.
    pub fn anchor(&self) -> Option<&Stamped<JointState<N>>> {
        self.anchor.as_ref()
    }
}

/// One classical RK4 step of `q'' = a(q, q')` over `h` s under the constant generalized
/// force `force`; `None` when the model fails or the result is not finite.
#[inline]
fn rk4<D: Dynamics<N>, const N: usize>(
    model: &D,
    s: &JointState<N>,
    force: &Vector<N>,
    h: f64,
) -> Option<JointState<N>> {
    let (q, v) = (s.q, s.qd);
    let a1 = model.acceleration(&q, &v, force)?;
    let (q2, v2) = (q + v * (h / 2.0), v + a1 * (h / 2.0));
    let a2 = model.acceleration(&q2, &v2, force)?;
    let (q3, v3) = (q + v2 * (h / 2.0), v + a2 * (h / 2.0));
    let a3 = model.acceleration(&q3, &v3, force)?;
    let (q4, v4) = (q + v3 * h, v + a3 * h);
    let a4 = model.acceleration(&q4, &v4, force)?;
    let next = JointState {
        q: q + (v + (v2 + v3) * 2.0 + v4) * (h / 6.0),
        qd: v + (a1 + (a2 + a3) * 2.0 + a4) * (h / 6.0),
    };
    next.is_finite().then_some(next)
}
