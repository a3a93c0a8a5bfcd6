//! What recording (`teleop run --record`) costs: per controller cycle on the real-time
//! thread, and per cycle on the monitor thread that encodes the records.
//!
//! A normal tick records one master sample, one plant state and the step. On the
//! real-time thread that is three `Entry` values built and pushed by copy into the
//! controller's telemetry queue; the monitor thread pops and encodes them
//! (`recording::format::encode_entry`). Each operation runs in batches of 1000; the
//! per-operation time of every batch goes into a histogram, of which the median and the
//! tail are printed. `cargo bench --bench recording`.

use std::hint::black_box;

use hdrhistogram::Histogram;
use rt_core::pipeline::{MasterArrival, StateArrival};
use rt_core::{JointState, MasterSample, Vector};
use teleop::executor::{TelemetryQueue, clock};
use teleop::recording::Entry;
use teleop::recording::format::encode_entry;

const BATCH: u64 = 1_000;
const BATCHES: u64 = 2_000;

fn measure(name: &str, mut op: impl FnMut(u64)) {
    let mut per_op_ps = Histogram::<u64>::new_with_bounds(1, 1_000_000_000, 3).expect("bounds");
    for i in 0..50 {
        op(i); // warm-up
    }
    for b in 0..BATCHES {
        let t0 = clock::now_ns();
        for i in 0..BATCH {
            op(b * BATCH + i);
        }
        let dt_ns = clock::now_ns() - t0;
        per_op_ps.saturating_record((dt_ns as u64 * 1_000) / BATCH);
    }
    let ns = |q: f64| per_op_ps.value_at_quantile(q) as f64 / 1_000.0;
    println!(
        "{name:<52} median {:>7.1} ns   p99 {:>7.1} ns   p99.9 {:>7.1} ns   max {:>7.1} ns",
        ns(0.5),
        ns(0.99),
        ns(0.999),
        per_op_ps.max() as f64 / 1_000.0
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
    measure(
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
    measure("one tick encoded on the monitor thread (3 records)", |i| {
        bytes.clear();
        for e in &tick(black_box(i)) {
            encode_entry(e, &mut bytes);
        }
        size = bytes.len();
        black_box(&bytes);
    });
    println!("bytes per normal tick (N = 2): {size}");
}
