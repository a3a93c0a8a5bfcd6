//! The paper's qualitative claims (Sections IV and V), measured on the built-in scenarios.
//!
//! Each test runs the shipped scenario files and asserts a claim with a number. Where a
//! claim does not hold on the 2-DOF model, the test asserts what does hold instead;
//! `docs/paper-reproduction.md` gives the numbers and the reasons.

// Per-joint comparisons read best indexed by the joint.
#![allow(clippy::needless_range_loop)]

use teleop::scenario::{self, Overrides};
use teleop::sim::{self, Summary};

fn run_scenario(s: &scenario::Scenario) -> Summary {
    let run = sim::run(s, None).expect("the scenario starts");
    assert!(run.failure.is_none(), "{}: {:?}", s.name, run.failure);
    sim::summarize(s, &run)
}

fn builtin(name: &str) -> Summary {
    run_scenario(&scenario::load(name, &Overrides::default()).expect("built-in"))
}

/// A built-in with one piece of its text replaced.
fn variant(name: &str, replace: &str, by: &str, overrides: &Overrides) -> Summary {
    let text = scenario::builtin_text(name).expect("built-in");
    assert!(
        text.contains(replace),
        "test setup: `{replace}` not in {name}"
    );
    let s = scenario::parse(&text.replacen(replace, by, 1), name, None, overrides)
        .expect("valid variant");
    run_scenario(&s)
}

fn hf(s: &Summary) -> Vec<f64> {
    s.torque_hf_rms_nm.clone().expect("rate above 100 Hz")
}

#[test]
fn exp2_chatters_at_least_ten_times_more_than_exp3() {
    let (exp2, exp3) = (builtin("paper-sim-smc-high"), builtin("paper-sim-smc-dob"));
    for j in 0..2 {
        assert!(
            hf(&exp2)[j] >= 10.0 * hf(&exp3)[j],
            "joint {}: Exp. 2 {} N m vs Exp. 3 {} N m",
            j + 1,
            hf(&exp2)[j],
            hf(&exp3)[j]
        );
    }
}

#[test]
fn exp2_tracks_far_better_than_exp1() {
    let (exp1, exp2) = (builtin("paper-sim-smc-low"), builtin("paper-sim-smc-high"));
    for j in 0..2 {
        assert!(
            exp2.tracking_rms_rad[j] * 20.0 <= exp1.tracking_rms_rad[j],
            "joint {}: Exp. 2 {} rad vs Exp. 1 {} rad",
            j + 1,
            exp2.tracking_rms_rad[j],
            exp1.tracking_rms_rad[j]
        );
        // And Exp. 1 chatters far less than Exp. 2 (the paper's Fig. 5 vs Fig. 8).
        assert!(hf(&exp1)[j] * 100.0 < hf(&exp2)[j]);
    }
}

#[test]
fn smc_dob_tracks_at_least_as_well_as_exp1_with_far_less_chattering_than_exp2() {
    let exp1 = builtin("paper-sim-smc-low");
    let exp2 = builtin("paper-sim-smc-high");
    let exp3 = builtin("paper-sim-smc-dob");
    for j in 0..2 {
        assert!(
            exp3.tracking_rms_rad[j] <= exp1.tracking_rms_rad[j],
            "joint {}: Exp. 3 {} rad vs Exp. 1 {} rad",
            j + 1,
            exp3.tracking_rms_rad[j],
            exp1.tracking_rms_rad[j]
        );
        assert!(hf(&exp3)[j] * 10.0 <= hf(&exp2)[j]);
    }
    // Joint 2, where the sliding surface is reached, tracks orders of magnitude better.
    assert!(exp3.tracking_rms_rad[1] * 100.0 < exp1.tracking_rms_rad[1]);
}

/// The DOB follows the disturbance, within the lag its X allows: with the paper's X the
/// slow observer mode (~5 rad/s, mostly joint 1) lags the pi rad/s disturbance; ten times
/// smaller X (ten times faster observer) makes the error small on both joints.
#[test]
fn dob_estimate_follows_the_disturbance_within_the_lag_of_x() {
    let exp3 = builtin("paper-sim-smc-dob");
    let err = exp3.dob_error_rms.clone().expect("observer");
    let d = &exp3.disturbance_rms_nm;
    assert!(err[1] < 0.2 * d[1], "joint 2: {} vs {}", err[1], d[1]);
    assert!(err[0] < 0.7 * d[0], "joint 1: {} vs {}", err[0], d[0]);

    let fast = variant(
        "paper-sim-smc-dob",
        "x = [0.02, 0.0, -0.02, 0.02]",
        "x = [0.002, 0.0, -0.002, 0.002]",
        &Overrides::default(),
    );
    let fast_err = fast.dob_error_rms.expect("observer");
    for j in 0..2 {
        assert!(fast_err[j] < 0.1 * d[j], "joint {}: {}", j + 1, fast_err[j]);
        assert!(
            fast_err[j] * 5.0 < err[j],
            "ten times faster X must cut the lag error"
        );
    }
}

/// Without an observer there is no DOB error to report.
#[test]
fn smc_has_no_dob_error() {
    assert!(builtin("paper-sim-smc-low").dob_error_rms.is_none());
}

/// ERRATA: with no model error the lumped disturbance d is eq. 46 itself, whose RMS over
/// [2, 20) s is sqrt((8 * 1/2 + 10 * 25/2) / 18) = 2.677 N m.
#[test]
fn the_lumped_disturbance_is_eq46_without_model_error() {
    let want = ((8.0 * 0.5 + 10.0 * 12.5) / 18.0_f64).sqrt();
    for name in ["paper-sim-smc-low", "paper-sim-smc-dob"] {
        let s = builtin(name);
        for j in 0..2 {
            assert!(
                (s.disturbance_rms_nm[j] - want).abs() < 2e-3,
                "{name}: {:?}",
                s.disturbance_rms_nm
            );
        }
    }
}

