//! Round trip over shared memory: a "plant" publishes its state, a "controller" answers with
//! a torque (a trivial PD law), the plant waits for the answer. Through the shm-bridge
//! wrappers, and through bare iceoryx2 with payloads of the same sizes and the same service
//! settings, in the same run.
//!
//! `cargo bench --bench bridge_rtt` (optionally `-- BLOCKS ROUND_TRIPS_PER_BLOCK`).
//!
//! Both sides busy-poll `receive()`. The two modes alternate in blocks so that load from
//! other processes on the machine falls on both alike; each block starts a fresh controller
//! thread and nodes, warms up, then times every round trip. Prints the median, p99, p99.9
//! and max per mode, and the ratio bridge / bare.
use std::hint::spin_loop;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread;

use hdrhistogram::Histogram;
use iceoryx2::port::publisher::Publisher as IoxPublisher;
use iceoryx2::port::subscriber::Subscriber as IoxSubscriber;
use iceoryx2::prelude::*;
use rt_core::{JointState, Vector};
use shm_bridge::{
    Bridge, Instance, Publisher, SERVICE_SETTINGS, SlaveState, Subscriber, TorqueCommand,
    monotonic_ns,
};

const WARMUP: usize = 1_000;
const REPLY_TIMEOUT_NS: i64 = 2_000_000_000;
/// The controller: tau = -K q - D q'.
const K: f64 = 50.0;
const D: f64 = 5.0;

#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[repr(C)]
#[type_name("bench.BareState")]
struct BareState {
    seq: u64,
    t_send_ns: i64,
    sent_index: u64,
    q: [f64; 2],
    qd: [f64; 2],
    force: [f64; 2],
    brake: u64,
    brake_tick: u64,
}

#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[repr(C)]
#[type_name("bench.BareTorque")]
struct BareTorque {
    seq: u64,
    t_send_ns: i64,
    sent_index: u64,
    answers_seq: u64,
    answers_t_send_ns: i64,
    tau: [f64; 2],
    flags: u64,
}

const _: () = assert!(size_of::<BareState>() == size_of::<SlaveState<2>>());
const _: () = assert!(size_of::<BareTorque>() == size_of::<TorqueCommand<2>>());

#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Mode {
    Bridge,
    Bare,
}

fn pd(q: [f64; 2], qd: [f64; 2]) -> [f64; 2] {
    [-K * q[0] - D * qd[0], -K * q[1] - D * qd[1]]
}

fn bare_service<M: core::fmt::Debug + ZeroCopySend>(
    node: &Node<ipc::Service>,
    run: &Instance,
    stream: &str,
) -> iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, M, ()> {
    let name = ServiceName::new(&run.service_name(stream)).expect("service name");
    SERVICE_SETTINGS
        .apply(node.service_builder(&name).publish_subscribe::<M>())
        .open_or_create()
        .expect("bare service")
}

/// One side's ends of the bare streams, with the bridge's settings: a publisher on
/// `tx_stream` and a subscriber on `rx_stream`.
fn bare_ports<Tx: core::fmt::Debug + ZeroCopySend, Rx: core::fmt::Debug + ZeroCopySend>(
    node: &Node<ipc::Service>,
    run: &Instance,
    tx_stream: &str,
    rx_stream: &str,
) -> (
    IoxPublisher<ipc::Service, Tx, ()>,
    IoxSubscriber<ipc::Service, Rx, ()>,
) {
    let tx = bare_service::<Tx>(node, run, tx_stream)
        .publisher_builder()
        .max_loaned_samples(SERVICE_SETTINGS.publisher_max_loaned_samples)
        .create()
        .expect("publisher");
    let rx = bare_service::<Rx>(node, run, rx_stream)
        .subscriber_builder()
        .buffer_size(SERVICE_SETTINGS.subscriber_max_buffer_size)
        .create()
        .expect("subscriber");
    (tx, rx)
}

fn bare_node(run: &Instance, name: &str) -> Node<ipc::Service> {
    NodeBuilder::new()
        .name(&NodeName::new(name).expect("node name"))
        .config(run.iceoryx2_config())
        .create::<ipc::Service>()
        .expect("bare node")
}

