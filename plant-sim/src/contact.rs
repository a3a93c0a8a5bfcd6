//! Tissue contact: the force `F_e` the environment exerts on the instrument tip.
//!
//! # Sign convention (eq. 1)
//!
//! The slave's dynamics are `M q'' + C q' + G + F = tau_s + J_s^T F_e` (eq. 1). Here
//! `F_e` is **the force the tissue exerts on the instrument tip**, in the task frame, N:
//! it pushes the tip out of the tissue, so `J_s^T F_e` enters on the right-hand side
//! next to `tau_s` and resists the motion into the tissue. A force sensor between the
//! arm and the instrument measures this same `F_e` (see [`crate::force_sensor`]).
//!
//! # Models
//!
//! - [`Wall`]: a stiff-damped plane (Kelvin-Voigt or Hunt-Crossley). It never pulls.
//! - [`NeedleInsertion`]: an Okamura-style needle-insertion model with a puncture, then
//!   cutting and shaft friction. Retraction pulls (friction) but does not cut.
//! - [`TissueContact`]: either of them (or none), chosen at run time without a `Box`.
//!
//! A contact is evaluated many times per tick (once per RK4 stage), so
//! [`Contact::force`] is pure; the model's internal state (the needle's phase and depth)
//! moves on only when the integrator commits a step with [`Contact::commit`].
//!
//! ```
//! use plant_sim::contact::{Contact, Surface, TipState, Wall, WallLaw};
//! use rt_core::Vector;
//! // Tissue surface at y = -0.3 m, outward normal +y (the tissue is below).
//! let surface = Surface::new(Vector::<2>::new(0.0, -0.3), Vector::<2>::new(0.0, 1.0))
//!     .expect("unit normal");
//! let wall = Wall::new(surface, WallLaw::SOFT_TISSUE_KELVIN_VOIGT).expect("valid law");
//! // The tip 1 cm inside, at rest: 500 N/m * 0.01 m = 5 N, pushing it back out (+y).
//! let tip = TipState { p_m: Vector::<2>::new(1.0, -0.31), v_mps: Vector::<2>::zeros() };
//! let f = wall.force(&tip);
//! assert!((f[1] - 5.0).abs() < 1e-9 && f[0] == 0.0);
//! ```

use crate::error::{PlantError, non_negative, positive};
use crate::kinematics::Kinematics;
use rt_core::Vector;

/// Position (m) and velocity (m/s) of the instrument tip in the task frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TipState<const M: usize> {
    /// Tip position `p(q)`, m.
    pub p_m: Vector<M>,
    /// Tip velocity `J(q) q'`, m/s.
    pub v_mps: Vector<M>,
}

impl<const M: usize> TipState<M> {
    /// The tip state of an arm at joint state `(q, q')`: `p(q)` and `J(q) q'`.
    ///
    /// ```
    /// use plant_sim::contact::TipState;
    /// use rt_core::{TwoLinkArm, Vector};
    /// let tip = TipState::of_arm(&TwoLinkArm::PAPER, &Vector::<2>::zeros(), &Vector::<2>::zeros());
    /// assert!((tip.p_m[0] - 1.2).abs() < 1e-12);
    /// ```
    pub fn of_arm<K: Kinematics<N, M>, const N: usize>(
        arm: &K,
        q: &Vector<N>,
        qd: &Vector<N>,
    ) -> Self {
        Self {
            p_m: arm.tip_position(q),
            v_mps: arm.tip_velocity(q, qd),
        }
    }
}

/// A tissue model: the force on the tip from the tip's position and velocity.
pub trait Contact<const M: usize> {
    /// `F_e` on the tip, N, task frame (positive along the surface normal pushes the tip
    /// out of the tissue). Pure: it reads the committed state and does not change it.
    fn force(&self, tip: &TipState<M>) -> Vector<M>;

