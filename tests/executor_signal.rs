//! Ctrl-C (SIGINT) and SIGTERM end `teleop latency` cleanly with the statistics of the
//! cycles that ran.

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn interrupt_with(signal: libc::c_int) -> (Option<i32>, String, Duration) {
    let child = Command::new(env!("CARGO_BIN_EXE_teleop"))
        .args(["latency", "--rate-hz", "1000", "--duration", "60"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn teleop");
    // Long enough for the handler to be installed even on a loaded machine.
    std::thread::sleep(Duration::from_millis(1_000));
    let sent = Instant::now();
    let pid = libc::pid_t::try_from(child.id()).expect("pid fits pid_t");
    // SAFETY: plain kill(2) on our own child.
    assert_eq!(unsafe { libc::kill(pid, signal) }, 0);
    let out = child.wait_with_output().expect("wait teleop");
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        sent.elapsed(),
    )
}

#[test]
fn sigint_and_sigterm_print_the_statistics_of_the_cycles_that_ran() {
    for signal in [libc::SIGINT, libc::SIGTERM] {
        let (code, stdout, took) = interrupt_with(signal);
        assert_eq!(code, Some(0), "signal {signal}: {stdout}");
        assert!(stdout.contains("interrupted by signal"), "{stdout}");
        assert!(stdout.contains("wake-up lateness us"), "{stdout}");
        let cycles: u64 = stdout
            .split("cycles ")
            .nth(1)
            .and_then(|s| s.split(',').next())
            .and_then(|s| s.trim().parse().ok())
            .expect("a cycle count");
        assert!(cycles > 0 && cycles < 60_000, "cycles {cycles}");
        assert!(
            took < Duration::from_secs(10),
            "stopped within seconds, not at 60 s"
        );
    }
}
