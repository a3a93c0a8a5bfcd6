//! Rigid-body dynamics of the PUMA 560 (the built-in `puma560` URDF through
//! `rt_core::SerialChain<6>`), the SMC-DOB step on it, and a blind tick (the
//! prediction, then the step with the observer frozen).
//!
//! `cargo bench --bench arm_dynamics`. Targets: inverse dynamics (RNEA) median <= 400 ns,
//! the SmcDob step (which evaluates `law_terms`: M, C q' + G and M q''_r + C q'_r + G)
//! median <= 1.5 µs. Each clock read times a batch of 64 calls (`benches/support`): the
//! percentiles are of 64-call means. With a command-line word (`cargo bench --bench
//! arm_dynamics -- RNEA`), only the benches whose name contains it run.

#[path = "../tests/common/arm.rs"]
mod arm;
mod support;

use std::hint::black_box;

use rt_core::{Controller, Dynamics, Matrix, SmcDob, SmcGains, Switching, TorqueLimit, Vector};
use support::{BlindTick, INPUTS, Rng, control_inputs};

/// The controller period of the 4 kHz target, s.
const DT_S: f64 = 2.5e-4;

/// [`support::bench`], per call, with this binary's column width.
fn bench(name: &str, step: impl FnMut(usize)) {
    support::bench(name, 40, "call", step);
}

fn main() {
    let arm = arm::puma560();
    let mut rng = Rng(6);
    let states: Vec<(Vector<6>, Vector<6>, Vector<6>)> = (0..INPUTS)
        .map(|_| {
            (
                rng.vector(-3.0, 3.0),
                rng.vector(-2.0, 2.0),
                rng.vector(-5.0, 5.0),
            )
        })
        .collect();

    bench("RNEA inverse dynamics N=6 (PUMA)", |i| {
        let (q, qd, qdd) = &states[i];
        black_box(arm.inverse_dynamics(black_box(q), black_box(qd), black_box(qdd)));
    });
    bench("Slotine-Li M qdd_r + C qd_r + G", |i| {
        let (q, qd, qdd) = &states[i];
        black_box(arm.slotine_li(black_box(q), black_box(qd), black_box(qd), black_box(qdd)));
    });
    bench("M (CRBA)", |i| {
        black_box(arm.inertia(black_box(&states[i].0)));
    });
    bench("C (Christoffel-consistent)", |i| {
        let (q, qd, _) = &states[i];
        black_box(arm.coriolis(black_box(q), black_box(qd)));
    });
    bench("G", |i| {
        black_box(arm.gravity(black_box(&states[i].0)));
    });
    bench("M, C, G one at a time", |i| {
        let (q, qd, _) = &states[i];
        let (q, qd) = (black_box(q), black_box(qd));
        black_box((arm.inertia(q), arm.coriolis(q, qd), arm.gravity(q)));
    });
    bench("M, C, G by terms()", |i| {
        let (q, qd, _) = &states[i];
        black_box(arm.terms(black_box(q), black_box(qd)));
    });
    bench("law_terms() (what the laws call)", |i| {
        let (q, qd, qdd) = &states[i];
        black_box(arm.law_terms(black_box(q), black_box(qd), black_box(qd), black_box(qdd)));
    });
    bench("forward dynamics (what the plant calls)", |i| {
        let (q, qd, tau) = &states[i];
        black_box(arm.acceleration(black_box(q), black_box(qd), black_box(tau)));
    });

    // Around a working pose: X = c M(q0)^-1 with c = 0.01 s, the observer design of
    // rt-core/tests/serial_chain.rs, stable at 4 kHz for these states.
    let q0 = Vector::<6>::new(0.1, -0.4, 0.3, 0.2, 0.5, -0.3);
    let inputs = control_inputs(&mut rng, q0, 0.5);
    let gains = SmcGains {
        lambda: Vector::<6>::repeat(20.0),
        switching_gain: 0.01,
        switching: Switching::Saturation { boundary: 0.05 },
    };
    let x: Matrix<6> = arm.inertia(&q0).try_inverse().expect("M(q0) invertible") * 0.01;
    let mut ctl = SmcDob::new(arm, gains, x, DT_S, TorqueLimit::off()).expect("valid");
    ctl.reset(&inputs[0].0);
    bench("SmcDob step N=6 (PUMA)", |i| {
        let (s, r) = &inputs[i];
        black_box(ctl.step(black_box(s), black_box(r)));
    });
    assert_eq!(ctl.fault_count(), 0, "the benchmark ran the fault path");

    // A blind tick (no fresh state): the nominal model's prediction from the anchor over
    // one period (one RK4 step: four forward dynamics), then the step on it with the
    // observer frozen. Each call re-anchors on a cycled input, so every prediction starts
    // from a real state.
    let mut blind = BlindTick::new(250_000, arm.gravity(&q0), Vector::<6>::repeat(0.1));
    ctl.hold_observer(true);
    bench("blind tick N=6 (PUMA): predict + step", |i| {
        blind.run(&arm, &mut ctl, &inputs[i]);
    });
    assert_eq!(ctl.fault_count(), 0, "the benchmark ran the fault path");
}
