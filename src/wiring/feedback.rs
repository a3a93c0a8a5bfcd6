//! The force-feedback path from the tip to the surgeon's hand: the plant measures the
//! force at its state and sends it with the state; the controller's cycle `k` forwards
//! the newest state's measurement as `ForceFeedback(seq = k)`; the master keys it by its
//! tick stamp `t_k` in a [`FeedbackLink`] and reads it delayed by `T_s(t_k)` (the
//! scenario's delay, as `q_m(t - T_m(t))` on the way there); the master arm holds what it
//! read at tick `k` over `[t_k, t_{k+1}]` ([`crate::wiring::MasterMotion`]).
//!
//! The master process builds its link with [`feedback_link`]; `teleop sim` and the timing
//! replay run the whole path in process with [`FeedbackPath`] (through
//! [`crate::wiring::SimMaster`]).
//!
//! ```
//! use teleop::scenario::{self, DelayOverride, Overrides};
//! use teleop::wiring::FeedbackPath;
//! let o = Overrides { delay: Some(DelayOverride::ConstantS(0.1)), ..Overrides::simulated() };
//! let sc = scenario::load("paper-sim-smc-dob", &o).expect("built-in");
//! let mut path = FeedbackPath::new(&sc).expect("valid");
//! let push = rt_core::Vector::<2>::new(0.0, 3.0);
//! for k in 0..200 {
//!     let felt = path.read(k);
//!     // Tick k's force reaches the master 100 ticks (0.1 s) later.
//!     assert_eq!(felt, if k >= 150 { push } else { rt_core::Vector::zeros() });
//!     path.forward(k, &if k >= 50 { push } else { rt_core::Vector::zeros() });
//! }
//! ```

use rt_core::pipeline::line_horizon_ns;
use rt_core::{CoreError, DelayLine, DelayProfile, Vector};
use shm_bridge::{ForceFeedback, Message};

use super::SimError;
use super::world::{TASK_DIM, resize};
use crate::scenario::{JOINTS, Scenario};

/// Samples the master's feedback link holds at most: 16.4 s at 1 kHz (the processes'
/// limit on the emulated delay is the same).
pub const FEEDBACK_LINK_CAPACITY: usize = 16_384;

/// The master's delayed view of the force feedback: at tick time `t` the newest sample
/// stamped at or before `t - T_s(t)` (the paper's delay, as `shm_bridge::DelayedLink`
/// emulates it without jitter), zero force before the first. Its line keeps the
/// scenario's `master_lookahead_periods` beyond the maximum delay, as the pipeline's
/// does: a master cycle that runs late, when the controller has already forwarded
/// newer ticks, still reads exactly `F(t_k - T_s(t_k))` (with a line of the delay alone
/// the sample it needs would be gone, and it would read one too new).
///
/// The wire's `force` of an `N`-joint run carries the task-frame force in its first
/// [`TASK_DIM`] entries (see [`resize`]).
pub struct FeedbackLink<const N: usize = JOINTS> {
    line: DelayLine<ForceFeedback<N>, FEEDBACK_LINK_CAPACITY>,
    delay: DelayProfile,
    epoch_ns: i64,
}

impl<const N: usize> FeedbackLink<N> {
    /// Hands over one feedback sample, stamped with the tick time it stands for (a stamp
    /// not after the newest one is dropped: the master's guard rejects those first).
    pub fn arrive(&mut self, f: ForceFeedback<N>) {
        let _ = self.line.push(f.t_send_ns(), f);
    }

    /// The feedback the master reads at tick time `now_ns`.
    pub fn output_at(&self, now_ns: i64) -> ForceFeedback<N> {
        let delay_ns = self.delay.delay_ns(now_ns - self.epoch_ns);
        self.line.sample_at(now_ns.saturating_sub(delay_ns))
    }
}

/// The feedback link of a run whose tick 0 is at `epoch_ns` with ticks of `period_ns`:
/// the scenario's delay `T_s`.
pub fn feedback_link<const N: usize, D>(
    sc: &Scenario<N, D>,
    period_ns: i64,
    epoch_ns: i64,
) -> Result<Box<FeedbackLink<N>>, CoreError> {
    let initial = ForceFeedback::from_force(&Vector::<N>::zeros());
    let horizon_ns = line_horizon_ns(
        sc.delay.profile.max_delay_ns(),
        period_ns,
        sc.safety.master_lookahead_periods(),
    );
    Ok(Box::new(FeedbackLink {
        line: DelayLine::new(initial, horizon_ns, period_ns)?,
        delay: sc.delay.profile.clone(),
        epoch_ns,
    }))
}

/// The feedback path in one process, on the simulator's tick grid (tick 0 at 0 ns).
pub struct FeedbackPath<const N: usize = JOINTS> {
    link: Box<FeedbackLink<N>>,
    period_ns: i64,
    force_max_n: f64,
}

impl<const N: usize> FeedbackPath<N> {
    /// The path of the scenario.
    pub fn new<D>(sc: &Scenario<N, D>) -> Result<Self, SimError> {
        Ok(Self {
            link: feedback_link(sc, sc.run.period_ns, 0)
                .map_err(|e| SimError::Setup(format!("delay emulation: {e}")))?,
            period_ns: sc.run.period_ns,
            force_max_n: sc.limits.force_max_n,
        })
    }

    /// The controller's cycle `k` forwards `force_n`, the newest state's measurement. The
    /// master keeps it if its guard does: finite and within `[limits] force_n` (the
    /// guard's sequence check always passes here, cycles come in tick order).
    pub fn forward(&mut self, k: u64, force_n: &Vector<TASK_DIM>) {
        if force_n.iter().any(|v| !v.is_finite()) || force_n.norm() > self.force_max_n {
            return;
        }
        let mut f = ForceFeedback::from_force(&resize::<TASK_DIM, N>(force_n));
        f.set_stamp(k, k as i64 * self.period_ns);
        self.link.arrive(f);
    }

    /// The master's cycle `k` reads the feedback delayed by `T_s(t_k)`.
    pub fn read(&mut self, k: u64) -> Vector<TASK_DIM> {
        resize(&self.link.output_at(k as i64 * self.period_ns).force())
    }
}
