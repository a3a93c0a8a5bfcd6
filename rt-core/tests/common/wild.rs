//! Arbitrary `f64` inputs for the property tests that feed the safety layer and the brake
//! garbage: mostly plausible values, with NaN, infinities and huge numbers well represented.
//! (plant-sim's brake tests include this file by path.)

use proptest::prelude::*;
use proptest::strategy::Union;

/// Uniform in `-finite_abs..finite_abs` with weight `finite_weight`, any bit pattern
/// (`any::<f64>()`) with weight 1, and each of `specials` with weight 1. The same weights
/// in the same order as the `prop_oneof!` they replace, so recorded regression seeds replay
/// the same cases.
pub fn wild_f64(finite_abs: f64, finite_weight: u32, specials: &[f64]) -> BoxedStrategy<f64> {
    let mut options = vec![
        (finite_weight, (-finite_abs..finite_abs).boxed()),
        (1, any::<f64>().boxed()),
    ];
    options.extend(specials.iter().map(|&v| (1, Just(v).boxed())));
    Union::new_weighted(options).boxed()
}
