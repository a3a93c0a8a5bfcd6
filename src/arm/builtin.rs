//! The arms shipped with the repository, as URDF files under `assets/arms/`, compiled in
//! with `include_str!` so that the built-ins *are* the files.

/// A built-in arm: its name on the command line and in scenarios, the URDF text, and a
/// line for `--help`.
#[derive(Clone, Copy, Debug)]
pub struct BuiltinArm {
    /// The name (`teleop arm --arm NAME`).
    pub name: &'static str,
    /// `assets/arms/NAME.urdf`, verbatim.
    pub urdf: &'static str,
    /// What it is, one line.
    pub summary: &'static str,
}

/// Every built-in arm.
pub const BUILTIN_ARMS: [BuiltinArm; 2] = [
    BuiltinArm {
        name: "paper-2link",
        urdf: include_str!("../../assets/arms/paper-2link.urdf"),
        summary: "the paper's planar 2-link arm (Section IV, eqs. 42-45), point masses",
    },
    BuiltinArm {
        name: "puma560",
        urdf: include_str!("../../assets/arms/puma560.urdf"),
        summary: "PUMA 560, 6 revolute joints, Corke & Armstrong-Helouvry 1994 consensus parameters",
    },
];

/// The built-in arm called `name`.
///
/// ```
/// use teleop::arm::builtin;
/// assert!(builtin("puma560").expect("shipped").urdf.contains("Armstrong-Helouvry"));
/// assert!(builtin("ur5").is_none());
/// ```
pub fn builtin(name: &str) -> Option<&'static BuiltinArm> {
    BUILTIN_ARMS.iter().find(|a| a.name == name)
}
