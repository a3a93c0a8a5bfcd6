//! The real-time executor: one periodic SCHED_FIFO thread that runs a step at a fixed
//! rate and proves, with histograms, whether it met its deadlines.
//!
//! Lifecycle (copper-rs style: everything slow happens before or after the loop):
//!
//! 1. [`Executor::new`] validates the [`ExecutorConfig`] and allocates and touches
//!    everything the loop will use: three pre-sized [`CycleHistogram`]s (wake-up
//!    lateness, compute time, period) and the event queue.
//! 2. [`Executor::run`] spawns the real-time thread (big stack), which locks memory
//!    (`mlockall(MCL_CURRENT | MCL_FUTURE)`), pins itself to a CPU, switches to
//!    SCHED_FIFO and prefaults its stack ([`rt_setup`]); a refusal is explained and the
//!    run falls back to a normal thread unless `require_rt` is set.
//! 3. The loop ([`cycle`]) sleeps to absolute deadlines on `CLOCK_MONOTONIC`
//!    ([`clock`]), exactly like cyclictest, and skips whole missed periods after an
//!    overrun ([`overrun`]). Per cycle it allocates nothing, locks nothing and makes no
//!    system call but the sleep.
//! 4. A non-real-time monitor thread (kept off the real-time CPU when one is set) drains
//!    the executor's events (throttled overrun warnings) and, with
//!    [`Executor::run_with_telemetry`], the step's own telemetry through a lock-free SPSC
//!    queue ([`telemetry`]).
//! 5. The run ends on a cycle/duration limit, the step's [`CycleControl::Stop`], the
//!    [`stop flag`](Executor::stop_flag) or SIGINT/SIGTERM ([`shutdown`]), and returns an
//!    [`ExecutorReport`] with the statistics of the cycles that ran. An overrun
//!    escalation does not end it: the safe-state handler runs once on the real-time
//!    thread and every later cycle sees [`CycleInfo::escalated`], so the step keeps the
//!    system in its safe state for as long as the run lasts.
//!
//! ```
//! use teleop::executor::{CycleControl, Executor, ExecutorConfig, StopReason};
//!
//! let cfg = ExecutorConfig { cycles: Some(50), print_warnings: false, ..ExecutorConfig::new(2_000) };
//! let mut sum = 0u64;
//! let report = Executor::new(cfg)
//!     .expect("valid config")
//!     .run(|cycle| {
//!         sum += cycle.cycle;
//!         CycleControl::Continue
//!     })
//!     .expect("the run completes");
//! assert_eq!(report.cycles, 50);
//! assert_eq!(report.stop, StopReason::CycleLimit);
//! assert_eq!(report.wakeup.len(), 50);
//! assert_eq!(sum, (0..50).sum::<u64>());
//! ```

pub mod clock;
mod config;
pub mod cycle;
mod histograms;
pub mod overrun;
mod report;
pub mod rt_setup;
pub mod shutdown;
pub mod telemetry;

pub use config::{ExecutorConfig, ExecutorError, MAX_RATE_HZ};
pub use cycle::{CycleControl, CycleInfo};
pub use histograms::{CycleHistogram, PercentileSummary, SIGNIFICANT_DIGITS, write_hgrm};
pub use overrun::{Escalation, OverrunPolicy};
pub use report::{ExecutorReport, StopReason};
pub use rt_setup::{
    LinuxScheduler, RtFailure, RtRequest, RtStatus, SchedulerOps, SimulatedRefusal,
};
pub use telemetry::{TelemetryConsumer, TelemetryProducer, TelemetryQueue};

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread;

use cycle::{CycleLoop, ExecutorEvent, LoopOutcome};
use overrun::{LeakyBucket, WarnThrottle};

/// Capacity of the real-time -> monitor event queue (overrun notices).
const EVENT_QUEUE_SLOTS: usize = 1024;

type SafeStateHandler = Box<dyn FnMut(&Escalation) + Send>;

