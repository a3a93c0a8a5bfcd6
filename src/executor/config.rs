//! What an executor run is asked to do ([`ExecutorConfig`]) and what can go wrong
//! ([`ExecutorError`]).

use std::fmt;
use std::io;
use std::time::Duration;

use super::{OverrunPolicy, RtStatus};

/// Highest supported rate: a 20 µs period, well below what a loaded Linux box can hold.
pub const MAX_RATE_HZ: u32 = 50_000;

/// Configuration of one executor run. Start from [`ExecutorConfig::new`] and override
/// fields with struct-update syntax.
///
/// ```
/// use std::time::Duration;
/// use teleop::executor::ExecutorConfig;
///
/// let cfg = ExecutorConfig {
///     priority: Some(80),
///     cpu: Some(1),
///     duration: Some(Duration::from_secs(60)),
///     ..ExecutorConfig::new(4_000)
/// };
/// assert_eq!(cfg.period_ns(), 250_000);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct ExecutorConfig {
    /// Cycle rate; the period is `round(1e9 / rate_hz)` ns. 1..=[`MAX_RATE_HZ`].
    pub rate_hz: u32,
    /// SCHED_FIFO priority 1..=99; `None` runs a normal (SCHED_OTHER) thread.
    pub priority: Option<u8>,
    /// Pin the real-time thread to this CPU (`None`: no pinning).
    pub cpu: Option<usize>,
    /// Make any refused real-time request (FIFO, affinity, mlockall, cpu_dma_latency) an
    /// error instead of a warned fallback. Needs `priority`.
    pub require_rt: bool,
    /// `mlockall(MCL_CURRENT | MCL_FUTURE)` before the first cycle (default true).
    pub lock_memory: bool,
    /// Hold `/dev/cpu_dma_latency` at this many µs for the run, as cyclictest does
    /// (`Some(0)` keeps the CPUs out of deep C-states). Default `None`.
    pub cpu_dma_latency_us: Option<u32>,
    /// What to do about missed deadlines.
    pub overrun: OverrunPolicy,
    /// Stack size of the real-time thread (default 2 MiB, at least 256 KiB).
    pub stack_size_bytes: usize,
    /// Stack touched before the first cycle (default 256 KiB, at most half the stack).
    pub stack_prefault_bytes: usize,
    /// Stop after this many executed cycles.
    pub cycles: Option<u64>,
    /// Stop when the grid reaches `duration` (that many periods after the first deadline).
    pub duration: Option<Duration>,
    /// The first deadline, `CLOCK_MONOTONIC` ns, so that several processes share one tick
    /// grid (`None`: one period after the real-time thread is ready).
    pub start_ns: Option<i64>,
    /// Upper bound of the histograms; larger samples are clamped and counted (default 1 s,
    /// at least 1 µs).
    pub histogram_max_ns: u64,
    /// How often the non-real-time monitor thread drains the queues (default 5 ms,
    /// 100 µs..=1 s).
    pub drain_interval: Duration,
    /// Print the real-time fallback explanation and throttled overrun warnings to stderr
    /// (default true; from non-real-time threads only).
    pub print_warnings: bool,
}

impl ExecutorConfig {
    /// Defaults at `rate_hz`: normal thread, no pinning, memory locked, warn on overruns,
    /// runs until stopped.
    pub fn new(rate_hz: u32) -> Self {
        Self {
            rate_hz,
            priority: None,
            cpu: None,
            require_rt: false,
            lock_memory: true,
            cpu_dma_latency_us: None,
            overrun: OverrunPolicy::default(),
            stack_size_bytes: 2 * 1024 * 1024,
            stack_prefault_bytes: 256 * 1024,
            cycles: None,
            duration: None,
            start_ns: None,
            histogram_max_ns: 1_000_000_000,
            drain_interval: Duration::from_millis(5),
            print_warnings: true,
        }
    }

    /// The period in ns, `round(1e9 / rate_hz)` (0 for a rate of 0).
    pub fn period_ns(&self) -> i64 {
        if self.rate_hz == 0 {
            return 0;
        }
        let rate = i64::from(self.rate_hz);
        (1_000_000_000 + rate / 2) / rate
    }

