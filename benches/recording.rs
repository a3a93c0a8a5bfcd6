//! What recording (`teleop run --record`) costs: per controller cycle on the real-time
//! thread, and per cycle on the monitor thread that encodes the records.
//!
//! A normal tick records one master sample, one plant state and the step. On the
//! real-time thread that is three `Entry` values built and pushed by copy into the
//! controller's telemetry queue; the monitor thread pops and encodes them
//! (`recording::format::encode_entry`). Each is timed two ways: in batches (the mean of
//! a batch, benches/support), and one tick at a time, each timed alone, for the per-tick
//! tail (an upper bound: it includes a clock read, about 20 ns here).
//! `cargo bench --bench recording`.

mod support;

use std::hint::black_box;

use rt_core::pipeline::{MasterArrival, StateArrival};
use rt_core::{JointState, MasterSample, Vector};
use teleop::executor::TelemetryQueue;
use teleop::recording::Entry;
use teleop::recording::format::encode_entry;

/// Times each of 200 000 calls of `op` alone and prints the median and the tail.
fn per_call(name: &str, mut op: impl FnMut(u64)) {
    let mut h =
        hdrhistogram::Histogram::<u64>::new_with_bounds(1, 1_000_000_000, 3).expect("valid bounds");
    for i in 0..20_000 {
        op(i);
    }
    for i in 0..200_000 {
        let start = std::time::Instant::now();
        op(i);
        h.saturating_record((start.elapsed().as_nanos() as u64).max(1));
    }
    println!(
        "{name:<54} each alone: median {:6} ns  p99 {:6} ns  p99.9 {:6} ns  max {:8} ns",
        h.value_at_quantile(0.5),
        h.value_at_quantile(0.99),
        h.value_at_quantile(0.999),
        h.max()
    );
}

/// A normal tick's three records.
fn tick(i: u64) -> [Entry<2>; 3] {
    let x = i as f64 * 1e-3;
    let t = i as i64 * 1_000_000;
    [
        Entry::Master {
            k: i,
            now_ns: t + 250_000,
            arrival: MasterArrival {
                seq: i,
                t_send_ns: t,
                t_tick_ns: t,
                sample: MasterSample {
                    q: Vector::<2>::new(x, -x),
                    qd: Vector::<2>::new(1.0, 2.0),
                    qdd: Vector::<2>::new(3.0, 4.0),
                },
            },
        },
        Entry::State {
            k: i,
            now_ns: t + 250_100,
            arrival: StateArrival {
                seq: i,
                t_send_ns: t + 10,
                t_tick_ns: t,
                state: JointState {
                    q: Vector::<2>::new(x, x),
                    qd: Vector::<2>::new(0.5, 0.25),
                },
                force_n: 0.0,
            },
        },
        Entry::Step {
            k: i,
            t_ns: t,
            publish: 1,
            mode: 1,
            tau: [x, -x],
        },
    ]
}

fn main() {
    // As in cycle_bookkeeping: every push is followed by a pop on the same thread, so
    // every push succeeds; the pops are included, an upper bound for the pushes.
    let mut queue: Box<TelemetryQueue<Entry<2>, 16384>> = Box::new(TelemetryQueue::new());
    let (mut tx, mut rx) = queue.split();
    support::bench(
        "one tick recorded: 3 entries built, pushed (+ popped)",
        54,
        "tick",
        |i| {
            for e in tick(black_box(i as u64)) {
                let _ = tx.push(e);
            }
            for _ in 0..3 {
                black_box(rx.pop());
            }
        },
    );
    per_call(
        "one tick recorded: 3 entries built, pushed (+ popped)",
        |i| {
            for e in tick(black_box(i)) {
                let _ = tx.push(e);
            }
            for _ in 0..3 {
                black_box(rx.pop());
            }
        },
    );
    assert_eq!(tx.lost(), 0, "every push succeeded");
    let mut bytes = Vec::with_capacity(256);
    let mut size = 0;
    support::bench(
        "one tick encoded on the monitor thread (3 records)",
        54,
        "tick",
        |i| {
            bytes.clear();
            for e in &tick(black_box(i as u64)) {
                encode_entry(e, &mut bytes);
            }
            size = bytes.len();
            black_box(&bytes);
        },
    );
    println!("bytes per normal tick (N = 2): {size}");
}