/// A configured, allocated, not yet started periodic real-time loop. See the
/// [module docs](self).
pub struct Executor {
    cfg: ExecutorConfig,
    ops: Box<dyn SchedulerOps>,
    stop: Arc<AtomicBool>,
    safe_state: Option<SafeStateHandler>,
    histograms: Box<[CycleHistogram; 3]>,
    events: Box<TelemetryQueue<ExecutorEvent, EVENT_QUEUE_SLOTS>>,
}

impl Executor {
    /// Validates `cfg` and allocates everything the loop uses.
    ///
    /// # Errors
    /// [`ExecutorError::Config`] naming the field, the value and what is allowed.
    pub fn new(cfg: ExecutorConfig) -> Result<Self, ExecutorError> {
        cfg.validate()?;
        let histogram = || CycleHistogram::new(cfg.histogram_max_ns);
        let histograms = Box::new([histogram()?, histogram()?, histogram()?]);
        let mut events: Box<TelemetryQueue<ExecutorEvent, EVENT_QUEUE_SLOTS>> = Box::default();
        {
            // Write every slot once, so the first overrun notice does not page-fault even
            // when mlockall is refused.
            let (mut tx, mut rx) = events.split();
            let touch = ExecutorEvent::Overrun {
                cycle: 0,
                lateness_ns: 0,
                compute_ns: 0,
                missed: 0,
            };
            for _ in 0..EVENT_QUEUE_SLOTS {
                let _ = tx.push(touch);
                let _ = rx.pop();
            }
        }
        Ok(Self {
            cfg,
            ops: Box::new(LinuxScheduler),
            stop: Arc::new(AtomicBool::new(false)),
            safe_state: None,
            histograms,
            events,
        })
    }

    /// Replaces the OS calls of the real-time setup, e.g. with [`SimulatedRefusal`].
    pub fn with_scheduler_ops(mut self, ops: impl SchedulerOps + 'static) -> Self {
        self.ops = Box::new(ops);
        self
    }

    /// The handler [`OverrunPolicy::Escalate`] calls once, on the real-time thread, right
    /// after the cycle that escalated. It must put the system into its safe state (e.g.
    /// switch the control law to the safe stop) and, like the step, must not allocate or
    /// block; the loop goes on, and each later step sees [`CycleInfo::escalated`].
    pub fn on_safe_state(mut self, handler: impl FnMut(&Escalation) + Send + 'static) -> Self {
        self.safe_state = Some(Box::new(handler));
        self
    }

    /// A flag that ends the run at the next cycle when set (from any thread).
    pub fn stop_flag(&self) -> Arc<AtomicBool> {
        Arc::clone(&self.stop)
    }

    /// The validated configuration.
    pub fn config(&self) -> &ExecutorConfig {
        &self.cfg
    }

    /// Runs `step` once per period on the real-time thread until the run ends; blocks.
    /// `step` must not allocate, lock or make system calls.
    ///
    /// # Errors
    /// [`ExecutorError::RtRefused`] (with `require_rt`), [`ExecutorError::Spawn`],
    /// [`ExecutorError::StepPanicked`].
    pub fn run<S>(self, mut step: S) -> Result<ExecutorReport, ExecutorError>
    where
        S: FnMut(&CycleInfo) -> CycleControl + Send,
    {
        self.run_inner(&mut step, &mut |_| {})
    }

    /// Like [`run`](Self::run), and `monitor` is called on the non-real-time monitor
    /// thread about every [`drain_interval`](ExecutorConfig::drain_interval), and once more
    /// after the loop ended, with the overruns seen so far: the place for a progress bar,
    /// which must never be drawn from the step.
    ///
    /// ```
    /// use teleop::executor::{CycleControl, Executor, ExecutorConfig};
    ///
    /// let cfg = ExecutorConfig { cycles: Some(20), print_warnings: false, ..ExecutorConfig::new(1_000) };
    /// let mut calls = 0;
    /// let report = Executor::new(cfg)
    ///     .expect("valid config")
    ///     .run_with_monitor(|_| CycleControl::Continue, |status| {
    ///         calls += 1;
    ///         assert!(status.overruns <= 20);
    ///     })
    ///     .expect("the run completes");
    /// assert_eq!(report.cycles, 20);
    /// assert!(calls >= 1);
    /// ```
    pub fn run_with_monitor<S, M>(
        self,
        mut step: S,
        mut monitor: M,
    ) -> Result<ExecutorReport, ExecutorError>
    where
        S: FnMut(&CycleInfo) -> CycleControl + Send,
        M: FnMut(&MonitorStatus) + Send,
    {
        self.run_inner(&mut step, &mut monitor)
    }

