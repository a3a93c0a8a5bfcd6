//! A force sensor between the arm and the instrument: what the plant publishes as the
//! measured interaction force.
//!
//! Per sample, with the true tip force `F_e` (N, task frame, the sign of
//! [`crate::contact`]):
//!
//! ```text
//! raw      = F_e + bias + noise,     noise ~ N(0, noise_std^2) per axis (seeded)
//! clipped  = clamp(raw, -range, +range)             (the sensing element / ADC range)
//! measured = clipped                                 (no filter), or
//! y[k]     = y[k-1] + a (clipped[k] - y[k-1]),  a = 1 - exp(-2 pi f_c T_s)
//! ```
//!
//! The optional first-order low-pass is the exact discretisation of `1 / (1 + s / (2 pi
//! f_c))` for a input held over each sample period `T_s`; it starts at the first clipped
//! sample (no power-up transient). Because each output is a convex combination of clipped
//! samples, the output never leaves the range either. The same seed gives the same
//! sequence on every run.
//! A non-finite true force (a diverged plant) gives NaN readings, and a filter stays NaN
//! until [`ForceSensor::reset_filter`]: it is not hidden.
//!
//! ```
//! use plant_sim::force_sensor::{ForceSensor, ForceSensorParams};
//! use rt_core::Vector;
//! let params = ForceSensorParams::<2> { noise_std_n: Vector::zeros(), ..ForceSensorParams::NANO17_LIKE };
//! let mut sensor = ForceSensor::new(params, 1e-3, 7).expect("valid sensor");
//! let m = sensor.measure(&Vector::<2>::new(1.0, 100.0));
//! assert!((m[0] - 1.0).abs() < 1e-12); // noise off, bias 0, filter starts at the sample
//! assert_eq!(m[1], 12.0);               // saturated at the range
//! ```

use crate::error::{PlantError, non_negative, positive};
use crate::rng::Xoshiro256StarStar;
use rt_core::Vector;

/// Parameters of a [`ForceSensor`] with `M` axes. Forces in N.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ForceSensorParams<const M: usize> {
    /// Constant offset added to every axis, N (e.g. an untared or drifting sensor).
    pub bias_n: Vector<M>,
    /// Standard deviation of the white Gaussian noise per axis, N (>= 0).
    pub noise_std_n: Vector<M>,
    /// Measuring range per axis, N (> 0): readings saturate at `±range_n`.
    pub range_n: Vector<M>,
    /// Cut-off of the first-order low-pass, Hz (> 0), or `None` for no filter.
    pub cutoff_hz: Option<f64>,
}

impl<const M: usize> ForceSensorParams<M> {
    /// Of the order of a small 6-axis sensor for surgical instruments (ATI Nano17 class,
    /// ±12 N range, resolution of a few mN): bias 0 (tared at start), noise 0.01 N
    /// standard deviation per axis, range ±12 N, a 200 Hz low-pass. Not a datasheet.
    pub const NANO17_LIKE: Self = Self {
        bias_n: Vector::<M>::from_array_storage(nalgebra::ArrayStorage([[0.0; M]; 1])),
        noise_std_n: Vector::<M>::from_array_storage(nalgebra::ArrayStorage([[0.01; M]; 1])),
        range_n: Vector::<M>::from_array_storage(nalgebra::ArrayStorage([[12.0; M]; 1])),
        cutoff_hz: Some(200.0),
    };

