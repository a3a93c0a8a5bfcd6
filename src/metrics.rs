//! The numbers a run is judged by, as plain functions over sampled signals.
//!
//! Everything here takes slices of uniformly sampled values (one joint, one quantity) and
//! the sample rate, so the simulator and the multi-process run compute the same metrics
//! the same way. [`JointMetrics::compute`] bundles them per joint.
//!
//! **Chattering index** ([`highpass_rms`] with [`CHATTER_CUTOFF_HZ`]): the RMS of the
//! torque's content above 50 Hz. The torque over the metrics window is filtered with a
//! 4th-order Butterworth high-pass at 50 Hz (two biquads from the bilinear transform with
//! the cutoff pre-warped), run forward and then backward (zero phase, so the magnitude
//! response is that of the Butterworth squared: -6 dB at 50 Hz, -96 dB at 12.5 Hz,
//! within 0.2 dB of unity above 80 Hz). The edges are handled like `scipy.signal.sosfiltfilt`: the
//! window is extended at each end by an odd reflection and each pass starts from the
//! filter's steady state for the first extended sample. The reflection is
//! `max(15, ceil(2 f_s / f_c))` samples (two periods of the cutoff, 40 ms at 50 Hz, five
//! time constants of the slowest pole pair) rather than scipy's 15, so that a torque
//! ramping with gravity leaves no start-up transient worth measuring.
//!
//! ```
//! use teleop::metrics::{highpass_rms, rms};
//! let fs = 1000.0;
//! // 100 N m of slowly varying torque plus 0.2 N m of 250 Hz chatter.
//! let tau: Vec<f64> = (0..4000)
//!     .map(|k| {
//!         let t = k as f64 / fs;
//!         100.0 + 20.0 * t.sin() + 0.2 * (2.0 * std::f64::consts::PI * 250.0 * t).sin()
//!     })
//!     .collect();
//! let hf = highpass_rms(&tau, fs, 50.0).expect("fs > 2 * 50 Hz");
//! assert!((hf - 0.2 / 2f64.sqrt()).abs() < 1e-3);
//! assert!(rms(&tau) > 100.0);
//! ```

use std::f64::consts::PI;

use serde::Serialize;

/// The cutoff of the chattering index, Hz.
pub const CHATTER_CUTOFF_HZ: f64 = 50.0;

/// Root mean square; 0 for an empty slice.
///
/// ```
/// assert_eq!(teleop::metrics::rms(&[3.0, -3.0]), 3.0);
/// ```
pub fn rms(x: &[f64]) -> f64 {
    if x.is_empty() {
        return 0.0;
    }
    (x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64).sqrt()
}

/// Mean of `|x|`; 0 for an empty slice.
///
/// ```
/// assert_eq!(teleop::metrics::mean_abs(&[1.0, -3.0]), 2.0);
/// ```
pub fn mean_abs(x: &[f64]) -> f64 {
    if x.is_empty() {
        return 0.0;
    }
    x.iter().map(|v| v.abs()).sum::<f64>() / x.len() as f64
}

/// Largest `|x|`; 0 for an empty slice, NaN if any element is NaN.
///
/// ```
/// assert_eq!(teleop::metrics::max_abs(&[1.0, -3.0]), 3.0);
/// ```
pub fn max_abs(x: &[f64]) -> f64 {
    x.iter().fold(0.0, |m: f64, v| {
        if v.is_nan() || m.is_nan() {
            f64::NAN
        } else {
            m.max(v.abs())
        }
    })
}

/// Total variation per second: `sum |x[k+1] - x[k]|` divided by the span
/// `(len - 1) / sample_rate_hz`; 0 for fewer than two samples.
///
/// A torque that switches sign every tick with amplitude `a` at rate `f` scores `2 a f`;
/// a smooth torque scores about its mean `|tau'|`.
///
/// ```
/// let v = teleop::metrics::total_variation_per_s(&[1.0, -1.0, 1.0], 1000.0);
/// assert_eq!(v, 2000.0);
/// ```
pub fn total_variation_per_s(x: &[f64], sample_rate_hz: f64) -> f64 {
    if x.len() < 2 {
        return 0.0;
    }
    let tv: f64 = x.windows(2).map(|w| (w[1] - w[0]).abs()).sum();
    tv * sample_rate_hz / (x.len() - 1) as f64
}

