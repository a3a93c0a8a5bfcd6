//! The hot path allocates nothing: a counting global allocator around a steady-state loop
//! of loan/write/send and receive, bare iceoryx2 and through the wrappers, plus the delay
//! emulation's `arrive` / `output_at` and the CSV table lookup.
//!
//! This is the regression test for the iceoryx2 pin: with 0.10.0 every `loan_uninit` (and
//! so `loan`, `send_copy`) made one heap allocation (an `Arc` per sample); with 0.9.3 none.
//! Run `cargo test -p shm-bridge --test hot_path_alloc -- --nocapture` to see the counts.
use iceoryx2::prelude::*;
use rt_core::{DelayProfile, MasterSample, Vector};
use shm_bridge::{
    Bridge, DelaySchedule, DelayTable, DelayedLink, Impairment, Instance, LinkConfig,
    MasterCommand, Message, SlaveState, TorqueCommand,
};

#[global_allocator]
static ALLOC: alloc_probe::CountingAllocator = alloc_probe::CountingAllocator::new();

/// Allocations made by `f` on this thread (the count is per thread: the harness runs tests
/// on parallel threads, and their allocations must not be counted).
fn allocations_in(f: impl FnOnce()) -> u64 {
    alloc_probe::count(f).1
}

const ITERATIONS: i64 = 2_000;
const WARMUP: i64 = 100;
const MS: i64 = 1_000_000;

mod common;
use common::{finish, slave_loop};

fn instance(test: &str) -> Instance {
    common::instance("alloc", test)
}

fn command(k: i64) -> MasterCommand<2> {
    let mut m = MasterCommand::from_sample(&MasterSample::at_rest(Vector::<2>::new(k as f64, 0.0)));
    m.set_stamp(k as u64, k * MS);
    m
}

#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[repr(C)]
#[type_name("test.BarePayload")]
struct BarePayload {
    seq: u64,
    t_send_ns: i64,
    q: [f64; 6],
}

#[test]
fn bare_iceoryx2_loan_write_send_receive_allocates_nothing() {
    let run = instance("bare");
    {
        let node = NodeBuilder::new()
            .config(run.iceoryx2_config())
            .create::<ipc::Service>()
            .expect("node");
        let name = ServiceName::new(&run.service_name("bare")).expect("service name");
        let service = node
            .service_builder(&name)
            .publish_subscribe::<BarePayload>()
            .open_or_create()
            .expect("service");
        let publisher = service.publisher_builder().create().expect("publisher");
        let subscriber = service.subscriber_builder().create().expect("subscriber");
        let payload = BarePayload {
            seq: 0,
            t_send_ns: 0,
            q: [1.0; 6],
        };
        let mut step = |k: i64| {
            let sample = publisher.loan_uninit().expect("loan");
            sample
                .write_payload(BarePayload {
                    seq: k as u64,
                    ..payload
                })
                .send()
                .expect("send");
            let got = subscriber.receive().expect("receive").expect("sample");
            assert_eq!(got.seq, k as u64);
        };
        (0..WARMUP).for_each(&mut step);
        let per_round_trip = allocations_in(|| (WARMUP..WARMUP + ITERATIONS).for_each(&mut step));
        let per_send_copy = allocations_in(|| {
            for _ in 0..ITERATIONS {
                publisher.send_copy(payload).expect("send_copy");
                subscriber.receive().expect("receive").expect("sample");
            }
        });
        let per_empty_receive = allocations_in(|| {
            for _ in 0..ITERATIONS {
                assert!(subscriber.receive().expect("receive").is_none());
            }
        });
        println!(
            "iceoryx2 {} over {ITERATIONS} iterations: loan_uninit+write+send+receive {per_round_trip}, \
             send_copy+receive {per_send_copy}, empty receive {per_empty_receive} allocations",
            shm_bridge::ICEORYX2_VERSION
        );
        assert_eq!(
            per_round_trip, 0,
            "loan_uninit/write_payload/send/receive allocated"
        );
        assert_eq!(per_send_copy, 0, "send_copy/receive allocated");
        assert_eq!(per_empty_receive, 0, "an empty receive allocated");
    }
    finish(&run);
}