    /// Like [`run`](Self::run), and the step also gets the producer end of `queue`; the
    /// monitor thread hands each item to `consume` (off the real-time thread). Items that
    /// do not fit are counted in [`ExecutorReport::telemetry_lost`].
    ///
    /// ```
    /// use teleop::executor::{CycleControl, Executor, ExecutorConfig, TelemetryQueue};
    ///
    /// let mut queue: Box<TelemetryQueue<i64, 256>> = Box::new(TelemetryQueue::new());
    /// let mut received = Vec::new();
    /// let cfg = ExecutorConfig { cycles: Some(20), print_warnings: false, ..ExecutorConfig::new(1_000) };
    /// let report = Executor::new(cfg)
    ///     .expect("valid config")
    ///     .run_with_telemetry(&mut queue, |lateness_ns| received.push(lateness_ns), |cycle, tx| {
    ///         let _ = tx.push(cycle.lateness_ns());
    ///         CycleControl::Continue
    ///     })
    ///     .expect("the run completes");
    /// assert_eq!(received.len() as u64 + report.telemetry_lost, 20);
    /// ```
    pub fn run_with_telemetry<'q, T, const N: usize, S, C>(
        self,
        queue: &'q mut TelemetryQueue<T, N>,
        mut consume: C,
        mut step: S,
    ) -> Result<ExecutorReport, ExecutorError>
    where
        T: Send,
        S: FnMut(&CycleInfo, &mut TelemetryProducer<'q, T>) -> CycleControl + Send,
        C: FnMut(T) + Send,
    {
        let (mut tx, mut rx) = queue.split();
        let mut report = {
            let mut rt_step = |cycle: &CycleInfo| step(cycle, &mut tx);
            let mut drain = |_: &MonitorStatus| {
                rx.drain(&mut consume);
            };
            self.run_inner(&mut rt_step, &mut drain)?
        };
        report.telemetry_lost = tx.lost();
        Ok(report)
    }

    fn run_inner(
        self,
        step: &mut (dyn FnMut(&CycleInfo) -> CycleControl + Send),
        drain: &mut (dyn FnMut(&MonitorStatus) + Send),
    ) -> Result<ExecutorReport, ExecutorError> {
        let Executor {
            cfg,
            ops,
            stop,
            mut safe_state,
            mut histograms,
            mut events,
        } = self;
        let (bucket, warn_interval) = overrun_plan(cfg.overrun);
        let period_ns = cfg.period_ns();
        let slot_limit = cfg
            .duration
            .map(|d| ((d.as_nanos() / period_ns as u128) as u64).max(1));
        let plan = rt_setup::RtPlan {
            priority: cfg.priority,
            cpu: cfg.cpu,
            lock_memory: cfg.lock_memory,
            cpu_dma_latency_us: cfg.cpu_dma_latency_us,
        };
        let (mut event_tx, mut event_rx) = events.split();
        let rt_done = AtomicBool::new(false);
        let (status_tx, status_rx) = std::sync::mpsc::sync_channel::<RtStatus>(1);
        let [wakeup, compute, period] = &mut *histograms;

        let result = thread::scope(|scope| {
            let monitor = thread::Builder::new()
                .name("teleop-monitor".to_string())
                .spawn_scoped(scope, || {
                    Monitor::new(warn_interval, cfg.print_warnings).run(
                        &cfg,
                        &rt_done,
                        &mut event_rx,
                        drain,
                    );
                })
                .map_err(ExecutorError::Spawn);
            let monitor = match monitor {
                Ok(m) => m,
                Err(e) => return Err(e),
            };

            let cycle_loop = CycleLoop {
                period_ns,
                cycle_limit: cfg.cycles,
                slot_limit,
                start_ns: cfg.start_ns,
                wakeup,
                compute,
                period,
                events: &mut event_tx,
                bucket,
                safe_state: safe_state
                    .as_mut()
                    .map(|h| &mut **h as &mut (dyn FnMut(&Escalation) + Send)),
                stop: &stop,
            };
            let rt = thread::Builder::new()
                .name("teleop-rt".to_string())
                .stack_size(cfg.stack_size_bytes)
                .spawn_scoped(scope, || {
                    real_time_thread(&cfg, &*ops, plan, &status_tx, cycle_loop, step)
                });
            let rt = match rt {
                Ok(rt) => rt,
                Err(e) => {
                    rt_done.store(true, Ordering::Release);
                    let _ = monitor.join();
                    return Err(ExecutorError::Spawn(e));
                }
            };
            // Explain a fallback now, from this (non-real-time) thread, not at the end.
            if let Ok(status) = status_rx.recv()
                && cfg.print_warnings
                && !cfg.require_rt
                && let Some(text) = status.explanation()
            {
                warn_line(&format!("teleop executor: {text}"));
            }
            let joined = rt.join();
            rt_done.store(true, Ordering::Release);
            let _ = monitor.join();
            match joined {
                Ok(Ok(done)) => Ok(done),
                Ok(Err(status)) => Err(ExecutorError::RtRefused(status)),
                Err(panic) => Err(ExecutorError::StepPanicked(panic_message(&*panic))),
            }
        });
        let (rt, outcome): (RtStatus, LoopOutcome) = result?;
        let events_lost = event_tx.lost();
        let [wakeup, compute, period] = *histograms;
        Ok(ExecutorReport {
            rate_hz: cfg.rate_hz,
            period_ns,
            start_ns: outcome.start_ns,
            end_ns: outcome.end_ns,
            cycles: outcome.cycles,
            overruns: outcome.overruns,
            skipped_periods: outcome.skipped_periods,
            escalation: outcome.escalation,
            wakeup,
            compute,
            period,
            telemetry_lost: 0,
            events_lost,
            rt,
            stop: outcome.stop,
        })
    }
}

