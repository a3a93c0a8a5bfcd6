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

/// The tests of a test binary that proves a check allocates nothing (it installs
/// `alloc_probe::CountingAllocator` as its global allocator and includes this file as a
/// top-level `mod arm`), for both built-in controller scenarios with the default overrides:
/// `the_counter_sees_an_allocation` (the counter is live, so a zero counted means
/// something), then `$paper`, `$check(&scenario, "paper")` on `paper-sim-smc-dob` (the
/// paper's 2-joint arm), and `$puma`, `$check(&scenario, "puma")` on `puma560-smc-dob` (the
/// 6-joint PUMA 560), each on a big stack (`alloc_probe::on_big_stack`).
#[allow(unused_macros)] // only the allocation tests of the controller's cycle use it
macro_rules! zero_allocation_tests {
    (check: $check:ident, paper: $paper:ident, puma: $puma:ident $(,)?) => {
        #[test]
        fn the_counter_sees_an_allocation() {
            alloc_probe::assert_counting();
        }

        #[test]
        fn $paper() {
            alloc_probe::on_big_stack(|| {
                let overrides = teleop::scenario::Overrides::default();
                let sc = teleop::scenario::load("paper-sim-smc-dob", &overrides).expect("built-in");
                $check(&sc, "paper");
            });
        }

        #[test]
        fn $puma() {
            alloc_probe::on_big_stack(|| {
                let sc = $crate::arm::puma560_scenario(&teleop::scenario::Overrides::default());
                $check(&*sc, "puma");
            });
        }
    };
}
#[allow(unused_imports)] // likewise
pub(crate) use zero_allocation_tests;
