//! Issue 11: the paper's Section IV under its own time-varying delay (Fig. 2), Section V
//! with a constant delay (Table 1), and the delay-robust SMC-DOB against the numbers the
//! issue asks for. `docs/paper-reproduction.md` ("Under the Fig. 2 delay" and "Beyond the
//! paper") records the numbers and the commands.

// Per-joint comparisons read best indexed by the joint.
#![allow(clippy::needless_range_loop)]

use serde_json::Value;
use teleop::scenario::{self, DelayOverride, Overrides};
use teleop::sim::{self, Run, Summary};

fn load(name: &str, overrides: &Overrides) -> scenario::Scenario {
    scenario::load(name, overrides).expect("built-in")
}

fn run(s: &scenario::Scenario) -> (Run, Summary) {
    let run = sim::run(s, None).expect("the scenario starts");
    assert!(run.failure.is_none(), "{}: {:?}", s.name, run.failure);
    let summary = sim::summarize(s, &run);
    (run, summary)
}

fn at(rate_hz: f64) -> Overrides {
    Overrides {
        rate_hz: Some(rate_hz),
        ..Overrides::default()
    }
}

/// The summary as JSON without the keys that name the scenario or only exist for the new
/// files.
fn comparable(s: &Summary) -> Value {
    let mut v = serde_json::to_value(s).expect("serializable");
    let o = v.as_object_mut().expect("object");
    for key in ["scenario", "description", "delay_transitions"] {
        o.remove(key);
    }
    v
}

#[test]
fn tv_and_const_scenarios_are_the_delay_switch_reproduction() {
    // `-tv` is the constant-delay file under `--delay paper-piecewise`, `-const` the
    // Section V file under `--delay const:1`: the same run, so the same numbers exactly.
    let piecewise = Overrides {
        delay: Some(DelayOverride::PaperPiecewise),
        ..Overrides::default()
    };
    let constant = Overrides {
        delay: Some(DelayOverride::ConstantS(1.0)),
        ..Overrides::default()
    };
    let pairs = [
        ("paper-sim-smc-low-tv", "paper-sim-smc-low", &piecewise),
        ("paper-sim-smc-high-tv", "paper-sim-smc-high", &piecewise),
        ("paper-sim-smc-dob-tv", "paper-sim-smc-dob", &piecewise),
        ("paper-exp-smc-const", "paper-exp-smc", &constant),
        ("paper-exp-smc-dob-const", "paper-exp-smc-dob", &constant),
    ];
    for (new, old, overrides) in pairs {
        let tv = load(new, &Overrides::default());
        let (_, a) = run(&tv);
        // The delay-switched file also sets the following-error window its delay steps
        // need (docs/safety.md, "Following error"): the same window on both sides, else
        // the override's run trips at the first delay step (as it should: the paper's
        // law under a delay it was not given the window for).
        let mut base = load(old, overrides);
        base.safety.following_error = tv.safety.following_error;
        let (_, b) = run(&base);
        assert_eq!(
            comparable(&a),
            comparable(&b),
            "{new} vs {old} with the override"
        );
    }
}

#[test]
fn the_paper_laws_fail_under_the_fig2_profile() {
    // The failure the issue describes, kept visible: after the 0.6 -> 1 s step at 10 s the
    // reference jumps back by 0.19 rad and, with no term in S, joint 1 never comes back
    // within 1e-3 rad before the next change. The bound 0.1 rad is 30x the constant-delay
    // Exp. 3 RMS (2.9e-3) and 100x the robust law's limit (1e-3): a failure, not noise.
    for name in [
        "paper-sim-smc-low-tv",
        "paper-sim-smc-high-tv",
        "paper-sim-smc-dob-tv",
    ] {
        let (_, s) = run(&load(name, &Overrides::default()));
        assert!(
            s.tracking_rms_rad[0] >= 0.1,
            "{name}: joint-1 RMS {} rad",
            s.tracking_rms_rad[0]
        );
        let t = s
            .delay_transitions
            .expect("the file asks for the transitions");
        assert_eq!(t.changes_s.len(), 3, "{name}: {:?}", t.changes_s);
        assert_eq!(t.settling_s[1], None, "{name}: settled after 10 s");
    }
}

