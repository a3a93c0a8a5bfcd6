//! # rt-core
//!
//! The control core of the teleoperation stack: the arm dynamics (the paper's
//! [`TwoLinkArm`] and any [`SerialChain`] of revolute and prismatic joints), the sliding mode
//! controller (SMC, eq. 10), the nonlinear disturbance observer (DOB, eqs. 11-13), their
//! composite (SMC-DOB, eq. 14), a delay-robust SMC-DOB beyond the paper (eq. 14 plus a
//! reaching term `-K S`, tracking a reference that never jumps) and the delay line that
//! turns a stream of timestamped master samples into the paper's `q_m(t - T(t))`.
//!
//! Plain math on fixed-size nalgebra types, const-generic in the number of joints `N`:
//! no I/O, no clock, no allocation, `no_std`. Constructors check every parameter and
//! return [`CoreError`]; the per-tick [`Controller::step`] never fails, never panics, and
//! always returns a finite torque (zero torque plus a [`StepFault`] when it cannot
//! evaluate the law).
//!
//! ```
//! use rt_core::{Controller, DelayLine, DelayProfile, JointState, MasterSample, Matrix, SmcDob, SmcGains, Switching, TorqueLimit, TwoLinkArm, Vector};
//! const PERIOD_NS: i64 = 1_000_000;
//! let profile = DelayProfile::PaperPiecewise;
//! let mut line = DelayLine::<MasterSample<2>, 1300>::new(
//!     MasterSample::at_rest(Vector::<2>::zeros()), profile.max_delay_ns(), PERIOD_NS).expect("sized for 1.2 s at 1 kHz");
//! let gains = SmcGains { lambda: Vector::<2>::new(150.0, 150.0), switching_gain: 0.2, switching: Switching::Sign };
//! let x = Matrix::<2>::new(0.02, 0.0, -0.02, 0.02);
//! let mut ctl = SmcDob::new(TwoLinkArm::PAPER, gains, x, PERIOD_NS as f64 * 1e-9, TorqueLimit::off()).expect("valid");
//! let state = JointState::at_rest(Vector::<2>::zeros());
//! ctl.reset(&state);
//! let t_ns = 0;
//! line.push(t_ns, MasterSample::at_rest(Vector::<2>::zeros())).expect("increasing stamps");
//! let reference = line.sample_at(t_ns - profile.delay_ns(t_ns));
//! let out = ctl.step(&state, &reference);
//! assert!(out.tau.iter().all(|t| t.is_finite()));
//! ```
#![no_std]
#![forbid(unsafe_code)]

#[cfg(test)]
extern crate std;

mod cholesky;
pub mod controller;
pub mod delay_line;
pub mod delay_profile;
pub mod dob;
pub mod dynamics;
pub mod error;
pub mod joint;
pub mod joint_state;
pub mod pipeline;
pub mod predictor;
pub mod rigid_body;
pub mod robust_smc_dob;
pub mod safety;
pub mod serial_chain;
mod sliding_surface;
pub mod smc;
pub mod smc_dob;
pub mod smooth_reference;
mod spatial;
pub mod switching;
pub mod torque_limit;

pub use controller::{ControlOutput, Controller, StepFault};
pub use delay_line::{DelayLine, Stamped};
pub use delay_profile::{DelayModel, DelayProfile, DelaySegment, MAX_DELAY_SEGMENTS};
pub use dob::Dob;
pub use dynamics::{Dynamics, LawTerms, TwoLinkArm};
pub use error::CoreError;
pub use joint::{Joint, JointKind, rotation_from_rpy};
pub use joint_state::{JointState, MasterSample};
pub use rigid_body::RigidBody;
pub use robust_smc_dob::RobustSmcDob;
pub use serial_chain::SerialChain;
pub use smc::{Smc, SmcGains};
pub use smc_dob::SmcDob;
pub use smooth_reference::{ReferenceShaping, SmoothReference};
pub use switching::Switching;
pub use torque_limit::TorqueLimit;

/// A joint-space vector (positions, velocities, torques, ...).
pub type Vector<const N: usize> = nalgebra::SVector<f64, N>;
/// A joint-space square matrix (inertia, Coriolis, observer gains, ...).
pub type Matrix<const N: usize> = nalgebra::SMatrix<f64, N, N>;
