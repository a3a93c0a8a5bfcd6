//! `teleop sim` refuses bad scenarios with exit code 2 and a message that names the field,
//! the value and what is allowed (run through the built binary).

mod common;

use std::path::PathBuf;
use std::process::Output;

use common::{stderr, teleop};

/// A scenario file in the temp dir: the built-in Exp. 3 with one replacement.
fn scenario_file(tag: &str, replace: &str, by: &str) -> PathBuf {
    let text = teleop::scenario::builtin_text("paper-sim-smc-dob").expect("built-in");
    assert!(text.contains(replace), "test setup: `{replace}`");
    let path =
        std::env::temp_dir().join(format!("teleop-sim-err-{}-{tag}.toml", std::process::id()));
    std::fs::write(&path, text.replacen(replace, by, 1)).expect("temp dir is writable");
    path
}

fn run_file(tag: &str, replace: &str, by: &str) -> Output {
    let path = scenario_file(tag, replace, by);
    let out = teleop(&["sim", "--scenario", path.to_str().expect("utf-8 temp path")]);
    std::fs::remove_file(&path).expect("cleanup");
    out
}

/// The stderr of a run that must be refused as bad input (exit code 2).
fn refused(out: &Output) -> String {
    assert_eq!(out.status.code(), Some(2), "{}", stderr(out));
    stderr(out)
}

#[test]
fn out_of_range_field_names_field_value_and_range() {
    let out = run_file(
        "lambda",
        "lambda = [150.0, 150.0]",
        "lambda = [150.0, -1.0]",
    );
    let msg = refused(&out);
    assert!(
        msg.contains("controller.lambda[1] = -1 is out of range: allowed is (0, 10000] 1/s"),
        "{msg}"
    );
}

#[test]
fn nested_field_paths_are_dotted() {
    let out = run_file(
        "friction",
        "kind = \"paper-eq46\"",
        "kind = \"friction\"\nvelocity_scale_rad_s = 0.0",
    );
    let msg = refused(&out);
    assert!(
        msg.contains("disturbance[0].velocity_scale_rad_s = 0"),
        "{msg}"
    );
    assert!(msg.contains("(0, 100] rad/s"), "{msg}");
}

#[test]
fn missing_observer_for_smc_dob_is_named() {
    let out = run_file(
        "observer",
        "x = [0.02, 0.0, -0.02, 0.02]\nx_layout = \"row-major\"\n",
        "",
    );
    // The now empty [controller.observer] table lacks `x`: a located serde error.
    let msg = refused(&out);
    assert!(msg.contains("missing field `x`"), "{msg}");
    let out = run_file("smc-with-observer", "kind = \"smc-dob\"", "kind = \"smc\"");
    let msg = refused(&out);
    assert!(
        msg.contains("controller.observer: only used with kind = \"smc-dob\""),
        "{msg}"
    );
}

#[test]
fn unknown_scenario_name_lists_the_built_ins() {
    let out = teleop(&["sim", "--scenario", "paper-sim-smc-medium"]);
    let msg = refused(&out);
    assert!(
        msg.contains("unknown scenario `paper-sim-smc-medium`"),
        "{msg}"
    );
    for name in teleop::scenario::builtin_names() {
        assert!(msg.contains(name), "{name} missing from: {msg}");
    }
}

#[test]
fn malformed_toml_gives_the_located_parser_error() {
    let out = run_file("syntax", "[run]", "[run");
    let msg = refused(&out);
    assert!(msg.contains("line") && msg.contains("column"), "{msg}");
}

#[test]
fn unknown_keys_are_rejected_not_ignored() {
    let out = run_file("typo", "duration_s = 20.0", "duration_sec = 20.0");
    let msg = refused(&out);
    assert!(msg.contains("duration_sec"), "{msg}");
}

#[test]
fn command_line_overrides_are_checked_like_fields() {
    let out = teleop(&["sim", "--rate-hz", "10"]);
    let msg = refused(&out);
    assert!(
        msg.contains("run.rate_hz (from --rate-hz) = 10") && msg.contains("[50, 100000] Hz"),
        "{msg}"
    );
    let out = teleop(&["sim", "--delay", "const:-1"]);
    let msg = refused(&out);
    assert!(msg.contains("delay.delay_s (from --delay) = -1"), "{msg}");
    let out = teleop(&["sim", "--delay", "1s"]);
    let msg = refused(&out);
    assert!(msg.contains("paper-piecewise"), "{msg}");
}

#[test]
fn unreadable_file_is_a_configuration_error() {
    let out = teleop(&["sim", "--scenario", "/nonexistent/dir/scenario.toml"]);
    let msg = refused(&out);
    assert!(msg.contains("cannot read"), "{msg}");
}

#[test]
fn help_lists_defaults_and_built_ins() {
    let out = teleop(&["sim", "--help"]);
    assert!(out.status.success());
    let help = String::from_utf8_lossy(&out.stdout);
    assert!(help.contains("[default: paper-sim-smc-dob]"), "{help}");
    for name in teleop::scenario::builtin_names() {
        assert!(help.contains(name), "{name} missing from --help");
    }
}
