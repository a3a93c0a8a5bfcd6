//! Every default of the scenario schema, in one place: what a field that a file leaves out
//! takes. `docs/scenario.md` lists these (its table is generated from them and checked by
//! a test). Where a default is the core's or the plant's, it is that crate's constant, not
//! a copy.

use rt_core::ReferenceShaping;
use rt_core::TwoLinkArm;
use rt_core::safety::MasterWatchdogConfig;

use super::JOINTS;

/// `run.rate_hz`, Hz.
pub const RATE_HZ: f64 = 1000.0;
/// `run.duration_s`, s.
pub const DURATION_S: f64 = 20.0;
/// `run.rk4_substeps` (the built-ins set 1).
pub const RK4_SUBSTEPS: i64 = 4;
/// `run.metrics_window_start_s`, s.
pub const METRICS_WINDOW_START_S: f64 = 2.0;

/// `[controller.reference]` (robust SMC-DOB): the core's defaults.
pub const REFERENCE: ReferenceShaping = ReferenceShaping::DEFAULT;

/// `master.trajectory` when absent: the paper's sine, amplitude per joint, rad.
pub const MASTER_AMPLITUDE_RAD: f64 = plant_sim::trajectory::PAPER_AMPLITUDE_RAD;
/// `master.trajectory` when absent: the paper's sine, rad/s.
pub const MASTER_OMEGA_RAD_S: f64 = plant_sim::trajectory::PAPER_OMEGA_RAD_S;

/// `[initial]` positions and velocities, rad and rad/s (every joint).
pub const INITIAL: f64 = 0.0;

/// `[arm.nominal]`: the paper's arm (`[arm.true]` defaults to the nominal one).
pub const ARM_NOMINAL: TwoLinkArm = TwoLinkArm::PAPER;

/// `arm.gravity_mps2` of a URDF arm: URDF's convention, m/s^2 in the base frame.
pub const URDF_GRAVITY_MPS2: [f64; 3] = crate::arm::URDF_GRAVITY_MPS2;
/// `arm.true_mass_scale` of a URDF arm: the true arm is the nominal one.
pub const TRUE_MASS_SCALE: f64 = 1.0;

/// `phase_rad` of a `sinusoid` disturbance, rad.
pub const SINUSOID_PHASE_RAD: f64 = 0.0;
/// `viscous_nm_s_per_rad` and `coulomb_nm` of a `friction` disturbance (every joint).
pub const FRICTION_COEFFICIENT: f64 = 0.0;
/// `velocity_scale_rad_s` of a `friction` disturbance, rad/s.
pub const FRICTION_VELOCITY_SCALE_RAD_S: f64 = 0.01;

/// `[safety]` watchdog timeouts and blend: the core's defaults.
pub const MASTER_WATCHDOG: MasterWatchdogConfig = MasterWatchdogConfig::DEFAULT;
/// `safety.future_tolerance_s`, s.
pub const FUTURE_TOLERANCE_S: f64 = 0.0;
/// `safety.safe_stop_kp_nm_per_rad` (every joint), N m/rad: the core's default.
pub const SAFE_STOP_KP_NM_PER_RAD: f64 = rt_core::pipeline::DEFAULT_SAFE_STOP_KP_NM_PER_RAD;
/// `safety.safe_stop_kd_nm_s_per_rad` (every joint), N m s/rad: the core's default.
pub const SAFE_STOP_KD_NM_S_PER_RAD: f64 = rt_core::pipeline::DEFAULT_SAFE_STOP_KD_NM_S_PER_RAD;
/// `safety.brake_damping_nm_s_per_rad`, N m s/rad per joint, for the paper's arm (a URDF
/// arm's scenario gives its own).
pub const BRAKE_DAMPING_NM_S_PER_RAD: [f64; JOINTS] = [50.0, 10.0];

/// `safety.following_error_rad` (every joint), rad: see docs/safety.md, "Following
/// error", for the argument.
pub const FOLLOWING_ERROR_RAD: f64 = 0.02;
/// `safety.following_error_s`, s: see docs/safety.md, "Following error".
pub const FOLLOWING_ERROR_S: f64 = 0.005;

/// `faults.master_loss_rate`.
pub const MASTER_LOSS_RATE: f64 = 0.0;
/// `faults.seed`.
pub const FAULT_SEED: u64 = 0;
