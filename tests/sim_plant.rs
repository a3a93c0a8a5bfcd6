//! The plant integrator: RK4's fourth order (with the disturbance inside the sub-steps),
//! energy conservation of the free arm, friction's dissipation, and the lumped
//! disturbance with model error.

use plant_sim::{
    Disturbance, DisturbanceSum, DisturbanceTerm, Friction, NoDisturbance, Plant, Sinusoid,
    lumped_disturbance,
};
use rt_core::{Dynamics, JointState, TwoLinkArm, Vector};

fn start() -> JointState<2> {
    JointState {
        q: Vector::<2>::new(0.4, -0.9),
        qd: Vector::<2>::new(1.5, -2.0),
    }
}

/// A time-varying disturbance fast enough to matter within a tick.
fn wobble() -> DisturbanceSum<2> {
    DisturbanceSum::from_terms([
        DisturbanceTerm::PaperEq46,
        DisturbanceTerm::Sinusoid(Sinusoid {
            amplitude_nm: Vector::<2>::new(20.0, -8.0),
            frequency_hz: 3.0,
            phase_rad: 0.3,
        }),
    ])
    .expect("two terms")
}

/// Integrates 1 s in ticks of 10 ms with constant torque and `substeps` RK4 steps per tick.
fn final_state(substeps: u32) -> JointState<2> {
    let mut plant = Plant::new(TwoLinkArm::PAPER, wobble(), start(), substeps).expect("valid");
    let tau = Vector::<2>::new(60.0, 5.0);
    for k in 0..100 {
        plant.advance(k as f64 * 0.01, &tau, 0.01).expect("finite");
    }
    *plant.state()
}

fn distance(a: &JointState<2>, b: &JointState<2>) -> f64 {
    ((a.q - b.q).norm_squared() + (a.qd - b.qd).norm_squared()).sqrt()
}

#[test]
fn rk4_is_fourth_order_with_the_disturbance_in_the_substeps() {
    let reference = final_state(256);
    let errors: Vec<f64> = [1, 2, 4]
        .iter()
        .map(|&n| distance(&final_state(n), &reference))
        .collect();
    for pair in errors.windows(2) {
        let ratio = pair[0] / pair[1];
        // Halving the step divides the error by 2^4 = 16. A disturbance held per tick
        // instead of evaluated at the stage times would make it first order (ratio 2).
        assert!(
            (12.0..20.0).contains(&ratio),
            "errors {errors:?}, ratio {ratio}"
        );
    }
    assert!(errors[0] < 1e-4, "{errors:?}");
}

fn kinetic_energy(arm: &TwoLinkArm, s: &JointState<2>) -> f64 {
    0.5 * s.qd.dot(&(arm.inertia(&s.q) * s.qd))
}

/// Without gravity, torque, friction or disturbance the arm's kinetic energy is constant;
/// this also checks the Coriolis matrix (Property 1: a wrong C pumps energy in or out).
#[test]
fn free_arm_without_gravity_conserves_energy() {
    let arm = TwoLinkArm {
        g_mps2: 0.0,
        ..TwoLinkArm::PAPER
    };
    let mut plant = Plant::new(arm, NoDisturbance, start(), 1).expect("valid");
    let e0 = kinetic_energy(&arm, plant.state());
    let mut worst: f64 = 0.0;
    for k in 0..10_000 {
        plant
            .advance(k as f64 * 1e-3, &Vector::zeros(), 1e-3)
            .expect("finite");
        worst = worst.max((kinetic_energy(&arm, plant.state()) - e0).abs() / e0);
    }
    assert!(worst < 1e-9, "relative energy drift {worst}");
    assert!(plant.state().qd.norm() > 0.1, "the arm keeps moving");
}

#[test]
fn friction_only_dissipates() {
    let arm = TwoLinkArm {
        g_mps2: 0.0,
        ..TwoLinkArm::PAPER
    };
    let friction = Friction {
        viscous_nm_s_per_rad: Vector::<2>::new(0.5, 0.2),
        coulomb_nm: Vector::<2>::new(1.0, 0.5),
        velocity_scale_rad_s: 0.01,
    };
    let world = DisturbanceSum::from_terms([DisturbanceTerm::Friction(friction)]).expect("one");
    let mut plant = Plant::new(arm, world, start(), 2).expect("valid");
    let mut previous = kinetic_energy(&arm, plant.state());
    let e0 = previous;
    for k in 0..5000 {
        plant
            .advance(k as f64 * 1e-3, &Vector::zeros(), 1e-3)
            .expect("finite");
        let e = kinetic_energy(&arm, plant.state());
        assert!(e <= previous + 1e-12, "energy rose at tick {k}");
        previous = e;
    }
    assert!(
        previous < 0.25 * e0,
        "5 s of friction leaves {previous} of {e0} J"
    );
}

/// d = M_o q'' + C_o q' + G_o - tau with the true q'': the external disturbance plus the
/// model error (Delta M q'' + Delta C q' + Delta G) of eq. 4.
#[test]
fn lumped_disturbance_contains_the_model_error() {
    let nominal = TwoLinkArm::PAPER;
    let truth = TwoLinkArm {
        m2_kg: 6.0,
        l1_m: 0.72,
        ..TwoLinkArm::PAPER
    };
    let plant = Plant::new(truth, wobble(), start(), 1).expect("valid");
    let tau = Vector::<2>::new(80.0, -3.0);
    let t = 12.3;
    let qdd = plant.acceleration(t, &tau).expect("finite");
    let d = lumped_disturbance(&nominal, plant.state(), &qdd, &tau);
    let s = plant.state();
    let model_error = (truth.inertia(&s.q) - nominal.inertia(&s.q)) * qdd
        + (truth.coriolis(&s.q, &s.qd) - nominal.coriolis(&s.q, &s.qd)) * s.qd
        + (truth.gravity(&s.q) - nominal.gravity(&s.q));
    let external = wobble().torque(t, &s.q, &s.qd);
    // The sign: d enters as M q'' + C q' + G = tau + d, so d = d_ext - model error.
    assert!(
        (d - (external - model_error)).norm() < 1e-9,
        "{d} vs {}",
        external - model_error
    );
    assert!(
        model_error.norm() > 1.0,
        "the test needs a real model error"
    );
}

#[test]
fn advance_returns_the_tick_acceleration_and_refuses_bad_steps() {
    let mut plant = Plant::new(TwoLinkArm::PAPER, wobble(), start(), 3).expect("valid");
    let tau = Vector::<2>::new(10.0, 1.0);
    let qdd = plant.acceleration(0.2, &tau).expect("finite");
    assert_eq!(plant.advance(0.2, &tau, 1e-3).expect("finite"), qdd);
    let before = *plant.state();
    assert!(plant.advance(0.0, &tau, 0.0).is_err());
    assert!(
        plant
            .advance(0.0, &Vector::<2>::new(f64::NAN, 0.0), 1e-3)
            .is_err()
    );
    assert_eq!(
        *plant.state(),
        before,
        "a failed step leaves the state alone"
    );
}
