//! `teleop soak` cannot be fooled: a soak whose plant or controller is killed mid-run
//! fails (exit 1, verdict FAIL, the integrity check that failed named), even with
//! `--timing-advisory` on this non-PREEMPT_RT machine. 25 s each, at the soak's default
//! 4 kHz, as the acceptance check runs them.

mod run_support;

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use run_support::{BIN, TestRun, children_of, finish, read_json};

/// The pid of the `teleop ROLE` process below `soak` (soak -> run -> role).
fn find_role(soak: u32, role: &str) -> Option<u32> {
    children_of(soak).into_iter().find_map(|run| {
        children_of(run).into_iter().find(|&pid| {
            std::fs::read(format!("/proc/{pid}/cmdline")).is_ok_and(|c| {
                let args: Vec<&[u8]> = c.split(|b| *b == 0).collect();
                args.get(1) == Some(&role.as_bytes())
            })
        })
    })
}

fn soak_with_a_kill(role: &str) {
    let t = TestRun::new(&format!("soak-kill-{role}"));
    let json = t.path("soak.json");
    let child = Command::new(BIN)
        .args(["soak", "--duration", "25", "--timing-advisory", "--json"])
        .arg(&json)
        .arg("--out")
        .arg(t.path("out"))
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn");
    let start = Instant::now();
    let pid = loop {
        if let Some(pid) = find_role(child.id(), role) {
            break pid;
        }
        assert!(
            start.elapsed() < Duration::from_secs(20),
            "no {role} started"
        );
        std::thread::sleep(Duration::from_millis(20));
    };
    // 10 s into the run (after the 1.5 s start-up margin).
    std::thread::sleep(Duration::from_millis(11_500).saturating_sub(start.elapsed()));
    // SAFETY: kill(2) on a process of this test's soak, still running.
    assert_eq!(unsafe { libc::kill(pid as libc::pid_t, libc::SIGKILL) }, 0);
    let (out, stdout, stderr) = finish(child);
    assert_eq!(
        out.status.code(),
        Some(1),
        "stdout:\n{stdout}\nstderr:\n{stderr}"
    );
    assert!(stdout.contains("verdict: FAIL"), "stdout:\n{stdout}");
    let soak = read_json(&json);
    assert_eq!(soak["soak"]["verdict"], "FAIL");
    let failed: Vec<&serde_json::Value> = soak["soak"]["checks"]
        .as_array()
        .expect("checks")
        .iter()
        .filter(|c| c["pass"] == false && c["timing"] == false)
        .collect();
    assert!(
        failed.iter().any(|c| c["name"]
            .as_str()
            .is_some_and(|n| n.starts_with("teleop run completed"))),
        "an integrity check names the failed run: {failed:?}"
    );
    assert_eq!(soak["outcome"]["ok"], false);
}

#[test]
fn a_soak_whose_plant_is_killed_fails() {
    soak_with_a_kill("plant");
}

#[test]
fn a_soak_whose_controller_is_killed_fails() {
    soak_with_a_kill("controller");
}
