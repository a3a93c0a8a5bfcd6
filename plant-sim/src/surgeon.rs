//! The surgeon as a sliding mode controller of the master arm (Assumption 3, eqs. 15-17).
//!
//! With `e_m = q_m - q_md` (eq. 15) and `S_m = e'_m + K e_m` (eq. 16), the surgeon's
//! torque is the **derived** form of eq. 17 (the printed one has sign errors; see
//! `docs/world-models.md`):
//!
//! ```text
//! q'_mr  = q'_md - K e_m          q''_mr = q''_md - K e'_m
//! tau_h  = M(q_m) q''_mr + C(q_m, q'_m) q'_mr + G(q_m) - xi sw(S_m)          (17, derived)
//! ```
//!
//! On the master of eq. 1 with an external generalized force `w` (the force feedback),
//! `M q''_m + C q'_m + G = tau_h + w`, this gives `M S'_m + C S_m = -xi sw(S_m) + w` and,
//! with Property 1, `V1' = -xi ||S_m||_1 + S_m^T w` for `V1 = S_m^T M S_m / 2` (eq. 19
//! with `sw = sgn`). So the surgeon rejects any `w` with `||w||_inf < xi`; a larger one
//! pushes the master off the desired trajectory.
//!
//! ```
//! use plant_sim::surgeon::{Surgeon, SurgeonGains};
//! use rt_core::{MasterSample, TwoLinkArm, Vector};
//! let surgeon = Surgeon::new(SurgeonGains::<2>::DEFAULT, |t: f64| MasterSample {
//!     q: Vector::<2>::repeat(0.5 * t.sin()),
//!     qd: Vector::<2>::repeat(0.5 * t.cos()),
//!     qdd: Vector::<2>::repeat(-0.5 * t.sin()),
//! })
//! .expect("valid gains");
//! // On the desired trajectory (S = 0) the torque is the inverse dynamics of q_md.
//! let out = surgeon.torque(&TwoLinkArm::PAPER, 0.0, &Vector::<2>::zeros(), &Vector::<2>::repeat(0.5));
//! assert!(out.s.norm() < 1e-12);
//! ```

use crate::error::{PlantError, positive};
use rt_core::{Dynamics, MasterSample, Matrix, Switching, Vector};

/// The surgeon's gains.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SurgeonGains<const N: usize> {
    /// Diagonal of `K` in `S_m = e'_m + K e_m` (eq. 16), 1/s (> 0).
    pub k_per_s: Vector<N>,
    /// Switching gain `xi`, N m (> 0): the largest external joint torque per joint the
    /// surgeon rejects (eq. 20).
    pub xi_nm: f64,
    /// `sgn` as in the paper's analysis, or a boundary layer (a human is not a relay).
    pub switching: Switching,
}

impl<const N: usize> SurgeonGains<N> {
    /// `K = 10 1/s`, `xi = 10 N m`, saturation with boundary `0.5 rad/s`. Inside the
    /// boundary layer the surgeon acts on the master like a joint spring of
    /// `xi K / boundary = 200 N m/rad` and a damper of `xi / boundary = 20 N m s/rad`
    /// around `q_md` (130-170 N/m at the tip of the paper's arm in its softest direction,
    /// for the poses of the paper's trajectory: a relaxed grip).
    /// Modelling choices, not numbers from the paper (it gives none).
    pub const DEFAULT: Self = Self {
        k_per_s: Vector::<N>::from_array_storage(nalgebra::ArrayStorage([[10.0; N]; 1])),
        xi_nm: 10.0,
        switching: Switching::Saturation { boundary: 0.5 },
    };