/// The real-time thread: its set-up ([`rt_setup`]), whose status goes to `status` at once;
/// then, unless it was refused and `cfg.require_rt`, the loop with `step`.
fn real_time_thread(
    cfg: &ExecutorConfig,
    ops: &dyn SchedulerOps,
    plan: rt_setup::RtPlan,
    status: &std::sync::mpsc::SyncSender<RtStatus>,
    cycle_loop: CycleLoop<'_, '_>,
    step: &mut (dyn FnMut(&CycleInfo) -> CycleControl + Send),
) -> Result<(RtStatus, LoopOutcome), RtStatus> {
    let (granted, cpu_dma_latency) = rt_setup::apply(ops, plan);
    let refused = cfg.require_rt && !granted.all_granted();
    let _ = status.send(granted.clone());
    if refused {
        return Err(granted);
    }
    rt_setup::prefault_stack(cfg.stack_prefault_bytes);
    let outcome = cycle_loop.run(step);
    drop(cpu_dma_latency);
    Ok((granted, outcome))
}

/// The leaky bucket of an escalating overrun policy, and how often overrun warnings are
/// printed at most.
fn overrun_plan(policy: OverrunPolicy) -> (Option<LeakyBucket>, std::time::Duration) {
    match policy {
        OverrunPolicy::Warn { interval } => (None, interval),
        OverrunPolicy::Escalate {
            max_misses,
            window_cycles,
        } => (
            Some(LeakyBucket::new(max_misses, window_cycles)),
            std::time::Duration::from_secs(1),
        ),
    }
}

fn panic_message(panic: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = panic.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = panic.downcast_ref::<String>() {
        s.clone()
    } else {
        "non-string panic payload".to_string()
    }
}

/// Prints one diagnostic line to stderr. On a terminal it first clears the current line, so
/// a progress line drawn in place ([`crate::progress`]) is replaced rather than run into.
fn warn_line(text: &str) {
    use std::io::IsTerminal;
    let clear = if std::io::stderr().is_terminal() {
        "\r\x1b[K"
    } else {
        ""
    };
    eprintln!("{clear}{text}");
}

