//! URDF arms end to end: the built-in paper arm is `TwoLinkArm`, a hand-built chain with
//! skewed axes matches its URDF, and `teleop arm` prints what it should, writes the JSON it
//! documents, and refuses bad URDF with exit code 2 and a message naming the element.

mod common;

use std::path::PathBuf;

use common::arm::builtin_arm;
use common::{stderr, teleop, teleop_exit_2};
use rt_core::{Dynamics, Joint, JointKind, Matrix, RigidBody, SerialChain, TwoLinkArm, Vector};
use teleop::arm::command::ArmReport;
use teleop::arm::{ArmSpec, from_urdf_str, load};

fn temp(tag: &str, ext: &str) -> PathBuf {
    std::env::temp_dir().join(format!("teleop-arm-{}-{tag}.{ext}", std::process::id()))
}

#[test]
fn the_paper_2link_urdf_is_two_link_arm_with_g_9_8() {
    // The same point-mass sums in another order: each side rounds O(10) products of size
    // <= 15 * 0.7 * 9.8 ~ 1e2, so they agree to a few hundred EPS of 1e2 (~1e-11 at most).
    let arm = load(&ArmSpec {
        arm: "paper-2link".into(),
        gravity_mps2: Some([0.0, 0.0, -9.8]),
        ..ArmSpec::default()
    })
    .expect("built-in");
    let chain = arm.to_chain::<2>().expect("two joints");
    let paper = TwoLinkArm::PAPER;
    let tol = 512.0 * f64::EPSILON * 1e2;
    for i in 0..200 {
        let t = i as f64 * 0.37;
        let q = Vector::<2>::new(t.sin() * 3.0, (1.3 * t).cos() * 3.0);
        let qd = Vector::<2>::new((0.7 * t).cos() * 4.0, t.sin() * -5.0);
        assert!((chain.inertia(&q) - paper.inertia(&q)).abs().max() < tol);
        assert!(
            (chain.coriolis(&q, &qd) - paper.coriolis(&q, &qd))
                .abs()
                .max()
                < tol
        );
        assert!((chain.gravity(&q) - paper.gravity(&q)).abs().max() < tol);
    }
}

#[test]
fn the_puma560_urdf_defaults_to_urdf_gravity_and_its_tip() {
    let arm = builtin_arm("puma560");
    assert_eq!(
        (arm.base_link.as_str(), arm.tip_link.as_str()),
        ("base_link", "tool0")
    );
    assert_eq!(arm.gravity_mps2, Vector::<3>::new(0.0, 0.0, -9.81));
    assert_eq!(
        arm.joint_names,
        ["joint1", "joint2", "joint3", "joint4", "joint5", "joint6"]
    );
    // A shorter chain of the same file: base to link3.
    let arm3 = load(&ArmSpec {
        arm: "puma560".into(),
        tip_link: Some("link3".into()),
        ..ArmSpec::default()
    })
    .expect("sub-chain");
    assert_eq!(arm3.dof(), 3);
}

const SKEWED: &str = r#"<?xml version="1.0"?>
<robot name="skewed">
  <link name="world"/>
  <joint name="mount" type="fixed"><parent link="world"/><child link="base"/>
    <origin xyz="0 0 0.5" rpy="0 0 0.3"/></joint>
  <link name="base"/>
  <joint name="j1" type="continuous"><parent link="base"/><child link="l1"/>
    <origin xyz="0.1 -0.2 0.05" rpy="0.4 -0.3 1.1"/><axis xyz="0.3 -0.5 0.8"/></joint>
  <link name="l1"><inertial><origin xyz="0.05 0.1 -0.02" rpy="0.7 0.2 -0.4"/><mass value="2.5"/>
    <inertia ixx="0.03" ixy="0.002" ixz="-0.001" iyy="0.04" iyz="0.003" izz="0.05"/></inertial></link>
  <joint name="j2" type="prismatic"><parent link="l1"/><child link="l2"/>
    <origin xyz="0.3 0 0.1" rpy="-0.2 0.5 0"/><axis xyz="0 2 1"/>
    <limit lower="0" upper="0.3" effort="10" velocity="1"/></joint>
  <link name="l2"><inertial><origin xyz="0 0 0.1"/><mass value="1.2"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.015"/></inertial></link>
</robot>"#;

