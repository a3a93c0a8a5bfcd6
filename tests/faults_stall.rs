//! Stalled processes (SIGSTOP, then SIGCONT): a master that stalls for 200 ms is held
//! and resumed by the controller without failing the run; a controller that stalls
//! beyond the plant's brake deadline makes the plant brake within `brake_after_periods`.
//! Every torque is finite and within its limit; nothing is left behind.

mod faults_support;
mod run_support;

use std::time::Duration;

use faults_support::{
    Csv, assert_no_panic, assert_torques_finite_and_limited, command, scenario_file,
};
use run_support::{TestRun, assert_gone, finish, read_json, wait_for_children};

/// `rt_core::pipeline::SlaveMode::code`.
const LIVE: f64 = 1.0;
const HOLDING: f64 = 2.0;

fn signal(pid: u32, sig: libc::c_int) {
    // SAFETY: kill(2) on our grandchild, which is still running.
    assert_eq!(unsafe { libc::kill(pid as libc::pid_t, sig) }, 0);
}

#[test]
fn a_master_stalled_for_200_ms_is_held_and_resumed_and_the_run_completes() {
    let t = TestRun::new("stall-master");
    let sc = scenario_file(&t, "");
    let child = command(&t, &sc, &["--duration", "4"])
        .spawn()
        .expect("spawn");
    let kids = wait_for_children(&child);
    let (master, _) = kids.iter().find(|(_, r)| r == "master").expect("master");
    // ~0.8 s into the run (1 s start-up margin); the stall shows at the controller T = 1 s
    // later, so Holding and the resume both fall inside the 4 s.
    std::thread::sleep(Duration::from_millis(1800));
    signal(*master, libc::SIGSTOP);
    std::thread::sleep(Duration::from_millis(200));
    signal(*master, libc::SIGCONT);
    let (out, _stdout, stderr) = finish(child);
    assert_eq!(out.status.code(), Some(0), "stderr:\n{stderr}");
    assert_no_panic(&stderr);
    assert_gone(&kids, &t.instance);
    t.assert_no_shm_left();
    let dir = t.path("out");
    assert_torques_finite_and_limited(&dir);

    let ctl = Csv::read(&dir.join("controller.csv"));
    let mode = ctl.column("mode");
    let k = ctl.column("k");
    let first_hold = mode.iter().position(|m| *m == HOLDING);
    let first_hold = first_hold.unwrap_or_else(|| panic!("never Holding; stderr:\n{stderr}"));
    // Held 50 ms (hold timeout) after the view reached the gap, i.e. at least
    // T + 50 ms = 1.05 s after the stall began (~0.8 s): not before 1.8 s.
    assert!(k[first_hold] >= 1800.0, "Holding at tick {}", k[first_hold]);
    // And back to Live before the end.
    assert_eq!(
        mode.last().copied(),
        Some(LIVE),
        "the run ended in mode {:?}",
        mode.last()
    );
    let report = read_json(&dir.join("controller.json"));
    assert_eq!(
        report["safety"]["safe_stop_ticks"], 0,
        "{}",
        report["safety"]
    );
}

