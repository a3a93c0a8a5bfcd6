//! How the master moves (`--master-mode`): the scenario's scripted trajectory, or a
//! simulated master arm (`plant_sim::MasterArm`, the paper's arm, eq. 1) held by the
//! surgeon model of eq. 17 that wants to follow that trajectory, with the delayed
//! measured force acting on it through `J_m^T`.
//!
//! [`MasterMotion::step_to`] gives the master's sample at tick `k`: the scripted
//! `q_d(t_k)`, or the arm integrated from `t_{k-1}` to `t_k` with the feedback read at
//! tick `k - 1` held, for every tick since the last call (a skipped master cycle does not
//! stop the arm: the feedback of the last cycle that ran stays held). The master process,
//! `teleop sim` and the timing replay all step the master with it.
//!
//! ```
//! use teleop::scenario::{self, Overrides};
//! use teleop::wiring::{MasterMode, MasterMotion};
//! let sc = scenario::load("paper-sim-smc-dob", &Overrides::simulated()).expect("built-in");
//! let no_force = rt_core::Vector::<2>::zeros();
//! let mut scripted = MasterMotion::new(&sc, MasterMode::Scripted).expect("valid");
//! let mut surgeon = MasterMotion::new(&sc, MasterMode::Surgeon).expect("valid");
//! let q_d = scripted.step_to(500, &no_force).expect("finite").q;
//! let q_m = surgeon.step_to(500, &no_force).expect("finite").q;
//! // The surgeon's arm follows the trajectory, but not exactly.
//! assert!((q_m - q_d).norm() > 0.0 && (q_m - q_d).norm() < 0.05);
//! ```

use plant_sim::surgeon::{Surgeon, SurgeonGains};
use plant_sim::{MasterArm, MasterTrajectory, PlantError, Trajectory};
use rt_core::{MasterSample, TwoLinkArm, Vector};

use super::world::{TASK_DIM, resize};
use crate::scenario::{ArmDynamics, JOINTS, Scenario};

/// How the master moves.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum MasterMode {
    /// `q_m = q_d`: the scenario's trajectory, as in the paper's simulation.
    #[default]
    Scripted,
    /// A simulated master arm held by the surgeon model (eq. 17), with force feedback.
    Surgeon,
}

impl MasterMode {
    /// `"scripted"` or `"surgeon"`.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Scripted => "scripted",
            Self::Surgeon => "surgeon",
        }
    }
}

type Desired = Box<dyn Fn(f64) -> MasterSample<JOINTS> + Send>;

/// The master's motion source: the surgeon's master arm is the paper's (2 joints).
enum Source<const N: usize> {
    Scripted(Trajectory<N>),
    Surgeon(Box<MasterArm<TwoLinkArm, Desired, JOINTS, 2>>),
}

/// The master of a scenario, stepped tick by tick.
pub struct MasterMotion<const N: usize = JOINTS> {
    source: Source<N>,
    period_ns: i64,
    /// The tick the master arm's state belongs to.
    arm_tick: u64,
    /// The sample of the last tick stepped to.
    current: MasterSample<N>,
}

/// A 2-joint sample as one of `N` joints (the identity for the paper's arm, the only one
/// with a master arm).
fn widen<const A: usize, const B: usize>(s: &MasterSample<A>) -> MasterSample<B> {
    MasterSample {
        q: resize(&s.q),
        qd: resize(&s.qd),
        qdd: resize(&s.qdd),
    }
}

impl<const N: usize> MasterMotion<N> {
    /// The scenario's master in `mode`; the surgeon's arm starts at rest at the master's
    /// rest position. The surgeon's master arm is the paper's two-link arm: only for a
    /// scenario of that arm.
    pub fn new<D: ArmDynamics<N>>(sc: &Scenario<N, D>, mode: MasterMode) -> Result<Self, String> {
        let source = match (mode, sc.arm.truth.paper_arm()) {
            (MasterMode::Scripted, _) => Source::Scripted(sc.master.clone()),
            (MasterMode::Surgeon, None) => {
                return Err(format!(
                    "--master-mode surgeon: the master arm is the paper's 2-link arm; scenario {} has the {N}-joint arm {} (use --master-mode scripted)",
                    sc.name, sc.arm.name
                ));
            }
            (MasterMode::Surgeon, Some(arm)) => {
                let trajectory = sc.master.clone();
                let desired: Desired = Box::new(move |t| widen(&trajectory.sample(t)));
                let surgeon =
                    Surgeon::new(SurgeonGains::DEFAULT, desired).map_err(|e| e.to_string())?;
                let rest = resize(&sc.master_rest.q);
                let arm = MasterArm::new(arm, surgeon, rest).map_err(|e| e.to_string())?;
                Source::Surgeon(Box::new(arm))
            }
        };
        let current = match &source {
            Source::Scripted(t) => t.sample(0.0),
            Source::Surgeon(a) => MasterSample::at_rest(resize(&a.state().q)),
        };
        Ok(Self {
            source,
            period_ns: sc.run.period_ns,
            arm_tick: 0,
            current,
        })
    }

    /// The master's sample at tick `k` (not before the last tick stepped to): scripted,
    /// the trajectory at `t_k`; surgeon, the arm integrated over every tick up to `t_k`
    /// with `feedback_n` (the delayed measured force, task frame, N) held.
    pub fn step_to(
        &mut self,
        k: u64,
        feedback_n: &Vector<TASK_DIM>,
    ) -> Result<MasterSample<N>, PlantError> {
        let period_ns = self.period_ns;
        match &mut self.source {
            Source::Scripted(t) => self.current = t.sample(crate::ticks::tick_s(k, period_ns)),
            Source::Surgeon(arm) => {
                let dt_s = crate::ticks::period_s(period_ns);
                while self.arm_tick < k {
                    let t_s = crate::ticks::tick_s(self.arm_tick, period_ns);
                    self.current = widen(&arm.step(t_s, dt_s, feedback_n)?);
                    self.arm_tick += 1;
                }
            }
        }
        Ok(self.current)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::Overrides;

    fn surgeon() -> MasterMotion {
        let sc =
            crate::scenario::load("paper-sim-smc-dob", &Overrides::simulated()).expect("built-in");
        MasterMotion::new(&sc, MasterMode::Surgeon).expect("valid")
    }

    #[test]
    fn a_skipped_tick_is_integrated_with_the_feedback_held() {
        let (f, g) = (Vector::<2>::new(0.0, 3.0), Vector::<2>::new(1.0, -2.0));
        let mut held = surgeon();
        held.step_to(100, &f).expect("finite");
        // Ticks 100 -> 101 -> 102 in one call (cycle 101 skipped): f over both.
        let skipped = held.step_to(102, &f).expect("finite");
        let mut each = surgeon();
        each.step_to(100, &f).expect("finite");
        each.step_to(101, &f).expect("finite");
        assert_eq!(each.step_to(102, &f).expect("finite"), skipped);
        // A cycle 101 that ran would have read another force: a different sample.
        let mut read = surgeon();
        read.step_to(100, &f).expect("finite");
        read.step_to(101, &f).expect("finite");
        assert_ne!(read.step_to(102, &g).expect("finite"), skipped);
    }

    #[test]
    fn stepping_to_the_same_tick_again_changes_nothing() {
        let f = Vector::<2>::new(0.0, 3.0);
        let mut m = surgeon();
        let a = m.step_to(50, &f).expect("finite");
        assert_eq!(m.step_to(50, &Vector::zeros()).expect("finite"), a);
    }
}
