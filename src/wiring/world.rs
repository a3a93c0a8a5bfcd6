//! The slave's world: the tissue the instrument tip can meet ([`ContactKind`], at the
//! documented site on the paper's trajectory), the true arm's disturbance with that
//! contact ([`World`]), and the force sensor that measures it once per tick
//! ([`ForceSensing`]). The plant process, `teleop sim` and the timing replay all build
//! their plant from these, so a contact run computes the same forces in each.
//!
//! ```
//! use teleop::scenario::{self, Overrides};
//! use teleop::wiring::{ContactKind, ForceSensing, build_world_plant};
//! let sc = scenario::load("paper-sim-smc-dob", &Overrides::simulated()).expect("built-in");
//! let plant = build_world_plant(&sc, ContactKind::Wall).expect("valid");
//! let mut sensing = ForceSensing::new(sc.run.period_ns, ContactKind::Wall).expect("valid");
//! // At the initial state the tip is far from the wall: no force, only sensor noise.
//! let (f_e, f_meas) = sensing.sense(plant.disturbance(), plant.state());
//! assert_eq!(f_e.norm(), 0.0);
//! assert!(f_meas.norm() < 0.1);
//! ```

use std::cell::RefCell;

use plant_sim::contact::TipState;
use plant_sim::{
    Contact, Disturbance, DisturbanceSum, ForceSensor, ForceSensorParams, NeedleInsertion,
    NeedleParams, Plant, PlantError, Surface, TissueContact, Wall, WallLaw, contact_on_arm,
};
use rt_core::{JointState, TwoLinkArm, Vector};

use super::{MasterMode, SimError};
use crate::scenario::{ArmDynamics, JOINTS, Scenario};

/// The task frame's dimension: the contact forces, the force sensor and the feedback are
/// planar, written for the paper's arm.
pub const TASK_DIM: usize = 2;

/// `v`'s first entries in a vector of `B` (zero beyond `A`): how a run generic in the
/// joint count `N` hands joint vectors to the paper arm's planar models (contact, master
/// arm; run only when `N = 2`, where this is the identity) and puts the task-frame force
/// into the wire's `[f64; N]` (its first two entries; zero for an arm without contact).
pub fn resize<const A: usize, const B: usize>(v: &Vector<A>) -> Vector<B> {
    Vector::<B>::from_fn(|i, _| if i < A { v[i] } else { 0.0 })
}

/// The tissue the instrument tip can meet (`--contact`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum ContactKind {
    /// Free space: `F_e = 0`.
    #[default]
    None,
    /// A soft-tissue Kelvin-Voigt wall 1 cm before the deepest point of the paper's
    /// trajectory (about 5 N there).
    Wall,
    /// A needle insertion 1.5 cm before that point (punctures once at 1 cm, 2 N).
    Needle,
}

impl ContactKind {
    /// The tissue model at the documented site (docs/world-models.md, "A site for the
    /// paper's trajectory").
    pub fn model(self) -> Result<TissueContact<2>, String> {
        let normal = Vector::<2>::new(0.714, 0.700).normalize();
        let surface = |x: f64, y: f64| {
            Surface::new(Vector::<2>::new(x, y), normal).map_err(|e| e.to_string())
        };
        Ok(match self {
            Self::None => TissueContact::Free,
            Self::Wall => TissueContact::Wall(
                Wall::new(surface(0.8916, -0.7493)?, WallLaw::SOFT_TISSUE_KELVIN_VOIGT)
                    .map_err(|e| e.to_string())?,
            ),
            Self::Needle => TissueContact::Needle(
                NeedleInsertion::new(surface(0.8952, -0.7458)?, NeedleParams::SOFT_TISSUE)
                    .map_err(|e| e.to_string())?,
            ),
        })
    }

    /// `"none"`, `"wall"` or `"needle"`: the value of `--contact`.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::None => "none",
            Self::Wall => "wall",
            Self::Needle => "needle",
        }
    }
}

/// What a run simulates around its scenario: how the master moves and the tissue at the
/// tip (`--master-mode`, `--contact`). The default, the scripted master in free space, is
/// the paper's simulation.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct WorldChoice {
    /// How the master moves.
    pub master_mode: MasterMode,
    /// The tissue at the instrument tip.
    pub contact: ContactKind,
}

/// The scenario's disturbance plus the tissue contact `J(q)^T F_e(q, q')`, evaluated in
/// every RK4 stage. The contact sits in a `RefCell` because the needle model moves its
/// state on (`commit`) once per tick while the plant holds the world by shared reference;
/// single-threaded, no lock, no allocation.
///
/// The contact is the paper's arm's (`TwoLinkArm`'s planar kinematics); for any other
/// arm the world is free space ([`World::new`] refuses a contact for it).
pub struct World<const N: usize = JOINTS> {
    base: DisturbanceSum<N>,
    /// The true arm when it is the paper's (then `N = 2`), for the contact.
    arm: Option<TwoLinkArm>,
    contact: RefCell<TissueContact<TASK_DIM>>,
}