    /// Moves the model's internal state on to the end of an accepted integration step
    /// that ended at `tip`. Stateless models do nothing.
    fn commit(&mut self, tip: &TipState<M>);
}

/// What a contact does to an arm at one joint state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactOutput<const N: usize, const M: usize> {
    /// The tip state the force was evaluated at.
    pub tip: TipState<M>,
    /// `F_e` on the tip, N, task frame.
    pub force_n: Vector<M>,
    /// `J(q)^T F_e`, N m: the generalized force the contact adds to the right-hand side
    /// of eq. 1 (part of the lumped disturbance `d` of eq. 6).
    pub joint_torque_nm: Vector<N>,
}

/// Evaluates `contact` on an arm at `(q, q')`: the tip state, `F_e` and `J^T F_e`.
///
/// ```
/// use plant_sim::contact::{Surface, Wall, WallLaw, contact_on_arm};
/// use rt_core::{TwoLinkArm, Vector};
/// // A wall at x = 1.19 m facing -x: the stretched-out arm's tip (x = 1.2) is 1 cm in.
/// let surface = Surface::new(Vector::<2>::new(1.19, 0.0), Vector::<2>::new(-1.0, 0.0)).unwrap();
/// let wall = Wall::new(surface, WallLaw::SOFT_TISSUE_KELVIN_VOIGT).unwrap();
/// let out = contact_on_arm(&TwoLinkArm::PAPER, &wall, &Vector::<2>::zeros(), &Vector::<2>::zeros());
/// assert!((out.force_n[0] + 5.0).abs() < 1e-9);
/// // Pushing along the stretched-out arm gives no joint torque.
/// assert!(out.joint_torque_nm.norm() < 1e-9);
/// ```
pub fn contact_on_arm<K, C, const N: usize, const M: usize>(
    arm: &K,
    contact: &C,
    q: &Vector<N>,
    qd: &Vector<N>,
) -> ContactOutput<N, M>
where
    K: Kinematics<N, M>,
    C: Contact<M> + ?Sized,
{
    let tip = TipState::of_arm(arm, q, qd);
    let force_n = contact.force(&tip);
    ContactOutput {
        tip,
        force_n,
        joint_torque_nm: arm.joint_torque(q, &force_n),
    }
}

/// The undeformed tissue surface: a plane (a line in 2-D) through `point_m` with the unit
/// `normal` pointing out of the tissue, into free space.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Surface<const M: usize> {
    point_m: Vector<M>,
    normal: Vector<M>,
}

impl<const M: usize> Surface<M> {
    /// The plane through `point_m` (m) with outward normal `normal` (any finite,
    /// non-zero length; it is normalised).
    ///
    /// ```
    /// use plant_sim::contact::Surface;
    /// use rt_core::Vector;
    /// assert!(Surface::new(Vector::<2>::zeros(), Vector::<2>::new(0.0, 2.0)).is_ok());
    /// assert!(Surface::new(Vector::<2>::zeros(), Vector::<2>::zeros()).is_err());
    /// ```
    pub fn new(point_m: Vector<M>, normal: Vector<M>) -> Result<Self, PlantError> {
        if !point_m.iter().all(|x| x.is_finite()) {
            return Err(PlantError::InvalidParameter {
                parameter: "Surface.point_m",
                value: point_m
                    .iter()
                    .copied()
                    .find(|x| !x.is_finite())
                    .unwrap_or(0.0),
                allowed: "finite coordinates",
            });
        }
        let length = normal.norm();
        if !(length.is_finite() && length > 1e-12) {
            return Err(PlantError::InvalidParameter {
                parameter: "Surface.normal (its length)",
                value: length,
                allowed: "finite and > 1e-12",
            });
        }
        Ok(Self {
            point_m,
            normal: normal / length,
        })
    }

    /// A point on the surface, m.
    pub fn point_m(&self) -> Vector<M> {
        self.point_m
    }

    /// The unit outward normal.
    pub fn normal(&self) -> Vector<M> {
        self.normal
    }

