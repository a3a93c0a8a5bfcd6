//! `SerialChain` against what must hold for any rigid serial arm: the paper's closed form
//! for two links, Properties 1 and 2, energy conservation, and inverse against forward
//! dynamics, on the PUMA 560 and on eight random revolute/prismatic chains with skewed axes and
//! full inertias.

mod common;

use common::{Rng, central_difference};
use rt_core::{
    Controller, Dynamics, Joint, JointKind, JointState, MasterSample, Matrix, RigidBody,
    SerialChain, SmcDob, SmcGains, Switching, TorqueLimit, TwoLinkArm, Vector,
};
use std::f64::consts::{FRAC_PI_2, PI};

const EPS: f64 = f64::EPSILON;

/// The PUMA 560 of Corke and Armstrong-Helouvry's "consensus" parameter set (standard DH,
/// as in the Robotics Toolbox's `mdl_puma560`), turned into URDF-style joints: joint `i`'s
/// origin is the DH transform `Tz(d) Tx(a) Rx(alpha)` of link `i - 1`, and body `i` is
/// placed in its DH frame by the same transform of link `i`.
fn puma560(g: f64) -> SerialChain<6> {
    // (d, a, alpha) per link.
    let dh = [
        (0.0, 0.0, FRAC_PI_2),
        (0.0, 0.4318, 0.0),
        (0.15005, 0.0203, -FRAC_PI_2),
        (0.4318, 0.0, FRAC_PI_2),
        (0.0, 0.0, -FRAC_PI_2),
        (0.0, 0.0, 0.0),
    ];
    let mass = [0.0, 17.4, 4.8, 0.82, 0.34, 0.09];
    let com = [
        [0.0, 0.0, 0.0],
        [-0.3638, 0.006, 0.2275],
        [-0.0203, -0.0141, 0.070],
        [0.0, 0.019, 0.0],
        [0.0, 0.0, 0.0],
        [0.0, 0.0, 0.032],
    ];
    let inertia = [
        [0.0, 0.35, 0.0],
        [0.13, 0.524, 0.539],
        [0.066, 0.086, 0.0125],
        [1.8e-3, 1.3e-3, 1.8e-3],
        [0.3e-3, 0.4e-3, 0.3e-3],
        [0.15e-3, 0.15e-3, 0.04e-3],
    ];
    let joints = core::array::from_fn(|i| {
        let (xyz, rpy) = if i == 0 {
            ([0.0; 3], [0.0; 3])
        } else {
            let (d, a, alpha) = dh[i - 1];
            ([a, 0.0, d], [alpha, 0.0, 0.0])
        };
        Joint::from_urdf_origin(JointKind::Revolute, xyz, rpy, [0.0, 0.0, 1.0])
    });
    let bodies = core::array::from_fn(|i| {
        let (d, a, alpha) = dh[i];
        let rot = rt_core::rotation_from_rpy([alpha, 0.0, 0.0]);
        let c = Vector::<3>::new(a, 0.0, d) + rot * Vector::<3>::from(com[i]);
        let i_com =
            rot * Matrix::<3>::from_diagonal(&Vector::<3>::from(inertia[i])) * rot.transpose();
        RigidBody::new(mass[i], c, i_com)
    });
    SerialChain::new(joints, bodies, Vector::<3>::new(0.0, 0.0, -g)).expect("valid PUMA")
}

