//! The simulated master arm driven by the SMC surgeon (eq. 17, derived), with force
//! feedback through J_m^T.
//!
//! Prediction from the derived eq. 17: the master's sliding variable obeys
//! `M S' + C S = -xi sw(S) + w`, with `w = J_m^T F` the feedback torque. For a held
//! desired pose and a constant force, at rest (`C = 0`):
//! - `sw = sat` with boundary `D`: if `|w_i| < xi`, `S_i -> D w_i / xi`, and since
//!   `S = e' + K e`, `e_i -> D w_i / (xi K_i)`;
//! - `sw = sgn`: if `|w_i| < xi`, `S -> 0` and `e -> 0` (up to chattering);
//! - if `|w_i| > xi`, `S_i` leaves the boundary layer and `e_i` keeps growing.

use plant_sim::{Kinematics, MasterArm, Surgeon, SurgeonGains};
use rt_core::{MasterSample, Switching, TwoLinkArm, Vector};

/// A 500 Hz tick (4 RK4 sub-steps each) keeps these debug-build tests fast.
const DT: f64 = 2e-3;
const ARM: TwoLinkArm = TwoLinkArm::PAPER;
const BOUNDARY: f64 = 0.5;

fn gains(switching: Switching) -> SurgeonGains<2> {
    SurgeonGains {
        switching,
        ..SurgeonGains::DEFAULT
    }
}

fn sine(t: f64) -> MasterSample<2> {
    MasterSample {
        q: Vector::<2>::repeat(0.5 * t.sin()),
        qd: Vector::<2>::repeat(0.5 * t.cos()),
        qdd: Vector::<2>::repeat(-0.5 * t.sin()),
    }
}

const Q_HOLD: Vector<2> = Vector::<2>::new(0.3, 0.6);

fn hold(_t: f64) -> MasterSample<2> {
    MasterSample::at_rest(Q_HOLD)
}

/// The master under test: 2 RK4 sub-steps of 1 ms per 2 ms tick (the dynamics here are
/// below 5 Hz, so this is well resolved; it halves the debug-build test time).
fn new_master<T: Fn(f64) -> MasterSample<2>>(
    surgeon: Surgeon<T, 2>,
    q0: Vector<2>,
) -> MasterArm<TwoLinkArm, T, 2, 2> {
    MasterArm::new(ARM, surgeon, q0)
        .expect("valid")
        .with_substeps(2)
        .expect("in range")
}

/// Runs the master for `t_end_s` with a constant feedback force and calls `each` with
/// (t at the end of the step, sample, e, S).
fn run<T: Fn(f64) -> MasterSample<2>>(
    master: &mut MasterArm<TwoLinkArm, T, 2, 2>,
    force: Vector<2>,
    t_end_s: f64,
    mut each: impl FnMut(f64, &MasterSample<2>, Vector<2>, Vector<2>),
) {
    let steps = (t_end_s / DT).round() as usize;
    for k in 0..steps {
        let t = k as f64 * DT;
        let sample = master.step(t, DT, &force).expect("finite");
        let out = master.surgeon_output();
        each(t + DT, &sample, out.e, out.s);
    }
}

#[test]
fn tracks_the_desired_sine_without_feedback() {
    for (switching, tol) in [
        (Switching::Saturation { boundary: BOUNDARY }, 1e-4),
        (Switching::Sign, 5e-4),
    ] {
        let surgeon = Surgeon::new(gains(switching), sine).expect("valid");
        let mut master = new_master(surgeon, Vector::<2>::zeros());
        let mut worst_late = 0.0f64;
        let mut worst_early = 0.0f64;
        run(&mut master, Vector::<2>::zeros(), 8.0, |t, sample, e, _| {
            // The returned sample is the state's; e is q - q_md at the step's end.
            assert!((sample.q - sine(t).q - e).norm() < 1e-12);
            if t > 6.0 {
                worst_late = worst_late.max(e.amax());
            } else {
                worst_early = worst_early.max(e.amax());
            }
        });
        // It starts at rest while q'_md(0) = 0.5 rad/s, so there is an initial error...
        assert!(
            worst_early > 1e-3,
            "{switching:?}: no initial error? {worst_early}"
        );
        // ...that the surgeon removes.
        assert!(
            worst_late < tol,
            "{switching:?}: tracking error {worst_late} rad after 6 s"
        );
    }
}