    /// How far the tip is inside the tissue, m: `(point - p) . n`; negative outside.
    ///
    /// ```
    /// use plant_sim::contact::Surface;
    /// use rt_core::Vector;
    /// let s = Surface::new(Vector::<2>::zeros(), Vector::<2>::new(0.0, 1.0)).unwrap();
    /// assert_eq!(s.penetration_m(&Vector::<2>::new(3.0, -0.02)), 0.02);
    /// ```
    pub fn penetration_m(&self, p_m: &Vector<M>) -> f64 {
        (self.point_m - p_m).dot(&self.normal)
    }

    /// How fast the tip goes into the tissue, m/s: `-v . n`.
    pub fn penetration_rate_mps(&self, v_mps: &Vector<M>) -> f64 {
        -v_mps.dot(&self.normal)
    }
}

/// The force law of a [`Wall`], as a function of the penetration `x` (m) and its rate
/// `x'` (m/s). Both laws are clamped to `>= 0` along the normal: the wall never pulls.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum WallLaw {
    /// `f = k x + b x'` (linear spring and damper in parallel). Without the clamp its
    /// damper would pull the tip back in while it leaves the surface ("sticky" wall);
    /// the clamp removes that, at the cost of a force jump of `b x'` on impact.
    KelvinVoigt {
        /// `k`, N/m.
        stiffness_n_per_m: f64,
        /// `b`, N s/m.
        damping_ns_per_m: f64,
    },
    /// `f = k x^n (1 + c x')` (Hunt and Crossley 1975, in the form of Marhefka and Orin
    /// 1999, `lambda = c k`): the damping grows with the penetration, so the force is
    /// continuous at impact and barely sticky even before the clamp.
    HuntCrossley {
        /// `k`, N/m^n.
        stiffness_n_per_m_pow_n: f64,
        /// `n` (1 = linear, 1.5 = Hertzian contact of a sphere).
        exponent: f64,
        /// `c`, s/m.
        damping_s_per_m: f64,
    },
}

impl WallLaw {
    /// `k = 500 N/m`, `b = 5 N s/m`: soft tissue is of the order of 100-1000 N/m at an
    /// instrument tip; `b` gives a damping ratio of about 0.1 for a 1 kg tip mass.
    pub const SOFT_TISSUE_KELVIN_VOIGT: Self = Self::KelvinVoigt {
        stiffness_n_per_m: 500.0,
        damping_ns_per_m: 5.0,
    };

    /// `k = 5000 N/m^1.5`, `n = 1.5`, `c = 2 s/m`: 5 N at 1 cm, like the Kelvin-Voigt
    /// default there, stiffening with depth.
    pub const SOFT_TISSUE_HUNT_CROSSLEY: Self = Self::HuntCrossley {
        stiffness_n_per_m_pow_n: 5000.0,
        exponent: 1.5,
        damping_s_per_m: 2.0,
    };

    /// Checks every parameter (finite, `>= 0`; `n >= 1` so that the stiffness is
    /// continuous at `x = 0`).
    ///
    /// ```
    /// use plant_sim::contact::WallLaw;
    /// assert!(WallLaw::SOFT_TISSUE_HUNT_CROSSLEY.validate().is_ok());
    /// let bad = WallLaw::KelvinVoigt { stiffness_n_per_m: f64::NAN, damping_ns_per_m: 1.0 };
    /// assert!(bad.validate().unwrap_err().to_string().contains("stiffness_n_per_m = NaN"));
    /// ```
    pub fn validate(&self) -> Result<(), PlantError> {
        match *self {
            Self::KelvinVoigt {
                stiffness_n_per_m,
                damping_ns_per_m,
            } => {
                non_negative("WallLaw::KelvinVoigt.stiffness_n_per_m", stiffness_n_per_m)?;
                non_negative("WallLaw::KelvinVoigt.damping_ns_per_m", damping_ns_per_m)?;
            }
            Self::HuntCrossley {
                stiffness_n_per_m_pow_n,
                exponent,
                damping_s_per_m,
            } => {
                non_negative(
                    "WallLaw::HuntCrossley.stiffness_n_per_m_pow_n",
                    stiffness_n_per_m_pow_n,
                )?;
                if !(exponent.is_finite() && exponent >= 1.0) {
                    return Err(PlantError::InvalidParameter {
                        parameter: "WallLaw::HuntCrossley.exponent",
                        value: exponent,
                        allowed: "finite and >= 1",
                    });
                }
                non_negative("WallLaw::HuntCrossley.damping_s_per_m", damping_s_per_m)?;
            }
        }
        Ok(())
    }