    /// Checks every field against the range in its doc, for a sensor sampled every
    /// `sample_period_s` (> 0); the cut-off must also be below the Nyquist frequency.
    ///
    /// ```
    /// use plant_sim::force_sensor::ForceSensorParams;
    /// let p = ForceSensorParams::<3>::NANO17_LIKE;
    /// assert!(p.validate(1e-3).is_ok());
    /// assert!(p.validate(1e-2).is_err()); // 200 Hz is above the 50 Hz Nyquist limit
    /// ```
    pub fn validate(&self, sample_period_s: f64) -> Result<(), PlantError> {
        positive("ForceSensor sample_period_s", sample_period_s)?;
        for i in 0..M {
            if !self.bias_n[i].is_finite() {
                return Err(PlantError::InvalidParameter {
                    parameter: "ForceSensorParams.bias_n",
                    value: self.bias_n[i],
                    allowed: "finite",
                });
            }
            non_negative("ForceSensorParams.noise_std_n", self.noise_std_n[i])?;
            positive("ForceSensorParams.range_n", self.range_n[i])?;
        }
        if let Some(fc) = self.cutoff_hz {
            positive("ForceSensorParams.cutoff_hz", fc)?;
            if fc >= 0.5 / sample_period_s {
                return Err(PlantError::InvalidParameter {
                    parameter: "ForceSensorParams.cutoff_hz",
                    value: fc,
                    allowed: "below the Nyquist frequency 1 / (2 sample_period_s)",
                });
            }
        }
        Ok(())
    }
}

/// A force sensor sampled at a fixed period: bias, seeded Gaussian noise, saturation,
/// optional first-order low-pass. Allocation-free and deterministic per seed.
#[derive(Clone, Debug, PartialEq)]
pub struct ForceSensor<const M: usize> {
    params: ForceSensorParams<M>,
    /// `a` of the low-pass (1 = no filter).
    alpha: f64,
    filtered: Option<Vector<M>>,
    rng: Xoshiro256StarStar,
}

impl<const M: usize> ForceSensor<M> {
    /// A sensor with `params`, sampled every `sample_period_s`, its noise seeded by
    /// `seed`.
    pub fn new(
        params: ForceSensorParams<M>,
        sample_period_s: f64,
        seed: u64,
    ) -> Result<Self, PlantError> {
        params.validate(sample_period_s)?;
        let alpha = match params.cutoff_hz {
            None => 1.0,
            Some(fc) => 1.0 - (-core::f64::consts::TAU * fc * sample_period_s).exp(),
        };
        Ok(Self {
            params,
            alpha,
            filtered: None,
            rng: Xoshiro256StarStar::seed_from_u64(seed),
        })
    }

    /// The low-pass coefficient `a = 1 - exp(-2 pi f_c T_s)` (1 without a filter).
    pub fn filter_coefficient(&self) -> f64 {
        self.alpha
    }

    /// The parameters.
    pub fn params(&self) -> &ForceSensorParams<M> {
        &self.params
    }

    /// One sample: the reading for the true force `true_force_n` (N) at this sample
    /// instant.
    ///
    /// ```
    /// use plant_sim::force_sensor::{ForceSensor, ForceSensorParams};
    /// use rt_core::Vector;
    /// let mut a = ForceSensor::new(ForceSensorParams::<3>::NANO17_LIKE, 1e-3, 1).unwrap();
    /// let mut b = ForceSensor::new(ForceSensorParams::<3>::NANO17_LIKE, 1e-3, 1).unwrap();
    /// let f = Vector::<3>::new(0.0, 0.0, -1.5);
    /// let m = a.measure(&f);
    /// assert_eq!(m, b.measure(&f));              // same seed, same reading
    /// assert!((m[2] + 1.5).abs() < 0.1);          // 0.01 N noise
    /// ```
    pub fn measure(&mut self, true_force_n: &Vector<M>) -> Vector<M> {
        let p = &self.params;
        let mut clipped = Vector::<M>::zeros();
        for i in 0..M {
            // Drawn for every axis, so that one axis's setting does not shift the
            // others' noise sequence.
            let noise = p.noise_std_n[i] * self.rng.standard_normal();
            let raw = true_force_n[i] + p.bias_n[i] + noise;
            clipped[i] = raw.clamp(-p.range_n[i], p.range_n[i]);
        }
        if p.cutoff_hz.is_none() {
            return clipped;
        }
        let y = match self.filtered {
            None => clipped,
            Some(prev) => prev + (clipped - prev) * self.alpha,
        };
        self.filtered = Some(y);
        y
    }

    /// Forgets the filter state (the next sample starts it again); the noise sequence
    /// goes on.
    pub fn reset_filter(&mut self) {
        self.filtered = None;
    }
}
