//! # shm-bridge
//!
//! Timestamped samples over iceoryx2 shared memory between the master, controller and
//! plant processes, with the network's delay emulated on the receiving side.
//!
//! - [`wire`]: the four `#[repr(C)]` wire types, each with `seq` and `t_send_ns`.
//! - [`Instance`]: one run's namespace (service names and iceoryx2 file prefix), and the
//!   cleanup of crashed runs ([`cleanup_stale_runs`]).
//! - [`Bridge`], [`Publisher`], [`Subscriber`]: typed ports opened with the one set of
//!   [`SERVICE_SETTINGS`].
//! - [`DelayedLink`]: sequence checks, emulated loss, jitter and delay `T(t)` from a
//!   [`DelaySchedule`] (rt-core profiles or a CSV [`DelayTable`]).
//!
//! The hot path (send, receive, [`DelayedLink::arrive`], [`DelayedLink::output_at`])
//! allocates nothing; `tests/hot_path_alloc.rs` checks it against the pinned iceoryx2.
//!
//! ```
//! use shm_bridge::{Bridge, Instance, SlaveState, TorqueCommand};
//! use rt_core::{JointState, Vector};
//! let run = Instance::new("doc-crate").expect("valid name");
//! {
//!     let plant = Bridge::open(&run, "plant").expect("node");
//!     let controller = Bridge::open(&run, "controller").expect("node");
//!     let mut state_tx = plant.publisher::<SlaveState<2>>().expect("service");
//!     let torque_rx = plant.subscriber::<TorqueCommand<2>>().expect("service");
//!     let state_rx = controller.subscriber::<SlaveState<2>>().expect("service");
//!     let mut torque_tx = controller.publisher::<TorqueCommand<2>>().expect("service");
//!
//!     state_tx.send(SlaveState::from_state(&JointState::at_rest(Vector::zeros()), &Vector::zeros())).expect("send");
//!     let state = state_rx.latest().expect("receive").expect("a state");
//!     torque_tx.send(TorqueCommand::answering(&state, &Vector::<2>::new(0.1, 0.2))).expect("send");
//!     let tau = torque_rx.receive().expect("receive").expect("a torque");
//!     assert_eq!(tau.answers_seq, state.seq);
//! }
//! run.remove().expect("cleanup");
//! assert!(run.leftover_files().is_empty());
//! ```
#![forbid(unsafe_op_in_unsafe_fn)]

mod clock;
mod delay_schedule;
mod delayed_link;
mod error;
mod impairment;
mod instance;
mod port;
mod settings;
pub mod wire;

pub use clock::monotonic_ns;
pub use delay_schedule::{DelaySchedule, DelayTable, MAX_DELAY_TABLE_ROWS, MAX_TABLE_DELAY_S};
pub use delayed_link::{DelayedLink, LinkConfig, LinkCounters};
pub use error::BridgeError;
pub use impairment::Impairment;
pub use instance::{CleanupReport, Instance, MAX_INSTANCE_NAME_LEN, cleanup_stale_runs};
pub use port::{Bridge, Port, Publisher, Sent, StreamStats, Subscriber, connect_all};
pub use settings::{SERVICE_SETTINGS, ServiceSettings};
pub use wire::{BrakeStatus, ForceFeedback, MasterCommand, Message, SlaveState, TorqueCommand};

/// The iceoryx2 release this crate is built and measured against (pinned `=0.9.3`).
pub const ICEORYX2_VERSION: &str = "0.9.3";

/// Quiets iceoryx2's own logger to errors only, unless `IOX2_LOG_LEVEL` says otherwise.
///
/// iceoryx2 logs at info level by default, which prints a warning that no config file
/// was loaded (this crate builds its configuration in code, per instance) into every
/// process's stderr. Call once at process start-up, before the first [`Bridge`].
pub fn quiet_iceoryx2_logs() {
    iceoryx2::prelude::set_log_level_from_env_or(iceoryx2::prelude::LogLevel::Error);
}
