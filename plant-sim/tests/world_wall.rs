//! The stiff-damped wall: it never pulls, it is passive, and J^T F_e is what the arm feels.

use plant_sim::{Contact, Surface, TipState, Wall, WallLaw, Xoshiro256StarStar, contact_on_arm};
use rt_core::{TwoLinkArm, Vector};

#[path = "../../tests/common/text.rs"]
mod text;
use text::assert_error_names;

const LAWS: [WallLaw; 3] = [
    WallLaw::SOFT_TISSUE_KELVIN_VOIGT,
    WallLaw::SOFT_TISSUE_HUNT_CROSSLEY,
    // A linear Hunt-Crossley (n = 1) with heavy damping: the stickiest allowed.
    WallLaw::HuntCrossley {
        stiffness_n_per_m_pow_n: 800.0,
        exponent: 1.0,
        damping_s_per_m: 20.0,
    },
];

#[test]
fn never_pulls_and_has_no_tangential_force() {
    let n = Vector::<2>::new(1.0, 2.0).normalize();
    let surface = Surface::new(Vector::<2>::new(0.3, -0.2), n).expect("valid");
    let mut rng = Xoshiro256StarStar::seed_from_u64(3);
    for law in LAWS {
        let wall = Wall::new(surface, law).expect("valid");
        let mut pushed = 0;
        for _ in 0..20_000 {
            let p = surface.point_m()
                + Vector::<2>::new(rng.next_f64() - 0.5, rng.next_f64() - 0.5) * 0.1;
            let v = Vector::<2>::new(rng.standard_normal(), rng.standard_normal());
            let f = wall.force(&TipState { p_m: p, v_mps: v });
            let along = f.dot(&n);
            assert!(along >= 0.0, "{law:?} pulls: p = {p}, v = {v}, f = {f}");
            assert!((f - n * along).norm() < 1e-12, "tangential force {f}");
            if surface.penetration_m(&p) <= 0.0 {
                assert_eq!(f, Vector::<2>::zeros(), "force outside the tissue");
            }
            pushed += usize::from(along > 0.0);
        }
        assert!(
            pushed > 1000,
            "{law:?}: the wall hardly ever pushed ({pushed})"
        );
    }
}

/// A point mass falling on a horizontal wall under gravity, RK4.
/// Returns the total energy (kinetic + gravity + stored) every step and the apex
/// heights of the bounces.
fn bounce(
    law: WallLaw,
    mass_kg: f64,
    drop_m: f64,
    dt_s: f64,
    t_end_s: f64,
) -> (Vec<f64>, Vec<f64>) {
    let g = 9.81;
    let surface = Surface::new(Vector::<1>::zeros(), Vector::<1>::new(1.0)).expect("valid");
    let wall = Wall::new(surface, law).expect("valid");
    let accel = |y: f64, v: f64| {
        let f = wall.force(&TipState {
            p_m: Vector::<1>::new(y),
            v_mps: Vector::<1>::new(v),
        });
        f[0] / mass_kg - g
    };
    let energy = |y: f64, v: f64| 0.5 * mass_kg * v * v + mass_kg * g * y + law.stored_energy_j(-y);
    let (mut y, mut v) = (drop_m, 0.0);
    let mut energies = vec![energy(y, v)];
    let mut apexes = Vec::new();
    let steps = (t_end_s / dt_s) as usize;
    for _ in 0..steps {
        let v_before = v;
        let (k1y, k1v) = (v, accel(y, v));
        let (k2y, k2v) = (
            v + 0.5 * dt_s * k1v,
            accel(y + 0.5 * dt_s * k1y, v + 0.5 * dt_s * k1v),
        );
        let (k3y, k3v) = (
            v + 0.5 * dt_s * k2v,
            accel(y + 0.5 * dt_s * k2y, v + 0.5 * dt_s * k2v),
        );
        let (k4y, k4v) = (v + dt_s * k3v, accel(y + dt_s * k3y, v + dt_s * k3v));
        y += dt_s / 6.0 * (k1y + 2.0 * k2y + 2.0 * k3y + k4y);
        v += dt_s / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
        energies.push(energy(y, v));
        if v_before > 0.0 && v <= 0.0 && y > 0.0 {
            apexes.push(y);
        }
    }
    (energies, apexes)
}

