//! The simulated master arm of the "surgeon" master mode: the master's dynamics of eq. 1
//! driven by the surgeon model of eq. 17 (Assumption 3), with the delayed force feedback
//! acting on it through `J_m^T`.
//!
//! ```text
//! M_m q''_m + C_m q'_m + G_m = tau_h + k_f J_m(q_m)^T F_e(t - T_s(t))
//! ```
//!
//! # Sign of the feedback term
//!
//! `F_e` is the force the tissue exerts on the slave's instrument tip, the same vector as
//! in the slave line of eq. 1 and the one the force sensor measures
//! ([`crate::contact`]). Rendering it on the master with `+J_m^T` makes the surgeon feel
//! the tissue push back, as if holding the instrument. The printed master line of eq. 1,
//! `tau_h - J_m^T F_e(t - T_s)`, agrees with this only if its `F_e` is the force the
//! instrument exerts on the tissue (`-F_e` of the slave line), which is what Assumption
//! 4 (`0 <= J_m^T F_e < tau_h`: the reflected torque opposes, and is smaller than, the
//! surgeon's) describes. Read literally with the slave's `F_e`, the printed sign would
//! pull the surgeon's hand into the tissue (positive feedback). `k_f`
//! ([`MasterArm::with_feedback_scale`], default 1) is the usual force-scaling factor;
//! `-1` reproduces that literal reading, `0` turns feedback off.
//!
//! # Integration
//!
//! [`MasterArm::step`] integrates one tick with RK4 sub-steps, like the slave plant. The
//! surgeon is a continuous-time controller, so `tau_h` is evaluated in every RK4 stage
//! (with `q_md` at the stage time); the feedback force is a sampled network signal and is
//! held over the tick (zero-order hold), while `J_m(q)` follows the stages.
//!
//! ```
//! use plant_sim::master_arm::MasterArm;
//! use plant_sim::surgeon::{Surgeon, SurgeonGains};
//! use rt_core::{MasterSample, TwoLinkArm, Vector};
//! let hold = |_t: f64| MasterSample::at_rest(Vector::<2>::new(0.2, 0.4));
//! let surgeon = Surgeon::new(SurgeonGains::DEFAULT, hold).expect("valid gains");
//! let mut master = MasterArm::new(TwoLinkArm::PAPER, surgeon, Vector::<2>::new(0.2, 0.4))
//!     .expect("valid master");
//! let no_force = Vector::<2>::zeros();
//! let mut t = 0.0;
//! let mut sample = MasterSample::at_rest(Vector::<2>::zeros());
//! for _ in 0..100 {
//!     sample = master.step(t, 1e-3, &no_force).expect("finite");
//!     t += 1e-3;
//! }
//! assert!((sample.q - Vector::<2>::new(0.2, 0.4)).norm() < 1e-9); // held still
//! ```

use crate::PlantError;
use crate::kinematics::Kinematics;
use crate::rk4::rk4_step;
use crate::surgeon::{Surgeon, SurgeonTorque};
use rt_core::{Dynamics, JointState, MasterSample, Vector};

/// The largest number of RK4 sub-steps per tick.
pub const MAX_MASTER_SUBSTEPS: u32 = 1000;

/// A master arm (`N` joints, `M`-dimensional task frame) held by a simulated surgeon.
#[derive(Clone)]
pub struct MasterArm<A, T, const N: usize, const M: usize> {
    arm: A,
    surgeon: Surgeon<T, N>,
    state: JointState<N>,
    substeps: u32,
    feedback_scale: f64,
    last: SurgeonTorque<N>,
}

// By hand: the surgeon's desired motion is usually a closure, which has no `Debug`.
impl<A: core::fmt::Debug, T, const N: usize, const M: usize> core::fmt::Debug
    for MasterArm<A, T, N, M>
{
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("MasterArm")
            .field("arm", &self.arm)
            .field("surgeon", &self.surgeon)
            .field("state", &self.state)
            .field("substeps", &self.substeps)
            .field("feedback_scale", &self.feedback_scale)
            .finish_non_exhaustive()
    }
}

