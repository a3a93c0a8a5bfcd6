//! The controller's cycle allocates nothing with the zenoh gateways as its master-side
//! peers, as in `teleop run --master-link zenoh`: a console and a patient gateway
//! (`teleop::gateway`, started as `src/remote/local.rs` starts them: two zenoh sessions
//! on a localhost TCP port, the console listening, `Clock::Monotonic`) relay between two
//! iceoryx2 instances in this process. The master's commands are published on the
//! console instance, cross zenoh and reach the controller on the patient instance; its
//! force feedback crosses back. A per-thread counting allocator counts the allocations
//! of the controller's thread in `ControllerCycle::step_recorded` over 3000 ticks paced
//! in real time (plus the few ticks that take the last samples still crossing): zero,
//! while zenoh and the gateways allocate on their own threads. The test also checks that
//! every master sample crossed and was used (received in sequence, accepted by the
//! guards, tracking live after the delay), that the force feedback arrived on the console
//! instance, and that the gateways' reports count what crossed. For the paper's 2-joint
//! arm and for the 6-joint PUMA 560 of `puma560-smc-dob` (4 kHz).
//!
//! Its own test binary: the global allocator below counts for this file only.
#![cfg(feature = "zenoh")] // the master link over zenoh; on by default

use std::time::Duration;

use rt_core::pipeline::SlaveMode;
use rt_core::{JointState, MasterSample, Vector};
use shm_bridge::{
    Bridge, ForceFeedback, Instance, MasterCommand, Message, Port, SlaveState, TorqueCommand,
    monotonic_ns,
};
use teleop::gateway::{self, GatewayReport, Keys};
use teleop::process::controller::{ControllerCycle, Row};
use teleop::recording::Entry;
use teleop::remote::local;
use teleop::scenario::{ArmDynamics, Scenario};

#[path = "common/arm.rs"]
mod arm;

#[global_allocator]
static ALLOC: alloc_probe::CountingAllocator = alloc_probe::CountingAllocator::new();

fn allocations_on_this_thread() -> u64 {
    alloc_probe::allocations_on_this_thread()
}

/// Ticks with a master sample each.
const TICKS: u64 = 3000;

/// Ticks, at most, the controller goes on stepping after the last master sample was
/// sent, for the samples still crossing, one every [`DRAIN_PACE_NS`]: about 1 s, against
/// a crossing of 2.07 ms at most in `teleop run --master-link zenoh` on this VM
/// (docs/transport.md) and a p99 of 41 ms seen here on the 2 cores under a load average
/// of 6. Fewer ticks than the controller's master freshness allows without a new sample
/// (its 20 stale periods plus the 1 s or 0.1 s delay, the 50 ms hold and the 500 ms stop:
/// 1570 ticks at 1 kHz, 2620 at 4 kHz).
const DRAIN_TICKS: u64 = 1000;
/// The pace of those ticks, ns.
const DRAIN_PACE_NS: i64 = 1_000_000;

arm::zero_allocation_tests! {
    check: through_gateways,
    paper: the_controller_cycle_allocates_nothing_with_the_gateways_as_its_peers,
    puma: the_6_joint_controller_cycle_allocates_nothing_with_the_gateways_as_its_peers,
}

fn sleep_until(t_ns: i64) {
    let d = t_ns - monotonic_ns();
    if d > 0 {
        std::thread::sleep(Duration::from_nanos(d as u64));
    }
}

