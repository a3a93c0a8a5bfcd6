//! What `teleop sim --timing-of` reports (computed by [`crate::timing_replay`]).

use serde::Serialize;

/// The first place where two records differ.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Divergence {
    /// The tick.
    pub tick: u64,
    /// The signal, e.g. `tau_1` (joint 1's applied torque).
    pub signal: String,
    /// The run's value.
    pub run: f64,
    /// The replay's value.
    pub sim: f64,
}

/// The `timing_replay` object of `teleop sim --timing-of`'s JSON.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TimingReplay {
    /// The results directory replayed.
    pub dir: String,
    /// Ticks compared.
    pub ticks: u64,
    /// The perturbations replayed.
    pub late_torques: u64,
    /// Controller rows computed from an older state.
    pub stale_states: u64,
    /// Ticks without a controller row.
    pub skipped_cycles: u64,
    /// Ticks without a master row (not sent).
    pub skipped_master_cycles: u64,
    /// Whether every value of every tick is bit-identical.
    pub identical: bool,
    /// The first difference, if any.
    pub first_divergence: Option<Divergence>,
}
