//! Per-step time of the control laws: SMC (eq. 10), SMC-DOB (eq. 14) and the delay-robust
//! SMC-DOB (eq. 14 - K S on a smooth reference) for N = 2 on the paper's arm, SMC-DOB for
//! N = 6 on a synthetic dense model, a blind tick (the prediction, then the SMC-DOB step
//! with its observer frozen) for N = 2, and the delay line's push + sample_at.
//!
//! The robust law runs twice: on a smooth stream (a sine whose period is the 1024 cycled
//! inputs, so it never jumps: the steady state, where its generator only checks the
//! stream's consistency) and on the random references of the other laws, where every
//! step is a jump and starts a transition (the bisection for its length each step: the
//! worst case, which a real stream reaches only at a delay change).
//!
//! `cargo bench --bench control_step` (`-- WORD` runs only the benches whose name contains
//! it). Each clock read times a batch of 64 steps; the histogram holds batch time / 64, so
//! the percentiles are of 64-step means, not of single steps (a single step is shorter than
//! the clock's own cost).

mod support;

use std::hint::black_box;

use rt_core::{
    Controller, DelayLine, Dynamics, JointState, MasterSample, Matrix, ReferenceShaping,
    RobustSmcDob, Smc, SmcDob, SmcGains, Switching, TorqueLimit, TwoLinkArm, Vector,
};
use support::{BlindTick, INPUTS, Rng, control_inputs};

/// [`support::bench`], per step, with this binary's column width.
fn bench(name: &str, step: impl FnMut(usize)) {
    support::bench(name, 28, "step", step);
}

fn exp3_gains<const N: usize>() -> SmcGains<N> {
    SmcGains {
        lambda: Vector::<N>::repeat(150.0),
        switching_gain: 0.2,
        switching: Switching::Sign,
    }
}

