//! The master process's cycle in one process, for `teleop sim` and the timing replay:
//! [`SimMaster::cycle`] is master cycle `k` (step the master to `t_k` with the feedback
//! held, then read the feedback delayed by `T_s(t_k)`, which the arm holds until the next
//! cycle), and [`SimMaster::forward`] is the controller's cycle `k` sending the newest
//! state's measured force. The feedback path exists in surgeon mode only: the scripted
//! master does not feel it.
//!
//! The master process runs its cycle before the controller's (`t_k` against `t_k +
//! offset`), so cycle `k` reads what controller cycles before `k` forwarded; call
//! `cycle(k)` before `forward(k)`.
//!
//! ```
//! use teleop::scenario::{self, Overrides};
//! use teleop::wiring::{MasterMode, SimMaster};
//! let sc = scenario::load("paper-sim-smc-dob", &Overrides::simulated()).expect("built-in");
//! let mut master = SimMaster::new(&sc, MasterMode::Scripted).expect("valid");
//! let q_d = sc.master.clone();
//! use plant_sim::MasterTrajectory;
//! assert_eq!(master.cycle(7).expect("finite").q, q_d.sample(0.007).q);
//! ```

use plant_sim::PlantError;
use rt_core::{MasterSample, Vector};

use super::world::TASK_DIM;
use super::{FeedbackPath, MasterMode, MasterMotion, SimError};
use crate::scenario::{ArmDynamics, JOINTS, Scenario};

/// The master and its feedback path, stepped in process.
pub struct SimMaster<const N: usize = JOINTS> {
    motion: MasterMotion<N>,
    feedback: Option<FeedbackPath<N>>,
    /// What the last cycle read, held on the arm until the next (task frame).
    held: Vector<TASK_DIM>,
}

impl<const N: usize> SimMaster<N> {
    /// The scenario's master in `mode`.
    pub fn new<D: ArmDynamics<N>>(sc: &Scenario<N, D>, mode: MasterMode) -> Result<Self, SimError> {
        let motion =
            MasterMotion::new(sc, mode).map_err(|e| SimError::Setup(format!("master arm: {e}")))?;
        let feedback = match mode {
            MasterMode::Scripted => None,
            MasterMode::Surgeon => Some(FeedbackPath::new(sc)?),
        };
        Ok(Self {
            motion,
            feedback,
            held: Vector::zeros(),
        })
    }

    /// Master cycle `k`: its sample at `t_k`.
    pub fn cycle(&mut self, k: u64) -> Result<MasterSample<N>, PlantError> {
        let sample = self.motion.step_to(k, &self.held)?;
        if let Some(f) = &mut self.feedback {
            self.held = f.read(k);
        }
        Ok(sample)
    }

    /// Controller cycle `k` forwards `force_n`, the newest state's measured force.
    pub fn forward(&mut self, k: u64, force_n: &Vector<TASK_DIM>) {
        if let Some(f) = &mut self.feedback {
            f.forward(k, force_n);
        }
    }
}
