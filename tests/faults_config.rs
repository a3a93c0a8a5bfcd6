//! A corrupted scenario file: `teleop run` (and `teleop soak`) refuse it with exit 2 and
//! a message naming what is wrong, before any process or shared-memory file exists.

mod faults_support;
mod run_support;

use faults_support::command;
use run_support::{BIN, TestRun, assert_no_panic, children_of};

/// Writes `text` as the scenario file `name`; returns its path.
fn corrupted(t: &TestRun, name: &str, text: &str) -> String {
    let path = t.path(name);
    std::fs::write(&path, text).expect("written");
    path.to_str().expect("utf-8").to_string()
}

fn exp3() -> &'static str {
    teleop::scenario::builtin_text("paper-sim-smc-dob").expect("built-in")
}

#[test]
fn a_corrupted_scenario_file_exits_2_naming_the_problem_and_starts_nothing() {
    let t = TestRun::new("badsc");
    let full = exp3();
    let cases: Vec<(&str, String, &str)> = vec![
        // Cut in the middle of a table: a TOML syntax error.
        (
            "truncated.toml",
            full[..full.len() / 2].to_string() + "\n[run\n",
            "TOML",
        ),
        // Binary garbage.
        (
            "garbage.toml",
            String::from_utf8_lossy(&[0xff, 0xfe, 0x00, 0x13, 0x37, b'=', 0x80]).into_owned(),
            "",
        ),
        // A value out of range: the message names the field.
        (
            "rate.toml",
            full.replace("rate_hz = 1000.0", "rate_hz = -5.0"),
            "rate_hz",
        ),
        // A torque limit that is not a number.
        (
            "limit.toml",
            format!("{full}\n[limits]\ntorque_nm = [\"x\", 1.0]\n"),
            "torque_nm",
        ),
    ];
    for (name, text, mention) in &cases {
        let path = corrupted(&t, name, text);
        let child = command(&t, std::path::Path::new(&path), &["--duration", "1"])
            .spawn()
            .expect("spawn");
        let pid = child.id();
        let out = child.wait_with_output().expect("ran");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{name}: stderr:\n{stderr}");
        assert!(stderr.contains(mention), "{name}: stderr:\n{stderr}");
        assert!(
            !stderr.contains("instance "),
            "{name}: a run was started:\n{stderr}"
        );
        assert_no_panic(&stderr);
        assert!(children_of(pid).is_empty());
        t.assert_no_shm_left();
    }
    // The soak refuses it the same way.
    let path = corrupted(&t, "soak.toml", &cases[0].1);
    let out = std::process::Command::new(BIN)
        .args(["soak", "--duration", "1", "--scenario", &path])
        .output()
        .expect("ran");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "stderr:\n{stderr}");
    assert_no_panic(&stderr);
}

#[test]
fn a_delay_longer_than_the_delay_line_is_refused_at_start_up() {
    let t = TestRun::new("bigdelay");
    // 16384 samples hold 4 s at 4 kHz: 5 s does not fit.
    let sc = faults_support::scenario_file(&t, "");
    let out = command(
        &t,
        &sc,
        &["--rate-hz", "4000", "--delay", "const:5", "--duration", "1"],
    )
    .output()
    .expect("ran");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "stderr:\n{stderr}");
    assert!(stderr.contains("delay line"), "stderr:\n{stderr}");
    t.assert_no_shm_left();
}