/// One second-order section in transposed direct form II:
/// `y = b0 x + z1; z1 <- b1 x - a1 y + z2; z2 <- b2 x - a2 y` (`a0 = 1`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Biquad {
    /// Numerator `b0, b1, b2`.
    pub b: [f64; 3],
    /// Denominator `a1, a2` (`a0 = 1`).
    pub a: [f64; 2],
}

impl Biquad {
    /// The steady state `(z1, z2)` for a constant unit input (`scipy.signal.lfilter_zi`).
    fn unit_step_state(&self) -> [f64; 2] {
        let y = self.dc_gain();
        [y - self.b[0], self.b[2] - self.a[1] * y]
    }

    fn dc_gain(&self) -> f64 {
        (self.b[0] + self.b[1] + self.b[2]) / (1.0 + self.a[0] + self.a[1])
    }

    fn run(&self, x: &mut [f64], mut z: [f64; 2]) {
        for v in x.iter_mut() {
            let input = *v;
            let y = self.b[0] * input + z[0];
            z[0] = self.b[1] * input - self.a[0] * y + z[1];
            z[1] = self.b[2] * input - self.a[1] * y;
            *v = y;
        }
    }
}

/// The 4th-order Butterworth high-pass at `cutoff_hz` as two biquads, or `None` unless
/// `0 < cutoff_hz < sample_rate_hz / 2`.
///
/// Each section is the bilinear transform of `s^2 / (s^2 + (w_c / Q) s + w_c^2)` with the
/// cutoff pre-warped (`K = tan(pi f_c / f_s)`), `Q = 1 / (2 cos(pi/8))` and
/// `1 / (2 cos(3 pi/8))`: the Butterworth pole pairs.
pub fn butterworth_highpass_4(sample_rate_hz: f64, cutoff_hz: f64) -> Option<[Biquad; 2]> {
    if !(cutoff_hz > 0.0 && cutoff_hz < 0.5 * sample_rate_hz) {
        return None;
    }
    let k = (PI * cutoff_hz / sample_rate_hz).tan();
    let section = |q: f64| {
        let norm = 1.0 / (1.0 + k / q + k * k);
        Biquad {
            b: [norm, -2.0 * norm, norm],
            a: [2.0 * (k * k - 1.0) * norm, (1.0 - k / q + k * k) * norm],
        }
    };
    Some([
        section(1.0 / (2.0 * (PI / 8.0).cos())),
        section(1.0 / (2.0 * (3.0 * PI / 8.0).cos())),
    ])
}

/// Zero-phase filtering: `sections` run forward then backward over `x`, with the edges
/// handled like `scipy.signal.sosfiltfilt` (odd extension of `edge` samples at each end,
/// steady-state initial conditions). `None` if `x` is not longer than `edge`.
///
/// ```
/// use teleop::metrics::{butterworth_highpass_4, filtfilt};
/// let hp = butterworth_highpass_4(1000.0, 50.0).expect("valid cutoff");
/// let y = filtfilt(&hp, &[5.0; 100], 15).expect("long enough");
/// assert!(y.iter().all(|v| v.abs() < 1e-12)); // a constant has no high-frequency content
/// ```
pub fn filtfilt(sections: &[Biquad], x: &[f64], edge: usize) -> Option<Vec<f64>> {
    let n = x.len();
    if n <= edge {
        return None;
    }
    let mut ext = Vec::with_capacity(n + 2 * edge);
    ext.extend((1..=edge).rev().map(|i| 2.0 * x[0] - x[i]));
    ext.extend_from_slice(x);
    ext.extend((1..=edge).map(|i| 2.0 * x[n - 1] - x[n - 1 - i]));
    cascade(sections, &mut ext);
    ext.reverse();
    cascade(sections, &mut ext);
    ext.reverse();
    Some(ext[edge..edge + n].to_vec())
}