/// Six joints, two of them prismatic, with random origins, axes and full inertias: every
/// code path of the chain, no symmetry to hide a sign error.
fn mixed_chain(seed: u64) -> SerialChain<6> {
    let mut rng = Rng::new(seed);
    let joints = core::array::from_fn(|i| {
        let kind = if i == 1 || i == 4 {
            JointKind::Prismatic
        } else {
            JointKind::Revolute
        };
        let xyz = [
            rng.uniform(-0.3, 0.3),
            rng.uniform(-0.3, 0.3),
            rng.uniform(0.0, 0.4),
        ];
        let rpy = [
            rng.uniform(-PI, PI),
            rng.uniform(-1.5, 1.5),
            rng.uniform(-PI, PI),
        ];
        let axis = [
            rng.uniform(-1.0, 1.0),
            rng.uniform(-1.0, 1.0),
            rng.uniform(-1.0, 1.0),
        ];
        Joint::from_urdf_origin(kind, xyz, rpy, axis)
    });
    let bodies = core::array::from_fn(|_| {
        let a = Matrix::<3>::from_fn(|_, _| rng.uniform(-0.3, 0.3));
        RigidBody::new(
            rng.uniform(0.5, 5.0),
            rng.vector::<3>(-0.2, 0.2),
            a * a.transpose() + Matrix::<3>::identity() * 0.01,
        )
    });
    SerialChain::new(joints, bodies, Vector::<3>::new(0.3, -0.2, -9.81)).expect("valid chain")
}

fn paper_two_link(g: f64) -> SerialChain<2> {
    // Links along x, turning about -y so that q > 0 lifts them against gravity along -z.
    let joint = |x| {
        Joint::from_urdf_origin(
            JointKind::Revolute,
            [x, 0.0, 0.0],
            [0.0; 3],
            [0.0, -1.0, 0.0],
        )
    };
    let arm = TwoLinkArm::PAPER;
    SerialChain::new(
        [joint(0.0), joint(arm.l1_m)],
        [
            RigidBody::point_mass(arm.m1_kg, Vector::<3>::new(arm.l1_m, 0.0, 0.0)),
            RigidBody::point_mass(arm.m2_kg, Vector::<3>::new(arm.l2_m, 0.0, 0.0)),
        ],
        Vector::<3>::new(0.0, 0.0, -g),
    )
    .expect("valid chain")
}

/// The PUMA and eight random mixed chains.
fn arms() -> Vec<(String, SerialChain<6>)> {
    let mut arms = vec![("puma560".to_string(), puma560(9.81))];
    arms.extend((1..=8).map(|seed| (format!("mixed-{seed}"), mixed_chain(seed))));
    arms
}

/// `check(name, arm, q, rng)` for each of the [`arms`], `draws` times: at a configuration
/// `q` drawn uniform in `[-PI, PI)` per joint, with `rng` for the rest of the draw. One
/// generator per arm, seeded with `seed` (each arm sees the same draws).
fn for_each_arm_and_draw(
    seed: u64,
    draws: usize,
    mut check: impl FnMut(&str, &SerialChain<6>, Vector<6>, &mut Rng),
) {
    for (name, arm) in arms() {
        let mut rng = Rng::new(seed);
        for _ in 0..draws {
            let q = rng.vector::<6>(-PI, PI);
            check(&name, &arm, q, &mut rng);
        }
    }
}

/// Largest absolute entry.
fn max_abs<const R: usize, const C: usize>(m: &nalgebra::SMatrix<f64, R, C>) -> f64 {
    m.abs().max()
}

#[test]
fn two_links_give_the_papers_closed_form() {
    // Both sides are short sums (<= 6 terms) of products of at most 4 factors of size
    // <= 15 (kg, m, rad/s, 9.8): each rounding is <= EPS relative, so the two evaluation
    // orders differ by at most a few hundred EPS times the largest term (<= 15*0.7*0.5*5*9.8).
    let chain = paper_two_link(9.8);
    let paper = TwoLinkArm::PAPER;
    let tol = 512.0 * EPS * 300.0;
    let mut rng = Rng::new(11);
    for _ in 0..1000 {
        let q = rng.vector::<2>(-PI, PI);
        let qd = rng.vector::<2>(-5.0, 5.0);
        let dm = max_abs(&(chain.inertia(&q) - paper.inertia(&q)));
        let dc = max_abs(&(chain.coriolis(&q, &qd) - paper.coriolis(&q, &qd)));
        let dg = max_abs(&(chain.gravity(&q) - paper.gravity(&q)));
        assert!(
            dm < tol && dc < tol && dg < tol,
            "q = {q:?}: dM {dm:e}, dC {dc:e}, dG {dg:e}"
        );
    }
}

