//! Recordings of a run's controller inputs, and their bit-for-bit replay.
//!
//! `teleop run --record FILE` has the controller process record, from its real-time
//! cycle, every input that decides its output, at the tick it used it: each master
//! sample and plant state offered to the safety pipeline (with the clock reading its
//! guards compared), each plant brake report and safe-stop request, each step's result
//! (what it published, its mode, the torque) and its safety events. The header carries
//! the resolved scenario and the build id. `teleop replay FILE` runs the same pipeline
//! on those inputs and checks every step bit for bit; `--set` and `--scenario` replay
//! them through a changed controller.
//!
//! - [`mod@format`]: the byte layout (docs/recording.md), encoding and decoding;
//! - [`header`]: the header a controller writes;
//! - [`writer`]: writing on the non-real-time side;
//! - [`reader`]: reading, with the byte offset where a damaged file stops;
//! - [`replay`]: the offline replay and the what-if change;
//! - [`command`]: `teleop replay`.

pub mod command;
pub mod format;
pub mod header;
pub mod reader;
pub mod replay;
pub mod writer;

pub use format::{BuildId, Entry, Header, RecordedScenario};
pub use reader::{Recording, read};
pub use replay::{Change, Divergence, ReplayOutcome};
pub use writer::RecordWriter;