#[test]
fn the_returned_acceleration_is_the_derivative_of_the_returned_velocity() {
    let surgeon =
        Surgeon::new(gains(Switching::Saturation { boundary: BOUNDARY }), sine).expect("valid");
    let mut master = new_master(surgeon, Vector::<2>::zeros());
    let mut samples = Vec::new();
    run(
        &mut master,
        Vector::<2>::new(0.0, -2.0),
        3.0,
        |_, s, _, _| samples.push(*s),
    );
    for w in samples.windows(3).skip(100) {
        let fd = (w[2].qd - w[0].qd) / (2.0 * DT);
        assert!(
            (fd - w[1].qdd).norm() < 2e-3 * (1.0 + w[1].qdd.norm()),
            "{fd} vs {}",
            w[1].qdd
        );
    }
}

/// The steady deviation the derived eq. 17 predicts for the boundary layer: the fixed
/// point of `e = D J(q_hold + e)^T F / (xi K)`.
fn predicted_hold_deviation(force: &Vector<2>, g: &SurgeonGains<2>) -> Vector<2> {
    let mut e = Vector::<2>::zeros();
    for _ in 0..50 {
        let w = ARM.joint_torque(&(Q_HOLD + e), force);
        e = (w * BOUNDARY / g.xi_nm).component_div(&g.k_per_s);
    }
    e
}

#[test]
fn a_feedback_force_below_xi_gives_the_predicted_small_deviation() {
    let force = Vector::<2>::new(0.0, -5.0); // tissue pushing the tip down: |J^T F| ~ 5 N m < xi = 10
    let w = ARM.joint_torque(&Q_HOLD, &force);
    assert!(w.amax() < 0.6 * SurgeonGains::<2>::DEFAULT.xi_nm, "{w}");

    // Boundary layer: e -> D w / (xi K), to well under 1 %.
    let g = gains(Switching::Saturation { boundary: BOUNDARY });
    let surgeon = Surgeon::new(g, hold).expect("valid");
    let mut master = new_master(surgeon, Q_HOLD);
    let (mut e_end, mut s_end) = (Vector::<2>::zeros(), Vector::<2>::zeros());
    run(&mut master, force, 8.0, |_, _, e, s| {
        e_end = e;
        s_end = s;
        assert!(s.amax() <= BOUNDARY, "left the boundary layer: S = {s}");
    });
    let predicted = predicted_hold_deviation(&force, &g);
    assert!(predicted.amax() > 0.01, "a visible deviation: {predicted}");
    for i in 0..2 {
        assert!(
            (e_end[i] / predicted[i] - 1.0).abs() < 2e-3,
            "joint {i}: e = {}, predicted {}",
            e_end[i],
            predicted[i]
        );
    }
    // The master yields in the direction the tissue pushes (down: q1 decreases).
    assert!(e_end[0] < 0.0);
    assert!(master.state().qd.norm() < 1e-6, "settled");

    // Sign switching (the paper's analysis): the same force is rejected completely.
    let surgeon = Surgeon::new(gains(Switching::Sign), hold).expect("valid");
    let mut master = new_master(surgeon, Q_HOLD);
    let mut worst = 0.0f64;
    run(&mut master, force, 3.0, |t, _, e, _| {
        if t > 1.0 {
            worst = worst.max(e.amax());
        }
    });
    // Chattering (it scales with the sub-step), 50 times below the boundary-layer value.
    assert!(
        worst < 5e-4,
        "sgn surgeon deviates {worst} rad (boundary layer: {predicted})"
    );
}

