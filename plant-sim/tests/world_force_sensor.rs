//! The force-sensor model: bias and noise statistics, the low-pass, saturation,
//! determinism.

use plant_sim::{ForceSensor, ForceSensorParams};
use rt_core::Vector;
use std::f64::consts::TAU;

const T_S: f64 = 1e-3;

fn params(bias: [f64; 2], std: f64, cutoff_hz: Option<f64>) -> ForceSensorParams<2> {
    ForceSensorParams {
        bias_n: Vector::<2>::from(bias),
        noise_std_n: Vector::<2>::repeat(std),
        range_n: Vector::<2>::repeat(12.0),
        cutoff_hz,
    }
}

fn stats(xs: &[f64]) -> (f64, f64) {
    let n = xs.len() as f64;
    let mean = xs.iter().sum::<f64>() / n;
    let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (mean, var.sqrt())
}

#[test]
fn the_mean_reading_is_force_plus_bias_and_the_spread_is_the_noise() {
    let (bias, sigma, n) = ([0.3, -0.2], 0.05, 100_000);
    let mut sensor = ForceSensor::new(params(bias, sigma, None), T_S, 1234).expect("valid");
    let f_true = Vector::<2>::new(1.5, -0.7);
    let readings: Vec<Vector<2>> = (0..n).map(|_| sensor.measure(&f_true)).collect();
    for axis in 0..2 {
        let xs: Vec<f64> = readings.iter().map(|r| r[axis]).collect();
        let (mean, std) = stats(&xs);
        let expect = f_true[axis] + bias[axis];
        assert!(
            (mean - expect).abs() < 5.0 * sigma / (n as f64).sqrt(),
            "axis {axis}: mean {mean}"
        );
        assert!(
            (std - sigma).abs() < 5.0 * sigma / (2.0 * n as f64).sqrt(),
            "axis {axis}: std {std}"
        );
    }
    // The two axes get independent noise.
    let a: Vec<f64> = readings.iter().map(|r| r[0] - 1.8).collect();
    let b: Vec<f64> = readings.iter().map(|r| r[1] + 0.9).collect();
    let corr = a.iter().zip(&b).map(|(x, y)| x * y).sum::<f64>() / (n as f64 * sigma * sigma);
    assert!(
        corr.abs() < 5.0 / (n as f64).sqrt(),
        "axes correlated: {corr}"
    );
}

#[test]
fn the_low_pass_reduces_white_noise_variance_by_a_over_2_minus_a() {
    let sigma = 0.05;
    let mut sensor =
        ForceSensor::new(params([0.0, 0.0], sigma, Some(20.0)), T_S, 99).expect("valid");
    let a = sensor.filter_coefficient();
    assert!((a - (1.0 - (-TAU * 20.0 * T_S).exp())).abs() < 1e-15);
    let xs: Vec<f64> = (0..200_000)
        .map(|_| sensor.measure(&Vector::<2>::zeros())[0])
        .skip(1000)
        .collect();
    let (mean, std) = stats(&xs);
    let expect = sigma * (a / (2.0 - a)).sqrt();
    assert!(mean.abs() < 1e-3, "mean {mean}");
    // Filtered samples are correlated, so allow a few percent.
    assert!(
        (std / expect - 1.0).abs() < 0.03,
        "std {std}, expected {expect}"
    );
}