fn main() {
    let arm = TwoLinkArm::PAPER;
    let in2 = control_inputs::<2>(&mut Rng(1), Vector::zeros(), 1.0);
    let in6 = control_inputs::<6>(&mut Rng(2), Vector::zeros(), 1.0);

    let mut smc = Smc::new(arm, exp3_gains(), TorqueLimit::off()).expect("valid");
    bench("Smc N=2 (TwoLinkArm)", |i| {
        let (s, r) = &in2[i];
        black_box(smc.step(black_box(s), black_box(r)));
    });

    let x2 = Matrix::<2>::new(0.02, 0.0, -0.02, 0.02);
    let mut smc_dob = SmcDob::new(arm, exp3_gains(), x2, 1e-3, TorqueLimit::off()).expect("valid");
    smc_dob.reset(&in2[0].0);
    bench("SmcDob N=2 (TwoLinkArm)", |i| {
        let (s, r) = &in2[i];
        black_box(smc_dob.step(black_box(s), black_box(r)));
    });
    assert_eq!(smc_dob.fault_count(), 0, "the benchmark ran the fault path");

    // A blind tick: the nominal model's one-period prediction (one RK4 step, four forward
    // dynamics) from a cycled state, then the step on it with the observer frozen.
    let (tau, d_hat) = (Vector::<2>::new(120.0, 25.0), Vector::<2>::repeat(0.5));
    let mut blind = BlindTick::new(1_000_000, tau, d_hat);
    smc_dob.hold_observer(true);
    bench("blind tick N=2: predict+step", |i| {
        blind.run(&arm, &mut smc_dob, &in2[i]);
    });
    assert_eq!(smc_dob.fault_count(), 0, "the benchmark ran the fault path");
    smc_dob.hold_observer(false);

    let robust_gains = SmcGains {
        switching: Switching::Saturation { boundary: 0.2 },
        ..exp3_gains()
    };
    let k_reach = Vector::<2>::new(300.0, 30.0);
    let new_robust = || {
        RobustSmcDob::new(
            arm,
            robust_gains,
            k_reach,
            x2,
            ReferenceShaping::DEFAULT,
            1e-3,
            TorqueLimit::off(),
        )
        .expect("valid")
    };
    // 0.1 sin(w t) with w = 2 pi / (INPUTS ticks of 1 ms): periodic over the cycled inputs.
    let w = 2.0 * std::f64::consts::PI / (INPUTS as f64 * 1e-3);
    let smooth: Vec<MasterSample<2>> = (0..INPUTS)
        .map(|k| {
            let t = k as f64 * 1e-3;
            MasterSample {
                q: Vector::<2>::repeat(0.1 * (w * t).sin()),
                qd: Vector::<2>::repeat(0.1 * w * (w * t).cos()),
                qdd: Vector::<2>::repeat(-0.1 * w * w * (w * t).sin()),
            }
        })
        .collect();
    let mut robust = new_robust();
    // Starting on the stream (q, q' of its first sample, q'' = 0 there): no start-up
    // transition either.
    robust.reset(&JointState {
        q: smooth[0].q,
        qd: smooth[0].qd,
    });
    bench("RobustSmcDob N=2 smooth", |i| {
        let (s, _) = &in2[i];
        black_box(robust.step(black_box(s), black_box(&smooth[i])));
    });
    assert_eq!(robust.fault_count(), 0, "the benchmark ran the fault path");
    assert_eq!(
        robust.reference().transitions(),
        0,
        "the smooth stream jumped"
    );
    let mut robust = new_robust();
    robust.reset(&in2[0].0);
    bench("RobustSmcDob N=2 jump/step", |i| {
        let (s, r) = &in2[i];
        black_box(robust.step(black_box(s), black_box(r)));
    });
    assert_eq!(robust.fault_count(), 0, "the benchmark ran the fault path");

    let dense6 = Dense6::new();
    bench("Dense6 model M,C,G only", |i| {
        let (s, _) = &in6[i];
        let s = black_box(s);
        black_box((
            dense6.inertia(&s.q),
            dense6.coriolis(&s.q, &s.qd),
            dense6.gravity(&s.q),
        ));
    });

    let x6 = Matrix::<6>::identity() * 0.05;
    let mut smc_dob6 =
        SmcDob::new(Dense6::new(), exp3_gains(), x6, 1e-3, TorqueLimit::off()).expect("valid");
    smc_dob6.reset(&in6[0].0);
    bench("SmcDob N=6 (synthetic dense)", |i| {
        let (s, r) = &in6[i];
        black_box(smc_dob6.step(black_box(s), black_box(r)));
    });
    assert_eq!(
        smc_dob6.fault_count(),
        0,
        "the benchmark ran the fault path"
    );

    let mut line = DelayLine::<MasterSample<2>, 1300>::new(
        MasterSample::at_rest(Vector::<2>::zeros()),
        1_200_000_000,
        1_000_000,
    )
    .expect("sized for 1.2 s at 1 kHz");
    let mut t_ns = 0i64;
    bench("DelayLine push+sample_at", |i| {
        t_ns += 1_000_000;
        let _ = line.push(t_ns, in2[i].1);
        black_box(line.sample_at(black_box(t_ns - 1_000_000_000)));
    });
}

/// A 6-joint model with a dense, configuration-dependent inertia (`M0 + diag(0.1 cos q)`,
/// `M0` dense SPD), a dense `C` and trigonometric `G`: the cost shape of a real arm's
/// matrices, not its physics (a real model's `M`, `C`, `G` evaluation costs more).
struct Dense6 {
    m0: Matrix<6>,
}

impl Dense6 {
    fn new() -> Self {
        let a = Matrix::<6>::from_fn(|i, j| 0.1 * ((i * 6 + j) as f64).sin());
        Self {
            m0: a * a.transpose() + Matrix::<6>::identity() * 2.0,
        }
    }
}

impl Dynamics<6> for Dense6 {
    fn inertia(&self, q: &Vector<6>) -> Matrix<6> {
        self.m0 + Matrix::<6>::from_diagonal(&q.map(|qi| 0.1 * qi.cos()))
    }
    fn coriolis(&self, q: &Vector<6>, qd: &Vector<6>) -> Matrix<6> {
        let s = q.map(f64::sin);
        Matrix::<6>::from_fn(|i, j| 0.01 * (qd[i] * s[j] - qd[j] * s[i]))
    }
    fn gravity(&self, q: &Vector<6>) -> Vector<6> {
        q.map(|qi| 9.8 * qi.cos())
    }
}