#[test]
fn a_feedback_torque_above_xi_pushes_the_master_away() {
    // 20 N down: |w_1| ~ 20 N m > xi on joint 1, |w_2| ~ 7 N m < xi on joint 2.
    let force = Vector::<2>::new(0.0, -20.0);
    let w = ARM.joint_torque(&Q_HOLD, &force);
    let xi = SurgeonGains::<2>::DEFAULT.xi_nm;
    assert!(w[0].abs() > 1.5 * xi && w[1].abs() < 0.8 * xi, "{w}");
    for switching in [
        Switching::Saturation { boundary: BOUNDARY },
        Switching::Sign,
    ] {
        let surgeon = Surgeon::new(gains(switching), hold).expect("valid");
        let mut master = new_master(surgeon, Q_HOLD);
        let mut e_at = Vec::new();
        let mut s2_max = 0.0f64;
        run(&mut master, force, 3.0, |t, _, e, s| {
            if ((t / 0.5).round() - t / 0.5).abs() < 1e-9 {
                e_at.push((e, s));
            }
            s2_max = s2_max.max(s[1].abs());
        });
        // Joint 1 drifts: S_1 leaves the boundary layer for good and e_1 keeps growing,
        // far past the largest in-layer deviation D / K = 0.05 rad.
        let e1: Vec<f64> = e_at.iter().map(|(e, _)| e[0]).collect();
        assert!(
            e1.windows(2).all(|p| p[1] < p[0]),
            "{switching:?}: e_1 not growing: {e1:?}"
        );
        assert!(e1[e1.len() - 1] < -0.2, "{switching:?}: e_1 = {e1:?}");
        assert!(
            e_at[1..].iter().all(|(_, s)| s[0] < -BOUNDARY),
            "{switching:?}"
        );
        // Joint 2's torque is below xi: it stays in the layer.
        assert!(s2_max <= BOUNDARY, "{switching:?}: S_2 reached {s2_max}");
    }
}

#[test]
fn feedback_scale_sets_the_direction_and_zero_turns_it_off() {
    let force = Vector::<2>::new(0.0, -5.0);
    let tip_y_after = |k_f: f64| {
        let surgeon =
            Surgeon::new(gains(Switching::Saturation { boundary: BOUNDARY }), hold).expect("valid");
        let mut master = MasterArm::new(ARM, surgeon, Q_HOLD)
            .expect("valid")
            .with_feedback_scale(k_f)
            .expect("finite");
        run(&mut master, force, 1.5, |_, _, _, _| {});
        ARM.tip_position(&master.state().q)[1] - ARM.tip_position(&Q_HOLD)[1]
    };
    // k_f = 1: the tissue's push is felt: the surgeon's hand yields along it (down).
    assert!(tip_y_after(1.0) < -0.005);
    // k_f = -1 (eq. 1's printed sign with the slave's F_e): the hand is pulled up, into
    // where the tissue would be if it pushed from above, i.e. the opposite way.
    assert!(tip_y_after(-1.0) > 0.005);
    assert!(tip_y_after(0.0).abs() < 1e-12);
}

#[test]
fn the_same_inputs_give_the_same_trajectory() {
    let run_once = || {
        let surgeon = Surgeon::new(gains(Switching::Sign), sine).expect("valid");
        let mut master = MasterArm::new(ARM, surgeon, Vector::<2>::zeros())
            .expect("valid")
            .with_substeps(8)
            .expect("in range");
        let mut out = Vec::new();
        run(
            &mut master,
            Vector::<2>::new(1.0, -3.0),
            1.0,
            |_, s, _, _| {
                out.extend(
                    s.q.iter()
                        .chain(s.qd.iter())
                        .chain(s.qdd.iter())
                        .map(|x| x.to_bits()),
                );
            },
        );
        out
    };
    assert_eq!(run_once(), run_once());
}

#[test]
fn invalid_inputs_are_rejected_with_the_parameter_named() {
    let bad = SurgeonGains::<2> {
        k_per_s: Vector::<2>::new(10.0, 0.0),
        ..SurgeonGains::DEFAULT
    };
    let err = Surgeon::new(bad, hold).expect_err("K = 0").to_string();
    assert!(err.contains("k_per_s = 0"), "{err}");
    let surgeon = Surgeon::new(SurgeonGains::DEFAULT, hold).expect("valid");
    assert!(MasterArm::new(ARM, surgeon, Vector::<2>::new(f64::NAN, 0.0)).is_err());
    let master = MasterArm::new(ARM, surgeon, Q_HOLD).expect("valid");
    assert!(master.clone().with_substeps(0).is_err());
    assert!(master.clone().with_feedback_scale(f64::INFINITY).is_err());
    let mut m = master;
    let err = m
        .step(0.0, -1e-3, &Vector::<2>::zeros())
        .expect_err("negative dt")
        .to_string();
    assert!(err.contains("dt_s = -0.001"), "{err}");
    // A non-finite force makes the state non-finite: reported, and the state is kept.
    let before = m.state();
    assert!(m.step(0.0, 1e-3, &Vector::<2>::new(f64::NAN, 0.0)).is_err());
    assert_eq!(m.state(), before);
}