    /// Checks the ranges in the field docs.
    ///
    /// ```
    /// use plant_sim::surgeon::SurgeonGains;
    /// assert!(SurgeonGains::<2>::DEFAULT.validate().is_ok());
    /// let bad = SurgeonGains::<2> { xi_nm: -1.0, ..SurgeonGains::DEFAULT };
    /// assert!(bad.validate().unwrap_err().to_string().contains("xi_nm = -1"));
    /// ```
    pub fn validate(&self) -> Result<(), PlantError> {
        for k in self.k_per_s.iter() {
            positive("SurgeonGains.k_per_s", *k)?;
        }
        positive("SurgeonGains.xi_nm", self.xi_nm)?;
        match self.switching {
            Switching::Sign => {}
            Switching::Saturation { boundary } => {
                positive("SurgeonGains.switching (Saturation.boundary)", boundary)?;
            }
            Switching::Tanh { width } => {
                positive("SurgeonGains.switching (Tanh.width)", width)?;
            }
        }
        Ok(())
    }
}

/// The surgeon's torque and the errors it was computed from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SurgeonTorque<const N: usize> {
    /// `tau_h`, N m (eq. 17, derived).
    pub tau_h: Vector<N>,
    /// `e_m = q_m - q_md`, rad (eq. 15).
    pub e: Vector<N>,
    /// `S_m = e'_m + K e_m`, rad/s (eq. 16).
    pub s: Vector<N>,
}

/// A surgeon tracking the desired master motion `desired(t_s)` (`q_md`, `q'_md`,
/// `q''_md`) with the sliding mode law of eq. 17 (derived). The surgeon knows the
/// master's dynamics exactly (`H_m = 0` in eq. 5): the model passed to
/// [`Surgeon::torque`] is the master's own.
#[derive(Clone, Copy)]
pub struct Surgeon<T, const N: usize> {
    gains: SurgeonGains<N>,
    desired: T,
}

// By hand: the desired motion is usually a closure, which has no `Debug`.
impl<T, const N: usize> core::fmt::Debug for Surgeon<T, N> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("Surgeon")
            .field("gains", &self.gains)
            .finish_non_exhaustive()
    }
}

impl<T: Fn(f64) -> MasterSample<N>, const N: usize> Surgeon<T, N> {
    /// A surgeon with `gains` (checked with [`SurgeonGains::validate`]) who wants the
    /// master to follow `desired`.
    pub fn new(gains: SurgeonGains<N>, desired: T) -> Result<Self, PlantError> {
        gains.validate()?;
        Ok(Self { gains, desired })
    }

    /// The gains.
    pub fn gains(&self) -> &SurgeonGains<N> {
        &self.gains
    }

    /// The desired master motion at `t_s`.
    pub fn desired(&self, t_s: f64) -> MasterSample<N> {
        (self.desired)(t_s)
    }

    /// `tau_h` at time `t_s` for the master at `(q, q')` (eqs. 15-17, derived form).
    pub fn torque<D: Dynamics<N>>(
        &self,
        model: &D,
        t_s: f64,
        q: &Vector<N>,
        qd: &Vector<N>,
    ) -> SurgeonTorque<N> {
        let (m, c, g) = (model.inertia(q), model.coriolis(q, qd), model.gravity(q));
        self.torque_with_terms(&m, &c, &g, t_s, q, qd)
    }

    /// [`Surgeon::torque`] with `M(q)`, `C(q, q')` and `G(q)` already evaluated (the
    /// master arm shares them with its forward dynamics).
    pub(crate) fn torque_with_terms(
        &self,
        m: &Matrix<N>,
        c: &Matrix<N>,
        g: &Vector<N>,
        t_s: f64,
        q: &Vector<N>,
        qd: &Vector<N>,
    ) -> SurgeonTorque<N> {
        let d = (self.desired)(t_s);
        let k = &self.gains.k_per_s;
        let e = q - d.q;
        let ed = qd - d.qd;
        let s = ed + k.component_mul(&e);
        let qd_r = d.qd - k.component_mul(&e);
        let qdd_r = d.qdd - k.component_mul(&ed);
        let tau_h =
            m * qdd_r + c * qd_r + g - self.gains.switching.apply_vector(&s) * self.gains.xi_nm;
        SurgeonTorque { tau_h, e, s }
    }
}