    /// The normal force, N (`>= 0`), at penetration `x` (m) and rate `x'` (m/s); 0 when
    /// `x <= 0`.
    ///
    /// ```
    /// use plant_sim::contact::WallLaw;
    /// let kv = WallLaw::SOFT_TISSUE_KELVIN_VOIGT;
    /// assert_eq!(kv.normal_force_n(-0.01, 0.0), 0.0);
    /// assert_eq!(kv.normal_force_n(0.01, 0.0), 5.0);
    /// // Leaving fast: the damper would pull; the clamp says 0.
    /// assert_eq!(kv.normal_force_n(0.001, -10.0), 0.0);
    /// ```
    pub fn normal_force_n(&self, x_m: f64, xd_mps: f64) -> f64 {
        if x_m <= 0.0 {
            return 0.0;
        }
        let f = match *self {
            Self::KelvinVoigt {
                stiffness_n_per_m,
                damping_ns_per_m,
            } => stiffness_n_per_m * x_m + damping_ns_per_m * xd_mps,
            Self::HuntCrossley {
                stiffness_n_per_m_pow_n,
                exponent,
                damping_s_per_m,
            } => stiffness_n_per_m_pow_n * x_m.powf(exponent) * (1.0 + damping_s_per_m * xd_mps),
        };
        f.max(0.0)
    }

    /// The elastic energy stored at penetration `x`, J: `k x^2 / 2` or
    /// `k x^(n+1) / (n+1)` (0 outside). With it, `kinetic + potential + stored` of a
    /// body bouncing on the wall never grows: the wall is passive.
    pub fn stored_energy_j(&self, x_m: f64) -> f64 {
        if x_m <= 0.0 {
            return 0.0;
        }
        match *self {
            Self::KelvinVoigt {
                stiffness_n_per_m, ..
            } => 0.5 * stiffness_n_per_m * x_m * x_m,
            Self::HuntCrossley {
                stiffness_n_per_m_pow_n,
                exponent,
                ..
            } => stiffness_n_per_m_pow_n * x_m.powf(exponent + 1.0) / (exponent + 1.0),
        }
    }
}

/// A stiff-damped wall: force `f(x, x') n` along the surface's outward normal, no
/// tangential force (frictionless), no state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Wall<const M: usize> {
    surface: Surface<M>,
    law: WallLaw,
}

impl<const M: usize> Wall<M> {
    /// A wall on `surface` with force law `law` (checked with [`WallLaw::validate`]).
    ///
    /// ```
    /// use plant_sim::contact::{Surface, Wall, WallLaw};
    /// use rt_core::Vector;
    /// let s = Surface::new(Vector::<2>::zeros(), Vector::<2>::new(0.0, 1.0)).unwrap();
    /// assert!(Wall::new(s, WallLaw::SOFT_TISSUE_HUNT_CROSSLEY).is_ok());
    /// let bad = WallLaw::KelvinVoigt { stiffness_n_per_m: -5.0, damping_ns_per_m: 0.0 };
    /// assert!(Wall::new(s, bad).is_err());
    /// ```
    pub fn new(surface: Surface<M>, law: WallLaw) -> Result<Self, PlantError> {
        law.validate()?;
        Ok(Self { surface, law })
    }