    /// Checks every field; the error names the field, the value and what is allowed.
    pub fn validate(&self) -> Result<(), ExecutorError> {
        let bad = |field: &'static str, value: String, allowed: &str| {
            Err(ExecutorError::Config {
                field,
                value,
                allowed: allowed.to_string(),
            })
        };
        if !(1..=MAX_RATE_HZ).contains(&self.rate_hz) {
            return bad(
                "rate_hz",
                self.rate_hz.to_string(),
                &format!("1..={MAX_RATE_HZ}"),
            );
        }
        if let Some(p) = self.priority
            && !(1..=99).contains(&p)
        {
            return bad("priority", p.to_string(), "1..=99 (SCHED_FIFO)");
        }
        if let Some(cpu) = self.cpu {
            let allowed = allowed_cpus();
            if !allowed.contains(&cpu) {
                return bad(
                    "cpu",
                    cpu.to_string(),
                    &format!("one of the CPUs this process may run on: {allowed:?}"),
                );
            }
        }
        if self.require_rt && self.priority.is_none() {
            return bad(
                "require_rt",
                "true".to_string(),
                "only together with a SCHED_FIFO priority",
            );
        }
        if self.stack_size_bytes < 256 * 1024 {
            return bad(
                "stack_size_bytes",
                self.stack_size_bytes.to_string(),
                ">= 262144 (256 KiB)",
            );
        }
        if self.stack_prefault_bytes > self.stack_size_bytes / 2 {
            return bad(
                "stack_prefault_bytes",
                self.stack_prefault_bytes.to_string(),
                &format!("<= half the stack, {}", self.stack_size_bytes / 2),
            );
        }
        if self.cycles == Some(0) {
            return bad(
                "cycles",
                "0".to_string(),
                ">= 1, or None to run until stopped",
            );
        }
        if let Some(d) = self.duration
            && (d.as_nanos() < self.period_ns() as u128 || d > Duration::from_secs(366 * 86_400))
        {
            return bad(
                "duration",
                format!("{d:?}"),
                "at least one period and at most a year",
            );
        }
        if self.histogram_max_ns < 1_000 {
            return bad(
                "histogram_max_ns",
                self.histogram_max_ns.to_string(),
                ">= 1000 (1 µs)",
            );
        }
        if self.drain_interval < Duration::from_micros(100)
            || self.drain_interval > Duration::from_secs(1)
        {
            return bad(
                "drain_interval",
                format!("{:?}", self.drain_interval),
                "100 µs ..= 1 s",
            );
        }
        if let OverrunPolicy::Escalate {
            max_misses,
            window_cycles,
        } = self.overrun
            && (max_misses == 0 || window_cycles == 0)
        {
            return bad(
                "overrun",
                format!("{:?}", self.overrun),
                "max_misses >= 1 and window_cycles >= 1",
            );
        }
        Ok(())
    }
}

/// The CPUs the calling process may run on (`sched_getaffinity`).
pub(crate) fn allowed_cpus() -> Vec<usize> {
    // SAFETY: cpu_set_t is plain data; pid 0 is the calling thread.
    unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        if libc::sched_getaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &mut set) != 0 {
            return Vec::new();
        }
        (0..libc::CPU_SETSIZE as usize)
            .filter(|&cpu| libc::CPU_ISSET(cpu, &set))
            .collect()
    }
}

/// Everything that can stop an executor run from starting or finishing.
#[derive(Debug)]
pub enum ExecutorError {
    /// A configuration value is out of range.
    Config {
        /// The field of [`ExecutorConfig`] (or the builder call) at fault.
        field: &'static str,
        /// The value given.
        value: String,
        /// What is allowed.
        allowed: String,
    },
    /// `require_rt` was set and a real-time request was refused; nothing ran.
    RtRefused(RtStatus),
    /// The OS would not create a thread.
    Spawn(io::Error),
    /// The step (or the safe-state handler) panicked on the real-time thread.
    StepPanicked(String),
}

impl ExecutorError {
    /// The process exit code for this error: 2 for configuration and permissions (the
    /// user must change something), 1 for failures at run time.
    pub fn exit_code(&self) -> u8 {
        match self {
            ExecutorError::Config { .. } | ExecutorError::RtRefused(_) => 2,
            ExecutorError::Spawn(_) | ExecutorError::StepPanicked(_) => 1,
        }
    }
}

impl fmt::Display for ExecutorError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ExecutorError::Config {
                field,
                value,
                allowed,
            } => write!(f, "invalid {field} = {value}: allowed is {allowed}"),
            ExecutorError::RtRefused(status) => {
                write!(
                    f,
                    "real-time required (require_rt) but refused; nothing ran."
                )?;
                for failure in &status.failures {
                    write!(f, "\n  - {failure}")?;
                }
                Ok(())
            }
            ExecutorError::Spawn(e) => write!(f, "cannot spawn the executor thread: {e}"),
            ExecutorError::StepPanicked(msg) => {
                write!(f, "the real-time step panicked: {msg}")
            }
        }
    }
}

impl std::error::Error for ExecutorError {}
