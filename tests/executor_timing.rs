//! Periodic timing behaviour (not performance): overrun accounting, period skipping,
//! the deadline grid, limits, stop, escalation. Slow rates (100-200 Hz) keep these
//! robust on a loaded 2-core machine.

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;

use teleop::executor::{
    CycleControl, CycleInfo, Executor, ExecutorConfig, ExecutorError, OverrunPolicy, StopReason,
    clock,
};

fn quiet(rate_hz: u32) -> ExecutorConfig {
    ExecutorConfig {
        print_warnings: false,
        // SCHED_FIFO where allowed (it is as root), a warned fallback elsewhere.
        priority: Some(50),
        ..ExecutorConfig::new(rate_hz)
    }
}

#[test]
fn a_slow_cycle_is_one_overrun_that_skips_whole_periods_and_stays_on_the_grid() {
    const CYCLES: usize = 30;
    const SLOW: u64 = 10;
    let mut seen: Vec<CycleInfo> = Vec::with_capacity(CYCLES);
    let mut slow_end_ns = 0;
    let report = Executor::new(ExecutorConfig {
        cycles: Some(CYCLES as u64),
        ..quiet(100)
    })
    .expect("valid config")
    .run(|c| {
        seen.push(*c);
        if c.cycle == SLOW {
            // 2.5 periods after this cycle's deadline: the next two deadlines are missed.
            clock::sleep_until_ns(c.deadline_ns + 5 * c.period_ns / 2);
            slow_end_ns = clock::now_ns();
        }
        CycleControl::Continue
    })
    .expect("the run completes");

    let period = report.period_ns;
    assert_eq!(period, 10_000_000);
    assert_eq!(report.cycles, CYCLES as u64);
    assert_eq!(seen.len(), CYCLES);
    for (i, c) in seen.iter().enumerate() {
        assert_eq!(c.cycle, i as u64);
        assert_eq!(c.start_ns, report.start_ns);
        assert_eq!(
            c.deadline_ns,
            report.start_ns + c.slot as i64 * period,
            "cycle {i} is off the grid"
        );
        assert!(
            c.now_ns >= c.deadline_ns,
            "cycle {i} woke before its deadline"
        );
    }
    assert_eq!(seen[0].slot, 0);
    let slow = SLOW as usize;
    assert_eq!(
        seen[slow + 1].slot,
        seen[slow].slot + 3,
        "2.5 periods of work skip exactly 2 periods"
    );
    assert!(
        seen[slow + 1].deadline_ns > slow_end_ns,
        "no catch-up: the next deadline is in the future when the slow cycle ends"
    );

    // The report agrees with what the step saw (also if the machine added an overrun).
    let gaps: Vec<u64> = seen.windows(2).map(|w| w[1].slot - w[0].slot).collect();
    let skipped: u64 = gaps.iter().map(|g| g - 1).sum::<u64>();
    let overruns = gaps.iter().filter(|&&g| g > 1).count() as u64;
    assert_eq!(report.skipped_periods, skipped);
    assert_eq!(report.overruns, overruns);
    assert!(report.overruns >= 1 && report.skipped_periods >= 2);
    assert_eq!(report.wakeup.len(), CYCLES as u64);
    assert_eq!(report.compute.len(), CYCLES as u64);
    assert_eq!(report.period.len(), CYCLES as u64 - 1);
    assert!(report.compute.max_ns().expect("not empty") >= 15_000_000);
    assert_eq!(report.stop, StopReason::CycleLimit);
}

#[test]
fn a_skip_near_the_end_stops_short_of_the_last_slot_which_always_runs() {
    let mut slots = Vec::new();
    let report = Executor::new(ExecutorConfig {
        duration: Some(Duration::from_millis(100)),
        ..quiet(200)
    })
    .expect("valid config")
    .run(|c| {
        slots.push(c.slot);
        if c.slot == 15 {
            // Six periods of work: a skip to slot 22, past the run's 20 slots.
            clock::sleep_until_ns(c.deadline_ns + 6 * c.period_ns);
        }
        CycleControl::Continue
    })
    .expect("the run completes");
    assert_eq!(report.stop, StopReason::Duration);
    assert_eq!(
        slots.last().copied(),
        Some(19),
        "the last slot ran: {slots:?}"
    );
    assert_eq!(report.cycles + report.skipped_periods, 20);
}