/// The controller thread: answers every newest state until `stop`.
fn controller(mode: Mode, run: Instance, ready: Arc<AtomicBool>, stop: Arc<AtomicBool>) {
    match mode {
        Mode::Bridge => {
            let node = Bridge::open(&run, "controller").expect("node");
            let rx = node.subscriber::<SlaveState<2>>().expect("subscriber");
            let mut tx = node.publisher::<TorqueCommand<2>>().expect("publisher");
            ready.store(true, Ordering::Release);
            while !stop.load(Ordering::Relaxed) {
                match rx.latest().expect("receive") {
                    Some(state) => {
                        let tau = Vector::from(pd(state.q, state.qd));
                        tx.send(TorqueCommand::answering(&state, &tau))
                            .expect("send");
                    }
                    None => spin_loop(),
                }
            }
        }
        Mode::Bare => {
            let node = bare_node(&run, "controller");
            let (tx, rx) =
                bare_ports::<BareTorque, BareState>(&node, &run, "bare_torque", "bare_state");
            let mut seq = 0;
            ready.store(true, Ordering::Release);
            while !stop.load(Ordering::Relaxed) {
                let mut newest = None;
                while let Some(sample) = rx.receive().expect("receive") {
                    newest = Some(*sample);
                }
                match newest {
                    Some(state) => {
                        let answer = BareTorque {
                            seq,
                            t_send_ns: monotonic_ns(),
                            sent_index: seq,
                            answers_seq: state.seq,
                            answers_t_send_ns: state.t_send_ns,
                            tau: pd(state.q, state.qd),
                            flags: 0,
                        };
                        seq += 1;
                        tx.loan_uninit()
                            .expect("loan")
                            .write_payload(answer)
                            .send()
                            .expect("send");
                    }
                    None => spin_loop(),
                }
            }
        }
    }
}

/// Busy-waits for `poll` to return the answer to `seq`; `None` after the timeout.
fn await_answer(seq: u64, timeout_ns: i64, mut poll: impl FnMut() -> Option<u64>) -> Option<i64> {
    let start = monotonic_ns();
    loop {
        if let Some(answered) = poll()
            && answered == seq
        {
            return Some(monotonic_ns());
        }
        if monotonic_ns() - start > timeout_ns {
            return None;
        }
        spin_loop();
    }
}

/// One block in `mode`: warm-up (which also waits for the connection), then `n` timed
/// round trips recorded in `hist` (ns).
fn block(mode: Mode, run: &Instance, n: usize, hist: &mut Histogram<u64>) {
    let ready = Arc::new(AtomicBool::new(false));
    let stop = Arc::new(AtomicBool::new(false));
    let handle = {
        let (run, ready, stop) = (run.clone(), ready.clone(), stop.clone());
        thread::spawn(move || controller(mode, run, ready, stop))
    };
    while !ready.load(Ordering::Acquire) {
        thread::yield_now();
    }
    let state = SlaveState::<2>::from_state(
        &JointState {
            q: Vector::<2>::new(0.1, -0.2),
            qd: Vector::<2>::new(0.01, 0.02),
        },
        &Vector::zeros(),
    );
    match mode {
        Mode::Bridge => {
            let node = Bridge::open(run, "plant").expect("node");
            let mut tx: Publisher<SlaveState<2>> = node.publisher().expect("publisher");
            let rx: Subscriber<TorqueCommand<2>> = node.subscriber().expect("subscriber");
            let mut poll = || rx.receive().expect("receive").map(|t| t.answers_seq);
            // Until connected, samples may go unseen: resend until the first answer.
            loop {
                let sent = tx.send(state).expect("send");
                if await_answer(sent.seq(), 10_000_000, &mut poll).is_some() {
                    break;
                }
            }
            for i in 0..WARMUP + n {
                let sent = tx.send(state).expect("send");
                let done = await_answer(sent.seq(), REPLY_TIMEOUT_NS, &mut poll)
                    .expect("controller answered");
                if i >= WARMUP {
                    hist.record((done - sent.t_send_ns()) as u64)
                        .expect("in range");
                }
            }
        }
        Mode::Bare => {
            let node = bare_node(run, "plant");
            let (tx, rx) =
                bare_ports::<BareState, BareTorque>(&node, run, "bare_state", "bare_torque");
            let mut poll = || rx.receive().expect("receive").map(|t| t.answers_seq);
            let mut seq = 0u64;
            let send = |seq: u64| {
                let t_send_ns = monotonic_ns();
                let payload = BareState {
                    seq,
                    t_send_ns,
                    sent_index: seq,
                    q: state.q,
                    qd: state.qd,
                    force: state.force,
                    brake: state.brake,
                    brake_tick: state.brake_tick,
                };
                tx.loan_uninit()
                    .expect("loan")
                    .write_payload(payload)
                    .send()
                    .expect("send");
                t_send_ns
            };
            loop {
                send(seq);
                seq += 1;
                if await_answer(seq - 1, 10_000_000, &mut poll).is_some() {
                    break;
                }
            }
            for i in 0..WARMUP + n {
                let t_send = send(seq);
                let done =
                    await_answer(seq, REPLY_TIMEOUT_NS, &mut poll).expect("controller answered");
                seq += 1;
                if i >= WARMUP {
                    hist.record((done - t_send) as u64).expect("in range");
                }
            }
        }
    }
    stop.store(true, Ordering::Relaxed);
    handle.join().expect("controller thread");
}

