//! `teleop plot` and `teleop compare`: figures from trace files. (Stub: to be written.)
use std::process::ExitCode;

#[derive(Debug, Clone, clap::Args)]
pub struct PlotArgs {}

#[derive(Debug, Clone, clap::Args)]
pub struct CompareArgs {}

pub fn main(_args: &PlotArgs) -> ExitCode {
    eprintln!("teleop plot: not implemented yet");
    ExitCode::FAILURE
}

pub fn compare_main(_args: &CompareArgs) -> ExitCode {
    eprintln!("teleop compare: not implemented yet");
    ExitCode::FAILURE
}