    /// The surface.
    pub fn surface(&self) -> &Surface<M> {
        &self.surface
    }

    /// The force law.
    pub fn law(&self) -> &WallLaw {
        &self.law
    }
}

impl<const M: usize> Contact<M> for Wall<M> {
    fn force(&self, tip: &TipState<M>) -> Vector<M> {
        let x = self.surface.penetration_m(&tip.p_m);
        let xd = self.surface.penetration_rate_mps(&tip.v_mps);
        self.surface.normal * self.law.normal_force_n(x, xd)
    }

    fn commit(&mut self, _tip: &TipState<M>) {}
}

/// Parameters of [`NeedleInsertion`]. Forces in N, lengths in m, velocities in m/s.
///
/// The defaults ([`NeedleParams::SOFT_TISSUE`]) are of the orders of magnitude reported
/// for needles in soft tissue (e.g. Okamura, Simone and O'Leary 2004 on bovine liver;
/// Jiang et al. 2014 on several tissues): a puncture force of 1-3 N after a few mm to
/// 1-2 cm of surface deformation, a cutting force below 1 N, shaft friction of some
/// tenths of a newton over a few centimetres. They are not fitted to any one tissue.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NeedleParams {
    /// `k1` of the pre-puncture elastic force `k1 x + k2 x^2`, N/m (> 0).
    pub stiffness_n_per_m: f64,
    /// `k2` of the pre-puncture elastic force, N/m^2 (>= 0).
    pub stiffness_n_per_m2: f64,
    /// The elastic force at which the capsule ruptures, N (> 0).
    pub puncture_force_n: f64,
    /// Force to cut fresh tissue at the needle tip while advancing, N (>= 0).
    pub cutting_force_n: f64,
    /// Coulomb shaft friction per metre of needle inside the tissue, N/m (>= 0).
    pub coulomb_friction_n_per_m: f64,
    /// Viscous shaft friction per metre inside, per m/s, N s/m^2 (>= 0).
    pub viscous_friction_ns_per_m2: f64,
    /// Half-width of the stick band of the Karnopp-style friction, m/s (> 0): below it
    /// the Coulomb part (and the cutting force) ramp linearly through 0.
    pub stick_velocity_mps: f64,
    /// Stiffness resisting sideways motion of the inserted needle, N/m (>= 0; 0 = the
    /// 1-D model of the literature, no sideways force).
    pub lateral_stiffness_n_per_m: f64,
}

impl NeedleParams {
    /// Soft-tissue defaults: `k1 = 100 N/m`, `k2 = 1e4 N/m^2` (puncture at 1 cm),
    /// puncture at 2 N, cutting 0.8 N, Coulomb friction 10 N/m (0.5 N at 5 cm),
    /// viscous 100 N s/m^2, stick band 1 mm/s, lateral 200 N/m.
    pub const SOFT_TISSUE: Self = Self {
        stiffness_n_per_m: 100.0,
        stiffness_n_per_m2: 1.0e4,
        puncture_force_n: 2.0,
        cutting_force_n: 0.8,
        coulomb_friction_n_per_m: 10.0,
        viscous_friction_ns_per_m2: 100.0,
        stick_velocity_mps: 1.0e-3,
        lateral_stiffness_n_per_m: 200.0,
    };

