//! `teleop sim`: the in-process lockstep simulator. (Stub: to be written.)
use std::process::ExitCode;

#[derive(Debug, Clone, clap::Args)]
pub struct SimArgs {}

impl SimArgs {
    /// What `teleop` with no arguments runs.
    pub fn default_run() -> Self {
        Self {}
    }
}

pub fn main(_args: &SimArgs) -> ExitCode {
    eprintln!("teleop sim: not implemented yet");
    ExitCode::FAILURE
}
