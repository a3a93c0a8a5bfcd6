//! The wiring every entry point shares: what a scenario builds (the tracking controller,
//! the safety pipeline's configuration), what a run records per tick ([`Record`],
//! [`Run`]) and the typed summary computed from it ([`Summary`], the JSON of `teleop sim`
//! and the metrics part of `teleop run`'s); and the simulated world around the
//! controller: the slave's plant with its tissue contact and force sensor ([`World`],
//! [`ContactKind`]), the master's motion ([`MasterMotion`], [`MasterMode`]) and the force
//! feedback between them ([`FeedbackPath`]).
//!
//! `teleop sim`, the timing replay, the three processes, `teleop run` and `teleop soak`
//! import it; it imports none of them (only `scenario`, `metrics`, `ticks`, `trace` and
//! the crates below).

mod build;
mod error;
mod fault_link;
mod feedback;
mod master_motion;
mod record;
mod replay;
mod sim_master;
mod summary;
mod world;

pub use build::{LINK_CAPACITY, build_controller, build_pipeline, pipeline_config};
pub use error::SimError;
pub use fault_link::{FAULT_LINK_CAPACITY, FaultLink, LinkSample, Offered};
pub use feedback::{FEEDBACK_LINK_CAPACITY, FeedbackLink, FeedbackPath, feedback_link};
pub use master_motion::{MasterMode, MasterMotion};
pub use record::{
    BlindStretchSummary, BlindSummary, ByReason, FollowingErrorStopSummary, FollowingErrorSummary,
    JoinedTick, Record, Run, SafetySummary, StopSummary, by_reason,
};
pub use replay::{Divergence, TimingReplay};
pub use sim_master::SimMaster;
pub use summary::{ArmSummary, Summary, TransitionSummary, render_table, summarize};
pub use world::{
    ContactKind, ForceSensing, TASK_DIM, World, WorldChoice, WorldPlant, build_world_plant, resize,
};
