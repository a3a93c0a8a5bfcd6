//! The cost of one cycle's bookkeeping, in ns: the clock reads, the three histogram
//! records and the telemetry push the executor does around every step.
//!
//! Each operation runs in batches of 1000; the per-operation time of every batch goes
//! into a histogram, of which the median and the tail are printed.
//! `cargo bench --bench cycle_bookkeeping`.

use std::hint::black_box;

use hdrhistogram::Histogram;
use teleop::executor::{CycleHistogram, TelemetryQueue, clock};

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
        // picoseconds per op, so the median keeps sub-ns resolution
        per_op_ps.saturating_record((dt_ns as u64 * 1_000) / BATCH);
    }
    let ns = |q: f64| per_op_ps.value_at_quantile(q) as f64 / 1_000.0;
    println!(
        "{name:<46} median {:>7.1} ns   p99 {:>7.1} ns   p99.9 {:>7.1} ns   max {:>7.1} ns",
        ns(0.5),
        ns(0.99),
        ns(0.999),
        per_op_ps.max() as f64 / 1_000.0
    );
}

fn main() {
    let mut h = CycleHistogram::new(1_000_000_000).expect("1 s bound");
    measure("clock::now_ns (CLOCK_MONOTONIC, vDSO)", |_| {
        black_box(clock::now_ns());
    });
    measure("CycleHistogram::record (in range)", |i| {
        h.record(black_box(10_000 + (i % 50_000) as i64));
    });
    measure("CycleHistogram::record (clamped)", |_| {
        h.record(black_box(5_000_000_000));
    });

    // Single thread: every push is followed by a pop, so every push takes the success
    // path (a full queue's rejection is cheaper and would flatter the number). The pop
    // is included in the time: an upper bound for the push.
    let mut queue: Box<TelemetryQueue<[f64; 4], 1024>> = Box::new(TelemetryQueue::new());
    let (mut tx, mut rx) = queue.split();
    measure("TelemetryProducer::push + pop ([f64; 4])", |i| {
        let _ = tx.push(black_box([i as f64, 1.0, 2.0, 3.0]));
        black_box(rx.pop());
    });
    let (mut h1, mut h2, mut h3) = (h.clone(), h.clone(), h);
    measure("one cycle: 2 clock reads, 3 records, push+pop", |i| {
        let now = clock::now_ns();
        h1.record(black_box(now & 0xFFFF));
        h2.record(black_box((i % 1000) as i64 * 37));
        let end = clock::now_ns();
        h3.record(end - now);
        let _ = tx.push([now as f64, end as f64, 0.0, 0.0]);
        black_box(rx.pop());
    });
    assert_eq!(tx.lost(), 0, "every push succeeded");
}