#[test]
fn origins_axes_and_inertial_frames_are_read_as_urdf_defines_them() {
    // The same arm built by hand from the URDF conventions (R = Rz Ry Rx, inertia
    // rotated by the inertial rpy, the fixed mount composed into j1's origin).
    let arm = from_urdf_str(SKEWED, "skewed", &ArmSpec::default()).expect("valid");
    assert_eq!(arm.base_link, "world");
    let chain = arm.to_chain::<2>().expect("two joints");
    let r = rt_core::rotation_from_rpy;
    let mount_r = r([0.0, 0.0, 0.3]);
    let j1 = Joint {
        kind: JointKind::Revolute,
        origin_rotation: mount_r * r([0.4, -0.3, 1.1]),
        origin_translation_m: Vector::<3>::new(0.0, 0.0, 0.5)
            + mount_r * Vector::<3>::new(0.1, -0.2, 0.05),
        axis: Vector::<3>::new(0.3, -0.5, 0.8).normalize(),
    };
    let j2 = Joint::from_urdf_origin(
        JointKind::Prismatic,
        [0.3, 0.0, 0.1],
        [-0.2, 0.5, 0.0],
        [0.0, 2.0, 1.0],
    );
    let i1 = Matrix::<3>::new(0.03, 0.002, -0.001, 0.002, 0.04, 0.003, -0.001, 0.003, 0.05);
    let ri = r([0.7, 0.2, -0.4]);
    let by_hand = SerialChain::new(
        [j1, j2],
        [
            RigidBody::new(
                2.5,
                Vector::<3>::new(0.05, 0.1, -0.02),
                ri * i1 * ri.transpose(),
            ),
            RigidBody::new(
                1.2,
                Vector::<3>::new(0.0, 0.0, 0.1),
                Matrix::<3>::from_diagonal(&Vector::<3>::new(0.01, 0.02, 0.015)),
            ),
        ],
        Vector::<3>::new(0.0, 0.0, -9.81),
    )
    .expect("valid");
    for k in 0..20 {
        let t = k as f64 * 0.41;
        let q = Vector::<2>::new(3.0 * t.sin(), 0.2 * t.cos());
        let qd = Vector::<2>::new(2.0 * t.cos(), -0.5 * t.sin());
        let qdd = Vector::<2>::new(1.0, -2.0);
        // Identical arithmetic once the inputs are equal: exact agreement expected, 1e-13
        // allows for the mount being composed in a different order.
        assert!(
            (chain.inverse_dynamics(&q, &qd, &qdd) - by_hand.inverse_dynamics(&q, &qd, &qdd))
                .abs()
                .max()
                < 1e-13
        );
        assert!((chain.inertia(&q) - by_hand.inertia(&q)).abs().max() < 1e-13);
    }
}

#[test]
fn teleop_arm_prints_the_terms_and_writes_the_documented_json() {
    let json = temp("report", "json");
    let out = teleop(&[
        "arm",
        "--arm",
        "puma560",
        "--q",
        "0,0.5,-0.3,0,0.2,0",
        "--qd",
        "0.1,-0.2,0.3,0,0,0.5",
        "--qdd",
        "1,0,0,0,-1,0",
        "--json",
        json.to_str().expect("utf-8"),
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let stdout = String::from_utf8_lossy(&out.stdout);
    for label in ["M =", "C =", "C qd", "G ", "tau_id"] {
        assert!(stdout.contains(label), "no {label} in\n{stdout}");
    }
    let text = std::fs::read_to_string(&json).expect("written");
    std::fs::remove_file(&json).expect("cleanup");
    let value: serde_json::Value = serde_json::from_str(&text).expect("JSON");
    for key in ["M", "C", "C_qd", "G", "tau_id"] {
        assert!(value.get(key).is_some(), "no key {key}");
    }
    let report: ArmReport = serde_json::from_str(&text).expect("the typed report reads back");
    assert_eq!(report.m.len(), 6);
    assert!(report.m.iter().all(|row| row.len() == 6));
    // The printed terms are consistent: tau_id = M qdd + C qd + G, to rounding.
    for i in 0..6 {
        let m_qdd: f64 = (0..6).map(|j| report.m[i][j] * report.qdd[j]).sum();
        let c_qd: f64 = (0..6).map(|j| report.c[i][j] * report.qd[j]).sum();
        assert!((c_qd - report.c_qd[i]).abs() < 1e-12);
        assert!((m_qdd + c_qd + report.g[i] - report.tau_id[i]).abs() < 1e-12 * 40.0);
    }
}

#[test]
fn teleop_arm_refuses_a_state_of_the_wrong_length() {
    let state = |q| {
        [
            "arm",
            "--arm",
            "paper-2link",
            "--q",
            q,
            "--qd",
            "0,0",
            "--qdd",
            "0,0",
        ]
    };
    let err = teleop_exit_2(&state("0,0,0"));
    assert!(
        err.contains("--q has 3 values: the arm paper-2link has 2 moving joints"),
        "{err}"
    );
    let err = teleop_exit_2(&[&state("0,0")[..], &["--gravity", "0,-9.8"]].concat());
    assert!(err.contains("--gravity has 2 values"), "{err}");
}

/// `teleop arm` on SKEWED with `replace` replaced by `by`: (exit code, stderr).
fn bad_urdf(tag: &str, replace: &str, by: &str, extra: &[&str]) -> (Option<i32>, String) {
    assert!(SKEWED.contains(replace), "test setup: `{replace}`");
    let path = temp(tag, "urdf");
    std::fs::write(&path, SKEWED.replacen(replace, by, 1)).expect("temp dir is writable");
    let p = path.to_str().expect("utf-8").to_string();
    let mut args = vec![
        "arm", "--arm", &p, "--q", "0,0", "--qd", "0,0", "--qdd", "0,0",
    ];
    args.extend_from_slice(extra);
    let out = teleop(&args);
    std::fs::remove_file(&path).expect("cleanup");
    (out.status.code(), stderr(&out))
}

/// (tag, text to replace in SKEWED, replacement, extra arguments, expected in stderr).
type BadCase = (
    &'static str,
    &'static str,
    &'static str,
    &'static [&'static str],
    &'static [&'static str],
);

