//! The wiring every entry point shares: what a scenario builds (the tracking controller,
//! the safety pipeline's configuration), what a run records per tick ([`Record`],
//! [`Run`]) and the typed summary computed from it ([`Summary`], the JSON of `teleop sim`
//! and the metrics part of `teleop run`'s).
//!
//! `teleop sim`, the timing replay, the three processes, `teleop run` and `teleop soak`
//! import it; it imports none of them (only `scenario`, `metrics` and the crates
//! below).

mod build;
mod error;
mod fault_link;
mod record;
mod replay;
mod summary;

pub use build::{build_controller, build_pipeline, build_sim_plant, pipeline_config};
pub use error::SimError;
pub use fault_link::{FAULT_LINK_CAPACITY, FaultLink, LinkSample, Offered};
pub use record::{JoinedTick, Record, Run, SafetySummary};
pub use replay::{Divergence, TimingReplay};
pub use summary::{Summary, TransitionSummary, render_table, summarize};
