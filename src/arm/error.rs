//! Why an arm could not be loaded: every error names the file, the element (with its line)
//! and what is allowed. All of them are input errors (exit code 2).

use std::fmt;
use std::path::PathBuf;

/// Where in a URDF file an element is: `FILE:LINE:COL: <tag name="...">`.
#[derive(Clone, Debug, PartialEq)]
pub struct Place {
    /// The file (or built-in arm) the text came from.
    pub source: String,
    /// 1-based line of the element's start (0: the file as a whole).
    pub line: u32,
    /// 1-based column of the element's start.
    pub col: u32,
    /// `<tag name="...">`, or `<tag>` when it has no name.
    pub element: String,
}

impl fmt::Display for Place {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.line == 0 {
            write!(f, "{}: {}", self.source, self.element)
        } else {
            write!(
                f,
                "{}:{}:{}: {}",
                self.source, self.line, self.col, self.element
            )
        }
    }
}

/// Why an arm could not be loaded.
#[derive(Debug)]
pub enum ArmError {
    /// Neither a built-in arm nor a readable file.
    Read {
        /// The path tried.
        path: PathBuf,
        /// What the OS said.
        error: std::io::Error,
        /// The built-in names, for the message.
        builtins: Vec<&'static str>,
    },
    /// Not well-formed XML (roxmltree's message carries the line and column).
    Xml {
        /// The file.
        source: String,
        /// The parser's message.
        message: String,
    },
    /// An element is missing, has a bad attribute, or is not allowed where it is.
    Element {
        /// Where.
        place: Place,
        /// What is wrong and what is allowed.
        message: String,
    },
    /// A link moved by a joint of the chain has no `<inertial>` (nor does any link fixed
    /// to it), so its mass is unknown.
    MissingInertial {
        /// The link.
        place: Place,
        /// The joint that moves it.
        joint: String,
    },
    /// `<mass value>` is negative (or not finite).
    NegativeMass {
        /// The `<mass>` element.
        place: Place,
        /// The value.
        value_kg: f64,
    },
    /// `<inertia>` is not symmetric positive (semi)definite.
    BadInertia {
        /// The `<inertia>` element.
        place: Place,
        /// What rt-core's check said.
        reason: String,
    },
    /// A joint of the chain is of a kind a serial chain of revolute and prismatic joints
    /// cannot hold (floating, planar, spherical, a mimic joint) or of no URDF kind at all.
    UnsupportedJoint {
        /// The `<joint>`.
        place: Place,
        /// What it is and what is supported.
        message: String,
    },
    /// No chain of joints leads from the base link to the tip link.
    NoPath {
        /// The file.
        source: String,
        /// The base link.
        base: String,
        /// The tip link.
        tip: String,
        /// Why (not an ancestor, unknown link, several leaves, ...).
        reason: String,
    },
    /// The chain has more (or fewer) moving joints than the caller can hold.
    JointCount {
        /// The file.
        source: String,
        /// Moving joints found from base to tip.
        found: usize,
        /// What is supported, in words.
        allowed: String,
    },
    /// The gravity vector has a non-finite component.
    InvalidGravity {
        /// The rejected vector, m/s^2.
        gravity_mps2: [f64; 3],
    },
    /// A joint's numbers do not make a usable joint (a zero axis).
    Model {
        /// Where.
        place: Place,
        /// rt-core's message.
        message: String,
    },
}

impl ArmError {
    /// Every arm error is the user's input: exit code 2.
    pub fn exit_code(&self) -> u8 {
        2
    }
}

impl fmt::Display for ArmError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Read {
                path,
                error,
                builtins,
            } => write!(
                f,
                "arm {}: not a built-in arm ({}) and not a readable URDF file: {error}",
                path.display(),
                builtins.join(", ")
            ),
            Self::Xml { source, message } => {
                write!(f, "{source}: not well-formed XML: {message}")
            }
            Self::Element { place, message } => write!(f, "{place}: {message}"),
            Self::MissingInertial { place, joint } => write!(
                f,
                "{place}: missing <inertial>: the link is moved by joint \"{joint}\", so its \
                 mass and inertia are needed (neither it nor any link fixed to it has one)"
            ),
            Self::NegativeMass { place, value_kg } => write!(
                f,
                "{place}: mass {value_kg} kg: a mass must be finite and >= 0"
            ),
            Self::BadInertia { place, reason } => write!(
                f,
                "{place}: the inertia is not positive definite ({reason}); a link's inertia \
                 about its centre of mass must be symmetric positive (semi)definite"
            ),
            Self::UnsupportedJoint { place, message } => write!(f, "{place}: {message}"),
            Self::NoPath {
                source,
                base,
                tip,
                reason,
            } => write!(
                f,
                "{source}: no path from base link \"{base}\" to tip link \"{tip}\": {reason}"
            ),
            Self::JointCount {
                source,
                found,
                allowed,
            } => write!(
                f,
                "{source}: the chain has {found} moving joints: allowed is {allowed}"
            ),
            Self::Model { place, message } => write!(f, "{place}: {message}"),
            Self::InvalidGravity { gravity_mps2 } => write!(
                f,
                "gravity {gravity_mps2:?} m/s^2: every component must be finite"
            ),
        }
    }
}

impl std::error::Error for ArmError {}
