//! Rigid-body dynamics of the PUMA 560 (the built-in `puma560` URDF through
//! `rt_core::SerialChain<6>`) and the SMC-DOB step on it.
//!
//! `cargo bench --bench arm_dynamics`. Targets: inverse dynamics (RNEA) median <= 400 ns,
//! the SmcDob step (which evaluates M, C and G) median <= 1.5 µs. As in control_step, each
//! clock read times a batch of 64 calls; the histogram holds batch time / 64, so the
//! percentiles are of 64-call means.

use std::hint::black_box;
use std::time::Instant;

use hdrhistogram::Histogram;
use rt_core::{
    Controller, Dynamics, JointState, MasterSample, Matrix, SerialChain, SmcDob, SmcGains,
    Switching, TorqueLimit, Vector,
};
use teleop::arm::{ArmSpec, load};

const BATCH: usize = 64;
const BATCHES: usize = 20_000;
const WARMUP_BATCHES: usize = 2_000;
/// Distinct inputs, cycled, so nothing can be hoisted out of the loop.
const INPUTS: usize = 1024;
/// The controller period of the 4 kHz target, s.
const DT_S: f64 = 2.5e-4;

/// SplitMix64, for reproducible inputs.
struct Rng(u64);

impl Rng {
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        lo + (hi - lo) * ((z >> 11) as f64 / (1u64 << 53) as f64)
    }

    fn vector<const N: usize>(&mut self, lo: f64, hi: f64) -> Vector<N> {
        Vector::<N>::from_fn(|_, _| self.uniform(lo, hi))
    }
}

/// Times `step(i)` in batches and prints median / p99 / p99.9 / max of the per-call mean.
/// With a command-line word (`cargo bench --bench arm_dynamics -- RNEA`), only the benches
/// whose name contains it run.
fn bench(name: &str, mut step: impl FnMut(usize)) {
    let filter = std::env::args().skip(1).find(|a| !a.starts_with("--"));
    if filter.is_some_and(|f| !name.contains(&f)) {
        return;
    }
    let mut hist = Histogram::<u64>::new_with_bounds(1, 60_000_000_000, 3).expect("valid bounds");
    let mut i = 0usize;
    for b in 0..WARMUP_BATCHES + BATCHES {
        let start = Instant::now();
        for _ in 0..BATCH {
            step(i);
            i = (i + 1) % INPUTS;
        }
        let batch_ns = start.elapsed().as_nanos() as u64;
        if b >= WARMUP_BATCHES {
            hist.saturating_record(batch_ns.max(1));
        }
    }
    let per_call = |v: u64| v as f64 / BATCH as f64;
    println!(
        "{name:<34} per call (mean of {BATCH}): median {:7.1} ns  p99 {:7.1} ns  p99.9 {:7.1} ns  max {:8.1} ns  ({BATCHES} batches)",
        per_call(hist.value_at_quantile(0.5)),
        per_call(hist.value_at_quantile(0.99)),
        per_call(hist.value_at_quantile(0.999)),
        per_call(hist.max()),
    );
}

fn main() {
    let arm: SerialChain<6> = load(&ArmSpec {
        arm: "puma560".into(),
        ..ArmSpec::default()
    })
    .expect("built-in")
    .to_chain()
    .expect("six joints");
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
    bench("M, C, G by terms() (what laws call)", |i| {
        let (q, qd, _) = &states[i];
        black_box(arm.terms(black_box(q), black_box(qd)));
    });

    // Around a working pose: X = c M(q0)^-1 with c = 0.01 s, the observer design of
    // rt-core/tests/serial_chain.rs, stable at 4 kHz for these states.
    let q0 = Vector::<6>::new(0.1, -0.4, 0.3, 0.2, 0.5, -0.3);
    let inputs: Vec<(JointState<6>, MasterSample<6>)> = (0..INPUTS)
        .map(|_| {
            let q = q0 + rng.vector(-0.5, 0.5);
            let state = JointState {
                q,
                qd: rng.vector(-1.0, 1.0),
            };
            let reference = MasterSample {
                q: q + rng.vector(-0.01, 0.01),
                qd: rng.vector(-1.0, 1.0),
                qdd: rng.vector(-1.0, 1.0),
            };
            (state, reference)
        })
        .collect();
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
}
