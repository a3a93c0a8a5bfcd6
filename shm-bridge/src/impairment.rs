//! Emulated network impairments: bounded random jitter and sample loss, from a fixed seed
//! so that a run can be repeated exactly.
//!
//! ```
//! use shm_bridge::Impairment;
//! let none = Impairment::NONE;
//! assert!(none.validate().is_ok());
//! let bad = Impairment { loss_rate: 1.0, ..Impairment::NONE };
//! assert!(bad.validate().is_err());
//! ```
use crate::BridgeError;

/// Jitter and loss on one link.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Impairment {
    /// Each sample's delay is the schedule's `T(t_send)` plus a uniform integer draw in
    /// `[-jitter_max_ns, +jitter_max_ns]` (clamped at zero total delay). 0: no jitter, and
    /// the link follows the paper's `q(t - T(t))` exactly.
    pub jitter_max_ns: i64,
    /// Probability that a sample is dropped, in `[0, 1)`.
    pub loss_rate: f64,
    /// Seed of the generator; the same seed and the same arrivals give the same drops and
    /// jitter.
    pub seed: u64,
}

impl Impairment {
    /// No jitter, no loss.
    pub const NONE: Self = Self {
        jitter_max_ns: 0,
        loss_rate: 0.0,
        seed: 0,
    };

    /// Checks `0 <= jitter_max_ns <= 10 s` and `0 <= loss_rate < 1`.
    pub fn validate(&self) -> Result<(), BridgeError> {
        if !(0..=10_000_000_000).contains(&self.jitter_max_ns) {
            return Err(BridgeError::InvalidParameter {
                parameter: "jitter_max_ns",
                value: self.jitter_max_ns.to_string(),
                allowed: "0 to 10_000_000_000 (10 s)",
            });
        }
        if !(0.0..1.0).contains(&self.loss_rate) {
            return Err(BridgeError::InvalidParameter {
                parameter: "loss_rate",
                value: self.loss_rate.to_string(),
                allowed: "0 <= loss_rate < 1",
            });
        }
        Ok(())
    }
}

/// SplitMix64 (Steele, Lea, Flood 2014): 64 bits of state, one add and three
/// xor-shift-multiplies per draw; statistically sound for emulation, not for cryptography.
#[derive(Clone, Copy, Debug)]
pub(crate) struct SplitMix64 {
    state: u64,
}

impl SplitMix64 {
    pub(crate) const fn new(seed: u64) -> Self {
        Self { state: seed }
    }

    pub(crate) fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `[0, 1)` with 53 random bits.
    pub(crate) fn next_unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Uniform integer in `[-bound, bound]`, `bound >= 0` (modulo bias below 2^-30 for
    /// bounds up to 10 s in ns).
    pub(crate) fn next_symmetric(&mut self, bound: i64) -> i64 {
        let span = 2 * bound as u64 + 1;
        (self.next_u64() % span) as i64 - bound
    }
}