/// What the monitor thread knows while the loop runs, handed to
/// [`Executor::run_with_monitor`]'s callback.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct MonitorStatus {
    /// Overruns (cycles that finished after the next deadline) reported so far. Counted
    /// from the overrun notices received, so it can lag the loop by one drain interval and
    /// misses notices lost to a full queue; [`ExecutorReport::overruns`] is exact.
    pub overruns: u64,
    /// Periods skipped after those overruns (missed deadlines).
    pub skipped_periods: u64,
}

/// The monitor thread's view of overruns: accumulates them and prints throttled lines.
struct Monitor {
    total: MonitorStatus,
    throttle: WarnThrottle,
    print: bool,
    pending_overruns: u64,
    pending_missed: u64,
    worst_lateness_ns: i64,
    worst_compute_ns: i64,
    last_cycle: u64,
}

impl Monitor {
    fn new(interval: std::time::Duration, print: bool) -> Self {
        Self {
            throttle: WarnThrottle::new(interval),
            print,
            total: MonitorStatus::default(),
            pending_overruns: 0,
            pending_missed: 0,
            worst_lateness_ns: 0,
            worst_compute_ns: 0,
            last_cycle: 0,
        }
    }

    fn on_event(&mut self, event: ExecutorEvent) {
        match event {
            ExecutorEvent::Overrun {
                cycle,
                lateness_ns,
                compute_ns,
                missed,
            } => {
                self.pending_overruns += 1;
                self.pending_missed += missed;
                self.total.overruns += 1;
                self.total.skipped_periods += missed;
                self.worst_lateness_ns = self.worst_lateness_ns.max(lateness_ns);
                self.worst_compute_ns = self.worst_compute_ns.max(compute_ns);
                self.last_cycle = cycle;
                self.flush_if_due();
            }
            ExecutorEvent::Escalated(e) => {
                self.flush();
                if self.print {
                    warn_line(&format!(
                        "teleop executor: ESCALATED at cycle {} (slot {}): {} deadlines missed \
                         so far, over the overrun policy's limit; safe-state handler called, \
                         the step keeps the safe state from now on",
                        e.cycle, e.slot, e.missed_total
                    ));
                }
            }
        }
    }

    fn status(&self) -> MonitorStatus {
        self.total
    }

    fn flush_if_due(&mut self) {
        if self.pending_overruns > 0 && self.throttle.may_print(clock::now_ns()) {
            self.flush();
        }
    }

    fn flush(&mut self) {
        if self.pending_overruns == 0 {
            return;
        }
        if self.print {
            warn_line(&format!(
                "teleop executor: {} overrun(s), {} period(s) skipped, up to cycle {}; worst \
                 wake-up lateness {:.1} us, worst compute {:.1} us",
                self.pending_overruns,
                self.pending_missed,
                self.last_cycle,
                self.worst_lateness_ns as f64 / 1e3,
                self.worst_compute_ns as f64 / 1e3
            ));
        }
        self.pending_overruns = 0;
        self.pending_missed = 0;
        self.worst_lateness_ns = 0;
        self.worst_compute_ns = 0;
    }

    fn finish(&mut self) {
        self.flush();
    }

    /// The monitor thread's loop: until the real-time thread is `done`, drains its
    /// `events` and calls `drain` every [`ExecutorConfig::drain_interval`], then once more.
    fn run(
        mut self,
        cfg: &ExecutorConfig,
        done: &AtomicBool,
        events: &mut TelemetryConsumer<'_, ExecutorEvent>,
        drain: &mut (dyn FnMut(&MonitorStatus) + Send),
    ) {
        if let Some(cpu) = cfg.cpu {
            rt_setup::keep_off_cpu(cpu);
        }
        loop {
            let last = done.load(Ordering::Acquire);
            events.drain(|e| self.on_event(e));
            drain(&self.status());
            if last {
                break;
            }
            self.flush_if_due();
            thread::sleep(cfg.drain_interval);
        }
        self.finish();
    }
}