impl<const N: usize> Disturbance<N> for World<N> {
    fn torque(&self, t_s: f64, q: &Vector<N>, qd: &Vector<N>) -> Vector<N> {
        let base = self.base.torque(t_s, q, qd);
        match (&*self.contact.borrow(), &self.arm) {
            // Bit for bit the scenario's disturbance alone.
            (TissueContact::Free, _) | (_, None) => base,
            (contact, Some(arm)) => {
                let on_arm = contact_on_arm(arm, contact, &resize(q), &resize(qd));
                base + resize::<2, N>(&on_arm.joint_torque_nm)
            }
        }
    }
}

impl<const N: usize> World<N> {
    /// The scenario's disturbance on its true arm, with `contact` at the tip (only on the
    /// paper's arm).
    pub fn new<D: ArmDynamics<N>>(
        sc: &Scenario<N, D>,
        contact: TissueContact<TASK_DIM>,
    ) -> Result<Self, SimError> {
        let arm = sc.arm.truth.paper_arm();
        if arm.is_none() && !matches!(contact, TissueContact::Free) {
            return Err(SimError::Setup(format!(
                "--contact: the tissue models are written for the paper's planar 2-link arm; scenario {} has the {N}-joint arm {} (use --contact none)",
                sc.name, sc.arm.name
            )));
        }
        Ok(Self {
            base: sc.disturbance.clone(),
            arm,
            contact: RefCell::new(contact),
        })
    }

    /// Moves the contact model on to `state` and returns `F_e` there, N (task frame).
    pub fn commit(&self, state: &JointState<N>) -> Vector<TASK_DIM> {
        let mut contact = self.contact.borrow_mut();
        let Some(arm) = &self.arm else {
            return Vector::zeros();
        };
        if let TissueContact::Free = &*contact {
            return Vector::zeros();
        }
        let tip = TipState::of_arm(arm, &resize(&state.q), &resize(&state.qd));
        contact.commit(&tip);
        contact.force(&tip)
    }
}

/// The true arm in its world.
pub type WorldPlant<const N: usize = JOINTS, D = TwoLinkArm> = Plant<D, World<N>, N>;

/// The scenario's true arm with its disturbance and `contact`, from its initial state:
/// the plant of `teleop sim` and the timing replay (the plant process builds the same).
/// With [`ContactKind::None`] it integrates, bit for bit, the scenario's disturbance
/// alone.
pub fn build_world_plant<const N: usize, D: ArmDynamics<N>>(
    sc: &Scenario<N, D>,
    contact: ContactKind,
) -> Result<WorldPlant<N, D>, SimError> {
    let model = contact
        .model()
        .map_err(|e| SimError::Setup(format!("--contact: {e}")))?;
    Plant::new(
        sc.arm.truth,
        World::new(sc, model)?,
        sc.initial,
        sc.run.rk4_substeps,
    )
    .map_err(|e| SimError::Setup(format!("plant: {e}")))
}

/// The force sensor at the tip (`ForceSensorParams::NANO17_LIKE`, seed 1), read once per
/// integrated tick; without contact there is none, and the measurement is 0 (so a rate
/// whose Nyquist frequency is below the sensor's 200 Hz cut-off runs without contact).
pub struct ForceSensing {
    sensor: Option<ForceSensor<2>>,
}

impl ForceSensing {
    /// The sensor of a run with `contact`, sampled every `period_ns`.
    pub fn new(period_ns: i64, contact: ContactKind) -> Result<Self, PlantError> {
        let sensor = match contact {
            ContactKind::None => None,
            ContactKind::Wall | ContactKind::Needle => Some(ForceSensor::new(
                ForceSensorParams::<2>::NANO17_LIKE,
                crate::ticks::period_s(period_ns),
                1,
            )?),
        };
        Ok(Self { sensor })
    }

    /// Commits `world`'s contact to the plant's `state` and measures it: `(F_e, F_meas)`,
    /// task frame, N. Call once per tick, in tick order (the sensor's noise and filter
    /// move on with each reading).
    pub fn sense<const N: usize>(
        &mut self,
        world: &World<N>,
        state: &JointState<N>,
    ) -> (Vector<TASK_DIM>, Vector<TASK_DIM>) {
        let f_e = world.commit(state);
        let f_meas = match &mut self.sensor {
            Some(sensor) => sensor.measure(&f_e),
            None => Vector::zeros(),
        };
        (f_e, f_meas)
    }
}
