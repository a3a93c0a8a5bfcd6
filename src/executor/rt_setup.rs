//! Making the current thread real-time: memory locking, SCHED_FIFO, CPU affinity, a
//! prefaulted stack, and (optionally) holding `/dev/cpu_dma_latency`.
//!
//! Every request can be refused by the OS. Each refusal is recorded as an [`RtFailure`]
//! in the [`RtStatus`], whose [`explanation`](RtStatus::explanation) says what failed,
//! with the OS error, and how to grant it (rtprio / memlock limits, `CAP_SYS_NICE`,
//! `CAP_IPC_LOCK`, systemd `LimitRTPRIO=` / `LimitMEMLOCK=`). The executor then runs on
//! an ordinary thread, unless `require_rt` makes the refusal an error.
//!
//! The OS calls go through the [`SchedulerOps`] trait so that a refusal can be simulated
//! ([`SimulatedRefusal`]) in tests and with `teleop latency --simulate-rt-refusal`.
//!
//! ```
//! use teleop::executor::{RtRequest, SchedulerOps, SimulatedRefusal};
//!
//! let refused = SimulatedRefusal.set_fifo_priority(80).expect_err("always refuses");
//! assert_eq!(refused, libc::EPERM);
//! assert!(RtRequest::Fifo { priority: 80 }.how_to_grant().contains("CAP_SYS_NICE"));
//! ```

use std::fmt;
use std::fs::File;
use std::io::{self, Write};

use thread_priority::unix::{
    RealtimeThreadSchedulePolicy, ThreadSchedulePolicy, set_thread_priority_and_policy,
    thread_native_id,
};
use thread_priority::{ThreadPriority, ThreadPriorityValue};

/// The OS operations the executor needs on its real-time thread. Each returns the OS
/// error number (`errno`) on refusal. Implemented by [`LinuxScheduler`]; replace it to
/// simulate a refusal.
pub trait SchedulerOps: Send + Sync {
    /// `mlockall(MCL_CURRENT | MCL_FUTURE)`.
    fn lock_memory(&self) -> Result<(), i32>;
    /// SCHED_FIFO at `priority` (1..=99) for the calling thread.
    fn set_fifo_priority(&self, priority: u8) -> Result<(), i32>;
    /// Pins the calling thread to `cpu`.
    fn pin_to_cpu(&self, cpu: usize) -> Result<(), i32>;
    /// Opens `/dev/cpu_dma_latency` and writes `us`; the request holds while the file
    /// stays open.
    fn hold_cpu_dma_latency(&self, us: u32) -> Result<File, i32>;
}

/// The real thing: libc and thread-priority.
#[derive(Debug, Clone, Copy, Default)]
pub struct LinuxScheduler;

/// Refuses everything with `EPERM`, as an unprivileged user without rtprio/memlock
/// limits would see it.
#[derive(Debug, Clone, Copy, Default)]
pub struct SimulatedRefusal;

impl SchedulerOps for LinuxScheduler {
    fn lock_memory(&self) -> Result<(), i32> {
        // SAFETY: plain system call, no pointers.
        if unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) } == 0 {
            Ok(())
        } else {
            Err(last_errno())
        }
    }

    fn set_fifo_priority(&self, priority: u8) -> Result<(), i32> {
        let value = ThreadPriorityValue::try_from(priority).map_err(|_| libc::EINVAL)?;
        set_thread_priority_and_policy(
            thread_native_id(),
            ThreadPriority::Crossplatform(value),
            ThreadSchedulePolicy::Realtime(RealtimeThreadSchedulePolicy::Fifo),
        )
        .map_err(|e| match e {
            thread_priority::Error::OS(errno) => errno,
            _ => libc::EINVAL,
        })
    }

    fn pin_to_cpu(&self, cpu: usize) -> Result<(), i32> {
        if cpu >= libc::CPU_SETSIZE as usize {
            return Err(libc::EINVAL);
        }
        // SAFETY: cpu_set_t is plain data; CPU_SET is in bounds (checked above); pid 0 is
        // the calling thread.
        unsafe {
            let mut set: libc::cpu_set_t = std::mem::zeroed();
            libc::CPU_SET(cpu, &mut set);
            if libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set) == 0 {
                Ok(())
            } else {
                Err(last_errno())
            }
        }
    }

    fn hold_cpu_dma_latency(&self, us: u32) -> Result<File, i32> {
        // Binary s32, as cyclictest writes it.
        let value = i32::try_from(us).unwrap_or(i32::MAX);
        let errno = |e: io::Error| e.raw_os_error().unwrap_or(libc::EIO);
        let mut file = File::options()
            .write(true)
            .open("/dev/cpu_dma_latency")
            .map_err(errno)?;
        file.write_all(&value.to_ne_bytes()).map_err(errno)?;
        Ok(file)
    }
}