/// Runs the cascade in place, starting from the steady state for the first input sample
/// (`scipy.signal.sosfilt_zi` scaled by `x[0]`).
fn cascade(sections: &[Biquad], x: &mut [f64]) {
    let mut level = x[0];
    for s in sections {
        let zi = s.unit_step_state();
        s.run(x, [zi[0] * level, zi[1] * level]);
        level *= s.dc_gain();
    }
}

/// RMS of the content of `x` above `cutoff_hz` (the chattering index with
/// [`CHATTER_CUTOFF_HZ`]; see the module doc for the exact filter). `None` when the cutoff
/// is not below the Nyquist frequency or `x` is not longer than the edge extension
/// (`max(15, ceil(2 f_s / f_c))` samples).
pub fn highpass_rms(x: &[f64], sample_rate_hz: f64, cutoff_hz: f64) -> Option<f64> {
    let sections = butterworth_highpass_4(sample_rate_hz, cutoff_hz)?;
    let edge = ((2.0 * sample_rate_hz / cutoff_hz).ceil() as usize).max(15);
    filtfilt(&sections, x, edge).map(|y| rms(&y))
}

/// The signals of one joint over the metrics window, sampled at the controller rate.
#[derive(Clone, Copy, Debug)]
pub struct JointSignals<'a> {
    /// Tracking error `e = q_s - q_ref` against the delayed reference, rad.
    pub e_rad: &'a [f64],
    /// Applied torque, N m.
    pub tau_nm: &'a [f64],
    /// Lumped disturbance `d` acting on the plant, N m (when known, as in simulation).
    pub d_nm: Option<&'a [f64]>,
    /// The observer's estimate `d_hat`, N m (when there is an observer).
    pub d_hat_nm: Option<&'a [f64]>,
}

/// The metrics of one joint over a window.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct JointMetrics {
    /// RMS of `e`, rad.
    pub tracking_rms_rad: f64,
    /// Mean of `|e|`, rad.
    pub tracking_mean_abs_rad: f64,
    /// Max of `|e|`, rad.
    pub tracking_max_rad: f64,
    /// Chattering index: RMS of the torque above [`CHATTER_CUTOFF_HZ`], N m (`None` when
    /// the rate is too low to resolve it).
    pub torque_hf_rms_nm: Option<f64>,
    /// Torque total variation per second, N m/s.
    pub torque_tv_per_s_nm: f64,
    /// Peak `|tau|`, N m.
    pub torque_peak_nm: f64,
    /// RMS of the lumped disturbance `d`, N m.
    pub disturbance_rms_nm: Option<f64>,
    /// RMS of the observer error `d - d_hat`, N m.
    pub dob_error_rms_nm: Option<f64>,
}

impl JointMetrics {
    /// All metrics of one joint from its windowed signals.
    ///
    /// ```
    /// use teleop::metrics::{JointMetrics, JointSignals};
    /// let e = [0.01, -0.01, 0.01, -0.01];
    /// let tau = [1.0, 2.0, 1.0, 2.0];
    /// let m = JointMetrics::compute(&JointSignals { e_rad: &e, tau_nm: &tau, d_nm: None, d_hat_nm: None }, 1000.0);
    /// assert_eq!(m.tracking_max_rad, 0.01);
    /// assert_eq!(m.torque_peak_nm, 2.0);
    /// assert!(m.torque_hf_rms_nm.is_none()); // too short to filter
    /// ```
    pub fn compute(signals: &JointSignals<'_>, sample_rate_hz: f64) -> Self {
        let dob_error_rms_nm = match (signals.d_nm, signals.d_hat_nm) {
            (Some(d), Some(d_hat)) => {
                let err: Vec<f64> = d.iter().zip(d_hat).map(|(d, h)| d - h).collect();
                Some(rms(&err))
            }
            _ => None,
        };
        Self {
            tracking_rms_rad: rms(signals.e_rad),
            tracking_mean_abs_rad: mean_abs(signals.e_rad),
            tracking_max_rad: max_abs(signals.e_rad),
            torque_hf_rms_nm: highpass_rms(signals.tau_nm, sample_rate_hz, CHATTER_CUTOFF_HZ),
            torque_tv_per_s_nm: total_variation_per_s(signals.tau_nm, sample_rate_hz),
            torque_peak_nm: max_abs(signals.tau_nm),
            disturbance_rms_nm: signals.d_nm.map(rms),
            dob_error_rms_nm,
        }
    }
}

