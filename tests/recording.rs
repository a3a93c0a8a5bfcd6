//! `teleop run --record FILE` and `teleop replay FILE`: recordings of real runs replay
//! bit for bit (the default run; a surgeon master against a wall; a controller stopped
//! for 300 ms; 4 kHz), a what-if replay diverges at the first tick its change acts on,
//! a damaged recording replays its prefix and names the byte where reading stopped, and
//! an independent reader (examples/read_recording.py, standard-library Python, written
//! from docs/recording.md) reads what the controller wrote.

mod run_support;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::Duration;

use run_support::{BIN, TestRun, finish, read_json, wait_for_children};
use serde_json::Value;
use teleop::recording::{Entry, Recording, read};

/// Runs `teleop run --record` with `extra` arguments; returns the recording's path, the
/// run's exit code and its stderr.
fn recorded_run(t: &TestRun, extra: &[&str]) -> (PathBuf, Option<i32>, String) {
    let rec = t.path("run.rec");
    let child = t
        .command(extra)
        .arg("--record")
        .arg(&rec)
        .spawn()
        .expect("spawn");
    let (out, _, stderr) = finish(child);
    (rec, out.status.code(), stderr)
}

fn replay(rec: &Path, extra: &[&str], json: &Path) -> Output {
    Command::new(BIN)
        .arg("replay")
        .arg(rec)
        .arg("--json")
        .arg(json)
        .args(extra)
        .output()
        .expect("teleop replay ran")
}

fn text(out: &Output) -> String {
    format!(
        "{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    )
}

fn steps(rec: &Recording<2>) -> Vec<(u64, u8, [f64; 2])> {
    rec.entries
        .iter()
        .filter_map(|e| match *e {
            Entry::Step {
                k, publish, tau, ..
            } => Some((k, publish, tau)),
            _ => None,
        })
        .collect()
}

/// The replay of `rec` is identical, over a complete recording of every cycle the
/// controller ran; the standard-library Python reader reads the same records.
fn assert_replays_identically(t: &TestRun, rec: &Path, run_stderr: &str) {
    let json = t.path("replay.json");
    let out = replay(rec, &[], &json);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}\nrun:\n{run_stderr}",
        text(&out)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.starts_with("identical: "), "{stdout}");
    let report = read_json(&json);
    assert_eq!(report["identical"], Value::Bool(true), "{report}");
    assert_eq!(report["first_divergence"], Value::Null, "{report}");
    assert_eq!(report["first_divergence_tick"], Value::Null, "{report}");
    assert_eq!(report["complete"], Value::Bool(true), "{report}");

    let recording: Recording<2> = read(rec).expect("readable");
    let end = recording.end.expect("an end record");
    assert_eq!(end.lost, 0);
    // Every step the controller recorded was replayed; one per cycle it ran, but for a
    // last cycle that failed before its step.
    assert_eq!(report["ticks"], end.steps, "{report}");
    assert_eq!(steps(&recording).len() as u64, end.steps);
    let ctl = read_json(&t.path("out").join("controller.json"));
    let cycles = ctl["executor"]["cycles"].as_u64().expect("executor cycles");
    assert!(
        cycles == end.steps || cycles == end.steps + 1,
        "{} steps, {}",
        end.steps,
        ctl["executor"]
    );

    // The independent reader agrees on every count.
    let py = Command::new("python3")
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/read_recording.py"))
        .arg(rec)
        .arg("--json")
        .output()
        .expect("python3 ran");
    assert!(py.status.success(), "{}", text(&py));
    let summary: Value = serde_json::from_slice(&py.stdout).expect("JSON");
    assert_eq!(summary["complete"], Value::Bool(true), "{summary}");
    let count = |kind: &str| {
        recording
            .entries
            .iter()
            .filter(|e| {
                matches!(
                    (kind, e),
                    ("master", Entry::Master { .. })
                        | ("state", Entry::State { .. })
                        | ("step", Entry::Step { .. })
                        | ("event", Entry::Event { .. })
                )
            })
            .count() as u64
    };
    for kind in ["master", "state", "step", "event"] {
        assert_eq!(
            summary["counts"][kind].as_u64().unwrap_or(0),
            count(kind),
            "{kind}: {summary}"
        );
    }
}

#[test]
fn a_default_run_recorded_replays_bit_for_bit() {
    let t = TestRun::new("rec-default");
    let (rec, code, stderr) = recorded_run(&t, &[]);
    assert_eq!(code, Some(0), "{stderr}");
    assert_replays_identically(&t, &rec, &stderr);
}

#[test]
fn a_surgeon_master_against_a_wall_replays_bit_for_bit() {
    let t = TestRun::new("rec-wall");
    let (rec, code, stderr) = recorded_run(
        &t,
        &[
            "--duration",
            "3",
            "--master-mode",
            "surgeon",
            "--contact",
            "wall",
        ],
    );
    assert_eq!(code, Some(0), "{stderr}");
    assert_replays_identically(&t, &rec, &stderr);
}

#[test]
fn a_4_khz_run_replays_bit_for_bit() {
    let t = TestRun::new("rec-4k");
    let (rec, code, stderr) = recorded_run(&t, &["--duration", "3", "--rate-hz", "4000"]);
    // At 4 kHz a loaded 2-core host may miss enough deadlines for the escalation to
    // safe-stop the run (exit 1, named in the verdict); the recording of what the
    // controller did must replay exactly either way. Anything else fails.
    assert!(
        code == Some(0) || (code == Some(1) && stderr.contains("deadline overruns escalated")),
        "{stderr}"
    );
    assert_replays_identically(&t, &rec, &stderr);
}