impl<A, T, const N: usize, const M: usize> MasterArm<A, T, N, M>
where
    A: Dynamics<N> + Kinematics<N, M>,
    T: Fn(f64) -> MasterSample<N>,
{
    /// The master `arm` at rest at `q0` (rad), held by `surgeon`, with 4 RK4 sub-steps
    /// per tick and feedback scale 1.
    pub fn new(arm: A, surgeon: Surgeon<T, N>, q0: Vector<N>) -> Result<Self, PlantError> {
        if let Some(bad) = q0.iter().copied().find(|x| !x.is_finite()) {
            return Err(PlantError::InvalidParameter {
                parameter: "MasterArm q0",
                value: bad,
                allowed: "finite joint positions",
            });
        }
        let state = JointState::at_rest(q0);
        let last = surgeon.torque(&arm, 0.0, &state.q, &state.qd);
        Ok(Self {
            arm,
            surgeon,
            state,
            substeps: 4,
            feedback_scale: 1.0,
            last,
        })
    }

    /// The same master with `substeps` RK4 sub-steps per tick (1 to
    /// [`MAX_MASTER_SUBSTEPS`]).
    pub fn with_substeps(mut self, substeps: u32) -> Result<Self, PlantError> {
        if !(1..=MAX_MASTER_SUBSTEPS).contains(&substeps) {
            return Err(PlantError::InvalidParameter {
                parameter: "MasterArm substeps",
                value: f64::from(substeps),
                allowed: "1 to 1000",
            });
        }
        self.substeps = substeps;
        Ok(self)
    }

    /// The same master with force-feedback scale `k_f` (finite; 1 = faithful, 0 = no
    /// feedback, -1 = the printed sign of eq. 1 read literally, see the module doc).
    ///
    /// ```
    /// use plant_sim::master_arm::MasterArm;
    /// use plant_sim::surgeon::{Surgeon, SurgeonGains};
    /// use rt_core::{MasterSample, TwoLinkArm, Vector};
    /// let q0 = Vector::<2>::new(0.3, 0.6);
    /// let surgeon = Surgeon::new(SurgeonGains::DEFAULT, move |_t: f64| MasterSample::at_rest(q0)).unwrap();
    /// let master = MasterArm::new(TwoLinkArm::PAPER, surgeon, q0).unwrap();
    /// assert!(master.clone().with_feedback_scale(0.5).is_ok());
    /// assert!(master.with_feedback_scale(f64::NAN).is_err());
    /// ```
    pub fn with_feedback_scale(mut self, k_f: f64) -> Result<Self, PlantError> {
        if !k_f.is_finite() {
            return Err(PlantError::InvalidParameter {
                parameter: "MasterArm feedback_scale",
                value: k_f,
                allowed: "finite",
            });
        }
        self.feedback_scale = k_f;
        Ok(self)
    }

    /// The master's joint state now.
    pub fn state(&self) -> JointState<N> {
        self.state
    }

    /// The surgeon's torque and errors at the end of the last step (at `t = 0` before
    /// the first).
    pub fn surgeon_output(&self) -> SurgeonTorque<N> {
        self.last
    }

    /// The surgeon.
    pub fn surgeon(&self) -> &Surgeon<T, N> {
        &self.surgeon
    }

    /// `q''_m` at time `t_s`, state `(q, q')`, with feedback force `f_n` held.
    fn acceleration(
        &self,
        t_s: f64,
        q: &Vector<N>,
        qd: &Vector<N>,
        f_n: &Vector<M>,
    ) -> Option<(Vector<N>, SurgeonTorque<N>)> {
        // M, C, G evaluated once and shared by the surgeon's law (its model is the
        // master's own) and the forward dynamics `M q'' = tau_h + w - C q' - G`.
        let (m, c, g) = (
            self.arm.inertia(q),
            self.arm.coriolis(q, qd),
            self.arm.gravity(q),
        );
        let surgeon = self.surgeon.torque_with_terms(&m, &c, &g, t_s, q, qd);
        let feedback = self.arm.joint_torque(q, f_n) * self.feedback_scale;
        let rhs = surgeon.tau_h + feedback - c * qd - g;
        let qdd = m.cholesky()?.solve(&rhs);
        Some((qdd, surgeon))
    }

    /// Integrates the master from `t_s` to `t_s + dt_s` with the feedback force
    /// `feedback_force_n` (N, task frame, the delayed `F_e(t - T_s(t))` in the sign of
    /// [`crate::contact`]) held, and returns the master sample at `t_s + dt_s`: `q_m`,
    /// `q'_m` and the `q''_m` of the end state.
    ///
    /// Errors: `dt_s` not finite and > 0; a state that became non-finite or an inertia
    /// matrix that is not positive definite (the state is then left at the last good
    /// one).
    ///
    /// ```
    /// use plant_sim::master_arm::MasterArm;
    /// use plant_sim::surgeon::{Surgeon, SurgeonGains};
    /// use rt_core::{MasterSample, TwoLinkArm, Vector};
    /// let q0 = Vector::<2>::new(0.3, 0.6);
    /// let surgeon = Surgeon::new(SurgeonGains::DEFAULT, move |_t: f64| MasterSample::at_rest(q0)).unwrap();
    /// let mut master = MasterArm::new(TwoLinkArm::PAPER, surgeon, q0).unwrap();
    /// // The tissue pushes the slave's tip down with 5 N; the surgeon's hand yields a bit.
    /// let mut t = 0.0;
    /// for _ in 0..2000 {
    ///     master.step(t, 1e-3, &Vector::<2>::new(0.0, -5.0)).expect("finite");
    ///     t += 1e-3;
    /// }
    /// let e = master.surgeon_output().e;
    /// assert!(e[0] < -0.01 && e[0] > -0.05);
    /// ```
    pub fn step(
        &mut self,
        t_s: f64,
        dt_s: f64,
        feedback_force_n: &Vector<M>,
    ) -> Result<MasterSample<N>, PlantError> {
        if !(dt_s.is_finite() && dt_s > 0.0) {
            return Err(PlantError::InvalidParameter {
                parameter: "MasterArm::step dt_s",
                value: dt_s,
                allowed: "finite and > 0",
            });
        }
        let h = dt_s / f64::from(self.substeps);
        let (mut q, mut qd) = (self.state.q, self.state.qd);
        // One RK4 stage: `q''_m`, or why it cannot be computed.
        let stage = |t_s: f64, q: &Vector<N>, qd: &Vector<N>| {
            if !q_is_finite(q, qd) {
                return Err(PlantError::MasterArmNonFiniteState { t_s });
            }
            self.acceleration(t_s, q, qd, feedback_force_n)
                .map(|(qdd, _)| qdd)
                .ok_or(PlantError::MasterArmInertiaNotPositiveDefinite { t_s })
        };
        for i in 0..self.substeps {
            let t = t_s + f64::from(i) * h;
            let a1 = stage(t, &q, &qd)?;
            (q, qd) = rk4_step(t, &q, &qd, &a1, h, stage)?;
        }
        let t_end = t_s + dt_s;
        let (qdd, surgeon) =
            self.acceleration(t_end, &q, &qd, feedback_force_n)
                .ok_or(if q_is_finite(&q, &qd) {
                    PlantError::MasterArmInertiaNotPositiveDefinite { t_s: t_end }
                } else {
                    PlantError::MasterArmNonFiniteState { t_s: t_end }
                })?;
        if !(q_is_finite(&q, &qd) && qdd.iter().all(|x| x.is_finite())) {
            return Err(PlantError::MasterArmNonFiniteState { t_s: t_end });
        }
        self.state = JointState { q, qd };
        self.last = surgeon;
        Ok(MasterSample { q, qd, qdd })
    }
}

fn q_is_finite<const N: usize>(q: &Vector<N>, qd: &Vector<N>) -> bool {
    q.iter().chain(qd.iter()).all(|x| x.is_finite())
}