#[test]
fn the_low_pass_has_the_designed_step_and_frequency_response() {
    let fc = 20.0;
    // Step: after one time constant 1 / (2 pi fc) the output has covered 1 - 1/e.
    let mut sensor = ForceSensor::new(params([0.0, 0.0], 0.0, Some(fc)), T_S, 1).expect("valid");
    sensor.measure(&Vector::<2>::zeros());
    let k_tau = 1.0 / (TAU * fc * T_S); // 7.96 samples: compare at the exact expression
    let mut y = Vec::new();
    for _ in 0..40 {
        y.push(sensor.measure(&Vector::<2>::new(1.0, 0.0))[0]);
    }
    let a = sensor.filter_coefficient();
    for (k, yk) in y.iter().enumerate() {
        let expect = 1.0 - (1.0 - a).powi(k as i32 + 1);
        assert!((yk - expect).abs() < 1e-12);
    }
    let at_tau = 1.0 - (-(8.0 / k_tau)).exp(); // continuous response at sample 8
    assert!((y[7] - at_tau).abs() < 1e-9, "{} vs {at_tau}", y[7]);

    // Sinusoids: steady-state gain matches the discrete filter exactly and the
    // continuous first-order 1 / sqrt(1 + (f/fc)^2) closely (fc << fs).
    for (f, cont_tol) in [(fc, 0.02), (10.0 * fc, 0.15)] {
        let mut s = ForceSensor::new(params([0.0, 0.0], 0.0, Some(fc)), T_S, 1).expect("valid");
        let n = 4000;
        let out: Vec<f64> = (0..n)
            .map(|k| s.measure(&Vector::<2>::new((TAU * f * k as f64 * T_S).sin(), 0.0))[0])
            .collect();
        let amp = out[n / 2..].iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let w = TAU * f * T_S;
        let discrete =
            a / ((1.0 - (1.0 - a) * w.cos()).powi(2) + ((1.0 - a) * w.sin()).powi(2)).sqrt();
        let continuous = 1.0 / (1.0 + (f / fc).powi(2)).sqrt();
        // The peak of the sampled output is within a sample of the true peak.
        assert!(
            (amp / discrete - 1.0).abs() < 0.02,
            "f = {f}: amp {amp}, discrete {discrete}"
        );
        assert!(
            (amp / continuous - 1.0).abs() < cont_tol,
            "f = {f}: amp {amp}, continuous {continuous}"
        );
        assert!(amp < 1.0);
    }
}

#[test]
fn readings_saturate_at_the_range_with_and_without_the_filter() {
    for cutoff in [None, Some(50.0)] {
        let mut s = ForceSensor::new(params([0.5, 0.0], 0.2, cutoff), T_S, 5).expect("valid");
        for k in 0..5000 {
            let f = Vector::<2>::new(30.0 * (k as f64 * 0.01).sin(), -100.0);
            let m = s.measure(&f);
            assert!(m.iter().all(|x| x.abs() <= 12.0), "{m}");
            if k > 100 {
                assert!((m[1] + 12.0).abs() < 1e-12, "held at -range: {}", m[1]);
            }
        }
    }
}

#[test]
fn without_a_filter_readings_are_exact_and_nan_does_not_stick() {
    let mut s = ForceSensor::new(params([0.25, 0.0], 0.0, None), T_S, 0).expect("valid");
    assert_eq!(
        s.measure(&Vector::<2>::new(1e-9, 3.0)),
        Vector::<2>::new(1e-9 + 0.25, 3.0)
    );
    assert!(s.measure(&Vector::<2>::new(f64::NAN, 0.0))[0].is_nan());
    assert_eq!(s.measure(&Vector::<2>::new(-7.0, 0.0))[0], -6.75);
    // With a filter the NaN stays until the filter is reset.
    let mut f = ForceSensor::new(params([0.0, 0.0], 0.0, Some(10.0)), T_S, 0).expect("valid");
    f.measure(&Vector::<2>::new(f64::NAN, 0.0));
    assert!(f.measure(&Vector::<2>::new(1.0, 0.0))[0].is_nan());
    f.reset_filter();
    assert_eq!(f.measure(&Vector::<2>::new(1.0, 0.0))[0], 1.0);
}

#[test]
fn same_seed_same_readings_other_seed_other_readings() {
    let run = |seed| {
        let mut s =
            ForceSensor::new(ForceSensorParams::<2>::NANO17_LIKE, T_S, seed).expect("valid");
        (0..2000)
            .map(|k| s.measure(&Vector::<2>::new(0.001 * k as f64, 1.0)))
            .map(|m| (m[0].to_bits(), m[1].to_bits()))
            .collect::<Vec<_>>()
    };
    assert_eq!(run(17), run(17));
    assert_ne!(run(17), run(18));
}

#[test]
fn invalid_parameters_are_named() {
    let err = ForceSensor::new(params([0.0, 0.0], -0.1, None), T_S, 0).expect_err("negative noise");
    assert!(err.to_string().contains("noise_std_n = -0.1"), "{err}");
    let err =
        ForceSensor::new(params([0.0, 0.0], 0.1, Some(600.0)), T_S, 0).expect_err("above Nyquist");
    assert!(err.to_string().contains("Nyquist"), "{err}");
    let err = ForceSensor::new(params([f64::NAN, 0.0], 0.1, None), T_S, 0).expect_err("NaN bias");
    assert!(err.to_string().contains("bias_n = NaN"), "{err}");
    assert!(ForceSensor::new(params([0.0, 0.0], 0.1, None), 0.0, 0).is_err());
}