#[test]
fn a_controller_stopped_for_300_ms_replays_bit_for_bit() {
    let t = TestRun::new("rec-sigstop");
    let rec = t.path("run.rec");
    let child = t
        .command(&["--duration", "4"])
        .arg("--record")
        .arg(&rec)
        .spawn()
        .expect("spawn");
    let kids = wait_for_children(&child);
    let (controller, _) = kids
        .iter()
        .find(|(_, r)| r == "controller")
        .expect("controller");
    std::thread::sleep(Duration::from_millis(1800));
    // SAFETY: kill(2) on our grandchild, which is still running.
    assert_eq!(
        unsafe { libc::kill(*controller as libc::pid_t, libc::SIGSTOP) },
        0
    );
    std::thread::sleep(Duration::from_millis(300));
    assert_eq!(
        unsafe { libc::kill(*controller as libc::pid_t, libc::SIGCONT) },
        0
    );
    let (out, _, stderr) = finish(child);
    // Whatever the stall did to the run (the profile decides whether it is ridden out or
    // ends in a safe stop or the brake), the controller's inputs replay exactly.
    assert!(matches!(out.status.code(), Some(0 | 1)), "{stderr}");
    assert_replays_identically(&t, &rec, &stderr);
    let recording: Recording<2> = read(&rec).expect("readable");
    // The stall is in the recording: the cycle that ran when the controller resumed read
    // its inputs at least 250 ms after its tick (t0 + k P).
    let h = &recording.header;
    let latest = recording
        .entries
        .iter()
        .filter_map(|e| match *e {
            Entry::Master { k, now_ns, .. } | Entry::State { k, now_ns, .. } => {
                Some(now_ns - (h.t0_ns + k as i64 * h.period_ns))
            }
            _ => None,
        })
        .max()
        .expect("inputs recorded");
    assert!(
        latest >= 250_000_000,
        "inputs read at most {latest} ns after their tick; run:\n{stderr}"
    );
}

#[test]
fn a_what_if_replay_diverges_at_the_first_tick_its_change_acts_on_and_a_damaged_recording_names_its_byte()
 {
    let t = TestRun::new("rec-whatif");
    let (rec, code, stderr) = recorded_run(&t, &["--duration", "3"]);
    assert_eq!(code, Some(0), "{stderr}");
    let recording: Recording<2> = read(&rec).expect("readable");
    let steps = steps(&recording);
    // A per-joint torque limit on joint 1 at its 90th percentile: the controller clamps
    // nothing before the first recorded torque above it, and must clamp that one.
    let mut tau1: Vec<f64> = steps.iter().map(|s| s.2[0].abs()).collect();
    tau1.sort_by(f64::total_cmp);
    let limit = tau1[tau1.len() * 9 / 10];
    assert!(limit > 0.0);
    let first = steps
        .iter()
        .find(|s| s.2[0].abs() > limit)
        .expect("10 % of the torques are above the limit")
        .0;
    let json = t.path("what-if.json");
    let set = format!("controller.torque_limit_nm=[{limit:e}, 1e6]");
    let out = replay(&rec, &["--set", &set], &json);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out));
    let report = read_json(&json);
    assert_eq!(report["identical"], Value::Bool(false), "{report}");
    let d = &report["first_divergence"];
    assert_eq!(d["tick"], first, "{report}");
    assert_eq!(report["first_divergence_tick"], first, "{report}");
    assert_eq!(d["signal"], "tau_1", "{report}");

    // Cut inside a record half-way through: the prefix replays, exit 1, and the error
    // names the start of the cut record, where the Python reader also stops.
    let bytes = std::fs::read(&rec).expect("read");
    let cut = t.path("cut.rec");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).expect("write");
    let out = replay(&cut, &[], &t.path("cut.json"));
    assert_eq!(out.status.code(), Some(1), "{}", text(&out));
    let cut_rec: Recording<2> = read(&cut).expect("the header is whole");
    let damage = cut_rec.damage.clone().expect("damaged");
    assert!(damage.offset <= (bytes.len() / 2) as u64);
    assert!(damage.offset + 95 > (bytes.len() / 2) as u64, "{damage}");
    assert!(
        text(&out).contains(&format!("byte {}", damage.offset)),
        "{}",
        text(&out)
    );
    let cut_report = read_json(&t.path("cut.json"));
    assert_eq!(cut_report["identical"], Value::Bool(true), "{cut_report}");
    assert_eq!(cut_report["complete"], Value::Bool(false), "{cut_report}");
    let py = Command::new("python3")
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/read_recording.py"))
        .arg(&cut)
        .arg("--json")
        .output()
        .expect("python3 ran");
    let summary: Value = serde_json::from_slice(&py.stdout).expect("JSON");
    assert_eq!(summary["damage"][0], damage.offset, "{summary}");

    // A flipped bit in the middle: caught by that record's CRC.
    let mut flipped = bytes.clone();
    let at = bytes.len() / 3;
    flipped[at] ^= 0x04;
    let bad = t.path("flipped.rec");
    std::fs::write(&bad, &flipped).expect("write");
    let out = replay(&bad, &[], &t.path("flipped.json"));
    assert_eq!(out.status.code(), Some(1), "{}", text(&out));
    let bad_rec: Recording<2> = read(&bad).expect("the header is whole");
    let damage = bad_rec.damage.expect("damaged");
    assert!(
        damage.offset <= at as u64 && damage.offset + 95 > at as u64,
        "{damage}"
    );
}
