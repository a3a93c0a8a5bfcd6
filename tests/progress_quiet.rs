//! The progress line stays out of pipes and CI logs, and shows on a terminal.
mod common;

use std::process::{Command, Stdio};

use common::on_a_terminal;

use teleop::progress::Progress;

const CHILD: &str = "TELEOP_PROGRESS_CHILD";

/// Runs a progress sequence when started as the child of the tests below; a no-op otherwise.
#[test]
fn child_progress_run() {
    if std::env::var_os(CHILD).is_none() {
        return;
    }
    let mut p = Progress::new("sim", 2.0);
    for k in 0..=20 {
        p.update(k as f64 * 0.1, 1);
        std::thread::sleep(std::time::Duration::from_millis(15));
    }
    p.finish();
}

fn child_stderr(ci: Option<&str>) -> String {
    let mut cmd = Command::new(std::env::current_exe().unwrap());
    cmd.args([
        "--exact",
        "child_progress_run",
        "--nocapture",
        "--test-threads=1",
    ])
    .env(CHILD, "1")
    .env_remove("CI")
    .stdout(Stdio::null())
    .stderr(Stdio::piped());
    if let Some(v) = ci {
        cmd.env("CI", v);
    }
    let out = cmd.output().unwrap();
    assert!(out.status.success());
    String::from_utf8(out.stderr).unwrap()
}

#[test]
fn progress_is_silent_when_stderr_is_a_pipe() {
    assert_eq!(child_stderr(None), "");
    assert_eq!(child_stderr(Some("true")), "");
}

#[test]
fn progress_draws_only_on_a_terminal_outside_ci() {
    use teleop::progress::should_draw;
    assert!(should_draw(true, None));
    assert!(!should_draw(true, Some("true".as_ref())));
    assert!(!should_draw(false, None));
    assert!(!Progress::hidden("x", 1.0).is_visible());
}

/// On a pseudo-terminal (util-linux `script`), outside CI, the line is drawn in place.
#[test]
fn progress_draws_on_a_terminal() {
    let exe = std::env::current_exe().unwrap();
    let inner = format!(
        "{} --exact child_progress_run --nocapture --test-threads=1",
        exe.display()
    );
    let Some(text) = on_a_terminal(&inner, &[(CHILD, "1")]) else {
        return;
    };
    // The final state is drawn even when the last update fell inside the throttle window.
    assert!(
        text.contains("sim [########################]   2.0/2.0 s  100%"),
        "no progress line on the terminal: {text:?}"
    );
    assert!(text.contains("misses 1"));
    assert!(
        text.contains("\r"),
        "redrawn in place with carriage returns"
    );
}
