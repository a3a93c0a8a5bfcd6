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

/// `msg` contains every one of `wants`.
fn assert_names(case: &str, msg: &str, wants: &[&str]) {
    for want in wants {
        assert!(msg.contains(want), "{case}: `{want}` missing from: {msg}");
    }
}

/// Edits of the built-in Exp. 3 that must be refused: (tag, replace, by, what the message
/// must contain).
const BAD_FILES: [(&str, &str, &str, &[&str]); 6] = [
    // An out-of-range field: its name, value and range.
    (
        "lambda",
        "lambda = [150.0, 150.0]",
        "lambda = [150.0, -1.0]",
        &["controller.lambda[1] = -1 is out of range: allowed is (0, 10000] 1/s"],
    ),
    // Nested field paths are dotted.
    (
        "friction",
        "kind = \"paper-eq46\"",
        "kind = \"friction\"\nvelocity_scale_rad_s = 0.0",
        &["disturbance[0].velocity_scale_rad_s = 0", "(0, 100] rad/s"],
    ),
    // The now empty [controller.observer] table gives neither X nor its scale.
    (
        "observer",
        "x = [0.02, 0.0, -0.02, 0.02]\nx_layout = \"row-major\"\n",
        "",
        &["controller.observer: give x = [4 numbers] or x_inverse_inertia_s"],
    ),
    // An observer where the law has none.
    (
        "smc-with-observer",
        "kind = \"smc-dob\"",
        "kind = \"smc\"",
        &["controller.observer: only used with kind = \"smc-dob\""],
    ),
    // Malformed TOML: the parser's located error.
    ("syntax", "[run]", "[run", &["line", "column"]),
    // Unknown keys are rejected, not ignored.
    (
        "typo",
        "duration_s = 20.0",
        "duration_sec = 20.0",
        &["duration_sec"],
    ),
];

#[test]
fn bad_scenario_files_are_refused_naming_field_value_and_what_is_allowed() {
    for (tag, replace, by, wants) in BAD_FILES {
        assert_names(tag, &refused(&run_file(tag, replace, by)), wants);
    }
}

/// Command lines that must be refused: (arguments after `sim`, what the message must
/// contain).
const BAD_COMMAND_LINES: [(&[&str], &[&str]); 5] = [
    // Overrides are checked like the fields they set.
    (
        &["--rate-hz", "10"],
        &["run.rate_hz (from --rate-hz) = 10", "[50, 100000] Hz"],
    ),
    (
        &["--delay", "const:-1"],
        &["delay.delay_s (from --delay) = -1"],
    ),
    (&["--delay", "1s"], &["paper-piecewise"]),
    // An unreadable file is a configuration error.
    (
        &["--scenario", "/nonexistent/dir/scenario.toml"],
        &["cannot read"],
    ),
    // An unknown scenario name (the built-ins it lists: the next test).
    (
        &["--scenario", "paper-sim-smc-medium"],
        &["unknown scenario `paper-sim-smc-medium`"],
    ),
];

#[test]
fn bad_command_lines_are_refused_naming_the_option_and_value() {
    for (args, wants) in BAD_COMMAND_LINES {
        let out = teleop(&[&["sim"][..], args].concat());
        assert_names(&args.join(" "), &refused(&out), wants);
    }
}

#[test]
fn unknown_scenario_name_lists_the_built_ins() {
    let out = teleop(&["sim", "--scenario", "paper-sim-smc-medium"]);
    let msg = refused(&out);
    for name in teleop::scenario::builtin_names() {
        assert!(msg.contains(name), "{name} missing from: {msg}");
    }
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
