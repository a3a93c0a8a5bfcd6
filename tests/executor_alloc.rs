//! The cycle allocates nothing from its first step on: the loop's own bookkeeping (three
//! histogram records, the overrun event push), a telemetry push, out-of-range histogram
//! records, an overrun with skipped periods and the overrun escalation it causes (the
//! safe-state handler and every later cycle), all counted by a per-thread counting
//! allocator.
//!
//! Its own test binary: the global allocator below counts for this file only.

use std::sync::atomic::{AtomicU64, Ordering};

use teleop::executor::{
    CycleControl, CycleHistogram, Executor, ExecutorConfig, TelemetryQueue, clock,
};

#[global_allocator]
static ALLOC: alloc_probe::CountingAllocator = alloc_probe::CountingAllocator::new();

/// Heap operations (allocations, reallocations and deallocations) on the calling thread:
/// read from inside the step closure, this is the RT thread's own count.
fn heap_operations_on_this_thread() -> u64 {
    alloc_probe::allocations_on_this_thread() + alloc_probe::deallocations_on_this_thread()
}

#[derive(Debug, Clone, Copy)]
struct Sample {
    cycle: u64,
    lateness_ns: i64,
    torque: [f64; 2],
}

#[test]
fn cycles_allocate_nothing_on_the_rt_thread_from_the_first_on() {
    const CYCLES: u64 = 1_000;
    const SLOW_CYCLE: u64 = 300;

    let mut queue: Box<TelemetryQueue<Sample, 64>> = Box::new(TelemetryQueue::new());
    let mut extra = CycleHistogram::new(1_000_000).expect("valid bound");
    let mut before = None;
    let mut after = None;
    let mut step_ran_on_rt_thread = true;
    let rt_thread_name = std::sync::Mutex::new(String::new());
    let received = AtomicU64::new(0);

    let cfg = ExecutorConfig {
        cycles: Some(CYCLES),
        print_warnings: false,
        // The slow cycle's two missed deadlines escalate.
        overrun: teleop::executor::OverrunPolicy::Escalate {
            max_misses: 1,
            window_cycles: 10,
        },
        ..ExecutorConfig::new(2_000)
    };
    let escalated_seen = AtomicU64::new(0);
    let report = Executor::new(cfg)
        .expect("valid config")
        .on_safe_state(|_| {})
        .run_with_telemetry(
            &mut queue,
            |s: Sample| {
                let intact = s.cycle < CYCLES && s.lateness_ns >= 0 && s.torque == [0.1, -0.2];
                received.fetch_add(u64::from(intact), Ordering::Relaxed);
            },
            |cycle, tx| {
                if cycle.cycle == 0 {
                    // The test's own check, before counting starts.
                    *rt_thread_name.lock().expect("not poisoned") =
                        std::thread::current().name().unwrap_or("").to_string();
                }
                if cycle.cycle == 0 {
                    before = Some(heap_operations_on_this_thread());
                }
                if cycle.escalated.is_some() {
                    escalated_seen.fetch_add(1, Ordering::Relaxed);
                }
                if cycle.cycle == CYCLES - 1 {
                    after = Some(heap_operations_on_this_thread());
                }
                if std::thread::current().name() != Some("teleop-rt") {
                    step_ran_on_rt_thread = false;
                }
                // Out-of-range values exercise the clamping path.
                extra.record(500_000);
                extra.record(-1);
                extra.record(i64::MAX);
                let _ = tx.push(Sample {
                    cycle: cycle.cycle,
                    lateness_ns: cycle.lateness_ns(),
                    torque: [0.1, -0.2],
                });
                if cycle.cycle == SLOW_CYCLE {
                    // An overrun: the loop skips periods and enqueues an overrun event.
                    clock::sleep_until_ns(cycle.deadline_ns + 5 * cycle.period_ns / 2);
                }
                CycleControl::Continue
            },
        )
        .expect("the run completes");

    assert_eq!(
        rt_thread_name.lock().expect("not poisoned").as_str(),
        "teleop-rt"
    );
    assert!(step_ran_on_rt_thread);
    let (before, after) = (before.expect("cycle 0 ran"), after.expect("last cycle ran"));
    assert_eq!(
        after - before,
        0,
        "the RT thread allocated {} times between cycle 0 and {}",
        after - before,
        CYCLES - 1
    );
    assert_eq!(report.cycles, CYCLES);
    assert!(report.overruns >= 1, "the slow cycle overran");
    let escalation = report.escalation().expect("the slow cycle escalated");
    assert_eq!(
        escalated_seen.load(Ordering::Relaxed),
        CYCLES - 1 - escalation.cycle,
        "every cycle after the escalation is told"
    );
    assert_eq!(extra.clamped_low(), CYCLES);
    assert_eq!(extra.clamped_high(), CYCLES);
    assert_eq!(
        received.load(Ordering::Relaxed) + report.telemetry_lost,
        CYCLES,
        "received {} lost {}",
        received.load(Ordering::Relaxed),
        report.telemetry_lost
    );
}

#[test]
fn the_counter_sees_allocations_so_a_zero_above_means_something() {
    let before = heap_operations_on_this_thread();
    let v = std::hint::black_box(vec![1u8; 16]);
    drop(v);
    assert!(heap_operations_on_this_thread() - before >= 2);
}
