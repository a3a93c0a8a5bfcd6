//! The needle-insertion model: puncture, cutting, depth-proportional friction, retraction.

use plant_sim::{Contact, NeedleInsertion, NeedleParams, NeedlePhase, Surface, TipState};
use rt_core::Vector;

#[path = "../../tests/common/text.rs"]
mod text;
use text::assert_error_names;

const P: NeedleParams = NeedleParams::SOFT_TISSUE;

/// Drives the tip along a depth profile (depth below the surface at y = 0, normal +y,
/// at `x_lateral`), committing every step like an integrator would. Returns
/// (depth, depth rate, axial force on the tip along +y, phase) per step.
fn drive(
    needle: &mut NeedleInsertion<2>,
    depth_of: impl Fn(f64) -> (f64, f64),
    lateral_of: impl Fn(f64) -> f64,
    dt_s: f64,
    t_end_s: f64,
) -> Vec<(f64, f64, Vector<2>, NeedlePhase<2>)> {
    let steps = (t_end_s / dt_s).round() as usize;
    (0..=steps)
        .map(|k| {
            let t = k as f64 * dt_s;
            let (d, dd) = depth_of(t);
            let tip = TipState {
                p_m: Vector::<2>::new(lateral_of(t), -d),
                v_mps: Vector::<2>::new(0.0, -dd),
            };
            let f = needle.force(&tip);
            needle.commit(&tip);
            (d, dd, f, needle.phase())
        })
        .collect()
}

fn needle() -> NeedleInsertion<2> {
    let surface = Surface::new(Vector::<2>::zeros(), Vector::<2>::new(0.0, 1.0)).expect("valid");
    NeedleInsertion::new(surface, P).expect("valid")
}

#[test]
fn insertion_then_retraction_at_constant_speed() {
    let speed = 0.01; // 10 mm/s, a typical insertion speed
    let depth_max = 0.05;
    let t_turn = 0.005 / speed + depth_max / speed; // start 5 mm above the surface
    let profile = |t: f64| {
        if t <= t_turn {
            (-0.005 + speed * t, speed)
        } else {
            (depth_max - speed * (t - t_turn), -speed)
        }
    };
    let mut n = needle();
    let trace = drive(&mut n, profile, |_| 0.0, 1e-3, 2.0 * t_turn);
    let axial: Vec<f64> = trace.iter().map(|s| s.2[1]).collect();
    assert!(
        trace.iter().all(|s| s.2[0] == 0.0),
        "no lateral force on a straight insertion"
    );

    // 1. Outside the tissue: nothing.
    for (s, f) in trace.iter().zip(&axial) {
        if s.0 <= 0.0 && matches!(s.3, NeedlePhase::Intact) {
            assert_eq!(*f, 0.0);
        }
    }
    // 2. Before puncture the force rises monotonically, is elastic, and reaches (but
    //    never exceeds) the puncture force.
    let k_puncture = trace
        .iter()
        .position(|s| matches!(s.3, NeedlePhase::Punctured { .. }))
        .expect("punctured");
    let pre: Vec<f64> = axial[..k_puncture]
        .iter()
        .copied()
        .filter(|f| *f > 0.0)
        .collect();
    assert!(pre.len() > 5, "a visible deformation phase");
    assert!(
        pre.windows(2).all(|w| w[1] > w[0]),
        "elastic force rises with depth"
    );
    for s in &trace[..k_puncture] {
        assert!((s.2[1] - P.elastic_force_n(s.0)).abs() < 1e-12);
    }
    let peak = pre.last().copied().expect("pre-puncture samples");
    assert!(
        peak <= P.puncture_force_n && peak > 0.95 * P.puncture_force_n,
        "peak = {peak}"
    );
    assert!((trace[k_puncture].0 - P.puncture_depth_m()).abs() <= speed * 1e-3 + 1e-12);

    // 3. At puncture the force drops: to cutting + friction at the puncture depth.
    let after = axial[k_puncture];
    let expect = P.cutting_force_n
        + trace[k_puncture].0 * (P.coulomb_friction_n_per_m + P.viscous_friction_ns_per_m2 * speed);
    assert!(
        (after - expect).abs() < 1e-9,
        "after puncture {after}, expected {expect}"
    );
    assert!(
        after < 0.6 * peak,
        "the force drops at puncture ({peak} -> {after})"
    );

    // 4. While inserting, the force grows with depth, linearly: cutting + d * friction.
    let k_turn = (t_turn / 1e-3).round() as usize;
    let slope = P.coulomb_friction_n_per_m + P.viscous_friction_ns_per_m2 * speed;
    for s in &trace[k_puncture + 1..k_turn] {
        assert!(
            (s.2[1] - (P.cutting_force_n + s.0 * slope)).abs() < 1e-9,
            "at depth {}",
            s.0
        );
    }
    assert!(
        axial[k_puncture + 1..k_turn]
            .windows(2)
            .all(|w| w[1] > w[0])
    );

    // 5. Retraction: the force is negative (friction pulls the tip back in), with no
    //    cutting, and shrinks in magnitude with the remaining depth.
    let retract: Vec<(f64, f64)> = trace[k_turn + 1..]
        .iter()
        .filter(|s| s.0 > 0.0)
        .map(|s| (s.0, s.2[1]))
        .collect();
    assert!(retract.len() > 40);
    for (d, f) in &retract {
        let friction_only = -d * slope;
        assert!(
            (f - friction_only).abs() < 1e-9,
            "at depth {d}: {f} vs {friction_only}"
        );
        assert!(*f < 0.0);
    }
    assert!(retract.windows(2).all(|w| w[1].1.abs() < w[0].1.abs()));
    // Out again: no force, the phase remembers the track.
    let last = trace.last().expect("ran");
    assert!(last.0 < 0.0 && last.2 == Vector::<2>::zeros());
    match last.3 {
        NeedlePhase::Punctured { max_depth_m, .. } => {
            assert!((max_depth_m - depth_max).abs() < 1e-9)
        }
        NeedlePhase::Intact => panic!("phase forgot the puncture"),
    }
}

