//! The force-feedback path from the tip to the surgeon's hand: the plant measures the
//! force at its state and sends it with the state; the controller's cycle `k` forwards
//! the newest state's measurement as `ForceFeedback(seq = k)`; the master keys it by its
//! tick stamp `t_k` in a [`FeedbackLink`] and reads it delayed by `T_s(t_k)` (the
//! scenario's delay, as `q_m(t - T_m(t))` on the way there); the master arm holds what it
//! read at tick `k` over `[t_k, t_{k+1}]` ([`crate::wiring::MasterMotion`]).
//!
//! The master process builds its link with [`feedback_link`]; `teleop sim` and the timing
//! replay run the whole path in process with [`FeedbackPath`].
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

use rt_core::Vector;
use shm_bridge::{
    BridgeError, DelaySchedule, DelayedLink, ForceFeedback, Impairment, LinkConfig, Message,
};

use super::SimError;
use crate::scenario::{JOINTS, Scenario};

/// Samples the master's feedback link holds: the delay line of 16.4 s at 1 kHz (the
/// processes' limit on the emulated delay is the same).
pub const FEEDBACK_LINK_CAPACITY: usize = 16_384;

/// The master's delayed view of the force feedback.
pub type FeedbackLink = DelayedLink<ForceFeedback<JOINTS>, FEEDBACK_LINK_CAPACITY>;

/// The feedback link of a run whose tick 0 is at `epoch_ns` with ticks of `period_ns`:
/// the scenario's delay `T_s`, no impairment, zero force before the first sample.
pub fn feedback_link(
    sc: &Scenario,
    period_ns: i64,
    epoch_ns: i64,
) -> Result<Box<FeedbackLink>, BridgeError> {
    let initial = ForceFeedback::from_force(&Vector::<JOINTS>::zeros());
    let link = FeedbackLink::new(
        initial,
        LinkConfig {
            schedule: DelaySchedule::Profile(sc.delay.clone()),
            impairment: Impairment::NONE,
            period_ns,
            epoch_ns,
        },
    )?;
    Ok(Box::new(link))
}

/// The feedback path in one process, on the simulator's tick grid (tick 0 at 0 ns).
pub struct FeedbackPath {
    link: Box<FeedbackLink>,
    period_ns: i64,
    force_max_n: f64,
}

impl FeedbackPath {
    /// The path of the scenario.
    pub fn new(sc: &Scenario) -> Result<Self, SimError> {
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
    pub fn forward(&mut self, k: u64, force_n: &Vector<JOINTS>) {
        if force_n.iter().any(|v| !v.is_finite()) || force_n.norm() > self.force_max_n {
            return;
        }
        let mut f = ForceFeedback::from_force(force_n);
        f.set_stamp(k, k as i64 * self.period_ns);
        self.link.arrive(f);
    }

    /// The master's cycle `k` reads the feedback delayed by `T_s(t_k)`.
    pub fn read(&mut self, k: u64) -> Vector<JOINTS> {
        self.link.output_at(k as i64 * self.period_ns).force()
    }
}
