//! Shared test helpers: a deterministic PRNG, central differences, an RK4 plant with
//! zero-order-hold torque, the paper's master and its Exp. 3 SMC-DOB, a constant-inertia
//! model, the pipeline's inputs as a link without delay delivers them, and (in [`wild`])
//! arbitrary `f64` inputs for property tests.
#![allow(dead_code)]

pub mod wild;

use rt_core::pipeline::{MasterArrival, StateArrival};
use rt_core::{
    Controller, Dynamics, JointState, MasterSample, Matrix, SmcDob, SmcGains, Switching,
    TorqueLimit, TwoLinkArm, Vector,
};

/// SplitMix64: small, deterministic, good enough to spread test states.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Self(seed)
    }

    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `[lo, hi)`.
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        let unit = (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
        lo + (hi - lo) * unit
    }

    pub fn vector<const N: usize>(&mut self, lo: f64, hi: f64) -> Vector<N> {
        Vector::<N>::from_fn(|_, _| self.uniform(lo, hi))
    }
}

/// The derivative of `f` at `q` along `dir` by central differences with step `h`:
/// `(f(q + h dir) - f(q - h dir)) / 2h`, off by `O(h^2)` (truncation) plus about
/// `EPS |f| / h` (rounding).
pub fn central_difference<const N: usize, T>(
    f: impl Fn(&Vector<N>) -> T,
    q: &Vector<N>,
    dir: &Vector<N>,
    h: f64,
) -> T
where
    T: std::ops::Sub<Output = T> + std::ops::Div<f64, Output = T>,
{
    (f(&(q + dir * h)) - f(&(q - dir * h))) / (2.0 * h)
}

/// A model with the same constant inertia on every joint, no Coriolis and no gravity:
/// `ConstantInertia(1.0)` is a unit mass per joint, `ConstantInertia(-1.0)` a broken model
/// (inertia not positive definite).
pub struct ConstantInertia(pub f64);

impl<const N: usize> Dynamics<N> for ConstantInertia {
    fn inertia(&self, _q: &Vector<N>) -> Matrix<N> {
        Matrix::<N>::from_diagonal_element(self.0)
    }
    fn coriolis(&self, _q: &Vector<N>, _qd: &Vector<N>) -> Matrix<N> {
        Matrix::<N>::zeros()
    }
    fn gravity(&self, _q: &Vector<N>) -> Vector<N> {
        Vector::<N>::zeros()
    }
}

/// One RK4 step of `M q'' + C q' + G = tau + d(t)` over `h`, `tau` held constant.
pub fn rk4<D: Dynamics<N>, const N: usize>(
    plant: &D,
    x: &JointState<N>,
    tau: &Vector<N>,
    disturbance: &dyn Fn(f64) -> Vector<N>,
    t: f64,
    h: f64,
) -> JointState<N> {
    let f = |t: f64, q: &Vector<N>, qd: &Vector<N>| -> (Vector<N>, Vector<N>) {
        let qdd = plant
            .acceleration(q, qd, &(tau + disturbance(t)))
            .expect("plant inertia is positive definite");
        (*qd, qdd)
    };
    let (k1q, k1v) = f(t, &x.q, &x.qd);
    let (k2q, k2v) = f(
        t + h / 2.0,
        &(x.q + k1q * (h / 2.0)),
        &(x.qd + k1v * (h / 2.0)),
    );
    let (k3q, k3v) = f(
        t + h / 2.0,
        &(x.q + k2q * (h / 2.0)),
        &(x.qd + k2v * (h / 2.0)),
    );
    let (k4q, k4v) = f(t + h, &(x.q + k3q * h), &(x.qd + k3v * h));
    JointState {
        q: x.q + (k1q + k2q * 2.0 + k3q * 2.0 + k4q) * (h / 6.0),
        qd: x.qd + (k1v + k2v * 2.0 + k3v * 2.0 + k4v) * (h / 6.0),
    }
}

/// One logged control tick.
pub struct Tick<const N: usize> {
    pub t: f64,
    pub e: Vector<N>,
    pub tau: Vector<N>,
    pub d: Vector<N>,
    pub d_hat: Option<Vector<N>>,
}

/// Where a closed-loop run starts.
#[derive(Clone, Copy, PartialEq, Eq)]
pub enum Start {
    /// At the reference's initial position and velocity (`S(0) = 0`).
    OnReference,
    /// At rest at the reference's initial position (the paper's start: `S(0) = -q'_m(0)`).
    AtRest,
}