#[test]
fn reinsertion_follows_the_cut_track_without_cutting_until_the_old_depth() {
    let mut n = needle();
    // In to 3 cm, out to 1 cm, back in to 4 cm.
    let legs = [(0.0, 0.03), (0.03, 0.01), (0.01, 0.04)];
    let speed = 0.01;
    let mut samples = Vec::new();
    for (leg, (from, to)) in legs.into_iter().enumerate() {
        let dir: f64 = if to > from { 1.0 } else { -1.0 };
        let steps = ((to - from) / (dir * speed * 1e-3)).round() as usize;
        for k in 1..=steps {
            let d = from + dir * speed * 1e-3 * k as f64;
            let tip = TipState {
                p_m: Vector::<2>::new(0.0, -d),
                v_mps: Vector::<2>::new(0.0, -dir * speed),
            };
            let f = n.force(&tip)[1];
            n.commit(&tip);
            samples.push((leg, d, f));
        }
    }
    let slope = P.coulomb_friction_n_per_m + P.viscous_friction_ns_per_m2 * speed;
    let mut saw_cut = false;
    for &(leg, d, f) in &samples {
        match leg {
            // Out from 3 cm to 1 cm: friction pulls, no cutting.
            1 => assert!((f + d * slope).abs() < 1e-9, "retraction at {d}: f = {f}"),
            2 if d < 0.03 - 1e-9 => {
                assert!(
                    (f - d * slope).abs() < 1e-9,
                    "re-insertion at {d}: no cutting expected, f = {f}"
                )
            }
            2 if d > 0.03 + 1e-9 => {
                assert!(
                    (f - (P.cutting_force_n + d * slope)).abs() < 1e-9,
                    "fresh tissue at {d}: f = {f}"
                );
                saw_cut = true;
            }
            _ => {}
        }
    }
    assert!(saw_cut);
}

#[test]
fn the_inserted_needle_resists_sideways_motion() {
    let mut n = needle();
    // Straight in to 2 cm, then slide 5 mm sideways (+x) at constant depth.
    let mut f_end = Vector::<2>::zeros();
    for k in 0..=2000 {
        let t = k as f64 * 1e-3;
        let (d, dd) = if t < 1.0 {
            (0.02 * t, 0.02)
        } else {
            (0.02, 0.0)
        };
        let x = if t < 1.0 { 0.0 } else { 0.005 * (t - 1.0) };
        let tip = TipState {
            p_m: Vector::<2>::new(x, -d),
            v_mps: Vector::<2>::new(if t < 1.0 { 0.0 } else { 0.005 }, -dd),
        };
        f_end = n.force(&tip);
        n.commit(&tip);
    }
    assert!(
        (f_end[0] + P.lateral_stiffness_n_per_m * 0.005).abs() < 1e-9,
        "lateral {}",
        f_end[0]
    );
    // At rest axially (inside the stick band): no cutting, no Coulomb push.
    assert!(f_end[1].abs() < 1e-12, "axial at rest {}", f_end[1]);
}

