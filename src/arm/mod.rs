//! Arms from URDF: reading a robot description and turning the chain from a base link to a
//! tip link into `rt_core::SerialChain` (the rigid-body model the control laws run on).
//!
//! Layers, bottom up: `urdf` reads the XML (roxmltree), `chain` folds fixed joints and
//! extracts the serial chain, [`mod@builtin`] holds the shipped arms, [`load`] is the entry
//! point, and [`command`] is the `teleop arm` subcommand on top of it. Any layer of the
//! shell may use [`load`]; nothing here uses the shell.
//!
//! ```
//! use teleop::arm::{ArmSpec, load};
//! let arm = load(&ArmSpec { arm: "puma560".into(), ..ArmSpec::default() }).expect("built-in");
//! assert_eq!(arm.dof(), 6);
//! assert_eq!(arm.gravity_mps2.z, -9.81); // the URDF convention
//! let chain = arm.to_chain::<6>().expect("six joints");
//! # let _ = chain;
//! ```

pub mod builtin;
mod chain;
pub mod command;
mod error;
pub(crate) mod urdf;

use std::path::Path;

pub use builtin::{BUILTIN_ARMS, BuiltinArm, builtin};
pub use chain::{ArmModel, URDF_GRAVITY_MPS2};
pub use error::{ArmError, Place};

/// Which arm, and which part of it: a built-in name or a URDF path, the chain's end links
/// (default: the root and the only leaf), and gravity (default [`URDF_GRAVITY_MPS2`]).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ArmSpec {
    /// A built-in arm's name ([`BUILTIN_ARMS`]) or a path to a `.urdf` file.
    pub arm: String,
    /// The chain's first link (fixed), by name.
    pub base_link: Option<String>,
    /// The chain's last link, by name.
    pub tip_link: Option<String>,
    /// Gravitational acceleration in the base frame, m/s^2.
    pub gravity_mps2: Option<[f64; 3]>,
}

/// Loads the arm `spec` names.
///
/// ```
/// use teleop::arm::{ArmSpec, load};
/// let err = load(&ArmSpec { arm: "no-such-arm".into(), ..ArmSpec::default() }).unwrap_err();
/// assert!(err.to_string().contains("paper-2link, puma560"));
/// assert_eq!(err.exit_code(), 2);
/// ```
pub fn load(spec: &ArmSpec) -> Result<ArmModel, ArmError> {
    let (text, source) = match builtin(&spec.arm) {
        Some(b) => (b.urdf.to_string(), b.name.to_string()),
        None => {
            let path = Path::new(&spec.arm);
            let text = std::fs::read_to_string(path).map_err(|error| ArmError::Read {
                path: path.to_path_buf(),
                error,
                builtins: BUILTIN_ARMS.iter().map(|a| a.name).collect(),
            })?;
            (text, spec.arm.clone())
        }
    };
    from_urdf_str(&text, &source, spec)
}

/// Loads an arm from URDF `text`; `source` names it in errors (`spec.arm` is not read).
///
/// ```
/// use teleop::arm::{ArmSpec, from_urdf_str};
/// let err = from_urdf_str("<robot><link name='a'>", "inline", &ArmSpec::default()).unwrap_err();
/// assert!(err.to_string().starts_with("inline: not well-formed XML"));
/// ```
pub fn from_urdf_str(text: &str, source: &str, spec: &ArmSpec) -> Result<ArmModel, ArmError> {
    let robot = urdf::parse(text, source)?;
    chain::extract(
        &robot,
        source,
        spec.base_link.as_deref(),
        spec.tip_link.as_deref(),
        spec.gravity_mps2,
    )
}