fn through_gateways<const N: usize, D: ArmDynamics<N>>(sc: &Scenario<N, D>, tag: &str) {
    let name = format!("t-gw-alloc-{tag}-{}", std::process::id());
    let patient = Instance::new(&name).expect("valid name");
    let console = local::console_instance(&patient);
    let keys = Keys::new(&name).expect("valid link name");
    let period = sc.run.period_ns;
    // Tick 0 ahead, as a run picks it before it starts its gateways: time for the
    // sessions to connect and for the clock probes.
    let t0 = monotonic_ns() + 3_000_000_000;
    let listen = local::free_local_endpoint().expect("a free port");
    let mut gateways = Vec::new();
    local::start_gateways(
        sc,
        &keys,
        (&console, &patient),
        (&listen, t0),
        &mut gateways,
    )
    .expect("the gateways start");
    {
        // The master's ends on the console instance, the plant's on the patient's.
        let console_peers = Bridge::open(&console, "master").expect("node");
        let patient_peers = Bridge::open(&patient, "plant").expect("node");
        // The scripted plant below does not follow the delayed reference (its error goes
        // beyond the default 0.02 rad window): this test studies allocations, so the
        // window is opened wide, or the following-error stop would end the tracking.
        let mut sc = sc.clone();
        sc.safety.following_error.window_rad = Vector::repeat(100.0);
        let sc = &sc;
        let mut cycle = ControllerCycle::new(sc, &patient, t0, 20).expect("controller cycle");
        let master_tx = console_peers
            .publisher::<MasterCommand<N>>()
            .expect("service");
        let feedback_rx = console_peers
            .subscriber::<ForceFeedback<N>>()
            .expect("service");
        let state_tx = patient_peers.publisher::<SlaveState<N>>().expect("service");
        let torque_rx = patient_peers
            .subscriber::<TorqueCommand<N>>()
            .expect("service");
        // The controller's master_cmd publisher and force_feedback subscriber are the
        // patient gateway's; the master's peers are the console gateway's.
        let deadline = monotonic_ns() + 5_000_000_000;
        let missing = cycle.connect(deadline).expect("connect");
        assert!(
            missing.is_empty(),
            "the controller has no peer on {missing:?}"
        );
        let ports = [&master_tx as &dyn Port, &feedback_rx, &state_tx, &torque_rx];
        let missing = shm_bridge::connect_all(&ports, deadline).expect("connect");
        assert!(missing.is_empty(), "the peers have no peer on {missing:?}");
        // As the run does before tick 0: the zenoh link carries the clock probes.
        teleop::remote::handshake::wait_for_offset(&gateways[1].shared, t0)
            .expect("clock probes answered over zenoh");

        let mut masters_recorded = 0u64;
        let mut feedback_seen = 0u64;
        let mut total = 0u64;
        // Tick k at `at` (late if the thread is late: then more has crossed): the
        // master's sample k on the console instance, the plant's state k on the
        // patient's, then the counted step, which takes every master sample relayed by
        // now.
        let mut tick = |cycle: &mut ControllerCycle<N, D>, k: u64, at: i64, master: bool| {
            sleep_until(at);
            let t_s = k as f64 * period as f64 * 1e-9;
            let q = Vector::<N>::repeat(0.5 * t_s.sin());
            if master {
                let mut m = MasterCommand::from_sample(&MasterSample::at_rest(q));
                m.set_stamp(k, monotonic_ns());
                master_tx.send_as_is(m).expect("send");
            }
            let mut s = SlaveState::from_state(&JointState::at_rest(q * 0.99), &Vector::zeros());
            s.set_stamp(k, monotonic_ns());
            state_tx.send_as_is(s).expect("send");
            let before = allocations_on_this_thread();
            let row = cycle
                .step_recorded(k, &mut |e| {
                    if matches!(e, Entry::Master { .. }) {
                        masters_recorded += 1;
                    }
                })
                .expect("fresh peers");
            total += allocations_on_this_thread() - before;
            while feedback_rx.receive().expect("receive").is_some() {
                feedback_seen += 1;
            }
            let tau = torque_rx.receive().expect("receive").expect("a torque");
            assert_eq!(tau.answers_seq, k);
            row.expect("a state")
        };
        let mut modes = Vec::with_capacity(TICKS as usize);
        for k in 0..TICKS {
            let row: Row<N> = tick(&mut cycle, k, t0 + k as i64 * period, true);
            assert_eq!(row.k, k);
            modes.push(row.mode);
        }
        // Missing now are only the samples still crossing (zenoh blocks rather than
        // drops, and an iceoryx2 queue holds 2048 samples, seconds of a starved gateway):
        // the controller steps on, without new master samples, until it has them all
        // or DRAIN_TICKS have passed. So none may be missing at the end.
        let mut k = TICKS;
        while cycle.master_seq().received < TICKS && k < TICKS + DRAIN_TICKS {
            tick(&mut cycle, k, monotonic_ns() + DRAIN_PACE_NS, false);
            k += 1;
        }
        let steps = k;
        assert_eq!(
            total, 0,
            "the controller cycle allocated {total} times in {steps} ticks with the gateways as its peers"
        );

        let seq = cycle.master_seq();
        assert_eq!(
            (seq.received, seq.gaps, seq.duplicates, seq.out_of_order),
            (TICKS, 0, 0, 0),
            "every master sample crossed zenoh once, in order ({steps} ticks stepped)"
        );
        assert_eq!(masters_recorded, TICKS);
        let counters = cycle.pipeline_counters();
        assert_eq!(counters.master_rejected.total(), 0, "{counters:?}");
        assert_eq!(counters.master_accepted, TICKS, "{counters:?}");
        // The relayed samples drove the tracking: live from the scenario's delay on
        // (plus a margin for the start).
        let delay_ticks = (sc.delay.profile.max_delay_ns() / period) as usize;
        let live_from = delay_ticks + 500;
        assert!(live_from < TICKS as usize);
        assert!(
            modes[live_from..]
                .iter()
                .all(|&m| m == SlaveMode::Live.code()),
            "live from tick {live_from}: {:?}",
            &modes[live_from..live_from + 10]
        );

        // The force feedback of every step crosses back to the console instance.
        let (_, out) = cycle.streams();
        let feedback_sent = out[1].sent;
        assert_eq!(out[1].stream, ForceFeedback::<N>::STREAM);
        assert_eq!(feedback_sent, steps, "one feedback per step");
        let until = monotonic_ns() + 1_000_000_000;
        while feedback_seen < feedback_sent && monotonic_ns() < until {
            while feedback_rx.receive().expect("receive").is_some() {
                feedback_seen += 1;
            }
            std::thread::sleep(Duration::from_millis(1));
        }
        assert_eq!(
            feedback_seen, feedback_sent,
            "force feedback on the console"
        );
        assert_eq!(feedback_rx.stats().lost, 0);

        let reports: Vec<GatewayReport> =
            gateways.into_iter().map(gateway::Running::stop).collect();
        let [c, p]: [GatewayReport; 2] = reports.try_into().expect("two gateways");
        for r in [&c, &p] {
            assert_eq!(r.error, None, "{r:?}");
            assert_eq!(
                (
                    r.counters.malformed,
                    r.counters.put_errors,
                    r.counters.lost_locally
                ),
                (0, 0, 0),
                "{r:?}"
            );
            assert!(r.network_delay_us.is_some(), "{r:?}");
        }
        assert_eq!(
            (c.counters.sent_out, p.counters.relayed_in),
            (TICKS, TICKS),
            "master_cmd"
        );
        assert_eq!(
            (p.counters.sent_out, c.counters.relayed_in),
            (feedback_sent, feedback_sent),
            "force_feedback"
        );
        let o = p.clock_offset_us.expect("the patient's clock estimate");
        println!(
            "{tag}: {steps} ticks, 0 allocations; master_cmd p99 {:?} us; clock offset {:.1} +- {:.1} us",
            p.network_delay_us.map(|d| d.p99),
            o.estimate,
            o.uncertainty
        );
    }
    for i in [&console, &patient] {
        i.remove().expect("cleanup");
        assert!(i.leftover_files().is_empty(), "{:?}", i.leftover_files());
    }
}