#[test]
fn force_is_pure_and_commit_moves_the_state() {
    let n0 = needle();
    let deep = TipState {
        p_m: Vector::<2>::new(0.0, -0.02),
        v_mps: Vector::<2>::new(0.0, -0.01),
    };
    // Evaluating a stage past the puncture depth does not puncture the committed state...
    let f = n0.force(&deep);
    assert!(
        f[1] < P.puncture_force_n,
        "the stage already sees the punctured force"
    );
    assert_eq!(n0.phase(), NeedlePhase::Intact);
    // ...committing it does.
    let mut n1 = n0;
    n1.commit(&deep);
    assert!(
        matches!(n1.phase(), NeedlePhase::Punctured { max_depth_m, .. } if max_depth_m == 0.02)
    );
    n1.reset();
    assert_eq!(n1.phase(), NeedlePhase::Intact);
}

#[test]
fn invalid_parameters_are_named() {
    let surface = Surface::new(Vector::<2>::zeros(), Vector::<2>::new(0.0, 1.0)).expect("valid");
    let bad = NeedleParams {
        stick_velocity_mps: 0.0,
        ..P
    };
    assert_error_names(
        NeedleInsertion::new(surface, bad),
        "zero stick band",
        &["stick_velocity_mps = 0", "> 0"],
    );
    let bad = NeedleParams {
        coulomb_friction_n_per_m: f64::INFINITY,
        ..P
    };
    assert!(NeedleInsertion::new(surface, bad).is_err());
}

#[test]
fn the_papers_master_trajectory_punctures_once_at_the_documented_site() {
    use plant_sim::Kinematics;
    use rt_core::TwoLinkArm;
    // docs/world-models.md: at the bottom of q = [0.5 sin t, 0.5 sin t] (t = 3 pi / 2)
    // the tip moves along n = J(q_b) [1, 1] / |.|; the surface 1.5 cm back along n.
    let arm = TwoLinkArm::PAPER;
    let q_b = Vector::<2>::repeat(-0.5);
    let n = (arm.jacobian(&q_b) * Vector::<2>::repeat(1.0)).normalize();
    let point = arm.tip_position(&q_b) + n * 0.015;
    assert!((n - Vector::<2>::new(0.714, 0.700)).amax() < 1e-3, "{n}");
    assert!(
        (point - Vector::<2>::new(0.895, -0.746)).amax() < 1e-3,
        "{point}"
    );
    let surface = Surface::new(point, n).expect("valid");
    let mut needle = NeedleInsertion::new(surface, P).expect("valid");
    let (mut peak, mut punctures, mut deepest, mut max_lateral) = (0.0f64, 0, 0.0f64, 0.0f64);
    let mut cut_in_second_cycle = false;
    let mut was_intact = true;
    for k in 0..=(4.0 * std::f64::consts::PI / 1e-3) as usize {
        let t = k as f64 * 1e-3;
        let q = Vector::<2>::repeat(0.5 * t.sin());
        let qd = Vector::<2>::repeat(0.5 * t.cos());
        let tip = TipState::of_arm(&arm, &q, &qd);
        let f = needle.force(&tip);
        needle.commit(&tip);
        peak = peak.max(f.dot(&n));
        max_lateral = max_lateral.max((f - n * f.dot(&n)).norm());
        deepest = deepest.max(surface.penetration_m(&tip.p_m));
        let intact = matches!(needle.phase(), NeedlePhase::Intact);
        if was_intact && !intact {
            punctures += 1;
        }
        was_intact = intact;
        // Second cycle: along the cut track, so no more than friction (< 0.3 N here).
        if t > 2.0 * std::f64::consts::PI && f.dot(&n) > 0.3 {
            cut_in_second_cycle = true;
        }
    }
    assert_eq!(punctures, 1);
    assert!((deepest - 0.015).abs() < 1e-6, "deepest {deepest}");
    assert!(
        peak <= P.puncture_force_n && peak > 0.98 * P.puncture_force_n,
        "peak {peak}"
    );
    assert!(
        max_lateral < 0.1,
        "lateral force {max_lateral} N: the path is along n"
    );
    assert!(!cut_in_second_cycle);
}
