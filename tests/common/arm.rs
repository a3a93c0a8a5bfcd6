//! The built-in arms as the arm tests and the arm bench load them
//! (`benches/arm_dynamics.rs` includes this file by path).

use rt_core::SerialChain;
use teleop::arm::{ArmModel, ArmSpec, load};

/// The built-in arm `name`, with its URDF's gravity, base and tip.
pub fn builtin_arm(name: &str) -> ArmModel {
    load(&ArmSpec {
        arm: name.into(),
        ..ArmSpec::default()
    })
    .expect("built-in")
}

/// The built-in PUMA 560 as a 6-joint chain.
pub fn puma560() -> SerialChain<6> {
    builtin_arm("puma560").to_chain().expect("six joints")
}