#[test]
fn inertia_is_symmetric_positive_definite() {
    for_each_arm_and_draw(3, 500, |name, arm, q, _rng| {
        let m = arm.inertia(&q);
        assert_eq!(m, m.transpose(), "{name}: M not symmetric at {q:?}");
        let eig = m.symmetric_eigenvalues();
        assert!(
            eig.min() > 0.0,
            "{name}: M not positive definite at {q:?}: {eig:?}"
        );
    });
}

#[test]
fn mdot_minus_2c_is_skew_symmetric() {
    // M' along q' by central differences with step h: truncation h^2 |q'|^3 |M'''| / 6 and
    // rounding EPS |M| / h. With h = 1e-5, |q'| <= 2 and the arms' |M| <= 10, both are below
    // 1e-9; the tolerance 1e-7 |M| is two orders above, an order below the smallest C
    // entries a sign error would leave behind (checked on the printed C12 in
    // dynamics_properties.rs).
    for_each_arm_and_draw(5, 300, |name, arm, q, rng| {
        let qd = rng.vector::<6>(-2.0, 2.0);
        let m_dot = central_difference(|q| arm.inertia(q), &q, &qd, 1e-5);
        let n = m_dot - arm.coriolis(&q, &qd) * 2.0;
        let scale = max_abs(&arm.inertia(&q));
        assert!(
            max_abs(&(n + n.transpose())) < 1e-7 * scale,
            "{name}: M' - 2C not skew at q = {q:?}: {n:?}"
        );
    });
}

#[test]
fn coriolis_is_christoffel_consistent() {
    // C(q, x) y = C(q, y) x: the factorisation from the Christoffel symbols of M, the one
    // with both this symmetry and a skew M' - 2C. Bilinear sums of O(10) terms: 1e-12.
    for_each_arm_and_draw(7, 300, |name, arm, q, rng| {
        let (x, y) = (rng.vector::<6>(-2.0, 2.0), rng.vector::<6>(-2.0, 2.0));
        let lhs = arm.coriolis(&q, &x) * y;
        let rhs = arm.coriolis(&q, &y) * x;
        assert!(
            (lhs - rhs).norm() < 1e-12 * (lhs.norm() + 1.0),
            "{name}: C(q, x) y != C(q, y) x at q = {q:?}"
        );
    });
}

#[test]
fn rnea_and_modified_rnea_match_m_c_g() {
    // The same sums computed in different orders (link-frame RNEAs, the base-frame
    // law_terms, the dense products): agreement to rounding, 1e-12 of the torque scale
    // (|M| |q''| + |C| |q'| + |G| ~ 1e2).
    for_each_arm_and_draw(9, 300, |name, arm, q, rng| {
        let qd = rng.vector::<6>(-3.0, 3.0);
        let qd_r = rng.vector::<6>(-3.0, 3.0);
        let qdd_r = rng.vector::<6>(-10.0, 10.0);
        let (m, c, g) = arm.terms(&q, &qd);
        let scale = max_abs(&m) * 10.0 + max_abs(&c) * 3.0 + g.abs().max() + 1.0;
        let id = arm.inverse_dynamics(&q, &qd, &qdd_r);
        assert!(
            (id - (m * qdd_r + c * qd + g)).abs().max() < 1e-12 * scale,
            "{name}: RNEA"
        );
        let sl = arm.slotine_li(&q, &qd, &qd_r, &qdd_r);
        assert!(
            (sl - (m * qdd_r + c * qd_r + g)).abs().max() < 1e-12 * scale,
            "{name}: Slotine-Li"
        );
        assert_eq!(
            (m, c, g),
            (arm.inertia(&q), arm.coriolis(&q, &qd), arm.gravity(&q)),
            "{name}: terms() and the Dynamics methods compute the same way"
        );
        // What the laws call: the base-frame recursion, against the dense products.
        let t = arm.law_terms(&q, &qd, &qd_r, &qdd_r);
        assert_eq!(t.inertia, m, "{name}: law_terms' M is the CRBA's");
        assert!(
            (t.bias - (c * qd + g)).abs().max() < 1e-12 * scale,
            "{name}: law_terms' C q' + G"
        );
        assert!(
            (t.model_torque - (m * qdd_r + c * qd_r + g)).abs().max() < 1e-12 * scale,
            "{name}: law_terms' M q''_r + C q'_r + G"
        );
    });
}

