//! Scenarios of URDF arms through `teleop sim`: `puma560-smc-dob` tracks within the
//! sliding mode's own chattering bound on every joint, and `[arm]`'s errors (and the
//! vectors of the wrong length for the arm) are refused naming the field.

mod common;

use std::path::Path;

use common::{scratch, teleop_exit_2, teleop_json, teleop_ok};

const PUMA: &str = include_str!("../scenarios/puma560-smc-dob.toml");

/// `PUMA` with `replace` replaced by `by`, written to `dir/name.toml`; its path.
fn edited(dir: &Path, name: &str, replace: &str, by: &str) -> String {
    assert!(
        PUMA.contains(replace),
        "test setup: `{replace}` not in the file"
    );
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(&path, PUMA.replacen(replace, by, 1)).expect("write the scenario");
    path.to_str().expect("utf-8").to_owned()
}

/// In sliding mode `|e| <= delta_i h / (M_ii lambda)` per joint
/// ([`common::puma560_chattering_bound_rad`]; the wrist's inertias are 1e-4 of the
/// shoulder's, so the bound is per joint). A law that does not slide (a wrong model term,
/// a switching gain too small to reach the surface) is far outside: one scalar gain of
/// 0.1 N m took 9 s to reach the surface on joint 1 (scenarios/puma560-smc-dob.toml).
#[test]
fn puma560_smc_dob_tracks_within_the_chattering_bound_on_every_joint() {
    let dir = scratch("puma-sim");
    let summary = teleop_json(&dir, &["sim", "--scenario", "puma560-smc-dob"]);
    assert_eq!(summary["completed"], true);
    assert_eq!(summary["arm"]["name"], "puma560");
    assert_eq!(summary["arm"]["joints"], 6);
    assert_eq!(summary["safety"]["safe_stop_ticks"], 0);
    common::assert_within_puma560_chattering_bound(&summary["tracking_max_rad"], "max |e|");
    assert_eq!(
        summary["tracking_rms_rad"].as_array().map(Vec::len),
        Some(6)
    );
}

#[test]
fn a_vector_of_the_wrong_length_names_the_field_and_the_arm_joint_count() {
    let dir = scratch("puma-lengths");
    for (name, replace, by, want) in [
        (
            "lambda",
            "lambda = [20.0, 20.0, 20.0, 20.0, 20.0, 20.0]",
            "lambda = [20.0, 20.0]",
            "controller.lambda: has 2 entries: exactly 6 are needed",
        ),
        (
            "amplitude",
            "amplitude_rad = [0.3, 0.2, 0.2, 0.4, 0.3, 0.5]",
            "amplitude_rad = [0.3, 0.2]",
            "master.trajectory.amplitude_rad: has 2 entries: exactly 6 are needed",
        ),
        (
            "disturbance",
            "amplitude_nm = [2.0, 2.0, 1.0, 0.05, 0.05, 0.02]",
            "amplitude_nm = [2.0, 2.0, 1.0]",
            "disturbance[0].amplitude_nm: has 3 entries: exactly 6 are needed",
        ),
        (
            "switching",
            "switching_gain = [1.0, 1.0, 0.2, 0.01, 0.01, 0.002]",
            "switching_gain = [1.0, 1.0]",
            "controller.switching_gain: has 2 entries: exactly 6 are needed",
        ),
        (
            "x",
            "x_inverse_inertia_s = 0.01",
            "x = [1.0, 0.0, 0.0, 1.0]",
            "controller.observer.x: has 4 entries: exactly 36 are needed",
        ),
        (
            "brake",
            "brake_damping_nm_s_per_rad = [120.0, 76.0, 14.5, 0.068, 0.026, 0.0016]",
            "",
            "safety.brake_damping_nm_s_per_rad: required for an arm of 6 joints",
        ),
        (
            "builtin",
            "builtin = \"puma560\"",
            "builtin = \"ur5\"",
            "arm.builtin: unknown arm \"ur5\": the built-in arms are paper-2link, puma560",
        ),
        (
            "paper-2link",
            "builtin = \"puma560\"",
            "builtin = \"paper-2link\"",
            "paper-2link has 2 moving joints",
        ),
        (
            "nominal",
            "[controller]",
            "[arm.nominal]\nm1_kg = 10.0\n\n[controller]",
            "arm.nominal: is the paper's two-link arm: not used with arm.builtin",
        ),
    ] {
        let path = edited(&dir, name, replace, by);
        let err = teleop_exit_2(&["sim", "--scenario", &path]);
        assert!(err.contains(want), "{name}: `{want}` missing from: {err}");
    }
}

#[test]
fn a_urdf_path_is_relative_to_the_scenario_file() {
    let dir = scratch("puma-urdf");
    let urdf = include_str!("../assets/arms/puma560.urdf");
    std::fs::write(dir.join("my_arm.urdf"), urdf).expect("write the URDF");
    let path = edited(
        &dir,
        "file",
        "builtin = \"puma560\"",
        "urdf = \"my_arm.urdf\"",
    );
    let out = teleop_ok(&["sim", "--scenario", &path, "--duration", "0.5"]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("joint 6"), "{text}");
    // The same file from another directory is still found; a missing one is named.
    let missing = edited(
        &dir,
        "missing",
        "builtin = \"puma560\"",
        "urdf = \"nope.urdf\"",
    );
    let err = teleop_exit_2(&["sim", "--scenario", &missing]);
    assert!(
        err.contains("arm.urdf") && err.contains("nope.urdf"),
        "{err}"
    );
}

#[test]
fn contact_and_the_surgeon_master_are_refused_for_a_urdf_arm() {
    for (flag, value, want) in [
        (
            "--contact",
            "wall",
            "--contact: the tissue models are written for the paper's planar 2-link arm",
        ),
        (
            "--master-mode",
            "surgeon",
            "--master-mode surgeon: the master arm is the paper's 2-link arm",
        ),
    ] {
        let err = teleop_exit_2(&["sim", "--scenario", "puma560-smc-dob", flag, value]);
        assert!(err.contains(want), "{flag}: `{want}` missing from: {err}");
        assert!(err.contains("puma560"), "{err}");
    }
}
