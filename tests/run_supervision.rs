//! `teleop run` as a supervisor: a failing, killed or stalled process makes the run exit
//! non-zero naming it, an interrupt stops everything, and no process or shared-memory
//! file of the run survives in any case.

mod run_support;
#[path = "common/text.rs"]
mod text;

use std::time::Duration;

use run_support::{TestRun, finish_clean, pid_of, run_clean, signal, start};
use text::assert_contains;

/// A 3 s run (`tag`) whose controller has `--fault controller:FAULT`: it must fail (exit
/// 1) and leave nothing behind ([`run_clean`]). Its stderr.
fn failed_by_controller(tag: &str, fault: &str) -> String {
    let t = TestRun::new(tag);
    let fault = format!("controller:{fault}");
    let cmd = &mut t.command(&["--duration", "3", "--fault", &fault]);
    run_clean(&t, cmd, 1).1
}

/// A run (`tag`) of `duration_s` seconds whose `role` process (`None`: `teleop run` itself)
/// is sent `sig` `after` its three processes started: it must exit with `code` and leave
/// nothing behind ([`finish_clean`]). Its stdout and stderr.
fn signalled_run(
    tag: &str,
    duration_s: &str,
    after: Duration,
    role: Option<&str>,
    sig: libc::c_int,
    code: i32,
) -> (String, String) {
    let t = TestRun::new(tag);
    let (child, kids) = start(&mut t.command(&["--duration", duration_s]));
    std::thread::sleep(after);
    let pid = role.map_or(child.id(), |role| pid_of(&kids, role));
    signal(pid, sig);
    finish_clean(&t, child, &kids, code)
}

#[test]
fn a_process_that_exits_1_fails_the_run_and_is_named() {
    let stderr = failed_by_controller("exit1", "exit@0.3");
    assert_contains(&stderr, "FAILED: the controller process");
    assert_contains(&stderr, "exited with status 1");
    // Its own last words are part of the report.
    assert_contains(&stderr, "injected fault");
}

#[test]
fn a_child_killed_with_sigkill_fails_the_run_and_leaves_nothing() {
    // Mid-run: after the 1 s start-up margin and some ticks.
    let (_stdout, stderr) = signalled_run(
        "sigkill",
        "4",
        Duration::from_millis(1800),
        Some("controller"),
        libc::SIGKILL,
        1,
    );
    assert_contains(&stderr, "FAILED: the controller process");
    assert_contains(&stderr, "killed by signal 9 (SIGKILL)");
}

#[test]
fn a_stalled_controller_is_detected_by_staleness_and_the_plant_brakes() {
    let stderr = failed_by_controller("stall", "stall@0.3");
    assert_contains(&stderr, "stale");
    assert_contains(&stderr, "the controller process is dead or stalled");
    assert_contains(&stderr, "brake engaged");
}

#[test]
fn sigterm_to_teleop_run_stops_all_processes() {
    let (stdout, stderr) = signalled_run(
        "sigterm",
        "20",
        Duration::from_millis(1500),
        None,
        libc::SIGTERM,
        130,
    );
    assert_contains(&stderr, "interrupted");
    // The processes stopped cleanly (exit 0 after SIGTERM) and wrote their results,
    // so the partial run is still summarised.
    assert_contains(&stderr, "plant: exited with status 0 after SIGTERM");
    assert_contains(&stdout, "latency (µs)");
}

#[test]
fn bad_input_exits_2_before_starting_anything() {
    let t = TestRun::new("bad");
    let out = std::process::Command::new(run_support::BIN)
        .args([
            "run",
            "--scenario",
            "no-such-scenario",
            "--instance",
            &t.instance,
        ])
        .output()
        .expect("ran");
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_contains(&stderr, "unknown scenario");
    let out = t.command(&["--rate-hz", "999.5"]).output().expect("ran");
    assert_eq!(out.status.code(), Some(2));
    t.assert_no_shm_left();
}

#[test]
fn children_stop_by_themselves_when_teleop_run_is_killed() {
    let t = TestRun::new("orphan");
    let (mut child, kids) = start(&mut t.command(&["--duration", "20"]));
    // 1.5 s start-up margin, then about 1.5 s of ticks.
    std::thread::sleep(Duration::from_millis(3000));
    // SIGKILL: teleop run gets no chance to stop anything; PR_SET_PDEATHSIG does.
    child.kill().expect("SIGKILL");
    let _ = child.wait();
    let start = std::time::Instant::now();
    while kids
        .iter()
        .any(|(pid, _)| run_support::alive_in_run(*pid, &t.instance))
    {
        assert!(
            start.elapsed() < Duration::from_secs(10),
            "children still running 10 s after teleop run was killed: {kids:?}"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    // They got SIGTERM (the parent-death signal, which the kernel delivers more than
    // once) and stopped cleanly: each wrote its results and renamed its CSV, which holds
    // the ticks run, about 1.5 s of them.
    for role in ["plant", "controller", "master"] {
        let out = t.dir.join("out");
        let json = out.join(format!("{role}.json"));
        assert!(json.is_file(), "{role} left no {}", json.display());
        let text = std::fs::read_to_string(out.join(format!("{role}.csv")))
            .unwrap_or_else(|e| panic!("{role}.csv: {e}"));
        let rows = text.lines().count().saturating_sub(1);
        assert!(rows >= 1000, "{role}: {rows} rows");
    }
    // What iceoryx2 keeps by design (the node-counter segment) is what the next run's
    // stale-run cleanup takes away, as Instance::remove does here.
    // A process whose memory is gone (empty /proc cmdline) may still hold its node's
    // monitor lock for a moment while it exits: retry until iceoryx2 sees it dead (up to
    // 20 s: on a loaded 2-core CI machine 5 s was once not enough).
    let instance = shm_bridge::Instance::new(&t.instance).expect("valid name");
    let start = std::time::Instant::now();
    loop {
        instance.remove().expect("cleanup");
        if instance.leftover_files().is_empty() || start.elapsed() > Duration::from_secs(20) {
            break;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    t.assert_no_shm_left();
}
