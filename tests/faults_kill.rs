//! `kill -9` of each of the three processes mid-run: `teleop run` exits 1 naming the
//! killed process and its signal, the survivors stop (the arm is braked or held), every
//! torque in the traces is finite and within its limit, no process and no shared-memory
//! file of the run is left, and a new run under the *same* instance name right after
//! works without manual cleanup (iceoryx2's dead-node cleanup at start-up).

mod faults_support;
mod run_support;

use std::time::Duration;

use faults_support::{
    assert_torques_finite_and_limited, assert_torques_in, command, scenario_file,
};
use run_support::{TestRun, finish_clean, pid_of, read_json, signal, wait_for_children};

fn kill_mid_run_then_restart(role: &str) {
    let t = TestRun::new(&format!("kill-{role}"));
    let sc = scenario_file(&t, "");
    let child = command(&t, &sc, &["--duration", "4"])
        .spawn()
        .expect("spawn");
    let kids = wait_for_children(&child);
    // Mid-run: 1 s start-up margin plus about 1.8 s of ticks (of 4 s).
    std::thread::sleep(Duration::from_millis(2800));
    let pid = pid_of(&kids, role);
    signal(pid, libc::SIGKILL);
    let (_stdout, stderr) = finish_clean(&t, child, &kids, 1);
    assert!(
        stderr.contains(&format!("FAILED: the {role} process (pid {pid})")),
        "stderr:\n{stderr}"
    );
    assert!(
        stderr.contains("killed by signal 9 (SIGKILL)"),
        "stderr:\n{stderr}"
    );

    // The survivors' results: written (atomically) and saying why they stopped.
    let out_dir = t.path("out");
    for survivor in ["plant", "controller", "master"] {
        if survivor == role {
            continue;
        }
        let r = read_json(&out_dir.join(format!("{survivor}.json")));
        assert_eq!(r["role"], survivor);
    }
    // The survivors' CSVs are complete files.
    for file in ["controller", "plant"] {
        if file != role {
            assert!(assert_torques_in(&out_dir.join(format!("{file}.csv"))) > 0);
        }
    }
    if role == "controller" {
        // The controller's silence brakes the plant: its own watchdog, not the
        // supervisor's SIGTERM (which would be cause `shutdown`).
        let plant = read_json(&out_dir.join("plant.json"));
        assert!(
            plant["brake"]["engaged_at_tick"].is_u64(),
            "the plant braked: {plant}"
        );
        assert_eq!(plant["brake"]["cause"], "stale_command", "{plant}");
    }
    // Nothing recorded is lost: the joined trace covers the run up to the kill (about
    // 1.8 s = 1800 ticks; the killed process's rows come from its flushed .tmp, at
    // most 100 ms behind), with finite torques.
    let trace = std::fs::read_to_string(out_dir.join("trace.csv")).expect("trace written");
    let rows: Vec<&str> = trace.lines().skip(1).collect();
    assert!(rows.len() >= 1000, "{} trace rows", rows.len());
    for row in &rows {
        let f: Vec<&str> = row.split(',').collect();
        for tau in &f[5..7] {
            let v: f64 = tau.parse().expect("a number");
            assert!(v.is_finite(), "torque {v} in {row}");
        }
    }

    // Restart under the same instance name: no manual cleanup needed.
    let again = command(&t, &sc, &["--duration", "1"])
        .spawn()
        .expect("spawn");
    let kids = wait_for_children(&again);
    // The restarted run completes.
    finish_clean(&t, again, &kids, 0);
    assert_torques_finite_and_limited(&out_dir);
}

#[test]
fn kill_9_of_the_plant_fails_the_run_naming_it_and_a_restart_works() {
    kill_mid_run_then_restart("plant");
}

#[test]
fn kill_9_of_the_controller_brakes_the_plant_and_a_restart_works() {
    kill_mid_run_then_restart("controller");
}

#[test]
fn kill_9_of_the_master_fails_the_run_naming_it_and_a_restart_works() {
    kill_mid_run_then_restart("master");
}
