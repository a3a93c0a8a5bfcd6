//! Every allowed range of the scenario schema, in one place: the checks use these, and
//! the table of `docs/scenario.md` is generated from them (a test keeps the two equal).

use super::check::Range;

/// The longest one-way delay, s (`delay.*`, `metrics.delay_change_settle_s`, a delay spike).
pub const MAX_DELAY_S: f64 = 10.0;

/// The most ticks a `[faults]` tick list may hold.
pub const MAX_FAULT_TICKS: usize = 10_000;

/// The largest `faults.seed` (`2^53`: every seed is exact as a TOML float too).
pub const MAX_FAULT_SEED: i64 = 1 << 53;

pub(super) const RATE_HZ: Range = Range::closed(50.0, 100_000.0, "Hz");
pub(super) const DURATION_S: Range = Range::left_open(0.0, 3600.0, "s");
pub(super) const RK4_SUBSTEPS: Range = Range::closed(1.0, 1000.0, "");
pub(super) const METRICS_WINDOW_START_S: Range = Range::closed(0.0, 3600.0, "s");

pub(super) const LAMBDA: Range = Range::left_open(0.0, 10_000.0, "1/s");
pub(super) const SWITCHING_GAIN: Range = Range::closed(0.0, 10_000.0, "N m");
pub(super) const BOUNDARY: Range = Range::left_open(0.0, 1000.0, "");
pub(super) const CONTROLLER_TORQUE_LIMIT_NM: Range = Range::left_open(0.0, 1e6, "N m");
pub(super) const REACHING_GAIN: Range = Range::left_open(0.0, 1e6, "N m s/rad");
pub(super) const REFERENCE_MAX_ACCEL: Range = Range::left_open(0.0, 1e4, "rad/s^2");
pub(super) const REFERENCE_MIN_TRANSITION: Range =
    Range::left_open(0.0, rt_core::smooth_reference::MAX_TRANSITION_S, "s");
pub(super) const REFERENCE_JUMP_RAD: Range = Range::left_open(0.0, 1.0, "rad");
pub(super) const REFERENCE_JUMP_RAD_S: Range = Range::left_open(0.0, 100.0, "rad/s");
pub(super) const OBSERVER_X: Range = Range::closed(-1e6, 1e6, "");
pub(super) const OBSERVER_X_INVERSE_INERTIA: Range = Range::left_open(0.0, 100.0, "s");

pub(super) const DELAY_S: Range = Range::closed(0.0, MAX_DELAY_S, "s");
pub(super) const SEGMENT_UNTIL_S: Range = Range::closed(0.0, 1e6, "s");
pub(super) const DELAY_CHANGE_SETTLE_S: Range = Range::closed(0.0, MAX_DELAY_S, "s");

pub(super) const MASTER_AMPLITUDE: Range = Range::closed(-10.0, 10.0, "rad");
pub(super) const MASTER_OMEGA: Range = Range::closed(0.0, 1000.0, "rad/s");
pub(super) const INITIAL_Q: Range = Range::closed(-100.0, 100.0, "rad");
pub(super) const INITIAL_QD: Range = Range::closed(-1000.0, 1000.0, "rad/s");

pub(super) const ARM_MASS: Range = Range::left_open(0.0, 1000.0, "kg");
pub(super) const ARM_LENGTH: Range = Range::left_open(0.0, 10.0, "m");
pub(super) const ARM_GRAVITY: Range = Range::closed(0.0, 100.0, "m/s^2");
pub(super) const ARM_GRAVITY_COMPONENT: Range = Range::closed(-100.0, 100.0, "m/s^2");
pub(super) const ARM_TRUE_MASS_SCALE: Range = Range::left_open(0.0, 10.0, "");
/// The joint counts of a URDF arm the shell runs (`[arm] builtin` or `urdf`): each is a
/// monomorphised copy of the run's code.
pub const URDF_JOINTS: [usize; 2] = [6, 7];

pub(super) const SINUSOID_AMPLITUDE: Range = Range::closed(-1e4, 1e4, "N m");
pub(super) const SINUSOID_FREQUENCY: Range = Range::closed(0.0, 1e5, "Hz");
pub(super) const SINUSOID_PHASE: Range = Range::closed(-1000.0, 1000.0, "rad");
pub(super) const FRICTION_VISCOUS: Range = Range::closed(0.0, 1e4, "N m s/rad");
pub(super) const FRICTION_COULOMB: Range = Range::closed(0.0, 1e4, "N m");
pub(super) const FRICTION_VELOCITY_SCALE: Range = Range::left_open(0.0, 100.0, "rad/s");

pub(super) const LIMIT_POSITION: Range = Range::closed(-1000.0, 1000.0, "rad");
pub(super) const LIMIT_QD: Range = Range::left_open(0.0, 1e4, "rad/s");
pub(super) const LIMIT_QDD: Range = Range::left_open(0.0, 1e7, "rad/s^2");
pub(super) const LIMIT_TORQUE: Range = Range::left_open(0.0, 1e6, "N m");
pub(super) const LIMIT_FORCE: Range = Range::left_open(0.0, 1e6, "N");

pub(super) const HOLD_TIMEOUT: Range = Range::left_open(0.0, 10.0, "s");
pub(super) const STOP_TIMEOUT: Range = Range::left_open(0.0, 60.0, "s");
pub(super) const RAMP: Range = Range::left_open(0.0, 10.0, "s");
pub(super) const BLEND: Range = Range::left_open(0.0, 10.0, "s");
pub(super) const BLEND_SPEED: Range = Range::left_open(0.0, 1000.0, "rad/s");
pub(super) const BLEND_ACCEL: Range = Range::left_open(0.0, 1e5, "rad/s^2");
pub(super) const FUTURE_TOLERANCE: Range = Range::closed(0.0, 1.0, "s");
pub(super) const SAFE_STOP_KP: Range = Range::closed(0.0, 1e6, "N m/rad");
pub(super) const SAFE_STOP_KD: Range = Range::left_open(0.0, 1e6, "N m s/rad");
pub(super) const FOLLOWING_ERROR: Range = Range::left_open(0.0, 100.0, "rad");
pub(super) const FOLLOWING_ERROR_TIME: Range = Range::closed(0.0, 10.0, "s");
pub(super) const BRAKE_DAMPING: Range = Range::left_open(0.0, 1e6, "N m s/rad");
/// `safety.drive_damping_nm_s_per_rad`: 0 is the bare zero-order hold.
pub(super) const DRIVE_DAMPING: Range = Range::closed(0.0, 1e6, "N m s/rad");
/// The most periods of `peer_stale_periods` and `escalation_periods`.
pub(super) const MAX_PEER_PERIODS: u32 = 100_000;
/// The most periods of `plant_missed_periods`, `brake_after_periods` and
/// `drive_damping_after_periods`.
pub(super) const MAX_PLANT_PERIODS: u32 = 10_000;

pub(super) const FAULT_WINDOW_START: Range = Range::closed(0.0, 3600.0, "s");
pub(super) const FAULT_WINDOW_DURATION: Range = Range::left_open(0.0, 3600.0, "s");
pub(super) const DELAY_SPIKE_S: Range = Range::left_open(0.0, MAX_DELAY_S, "s");
pub(super) const MASTER_LOSS_RATE: Range = Range::closed(0.0, 0.9, "");
