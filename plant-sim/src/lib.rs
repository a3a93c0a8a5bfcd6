//! # plant-sim
//!
//! The world around the controller: the arm integrated between controller ticks,
//! disturbance profiles, master trajectories and (later) tissue contact.

/// The plant's holding brake, engaged when the torque command goes stale.
pub mod brake;

// World models around the arms: tissue contact, force sensor, simulated master arm
// (docs/world-models.md).
pub mod contact;
pub mod force_sensor;
pub mod kinematics;
pub mod master_arm;
pub mod rng;
pub mod surgeon;
pub mod world_error;

pub use contact::{
    Contact, ContactOutput, NeedleInsertion, NeedleParams, NeedlePhase, Surface, TipState,
    TissueContact, Wall, WallLaw, contact_on_arm,
};
pub use force_sensor::{ForceSensor, ForceSensorParams};
pub use kinematics::{Jacobian, Kinematics};
pub use master_arm::{MAX_MASTER_SUBSTEPS, MasterArm};
pub use rng::Xoshiro256StarStar;
pub use surgeon::{Surgeon, SurgeonGains, SurgeonTorque};
pub use world_error::WorldError;
