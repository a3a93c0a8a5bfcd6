//! `teleop sim --contact wall|needle --master-mode surgeon`: the tissue at the documented
//! site on the paper's trajectory (docs/world-models.md, "A site for the paper's
//! trajectory") is met, measured and fed back to the surgeon's master arm, with the
//! processes' timing (the feedback of tick `k` read by the master at `k + T_s`, held over
//! its tick, then seen by the controller `T_m` later). The default `teleop sim` (scripted
//! master, no contact) is unchanged: `tests/sim_golden.rs`.

use std::process::Command;

use teleop::scenario::{self, DelayOverride, Overrides, Scenario};
use teleop::sim::{self, ContactKind, MasterMode, WorldChoice};
use teleop::timing_replay::{Divergence, first_divergence};

const BIN: &str = env!("CARGO_BIN_EXE_teleop");

/// The delay of these tests, s: the slave follows the master 0.1 s late.
const DELAY_S: f64 = 0.1;

/// The default scenario until just past the trajectory's deepest point (t = 3 pi / 2 =
/// 4.71 s, plus the delay), under a constant delay.
fn scenario() -> Scenario {
    let o = Overrides {
        duration_s: Some(5.5),
        delay: Some(DelayOverride::ConstantS(DELAY_S)),
        ..Overrides::simulated()
    };
    scenario::load(sim::DEFAULT_SCENARIO, &o).expect("built-in")
}

fn world(master_mode: MasterMode, contact: ContactKind) -> WorldChoice {
    WorldChoice {
        master_mode,
        contact,
    }
}

#[test]
fn the_wall_is_met_with_its_documented_force_and_measured_as_it_is() {
    let sc = scenario();
    for mode in [MasterMode::Scripted, MasterMode::Surgeon] {
        let run = sim::run_in(&sc, world(mode, ContactKind::Wall), None, None).expect("starts");
        assert!(run.failure.is_none(), "{mode:?}: {:?}", run.failure);
        let (peak_e, peak_meas) = run.record.peak_force_n();
        // The wall (500 N/m, 5 N s/m) stands 1 cm before the deepest point: 5 N if the tip
        // gets there at rest. The surgeon yields to the feedback (less deep), tracking
        // errors of a few mm and the damping at the tip's approach speed (< 0.1 m/s,
        // < 0.5 N) add or take a few newtons: between 2 N and twice the documented 5 N. An
        // arm that fell through the wall would show hundreds.
        assert!(
            peak_e > 2.0 && peak_e < 10.0,
            "{mode:?}: peak |F_e| {peak_e}"
        );
        // The sensor: noise 0.01 N per axis (0.0075 N after its 200 Hz low-pass) and a lag
        // of 0.8 ms on a force that rises over a tenth of a second (about 0.02 N at 20
        // N/s): its peak within 0.1 N of the true one.
        assert!((peak_meas - peak_e).abs() < 0.1, "{peak_meas} vs {peak_e}");
    }
}

#[test]
fn the_needle_punctures_at_its_documented_force() {
    let sc = scenario();
    let run = sim::run_in(
        &sc,
        world(MasterMode::Surgeon, ContactKind::Needle),
        None,
        None,
    )
    .expect("starts");
    assert!(run.failure.is_none(), "{:?}", run.failure);
    let (peak_e, _) = run.record.peak_force_n();
    // The tissue resists elastically up to its puncture force, 2 N (at 1 cm, of the 1.5
    // cm the tip goes in), then only cuts (0.8 N) and rubs (0.5 N at 5 cm of shaft): the
    // peak is the puncture, short of it by no more than the last tick's rise.
    assert!(peak_e > 1.8 && peak_e < 2.5, "peak |F_e| {peak_e}");
}

/// The first difference between the runs without and with the wall, with `mode`, and the
/// wall run's first tick with a contact force.
fn wall_vs_free(mode: MasterMode) -> (Divergence, usize) {
    let sc = scenario();
    let free = sim::run_in(&sc, world(mode, ContactKind::None), None, None).expect("starts");
    let wall = sim::run_in(&sc, world(mode, ContactKind::Wall), None, None).expect("starts");
    let onset = wall.record.f_e_n[0]
        .iter()
        .zip(&wall.record.f_e_n[1])
        .position(|(x, y)| *x != 0.0 || *y != 0.0)
        .expect("the tip meets the wall");
    let d = first_divergence(&free.record, &wall.record).expect("diverges");
    (d, onset)
}

#[test]
fn a_wall_changes_nothing_before_the_tip_reaches_it() {
    // The scripted master feels nothing: the runs are identical up to the first state in
    // the wall. The tip enters it inside the RK4 stages of the tick before, and so the
    // state there differs (its velocity first), and the torque and `d` computed from it.
    let (d, onset) = wall_vs_free(MasterMode::Scripted);
    assert_eq!(d.tick, onset as u64, "{d:?}");
}

#[test]
fn the_measured_force_reaches_the_surgeons_arm_after_the_feedback_delay_and_the_hold() {
    // With a contact the sensor is read from tick 0 (noise, 0.01 N): its reading at tick 0
    // is forwarded by the controller at 0, read by the master at T_s, held over [T_s, T_s
    // + 1] so that sample T_s + 1 differs, which the controller reads T_m = T_s later:
    // long before the tip reaches the wall.
    let (d, onset) = wall_vs_free(MasterMode::Surgeon);
    let delay_ticks = (DELAY_S * 1e9) as i64 / scenario().run.period_ns;
    assert_eq!(d.tick as i64, 2 * delay_ticks + 1, "{d:?}");
    assert!(d.signal.starts_with("e_"), "{d:?}");
    assert!(onset > 4000, "contact at tick {onset}");
}

#[test]
fn teleop_sim_with_contact_and_the_surgeon_completes_and_reports_the_force() {
    let dir = std::env::temp_dir().join(format!("teleop-sim-contact-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    let json = dir.join("wall.json");
    let out = Command::new(BIN)
        .args(["sim", "--duration", "5.5", "--delay", "const:0.1"])
        .args(["--contact", "wall", "--master-mode", "surgeon", "--json"])
        .arg(&json)
        .output()
        .expect("teleop sim ran");
    let (stdout, stderr) = (
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr),
    );
    assert_eq!(out.status.code(), Some(0), "{stderr}");
    assert!(stdout.contains("contact (wall): peak |F_e|"), "{stdout}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).expect("json")).expect("valid");
    assert_eq!(summary["completed"], serde_json::Value::Bool(true));
    assert_eq!(summary["ticks"], 5500);
    // The flags' defaults are the default sim: no contact line, the same JSON.
    let plain = |extra: &[&str], name: &str| {
        let path = dir.join(name);
        let out = Command::new(BIN)
            .args(["sim", "--duration", "2", "--json"])
            .arg(&path)
            .args(extra)
            .output()
            .expect("teleop sim ran");
        assert!(out.status.success());
        assert!(!String::from_utf8_lossy(&out.stdout).contains("contact"));
        std::fs::read_to_string(&path).expect("json")
    };
    assert_eq!(
        plain(&[], "default.json"),
        plain(
            &["--contact", "none", "--master-mode", "scripted"],
            "explicit.json"
        )
    );
    std::fs::remove_dir_all(&dir).expect("cleaned up");
}