/// Runs `ctl` against `plant` for `duration_s` at `dt_s` per tick (RK4 sub-steps, ZOH torque).
pub fn closed_loop<C: Controller<N>, D: Dynamics<N>, const N: usize>(
    ctl: &mut C,
    plant: &D,
    reference: &dyn Fn(f64) -> MasterSample<N>,
    disturbance: &dyn Fn(f64) -> Vector<N>,
    dt_s: f64,
    duration_s: f64,
    start: Start,
) -> Vec<Tick<N>> {
    const SUBSTEPS: usize = 4;
    let r0 = reference(0.0);
    let mut x = match start {
        Start::OnReference => JointState { q: r0.q, qd: r0.qd },
        Start::AtRest => JointState::at_rest(r0.q),
    };
    ctl.reset(&x);
    let ticks = (duration_s / dt_s).round() as usize;
    let mut log = Vec::with_capacity(ticks);
    for k in 0..ticks {
        let t = k as f64 * dt_s;
        let out = ctl.step(&x, &reference(t));
        assert!(out.fault.is_none(), "fault {:?} at t = {t}", out.fault);
        log.push(Tick {
            t,
            e: out.e,
            tau: out.tau,
            d: disturbance(t),
            d_hat: out.d_hat,
        });
        let h = dt_s / SUBSTEPS as f64;
        for j in 0..SUBSTEPS {
            x = rk4(plant, &x, &out.tau, disturbance, t + j as f64 * h, h);
        }
    }
    log
}

/// Largest `|e_i|` over the ticks with `t >= from_s`.
pub fn max_abs_error<const N: usize>(log: &[Tick<N>], from_s: f64) -> f64 {
    log.iter()
        .filter(|tick| tick.t >= from_s)
        .map(|tick| tick.e.amax())
        .fold(0.0, f64::max)
}

/// The paper's master: `q_m = 0.5 sin t` on every joint.
pub fn sine_master<const N: usize>(t: f64) -> MasterSample<N> {
    MasterSample {
        q: Vector::<N>::repeat(0.5 * t.sin()),
        qd: Vector::<N>::repeat(0.5 * t.cos()),
        qdd: Vector::<N>::repeat(-0.5 * t.sin()),
    }
}

/// [`sine_master`] at `t_ns` nanoseconds.
pub fn sine_master_at_ns<const N: usize>(t_ns: i64) -> MasterSample<N> {
    sine_master(t_ns as f64 * 1e-9)
}

/// Master sample `seq`, sent at its own tick `t_ns` (the link adds no delay).
pub fn master_arrival<const N: usize>(
    seq: u64,
    t_ns: i64,
    sample: MasterSample<N>,
) -> MasterArrival<N> {
    MasterArrival {
        seq,
        t_send_ns: t_ns,
        t_tick_ns: t_ns,
        sample,
    }
}

/// Plant state `seq`, measured and sent at its tick `t_ns`, with no force reading.
pub fn state_arrival<const N: usize>(seq: u64, t_ns: i64, state: JointState<N>) -> StateArrival<N> {
    StateArrival {
        seq,
        t_send_ns: t_ns,
        t_tick_ns: t_ns,
        state,
        force_n: 0.0,
    }
}

/// The gains of Exp. 3: Lambda = 150 1/s, delta = 0.2 N m, `sgn` switching.
pub fn exp3_gains() -> SmcGains<2> {
    SmcGains {
        lambda: Vector::<2>::new(150.0, 150.0),
        switching_gain: 0.2,
        switching: Switching::Sign,
    }
}

/// Exp. 3's `X = [0.02 0 -0.02 0.02]^T` read row-major (the default).
pub fn x_row_major() -> Matrix<2> {
    Matrix::<2>::new(0.02, 0.0, -0.02, 0.02)
}

/// The SMC-DOB of Exp. 3 (its gains and `X`, 1 kHz, no torque limit) on the exact model.
pub fn exp3_smc_dob() -> SmcDob<TwoLinkArm, 2> {
    SmcDob::new(
        TwoLinkArm::PAPER,
        exp3_gains(),
        x_row_major(),
        1e-3,
        TorqueLimit::off(),
    )
    .expect("valid")
}
