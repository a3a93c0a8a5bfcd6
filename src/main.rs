use std::process::ExitCode;

use clap::Parser;
use teleop::cli::{self, Cli};

fn main() -> ExitCode {
    shm_bridge::quiet_iceoryx2_logs();
    cli::main(Cli::parse())
}
