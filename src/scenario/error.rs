//! Why a scenario could not be loaded: every error names the field, the value and what
//! is allowed.

use std::fmt;
use std::path::PathBuf;

/// Why a scenario could not be loaded.
#[derive(Clone, Debug, PartialEq)]
pub enum ScenarioError {
    /// Not a built-in name and not a file.
    UnknownScenario {
        /// What was asked for.
        name: String,
        /// The built-in names.
        known: Vec<&'static str>,
    },
    /// A file could not be read.
    Read {
        /// The file.
        path: PathBuf,
        /// The OS error.
        reason: String,
    },
    /// The TOML is malformed or does not fit the schema (the toml crate's located message).
    Toml {
        /// Which scenario.
        origin: String,
        /// The located message.
        message: String,
    },
    /// A field is outside its allowed range.
    OutOfRange {
        /// Dotted path, e.g. `controller.lambda[1]`.
        field: String,
        /// The value as written.
        value: String,
        /// What is allowed.
        allowed: String,
    },
    /// A field is missing, superfluous, or contradicts another one.
    Invalid {
        /// Dotted path.
        field: String,
        /// What is wrong and what would be right.
        reason: String,
    },
}

impl fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::UnknownScenario { name, known } => write!(
                f,
                "unknown scenario `{name}`: not a file and not a built-in; built-in scenarios are {}",
                known.join(", ")
            ),
            Self::Read { path, reason } => write!(f, "cannot read {}: {reason}", path.display()),
            Self::Toml { origin, message } => write!(f, "scenario {origin}: {message}"),
            Self::OutOfRange {
                field,
                value,
                allowed,
            } => write!(f, "{field} = {value} is out of range: allowed is {allowed}"),
            Self::Invalid { field, reason } => write!(f, "{field}: {reason}"),
        }
    }
}

impl std::error::Error for ScenarioError {}