    /// Checks every field against the range in its doc.
    ///
    /// ```
    /// use plant_sim::contact::NeedleParams;
    /// assert!(NeedleParams::SOFT_TISSUE.validate().is_ok());
    /// let bad = NeedleParams { puncture_force_n: 0.0, ..NeedleParams::SOFT_TISSUE };
    /// assert!(bad.validate().unwrap_err().to_string().contains("puncture_force_n = 0"));
    /// ```
    pub fn validate(&self) -> Result<(), PlantError> {
        positive("NeedleParams.stiffness_n_per_m", self.stiffness_n_per_m)?;
        non_negative("NeedleParams.stiffness_n_per_m2", self.stiffness_n_per_m2)?;
        positive("NeedleParams.puncture_force_n", self.puncture_force_n)?;
        non_negative("NeedleParams.cutting_force_n", self.cutting_force_n)?;
        non_negative(
            "NeedleParams.coulomb_friction_n_per_m",
            self.coulomb_friction_n_per_m,
        )?;
        non_negative(
            "NeedleParams.viscous_friction_ns_per_m2",
            self.viscous_friction_ns_per_m2,
        )?;
        positive("NeedleParams.stick_velocity_mps", self.stick_velocity_mps)?;
        non_negative(
            "NeedleParams.lateral_stiffness_n_per_m",
            self.lateral_stiffness_n_per_m,
        )?;
        Ok(())
    }

    /// The pre-puncture elastic force `k1 x + k2 x^2`, N (0 for `x <= 0`).
    pub fn elastic_force_n(&self, x_m: f64) -> f64 {
        if x_m <= 0.0 {
            0.0
        } else {
            (self.stiffness_n_per_m + self.stiffness_n_per_m2 * x_m) * x_m
        }
    }

    /// The surface deformation at which the capsule ruptures, m: the root of
    /// `k1 x + k2 x^2 = puncture_force_n`.
    ///
    /// ```
    /// use plant_sim::contact::NeedleParams;
    /// assert!((NeedleParams::SOFT_TISSUE.puncture_depth_m() - 0.01).abs() < 1e-12);
    /// ```
    pub fn puncture_depth_m(&self) -> f64 {
        let (k1, k2, f) = (
            self.stiffness_n_per_m,
            self.stiffness_n_per_m2,
            self.puncture_force_n,
        );
        if k2 == 0.0 {
            f / k1
        } else {
            // The numerically stable root of k2 x^2 + k1 x - f = 0 (no cancellation).
            2.0 * f / (k1 + (k1 * k1 + 4.0 * k2 * f).sqrt())
        }
    }

    /// Shaft friction per metre inserted, N/m, at axial velocity `v` (m/s, > 0 going in):
    /// Karnopp-style `sgn(v) C + B v` outside the stick band, with the Coulomb part
    /// ramping linearly through 0 inside it (an impedance model does not know the
    /// applied force that the exact Karnopp stick phase would balance).
    fn friction_per_m(&self, v_mps: f64) -> f64 {
        let coulomb = if v_mps.abs() >= self.stick_velocity_mps {
            self.coulomb_friction_n_per_m * v_mps.signum()
        } else {
            self.coulomb_friction_n_per_m * v_mps / self.stick_velocity_mps
        };
        coulomb + self.viscous_friction_ns_per_m2 * v_mps
    }
}

/// Where the needle is in its insertion: the explicit state of [`NeedleInsertion`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum NeedlePhase<const M: usize> {
    /// The tissue is intact; the tip may be deforming its surface (elastic force).
    Intact,
    /// The capsule has been punctured at `entry_m`. The needle is inside while the tip is
    /// below the surface; `max_depth_m` is the deepest the tip has been, so tissue above
    /// it is already cut. Withdrawing past the surface keeps this phase: re-inserting
    /// follows the same track (friction only down to `max_depth_m`, then cutting).
    Punctured {
        /// Deepest tip depth so far, m.
        max_depth_m: f64,
        /// Where the tip crossed the surface at puncture, m (anchor of the lateral
        /// stiffness).
        entry_m: Vector<M>,
    },
}

