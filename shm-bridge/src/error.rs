//! The one error type of the crate. Every message names what failed (which service, node,
//! file or parameter), the value, and what would fix it.
use core::fmt;

/// Everything that can go wrong in the bridge.
#[derive(Debug, Clone, PartialEq)]
pub enum BridgeError {
    /// An instance name that cannot be used as a service-name and file-name prefix.
    InvalidInstanceName {
        /// The rejected name.
        name: String,
        /// Why it was rejected.
        reason: &'static str,
    },
    /// An invalid node name.
    InvalidNodeName {
        /// The rejected name.
        name: String,
        /// Why it was rejected.
        reason: String,
    },
    /// The iceoryx2 node could not be created.
    NodeCreation {
        /// The node name.
        node: String,
        /// The instance.
        instance: String,
        /// iceoryx2's failure.
        cause: String,
    },
    /// A service could not be created or opened.
    Service {
        /// The full service name, `<instance>/<stream>`.
        service: String,
        /// iceoryx2's failure.
        cause: String,
        /// What to do about it.
        hint: &'static str,
    },
    /// A publisher or subscriber port could not be created.
    Port {
        /// The full service name.
        service: String,
        /// `"publisher"` or `"subscriber"`.
        port: &'static str,
        /// iceoryx2's failure.
        cause: String,
        /// What to do about it.
        hint: &'static str,
    },
    /// Loan, send or receive failed on a running port.
    Transfer {
        /// The full service name.
        service: String,
        /// `"loan"`, `"send"` or `"receive"`.
        operation: &'static str,
        /// iceoryx2's failure.
        cause: String,
    },
    /// A delay or impairment parameter out of range.
    InvalidParameter {
        /// The parameter.
        parameter: &'static str,
        /// Its value, as given.
        value: String,
        /// What is allowed.
        allowed: &'static str,
    },
    /// A delay CSV file that cannot be used.
    DelayFile {
        /// The file.
        path: String,
        /// 1-based line, 0 for the whole file.
        line: usize,
        /// What is wrong.
        reason: String,
    },
    /// The rt-core delay line refused the configuration (capacity too small, ...).
    DelayLine(rt_core::CoreError),
    /// Removing leftover shared-memory files failed.
    Cleanup {
        /// The file or directory.
        path: String,
        /// The OS error.
        cause: String,
    },
}

impl fmt::Display for BridgeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::InvalidInstanceName { name, reason } => write!(
                f,
                "instance name {name:?} is not usable: {reason} (allowed: 1 to {} characters from A-Z a-z 0-9 and '-')",
                crate::instance::MAX_INSTANCE_NAME_LEN
            ),
            Self::InvalidNodeName { name, reason } => {
                write!(f, "node name {name:?} is not usable: {reason}")
            }
            Self::NodeCreation {
                node,
                instance,
                cause,
            } => write!(
                f,
                "cannot create iceoryx2 node {node:?} of instance {instance:?}: {cause} \
                 (check that /dev/shm and the iceoryx2 root directory are writable)"
            ),
            Self::Service {
                service,
                cause,
                hint,
            } => write!(
                f,
                "cannot create or open service {service:?}: {cause}; {hint}"
            ),
            Self::Port {
                service,
                port,
                cause,
                hint,
            } => write!(
                f,
                "cannot create a {port} on service {service:?}: {cause}; {hint}"
            ),
            Self::Transfer {
                service,
                operation,
                cause,
            } => write!(f, "{operation} on service {service:?} failed: {cause}"),
            Self::InvalidParameter {
                parameter,
                value,
                allowed,
            } => write!(
                f,
                "{parameter} = {value} is out of range (allowed: {allowed})"
            ),
            Self::DelayFile { path, line, reason } => {
                if *line == 0 {
                    write!(f, "delay file {path}: {reason}")
                } else {
                    write!(f, "delay file {path}, line {line}: {reason}")
                }
            }
            Self::DelayLine(e) => write!(f, "delay line: {e}"),
            Self::Cleanup { path, cause } => write!(f, "cannot remove {path}: {cause}"),
        }
    }
}

impl std::error::Error for BridgeError {}

impl From<rt_core::CoreError> for BridgeError {
    fn from(e: rt_core::CoreError) -> Self {
        Self::DelayLine(e)
    }
}
