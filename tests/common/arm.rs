//! The built-in arms as the arm tests and the arm bench load them
//! (`benches/arm_dynamics.rs` and the allocation tests include this file by path).
#![allow(dead_code)] // each includer uses a different subset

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

/// The built-in 6-joint scenario `puma560-smc-dob` with `overrides`.
pub fn puma560_scenario(
    overrides: &teleop::scenario::Overrides,
) -> Box<teleop::scenario::Scenario<6, SerialChain<6>>> {
    match teleop::scenario::load_any("puma560-smc-dob", overrides).expect("built-in") {
        teleop::scenario::AnyScenario::Chain6(sc) => sc,
        _ => panic!("puma560-smc-dob has 6 joints"),
    }
}