#[test]
fn a_duration_covers_that_many_grid_slots() {
    let report = Executor::new(ExecutorConfig {
        duration: Some(Duration::from_millis(100)),
        ..quiet(200)
    })
    .expect("valid config")
    .run(|_| CycleControl::Continue)
    .expect("the run completes");
    assert_eq!(report.stop, StopReason::Duration);
    assert_eq!(report.cycles + report.skipped_periods, 20);
}

#[test]
fn the_step_and_the_stop_flag_end_the_run() {
    let report = Executor::new(quiet(1_000))
        .expect("valid config")
        .run(|c| {
            if c.cycle == 4 {
                CycleControl::Stop
            } else {
                CycleControl::Continue
            }
        })
        .expect("the run completes");
    assert_eq!(report.stop, StopReason::StepStopped);
    assert_eq!(report.cycles, 5);

    let executor = Executor::new(quiet(1_000)).expect("valid config");
    let stop = executor.stop_flag();
    let stopper = std::thread::spawn(move || {
        std::thread::sleep(Duration::from_millis(30));
        stop.store(true, Ordering::Relaxed);
    });
    let report = executor
        .run(|_| CycleControl::Continue)
        .expect("the run completes");
    stopper.join().expect("stopper thread");
    assert_eq!(report.stop, StopReason::StopFlag);
    assert!(report.cycles >= 1);
}

#[test]
fn too_many_misses_escalate_to_the_safe_state_handler_once_and_every_later_step_is_told() {
    let handler_calls = Arc::new(AtomicU64::new(0));
    let calls = Arc::clone(&handler_calls);
    let mut steps = 0u64;
    let mut told = Vec::new();
    let report = Executor::new(ExecutorConfig {
        overrun: OverrunPolicy::Escalate {
            max_misses: 2,
            window_cycles: 50,
        },
        cycles: Some(30),
        ..quiet(200)
    })
    .expect("valid config")
    .on_safe_state(move |_e| {
        calls.fetch_add(1, Ordering::SeqCst);
    })
    .run(|c| {
        steps += 1;
        told.push(c.escalated.map(|e| e.cycle));
        if (5..10).contains(&c.cycle) {
            // Cycles 5 to 9 each miss at least one deadline.
            clock::sleep_until_ns(c.deadline_ns + 3 * c.period_ns / 2);
        }
        CycleControl::Continue
    })
    .expect("the run completes");

    let escalation = report.escalation().expect("the run escalated");
    assert_eq!(
        handler_calls.load(Ordering::SeqCst),
        1,
        "the handler runs once"
    );
    assert!(
        (5..=7).contains(&escalation.cycle),
        "escalated at cycle {}",
        escalation.cycle
    );
    assert!(escalation.missed_total >= 3);
    // The loop goes on to its limit; the escalating cycle's successors all see it.
    assert_eq!(report.cycles, 30);
    assert_eq!(steps, 30);
    let at = escalation.cycle as usize;
    assert!(told[..=at].iter().all(Option::is_none));
    assert!(told[at + 1..].iter().all(|t| *t == Some(escalation.cycle)));
}

#[test]
fn invalid_configs_name_the_field_the_value_and_the_range() {
    // A valid 1 kHz config with one field set by `set`.
    let at_1khz = |set: fn(&mut ExecutorConfig)| {
        let mut cfg = ExecutorConfig::new(1_000);
        set(&mut cfg);
        cfg
    };
    let cases = [
        (ExecutorConfig::new(0), "rate_hz"),
        (at_1khz(|c| c.priority = Some(0)), "priority"),
        (at_1khz(|c| c.cpu = Some(4096)), "cpu"),
        (at_1khz(|c| c.require_rt = true), "require_rt"),
        (at_1khz(|c| c.cycles = Some(0)), "cycles"),
    ];
    for (cfg, field) in cases {
        let err = Executor::new(cfg).err().expect("invalid");
        let text = err.to_string();
        assert!(
            text.starts_with(&format!("invalid {field} = ")) && text.contains("allowed is"),
            "{text}"
        );
    }
}

#[test]
fn a_panicking_step_is_reported_not_propagated() {
    let err = Executor::new(ExecutorConfig {
        cycles: Some(10),
        ..quiet(1_000)
    })
    .expect("valid config")
    .run(|c| {
        assert!(c.cycle < 3, "boom at cycle {}", c.cycle);
        CycleControl::Continue
    })
    .expect_err("the step panicked");
    assert!(matches!(err, ExecutorError::StepPanicked(ref m) if m.contains("boom at cycle 3")));
    assert_eq!(err.exit_code(), 1);
}