#[test]
fn a_bouncing_mass_never_gains_energy() {
    // The defaults (soft tissue is heavily damped: these hardly bounce) and lightly
    // damped variants that do bounce.
    let light = [
        WallLaw::KelvinVoigt {
            stiffness_n_per_m: 500.0,
            damping_ns_per_m: 1.0,
        },
        WallLaw::HuntCrossley {
            stiffness_n_per_m_pow_n: 5000.0,
            exponent: 1.5,
            damping_s_per_m: 0.2,
        },
    ];
    for (law, bounces) in LAWS
        .iter()
        .map(|l| (*l, false))
        .chain(light.iter().map(|l| (*l, true)))
    {
        let (energies, apexes) = bounce(law, 0.2, 0.05, 1e-4, 3.0);
        let e0 = energies[0];
        let worst = energies
            .iter()
            .fold(f64::NEG_INFINITY, |a, &e| a.max(e - e0));
        // Energy never rises above its value at any earlier time, either.
        let mut max_rise = 0.0f64;
        let mut lowest = f64::INFINITY;
        for &e in &energies {
            lowest = lowest.min(e);
            max_rise = max_rise.max(e - lowest);
        }
        // RK4 error on a 0.1 ms step is far below 1e-7 J; a real energy source (a sign
        // error in the damper, a pulling clamp) would show up as orders of magnitude more.
        assert!(worst < 1e-7, "{law:?}: energy grew by {worst} J");
        assert!(
            max_rise < 1e-7,
            "{law:?}: energy rose by {max_rise} J after a dip"
        );
        let last = *energies.last().expect("ran");
        assert!(last < e0 - 1e-3, "{law:?}: no dissipation ({e0} -> {last})");
        if bounces {
            assert!(
                apexes.len() >= 2,
                "{law:?}: expected bounces, got {apexes:?}"
            );
            assert!(
                apexes[0] < 0.05,
                "{law:?}: first bounce higher than the drop"
            );
            for w in apexes.windows(2) {
                assert!(w[1] < w[0], "{law:?}: apex grew: {apexes:?}");
            }
        }
    }
}

#[test]
fn an_undamped_wall_conserves_energy_so_the_test_can_see_a_change() {
    // Control for the test above: with b = 0 the energy is conserved to integration
    // error, so the dissipation measured there is the damper's.
    let law = WallLaw::KelvinVoigt {
        stiffness_n_per_m: 500.0,
        damping_ns_per_m: 0.0,
    };
    let (energies, apexes) = bounce(law, 0.05, 0.02, 1e-4, 1.0);
    let e0 = energies[0];
    let spread = energies.iter().fold(0.0f64, |a, &e| a.max((e - e0).abs()));
    assert!(spread < 1e-7, "energy drifted by {spread} J");
    assert!(apexes.iter().all(|a| (a - 0.02).abs() < 1e-5), "{apexes:?}");
}

#[test]
fn arm_feels_the_transpose_of_the_jacobian_times_the_wall_force() {
    // Wall below the paper's arm: y = -0.5, normal +y. Tip pushed 1 cm in.
    let arm = TwoLinkArm::PAPER;
    let surface =
        Surface::new(Vector::<2>::new(0.0, -0.5), Vector::<2>::new(0.0, 1.0)).expect("valid");
    let wall = Wall::new(surface, WallLaw::SOFT_TISSUE_KELVIN_VOIGT).expect("valid");
    // q1 such that l1 s1 + l2 s12 = -0.51 with q2 = 0: s1 = -0.51 / 1.2.
    let q = Vector::<2>::new((-0.51f64 / 1.2).asin(), 0.0);
    let out = contact_on_arm(&arm, &wall, &q, &Vector::<2>::zeros());
    assert!(
        (out.force_n - Vector::<2>::new(0.0, 5.0)).norm() < 1e-9,
        "{}",
        out.force_n
    );
    // The wall pushes the tip up, so it pushes both joints in +q (counter-clockwise).
    let c = q[0].cos();
    assert!((out.joint_torque_nm - Vector::<2>::new(1.2 * c * 5.0, 0.5 * c * 5.0)).norm() < 1e-9);
    assert!(out.joint_torque_nm.iter().all(|t| *t > 0.0));
}

#[test]
fn invalid_laws_are_rejected_with_the_parameter_named() {
    let surface = Surface::new(Vector::<2>::zeros(), Vector::<2>::new(0.0, 1.0)).expect("valid");
    let bad = WallLaw::HuntCrossley {
        stiffness_n_per_m_pow_n: 1.0,
        exponent: 0.5,
        damping_s_per_m: 1.0,
    };
    assert_error_names(
        Wall::new(surface, bad),
        "exponent < 1",
        &["exponent = 0.5", ">= 1"],
    );
    let bad = WallLaw::KelvinVoigt {
        stiffness_n_per_m: 1.0,
        damping_ns_per_m: -2.0,
    };
    assert_error_names(Wall::new(surface, bad), "b < 0", &["damping_ns_per_m = -2"]);
}
