//! Forward kinematics and Jacobian of the paper's planar 2-link arm.

use plant_sim::{Kinematics, Xoshiro256StarStar};
use rt_core::{TwoLinkArm, Vector};

fn random_q(rng: &mut Xoshiro256StarStar) -> Vector<2> {
    Vector::<2>::new(
        (rng.next_f64() - 0.5) * 2.0 * std::f64::consts::PI,
        (rng.next_f64() - 0.5) * 2.0 * std::f64::consts::PI,
    )
}

#[test]
fn tip_position_at_known_configurations() {
    let arm = TwoLinkArm::PAPER;
    let cases = [
        ([0.0, 0.0], [1.2, 0.0]),
        ([std::f64::consts::FRAC_PI_2, 0.0], [0.0, 1.2]),
        ([0.0, std::f64::consts::FRAC_PI_2], [0.7, 0.5]),
        ([0.0, std::f64::consts::PI], [0.2, 0.0]),
        ([-std::f64::consts::FRAC_PI_2, 0.0], [0.0, -1.2]),
    ];
    for (q, p) in cases {
        let got = arm.tip_position(&Vector::<2>::from(q));
        assert!(
            (got - Vector::<2>::from(p)).norm() < 1e-12,
            "q = {q:?}: p = {got}"
        );
    }
}

#[test]
fn jacobian_matches_central_differences_of_the_tip_position() {
    let arm = TwoLinkArm {
        l1_m: 0.37,
        l2_m: 0.81,
        ..TwoLinkArm::PAPER
    };
    let mut rng = Xoshiro256StarStar::seed_from_u64(11);
    let h = 1e-6;
    for _ in 0..500 {
        let q = random_q(&mut rng);
        let j = arm.jacobian(&q);
        for col in 0..2 {
            let mut dq = Vector::<2>::zeros();
            dq[col] = h;
            let fd = (arm.tip_position(&(q + dq)) - arm.tip_position(&(q - dq))) / (2.0 * h);
            let err = (fd - j.column(col)).norm();
            assert!(
                err < 1e-8,
                "q = {q}, column {col}: J = {}, fd = {fd}",
                j.column(col)
            );
        }
    }
}

#[test]
fn joint_torque_does_the_same_work_as_the_tip_force() {
    // Virtual work: F . (J q') = (J^T F) . q' for every F and q'.
    let arm = TwoLinkArm::PAPER;
    let mut rng = Xoshiro256StarStar::seed_from_u64(12);
    for _ in 0..200 {
        let q = random_q(&mut rng);
        let qd = random_q(&mut rng);
        let f = random_q(&mut rng) * 10.0;
        let tip_power = f.dot(&arm.tip_velocity(&q, &qd));
        let joint_power = arm.joint_torque(&q, &f).dot(&qd);
        assert!((tip_power - joint_power).abs() < 1e-10);
    }
}

#[test]
fn tip_velocity_is_the_time_derivative_of_the_tip_position() {
    let arm = TwoLinkArm::PAPER;
    let q_of = |t: f64| Vector::<2>::new(0.5 * t.sin(), 0.5 * (2.0 * t).cos());
    let qd_of = |t: f64| Vector::<2>::new(0.5 * t.cos(), -(2.0 * t).sin());
    let h = 1e-6;
    for k in 0..50 {
        let t = 0.1 * f64::from(k);
        let fd = (arm.tip_position(&q_of(t + h)) - arm.tip_position(&q_of(t - h))) / (2.0 * h);
        assert!((fd - arm.tip_velocity(&q_of(t), &qd_of(t))).norm() < 1e-8);
    }
}