/// A needle inserted along the surface normal (Okamura-style three phases).
///
/// With `x` the tip depth below the undeformed surface (m) and `v = x'` (m/s, > 0 going
/// in), the axial force on the tip, positive out of the tissue, is
///
/// - **intact**: `k1 x + k2 x^2` (0 for `x <= 0`); when it reaches the puncture force,
///   the phase becomes punctured (the force never exceeds `puncture_force_n`);
/// - **punctured**, with the tip inside (`x > 0`): `x * friction(v)` (shaft friction,
///   proportional to the inserted length, opposing the motion: positive while
///   inserting, **negative — pulling the tip back in — while retracting**) plus the
///   cutting force while advancing into fresh tissue (`x >= max_depth_m`, `v > 0`);
///   no cutting while retracting or re-inserting along the cut track;
/// - punctured with the tip outside: 0.
///
/// After puncture, an optional lateral spring pulls the tip back to the insertion line
/// through the entry point. The tissue relaxes instantly at puncture (the force drops
/// from the puncture force to cutting + friction in one step).
///
/// ```
/// use plant_sim::contact::{Contact, NeedleInsertion, NeedleParams, NeedlePhase, Surface, TipState};
/// use rt_core::Vector;
/// let surface = Surface::new(Vector::<2>::zeros(), Vector::<2>::new(0.0, 1.0)).unwrap();
/// let mut needle = NeedleInsertion::new(surface, NeedleParams::SOFT_TISSUE).unwrap();
/// let going_in = Vector::<2>::new(0.0, -0.01); // 10 mm/s into the tissue
/// let at = |depth: f64| TipState { p_m: Vector::<2>::new(0.0, -depth), v_mps: going_in };
/// // 5 mm: elastic, 100 * 0.005 + 1e4 * 0.005^2 = 0.75 N.
/// assert!((needle.force(&at(0.005))[1] - 0.75).abs() < 1e-9);
/// needle.commit(&at(0.0101)); // past the 1 cm puncture depth
/// assert!(matches!(needle.phase(), NeedlePhase::Punctured { .. }));
/// // Now cutting (0.8 N) + friction (1.0101 cm * (10 + 100 * 0.01) N/m): well below 2 N.
/// assert!(needle.force(&at(0.0102))[1] < 1.0);
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NeedleInsertion<const M: usize> {
    surface: Surface<M>,
    params: NeedleParams,
    puncture_depth_m: f64,
    phase: NeedlePhase<M>,
}

impl<const M: usize> NeedleInsertion<M> {
    /// An intact tissue behind `surface`, with `params` (checked with
    /// [`NeedleParams::validate`]).
    pub fn new(surface: Surface<M>, params: NeedleParams) -> Result<Self, PlantError> {
        params.validate()?;
        Ok(Self {
            surface,
            params,
            puncture_depth_m: params.puncture_depth_m(),
            phase: NeedlePhase::Intact,
        })
    }

    /// The committed phase.
    pub fn phase(&self) -> NeedlePhase<M> {
        self.phase
    }

    /// The parameters.
    pub fn params(&self) -> &NeedleParams {
        &self.params
    }

    /// The surface.
    pub fn surface(&self) -> &Surface<M> {
        &self.surface
    }

    /// Back to intact tissue (a fresh insertion site).
    ///
    /// ```
    /// use plant_sim::contact::{Contact, NeedleInsertion, NeedleParams, NeedlePhase, Surface, TipState};
    /// use rt_core::Vector;
    /// let s = Surface::new(Vector::<2>::zeros(), Vector::<2>::new(0.0, 1.0)).unwrap();
    /// let mut needle = NeedleInsertion::new(s, NeedleParams::SOFT_TISSUE).unwrap();
    /// needle.commit(&TipState { p_m: Vector::<2>::new(0.0, -0.02), v_mps: Vector::<2>::zeros() });
    /// assert_ne!(needle.phase(), NeedlePhase::Intact);
    /// needle.reset();
    /// assert_eq!(needle.phase(), NeedlePhase::Intact);
    /// ```
    pub fn reset(&mut self) {
        self.phase = NeedlePhase::Intact;
    }