#[test]
fn a_controller_stalled_beyond_the_brake_deadline_makes_the_plant_brake_in_time() {
    let t = TestRun::new("stall-ctl");
    let sc = scenario_file(&t, "[safety]\nbrake_after_periods = 20\n");
    let child = command(&t, &sc, &["--duration", "4"])
        .spawn()
        .expect("spawn");
    let kids = wait_for_children(&child);
    let (controller, _) = kids
        .iter()
        .find(|(_, r)| r == "controller")
        .expect("controller");
    std::thread::sleep(Duration::from_millis(1800));
    signal(*controller, libc::SIGSTOP);
    // Long enough for the plant's staleness limit (200 periods) to end the run.
    std::thread::sleep(Duration::from_millis(600));
    signal(*controller, libc::SIGCONT);
    let (out, _stdout, stderr) = finish(child);
    assert_eq!(out.status.code(), Some(1), "stderr:\n{stderr}");
    assert!(
        stderr.contains("the controller process is dead or stalled"),
        "stderr:\n{stderr}"
    );
    assert_no_panic(&stderr);
    assert_gone(&kids, &t.instance);
    t.assert_no_shm_left();
    let dir = t.path("out");
    let plant = read_json(&dir.join("plant.json"));
    let brake = &plant["brake"];
    let engaged = brake["engaged_at_tick"]
        .as_u64()
        .expect("the brake engaged");
    let last = brake["last_command_tick"].as_u64().expect("a last command");
    assert!(
        engaged > last && engaged - last <= 20,
        "brake at tick {engaged}, last command at {last}: {brake}"
    );
    assert_eq!(brake["cause"], "stale_command", "{brake}");
    // The plant's trace: from the brake on, the motor torque is off and the joints see
    // only the brake's viscous torque -B q' (B = [50, 10] N m s/rad, the default).
    let p = Csv::read(&dir.join("plant.csv"));
    let (k, brake_col) = (p.column("k"), p.column("brake"));
    let tau = [p.column("tau_1"), p.column("tau_2")];
    let qd = [p.column("qd_s_1"), p.column("qd_s_2")];
    let mut braked_rows = 0;
    for i in 0..k.len() {
        // Tick k - 1 is integrated in plant cycle k.
        if k[i] + 1.0 >= engaged as f64 {
            braked_rows += 1;
            assert_eq!(brake_col[i], 1.0, "brake column at tick {}", k[i]);
            for (j, b) in [50.0_f64, 10.0].iter().enumerate() {
                let want: f64 = -b * qd[j][i];
                assert!(
                    (tau[j][i] - want).abs() <= 1e-9 * want.abs().max(1.0),
                    "tick {}: tau_{} = {} but -B q' = {want}",
                    k[i],
                    j + 1,
                    tau[j][i]
                );
            }
        }
    }
    assert!(braked_rows > 0, "no braked tick in the trace");
    assert!(faults_support::assert_torques_in(&dir.join("plant.csv")) > 0);
}

#[test]
fn a_controller_stalled_past_its_overrun_limit_escalates_to_the_safe_stop() {
    let t = TestRun::new("stall-esc");
    let sc = scenario_file(&t, "[safety]\nbrake_after_periods = 20\n");
    // Staleness limit (and overrun burst limit) 100 periods: a 300 ms stall exceeds it.
    let child = command(
        &t,
        &sc,
        &["--duration", "4", "--stale-periods", "100", "--grace", "3"],
    )
    .spawn()
    .expect("spawn");
    let kids = wait_for_children(&child);
    let (controller, _) = kids
        .iter()
        .find(|(_, r)| r == "controller")
        .expect("controller");
    std::thread::sleep(Duration::from_millis(1800));
    signal(*controller, libc::SIGSTOP);
    std::thread::sleep(Duration::from_millis(300));
    signal(*controller, libc::SIGCONT);
    let (out, _stdout, stderr) = finish(child);
    assert_eq!(out.status.code(), Some(1), "stderr:\n{stderr}");
    assert_no_panic(&stderr);
    assert_gone(&kids, &t.instance);
    t.assert_no_shm_left();
    let dir = t.path("out");
    let c = read_json(&dir.join("controller.json"));
    assert!(
        c["escalation"].is_object(),
        "no escalation: {}",
        c["failure"]
    );
    assert!(
        c["failure"]
            .as_str()
            .is_some_and(|f| f.contains("deadline overruns escalated")),
        "{}",
        c["failure"]
    );
    // Its last published torque is the safe stop's (mode 5: safe stop, deadline overruns).
    let ctl = Csv::read(&dir.join("controller.csv"));
    assert_eq!(ctl.column("mode").last().copied(), Some(5.0));
    faults_support::assert_torques_in(&dir.join("controller.csv"));
    // And the plant braked.
    let plant = read_json(&dir.join("plant.json"));
    assert!(
        plant["brake"]["engaged_at_tick"].is_u64(),
        "{}",
        plant["brake"]
    );
}