#[test]
fn robust_sim_tv_meets_the_issue_numbers_at_1_and_4_khz() {
    for rate in [1000.0, 4000.0] {
        let (_, robust) = run(&load("robust-sim-tv", &at(rate)));
        let (_, paper) = run(&load("paper-sim-smc-dob", &at(rate)));
        let t = robust
            .delay_transitions
            .as_ref()
            .expect("the file asks for the transitions");
        assert_eq!(t.settle_s, 0.5);
        assert_eq!(t.target, "q_m(t - T(t))");
        let (hf_r, hf_p) = (
            robust.torque_hf_rms_nm.clone().expect("rate > 100 Hz"),
            paper.torque_hf_rms_nm.clone().expect("rate > 100 Hz"),
        );
        for j in 0..2 {
            assert!(
                t.e_target_rms_rad[j] <= 1e-3,
                "{rate} Hz joint {}: e_paper RMS {} rad",
                j + 1,
                t.e_target_rms_rad[j]
            );
            assert!(
                hf_r[j] <= hf_p[j],
                "{rate} Hz joint {}: chattering {} vs paper-sim-smc-dob {} N m",
                j + 1,
                hf_r[j],
                hf_p[j]
            );
        }
        assert!(
            robust.torque_peak_run_nm[0] <= 200.0,
            "{rate} Hz: joint-1 peak {} N m",
            robust.torque_peak_run_nm[0]
        );
    }
}

#[test]
fn robust_sim_tracks_joint1_within_1e_4_rad_at_1_and_4_khz() {
    for rate in [1000.0, 4000.0] {
        let (_, s) = run(&load("robust-sim", &at(rate)));
        assert!(
            s.tracking_rms_rad[0] <= 1e-4,
            "{rate} Hz: joint-1 RMS {} rad",
            s.tracking_rms_rad[0]
        );
    }
}

#[test]
fn the_robust_reference_never_jumps_and_returns_to_the_target_exactly() {
    let s = load("robust-sim-tv", &Overrides::default());
    let mut figures = sim::figure_builder(&s);
    let run = sim::run_recording(&s, None, Some(&mut figures)).expect("the scenario starts");
    assert!(run.failure.is_none());
    let trace = figures.build().expect("a valid trace");
    let rec = &run.record;
    let h = s.run.period_ns as f64 / 1e9;
    for j in 0..2 {
        // q_ref in the trace is the reference the robust law tracked; the paper's target
        // jumps by 0.19 rad at 10 s. The reference moves at most |q'_m| + |c'| <= 0.5 +
        // 0.5 + 4.5 D with D below 1 s here (the master's own velocity, the velocity
        // mismatch it absorbs, the correction's acceleration bound over the transition):
        // under 6 rad/s.
        let q_ref = trace
            .column(&format!("q_ref_{}", j + 1))
            .expect("q_ref column");
        let largest_step = q_ref
            .windows(2)
            .map(|w| (w[1] - w[0]).abs())
            .fold(0.0, f64::max);
        assert!(
            largest_step <= 6.0 * h,
            "joint {}: the reference moved {largest_step} rad in one tick",
            j + 1
        );
        // Long after the last change (15 s), the reference is the target again, exactly.
        for k in rec.len() - 1000..rec.len() {
            assert_eq!(
                rec.e_target_rad[j][k],
                rec.e_rad[j][k],
                "joint {} at tick {k}",
                j + 1
            );
        }
    }
    let summary = sim::summarize(&s, &run);
    let t = summary.delay_transitions.expect("transitions");
    assert!(
        t.settling_s.iter().all(Option::is_some),
        "{:?}",
        t.settling_s
    );
}

#[test]
fn under_the_arrival_model_the_reference_holds_then_settles() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/scenarios/examples/robust-sim-tv-arrival.toml"
    );
    let (_, s) = run(&scenario::load(path, &Overrides::default()).expect("example file"));
    let t = s.delay_transitions.expect("transitions");
    assert_eq!(t.target, "q_m(newest delivered)");
    // At 10 s the FIFO network delivers nothing for 0.4 s (the step), then the stream
    // resumes 0.2 rad behind where dead reckoning took the reference; the transition back
    // is bounded like the paper-model one (<= 0.8 s at this jump). So within 0.4 + 0.8 s.
    let settled = t.settling_s[1].expect("settles after the 10 s step");
    assert!(settled <= 1.2, "settled {settled} s after the 10 s step");
    assert!(
        s.torque_peak_run_nm[0] <= 200.0,
        "{}",
        s.torque_peak_run_nm[0]
    );
}