impl SchedulerOps for SimulatedRefusal {
    fn lock_memory(&self) -> Result<(), i32> {
        Err(libc::EPERM)
    }
    fn set_fifo_priority(&self, _priority: u8) -> Result<(), i32> {
        Err(libc::EPERM)
    }
    fn pin_to_cpu(&self, _cpu: usize) -> Result<(), i32> {
        Err(libc::EPERM)
    }
    fn hold_cpu_dma_latency(&self, _us: u32) -> Result<File, i32> {
        Err(libc::EACCES)
    }
}

fn last_errno() -> i32 {
    io::Error::last_os_error()
        .raw_os_error()
        .unwrap_or(libc::EINVAL)
}

/// One real-time request the executor makes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RtRequest {
    /// `mlockall(MCL_CURRENT | MCL_FUTURE)`.
    LockMemory,
    /// SCHED_FIFO at this priority.
    Fifo {
        /// 1..=99.
        priority: u8,
    },
    /// CPU affinity to this CPU.
    Affinity {
        /// CPU index as in `/proc/cpuinfo`.
        cpu: usize,
    },
    /// Holding `/dev/cpu_dma_latency` at this many µs.
    CpuDmaLatency {
        /// Requested exit latency bound, µs.
        us: u32,
    },
}

impl RtRequest {
    /// What to change on the machine so that this request is granted.
    pub fn how_to_grant(&self) -> &'static str {
        match self {
            RtRequest::LockMemory => {
                "raise the memlock limit (`ulimit -l unlimited`; `@realtime - memlock unlimited` \
                 in /etc/security/limits.d/; `LimitMEMLOCK=infinity` in a systemd unit) or grant \
                 CAP_IPC_LOCK (`setcap cap_ipc_lock,cap_sys_nice+ep $(which teleop)`)"
            }
            RtRequest::Fifo { .. } => {
                "raise the rtprio limit (`ulimit -r 99`; `@realtime - rtprio 99` in \
                 /etc/security/limits.d/; `LimitRTPRIO=99` in a systemd unit) or grant \
                 CAP_SYS_NICE (`setcap cap_sys_nice+ep $(which teleop)`); in a container also \
                 allow it (`docker run --cap-add SYS_NICE --ulimit rtprio=99`) and, with \
                 cgroup v1 RT group scheduling, give the cgroup a cpu.rt_runtime_us budget"
            }
            RtRequest::Affinity { .. } => {
                "choose a CPU in the process's allowed set (`taskset -pc $$`, the cgroup \
                 cpuset, `nproc`)"
            }
            RtRequest::CpuDmaLatency { .. } => {
                "run as root or give the user write access to /dev/cpu_dma_latency (udev rule)"
            }
        }
    }
}

impl fmt::Display for RtRequest {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            RtRequest::LockMemory => write!(f, "mlockall(MCL_CURRENT | MCL_FUTURE)"),
            RtRequest::Fifo { priority } => write!(f, "SCHED_FIFO priority {priority}"),
            RtRequest::Affinity { cpu } => write!(f, "CPU affinity to CPU {cpu}"),
            RtRequest::CpuDmaLatency { us } => write!(f, "/dev/cpu_dma_latency = {us} us"),
        }
    }
}

/// A refused request and the OS error.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RtFailure {
    /// What was asked for.
    pub request: RtRequest,
    /// `errno` of the refusal.
    pub errno: i32,
}

impl fmt::Display for RtFailure {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} refused: {}; to grant it, {}",
            self.request,
            io::Error::from_raw_os_error(self.errno),
            self.request.how_to_grant()
        )
    }
}

/// What the real-time setup of one run was granted.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct RtStatus {
    /// The SCHED_FIFO priority asked for (`None`: a normal thread was asked for).
    pub requested_priority: Option<u8>,
    /// The thread runs SCHED_FIFO at `requested_priority`.
    pub fifo_granted: bool,
    /// The CPU asked for.
    pub requested_cpu: Option<usize>,
    /// The thread is pinned to `requested_cpu`.
    pub pinned: bool,
    /// `mlockall` was asked for.
    pub lock_memory_requested: bool,
    /// `mlockall` succeeded.
    pub memory_locked: bool,
    /// `/dev/cpu_dma_latency` is held at the requested value for the run.
    pub cpu_dma_latency_held: bool,
    /// Every refusal, in the order the requests were made.
    pub failures: Vec<RtFailure>,
}

impl RtStatus {
    /// What `result`, the answer to `request`, holds when granted; a refusal is recorded in
    /// `failures` (and is `None`).
    fn granted<T>(&mut self, request: RtRequest, result: Result<T, i32>) -> Option<T> {
        match result {
            Ok(v) => Some(v),
            Err(errno) => {
                self.failures.push(RtFailure { request, errno });
                None
            }
        }
    }

