//! Shared test helpers: a run instance of its own per test, the check that a finished run
//! leaves nothing behind, the ports of a plant-controller loop, and a test binary that runs
//! one of its own tests as a child process.
// Not every test binary uses every helper.
#![allow(dead_code)]

use std::path::PathBuf;
use std::process::Command;

use shm_bridge::{Bridge, Instance, Publisher, SlaveState, Subscriber, TorqueCommand};

/// A run instance named `{binary}-{test}-{pid}`, so that test binaries and tests running at
/// the same time never share services.
pub fn instance(binary: &str, test: &str) -> Instance {
    Instance::new(&format!("{binary}-{test}-{}", std::process::id())).expect("valid name")
}

/// Removes the run and checks that none of its files is left.
pub fn finish(run: &Instance) {
    run.remove().expect("cleanup");
    assert_eq!(
        run.leftover_files(),
        Vec::<PathBuf>::new(),
        "files left under {}",
        run.file_prefix()
    );
}

/// The two nodes of a 2-joint plant-controller loop on one run, and its four ports: the
/// plant publishes states and receives torques, the controller the other way round.
pub struct SlaveLoop {
    pub state_tx: Publisher<SlaveState<2>>,
    pub state_rx: Subscriber<SlaveState<2>>,
    pub torque_tx: Publisher<TorqueCommand<2>>,
    pub torque_rx: Subscriber<TorqueCommand<2>>,
    // Fields drop in this order: the ports before their nodes.
    pub plant: Bridge,
    pub controller: Bridge,
}

/// Opens the nodes `plant` and `controller` of `run` and the ports of a [`SlaveLoop`].
pub fn slave_loop(run: &Instance) -> SlaveLoop {
    let plant = Bridge::open(run, "plant").expect("node");
    let controller = Bridge::open(run, "controller").expect("node");
    SlaveLoop {
        state_tx: plant.publisher().expect("publisher"),
        state_rx: controller.subscriber().expect("subscriber"),
        torque_tx: controller.publisher().expect("publisher"),
        torque_rx: plant.subscriber().expect("subscriber"),
        plant,
        controller,
    }
}

/// This test binary running only its test `test`, as a child process, with the name of
/// `run` in the environment variable `var` (read back there by [`in_child`]).
pub fn child_test(test: &str, var: &str, run: &Instance) -> Command {
    let mut cmd = Command::new(std::env::current_exe().expect("test binary path"));
    cmd.args(["--exact", test, "--nocapture", "--test-threads=1"])
        .env(var, run.name());
    cmd
}

/// The child's side of [`child_test`]: `body` with the node `node` opened on the run named
/// in `var`. In a normal test run (`var` unset) the child's test has nothing to do, and
/// `body` does not run.
pub fn in_child(var: &str, node: &str, body: impl FnOnce(Bridge)) {
    let Ok(name) = std::env::var(var) else {
        return;
    };
    let run = Instance::new(&name).expect("valid name");
    body(Bridge::open(&run, node).expect("node"));
}
