//! Why a simulated run could not start or stopped.

use plant_sim::PlantError;

use crate::scenario;

/// Why a run could not start (exit code 2) or stopped (exit code 1).
#[derive(Debug)]
pub enum SimError {
    /// The scenario could not be loaded or checked.
    Scenario(scenario::ScenarioError),
    /// The scenario passed its checks but the core or the plant refused it.
    Setup(String),
    /// The simulated world diverged.
    Plant(PlantError),
    /// The simulated master arm diverged (`--master-mode surgeon`).
    Master(PlantError),
    /// Writing the trace failed.
    Trace(std::io::Error),
}

impl SimError {
    /// 2 for bad input or configuration, 1 for a failure while running.
    pub fn exit_code(&self) -> u8 {
        match self {
            Self::Scenario(_) | Self::Setup(_) => 2,
            Self::Plant(_) | Self::Master(_) | Self::Trace(_) => 1,
        }
    }
}

impl std::fmt::Display for SimError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Scenario(e) => write!(f, "{e}"),
            Self::Setup(e) => write!(f, "{e}"),
            Self::Plant(e) => write!(f, "{e}"),
            Self::Master(e) => write!(f, "master arm: {e}"),
            Self::Trace(e) => write!(f, "writing the trace: {e}"),
        }
    }
}

impl std::error::Error for SimError {}