    /// True when everything that was requested was granted.
    pub fn all_granted(&self) -> bool {
        self.failures.is_empty()
    }

    /// A short description: `SCHED_FIFO 80, CPU 1, memory locked`.
    pub fn describe(&self) -> String {
        let mut parts = Vec::new();
        parts.push(match (self.requested_priority, self.fifo_granted) {
            (Some(p), true) => format!("SCHED_FIFO {p}"),
            _ => "SCHED_OTHER (not real-time)".to_string(),
        });
        if let (Some(cpu), true) = (self.requested_cpu, self.pinned) {
            parts.push(format!("CPU {cpu}"));
        }
        parts.push(if self.memory_locked {
            "memory locked".to_string()
        } else {
            "memory NOT locked".to_string()
        });
        if self.cpu_dma_latency_held {
            parts.push("cpu_dma_latency held".to_string());
        }
        parts.join(", ")
    }

    /// `None` when everything was granted; otherwise what failed, why, how to grant it,
    /// and what the executor does instead.
    pub fn explanation(&self) -> Option<String> {
        if self.failures.is_empty() {
            return None;
        }
        let mut text = String::from("real-time setup incomplete:\n");
        for failure in &self.failures {
            text.push_str(&format!("  - {failure}\n"));
        }
        text.push_str(&format!(
            "  => running anyway as {}. Wake-up latency is not bounded: \
             use --require-rt (ExecutorConfig::require_rt) to make this an error.",
            self.describe()
        ));
        Some(text)
    }
}

/// What to request, from `ExecutorConfig`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct RtPlan {
    pub priority: Option<u8>,
    pub cpu: Option<usize>,
    pub lock_memory: bool,
    pub cpu_dma_latency_us: Option<u32>,
}

/// Applies `plan` to the calling thread. Memory is locked first so that the pages of
/// everything allocated before (histograms, queues, this thread's stack) are resident.
/// Returns the status and, if requested and granted, the open `/dev/cpu_dma_latency`
/// (the kernel honours the request while the file stays open).
pub(crate) fn apply(ops: &dyn SchedulerOps, plan: RtPlan) -> (RtStatus, Option<File>) {
    let mut status = RtStatus {
        requested_priority: plan.priority,
        requested_cpu: plan.cpu,
        lock_memory_requested: plan.lock_memory,
        ..RtStatus::default()
    };
    if plan.lock_memory {
        status.memory_locked = status
            .granted(RtRequest::LockMemory, ops.lock_memory())
            .is_some();
    }
    if let Some(cpu) = plan.cpu {
        status.pinned = status
            .granted(RtRequest::Affinity { cpu }, ops.pin_to_cpu(cpu))
            .is_some();
    }
    if let Some(priority) = plan.priority {
        status.fifo_granted = status
            .granted(
                RtRequest::Fifo { priority },
                ops.set_fifo_priority(priority),
            )
            .is_some();
    }
    let dma = plan.cpu_dma_latency_us.and_then(|us| {
        status.granted(
            RtRequest::CpuDmaLatency { us },
            ops.hold_cpu_dma_latency(us),
        )
    });
    status.cpu_dma_latency_held = dma.is_some();
    (status, dma)
}

/// Best effort: lets the calling (non-real-time) thread run on every allowed CPU except
/// `cpu`, so that helper threads do not share the real-time thread's CPU. Does nothing
/// when `cpu` is the only allowed CPU or the call is refused.
pub(crate) fn keep_off_cpu(cpu: usize) {
    let others: Vec<usize> = super::config::allowed_cpus()
        .into_iter()
        .filter(|&c| c != cpu)
        .collect();
    if others.is_empty() {
        return;
    }
    // SAFETY: cpu_set_t is plain data; every index comes from sched_getaffinity and is
    // below CPU_SETSIZE; pid 0 is the calling thread.
    unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        for c in others {
            libc::CPU_SET(c, &mut set);
        }
        let _ = libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set);
    }
}

/// Touches `bytes` of stack below the caller so that those pages are mapped before the
/// first cycle (the mlockall of the whole stack does the same when it is granted; this
/// also covers the fallback).
#[inline(never)]
pub(crate) fn prefault_stack(bytes: usize) {
    const CHUNK: usize = 16 * 1024;
    let mut page = [0u8; CHUNK];
    // Volatile writes, one per 4 KiB page, so the optimiser keeps them.
    for i in (0..CHUNK).step_by(4096) {
        // SAFETY: `i < CHUNK`, in bounds of the local array.
        unsafe { std::ptr::write_volatile(page.as_mut_ptr().add(i), 1) };
    }
    std::hint::black_box(&page);
    if bytes > CHUNK {
        prefault_stack(bytes - CHUNK);
    }
}