#[test]
fn gravity_is_the_gradient_of_the_potential_energy() {
    // Central differences, h = 1e-6: truncation h^2 |V'''| ~ 1e-12 * 1e2, rounding
    // EPS |V| / h ~ 1e-10 * 1e2; tolerance 1e-6 of the largest G entry.
    for_each_arm_and_draw(13, 100, |name, arm, q, _rng| {
        let g = arm.gravity(&q);
        let v = |q: &Vector<6>| arm.potential_energy_j(q);
        let grad =
            Vector::<6>::from_fn(|i, _| central_difference(v, &q, &Vector::ith(i, 1.0), 1e-6));
        assert!(
            (g - grad).abs().max() < 1e-6 * (g.abs().max() + 1.0),
            "{name}: G != dV/dq"
        );
    });
}

#[test]
fn inverse_then_forward_dynamics_returns_the_acceleration() {
    // q'' = M^-1 (tau - C q' - G): the solve loses about cond(M) EPS relative; cond(M) of
    // these arms is below 1e5 (the PUMA's wrist inertias are 1e-4 of its shoulder's), so
    // 1e-8 of |q''| leaves an order of margin.
    for_each_arm_and_draw(17, 300, |name, arm, q, rng| {
        let qd = rng.vector::<6>(-3.0, 3.0);
        let qdd = rng.vector::<6>(-10.0, 10.0);
        let tau = arm.inverse_dynamics(&q, &qd, &qdd);
        let back = arm
            .acceleration(&q, &qd, &tau)
            .expect("M positive definite");
        assert!(
            (back - qdd).abs().max() < 1e-8 * 10.0,
            "{name}: {back:?} vs {qdd:?}"
        );
        // The chain's forward dynamics takes its bias from the RNEA; the dense route
        // `M^-1 (tau - C q' - G)` must give the same, to the same solve error.
        let rhs = tau - arm.coriolis(&q, &qd) * qd - arm.gravity(&q);
        let dense = arm.inertia(&q).cholesky().expect("SPD").solve(&rhs);
        assert!(
            (back - dense).abs().max() < 1e-8 * 10.0,
            "{name}: {back:?} vs the dense {dense:?}"
        );
    });
}

/// Largest |E(t) - E(0)| over 0.5 s of free motion with RK4 step `h`.
fn energy_drift<const N: usize>(
    arm: &SerialChain<N>,
    q0: Vector<N>,
    qd0: Vector<N>,
    h: f64,
) -> f64 {
    let energy =
        |q: &Vector<N>, qd: &Vector<N>| arm.kinetic_energy_j(q, qd) + arm.potential_energy_j(q);
    let mut x = JointState { q: q0, qd: qd0 };
    let e0 = energy(&x.q, &x.qd);
    let (tau, no_disturbance) = (Vector::<N>::zeros(), |_t: f64| Vector::<N>::zeros());
    let mut drift = 0.0f64;
    for i in 0..(0.5 / h).round() as usize {
        x = common::rk4(arm, &x, &tau, &no_disturbance, i as f64 * h, h);
        drift = drift.max((energy(&x.q, &x.qd) - e0).abs());
    }
    drift
}

