//! Two 6-joint URDF arms through `teleop::arm` and `rt_core::SerialChain` against
//! Pinocchio, an independent rigid-body library: M, C q', G and the inverse dynamics at 20
//! random states each agree to 1e-9 relative, and so does the matrix C itself (Pinocchio's
//! `computeCoriolisMatrix` is the same Christoffel-consistent factorisation). The arms: the
//! built-in PUMA 560 (`assets/arms/puma560.urdf`) and `tests/reference/skewed6.urdf`
//! (revolute, continuous and prismatic joints about skewed axes, full rpy origins, rotated
//! full inertias, fixed links on and off the chain).
//!
//! The fixtures `tests/reference/*_pinocchio.json` were produced by
//! `tests/reference/pinocchio_check.py` (Pinocchio 4.1.0 from PyPI's `pin`; the script's
//! docstring has the commands). Python is not needed to run this test.
//!
//! Why 1e-9: both sides evaluate the same sums of O(10^2) double products in different
//! orders, so they differ by rounding, about 1e-14 of the largest term; the largest terms
//! (|M| ~ 3, |G| ~ 40) are within a factor 1e3 of the smallest norm compared, so an honest
//! implementation lands near 1e-12, three orders inside the bound, while any modelling
//! difference (a misplaced inertial, a wrong rpy convention) is far outside it.

use rt_core::{Dynamics, Matrix, Vector};
use serde::Deserialize;
use teleop::arm::{ArmSpec, load};

#[derive(Deserialize)]
struct Fixture {
    pinocchio_version: String,
    urdf: String,
    gravity: [f64; 3],
    states: Vec<State>,
}

#[derive(Deserialize)]
#[allow(non_snake_case)]
struct State {
    q: Vec<f64>,
    qd: Vec<f64>,
    qdd: Vec<f64>,
    M: Vec<Vec<f64>>,
    C: Vec<Vec<f64>>,
    C_qd: Vec<f64>,
    G: Vec<f64>,
    tau_id: Vec<f64>,
}

/// (fixture, arm, tip link): the PUMA (revolute about z only) and a test arm with skewed
/// axes, prismatic and continuous joints, full inertias with their own rpy and fixed links.
const FIXTURES: [(&str, &str, Option<&str>); 2] = [
    (
        include_str!("reference/puma560_pinocchio.json"),
        "puma560",
        None,
    ),
    (
        include_str!("reference/skewed6_pinocchio.json"),
        concat!(env!("CARGO_MANIFEST_DIR"), "/tests/reference/skewed6.urdf"),
        Some("l6"),
    ),
];
const RELATIVE: f64 = 1e-9;

fn matrix(rows: &[Vec<f64>]) -> Matrix<6> {
    Matrix::<6>::from_fn(|i, j| rows[i][j])
}

/// `|ours - theirs|_inf / |theirs|_inf`.
fn relative<const R: usize, const C: usize>(
    ours: &nalgebra::SMatrix<f64, R, C>,
    theirs: &nalgebra::SMatrix<f64, R, C>,
) -> f64 {
    (ours - theirs).abs().max() / theirs.abs().max()
}

#[test]
fn six_joint_arms_match_pinocchio() {
    for (text, arm_name, tip) in FIXTURES {
        let fixture: Fixture = serde_json::from_str(text).expect("the fixture parses");
        let arm = load(&ArmSpec {
            arm: arm_name.into(),
            tip_link: tip.map(str::to_string),
            gravity_mps2: Some(fixture.gravity),
            ..ArmSpec::default()
        })
        .expect("loads");
        assert!(fixture.urdf.ends_with(".urdf"));
        let chain = arm.to_chain::<6>().expect("six joints");
        let mut worst = [0.0f64; 5];
        for s in &fixture.states {
            let (q, qd, qdd) = (
                Vector::<6>::from_column_slice(&s.q),
                Vector::<6>::from_column_slice(&s.qd),
                Vector::<6>::from_column_slice(&s.qdd),
            );
            let c = chain.coriolis(&q, &qd);
            let errors = [
                relative(&chain.inertia(&q), &matrix(&s.M)),
                relative(&(c * qd), &Vector::<6>::from_column_slice(&s.C_qd)),
                relative(&chain.gravity(&q), &Vector::<6>::from_column_slice(&s.G)),
                relative(
                    &chain.inverse_dynamics(&q, &qd, &qdd),
                    &Vector::<6>::from_column_slice(&s.tau_id),
                ),
                relative(&c, &matrix(&s.C)),
            ];
            for (w, e) in worst.iter_mut().zip(errors) {
                *w = w.max(e);
            }
        }
        println!(
            "{} vs Pinocchio {} over {} states, max relative error: M {:.1e}, C q' {:.1e}, \
             G {:.1e}, tau_id {:.1e}, C {:.1e}",
            fixture.urdf,
            fixture.pinocchio_version,
            fixture.states.len(),
            worst[0],
            worst[1],
            worst[2],
            worst[3],
            worst[4]
        );
        for (name, w) in ["M", "C q'", "G", "tau_id", "C"].iter().zip(worst) {
            assert!(
                w < RELATIVE,
                "{}: {name}: relative error {w:e} against Pinocchio",
                fixture.urdf
            );
        }
    }
}
