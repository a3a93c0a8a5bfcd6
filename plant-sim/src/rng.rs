//! A small deterministic pseudo-random generator for the simulated world.
//!
//! xoshiro256** (Blackman and Vigna, 2018), seeded through splitmix64 so that any `u64`
//! seed, 0 included, gives a well-mixed state, and Gaussian samples by the Box-Muller
//! transform. No dependencies, no allocation, and the same sequence for the same seed on
//! every run: a recorded run can be replayed exactly. Not for cryptography.
//!
//! ```
//! use plant_sim::rng::Xoshiro256StarStar;
//! let mut a = Xoshiro256StarStar::seed_from_u64(42);
//! let mut b = Xoshiro256StarStar::seed_from_u64(42);
//! assert_eq!(a.next_u64(), b.next_u64());
//! let u = a.next_f64();
//! assert!((0.0..1.0).contains(&u));
//! let _g = a.standard_normal();
//! ```

/// One step of splitmix64: advances `state` and returns the next output.
///
/// Used to expand a 64-bit seed into xoshiro's 256-bit state, as its authors recommend.
///
/// ```
/// use plant_sim::rng::splitmix64;
/// let mut s = 0u64;
/// assert_eq!(splitmix64(&mut s), 0xE220_A839_7B1D_CDAF);
/// ```
pub const fn splitmix64(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The xoshiro256** generator, with a cached second Box-Muller sample.
#[derive(Clone, Debug, PartialEq)]
pub struct Xoshiro256StarStar {
    s: [u64; 4],
    spare_normal: Option<f64>,
}

impl Xoshiro256StarStar {
    /// The generator whose 256-bit state is four splitmix64 outputs of `seed`.
    ///
    /// ```
    /// use plant_sim::rng::Xoshiro256StarStar;
    /// let mut a = Xoshiro256StarStar::seed_from_u64(1);
    /// let mut b = Xoshiro256StarStar::seed_from_u64(2);
    /// assert_ne!(a.next_u64(), b.next_u64());
    /// ```
    pub const fn seed_from_u64(seed: u64) -> Self {
        let mut sm = seed;
        let s = [
            splitmix64(&mut sm),
            splitmix64(&mut sm),
            splitmix64(&mut sm),
            splitmix64(&mut sm),
        ];
        Self {
            s,
            spare_normal: None,
        }
    }

    /// The generator with this exact state (for reference vectors). The all-zero state is
    /// the one state xoshiro cannot leave; it is replaced by the state of seed 0.
    ///
    /// ```
    /// use plant_sim::rng::Xoshiro256StarStar;
    /// let mut r = Xoshiro256StarStar::from_state([1, 2, 3, 4]);
    /// assert_eq!(r.next_u64(), 11520);
    /// ```
    pub const fn from_state(s: [u64; 4]) -> Self {
        if s[0] == 0 && s[1] == 0 && s[2] == 0 && s[3] == 0 {
            return Self::seed_from_u64(0);
        }
        Self {
            s,
            spare_normal: None,
        }
    }

    /// The next 64 uniformly distributed bits.
    pub const fn next_u64(&mut self) -> u64 {
        let result = self.s[1].wrapping_mul(5).rotate_left(7).wrapping_mul(9);
        let t = self.s[1] << 17;
        self.s[2] ^= self.s[0];
        self.s[3] ^= self.s[1];
        self.s[1] ^= self.s[2];
        self.s[0] ^= self.s[3];
        self.s[2] ^= t;
        self.s[3] = self.s[3].rotate_left(45);
        result
    }

    /// A uniform sample in `[0, 1)`, with 53 random bits (every value a multiple of 2^-53).
    pub fn next_f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// A standard normal sample (mean 0, variance 1), by Box-Muller: each pair of
    /// uniforms gives two independent normals; the second is kept for the next call.
    ///
    /// ```
    /// use plant_sim::rng::Xoshiro256StarStar;
    /// let mut r = Xoshiro256StarStar::seed_from_u64(7);
    /// let n = 20_000;
    /// let mean = (0..n).map(|_| r.standard_normal()).sum::<f64>() / n as f64;
    /// assert!(mean.abs() < 5.0 / (n as f64).sqrt());
    /// ```
    pub fn standard_normal(&mut self) -> f64 {
        if let Some(z) = self.spare_normal.take() {
            return z;
        }
        // u1 in (0, 1] so that ln(u1) is finite.
        let u1 = 1.0 - self.next_f64();
        let u2 = self.next_f64();
        let radius = (-2.0 * u1.ln()).sqrt();
        let (sin, cos) = (core::f64::consts::TAU * u2).sin_cos();
        self.spare_normal = Some(radius * sin);
        radius * cos
    }
}
