//! Loss accounting of the telemetry queue and clamping of the histograms, through the
//! executor.

use std::time::Duration;

use teleop::executor::{CycleControl, Executor, ExecutorConfig, TelemetryQueue, clock};

#[test]
fn a_full_telemetry_queue_counts_every_lost_item() {
    const CYCLES: u64 = 100;
    const PER_CYCLE: u64 = 3;
    let mut queue: Box<TelemetryQueue<u64, 8>> = Box::new(TelemetryQueue::new());
    let mut received = Vec::new();
    let mut first = true;
    let cfg = ExecutorConfig {
        cycles: Some(CYCLES),
        print_warnings: false,
        ..ExecutorConfig::new(1_000)
    };
    let report = Executor::new(cfg)
        .expect("valid config")
        .run_with_telemetry(
            &mut queue,
            |seq| {
                if first {
                    // A stalled consumer: the 7-slot queue fills within 3 cycles.
                    first = false;
                    std::thread::sleep(Duration::from_millis(50));
                }
                received.push(seq);
            },
            |cycle, tx| {
                for i in 0..PER_CYCLE {
                    let _ = tx.push(cycle.cycle * PER_CYCLE + i);
                }
                CycleControl::Continue
            },
        )
        .expect("the run completes");

    assert!(
        report.telemetry_lost > 0,
        "the stalled consumer must lose items"
    );
    assert_eq!(
        received.len() as u64 + report.telemetry_lost,
        CYCLES * PER_CYCLE,
        "every item is either delivered or counted as lost"
    );
    assert!(
        received.windows(2).all(|w| w[0] < w[1]),
        "delivered in order, no duplicates"
    );
}

#[test]
fn samples_above_the_histogram_bound_are_clamped_and_counted() {
    const CYCLES: u64 = 20;
    let cfg = ExecutorConfig {
        cycles: Some(CYCLES),
        print_warnings: false,
        histogram_max_ns: 1_000, // 1 µs
        ..ExecutorConfig::new(1_000)
    };
    let report = Executor::new(cfg)
        .expect("valid config")
        .run(|c| {
            // 20 µs of compute: above the 1 µs bound every cycle.
            let until = c.now_ns + 20_000;
            while clock::now_ns() < until {
                std::hint::spin_loop();
            }
            CycleControl::Continue
        })
        .expect("the run completes");
    assert_eq!(report.compute.len(), CYCLES);
    assert_eq!(report.compute.clamped_high(), CYCLES);
    assert!(report.compute.max_ns().expect("not empty") >= 20_000);
    assert_eq!(report.compute.summary_us().p50, 1.0, "clamped to the bound");
    assert!(report.clamped_samples() >= CYCLES);
}
