//! # plant-sim
//!
//! The world around the controller: the arm integrated between controller ticks,
//! disturbance profiles, master trajectories and (later) tissue contact.
pub mod brake;