#[test]
fn wrapper_send_and_receive_allocate_nothing() {
    let run = instance("wrap");
    {
        let mut ports = slave_loop(&run);
        let state = SlaveState::from_state(
            &rt_core::JointState::at_rest(Vector::<2>::new(0.1, 0.2)),
            &Vector::zeros(),
        );
        let mut round_trip = || {
            ports.state_tx.send(state).expect("send state");
            let got = ports.state_rx.latest().expect("receive").expect("a state");
            ports
                .torque_tx
                .send(TorqueCommand::answering(&got, &Vector::<2>::new(1.0, -1.0)))
                .expect("send torque");
            let tau = ports
                .torque_rx
                .receive()
                .expect("receive")
                .expect("a torque");
            assert_eq!(tau.answers_seq, got.seq);
        };
        (0..WARMUP).for_each(|_| round_trip());
        let count = allocations_in(|| (0..ITERATIONS).for_each(|_| round_trip()));
        println!(
            "wrappers over {ITERATIONS} round trips (send, latest, send, receive): {count} allocations"
        );
        assert_eq!(count, 0, "the wrappers' send/receive allocated");

        // receive_into a delayed link, as the controller does with the master stream.
        let master = Bridge::open(&run, "master").expect("node");
        let mut cmd_tx = master.publisher::<MasterCommand<2>>().expect("publisher");
        let cmd_rx = ports
            .controller
            .subscriber::<MasterCommand<2>>()
            .expect("subscriber");
        let mut link = Box::new(
            DelayedLink::<MasterCommand<2>, 64>::new(
                command(0),
                LinkConfig {
                    schedule: DelaySchedule::Profile(DelayProfile::Constant { delay_ns: 20 * MS }),
                    impairment: Impairment::NONE,
                    period_ns: MS,
                    epoch_ns: 0,
                },
            )
            .expect("link"),
        );
        let mut cycle = |k: i64| {
            cmd_tx.send_as_is(command(k)).expect("send");
            assert_eq!(cmd_rx.receive_into(&mut link).expect("receive"), 1);
            let _ = link.output_at(k * MS);
        };
        (1..WARMUP).for_each(&mut cycle);
        let count = allocations_in(|| (WARMUP..WARMUP + ITERATIONS).for_each(&mut cycle));
        println!(
            "send_as_is + receive_into + output_at over {ITERATIONS} cycles: {count} allocations"
        );
        assert_eq!(count, 0, "receive_into/output_at allocated");
        cmd_tx.send(command(0)).expect("stamped send");
    }
    finish(&run);
}

#[test]
fn delay_emulation_allocates_nothing() {
    let table = DelayTable::from_csv("0,0.010\n0.5,0.030\n1.0,0.020\n", "inline").expect("valid");
    let schedules = [
        DelaySchedule::Profile(DelayProfile::PaperPiecewise),
        DelaySchedule::Table(Box::new(table)),
    ];
    for schedule in schedules {
        for impairment in [
            Impairment::NONE,
            Impairment {
                jitter_max_ns: 3 * MS,
                loss_rate: 0.1,
                seed: 7,
            },
        ] {
            let mut link = Box::new(
                DelayedLink::<MasterCommand<2>, 1_300>::new(
                    command(0),
                    LinkConfig {
                        schedule: schedule.clone(),
                        impairment,
                        period_ns: MS,
                        epoch_ns: 0,
                    },
                )
                .expect("capacity for 1.2 s + 3 ms at 1 kHz"),
            );
            // Fill past the maximum delay so eviction is part of the measured loop.
            for k in 0..1_500 {
                link.arrive(command(k));
                let _ = link.output_at(k * MS);
            }
            let count = allocations_in(|| {
                for k in 1_500..1_500 + ITERATIONS {
                    link.arrive(command(k));
                    let _ = link.output_at(k * MS);
                    let _ = link.delay_ns_at(k * MS);
                }
            });
            println!(
                "DelayedLink ({schedule:?} / jitter {} ns): {count} allocations",
                impairment.jitter_max_ns
            );
            assert_eq!(count, 0, "delay emulation allocated");
        }
    }
}

#[test]
fn the_counter_sees_an_allocation() {
    let count = allocations_in(|| {
        std::hint::black_box(Box::new(std::hint::black_box(1u64)));
    });
    assert_eq!(
        count, 1,
        "the counting allocator must catch a heap allocation"
    );
}
