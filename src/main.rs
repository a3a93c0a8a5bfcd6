use std::process::ExitCode;

use clap::Parser;
use teleop::cli::{Cli, Command};

fn main() -> ExitCode {
    shm_bridge::quiet_iceoryx2_logs();
    let cli = Cli::parse();
    match cli.command {
        Some(Command::Sim(args)) => teleop::sim::main(&args),
        Some(Command::Latency(args)) => teleop::latency::main(&args),
        Some(Command::Plot(args)) => teleop::plot::main(&args),
        Some(Command::Compare(args)) => teleop::plot::compare_main(&args),
        Some(Command::Run(args)) => teleop::run::main(&args),
        #[cfg(feature = "zenoh")]
        Some(Command::Console(args)) => teleop::remote::console_main(&args),
        #[cfg(feature = "zenoh")]
        Some(Command::Patient(args)) => teleop::remote::patient_main(&args),
        #[cfg(not(feature = "zenoh"))]
        Some(Command::Console(_)) => teleop::cli::without_zenoh("console"),
        #[cfg(not(feature = "zenoh"))]
        Some(Command::Patient(_)) => teleop::cli::without_zenoh("patient"),
        Some(Command::Master(args)) => teleop::process::master::main(&args),
        Some(Command::Controller(args)) => teleop::process::controller::main(&args),
        Some(Command::Plant(args)) => teleop::process::plant::main(&args),
        Some(Command::Soak(args)) => teleop::soak::main(&args),
        Some(Command::Arm(args)) => teleop::arm::command::main(&args),
        Some(Command::Replay(args)) => teleop::recording::command::main(&args),
        None => teleop::run::main(&teleop::run::RunArgs::default_run()),
    }
}