fn us(ns: u64) -> f64 {
    ns as f64 / 1_000.0
}

fn main() {
    shm_bridge::quiet_iceoryx2_logs();
    let mut args = std::env::args().skip(1).filter(|a| a != "--bench");
    let blocks: usize = args.next().and_then(|a| a.parse().ok()).unwrap_or(20);
    let per_block: usize = args.next().and_then(|a| a.parse().ok()).unwrap_or(2_000);
    let run = Instance::unique();
    let stale = shm_bridge::cleanup_stale_runs();
    println!(
        "bridge_rtt: iceoryx2 {}, {blocks} blocks x {per_block} round trips per mode, busy-poll both sides; stale-run cleanup: {stale}",
        shm_bridge::ICEORYX2_VERSION
    );
    let new_hist =
        || Histogram::<u64>::new_with_bounds(1, 10_000_000_000, 3).expect("histogram bounds");
    let (mut bridge, mut bare) = (new_hist(), new_hist());
    for b in 0..blocks {
        // Alternate which mode goes first, so neither always runs on a warmer machine.
        let order = if b % 2 == 0 {
            [Mode::Bridge, Mode::Bare]
        } else {
            [Mode::Bare, Mode::Bridge]
        };
        for mode in order {
            let hist = if mode == Mode::Bridge {
                &mut bridge
            } else {
                &mut bare
            };
            block(mode, &run, per_block, hist);
        }
    }
    println!(
        "{:<8} {:>8} {:>10} {:>10} {:>10} {:>10}",
        "mode", "n", "p50 us", "p99 us", "p99.9 us", "max us"
    );
    for (name, h) in [("bridge", &bridge), ("bare", &bare)] {
        println!(
            "{name:<8} {:>8} {:>10.2} {:>10.2} {:>10.2} {:>10.2}",
            h.len(),
            us(h.value_at_quantile(0.5)),
            us(h.value_at_quantile(0.99)),
            us(h.value_at_quantile(0.999)),
            us(h.max())
        );
    }
    let ratio = |q: f64| bridge.value_at_quantile(q) as f64 / bare.value_at_quantile(q) as f64;
    println!(
        "ratio bridge/bare: p50 {:.3}, p99.9 {:.3} (target <= 1.20)",
        ratio(0.5),
        ratio(0.999)
    );
    let report = run.remove().expect("cleanup");
    let left = run.leftover_files();
    assert!(left.is_empty(), "files left behind: {left:?}");
    println!(
        "cleanup: {report}; nothing left under {}",
        run.file_prefix()
    );
}
