//! The slave arm between controller ticks: `M q'' + C q' + G = tau + d_ext(t, q, q')`
//! (eq. 5 with the true parameters), integrated with classical RK4.
//!
//! The controller's torque is held constant over the tick (zero-order hold, as a digital
//! drive does). The tick is split into `substeps` RK4 steps, and the disturbance is
//! evaluated at each stage's time and state, so a fast or state-dependent disturbance is
//! integrated, not sampled. The "true" arm `D` may differ from the nominal model the
//! controller uses: that difference is the model error `Delta M, Delta C, Delta G` of
//! eq. 4, and [`lumped_disturbance`] shows it in the trace.
//!
//! ```
//! use plant_sim::{NoDisturbance, Plant};
//! use rt_core::{JointState, TwoLinkArm, Vector};
//! // Gravity off, no torque, no disturbance: the arm at rest stays at rest.
//! let arm = TwoLinkArm { g_mps2: 0.0, ..TwoLinkArm::PAPER };
//! let mut plant = Plant::new(arm, NoDisturbance, JointState::at_rest(Vector::<2>::new(0.1, 0.2)), 1)
//!     .expect("valid plant");
//! plant.advance(0.0, &Vector::<2>::zeros(), 0.01).expect("finite");
//! assert_eq!(plant.state().q, Vector::<2>::new(0.1, 0.2));
//! ```

use rt_core::{Dynamics, JointState, Vector};

use crate::rk4::rk4_step;
use crate::{Disturbance, PlantError};

/// The most RK4 sub-steps per tick [`Plant::new`] accepts.
pub const MAX_SUBSTEPS: u32 = 10_000;

/// The true arm, its disturbance and its state.
#[derive(Clone, Debug)]
pub struct Plant<D, W, const N: usize> {
    arm: D,
    disturbance: W,
    state: JointState<N>,
    substeps: u32,
}

impl<D: Dynamics<N>, W: Disturbance<N>, const N: usize> Plant<D, W, N> {
    /// A plant starting at `initial`, advancing each tick in `substeps` RK4 steps
    /// (`1..=MAX_SUBSTEPS`).
    ///
    /// ```
    /// use plant_sim::{NoDisturbance, Plant};
    /// use rt_core::{JointState, TwoLinkArm, Vector};
    /// let s0 = JointState::at_rest(Vector::<2>::zeros());
    /// assert!(Plant::new(TwoLinkArm::PAPER, NoDisturbance, s0, 0).is_err());
    /// ```
    pub fn new(
        arm: D,
        disturbance: W,
        initial: JointState<N>,
        substeps: u32,
    ) -> Result<Self, PlantError> {
        if !(1..=MAX_SUBSTEPS).contains(&substeps) {
            return Err(PlantError::InvalidSubsteps { value: substeps });
        }
        if !finite(&initial.q) || !finite(&initial.qd) {
            return Err(PlantError::NonFiniteState { t_s: 0.0 });
        }
        Ok(Self {
            arm,
            disturbance,
            state: initial,
            substeps,
        })
    }

    /// The current state: what the joint encoders read.
    pub fn state(&self) -> &JointState<N> {
        &self.state
    }

    /// Puts the arm at `state` (e.g. to restart a run).
    pub fn set_state(&mut self, state: JointState<N>) {
        self.state = state;
    }

    /// The true arm's parameters.
    pub fn arm(&self) -> &D {
        &self.arm
    }

    /// The disturbance acting on the arm.
    pub fn disturbance(&self) -> &W {
        &self.disturbance
    }

    /// RK4 sub-steps per tick.
    pub fn substeps(&self) -> u32 {
        self.substeps
    }

    /// The external disturbance torque at `t_s` in the current state.
    pub fn disturbance_torque(&self, t_s: f64) -> Vector<N> {
        self.disturbance.torque(t_s, &self.state.q, &self.state.qd)
    }

    /// The true acceleration `q''` at time `t_s` in the current state under `tau`.
    ///
    /// ```
    /// use plant_sim::{NoDisturbance, Plant};
    /// use rt_core::{Dynamics, JointState, TwoLinkArm, Vector};
    /// let s0 = JointState::at_rest(Vector::<2>::zeros());
    /// let plant = Plant::new(TwoLinkArm::PAPER, NoDisturbance, s0, 1).expect("valid");
    /// let g = TwoLinkArm::PAPER.gravity(&s0.q);
    /// assert!(plant.acceleration(0.0, &g).expect("finite").norm() < 1e-12);
    /// ```
    pub fn acceleration(&self, t_s: f64, tau: &Vector<N>) -> Result<Vector<N>, PlantError> {
        self.derivative(t_s, &self.state.q, &self.state.qd, tau)
    }

