//! # rt-core
//!
//! The control core of the teleoperation stack: the arm dynamics, the sliding mode
//! controller (SMC, eq. 10), the nonlinear disturbance observer (DOB, eqs. 11-13), their
//! composite (SMC-DOB, eq. 14) and the delay line that turns a stream of timestamped
//! master samples into the paper's `q_m(t - T(t))`.
//!
//! Plain math on fixed-size nalgebra types, const-generic in the number of joints `N`:
//! no I/O, no clock, no allocation, `no_std`.
#![no_std]
#![forbid(unsafe_code)]

#[cfg(test)]
extern crate std;

pub mod dynamics;

pub use dynamics::{Dynamics, TwoLinkArm};

/// A joint-space vector (positions, velocities, torques, ...).
pub type Vector<const N: usize> = nalgebra::SVector<f64, N>;
/// A joint-space square matrix (inertia, Coriolis, observer gains, ...).
pub type Matrix<const N: usize> = nalgebra::SMatrix<f64, N, N>;
