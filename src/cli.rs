//! The command line: one subcommand per module.

use clap::{Parser, Subcommand};

/// Real-time SMC-DOB control for delayed bilateral surgical teleoperation.
#[derive(Debug, Parser)]
#[command(name = "teleop", version, about, long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Option<Command>,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Simulate a scenario in-process, lockstep and deterministic, as fast as possible.
    Sim(crate::sim::SimArgs),
    /// Measure the real-time executor's wake-up latency, cyclictest-style.
    Latency(crate::latency::LatencyArgs),
    /// Plot an existing trace CSV (the paper's Section IV figures).
    Plot(crate::plot::PlotArgs),
    /// Overlay the same quantity from several traces on one figure.
    Compare(crate::plot::CompareArgs),
    /// Run the deployed system: plant, controller and master processes over shared memory.
    Run(crate::run::RunArgs),
    /// One process of `teleop run`: the master (started by `teleop run`).
    #[command(hide = true)]
    Master(crate::process::master::MasterArgs),
    /// One process of `teleop run`: the controller (started by `teleop run`).
    #[command(hide = true)]
    Controller(crate::process::controller::ControllerArgs),
    /// One process of `teleop run`: the plant (started by `teleop run`).
    #[command(hide = true)]
    Plant(crate::process::plant::PlantArgs),
    /// Print an arm's dynamics (M, C, C q', G, inverse dynamics) at one state, from URDF.
    #[command(long_about = crate::arm::command::LONG_ABOUT)]
    Arm(crate::arm::command::ArmArgs),
    /// Soak the deployed system (`teleop run`) at 4 kHz, optionally under CPU load: PASS/FAIL.
    Soak(crate::soak::SoakArgs),
    /// Replay a recording (`teleop run --record`) through the controller, bit for bit, or
    /// through a changed one (`--set`, `--scenario`).
    Replay(crate::recording::command::ReplayArgs),
}