#[test]
fn bad_urdf_is_refused_naming_the_element() {
    let cases: [BadCase; 11] = [
        (
            "xml",
            "</robot>",
            "</robt>",
            &[],
            &["not well-formed XML", "robt"],
        ),
        (
            "no-inertial",
            r#"<link name="l2"><inertial><origin xyz="0 0 0.1"/><mass value="1.2"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.015"/></inertial></link>"#,
            r#"<link name="l2"/>"#,
            &[],
            &["<link name=\"l2\">", "missing <inertial>", "joint \"j2\""],
        ),
        (
            "mass",
            r#"<mass value="1.2"/>"#,
            r#"<mass value="-1.2"/>"#,
            &[],
            &["<mass>", "mass -1.2 kg"],
        ),
        (
            "inertia",
            r#"ixx="0.01" ixy="0" ixz="0" iyy="0.02""#,
            r#"ixx="0.01" ixy="0.5" ixz="0" iyy="0.02""#,
            &[],
            &["<inertia>", "not positive definite"],
        ),
        (
            "unknown-type",
            r#"type="prismatic""#,
            r#"type="slider""#,
            &[],
            &["<joint name=\"j2\">", "unknown joint type \"slider\""],
        ),
        (
            "floating",
            r#"type="prismatic""#,
            r#"type="floating""#,
            &[],
            &["<joint name=\"j2\">", "floating is not supported"],
        ),
        (
            "planar",
            r#"type="prismatic""#,
            r#"type="planar""#,
            &[],
            &["<joint name=\"j2\">", "planar is not supported"],
        ),
        (
            "mimic",
            r#"<axis xyz="0 2 1"/>"#,
            r#"<axis xyz="0 2 1"/><mimic joint="j1" multiplier="2"/>"#,
            &[],
            &["<joint name=\"j2\">", "mimic joint (of \"j1\")"],
        ),
        (
            "zero-axis",
            r#"<axis xyz="0 2 1"/>"#,
            r#"<axis xyz="0 0 0"/>"#,
            &[],
            &[
                "<joint name=\"j2\">",
                "the axis is not a unit vector",
                "non-zero",
            ],
        ),
        (
            "duplicate-link",
            r#"<link name="world"/>"#,
            r#"<link name="world"/><link name="world"/>"#,
            &[],
            &["<link name=\"world\">", "link names must be unique"],
        ),
        (
            "no-path",
            "</robot>",
            "</robot>",
            &["--base-link", "l2", "--tip-link", "l1"],
            &[
                "no path from base link \"l2\" to tip link \"l1\"",
                "not an ancestor",
            ],
        ),
    ];
    for (tag, replace, by, extra, expect) in cases {
        let (code, err) = bad_urdf(tag, replace, by, extra);
        assert_eq!(code, Some(2), "{tag}: exit code, stderr: {err}");
        for e in expect {
            assert!(err.contains(e), "{tag}: `{e}` not in: {err}");
        }
        // The file and a line:column are named (the XML error carries its own position).
        assert!(err.contains(".urdf:"), "{tag}: no FILE: in {err}");
    }
}

#[test]
fn an_unknown_arm_names_the_built_ins() {
    let out = teleop(&[
        "arm",
        "--arm",
        "/no/such/arm.urdf",
        "--q",
        "0",
        "--qd",
        "0",
        "--qdd",
        "0",
    ]);
    assert_eq!(out.status.code(), Some(2));
    let err = stderr(&out);
    assert!(
        err.contains("not a built-in arm (paper-2link, puma560)"),
        "{err}"
    );
}
