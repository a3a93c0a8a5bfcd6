//! The controller process's cycle allocates nothing, from its first cycle on: receiving
//! the master and plant streams from shared memory, the delay emulation, the SMC-DOB
//! step, publishing the torque and the force feedback, and the switch to the safe stop
//! that the overrun escalation asks for, two blind ticks (no plant state: the state
//! predicted by the nominal model, the observer frozen), and the recording (`teleop run --record`: each
//! input and step pushed into a telemetry queue), counted by a per-thread counting
//! allocator over 3000 ticks with real iceoryx2 peers in the same process. The ports are connected
//! before tick 0 ([`ControllerCycle::connect`]), as the process does. For the paper's
//! 2-joint arm and for the 6-joint PUMA 560 of `puma560-smc-dob` (its `SerialChain<6>`).
//!
//! Its own test binary: the global allocator below counts for this file only.

use rt_core::{JointState, MasterSample, Vector};
use shm_bridge::{Bridge, Instance, MasterCommand, Message, SlaveState, TorqueCommand};
use teleop::executor::TelemetryQueue;
use teleop::process::controller::ControllerCycle;
use teleop::recording::Entry;
use teleop::scenario::{ArmDynamics, Scenario};

#[path = "common/arm.rs"]
mod arm;

#[global_allocator]
static ALLOC: alloc_probe::CountingAllocator = alloc_probe::CountingAllocator::new();

fn allocations_on_this_thread() -> u64 {
    alloc_probe::allocations_on_this_thread()
}

arm::zero_allocation_tests! {
    check: steady_state,
    paper: the_controller_cycle_allocates_nothing_from_its_first_cycle_on,
    puma: the_6_joint_controller_cycle_allocates_nothing_from_its_first_cycle_on,
}

/// The ticks without a plant state.
const BLIND: std::ops::Range<u64> = 1500..1502;

fn steady_state<const N: usize, D: ArmDynamics<N>>(sc: &Scenario<N, D>, tag: &str) {
    let name = format!("t-ctl-alloc-{tag}-{}", std::process::id());
    let instance = Instance::new(&name).expect("valid name");
    let period = sc.run.period_ns;
    {
        // The plant's and the master's ends of the streams, in this process.
        let peers = Bridge::open(&instance, "peers").expect("node");
        // The scripted plant below does not follow the delayed reference (its error goes
        // beyond the default 0.02 rad window): this test studies allocations, so the
        // window is opened wide, or the following-error stop would take over before the
        // escalation (rt-core's pipeline_alloc counts that stop's path).
        let mut sc = sc.clone();
        sc.safety.following_error.window_rad = Vector::repeat(100.0);
        let mut cycle = ControllerCycle::new(&sc, &instance, 0, 20).expect("controller cycle");
        let state_tx = peers.publisher::<SlaveState<N>>().expect("service");
        let master_tx = peers.publisher::<MasterCommand<N>>().expect("service");
        let torque_rx = peers.subscriber::<TorqueCommand<N>>().expect("service");
        let feedback_rx = peers
            .subscriber::<shm_bridge::ForceFeedback<N>>()
            .expect("service");
        // As the process does before tick 0: every port sees its peer and connects.
        let missing = cycle
            .connect(shm_bridge::monotonic_ns() + 1_000_000_000)
            .expect("connect");
        assert!(missing.is_empty(), "no peer on {missing:?}");
        for p in [
            &master_tx as &dyn shm_bridge::Port,
            &state_tx,
            &torque_rx,
            &feedback_rx,
        ] {
            p.connect().expect("peer side connects");
        }

        // The recording's path: entries pushed by copy into a telemetry queue, drained
        // outside the counted region as the monitor thread would.
        let mut queue: Box<TelemetryQueue<Entry<N>, 16384>> = Box::default();
        let (mut entries_tx, mut entries_rx) = queue.split();
        let mut recorded: Vec<Entry<N>> = Vec::with_capacity(16_000);
        let mut run = |k: u64| {
            let t_s = k as f64 * period as f64 * 1e-9;
            let q = Vector::<N>::repeat(0.5 * t_s.sin());
            let mut m = MasterCommand::from_sample(&MasterSample::at_rest(q));
            m.set_stamp(k, k as i64 * period);
            master_tx.send_as_is(m).expect("send");
            // Two blind ticks (fewer than the `rt` profile's 3 periods before the plant
            // state counts as lost): the prediction's path.
            let blind = BLIND.contains(&k);
            if !blind {
                let mut s =
                    SlaveState::from_state(&JointState::at_rest(q * 0.99), &Vector::zeros());
                s.set_stamp(k, k as i64 * period);
                state_tx.send_as_is(s).expect("send");
            }
            let before = allocations_on_this_thread();
            if k == 2000 {
                // What the controller does on the overrun escalation (in its cycle).
                cycle.request_safe_stop(rt_core::safety::StopCause::DeadlineOverruns);
            }
            let row = cycle
                .step_recorded(k, &mut |e| {
                    let _ = entries_tx.push(e);
                })
                .expect("fresh peers");
            let allocated = allocations_on_this_thread() - before;
            entries_rx.drain(|e| recorded.push(e));
            while feedback_rx.receive().expect("receive").is_some() {}
            let tau = torque_rx.receive().expect("receive").expect("a torque");
            // A blind tick answers the newest state it has.
            let answers = if blind { BLIND.start - 1 } else { k };
            assert_eq!(tau.answers_seq, answers);
            (row.expect("a state"), allocated)
        };
        // From tick 0, past the 1 s delay (the delay line wraps and evicts as in a long
        // run), and through the safe stop from tick 2000 on.
        let mut total = 0;
        let mut modes = Vec::new();
        for k in 0..3000 {
            let (row, allocated) = run(k);
            assert_eq!(row.k, k);
            modes.push(row.mode);
            total += allocated;
        }
        assert_eq!(
            total, 0,
            "the controller cycle allocated {total} times in 3000 ticks"
        );
        assert_eq!(modes[1999], 1, "live before the escalation");
        assert!(
            modes[2000..].iter().all(|&m| m == 5),
            "safe stop (overruns) after it"
        );
        // Every tick recorded its master sample, its state and its step, and the
        // escalation its safe-stop request at tick 2000.
        assert_eq!(entries_tx.lost(), 0);
        let count = |f: fn(&Entry<N>) -> bool| recorded.iter().filter(|e| f(e)).count();
        assert_eq!(count(|e| matches!(e, Entry::Master { .. })), 3000);
        assert_eq!(count(|e| matches!(e, Entry::State { .. })), 2998);
        assert_eq!(count(|e| matches!(e, Entry::Step { .. })), 3000);
        assert!(recorded.contains(&Entry::SafeStop {
            k: 2000,
            cause: rt_core::safety::StopCause::DeadlineOverruns
        }));
        assert_eq!(cycle.stale_states(), 2);
        assert_eq!(cycle.pipeline_counters().states_predicted, 2);
        assert!(
            modes[BLIND.start as usize..BLIND.end as usize]
                .iter()
                .all(|&m| m == 1)
        );
        assert_eq!(cycle.master_seq().gaps, 0);
    }
    instance.remove().expect("cleanup");
    assert!(instance.leftover_files().is_empty());
}
