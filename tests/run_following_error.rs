//! `teleop run` of an arm that cannot follow: the built-in Exp. 3 with `[limits] torque_nm
//! = [30, 5]`, too little to hold the paper's arm against gravity (about 127 and 24 N m at
//! rest). The controller's following-error monitor stops it on the default window
//! (0.02 rad for 5 ms) within its first tenth of a second, the run fails (exit 1), and the
//! first lines of its output name the joint; the JSON says how close every joint came.

mod run_support;

use run_support::{TestRun, read_json, run_clean};

#[test]
fn an_arm_that_cannot_hold_itself_fails_the_run_on_its_following_error_naming_the_joint() {
    let t = TestRun::new("following-error");
    let scenario = t.path("weak.toml");
    let text = format!(
        "{}\n[limits]\ntorque_nm = [30.0, 5.0]\n",
        teleop::scenario::builtin_text("paper-sim-smc-dob").expect("built-in")
    );
    std::fs::write(&scenario, text).expect("scenario written");
    let json = t.path("run.json");
    let mut cmd = t.command(&[
        "--scenario",
        scenario.to_str().expect("utf-8"),
        "--duration",
        "2",
        "--json",
        json.to_str().expect("utf-8"),
    ]);
    let (stdout, _) = run_clean(&t, &mut cmd, 1);
    let head: Vec<&str> = stdout.lines().take(4).collect();
    assert!(
        head.iter().any(|l| l.contains("FAILED")),
        "the verdict is not in the first lines:\n{stdout}"
    );
    assert!(
        head.iter().any(|l| l.contains("following error on joint")),
        "the joint is not named in the first lines:\n{stdout}"
    );
    let v = read_json(&json);
    assert_eq!(v["outcome"]["ok"], false);
    let fe = &v["safety"]["following_error"];
    let stop = &fe["stop"];
    let joint = stop["joint"].as_u64().expect("a joint");
    assert!((1..=2).contains(&joint), "{stop}");
    let (error, window) = (stop["error_rad"].as_f64(), stop["window_rad"].as_f64());
    let (error, window) = (error.expect("error_rad"), window.expect("window_rad"));
    assert!(error > window && (window - 0.02).abs() < 1e-12, "{stop}");
    // It falls from the first tick: stopped well inside the first second (the fall
    // leaves 0.02 rad after about 60 ms in teleop sim; the host may add a few periods).
    let t_s = stop["t_s"].as_f64().expect("t_s");
    let since_s = stop["since_s"].as_f64().expect("since_s");
    assert!(t_s - since_s >= 0.005 - 1e-9 && t_s < 1.0, "{stop}");
    assert_eq!(
        v["safety"]["first_stop"]["mode"], "safe_stop_following_error",
        "{}",
        v["safety"]
    );
    for key in ["max_rad", "at_s", "window_rad"] {
        assert_eq!(fe[key].as_array().map(Vec::len), Some(2), "{fe}");
    }
    assert!(v["safety"]["blind"]["ticks"].is_u64());
}
