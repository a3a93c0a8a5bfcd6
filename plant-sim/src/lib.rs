//! # plant-sim
//!
//! The world around the controller: the "true" arm integrated between controller ticks
//! ([`Plant`]), the disturbance profiles that act on it ([`DisturbanceSum`] and its
//! terms) and the master trajectories the operator's hand would produce
//! ([`MasterTrajectory`]). Tissue contact, the force sensor, the simulated master arm, the holding brake
//! and the drive that applies the torque commands ([`drive`])
//! live beside them (docs/world-models.md, docs/safety.md).
//!
//! Everything here is allocation-free per step, so a real-time plant process can use it
//! as well as the in-process simulator. Only loading a trajectory table allocates, once,
//! at start-up.
//!
//! ```
//! use plant_sim::{DisturbanceSum, DisturbanceTerm, Plant};
//! use rt_core::{JointState, TwoLinkArm, Vector};
//! let world = DisturbanceSum::from_terms([DisturbanceTerm::PaperEq46]).expect("one term");
//! let mut plant = Plant::new(TwoLinkArm::PAPER, world, JointState::at_rest(Vector::<2>::zeros()), 4)
//!     .expect("valid plant");
//! // Hold the gravity torque at q = 0 for one 1 ms tick: the arm barely moves.
//! let tau = Vector::<2>::new(127.4, 24.5);
//! plant.advance(0.0, &tau, 1e-3).expect("finite state");
//! assert!(plant.state().q.norm() < 1e-5);
//! ```
#![forbid(unsafe_code)]

pub mod disturbance;
pub mod error;
pub mod plant;
mod rk4;
pub mod trajectory;

pub use disturbance::{
    Disturbance, DisturbanceSum, DisturbanceTerm, Friction, MAX_DISTURBANCE_TERMS, NoDisturbance,
    Sinusoid,
};
pub use error::PlantError;
pub use plant::{Plant, lumped_disturbance};
pub use trajectory::{MasterTrajectory, SineTrajectory, TableTrajectory, Trajectory};

pub mod brake;
pub mod drive;

// World models around the arms: tissue contact, force sensor, simulated master arm
// (docs/world-models.md).
pub mod contact;
pub mod force_sensor;
pub mod kinematics;
pub mod master_arm;
pub mod rng;
pub mod surgeon;

pub use contact::{
    Contact, ContactOutput, NeedleInsertion, NeedleParams, NeedlePhase, Surface, TipState,
    TissueContact, Wall, WallLaw, contact_on_arm,
};
pub use force_sensor::{ForceSensor, ForceSensorParams};
pub use kinematics::{Jacobian, Kinematics};
pub use master_arm::{MAX_MASTER_SUBSTEPS, MasterArm};
pub use rng::Xoshiro256StarStar;
pub use surgeon::{Surgeon, SurgeonGains, SurgeonTorque};
