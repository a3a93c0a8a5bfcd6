//! `teleop`: the imperative shell around `rt-core`.
//!
//! Each subcommand of the `teleop` binary lives in the module of the same name; the
//! modules hold the time, threads, files and processes that the pure core must not.

pub mod arm;
pub mod atomic_file;
pub mod child_process;
pub mod cli;
mod csv_table;
pub mod executor;
#[cfg(feature = "zenoh")]
pub mod gateway;
pub mod latency;
pub mod metrics;
pub mod plot;
pub mod process;
pub mod progress;
pub mod recording;
#[cfg(feature = "zenoh")]
pub mod remote;
pub mod run;
pub mod safety_profile;
pub mod scenario;
pub mod signals;
pub mod sim;
pub mod soak;
pub mod ticks;
pub mod timing_replay;
pub mod trace;
pub mod wiring;