#[test]
fn the_unforced_arm_conserves_energy_under_rk4() {
    // Energy is conserved exactly by the true motion, so the drift is RK4's error: O(h^4).
    // Halving h must cut it by about 16; >= 8 leaves room for rounding (the drift at the
    // coarse step is orders above the EPS |E| floor). The coarse drift itself must be small
    // against the energy: this is what a wrong C or G (energy pumped in) fails.
    for (name, arm) in [("puma560", puma560(9.81)), ("mixed-1", mixed_chain(1))] {
        let mut rng = Rng::new(19);
        let (q0, qd0) = (rng.vector::<6>(-1.0, 1.0), rng.vector::<6>(-1.0, 1.0));
        let e_scale = arm.kinetic_energy_j(&q0, &qd0) + arm.potential_energy_j(&q0).abs();
        let coarse = energy_drift(&arm, q0, qd0, 4e-3);
        let fine = energy_drift(&arm, q0, qd0, 2e-3);
        assert!(
            coarse < 1e-3 * e_scale,
            "{name}: drift {coarse:e} of {e_scale:e} J"
        );
        assert!(
            coarse > 1e3 * EPS * e_scale,
            "{name}: the drift {coarse:e} is at the rounding floor"
        );
        assert!(
            coarse / fine >= 8.0,
            "{name}: drift {coarse:e} -> {fine:e}: not 4th order"
        );
    }
}

#[test]
fn smc_dob_runs_on_the_puma_unchanged() {
    // The law of eq. 14 on the 6-joint model, nominal = plant, a constant disturbance of
    // 0.05 rad/s^2 times each joint's own inertia, holding a still reference. With
    // X = c M(q0)^-1 the observer's error obeys d_tilde' = -(1/c) M(q0) M(q)^-1 d_tilde
    // ~ -d_tilde / c near q0 (eqs. 11-13): c = 0.01 s settles in ~0.05 s, and forward Euler
    // is stable since dt / c = 0.025 << 2. Until it settles the arm drifts by about
    // 0.05 rad/s^2 * (0.01 s)^2 / 2 ~ 3e-6 rad; 1e-4 rad is the bound. After 1 s (100 time
    // constants) d_hat must equal d to 1e-6 of its size.
    let arm = puma560(9.81);
    let gains = SmcGains {
        lambda: Vector::<6>::repeat(20.0),
        switching_gain: 0.01,
        switching: Switching::Saturation { boundary: 0.05 },
    };
    let dt = 2.5e-4;
    let q0 = Vector::<6>::new(0.1, -0.4, 0.3, 0.2, 0.5, -0.3);
    let m0 = arm.inertia(&q0);
    let x = m0.try_inverse().expect("M(q0) invertible") * 0.01;
    let mut ctl = SmcDob::new(arm, gains, x, dt, TorqueLimit::off()).expect("valid");
    let mut state = JointState::at_rest(q0);
    ctl.reset(&state);
    let reference = MasterSample::at_rest(q0);
    let d = Vector::<6>::from_fn(|i, _| 0.05 * m0[(i, i)]);
    let disturbance = move |_t: f64| d;
    let mut worst_e = 0.0f64;
    let mut d_hat = Vector::<6>::zeros();
    for i in 0..4000 {
        let out = ctl.step(&state, &reference);
        assert!(out.fault.is_none(), "fault at tick {i}: {:?}", out.fault);
        worst_e = worst_e.max(out.e.abs().max());
        d_hat = out.d_hat.expect("the SMC-DOB reports d_hat");
        state = common::rk4(&arm, &state, &out.tau, &disturbance, i as f64 * dt, dt);
    }
    assert!(worst_e < 1e-4, "tracking error {worst_e:e} rad");
    assert!(
        (d_hat - d).abs().max() < 1e-6 * d.abs().max(),
        "d_hat {d_hat:?} vs d {d:?}"
    );
}