/// ERRATA "What the mathematics predicts": the one-tick torque spike of ~1.3 kN m when the
/// delayed master starts moving (t = 1 s), outside the metrics window.
#[test]
fn startup_spike_is_about_1_3_knm_and_outside_the_window() {
    for name in [
        "paper-sim-smc-low",
        "paper-sim-smc-high",
        "paper-sim-smc-dob",
    ] {
        let s = builtin(name);
        assert!(
            (1000.0..1500.0).contains(&s.torque_peak_run_nm[0]),
            "{name}: {:?}",
            s.torque_peak_run_nm
        );
        assert!(
            s.torque_peak_nm[0] < 200.0,
            "{name}: {:?}",
            s.torque_peak_nm
        );
    }
}

/// ERRATA: Exp. 2 chatters at the order of beta at any rate, and a higher rate shrinks
/// the (steady) tracking error instead. The window starts at 4 s, after the recovery
/// from the start-up jump of S.
#[test]
fn higher_rate_shrinks_tracking_error_not_chattering() {
    let at = |rate_hz| {
        variant(
            "paper-sim-smc-high",
            "metrics_window_start_s = 2.0",
            "metrics_window_start_s = 4.0",
            &Overrides {
                rate_hz: Some(rate_hz),
                ..Overrides::default()
            },
        )
    };
    let (slow, fast) = (at(1000.0), at(4000.0));
    for j in 0..2 {
        assert!(fast.tracking_rms_rad[j] * 2.5 < slow.tracking_rms_rad[j]);
        for s in [&slow, &fast] {
            let c = hf(s)[j];
            assert!(
                (0.5 * 7.0..1.5 * 7.0).contains(&c),
                "chattering {c} N m, beta = 7"
            );
        }
    }
}

/// ERRATA: the laws have no term proportional to S, so the jump of S when the delayed
/// master starts (S = -0.5 1/s) recovers at the rate delta / M allows. On joint 1 of
/// Exp. 3 (delta = 0.2, M11 ~ 12 kg m^2) it has not recovered by 20 s: the tracking error
/// is a near-constant offset close to S / Lambda = -0.5 / 150.
#[test]
fn exp3_joint1_keeps_the_startup_offset_of_s() {
    let exp3 = builtin("paper-sim-smc-dob");
    let offset = 0.5 / 150.0;
    assert!(exp3.tracking_mean_abs_rad[0] > 0.6 * offset);
    assert!(exp3.tracking_max_rad[0] < 1.2 * offset);
    assert!(exp3.tracking_rms_rad[0] < 1.05 * exp3.tracking_mean_abs_rad[0]);
}

/// Section V: the paper finds SMC-DOB tracking better than SMC on the real arm. On the
/// 2-DOF model, X = diag(3.2) gives an observer so slow that it estimates almost nothing
/// (error RMS ~ the disturbance RMS), and with delta = 1.3 < beta = 3 the SMC-DOB then
/// tracks worse than the SMC. Asserted as what holds on the model.
#[test]
fn section5_x_diag_3_2_is_too_slow_on_the_model() {
    let smc = builtin("paper-exp-smc");
    let dob = builtin("paper-exp-smc-dob");
    let err = dob.dob_error_rms.clone().expect("observer");
    for j in 0..2 {
        assert!(
            err[j] > 0.8 * dob.disturbance_rms_nm[j],
            "joint {}: {}",
            j + 1,
            err[j]
        );
        assert!(dob.tracking_rms_rad[j] > smc.tracking_rms_rad[j]);
        // Both stay bounded through the delay steps (no divergence).
        assert!(dob.tracking_max_rad[j] < 0.5 && smc.tracking_max_rad[j] < 0.5);
    }
}

/// Section II: the DOB estimates the lumped disturbance *including model error* (eqs. 4-6).
/// With a heavier, longer true link 2 (m2 = 6 kg, l2 = 0.55 m against the nominal 5 kg,
/// 0.5 m) and no external disturbance, d is the slowly varying model error, which the
/// paper's X follows closely, and the SMC-DOB out-tracks the SMC with the same gains.
#[test]
fn dob_compensates_model_error() {
    let no_disturbance = |name: &str| {
        let text = scenario::builtin_text(name)
            .expect("built-in")
            .replace("[[disturbance]]\n", "")
            .replace("kind = \"paper-eq46\"\n", "")
            .replacen(
                "g_mps2 = 9.8\n",
                "g_mps2 = 9.8\n\n[arm.true]\nm2_kg = 6.0\nl2_m = 0.55\n",
                1,
            );
        let s = scenario::parse(&text, name, None, &Overrides::default()).expect("valid");
        assert!(s.disturbance.terms().is_empty() && s.arm.truth != s.arm.nominal);
        run_scenario(&s)
    };
    let dob = no_disturbance("paper-sim-smc-dob");
    let smc = no_disturbance("paper-sim-smc-low");
    let err = dob.dob_error_rms.clone().expect("observer");
    for j in 0..2 {
        assert!(
            dob.disturbance_rms_nm[j] > 3.0,
            "the model error is a real disturbance"
        );
        assert!(
            err[j] < 0.1 * dob.disturbance_rms_nm[j],
            "joint {}: {}",
            j + 1,
            err[j]
        );
        assert!(dob.tracking_rms_rad[j] * 5.0 < smc.tracking_rms_rad[j]);
    }
}