/// The tolerance the transition summary's settling times settle to, rad.
///
/// ```
/// assert_eq!(teleop::metrics::SETTLING_TOLERANCE_RAD, 1e-3);
/// ```
pub const SETTLING_TOLERANCE_RAD: f64 = 1e-3;

/// Marks the samples inside a transition: `[c, c + settle)` for each change index `c`
/// (sample indices), over `len` samples.
///
/// ```
/// let inside = teleop::metrics::transition_mask(6, &[1, 4], 2);
/// assert_eq!(inside, vec![false, true, true, false, true, true]);
/// ```
pub fn transition_mask(len: usize, changes: &[usize], settle_samples: usize) -> Vec<bool> {
    let mut inside = vec![false; len];
    for &c in changes {
        let end = c.saturating_add(settle_samples).min(len);
        if c < end {
            inside[c..end].iter_mut().for_each(|m| *m = true);
        }
    }
    inside
}

/// How long after `start` the signal needs until `|x|` stays within `tol` up to `end`
/// (exclusive), in samples: the index after the last violation, minus `start`. `None` if
/// it is still outside `tol` at the last sample before `end`.
///
/// ```
/// let x = [0.5, 0.2, 0.0, 0.3, 0.0, 0.0];
/// assert_eq!(teleop::metrics::settling_samples(&x, 0, 6, 0.1), Some(4));
/// assert_eq!(teleop::metrics::settling_samples(&x, 0, 4, 0.1), None);
/// ```
pub fn settling_samples(x: &[f64], start: usize, end: usize, tol: f64) -> Option<usize> {
    let end = end.min(x.len());
    let start = start.min(end);
    match x[start..end]
        .iter()
        .rposition(|v| v.is_nan() || v.abs() > tol)
    {
        None => Some(0),
        Some(i) if start + i + 1 == end => None,
        Some(i) => Some(i + 1),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sine(f_hz: f64, fs: f64, n: usize) -> Vec<f64> {
        (0..n)
            .map(|k| (2.0 * PI * f_hz * k as f64 / fs).sin())
            .collect()
    }

    /// The magnitude after filtfilt is |H|^2 of the Butterworth with pre-warping:
    /// 1 / (1 + (tan(pi fc/fs) / tan(pi f/fs))^8).
    #[test]
    fn filtfilt_gain_matches_the_squared_butterworth_response() {
        let fs = 1000.0;
        for f in [20.0, 40.0, 50.0, 60.0, 100.0, 250.0] {
            let x = sine(f, fs, 20_000);
            let got = highpass_rms(&x, fs, 50.0).expect("valid") * 2f64.sqrt();
            let ratio = (PI * 50.0 / fs).tan() / (PI * f / fs).tan();
            let want = 1.0 / (1.0 + ratio.powi(8));
            assert!((got - want).abs() < 2e-3, "f = {f}: got {got}, want {want}");
        }
    }

    #[test]
    fn slow_large_signals_leave_no_edge_transient() {
        let fs = 1000.0;
        let x: Vec<f64> = (0..3000)
            .map(|k| {
                let t = k as f64 / fs;
                127.0 + 30.0 * t + 10.0 * (0.5 * t).sin()
            })
            .collect();
        let hf = highpass_rms(&x, fs, 50.0).expect("valid");
        assert!(hf < 1e-5, "hf = {hf}");
    }

    #[test]
    fn cutoff_at_or_above_nyquist_is_refused() {
        assert!(butterworth_highpass_4(100.0, 50.0).is_none());
        assert!(highpass_rms(&[0.0; 100], 90.0, 50.0).is_none());
    }

    #[test]
    fn simple_statistics() {
        assert_eq!(rms(&[]), 0.0);
        assert!(max_abs(&[1.0, f64::NAN]).is_nan());
        assert_eq!(total_variation_per_s(&[0.0, 1.0, 0.0, 1.0, 0.0], 4.0), 4.0);
    }
}