    /// Advances the state from `t_s` to `t_s + dt_s` with `tau` held constant (ZOH), in
    /// [`substeps`](Self::substeps) RK4 steps. On error the state is left unchanged.
    ///
    /// Returns the acceleration `q''` at the start of the tick (the first RK4 stage, the
    /// same value [`acceleration`](Self::acceleration) gives), so that a caller that
    /// needs the tick's `q''`, e.g. for [`lumped_disturbance`], does not evaluate the
    /// dynamics once more.
    ///
    /// ```
    /// use plant_sim::{NoDisturbance, Plant};
    /// use rt_core::{JointState, TwoLinkArm, Vector};
    /// let s0 = JointState::at_rest(Vector::<2>::zeros());
    /// let mut plant = Plant::new(TwoLinkArm::PAPER, NoDisturbance, s0, 2).expect("valid");
    /// let tau = Vector::<2>::new(130.0, 20.0);
    /// let qdd = plant.acceleration(0.0, &tau).expect("finite");
    /// assert_eq!(plant.advance(0.0, &tau, 1e-3).expect("finite"), qdd);
    /// ```
    pub fn advance(
        &mut self,
        t_s: f64,
        tau: &Vector<N>,
        dt_s: f64,
    ) -> Result<Vector<N>, PlantError> {
        if !(dt_s.is_finite() && dt_s > 0.0) {
            return Err(PlantError::InvalidTimeStep { dt_s });
        }
        let h = dt_s / f64::from(self.substeps);
        let (mut q, mut qd) = (self.state.q, self.state.qd);
        let qdd0 = self.derivative(t_s, &q, &qd, tau)?;
        let mut k1v = qdd0;
        for i in 0..self.substeps {
            let t = t_s + f64::from(i) * h;
            if i > 0 {
                k1v = self.derivative(t, &q, &qd, tau)?;
            }
            (q, qd) = rk4_step(t, &q, &qd, &k1v, h, |t, q, qd| {
                self.derivative(t, q, qd, tau)
            })?;
        }
        if !finite(&q) || !finite(&qd) {
            return Err(PlantError::NonFiniteState { t_s: t_s + dt_s });
        }
        self.state = JointState { q, qd };
        Ok(qdd0)
    }

    /// `q'' = M^-1 (tau + d_ext(t, q, q') - C q' - G)` of the true arm.
    fn derivative(
        &self,
        t: f64,
        q: &Vector<N>,
        qd: &Vector<N>,
        tau: &Vector<N>,
    ) -> Result<Vector<N>, PlantError> {
        let force = tau + self.disturbance.torque(t, q, qd);
        let qdd = self
            .arm
            .acceleration(q, qd, &force)
            .ok_or(PlantError::InertiaNotPositiveDefinite { t_s: t })?;
        if finite(&qdd) {
            Ok(qdd)
        } else {
            Err(PlantError::NonFiniteState { t_s: t })
        }
    }
}

/// The lumped disturbance of eq. 5 as the controller's nominal model sees it:
/// `d = M_o(q) q'' + C_o(q, q') q' + G_o(q) - tau`, with `q''` the true plant's
/// acceleration.
///
/// It contains the external disturbance and the model error of eq. 4; with a true arm
/// equal to the nominal one it is exactly the external disturbance. This is what the DOB
/// estimates, so the trace's `d - d_hat` is the observer's error.
///
/// ```
/// use plant_sim::{Disturbance, DisturbanceTerm, Plant, lumped_disturbance};
/// use rt_core::{JointState, TwoLinkArm, Vector};
/// let s0 = JointState { q: Vector::<2>::new(0.3, -0.4), qd: Vector::<2>::new(0.2, 0.1) };
/// let plant = Plant::new(TwoLinkArm::PAPER, DisturbanceTerm::PaperEq46, s0, 1).expect("valid");
/// let tau = Vector::<2>::new(50.0, 10.0);
/// let qdd = plant.acceleration(0.5, &tau).expect("finite");
/// let d = lumped_disturbance(&TwoLinkArm::PAPER, plant.state(), &qdd, &tau);
/// assert!((d - plant.disturbance_torque(0.5)).norm() < 1e-9); // no model error: d = eq. 46
/// ```
pub fn lumped_disturbance<M: Dynamics<N>, const N: usize>(
    nominal: &M,
    state: &JointState<N>,
    qdd: &Vector<N>,
    tau: &Vector<N>,
) -> Vector<N> {
    nominal.inertia(&state.q) * qdd
        + nominal.coriolis(&state.q, &state.qd) * state.qd
        + nominal.gravity(&state.q)
        - tau
}

fn finite<const N: usize>(v: &Vector<N>) -> bool {
    v.iter().all(|x| x.is_finite())
}
