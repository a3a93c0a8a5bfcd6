//! The command line: one subcommand per module, and [`main`], which runs the one given.
//! The top of the crate: no other module imports it outside tests (docs/architecture.md).

use std::process::ExitCode;

use clap::{Parser, Subcommand};

use crate::process::Launch;
use crate::run::{MasterLink, RunArgs};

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
    /// The surgeon's console on its own host: the master and its zenoh gateway
    /// (`--connect ENDPOINT` or `--listen ENDPOINT`; docs/transport.md).
    #[cfg(feature = "zenoh")]
    Console(crate::remote::RemoteArgs),
    /// The patient side on its own host: the controller, the plant and their zenoh
    /// gateway; prints the run's verdict (docs/transport.md).
    #[cfg(feature = "zenoh")]
    Patient(crate::remote::RemoteArgs),
    /// `teleop console` in a build without the cargo feature `zenoh`: says so, exit 2.
    #[cfg(not(feature = "zenoh"))]
    #[command(hide = true)]
    Console(WithoutZenoh),
    /// `teleop patient` in a build without the cargo feature `zenoh`: says so, exit 2.
    #[cfg(not(feature = "zenoh"))]
    #[command(hide = true)]
    Patient(WithoutZenoh),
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

/// Runs the command `cli` names; `teleop` with no arguments runs the main job, `teleop run`
/// of the default scenario.
pub fn main(cli: Cli) -> ExitCode {
    match cli.command {
        Some(Command::Sim(args)) => crate::sim::main(&args),
        Some(Command::Latency(args)) => crate::latency::main(&args),
        Some(Command::Plot(args)) => crate::plot::main(&args),
        Some(Command::Compare(args)) => crate::plot::compare_main(&args),
        Some(Command::Run(args)) => run(&args),
        #[cfg(feature = "zenoh")]
        Some(Command::Console(args)) => crate::remote::console_main(&args),
        #[cfg(feature = "zenoh")]
        Some(Command::Patient(args)) => crate::remote::patient_main(&args),
        #[cfg(not(feature = "zenoh"))]
        Some(Command::Console(_)) => without_zenoh("console"),
        #[cfg(not(feature = "zenoh"))]
        Some(Command::Patient(_)) => without_zenoh("patient"),
        Some(Command::Master(args)) => crate::process::main(Launch::Master(&args)),
        Some(Command::Controller(args)) => crate::process::main(Launch::Controller(&args)),
        Some(Command::Plant(args)) => crate::process::main(Launch::Plant(&args)),
        Some(Command::Soak(args)) => crate::soak::main(&args),
        Some(Command::Arm(args)) => crate::arm::command::main(&args),
        Some(Command::Replay(args)) => crate::recording::command::main(&args),
        None => run(&RunArgs::default_run()),
    }
}

/// `teleop run`: its processes over iceoryx2 alone, or with `--master-link zenoh` the
/// master's link through the two zenoh gateways.
fn run(args: &RunArgs) -> ExitCode {
    match args.master_link {
        MasterLink::Iceoryx2 => crate::run::main(args),
        #[cfg(feature = "zenoh")]
        MasterLink::Zenoh => crate::remote::local::main(args),
        #[cfg(not(feature = "zenoh"))]
        MasterLink::Zenoh => without_zenoh("run --master-link zenoh"),
    }
}

/// Whatever follows `teleop console` or `teleop patient` in a build without zenoh.
#[cfg(not(feature = "zenoh"))]
#[derive(Debug, Clone, clap::Args)]
pub struct WithoutZenoh {
    #[arg(trailing_var_arg = true, allow_hyphen_values = true, hide = true)]
    pub args: Vec<String>,
}

/// What `what` (a command or option of the zenoh link) does in a build without the cargo
/// feature `zenoh`: an error naming the feature, exit 2.
#[cfg(not(feature = "zenoh"))]
fn without_zenoh(what: &str) -> ExitCode {
    eprintln!(
        "teleop: {what}: this teleop was built without its cargo feature `zenoh` (on by \
         default; `cargo build --release` builds it)"
    );
    ExitCode::from(2)
}
