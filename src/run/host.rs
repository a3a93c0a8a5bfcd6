//! What differs between the hosts of a run (`teleop run` on one machine, `teleop
//! console` and `teleop patient` on two), and what a run leaves when its processes ended.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use shm_bridge::Instance;

use super::supervisor::{Ending, Supervision};
use super::{ROLES, remove_shared_memory};
use crate::scenario::{self, ArmDynamics};

/// What differs between `teleop run`, `teleop console` and `teleop patient`: which of
/// the three processes this host starts, under which iceoryx2 instance, and what runs
/// beside them (the master link's gateways, the handshake with the other host).
pub(crate) trait Host {
    /// The roles this host starts, in start order (a subset of [`ROLES`]).
    fn roles(&self) -> &'static [&'static str] {
        &ROLES
    }
    /// The iceoryx2 instance of `role`'s process.
    fn instance_of(&self, _role: &str, run: &Instance) -> Instance {
        run.clone()
    }
    /// Before the processes start: returns tick 0 in the local CLOCK_MONOTONIC
    /// (`proposed_t0_ns` unless the host agrees another with a peer). `Err((why, code))`
    /// ends the run before anything started. Generic in the scenario's arm: the gateways
    /// carry its `N` joints.
    fn start<const N: usize, D: ArmDynamics<N>>(
        &mut self,
        _sc: &scenario::Scenario<N, D>,
        _run: &Instance,
        proposed_t0_ns: i64,
    ) -> Result<i64, (String, u8)> {
        Ok(proposed_t0_ns)
    }
    /// When [`Host::start`] failed: stops what it started (nothing of the run remains).
    fn abort(&mut self) {}
    /// After every process ended, before the shared memory is removed and the summary
    /// made: stops what [`Host::start`] started; what went wrong, as problems of the run.
    fn finish(&mut self, _out_dir: &Path, _s: &Supervision) -> Vec<String> {
        Vec::new()
    }
}

/// A run whose processes have ended and whose shared memory is removed.
pub(crate) struct Launched {
    pub scenario: scenario::AnyScenario,
    pub instance: Instance,
    pub out_dir: PathBuf,
    pub supervision: Supervision,
    pub problems: Vec<String>,
}

impl Launched {
    /// The exit code, given whether the summary found the run ok.
    pub fn exit_code(&self, ok: bool) -> ExitCode {
        match self.supervision.ending {
            Ending::Interrupted => ExitCode::from(130),
            Ending::Completed if ok => ExitCode::SUCCESS,
            _ => ExitCode::from(1),
        }
    }
}

/// The distinct instances of `host`'s processes, the run's own first.
pub(super) fn instances(host: &impl Host, run: &Instance) -> Vec<Instance> {
    let mut v = vec![run.clone()];
    for role in ROLES {
        let i = host.instance_of(role, run);
        if v.iter().all(|x| x.name() != i.name()) {
            v.push(i);
        }
    }
    v
}

/// Removes the shared memory of every instance in `instances`; what went wrong.
pub(super) fn remove_all(instances: &[Instance]) -> Vec<String> {
    instances.iter().flat_map(remove_shared_memory).collect()
}
