//! The one error type of the plotting shell: every message names the file, line and column,
//! or the option, the value and what is allowed.
use std::fmt;
use std::path::PathBuf;
use std::process::ExitCode;

/// What went wrong while reading inputs or writing figures.
#[derive(Debug)]
pub enum PlotError {
    /// A file could not be read, created or written.
    Io {
        path: PathBuf,
        action: &'static str,
        source: std::io::Error,
    },
    /// A trace CSV or `.hgrm` file is malformed. `line` is 1-based; `column` is the header
    /// name of the offending field when there is one.
    Parse {
        file: String,
        line: usize,
        column: Option<String>,
        message: String,
    },
    /// An in-memory trace does not have the Trace CSV's columns.
    Trace { message: String },
    /// An option has a value that cannot be used (an empty `value`: it is missing).
    Option {
        name: &'static str,
        value: String,
        allowed: String,
    },
    /// Drawing or rasterising failed (a bug or resource problem, not bad input).
    Render { message: String },
}

impl PlotError {
    /// Exit code convention of the `teleop` binary: 2 for bad input, 1 for runtime failure.
    pub fn exit_code(&self) -> ExitCode {
        match self {
            PlotError::Io { action, .. } if *action == "read" => ExitCode::from(2),
            PlotError::Parse { .. } | PlotError::Trace { .. } | PlotError::Option { .. } => {
                ExitCode::from(2)
            }
            PlotError::Io { .. } | PlotError::Render { .. } => ExitCode::FAILURE,
        }
    }

    pub(crate) fn render(message: impl fmt::Display) -> Self {
        PlotError::Render {
            message: message.to_string(),
        }
    }

    pub(crate) fn option(
        name: &'static str,
        value: impl fmt::Display,
        allowed: impl Into<String>,
    ) -> Self {
        PlotError::Option {
            name,
            value: value.to_string(),
            allowed: allowed.into(),
        }
    }
}

impl fmt::Display for PlotError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            PlotError::Io {
                path,
                action,
                source,
            } => write!(f, "cannot {action} {}: {source}", path.display()),
            PlotError::Parse {
                file,
                line,
                column: Some(column),
                message,
            } => write!(f, "{file}:{line}: column `{column}`: {message}"),
            PlotError::Parse {
                file,
                line,
                column: None,
                message,
            } => write!(f, "{file}:{line}: {message}"),
            PlotError::Trace { message } => write!(f, "invalid trace: {message}"),
            PlotError::Option {
                name,
                value,
                allowed,
            } if value.is_empty() => write!(f, "{name} is missing: {allowed}"),
            PlotError::Option {
                name,
                value,
                allowed,
            } => write!(f, "{name} = `{value}` cannot be used: {allowed}"),
            PlotError::Render { message } => write!(f, "cannot draw the figure: {message}"),
        }
    }
}

impl std::error::Error for PlotError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            PlotError::Io { source, .. } => Some(source),
            _ => None,
        }
    }
}
