//! # plant-sim
//!
//! The world around the controller: the arm integrated between controller ticks,
//! disturbance profiles, master trajectories and (later) tissue contact.

// World models around the arms (tissue contact, force sensor, simulated master arm).
pub mod contact;
pub mod force_sensor;
pub mod kinematics;
pub mod rng;
pub mod world_error;
