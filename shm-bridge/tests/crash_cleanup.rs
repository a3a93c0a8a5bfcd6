//! A crashed run leaves shared memory behind; the next run's startup cleanup removes it.
//!
//! The crash is real: this test binary re-executes itself as a child process that opens a
//! bridge, publishes, and dies with `abort()` (no destructors run, like a SIGKILL).
use std::path::PathBuf;

use rt_core::{JointState, Vector};
use shm_bridge::{Bridge, Instance, SlaveState, TorqueCommand, cleanup_stale_runs};

mod common;

use common::{child_test, in_child};

const CHILD_ENV: &str = "SHM_BRIDGE_CRASH_CHILD_INSTANCE";

/// In the child: open the services of a plant, publish, and crash. In a normal test run
/// (variable unset) it has nothing to do.
#[test]
fn crashing_child() {
    in_child(CHILD_ENV, "plant", |plant| {
        let mut tx = plant.publisher::<SlaveState<2>>().expect("publisher");
        let _rx = plant.subscriber::<TorqueCommand<2>>().expect("subscriber");
        tx.send(SlaveState::from_state(
            &JointState::at_rest(Vector::zeros()),
            &Vector::zeros(),
        ))
        .expect("send");
        std::process::abort();
    });
}

fn crash_a_child(run: &Instance) {
    let status = child_test("crashing_child", CHILD_ENV, run)
        .output()
        .expect("spawn child");
    assert!(!status.status.success(), "the child was meant to crash");
}

fn a_crashed_run_is_cleaned_up_by_the_next_startup() {
    let crashed = Instance::new(&format!("crash-{}", std::process::id())).expect("valid name");
    crash_a_child(&crashed);
    let left = crashed.leftover_files();
    assert!(
        left.iter().any(|p| p.starts_with("/dev/shm")),
        "the crash should have left shared memory behind: {left:?}"
    );

    let report = cleanup_stale_runs();
    assert!(report.dead_nodes_removed >= 1, "{report}");
    assert!(
        report.instances.contains(&crashed.name().to_owned()),
        "{report}"
    );
    assert_eq!(
        crashed.leftover_files(),
        Vec::<PathBuf>::new(),
        "after {report}"
    );
}

/// One test, run in sequence: the stale-run scan of the first part must not race with the
/// second part's reuse of a crashed name.
#[test]
fn crashed_runs_are_cleaned_up() {
    a_crashed_run_is_cleaned_up_by_the_next_startup();
    reusing_the_name_of_a_crashed_run_works_after_its_cleanup();
}

fn reusing_the_name_of_a_crashed_run_works_after_its_cleanup() {
    let run = Instance::new(&format!("crash-reuse-{}", std::process::id())).expect("valid name");
    crash_a_child(&run);
    {
        // Opening a node runs the instance's dead-node cleanup; the stream's single
        // publisher slot, held by the dead process, is free again.
        let plant = Bridge::open(&run, "plant").expect("node");
        assert!(
            plant.startup_cleanup().dead_nodes_removed >= 1,
            "{}",
            plant.startup_cleanup()
        );
        let _tx = plant
            .publisher::<SlaveState<2>>()
            .expect("publisher slot freed");
    }
    common::finish(&run);
}
