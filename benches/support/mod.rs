//! What the micro-benchmarks share (each includes this module with `mod support;`): the
//! batch timing loop and its report, reproducible inputs, and a blind tick.
//!
//! Each clock read times a batch of [`BATCH`] calls; the histogram holds batch time /
//! [`BATCH`], so the percentiles are of batch means, not of single calls (a single call is
//! shorter than the clock's own cost).
#![allow(dead_code)] // each bench uses a different subset

use std::hint::black_box;
use std::time::Instant;

use hdrhistogram::Histogram;
use rt_core::{JointState, MasterSample, Vector};

pub const BATCH: usize = 64;
pub const BATCHES: usize = 20_000;
pub const WARMUP_BATCHES: usize = 2_000;
/// Distinct inputs, cycled, so nothing can be hoisted out of the loop.
pub const INPUTS: usize = 1024;

/// SplitMix64, for reproducible inputs.
pub struct Rng(pub u64);

impl Rng {
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        lo + (hi - lo) * ((z >> 11) as f64 / (1u64 << 53) as f64)
    }

    pub fn vector<const N: usize>(&mut self, lo: f64, hi: f64) -> Vector<N> {
        Vector::<N>::from_fn(|_, _| self.uniform(lo, hi))
    }
}

/// [`INPUTS`] (state, reference) pairs for a control law: `q` uniform within `q_spread` of
/// `q_centre`, `q'` within 1 rad/s, and a reference 0.01 rad from `q` with `q'_r`, `q''_r`
/// within 1.
pub fn control_inputs<const N: usize>(
    rng: &mut Rng,
    q_centre: Vector<N>,
    q_spread: f64,
) -> Vec<(JointState<N>, MasterSample<N>)> {
    (0..INPUTS)
        .map(|_| {
            let q = q_centre + rng.vector(-q_spread, q_spread);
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
        .collect()
}

/// Times `step(i)` (`i` cycling through `0..INPUTS`) in batches and prints median / p99 /
/// p99.9 / max of the per-call mean, the name padded to `name_width` and each call called
/// a `per` ("step", "call"). With a command-line word (`cargo bench --bench NAME -- WORD`),
/// only the benches whose name contains it run.
pub fn bench(name: &str, name_width: usize, per: &str, mut step: impl FnMut(usize)) {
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
        "{name:<name_width$} per {per} (mean of {BATCH}): median {:7.1} ns  p99 {:7.1} ns  p99.9 {:7.1} ns  max {:8.1} ns  ({BATCHES} batches)",
        per_call(hist.value_at_quantile(0.5)),
        per_call(hist.value_at_quantile(0.99)),
        per_call(hist.value_at_quantile(0.999)),
        per_call(hist.max()),
    );
}

/// A blind tick, as the pipeline runs one: the predictor anchored on an input's state,
/// its one-period prediction (one RK4 step of the model) under a held torque and
/// disturbance estimate, then the law's step on it (the caller freezes the observer).
pub struct BlindTick<const N: usize> {
    predictor: rt_core::predictor::BlindPredictor<N>,
    t_ns: i64,
    period_ns: i64,
    tau: Vector<N>,
    d_hat: Vector<N>,
}

impl<const N: usize> BlindTick<N> {
    pub fn new(period_ns: i64, tau: Vector<N>, d_hat: Vector<N>) -> Self {
        Self {
            predictor: rt_core::predictor::BlindPredictor::new(),
            t_ns: 0,
            period_ns,
            tau,
            d_hat,
        }
    }

    /// One tick on `input` (state, reference): re-anchored on the state, so every
    /// prediction starts from a real one.
    pub fn run<D: rt_core::Dynamics<N>, C: rt_core::Controller<N>>(
        &mut self,
        model: &D,
        ctl: &mut C,
        input: &(JointState<N>, MasterSample<N>),
    ) {
        let (s, r) = input;
        self.predictor.observe(rt_core::Stamped {
            t_ns: self.t_ns,
            value: *s,
        });
        self.t_ns += self.period_ns;
        let (tau, d_hat) = (black_box(&self.tau), black_box(&self.d_hat));
        let p = self.predictor.predict(model, self.t_ns, tau, d_hat);
        let p = p.expect("the model predicts");
        black_box(ctl.step(black_box(&p), black_box(r)));
    }
}