    /// The phase that committing `tip` would give (the state machine's transition).
    fn next_phase(&self, tip: &TipState<M>) -> NeedlePhase<M> {
        let x = self.surface.penetration_m(&tip.p_m);
        match self.phase {
            NeedlePhase::Intact if x >= self.puncture_depth_m => NeedlePhase::Punctured {
                max_depth_m: x,
                // The tip's projection onto the undeformed surface.
                entry_m: tip.p_m + self.surface.normal * x,
            },
            NeedlePhase::Intact => NeedlePhase::Intact,
            NeedlePhase::Punctured {
                max_depth_m,
                entry_m,
            } => NeedlePhase::Punctured {
                max_depth_m: max_depth_m.max(x),
                entry_m,
            },
        }
    }

    /// The force on the tip in phase `phase`, before that phase's `max_depth_m` moves on.
    fn force_in(
        &self,
        phase: &NeedlePhase<M>,
        old_max_depth_m: f64,
        tip: &TipState<M>,
    ) -> Vector<M> {
        let n = self.surface.normal;
        let x = self.surface.penetration_m(&tip.p_m);
        match *phase {
            NeedlePhase::Intact => n * self.params.elastic_force_n(x),
            NeedlePhase::Punctured { entry_m, .. } => {
                if x <= 0.0 {
                    return Vector::zeros();
                }
                let v = self.surface.penetration_rate_mps(&tip.v_mps);
                let p = &self.params;
                let cutting = if x >= old_max_depth_m && v > 0.0 {
                    p.cutting_force_n * (v / p.stick_velocity_mps).min(1.0)
                } else {
                    0.0
                };
                let axial = x * p.friction_per_m(v) + cutting;
                let r = tip.p_m - entry_m;
                let lateral = r - n * r.dot(&n);
                n * axial - lateral * p.lateral_stiffness_n_per_m
            }
        }
    }
}

impl<const M: usize> Contact<M> for NeedleInsertion<M> {
    fn force(&self, tip: &TipState<M>) -> Vector<M> {
        let old_max = match self.phase {
            NeedlePhase::Intact => f64::NEG_INFINITY,
            NeedlePhase::Punctured { max_depth_m, .. } => max_depth_m,
        };
        self.force_in(&self.next_phase(tip), old_max, tip)
    }

    fn commit(&mut self, tip: &TipState<M>) {
        self.phase = self.next_phase(tip);
    }
}

/// One of the tissue models, chosen at run time (a scenario file), without a `Box`.
///
/// ```
/// use plant_sim::contact::{Contact, Surface, TipState, TissueContact, Wall, WallLaw};
/// use rt_core::Vector;
/// let s = Surface::new(Vector::<2>::zeros(), Vector::<2>::new(0.0, 1.0)).unwrap();
/// let tip = TipState { p_m: Vector::<2>::new(0.0, -0.01), v_mps: Vector::<2>::zeros() };
/// let free: TissueContact<2> = TissueContact::Free;
/// let wall = TissueContact::Wall(Wall::new(s, WallLaw::SOFT_TISSUE_KELVIN_VOIGT).unwrap());
/// assert_eq!(free.force(&tip), Vector::<2>::zeros());
/// assert!((wall.force(&tip)[1] - 5.0).abs() < 1e-9);
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum TissueContact<const M: usize> {
    /// No tissue: `F_e = 0`.
    Free,
    /// A stiff-damped wall.
    Wall(Wall<M>),
    /// A needle insertion.
    Needle(NeedleInsertion<M>),
}

impl<const M: usize> Contact<M> for TissueContact<M> {
    fn force(&self, tip: &TipState<M>) -> Vector<M> {
        match self {
            Self::Free => Vector::zeros(),
            Self::Wall(w) => w.force(tip),
            Self::Needle(n) => n.force(tip),
        }
    }

    fn commit(&mut self, tip: &TipState<M>) {
        match self {
            Self::Free => {}
            Self::Wall(w) => w.commit(tip),
            Self::Needle(n) => n.commit(tip),
        }
    }
}
