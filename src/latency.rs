//! `teleop latency`: cyclictest-style wake-up latency measurement. (Stub: to be written.)
use std::process::ExitCode;

#[derive(Debug, Clone, clap::Args)]
pub struct LatencyArgs {}

pub fn main(_args: &LatencyArgs) -> ExitCode {
    eprintln!("teleop latency: not implemented yet");
    ExitCode::FAILURE
}
