//! SMC and SMC-DOB on the 6-joint PUMA 560 at 4 kHz, in-process (the shell's `teleop sim`
//! is still fixed at 2 joints): the nominal model is the built-in URDF, the true arm has
//! every link 10 % heavier, and an eq. 46-style disturbance `d_i = a_i sin(pi t)` acts on
//! every joint. The master moves every joint sinusoidally; no network delay.
//!
//! Tuning (one of many that work; written down because the 2-joint settings do not carry
//! over):
//! - `X = c M(q0)^-1`, c = 0.01 s: the observer error then obeys
//!   `d_tilde' ~ -d_tilde / c` near q0, the same 10 ms on every joint whatever its inertia,
//!   and forward Euler at 4 kHz is far from its limit (dt / c = 0.025 << 2). A scalar
//!   `X = x 1` cannot do that: the PUMA's inertias span 3 kg m^2 to 4e-5 kg m^2.
//! - `sgn` switching with delta = 0.1 N m: the switching gain is one scalar for all joints,
//!   and a boundary layer wide enough to be stable on the 4e-5 kg m^2 wrist roll would be
//!   no feedback at all on the 3 kg m^2 shoulder; with `sgn` the gain only has to exceed
//!   what the observer leaves over.
//! - Lambda = 20 1/s.

mod common;

use common::arm::builtin_arm;
use plant_sim::{Plant, Sinusoid};
use rt_core::{
    Controller, Dynamics, JointState, MasterSample, Matrix, RigidBody, SerialChain, Smc, SmcDob,
    SmcGains, Switching, TorqueLimit, Vector,
};

const DT_S: f64 = 2.5e-4;
const DURATION_S: f64 = 8.0;

fn master(t: f64, q0: &Vector<6>) -> MasterSample<6> {
    let amp = Vector::<6>::new(0.3, 0.2, 0.2, 0.4, 0.3, 0.5);
    let w = Vector::<6>::new(1.0, 1.3, 1.7, 2.1, 2.3, 2.9);
    MasterSample {
        q: q0 + amp.component_mul(&w.map(|w| (w * t).sin())),
        qd: amp.component_mul(&w.map(|w| w * (w * t).cos())),
        qdd: amp.component_mul(&w.map(|w| -w * w * (w * t).sin())),
    }
}

/// RMS of the tracking error per joint over [2 s, DURATION_S).
fn run(controller: &mut dyn Controller<6>, truth: SerialChain<6>) -> Vector<6> {
    let q0 = Vector::<6>::new(0.1, -0.4, 0.3, 0.2, 0.5, -0.3);
    let disturbance = Sinusoid {
        amplitude_nm: Vector::<6>::new(2.0, 2.0, 1.0, 0.05, 0.05, 0.02),
        frequency_hz: 0.5,
        phase_rad: 0.0,
    };
    let start = master(0.0, &q0);
    let mut plant = Plant::new(
        truth,
        disturbance,
        JointState {
            q: start.q,
            qd: start.qd,
        },
        1,
    )
    .expect("valid plant");
    controller.reset(plant.state());
    let mut sum_sq = Vector::<6>::zeros();
    let mut n = 0.0;
    let ticks = (DURATION_S / DT_S) as usize;
    for k in 0..ticks {
        let t = k as f64 * DT_S;
        let out = controller.step(plant.state(), &master(t, &q0));
        assert!(out.fault.is_none(), "fault at {t} s: {:?}", out.fault);
        if t >= 2.0 {
            sum_sq += out.e.component_mul(&out.e);
            n += 1.0;
        }
        plant.advance(t, &out.tau, DT_S).expect("finite plant");
    }
    (sum_sq / n).map(f64::sqrt)
}

#[test]
fn smc_dob_tracks_the_puma_under_model_error_and_disturbance() {
    let model = builtin_arm("puma560");
    let nominal: SerialChain<6> = model.to_chain().expect("six joints");
    let heavier = model
        .bodies
        .iter()
        .map(|b| RigidBody::new(b.mass_kg * 1.1, b.com_m, b.inertia_com_kgm2 * 1.1));
    let mut truth_model = model.clone();
    truth_model.bodies = heavier.collect();
    let truth: SerialChain<6> = truth_model.to_chain().expect("six joints");

    let gains = SmcGains {
        lambda: Vector::<6>::repeat(20.0),
        switching_gain: 0.1,
        switching: Switching::Sign,
    };
    let q0 = Vector::<6>::new(0.1, -0.4, 0.3, 0.2, 0.5, -0.3);
    let x: Matrix<6> = nominal.inertia(&q0).try_inverse().expect("invertible") * 0.01;
    let mut smc = Smc::new(nominal, gains, TorqueLimit::off()).expect("valid");
    let mut smc_dob = SmcDob::new(nominal, gains, x, DT_S, TorqueLimit::off()).expect("valid");
    let rms_smc = run(&mut smc, truth);
    let rms_dob = run(&mut smc_dob, truth);
    println!(
        "RMS tracking error, rad, 2-8 s: SMC {:.2e}",
        rms_smc.transpose()
    );
    println!(
        "RMS tracking error, rad, 2-8 s: SMC-DOB {:.2e}",
        rms_dob.transpose()
    );
    // Shoulder and elbow (joints 1-3, inertias 0.3-3 kg m^2): with the observer the sgn
    // term (0.1 N m) exceeds what is left of d (about omega c = 3 % of 2 N m) and the
    // joints slide; the error is the chattering of the sliding mode, measured ~1e-6 rad.
    // Without it the sgn term is 20x too small for d and the error is the disturbance's
    // own swing (~0.1 rad). 1e-4 rad separates the two with margin both ways.
    for j in 0..3 {
        assert!(
            rms_dob[j] < 1e-4,
            "joint {}: SMC-DOB RMS {:e} rad",
            j + 1,
            rms_dob[j]
        );
        assert!(
            rms_smc[j] > 1e-2,
            "joint {}: SMC RMS {:e} rad",
            j + 1,
            rms_smc[j]
        );
    }
    // Wrist (joints 4-6, down to 4e-5 kg m^2): the sgn term itself moves q' by up to
    // delta dt / M_66 = 0.6 rad/s per tick, i.e. S chatters by that much and e by
    // S / lambda = 0.03 rad at most: the bound. A per-joint switching gain would remove
    // this (rt-core's is one scalar for all joints).
    let chatter_bound = 0.1 * DT_S / 4e-5 / 20.0;
    for j in 3..6 {
        assert!(
            rms_dob[j] < chatter_bound,
            "joint {}: SMC-DOB RMS {:e} rad",
            j + 1,
            rms_dob[j]
        );
    }
}
