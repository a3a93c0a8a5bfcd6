//! Fail-safe building blocks: every failure of the running system ends in a known safe
//! state (issue 5). Pure, allocation-free, deterministic: time comes in as `i64` ns, and
//! nothing here reads a clock, locks or panics on the per-tick path.
//!
//! - [`sample_guard`]: validation of master commands, slave states and torque commands
//!   (finite, in range, in order), per-reason counters, and [`sanitize_torque`], the
//!   final gate on every published torque.
//! - [`master_watchdog`]: Live / Holding / SafeStop / Resuming on the master stream, with a
//!   smooth hold-to-rest and a jump-free blend back.
//! - [`plant_watchdog`]: stop commanding after `N` periods without plant state.
//! - [`safe_stop`]: position hold with damping on the nominal model.
//! - [`events`]: the events of all of the above and a fixed-capacity log.
//!
//! The plant's side (the brake on a stale torque stream) is `plant_sim::brake`. How these
//! are wired into the processes, and the deadlines, is in `docs/safety.md`.

mod error;
pub mod events;
pub mod following_error;
pub mod master_watchdog;
pub mod plant_watchdog;
pub mod safe_stop;
pub mod sample_guard;

pub use error::SafetyConfigError;
pub use events::{EventLog, SafetyEvent, StopCause};
pub use following_error::{FollowingErrorConfig, FollowingErrorMonitor, FollowingErrorTrip};
pub use master_watchdog::{
    MasterMode, MasterOutput, MasterTransition, MasterWatchdog, MasterWatchdogConfig,
};
pub use plant_watchdog::{
    PlantCommand, PlantOutput, PlantTransition, PlantWatchdog, PlantWatchdogConfig,
};
pub use safe_stop::{SafeStop, SafeStopGains, SafeStopOutput};
pub use sample_guard::{
    MasterGuard, MasterSamples, RejectCounters, RejectReason, Rejection, SampleGuard, SampleLimits,
    SlaveStateGuard, SlaveStates, TorqueCommandGuard, TorqueCommands, TorqueFix, TorqueSanitizer,
    sanitize_torque,
};
